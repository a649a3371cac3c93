//! Allocation-free inverse kinematics for position-based tracker targets: the same solver as
//! [`crate::motion::kinematics::inverse_frame`], writing into fixed-size caller arrays.

use glam::{Mat3, Quat, Vec3};
use rapier3d::na;

use crate::motion::rotation::twist_angle;
use crate::skeleton::{Skeleton, NUM_JOINTS};

/// How fast the twist relaxes toward the minimal twist per solve (as in `motion::kinematics`).
const TWIST_RELAX: f32 = 0.05;

/// Solve local rotations for the 24 joint positions `p`. `prev_global` (last solve's global
/// rotations) keeps limb twist continuous. Writes `local` and `global`; never allocates.
pub fn inverse_frame_into(
    sk: &Skeleton,
    p: &[Vec3; NUM_JOINTS],
    prev_global: Option<&[Quat; NUM_JOINTS]>,
    local: &mut [Quat; NUM_JOINTS],
    global: &mut [Quat; NUM_JOINTS],
) {
    let mut children = [0usize; 8];
    for j in 0..NUM_JOINTS {
        let parent_global = sk.parent(j).map(|q| global[q]).unwrap_or(Quat::IDENTITY);
        let mut nc = 0;
        for (c, &par) in sk.parents.iter().enumerate() {
            if par == j as i32 && nc < children.len() {
                children[nc] = c;
                nc += 1;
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
                        Some(prev) => {
                            let rel = prev[j] * minimal.inverse();
                            let theta = twist_angle(rel, target) * (1.0 - TWIST_RELAX);
                            (Quat::from_axis_angle(target, theta) * minimal).normalize()
                        }
                        None => minimal,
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
    use crate::motion::kinematics;

    #[test]
    fn matches_the_allocating_solver() {
        let sk = Skeleton::standard();
        let mut q = [Quat::IDENTITY; NUM_JOINTS];
        for (j, r) in q.iter_mut().enumerate() {
            *r = Quat::from_euler(glam::EulerRot::YXZ, 0.1 * j as f32, -0.05 * j as f32, 0.2);
        }
        let mut p = [Vec3::ZERO; NUM_JOINTS];
        kinematics::forward(&sk, Vec3::new(0.0, 0.9, 0.0), &q, &mut p, None);
        let (want, _) = kinematics::inverse_frame(&sk, &p, NUM_JOINTS, None);
        let mut local = [Quat::IDENTITY; NUM_JOINTS];
        let mut global = [Quat::IDENTITY; NUM_JOINTS];
        inverse_frame_into(&sk, &p, None, &mut local, &mut global);
        for j in 0..NUM_JOINTS {
            assert!(crate::motion::rotation::angle_between(local[j], want[j]) < 1e-4, "joint {j}");
        }
    }
}
