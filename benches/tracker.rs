//! Tracker cost (issue 4): one 60 Hz tick of 1 to 4 agents with the default configuration,
//! against a baseline measured in the same run — the same tick with 8 solver iterations × 1
//! Gauss–Seidel pass (the previous default; now 3 × 4) — and per-clip mapping of a real CMU pair (realtime factor = clip seconds
//! divided by the reported time).
//!
//! Run: `cargo bench --bench tracker` (reads `../shared/data/cmu`).

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion};
use glam::Quat;
use physiinter::io::{load_bvh_clip, ImportOptions};
use physiinter::skeleton::{joint, NUM_JOINTS};
use physiinter::tracker::{map_clip, BodyModel, PoseOut, Targets, TrackerConfig, World, POSITION_FLOATS, ROTATION_FLOATS};

/// Agents in a row 0.6 m apart facing +Z, swinging arms and knees (contacts between neighbours'
/// hands and with the ground in every tick).
fn targets(model: &BodyModel, n: usize, t: f32, root: &mut [f32], local: &mut [f32]) {
    let h = model.skeleton().rest_root_height;
    for a in 0..n {
        let mut q = [Quat::IDENTITY; NUM_JOINTS];
        let s = t * 2.0 + a as f32;
        q[joint::LEFT_SHOULDER] = Quat::from_rotation_z(-1.2 + 0.4 * s.sin());
        q[joint::RIGHT_SHOULDER] = Quat::from_rotation_z(1.2 - 0.4 * s.cos());
        q[joint::LEFT_KNEE] = Quat::from_rotation_x(0.3 * (1.0 - s.cos()));
        q[joint::RIGHT_KNEE] = Quat::from_rotation_x(0.3 * (1.0 - s.sin()));
        root[3 * a..3 * a + 3].copy_from_slice(&[0.6 * a as f32, h, 0.0]);
        for j in 0..NUM_JOINTS {
            local[a * ROTATION_FLOATS + 4 * j..a * ROTATION_FLOATS + 4 * j + 4].copy_from_slice(&q[j].to_array());
        }
    }
}

fn tick(c: &mut Criterion) {
    let mut group = c.benchmark_group("tracker_tick_60hz");
    for (label, iterations) in [("default", None), ("baseline_8x1_iterations", Some((8, 1)))] {
        let mut cfg = TrackerConfig::default();
        if let Some((it, pgs)) = iterations {
            cfg.solver_iterations = it;
            cfg.solver_pgs_iterations = pgs;
        }
        let model = BodyModel::standard(&cfg).unwrap();
        for n in 1..=4 {
            let mut world = World::new(&model, &cfg, n).unwrap();
            let (mut root, mut local) = (vec![0.0; 3 * n], vec![0.0; ROTATION_FLOATS * n]);
            let (mut pos, mut ol, mut vel) = (vec![0.0; POSITION_FLOATS * n], vec![0.0; ROTATION_FLOATS * n], vec![0.0; 3 * n]);
            let mut t = 0.0f32;
            group.bench_with_input(BenchmarkId::new(label, format!("{n}_agents")), &n, |b, &n| {
                b.iter(|| {
                    t += 1.0 / 60.0;
                    targets(&model, n, t, &mut root, &mut local);
                    let mut out = PoseOut { positions: &mut pos, local: &mut ol, root_velocity: &mut vel };
                    world.step(&Targets::Rotations { root: &root, local: &local }, 1.0 / 60.0, &mut out).unwrap();
                    black_box(&pos);
                })
            });
        }
    }
    group.finish();
}

fn clip(c: &mut Criterion) {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/cmu/");
    let files = [format!("{dir}20_11.bvh"), format!("{dir}21_11.bvh")];
    let Ok(clip) = load_bvh_clip(&files, &ImportOptions::default()) else {
        eprintln!("skipping map_clip bench: {dir} not found");
        return;
    };
    let cfg = TrackerConfig::default();
    let model = BodyModel::standard(&cfg).unwrap();
    let mut group = c.benchmark_group("map_clip");
    group.sample_size(10);
    eprintln!("map_clip: 20_11+21_11 is {:.2} s of motion ({} frames)", clip.duration(), clip.frames());
    group.bench_function("cmu_20_21_11_two_person", |b| b.iter(|| black_box(map_clip(&model, &cfg, &clip).unwrap())));
    group.finish();
}

criterion_group!(benches, tick, clip);
criterion_main!(benches);
