//! `physiinter render`: load BVH files (the persons of one clip) and write a filmstrip PNG of
//! evenly spaced frames (see `physiinter::render`).

use std::path::PathBuf;

use clap::Args as ClapArgs;
use physiinter::io::{load_bvh_clip, ImportOptions};
use physiinter::render::{filmstrip, save_png, RenderOptions};
use physiinter::{Error, Result};

/// Arguments of `physiinter render`.
#[derive(ClapArgs)]
pub struct Args {
    /// BVH files, one per person of one clip (same world frame).
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Output PNG file.
    #[arg(short = 'o', long = "output")]
    output: PathBuf,
    /// Number of panels (evenly spaced frames).
    #[arg(long, default_value_t = 6)]
    frames: usize,
    /// Panel width, pixels.
    #[arg(long, default_value_t = 300)]
    width: u32,
    /// Panel height, pixels.
    #[arg(long, default_value_t = 380)]
    height: u32,
    /// Source frame rate, overriding the files' `Frame Time` (e.g. 120 for CMU 18_01).
    #[arg(long)]
    fps_override: Option<f32>,
}

/// Run `physiinter render`.
pub fn run(a: Args) -> Result<()> {
    if let Some(f) = a.fps_override {
        if !(f.is_finite() && f > 0.0) {
            return Err(Error::invalid(format!("--fps-override must be positive, got {f}")));
        }
    }
    let opts = ImportOptions { fps_override: a.fps_override, ..ImportOptions::default() };
    let clip = load_bvh_clip(&a.files, &opts)?;
    let ro = RenderOptions { frames: a.frames, panel_width: a.width, panel_height: a.height, ..RenderOptions::default() };
    let pm = filmstrip(&clip, &ro)?;
    save_png(&pm, &a.output)?;
    eprintln!("wrote {} ({}×{} px, {} panels)", a.output.display(), pm.width(), pm.height(), a.frames);
    Ok(())
}
