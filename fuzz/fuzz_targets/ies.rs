//! Fuzz the IES reader: `cargo +nightly fuzz run ies tests/fuzz/ies` (docs/robustness.md).
#![no_main]
use lambert::fuzz::{read, Input};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    // A refusal is fine; a panic, an abort or a hang is the bug the fuzzer is after.
    let _ = read(Input::Ies, data);
});
