//! `BodyModel`: the read-only humanoid description (24 rigid parts along the standard skeleton,
//! their shapes, masses and joint frames) shared by every tracker world.

use glam::{Quat, Vec3};
use serde::Serialize;

use crate::error::Result;
use crate::skeleton::{joint::*, Skeleton, NUM_JOINTS};

use super::config::TrackerConfig;

/// A collision shape in the local frame of its body (origin at the body's joint, axes those of
/// the joint's global rotation; identity in the skeleton's rest T-pose).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum PartShape {
    /// A sphere.
    Ball {
        /// Centre, metres.
        center: Vec3,
        /// Radius, metres.
        radius: f32,
    },
    /// A capsule between two points.
    Capsule {
        /// First end of the segment, metres.
        a: Vec3,
        /// Second end of the segment, metres.
        b: Vec3,
        /// Radius, metres.
        radius: f32,
    },
    /// An axis-aligned (in the body frame) box.
    Cuboid {
        /// Centre, metres.
        center: Vec3,
        /// Half extents, metres.
        half: Vec3,
    },
}

impl PartShape {
    /// Volume, m³.
    pub fn volume(&self) -> f32 {
        use std::f32::consts::PI;
        match *self {
            PartShape::Ball { radius, .. } => 4.0 / 3.0 * PI * radius.powi(3),
            PartShape::Capsule { a, b, radius } => {
                PI * radius * radius * (b - a).length() + 4.0 / 3.0 * PI * radius.powi(3)
            }
            PartShape::Cuboid { half, .. } => 8.0 * half.x * half.y * half.z,
        }
    }

    /// Lowest world height of the shape when its body sits at `pos` with rotation `rot`.
    pub fn lowest_y(&self, pos: Vec3, rot: Quat) -> f32 {
        match *self {
            PartShape::Ball { center, radius } => (pos + rot * center).y - radius,
            PartShape::Capsule { a, b, radius } => {
                (pos + rot * a).y.min((pos + rot * b).y) - radius
            }
            PartShape::Cuboid { center, half } => {
                let mut m = f32::INFINITY;
                for i in 0..8 {
                    let c = Vec3::new(
                        if i & 1 == 0 { -half.x } else { half.x },
                        if i & 2 == 0 { -half.y } else { half.y },
                        if i & 4 == 0 { -half.z } else { half.z },
                    );
                    m = m.min((pos + rot * (center + c)).y);
                }
                m
            }
        }
    }
}

/// One rigid part of the humanoid: the body of joint `joint`, spanning from it toward its child.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct BodyPart {
    /// Skeleton joint this part hangs from (its frame origin).
    pub joint: usize,
    /// Collision and mass shape.
    pub shape: PartShape,
    /// Mass, kg.
    pub mass: f32,
    /// True for the ankle and toe parts (foot friction applies).
    pub is_foot: bool,
}

/// The humanoid description: read-only, `Send + Sync`, shared by worlds and threads.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BodyModel {
    skeleton: Skeleton,
    parts: Vec<BodyPart>,
    mass: f32,
    /// Approximate rotational inertia of the whole body about the pelvis, kg·m² (used to scale
    /// the root assist torque).
    root_inertia: f32,
}

/// Heel sphere drop below the ankle and toe sphere radius of the metrics' body (metres).
const HEEL_DROP: f32 = 0.045;
const TOE_RADIUS: f32 = 0.020;

fn capsule_along(o: Vec3, t0: f32, t1: f32, radius: f32) -> PartShape {
    PartShape::Capsule { a: o * t0, b: o * t1, radius }
}

impl BodyModel {
    /// The standard humanoid: PHC's part radii on [`Skeleton::standard`], scaled to
    /// `cfg.body_mass` kilograms.
    pub fn standard(cfg: &TrackerConfig) -> Result<BodyModel> {
        cfg.validate()?;
        Ok(Self::from_skeleton(Skeleton::standard(), cfg.body_mass))
    }

    /// A humanoid on `skeleton` (the 24-joint layout) weighing `mass` kilograms.
    pub fn from_skeleton(skeleton: Skeleton, mass: f32) -> BodyModel {
        let o = |j: usize| skeleton.offsets[j];
        let rest = skeleton.standing_rest_positions();
        // Heights of the foot joints above their sole in the rest pose.
        let ankle_h = rest[LEFT_ANKLE].y;
        let toe_h = rest[LEFT_FOOT].y;
        let toe_dz = o(LEFT_FOOT).z;
        let shape = |j: usize| -> PartShape {
            match j {
                PELVIS => PartShape::Ball { center: Vec3::new(0.0, -0.01, 0.0), radius: 0.094 },
                LEFT_HIP | RIGHT_HIP => capsule_along(o(j + 3), 0.12, 0.88, 0.062),
                LEFT_KNEE | RIGHT_KNEE => capsule_along(o(j + 3), 0.08, 0.86, 0.054),
                LEFT_ANKLE | RIGHT_ANKLE => {
                    // The sole of the metrics' foot (metrics::body): from the heel sphere below
                    // the ankle to the bottom of the mid-foot sphere, so the contact surface the
                    // simulation stands on is the one Penetration and Float measure.
                    let (heel_r, mid_r) = (0.022, 0.035);
                    let mid = o(j + 3) * 0.5;
                    PartShape::Capsule {
                        a: Vec3::new(0.0, -HEEL_DROP, 0.0),
                        b: mid - Vec3::Y * (mid_r - heel_r),
                        radius: heel_r,
                    }
                }
                LEFT_FOOT | RIGHT_FOOT => PartShape::Ball { center: Vec3::ZERO, radius: TOE_RADIUS },
                SPINE1 => capsule_along(o(SPINE2), 0.0, 1.0, 0.08),
                SPINE2 => capsule_along(o(SPINE3), 0.0, 1.0, 0.09),
                SPINE3 => capsule_along(o(NECK), 0.1, 0.55, 0.10),
                NECK => capsule_along(o(HEAD), 0.0, 1.0, 0.05),
                HEAD => PartShape::Ball { center: Vec3::new(0.0, 0.08, 0.01), radius: 0.101 },
                LEFT_COLLAR | RIGHT_COLLAR => capsule_along(o(j + 3), 0.25, 0.85, 0.05),
                LEFT_SHOULDER | RIGHT_SHOULDER => capsule_along(o(j + 2), 0.1, 0.9, 0.052),
                LEFT_ELBOW | RIGHT_ELBOW => capsule_along(o(j + 2), 0.08, 0.92, 0.041),
                LEFT_WRIST | RIGHT_WRIST => capsule_along(o(j + 2), 0.15, 0.6, 0.032),
                _ => {
                    // Hands: a ball a little beyond the hand joint.
                    let dir = o(j).normalize_or_zero();
                    PartShape::Ball { center: dir * 0.01, radius: 0.034 }
                }
            }
        };
        let mut parts: Vec<BodyPart> = (0..NUM_JOINTS)
            .map(|j| BodyPart {
                joint: j,
                shape: shape(j),
                mass: 0.0,
                is_foot: matches!(j, LEFT_ANKLE | RIGHT_ANKLE | LEFT_FOOT | RIGHT_FOOT),
            })
            .collect();
        // Mass by volume; the feet weigh what a foot-sized box would (their thin sole shapes
        // would make them a fifth as heavy, and light feet chatter on the ground).
        let mass_volume = |p: &BodyPart| -> f32 {
            match p.joint {
                LEFT_ANKLE | RIGHT_ANKLE => 0.092 * ankle_h * (toe_dz + 0.025),
                LEFT_FOOT | RIGHT_FOOT => 0.092 * (toe_h + 0.015) * 0.09,
                _ => p.shape.volume(),
            }
        };
        let volume: f32 = parts.iter().map(mass_volume).sum();
        let density = mass / volume;
        for p in &mut parts {
            p.mass = mass_volume(p) * density;
        }
        let mut root_inertia = 0.0;
        for p in &parts {
            root_inertia += p.mass * (rest[p.joint] - rest[0]).length_squared();
        }
        BodyModel { skeleton, parts, mass, root_inertia: root_inertia.max(1.0) }
    }

    /// The skeleton the body is built on.
    pub fn skeleton(&self) -> &Skeleton {
        &self.skeleton
    }

    /// The 24 parts, index = joint.
    pub fn parts(&self) -> &[BodyPart] {
        &self.parts
    }

    /// Total mass, kg.
    pub fn mass(&self) -> f32 {
        self.mass
    }

    /// Approximate rotational inertia about the pelvis, kg·m².
    pub fn root_inertia(&self) -> f32 {
        self.root_inertia
    }

    /// Lowest point of the body's shapes when its joints have the given global positions and
    /// rotations.
    pub fn lowest_point(&self, pos: &[Vec3], global: &[Quat]) -> f32 {
        self.parts
            .iter()
            .map(|p| p.shape.lowest_y(pos[p.joint], global[p.joint]))
            .fold(f32::INFINITY, f32::min)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn standard_body_weighs_the_configured_mass_and_stands_on_its_soles() {
        let cfg = TrackerConfig::default();
        let m = BodyModel::standard(&cfg).unwrap();
        let total: f32 = m.parts().iter().map(|p| p.mass).sum();
        assert!((total - 70.0).abs() < 1e-3, "{total}");
        let rest = m.skeleton().standing_rest_positions();
        let low = m.lowest_point(&rest, &[Quat::IDENTITY; NUM_JOINTS]);
        assert!(low.abs() < 0.02, "lowest point {low}");
        // The trunk dominates the mass, the hands are light.
        assert!(m.parts()[SPINE3].mass > m.parts()[LEFT_HAND].mass * 10.0);
        fn assert_send_sync<T: Send + Sync>() {}
        assert_send_sync::<BodyModel>();
    }
}
