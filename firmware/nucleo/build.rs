//! Link with cortex-m-rt's `link.x`; stm32f7xx-hal supplies the F746ZG's `memory.x`
//! (1 MiB flash, 320 KiB RAM).

fn main() {
    if std::env::var("TARGET").is_ok_and(|t| t.starts_with("thumb")) {
        println!("cargo:rustc-link-arg-bins=-Tlink.x");
    }
    println!("cargo:rerun-if-changed=build.rs");
}
