//! The AS5055A-class magnetic encoder on each joint (the course's "AS5050" driver decodes 12
//! bits): 16-bit SPI frames, MSB first, SPI mode 1.
//!
//! A command frame is bit 15 R/W (1 = read), bits 14..1 the register address, bit 0 even parity
//! over the frame; reading the angle register 0x3FFF is therefore 0xFFFF. The chip answers a
//! command in the *next* frame, so a read sends the command, then a NOP (0x0000) whose reply is
//! the angle. A reply frame is bit 15 alarm high (magnetic field too strong), bit 14 alarm low
//! (too weak), bits 13..2 the 12-bit angle, bit 1 the error flag (the previous command failed),
//! bit 0 even parity.

use crate::hal::{BusError, EncoderBus};

/// The angle register.
pub const ANGLE_REGISTER: u16 = 0x3FFF;
/// The clear-error-flag register: reading it clears the chip's error flag.
pub const CLEAR_ERROR_REGISTER: u16 = 0x3380;
/// The no-operation frame: clocks out the answer to the previous command.
pub const NOP: u16 = 0x0000;
/// Counts per revolution of the chip's angle (12 bits).
pub const COUNTS_PER_REV: u32 = 4096;

const ALARM_HIGH: u16 = 1 << 15;
const ALARM_LOW: u16 = 1 << 14;
const ERROR_FLAG: u16 = 1 << 1;

/// Why a reading was not taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EncoderFault {
    /// The SPI transfer failed.
    Bus,
    /// The reply's parity is odd: a corrupted frame.
    Parity,
    /// The chip's error flag: it did not understand the previous command.
    ErrorFlag,
    /// Magnetic field too strong (magnet too close).
    AlarmHigh,
    /// Magnetic field too weak (magnet missing or too far).
    AlarmLow,
}

impl From<BusError> for EncoderFault {
    fn from(_: BusError) -> Self {
        EncoderFault::Bus
    }
}

/// True when `frame` has an even number of set bits (its parity bit is right).
pub const fn even_parity(frame: u16) -> bool {
    frame.count_ones() & 1 == 0
}

/// `frame`'s bits 15..1 with bit 0 set so that the whole frame has even parity.
pub const fn with_parity(frame: u16) -> u16 {
    let body = frame & !1;
    body | (body.count_ones() % 2) as u16
}

/// The command frame for `address` (14 bits), read or write, with its even-parity bit.
pub const fn command(read: bool, address: u16) -> u16 {
    with_parity(((read as u16) << 15) | ((address & 0x3FFF) << 1))
}

/// The read-angle command, 0xFFFF.
pub const READ_ANGLE: u16 = command(true, ANGLE_REGISTER);
/// The clear-error-flag command.
pub const CLEAR_ERROR: u16 = command(true, CLEAR_ERROR_REGISTER);

/// The angle (0..4096 counts) a reply frame carries, or the fault it reports. Parity is checked
/// first (a corrupted frame's other bits mean nothing), then the error flag, then the alarms.
pub fn decode_angle(frame: u16) -> Result<u16, EncoderFault> {
    if !even_parity(frame) {
        Err(EncoderFault::Parity)
    } else if frame & ERROR_FLAG != 0 {
        Err(EncoderFault::ErrorFlag)
    } else if frame & ALARM_HIGH != 0 {
        Err(EncoderFault::AlarmHigh)
    } else if frame & ALARM_LOW != 0 {
        Err(EncoderFault::AlarmLow)
    } else {
        Ok((frame >> 2) & 0x0FFF)
    }
}

/// The reply frame a healthy chip gives for `angle` (the low 12 bits), with its parity: the
/// inverse of [`decode_angle`], for emulating the chip and for tests.
pub const fn encode_angle(angle: u16) -> u16 {
    with_parity((angle & 0x0FFF) << 2)
}

/// The reply frame of a chip raising `fault` (the angle bits kept), with good parity; a parity
/// fault is a good frame with its parity bit flipped. For emulating the chip and for tests.
pub const fn encode_fault(angle: u16, fault: EncoderFault) -> u16 {
    let good = encode_angle(angle);
    match fault {
        EncoderFault::Bus | EncoderFault::Parity => good ^ 1,
        EncoderFault::ErrorFlag => with_parity(good | ERROR_FLAG),
        EncoderFault::AlarmHigh => with_parity(good | ALARM_HIGH),
        EncoderFault::AlarmLow => with_parity(good | ALARM_LOW),
    }
}

/// Read joint `joint`'s angle, chip counts 0..4096: the read command, then a NOP whose reply is
/// the angle. After an error flag the chip's flag is cleared (a clear-error command and a NOP),
/// so the next read can succeed; the fault is still returned.
pub fn read_angle<B: EncoderBus>(bus: &mut B, joint: usize) -> Result<u16, EncoderFault> {
    bus.transfer(joint, READ_ANGLE)?;
    let reply = bus.transfer(joint, NOP)?;
    let result = decode_angle(reply);
    if result == Err(EncoderFault::ErrorFlag) {
        bus.transfer(joint, CLEAR_ERROR)?;
        bus.transfer(joint, NOP)?;
    }
    result
}

/// Chip counts (0..4096) as the description's ticks per revolution.
pub fn counts_to_ticks(counts: u16, ticks_per_rev: u32) -> u32 {
    ((u64::from(counts) * u64::from(ticks_per_rev)) / u64::from(COUNTS_PER_REV)) as u32
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Vectors written from the datasheet facts, not from the code.
    #[test]
    fn command_words_carry_even_parity() {
        assert_eq!(READ_ANGLE, 0xFFFF); // read bit, address 0x3FFF, 16 ones: parity bit set
        assert_eq!(CLEAR_ERROR, 0xE700); // 1 | 0x3380 << 1: six ones, parity bit clear
        assert_eq!(command(false, 0x0000), NOP);
        assert_eq!(command(true, 0x0001), 0x8002); // two ones: already even
        assert_eq!(command(true, 0x0003), 0x8007); // three ones: parity bit set
    }

    #[test]
    fn reply_frames_decode_from_the_datasheet_layout() {
        // Angle 0x800 (half a turn): bits 13..2 = 0x2000, one set bit, so the parity bit is 1.
        assert_eq!(decode_angle(0x2001), Ok(0x800));
        assert_eq!(decode_angle(0x2000), Err(EncoderFault::Parity));
        // Angle 0xFFF: 12 ones, even, parity 0.
        assert_eq!(decode_angle(0x3FFC), Ok(0xFFF));
        assert_eq!(decode_angle(0x0000), Ok(0));
        // Error flag (bit 1) with parity fixed up: 0x0002 | 1.
        assert_eq!(decode_angle(0x0003), Err(EncoderFault::ErrorFlag));
        // Alarm high (bit 15), alarm low (bit 14), each with even parity.
        assert_eq!(decode_angle(0x8001), Err(EncoderFault::AlarmHigh));
        assert_eq!(decode_angle(0x4001), Err(EncoderFault::AlarmLow));
        // A flipped bit anywhere is a parity error, whatever else it says.
        assert_eq!(decode_angle(0x2001 ^ 0x0100), Err(EncoderFault::Parity));
    }

    /// A chip that answers each frame one frame late.
    struct LateChip {
        angle: u16,
        pending: u16,
        sent: Vec<u16>,
        error_flag: bool,
    }

    impl EncoderBus for LateChip {
        fn transfer(&mut self, _joint: usize, mosi: u16) -> Result<u16, BusError> {
            self.sent.push(mosi);
            let reply = self.pending;
            self.pending = match mosi {
                READ_ANGLE if self.error_flag => encode_fault(self.angle, EncoderFault::ErrorFlag),
                READ_ANGLE => encode_angle(self.angle),
                CLEAR_ERROR => {
                    self.error_flag = false;
                    encode_angle(0)
                }
                _ => 0x0000,
            };
            Ok(reply)
        }
    }

    #[test]
    fn a_read_is_the_command_then_a_nop_whose_reply_is_the_angle() {
        let mut chip = LateChip {
            angle: 1234,
            pending: 0xFFFF, // garbage from before: odd parity would fail if it were taken
            sent: vec![],
            error_flag: false,
        };
        assert_eq!(read_angle(&mut chip, 0), Ok(1234));
        assert_eq!(chip.sent, vec![0xFFFF, 0x0000]);
    }

    #[test]
    fn an_error_flag_is_reported_then_cleared() {
        let mut chip = LateChip {
            angle: 77,
            pending: 0,
            sent: vec![],
            error_flag: true,
        };
        assert_eq!(read_angle(&mut chip, 0), Err(EncoderFault::ErrorFlag));
        assert_eq!(chip.sent, vec![READ_ANGLE, NOP, CLEAR_ERROR, NOP]);
        assert_eq!(read_angle(&mut chip, 0), Ok(77));
    }

    #[test]
    fn ticks_scale_to_the_description() {
        assert_eq!(counts_to_ticks(4095, 4096), 4095);
        assert_eq!(counts_to_ticks(2048, 4095), 2047);
    }

    proptest! {
        #[test]
        fn every_angle_round_trips(angle in 0u16..4096) {
            prop_assert_eq!(decode_angle(encode_angle(angle)), Ok(angle));
        }

        #[test]
        fn any_single_bit_flip_is_caught(angle in 0u16..4096, bit in 0u32..16) {
            prop_assert_eq!(decode_angle(encode_angle(angle) ^ (1 << bit)), Err(EncoderFault::Parity));
        }

        #[test]
        fn a_frame_decodes_only_when_all_checks_pass(frame in any::<u16>()) {
            let ok = even_parity(frame) && frame & 0xC002 == 0;
            prop_assert_eq!(decode_angle(frame).is_ok(), ok);
        }
    }
}
