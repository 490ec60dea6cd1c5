//! The NUCLEO-F746ZG's peripherals as the firmware core's hardware traits: AS5050 encoders on
//! SPI1, sign-magnitude PWM motor drives on TIM1, load cells on ADC1, the gripper servo on TIM4
//! and a millisecond clock advanced by the control interrupt.

use arborist_core::filters::ServoRamp;
use arborist_core::hal::{Clock, Encoders, GripperServo, LoadCells, Motors};
use arborist_core::JOINTS;
use stm32f7xx_hal::pac::{SPI1, TIM1, TIM4};
use stm32f7xx_hal::prelude::*;
use stm32f7xx_hal::spi::{Enabled, Spi};
use stm32f7xx_hal::timer::PwmChannel;

use crate::adc::OneShotAdc;
use crate::pins::{ChipSelect, Direction, LoadCellChannels, Miso, Mosi, Sck};

/// AS5050 read-angle command: read bit, register 0x3FFF, even parity.
const AS5050_READ_ANGLE: u16 = 0xFFFF;
/// Angle bits in the AS5050's 16-bit answer (bits 13..2), 12 bits a revolution.
const AS5050_ANGLE_BITS: u32 = 12;
/// The answer's error flag (bit 1).
const AS5050_ERROR_FLAG: u16 = 0x0002;
/// Servo pulse widths, µs, for a closed and a fully open jaw, in a 20 ms frame.
const SERVO_CLOSED_US: u32 = 1000;
const SERVO_OPEN_US: u32 = 2000;
const SERVO_FRAME_US: u32 = 20_000;

pub type EncoderSpi = Spi<SPI1, (Sck, Miso, Mosi), Enabled<u16>>;

/// The three motor PWM channels of TIM1.
pub struct MotorPwm {
    pub base: PwmChannel<TIM1, 0>,
    pub shoulder: PwmChannel<TIM1, 1>,
    pub elbow: PwmChannel<TIM1, 2>,
}

pub struct Board {
    pub spi: EncoderSpi,
    pub encoder_cs: [ChipSelect; JOINTS],
    pub pwm: MotorPwm,
    pub motor_dir: [Direction; JOINTS],
    pub max_torque_nm: [f32; JOINTS],
    pub adc: OneShotAdc,
    /// Held so the analog pins stay configured; conversions use `LoadCellChannels`.
    pub _load_cells: crate::pins::LoadCellPins,
    pub servo: PwmChannel<TIM4, 0>,
    pub ramp: ServoRamp,
    pub ticks_per_rev: u32,
    /// Last good encoder readings, kept when a read fails.
    pub last_ticks: [u32; JOINTS],
    pub last_counts: [f32; JOINTS],
    pub now_ms: u64,
}

impl Board {
    /// Called by the 1 kHz interrupt before the control tick: time, servo slew.
    pub fn advance_1ms(&mut self) {
        self.now_ms += 1;
        self.ramp.step(1e-3);
        let pulse_us =
            SERVO_CLOSED_US as f32 + (SERVO_OPEN_US - SERVO_CLOSED_US) as f32 * self.ramp.opening();
        let duty = u32::from(self.servo.get_max_duty()) * pulse_us as u32 / SERVO_FRAME_US;
        self.servo.set_duty(duty as u16);
    }

    fn read_encoder(&mut self, joint: usize) -> Option<u32> {
        let cs = &mut self.encoder_cs[joint];
        cs.set_low();
        let mut frame = [AS5050_READ_ANGLE];
        let result = self.spi.transfer(&mut frame).map(|f| f[0]);
        cs.set_high();
        let word = result.ok()?;
        if word & AS5050_ERROR_FLAG != 0 || word.count_ones() % 2 != 0 {
            return None;
        }
        let angle = u32::from(word >> 2) & ((1 << AS5050_ANGLE_BITS) - 1);
        // Scale the chip's counts to the description's ticks per revolution.
        Some(((u64::from(angle) * u64::from(self.ticks_per_rev)) >> AS5050_ANGLE_BITS) as u32)
    }
}

impl Encoders for Board {
    fn read_raw_ticks(&mut self) -> [u32; JOINTS] {
        for joint in 0..JOINTS {
            if let Some(ticks) = self.read_encoder(joint) {
                self.last_ticks[joint] = ticks;
            }
        }
        self.last_ticks
    }
}

impl Motors for Board {
    fn set_torques(&mut self, torque_nm: [f32; JOINTS]) {
        // Sign-magnitude drive: duty proportional to torque (current-mode driver), full duty at
        // the joint's torque limit.
        let max = self.pwm.base.get_max_duty();
        let mut duty = [0u16; JOINTS];
        for joint in 0..JOINTS {
            let t = torque_nm[joint];
            let fraction = (t.abs() / self.max_torque_nm[joint]).clamp(0.0, 1.0);
            duty[joint] = (fraction * f32::from(max)) as u16;
            if t < 0.0 {
                self.motor_dir[joint].set_high();
            } else {
                self.motor_dir[joint].set_low();
            }
        }
        self.pwm.base.set_duty(duty[0]);
        self.pwm.shoulder.set_duty(duty[1]);
        self.pwm.elbow.set_duty(duty[2]);
    }
}

impl LoadCells for Board {
    fn read_counts(&mut self) -> [f32; JOINTS] {
        for (last, channel) in self.last_counts.iter_mut().zip(LoadCellChannels::ALL) {
            if let Some(counts) = self.adc.read(channel) {
                *last = f32::from(counts);
            }
        }
        self.last_counts
    }
}

impl GripperServo for Board {
    fn command(&mut self, open: bool) {
        self.ramp.command(open);
    }
    fn opening(&self) -> f32 {
        self.ramp.opening()
    }
}

impl Clock for Board {
    fn now_ms(&self) -> u64 {
        self.now_ms
    }
}
