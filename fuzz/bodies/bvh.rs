//! Fuzz target: the BVH parser and the whole import (parse → retarget to the standard skeleton)
//! on arbitrary bytes. Everything accepted must be finite and within the documented limits.
//!
//! Shared by the cargo-fuzz target `fuzz/fuzz_targets/bvh.rs` and the CI replay
//! `tests/reliability_fuzz.rs`.
use physiinter::io::{parse_bvh_bytes, parse_bvh_clip, ImportOptions};

/// Run one fuzz input (panics on a finding).
pub fn run(data: &[u8]) {
    // First byte: import options; the rest: the file.
    let Some((&mode, rest)) = data.split_first() else { return };
    let bvh = match parse_bvh_bytes("fuzz.bvh", rest) {
        Ok(b) => b,
        Err(_) => return,
    };
    assert!(bvh.frames() <= physiinter::io::bvh::MAX_BVH_FRAMES);
    assert_eq!(bvh.data().len(), bvh.frames() * bvh.channels());
    let Ok(text) = std::str::from_utf8(rest) else { return };
    let opts = ImportOptions {
        target_fps: if mode & 1 == 0 { Some(30.0) } else { None },
        fps_override: if mode & 2 == 0 { None } else { Some(1.0 + (mode >> 2) as f32) },
        calibrate_floor: mode & 0x80 == 0,
        ..ImportOptions::default()
    };
    if let Ok(clip) = parse_bvh_clip(&[("fuzz.bvh", text)], &opts) {
        assert!(clip.data().iter().all(|v| v.is_finite()), "import accepted non-finite values");
        assert!(clip.frames() >= 1 && clip.persons() == 1);
    }
}
