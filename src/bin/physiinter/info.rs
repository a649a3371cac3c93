//! `physiinter info`: load BVH files (the persons of one clip), retarget them, print a JSON
//! summary (persons, frames, fps, duration, root height range, and what the import did).

use std::io::Write as _;
use std::path::PathBuf;

use clap::Args as ClapArgs;
use physiinter::io::{load_bvh_clip_with_report, ImportOptions, JointMap};
use physiinter::Result;
use serde::Serialize;

/// Arguments of `physiinter info`.
#[derive(ClapArgs)]
pub struct Args {
    /// BVH files, one per person of one clip (same world frame).
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Source frame rate, overriding the files' `Frame Time` (e.g. 120 for CMU 18_01).
    #[arg(long)]
    fps_override: Option<f32>,
    /// Rate of the retargeted clip (default 30).
    #[arg(long, default_value_t = 30.0)]
    target_fps: f32,
    /// Joint map JSON file (default: detect a built-in map from the joint names).
    #[arg(long)]
    joint_map: Option<PathBuf>,
}

/// Import options from the shared flags (also used by `convert`).
pub fn import_options(fps_override: Option<f32>, target_fps: f32, joint_map: Option<&PathBuf>) -> Result<ImportOptions> {
    Ok(ImportOptions {
        fps_override,
        target_fps: Some(target_fps),
        joint_map: joint_map.map(JointMap::from_file).transpose()?,
        ..ImportOptions::default()
    })
}

#[derive(Serialize)]
struct Info {
    persons: usize,
    frames: usize,
    fps: f32,
    duration_s: f32,
    root_height_min: f32,
    root_height_max: f32,
    import: physiinter::io::ImportReport,
}

/// Run `physiinter info`.
pub fn run(a: Args) -> Result<()> {
    let opts = import_options(a.fps_override, a.target_fps, a.joint_map.as_ref())?;
    let (clip, report) = load_bvh_clip_with_report(&a.files, &opts)?;
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    for p in 0..clip.persons() {
        for f in 0..clip.frames() {
            let y = clip.root(p, f).y;
            lo = lo.min(y);
            hi = hi.max(y);
        }
    }
    let info = Info {
        persons: clip.persons(),
        frames: clip.frames(),
        fps: clip.fps(),
        duration_s: clip.duration(),
        root_height_min: lo,
        root_height_max: hi,
        import: report,
    };
    let text = serde_json::to_string_pretty(&info)
        .map_err(|e| physiinter::Error::invalid(format!("cannot serialize the summary: {e}")))?;
    let mut out = std::io::stdout().lock();
    writeln!(out, "{text}").map_err(|e| physiinter::Error::io("<stdout>", e))

}
