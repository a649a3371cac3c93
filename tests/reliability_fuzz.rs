//! Reliability: the cargo-fuzz targets (`fuzz/bodies/*.rs`) run in the ordinary test build —
//! every checked-in corpus input (`fuzz/corpus/<target>/`, which includes every crash found so
//! far as a regression input), then, for `PHYSIINTER_FUZZ_SECONDS` per target (default 0;
//! `scripts/fuzz.sh --ci` sets 20), random mutations of the corpus (bit flips, interesting
//! bytes and numbers, insertions, deletions, splices) from a fixed seed
//! (`PHYSIINTER_FUZZ_SEED`). This is the bounded CI run: no coverage guidance and no
//! sanitizer (the coverage-guided ASan runs are `scripts/fuzz.sh`, see docs/reliability.md).
//! A failing input is written to `target/fuzz-findings/` and its path printed.

mod common;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use common::Rng;

#[path = "../fuzz/bodies/bvh.rs"]
mod bvh;
#[path = "../fuzz/bodies/c_abi.rs"]
mod c_abi;
#[path = "../fuzz/bodies/interhuman.rs"]
mod interhuman;
#[path = "../fuzz/bodies/manifest.rs"]
mod manifest;

const TOKENS: &[&[u8]] = &[
    b"0", b"-1", b"1e38", b"-1e38", b"nan", b"inf", b"-0", b"99999999999999999999", b"4294967296",
    b"1000000000000", b"0.0000001", b"{", b"}", b"\n", b" ", b"JOINT", b"End Site", b"CHANNELS 3",
    b"OFFSET", b"Frames:", b"Frame Time:", b"MOTION", b"(", b")", b",", b"'shape':", b"'<f8'",
    b"\"max_frames\":", b"null", b"[]", b"\xff\xfe", b"\xc3", b"|||",
];

fn mutate(rng: &mut Rng, corpus: &[Vec<u8>], out: &mut Vec<u8>) {
    out.clear();
    out.extend_from_slice(&corpus[rng.below(corpus.len())]);
    for _ in 0..1 + rng.below(8) {
        let len = out.len();
        match rng.below(7) {
            0 if len > 0 => {
                let i = rng.below(len);
                out[i] ^= 1 << rng.below(8);
            }
            1 if len > 0 => {
                let i = rng.below(len);
                out[i] = [0u8, 0xff, 0x7f, 0x80, b'9', b'-', b'.', b'e'][rng.below(8)];
            }
            2 => {
                let i = rng.below(len + 1);
                let t = TOKENS[rng.below(TOKENS.len())];
                out.splice(i..i, t.iter().copied());
            }
            3 if len > 1 => {
                let i = rng.below(len);
                let n = rng.below((len - i).min(64)) + 1;
                out.drain(i..i + n);
            }
            4 if len > 1 => {
                let i = rng.below(len);
                let n = rng.below((len - i).min(256)) + 1;
                let chunk = out[i..i + n].to_vec();
                let j = rng.below(len + 1);
                out.splice(j..j, chunk);
            }
            5 => {
                let other = &corpus[rng.below(corpus.len())];
                if !other.is_empty() {
                    let i = rng.below(out.len() + 1);
                    let a = rng.below(other.len());
                    let b = a + rng.below(other.len() - a) + 1;
                    out.truncate(i);
                    out.extend_from_slice(&other[a..b]);
                }
            }
            _ => {
                let cut = rng.below(len + 1);
                out.truncate(cut);
            }
        }
    }
    out.truncate(64 * 1024);
}

fn findings_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("target/fuzz-findings")
}

fn run_one(target: &str, run: fn(&[u8]), data: &[u8]) {
    if let Err(e) = std::panic::catch_unwind(|| run(data)) {
        let d = findings_dir();
        std::fs::create_dir_all(&d).unwrap();
        let h = data.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| (h ^ b as u64).wrapping_mul(0x100_0000_01b3));
        let p = d.join(format!("{target}-{h:016x}"));
        std::fs::write(&p, data).unwrap();
        eprintln!("fuzz target {target}: input saved to {} (replay: cargo fuzz run {target} {})", p.display(), p.display());
        std::panic::resume_unwind(e);
    }
}

fn fuzz(target: &str, run: fn(&[u8])) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus").join(target);
    let mut names: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
    names.sort();
    let corpus: Vec<Vec<u8>> = names.iter().map(|p| std::fs::read(p).unwrap()).collect();
    assert!(corpus.len() >= 2, "{}: the corpus is missing", dir.display());
    for (p, data) in names.iter().zip(&corpus) {
        eprintln!("{target}: {}", p.display());
        run_one(target, run, data);
    }
    let secs: f64 = std::env::var("PHYSIINTER_FUZZ_SECONDS").ok().and_then(|v| v.parse().ok()).unwrap_or(0.0);
    let seed: u64 = std::env::var("PHYSIINTER_FUZZ_SEED").ok().and_then(|v| v.parse().ok()).unwrap_or(1);
    let mut rng = Rng(seed ^ target.len() as u64);
    let t0 = Instant::now();
    let mut buf = Vec::new();
    let mut n = 0u64;
    while t0.elapsed() < Duration::from_secs_f64(secs) {
        mutate(&mut rng, &corpus, &mut buf);
        run_one(target, run, &buf);
        n += 1;
    }
    eprintln!("fuzz {target}: {} corpus inputs + {n} mutations in {:.1} s (seed {seed}), no finding", corpus.len(), t0.elapsed().as_secs_f64());
}

#[test]
fn fuzz_bvh() {
    fuzz("bvh", bvh::run);
}

#[test]
fn fuzz_manifest() {
    fuzz("manifest", manifest::run);
}

#[test]
fn fuzz_interhuman() {
    fuzz("interhuman", interhuman::run);
}

#[test]
fn fuzz_c_abi() {
    fuzz("c_abi", c_abi::run);
}
