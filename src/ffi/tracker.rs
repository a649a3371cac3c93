//! The tracker C ABI (`physiinter_body_model`, `physiinter_tracker`, `physiinter_map_clip`): the
//! physical-mapping body model, the per-tick multi-agent tracker with caller-owned flat buffers
//! and state get/set, and per-clip mapping. Conversion only; the work is `crate::tracker`.

use glam::{Quat, Vec3};

use super::boundary::{guard, guard_value, options_in, sized_out_size, sized_out_write, slice_in, FfiError, FfiResult, Out};
use super::clip::physiinter_clip;
use super::generator::physiinter_report;
use super::handle::{handle_tag, ArcCastPtr, BoxCastPtr, Castable, OwnershipArc, OwnershipBox};
use super::status::physiinter_status;
use crate::skeleton::NUM_JOINTS;
use crate::tracker::{
    map_clip, AgentPose, AgentStatus, BodyModel, PoseOut, Targets, TrackerConfig, World, POSITION_FLOATS,
    ROTATION_FLOATS,
};

/// The humanoid body model of the physical-mapping tracker (24 rigid parts on the standard
/// skeleton, masses, shapes). Shared and read-only: a `const physiinter_body_model*` may be
/// used from several threads at once. Created by `physiinter_body_model_new`, released with
/// `physiinter_body_model_free`; trackers copy what they need, so the model may be freed while
/// trackers made from it live on.
pub struct physiinter_body_model {
    _private: [u8; 0],
}

impl Castable for physiinter_body_model {
    type Ownership = OwnershipArc;
    type RustType = BodyModel;
    const NAME: &'static str = "physiinter_body_model";
    const TAG: u64 = handle_tag(b"body");
}

/// A simulated scene: a ground plane and 1..16 humanoid agents tracking per-tick targets.
///
/// Per-tick buffers are caller-owned flat `float` arrays, agent-major (`[agent][joint][c]`),
/// joints in the order of the standard 24-joint skeleton (`PHYSIINTER_NUM_JOINTS`: the 22
/// SMPL body joints in HumanML3D order, then left_hand, right_hand). Units: metres, seconds,
/// m/s; Y up, ground y = 0. Per agent: root position 3 floats; joint positions 72 floats
/// (global); rotations 96 floats (24 local quaternions `x, y, z, w`, each relative to its
/// parent joint, the root's = its global orientation); root velocity 3 floats.
///
/// OWNED and mutable: one call at a time per tracker. Calls on one tracker must not overlap;
/// an overlapping call (from another thread) is refused with `PHYSIINTER_HANDLE_BUSY` (never a
/// data race). Different trackers may be stepped on different threads at once, and a tracker
/// may move between threads between calls. Created by `physiinter_tracker_new`, released with
/// `physiinter_tracker_free`.
pub struct physiinter_tracker {
    _private: [u8; 0],
}

impl Castable for physiinter_tracker {
    type Ownership = OwnershipBox;
    type RustType = World;
    const NAME: &'static str = "physiinter_tracker";
    const TAG: u64 = handle_tag(b"trak");
}

/// Configuration of the tracker (rates, masses, gains, root and part assist, contacts, failure
/// rule, per-clip smoothing and foot locking): every field of the library's tracker config.
/// Initialise with `physiinter_tracker_config_default` (the library's documented defaults),
/// then change fields; keep `struct_size` as the `_default` macro set it. (A caller built
/// against an older header passes its smaller `struct_size`, e.g. 280 for the layout that
/// ended at `reserved`, or 332 for the one that ended at `reserved2`: the fields it lacks keep
/// the library defaults.) Every
/// value is validated when used (`PHYSIINTER_INVALID_ARGUMENT` / `PHYSIINTER_NON_FINITE`
/// naming the field).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct physiinter_tracker_config {
    /// `sizeof(physiinter_tracker_config)`; lets the struct grow in later versions.
    pub struct_size: u32,
    /// Internal physics rate, Hz (10..2000). A tick of `dt` seconds runs
    /// `max(1, round(dt * physics_hz))` physics steps.
    pub physics_hz: f32,
    /// Solver iterations (substeps) per physics step (1..64); see `solver_pgs_iterations`.
    pub solver_iterations: u32,
    /// Rotational inertia added to every body part, kg·m² (0..10).
    pub armature: f32,
    /// Gravity, m/s², pointing −Y (0..100).
    pub gravity: f32,
    /// Total body mass, kg (1..1000). Used by `physiinter_body_model_new`; a tracker uses the
    /// mass of the model it is given.
    pub body_mass: f32,
    /// Friction coefficient of body parts and the ground (0..10).
    pub friction: f32,
    /// Friction coefficient of the feet, combined with the ground's by the maximum (0..10).
    pub foot_friction: f32,
    /// Multiplier on every joint gain (0..100).
    pub gain_scale: f32,
    /// Root assist: pelvis position stiffness, 1/s² (acceleration per metre of error).
    pub root_kp: f32,
    /// Root assist: damping toward the target root velocity, 1/s.
    pub root_kd: f32,
    /// Root assist: largest horizontal force, fraction of body weight.
    pub root_max_horizontal: f32,
    /// Root assist: largest upward force, fraction of body weight (below 1, so the assist can
    /// never hold a body in the air).
    pub root_max_up: f32,
    /// Root assist: largest downward force, fraction of body weight.
    pub root_max_down: f32,
    /// Root assist: orientation stiffness, 1/s².
    pub root_rot_kp: f32,
    /// Root assist: orientation damping, 1/s.
    pub root_rot_kd: f32,
    /// Root assist: largest torque, N·m.
    pub root_max_torque: f32,
    /// Failure rule: mean joint position error above this, metres.
    pub fail_mean_error: f32,
    /// Failure rule: head this much lower than the target's head, metres.
    pub fail_head_drop: f32,
    /// Ticks over which the output blends back to the tracked pose after a failure (0..10000).
    pub recovery_blend_ticks: u32,
    /// Clearance above the ground when an agent is placed (reset, recovery), metres (0..1).
    pub placement_clearance: f32,
    /// Joint-motor stiffness per joint, N·m/rad, index = skeleton joint (joint 0, the root, is
    /// unused); multiplied by `gain_scale`.
    pub joint_kp: [f32; 24],
    /// Joint-motor damping per joint, N·m·s/rad (same indexing as `joint_kp`).
    pub joint_kd: [f32; 24],
    /// 1 = feed the target joint velocity to the motors, 0 = position targets only.
    pub velocity_feedforward: u8,
    /// Must be zero.
    pub reserved: [u8; 3],
    // Fields below were added after the first layout (which ended here, at 280 bytes): an
    // older caller's smaller struct gets the defaults for them (see `options_in`).
    /// Part assist: share of the horizontal assist that pulls every part toward its own target
    /// position (1) instead of moving the whole body with the pelvis error (0) (0..1).
    pub part_assist: f32,
    /// Part assist, vertical: share of each part's vertical pull toward its target height
    /// applied as a pure couple, which straightens the posture but cannot lift (0..1).
    pub part_vertical: f32,
    /// Multiplier of the horizontal part assist on the ankle and toe parts, so planted feet
    /// hold (0..100).
    pub foot_assist_gain: f32,
    /// Contact margin, metres (0..1): a part this close to another person's part gets no
    /// horizontal assist toward that person (contacts push instead).
    pub contact_margin: f32,
    /// Height of the simulated ground's surface above y = 0, metres (−0.05..0.05); offsets
    /// the few millimetres a loaded body sinks into rapier's soft contacts.
    pub ground_lift: f32,
    /// Stiffness of contacts with the ground, as the soft contact's natural frequency, Hz
    /// (1..100000).
    pub ground_contact_hz: f32,
    /// Stiffness of contacts between people, as the soft contact's natural frequency, Hz
    /// (1..100000).
    pub body_contact_hz: f32,
    /// Per-clip mapping only: standard deviation, frames, of the zero-phase Gaussian smoothing
    /// of the simulated root and local rotations (0..30; 0 disables).
    pub clip_smoothing_frames: f32,
    /// Per-clip mapping only: foot locking. A target ankle or toe moving horizontally slower
    /// than this, m/s, for at least 3 frames while the simulated foot is on the ground is held
    /// in place, the leg re-solved by two-bone IK (0..100; 0 disables).
    pub foot_lock_speed: f32,
    /// Per-clip foot locking: the simulated foot is on the ground when the lowest point of its
    /// foot spheres is below this height, metres (0..1).
    pub foot_lock_height: f32,
    /// Per-clip foot locking: frames over which a hold blends in and out (0..30).
    pub foot_lock_blend_frames: f32,
    /// Projected Gauss–Seidel passes per solver iteration (1..64).
    pub solver_pgs_iterations: u32,
    /// 1 = output pose solved by IK from the simulated part positions (planted simulated feet
    /// stay planted), 0 = the simulated local rotations as they are.
    pub output_from_positions: u8,
    /// Must be zero.
    pub reserved2: [u8; 3],
    /// Largest upward root-assist force while no part of the agent touches the ground, as a
    /// fraction of body weight (0..0.999; default 0: an airborne body falls as it should).
    /// (Added after the 332-byte layout that ended at `reserved2`.)
    pub root_max_up_airborne: f32,
}

/// A C boolean field of the config: 0 or 1, anything else an error naming the field.
fn flag(name: &str, v: u8) -> FfiResult<bool> {
    match v {
        0 => Ok(false),
        1 => Ok(true),
        _ => Err(FfiError::invalid(format!("config->{name} must be 0 or 1, got {v}"))),
    }
}

/// A reserved field of the config, which must be zero.
fn zero(name: &str, bytes: &[u8]) -> FfiResult<()> {
    if bytes.iter().all(|&b| b == 0) {
        Ok(())
    } else {
        Err(FfiError::invalid(format!("config->{name} must be zero")))
    }
}

impl Default for physiinter_tracker_config {
    fn default() -> Self {
        Self::from_rust(&TrackerConfig::default())
    }
}

impl physiinter_tracker_config {
    fn from_rust(c: &TrackerConfig) -> Self {
        physiinter_tracker_config {
            struct_size: std::mem::size_of::<physiinter_tracker_config>() as u32,
            physics_hz: c.physics_hz,
            solver_iterations: c.solver_iterations.min(u32::MAX as usize) as u32,
            armature: c.armature,
            gravity: c.gravity,
            body_mass: c.body_mass,
            friction: c.friction,
            foot_friction: c.foot_friction,
            gain_scale: c.gain_scale,
            root_kp: c.root_kp,
            root_kd: c.root_kd,
            root_max_horizontal: c.root_max_horizontal,
            root_max_up: c.root_max_up,
            root_max_down: c.root_max_down,
            root_rot_kp: c.root_rot_kp,
            root_rot_kd: c.root_rot_kd,
            root_max_torque: c.root_max_torque,
            fail_mean_error: c.fail_mean_error,
            fail_head_drop: c.fail_head_drop,
            recovery_blend_ticks: c.recovery_blend_ticks,
            placement_clearance: c.placement_clearance,
            joint_kp: c.gains.map(|g| g.kp),
            joint_kd: c.gains.map(|g| g.kd),
            velocity_feedforward: c.velocity_feedforward as u8,
            reserved: [0; 3],
            part_assist: c.part_assist,
            part_vertical: c.part_vertical,
            foot_assist_gain: c.foot_assist_gain,
            contact_margin: c.contact_margin,
            ground_lift: c.ground_lift,
            ground_contact_hz: c.ground_contact_hz,
            body_contact_hz: c.body_contact_hz,
            clip_smoothing_frames: c.clip_smoothing_frames,
            foot_lock_speed: c.foot_lock_speed,
            foot_lock_height: c.foot_lock_height,
            foot_lock_blend_frames: c.foot_lock_blend_frames,
            solver_pgs_iterations: c.solver_pgs_iterations.min(u32::MAX as usize) as u32,
            output_from_positions: c.output_from_positions as u8,
            reserved2: [0; 3],
            root_max_up_airborne: c.root_max_up_airborne,
        }
    }

    /// The Rust config: the library defaults with every field of the C struct written over
    /// them, validated (`TrackerConfig::validate`). (Starting from the defaults keeps this
    /// compiling when the tracker gains a field; `c_struct_exposes_every_tracker_config_field`
    /// then fails until the field is exposed here.)
    fn to_rust(self) -> FfiResult<TrackerConfig> {
        let velocity_feedforward = flag("velocity_feedforward", self.velocity_feedforward)?;
        zero("reserved", &self.reserved)?;
        let output_from_positions = flag("output_from_positions", self.output_from_positions)?;
        zero("reserved2", &self.reserved2)?;
        let mut c = TrackerConfig::default();
        c.physics_hz = self.physics_hz;
        c.solver_iterations = self.solver_iterations as usize;
        c.armature = self.armature;
        c.gravity = self.gravity;
        c.body_mass = self.body_mass;
        c.friction = self.friction;
        c.foot_friction = self.foot_friction;
        c.gain_scale = self.gain_scale;
        c.root_kp = self.root_kp;
        c.root_kd = self.root_kd;
        c.root_max_horizontal = self.root_max_horizontal;
        c.root_max_up = self.root_max_up;
        c.root_max_down = self.root_max_down;
        c.root_rot_kp = self.root_rot_kp;
        c.root_rot_kd = self.root_rot_kd;
        c.root_max_torque = self.root_max_torque;
        c.fail_mean_error = self.fail_mean_error;
        c.fail_head_drop = self.fail_head_drop;
        c.recovery_blend_ticks = self.recovery_blend_ticks;
        c.placement_clearance = self.placement_clearance;
        for (j, g) in c.gains.iter_mut().enumerate() {
            g.kp = self.joint_kp[j];
            g.kd = self.joint_kd[j];
        }
        c.velocity_feedforward = velocity_feedforward;
        c.part_assist = self.part_assist;
        c.part_vertical = self.part_vertical;
        c.foot_assist_gain = self.foot_assist_gain;
        c.contact_margin = self.contact_margin;
        c.ground_lift = self.ground_lift;
        c.ground_contact_hz = self.ground_contact_hz;
        c.body_contact_hz = self.body_contact_hz;
        c.clip_smoothing_frames = self.clip_smoothing_frames;
        c.foot_lock_speed = self.foot_lock_speed;
        c.foot_lock_height = self.foot_lock_height;
        c.foot_lock_blend_frames = self.foot_lock_blend_frames;
        c.solver_pgs_iterations = self.solver_pgs_iterations as usize;
        c.output_from_positions = output_from_positions;
        c.root_max_up_airborne = self.root_max_up_airborne;
        c.validate()?;
        Ok(c)
    }
}

/// Read an optional config argument: NULL = the defaults.
unsafe fn config_in(ptr: *const physiinter_tracker_config) -> FfiResult<TrackerConfig> {
    unsafe { options_in(ptr, "config") }?.to_rust()
}

/// What happened to one agent in the last tick, plus running totals since its last reset;
/// filled by `physiinter_tracker_status`.
///
/// Set `struct_size = sizeof(physiinter_agent_status)` before the call; the library fills the
/// fields that fit in `struct_size` bytes and stores the number of bytes filled back in
/// `struct_size` (so older and newer callers both work).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct physiinter_agent_status {
    /// In: `sizeof(physiinter_agent_status)` as the caller knows it. Out: the bytes filled.
    pub struct_size: u32,
    /// Mean joint distance between the simulated body and the target at the end of the last
    /// tick, metres.
    pub mean_error_m: f32,
    /// 1 when the agent failed in the last tick (drifted or fell) and was put back on its
    /// target, else 0.
    pub failed: u8,
    /// 1 while the output blends back from a failure (the tick counts as affected), else 0.
    pub recovering: u8,
    /// Zero.
    pub reserved: [u8; 2],
    /// Root-assist force of the last physics step, fraction of body weight (magnitude).
    pub assist_force_fraction: f32,
    /// Upward root-assist force of the last physics step, fraction of body weight.
    pub assist_up_fraction: f32,
    /// Root-assist torque of the last physics step, N·m.
    pub assist_torque_nm: f32,
    /// Failures since the agent's last reset.
    pub failures: u32,
    /// Zero.
    pub reserved2: u32,
    /// Physics steps since the agent's last reset.
    pub steps: u64,
    /// Mean over those steps of the assist force fraction (0 before the first step).
    pub mean_assist_force_fraction: f64,
    /// Mean over those steps of the upward assist fraction.
    pub mean_assist_up_fraction: f64,
    /// Mean over those steps of the assist torque, N·m.
    pub mean_assist_torque_nm: f64,
}

impl From<&AgentStatus> for physiinter_agent_status {
    fn from(s: &AgentStatus) -> Self {
        let n = s.steps.max(1) as f64;
        physiinter_agent_status {
            struct_size: std::mem::size_of::<physiinter_agent_status>() as u32,
            mean_error_m: s.mean_error_m,
            failed: s.failed as u8,
            recovering: s.recovering as u8,
            reserved: [0; 2],
            assist_force_fraction: s.assist_force_fraction,
            assist_up_fraction: s.assist_up_fraction,
            assist_torque_nm: s.assist_torque_nm,
            failures: s.failures,
            reserved2: 0,
            steps: s.steps,
            mean_assist_force_fraction: s.assist_force_sum / n,
            mean_assist_up_fraction: s.assist_up_sum / n,
            mean_assist_torque_nm: s.assist_torque_sum / n,
        }
    }
}

/// Write the library's default tracker configuration into `*out` (`struct_size` set; the
/// values are `TrackerConfig::default()` of this library build). Thread-safe.
///
/// Writes the library's full current struct (`sizeof` as this library defines it): a program built
/// against an older, smaller header would have memory past its struct overwritten. Kept for
/// programs already built; new code calls `physiinter_tracker_config_default_sized` — the header's
/// macro `physiinter_tracker_config_default(out)` does that with `sizeof *(out)`, so prefer the
/// macro.
#[no_mangle]
pub unsafe extern "C" fn physiinter_tracker_config_default(
    out: *mut physiinter_tracker_config,
) -> physiinter_status {
    guard("physiinter_tracker_config_default", || {
        let out = unsafe { Out::new(out, "out") }?;
        out.write(physiinter_tracker_config::default());
        Ok(())
    })
}

/// Write the default tracker configuration (see `physiinter_tracker_config_default`) into the
/// caller's `*out`, which holds `size` bytes — pass `sizeof *out` as the caller's header defines
/// `physiinter_tracker_config` (the macro `physiinter_tracker_config_default(out)` does). At most
/// `size` bytes are written: the first `min(size, sizeof)` bytes of the defaults, with
/// `struct_size` set to that count, so a program built against an older, smaller struct gets the
/// fields it knows and nothing past them, and the struct is then accepted as it is by the functions
/// that read it (the fields it lacks get the defaults); a larger `size` gets this library's whole
/// struct (`struct_size` = this library's size, the bytes beyond untouched). `out` NULL gives
/// `PHYSIINTER_NULL_ARGUMENT`, a misaligned `out` `PHYSIINTER_INVALID_ARGUMENT`, a `size` below 4
/// or ending inside a field (for a size below this library's, not a multiple of the struct's
/// alignment) `PHYSIINTER_INVALID_STRUCT_SIZE`; nothing is written then. Thread-safe.
#[no_mangle]
pub unsafe extern "C" fn physiinter_tracker_config_default_sized(
    out: *mut physiinter_tracker_config,
    size: usize,
) -> physiinter_status {
    guard("physiinter_tracker_config_default_sized", || unsafe {
        super::boundary::defaults_out(out, size, "physiinter_tracker_config", |v, n| v.struct_size = n)
    })
}

/// `sizeof(physiinter_tracker_config)` as this library defines it (for bindings that cannot
/// include the header). Thread-safe.
#[no_mangle]
pub extern "C" fn physiinter_tracker_config_size() -> usize {
    std::mem::size_of::<physiinter_tracker_config>()
}

/// `sizeof(physiinter_agent_status)` as this library defines it (for bindings that cannot
/// include the header). Thread-safe.
#[no_mangle]
pub extern "C" fn physiinter_agent_status_size() -> usize {
    std::mem::size_of::<physiinter_agent_status>()
}

/// Build the standard humanoid body model for `config` (NULL = defaults; its `body_mass` sets
/// the mass). On success `*out_model` receives a new shared model (free it with
/// `physiinter_body_model_free`). Thread-safe.
#[no_mangle]
pub unsafe extern "C" fn physiinter_body_model_new(
    config: *const physiinter_tracker_config,
    out_model: *mut *const physiinter_body_model,
) -> physiinter_status {
    guard("physiinter_body_model_new", || {
        let out = unsafe { Out::new(out_model, "out_model") }?;
        let cfg = unsafe { config_in(config) }?;
        let model = BodyModel::standard(&cfg)?;
        out.write(physiinter_body_model::new_arc(model));
        Ok(())
    })
}

/// Release the caller's reference to a body model. NULL is a no-op. Thread-safe.
#[no_mangle]
pub unsafe extern "C" fn physiinter_body_model_free(model: *const physiinter_body_model) {
    guard_value("physiinter_body_model_free", (), || unsafe { physiinter_body_model::free_arc(model) })
}

/// Create a tracker: a ground plane plus `agents` (1..16) humanoids of `model`, standing in
/// the rest pose 2 m apart along X, simulated with `config` (NULL = defaults). All memory is
/// allocated here (every contact pair the scene can have, and the physics solver's buffers,
/// sized by a few ticks that are then undone); stepping does not allocate. On success
/// `*out_tracker` receives the tracker
/// (free it with `physiinter_tracker_free`). Thread-safe (the new tracker is owned: see
/// `physiinter_tracker`).
#[no_mangle]
pub unsafe extern "C" fn physiinter_tracker_new(
    model: *const physiinter_body_model,
    config: *const physiinter_tracker_config,
    agents: u32,
    out_tracker: *mut *mut physiinter_tracker,
) -> physiinter_status {
    guard("physiinter_tracker_new", || {
        let out = unsafe { Out::new(out_tracker, "out_tracker") }?;
        let model = unsafe { physiinter_body_model::arc_clone(model, "model") }?;
        let cfg = unsafe { config_in(config) }?;
        let world = World::new(&model, &cfg, agents as usize)?;
        out.write(physiinter_tracker::new_box(world));
        Ok(())
    })
}

/// Number of agents of the tracker into `*out_agents`.
#[no_mangle]
pub unsafe extern "C" fn physiinter_tracker_agents(
    tracker: *mut physiinter_tracker,
    out_agents: *mut u32,
) -> physiinter_status {
    guard("physiinter_tracker_agents", || {
        let w = unsafe { physiinter_tracker::box_ref(tracker, "tracker") }?;
        let out = unsafe { Out::new(out_agents, "out_agents") }?;
        out.write(w.agents() as u32);
        Ok(())
    })
}

/// An input buffer of exactly `expected` floats.
unsafe fn floats_in<'a>(ptr: *const f32, len: usize, expected: usize, name: &str) -> FfiResult<&'a [f32]> {
    if len != expected {
        return Err(FfiError::invalid(format!("`{name}` holds {len} floats, expected {expected}")));
    }
    unsafe { slice_in(ptr, len, name) }
}

/// Check an output buffer of `len` floats that must hold at least `needed` (only the first
/// `needed` are written); no reference is made yet (see [`out_slice`]).
fn check_out(ptr: *mut f32, len: usize, needed: usize, name: &str) -> FfiResult<()> {
    if ptr.is_null() {
        return Err(FfiError::null(name));
    }
    if !ptr.is_aligned() {
        return Err(FfiError::invalid(format!("buffer `{name}` is misaligned")));
    }
    if len < needed {
        return Err(FfiError::buffer_too_small(name, needed, len));
    }
    Ok(())
}

/// The first `needed` floats of an output buffer checked by [`check_out`].
///
/// # Safety
/// `ptr` must be valid for writes of `needed` floats for `'a` and not aliased.
unsafe fn out_slice<'a>(ptr: *mut f32, needed: usize) -> &'a mut [f32] {
    if needed == 0 {
        return &mut [];
    }
    // SAFETY: non-NULL and aligned (check_out), valid and unaliased (caller contract; overlap
    // with the call's other buffers is refused by check_disjoint first).
    unsafe { std::slice::from_raw_parts_mut(ptr, needed) }
}

fn byte_range(p: *const f32, n: usize) -> (usize, usize) {
    let a = p as usize;
    (a, a + n * std::mem::size_of::<f32>())
}

/// Refuse buffers that overlap (outputs with each other or with an input): Rust may not hold
/// a mutable and another reference to the same memory, and the results would be garbage.
fn check_disjoint(bufs: &[(&str, *const f32, usize, bool)]) -> FfiResult<()> {
    for (i, a) in bufs.iter().enumerate() {
        for b in &bufs[i + 1..] {
            if !(a.3 || b.3) || a.2 == 0 || b.2 == 0 {
                continue; // two inputs may share memory
            }
            let (a0, a1) = byte_range(a.1, a.2);
            let (b0, b1) = byte_range(b.1, b.2);
            if a0 < b1 && b0 < a1 {
                return Err(FfiError::invalid(format!("buffers `{}` and `{}` overlap", a.0, b.0)));
            }
        }
    }
    Ok(())
}

/// Place `agent` (0-based) in a pose: `root` = pelvis position (3 floats, m), `local` = the 24
/// local rotations (96 floats, quaternions `x, y, z, w`; normalized, zero length is an error;
/// the root's is its global orientation), `root_velocity` = pelvis velocity (3 floats, m/s) or
/// NULL (with `root_velocity_len` 0) for rest. The body is lifted so no part is below the
/// ground; the agent's targets become this pose and its failure counters restart. Bad input
/// (wrong lengths, NaN, zero quaternions, coordinates beyond 10 km, agent out of range) gives
/// an error and leaves the tracker exactly as it was.
#[no_mangle]
pub unsafe extern "C" fn physiinter_tracker_reset(
    tracker: *mut physiinter_tracker,
    agent: u32,
    root: *const f32,
    root_len: usize,
    local: *const f32,
    local_len: usize,
    root_velocity: *const f32,
    root_velocity_len: usize,
) -> physiinter_status {
    guard("physiinter_tracker_reset", || {
        let mut w = unsafe { physiinter_tracker::box_mut(tracker, "tracker") }?;
        let root = unsafe { floats_in(root, root_len, 3, "root") }?;
        let local = unsafe { floats_in(local, local_len, ROTATION_FLOATS, "local") }?;
        let vel = if root_velocity.is_null() && root_velocity_len == 0 {
            Vec3::ZERO
        } else {
            Vec3::from_slice(unsafe { floats_in(root_velocity, root_velocity_len, 3, "root_velocity") }?)
        };
        let mut q = [Quat::IDENTITY; NUM_JOINTS];
        for (j, qj) in q.iter_mut().enumerate() {
            *qj = Quat::from_slice(&local[4 * j..4 * j + 4]);
        }
        let pose = AgentPose { root: Vec3::from_slice(root), local: q, root_velocity: vel };
        w.reset(agent as usize, &pose)?;
        Ok(())
    })
}

/// Shared body of the two step functions.
#[allow(clippy::too_many_arguments)]
unsafe fn step_impl(
    tracker: *mut physiinter_tracker,
    inputs: [(&str, *const f32, usize, usize); 2],
    n_inputs: usize,
    dt: f32,
    out_positions: *mut f32,
    out_positions_len: usize,
    out_local: *mut f32,
    out_local_len: usize,
    out_root_velocity: *mut f32,
    out_root_velocity_len: usize,
) -> FfiResult<()> {
    let mut w = unsafe { physiinter_tracker::box_mut(tracker, "tracker") }?;
    let n = w.agents();
    let mut ins: [&[f32]; 2] = [&[], &[]];
    for (i, (name, p, len, per_agent)) in inputs.iter().take(n_inputs).enumerate() {
        ins[i] = unsafe { floats_in(*p, *len, per_agent * n, name) }?;
    }
    let needed = [POSITION_FLOATS * n, ROTATION_FLOATS * n, 3 * n];
    check_out(out_positions, out_positions_len, needed[0], "out_positions")?;
    check_out(out_local, out_local_len, needed[1], "out_local")?;
    check_out(out_root_velocity, out_root_velocity_len, needed[2], "out_root_velocity")?;
    check_disjoint(&[
        (inputs[0].0, ins[0].as_ptr(), ins[0].len(), false),
        (inputs[1].0, ins[1].as_ptr(), ins[1].len(), false),
        ("out_positions", out_positions, needed[0], true),
        ("out_local", out_local, needed[1], true),
        ("out_root_velocity", out_root_velocity, needed[2], true),
    ])?;
    let pos = unsafe { out_slice(out_positions, needed[0]) };
    let loc = unsafe { out_slice(out_local, needed[1]) };
    let vel = unsafe { out_slice(out_root_velocity, needed[2]) };
    let targets = if n_inputs == 2 {
        Targets::Rotations { root: ins[0], local: ins[1] }
    } else {
        Targets::Positions { joints: ins[0] }
    };
    let mut out = PoseOut { positions: pos, local: loc, root_velocity: vel };
    w.step(&targets, dt, &mut out)?;
    Ok(())
}

/// Advance every agent by `dt` seconds (0 < dt <= 0.5) toward rotation-based targets and write
/// the simulated poses. Inputs, agent-major: `root` = `3 * agents` floats (pelvis positions,
/// m), `local` = `96 * agents` floats (24 local rotations per agent, quaternions `x, y, z, w`,
/// normalized here, zero length is an error; joint order = the standard 24-joint skeleton; the
/// root's rotation is its global orientation). Outputs (caller-owned, at least the sizes given;
/// only those floats are written, and only on success): `out_positions` = `72 * agents` (24
/// global joint positions, m, Y up), `out_local` = `96 * agents` (local rotations, same layout
/// as `local`), `out_root_velocity` = `3 * agents` (pelvis velocity, m/s). Each `*_len` is the
/// buffer's length in floats; inputs must have exactly the size given (else
/// `PHYSIINTER_INVALID_ARGUMENT`), outputs at least (else `PHYSIINTER_BUFFER_TOO_SMALL`);
/// output buffers must not overlap each other or the inputs. Runs `max(1, round(dt *
/// physics_hz))` physics steps with targets interpolated from the previous tick's. A target
/// far from the body (a teleport) is handled as a failure and recovery, see
/// `physiinter_tracker_status`. On any error the tracker is left exactly as it was. Does not
/// allocate.
#[no_mangle]
pub unsafe extern "C" fn physiinter_tracker_step_rotations(
    tracker: *mut physiinter_tracker,
    root: *const f32,
    root_len: usize,
    local: *const f32,
    local_len: usize,
    dt: f32,
    out_positions: *mut f32,
    out_positions_len: usize,
    out_local: *mut f32,
    out_local_len: usize,
    out_root_velocity: *mut f32,
    out_root_velocity_len: usize,
) -> physiinter_status {
    guard("physiinter_tracker_step_rotations", || unsafe {
        step_impl(
            tracker,
            [("root", root, root_len, 3), ("local", local, local_len, ROTATION_FLOATS)],
            2,
            dt,
            out_positions,
            out_positions_len,
            out_local,
            out_local_len,
            out_root_velocity,
            out_root_velocity_len,
        )
    })
}

/// Like `physiinter_tracker_step_rotations` but with position-based targets: `joints` =
/// `72 * agents` floats (24 global joint positions per agent, m, agent-major, standard joint
/// order); the tracker solves the local rotations by inverse kinematics. Same outputs, rules
/// and guarantees. Does not allocate.
#[no_mangle]
pub unsafe extern "C" fn physiinter_tracker_step_positions(
    tracker: *mut physiinter_tracker,
    joints: *const f32,
    joints_len: usize,
    dt: f32,
    out_positions: *mut f32,
    out_positions_len: usize,
    out_local: *mut f32,
    out_local_len: usize,
    out_root_velocity: *mut f32,
    out_root_velocity_len: usize,
) -> physiinter_status {
    guard("physiinter_tracker_step_positions", || unsafe {
        step_impl(
            tracker,
            [("joints", joints, joints_len, POSITION_FLOATS), ("", std::ptr::null(), 0, 0)],
            1,
            dt,
            out_positions,
            out_positions_len,
            out_local,
            out_local_len,
            out_root_velocity,
            out_root_velocity_len,
        )
    })
}

/// Number of floats in a state snapshot of this tracker into `*out_len` (depends on the
/// number of agents).
#[no_mangle]
pub unsafe extern "C" fn physiinter_tracker_state_size(
    tracker: *mut physiinter_tracker,
    out_len: *mut usize,
) -> physiinter_status {
    guard("physiinter_tracker_state_size", || {
        let w = unsafe { physiinter_tracker::box_ref(tracker, "tracker") }?;
        let out = unsafe { Out::new(out_len, "out_len") }?;
        out.write(w.state_len());
        Ok(())
    })
}

/// Copy a snapshot of the simulation state (bodies and controller; for rollback or scrubbing)
/// into `buf` (`len` floats, at least `physiinter_tracker_state_size`); `*out_written` receives
/// the number of floats. `buf == NULL && len == 0` only stores the size. The snapshot is an
/// opaque float array: restore it with `physiinter_tracker_set_state` on a tracker with the
/// same agent count. The solver's warm-start caches are not included, so a replay from a
/// snapshot is close to, not bitwise equal to, the original run. Does not allocate.
#[no_mangle]
pub unsafe extern "C" fn physiinter_tracker_get_state(
    tracker: *mut physiinter_tracker,
    buf: *mut f32,
    len: usize,
    out_written: *mut usize,
) -> physiinter_status {
    guard("physiinter_tracker_get_state", || {
        let w = unsafe { physiinter_tracker::box_ref(tracker, "tracker") }?;
        let written = unsafe { Out::new(out_written, "out_written") }?;
        let n = w.state_len();
        if buf.is_null() && len == 0 {
            written.write(n);
            return Ok(());
        }
        check_out(buf, len, n, "buf")?;
        w.get_state(unsafe { out_slice(buf, n) })?;
        written.write(n);
        Ok(())
    })
}

/// Restore a snapshot from `physiinter_tracker_get_state` (`len` must equal
/// `physiinter_tracker_state_size`). Validated first (length, finite values, non-zero
/// quaternions): on error the tracker is unchanged.
#[no_mangle]
pub unsafe extern "C" fn physiinter_tracker_set_state(
    tracker: *mut physiinter_tracker,
    state: *const f32,
    len: usize,
) -> physiinter_status {
    guard("physiinter_tracker_set_state", || {
        let mut w = unsafe { physiinter_tracker::box_mut(tracker, "tracker") }?;
        let n = w.state_len();
        let s = unsafe { floats_in(state, len, n, "state") }?;
        w.set_state(s)?;
        Ok(())
    })
}

/// Status of `agent` after the last tick into `*out` (set `out->struct_size` first, see
/// `physiinter_agent_status`; at least 8 bytes).
#[no_mangle]
pub unsafe extern "C" fn physiinter_tracker_status(
    tracker: *mut physiinter_tracker,
    agent: u32,
    out: *mut physiinter_agent_status,
) -> physiinter_status {
    guard("physiinter_tracker_status", || {
        let w = unsafe { physiinter_tracker::box_ref(tracker, "tracker") }?;
        let size = unsafe { sized_out_size(out, "physiinter_agent_status") }?;
        let s = w.status(agent as usize)?;
        // SAFETY: `out` was checked by `sized_out_size`; the caller's struct holds `size` bytes.
        unsafe { sized_out_write(out, physiinter_agent_status::from(&s), size, |v, n| v.struct_size = n) };
        Ok(())
    })
}

/// Release a tracker. NULL is a no-op; a tracker in use by another call is left alone.
#[no_mangle]
pub unsafe extern "C" fn physiinter_tracker_free(tracker: *mut physiinter_tracker) {
    guard_value("physiinter_tracker_free", (), || unsafe { physiinter_tracker::free_box(tracker) })
}

/// Map a whole clip (1..16 persons, 5..1000 fps): simulate its persons tracking it at the
/// clip's frame rate with `model` and `config` (NULL = defaults), and return the corrected
/// clip in `*out_clip` (same persons, frames and fps; positions, velocities and rotations
/// agree; free with `physiinter_clip_free`) and, if `out_report` is not NULL, a report in
/// `*out_report` (free with `physiinter_report_free`; read with `physiinter_report_json`: one
/// JSON object with `before` and `after` (each with the keys of `physiinter metrics --json`),
/// `tracking_error_mm`, `success_rate`, `realtime_factor`, `failed_frames`, `recoveries`,
/// `assist`, …). Runs on the calling thread; thread-safe (the inputs are shared handles).
#[no_mangle]
pub unsafe extern "C" fn physiinter_map_clip(
    model: *const physiinter_body_model,
    config: *const physiinter_tracker_config,
    clip: *const physiinter_clip,
    out_clip: *mut *const physiinter_clip,
    out_report: *mut *const physiinter_report,
) -> physiinter_status {
    guard("physiinter_map_clip", || {
        // Hold references for the call: a host thread freeing them meanwhile cannot free them.
        let model = unsafe { physiinter_body_model::arc_clone(model, "model") }?;
        let clip = unsafe { physiinter_clip::arc_clone(clip, "clip") }?;
        let out = unsafe { Out::new(out_clip, "out_clip") }?;
        let out_rep = unsafe { Out::optional(out_report, "out_report") }?;
        let cfg = unsafe { config_in(config) }?;
        let (mapped, report) = map_clip(&model, &cfg, &clip)?;
        if let Some(o) = out_rep {
            let json = serde_json::to_string(&report)
                .map_err(|e| FfiError::from(crate::Error::Runtime(format!("report not serializable: {e}"))))?;
            o.write(physiinter_report::new_arc(json));
        }
        out.write(physiinter_clip::new_arc(mapped));
        Ok(())
    })
}

// The per-joint arrays of the config are spelled `[f32; 24]` so the header reads `float x[24]`.
const _: () = assert!(NUM_JOINTS == 24);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn config_round_trips_through_the_c_struct() {
        let c = physiinter_tracker_config::default();
        assert_eq!(c.to_rust().unwrap(), TrackerConfig::default());
        let mut bad = c;
        bad.root_max_up = 1.2;
        assert!(bad.to_rust().is_err());
        let mut bad = c;
        bad.velocity_feedforward = 2;
        assert!(bad.to_rust().is_err());
    }

    /// A config with every field away from its default survives Rust → C → Rust unchanged, so
    /// no field is dropped by `from_rust` or `to_rust`.
    #[test]
    fn non_default_config_round_trips_field_by_field() {
        let d = TrackerConfig::default();
        let mut r = d.clone();
        r.physics_hz = 120.0;
        r.solver_iterations = 5;
        r.solver_pgs_iterations = 2;
        r.armature = 0.07;
        r.gravity = 9.5;
        r.body_mass = 65.0;
        r.friction = 0.9;
        r.foot_friction = 1.3;
        for (j, g) in r.gains.iter_mut().enumerate() {
            g.kp = 100.0 + j as f32;
            g.kd = 10.0 + j as f32;
        }
        r.gain_scale = 1.1;
        r.velocity_feedforward = false;
        r.root_kp = 250.0;
        r.root_kd = 30.0;
        r.root_max_horizontal = 2.5;
        r.root_max_up = 0.6;
        r.root_max_down = 0.25;
        r.part_assist = 0.75;
        r.output_from_positions = false;
        r.clip_smoothing_frames = 1.25;
        r.foot_lock_speed = 0.4;
        r.foot_lock_height = 0.04;
        r.foot_lock_blend_frames = 3.0;
        r.foot_assist_gain = 2.5;
        r.contact_margin = 0.02;
        r.part_vertical = 0.5;
        r.ground_lift = 0.003;
        r.ground_contact_hz = 500.0;
        r.body_contact_hz = 70.0;
        r.root_rot_kp = 110.0;
        r.root_rot_kd = 18.0;
        r.root_max_torque = 350.0;
        r.fail_mean_error = 0.4;
        r.fail_head_drop = 0.45;
        r.recovery_blend_ticks = 12;
        r.placement_clearance = 0.003;
        r.root_max_up_airborne = 0.2;
        r.validate().unwrap();
        // Every field of `r` differs from the default (serde sees them all), so an unmapped
        // field would come back as its default and fail the comparison below.
        let (dv, rv) = (serde_json::to_value(&d).unwrap(), serde_json::to_value(&r).unwrap());
        for (k, v) in dv.as_object().unwrap() {
            assert_ne!(&rv[k], v, "field {k} is not changed by this test");
        }
        let back = physiinter_tracker_config::from_rust(&r).to_rust().unwrap();
        assert_eq!(back, r);
    }

    /// Every `TrackerConfig` field (serde's view of it, `gains` = `joint_kp` + `joint_kd`) is a
    /// field of the C struct in the generated header, and the header has no unknown fields.
    #[test]
    fn c_struct_exposes_every_tracker_config_field() {
        let header = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/include/physiinter.h"));
        let body = header
            .split("typedef struct physiinter_tracker_config {")
            .nth(1)
            .and_then(|rest| rest.split("} physiinter_tracker_config;").next())
            .expect("physiinter_tracker_config missing from include/physiinter.h");
        let c_fields: Vec<&str> = body
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty() && !l.starts_with("//"))
            .map(|l| l.trim_end_matches(';').split_whitespace().last().unwrap())
            .map(|f| f.split('[').next().unwrap())
            .collect();
        let mut expected: Vec<String> = vec![];
        for k in serde_json::to_value(TrackerConfig::default()).unwrap().as_object().unwrap().keys() {
            if k == "gains" {
                expected.extend(["joint_kp".to_string(), "joint_kd".to_string()]);
            } else {
                expected.push(k.clone());
            }
        }
        for k in &expected {
            assert!(c_fields.contains(&k.as_str()), "TrackerConfig::{k} is not in physiinter_tracker_config");
        }
        for f in &c_fields {
            let layout = *f == "struct_size" || f.starts_with("reserved");
            assert!(layout || expected.iter().any(|k| k == f), "C field {f} is not a TrackerConfig field");
        }
    }

    /// A caller built against the first layout (280 bytes, ending at `reserved`) still works:
    /// what follows in memory is ignored and the newer fields keep their defaults.
    #[test]
    fn older_smaller_config_gets_defaults_for_the_newer_fields() {
        let old_size = std::mem::offset_of!(physiinter_tracker_config, part_assist);
        assert_eq!(old_size, 280);
        let mut c = physiinter_tracker_config::default();
        c.struct_size = old_size as u32;
        c.gain_scale = 1.5;
        c.foot_lock_speed = f32::NAN; // beyond the old struct: must not be read
        c.output_from_positions = 7;
        c.reserved2 = [1; 3];
        let r = unsafe { config_in(&c) }.unwrap();
        assert_eq!(r, TrackerConfig { gain_scale: 1.5, ..TrackerConfig::default() });
        // Sizes that end inside a field are refused.
        c.struct_size = old_size as u32 + 2;
        assert!(unsafe { config_in(&c) }.is_err());
    }

    #[test]
    fn bad_new_fields_are_refused_naming_the_field() {
        use crate::ffi::status::{PHYSIINTER_INVALID_ARGUMENT, PHYSIINTER_NON_FINITE};
        let c = physiinter_tracker_config::default();
        let check = |f: &dyn Fn(&mut physiinter_tracker_config), status, name: &str| {
            let mut b = c;
            f(&mut b);
            let e = b.to_rust().unwrap_err();
            assert_eq!(e.status, status, "{name}: {}", e.message);
            assert!(e.message.contains(name), "{name}: {}", e.message);
        };
        check(&|b| b.foot_lock_speed = f32::NAN, PHYSIINTER_NON_FINITE, "foot_lock_speed");
        check(&|b| b.part_assist = 1.5, PHYSIINTER_INVALID_ARGUMENT, "part_assist");
        check(&|b| b.ground_lift = 0.2, PHYSIINTER_INVALID_ARGUMENT, "ground_lift");
        check(&|b| b.ground_contact_hz = 0.0, PHYSIINTER_INVALID_ARGUMENT, "ground_contact_hz");
        check(&|b| b.clip_smoothing_frames = f32::INFINITY, PHYSIINTER_NON_FINITE, "clip_smoothing_frames");
        check(&|b| b.solver_pgs_iterations = 0, PHYSIINTER_INVALID_ARGUMENT, "solver_pgs_iterations");
        check(&|b| b.output_from_positions = 2, PHYSIINTER_INVALID_ARGUMENT, "output_from_positions");
        check(&|b| b.reserved2[2] = 1, PHYSIINTER_INVALID_ARGUMENT, "reserved2");
    }

    #[test]
    fn overlapping_calls_on_one_tracker_are_refused() {
        use crate::ffi::status::{PHYSIINTER_HANDLE_BUSY, PHYSIINTER_OK};
        let mut m: *const physiinter_body_model = std::ptr::null();
        let mut t: *mut physiinter_tracker = std::ptr::null_mut();
        unsafe {
            assert_eq!(physiinter_body_model_new(std::ptr::null(), &mut m), PHYSIINTER_OK);
            assert_eq!(physiinter_tracker_new(m, std::ptr::null(), 1, &mut t), PHYSIINTER_OK);
            physiinter_body_model_free(m); // the tracker keeps its own copy
            let mut n = 0u32;
            {
                // Another call is "inside" the tracker (as from a second thread).
                let _busy = physiinter_tracker::box_mut(t, "t").unwrap();
                assert_eq!(physiinter_tracker_agents(t, &mut n), PHYSIINTER_HANDLE_BUSY);
                let mut s = 0usize;
                assert_eq!(physiinter_tracker_state_size(t, &mut s), PHYSIINTER_HANDLE_BUSY);
                physiinter_tracker_free(t); // refused while in use: nothing freed
            }
            assert_eq!(physiinter_tracker_agents(t, &mut n), PHYSIINTER_OK);
            assert_eq!(n, 1);
            physiinter_tracker_free(t);
        }
    }

    #[test]
    fn overlap_is_detected() {
        let buf = [0.0f32; 10];
        let p = buf.as_ptr();
        assert!(check_disjoint(&[("a", p, 5, true), ("b", unsafe { p.add(5) }, 5, true)]).is_ok());
        assert!(check_disjoint(&[("a", p, 6, true), ("b", unsafe { p.add(5) }, 5, true)]).is_err());
        assert!(check_disjoint(&[("a", p, 6, false), ("b", unsafe { p.add(5) }, 5, false)]).is_ok());
    }
}
