//! An AS5055A-class magnetic encoder on a joint shaft, emulated at the SPI frame: each 16-bit
//! frame clocks out the answer to the *previous* command. A read-angle command (0xFFFF) is
//! answered in the next frame by bit 15 alarm high, bit 14 alarm low, bits 13..2 the angle,
//! bit 1 the error flag, bit 0 even parity. A command with bad parity sets the error flag; the
//! clear-error command clears it. The magnet sits at a random angle on every arm, so the raw
//! reading at the calibration pose (q = 0) is `magnet_offset_counts`, not 0.
//! Faults can be injected for a number of angle readings (parity, alarms, error flag, a failed
//! transfer), and the chip can be stuck at one angle.

use arborist_core::drivers::encoder::{self, with_parity, COUNTS_PER_REV};
use arborist_core::hal::BusError;

/// A fault the emulated chip can produce on its next angle readings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChipFault {
    /// The reply's parity bit is wrong (a corrupted frame).
    Parity,
    /// Magnetic field too strong.
    AlarmHigh,
    /// Magnetic field too weak.
    AlarmLow,
    /// The chip's error flag is set (as after a command with bad parity).
    ErrorFlag,
    /// The SPI transfer fails.
    Bus,
}

impl ChipFault {
    /// The fault named `name` ("parity", "alarm_high", "alarm_low", "error_flag", "bus").
    pub fn from_name(name: &str) -> Option<Self> {
        Some(match name {
            "parity" => ChipFault::Parity,
            "alarm_high" => ChipFault::AlarmHigh,
            "alarm_low" => ChipFault::AlarmLow,
            "error_flag" => ChipFault::ErrorFlag,
            "bus" => ChipFault::Bus,
            _ => return None,
        })
    }

    /// The names `from_name` accepts.
    pub const NAMES: &'static str = "parity, alarm_high, alarm_low, error_flag, bus";
}

const ALARM_HIGH: u16 = 1 << 15;
const ALARM_LOW: u16 = 1 << 14;
const ERROR_FLAG: u16 = 1 << 1;

/// What the chip answers in the next frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Pending {
    /// Nothing (power-up, a NOP or a write): an all-zero frame.
    Nothing,
    /// The angle register.
    Angle,
    /// The error register as it was when the clear-error command came (bit 2: the error flag).
    ErrorRegister(u16),
}

/// One emulated encoder chip.
#[derive(Debug, Clone, PartialEq)]
pub struct EncoderChip {
    /// Raw counts the chip reads with the joint at q = 0 (the magnet's angle), 0..4096.
    magnet_offset_counts: f64,
    /// +1 when the counts grow toward +q (as wired), else -1.
    sign: f64,
    pending: Pending,
    error_flag: bool,
    /// The fault on the next `fault_readings` angle readings.
    fault: Option<ChipFault>,
    fault_readings: u32,
    /// Counts the chip keeps reporting whatever the joint does (a stuck encoder).
    stuck_counts: Option<u16>,
}

impl EncoderChip {
    pub fn new(magnet_offset_counts: f64, sign: f64) -> Self {
        EncoderChip {
            magnet_offset_counts,
            sign,
            pending: Pending::Nothing,
            error_flag: false,
            fault: None,
            fault_readings: 0,
            stuck_counts: None,
        }
    }

    /// The raw angle, counts 0..4096, that the magnet presents at joint angle `q_rad`.
    pub fn counts(&self, q_rad: f64) -> u16 {
        let rev = f64::from(COUNTS_PER_REV);
        let counts = self.sign * q_rad / std::f64::consts::TAU * rev + self.magnet_offset_counts;
        (counts.round().rem_euclid(rev) as u32 % COUNTS_PER_REV) as u16
    }

    /// Produce `fault` on the next `readings` angle readings (0 clears an injected fault).
    pub fn inject(&mut self, fault: ChipFault, readings: u32) {
        self.fault = (readings > 0).then_some(fault);
        self.fault_readings = readings;
        if fault == ChipFault::ErrorFlag && readings > 0 {
            self.error_flag = true;
        }
    }

    /// Freeze the reported angle at its value for `q_rad` (`false` releases it).
    pub fn set_stuck(&mut self, stuck: bool, q_rad: f64) {
        self.stuck_counts = stuck.then(|| self.counts(q_rad));
    }

    /// One SPI frame: `mosi` in, the answer to the previous frame out. `q_rad` is the joint's
    /// angle now. `Err` is a failed transfer (an injected bus fault).
    pub fn transfer(&mut self, mosi: u16, q_rad: f64) -> Result<u16, BusError> {
        let reply = match self.pending {
            Pending::Nothing => 0,
            Pending::ErrorRegister(value) => with_parity(value),
            Pending::Angle => self.angle_frame(q_rad)?,
        };
        if !encoder::even_parity(mosi) {
            self.error_flag = true;
            self.pending = Pending::Nothing;
        } else if mosi == encoder::READ_ANGLE {
            self.pending = Pending::Angle;
        } else if mosi == encoder::CLEAR_ERROR {
            self.pending = Pending::ErrorRegister(u16::from(self.error_flag) << 2);
            self.error_flag = false;
        } else {
            self.pending = Pending::Nothing;
        }
        Ok(reply)
    }

    fn angle_frame(&mut self, q_rad: f64) -> Result<u16, BusError> {
        let counts = self.stuck_counts.unwrap_or_else(|| self.counts(q_rad));
        let mut frame = counts << 2;
        if self.error_flag {
            frame |= ERROR_FLAG;
        }
        let fault = self.fault.filter(|_| self.fault_readings > 0);
        if fault.is_some() {
            self.fault_readings -= 1;
        }
        match fault {
            Some(ChipFault::Bus) => return Err(BusError),
            Some(ChipFault::AlarmHigh) => frame |= ALARM_HIGH,
            Some(ChipFault::AlarmLow) => frame |= ALARM_LOW,
            _ => {}
        }
        let frame = with_parity(frame);
        Ok(if fault == Some(ChipFault::Parity) {
            frame ^ 1
        } else {
            frame
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use arborist_core::drivers::encoder::{decode_angle, EncoderFault, NOP, READ_ANGLE};

    proptest::proptest! {
        /// Whatever frames the firmware sends, the chip answers a frame with good parity (no
        /// fault injected), and a read after them still gives the angle.
        #[test]
        fn any_frames_get_well_formed_replies(
            frames in proptest::collection::vec(proptest::num::u16::ANY, 0..40),
            q in -7.0f64..7.0,
        ) {
            let mut chip = EncoderChip::new(1234.0, -1.0);
            for frame in frames {
                let reply = chip.transfer(frame, q).unwrap();
                proptest::prop_assert!(encoder::even_parity(reply));
            }
            chip.transfer(encoder::CLEAR_ERROR, q).unwrap();
            proptest::prop_assert_eq!(read(&mut chip, q), Ok(chip.counts(q)));
        }
    }

    #[test]
    fn fault_names_round_trip() {
        for name in ChipFault::NAMES.split(", ") {
            assert!(ChipFault::from_name(name).is_some(), "{name}");
        }
        assert_eq!(ChipFault::from_name("smoke"), None);
    }

    /// The firmware's read: the command, then a NOP whose reply carries the angle.
    fn read(chip: &mut EncoderChip, q: f64) -> Result<u16, EncoderFault> {
        chip.transfer(READ_ANGLE, q).unwrap();
        decode_angle(chip.transfer(NOP, q).unwrap())
    }

    #[test]
    fn the_reply_comes_one_frame_late() {
        let mut chip = EncoderChip::new(1000.0, 1.0);
        assert_eq!(
            chip.transfer(READ_ANGLE, 0.0),
            Ok(0),
            "nothing pending at power-up"
        );
        let angle = chip.transfer(NOP, 0.0).unwrap();
        assert_eq!(decode_angle(angle), Ok(1000));
        assert_eq!(angle, with_parity(1000 << 2));
        assert_eq!(
            chip.transfer(NOP, 0.0),
            Ok(0),
            "a NOP is answered by nothing"
        );
    }

    #[test]
    fn the_magnet_offset_polarity_and_wrap() {
        let quarter = std::f64::consts::FRAC_PI_2;
        assert_eq!(read(&mut EncoderChip::new(4000.0, 1.0), quarter), Ok(928));
        assert_eq!(read(&mut EncoderChip::new(100.0, -1.0), quarter), Ok(3172));
        let one_tick = std::f64::consts::TAU / 4096.0;
        assert_eq!(read(&mut EncoderChip::new(0.0, 1.0), 2.4 * one_tick), Ok(2));
    }

    #[test]
    fn injected_faults_last_their_readings() {
        let mut chip = EncoderChip::new(10.0, 1.0);
        chip.inject(ChipFault::Parity, 2);
        assert_eq!(read(&mut chip, 0.0), Err(EncoderFault::Parity));
        assert_eq!(read(&mut chip, 0.0), Err(EncoderFault::Parity));
        assert_eq!(read(&mut chip, 0.0), Ok(10));
        chip.inject(ChipFault::AlarmLow, 1);
        assert_eq!(read(&mut chip, 0.0), Err(EncoderFault::AlarmLow));
        chip.inject(ChipFault::AlarmHigh, 1);
        assert_eq!(read(&mut chip, 0.0), Err(EncoderFault::AlarmHigh));
        chip.inject(ChipFault::Bus, 1);
        chip.transfer(READ_ANGLE, 0.0).unwrap();
        assert_eq!(chip.transfer(NOP, 0.0), Err(BusError));
        assert_eq!(read(&mut chip, 0.0), Ok(10));
    }

    #[test]
    fn a_bad_command_sets_the_error_flag_until_cleared() {
        let mut chip = EncoderChip::new(10.0, 1.0);
        chip.transfer(0x0001, 0.0).unwrap(); // odd parity
        assert_eq!(read(&mut chip, 0.0), Err(EncoderFault::ErrorFlag));
        chip.transfer(encoder::CLEAR_ERROR, 0.0).unwrap();
        assert!(encoder::even_parity(chip.transfer(NOP, 0.0).unwrap()));
        assert_eq!(read(&mut chip, 0.0), Ok(10));
    }

    #[test]
    fn a_stuck_chip_ignores_the_joint() {
        let mut chip = EncoderChip::new(10.0, 1.0);
        chip.set_stuck(true, 0.0);
        assert_eq!(read(&mut chip, 1.0), Ok(10));
        chip.set_stuck(false, 0.0);
        assert_ne!(read(&mut chip, 1.0), Ok(10));
    }
}
