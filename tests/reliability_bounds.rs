//! Reliability: resource bounds. Inputs that would make the library allocate absurd memory or
//! loop for ages — a BVH claiming 10¹² frames, manifests and `.npy` arrays with enormous
//! shapes, a request for hours of motion — are refused with a clear error before anything
//! big is allocated (the peak RSS of this test process stays within a few MiB of where it
//! started; one of these allocations would be gigabytes or abort the process).

mod common;
mod reliability_common;

use std::ffi::CString;

use physiinter::dataset::npy::read_npy_f32;
use physiinter::ffi::clip::*;
use physiinter::ffi::generator::*;
use physiinter::ffi::*;
use physiinter::generator::{Manifest, Request};
use physiinter::io::{parse_bvh, parse_bvh_clip, ImportOptions};
use physiinter::{Clip, Error};
use reliability_common::*;

const HIER: &str = "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n JOINT Leg\n {\n  OFFSET 0 -2 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 -1 0\n  }\n }\n}\nMOTION\n";

fn bvh_with_frames(frames: &str) -> String {
    format!("{HIER}Frames: {frames}\nFrame Time: 0.0333333\n0 1 2 0 0 0 0 0 0\n")
}

fn npy(shape: &str, data_bytes: usize) -> Vec<u8> {
    let mut h = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': {shape}, }}");
    while (10 + h.len() + 1) % 64 != 0 {
        h.push(' ');
    }
    h.push('\n');
    let mut b = b"\x93NUMPY\x01\x00".to_vec();
    b.extend_from_slice(&(h.len() as u16).to_le_bytes());
    b.extend_from_slice(h.as_bytes());
    b.extend(std::iter::repeat_n(0u8, data_bytes));
    b
}

fn real_manifest() -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(bundle_dir().join("manifest.json")).unwrap()).unwrap()
}

#[test]
fn absurd_sizes_are_refused_before_allocating() {
    // Both generators are loaded first: their memory is part of the baseline.
    let g = generator();
    let (st, h) = c_generator_new(&bundle_dir(), None);
    assert_eq!(st, PHYSIINTER_OK);
    let hwm0 = peak_rss_kib();

    // BVH: 10^12 frames (and more), from text and from a file through the C ABI.
    for frames in ["1000000000000", "18446744073709551615", "2400001"] {
        match parse_bvh("huge.bvh", &bvh_with_frames(frames)) {
            Err(Error::Limit(m)) => assert!(m.contains("limit"), "{m}"),
            other => panic!("{frames} frames: expected a limit error, got {other:?}"),
        }
    }
    let t = tempfile::tempdir().unwrap();
    let p = t.path().join("huge.bvh");
    std::fs::write(&p, bvh_with_frames("1000000000000")).unwrap();
    let cp = CString::new(p.to_str().unwrap()).unwrap();
    let mut clip = std::ptr::null();
    let st = unsafe { physiinter_clip_load_bvh(&cp.as_ptr(), 1, std::ptr::null(), &mut clip) };
    assert_eq!(st, PHYSIINTER_LIMIT_EXCEEDED, "{}", last_error());
    assert!(clip.is_null());
    // A frame count within the limit that the file cannot back: refused before the values
    // are allocated (2.4 M frames × 9 channels claimed by a 300-byte file).
    match parse_bvh("short.bvh", &bvh_with_frames("2400000")) {
        Err(Error::Parse { message, .. }) => assert!(message.contains("truncated"), "{message}"),
        other => panic!("expected a parse error, got {other:?}"),
    }
    // 2000 nested joints.
    let mut deep = String::from("HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Zrotation Xrotation Yrotation\n");
    for i in 0..2000 {
        deep.push_str(&format!("JOINT j{i}\n{{\n OFFSET 0 1 0\n CHANNELS 3 Zrotation Xrotation Yrotation\n"));
    }
    assert!(matches!(parse_bvh_clip(&[("deep.bvh", &deep)], &ImportOptions::default()), Err(Error::Limit(_))));

    // Manifests with enormous shapes.
    let cases: Vec<(&str, serde_json::Value)> = vec![
        ("max_frames", serde_json::json!(1_000_000_000_000u64)),
        ("persons", serde_json::json!(1u64 << 40)),
        ("frames_per_token", serde_json::json!(1u64 << 40)),
        ("mean", serde_json::json!(vec![0.0; 200_000])),
    ];
    for (field, v) in cases {
        let mut m = real_manifest();
        m[field] = v;
        match Manifest::parse(&m.to_string()) {
            Err(Error::Model(msg)) => assert!(!msg.is_empty()),
            other => panic!("{field}: expected a model error, got {:?}", other.map(|m| m.name)),
        }
    }
    let mut m = real_manifest();
    m["diffusion"]["train_steps"] = serde_json::json!(1u64 << 50);
    assert!(matches!(Manifest::parse(&m.to_string()), Err(Error::Model(_))));
    // A manifest file larger than any real one is refused by its size, before it is read.
    let big = t.path().join("manifest.json");
    let f = std::fs::File::create(&big).unwrap();
    f.set_len(64 << 20).unwrap(); // sparse: 64 MiB of zeros
    match Manifest::load(&big) {
        Err(Error::Model(msg)) => assert!(msg.contains("larger than any real one"), "{msg}"),
        other => panic!("expected a model error, got {:?}", other.map(|m| m.name)),
    }

    // .npy arrays (InterHuman) claiming enormous shapes with almost no data, and shapes whose
    // element count overflows.
    for shape in ["(1000000000000, 66)", "(4294967296, 4294967296)", "(18446744073709551615, 2)", "(3, 6148914691236517206)"] {
        match read_npy_f32(&npy(shape, 64), "huge.npy") {
            Err(Error::Parse { .. }) => {}
            other => panic!("shape {shape}: expected a parse error, got {:?}", other.map(|(s, _)| s)),
        }
    }

    // Requests for hours of motion, through the Rust API and the C ABI.
    for r in [
        Request { seconds: Some(3.0 * 3600.0), physics: false, ..Request::new("two people dance") },
        Request { frames: Some(usize::MAX), physics: false, ..Request::new("two people dance") },
        Request { frames: Some(10_000_000), physics: false, ..Request::new("two people dance") },
    ] {
        let mut calls = 0;
        let res = g.generate(&r, |_| {
            calls += 1;
            true
        });
        assert!(matches!(res, Err(Error::Limit(_))), "{r:?}: {:?}", res.map(|c| c.0.frames()));
        assert_eq!(calls, 0, "refused before any work started");
    }
    let steps = Request { steps: Some(1 << 40), frames: Some(16), physics: false, ..Request::new("two") };
    assert!(matches!(g.generate(&steps, |_| true), Err(Error::InvalidArgument(_))));
    for (frames, seconds) in [(u32::MAX, 0.0f32), (0, 36000.0), (0, f32::INFINITY), (0, f32::MAX)] {
        let (mut r, _t) = c_request("two people dance", frames, 0, 0);
        r.seconds = seconds;
        let mut clip = std::ptr::null();
        let st = unsafe { physiinter_generate(h, &r, None, std::ptr::null_mut(), &mut clip, std::ptr::null_mut()) };
        assert!(matches!(st, PHYSIINTER_LIMIT_EXCEEDED | PHYSIINTER_INVALID_ARGUMENT), "{frames}/{seconds}: {st:?}");
        assert!(clip.is_null());
    }
    unsafe { physiinter_generator_free(h) };

    // Clips: more frames or persons than the limits.
    assert!(matches!(Clip::from_raw(30.0, 2, usize::MAX / 2, vec![]), Err(Error::Limit(_)) | Err(Error::InvalidArgument(_))));

    let hwm1 = peak_rss_kib();
    eprintln!("peak RSS before {hwm0} KiB, after {hwm1} KiB");
    assert!(hwm1 <= hwm0 + 32 * 1024, "peak RSS grew by {} KiB while refusing inputs", hwm1 - hwm0);
}
