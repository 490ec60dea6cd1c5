//! The NUCLEO-F746ZG's peripherals as the firmware core's chip-level traits: 16-bit SPI frames
//! to the encoders (one bus per joint on REV2, one shared bus on REV1), servo pulses on TIM1
//! (joints) and TIM2 (gripper), ADC1 conversions, a millisecond clock advanced by the control
//! interrupt, the calibration page in flash and the reset cause.

use arborist_core::hal::{
    BusError, Clock, EncoderBus, LoadCellAdc, ResetCause, ServoOutputs, Storage, StorageError,
    STORAGE_BYTES,
};
use arborist_core::JOINTS;
use embedded_hal::spi::FullDuplex;
use stm32f7xx_hal::pac::{TIM1, TIM2};
use stm32f7xx_hal::spi::{Enabled, Spi};
use stm32f7xx_hal::timer::PwmChannel;
use stm32f7xx_hal::watchdog::IndependentWatchdog;

use crate::adc::OneShotAdc;
use crate::flash::CalibrationFlash;
use crate::pins::{ChipSelect, LoadCellPins, LOAD_CELL_CHANNELS};

/// Status polls an SPI frame may take before the transfer is a bus error (a 16-bit frame at
/// ~850 kHz takes ~19 µs, ~4000 CPU cycles).
const SPI_POLLS: u32 = 20_000;
/// CPU cycles (216 MHz) the chip select is held high between frames and low before the clock:
/// ~0.5 µs, above the encoder's minimum chip-select high time.
const CS_SETTLE_CYCLES: u32 = 100;

/// Timer ticks per µs of the joint servos' TIM1 (8 MHz: 0.125 µs steps, 40000 per 5 ms).
pub const SERVO_TICKS_PER_US: f32 = 8.0;
/// TIM1's tick rate, Hz.
pub const SERVO_TIMER_HZ: u32 = 8_000_000;
/// Timer ticks per µs of the gripper's TIM2 (1 MHz; a 20 ms period still fits 16 bits).
pub const GRIPPER_TICKS_PER_US: f32 = 1.0;
/// TIM2's tick rate, Hz.
pub const GRIPPER_TIMER_HZ: u32 = 1_000_000;
/// The independent watchdog's timeout while the control loop runs, ms.
pub const WATCHDOG_MS: u32 = 100;
/// The timeout while a flash sector is erased (the board stalls, outputs at stop), ms.
pub const WATCHDOG_FLASH_MS: u32 = 2_000;
/// Polls of IWDG_SR for a new timeout to take effect (~5 LSI cycles at 32 kHz, ~160 µs;
/// a poll is a few ns: this bound is over 1 ms).
const WATCHDOG_UPDATE_POLLS: u32 = 300_000;

/// One 16-bit frame on an SPI bus, polled with a bound so a dead bus is an error, not a hang.
fn exchange<S: FullDuplex<u16>>(spi: &mut S, mosi: u16) -> Result<u16, BusError> {
    let mut sent = false;
    for _ in 0..SPI_POLLS {
        match spi.send(mosi) {
            Ok(()) => {
                sent = true;
                break;
            }
            Err(nb::Error::WouldBlock) => {}
            Err(nb::Error::Other(_)) => return Err(BusError),
        }
    }
    if !sent {
        return Err(BusError);
    }
    for _ in 0..SPI_POLLS {
        match spi.read() {
            Ok(word) => return Ok(word),
            Err(nb::Error::WouldBlock) => {}
            Err(nb::Error::Other(_)) => return Err(BusError),
        }
    }
    Err(BusError)
}

/// The encoders' SPI buses: one per joint (REV2).
#[cfg(not(feature = "rev1"))]
pub struct EncoderBuses {
    pub base: Spi<stm32f7xx_hal::pac::SPI3, crate::pins::BaseSpiPins, Enabled<u16>>,
    pub shoulder: Spi<stm32f7xx_hal::pac::SPI4, crate::pins::ShoulderSpiPins, Enabled<u16>>,
    pub elbow: Spi<stm32f7xx_hal::pac::SPI5, crate::pins::ElbowSpiPins, Enabled<u16>>,
    pub cs: [ChipSelect; JOINTS],
}

#[cfg(not(feature = "rev1"))]
impl EncoderBuses {
    fn frame(&mut self, joint: usize, mosi: u16) -> Result<u16, BusError> {
        match joint {
            0 => exchange(&mut self.base, mosi),
            1 => exchange(&mut self.shoulder, mosi),
            2 => exchange(&mut self.elbow, mosi),
            _ => Err(BusError),
        }
    }
}

/// The encoders' one shared SPI bus (REV1).
#[cfg(feature = "rev1")]
pub struct EncoderBuses {
    pub shared: Spi<stm32f7xx_hal::pac::SPI1, crate::pins::SharedSpiPins, Enabled<u16>>,
    pub cs: [ChipSelect; JOINTS],
}

#[cfg(feature = "rev1")]
impl EncoderBuses {
    fn frame(&mut self, _joint: usize, mosi: u16) -> Result<u16, BusError> {
        exchange(&mut self.shared, mosi)
    }
}

/// The joint servos' TIM1 channels.
pub struct ServoPwm {
    pub base: PwmChannel<TIM1, 0>,
    pub shoulder: PwmChannel<TIM1, 1>,
    pub elbow: PwmChannel<TIM1, 2>,
}

pub struct Board {
    pub encoders: EncoderBuses,
    pub servos: ServoPwm,
    pub gripper: PwmChannel<TIM2, 2>,
    pub adc: OneShotAdc,
    /// Held so the analog pins stay configured; conversions use `LOAD_CELL_CHANNELS`.
    pub _load_cells: LoadCellPins,
    pub flash: CalibrationFlash,
    pub watchdog: IndependentWatchdog,
    pub iwdg_reset: bool,
    pub now_ms: u64,
}

/// A pulse width as timer ticks, inside the timer's period.
fn ticks(pulse_us: f32, ticks_per_us: f32, max: u16) -> u16 {
    let t = pulse_us * ticks_per_us;
    if t.is_finite() && t > 0.0 {
        (t as u32).min(u32::from(max)) as u16
    } else {
        0
    }
}

impl Board {
    /// Called by the 1 kHz interrupt before the control tick.
    pub fn advance_1ms(&mut self) {
        self.now_ms += 1;
    }

    /// Restart the independent watchdog's count (the main loop, while the control loop ticks).
    pub fn feed_watchdog(&mut self) {
        self.watchdog.feed();
    }

    /// Change the running watchdog's timeout and restart its count with it. The new prescaler
    /// and reload reach the watchdog's clock domain a few LSI cycles later (IWDG_SR PVU/RVU);
    /// only a reload after that counts down from the new value.
    fn set_watchdog_timeout(&mut self, ms: u32) {
        self.watchdog
            .start(fugit::MillisDurationU32::from_ticks(ms));
        // SAFETY: a read of IWDG_SR, a read-only status register.
        let sr = unsafe { &(*stm32f7xx_hal::pac::IWDG::ptr()).sr };
        for _ in 0..WATCHDOG_UPDATE_POLLS {
            let status = sr.read();
            if !status.pvu().bit_is_set() && !status.rvu().bit_is_set() {
                break;
            }
        }
        self.watchdog.feed();
    }
}

impl EncoderBus for Board {
    fn transfer(&mut self, joint: usize, mosi: u16) -> Result<u16, BusError> {
        let e = &mut self.encoders;
        let cs = e.cs.get_mut(joint).ok_or(BusError)?;
        cs.set_low();
        cortex_m::asm::delay(CS_SETTLE_CYCLES);
        let reply = e.frame(joint, mosi);
        e.cs[joint].set_high();
        cortex_m::asm::delay(CS_SETTLE_CYCLES);
        reply
    }
}

impl ServoOutputs for Board {
    fn set_joint_pulses_us(&mut self, pulse_us: [f32; JOINTS]) {
        let s = &mut self.servos;
        let max = s.base.get_max_duty();
        s.base.set_duty(ticks(pulse_us[0], SERVO_TICKS_PER_US, max));
        s.shoulder
            .set_duty(ticks(pulse_us[1], SERVO_TICKS_PER_US, max));
        s.elbow
            .set_duty(ticks(pulse_us[2], SERVO_TICKS_PER_US, max));
    }

    fn set_gripper_pulse_us(&mut self, pulse_us: f32) {
        let max = self.gripper.get_max_duty();
        self.gripper
            .set_duty(ticks(pulse_us, GRIPPER_TICKS_PER_US, max));
    }
}

impl LoadCellAdc for Board {
    fn convert(&mut self, joint: usize) -> Option<u16> {
        self.adc.read(*LOAD_CELL_CHANNELS.get(joint)?)
    }
}

impl Clock for Board {
    fn now_ms(&self) -> u64 {
        self.now_ms
    }
}

impl Storage for Board {
    fn read_page(&mut self) -> [u8; STORAGE_BYTES] {
        self.flash.read()
    }

    fn write_page(&mut self, page: &[u8; STORAGE_BYTES]) -> Result<(), StorageError> {
        // The sector erase stalls the CPU (and so the control loop, whose outputs the core has
        // just put at stop) for up to half a second: the watchdog waits longer meanwhile.
        self.set_watchdog_timeout(WATCHDOG_FLASH_MS);
        let result = self.flash.write(page);
        self.set_watchdog_timeout(WATCHDOG_MS);
        result
    }
}

impl ResetCause for Board {
    fn reset_by_watchdog(&self) -> bool {
        self.iwdg_reset
    }
}
