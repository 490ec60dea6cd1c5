//! The USB identity and the vendor-defined HID interface: one 64-byte input and one 64-byte
//! output report, no report IDs, interrupt endpoints polled every 1 ms.

use arborist_core::spec;

pub const VID: u16 = spec::USB_VID;
pub const PID: u16 = spec::USB_PID;
pub const POLL_MS: u8 = spec::USB_INTERVAL_MS;

/// HID report descriptor: vendor usage page 0xFF00, 64 bytes in, 64 bytes out.
pub const REPORT_DESCRIPTOR: &[u8] = &[
    0x06,
    0x00,
    0xFF, // Usage Page (Vendor Defined 0xFF00)
    0x09,
    0x01, // Usage (0x01)
    0xA1,
    0x01, // Collection (Application)
    0x15,
    0x00, //   Logical Minimum (0)
    0x26,
    0xFF,
    0x00, //   Logical Maximum (255)
    0x75,
    0x08, //   Report Size (8 bits)
    0x95,
    spec::REPORT_BYTES as u8, //   Report Count (64)
    0x09,
    0x02, //   Usage (0x02)
    0x81,
    0x02, //   Input (Data, Var, Abs): device to host
    0x95,
    spec::REPORT_BYTES as u8, //   Report Count (64)
    0x09,
    0x03, //   Usage (0x03)
    0x91,
    0x02, //   Output (Data, Var, Abs): host to device
    0xC0, // End Collection
];

pub const MANUFACTURER: &str = "arborist";
pub const PRODUCT: &str = "arborist RBE 3001 arm (NUCLEO-F746ZG)";

/// Address of the F746's 96-bit unique device ID (RM0385 §41.1).
const UID_ADDRESS: usize = 0x1FF0_F420;

/// This MCU's unique ID as its three 32-bit words.
pub fn unique_id() -> [u32; 3] {
    let mut words = [0u32; 3];
    for (k, word) in words.iter_mut().enumerate() {
        // SAFETY: the unique ID is three read-only, always-readable words in system memory.
        *word = unsafe { core::ptr::read_volatile((UID_ADDRESS + 4 * k) as *const u32) };
    }
    words
}
