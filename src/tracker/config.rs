//! `TrackerConfig`: every gain, rate and limit of the physical-mapping tracker, with documented defaults.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::skeleton::NUM_JOINTS;

/// Joint-motor gains of one joint: a force-based implicit spring toward the target local
/// rotation (N·m/rad and N·m·s/rad).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointGains {
    /// Stiffness, N·m/rad.
    pub kp: f32,
    /// Damping, N·m·s/rad.
    pub kd: f32,
}

/// Configuration of the tracker. `Default` gives the documented values; every field is used.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackerConfig {
    /// Internal physics rate, Hz (default 60). A tick of length `dt` runs
    /// `max(1, round(dt * physics_hz))` physics steps, with targets interpolated between ticks.
    pub physics_hz: f32,
    /// Rapier solver iterations (TGS substeps) per physics step (default 3). With
    /// [`Self::solver_pgs_iterations`] = 4 this tracks better than the previous default of
    /// 8 × 1 (CMU pairs: tracking 32 vs 35 mm, Float on contact frames at most 7 vs 10 mm) at
    /// 0.7× its cost — constraint set-up runs once per substep, Gauss–Seidel passes are cheap.
    /// 4 × 1 tracks 8 mm worse and lets stance feet slide (Skate ×40); `physiinter map --doc`
    /// measures the speed against 8 × 1.
    pub solver_iterations: usize,
    /// Projected Gauss–Seidel passes per solver iteration (rapier's
    /// `num_internal_pgs_iterations`; default 4).
    pub solver_pgs_iterations: usize,
    /// Armature: rotational inertia added to every part, kg·m² (default 0.05). As in MuJoCo, it
    /// keeps light parts (toes, hands) from destabilizing the iterative solver; without it the
    /// standing body wobbles by 0.2 m.
    pub armature: f32,
    /// Gravity, m/s² (default 9.81, pointing −Y).
    pub gravity: f32,
    /// Total body mass, kg (default 70); densities are scaled to reach it.
    pub body_mass: f32,
    /// Friction coefficient of body parts and the ground (default 1.0).
    pub friction: f32,
    /// Friction coefficient of the feet (ankle and toe bodies; default 1.2). Combined with the
    /// ground's by the maximum rule so planted feet stick.
    pub foot_friction: f32,
    /// Joint-motor gains per joint (index = skeleton joint; the root's entry is unused).
    /// Defaults follow PHC: hip/knee/ankle 800/80, toe 500/50, spine/chest 1000/100,
    /// neck/head/collar/shoulder/elbow 500/50, wrist/hand 300/30.
    pub gains: [JointGains; NUM_JOINTS],
    /// Multiplier on every joint gain (default 1.0).
    pub gain_scale: f32,
    /// Feed the target joint velocity to the motors (default true): removes most PD lag.
    pub velocity_feedforward: bool,
    /// Root assist: stiffness of the pull toward the target position, 1/s² (acceleration per
    /// metre of error, applied to the whole body mass or per part, see `part_assist`;
    /// default 300).
    pub root_kp: f32,
    /// Root assist: damping toward the target velocity, 1/s (default 35).
    pub root_kd: f32,
    /// Root assist: largest total horizontal force (and largest vertical couple of the part
    /// assist) as a fraction of body weight (default 3; at 0.6 walking pairs lag their targets
    /// by 5 cm — the mean actually used is reported). Neither can lift a body.
    pub root_max_horizontal: f32,
    /// Root assist: largest upward force as a fraction of body weight (default 0.7). Below 1, so
    /// the assist can never hold a body in the air: gravity and contacts decide the height.
    pub root_max_up: f32,
    /// Root assist: largest upward force, as a fraction of body weight, while no part of the
    /// agent touches the ground (default 0). Partner contact can bear a third of a body's
    /// weight; with the full `root_max_up` still on, a partner's arm then carries the body
    /// centimetres off the floor, and every hop flies long in what feels like a third of
    /// gravity. At 0 an airborne body falls as it should. Measured, 0.7 → 0 (on the eight CMU
    /// pairs, `PI_CFG=root_max_up_airborne=0.7 cargo test --release --lib probe_cmu_pairs --
    /// --ignored --nocapture` against the default): tracking error 31.9 → 32.7 mm, worst Float
    /// on contact frames 7.0 → 8.1 mm, and the jumping jacks of 22_16 still fly (Float on
    /// flight frames 65 mm). On the generated clips of the evaluation prompts (a development
    /// build with the value switchable) Float after mapping went 8.7 → 6.8 mm.
    pub root_max_up_airborne: f32,
    /// Root assist: largest downward force as a fraction of body weight (default 0.3).
    pub root_max_down: f32,
    /// Part assist: share of the horizontal assist that pulls every part toward its own target
    /// position (1) instead of moving the whole body with the pelvis error (0; default 1). Per
    /// part, planted target feet hold the simulated feet where they are planted.
    pub part_assist: f32,
    /// Output pose from the simulated part positions (true, default): the local rotations are
    /// solved by IK from where the parts are (keeping the simulated twist), so planted simulated
    /// feet stay planted in the output. False: the simulated local rotations as they are (their
    /// forward kinematics accumulates the joints' small separations along each chain).
    pub output_from_positions: bool,
    /// Per-clip mapping only ([`crate::tracker::map_clip`]): standard deviation, in frames, of
    /// the zero-phase Gaussian smoothing applied to the simulated root and local rotations
    /// before the corrected clip is built (default 0.6; 0 disables). It removes the solver's
    /// contact chatter (CMU pairs: joint jerk −30 % against the input instead of +12 %
    /// unsmoothed); wider kernels lower the feet into the ground at steps (σ = 1: Skate ×30).
    /// Per-tick output is never smoothed.
    pub clip_smoothing_frames: f32,
    /// Per-clip mapping only: foot locking ([`crate::tracker::footlock`]). Where the target
    /// clip moves an ankle or toe horizontally slower than this, m/s, for at least 3 frames and
    /// the simulated foot is on the ground, the output holds that joint at one place and
    /// re-solves the leg by two-bone IK (default 0.5, the metrics' foot-down speed; 0
    /// disables). The solver's swing feet land a frame or two late and skid; on the CMU pairs
    /// this takes PFC from about the input's to −54 % with Float and Penetration unchanged.
    /// Per-tick output is never locked.
    pub foot_lock_speed: f32,
    /// Per-clip foot locking: the simulated foot counts as on the ground when the lowest point
    /// of its metric foot spheres is below this height, metres (default 0.05; 0.03 misses
    /// landings that have not quite touched down yet: PFC −39 % instead of −54 %).
    pub foot_lock_height: f32,
    /// Per-clip foot locking: frames over which a hold blends in before and out after a planted
    /// run (default 2).
    pub foot_lock_blend_frames: f32,
    /// Multiplier of the horizontal part assist on the foot parts (ankle and toe; default 3): a
    /// stiffer pull holds planted feet where the target plants them. On the CMU pairs, 1 leaves
    /// PFC 50 % higher; above 4 the explicit force starts to chatter and Skate rises.
    pub foot_assist_gain: f32,
    /// Contact margin, metres (default 0.01): a part within this distance of another person's
    /// part gets no horizontal assist toward that person (contacts push instead of the assist
    /// pulling the two into each other).
    pub contact_margin: f32,
    /// Part assist, vertical: share of each part's vertical pull toward its target height that
    /// is applied as a pure couple (the body-wide mean removed, so it straightens the posture but
    /// cannot lift; total bounded like the horizontal assist; default 1).
    pub part_vertical: f32,
    /// Height of the simulated ground's surface above y = 0, metres (default 0.005). Rapier's
    /// soft contacts let a loaded body sink a few millimetres into what it stands on (more on
    /// landing); lifting the simulated ground by that much leaves the output on the true ground
    /// instead of in it (CMU pairs: Penetration −98 %, Float on contact frames at most 10 mm).
    pub ground_lift: f32,
    /// Stiffness of contacts with the ground, as the natural frequency of rapier's soft contact
    /// constraint, Hz (default 600; rapier's own default of 60 lets landing feet sink 5 mm and
    /// slide while sunk: on the CMU pairs Skate after mapping is 4× higher).
    pub ground_contact_hz: f32,
    /// Stiffness of contacts between people, Hz (rapier's soft-contact natural frequency;
    /// default 80). At rapier's own 30 Hz the assist presses partners 5 cm into each other (a
    /// pair shifted 25 cm into its partner keeps 900 cm³ of overlap, 300 cm³ at 80 Hz); above
    /// 100 Hz hands in contact are pushed apart more often.
    pub body_contact_hz: f32,
    /// Root assist: orientation stiffness, 1/s² (angular acceleration per radian applied with
    /// the whole body's rotational inertia about the pelvis; default 120).
    pub root_rot_kp: f32,
    /// Root assist: orientation damping, 1/s (default 20).
    pub root_rot_kd: f32,
    /// Root assist: largest assist torque, N·m (default 400).
    pub root_max_torque: f32,
    /// Failure rule (PHC): mean joint position error above this, metres (default 0.5).
    pub fail_mean_error: f32,
    /// Failure rule: fallen when the head is this much lower than the target's head, metres
    /// (default 0.5).
    pub fail_head_drop: f32,
    /// Ticks over which the output blends from the last good pose back to the tracked one after
    /// a recovery (default 10).
    pub recovery_blend_ticks: u32,
    /// Clearance kept above the ground when an agent is placed (reset or recovery), metres
    /// (default 0.002).
    pub placement_clearance: f32,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        use crate::skeleton::joint::*;
        let g = |kp: f32, kd: f32| JointGains { kp, kd };
        let mut gains = [g(500.0, 50.0); NUM_JOINTS];
        for j in [LEFT_HIP, RIGHT_HIP, LEFT_KNEE, RIGHT_KNEE, LEFT_ANKLE, RIGHT_ANKLE] {
            gains[j] = g(800.0, 80.0);
        }
        for j in [LEFT_FOOT, RIGHT_FOOT] {
            gains[j] = g(500.0, 50.0);
        }
        for j in [SPINE1, SPINE2, SPINE3] {
            gains[j] = g(1000.0, 100.0);
        }
        for j in [LEFT_WRIST, RIGHT_WRIST, LEFT_HAND, RIGHT_HAND] {
            gains[j] = g(300.0, 30.0);
        }
        gains[PELVIS] = g(0.0, 0.0);
        TrackerConfig {
            physics_hz: 60.0,
            solver_iterations: 3,
            solver_pgs_iterations: 4,
            armature: 0.05,
            gravity: 9.81,
            body_mass: 70.0,
            friction: 1.0,
            foot_friction: 1.2,
            gains,
            gain_scale: 1.0,
            velocity_feedforward: true,
            root_kp: 300.0,
            root_kd: 35.0,
            root_max_horizontal: 3.0,
            root_max_up: 0.7,
            root_max_up_airborne: 0.0,
            root_max_down: 0.3,
            part_assist: 1.0,
            part_vertical: 1.0,
            contact_margin: 0.01,
            foot_assist_gain: 3.0,
            ground_lift: 0.005,
            ground_contact_hz: 600.0,
            body_contact_hz: 80.0,
            clip_smoothing_frames: 0.6,
            foot_lock_speed: 0.5,
            foot_lock_height: 0.05,
            foot_lock_blend_frames: 2.0,
            output_from_positions: true,
            root_rot_kp: 120.0,
            root_rot_kd: 20.0,
            root_max_torque: 400.0,
            fail_mean_error: 0.5,
            fail_head_drop: 0.5,
            recovery_blend_ticks: 10,
            placement_clearance: 0.002,
        }
    }
}

impl TrackerConfig {
    /// This config with some fields replaced, by name (the field names above; `gains` is an
    /// array of 24 `{"kp", "kd"}` objects), then validated. Values are JSON (`0.4`, `true`,
    /// `[...]`). Errors name the unknown field, the value of the wrong type, or the first
    /// field out of range; `self` is not changed.
    ///
    /// ```
    /// # use physiinter::tracker::TrackerConfig;
    /// let c = TrackerConfig::default().with_overrides([("foot_lock_speed", "0"), ("solver_iterations", "4")]).unwrap();
    /// assert_eq!((c.foot_lock_speed, c.solver_iterations), (0.0, 4));
    /// assert!(TrackerConfig::default().with_overrides([("no_such_gain", "1")]).is_err());
    /// ```
    pub fn with_overrides<'a>(&self, overrides: impl IntoIterator<Item = (&'a str, &'a str)>) -> Result<TrackerConfig> {
        let mut v = serde_json::to_value(self).map_err(|e| Error::Runtime(format!("tracker config to JSON: {e}")))?;
        let obj = v.as_object_mut().ok_or_else(|| Error::Runtime("tracker config is not a JSON object".into()))?;
        for (key, value) in overrides {
            let key = key.trim();
            if !obj.contains_key(key) {
                let mut names: Vec<&str> = obj.keys().map(String::as_str).collect();
                names.sort_unstable();
                return Err(Error::invalid(format!("unknown tracker config field `{key}`; the fields are: {}", names.join(", "))));
            }
            let parsed: serde_json::Value = serde_json::from_str(value.trim())
                .map_err(|e| Error::invalid(format!("tracker config {key}: `{value}` is not a JSON value ({e})")))?;
            obj.insert(key.to_string(), parsed);
        }
        let c: TrackerConfig =
            serde_json::from_value(v).map_err(|e| Error::invalid(format!("tracker config: {e}")))?;
        c.validate()?;
        Ok(c)
    }

    /// [`Self::with_overrides`] from a JSON object of field names and values (e.g. the content
    /// of a config file: `{"foot_lock_speed": 0, "physics_hz": 120}`).
    pub fn with_json_overrides(&self, json: &str) -> Result<TrackerConfig> {
        let v: serde_json::Value =
            serde_json::from_str(json).map_err(|e| Error::invalid(format!("tracker config JSON: {e}")))?;
        let obj = v.as_object().ok_or_else(|| Error::invalid("tracker config JSON must be an object of field names and values"))?;
        let pairs: Vec<(String, String)> = obj.iter().map(|(k, x)| (k.clone(), x.to_string())).collect();
        self.with_overrides(pairs.iter().map(|(k, x)| (k.as_str(), x.as_str())))
    }

    /// Check every field; an error names the first bad one.
    pub fn validate(&self) -> Result<()> {
        let pos = |name: &str, v: f32, lo: f32, hi: f32| -> Result<()> {
            if !v.is_finite() {
                return Err(Error::NonFinite(format!("tracker config {name} is {v}")));
            }
            if v < lo || v > hi {
                return Err(Error::invalid(format!("tracker config {name} = {v} outside [{lo}, {hi}]")));
            }
            Ok(())
        };
        pos("physics_hz", self.physics_hz, 10.0, 2000.0)?;
        if self.solver_iterations == 0 || self.solver_iterations > 64 {
            return Err(Error::invalid(format!(
                "tracker config solver_iterations = {} outside [1, 64]",
                self.solver_iterations
            )));
        }
        if self.solver_pgs_iterations == 0 || self.solver_pgs_iterations > 64 {
            return Err(Error::invalid(format!(
                "tracker config solver_pgs_iterations = {} outside [1, 64]",
                self.solver_pgs_iterations
            )));
        }
        pos("armature", self.armature, 0.0, 10.0)?;
        pos("gravity", self.gravity, 0.0, 100.0)?;
        pos("body_mass", self.body_mass, 1.0, 1000.0)?;
        pos("friction", self.friction, 0.0, 10.0)?;
        pos("foot_friction", self.foot_friction, 0.0, 10.0)?;
        for (j, g) in self.gains.iter().enumerate() {
            pos(&format!("gains[{j}].kp"), g.kp, 0.0, 1e6)?;
            pos(&format!("gains[{j}].kd"), g.kd, 0.0, 1e6)?;
        }
        pos("gain_scale", self.gain_scale, 0.0, 100.0)?;
        pos("root_kp", self.root_kp, 0.0, 1e5)?;
        pos("root_kd", self.root_kd, 0.0, 1e4)?;
        pos("root_max_horizontal", self.root_max_horizontal, 0.0, 100.0)?;
        pos("root_max_up", self.root_max_up, 0.0, 0.999)?;
        pos("root_max_up_airborne", self.root_max_up_airborne, 0.0, 0.999)?;
        pos("root_max_down", self.root_max_down, 0.0, 100.0)?;
        pos("part_assist", self.part_assist, 0.0, 1.0)?;
        pos("foot_assist_gain", self.foot_assist_gain, 0.0, 100.0)?;
        pos("contact_margin", self.contact_margin, 0.0, 1.0)?;
        pos("part_vertical", self.part_vertical, 0.0, 1.0)?;
        pos("ground_lift", self.ground_lift, -0.05, 0.05)?;
        pos("ground_contact_hz", self.ground_contact_hz, 1.0, 1e5)?;
        pos("body_contact_hz", self.body_contact_hz, 1.0, 1e5)?;
        pos("clip_smoothing_frames", self.clip_smoothing_frames, 0.0, 30.0)?;
        pos("foot_lock_speed", self.foot_lock_speed, 0.0, 100.0)?;
        pos("foot_lock_height", self.foot_lock_height, 0.0, 1.0)?;
        pos("foot_lock_blend_frames", self.foot_lock_blend_frames, 0.0, 30.0)?;
        pos("root_rot_kp", self.root_rot_kp, 0.0, 1e5)?;
        pos("root_rot_kd", self.root_rot_kd, 0.0, 1e4)?;
        pos("root_max_torque", self.root_max_torque, 0.0, 1e6)?;
        pos("fail_mean_error", self.fail_mean_error, 0.01, 100.0)?;
        pos("fail_head_drop", self.fail_head_drop, 0.01, 100.0)?;
        if self.recovery_blend_ticks > 10_000 {
            return Err(Error::invalid("tracker config recovery_blend_ticks above 10000"));
        }
        pos("placement_clearance", self.placement_clearance, 0.0, 1.0)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overrides_replace_named_fields_and_are_validated() {
        let d = TrackerConfig::default();
        let c = d.with_overrides([("foot_lock_speed", "0.25"), ("output_from_positions", "false")]).unwrap();
        assert_eq!(c.foot_lock_speed, 0.25);
        assert!(!c.output_from_positions);
        assert_eq!(TrackerConfig { foot_lock_speed: d.foot_lock_speed, output_from_positions: true, ..c.clone() }, d);
        let j = d.with_json_overrides(r#"{"physics_hz": 120, "solver_pgs_iterations": 2}"#).unwrap();
        assert_eq!((j.physics_hz, j.solver_pgs_iterations), (120.0, 2));
        let err = |r: Result<TrackerConfig>| r.unwrap_err().to_string();
        let e = err(d.with_overrides([("foot_lock_sped", "1")]));
        assert!(e.contains("unknown tracker config field `foot_lock_sped`") && e.contains("foot_lock_speed"), "{e}");
        assert!(err(d.with_overrides([("physics_hz", "fast")])).contains("physics_hz"));
        assert!(err(d.with_overrides([("solver_iterations", "2.5")])).contains("tracker config"));
        assert!(err(d.with_overrides([("root_max_up", "1.5")])).contains("root_max_up"));
        assert!(err(d.with_overrides([("solver_pgs_iterations", "0")])).contains("solver_pgs_iterations"));
        assert!(err(d.with_json_overrides("[1, 2]")).contains("object"));
        assert!(err(d.with_json_overrides("{")).contains("JSON"));
    }
}
