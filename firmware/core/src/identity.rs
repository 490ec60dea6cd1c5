//! The board's USB serial number, from the MCU's 96-bit unique ID, so that every arm in a lab
//! has its own (`arborist device list`, `--device hid:SERIAL`).

/// Characters of the serial number: 24 upper-case hex digits.
pub const SERIAL_CHARS: usize = 24;

/// The unique ID's three 32-bit words (at 0x1FF0_F420 on the F746, lowest address first) as 24
/// upper-case hex digits, each word most significant digit first.
pub fn serial_number(uid: [u32; 3]) -> [u8; SERIAL_CHARS] {
    const HEX: &[u8; 16] = b"0123456789ABCDEF";
    let mut out = [b'0'; SERIAL_CHARS];
    for (w, word) in uid.iter().enumerate() {
        for d in 0..8 {
            let nibble = (word >> (28 - 4 * d)) & 0xF;
            out[8 * w + d] = HEX[nibble as usize];
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_unique_id_gives_its_own_hex_serial() {
        let s = serial_number([0x0012_0034, 0x3136_5101, 0xDEAD_BEEF]);
        assert_eq!(&s, b"0012003431365101DEADBEEF");
        assert_ne!(serial_number([1, 0, 0]), serial_number([0, 1, 0]));
    }
}
