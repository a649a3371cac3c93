//! Whole-clip operations: facing, rigid transforms, canonicalization, resampling, mirroring.

use glam::{Quat, Vec3};

use super::clip::{Clip, RotationTrack};
use crate::error::Result;
use crate::skeleton::{joint, Skeleton, MIRROR, NUM_BODY_JOINTS};

/// Horizontal facing direction (unit, y = 0) of a pose from its hips and shoulders, as InterGen
/// computes it: `across = (left_hip − right_hip) + (left_shoulder − right_shoulder)`,
/// `forward = across × up`.
pub fn facing(p: &[Vec3]) -> Vec3 {
    let across = (p[joint::LEFT_HIP] - p[joint::RIGHT_HIP])
        + (p[joint::LEFT_SHOULDER] - p[joint::RIGHT_SHOULDER]);
    let f = across.cross(Vec3::Y);
    let f = Vec3::new(f.x, 0.0, f.z).normalize_or_zero();
    if f == Vec3::ZERO {
        Vec3::Z
    } else {
        f
    }
}

/// Yaw (rotation about +Y) that turns horizontal direction `dir` onto +Z.
pub fn yaw_to_face_z(dir: Vec3) -> Quat {
    let angle = dir.x.atan2(dir.z);
    Quat::from_rotation_y(-angle)
}

/// Apply the rigid transform `x ↦ rot·x + offset` to every person (positions, velocities and
/// root orientations). `rot` should be a rotation about Y to keep the ground plane.
pub fn transform(sk: &Skeleton, clip: &Clip, rot: Quat, offset: Vec3) -> Result<Clip> {
    let tracks: Vec<RotationTrack> = (0..clip.persons())
        .map(|p| {
            let mut t = clip.rotation_track(p);
            for r in &mut t.root {
                *r = rot * *r + offset;
            }
            for f in 0..clip.frames() {
                let q = &mut t.local[f * NUM_BODY_JOINTS];
                *q = (rot * *q).normalize();
            }
            t
        })
        .collect();
    rebuild(sk, clip, &tracks)
}

/// Canonicalize as InterGen does: person A's root at x = z = 0 in the first frame, facing +Z;
/// the other persons are moved rigidly with A (relative placement and heights kept).
pub fn canonicalize(sk: &Skeleton, clip: &Clip) -> Result<Clip> {
    let p0 = clip.positions(0, 0);
    let rot = yaw_to_face_z(facing(&p0));
    let root = rot * p0[0];
    transform(sk, clip, rot, Vec3::new(-root.x, 0.0, -root.z))
}

/// Resample to `fps` (root positions linearly, local rotations by slerp, then FK). The first
/// frame is kept; the output covers the input's time span.
pub fn resample(sk: &Skeleton, clip: &Clip, fps: f32) -> Result<Clip> {
    if !(fps.is_finite() && fps > 0.0) {
        return Err(crate::Error::invalid(format!("target fps must be positive, got {fps}")));
    }
    let n = clip.frames();
    let span = (n - 1) as f64 / clip.fps() as f64;
    let out_n = (span * fps as f64 + 1e-6).floor() as usize + 1;
    let tracks: Vec<RotationTrack> = (0..clip.persons())
        .map(|p| {
            let src = clip.rotation_track(p);
            let mut t = RotationTrack {
                root: Vec::with_capacity(out_n),
                local: Vec::with_capacity(out_n * NUM_BODY_JOINTS),
            };
            for i in 0..out_n {
                let x = i as f64 / fps as f64 * clip.fps() as f64;
                let a = (x.floor() as usize).min(n - 1);
                let b = (a + 1).min(n - 1);
                let w = (x - a as f64).clamp(0.0, 1.0) as f32;
                t.root.push(src.root[a].lerp(src.root[b], w));
                for j in 0..NUM_BODY_JOINTS {
                    let qa = src.local[a * NUM_BODY_JOINTS + j];
                    let qb = src.local[b * NUM_BODY_JOINTS + j];
                    t.local.push(qa.slerp(qb, w).normalize());
                }
            }
            t
        })
        .collect();
    let mut c = Clip::from_rotations(sk, fps, &tracks)?;
    c.text = clip.text.clone();
    Ok(c)
}

/// Mirror left/right: reflect through the x = 0 plane and swap left and right joints. Mirroring
/// twice gives the input back. Text is kept as is (captions are mirrored by the data pipeline).
pub fn mirror(sk: &Skeleton, clip: &Clip) -> Result<Clip> {
    let tracks: Vec<RotationTrack> = (0..clip.persons())
        .map(|p| {
            let src = clip.rotation_track(p);
            let mut t = RotationTrack {
                root: src.root.iter().map(|r| Vec3::new(-r.x, r.y, r.z)).collect(),
                local: Vec::with_capacity(src.local.len()),
            };
            for f in 0..clip.frames() {
                for j in 0..NUM_BODY_JOINTS {
                    let q = src.local[f * NUM_BODY_JOINTS + MIRROR[j]];
                    // M R M with M = diag(-1, 1, 1): (x, y, z, w) -> (x, -y, -z, w).
                    t.local.push(Quat::from_xyzw(q.x, -q.y, -q.z, q.w));
                }
            }
            t
        })
        .collect();
    rebuild(sk, clip, &tracks)
}

/// Swap the roles of persons (reverse their order).
pub fn swap_persons(clip: &Clip) -> Result<Clip> {
    let order: Vec<usize> = (0..clip.persons()).rev().collect();
    clip.select_persons(&order)
}

fn rebuild(sk: &Skeleton, clip: &Clip, tracks: &[RotationTrack]) -> Result<Clip> {
    let mut c = Clip::from_rotations(sk, clip.fps(), tracks)?;
    c.text = clip.text.clone();
    Ok(c)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn walking_pair(sk: &Skeleton) -> Clip {
        let frames = 40;
        let tracks: Vec<RotationTrack> = (0..2)
            .map(|p| {
                let mut t = RotationTrack::default();
                for f in 0..frames {
                    let s = f as f32 / 30.0;
                    t.root.push(Vec3::new(1.5 * p as f32 + 0.2, 0.9, 0.5 + s));
                    for j in 0..NUM_BODY_JOINTS {
                        let a = (s * 3.0 + j as f32).sin() * 0.4;
                        t.local.push(if j == 0 {
                            Quat::from_rotation_y(0.8 + p as f32)
                        } else {
                            Quat::from_euler(glam::EulerRot::XYZ, a, 0.3 * a, -0.2 * a)
                        });
                    }
                }
                t
            })
            .collect();
        Clip::from_rotations(sk, 30.0, &tracks).unwrap()
    }

    #[test]
    fn mirror_twice_is_identity() {
        let sk = Skeleton::standard();
        let c = walking_pair(&sk);
        let m = mirror(&sk, &c).unwrap();
        assert_ne!(m.data(), c.data());
        let mm = mirror(&sk, &m).unwrap();
        for (a, b) in mm.data().iter().zip(c.data()) {
            assert!((a - b).abs() < 1e-5);
        }
        // Mirrored positions are reflected, with left and right swapped.
        let p = c.position(0, 5, joint::LEFT_WRIST);
        let q = m.position(0, 5, joint::RIGHT_WRIST);
        assert!((p - Vec3::new(-q.x, q.y, q.z)).length() < 1e-4);
    }

    #[test]
    fn canonicalize_puts_a_at_origin_facing_z_and_keeps_distance() {
        let sk = Skeleton::standard();
        let c = walking_pair(&sk);
        let k = canonicalize(&sk, &c).unwrap();
        let r = k.root(0, 0);
        assert!(r.x.abs() < 1e-5 && r.z.abs() < 1e-5);
        assert!((r.y - c.root(0, 0).y).abs() < 1e-5);
        assert!((facing(&k.positions(0, 0)) - Vec3::Z).length() < 1e-4);
        for f in [0, 20, 39] {
            let d0 = (c.root(0, f) - c.root(1, f)).length();
            let d1 = (k.root(0, f) - k.root(1, f)).length();
            assert!((d0 - d1).abs() < 1e-4);
        }
    }

    #[test]
    fn resample_keeps_span_and_endpoints() {
        let sk = Skeleton::standard();
        let c = walking_pair(&sk);
        let r = resample(&sk, &c, 120.0).unwrap();
        assert_eq!(r.frames(), (c.frames() - 1) * 4 + 1);
        assert!((r.root(1, r.frames() - 1) - c.root(1, c.frames() - 1)).length() < 1e-5);
        assert!((r.position(0, 8, 20) - c.position(0, 2, 20)).length() < 1e-4);
        let back = resample(&sk, &r, 30.0).unwrap();
        assert_eq!(back.frames(), c.frames());
    }
}
