//! Proof that the tracker's per-tick path does not touch the heap: a counting global allocator
//! (this test binary only) watches `World::step` (rotation and position targets, with contacts
//! between agents), state get/set and a failure recovery, for two and for four agents.
//!
//! What it rests on: `World::new` reserves every contact pair the scene can have (rapier and
//! parry are vendored with small patches for this, `third_party/README.md`), joint motor
//! targets change without invalidating the solver's joint layout, and the engine's per-step
//! buffers are kept. The first ticks of a world still size the solver's per-contact buffers
//! (a few hundred allocations in tick 0, none after the first few ticks here), so each test
//! warms up for 100 ticks (contacts between the agents start within them) before it counts.
//! `PI_ALLOC_TRACE=N` prints the backtraces of the first N counted allocations.

mod common;

use glam::{Quat, Vec3};
use physiinter::skeleton::{joint, NUM_JOINTS};
use physiinter::tracker::{BodyModel, PoseOut, Targets, TrackerConfig, World, POSITION_FLOATS, ROTATION_FLOATS};

#[global_allocator]
static GLOBAL: common::Counting = common::Counting;

/// Where agent `a` of `n` stands and which way it faces: two agents 0.5 m apart facing each
/// other; four on the corners of a 0.5 m square, facing its centre.
fn placement(a: usize, n: usize) -> (Vec3, f32) {
    let p = if n <= 2 {
        Vec3::new(0.0, 0.0, 0.5 * a as f32)
    } else {
        Vec3::new(0.5 * (a % 2) as f32, 0.0, 0.5 * (a / 2) as f32)
    };
    let centre = if n <= 2 { Vec3::new(0.0, 0.0, 0.25) } else { Vec3::new(0.25, 0.0, 0.25) };
    let d = centre - p;
    (p, d.x.atan2(d.z))
}

fn targets(t: f32, n: usize, root: &mut [f32], local: &mut [f32], joints: &mut [f32], model: &BodyModel) {
    let h = model.skeleton().rest_root_height;
    for a in 0..n {
        let (at, yaw) = placement(a, n);
        let mut q = [Quat::IDENTITY; NUM_JOINTS];
        // Arms reaching forward into the partner(s), one knee bending.
        q[0] = Quat::from_rotation_y(yaw);
        q[joint::LEFT_SHOULDER] = Quat::from_rotation_y(-1.4 + 0.3 * (t * 3.0).sin());
        q[joint::RIGHT_SHOULDER] = Quat::from_rotation_y(1.4 - 0.3 * (t * 3.0).cos());
        q[joint::LEFT_KNEE] = Quat::from_rotation_x(0.3 * (1.0 - (t * 2.0).cos()));
        let r = at + Vec3::Y * (h - 0.01);
        root[3 * a..3 * a + 3].copy_from_slice(&r.to_array());
        let mut p = [Vec3::ZERO; NUM_JOINTS];
        physiinter::motion::kinematics::forward(model.skeleton(), r, &q, &mut p, None);
        for j in 0..NUM_JOINTS {
            local[a * ROTATION_FLOATS + 4 * j..a * ROTATION_FLOATS + 4 * j + 4].copy_from_slice(&q[j].to_array());
            joints[a * POSITION_FLOATS + 3 * j..a * POSITION_FLOATS + 3 * j + 3].copy_from_slice(&p[j].to_array());
        }
    }
}

/// Runs `ticks` ticks of `n` agents; returns the heap allocations of the ticks from `warmup`
/// on, and whether contacts between agents and a recovery happened.
fn run(n: usize, warmup: usize, ticks: usize) -> usize {
    let cfg = TrackerConfig::default();
    let model = BodyModel::standard(&cfg).unwrap();
    let mut w = World::new(&model, &cfg, n).unwrap();
    let (mut root, mut local, mut joints) = (vec![0.0; 3 * n], vec![0.0; ROTATION_FLOATS * n], vec![0.0; POSITION_FLOATS * n]);
    let (mut pos, mut ol, mut vel) = (vec![0.0; POSITION_FLOATS * n], vec![0.0; ROTATION_FLOATS * n], vec![0.0; 3 * n]);
    let mut state = vec![0.0; w.state_len()];
    let dt = 1.0 / 60.0;
    let teleport = warmup + (ticks - warmup) * 3 / 4;
    if let Some(n) = std::env::var("PI_ALLOC_TRACE").ok().and_then(|v| v.parse().ok()) {
        common::trace_first(n);
    }
    let mut counted_allocs = 0;
    let mut closest = f32::INFINITY;
    for tick in 0..ticks {
        targets(tick as f32 * dt, n, &mut root, &mut local, &mut joints, &model);
        if tick == teleport {
            // A 10 m teleport of agent 0: failure, recovery (must not allocate either).
            root[0] += 10.0;
            for j in 0..NUM_JOINTS {
                joints[3 * j] += 10.0;
            }
        }
        let mut out = PoseOut { positions: &mut pos, local: &mut ol, root_velocity: &mut vel };
        let mut tick_body = || {
            if tick % 2 == 0 {
                w.step(&Targets::Rotations { root: &root, local: &local }, dt, &mut out).unwrap();
            } else {
                w.step(&Targets::Positions { joints: &joints }, dt, &mut out).unwrap();
            }
            if tick % 50 == 0 {
                w.get_state(&mut state).unwrap();
                w.set_state(&state).unwrap();
            }
        };
        if tick >= warmup {
            counted_allocs += common::counted(tick_body).1;
        } else {
            tick_body();
        }
        // The hands of agent 0 against the other agents' joints: are they really in contact?
        for hand in [joint::LEFT_WRIST, joint::RIGHT_WRIST] {
            let p = Vec3::from_slice(&pos[3 * hand..3 * hand + 3]);
            for b in 1..n {
                for j in 0..NUM_JOINTS {
                    let q = Vec3::from_slice(&pos[b * POSITION_FLOATS + 3 * j..b * POSITION_FLOATS + 3 * j + 3]);
                    closest = closest.min(p.distance(q));
                }
            }
        }
    }
    assert!(w.status(0).unwrap().failures >= 1, "the teleport should have triggered a recovery");
    assert!(closest < 0.15, "agent 0's hands never came near another agent (closest {closest} m)");
    counted_allocs
}

// One test (the allocator counts every thread, so two tests running at once would count each
// other's allocations). Release builds only: rapier's debug assertions allocate (validation
// code); scripts/test.sh runs it with `--release`.
#[test]
#[cfg_attr(debug_assertions, ignore = "rapier's debug assertions allocate: run with --release")]
fn two_and_four_agents_tick_without_heap_allocation() {
    let allocs = run(2, 100, 600);
    assert_eq!(allocs, 0, "{allocs} heap allocations in 500 ticks of two agents");
    let allocs = run(4, 100, 400);
    assert_eq!(allocs, 0, "{allocs} heap allocations in 300 ticks of four agents");
}
