//! The arborist firmware on the NUCLEO-F746ZG: the shared core (`arborist-firmware-core`) behind
//! a vendor-defined USB HID interface (64-byte reports, 1 ms), with the control loop at 1 kHz
//! from TIM7's interrupt. Pin assignments live in `pins.rs` (REV2 by default, REV1 with the
//! `rev1` feature).
//!
//! Safety on the board: the joint servos get the stop pulse (1.5 ms) from the first instruction
//! that configures them; the independent watchdog (100 ms) is fed by the main loop only, and
//! only while the control interrupt keeps ticking, so a hung loop or interrupt resets the board
//! (its pins then carry no pulses); a panic writes the stop pulse into TIM1 before it halts.
#![no_std]
#![no_main]
#![deny(unsafe_op_in_unsafe_fn)]

mod adc;
mod board;
mod flash;
mod pins;
mod usb;

use core::cell::RefCell;
use core::panic::PanicInfo;
use core::sync::atomic::{AtomicU32, Ordering};

use arborist_core::identity::{serial_number, SERIAL_CHARS};
use arborist_core::safety::stop_pulses_us;
use arborist_core::{Firmware, RobotParams};
use cortex_m::interrupt::Mutex;
use cortex_m_rt::entry;
use stm32f7xx_hal::otg_fs::{UsbBus, USB};
use stm32f7xx_hal::pac::{self, interrupt, Interrupt, TIM7};
use stm32f7xx_hal::prelude::*;
use stm32f7xx_hal::rcc::{HSEClock, HSEClockMode, PLL48CLK};
use stm32f7xx_hal::spi::{self, Spi};
use stm32f7xx_hal::timer::{CounterHz, Event};
use stm32f7xx_hal::watchdog::IndependentWatchdog;
use usb_device::bus::UsbBusAllocator;
use usb_device::prelude::*;
use usbd_hid::hid_class::HIDClass;

use board::{Board, EncoderBuses, ServoPwm};
use pins::{Pins, Ports};

/// The firmware, shared by the USB loop and the control interrupt.
static FIRMWARE: Mutex<RefCell<Option<Firmware<Board>>>> = Mutex::new(RefCell::new(None));
/// The 1 kHz control timer, moved into its interrupt.
static CONTROL_TIMER: Mutex<RefCell<Option<CounterHz<TIM7>>>> = Mutex::new(RefCell::new(None));
/// Control ticks since reset: the main loop feeds the watchdog only while this advances.
static TICKS: AtomicU32 = AtomicU32::new(0);

/// The joint servos' PWM period (the description's `drive.pwm_period_ms`) in TIM1 ticks.
const SERVO_PERIOD_TICKS: u32 =
    (RobotParams::BUILT_IN.servo_period_ms * 1e3 * board::SERVO_TICKS_PER_US) as u32;
/// The gripper's PWM period (`gripper.pwm_period_ms`) in TIM2 ticks.
const GRIPPER_PERIOD_TICKS: u32 =
    (RobotParams::BUILT_IN.gripper_period_ms * 1e3 * board::GRIPPER_TICKS_PER_US) as u32;
const _: () = assert!(
    SERVO_PERIOD_TICKS >= 20_000 && SERVO_PERIOD_TICKS <= 1 << 16,
    "drive.pwm_period_ms must be 2.5..8.19 ms (TIM1 at 8 MHz, 16 bits; longer than 1.7 ms pulses)"
);
const _: () = assert!(
    GRIPPER_PERIOD_TICKS >= 2_500 && GRIPPER_PERIOD_TICKS <= 1 << 16,
    "gripper.pwm_period_ms must be 2.5..65.5 ms (TIM2 at 1 MHz, 16-bit duty)"
);

/// The encoders' SPI mode: mode 1 (clock idle low, data captured on the second edge).
const ENCODER_SPI_MODE: spi::Mode = spi::Mode {
    polarity: spi::Polarity::IdleLow,
    phase: spi::Phase::CaptureOnSecondTransition,
};

#[entry]
fn main() -> ! {
    let dp = pac::Peripherals::take().expect("peripherals are taken once, here");
    // Why the last reset happened, read before anything clears it; then clear the flags.
    let iwdg_reset = dp.RCC.csr.read().wdgrstf().bit_is_set();
    dp.RCC.csr.modify(|_, w| w.rmvf().set_bit());
    let mut rcc = dp.RCC.constrain();
    // The ST-LINK supplies an 8 MHz clock on HSE; USB needs the 48 MHz PLLQ output.
    let clocks = rcc
        .cfgr
        .hse(HSEClock::new(8.MHz(), HSEClockMode::Bypass))
        .use_pll()
        .use_pll48clk(PLL48CLK::Pllq)
        .sysclk(216.MHz())
        .freeze();
    let params = RobotParams::BUILT_IN;

    let pins = Pins::new(Ports {
        a: dp.GPIOA.split(),
        b: dp.GPIOB.split(),
        c: dp.GPIOC.split(),
        d: dp.GPIOD.split(),
        e: dp.GPIOE.split(),
        f: dp.GPIOF.split(),
    });

    // Joint servos: one period for the three, every output at stop before it is enabled.
    let servo_timer = dp.TIM1.pwm::<_, _, { board::SERVO_TIMER_HZ }>(
        pins.servos,
        fugit::TimerDurationU32::from_ticks(SERVO_PERIOD_TICKS),
        &clocks,
    );
    let (base, shoulder, elbow) = servo_timer.split();
    let mut servos = ServoPwm {
        base,
        shoulder,
        elbow,
    };
    let stop = (stop_pulses_us(&params)[0] * board::SERVO_TICKS_PER_US) as u16;
    servos.base.set_duty(stop);
    servos.shoulder.set_duty(stop);
    servos.elbow.set_duty(stop);
    servos.base.enable();
    servos.shoulder.enable();
    servos.elbow.enable();
    let mut gripper = dp
        .TIM2
        .pwm::<_, _, { board::GRIPPER_TIMER_HZ }>(
            pins.gripper,
            fugit::TimerDurationU32::from_ticks(GRIPPER_PERIOD_TICKS),
            &clocks,
        )
        .split();
    gripper.enable();

    #[cfg(not(feature = "rev1"))]
    let encoders = EncoderBuses {
        base: Spi::new(dp.SPI3, pins.encoder_spi.base).enable::<u16>(
            ENCODER_SPI_MODE,
            1.MHz(),
            &clocks,
            &mut rcc.apb1,
        ),
        shoulder: Spi::new(dp.SPI4, pins.encoder_spi.shoulder).enable::<u16>(
            ENCODER_SPI_MODE,
            1.MHz(),
            &clocks,
            &mut rcc.apb2,
        ),
        elbow: Spi::new(dp.SPI5, pins.encoder_spi.elbow).enable::<u16>(
            ENCODER_SPI_MODE,
            1.MHz(),
            &clocks,
            &mut rcc.apb2,
        ),
        cs: pins.encoder_cs,
    };
    #[cfg(feature = "rev1")]
    let encoders = EncoderBuses {
        shared: Spi::new(dp.SPI1, pins.encoder_spi.shared).enable::<u16>(
            ENCODER_SPI_MODE,
            1.MHz(),
            &clocks,
            &mut rcc.apb2,
        ),
        cs: pins.encoder_cs,
    };

    let mut watchdog = IndependentWatchdog::new(dp.IWDG);
    watchdog.stop_on_debug(&dp.DBGMCU, true);
    watchdog.start(board::WATCHDOG_MS.millis());

    let board = Board {
        encoders,
        servos,
        gripper,
        adc: adc::OneShotAdc::new(dp.ADC1, &dp.ADC_COMMON, &mut rcc.apb2),
        _load_cells: pins.load_cells,
        flash: flash::CalibrationFlash::new(dp.FLASH),
        watchdog,
        iwdg_reset,
        now_ms: 0,
    };
    let firmware = Firmware::new(params, board);
    cortex_m::interrupt::free(|cs| FIRMWARE.borrow(cs).replace(Some(firmware)));

    let mut timer = dp.TIM7.counter_hz(&clocks);
    timer.start(1.kHz()).expect("TIM7 runs at 1 kHz");
    timer.listen(Event::Update);
    cortex_m::interrupt::free(|cs| CONTROL_TIMER.borrow(cs).replace(Some(timer)));
    // SAFETY: the TIM7 handler only touches state behind the `FIRMWARE` and `CONTROL_TIMER`
    // mutexes, both initialised above, so unmasking it cannot break a critical section.
    unsafe { cortex_m::peripheral::NVIC::unmask(Interrupt::TIM7) };

    let serial_digits: &'static mut [u8; SERIAL_CHARS] =
        cortex_m::singleton!(: [u8; SERIAL_CHARS] = serial_number(usb::unique_id()))
            .expect("taken once");
    let serial = core::str::from_utf8(serial_digits).expect("hex digits are ASCII");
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
            .serial_number(serial)])
        .expect("one language")
        .max_packet_size_0(64)
        .expect("64 is a valid EP0 size")
        .build();

    let mut request = [0u8; 64];
    let mut pending: Option<[u8; 64]> = None;
    let mut fed_at = TICKS.load(Ordering::Relaxed);
    loop {
        // Feed the watchdog from here only, and only while the control interrupt ticks.
        let ticks = TICKS.load(Ordering::Relaxed);
        if ticks != fed_at {
            fed_at = ticks;
            cortex_m::interrupt::free(|cs| {
                if let Some(fw) = FIRMWARE.borrow(cs).borrow_mut().as_mut() {
                    fw.hardware_mut().feed_watchdog();
                }
            });
        }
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
fn TIM7() {
    cortex_m::interrupt::free(|cs| {
        if let Some(timer) = CONTROL_TIMER.borrow(cs).borrow_mut().as_mut() {
            let _ = timer.wait(); // clear the update flag
        }
        if let Some(fw) = FIRMWARE.borrow(cs).borrow_mut().as_mut() {
            fw.hardware_mut().advance_1ms();
            fw.tick();
        }
    });
    TICKS.fetch_add(1, Ordering::Relaxed);
}

/// Every joint servo to its stop pulse, written straight into TIM1's compare registers (the
/// firmware's state may be what panicked), then halt: the watchdog resets the board.
#[panic_handler]
fn panic(_info: &PanicInfo) -> ! {
    cortex_m::interrupt::disable();
    let stop = stop_pulses_us(&RobotParams::BUILT_IN);
    // SAFETY: interrupts are off and nothing runs after this handler, so this is the only
    // access to TIM1; CCR1..3 take any 16-bit compare value.
    let tim1 = unsafe { &*TIM1_PTR };
    for (channel, pulse) in stop.iter().enumerate() {
        let counts = (pulse * board::SERVO_TICKS_PER_US) as u16;
        tim1.ccr[channel].write(|w| w.ccr().bits(counts));
    }
    loop {
        cortex_m::asm::nop();
    }
}

const TIM1_PTR: *const pac::tim1::RegisterBlock = pac::TIM1::ptr();
