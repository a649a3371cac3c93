//! `physiinter convert`: retarget BVH files (the persons of one clip) onto the standard
//! skeleton and write one standard BVH per person (`{OUT_PREFIX}_0.bvh`, …).

use std::io::Write as _;
use std::path::PathBuf;

use clap::Args as ClapArgs;
use physiinter::io::{load_bvh_clip, save_bvh_clip};
use physiinter::Result;

use crate::info::import_options;

/// Arguments of `physiinter convert`.
#[derive(ClapArgs)]
pub struct Args {
    /// BVH files, one per person of one clip (same world frame).
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Output prefix: writes `{prefix}_0.bvh`, `{prefix}_1.bvh`, … (the folder must exist).
    #[arg(short = 'o', long = "output")]
    out_prefix: PathBuf,
    /// Source frame rate, overriding the files' `Frame Time` (e.g. 120 for CMU 18_01).
    #[arg(long)]
    fps_override: Option<f32>,
    /// Rate of the written clip (default 30).
    #[arg(long, default_value_t = 30.0)]
    target_fps: f32,
    /// Joint map JSON file (default: detect a built-in map from the joint names).
    #[arg(long)]
    joint_map: Option<PathBuf>,
}

/// Run `physiinter convert`: prints the written paths, one per line.
pub fn run(a: Args) -> Result<()> {
    let opts = import_options(a.fps_override, a.target_fps, a.joint_map.as_ref())?;
    let clip = load_bvh_clip(&a.files, &opts)?;
    let mut out = std::io::stdout().lock();
    for p in save_bvh_clip(&clip, &a.out_prefix)? {
        writeln!(out, "{}", p.display()).map_err(|e| physiinter::Error::io("<stdout>", e))?;
    }
    Ok(())
}
