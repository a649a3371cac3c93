//! Motion core: the [`Clip`] in the paper's 264-d representation, rotations, FK/IK and
//! whole-clip operations.

pub mod clip;
pub mod kinematics;
pub mod ops;
pub mod rotation;

pub use clip::{Clip, RotationTrack, FEATURE_DIM, MAX_FRAMES, MAX_PERSONS, POS_OFFSET, ROT_OFFSET, VEL_OFFSET};
