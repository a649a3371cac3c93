//! Core benchmarks: BVH parsing (MB/s) on a real CMU file, retargeting (source frames/s), and
//! forward / inverse kinematics on the standard skeleton (frames/s).
//!
//! Run: `cargo bench --bench core` (short run: append `-- --measurement-time 2 --warm-up-time 1`).

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use glam::{Quat, Vec3};
use physiinter::io::{parse_bvh, retarget, ImportOptions};
use physiinter::motion::kinematics::{forward, inverse_frame, inverse_sequence};
use physiinter::skeleton::{Skeleton, NUM_BODY_JOINTS, NUM_JOINTS};

fn cmu(name: &str) -> String {
    let path = format!("{}/../shared/data/cmu/{name}.bvh", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn bench_bvh(c: &mut Criterion) {
    let text = cmu("131_02");
    let mut g = c.benchmark_group("bvh");
    g.throughput(Throughput::Bytes(text.len() as u64));
    g.bench_function("parse_131_02", |b| b.iter(|| parse_bvh("131_02", black_box(&text)).unwrap()));
    let bvh = parse_bvh("131_02", &text).unwrap();
    g.throughput(Throughput::Elements(bvh.frames() as u64));
    g.bench_function("retarget_131_02_source_frames", |b| {
        b.iter(|| retarget(std::slice::from_ref(black_box(&bvh)), &ImportOptions::default()).unwrap())
    });
    let pair = [parse_bvh("20_11", &cmu("20_11")).unwrap(), parse_bvh("21_11", &cmu("21_11")).unwrap()];
    g.throughput(Throughput::Elements((pair[0].frames() + pair[1].frames()) as u64));
    g.bench_function("retarget_pair_20_11_source_frames", |b| {
        b.iter(|| retarget(black_box(&pair), &ImportOptions::default()).unwrap())
    });
    g.finish();
}

fn bench_kinematics(c: &mut Criterion) {
    let sk = Skeleton::standard();
    // A real motion: the retargeted 131_02 clip, as poses for FK and positions for IK.
    let bvh = parse_bvh("131_02", &cmu("131_02")).unwrap();
    let opts = ImportOptions { target_fps: None, ..ImportOptions::default() };
    let clip = retarget(&[bvh], &opts).unwrap();
    let frames = clip.frames();
    let poses: Vec<(Vec3, [Quat; NUM_BODY_JOINTS])> =
        (0..frames).map(|f| (clip.root(0, f), clip.local_rotations(0, f))).collect();
    let positions: Vec<Vec<Vec3>> = (0..frames).map(|f| clip.fk_positions(&sk, 0, f).to_vec()).collect();

    let mut g = c.benchmark_group("kinematics");
    g.throughput(Throughput::Elements(frames as u64));
    g.bench_function("fk_frames", |b| {
        let mut out = [Vec3::ZERO; NUM_JOINTS];
        b.iter(|| {
            for (root, q) in &poses {
                forward(&sk, *root, q, &mut out, None);
                black_box(&out);
            }
        })
    });
    g.bench_function("ik_frames_sequence", |b| {
        let refs: Vec<&[Vec3]> = positions.iter().map(|p| p.as_slice()).collect();
        b.iter(|| black_box(inverse_sequence(&sk, black_box(&refs), NUM_BODY_JOINTS)))
    });
    g.bench_function("ik_frames_independent", |b| {
        b.iter(|| {
            for p in &positions {
                black_box(inverse_frame(&sk, p, NUM_BODY_JOINTS, None));
            }
        })
    });
    g.finish();
}

criterion_group!(benches, bench_bvh, bench_kinematics);
criterion_main!(benches);
