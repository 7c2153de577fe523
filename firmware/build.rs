//! Host side of the firmware build: puts memory.x on the linker's search path and generates
//! the recorded input vector (`$OUT_DIR/inputs.bin`) from the ideal Sophia-4 plant, with the
//! same `src/scenario.rs` that the image and the root package's QEMU test use.

use std::env;
use std::fs;
use std::path::PathBuf;

#[path = "src/scenario.rs"]
mod scenario;

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    fs::copy("memory.x", out.join("memory.x")).expect("copy memory.x");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");
    println!("cargo:rerun-if-changed=src/scenario.rs");
    println!("cargo:rerun-if-changed=build.rs");

    let robot = scenario::robot(0).expect("the Sophia-4 model builds");
    let mut bytes = Vec::with_capacity(scenario::RECORDS * scenario::RECORD_BYTES);
    for k in 0..scenario::RECORDS {
        bytes.extend_from_slice(&scenario::generate(&robot, k).to_bytes());
    }
    fs::write(out.join("inputs.bin"), &bytes).expect("write inputs.bin");
}
