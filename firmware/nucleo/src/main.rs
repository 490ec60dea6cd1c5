//! The arborist firmware on the NUCLEO-F746ZG: the shared core (`arborist-firmware-core`) behind
//! a vendor-defined USB HID interface (64-byte reports, 1 ms), with the control loop at 1 kHz
//! from TIM2's interrupt. Pin assignments live in `pins.rs`.
#![no_std]
#![no_main]
#![deny(unsafe_op_in_unsafe_fn)]

mod adc;
mod board;
mod pins;
mod usb;

use core::cell::RefCell;

use arborist_core::filters::ServoRamp;
use arborist_core::{Firmware, RobotParams};
use cortex_m::interrupt::Mutex;
use cortex_m_rt::entry;
use panic_halt as _;
use stm32f7xx_hal::otg_fs::{UsbBus, USB};
use stm32f7xx_hal::pac::{self, interrupt, Interrupt, TIM2};
use stm32f7xx_hal::prelude::*;
use stm32f7xx_hal::rcc::{HSEClock, HSEClockMode, PLL48CLK};
use stm32f7xx_hal::spi::{self, Spi};
use stm32f7xx_hal::timer::{CounterHz, Event};
use usb_device::bus::UsbBusAllocator;
use usb_device::prelude::*;
use usbd_hid::hid_class::HIDClass;

use board::{Board, MotorPwm};
use pins::{Pins, Ports};

/// The firmware, shared by the USB loop and the control interrupt.
static FIRMWARE: Mutex<RefCell<Option<Firmware<Board>>>> = Mutex::new(RefCell::new(None));
/// The 1 kHz control timer, moved into its interrupt.
static CONTROL_TIMER: Mutex<RefCell<Option<CounterHz<TIM2>>>> = Mutex::new(RefCell::new(None));

#[entry]
fn main() -> ! {
    let dp = pac::Peripherals::take().expect("peripherals are taken once, here");
    let mut rcc = dp.RCC.constrain();
    // The ST-LINK supplies an 8 MHz clock on HSE; USB needs the 48 MHz PLLQ output.
    let clocks = rcc
        .cfgr
        .hse(HSEClock::new(8.MHz(), HSEClockMode::Bypass))
        .use_pll()
        .use_pll48clk(PLL48CLK::Pllq)
        .sysclk(216.MHz())
        .freeze();

    let pins = Pins::new(Ports {
        a: dp.GPIOA.split(),
        b: dp.GPIOB.split(),
        c: dp.GPIOC.split(),
        d: dp.GPIOD.split(),
        e: dp.GPIOE.split(),
        f: dp.GPIOF.split(),
    });

    let encoder_spi = Spi::new(dp.SPI1, pins.spi).enable::<u16>(
        spi::Mode {
            polarity: spi::Polarity::IdleLow,
            phase: spi::Phase::CaptureOnSecondTransition,
        },
        1.MHz(),
        &clocks,
        &mut rcc.apb2,
    );
    let (mut base, mut shoulder, mut elbow) =
        dp.TIM1.pwm_hz(pins.motor_pwm, 20.kHz(), &clocks).split();
    // Motors start unpowered: zero duty, then enabled.
    base.set_duty(0);
    shoulder.set_duty(0);
    elbow.set_duty(0);
    base.enable();
    shoulder.enable();
    elbow.enable();
    let mut servo = dp.TIM4.pwm_hz(pins.servo, 50.Hz(), &clocks).split();
    servo.enable();
    let adc = adc::OneShotAdc::new(dp.ADC1, &dp.ADC_COMMON, &mut rcc.apb2);

    let params = RobotParams::BUILT_IN;
    let board = Board {
        spi: encoder_spi,
        encoder_cs: pins.encoder_cs,
        pwm: MotorPwm {
            base,
            shoulder,
            elbow,
        },
        motor_dir: pins.motor_dir,
        max_torque_nm: params.joints.map(|j| j.max_torque_nm),
        adc,
        _load_cells: pins.load_cells,
        servo,
        ramp: ServoRamp::new(1.0, params.gripper_travel_s),
        ticks_per_rev: params.ticks_per_rev,
        last_ticks: [0; 3],
        last_counts: [0.0; 3],
        now_ms: 0,
    };
    let firmware = Firmware::new(params, board);
    cortex_m::interrupt::free(|cs| FIRMWARE.borrow(cs).replace(Some(firmware)));

    let mut timer = dp.TIM2.counter_hz(&clocks);
    timer.start(1.kHz()).expect("TIM2 runs at 1 kHz");
    timer.listen(Event::Update);
    cortex_m::interrupt::free(|cs| CONTROL_TIMER.borrow(cs).replace(Some(timer)));
    // SAFETY: the TIM2 handler only touches state behind the `FIRMWARE` and `CONTROL_TIMER`
    // mutexes, both initialised above, so unmasking it cannot break a critical section.
    unsafe { cortex_m::peripheral::NVIC::unmask(Interrupt::TIM2) };

    let usb = USB::new(
        dp.OTG_FS_GLOBAL,
        dp.OTG_FS_DEVICE,
        dp.OTG_FS_PWRCLK,
        pins.usb,
        &clocks,
    );
    let ep_memory = cortex_m::singleton!(: [u32; 1024] = [0; 1024]).expect("taken once");
    let bus: &'static UsbBusAllocator<UsbBus<USB>> =
        cortex_m::singleton!(: UsbBusAllocator<UsbBus<USB>> = UsbBus::new(usb, ep_memory))
            .expect("taken once");
    let mut hid = HIDClass::new(bus, usb::REPORT_DESCRIPTOR, usb::POLL_MS);
    let mut device = UsbDeviceBuilder::new(bus, UsbVidPid(usb::VID, usb::PID))
        .strings(&[StringDescriptors::default()
            .manufacturer(usb::MANUFACTURER)
            .product(usb::PRODUCT)
            .serial_number(usb::SERIAL)])
        .expect("one language")
        .max_packet_size_0(64)
        .expect("64 is a valid EP0 size")
        .build();

    let mut request = [0u8; 64];
    let mut pending: Option<[u8; 64]> = None;
    loop {
        if !device.poll(&mut [&mut hid]) && pending.is_none() {
            continue;
        }
        if pending.is_none() {
            if let Ok(n) = hid.pull_raw_output(&mut request) {
                let reply = cortex_m::interrupt::free(|cs| {
                    FIRMWARE
                        .borrow(cs)
                        .borrow_mut()
                        .as_mut()
                        .map(|fw| fw.handle(&request[..n]))
                });
                pending = reply;
            }
        }
        if let Some(reply) = pending {
            if hid.push_raw_input(&reply).is_ok() {
                pending = None;
            }
        }
    }
}

#[interrupt]
fn TIM2() {
    cortex_m::interrupt::free(|cs| {
        if let Some(timer) = CONTROL_TIMER.borrow(cs).borrow_mut().as_mut() {
            let _ = timer.wait(); // clear the update flag
        }
        if let Some(fw) = FIRMWARE.borrow(cs).borrow_mut().as_mut() {
            fw.hardware_mut().advance_1ms();
            fw.tick();
        }
    });
}
