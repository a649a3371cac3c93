//! Fuzz target: the InterHuman reader — the `.npy` parser on arbitrary bytes, and
//! `read_interhuman` on a folder whose two person files and caption file come from the input.
//!
//! Shared by the cargo-fuzz target `fuzz/fuzz_targets/interhuman.rs` and the CI replay
//! `tests/reliability_fuzz.rs`.
use std::path::PathBuf;
use std::sync::OnceLock;

use physiinter::dataset::interhuman::read_interhuman;
use physiinter::dataset::npy::read_npy_f32;
use physiinter::Skeleton;

fn root() -> &'static PathBuf {
    static ROOT: OnceLock<PathBuf> = OnceLock::new();
    ROOT.get_or_init(|| {
        let r = std::env::temp_dir().join(format!("physiinter-fuzz-interhuman-{}", std::process::id()));
        for d in ["motions/person1", "motions/person2", "annots"] {
            std::fs::create_dir_all(r.join(d)).unwrap();
        }
        r
    })
}

/// Run one fuzz input (panics on a finding).
pub fn run(data: &[u8]) {
    let Some((&mode, rest)) = data.split_first() else { return };
    if mode & 1 == 0 {
        if let Ok((shape, v)) = read_npy_f32(rest, "fuzz.npy") {
            assert_eq!(shape.iter().product::<usize>(), v.len(), "shape and values disagree");
        }
        return;
    }
    // Split at the first two "|||" separators: person1, person2, captions.
    let mut parts = Vec::new();
    let mut s = rest;
    while parts.len() < 2 {
        match s.windows(3).position(|w| w == b"|||") {
            Some(i) => {
                parts.push(&s[..i]);
                s = &s[i + 3..];
            }
            None => break,
        }
    }
    parts.push(s);
    let r = root();
    let p1 = parts[0];
    let p2 = if parts.len() > 2 { parts[1] } else { parts[0] };
    let ann = if parts.len() > 2 { parts[2] } else { b"two people".as_slice() };
    std::fs::write(r.join("motions/person1/0.npy"), p1).unwrap();
    std::fs::write(r.join("motions/person2/0.npy"), p2).unwrap();
    std::fs::write(r.join("annots/0.txt"), ann).unwrap();
    if let Ok(samples) = read_interhuman(r, 30.0, &Skeleton::standard()) {
        for s in samples {
            assert!(s.clip.data().iter().all(|v| v.is_finite()));
            assert!(!s.captions.is_empty());
        }
    }
}
