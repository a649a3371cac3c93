//! cargo-fuzz target `interhuman`: see `fuzz/bodies/interhuman.rs`.
#![no_main]

#[path = "../bodies/interhuman.rs"]
mod body;

libfuzzer_sys::fuzz_target!(|data: &[u8]| body::run(data));
