//! The vendored rapier's `ImpulseJointSet::update_params` (third_party/README.md) must simulate
//! exactly what the upstream `get_mut` path does: two identical scenes, one changing its joint
//! frames and motors through `get_mut` (which re-lays out the solver's joints every step), the
//! other through `update_params` (which keeps the layout and refreshes the copied parameters),
//! must stay bitwise equal. A parameter the refresh forgot to re-read would split them.

use glam::{Quat, Vec3};
use rapier3d::prelude::*;

/// A chain of capsules on a motorized spherical-like joint each, standing on a half-space.
struct Scene {
    pipeline: PhysicsPipeline,
    params: IntegrationParameters,
    islands: IslandManager,
    broad_phase: BroadPhaseBvh,
    narrow_phase: NarrowPhase,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    ccd: CCDSolver,
    handles: Vec<RigidBodyHandle>,
    joint_handles: Vec<ImpulseJointHandle>,
}

const LINKS: usize = 6;

impl Scene {
    fn new() -> Scene {
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let mut joints = ImpulseJointSet::new();
        let ground = bodies.insert(RigidBodyBuilder::fixed());
        colliders.insert_with_parent(ColliderBuilder::halfspace(rapier3d::na::Unit::new_unchecked(Vec3::Y)), ground, &mut bodies);
        let mut handles = Vec::new();
        let mut joint_handles = Vec::new();
        for i in 0..LINKS {
            let h = bodies.insert(RigidBodyBuilder::dynamic().can_sleep(false).translation(Vec3::new(0.0, 0.3 + 0.25 * i as f32, 0.0)));
            colliders.insert_with_parent(ColliderBuilder::capsule_y(0.08, 0.05).density(800.0), h, &mut bodies);
            if let Some(&prev) = handles.last() {
                let mut b = GenericJointBuilder::new(JointAxesMask::LIN_AXES)
                    .local_frame1(Pose::from_parts(Vec3::Y * 0.25, Quat::IDENTITY))
                    .contacts_enabled(false);
                for axis in [JointAxis::AngX, JointAxis::AngY, JointAxis::AngZ] {
                    b = b.set_motor(axis, 0.0, 0.0, 40.0, 4.0).motor_model(axis, MotorModel::ForceBased);
                }
                joint_handles.push(joints.insert(prev, h, b.build(), true));
            }
            handles.push(h);
        }
        Scene {
            pipeline: PhysicsPipeline::new(),
            params: IntegrationParameters { dt: 1.0 / 60.0, ..Default::default() },
            islands: IslandManager::new(),
            broad_phase: BroadPhaseBvh::new(),
            narrow_phase: NarrowPhase::new(),
            bodies,
            colliders,
            joints,
            multibody_joints: MultibodyJointSet::new(),
            soft_bodies: SoftBodySet::new(),
            ccd: CCDSolver::new(),
            handles,
            joint_handles,
        }
    }

    fn step(&mut self) {
        self.pipeline.step(
            Vec3::new(0.0, -9.81, 0.0),
            &self.params,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.joints,
            &mut self.multibody_joints,
            &mut self.soft_bodies,
            &mut self.ccd,
            &(),
            &(),
        );
    }

    /// Bit patterns of every body's pose and velocity.
    fn fingerprint(&self) -> Vec<u32> {
        let mut out = Vec::new();
        for &h in &self.handles {
            let b = &self.bodies[h];
            let p = b.position();
            out.extend(p.translation.to_array().map(f32::to_bits));
            out.extend(p.rotation.to_array().map(f32::to_bits));
            out.extend(b.linvel().to_array().map(f32::to_bits));
            out.extend(b.angvel().to_array().map(f32::to_bits));
        }
        out
    }
}

/// The joint parameters of step `s` for joint `j`: a swaying target frame, target velocities,
/// gains that change over time and, from step 120, limits on one axis.
fn edit(d: &mut GenericJoint, s: usize, j: usize) {
    let t = s as f32 / 60.0;
    let q = Quat::from_rotation_z(0.5 * (t * 2.0 + j as f32).sin()) * Quat::from_rotation_x(0.3 * (t * 3.0).cos());
    d.set_local_frame1(Pose::from_parts(Vec3::Y * 0.25, q));
    let (kp, kd) = (40.0 + 20.0 * (t * 1.3).sin(), 4.0 + (t * 0.7).cos());
    d.set_motor(JointAxis::AngX, 0.0, 0.4 * (t * 5.0).sin(), kp, kd);
    d.set_motor(JointAxis::AngY, 0.0, 0.0, kp, kd);
    d.set_motor(JointAxis::AngZ, 0.1, -0.2 * (t * 4.0).cos(), kp, kd);
    d.set_motor_max_force(JointAxis::AngY, 5.0 + 100.0 * (s % 7) as f32);
}

#[test]
fn update_params_simulates_exactly_what_get_mut_does() {
    let (mut a, mut b) = (Scene::new(), Scene::new());
    for s in 0..240 {
        for (j, (&ha, &hb)) in a.joint_handles.iter().zip(&b.joint_handles).enumerate() {
            edit(&mut a.joints.get_mut(ha, false).unwrap().data, s, j);
            b.joints.update_params(hb, |d| edit(d, s, j)).unwrap();
        }
        // A structural change through update_params (a limit on a motorized axis) must fall
        // back to the re-layout and still agree.
        if s == 120 {
            for (&ha, &hb) in a.joint_handles.iter().zip(&b.joint_handles) {
                a.joints.get_mut(ha, false).unwrap().data.set_limits(JointAxis::AngX, [-0.3, 0.3]);
                b.joints.update_params(hb, |d| {
                    d.set_limits(JointAxis::AngX, [-0.3, 0.3]);
                });
            }
        }
        a.step();
        b.step();
        assert_eq!(a.fingerprint(), b.fingerprint(), "the two scenes split at step {s}");
    }
    // The chain really moved (a test of a frozen scene would prove nothing).
    let top = a.bodies[*a.handles.last().unwrap()].translation();
    assert!(top.y < 0.3 + 0.25 * (LINKS - 1) as f32 - 0.05 || top.x.abs() > 0.05, "the chain did not move: {top:?}");
}

#[test]
fn update_params_of_a_removed_joint_is_none() {
    let mut s = Scene::new();
    let h = s.joint_handles[0];
    s.joints.remove(h, true);
    assert!(s.joints.update_params(h, |_| ()).is_none());
}
