//! Reliability: bounded soak. Many generate calls with the resident set size flat (a leak of
//! one clip per call would show as megabytes). The long run is `scripts/soak.sh` (more calls via
//! `PHYSIINTER_SOAK_CALLS`, 20000 there); CI runs 1000 (about 10 s).

mod common;
mod reliability_common;

use reliability_common::*;

fn calls() -> usize {
    std::env::var("PHYSIINTER_SOAK_CALLS").ok().and_then(|v| v.parse().ok()).unwrap_or(1000)
}

#[test]
fn generate_calls_keep_rss_flat() {
    let g = generator();
    let n = calls();
    let warmup = 30.min(n / 4).max(1);
    let mut rss = Vec::new();
    let mut first: Option<Vec<f32>> = None;
    for i in 0..n {
        // Four prompts (the text cache holds them all) and rotating seeds.
        let r = req(["two people wave", "two people spar", "a hug", "a push"][i % 4], 16 + 4 * (i % 4), i as u64 % 8, 2);
        let (clip, rep) = g.generate(&r, |_| true).unwrap();
        assert!(clip.data().iter().all(|v| v.is_finite()), "call {i}: non-finite output");
        assert_eq!(rep.frames, 16 + 4 * (i % 4));
        if i % 32 == 0 {
            // Same request every 32 calls (i % 4 == 0, i % 8 == 0): same clip.
            let d = clip.data().to_vec();
            match &first {
                None => first = Some(d),
                Some(f) => assert!(*f == d, "call {i}: the same request gave another clip"),
            }
        }
        if i + 1 == warmup || (i + 1) % (n / 10).max(1) == 0 || i + 1 == n {
            rss.push((i + 1, rss_kib()));
        }
    }
    let base = rss[0].1;
    let end = rss.last().unwrap().1;
    eprintln!("generate soak: {n} calls, RSS after warm-up {base} KiB, at end {end} KiB, samples {rss:?}");
    // A leak of one 16-frame clip per call would be ~34 KiB × calls; allow allocator noise.
    let allowed = 16 * 1024 + 4 * n as u64;
    assert!(end <= base + allowed, "RSS grew from {base} to {end} KiB over {n} calls");
}
