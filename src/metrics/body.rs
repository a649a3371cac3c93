//! The 45-sphere body (DESIGN.md §5.1): the surface proxy every physical metric measures, placed
//! along the bones of the standard skeleton from its 24 joint positions, defined here and only here.
//!
//! Radii follow the body proportions of DESIGN.md §4 (PHC's): pelvis 0.094, thigh 0.062 tapering
//! to the knee 0.054, torso 0.077–0.085, chest 0.100, head 0.101, upper arm 0.052, forearm 0.041,
//! wrist 0.032, hand 0.034. The foot is an ankle sphere, a heel sphere below it, a mid-foot sphere
//! and a toe sphere whose radius equals the rest height of the toe joint (2 cm), so the standing
//! rest pose touches y = 0 with its toe spheres and the heels 1.4 mm above the ground.

use glam::Vec3;
use serde::Serialize;

use crate::skeleton::{joint::*, NUM_JOINTS};

/// Number of spheres in the body.
pub const NUM_SPHERES: usize = 45;

/// A sphere: centre (metres, world frame) and radius (metres).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Sphere {
    /// Centre, metres.
    pub center: Vec3,
    /// Radius, metres.
    pub radius: f32,
}

impl Sphere {
    /// Height of the lowest point of the sphere above the ground (negative below it), metres.
    pub fn bottom(&self) -> f32 {
        self.center.y - self.radius
    }

    /// Volume, cubic metres.
    pub fn volume(&self) -> f32 {
        4.0 / 3.0 * std::f32::consts::PI * self.radius * self.radius * self.radius
    }

    /// Surface-to-surface distance to `other` (negative when they overlap), metres.
    pub fn gap(&self, other: &Sphere) -> f32 {
        (self.center - other.center).length() - self.radius - other.radius
    }
}

/// Where a sphere sits, from the joint positions.
#[derive(Clone, Copy, Debug)]
enum Place {
    /// On a joint.
    Joint(usize),
    /// On the segment from joint `a` to joint `b`, at fraction `t`.
    Lerp(usize, usize, f32),
    /// Below the ankle `a`, `HEEL_DROP` metres along the shin direction from knee `k` to `a`.
    Heel(usize, usize),
}

/// How far the heel sphere sits below the ankle joint along the shin, metres.
const HEEL_DROP: f32 = 0.045;

/// One sphere of the body: placement, radius, and the skeleton joint it belongs to.
#[derive(Clone, Copy, Debug)]
struct Spec {
    place: Place,
    radius: f32,
    joint: usize,
}

const fn at(j: usize, radius: f32) -> Spec {
    Spec { place: Place::Joint(j), radius, joint: j }
}

const fn seg(a: usize, b: usize, t: f32, radius: f32) -> Spec {
    Spec { place: Place::Lerp(a, b, t), radius, joint: a }
}

const fn heel(ankle: usize, knee: usize, radius: f32) -> Spec {
    Spec { place: Place::Heel(ankle, knee), radius, joint: ankle }
}

/// The body, sphere by sphere. Indices are stable (see the `*_SPHERE` constants).
const SPECS: [Spec; NUM_SPHERES] = [
    // Trunk and head (0..=8).
    at(PELVIS, 0.094),
    at(LEFT_HIP, 0.070),
    at(RIGHT_HIP, 0.070),
    at(SPINE1, 0.080),
    at(SPINE2, 0.085),
    at(SPINE3, 0.100),
    seg(SPINE3, NECK, 0.5, 0.100),
    at(NECK, 0.060),
    at(HEAD, 0.101),
    // Collars and shoulders (9..=12).
    at(LEFT_COLLAR, 0.070),
    at(RIGHT_COLLAR, 0.070),
    at(LEFT_SHOULDER, 0.060),
    at(RIGHT_SHOULDER, 0.060),
    // Left arm (13..=18).
    seg(LEFT_SHOULDER, LEFT_ELBOW, 0.33, 0.052),
    seg(LEFT_SHOULDER, LEFT_ELBOW, 0.67, 0.052),
    at(LEFT_ELBOW, 0.045),
    seg(LEFT_ELBOW, LEFT_WRIST, 0.5, 0.041),
    at(LEFT_WRIST, 0.032),
    at(LEFT_HAND, 0.034),
    // Right arm (19..=24).
    seg(RIGHT_SHOULDER, RIGHT_ELBOW, 0.33, 0.052),
    seg(RIGHT_SHOULDER, RIGHT_ELBOW, 0.67, 0.052),
    at(RIGHT_ELBOW, 0.045),
    seg(RIGHT_ELBOW, RIGHT_WRIST, 0.5, 0.041),
    at(RIGHT_WRIST, 0.032),
    at(RIGHT_HAND, 0.034),
    // Left leg (25..=34).
    seg(LEFT_HIP, LEFT_KNEE, 0.25, 0.068),
    seg(LEFT_HIP, LEFT_KNEE, 0.50, 0.062),
    seg(LEFT_HIP, LEFT_KNEE, 0.75, 0.057),
    at(LEFT_KNEE, 0.054),
    seg(LEFT_KNEE, LEFT_ANKLE, 0.33, 0.050),
    seg(LEFT_KNEE, LEFT_ANKLE, 0.67, 0.045),
    at(LEFT_ANKLE, 0.045),
    heel(LEFT_ANKLE, LEFT_KNEE, 0.022),
    seg(LEFT_ANKLE, LEFT_FOOT, 0.5, 0.035),
    at(LEFT_FOOT, 0.020),
    // Right leg (35..=44).
    seg(RIGHT_HIP, RIGHT_KNEE, 0.25, 0.068),
    seg(RIGHT_HIP, RIGHT_KNEE, 0.50, 0.062),
    seg(RIGHT_HIP, RIGHT_KNEE, 0.75, 0.057),
    at(RIGHT_KNEE, 0.054),
    seg(RIGHT_KNEE, RIGHT_ANKLE, 0.33, 0.050),
    seg(RIGHT_KNEE, RIGHT_ANKLE, 0.67, 0.045),
    at(RIGHT_ANKLE, 0.045),
    heel(RIGHT_ANKLE, RIGHT_KNEE, 0.022),
    seg(RIGHT_ANKLE, RIGHT_FOOT, 0.5, 0.035),
    at(RIGHT_FOOT, 0.020),
];

/// Index of the left hand sphere.
pub const LEFT_HAND_SPHERE: usize = 18;
/// Index of the right hand sphere.
pub const RIGHT_HAND_SPHERE: usize = 24;
/// Indices of the hand spheres (left, right).
pub const HAND_SPHERES: [usize; 2] = [LEFT_HAND_SPHERE, RIGHT_HAND_SPHERE];

/// Indices of the foot spheres (ankle, heel, mid-foot, toe of the left foot, then the right).
pub const FOOT_SPHERES: [usize; 8] = [31, 32, 33, 34, 41, 42, 43, 44];

/// Radius of sphere `i`, metres.
pub fn sphere_radius(i: usize) -> f32 {
    SPECS[i].radius
}

/// The skeleton joint sphere `i` belongs to (the joint it sits on, or the start of its bone).
pub fn sphere_joint(i: usize) -> usize {
    SPECS[i].joint
}

/// The 45 spheres of a pose given its 24 global joint positions (e.g. [`crate::Clip::fk_positions`]).
pub fn body_spheres(p: &[Vec3; NUM_JOINTS]) -> [Sphere; NUM_SPHERES] {
    let mut out = [Sphere::default(); NUM_SPHERES];
    body_spheres_into(p, &mut out);
    out
}

/// [`body_spheres`] into a caller-provided array (no allocation).
pub fn body_spheres_into(p: &[Vec3; NUM_JOINTS], out: &mut [Sphere; NUM_SPHERES]) {
    for (s, spec) in out.iter_mut().zip(SPECS.iter()) {
        s.center = match spec.place {
            Place::Joint(j) => p[j],
            Place::Lerp(a, b, t) => p[a].lerp(p[b], t),
            Place::Heel(a, k) => p[a] + (p[a] - p[k]).normalize_or(Vec3::NEG_Y) * HEEL_DROP,
        };
        s.radius = spec.radius;
    }
}

/// Height of the lowest sphere surface above the ground (negative below it), metres.
pub fn lowest_surface(spheres: &[Sphere]) -> f32 {
    spheres.iter().map(Sphere::bottom).fold(f32::INFINITY, f32::min)
}

/// Axis-aligned bounds (min, max) of a set of spheres.
pub fn bounds(spheres: &[Sphere]) -> (Vec3, Vec3) {
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    for s in spheres {
        lo = lo.min(s.center - Vec3::splat(s.radius));
        hi = hi.max(s.center + Vec3::splat(s.radius));
    }
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::{Skeleton, MIRROR};

    fn rest() -> [Vec3; NUM_JOINTS] {
        let p = Skeleton::standard().standing_rest_positions();
        std::array::from_fn(|j| p[j])
    }

    #[test]
    fn standing_rest_pose_touches_the_ground() {
        let s = body_spheres(&rest());
        let low = lowest_surface(&s);
        assert!(low.abs() < 0.01, "lowest sphere surface at {low} m");
        // Every foot sphere is at or above the ground; nothing else comes near it.
        for (i, sp) in s.iter().enumerate() {
            assert!(sp.bottom() > -1e-4, "sphere {i} is {} m below ground", -sp.bottom());
        }
    }

    #[test]
    fn body_is_left_right_symmetric_and_hands_are_hands() {
        let s = body_spheres(&rest());
        for i in 0..NUM_SPHERES {
            let j = (0..NUM_SPHERES)
                .find(|&k| {
                    let a = s[i].center;
                    let b = s[k].center;
                    (a - Vec3::new(-b.x, b.y, b.z)).length() < 1e-5
                })
                .unwrap_or_else(|| panic!("sphere {i} has no mirror partner"));
            assert_eq!(s[i].radius, s[j].radius);
            assert_eq!(sphere_joint(j), MIRROR[sphere_joint(i)]);
        }
        assert_eq!(sphere_joint(LEFT_HAND_SPHERE), LEFT_HAND);
        assert_eq!(sphere_joint(RIGHT_HAND_SPHERE), RIGHT_HAND);
        let vol: f32 = s.iter().map(Sphere::volume).sum();
        assert!(vol > 0.03 && vol < 0.09, "total sphere volume {vol} m³");
    }
}
