//! Composed pairs: two real single-person clips placed in a spatial relation (side by side,
//! facing each other, one following the other, one passing the other), with a caption built
//! from the two persons' captions. Physical mapping later resolves their contacts.

use glam::{Quat, Vec3};

use crate::error::Result;
use crate::motion::{ops, Clip};
use crate::skeleton::Skeleton;

/// How the second person is placed relative to the first.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Relation {
    /// B stands 0.9 m to A's right, facing the same way.
    SideBySide,
    /// B stands 1.6 m in front of A, facing A.
    Facing,
    /// B starts 1.5 m behind A, facing the same way.
    Following,
    /// B starts 3.5 m ahead and 0.8 m to the side, facing A: their paths cross.
    Passing,
}

impl Relation {
    /// All relations, in the order composition cycles through them.
    pub const ALL: [Relation; 4] =
        [Relation::SideBySide, Relation::Facing, Relation::Following, Relation::Passing];

    /// Short name (written to the dataset).
    pub fn name(self) -> &'static str {
        match self {
            Relation::SideBySide => "side_by_side",
            Relation::Facing => "facing",
            Relation::Following => "following",
            Relation::Passing => "passing",
        }
    }

    fn placement(self) -> (Quat, Vec3) {
        use std::f32::consts::PI;
        match self {
            Relation::SideBySide => (Quat::IDENTITY, Vec3::new(-0.9, 0.0, 0.0)),
            Relation::Facing => (Quat::from_rotation_y(PI), Vec3::new(0.0, 0.0, 1.6)),
            Relation::Following => (Quat::IDENTITY, Vec3::new(0.0, 0.0, -1.5)),
            Relation::Passing => (Quat::from_rotation_y(PI), Vec3::new(-0.8, 0.0, 3.5)),
        }
    }

    /// A two-person caption from the two persons' single captions (verb phrases such as
    /// "walks forward and stops"). "the first person" is A, "the second person" B.
    pub fn caption(self, a: &str, b: &str) -> String {
        match self {
            Relation::SideBySide => {
                format!("two people side by side: the first person {a}, the second person {b}")
            }
            Relation::Facing => format!(
                "two people face each other; the first person {a} while the second person {b}"
            ),
            Relation::Following => format!(
                "the second person follows behind the first person; the first person {a} and the second person {b}"
            ),
            Relation::Passing => format!(
                "two people walk past each other; the first person {a} and the second person {b}"
            ),
        }
    }
}

/// Places single-person clips `a` and `b` (same fps) in `rel`: both canonicalized (root at
/// x = z = 0 facing +Z in their first frame), B moved rigidly, cut to the shorter length.
pub fn compose(sk: &Skeleton, a: &Clip, b: &Clip, rel: Relation, max_frames: usize) -> Result<Clip> {
    let n = a.frames().min(b.frames()).min(max_frames);
    let a = ops::canonicalize(sk, &a.select_persons(&[0])?.slice_frames(0, n)?)?;
    let b = ops::canonicalize(sk, &b.select_persons(&[0])?.slice_frames(0, n)?)?;
    let (rot, off) = rel.placement();
    let b = ops::transform(sk, &b, rot, off)?;
    Clip::stack(&[a, b])
}
