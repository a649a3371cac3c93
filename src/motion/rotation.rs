//! Rotation conversions: the 6D representation (first two matrix columns), matrices, quaternions.
//!
//! 6D layout (fixed, DESIGN.md §3): `(R00, R10, R20, R01, R11, R21)` — the rotated x axis, then
//! the rotated y axis. Back to a matrix by Gram–Schmidt.

use glam::{Mat3, Quat, Vec3};

/// The 6D representation of a rotation matrix: its first two columns.
pub fn mat3_to_6d(m: &Mat3) -> [f32; 6] {
    [m.x_axis.x, m.x_axis.y, m.x_axis.z, m.y_axis.x, m.y_axis.y, m.y_axis.z]
}

/// A rotation matrix from a (not necessarily orthonormal) 6D vector, by Gram–Schmidt.
///
/// Degenerate input (zero or parallel columns) gives the identity rather than NaN.
pub fn mat3_from_6d(d: &[f32; 6]) -> Mat3 {
    let a = Vec3::new(d[0], d[1], d[2]);
    let b = Vec3::new(d[3], d[4], d[5]);
    let x = a.normalize_or_zero();
    if x == Vec3::ZERO {
        return Mat3::IDENTITY;
    }
    let y = (b - x * x.dot(b)).normalize_or_zero();
    if y == Vec3::ZERO {
        return Mat3::IDENTITY;
    }
    let z = x.cross(y);
    Mat3::from_cols(x, y, z)
}

/// Quaternion → 6D.
pub fn quat_to_6d(q: Quat) -> [f32; 6] {
    mat3_to_6d(&Mat3::from_quat(q))
}

/// 6D → unit quaternion.
pub fn quat_from_6d(d: &[f32; 6]) -> Quat {
    Quat::from_mat3(&mat3_from_6d(d)).normalize()
}

/// The smallest rotation taking unit vector `from` onto unit vector `to`.
pub fn shortest_arc(from: Vec3, to: Vec3) -> Quat {
    Quat::from_rotation_arc(from, to)
}

/// Angle of the twist of `q` about unit `axis` (swing–twist decomposition), radians in (−π, π].
pub fn twist_angle(q: Quat, axis: Vec3) -> f32 {
    let p = Vec3::new(q.x, q.y, q.z).dot(axis);
    let a = 2.0 * p.atan2(q.w);
    wrap_angle(a)
}

/// Wrap an angle to (−π, π].
pub fn wrap_angle(a: f32) -> f32 {
    let two_pi = std::f32::consts::TAU;
    let mut r = a % two_pi;
    if r > std::f32::consts::PI {
        r -= two_pi;
    } else if r <= -std::f32::consts::PI {
        r += two_pi;
    }
    r
}

/// Angle between two rotations, radians in [0, π].
///
/// Computed as `2·atan2(|v|, |w|)` of the relative rotation, which stays accurate for tiny
/// angles (an `acos` of the dot product loses everything below ~1e-3 rad in f32).
pub fn angle_between(a: Quat, b: Quat) -> f32 {
    let r = a.conjugate() * b;
    let v = Vec3::new(r.x, r.y, r.z).length();
    2.0 * v.atan2(r.w.abs())
}

/// Convert our 6D layout to InterGen's row-by-row layout `(R00, R01, R10, R11, R20, R21)`.
pub fn to_intergen_6d(d: &[f32; 6]) -> [f32; 6] {
    [d[0], d[3], d[1], d[4], d[2], d[5]]
}

/// Convert InterGen's row-by-row 6D layout to ours.
pub fn from_intergen_6d(d: &[f32; 6]) -> [f32; 6] {
    [d[0], d[2], d[4], d[1], d[3], d[5]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn six_d_round_trips() {
        let q = Quat::from_euler(glam::EulerRot::YXZ, 0.3, -1.2, 2.5);
        let d = quat_to_6d(q);
        let q2 = quat_from_6d(&d);
        assert!(angle_between(q, q2) < 1e-5);
        let d2 = quat_to_6d(q2);
        for i in 0..6 {
            assert!((d[i] - d2[i]).abs() < 1e-6);
        }
        assert_eq!(from_intergen_6d(&to_intergen_6d(&d)), d);
    }

    #[test]
    fn six_d_layout_is_columns() {
        // 90° about Z maps x -> y and y -> -x.
        let d = quat_to_6d(Quat::from_rotation_z(std::f32::consts::FRAC_PI_2));
        let want = [0.0, 1.0, 0.0, -1.0, 0.0, 0.0];
        for i in 0..6 {
            assert!((d[i] - want[i]).abs() < 1e-6, "{d:?}");
        }
    }

    #[test]
    fn degenerate_6d_is_identity() {
        assert_eq!(mat3_from_6d(&[0.0; 6]), Mat3::IDENTITY);
        assert_eq!(mat3_from_6d(&[1.0, 0.0, 0.0, 2.0, 0.0, 0.0]), Mat3::IDENTITY);
    }

    #[test]
    fn angle_between_is_accurate_for_small_and_large_angles() {
        let a = Quat::from_rotation_x(0.3);
        for want in [1e-5f32, 1e-3, 0.5, 3.0] {
            let b = a * Quat::from_rotation_y(want);
            assert!((angle_between(a, b) - want).abs() < 1e-6 + want * 1e-4, "{want}");
        }
        assert!(angle_between(a, -a) < 1e-6);
    }

    #[test]
    fn twist_about_axis() {
        let q = Quat::from_rotation_y(0.7) * Quat::from_rotation_x(0.0);
        assert!((twist_angle(q, Vec3::Y) - 0.7).abs() < 1e-5);
        assert!(twist_angle(Quat::from_rotation_x(0.4), Vec3::Y).abs() < 1e-5);
    }
}
