//! Metrics throughput (issue 3): all metrics of a 10 s two-person clip at 30 fps, against
//! baselines measured in the same run — the same clip with interpenetration by naive all-pairs
//! lens volumes, and with interpenetration skipped — plus the interpenetration part alone
//! (culled vs all pairs), FID* of two sets and a filmstrip render.
//!
//! Run: `cargo bench --bench metrics`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use glam::{Quat, Vec3};
use physiinter::metrics::{
    self, compute_series_with, lens, Bodies, ClipMetrics, InterpenetrationMode, MetricsOptions,
};
use physiinter::motion::RotationTrack;
use physiinter::skeleton::{Skeleton, NUM_BODY_JOINTS};
use physiinter::Clip;

/// Two persons 0.44 m apart, facing each other, swinging arms and legs for `frames` frames —
/// their bodies' boxes overlap in every frame, so the cull has to work per sphere.
fn pair_clip(frames: usize, phase: f32) -> Clip {
    let sk = Skeleton::standard();
    let tracks: Vec<RotationTrack> = (0..2)
        .map(|p| {
            let mut t = RotationTrack::default();
            for f in 0..frames {
                let s = f as f32 / 30.0 + phase;
                let side = if p == 0 { -0.22 } else { 0.22 };
                t.root.push(Vec3::new(side + 0.05 * (s * 2.0).sin(), 0.88 + 0.02 * (s * 4.0).sin(), 0.1 * s.sin()));
                for j in 0..NUM_BODY_JOINTS {
                    let a = (s * 2.5 + j as f32 * 0.9 + p as f32).sin() * 0.6;
                    t.local.push(if j == 0 {
                        Quat::from_rotation_y(if p == 0 { 1.57 } else { -1.57 } + 0.2 * s.sin())
                    } else {
                        Quat::from_euler(glam::EulerRot::XYZ, a, 0.3 * a, 0.5 * a)
                    });
                }
            }
            t
        })
        .collect();
    Clip::from_rotations(&sk, 30.0, &tracks).unwrap()
}

fn bench(c: &mut Criterion) {
    let clip = pair_clip(300, 0.0);
    let culled = ClipMetrics::from_series(&compute_series_with(&clip, &MetricsOptions::default()).unwrap());
    eprintln!(
        "bench clip: 2 persons × 300 frames @ 30 fps, interpenetration {:.1} cm³/frame",
        culled.interpenetration_cm3.unwrap()
    );

    let mut g = c.benchmark_group("metrics_10s_2p_30fps");
    g.bench_function("compute (culled interpenetration)", |b| {
        b.iter(|| metrics::compute(black_box(&clip)).unwrap())
    });
    for (name, mode) in [
        ("baseline: all-pairs interpenetration", InterpenetrationMode::AllPairs),
        ("baseline: interpenetration skipped", InterpenetrationMode::Skip),
    ] {
        let opts = MetricsOptions { interpenetration: mode };
        g.bench_function(name, |b| b.iter(|| compute_series_with(black_box(&clip), &opts).unwrap()));
    }
    g.finish();

    let bodies = Bodies::of_clip(&clip).unwrap();
    let mut g = c.benchmark_group("interpenetration_300_frames");
    g.bench_function("culled", |b| {
        b.iter(|| (0..300).map(|f| bodies.overlap_volume(0, 1, f)).sum::<f32>())
    });
    g.bench_function("all pairs (baseline)", |b| {
        b.iter(|| {
            (0..300)
                .map(|f| lens::interpenetration_volume_naive(bodies.spheres(0, f), bodies.spheres(1, f)))
                .sum::<f32>()
        })
    });
    g.bench_function("FK + sphere bodies", |b| b.iter(|| Bodies::of_clip(black_box(&clip)).unwrap()));
    g.finish();

    let set_a: Vec<Clip> = (0..8).map(|i| pair_clip(150, i as f32)).collect();
    let set_b: Vec<Clip> = (0..8).map(|i| pair_clip(150, 10.0 + i as f32)).collect();
    c.bench_function("fid_star 2×8 clips × 2 persons × 150 frames", |b| {
        b.iter(|| metrics::fid_star(black_box(&set_a), black_box(&set_b)).unwrap())
    });
    let ro = physiinter::render::RenderOptions::default();
    c.bench_function("render filmstrip 6 × 300×380", |b| {
        b.iter(|| physiinter::render::filmstrip(black_box(&clip), &ro).unwrap())
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
