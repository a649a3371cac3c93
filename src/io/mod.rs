//! File input and output: BVH import (parse any BVH, retarget it onto the standard skeleton)
//! and BVH export of the standard skeleton.
//!
//! - [`bvh`]: the parser and the source skeleton's forward kinematics.
//! - [`joint_map`]: joint maps as data (`src/io/maps/*.json`, built in; or a user file).
//! - [`retarget`](mod@retarget): source files → a [`Clip`] on the standard skeleton.
//! - [`export`]: a [`Clip`] → BVH text / files.
//!
//! Several files given together are the persons of one clip, recorded in one world frame.

pub mod bvh;
pub mod export;
pub mod joint_map;
pub mod retarget;

use std::io::Read as _;
use std::path::Path;

pub use bvh::{parse_bvh, parse_bvh_bytes, Bvh, BvhJoint, Channel};
pub use export::{clip_to_bvh_string, save_bvh_clip, try_clip_to_bvh_string};
pub use joint_map::{detect_joint_map, JointMap, JointSource};
pub use retarget::{has_leading_tpose, retarget, retarget_with_report, FileReport, ImportOptions, ImportReport};

use crate::error::{Error, Result};
use crate::motion::Clip;

/// Largest BVH file read from disk, bytes.
pub const MAX_BVH_FILE_BYTES: u64 = 1 << 30;

/// Read and parse one BVH file (refuses files over [`MAX_BVH_FILE_BYTES`] before reading).
pub fn read_bvh_file(path: impl AsRef<Path>) -> Result<Bvh> {
    let path = path.as_ref();
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let len = file.metadata().map_err(|e| Error::io(path, e))?.len();
    if len > MAX_BVH_FILE_BYTES {
        return Err(Error::Limit(format!(
            "{}: {len} bytes exceed the BVH file limit of {MAX_BVH_FILE_BYTES}",
            path.display()
        )));
    }
    let mut bytes = Vec::with_capacity(len as usize);
    file.take(MAX_BVH_FILE_BYTES + 1).read_to_end(&mut bytes).map_err(|e| Error::io(path, e))?;
    parse_bvh_bytes(&path.display().to_string(), &bytes)
}

/// Load BVH files as the persons of one clip (one file per person, one world frame) and
/// retarget them onto the standard skeleton.
pub fn load_bvh_clip<P: AsRef<Path>>(paths: &[P], opts: &ImportOptions) -> Result<Clip> {
    load_bvh_clip_with_report(paths, opts).map(|(c, _)| c)
}

/// [`load_bvh_clip`], also returning what the import did.
pub fn load_bvh_clip_with_report<P: AsRef<Path>>(
    paths: &[P],
    opts: &ImportOptions,
) -> Result<(Clip, ImportReport)> {
    let files = paths.iter().map(read_bvh_file).collect::<Result<Vec<_>>>()?;
    retarget_with_report(&files, opts)
}

/// Parse BVH texts given as `(name, text)` pairs (the persons of one clip) and retarget them.
pub fn parse_bvh_clip(texts: &[(&str, &str)], opts: &ImportOptions) -> Result<Clip> {
    let files = texts.iter().map(|(n, t)| parse_bvh(n, t)).collect::<Result<Vec<_>>>()?;
    retarget(&files, opts)
}
