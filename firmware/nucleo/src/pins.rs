//! Every pin the firmware uses on the NUCLEO-F746ZG, in one place, for the arm's encoder board
//! REV2 (the default) or REV1 (Cargo feature `rev1`). Change the wiring here.
//!
//! | function                  | REV2 (default)                              | REV1 (`rev1`)                  | peripheral |
//! |---------------------------|---------------------------------------------|--------------------------------|------------|
//! | USB device (CN13)         | PA11 DM, PA12 DP                            | same                           | OTG_FS |
//! | encoder base (MOSI, MISO, SCK) | PC12, PC11, PC10                       | PB5, PB4, PB3 (shared bus)     | REV2 SPI3 / REV1 SPI1, mode 1, 16-bit, <= 1 MHz |
//! | encoder shoulder          | PE6, PE5, PE2                               | the shared bus                 | REV2 SPI4 |
//! | encoder elbow             | PF9, PF8, PF7                               | the shared bus                 | REV2 SPI5 |
//! | encoder chip selects      | PD2 base, PE4 shoulder, PE3 elbow           | PC8, PC9, PC10                 | GPIO, active low |
//! | joint servos              | PE9 base, PE11 shoulder, PE13 elbow         | same                           | TIM1 CH1..3, one period (5 ms default) |
//! | gripper servo             | PB10                                        | same                           | TIM2 CH3 |
//! | load cells                | PA3 base, PC0 shoulder, PC3 elbow           | same                           | ADC1 IN3, IN10, IN13 |
//! | control loop, 1 kHz       | -                                           | -                              | TIM7 update IRQ |

use stm32f7xx_hal::gpio::{self, Alternate, Analog, ErasedPin, Output, PushPull};

pub type ChipSelect = ErasedPin<Output<PushPull>>;
pub type ServoPwmPins = (
    gpio::PE9<Alternate<1>>,
    gpio::PE11<Alternate<1>>,
    gpio::PE13<Alternate<1>>,
);
pub type GripperPwmPin = gpio::PB10<Alternate<1>>;
pub type UsbPins = (gpio::PA11<Alternate<10>>, gpio::PA12<Alternate<10>>);

/// SPI pins (SCK, MISO, MOSI) of the base joint's encoder bus.
#[cfg(not(feature = "rev1"))]
pub type BaseSpiPins = (
    gpio::PC10<Alternate<6>>,
    gpio::PC11<Alternate<6>>,
    gpio::PC12<Alternate<6>>,
);
/// SPI pins (SCK, MISO, MOSI) of the shoulder joint's encoder bus.
#[cfg(not(feature = "rev1"))]
pub type ShoulderSpiPins = (
    gpio::PE2<Alternate<5>>,
    gpio::PE5<Alternate<5>>,
    gpio::PE6<Alternate<5>>,
);
/// SPI pins (SCK, MISO, MOSI) of the elbow joint's encoder bus.
#[cfg(not(feature = "rev1"))]
pub type ElbowSpiPins = (
    gpio::PF7<Alternate<5>>,
    gpio::PF8<Alternate<5>>,
    gpio::PF9<Alternate<5>>,
);
/// The encoder buses: one per joint on REV2.
#[cfg(not(feature = "rev1"))]
pub struct EncoderSpiPins {
    pub base: BaseSpiPins,
    pub shoulder: ShoulderSpiPins,
    pub elbow: ElbowSpiPins,
}

/// SPI pins (SCK, MISO, MOSI) of REV1's one encoder bus, shared by the three chips.
#[cfg(feature = "rev1")]
pub type SharedSpiPins = (
    gpio::PB3<Alternate<5>>,
    gpio::PB4<Alternate<5>>,
    gpio::PB5<Alternate<5>>,
);
#[cfg(feature = "rev1")]
pub struct EncoderSpiPins {
    pub shared: SharedSpiPins,
}

/// The load-cell inputs, one per joint. Owned (never read) so that nothing else reconfigures
/// them; conversions address them by `LOAD_CELL_CHANNELS`.
#[allow(dead_code)]
pub struct LoadCellPins {
    pub base: gpio::PA3<Analog>,
    pub shoulder: gpio::PC0<Analog>,
    pub elbow: gpio::PC3<Analog>,
}

/// ADC1 input channels of the load-cell pins (PA3 = IN3, PC0 = IN10, PC3 = IN13), by joint.
pub const LOAD_CELL_CHANNELS: [u8; 3] = [3, 10, 13];

/// All pins, configured for their function.
pub struct Pins {
    pub usb: UsbPins,
    pub encoder_spi: EncoderSpiPins,
    pub encoder_cs: [ChipSelect; 3],
    pub servos: ServoPwmPins,
    pub gripper: GripperPwmPin,
    pub load_cells: LoadCellPins,
}

/// The GPIO ports the firmware uses.
pub struct Ports {
    pub a: gpio::gpioa::Parts,
    pub b: gpio::gpiob::Parts,
    pub c: gpio::gpioc::Parts,
    /// REV2's base chip select (PD2); unused on REV1.
    #[cfg_attr(feature = "rev1", allow(dead_code))]
    pub d: gpio::gpiod::Parts,
    pub e: gpio::gpioe::Parts,
    /// REV2's elbow encoder bus (PF7..PF9); unused on REV1.
    #[cfg_attr(feature = "rev1", allow(dead_code))]
    pub f: gpio::gpiof::Parts,
}

impl Pins {
    /// Configure every pin for its function; chip selects start high (deselected).
    pub fn new(p: Ports) -> Self {
        #[cfg(not(feature = "rev1"))]
        let (encoder_spi, mut encoder_cs) = (
            EncoderSpiPins {
                base: (
                    p.c.pc10.into_alternate(),
                    p.c.pc11.into_alternate(),
                    p.c.pc12.into_alternate(),
                ),
                shoulder: (
                    p.e.pe2.into_alternate(),
                    p.e.pe5.into_alternate(),
                    p.e.pe6.into_alternate(),
                ),
                elbow: (
                    p.f.pf7.into_alternate(),
                    p.f.pf8.into_alternate(),
                    p.f.pf9.into_alternate(),
                ),
            },
            [
                p.d.pd2.into_push_pull_output().erase(),
                p.e.pe4.into_push_pull_output().erase(),
                p.e.pe3.into_push_pull_output().erase(),
            ],
        );
        #[cfg(feature = "rev1")]
        let (encoder_spi, mut encoder_cs) = (
            EncoderSpiPins {
                shared: (
                    p.b.pb3.into_alternate(),
                    p.b.pb4.into_alternate(),
                    p.b.pb5.into_alternate(),
                ),
            },
            [
                p.c.pc8.into_push_pull_output().erase(),
                p.c.pc9.into_push_pull_output().erase(),
                p.c.pc10.into_push_pull_output().erase(),
            ],
        );
        for cs in encoder_cs.iter_mut() {
            cs.set_high();
        }
        Pins {
            usb: (p.a.pa11.into_alternate(), p.a.pa12.into_alternate()),
            encoder_spi,
            encoder_cs,
            servos: (
                p.e.pe9.into_alternate(),
                p.e.pe11.into_alternate(),
                p.e.pe13.into_alternate(),
            ),
            gripper: p.b.pb10.into_alternate(),
            load_cells: LoadCellPins {
                base: p.a.pa3.into_analog(),
                shoulder: p.c.pc0.into_analog(),
                elbow: p.c.pc3.into_analog(),
            },
        }
    }
}
