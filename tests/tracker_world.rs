//! Per-tick tracker tests on synthetic poses: standing, tracking, bad input, teleport recovery,
//! determinism and state rollback.

mod common;

use common::Bufs;
use glam::{Quat, Vec3};
use physiinter::skeleton::{joint, NUM_JOINTS};
use physiinter::tracker::{AgentPose, BodyModel, PoseOut, Targets, TrackerConfig, World, POSITION_FLOATS};

fn setup(_n: usize) -> (BodyModel, TrackerConfig) {
    let cfg = TrackerConfig::default();
    (BodyModel::standard(&cfg).unwrap(), cfg)
}

#[test]
fn rest_pose_stands_still_on_the_ground() {
    let (model, cfg) = setup(1);
    let mut w = World::new(&model, &cfg, 1).unwrap();
    let mut b = Bufs::new(1);
    let h = model.skeleton().rest_root_height;
    let q = [Quat::IDENTITY; NUM_JOINTS];
    b.set(0, Vec3::new(0.0, h, 0.0), &q);
    for _ in 0..300 {
        b.step(&mut w, 1.0 / 60.0).unwrap();
    }
    let s = w.status(0).unwrap();
    assert!(s.mean_error_m < 0.03, "standing error {} m", s.mean_error_m);
    assert_eq!(s.failures, 0);
    let foot = b.joint(0, joint::LEFT_FOOT);
    assert!((foot.y - 0.02).abs() < 0.02, "foot at {foot}");
}


fn bent_pose(t: f32) -> [Quat; NUM_JOINTS] {
    let mut q = [Quat::IDENTITY; NUM_JOINTS];
    q[joint::LEFT_SHOULDER] = Quat::from_rotation_z(-1.0 + 0.4 * t.sin());
    q[joint::RIGHT_SHOULDER] = Quat::from_rotation_z(1.0 - 0.4 * t.cos());
    q[joint::LEFT_ELBOW] = Quat::from_rotation_y(-0.5);
    q
}

#[test]
fn tracks_moving_arms_and_is_deterministic() {
    let (model, cfg) = setup(2);
    let run = || {
        let mut w = World::new(&model, &cfg, 2).unwrap();
        let mut b = Bufs::new(2);
        let h = model.skeleton().rest_root_height;
        let mut errs = 0.0;
        for tick in 0..240 {
            let q = bent_pose(tick as f32 / 30.0);
            b.set(0, Vec3::new(0.0, h, 0.0), &q);
            b.set(1, Vec3::new(1.5, h, 0.0), &q);
            b.step(&mut w, 1.0 / 60.0).unwrap();
            if tick >= 60 {
                errs += w.status(0).unwrap().mean_error_m;
            }
        }
        (errs / 180.0, b.pos.clone(), b.out_local.clone())
    };
    let (e1, p1, l1) = run();
    let (_, p2, l2) = run();
    assert!(e1 < 0.04, "mean tracking error {e1} m");
    assert_eq!(p1, p2, "equal inputs must give equal outputs");
    assert_eq!(l1, l2);
}

#[test]
fn bad_input_is_rejected_and_leaves_the_world_unchanged() {
    let (model, cfg) = setup(1);
    let mut w = World::new(&model, &cfg, 1).unwrap();
    let mut b = Bufs::new(1);
    let h = model.skeleton().rest_root_height;
    b.set(0, Vec3::new(0.0, h, 0.0), &bent_pose(0.0));
    for _ in 0..10 {
        b.step(&mut w, 1.0 / 60.0).unwrap();
    }
    let mut before = vec![0.0; w.state_len()];
    w.get_state(&mut before).unwrap();
    let out_before = b.pos.clone();
    let good_root = b.root.clone();
    let good_local = b.local.clone();
    let mut cases: Vec<(&str, Box<dyn Fn(&mut Bufs)>, f32)> = vec![
        ("nan root", Box::new(|b: &mut Bufs| b.root[1] = f32::NAN), 1.0 / 60.0),
        ("inf rotation", Box::new(|b: &mut Bufs| b.local[5] = f32::INFINITY), 1.0 / 60.0),
        ("zero quaternion", Box::new(|b: &mut Bufs| b.local[8..12].fill(0.0)), 1.0 / 60.0),
        ("far root", Box::new(|b: &mut Bufs| b.root[0] = 1e9), 1.0 / 60.0),
        ("zero dt", Box::new(|_b: &mut Bufs| {}), 0.0),
        ("negative dt", Box::new(|_b: &mut Bufs| {}), -0.01),
        ("nan dt", Box::new(|_b: &mut Bufs| {}), f32::NAN),
        ("huge dt", Box::new(|_b: &mut Bufs| {}), 100.0),
    ];
    for (name, f, dt) in cases.drain(..) {
        b.root.copy_from_slice(&good_root);
        b.local.copy_from_slice(&good_local);
        f(&mut b);
        let e = b.step(&mut w, dt);
        assert!(e.is_err(), "{name} accepted");
        let mut now = vec![0.0; w.state_len()];
        w.get_state(&mut now).unwrap();
        assert_eq!(now, before, "{name} changed the world");
        assert_eq!(b.pos, out_before, "{name} wrote the output");
    }
    // Wrong buffer lengths.
    let short = vec![0.0f32; 5];
    let t = Targets::Rotations { root: &short, local: &good_local };
    let mut out = PoseOut { positions: &mut b.pos, local: &mut b.out_local, root_velocity: &mut b.vel };
    assert!(w.step(&t, 1.0 / 60.0, &mut out).is_err());
    let t = Targets::Positions { joints: &short };
    assert!(w.step(&t, 1.0 / 60.0, &mut out).is_err());
    let t = Targets::Rotations { root: &good_root, local: &good_local };
    let mut small = vec![0.0f32; 3];
    let mut out2 = PoseOut { positions: &mut small, local: &mut b.out_local, root_velocity: &mut b.vel };
    assert!(w.step(&t, 1.0 / 60.0, &mut out2).is_err());
    // Agent out of range, bad state.
    assert!(w.reset(1, &AgentPose::standing(&model)).is_err());
    assert!(w.status(3).is_err());
    assert!(w.set_state(&short).is_err());
    let mut bad = before.clone();
    bad[2] = f32::NAN;
    assert!(w.set_state(&bad).is_err());
    let mut now = vec![0.0; w.state_len()];
    w.get_state(&mut now).unwrap();
    assert_eq!(now, before, "rejected calls changed the world");
    assert!(World::new(&model, &cfg, 0).is_err());
    assert!(World::new(&model, &cfg, 17).is_err());
    let mut bad_cfg = cfg.clone();
    bad_cfg.root_max_up = 1.5;
    assert!(World::new(&model, &bad_cfg, 1).is_err(), "an assist able to hold the body up must be refused");
}

#[test]
fn teleport_target_recovers_without_exploding() {
    let (model, cfg) = setup(1);
    let mut w = World::new(&model, &cfg, 1).unwrap();
    let mut b = Bufs::new(1);
    let h = model.skeleton().rest_root_height;
    let q = bent_pose(0.0);
    b.set(0, Vec3::new(0.0, h, 0.0), &q);
    for _ in 0..60 {
        b.step(&mut w, 1.0 / 60.0).unwrap();
    }
    b.set(0, Vec3::new(10.0, h, 0.0), &q);
    for _ in 0..60 {
        b.step(&mut w, 1.0 / 60.0).unwrap();
    }
    let s = w.status(0).unwrap();
    assert!(s.failures >= 1, "a 10 m jump must be detected as a failure");
    assert!(s.mean_error_m < 0.05, "recovered error {}", s.mean_error_m);
    assert!(b.pos.iter().all(|v| v.is_finite()));
    let pelvis = b.joint(0, 0);
    assert!((pelvis.x - 10.0).abs() < 0.1 && pelvis.y > 0.5, "pelvis at {pelvis}");
    assert!(b.vel.iter().all(|v| v.abs() < 5.0), "velocities exploded: {:?}", b.vel);
}

#[test]
fn assist_cannot_hold_a_body_in_the_air() {
    let (model, cfg) = setup(1);
    let mut w = World::new(&model, &cfg, 1).unwrap();
    let mut b = Bufs::new(1);
    let h = model.skeleton().rest_root_height;
    // Target floats 0.3 m above the ground: gravity must win.
    b.set(0, Vec3::new(0.0, h + 0.3, 0.0), &[Quat::IDENTITY; NUM_JOINTS]);
    for _ in 0..180 {
        b.step(&mut w, 1.0 / 60.0).unwrap();
    }
    let foot = b.joint(0, joint::LEFT_FOOT).y.min(b.joint(0, joint::RIGHT_FOOT).y);
    assert!(foot < 0.04, "feet held {foot} m up");
    let s = w.status(0).unwrap();
    assert!(s.assist_up_fraction < 1.0);
}

/// An agent with no part on the ground gets no upward assist (`root_max_up_airborne` = 0): it
/// falls at full gravity even while its target stays where it started; with the old behaviour
/// (the full `root_max_up` = 0.7 in the air) it would sink at 0.3 g.
#[test]
fn an_airborne_body_falls_at_full_gravity() {
    let h = BodyModel::standard(&TrackerConfig::default()).unwrap().skeleton().rest_root_height;
    let start = Vec3::new(0.0, h + 0.6, 0.0);
    let drop_after = |airborne: f32| -> (f32, f32) {
        let cfg = TrackerConfig { root_max_up_airborne: airborne, ..TrackerConfig::default() };
        let model = BodyModel::standard(&cfg).unwrap();
        let mut w = World::new(&model, &cfg, 1).unwrap();
        let pose = AgentPose { root: start, local: [Quat::IDENTITY; NUM_JOINTS], root_velocity: Vec3::ZERO };
        w.reset(0, &pose).unwrap();
        let mut b = Bufs::new(1);
        b.set(0, start, &[Quat::IDENTITY; NUM_JOINTS]);
        let mut up = 0.0f32;
        for _ in 0..12 {
            b.step(&mut w, 1.0 / 60.0).unwrap();
            up = up.max(w.status(0).unwrap().assist_up_fraction);
        }
        (start.y - b.joint(0, joint::PELVIS).y, up)
    };
    let free_fall = 0.5 * 9.81 * 0.2f32 * 0.2;
    let (fell, up) = drop_after(0.0);
    assert!(fell > 0.85 * free_fall && fell < 1.1 * free_fall, "fell {fell} m in 0.2 s; free fall is {free_fall} m");
    assert_eq!(up, 0.0, "upward assist in the air");
    let (held, up) = drop_after(0.7);
    assert!(held < 0.5 * free_fall, "with 0.7 of body weight in the air the body sinks slowly ({held} m)");
    assert!(up > 0.5);
}

#[test]
fn position_targets_track_like_rotation_targets() {
    let (model, cfg) = setup(1);
    let mut w = World::new(&model, &cfg, 1).unwrap();
    let mut b = Bufs::new(1);
    let h = model.skeleton().rest_root_height;
    let mut joints = vec![0.0f32; POSITION_FLOATS];
    let mut err = 0.0;
    for tick in 0..180 {
        let q = bent_pose(tick as f32 / 30.0);
        let mut p = [Vec3::ZERO; NUM_JOINTS];
        physiinter::motion::kinematics::forward(model.skeleton(), Vec3::new(0.0, h, 0.0), &q, &mut p, None);
        for j in 0..NUM_JOINTS {
            joints[3 * j..3 * j + 3].copy_from_slice(&p[j].to_array());
        }
        let t = Targets::Positions { joints: &joints };
        let mut out = PoseOut { positions: &mut b.pos, local: &mut b.out_local, root_velocity: &mut b.vel };
        w.step(&t, 1.0 / 60.0, &mut out).unwrap();
        if tick >= 60 {
            err += w.status(0).unwrap().mean_error_m;
        }
    }
    assert!(err / 120.0 < 0.04, "position-target tracking error {} m", err / 120.0);
}

#[test]
fn state_rollback_replays_the_same_motion() {
    let (model, cfg) = setup(1);
    let mut w = World::new(&model, &cfg, 1).unwrap();
    let mut b = Bufs::new(1);
    let h = model.skeleton().rest_root_height;
    for tick in 0..30 {
        b.set(0, Vec3::new(0.0, h, 0.0), &bent_pose(tick as f32 / 30.0));
        b.step(&mut w, 1.0 / 60.0).unwrap();
    }
    let mut snap = vec![0.0; w.state_len()];
    w.get_state(&mut snap).unwrap();
    let play = |w: &mut World, b: &mut Bufs| {
        for tick in 30..60 {
            b.set(0, Vec3::new(0.0, h, 0.0), &bent_pose(tick as f32 / 30.0));
            b.step(w, 1.0 / 60.0).unwrap();
        }
        b.pos.clone()
    };
    let first = play(&mut w, &mut b);
    w.set_state(&snap).unwrap();
    let second = play(&mut w, &mut b);
    let max = first.iter().zip(&second).map(|(a, c)| (a - c).abs()).fold(0.0f32, f32::max);
    // The solver's warm-start caches are not part of the state, so replay is close, not bitwise
    // (0.2 mm after 30 ticks here). Controller state that lived only in rapier's contact graph
    // would show as centimetres (1.9 cm when the ground-contact flag was not in the snapshot).
    assert!(max < 0.002, "replay differs by {max} m");
}
