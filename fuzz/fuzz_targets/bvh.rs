//! cargo-fuzz target `bvh`: see `fuzz/bodies/bvh.rs`.
#![no_main]

#[path = "../bodies/bvh.rs"]
mod body;

libfuzzer_sys::fuzz_target!(|data: &[u8]| body::run(data));
