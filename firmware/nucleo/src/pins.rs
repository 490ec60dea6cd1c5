//! Every pin the firmware uses on the NUCLEO-F746ZG, in one place. Change the wiring here.
//!
//! | function                  | pin(s)                         | peripheral          |
//! |---------------------------|--------------------------------|---------------------|
//! | USB device (CN13)         | PA11 DM, PA12 DP               | OTG_FS              |
//! | AS5050 encoders, SPI      | PA5 SCK, PA6 MISO, PB5 MOSI    | SPI1, mode 1, 1 MHz |
//! | encoder chip selects      | PD14 base, PD15 shoulder, PF12 elbow | GPIO (D10, D9, D8) |
//! | motor PWM, 20 kHz         | PE9 base, PE11 shoulder, PE13 elbow | TIM1 CH1..3    |
//! | motor direction           | PF13 base, PE10 shoulder, PE12 elbow | GPIO         |
//! | load cells (A0, A1, A2)   | PA3 base, PC0 shoulder, PC3 elbow | ADC1 IN3, IN10, IN13 |
//! | gripper servo, 50 Hz      | PD12                           | TIM4 CH1            |
//! | control loop, 1 kHz       | -                              | TIM2 update IRQ     |

use stm32f7xx_hal::gpio::{self, Alternate, Analog, ErasedPin, Output, PushPull};

pub type Sck = gpio::PA5<Alternate<5>>;
pub type Miso = gpio::PA6<Alternate<5>>;
pub type Mosi = gpio::PB5<Alternate<5>>;
pub type ChipSelect = ErasedPin<Output<PushPull>>;
pub type Direction = ErasedPin<Output<PushPull>>;
pub type MotorPwmPins = (
    gpio::PE9<Alternate<1>>,
    gpio::PE11<Alternate<1>>,
    gpio::PE13<Alternate<1>>,
);
pub type ServoPwmPin = gpio::PD12<Alternate<2>>;
pub type UsbPins = (gpio::PA11<Alternate<10>>, gpio::PA12<Alternate<10>>);

/// The load-cell inputs, one per joint. Owned (never read) so that nothing else reconfigures
/// them; conversions address them by `LoadCellChannels`.
#[allow(dead_code)]
pub struct LoadCellPins {
    pub base: gpio::PA3<Analog>,
    pub shoulder: gpio::PC0<Analog>,
    pub elbow: gpio::PC3<Analog>,
}

/// ADC1 input channels of the load-cell pins (PA3 = IN3, PC0 = IN10, PC3 = IN13).
pub struct LoadCellChannels;

impl LoadCellChannels {
    pub const ALL: [u8; 3] = [3, 10, 13];
}

/// All pins, configured for their function.
pub struct Pins {
    pub usb: UsbPins,
    pub spi: (Sck, Miso, Mosi),
    pub encoder_cs: [ChipSelect; 3],
    pub motor_pwm: MotorPwmPins,
    pub motor_dir: [Direction; 3],
    pub load_cells: LoadCellPins,
    pub servo: ServoPwmPin,
}

/// The GPIO ports the firmware uses.
pub struct Ports {
    pub a: gpio::gpioa::Parts,
    pub b: gpio::gpiob::Parts,
    pub c: gpio::gpioc::Parts,
    pub d: gpio::gpiod::Parts,
    pub e: gpio::gpioe::Parts,
    pub f: gpio::gpiof::Parts,
}

impl Pins {
    /// Configure every pin for its function; chip selects start high (deselected) and motor
    /// directions low.
    pub fn new(p: Ports) -> Self {
        let mut encoder_cs = [
            p.d.pd14.into_push_pull_output().erase(),
            p.d.pd15.into_push_pull_output().erase(),
            p.f.pf12.into_push_pull_output().erase(),
        ];
        for cs in encoder_cs.iter_mut() {
            cs.set_high();
        }
        Pins {
            usb: (p.a.pa11.into_alternate(), p.a.pa12.into_alternate()),
            spi: (
                p.a.pa5.into_alternate(),
                p.a.pa6.into_alternate(),
                p.b.pb5.into_alternate(),
            ),
            encoder_cs,
            motor_pwm: (
                p.e.pe9.into_alternate(),
                p.e.pe11.into_alternate(),
                p.e.pe13.into_alternate(),
            ),
            motor_dir: [
                p.f.pf13.into_push_pull_output().erase(),
                p.e.pe10.into_push_pull_output().erase(),
                p.e.pe12.into_push_pull_output().erase(),
            ],
            load_cells: LoadCellPins {
                base: p.a.pa3.into_analog(),
                shoulder: p.c.pc0.into_analog(),
                elbow: p.c.pc3.into_analog(),
            },
            servo: p.d.pd12.into_alternate(),
        }
    }
}
