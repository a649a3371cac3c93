//! `physiinter map`: physical mapping of BVH files (one per person) through the tracker, writing
//! corrected BVH files and printing the report; `physiinter map --doc FILE` regenerates
//! `docs/physical-mapping.md` from the CMU pairs (clean and deliberately broken versions).

use std::path::PathBuf;

use clap::Args as ClapArgs;
use physiinter::io::{load_bvh_clip, save_bvh_clip, ImportOptions};
use physiinter::tracker::{map_clip, BodyModel, MapReport, TrackerConfig};
use physiinter::{Error, Result};

/// Arguments of `physiinter map`.
#[derive(ClapArgs)]
pub struct Args {
    /// BVH files, one per person of one take (same world frame).
    #[arg(required_unless_present = "doc", num_args = 1..=16)]
    files: Vec<PathBuf>,
    /// Output prefix: writes `{prefix}_0.bvh`, `{prefix}_1.bvh`, …
    #[arg(short = 'o', long = "out", required_unless_present = "doc")]
    out: Option<PathBuf>,
    /// Instead of mapping FILES: map every CMU pair of `--data` (clean and broken versions) and
    /// write the report document (Markdown) here, with filmstrips next to it.
    #[arg(long)]
    doc: Option<PathBuf>,
    /// Folder of the CMU BVH files (for `--doc`).
    #[arg(long, default_value = "../shared/data/cmu")]
    data: PathBuf,
    /// Import rate (frames per second) the clip is resampled to before mapping.
    #[arg(long, default_value_t = 30.0)]
    fps: f32,
    /// Print the report as one JSON object.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    config: ConfigArgs,
}

/// Tracker settings from the command line: the library defaults, then a JSON file of fields,
/// then `--set` (shared by `map` and `bench tracker`).
#[derive(ClapArgs)]
pub struct ConfigArgs {
    /// Tracker config field to change, `FIELD=JSON_VALUE` (repeatable; e.g. `--set
    /// foot_lock_speed=0 --set solver_iterations=4`; field names as in `TrackerConfig`)
    #[arg(long = "set", value_name = "FIELD=VALUE")]
    set: Vec<String>,
    /// JSON file with an object of tracker config fields to change (applied before `--set`)
    #[arg(long = "config", value_name = "FILE")]
    file: Option<PathBuf>,
}

impl ConfigArgs {
    /// Whether any setting was given.
    pub fn is_empty(&self) -> bool {
        self.set.is_empty() && self.file.is_none()
    }

    /// The resulting, validated config.
    pub fn tracker_config(&self) -> Result<TrackerConfig> {
        let mut cfg = TrackerConfig::default();
        if let Some(f) = &self.file {
            let text = std::fs::read_to_string(f).map_err(|e| Error::io(f, e))?;
            cfg = cfg.with_json_overrides(&text)?;
        }
        let mut pairs = Vec::new();
        for kv in &self.set {
            let (k, v) = kv
                .split_once('=')
                .ok_or_else(|| Error::invalid(format!("--set expects FIELD=VALUE, got `{kv}`")))?;
            pairs.push((k, v));
        }
        cfg.with_overrides(pairs)
    }
}

/// Run `physiinter map`.
pub fn run(a: Args) -> Result<()> {
    if let Some(doc) = &a.doc {
        if !a.config.is_empty() {
            return Err(Error::invalid("--doc documents the default tracker config; --set/--config apply to mapping FILES"));
        }
        return super::mapdoc::write_doc(doc, &a.data, a.fps);
    }
    let out_prefix = a.out.clone().ok_or_else(|| Error::invalid("-o OUT_PREFIX is required"))?;
    let opts = ImportOptions { target_fps: Some(a.fps), ..ImportOptions::default() };
    let cfg = a.config.tracker_config()?;
    let clip = load_bvh_clip(&a.files, &opts)?;
    let model = BodyModel::standard(&cfg)?;
    let (out, rep) = map_clip(&model, &cfg, &clip)?;
    let written = save_bvh_clip(&out, &out_prefix)?;
    if a.json {
        let mut v = serde_json::to_value(&rep).map_err(|e| Error::Runtime(format!("report to JSON: {e}")))?;
        v["outputs"] = serde_json::json!(written.iter().map(|p| p.display().to_string()).collect::<Vec<_>>());
        println!("{v}");
    } else {
        print_report(&rep);
        for p in written {
            println!("wrote {}", p.display());
        }
    }
    Ok(())
}

fn print_report(r: &MapReport) {
    let (b, a) = (&r.before, &r.after);
    println!("{} persons, {} frames at {} fps", b.persons, b.frames, b.fps);
    println!("{:<22} {:>10} {:>10}", "metric", "before", "after");
    let row = |n: &str, x: f32, y: f32| println!("{n:<22} {x:>10.3} {y:>10.3}");
    row("penetration_mm", b.penetration_mm, a.penetration_mm);
    row("float_mm", b.float_mm, a.float_mm);
    row("float_contact_mm", r.float_contact_mm[0], r.float_contact_mm[1]);
    row("float_flight_mm", r.float_flight_mm[0], r.float_flight_mm[1]);
    row("skate_cm_s", b.skate_cm_s, a.skate_cm_s);
    row("pfc", b.pfc, a.pfc);
    if let (Some(x), Some(y)) = (b.interpenetration_cm3, a.interpenetration_cm3) {
        row("interpenetration_cm3", x, y);
    }
    row("jerk_m_s3", b.jerk, a.jerk);
    println!("tracking_error_mm {:.1}, success_rate {:.4}, realtime_factor {:.0}x, recoveries {}", r.tracking_error_mm, r.success_rate, r.realtime_factor, r.recoveries);
    println!(
        "assist: mean force {:.3} W, mean upward {:.3} W, mean torque {:.1} N·m; hand contact frames {}, kept within 8 cm {:.3}",
        r.assist.mean_force_fraction, r.assist.mean_up_fraction, r.assist.mean_torque_nm, r.hand_contact_frames, r.hand_contact_kept
    );
}
