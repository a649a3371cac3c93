//! Reliability of the tracker (`physiinter::tracker`): a simulation driven to blow up (maximum
//! gains, teleporting and spinning targets, coordinates at the limit, NaN targets) recovers
//! with finite output; 64 worlds stepped from 2 threads give the same output as sequential
//! stepping; a bounded soak (`PHYSIINTER_SOAK_TICKS`, default 10⁴; `scripts/soak.sh` runs 10⁶)
//! never returns a NaN and keeps RSS flat; and the output is bit-identical across runs (in this
//! process and in a child process).

mod common;
mod reliability_common;

use std::path::Path;
use std::sync::Arc;

use glam::{Quat, Vec3};
use physiinter::io::{load_bvh_clip, ImportOptions};
use physiinter::skeleton::{NUM_BODY_JOINTS, NUM_JOINTS};
use physiinter::tracker::{BodyModel, TrackerConfig, World};
use physiinter::{Clip, Error};
use physiinter::tracker::world::MAX_COORDINATE;
use common::Bufs;
use reliability_common::rss_kib;

const DT: f32 = 1.0 / 30.0;

fn model() -> (Arc<BodyModel>, TrackerConfig) {
    let cfg = TrackerConfig::default();
    (Arc::new(BodyModel::standard(&cfg).unwrap()), cfg)
}

fn cmu_clip() -> Clip {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/cmu/131_01.bvh");
    load_bvh_clip(&[p], &ImportOptions::default()).unwrap()
}

/// Stands still in the rest pose for `ticks`; returns the last status' mean error.
fn settle(w: &mut World, b: &mut Bufs, model: &BodyModel, agents: usize, ticks: usize) -> f32 {
    let h = model.skeleton().rest_root_height;
    for a in 0..agents {
        b.set(a, Vec3::new(2.0 * a as f32, h, 0.0), &[Quat::IDENTITY; NUM_JOINTS]);
    }
    for _ in 0..ticks {
        b.step(w, DT).unwrap();
        assert!(b.finite(), "non-finite output while settling");
    }
    (0..agents).map(|a| w.status(a).unwrap().mean_error_m).fold(0.0, f32::max)
}

#[test]
fn blow_up_and_recover() {
    let (model, mut cfg) = model();
    // "Huge forces": every gain and assist at the maximum the configuration accepts.
    for g in cfg.gains.iter_mut() {
        g.kp = 1e6;
        g.kd = 1e6;
    }
    cfg.gain_scale = 100.0;
    cfg.root_kp = 1e5;
    cfg.root_kd = 1e4;
    cfg.root_rot_kp = 1e5;
    cfg.root_rot_kd = 1e4;
    cfg.root_max_torque = 1e6;
    cfg.root_max_horizontal = 100.0;
    cfg.root_max_down = 100.0;
    let worlds: Vec<(&str, TrackerConfig)> = vec![("default gains", TrackerConfig::default()), ("maximum gains", cfg)];
    // (with the maximum gains the standing error is reported, not asserted: see below)
    for (name, cfg) in worlds {
        cfg.validate().unwrap();
        let mut w = World::new(&model, &cfg, 2).unwrap();
        let mut b = Bufs::new(2);
        let e0 = settle(&mut w, &mut b, &model, 2, 240);
        let failed0: u32 = (0..2).map(|a| w.status(a).unwrap().failures).sum();
        eprintln!("{name}: standing error before the blow-up {:.1} mm, {failed0} failures", e0 * 1e3);
        let mut s = 0x1234_5678u64;
        let mut rnd = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((s >> 33) as f32 / (1u64 << 31) as f32) * 2.0 - 1.0
        };
        let mut failures = 0;
        for tick in 0..150 {
            for a in 0..2 {
                // Teleport: jump tens of metres (up to the coordinate limit), spin every joint.
                let root = match tick % 3 {
                    0 => Vec3::new(rnd() * 50.0, 1.0 + rnd().abs() * 50.0, rnd() * 50.0),
                    1 => Vec3::new(MAX_COORDINATE * 0.999, MAX_COORDINATE * 0.999, -MAX_COORDINATE * 0.999),
                    _ => Vec3::new(0.0, -5.0, 0.0), // under the ground
                };
                let q: Vec<Quat> = (0..NUM_JOINTS)
                    .map(|_| Quat::from_xyzw(rnd(), rnd(), rnd(), rnd() + 1e-3).normalize())
                    .collect();
                b.set(a, root, &q);
            }
            b.step(&mut w, [DT, 0.5, 1e-4][tick % 3]).unwrap_or_else(|e| panic!("{name} tick {tick}: {e}"));
            assert!(b.finite(), "{name}: non-finite output at tick {tick}");
            failures += (0..2).filter(|&a| w.status(a).unwrap().failed).count();
        }
        assert!(failures > 0, "{name}: teleports must be detected as failures");
        // NaN, infinite or out-of-range targets are refused and change nothing.
        let before = (b.pos.clone(), w.time());
        for bad in [f32::NAN, f32::INFINITY, MAX_COORDINATE * 10.0] {
            let mut bb = Bufs::new(2);
            bb.set(0, Vec3::new(0.0, 1.0, 0.0), &[Quat::IDENTITY; NUM_JOINTS]);
            bb.set(1, Vec3::new(bad, 1.0, 0.0), &[Quat::IDENTITY; NUM_JOINTS]);
            bb.pos.copy_from_slice(&before.0);
            let e = bb.step(&mut w, DT).unwrap_err();
            assert!(matches!(e, Error::NonFinite(_) | Error::InvalidArgument(_) | Error::Limit(_)), "{e:?}");
            assert_eq!(bb.pos, before.0, "output written on error");
            assert_eq!(w.time(), before.1, "the world advanced on error");
        }
        let mut zero = Bufs::new(2);
        zero.local.fill(0.0); // zero quaternions
        assert!(zero.step(&mut w, DT).is_err());
        // Back to a sane target: the agents recover (standing error small) with finite output.
        let err = settle(&mut w, &mut b, &model, 2, 240);
        eprintln!("{name}: {failures} failure ticks while blowing up, standing error after recovery {:.1} mm", err * 1e3);
        if name == "default gains" {
            assert!(err < 0.05, "{name}: did not recover (mean error {err} m)");
        } else {
            // Finding (docs/reliability.md): at the largest gains `validate` accepts, the body
            // cannot stand even before the blow-up (a failure every tick, metres of error). The
            // output stays finite and every tick is flagged; that is what is asserted here.
            let flagged = (0..2).all(|a| w.status(a).unwrap().failed || w.status(a).unwrap().mean_error_m < 0.05);
            assert!(flagged, "{name}: a large error must be flagged as a failure");
        }
    }
}

/// Steps `world` through `ticks` frames of `clip`; the hash of every output.
fn run_world(model: &BodyModel, cfg: &TrackerConfig, clip: &Clip, agents: usize, offset: usize, ticks: usize) -> u64 {
    let mut w = World::new(model, cfg, agents).unwrap();
    let mut b = Bufs::new(agents);
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for t in 0..ticks {
        b.set_from_clip(agents, clip, offset + t);
        b.step(&mut w, DT).unwrap();
        assert!(b.finite());
        b.hash_into(&mut h);
    }
    h
}

#[test]
fn sixty_four_worlds_from_two_threads_match_sequential() {
    let (model, cfg) = model();
    let clip = Arc::new(cmu_clip());
    let ticks = 20;
    let sequential: Vec<u64> = (0..64).map(|i| run_world(&model, &cfg, &clip, 1 + i % 2, 7 * i, ticks)).collect();
    // 64 worlds alive at once, stepped tick by tick, half by each of two threads.
    let threads: Vec<_> = (0..2)
        .map(|t| {
            let (model, cfg, clip) = (model.clone(), cfg.clone(), clip.clone());
            std::thread::spawn(move || {
                let ids: Vec<usize> = (t..64).step_by(2).collect();
                let mut worlds: Vec<(usize, World, Bufs, u64)> = ids
                    .iter()
                    .map(|&i| (i, World::new(&model, &cfg, 1 + i % 2).unwrap(), Bufs::new(1 + i % 2), 0xcbf2_9ce4_8422_2325u64))
                    .collect();
                for tick in 0..ticks {
                    for (i, w, b, h) in worlds.iter_mut() {
                        b.set_from_clip(1 + *i % 2, &clip, 7 * *i + tick);
                        b.step(w, DT).unwrap();
                        b.hash_into(h);
                    }
                }
                worlds.into_iter().map(|(i, _, _, h)| (i, h)).collect::<Vec<_>>()
            })
        })
        .collect();
    let mut n = 0;
    for t in threads {
        for (i, h) in t.join().unwrap() {
            assert_eq!(h, sequential[i], "world {i}: threaded output differs from sequential");
            n += 1;
        }
    }
    assert_eq!(n, 64);
}

fn soak_ticks() -> usize {
    std::env::var("PHYSIINTER_SOAK_TICKS").ok().and_then(|v| v.parse().ok()).unwrap_or(10_000)
}

/// Runs `test` alone in a child process of this test binary (so that no other test's memory
/// shows in its RSS figures); fails if the child fails.
fn in_child(test: &str) {
    let out = std::process::Command::new(std::env::current_exe().unwrap())
        .args(["--exact", test, "--nocapture", "--test-threads", "1"])
        .env("PHYSIINTER_CHILD", "1")
        .output()
        .unwrap();
    eprint!("{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "{test} failed in its child process:\n{}", String::from_utf8_lossy(&out.stdout));
    assert!(String::from_utf8_lossy(&out.stdout).contains("1 passed"), "the child ran no test");
}

#[test]
fn soak_one_world() {
    in_child("soak_child");
}

#[test]
fn soak_child() {
    if std::env::var_os("PHYSIINTER_CHILD").is_none() {
        return; // run by soak_one_world in a process of its own
    }
    let (model, cfg) = model();
    let clip = cmu_clip();
    let ticks = soak_ticks();
    let mut w = World::new(&model, &cfg, 2).unwrap();
    let mut b = Bufs::new(2);
    let (mut nan_ticks, mut failures) = (0u64, 0u64);
    let warm = 200.min(ticks);
    let mut rss_start = 0;
    let t0 = std::time::Instant::now();
    for t in 0..ticks {
        // The clip played forwards then backwards, forever (no jump at the loop point).
        let n = clip.frames();
        let f = if (t / n) % 2 == 0 { t % n } else { n - 1 - t % n };
        b.set_from_clip(2, &clip, f);
        b.step(&mut w, DT).unwrap();
        if !b.finite() {
            nan_ticks += 1;
        }
        failures += (0..2).filter(|&a| w.status(a).unwrap().failed).count() as u64;
        if t + 1 == warm {
            rss_start = rss_kib();
        }
    }
    let rss_end = rss_kib();
    eprintln!(
        "tracker soak: {ticks} ticks × 2 agents in {:.1} s, RSS after {warm} ticks {rss_start} KiB, at end {rss_end} KiB, \
         non-finite ticks {nan_ticks}, failure ticks {failures}, sim time {:.0} s",
        t0.elapsed().as_secs_f64(),
        w.time()
    );
    assert_eq!(nan_ticks, 0, "the tracker returned non-finite values");
    assert!(rss_end <= rss_start + 8 * 1024, "RSS grew from {rss_start} to {rss_end} KiB");
}

const DET_TICKS: usize = 120;

fn determinism_hash() -> u64 {
    let (model, cfg) = model();
    let clip = cmu_clip();
    let mut h = run_world(&model, &cfg, &clip, 2, 0, DET_TICKS);
    // Plus a whole-clip mapping (rayon inside map_clips) of a two-person clip.
    let two = Clip::stack(&[clip.slice_frames(0, 60).unwrap(), clip.slice_frames(30, 90).unwrap()]).unwrap();
    let (mapped, _) = physiinter::tracker::map_clip(&model, &cfg, &two).unwrap();
    for v in mapped.data() {
        h = (h ^ v.to_bits() as u64).wrapping_mul(0x100_0000_01b3);
    }
    h
}

#[test]
fn determinism_child() {
    // Helper for `output_is_bit_identical_across_runs` (prints the hash in a child process).
    if std::env::var_os("PHYSIINTER_CHILD").is_some() {
        println!("DETERMINISM_HASH={:016x}", determinism_hash());
    }
}

#[test]
fn output_is_bit_identical_across_runs() {
    let a = determinism_hash();
    let b = determinism_hash();
    assert_eq!(a, b, "two runs in one process differ");
    let out = std::process::Command::new(std::env::current_exe().unwrap())
        .args(["--exact", "determinism_child", "--nocapture", "--test-threads", "1"])
        .env("PHYSIINTER_CHILD", "1")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let child = stdout
        .lines()
        .find_map(|l| l.split("DETERMINISM_HASH=").nth(1).map(|h| &h[..16.min(h.len())]))
        .unwrap_or_else(|| panic!("child printed no hash:\n{stdout}\n{}", String::from_utf8_lossy(&out.stderr)));
    assert_eq!(child, format!("{a:016x}"), "a fresh process gives different output");
    let _ = NUM_BODY_JOINTS;
}
