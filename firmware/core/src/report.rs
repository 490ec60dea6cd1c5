//! Decoding and encoding the 64-byte reports: a little-endian u32 server ID, then fifteen
//! little-endian f32 slots.

use crate::spec::{self, FieldSpec, ID_BYTES, REPORT_BYTES, SLOTS};

/// One decoded report.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Report {
    pub id: u32,
    pub slots: [f32; SLOTS],
}

/// Why a report was rejected: becomes an error reply (ID 99) and changes nothing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Reject {
    /// The rejected report's ID (0 when it was shorter than the ID).
    pub offending_id: u32,
    /// A code from `spec::reasons`.
    pub reason: u8,
    /// The offending payload slot, if one is to blame.
    pub slot: Option<usize>,
}

impl Reject {
    pub const fn new(offending_id: u32, reason: u8, slot: Option<usize>) -> Self {
        Reject {
            offending_id,
            reason,
            slot,
        }
    }

    /// The error reply naming the offending ID, the reason code and the field slot (or -1).
    pub fn reply(&self) -> Report {
        let mut slots = [0.0; SLOTS];
        slots[spec::error::reply::OFFENDING_ID] = self.offending_id as f32;
        slots[spec::error::reply::REASON] = f32::from(self.reason);
        slots[spec::error::reply::FIELD_SLOT] = match self.slot {
            Some(slot) => slot as f32,
            None => -1.0,
        };
        Report {
            id: spec::error::ID,
            slots,
        }
    }
}

impl Report {
    /// A report with all slots zero.
    pub const fn empty(id: u32) -> Self {
        Report {
            id,
            slots: [0.0; SLOTS],
        }
    }

    /// Decode exactly `REPORT_BYTES` bytes; any other length is `bad_length`.
    pub fn decode(bytes: &[u8]) -> Result<Self, Reject> {
        let id = match bytes.get(..ID_BYTES) {
            Some(head) => u32::from_le_bytes([head[0], head[1], head[2], head[3]]),
            None => 0,
        };
        if bytes.len() != REPORT_BYTES {
            return Err(Reject::new(id, spec::reasons::BAD_LENGTH, None));
        }
        let mut slots = [0.0; SLOTS];
        for (slot, chunk) in slots.iter_mut().zip(bytes[ID_BYTES..].chunks_exact(4)) {
            *slot = f32::from_le_bytes([chunk[0], chunk[1], chunk[2], chunk[3]]);
        }
        Ok(Report { id, slots })
    }

    /// Encode as the 64 bytes that cross the cable.
    pub fn encode(&self) -> [u8; REPORT_BYTES] {
        let mut out = [0u8; REPORT_BYTES];
        out[..ID_BYTES].copy_from_slice(&self.id.to_le_bytes());
        for (chunk, slot) in out[ID_BYTES..].chunks_exact_mut(4).zip(self.slots.iter()) {
            chunk.copy_from_slice(&slot.to_le_bytes());
        }
        out
    }

    /// Check every slot that `fields` declares: finite, inside min..max, whole if `integer`,
    /// one of `values` for enums. The first offending slot is reported.
    pub fn validate(&self, fields: &[FieldSpec]) -> Result<(), Reject> {
        for field in fields {
            for &slot in field.slots {
                let value = self.slots.get(slot).copied().unwrap_or(f32::NAN);
                let reason = if !value.is_finite() {
                    Some(spec::reasons::NOT_FINITE)
                } else if !field.values.is_empty() {
                    (!field.values.contains(&value)).then_some(spec::reasons::BAD_COMMAND)
                } else if value < field.min
                    || value > field.max
                    || (field.integer && libm::truncf(value) != value)
                {
                    Some(spec::reasons::OUT_OF_RANGE)
                } else {
                    None
                };
                if let Some(reason) = reason {
                    return Err(Reject::new(self.id, reason, Some(slot)));
                }
            }
        }
        Ok(())
    }
}
