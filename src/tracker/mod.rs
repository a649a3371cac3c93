//! Physical mapping: a multi-agent humanoid simulation in rapier that tracks target motion and
//! returns physically valid motion, per tick ([`World`]) and per clip ([`map_clip`]).
//!
//! The pieces: [`BodyModel`] (read-only body description, shareable across threads),
//! [`TrackerConfig`] (every gain and limit, documented defaults), [`World`] (the mutable scene:
//! ground, agents, motors, root assist, failure recovery), and the per-clip driver.

pub mod body;
pub mod config;
pub mod footlock;
pub mod mapping;
pub mod world;

pub use body::{BodyModel, BodyPart, PartShape};
pub use mapping::{map_clip, map_clips, AssistReport, FootLockReport, FrameRange, MapReport};
pub use config::{JointGains, TrackerConfig};
pub use world::{AgentPose, AgentStatus, PoseOut, Targets, World, MAX_AGENTS, POSITION_FLOATS, ROTATION_FLOATS};
