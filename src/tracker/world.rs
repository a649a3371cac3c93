//! `World`: the mutable multi-agent simulation (rapier bodies, joints, ground) and its per-tick
//! control loop — joint motors, the bounded assist, failure detection and recovery — with
//! caller-owned flat buffers. A tick does not allocate: `World::new` reserves every contact pair
//! the scene can have and primes the solver's buffers, and rapier/parry are vendored with
//! patches that keep their per-step buffers (third_party/README.md, tests/tracker_alloc.rs).
//!
//! The assist, per physics step: vertically, a pull of the whole body toward the target pelvis
//! height with gravity compensation capped below body weight (`root_max_up` < 1: it cannot hold
//! a body in the air), and no upward pull at all while no part touches the ground
//! (`root_max_up_airborne`); horizontally, each part pulled toward its own target position (feet 3×,
//! nothing into a touching partner part), the total capped; per-part vertical pulls only as a
//! zero-sum couple that straightens the posture; and a bounded pelvis orientation torque. The
//! output pose is solved by IK from where the simulated parts are.

use glam::{Quat, Vec3};
use rapier3d::prelude::*;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::motion::kinematics;
use crate::skeleton::{joint, NUM_JOINTS};

use super::body::{BodyModel, PartShape};
use super::config::TrackerConfig;

/// Most agents one world can hold.
pub const MAX_AGENTS: usize = 16;
/// Floats of joint positions per agent in the flat buffers (24 joints × xyz).
pub const POSITION_FLOATS: usize = NUM_JOINTS * 3;
/// Floats of local rotations per agent in the flat buffers (24 joints × quaternion `x,y,z,w`).
pub const ROTATION_FLOATS: usize = NUM_JOINTS * 4;
/// Longest tick `World::step` accepts, seconds.
pub const MAX_TICK_DT: f32 = 0.5;
/// Largest coordinate a target may have, metres.
pub const MAX_COORDINATE: f32 = 1.0e4;
/// Floats per rigid body in a state snapshot (position 3, rotation 4, linear and angular velocity 3+3).
const BODY_STATE_FLOATS: usize = 13;
/// Floats of controller state per agent in a snapshot.
const CTRL_FLOATS: usize = 3 + 96 + 3 + 96 + 1 + 96 + 1 + 3 + 96 + 3 + 96 + 1 + 1 + 72 + 72 + 1;

/// Targets of one tick for every agent, in caller-owned flat buffers (agent-major).
#[derive(Clone, Copy, Debug)]
pub enum Targets<'a> {
    /// Rotation-based: `root` = 3 floats per agent (pelvis position, m), `local` = 96 floats per
    /// agent (24 local rotations as `x, y, z, w`; normalized here, must not be zero).
    Rotations {
        /// Pelvis positions, `3 * agents` floats.
        root: &'a [f32],
        /// Local joint rotations, `96 * agents` floats.
        local: &'a [f32],
    },
    /// Position-based: `joints` = 72 floats per agent (24 global joint positions, m); the
    /// tracker solves the local rotations by inverse kinematics.
    Positions {
        /// Global joint positions, `72 * agents` floats.
        joints: &'a [f32],
    },
}

/// Caller-owned output buffers of one tick (agent-major), written only on success.
#[derive(Debug)]
pub struct PoseOut<'a> {
    /// Simulated global joint positions, `72 * agents` floats (m).
    pub positions: &'a mut [f32],
    /// Simulated local rotations, `96 * agents` floats (`x, y, z, w`).
    pub local: &'a mut [f32],
    /// Simulated pelvis linear velocity, `3 * agents` floats (m/s).
    pub root_velocity: &'a mut [f32],
}

/// A pose to place an agent in (see [`World::reset`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AgentPose {
    /// Pelvis position, metres.
    pub root: Vec3,
    /// Local rotations of the 24 joints (the root's is its global orientation).
    pub local: [Quat; NUM_JOINTS],
    /// Pelvis linear velocity, m/s (the other parts move with it).
    pub root_velocity: Vec3,
}

impl AgentPose {
    /// The skeleton's rest pose standing on the ground, at rest.
    pub fn standing(model: &BodyModel) -> AgentPose {
        AgentPose {
            root: Vec3::new(0.0, model.skeleton().rest_root_height, 0.0),
            local: [Quat::IDENTITY; NUM_JOINTS],
            root_velocity: Vec3::ZERO,
        }
    }
}

/// What happened to one agent in the last tick, plus running totals since its last reset.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct AgentStatus {
    /// Mean joint distance between simulation and target at the end of the tick, metres.
    pub mean_error_m: f32,
    /// The agent failed this tick (drifted or fell) and was put back on its target.
    pub failed: bool,
    /// The output is blending back from a failure (the tick counts as affected).
    pub recovering: bool,
    /// Root-assist force of the last physics step, as a fraction of body weight (magnitude).
    pub assist_force_fraction: f32,
    /// Upward root-assist force of the last physics step, as a fraction of body weight.
    pub assist_up_fraction: f32,
    /// Root-assist torque magnitude of the last physics step, N·m.
    pub assist_torque_nm: f32,
    /// Failures since the last reset.
    pub failures: u32,
    /// Sum over physics steps of the assist force fraction (for means).
    pub assist_force_sum: f64,
    /// Sum over physics steps of the upward assist fraction.
    pub assist_up_sum: f64,
    /// Sum over physics steps of the assist torque, N·m.
    pub assist_torque_sum: f64,
    /// Physics steps since the last reset.
    pub steps: u64,
}

#[derive(Clone, Copy, Debug)]
struct Ctrl {
    tgt_root: Vec3,
    /// Target joint positions of this tick and the previous one (FK of the targets).
    tgt_pos: [Vec3; NUM_JOINTS],
    prev_pos: [Vec3; NUM_JOINTS],
    tgt_local: [Quat; NUM_JOINTS],
    prev_root: Vec3,
    prev_local: [Quat; NUM_JOINTS],
    has_prev: bool,
    ik_global: [Quat; NUM_JOINTS],
    ik_has_prev: bool,
    out_root: Vec3,
    out_local: [Quat; NUM_JOINTS],
    blend_root: Vec3,
    blend_local: [Quat; NUM_JOINTS],
    blend_left: u32,
    failures: u32,
    /// Some part of the agent touched the ground after the last physics step (read from the
    /// narrow phase right after it, and kept in the state so a rollback replays exactly).
    grounded: bool,
}

struct Agent {
    bodies: [RigidBodyHandle; NUM_JOINTS],
    joints: [Option<ImpulseJointHandle>; NUM_JOINTS],
    ctrl: Ctrl,
    status: AgentStatus,
    // Scratch of the current tick (not part of the state).
    new_local: [Quat; NUM_JOINTS],
    new_root: Vec3,
    new_ik_global: [Quat; NUM_JOINTS],
}

/// A simulated scene: ground plane plus `agents` humanoids. Mutable, one per scene; `Send`.
pub struct World {
    model: BodyModel,
    cfg: TrackerConfig,
    gravity: Vec3,
    params: IntegrationParameters,
    pipeline: PhysicsPipeline,
    islands: IslandManager,
    broad_phase: BroadPhaseBvh,
    narrow_phase: NarrowPhase,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    ccd: CCDSolver,
    agents: Vec<Agent>,
    ground: RigidBodyHandle,
    time: f64,
}

fn nlerp(a: Quat, b: Quat, t: f32) -> Quat {
    let b = if a.dot(b) < 0.0 { -b } else { b };
    (a * (1.0 - t) + b * t).normalize()
}

fn rot_vector(from: Quat, to: Quat) -> Vec3 {
    // Axis × angle of `to * from⁻¹` (world frame), shortest way.
    let mut d = to * from.inverse();
    if d.w < 0.0 {
        d = -d;
    }
    let (axis, angle) = d.to_axis_angle();
    if angle.is_finite() && axis.is_finite() {
        axis * angle
    } else {
        Vec3::ZERO
    }
}

/// Contact pairs [`World::new`] reserves for a scene of `agents`: every pair it can have (each
/// part with the ground and with each part of every other agent), at most
/// [`MAX_RESERVED_PAIRS`].
fn contact_pairs(agents: usize) -> usize {
    let all = agents * NUM_JOINTS + agents * agents.saturating_sub(1) / 2 * NUM_JOINTS * NUM_JOINTS;
    all.min(MAX_RESERVED_PAIRS)
}

/// The most contact pairs a world reserves (about 2.3 KB each): all the pairs of up to four
/// agents (3552). Larger scenes reach more only when many agents pile into each other (a pair
/// exists while two parts' bounding boxes overlap); pairs beyond this allocate.
const MAX_RESERVED_PAIRS: usize = 4096;

/// Ticks simulated (and undone) by [`World::new`] so that the physics solver sizes its buffers
/// at creation rather than in the first ticks.
const PRIMING_TICKS: usize = 10;

impl World {
    /// A world with `agents` humanoids of `model` standing in their rest pose 2 m apart along X.
    ///
    /// Everything a tick needs is allocated here: every contact pair the scene can have, and
    /// the physics solver's buffers, sized by a few ticks of the agents standing still that are
    /// then undone (the state from before them is restored; only the solver's warm start
    /// remembers them). After this, ticks do not allocate (tests/tracker_alloc.rs).
    pub fn new(model: &BodyModel, cfg: &TrackerConfig, agents: usize) -> Result<World> {
        let mut w = Self::unprimed(model, cfg, agents)?;
        w.prime()?;
        Ok(w)
    }

    /// Simulates [`PRIMING_TICKS`] ticks of every agent holding its current targets, then
    /// restores the state and statuses from before them.
    fn prime(&mut self) -> Result<()> {
        let n = self.agents.len();
        let mut state = vec![0.0; self.state_len()];
        self.get_state(&mut state)?;
        let statuses: Vec<AgentStatus> = self.agents.iter().map(|a| a.status).collect();
        let (mut root, mut local) = (vec![0.0; 3 * n], vec![0.0; ROTATION_FLOATS * n]);
        for (a, ag) in self.agents.iter().enumerate() {
            root[3 * a..3 * a + 3].copy_from_slice(&ag.ctrl.tgt_root.to_array());
            for (j, q) in ag.ctrl.tgt_local.iter().enumerate() {
                local[a * ROTATION_FLOATS + 4 * j..a * ROTATION_FLOATS + 4 * j + 4].copy_from_slice(&q.to_array());
            }
        }
        let (mut pos, mut ol, mut vel) = (vec![0.0; POSITION_FLOATS * n], vec![0.0; ROTATION_FLOATS * n], vec![0.0; 3 * n]);
        for _ in 0..PRIMING_TICKS {
            let mut out = PoseOut { positions: &mut pos, local: &mut ol, root_velocity: &mut vel };
            self.step(&Targets::Rotations { root: &root, local: &local }, 1.0 / 60.0, &mut out)?;
        }
        self.set_state(&state)?;
        for (ag, st) in self.agents.iter_mut().zip(statuses) {
            ag.status = st;
        }
        // The islands (one per agent by now) get room for all of them merging into one, as
        // they do when the agents touch.
        let (parts, pairs) = (NUM_JOINTS, contact_pairs(n));
        self.islands.reserve_islands(n * parts, pairs, n * (parts - 1));
        Ok(())
    }

    /// Like [`World::new`] without the priming ticks: for mapping a whole clip, where creation
    /// time counts and allocations in the first ticks do not.
    pub(crate) fn unprimed(model: &BodyModel, cfg: &TrackerConfig, agents: usize) -> Result<World> {
        cfg.validate()?;
        if agents == 0 || agents > MAX_AGENTS {
            return Err(Error::invalid(format!("agents must be in 1..={MAX_AGENTS}, got {agents}")));
        }
        let mut params = IntegrationParameters {
            dt: 1.0 / cfg.physics_hz,
            num_solver_iterations: cfg.solver_iterations,
            num_internal_pgs_iterations: cfg.solver_pgs_iterations,
            ..IntegrationParameters::default()
        };
        params.static_contact_softness.natural_frequency = cfg.ground_contact_hz;
        params.contact_softness.natural_frequency = cfg.body_contact_hz;
        let mut w = World {
            model: model.clone(),
            cfg: cfg.clone(),
            gravity: Vec3::new(0.0, -cfg.gravity, 0.0),
            params,
            pipeline: PhysicsPipeline::new(),
            islands: IslandManager::new(),
            broad_phase: BroadPhaseBvh::new(),
            narrow_phase: NarrowPhase::new(),
            bodies: RigidBodySet::new(),
            colliders: ColliderSet::new(),
            impulse_joints: ImpulseJointSet::new(),
            multibody_joints: MultibodyJointSet::new(),
            soft_bodies: SoftBodySet::new(),
            ccd: CCDSolver::with_capacity(agents * NUM_JOINTS, 1),
            agents: Vec::with_capacity(agents),
            ground: RigidBodyHandle::invalid(),
            time: 0.0,
        };
        let ground_group = Group::from_bits_truncate(1 << 31);
        let ground = w.bodies.insert(RigidBodyBuilder::fixed().translation(Vec3::new(0.0, -1.0 + cfg.ground_lift, 0.0)));
        w.ground = ground;
        // A box, not a half-space: with a half-space ground a rollback replay (set_state, then
        // the same tick again) differed by centimetres (tests/c/test_tracker.c); with the box
        // it is exact to 1e-7 m. Its contacts go through parry's GJK/EPA path, which our parry
        // patches keep free of allocations (third_party/README.md).
        w.colliders.insert_with_parent(
            ColliderBuilder::cuboid(1000.0, 1.0, 1000.0)
                .friction(cfg.friction)
                .restitution(0.0)
                .collision_groups(InteractionGroups::new(ground_group, Group::ALL, InteractionTestMode::And)),
            ground,
            &mut w.bodies,
        );
        let density_scale = 1.0;
        for a in 0..agents {
            let own = Group::from_bits_truncate(1 << a);
            let filter = Group::ALL.difference(own);
            let groups = InteractionGroups::new(own, filter, InteractionTestMode::And);
            let mut handles = [RigidBodyHandle::invalid(); NUM_JOINTS];
            for (j, part) in model.parts().iter().enumerate() {
                let arm = cfg.armature;
                let rb = RigidBodyBuilder::dynamic()
                    .can_sleep(false)
                    .additional_mass_properties(MassProperties::new(Vec3::ZERO, 0.0, Vec3::splat(arm)))
                    .translation(Vec3::new(2.0 * a as f32, 1.0, 0.0));
                let h = w.bodies.insert(rb);
                handles[j] = h;
                let vol = part.shape.volume();
                let builder = match part.shape {
                    PartShape::Ball { center, radius } => ColliderBuilder::ball(radius).translation(center),
                    PartShape::Capsule { a, b, radius } => ColliderBuilder::capsule_from_endpoints(a, b, radius),
                    PartShape::Cuboid { center, half } => {
                        ColliderBuilder::cuboid(half.x, half.y, half.z).translation(center)
                    }
                };
                let mut builder = builder
                    .density(part.mass / vol * density_scale)
                    .restitution(0.0)
                    .collision_groups(groups)
                    .friction(if part.is_foot { cfg.foot_friction } else { cfg.friction });
                if part.is_foot {
                    builder = builder.friction_combine_rule(CoefficientCombineRule::Max);
                }
                w.colliders.insert_with_parent(builder, h, &mut w.bodies);
            }
            let mut joints = [None; NUM_JOINTS];
            let sk = model.skeleton();
            for j in 1..NUM_JOINTS {
                let p = sk.parent(j).expect("non-root joint has a parent");
                let g = cfg.gains[j];
                let kp = g.kp * cfg.gain_scale;
                let kd = g.kd * cfg.gain_scale;
                let mut b = GenericJointBuilder::new(JointAxesMask::LIN_AXES)
                    .local_frame1(Pose::from_parts(sk.offsets[j], Quat::IDENTITY))
                    .local_frame2(Pose::IDENTITY)
                    .contacts_enabled(false);
                for axis in [JointAxis::AngX, JointAxis::AngY, JointAxis::AngZ] {
                    b = b.set_motor(axis, 0.0, 0.0, kp, kd).motor_model(axis, MotorModel::ForceBased);
                }
                joints[j] = Some(w.impulse_joints.insert(handles[p], handles[j], b.build(), true));
            }
            let pose = AgentPose {
                root: Vec3::new(2.0 * a as f32, sk.rest_root_height, 0.0),
                ..AgentPose::standing(model)
            };
            let mut rest = [Vec3::ZERO; NUM_JOINTS];
            kinematics::forward(sk, pose.root, &pose.local, &mut rest, None);
            let ctrl = Ctrl {
                tgt_root: pose.root,
                tgt_pos: rest,
                prev_pos: rest,
                tgt_local: pose.local,
                prev_root: pose.root,
                prev_local: pose.local,
                has_prev: false,
                ik_global: [Quat::IDENTITY; NUM_JOINTS],
                ik_has_prev: false,
                out_root: pose.root,
                out_local: pose.local,
                blend_root: pose.root,
                blend_local: pose.local,
                blend_left: 0,
                failures: 0,
                grounded: true,
            };
            w.agents.push(Agent {
                bodies: handles,
                joints,
                ctrl,
                status: AgentStatus::default(),
                new_local: pose.local,
                new_root: pose.root,
                new_ik_global: [Quat::IDENTITY; NUM_JOINTS],
            });
            w.place(a, &pose);
        }
        // Every contact pair the scene can have (each part with the ground, each part with each
        // part of every other agent; at most MAX_RESERVED_PAIRS) is allocated now, so contacts
        // that start and stop during a tick do not allocate (third_party/README.md).
        let parts = NUM_JOINTS;
        let pairs = contact_pairs(agents);
        w.narrow_phase.reserve_contact_pairs(pairs, agents * parts, 1 + agents * parts);
        w.pipeline.reserve_pair_events(2 * pairs);
        w.pipeline.reserve_contact_manifolds(pairs);
        w.pipeline.reserve_joints(agents * parts, agents * (parts - 1));
        let colliders = 1 + agents * parts;
        let handles: Vec<_> = w.colliders.iter().map(|(h, _)| h).collect();
        w.broad_phase.reserve_pairs(pairs, colliders * colliders / 2, handles, 1 + (agents - 1) * parts + parts);
        // A zero-length physics step takes in the new bodies (broad phase, contact pairs,
        // islands) now rather than in the first tick; no time passes, nothing moves.
        w.params.dt = 0.0;
        w.pipeline.step(
            w.gravity,
            &w.params,
            &mut w.islands,
            &mut w.broad_phase,
            &mut w.narrow_phase,
            &mut w.bodies,
            &mut w.colliders,
            &mut w.impulse_joints,
            &mut w.multibody_joints,
            &mut w.soft_bodies,
            &mut w.ccd,
            &(),
            &(),
        );
        Ok(w)
    }

    /// Number of agents.
    pub fn agents(&self) -> usize {
        self.agents.len()
    }

    /// The configuration the world was built with.
    pub fn config(&self) -> &TrackerConfig {
        &self.cfg
    }

    /// The body model the world was built with.
    pub fn model(&self) -> &BodyModel {
        &self.model
    }

    /// Simulated time since creation, seconds.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Status of `agent` after the last tick.
    pub fn status(&self, agent: usize) -> Result<AgentStatus> {
        self.check_agent(agent)?;
        Ok(self.agents[agent].status)
    }

    fn check_agent(&self, agent: usize) -> Result<()> {
        if agent >= self.agents.len() {
            return Err(Error::invalid(format!(
                "agent {agent} out of range (world has {} agents)",
                self.agents.len()
            )));
        }
        Ok(())
    }

    /// Place `agent` in `pose` (lifted so no part is below the ground), at rest apart from the
    /// pose's root velocity; its targets become the pose and its failure counters restart.
    pub fn reset(&mut self, agent: usize, pose: &AgentPose) -> Result<()> {
        self.check_agent(agent)?;
        check_vec(pose.root, "reset root")?;
        check_vec(pose.root_velocity, "reset root velocity")?;
        if pose.root_velocity.length() > 100.0 {
            return Err(Error::invalid("reset root velocity above 100 m/s"));
        }
        let mut local = pose.local;
        for (j, q) in local.iter_mut().enumerate() {
            *q = check_quat(*q, j)?;
        }
        let pose = AgentPose { local, ..*pose };
        let bottom = self.place(agent, &pose);
        let mut tp = [Vec3::ZERO; NUM_JOINTS];
        kinematics::forward(self.model.skeleton(), pose.root, &pose.local, &mut tp, None);
        let c = &mut self.agents[agent].ctrl;
        c.tgt_pos = tp;
        c.prev_pos = tp;
        c.tgt_root = pose.root;
        c.tgt_local = pose.local;
        c.prev_root = pose.root;
        c.prev_local = pose.local;
        c.has_prev = false;
        c.ik_has_prev = false;
        c.out_root = pose.root;
        c.out_local = pose.local;
        c.blend_left = 0;
        c.failures = 0;
        c.grounded = bottom < self.cfg.contact_margin;
        self.agents[agent].status = AgentStatus::default();
        Ok(())
    }

    /// Put the bodies of `agent` in `pose` (lifted above the ground); joint frames to match.
    /// Returns the height of its lowest point above the ground surface, metres.
    fn place(&mut self, agent: usize, pose: &AgentPose) -> f32 {
        let sk = self.model.skeleton();
        let mut pos = [Vec3::ZERO; NUM_JOINTS];
        let mut global = [Quat::IDENTITY; NUM_JOINTS];
        kinematics::forward(sk, pose.root, &pose.local, &mut pos, Some(&mut global));
        let low = self.model.lowest_point(&pos, &global);
        let lift = (self.cfg.placement_clearance + self.cfg.ground_lift - low).max(0.0);
        let a = &self.agents[agent];
        for j in 0..NUM_JOINTS {
            if let Some(b) = self.bodies.get_mut(a.bodies[j]) {
                b.set_position(Pose::from_parts(pos[j] + Vec3::Y * lift, global[j]), true);
                b.set_linvel(pose.root_velocity, true);
                b.set_angvel(Vec3::ZERO, true);
                b.reset_forces(true);
                b.reset_torques(true);
            }
            if let Some(h) = a.joints[j] {
                self.impulse_joints.update_params(h, |d| {
                    d.set_local_frame1(Pose::from_parts(sk.offsets[j], pose.local[j]));
                });
            }
        }
        low + lift - self.cfg.ground_lift
    }

    /// Validate the targets and stage them (rotations, after IK in position mode) in scratch.
    fn stage_targets(&mut self, targets: &Targets<'_>) -> Result<()> {
        let n = self.agents.len();
        match *targets {
            Targets::Rotations { root, local } => {
                if root.len() != 3 * n {
                    return Err(Error::invalid(format!("root targets: {} floats, expected {}", root.len(), 3 * n)));
                }
                if local.len() != ROTATION_FLOATS * n {
                    return Err(Error::invalid(format!(
                        "rotation targets: {} floats, expected {}",
                        local.len(),
                        ROTATION_FLOATS * n
                    )));
                }
                for a in 0..n {
                    let r = Vec3::from_slice(&root[3 * a..3 * a + 3]);
                    check_vec(r, "root target").map_err(|e| agent_err(a, e))?;
                    let mut q = [Quat::IDENTITY; NUM_JOINTS];
                    for (j, qj) in q.iter_mut().enumerate() {
                        let b = a * ROTATION_FLOATS + 4 * j;
                        *qj = check_quat(Quat::from_slice(&local[b..b + 4]), j).map_err(|e| agent_err(a, e))?;
                    }
                    let ag = &mut self.agents[a];
                    ag.new_root = r;
                    ag.new_local = q;
                }
            }
            Targets::Positions { joints } => {
                if joints.len() != POSITION_FLOATS * n {
                    return Err(Error::invalid(format!(
                        "position targets: {} floats, expected {}",
                        joints.len(),
                        POSITION_FLOATS * n
                    )));
                }
                for a in 0..n {
                    let mut p = [Vec3::ZERO; NUM_JOINTS];
                    for (j, pj) in p.iter_mut().enumerate() {
                        let b = a * POSITION_FLOATS + 3 * j;
                        *pj = Vec3::from_slice(&joints[b..b + 3]);
                        check_vec(*pj, "joint position target").map_err(|e| agent_err(a, e))?;
                    }
                    let sk = self.model.skeleton();
                    let ag = &mut self.agents[a];
                    let prev = ag.ctrl.ik_has_prev.then_some(&ag.ctrl.ik_global);
                    let mut local = [Quat::IDENTITY; NUM_JOINTS];
                    let mut global = [Quat::IDENTITY; NUM_JOINTS];
                    kinematics::inverse_frame_into(sk, &p, prev.map(|g| g.as_slice()), &mut local, &mut global);
                    if local.iter().any(|q| !q.is_finite()) {
                        return Err(agent_err(a, Error::NonFinite("IK of the position targets failed".into())));
                    }
                    ag.new_root = p[0];
                    ag.new_local = local;
                    ag.new_ik_global = global;
                }
            }
        }
        Ok(())
    }

    /// Advance every agent by `dt` seconds toward `targets`, writing the simulated poses into
    /// `out`. Runs `max(1, round(dt · physics_hz))` physics steps with targets interpolated from
    /// the previous tick's. On error nothing changes (world and `out` untouched). Does not
    /// allocate (a world made by [`World::new`]).
    pub fn step(&mut self, targets: &Targets<'_>, dt: f32, out: &mut PoseOut<'_>) -> Result<()> {
        if !dt.is_finite() {
            return Err(Error::NonFinite(format!("tick dt is {dt}")));
        }
        if dt <= 0.0 || dt > MAX_TICK_DT {
            return Err(Error::invalid(format!("tick dt must be in (0, {MAX_TICK_DT}] s, got {dt}")));
        }
        let n = self.agents.len();
        if out.positions.len() != POSITION_FLOATS * n
            || out.local.len() != ROTATION_FLOATS * n
            || out.root_velocity.len() != 3 * n
        {
            return Err(Error::invalid(format!(
                "output buffers hold {}/{}/{} floats, expected {}/{}/{} for {n} agents",
                out.positions.len(),
                out.local.len(),
                out.root_velocity.len(),
                POSITION_FLOATS * n,
                ROTATION_FLOATS * n,
                3 * n
            )));
        }
        self.stage_targets(targets)?;
        // Commit the staged targets.
        let position_mode = matches!(targets, Targets::Positions { .. });
        let sk = self.model.skeleton();
        for ag in &mut self.agents {
            let c = &mut ag.ctrl;
            let had_prev = c.has_prev;
            if c.has_prev {
                c.prev_root = c.tgt_root;
                c.prev_local = c.tgt_local;
            } else {
                c.prev_root = ag.new_root;
                c.prev_local = ag.new_local;
                c.has_prev = true;
            }
            c.tgt_root = ag.new_root;
            c.tgt_local = ag.new_local;
            c.prev_pos = c.tgt_pos;
            kinematics::forward(sk, c.tgt_root, &c.tgt_local, &mut c.tgt_pos, None);
            if !had_prev {
                c.prev_pos = c.tgt_pos;
            }
            if position_mode {
                c.ik_global = ag.new_ik_global;
                c.ik_has_prev = true;
            }
            ag.status.failed = false;
        }
        let substeps = ((dt * self.cfg.physics_hz).round() as usize).clamp(1, 64);
        let h = dt / substeps as f32;
        self.params.dt = h;
        for s in 1..=substeps {
            let t = s as f32 / substeps as f32;
            for a in 0..n {
                self.drive(a, t, dt);
            }
            self.pipeline.step(
                self.gravity,
                &self.params,
                &mut self.islands,
                &mut self.broad_phase,
                &mut self.narrow_phase,
                &mut self.bodies,
                &mut self.colliders,
                &mut self.impulse_joints,
                &mut self.multibody_joints,
                &mut self.soft_bodies,
                &mut self.ccd,
                &(),
                &(),
            );
            for a in 0..n {
                self.agents[a].ctrl.grounded = self.touches_ground(a);
            }
        }
        self.time += dt as f64;
        for a in 0..n {
            self.finish_agent(a, dt, out);
        }
        Ok(())
    }

    /// Whether some part of agent `a` has a contact point with the ground closer than
    /// `contact_margin` in the narrow phase (as of the last physics step).
    fn touches_ground(&self, a: usize) -> bool {
        self.agents[a].bodies.iter().filter_map(|&h| self.bodies.get(h)).flat_map(|b| b.colliders()).any(|&ch| {
            self.narrow_phase.contact_pairs_with(ch).any(|pair| {
                let other = if pair.collider1 == ch { pair.collider2 } else { pair.collider1 };
                let PairContacts::Rigid(rc) = &pair.contacts else { return false };
                self.colliders.get(other).is_some_and(|oc| oc.parent() == Some(self.ground))
                    && rc.manifolds.iter().any(|m| m.points.iter().any(|pt| pt.dist < self.cfg.contact_margin))
            })
        })
    }

    /// Set joint motors and the root assist of agent `a` for the substep at fraction `t` of the tick.
    fn drive(&mut self, a: usize, t: f32, dt: f32) {
        let sk = self.model.skeleton();
        let ag = &mut self.agents[a];
        let c = &ag.ctrl;
        let ff = self.cfg.velocity_feedforward;
        for j in 1..NUM_JOINTS {
            let q = nlerp(c.prev_local[j], c.tgt_local[j], t);
            let Some(h) = ag.joints[j] else { continue };
            // Frames and motor targets only: the solver keeps its joint layout (our rapier
            // patch, third_party/README.md), so a tick does not allocate.
            let w = q.inverse() * (rot_vector(c.prev_local[j], c.tgt_local[j]) / dt);
            let g = self.cfg.gains[j];
            let (kp, kd) = (g.kp * self.cfg.gain_scale, g.kd * self.cfg.gain_scale);
            self.impulse_joints.update_params(h, |d| {
                d.set_local_frame1(Pose::from_parts(sk.offsets[j], q));
                if ff {
                    // Target angular velocity of the local rotation, in the joint's (target) frame.
                    d.set_motor(JointAxis::AngX, 0.0, w.x, kp, kd);
                    d.set_motor(JointAxis::AngY, 0.0, w.y, kp, kd);
                    d.set_motor(JointAxis::AngZ, 0.0, w.z, kp, kd);
                }
            });
        }
        // Root assist: a whole-body acceleration field (force ∝ part mass), bounded in total.
        let cfg = &self.cfg;
        let mass = self.model.mass();
        let weight = mass * cfg.gravity;
        let tgt_root = c.prev_root.lerp(c.tgt_root, t);
        let tgt_vel = (c.tgt_root - c.prev_root) / dt;
        let tgt_rot = nlerp(c.prev_local[0], c.tgt_local[0], t);
        let tgt_w = rot_vector(c.prev_local[0], c.tgt_local[0]) / dt;
        let Some(pelvis) = self.bodies.get(ag.bodies[0]) else { return };
        let p = pelvis.translation();
        let v = pelvis.linvel();
        let r = *pelvis.rotation();
        let w = pelvis.angvel();
        let acc = (tgt_root - p) * cfg.root_kp + (tgt_vel - v) * cfg.root_kd;
        let mut f = acc * mass + Vec3::Y * weight;
        let fh = Vec3::new(f.x, 0.0, f.z);
        let max_h = cfg.root_max_horizontal * weight;
        if fh.length() > max_h {
            let s = max_h / fh.length();
            f.x *= s;
            f.z *= s;
        }
        f.y = f.y.clamp(-cfg.root_max_down * weight, cfg.root_max_up * weight);
        let inertia = self.model.root_inertia();
        let mut alpha = rot_vector(r, tgt_rot) * cfg.root_rot_kp + (tgt_w - w) * cfg.root_rot_kd;
        let max_alpha = cfg.root_max_torque / inertia;
        if alpha.length() > max_alpha {
            alpha *= max_alpha / alpha.length();
        }
        // Horizontal: a share `part_assist` pulls each part toward its own target position, the
        // rest moves the whole body with the pelvis error; the total is capped like the root's.
        let share = cfg.part_assist;
        let root_h = Vec3::new(f.x, 0.0, f.z) / mass;
        let mut part_acc = [Vec3::ZERO; NUM_JOINTS];
        let mut part_y = [0.0f32; NUM_JOINTS];
        let mut touching = [false; NUM_JOINTS];
        let mut mean_y = 0.0f32;
        let mut free_mass = 0.0f32;
        let mut total_h = Vec3::ZERO;
        for (j, part) in self.model.parts().iter().enumerate() {
            let Some(b) = self.bodies.get(ag.bodies[j]) else { continue };
            let tp = c.prev_pos[j].lerp(c.tgt_pos[j], t);
            let tv = (c.tgt_pos[j] - c.prev_pos[j]) / dt;
            let a = (tp - b.translation()) * cfg.root_kp + (tv - b.linvel()) * cfg.root_kd;
            part_y[j] = a.y * share * cfg.part_vertical;
            let mut a = root_h * (1.0 - share) + Vec3::new(a.x, 0.0, a.z) * share;
            if part.is_foot {
                a *= cfg.foot_assist_gain;
            }
            // The assist never pushes a part into another person: contacts between people
            // decide there (the component into each touching partner part is removed).
            for &ch in b.colliders() {
                for pair in self.narrow_phase.contact_pairs_with(ch) {
                    let PairContacts::Rigid(rc) = &pair.contacts else { continue };
                    let other = if pair.collider1 == ch { pair.collider2 } else { pair.collider1 };
                    let Some(oc) = self.colliders.get(other) else { continue };
                    if oc.parent() == Some(self.ground) {
                        continue;
                    }
                    for m in &rc.manifolds {
                        if !m.points.iter().any(|pt| pt.dist < cfg.contact_margin) {
                            continue;
                        }
                        touching[j] = true;
                        let n_into = if pair.collider1 == ch { m.data.normal } else { -m.data.normal };
                        let along = Vec3::new(a.x, 0.0, a.z).dot(Vec3::new(n_into.x, 0.0, n_into.z));
                        let nh = Vec3::new(n_into.x, 0.0, n_into.z);
                        if along > 0.0 && nh.length_squared() > 1e-6 {
                            a -= nh * (along / nh.length_squared());
                        }
                    }
                }
            }
            part_acc[j] = a;
            total_h += a * part.mass;
            if !touching[j] {
                mean_y += part_y[j] * part.mass;
                free_mass += part.mass;
            }
        }
        // Vertical per-part pulls are made a pure couple over the parts not touching another
        // person (their mass-weighted mean removed; touching parts get none, or a partner could
        // take one end of the couple and turn it into lift): they straighten the posture but
        // cannot lift the body.
        mean_y /= free_mass.max(1e-6);
        let mut couple = 0.0f32;
        for (j, part) in self.model.parts().iter().enumerate() {
            part_y[j] = if touching[j] { 0.0 } else { part_y[j] - mean_y };
            couple += part_y[j].abs() * part.mass;
        }
        let max_couple = cfg.root_max_horizontal * weight;
        let ys = if couple > max_couple { max_couple / couple } else { 1.0 };
        for (j, pa) in part_acc.iter_mut().enumerate() {
            pa.y = part_y[j] * ys;
        }
        let scale = if total_h.length() > max_h { max_h / total_h.length() } else { 1.0 };
        // No part on the ground: the upward assist drops to `root_max_up_airborne`.
        if !c.grounded {
            f.y = f.y.min(cfg.root_max_up_airborne * weight);
        }
        let lin_y = Vec3::Y * (f.y / mass);
        let mut applied_h = Vec3::ZERO;
        for (j, part) in self.model.parts().iter().enumerate() {
            if let Some(b) = self.bodies.get_mut(ag.bodies[j]) {
                let arm = b.translation() - p;
                b.reset_forces(false);
                let a = Vec3::new(part_acc[j].x * scale, part_acc[j].y, part_acc[j].z * scale);
                applied_h += Vec3::new(a.x, 0.0, a.z) * part.mass;
                b.add_force((lin_y + a + alpha.cross(arm)) * part.mass, false);
            }
        }
        let f = Vec3::new(applied_h.x, f.y, applied_h.z);
        let st = &mut ag.status;
        st.assist_force_fraction = f.length() / weight;
        st.assist_up_fraction = f.y.max(0.0) / weight;
        st.assist_torque_nm = alpha.length() * inertia;
        st.assist_force_sum += st.assist_force_fraction as f64;
        st.assist_up_sum += st.assist_up_fraction as f64;
        st.assist_torque_sum += st.assist_torque_nm as f64;
        st.steps += 1;
    }

    /// Read agent `a` back, detect failure (and recover), write its output.
    fn finish_agent(&mut self, a: usize, dt: f32, out: &mut PoseOut<'_>) {
        let sk = self.model.skeleton();
        let ag = &self.agents[a];
        let mut sim_global = [Quat::IDENTITY; NUM_JOINTS];
        let mut sim_root = Vec3::ZERO;
        let mut root_vel = Vec3::ZERO;
        for j in 0..NUM_JOINTS {
            if let Some(b) = self.bodies.get(ag.bodies[j]) {
                sim_global[j] = b.rotation().normalize();
                if j == 0 {
                    sim_root = b.translation();
                    root_vel = b.linvel();
                }
            }
        }
        let mut sim_local = [Quat::IDENTITY; NUM_JOINTS];
        for j in 0..NUM_JOINTS {
            sim_local[j] = match sk.parent(j) {
                None => sim_global[j],
                Some(p) => (sim_global[p].inverse() * sim_global[j]).normalize(),
            };
        }
        if self.cfg.output_from_positions {
            let mut body_pos = [Vec3::ZERO; NUM_JOINTS];
            for (j, bp) in body_pos.iter_mut().enumerate() {
                if let Some(b) = self.bodies.get(ag.bodies[j]) {
                    *bp = b.translation();
                }
            }
            let mut ik_local = [Quat::IDENTITY; NUM_JOINTS];
            let mut ik_global = [Quat::IDENTITY; NUM_JOINTS];
            kinematics::inverse_frame_into(sk, &body_pos, Some(&sim_global), &mut ik_local, &mut ik_global);
            for j in 0..NUM_JOINTS {
                if sk.children(j).next().is_none() {
                    // A leaf: no child position fixes it, so keep the simulated rotation.
                    let pg = sk.parent(j).map(|p| ik_global[p]).unwrap_or(Quat::IDENTITY);
                    ik_local[j] = (pg.inverse() * sim_global[j]).normalize();
                }
            }
            if ik_local.iter().all(|q| q.is_finite()) && body_pos[0].is_finite() {
                sim_local = ik_local;
                sim_root = body_pos[0];
            }
        }
        let mut sim_pos = [Vec3::ZERO; NUM_JOINTS];
        kinematics::forward(sk, sim_root, &sim_local, &mut sim_pos, None);
        let mut tgt_pos = [Vec3::ZERO; NUM_JOINTS];
        kinematics::forward(sk, ag.ctrl.tgt_root, &ag.ctrl.tgt_local, &mut tgt_pos, None);
        let err: f32 = sim_pos.iter().zip(&tgt_pos).map(|(s, t)| (*s - *t).length()).sum::<f32>() / NUM_JOINTS as f32;
        let head_drop = tgt_pos[joint::HEAD].y - sim_pos[joint::HEAD].y;
        let failed = !err.is_finite()
            || err > self.cfg.fail_mean_error
            || head_drop > self.cfg.fail_head_drop
            || !sim_root.is_finite();
        let mut out_root = sim_root;
        let mut out_local = sim_local;
        if failed {
            let c = self.agents[a].ctrl;
            let pose = AgentPose {
                root: c.tgt_root,
                local: c.tgt_local,
                root_velocity: (c.tgt_root - c.prev_root) / dt,
            };
            self.place(a, &pose);
            let ag = &mut self.agents[a];
            ag.ctrl.blend_root = ag.ctrl.out_root;
            ag.ctrl.blend_local = ag.ctrl.out_local;
            ag.ctrl.blend_left = self.cfg.recovery_blend_ticks;
            ag.ctrl.failures += 1;
            ag.status.failures = ag.ctrl.failures;
            out_root = pose.root;
            out_local = pose.local;
            root_vel = pose.root_velocity;
        }
        let sk = self.model.skeleton();
        let ag = &mut self.agents[a];
        ag.status.failed = failed;
        ag.status.mean_error_m = if err.is_finite() { err } else { f32::MAX };
        ag.status.recovering = ag.ctrl.blend_left > 0;
        if ag.ctrl.blend_left > 0 {
            let wgt = 1.0 - ag.ctrl.blend_left as f32 / (self.cfg.recovery_blend_ticks as f32 + 1.0);
            out_root = ag.ctrl.blend_root.lerp(out_root, wgt);
            for j in 0..NUM_JOINTS {
                out_local[j] = nlerp(ag.ctrl.blend_local[j], out_local[j], wgt);
            }
            ag.ctrl.blend_left -= 1;
        }
        ag.ctrl.out_root = out_root;
        ag.ctrl.out_local = out_local;
        let mut out_pos = [Vec3::ZERO; NUM_JOINTS];
        kinematics::forward(sk, out_root, &out_local, &mut out_pos, None);
        for j in 0..NUM_JOINTS {
            out.positions[a * POSITION_FLOATS + 3 * j..a * POSITION_FLOATS + 3 * j + 3]
                .copy_from_slice(&out_pos[j].to_array());
            out.local[a * ROTATION_FLOATS + 4 * j..a * ROTATION_FLOATS + 4 * j + 4]
                .copy_from_slice(&out_local[j].to_array());
        }
        out.root_velocity[3 * a..3 * a + 3].copy_from_slice(&root_vel.to_array());
    }

    /// Floats in a state snapshot of this world (see [`World::get_state`]).
    pub fn state_len(&self) -> usize {
        1 + self.agents.len() * (NUM_JOINTS * BODY_STATE_FLOATS + CTRL_FLOATS)
    }

    /// Write a snapshot of the simulation state (bodies and controller, not the solver's warm
    /// start caches) into `out` (exactly [`World::state_len`] floats). Never allocates.
    pub fn get_state(&self, out: &mut [f32]) -> Result<()> {
        if out.len() != self.state_len() {
            return Err(Error::invalid(format!("state buffer holds {} floats, expected {}", out.len(), self.state_len())));
        }
        out[0] = self.time as f32;
        let mut i = 1;
        for ag in &self.agents {
            for &h in &ag.bodies {
                let b = &self.bodies[h];
                let p = b.position();
                out[i..i + 3].copy_from_slice(&p.translation.to_array());
                out[i + 3..i + 7].copy_from_slice(&p.rotation.to_array());
                out[i + 7..i + 10].copy_from_slice(&b.linvel().to_array());
                out[i + 10..i + 13].copy_from_slice(&b.angvel().to_array());
                i += BODY_STATE_FLOATS;
            }
            let mut c = ag.ctrl;
            ctrl_io(&mut c, &mut out[i..i + CTRL_FLOATS], true);
            i += CTRL_FLOATS;
        }
        Ok(())
    }

    /// Restore a snapshot written by [`World::get_state`] on a world with the same agent count.
    /// Validates first: on error the world is unchanged.
    pub fn set_state(&mut self, state: &[f32]) -> Result<()> {
        if state.len() != self.state_len() {
            return Err(Error::invalid(format!("state holds {} floats, expected {}", state.len(), self.state_len())));
        }
        if let Some(k) = state.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFinite(format!("state value {k} is not finite")));
        }
        let mut i = 1;
        for _ in &self.agents {
            for _ in 0..NUM_JOINTS {
                if Quat::from_slice(&state[i + 3..i + 7]).length_squared() < 1e-6 {
                    return Err(Error::invalid(format!("state value {} starts a zero quaternion", i + 3)));
                }
                i += BODY_STATE_FLOATS;
            }
            i += CTRL_FLOATS;
        }
        self.time = state[0] as f64;
        let mut i = 1;
        let sk = self.model.skeleton();
        for ag in &mut self.agents {
            for &h in &ag.bodies {
                let b = &mut self.bodies[h];
                let t = Vec3::from_slice(&state[i..i + 3]);
                let r = Quat::from_slice(&state[i + 3..i + 7]).normalize();
                b.set_position(Pose::from_parts(t, r), true);
                b.set_linvel(Vec3::from_slice(&state[i + 7..i + 10]), true);
                b.set_angvel(Vec3::from_slice(&state[i + 10..i + 13]), true);
                i += BODY_STATE_FLOATS;
            }
            let mut buf = [0.0f32; CTRL_FLOATS];
            buf.copy_from_slice(&state[i..i + CTRL_FLOATS]);
            ctrl_io(&mut ag.ctrl, &mut buf, false);
            i += CTRL_FLOATS;
            ag.status.failures = ag.ctrl.failures;
            for j in 1..NUM_JOINTS {
                if let Some(h) = ag.joints[j] {
                    self.impulse_joints.update_params(h, |d| {
                        d.set_local_frame1(Pose::from_parts(sk.offsets[j], ag.ctrl.tgt_local[j]));
                    });
                }
            }
        }
        Ok(())
    }
}

fn agent_err(a: usize, e: Error) -> Error {
    match e {
        Error::NonFinite(m) => Error::NonFinite(format!("agent {a}: {m}")),
        Error::InvalidArgument(m) => Error::InvalidArgument(format!("agent {a}: {m}")),
        other => other,
    }
}

fn check_vec(v: Vec3, what: &str) -> Result<()> {
    if !v.is_finite() {
        return Err(Error::NonFinite(format!("{what} {v} is not finite")));
    }
    if v.abs().max_element() > MAX_COORDINATE {
        return Err(Error::invalid(format!("{what} {v} is farther than {MAX_COORDINATE} m")));
    }
    Ok(())
}

fn check_quat(q: Quat, j: usize) -> Result<Quat> {
    if !q.is_finite() {
        return Err(Error::NonFinite(format!("rotation of joint {j} is not finite")));
    }
    if q.length_squared() < 1e-12 {
        return Err(Error::invalid(format!("rotation of joint {j} has zero length")));
    }
    Ok(q.normalize())
}

/// Copy the controller state to (`write`) or from a flat buffer of `CTRL_FLOATS` floats.
fn ctrl_io(c: &mut Ctrl, buf: &mut [f32], write: bool) {
    let mut i = 0;
    let v3 = |v: &mut Vec3, buf: &mut [f32], i: &mut usize| {
        if write {
            buf[*i..*i + 3].copy_from_slice(&v.to_array());
        } else {
            *v = Vec3::from_slice(&buf[*i..*i + 3]);
        }
        *i += 3;
    };
    let q24 = |q: &mut [Quat; NUM_JOINTS], buf: &mut [f32], i: &mut usize| {
        for r in q.iter_mut() {
            if write {
                buf[*i..*i + 4].copy_from_slice(&r.to_array());
            } else {
                let x = Quat::from_slice(&buf[*i..*i + 4]);
                *r = if x.length_squared() > 1e-12 { x.normalize() } else { Quat::IDENTITY };
            }
            *i += 4;
        }
    };
    let s1 = |x: &mut f32, buf: &mut [f32], i: &mut usize| {
        if write {
            buf[*i] = *x;
        } else {
            *x = buf[*i];
        }
        *i += 1;
    };
    v3(&mut c.tgt_root, buf, &mut i);
    q24(&mut c.tgt_local, buf, &mut i);
    v3(&mut c.prev_root, buf, &mut i);
    q24(&mut c.prev_local, buf, &mut i);
    let mut f = c.has_prev as u8 as f32;
    s1(&mut f, buf, &mut i);
    c.has_prev = f > 0.5;
    q24(&mut c.ik_global, buf, &mut i);
    let mut f = c.ik_has_prev as u8 as f32;
    s1(&mut f, buf, &mut i);
    c.ik_has_prev = f > 0.5;
    v3(&mut c.out_root, buf, &mut i);
    q24(&mut c.out_local, buf, &mut i);
    v3(&mut c.blend_root, buf, &mut i);
    q24(&mut c.blend_local, buf, &mut i);
    let mut f = c.blend_left as f32;
    s1(&mut f, buf, &mut i);
    c.blend_left = f.max(0.0) as u32;
    let mut f = c.failures as f32;
    s1(&mut f, buf, &mut i);
    c.failures = f.max(0.0) as u32;
    for v in c.tgt_pos.iter_mut().chain(c.prev_pos.iter_mut()) {
        v3(v, buf, &mut i);
    }
    let mut f = c.grounded as u8 as f32;
    s1(&mut f, buf, &mut i);
    c.grounded = f > 0.5;
    debug_assert_eq!(i, CTRL_FLOATS);
}
