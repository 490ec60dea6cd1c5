//! The calibration record kept in flash across resets: magic, version, the encoder resolution
//! and polarity it was taken with, the three home offsets and a CRC-32 over the rest.
//!
//! Layout (little-endian, [`STORAGE_BYTES`] bytes): 0..4 magic `ARBC`, 4..6 version, 6 encoder
//! polarity mask (bit j: joint j's encoder reversed), 7 reserved (0), 8..12 ticks per
//! revolution (u32), 12..24 home offsets (3 × f32 raw ticks), 24..28 reserved (0), 28..32
//! CRC-32 (IEEE 802.3) of bytes 0..28. Erased flash (all 0xFF) is "no record".

use crate::hal::STORAGE_BYTES;
use crate::params::JOINTS;

/// `ARBC` read as a little-endian u32.
pub const MAGIC: u32 = u32::from_le_bytes(*b"ARBC");
/// Layout version written; a record of any other version is not used.
pub const VERSION: u16 = 1;
const CRC_AT: usize = STORAGE_BYTES - 4;

/// A calibration as stored.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationRecord {
    /// Raw encoder ticks (after polarity) at which each joint reads zero, 0..ticks_per_rev.
    pub home_offset_ticks: [f32; JOINTS],
    pub ticks_per_rev: u32,
    /// Bit j: joint j's encoder was reversed when the offsets were taken.
    pub encoder_polarity_mask: u8,
}

/// Why a page holds no usable calibration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RecordError {
    /// Erased flash: never calibrated, or the calibration was cleared.
    Erased,
    BadMagic,
    BadVersion,
    BadChecksum,
    /// The checksum is good but an offset is not a tick of a revolution.
    BadOffset,
}

/// CRC-32 (IEEE 802.3, reflected, initial and final XOR 0xFFFFFFFF) of `bytes`.
pub fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = 0xFFFF_FFFFu32;
    for &byte in bytes {
        crc ^= u32::from(byte);
        for _ in 0..8 {
            let mask = (crc & 1).wrapping_neg();
            crc = (crc >> 1) ^ (0xEDB8_8320 & mask);
        }
    }
    !crc
}

impl CalibrationRecord {
    /// The page that holds this record.
    pub fn encode(&self) -> [u8; STORAGE_BYTES] {
        let mut page = [0u8; STORAGE_BYTES];
        page[0..4].copy_from_slice(&MAGIC.to_le_bytes());
        page[4..6].copy_from_slice(&VERSION.to_le_bytes());
        page[6] = self.encoder_polarity_mask;
        page[8..12].copy_from_slice(&self.ticks_per_rev.to_le_bytes());
        for (j, offset) in self.home_offset_ticks.iter().enumerate() {
            page[12 + 4 * j..16 + 4 * j].copy_from_slice(&offset.to_le_bytes());
        }
        let crc = crc32(&page[..CRC_AT]);
        page[CRC_AT..].copy_from_slice(&crc.to_le_bytes());
        page
    }

    /// The record a page holds, checked: magic, version, CRC, offsets inside a revolution.
    pub fn decode(page: &[u8; STORAGE_BYTES]) -> Result<Self, RecordError> {
        let word =
            |at: usize| u32::from_le_bytes([page[at], page[at + 1], page[at + 2], page[at + 3]]);
        if page.iter().all(|&b| b == 0xFF) {
            return Err(RecordError::Erased);
        }
        if word(0) != MAGIC {
            return Err(RecordError::BadMagic);
        }
        if u16::from_le_bytes([page[4], page[5]]) != VERSION {
            return Err(RecordError::BadVersion);
        }
        if word(CRC_AT) != crc32(&page[..CRC_AT]) {
            return Err(RecordError::BadChecksum);
        }
        let ticks_per_rev = word(8);
        let mut home_offset_ticks = [0.0; JOINTS];
        for (j, offset) in home_offset_ticks.iter_mut().enumerate() {
            *offset = f32::from_bits(word(12 + 4 * j));
            if !(offset.is_finite() && *offset >= 0.0 && *offset < ticks_per_rev as f32) {
                return Err(RecordError::BadOffset);
            }
        }
        Ok(CalibrationRecord {
            home_offset_ticks,
            ticks_per_rev,
            encoder_polarity_mask: page[6],
        })
    }
}

/// The page of a cleared calibration: erased flash.
pub const ERASED: [u8; STORAGE_BYTES] = [0xFF; STORAGE_BYTES];

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn crc_matches_the_standard_check_value() {
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b""), 0);
    }

    #[test]
    fn a_record_round_trips_and_names_what_is_wrong() {
        let record = CalibrationRecord {
            home_offset_ticks: [12.0, 4095.0, 2047.5],
            ticks_per_rev: 4096,
            encoder_polarity_mask: 0b010,
        };
        let page = record.encode();
        assert_eq!(&page[0..4], b"ARBC");
        assert_eq!(CalibrationRecord::decode(&page), Ok(record));
        assert_eq!(CalibrationRecord::decode(&ERASED), Err(RecordError::Erased));
        let mut bad = page;
        bad[4] = 2;
        assert_eq!(
            CalibrationRecord::decode(&bad),
            Err(RecordError::BadVersion)
        );
        let mut bad = page;
        bad[0] = b'X';
        assert_eq!(CalibrationRecord::decode(&bad), Err(RecordError::BadMagic));
        let out_of_rev = CalibrationRecord {
            home_offset_ticks: [4096.0, 0.0, 0.0],
            ..record
        };
        assert_eq!(
            CalibrationRecord::decode(&out_of_rev.encode()),
            Err(RecordError::BadOffset)
        );
    }

    proptest! {
        /// Any corruption of a stored record is caught: it never loads different offsets.
        #[test]
        fn corrupted_records_never_load_other_offsets(at in 0usize..STORAGE_BYTES, flip in 1u8..=255) {
            let record = CalibrationRecord {
                home_offset_ticks: [100.0, 2000.0, 3000.0],
                ticks_per_rev: 4096,
                encoder_polarity_mask: 0,
            };
            let mut page = record.encode();
            page[at] ^= flip;
            // CRC-32 catches every error confined to one byte, reserved bytes included.
            prop_assert!(CalibrationRecord::decode(&page).is_err());
        }

        #[test]
        fn arbitrary_pages_never_panic(page in proptest::array::uniform32(any::<u8>())) {
            let _ = CalibrationRecord::decode(&page);
        }
    }
}
