//! The calibration page in flash: sector 1 (32 KiB at 0x0800_8000) is kept free of code by the
//! linker (`build.rs` starts `.text` at sector 2, 0x0801_0000; sector 0 holds only the vector
//! table), so erasing it never touches the program. A write erases the sector (32-bit
//! parallelism, ~250 ms) and programs the 32-byte page, then reads it back.

use arborist_core::hal::{StorageError, STORAGE_BYTES};
use stm32f7xx_hal::flash::Flash;
use stm32f7xx_hal::pac::FLASH;

/// The sector that holds the calibration page.
pub const SECTOR: u8 = 1;
/// Its offset from the start of flash (0x0800_0000).
pub const OFFSET: usize = 0x8000;
const ADDRESS: usize = 0x0800_0000 + OFFSET;

pub struct CalibrationFlash {
    flash: Flash,
}

impl CalibrationFlash {
    pub fn new(flash: FLASH) -> Self {
        CalibrationFlash {
            flash: Flash::new(flash),
        }
    }

    /// The page as it is in flash (0xFF where erased).
    pub fn read(&self) -> [u8; STORAGE_BYTES] {
        let mut page = [0u8; STORAGE_BYTES];
        for (k, byte) in page.iter_mut().enumerate() {
            // SAFETY: ADDRESS..ADDRESS + 32 lies inside sector 1 of the F746's 1 MiB flash,
            // always mapped and readable; nothing else writes it while this runs.
            *byte = unsafe { core::ptr::read_volatile((ADDRESS + k) as *const u8) };
        }
        page
    }

    /// Erase the sector, program `page`, verify.
    pub fn write(&mut self, page: &[u8; STORAGE_BYTES]) -> Result<(), StorageError> {
        self.flash.unlock();
        // SAFETY: FLASH.CR's PSIZE field only selects the erase/program parallelism; x32 is
        // valid at the NUCLEO's 3.3 V supply and the HAL's program() sets its own afterwards.
        unsafe { (*FLASH::ptr()).cr.modify(|_, w| w.psize().psize32()) };
        let result = self
            .flash
            .blocking_erase_sector(SECTOR)
            .and_then(|()| self.flash.blocking_program(OFFSET, page));
        self.flash.lock();
        match result {
            Ok(()) if self.read() == *page => Ok(()),
            _ => Err(StorageError),
        }
    }
}
