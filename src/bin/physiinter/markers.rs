//! `physiinter markers --json`: print the 67 body-surface markers (joint + local offset) used
//! by the MI loss.

use std::io::Write as _;

use clap::Args as ClapArgs;
use physiinter::dataset::markers::{markers, mirror_index, NUM_MARKERS};
use physiinter::Result;

/// Arguments of `physiinter markers`.
#[derive(ClapArgs)]
pub struct Args {
    /// Print JSON (the only format).
    #[arg(long)]
    json: bool,
}

/// Runs `physiinter markers`.
pub fn run(_a: Args) -> Result<()> {
    let v = serde_json::json!({
        "count": NUM_MARKERS,
        "markers": markers(),
        "mirror": mirror_index(),
        "convention": "position = pos[joint] + global_rotation[joint] * offset (offset in the T-pose frame: +X left, +Y up, +Z forward)",
    });
    let _ = writeln!(std::io::stdout(), "{}", serde_json::to_string_pretty(&v).unwrap_or_default());
    Ok(())
}
