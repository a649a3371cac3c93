//! The 67 body-surface markers (SSM2-like anatomical landmarks) used by the MI loss: each is a
//! joint of the standard skeleton plus an offset in that joint's frame. Defined once here;
//! Python reads them from `physiinter markers --json`.
//!
//! A marker's world position is `pos[joint] + global[joint] * offset`, where `global[joint]` is
//! the joint's global rotation (the frame that carries its child bones, see
//! [`crate::motion::kinematics`]). Offsets are in the T-pose frame: +X the body's left, +Y up,
//! +Z forward. Right-side markers mirror left-side ones (x negated).

use glam::{Quat, Vec3};
use serde::Serialize;

use crate::motion::kinematics;
use crate::skeleton::{joint::*, Skeleton, NUM_BODY_JOINTS, NUM_JOINTS};

/// Number of markers.
pub const NUM_MARKERS: usize = 67;

/// One surface marker.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Marker {
    /// Marker name (SSM2/Vicon-style where one exists).
    pub name: String,
    /// Joint the marker is attached to (index into the 24-joint skeleton).
    pub joint: usize,
    /// Offset in the joint's frame, metres.
    pub offset: [f32; 3],
}

/// Mid-line markers: (name, joint, offset).
const CENTER: [(&str, usize, [f32; 3]); 17] = [
    ("HEAD_TOP", HEAD, [0.0, 0.17, 0.0]),
    ("HEAD_FRONT", HEAD, [0.0, 0.09, 0.10]),
    ("HEAD_BACK", HEAD, [0.0, 0.09, -0.10]),
    ("C7", NECK, [0.0, 0.0, -0.07]),
    ("CLAV", SPINE3, [0.0, 0.10, 0.10]),
    ("STRN", SPINE3, [0.0, -0.05, 0.13]),
    ("T4", SPINE3, [0.0, 0.08, -0.11]),
    ("T10", SPINE2, [0.0, 0.03, -0.12]),
    ("BELLY", SPINE1, [0.0, 0.0, 0.13]),
    ("LOWBACK", SPINE1, [0.0, 0.0, -0.11]),
    ("SACR", PELVIS, [0.0, 0.06, -0.11]),
    ("PUBIS", PELVIS, [0.0, -0.06, 0.10]),
    ("CHIN", HEAD, [0.0, -0.04, 0.09]),
    ("NECK_FRONT", NECK, [0.0, 0.02, 0.06]),
    ("UPPERBACK", SPINE3, [0.0, -0.05, -0.12]),
    ("CHEST_MID", SPINE2, [0.0, 0.05, 0.13]),
    ("BUTT_MID", PELVIS, [0.0, -0.08, -0.10]),
];

/// Left-side markers (the right side mirrors them): (name without side, left joint, offset).
const LEFT: [(&str, usize, [f32; 3]); 25] = [
    ("HEAD", HEAD, [0.08, 0.09, 0.0]),
    ("SHO", LEFT_SHOULDER, [0.0, 0.06, 0.0]),
    ("UPA", LEFT_SHOULDER, [0.13, 0.0, -0.05]),
    ("UPA_FRONT", LEFT_SHOULDER, [0.13, 0.0, 0.05]),
    ("ELB", LEFT_ELBOW, [0.0, 0.0, -0.045]),
    ("ELBM", LEFT_ELBOW, [0.0, 0.0, 0.04]),
    ("FRA", LEFT_ELBOW, [0.13, 0.04, 0.0]),
    ("WRA", LEFT_WRIST, [0.0, 0.0, 0.03]),
    ("WRB", LEFT_WRIST, [0.0, 0.0, -0.03]),
    ("HAND", LEFT_HAND, [0.0, 0.03, 0.0]),
    ("FIN", LEFT_HAND, [0.07, 0.0, 0.0]),
    ("CHEST", SPINE3, [0.10, 0.02, 0.10]),
    ("SCAP", SPINE3, [0.09, 0.08, -0.10]),
    ("ASI", PELVIS, [0.10, 0.04, 0.09]),
    ("PSI", PELVIS, [0.06, 0.04, -0.10]),
    ("HIP", LEFT_HIP, [0.07, -0.05, 0.0]),
    ("THI", LEFT_HIP, [0.07, -0.22, 0.0]),
    ("THI_FRONT", LEFT_HIP, [0.0, -0.22, 0.08]),
    ("KNE", LEFT_KNEE, [0.05, 0.0, 0.0]),
    ("KNEM", LEFT_KNEE, [-0.05, 0.0, 0.0]),
    ("TIB", LEFT_KNEE, [0.0, -0.18, 0.05]),
    ("ANK", LEFT_ANKLE, [0.045, 0.0, 0.0]),
    ("HEE", LEFT_ANKLE, [0.0, -0.04, -0.07]),
    ("TOE", LEFT_FOOT, [0.0, 0.0, 0.04]),
    ("MT5", LEFT_FOOT, [0.05, -0.01, -0.04]),
];

fn mirror_joint(j: usize) -> usize {
    crate::skeleton::MIRROR[j]
}

/// The 67 markers in a fixed order: 17 mid-line, then 25 left (`L...`), then 25 right (`R...`).
pub fn markers() -> Vec<Marker> {
    let mut out = Vec::with_capacity(NUM_MARKERS);
    for (n, j, o) in CENTER {
        out.push(Marker { name: n.into(), joint: j, offset: o });
    }
    for (n, j, o) in LEFT {
        out.push(Marker { name: format!("L{n}"), joint: j, offset: o });
    }
    for (n, j, o) in LEFT {
        out.push(Marker {
            name: format!("R{n}"),
            joint: mirror_joint(j),
            offset: [-o[0], o[1], o[2]],
        });
    }
    out
}

/// Index of each marker's mirror partner (itself for mid-line markers).
pub fn mirror_index() -> Vec<usize> {
    let c = CENTER.len();
    let l = LEFT.len();
    (0..NUM_MARKERS)
        .map(|i| if i < c { i } else if i < c + l { i + l } else { i - l })
        .collect()
}

/// Marker positions for one pose given root position and the 22 local rotations.
pub fn marker_positions(sk: &Skeleton, root: Vec3, local: &[Quat; NUM_BODY_JOINTS]) -> Vec<Vec3> {
    let mut pos = [Vec3::ZERO; NUM_JOINTS];
    let mut global = [Quat::IDENTITY; NUM_JOINTS];
    kinematics::forward(sk, root, local, &mut pos, Some(&mut global));
    markers().iter().map(|m| pos[m.joint] + global[m.joint] * Vec3::from(m.offset)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sixty_seven_unique_markers_with_mirror_symmetry() {
        let ms = markers();
        assert_eq!(ms.len(), NUM_MARKERS);
        let mut names: Vec<_> = ms.iter().map(|m| m.name.clone()).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), NUM_MARKERS);
        let sk = Skeleton::standard();
        let p = marker_positions(&sk, Vec3::new(0.0, 0.9, 0.0), &[Quat::IDENTITY; 22]);
        let mi = mirror_index();
        for i in 0..NUM_MARKERS {
            let a = p[i];
            let b = p[mi[i]];
            assert!((a - Vec3::new(-b.x, b.y, b.z)).length() < 1e-5, "marker {}", ms[i].name);
        }
        // surface markers sit near, but not on, their joints; the body is ~1.7 m tall
        let top = p.iter().map(|v| v.y).fold(f32::MIN, f32::max);
        let bottom = p.iter().map(|v| v.y).fold(f32::MAX, f32::min);
        assert!(top - bottom > 1.4 && top - bottom < 2.0, "{top} {bottom}");
    }
}
