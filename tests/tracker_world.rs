//! Per-tick tracker tests on synthetic poses: standing, tracking, bad input, teleport recovery,
//! determinism and state rollback.

use glam::{Quat, Vec3};
use physiinter::skeleton::{joint, NUM_JOINTS};
use physiinter::tracker::{AgentPose, BodyModel, PoseOut, Targets, TrackerConfig, World, POSITION_FLOATS, ROTATION_FLOATS};

struct Bufs {
    root: Vec<f32>,
    local: Vec<f32>,
    pos: Vec<f32>,
    out_local: Vec<f32>,
    vel: Vec<f32>,
}

impl Bufs {
    fn new(n: usize) -> Bufs {
        Bufs {
            root: vec![0.0; 3 * n],
            local: vec![0.0; ROTATION_FLOATS * n],
            pos: vec![0.0; POSITION_FLOATS * n],
            out_local: vec![0.0; ROTATION_FLOATS * n],
            vel: vec![0.0; 3 * n],
        }
    }
    fn set(&mut self, a: usize, root: Vec3, q: &[Quat; NUM_JOINTS]) {
        self.root[3 * a..3 * a + 3].copy_from_slice(&root.to_array());
        for j in 0..NUM_JOINTS {
            self.local[a * ROTATION_FLOATS + 4 * j..a * ROTATION_FLOATS + 4 * j + 4].copy_from_slice(&q[j].to_array());
        }
    }
    fn step(&mut self, w: &mut World, dt: f32) -> physiinter::Result<()> {
        let t = Targets::Rotations { root: &self.root, local: &self.local };
        let mut out = PoseOut { positions: &mut self.pos, local: &mut self.out_local, root_velocity: &mut self.vel };
        w.step(&t, dt, &mut out)
    }
    fn joint(&self, a: usize, j: usize) -> Vec3 {
        Vec3::from_slice(&self.pos[a * POSITION_FLOATS + 3 * j..a * POSITION_FLOATS + 3 * j + 3])
    }
}

fn setup(n: usize) -> (BodyModel, TrackerConfig) {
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
    for tick in 0..300 {
        b.step(&mut w, 1.0 / 60.0).unwrap();
        if tick % 30 == 0 {
            let s = w.status(0).unwrap();
            eprintln!("tick {tick}: err {:.1} mm pelvis {:?} foot {:?} up {:.2}", s.mean_error_m * 1e3, b.joint(0, 0), b.joint(0, joint::LEFT_FOOT), s.assist_up_fraction);
        }
    }
    let s = w.status(0).unwrap();
    assert!(s.mean_error_m < 0.03, "standing error {} m", s.mean_error_m);
    assert_eq!(s.failures, 0);
    let foot = b.joint(0, joint::LEFT_FOOT);
    assert!((foot.y - 0.02).abs() < 0.02, "foot at {foot}");
}

#[test]
fn probe_motor_sign() {
    let (model, mut cfg) = setup(1);
    cfg.gravity = 0.0;
    cfg.root_kp = 0.0;
    cfg.root_kd = 0.0;
    cfg.root_rot_kp = 0.0;
    cfg.root_rot_kd = 0.0;
    let mut w = World::new(&model, &cfg, 1).unwrap();
    let mut b = Bufs::new(1);
    let mut q = [Quat::IDENTITY; NUM_JOINTS];
    q[joint::LEFT_KNEE] = Quat::from_rotation_x(1.0);
    b.set(0, Vec3::new(0.0, 1.5, 0.0), &q);
    for tick in 0..60 {
        b.step(&mut w, 1.0 / 60.0).unwrap();
        if tick % 10 == 0 {
            let k = Quat::from_slice(&b.out_local[4 * joint::LEFT_KNEE..4 * joint::LEFT_KNEE + 4]);
            let (ax, an) = k.to_axis_angle();
            eprintln!("tick {tick}: knee axis {ax:?} angle {an:.3} err {:.1} mm", w.status(0).unwrap().mean_error_m * 1e3);
        }
    }
}

#[test]
fn probe_standing_detail() {
    let (model, mut cfg) = setup(1);
    if let Ok(v) = std::env::var("PI_G") { cfg.gravity = v.parse().unwrap(); }
    if std::env::var("PI_NOASSIST").is_ok() { cfg.root_kp = 0.0; cfg.root_kd = 0.0; cfg.root_rot_kp = 0.0; cfg.root_rot_kd = 0.0; cfg.root_max_up = 0.0; }
    let mut w = World::new(&model, &cfg, 1).unwrap();
    let mut b = Bufs::new(1);
    let h = model.skeleton().rest_root_height;
    let q = [Quat::IDENTITY; NUM_JOINTS];
    b.set(0, Vec3::new(0.0, h, 0.0), &q);
    for tick in 0..120 {
        b.step(&mut w, 1.0 / 60.0).unwrap();
        if tick % 20 == 0 {
            let mut s = String::new();
            for j in 0..NUM_JOINTS {
                let k = Quat::from_slice(&b.out_local[4 * j..4 * j + 4]);
                s += &format!("{}:{:.2} ", j, k.to_axis_angle().1);
            }
            eprintln!("tick {tick}: err {:.1} {s}", w.status(0).unwrap().mean_error_m * 1e3);
        }
    }
}
