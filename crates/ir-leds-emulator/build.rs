//! Compiles the firmware's protocol core (`firmware/ir-leds/core`) for the host, so the emulator
//! runs the same C code as the board.

use std::path::Path;

fn main() {
    let core = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../firmware/ir-leds/core");
    println!("cargo:rerun-if-changed={}", core.join("ir_leds_core.c").display());
    println!("cargo:rerun-if-changed={}", core.join("ir_leds_core.h").display());
    cc::Build::new()
        .file(core.join("ir_leds_core.c"))
        .include(&core)
        .std("c99")
        .warnings(true)
        .extra_warnings(true)
        .warnings_into_errors(true)
        .compile("ir_leds_core");
}
