//! Link with cortex-m-rt's `link.x`; stm32f7xx-hal supplies the F746ZG's `memory.x`
//! (1 MiB flash, 320 KiB RAM). `.text` starts at flash sector 2 (0x0801_0000): sector 0 holds
//! the vector table, sector 1 (32 KiB at 0x0800_8000) the calibration page (`src/flash.rs`),
//! which can then be erased without touching the program.

fn main() {
    if std::env::var("TARGET").is_ok_and(|t| t.starts_with("thumb")) {
        println!("cargo:rustc-link-arg-bins=--defsym=_stext=0x08010000");
        println!("cargo:rustc-link-arg-bins=-Tlink.x");
    }
    println!("cargo:rerun-if-changed=build.rs");
}
