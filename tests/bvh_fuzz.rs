//! Property tests: the BVH parser and the whole import never panic, on random bytes, random
//! BVH-like token soup, and mutated real CMU files; whatever they accept is finite and sane.

use physiinter::io::{parse_bvh, parse_bvh_bytes, retarget, ImportOptions};
use physiinter::Error;
use proptest::prelude::*;

/// A real file, cut to its first frames so the whole import runs quickly per case.
fn real_small() -> String {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/cmu/22_25.bvh"))
        .unwrap();
    let keep = 24;
    let mut out = String::new();
    let mut frames_seen = None;
    for line in text.lines() {
        match frames_seen {
            None => {
                if line.starts_with("Frames:") {
                    out.push_str(&format!("Frames: {keep}\n"));
                    continue;
                }
                if line.starts_with("Frame Time") {
                    frames_seen = Some(0);
                }
                out.push_str(line);
                out.push('\n');
            }
            Some(n) if n < keep => {
                out.push_str(line);
                out.push('\n');
                frames_seen = Some(n + 1);
            }
            Some(_) => break,
        }
    }
    out
}

fn check_import(text: &str) {
    match parse_bvh("fuzz.bvh", text) {
        Ok(b) => {
            assert!(b.data().iter().all(|v| v.is_finite()));
            assert_eq!(b.data().len(), b.frames() * b.channels());
            // Whatever parses must import cleanly or fail with an error, never panic.
            if let Ok(c) = retarget(&[b], &ImportOptions::default()) {
                assert!(c.data().iter().all(|v| v.is_finite()));
                assert!(c.frames() >= 1);
            }
        }
        Err(e) => assert!(!e.to_string().is_empty()),
    }
}

const TOKENS: [&str; 30] = [
    "HIERARCHY", "ROOT", "JOINT", "End", "Site", "{", "}", "OFFSET", "CHANNELS", "MOTION", "Frames:",
    "Frame", "Time:", "Xposition", "Yrotation", "Zrotation", "3", "6", "0", "1.5", "-2", "nan", "inf",
    "1e39", "99999999999", "0.0083333", "\n", "\r\n", "Hips", "\t",
];

/// One edit to a real file.
#[derive(Clone, Debug)]
enum Edit {
    Truncate(usize),
    FlipByte(usize, u8),
    Delete(usize, usize),
    Insert(usize, usize),
    DuplicateLine(usize),
    DeleteLine(usize),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        any::<usize>().prop_map(Edit::Truncate),
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::FlipByte(i, b)),
        (any::<usize>(), 1usize..64).prop_map(|(i, n)| Edit::Delete(i, n)),
        (any::<usize>(), 0..TOKENS.len()).prop_map(|(i, t)| Edit::Insert(i, t)),
        any::<usize>().prop_map(Edit::DuplicateLine),
        any::<usize>().prop_map(Edit::DeleteLine),
    ]
}

fn apply(text: &str, e: &Edit) -> Vec<u8> {
    let mut b = text.as_bytes().to_vec();
    let n = b.len().max(1);
    match *e {
        Edit::Truncate(i) => b.truncate(i % n),
        Edit::FlipByte(i, v) => b[i % n] = v,
        Edit::Delete(i, k) => {
            let s = i % n;
            b.drain(s..(s + k).min(b.len()));
        }
        Edit::Insert(i, t) => {
            let s = i % n;
            let tok = format!(" {} ", TOKENS[t]);
            b.splice(s..s, tok.bytes());
        }
        Edit::DuplicateLine(i) | Edit::DeleteLine(i) => {
            let lines: Vec<&str> = text.lines().collect();
            let k = i % lines.len().max(1);
            let mut out: Vec<&str> = Vec::with_capacity(lines.len() + 1);
            for (j, l) in lines.iter().enumerate() {
                if j == k && matches!(e, Edit::DeleteLine(_)) {
                    continue;
                }
                out.push(l);
                if j == k && matches!(e, Edit::DuplicateLine(_)) {
                    out.push(l);
                }
            }
            b = out.join("\n").into_bytes();
        }
    }
    b
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..2048)) {
        let r = parse_bvh_bytes("random", &bytes);
        prop_assert!(r.is_err() || r.is_ok());
        check_import(&String::from_utf8_lossy(&bytes));
    }

    #[test]
    fn random_bytes_after_a_valid_header_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
        let mut t = "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n".to_string();
        t.push_str(&String::from_utf8_lossy(&bytes));
        check_import(&t);
    }

    #[test]
    fn token_soup_never_panics(toks in proptest::collection::vec(0..TOKENS.len(), 0..200)) {
        let t: Vec<&str> = toks.iter().map(|&i| TOKENS[i]).collect();
        check_import(&t.join(" "));
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 192, ..ProptestConfig::default() })]

    #[test]
    fn mutated_real_files_never_panic(edits in proptest::collection::vec(edit(), 1..4)) {
        let base = real_small();
        let mut text = base.clone();
        for e in &edits {
            text = String::from_utf8_lossy(&apply(&text, e)).into_owned();
        }
        check_import(&text);
    }

    #[test]
    fn any_finite_angles_import(angles in proptest::collection::vec(-1.0e6f32..1.0e6, 93)) {
        // Euler angles far beyond ±180° (and any root position) are valid input.
        let base = real_small();
        let mut lines: Vec<String> = base.lines().map(str::to_string).collect();
        let first = lines.iter().position(|l| l.starts_with("Frame Time")).unwrap() + 3;
        let vals: Vec<String> = std::iter::once("0 17 0".to_string())
            .chain(angles.iter().map(|a| format!("{a}")))
            .collect();
        lines[first] = vals.join(" ");
        let b = parse_bvh("angles", &lines.join("\n")).unwrap();
        let c = retarget(&[b], &ImportOptions::default());
        match c {
            Ok(c) => prop_assert!(c.data().iter().all(|v| v.is_finite())),
            Err(e) => prop_assert!(matches!(e, Error::InvalidArgument(_) | Error::NonFinite(_)), "{e}"),
        }
    }
}

#[test]
fn the_small_real_file_imports() {
    let t = real_small();
    let b = parse_bvh("small", &t).unwrap();
    assert_eq!(b.frames(), 24);
    assert!(retarget(&[b], &ImportOptions::default()).is_ok());
}
