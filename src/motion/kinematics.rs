//! Forward kinematics (local rotations + root → joint positions) and inverse kinematics
//! (joint positions → local rotations) on a [`Skeleton`].
//!
//! Conventions: `global[j] = global[parent] * local[j]`, `pos[j] = pos[parent] +
//! global[parent] * offset[j]`; the root's local rotation is its global orientation.
//! IK solves joints with several children (pelvis, spine3) by a best-fit rotation (Kabsch) and
//! single-child joints by a swing from the parent-relative rest direction, choosing the twist
//! closest to the previous frame (relaxing slowly towards the minimal twist) so that limb twist
//! stays continuous over time.

use glam::{Mat3, Quat, Vec3};
use rapier3d::na;

use crate::skeleton::Skeleton;

/// Forward kinematics for one frame.
///
/// `local` holds one local rotation per joint for the first `local.len()` joints; joints beyond
/// it use the identity. Writes `skeleton.len()` positions into `out_pos` and, if given, global
/// rotations into `out_global`.
pub fn forward(
    sk: &Skeleton,
    root: Vec3,
    local: &[Quat],
    out_pos: &mut [Vec3],
    mut out_global: Option<&mut [Quat]>,
) {
    let n = sk.len().min(MAX_JOINTS).min(out_pos.len());
    debug_assert!(out_pos.len() >= n);
    let mut global = [Quat::IDENTITY; MAX_JOINTS];
    for j in 0..n {
        let l = local.get(j).copied().unwrap_or(Quat::IDENTITY);
        match sk.parent(j) {
            None => {
                global[j] = l;
                out_pos[j] = root;
            }
            Some(p) => {
                global[j] = global[p] * l;
                out_pos[j] = out_pos[p] + global[p] * sk.offsets[j];
            }
        }
    }
    if let Some(g) = out_global.as_deref_mut() {
        g[..n].copy_from_slice(&global[..n]);
    }
}

/// How fast IK twist relaxes towards the minimal (parent-relative) twist, per frame.
const TWIST_RELAX_PER_FRAME: f32 = 0.05;

/// Inverse kinematics over a sequence of frames, keeping twist continuous.
///
/// `positions[f]` holds the global positions of at least the first `n_joints` joints of the
/// skeleton for frame `f` (`n_joints` is `positions[f].len()`; 22 or 24). Returns one local
/// rotation per joint for the first `n_rot` joints per frame. Joints with no child among the
/// given positions get the identity.
pub fn inverse_sequence(sk: &Skeleton, positions: &[&[Vec3]], n_rot: usize) -> Vec<Vec<Quat>> {
    let mut prev_global: Option<Vec<Quat>> = None;
    let mut out = Vec::with_capacity(positions.len());
    for p in positions {
        let (local, global) = inverse_frame(sk, p, n_rot, prev_global.as_deref());
        out.push(local);
        prev_global = Some(global);
    }
    out
}

/// Inverse kinematics of one frame. `prev_global` (the previous frame's global rotations) keeps
/// twist continuous; pass `None` for the first frame. Returns (local, global) rotations.
pub fn inverse_frame(
    sk: &Skeleton,
    p: &[Vec3],
    n_rot: usize,
    prev_global: Option<&[Quat]>,
) -> (Vec<Quat>, Vec<Quat>) {
    let n = sk.len().min(MAX_JOINTS);
    let mut global = vec![Quat::IDENTITY; n];
    let mut local = vec![Quat::IDENTITY; n];
    inverse_frame_into(sk, p, prev_global, &mut local, &mut global);
    local.truncate(n_rot.min(n));
    (local, global)
}

/// Largest skeleton the kinematics functions handle.
pub const MAX_JOINTS: usize = 64;

/// Allocation-free [`inverse_frame`]: writes one local and one global rotation per skeleton
/// joint into `local` and `global` (each at least `sk.len()` long). `p` holds the global
/// positions of the first `p.len()` joints; joints with no child among them get the identity.
pub fn inverse_frame_into(
    sk: &Skeleton,
    p: &[Vec3],
    prev_global: Option<&[Quat]>,
    local: &mut [Quat],
    global: &mut [Quat],
) {
    let n = sk.len().min(MAX_JOINTS).min(local.len()).min(global.len());
    let given = p.len().min(n);
    let mut children: [usize; 8] = [0; 8];
    for j in 0..n {
        let parent_global = sk.parent(j).map(|q| global[q]).unwrap_or(Quat::IDENTITY);
        let mut nc = 0;
        if j < given {
            for c in sk.children(j) {
                if c < given && nc < children.len() {
                    children[nc] = c;
                    nc += 1;
                }
            }
        }
        let g = match nc {
            0 => parent_global,
            1 => {
                let c = children[0];
                let rest_dir = (parent_global * sk.offsets[c]).normalize_or_zero();
                let target = (p[c] - p[j]).normalize_or_zero();
                if rest_dir == Vec3::ZERO || target == Vec3::ZERO {
                    parent_global
                } else {
                    let minimal = shortest_arc_safe(rest_dir, target, parent_global) * parent_global;
                    match prev_global {
                        Some(prev) if j < prev.len() => {
                            // Twist about the bone that brings `minimal` closest to last frame.
                            let rel = prev[j] * minimal.inverse();
                            let theta = super::rotation::twist_angle(rel, target)
                                * (1.0 - TWIST_RELAX_PER_FRAME);
                            (Quat::from_axis_angle(target, theta) * minimal).normalize()
                        }
                        _ => minimal,
                    }
                }
            }
            _ => {
                let mut h = na::Matrix3::<f32>::zeros();
                for &c in &children[..nc] {
                    let a = sk.offsets[c].normalize_or_zero();
                    let b = (p[c] - p[j]).normalize_or_zero();
                    h += na::Vector3::new(b.x, b.y, b.z) * na::Vector3::new(a.x, a.y, a.z).transpose();
                }
                best_fit_rotation(&h).unwrap_or(parent_global)
            }
        };
        global[j] = g;
        local[j] = (parent_global.inverse() * g).normalize();
    }
}

/// Shortest arc from `from` to `to`, robust to the antiparallel case (then a half turn about an
/// axis of `frame` perpendicular to `from`).
fn shortest_arc_safe(from: Vec3, to: Vec3, frame: Quat) -> Quat {
    if from.dot(to) < -0.9999 {
        let mut axis = from.cross(frame * Vec3::X);
        if axis.length_squared() < 1e-6 {
            axis = from.cross(frame * Vec3::Z);
        }
        Quat::from_axis_angle(axis.normalize(), std::f32::consts::PI)
    } else {
        Quat::from_rotation_arc(from, to)
    }
}

/// The rotation R maximizing trace(Rᵀ H) for H = Σ b aᵀ (Kabsch), or `None` if H is degenerate.
fn best_fit_rotation(h: &na::Matrix3<f32>) -> Option<Quat> {
    let svd = h.svd(true, true);
    let u = svd.u?;
    let v_t = svd.v_t?;
    let mut d = na::Matrix3::<f32>::identity();
    if (u * v_t).determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    let r = u * d * v_t;
    let m = Mat3::from_cols(
        Vec3::new(r[(0, 0)], r[(1, 0)], r[(2, 0)]),
        Vec3::new(r[(0, 1)], r[(1, 1)], r[(2, 1)]),
        Vec3::new(r[(0, 2)], r[(1, 2)], r[(2, 2)]),
    );
    let q = Quat::from_mat3(&m).normalize();
    q.is_finite().then_some(q)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::NUM_JOINTS;

    fn random_pose(seed: u32) -> Vec<Quat> {
        let mut s = seed.wrapping_mul(2654435761).wrapping_add(1);
        let mut r = || {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            (s as f32 / u32::MAX as f32) * 2.0 - 1.0
        };
        (0..NUM_JOINTS)
            .map(|_| Quat::from_euler(glam::EulerRot::YXZ, r() * 1.2, r() * 1.2, r() * 1.2))
            .collect()
    }

    #[test]
    fn ik_of_fk_reproduces_positions() {
        let sk = Skeleton::standard();
        for seed in 0..20 {
            let q = random_pose(seed);
            let mut p = vec![Vec3::ZERO; NUM_JOINTS];
            forward(&sk, Vec3::new(0.3, 0.9, -1.0), &q, &mut p, None);
            let (local, _) = inverse_frame(&sk, &p, NUM_JOINTS, None);
            let mut p2 = vec![Vec3::ZERO; NUM_JOINTS];
            forward(&sk, p[0], &local, &mut p2, None);
            for j in 0..NUM_JOINTS {
                assert!((p[j] - p2[j]).length() < 1e-4, "seed {seed} joint {j}");
            }
        }
    }

    #[test]
    fn multi_child_root_rotation_is_recovered_exactly() {
        let sk = Skeleton::standard();
        let mut q = vec![Quat::IDENTITY; NUM_JOINTS];
        q[0] = Quat::from_euler(glam::EulerRot::YXZ, 2.0, 0.3, -0.2);
        let mut p = vec![Vec3::ZERO; NUM_JOINTS];
        forward(&sk, Vec3::ZERO, &q, &mut p, None);
        let (local, _) = inverse_frame(&sk, &p, NUM_JOINTS, None);
        assert!(super::super::rotation::angle_between(local[0], q[0]) < 1e-4);
    }

    #[test]
    fn twist_stays_continuous_through_a_flip() {
        // The left arm sweeps from the rest direction (+X) through the body's front to -X, where
        // the minimal swing from rest flips; the IK twist must not jump.
        let sk = Skeleton::standard();
        let frames = 120;
        let mut all = Vec::new();
        for f in 0..frames {
            let a = std::f32::consts::PI * f as f32 / (frames - 1) as f32 * 0.999;
            let mut q = vec![Quat::IDENTITY; NUM_JOINTS];
            q[crate::skeleton::joint::LEFT_SHOULDER] = Quat::from_rotation_y(-a);
            q[crate::skeleton::joint::LEFT_ELBOW] = Quat::from_rotation_y(-0.8);
            let mut p = vec![Vec3::ZERO; NUM_JOINTS];
            forward(&sk, Vec3::ZERO, &q, &mut p, None);
            all.push(p);
        }
        let refs: Vec<&[Vec3]> = all.iter().map(|v| v.as_slice()).collect();
        let local = inverse_sequence(&sk, &refs, NUM_JOINTS);
        for f in 1..frames {
            for j in 0..NUM_JOINTS {
                let d = super::super::rotation::angle_between(local[f][j], local[f - 1][j]);
                assert!(d < 0.2, "frame {f} joint {j} jumped {d} rad");
            }
        }
    }
}
