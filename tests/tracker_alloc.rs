//! Proof that the tracker's per-tick path does not touch the heap: a counting global allocator
//! (this test binary only) watches `World::step` (rotation and position targets, with contacts
//! between agents), state get/set and a failure recovery, for two and for four agents.
//!
//! Counting starts with the first tick after `World::new`: all memory is allocated at creation.
//! What that rests on: `World::new` reserves every contact pair the scene can have and room for
//! the agents' islands to merge, and simulates a few ticks that it then undoes, so the solver
//! sizes its buffers; joint motor targets change without invalidating the solver's joint
//! layout; the engine's per-step buffers are kept (rapier and parry are vendored with small
//! patches for this, `third_party/README.md`).
//! `PI_ALLOC_TRACE=N` prints the backtraces of the first N counted allocations,
//! `PI_ALLOC_PER_TICK=1` the ticks that allocated.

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

/// Runs the first `ticks` ticks of a new world of `n` agents; returns their heap allocations.
/// Asserts that agent 0's hands met another agent and that a recovery happened.
fn run(n: usize, ticks: usize) -> usize {
    let cfg = TrackerConfig::default();
    let model = BodyModel::standard(&cfg).unwrap();
    let mut w = World::new(&model, &cfg, n).unwrap();
    let (mut root, mut local, mut joints) = (vec![0.0; 3 * n], vec![0.0; ROTATION_FLOATS * n], vec![0.0; POSITION_FLOATS * n]);
    let (mut pos, mut ol, mut vel) = (vec![0.0; POSITION_FLOATS * n], vec![0.0; ROTATION_FLOATS * n], vec![0.0; 3 * n]);
    let mut state = vec![0.0; w.state_len()];
    let dt = 1.0 / 60.0;
    let teleport = ticks * 3 / 4;
    if let Some(n) = std::env::var("PI_ALLOC_TRACE").ok().and_then(|v| v.parse().ok()) {
        common::trace_first(n);
    }
    let mut counted_allocs = 0;
    let mut per = Vec::new();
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
        let tick_body = || {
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
        let a = common::counted(tick_body).1;
        if a > 0 {
            per.push((tick, a));
        }
        counted_allocs += a;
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
    if std::env::var_os("PI_ALLOC_PER_TICK").is_some() {
        eprintln!("{n} agents, ticks that allocated (tick, allocations): {per:?}");
    }
    counted_allocs
}

// One test (the allocator counts every thread, so two tests running at once would count each
// other's allocations). Release builds only: rapier's debug assertions allocate (validation
// code); scripts/test.sh runs it with `--release`. The agents are created 2 m apart and their
// first targets put them 0.5 m apart, so the first ticks also pull them together: contacts
// between them start (and their islands merge) inside the count.
#[test]
#[cfg_attr(debug_assertions, ignore = "rapier's debug assertions allocate: run with --release")]
fn two_and_four_agents_tick_without_heap_allocation() {
    let allocs = run(2, 600);
    assert_eq!(allocs, 0, "{allocs} heap allocations in the first 600 ticks of two agents");
    let allocs = run(4, 400);
    assert_eq!(allocs, 0, "{allocs} heap allocations in the first 400 ticks of four agents");
}
