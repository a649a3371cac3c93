//! `physiinter skeleton --json`: print the standard skeleton (names, parents, rest offsets,
//! rest positions, mirror pairs, the 264-d layout) for the Python training code.

use std::io::Write as _;

use clap::Args as ClapArgs;
use physiinter::motion::clip::{FEATURE_DIM, POS_OFFSET, ROT_OFFSET, VEL_OFFSET};
use physiinter::skeleton::{Skeleton, FOOT_JOINTS, MIRROR, NUM_BODY_JOINTS};
use physiinter::Result;

/// Arguments of `physiinter skeleton`.
#[derive(ClapArgs)]
pub struct Args {
    /// Print JSON (the only format).
    #[arg(long)]
    json: bool,
}

/// Runs `physiinter skeleton`.
pub fn run(_a: Args) -> Result<()> {
    let sk = Skeleton::standard();
    let v = serde_json::json!({
        "names": sk.names,
        "parents": sk.parents,
        "offsets": sk.offsets.iter().map(|o| o.to_array()).collect::<Vec<_>>(),
        "rest_root_height": sk.rest_root_height,
        "standing_rest_positions": sk.standing_rest_positions().iter().map(|o| o.to_array()).collect::<Vec<_>>(),
        "mirror": MIRROR,
        "foot_joints": FOOT_JOINTS,
        "num_body_joints": NUM_BODY_JOINTS,
        "feature_dim": FEATURE_DIM,
        "layout": {"positions": POS_OFFSET, "velocities": VEL_OFFSET, "rotations_6d": ROT_OFFSET,
                   "rotation_6d_order": "first two columns of the local rotation matrix, column by column"},
        "conventions": "metres; Y up; rest pose faces +Z with the body's left on +X; pos[j] = pos[parent] + global[parent] * offset[j]; global[j] = global[parent] * local[j]",
    });
    let _ = writeln!(std::io::stdout(), "{}", serde_json::to_string_pretty(&v).unwrap_or_default());
    Ok(())
}
