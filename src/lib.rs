//! PhysiInter: text-driven two-person interaction generation and physical mapping.
//!
//! The crate is organised as in DESIGN.md §2: [`skeleton`] and [`motion`] are the core data
//! model, [`io`] reads and writes files, [`metrics`] measures physical plausibility,
//! [`tracker`] is the physical mapping (a multi-agent humanoid simulation), [`generator`] runs
//! the diffusion model, and `ffi` is the C ABI (and nothing else).
//!
//! Conventions (fixed): metres, seconds, radians; right-handed, Y up, ground at y = 0; 30 fps
//! unless a clip says otherwise; quaternions in glam's `(x, y, z, w)` order.
#![warn(missing_docs)]

pub mod dataset;
pub mod error;
pub mod ffi;
pub mod generator;
pub mod io;
pub mod metrics;
pub mod motion;
pub mod render;
pub mod skeleton;
pub mod tracker;

pub use error::{Error, Result};
pub use motion::Clip;
pub use skeleton::Skeleton;

/// The crate version, `MAJOR.MINOR.PATCH`.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
