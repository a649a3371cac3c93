//! Sphere–sphere intersection volumes (exact lens volumes) and the interpenetration volume of two
//! sphere bodies, with a bounding-box cull so that people far apart cost almost nothing.

use glam::Vec3;

use super::body::{bounds, Sphere};

/// Exact intersection volume of two spheres with radii `r1`, `r2` whose centres are `d` apart
/// (cubic metres, same unit as the inputs cubed): 0 when apart, the smaller sphere's volume when
/// one contains the other, the lens volume otherwise.
pub fn lens_volume(r1: f32, r2: f32, d: f32) -> f32 {
    if d >= r1 + r2 {
        return 0.0;
    }
    let small = r1.min(r2);
    if d <= (r1 - r2).abs() {
        return 4.0 / 3.0 * std::f32::consts::PI * small * small * small;
    }
    let s = r1 + r2 - d;
    std::f32::consts::PI * s * s
        * (d * d + 2.0 * d * (r1 + r2) - 3.0 * (r1 - r2) * (r1 - r2))
        / (12.0 * d)
}

/// Intersection volume of two spheres (cubic metres).
pub fn sphere_overlap(a: &Sphere, b: &Sphere) -> f32 {
    let rr = a.radius + b.radius;
    let d2 = (a.center - b.center).length_squared();
    if d2 >= rr * rr {
        return 0.0;
    }
    lens_volume(a.radius, b.radius, d2.sqrt())
}

fn boxes_overlap(a: (Vec3, Vec3), b: (Vec3, Vec3)) -> bool {
    a.0.cmple(b.1).all() && b.0.cmple(a.1).all()
}

/// Sum of the lens volumes of all sphere pairs `(i in a, j in b)`, cubic metres.
///
/// `bounds_a` / `bounds_b` are the axis-aligned bounds of the two bodies (see
/// [`super::body::bounds`]); bodies whose boxes are disjoint are skipped at once, and only the
/// spheres of `a` that reach into `b`'s box are tested against `b`'s spheres.
pub fn interpenetration_volume_with_bounds(
    a: &[Sphere],
    bounds_a: (Vec3, Vec3),
    b: &[Sphere],
    bounds_b: (Vec3, Vec3),
) -> f32 {
    if !boxes_overlap(bounds_a, bounds_b) {
        return 0.0;
    }
    let mut v = 0.0f32;
    for sa in a {
        let r = Vec3::splat(sa.radius);
        if !boxes_overlap((sa.center - r, sa.center + r), bounds_b) {
            continue;
        }
        for sb in b {
            v += sphere_overlap(sa, sb);
        }
    }
    v
}

/// [`interpenetration_volume_with_bounds`], computing the bounds itself (cubic metres).
pub fn interpenetration_volume(a: &[Sphere], b: &[Sphere]) -> f32 {
    interpenetration_volume_with_bounds(a, bounds(a), b, bounds(b))
}

/// The same sum without any culling: every pair is tested (the benchmark's baseline and the
/// tests' reference).
pub fn interpenetration_volume_naive(a: &[Sphere], b: &[Sphere]) -> f32 {
    let mut v = 0.0f32;
    for sa in a {
        for sb in b {
            let d = (sa.center - sb.center).length();
            v += lens_volume(sa.radius, sb.radius, d);
        }
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f32::consts::PI;

    #[test]
    fn lens_volume_limits_and_symmetry() {
        assert_eq!(lens_volume(1.0, 0.5, 1.5), 0.0);
        assert_eq!(lens_volume(1.0, 0.5, 2.0), 0.0);
        assert!((lens_volume(1.0, 0.5, 0.2) - 4.0 / 3.0 * PI * 0.125).abs() < 1e-6);
        // Continuous at internal tangency and at d → 0 for equal spheres.
        assert!((lens_volume(1.0, 0.5, 0.5001) - 4.0 / 3.0 * PI * 0.125).abs() < 1e-3);
        assert!((lens_volume(1.0, 1.0, 1e-4) - 4.0 / 3.0 * PI).abs() < 1e-3);
        assert!((lens_volume(0.3, 0.7, 0.6) - lens_volume(0.7, 0.3, 0.6)).abs() < 1e-7);
        // Two unit spheres one radius apart: 5π/12.
        assert!((lens_volume(1.0, 1.0, 1.0) - 5.0 * PI / 12.0).abs() < 1e-6);
    }

    #[test]
    fn lens_volume_matches_monte_carlo() {
        let (r1, r2, d) = (0.1f32, 0.07f32, 0.12f32);
        let mut s = 12345u64;
        let mut rnd = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((s >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
        };
        let n = 400_000;
        let mut hits = 0;
        for _ in 0..n {
            let p = Vec3::new(rnd(), rnd(), rnd()) * r2;
            if p.length() <= r2 && (p - Vec3::new(d, 0.0, 0.0)).length() <= r1 {
                hits += 1;
            }
        }
        let mc = hits as f32 / n as f32 * 8.0 * r2 * r2 * r2;
        let exact = lens_volume(r1, r2, d);
        assert!((mc - exact).abs() < 0.02 * exact, "mc {mc} exact {exact}");
    }
}
