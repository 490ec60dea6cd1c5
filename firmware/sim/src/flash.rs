//! The board's persistent page (a flash sector), emulated: erased flash reads 0xFF, a write
//! erases and programs the whole page, and the contents outlive the simulated board when the
//! host keeps them (`Firmware.flash()` out, `Firmware(flash=...)` in), as a real board keeps its
//! flash across resets.

use arborist_core::hal::STORAGE_BYTES;

/// One page of emulated flash.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FlashPage {
    bytes: [u8; STORAGE_BYTES],
    /// Erase/program cycles since the simulated board was built.
    pub writes: u32,
}

impl Default for FlashPage {
    fn default() -> Self {
        FlashPage {
            bytes: [0xFF; STORAGE_BYTES],
            writes: 0,
        }
    }
}

impl FlashPage {
    /// A page holding `bytes` (exactly `STORAGE_BYTES` of them, as `Firmware.flash()` gave).
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, String> {
        let bytes: [u8; STORAGE_BYTES] = bytes.try_into().map_err(|_| {
            format!(
                "flash must be the {STORAGE_BYTES} bytes Firmware.flash() returned, got {}",
                bytes.len()
            )
        })?;
        Ok(FlashPage { bytes, writes: 0 })
    }

    pub fn bytes(&self) -> [u8; STORAGE_BYTES] {
        self.bytes
    }

    /// Erase the page and program `page` into it.
    pub fn write(&mut self, page: &[u8; STORAGE_BYTES]) {
        self.bytes = [0xFF; STORAGE_BYTES];
        for (cell, byte) in self.bytes.iter_mut().zip(page) {
            *cell &= byte; // programming clears bits; only an erase sets them
        }
        self.writes += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn erased_reads_ff_and_a_write_sticks() {
        let mut page = FlashPage::default();
        assert_eq!(page.bytes(), [0xFF; STORAGE_BYTES]);
        let mut data = [0u8; STORAGE_BYTES];
        data[0] = 0x5A;
        page.write(&data);
        assert_eq!(page.bytes(), data);
        assert_eq!(FlashPage::from_bytes(&page.bytes()).unwrap().bytes(), data);
        assert!(FlashPage::from_bytes(&[0; 3])
            .unwrap_err()
            .contains("got 3"));
    }
}
