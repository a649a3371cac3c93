//! The standard skeleton: joint names, parents, rest offsets, mirror pairs and body proportions.
//!
//! Every clip in the library lives on this one skeleton (HumanML3D's "uniform skeleton" step):
//! the 22 SMPL body joints in HumanML3D order plus two hand joints (22 = left hand, child of
//! the left wrist; 23 = right hand, child of the right wrist). The rest pose is a symmetric
//! T-pose built from HumanML3D's standard bone lengths (left and right averaged), Y up, the body
//! facing +Z, its left side towards +X, the toes' joints 2 cm above the ground.

use glam::Vec3;
use serde::Serialize;

/// Joints of the full skeleton (22 body joints + 2 hands).
pub const NUM_JOINTS: usize = 24;
/// Joints of the motion representation (the 22 SMPL body joints).
pub const NUM_BODY_JOINTS: usize = 22;

/// Joint indices by name, for readable code.
pub mod joint {
    #![allow(missing_docs)]
    pub const PELVIS: usize = 0;
    pub const LEFT_HIP: usize = 1;
    pub const RIGHT_HIP: usize = 2;
    pub const SPINE1: usize = 3;
    pub const LEFT_KNEE: usize = 4;
    pub const RIGHT_KNEE: usize = 5;
    pub const SPINE2: usize = 6;
    pub const LEFT_ANKLE: usize = 7;
    pub const RIGHT_ANKLE: usize = 8;
    pub const SPINE3: usize = 9;
    pub const LEFT_FOOT: usize = 10;
    pub const RIGHT_FOOT: usize = 11;
    pub const NECK: usize = 12;
    pub const LEFT_COLLAR: usize = 13;
    pub const RIGHT_COLLAR: usize = 14;
    pub const HEAD: usize = 15;
    pub const LEFT_SHOULDER: usize = 16;
    pub const RIGHT_SHOULDER: usize = 17;
    pub const LEFT_ELBOW: usize = 18;
    pub const RIGHT_ELBOW: usize = 19;
    pub const LEFT_WRIST: usize = 20;
    pub const RIGHT_WRIST: usize = 21;
    pub const LEFT_HAND: usize = 22;
    pub const RIGHT_HAND: usize = 23;
}

/// Joint names, index = joint id.
pub const JOINT_NAMES: [&str; NUM_JOINTS] = [
    "pelvis",
    "left_hip",
    "right_hip",
    "spine1",
    "left_knee",
    "right_knee",
    "spine2",
    "left_ankle",
    "right_ankle",
    "spine3",
    "left_foot",
    "right_foot",
    "neck",
    "left_collar",
    "right_collar",
    "head",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_hand",
    "right_hand",
];

/// Parent of each joint; `-1` for the root. Parents always precede their children.
pub const PARENTS: [i32; NUM_JOINTS] = [
    -1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21,
];

/// Left/right mirror partner of each joint (itself for joints on the mid-line).
pub const MIRROR: [usize; NUM_JOINTS] = [
    0, 2, 1, 3, 5, 4, 6, 8, 7, 9, 11, 10, 12, 14, 13, 15, 17, 16, 19, 18, 21, 20, 23, 22,
];

/// Joints touching the ground when standing: left ankle, left foot, right ankle, right foot.
pub const FOOT_JOINTS: [usize; 4] = [
    joint::LEFT_ANKLE,
    joint::LEFT_FOOT,
    joint::RIGHT_ANKLE,
    joint::RIGHT_FOOT,
];

/// Height of the toe ("foot") joints above the ground in the rest pose, metres.
pub const REST_FOOT_JOINT_HEIGHT: f32 = 0.02;

/// Length in metres of the bone ending at each joint (HumanML3D's standard lengths, left and
/// right averaged so that the skeleton is symmetric; hands added at 8 cm).
const BONE_LENGTHS: [f32; NUM_JOINTS] = [
    0.0, 0.1065, 0.1065, 0.1316, 0.3919, 0.3919, 0.1432, 0.4290, 0.4290, 0.0574, 0.1464,
    0.1464, 0.2194, 0.14045, 0.14045, 0.1030, 0.1273, 0.1273, 0.25995, 0.25995, 0.26795,
    0.26795, 0.08, 0.08,
];

/// Unnormalized rest direction of the bone ending at each joint (T-pose, +X = body's left).
const BONE_DIRS: [[f32; 3]; NUM_JOINTS] = [
    [0.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [-1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, -1.0, 0.0],
    [0.0, -1.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, -1.0, 0.0],
    [0.0, -1.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, -0.35, 1.0],
    [0.0, -0.35, 1.0],
    [0.0, 1.0, 0.0],
    [1.0, 0.0, 0.0],
    [-1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [1.0, 0.0, 0.0],
    [-1.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [-1.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [-1.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [-1.0, 0.0, 0.0],
];

/// A skeleton: topology plus rest offsets (the vector from parent to joint in the parent's
/// frame when all local rotations are identity). Read-only; share it freely.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Skeleton {
    /// Joint names.
    pub names: Vec<String>,
    /// Parent per joint, `-1` for the root.
    pub parents: Vec<i32>,
    /// Rest offset of each joint from its parent, metres (zero for the root).
    pub offsets: Vec<Vec3>,
    /// Pelvis height of the rest pose when its feet stand on y = 0, metres.
    pub rest_root_height: f32,
}

impl Skeleton {
    /// The library's standard 24-joint skeleton.
    pub fn standard() -> Skeleton {
        let offsets: Vec<Vec3> = (0..NUM_JOINTS)
            .map(|j| {
                let d = Vec3::from(BONE_DIRS[j]);
                if d == Vec3::ZERO {
                    Vec3::ZERO
                } else {
                    d.normalize() * BONE_LENGTHS[j]
                }
            })
            .collect();
        let mut sk = Skeleton {
            names: JOINT_NAMES.iter().map(|s| s.to_string()).collect(),
            parents: PARENTS.to_vec(),
            offsets,
            rest_root_height: 0.0,
        };
        let rest = sk.rest_positions(Vec3::ZERO);
        sk.rest_root_height = REST_FOOT_JOINT_HEIGHT - rest[joint::LEFT_FOOT].y;
        sk
    }

    /// Number of joints.
    pub fn len(&self) -> usize {
        self.parents.len()
    }

    /// True when the skeleton has no joints.
    pub fn is_empty(&self) -> bool {
        self.parents.is_empty()
    }

    /// Parent of `j`, `None` for the root.
    pub fn parent(&self, j: usize) -> Option<usize> {
        usize::try_from(self.parents[j]).ok()
    }

    /// Children of `j`, in index order.
    pub fn children(&self, j: usize) -> impl Iterator<Item = usize> + '_ {
        self.parents
            .iter()
            .enumerate()
            .filter(move |(_, &p)| p == j as i32)
            .map(|(c, _)| c)
    }

    /// Length of the bone ending at `j`, metres.
    pub fn bone_length(&self, j: usize) -> f32 {
        self.offsets[j].length()
    }

    /// Global joint positions of the rest pose with the root at `root`.
    pub fn rest_positions(&self, root: Vec3) -> Vec<Vec3> {
        let mut p = vec![Vec3::ZERO; self.len()];
        for j in 0..self.len() {
            p[j] = match self.parent(j) {
                None => root,
                Some(par) => p[par] + self.offsets[j],
            };
        }
        p
    }

    /// Rest pose standing on the ground (toe joints at [`REST_FOOT_JOINT_HEIGHT`]).
    pub fn standing_rest_positions(&self) -> Vec<Vec3> {
        self.rest_positions(Vec3::new(0.0, self.rest_root_height, 0.0))
    }

    /// Index of the joint named `name`.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parents_precede_children_and_mirror_is_an_involution() {
        for j in 1..NUM_JOINTS {
            assert!((PARENTS[j] as usize) < j);
        }
        for j in 0..NUM_JOINTS {
            assert_eq!(MIRROR[MIRROR[j]], j);
            let p = PARENTS[j];
            if p >= 0 {
                assert_eq!(PARENTS[MIRROR[j]], MIRROR[p as usize] as i32);
            }
        }
    }

    #[test]
    fn standard_skeleton_is_symmetric_and_stands_on_the_ground() {
        let sk = Skeleton::standard();
        for j in 0..NUM_JOINTS {
            let o = sk.offsets[j];
            let m = sk.offsets[MIRROR[j]];
            assert!((o - Vec3::new(-m.x, m.y, m.z)).length() < 1e-6, "joint {j}");
        }
        let p = sk.standing_rest_positions();
        let min_y = p.iter().map(|v| v.y).fold(f32::INFINITY, f32::min);
        assert!((min_y - REST_FOOT_JOINT_HEIGHT).abs() < 1e-6);
        assert!(sk.rest_root_height > 0.84 && sk.rest_root_height < 0.92);
        assert!((sk.bone_length(joint::LEFT_KNEE) - 0.3919).abs() < 1e-6);
    }
}
