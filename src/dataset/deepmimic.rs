//! Reader for DeepMimic reference motions (`humanoid3d_*.txt` in the `pybullet` wheel): a
//! 15-link humanoid driven by root position + quaternions (1-DoF knees and elbows), converted
//! onto the standard skeleton by joint positions (then IK/FK retargeting, as for any source).
//!
//! Frame row: `[duration, root pos (3), root quat (w x y z), chest (4), neck (4), right hip (4),
//! right knee (1), right ankle (4), right shoulder (4), right elbow (1), left hip (4), left knee
//! (1), left ankle (4), left shoulder (4), left elbow (1)]` (44 values). DeepMimic's humanoid
//! faces +X with its right side towards +Z; offsets are those of `humanoid.urdf` scaled by 0.25
//! (as DeepMimic loads it).

use glam::{Quat, Vec3};

use crate::error::{Error, Result};
use crate::motion::Clip;
use crate::skeleton::{joint, Skeleton, NUM_JOINTS};

const SCALE: f32 = 0.25;
/// Values per frame row.
pub const ROW_LEN: usize = 44;

fn v(x: f32, y: f32, z: f32) -> Vec3 {
    Vec3::new(x, y, z) * SCALE
}

/// DeepMimic frame (x forward, z right) → ours (x left, z forward): a rotation about Y.
fn to_ours(p: Vec3) -> Vec3 {
    Vec3::new(-p.z, p.y, p.x)
}

fn quat_wxyz(r: &[f64]) -> Quat {
    Quat::from_xyzw(r[1] as f32, r[2] as f32, r[3] as f32, r[0] as f32).normalize()
}

/// Parses a DeepMimic motion file into a one-person clip at its own rate (1 / first frame
/// duration), retargeted to `sk`, lowest joint of the clip 2 cm above the ground.
pub fn parse_deepmimic(name: &str, text: &str, sk: &Skeleton) -> Result<Clip> {
    let perr = |m: String| Error::Parse { source_name: name.to_string(), line: 0, message: m };
    let json: serde_json::Value =
        serde_json::from_str(text).map_err(|e| perr(format!("not JSON: {e}")))?;
    let frames = json
        .get("Frames")
        .and_then(|f| f.as_array())
        .ok_or_else(|| perr("no \"Frames\" array".into()))?;
    if frames.is_empty() {
        return Err(perr("no frames".into()));
    }
    let mut rows: Vec<Vec<f64>> = Vec::with_capacity(frames.len());
    for (i, fr) in frames.iter().enumerate() {
        let row: Option<Vec<f64>> =
            fr.as_array().map(|a| a.iter().map(|x| x.as_f64()).collect::<Option<Vec<f64>>>()).flatten();
        let row = row.ok_or_else(|| perr(format!("frame {i} is not an array of numbers")))?;
        if row.len() != ROW_LEN {
            return Err(perr(format!("frame {i} has {} values, expected {ROW_LEN}", row.len())));
        }
        if row.iter().any(|x| !x.is_finite()) {
            return Err(Error::NonFinite(format!("{name}: frame {i} has a non-finite value")));
        }
        rows.push(row);
    }
    let dur = rows[0][0];
    if !(dur > 1e-4 && dur < 1.0) {
        return Err(perr(format!("frame duration {dur} s is out of range")));
    }
    let fps = (1.0 / dur) as f32;
    let mut all = Vec::with_capacity(rows.len() * NUM_JOINTS);
    for r in &rows {
        all.extend(frame_positions(r));
    }
    // ground: lowest joint of the whole clip at 2 cm
    let min_y = all.iter().map(|p| p.y).fold(f32::INFINITY, f32::min);
    let dy = crate::skeleton::REST_FOOT_JOINT_HEIGHT - min_y;
    for p in &mut all {
        p.y += dy;
    }
    Clip::from_positions(sk, fps, NUM_JOINTS, &[all])
}

/// Our 24 joint positions for one DeepMimic frame (our axes).
fn frame_positions(r: &[f64]) -> [Vec3; NUM_JOINTS] {
    let root_p = Vec3::new(r[1] as f32, r[2] as f32, r[3] as f32);
    let root_q = quat_wxyz(&r[4..8]);
    let chest_q = root_q * quat_wxyz(&r[8..12]);
    let neck_q = chest_q * quat_wxyz(&r[12..16]);
    let chest = root_p + root_q * v(0.0, 0.944604, 0.0);
    let neck = chest + chest_q * v(0.0, 0.895576, 0.0);
    let head = neck + neck_q * v(0.0, 0.75, 0.0);
    let mut out = [Vec3::ZERO; NUM_JOINTS];
    // legs: side = +1 right (+Z in DeepMimic), -1 left
    let leg = |hip_i: usize, knee_i: usize, ankle_i: usize, side: f32, o: usize| {
        let hip_q = root_q * quat_wxyz(&r[o..o + 4]);
        let knee_q = hip_q * Quat::from_rotation_z(r[o + 4] as f32);
        let ankle_q = knee_q * quat_wxyz(&r[o + 5..o + 9]);
        let hip = root_p + root_q * v(0.0, 0.0, 0.339548 * side);
        let knee = hip + hip_q * v(0.0, -1.686184, 0.0);
        let ankle = knee + knee_q * v(0.0, -1.63948, 0.0);
        let toe = ankle + ankle_q * v(0.52, -0.18, 0.0);
        (hip_i, knee_i, ankle_i, hip, knee, ankle, toe)
    };
    let legs = [
        leg(joint::RIGHT_HIP, joint::RIGHT_KNEE, joint::RIGHT_ANKLE, 1.0, 16),
        leg(joint::LEFT_HIP, joint::LEFT_KNEE, joint::LEFT_ANKLE, -1.0, 30),
    ];
    for (k, (hi, ki, ai, hip, knee, ankle, toe)) in legs.into_iter().enumerate() {
        out[hi] = hip;
        out[ki] = knee;
        out[ai] = ankle;
        out[if k == 0 { joint::RIGHT_FOOT } else { joint::LEFT_FOOT }] = toe;
    }
    let arm = |side: f32, o: usize| {
        let sh_q = chest_q * quat_wxyz(&r[o..o + 4]);
        let el_q = sh_q * Quat::from_rotation_z(r[o + 4] as f32);
        let collar = chest + chest_q * v(-0.0962, 0.974, 0.732440 * side * 0.35);
        let shoulder = chest + chest_q * v(-0.0962, 0.974, 0.732440 * side);
        let elbow = shoulder + sh_q * v(0.0, -1.099152, 0.0);
        let wrist = elbow + el_q * v(0.0, -1.035788, 0.0);
        let hand = wrist + el_q * v(0.0, -0.32, 0.0);
        (collar, shoulder, elbow, wrist, hand)
    };
    let (rc, rs, re, rw, rh) = arm(1.0, 25);
    let (lc, ls, le, lw, lh) = arm(-1.0, 39);
    out[joint::PELVIS] = root_p;
    out[joint::SPINE1] = root_p + root_q * v(0.0, 0.944604 * 0.55, 0.0);
    out[joint::SPINE2] = chest;
    out[joint::SPINE3] = chest + chest_q * v(0.0, 0.895576 * 0.3, 0.0);
    out[joint::NECK] = neck;
    out[joint::HEAD] = head;
    out[joint::RIGHT_COLLAR] = rc;
    out[joint::RIGHT_SHOULDER] = rs;
    out[joint::RIGHT_ELBOW] = re;
    out[joint::RIGHT_WRIST] = rw;
    out[joint::RIGHT_HAND] = rh;
    out[joint::LEFT_COLLAR] = lc;
    out[joint::LEFT_SHOULDER] = ls;
    out[joint::LEFT_ELBOW] = le;
    out[joint::LEFT_WRIST] = lw;
    out[joint::LEFT_HAND] = lh;
    out.map(to_ours)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rest_row() -> Vec<f64> {
        let mut r = vec![0.0; ROW_LEN];
        r[0] = 1.0 / 30.0;
        r[2] = 0.85;
        for o in [4, 8, 12, 16, 21, 25, 30, 35, 39] {
            r[o] = 1.0;
        }
        r
    }

    #[test]
    fn rest_pose_faces_forward_with_left_on_plus_x() {
        let p = frame_positions(&rest_row());
        assert!(p[joint::LEFT_HIP].x > 0.05 && p[joint::RIGHT_HIP].x < -0.05);
        assert!(p[joint::LEFT_FOOT].z > p[joint::LEFT_ANKLE].z + 0.05, "toes point forward (+Z)");
        assert!(p[joint::HEAD].y > 1.4);
    }

    #[test]
    fn parses_and_rejects() {
        let sk = Skeleton::standard();
        let rows: Vec<String> = (0..20)
            .map(|i| {
                let mut r = rest_row();
                r[1] = i as f64 * 0.02;
                format!("[{}]", r.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(","))
            })
            .collect();
        let text = format!("{{\"Loop\":\"wrap\",\"Frames\":[{}]}}", rows.join(","));
        let c = parse_deepmimic("t", &text, &sk).unwrap();
        assert_eq!(c.frames(), 20);
        assert!((c.fps() - 30.0).abs() < 1e-3);
        // moved along DeepMimic +X = our +Z
        assert!(c.root(0, 19).z - c.root(0, 0).z > 0.3);
        assert!(parse_deepmimic("t", "{\"Frames\":[[1,2]]}", &sk).is_err());
        assert!(parse_deepmimic("t", "nope", &sk).is_err());
    }
}
