//! `physiinter metrics`: load BVH files (the persons of one clip) and print their physical
//! metrics (DESIGN.md §5) as a table, as JSON (`--json`), or as one Markdown table row
//! (`--markdown`, the format of `docs/metrics-cmu.md`; `--markdown-header` prints its header).

use std::path::PathBuf;

use clap::Args as ClapArgs;
use physiinter::io::{load_bvh_clip, ImportOptions};
use physiinter::metrics::{self, ClipMetrics};
use physiinter::{Error, Result};
use serde::Serialize;

/// Arguments of `physiinter metrics`.
#[derive(ClapArgs)]
pub struct Args {
    /// BVH files, one per person of one clip (same world frame).
    #[arg(required_unless_present = "markdown_header")]
    files: Vec<PathBuf>,
    /// Print JSON (the `ClipMetrics` keys, plus per-clip extras) instead of a table.
    #[arg(long, conflicts_with = "markdown")]
    json: bool,
    /// Print one Markdown table row (the format of docs/metrics-cmu.md).
    #[arg(long)]
    markdown: bool,
    /// Print the Markdown table header (no files needed).
    #[arg(long)]
    markdown_header: bool,
    /// Source frame rate, overriding the files' `Frame Time` (e.g. 120 for CMU 18_01).
    #[arg(long)]
    fps_override: Option<f32>,
    /// Rate the clip is resampled to before measuring (default 30).
    #[arg(long, default_value_t = 30.0)]
    target_fps: f32,
}

#[derive(Serialize)]
struct Report {
    #[serde(flatten)]
    metrics: ClipMetrics,
    /// Float over the clip's own foot-contact frames / over its other frames, mm (`None` when
    /// the clip has no such frames).
    float_contact_mm: Option<f32>,
    float_flight_mm: Option<f32>,
    /// Share of frames with a hand within 5 cm of the other person (two or more persons).
    hand_contact_frames: Option<f32>,
    files: Vec<String>,
}

const HEADER: &str = "| clip | persons | frames @ fps | penetration mm | float mm | foot contact mm | skate cm/s | PFC | interpenetration cm³ | MPJPE pos-rot mm | jerk m/s³ | float contact/flight mm | hand contact frames |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|";

fn report(a: &Args) -> Result<Report> {
    if let Some(f) = a.fps_override {
        if !(f.is_finite() && f > 0.0) {
            return Err(Error::invalid(format!("--fps-override must be positive, got {f}")));
        }
    }
    let opts = ImportOptions {
        fps_override: a.fps_override,
        target_fps: Some(a.target_fps),
        ..ImportOptions::default()
    };
    let clip = load_bvh_clip(&a.files, &opts)?;
    let m = metrics::compute(&clip)?;
    let mask = metrics::contact_mask(&clip)?;
    let (fc, ff) = metrics::float_split_mm(&clip, &mask)?;
    let n_contact = mask.iter().filter(|&&m| m).count();
    let fc = (n_contact > 0).then_some(fc);
    let ff = (n_contact < mask.len()).then_some(ff);
    let hand = if clip.persons() >= 2 {
        let h = metrics::hand_contact_mask(&clip)?;
        Some(h.iter().filter(|&&x| x).count() as f32 / h.len() as f32)
    } else {
        None
    };
    let files = a
        .files
        .iter()
        .map(|p| p.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default())
        .collect();
    Ok(Report { metrics: m, float_contact_mm: fc, float_flight_mm: ff, hand_contact_frames: hand, files })
}

fn opt1(v: Option<f32>) -> String {
    v.map(|x| format!("{x:.1}")).unwrap_or_else(|| "–".into())
}

fn markdown_row(r: &Report) -> String {
    let m = &r.metrics;
    let inter = m.interpenetration_cm3.map(|v| format!("{v:.1}")).unwrap_or_else(|| "–".into());
    let hand = r.hand_contact_frames.map(|v| format!("{:.0} %", v * 100.0)).unwrap_or_else(|| "–".into());
    format!(
        "| {} | {} | {} @ {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.2} | {} | {:.2} | {:.0} | {} / {} | {} |",
        r.files.join(" + "),
        m.persons,
        m.frames,
        m.fps,
        m.penetration_mm,
        m.float_mm,
        m.foot_contact_mm,
        m.skate_cm_s,
        m.pfc,
        inter,
        m.mpjpe_pos_rot_mm,
        m.jerk,
        opt1(r.float_contact_mm),
        opt1(r.float_flight_mm),
        hand
    )
}

/// Run `physiinter metrics`.
pub fn run(a: Args) -> Result<()> {
    if a.markdown_header {
        println!("{HEADER}");
        if a.files.is_empty() {
            return Ok(());
        }
    }
    let r = report(&a)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r).map_err(|e| Error::invalid(e.to_string()))?);
    } else if a.markdown {
        println!("{}", markdown_row(&r));
    } else {
        let m = &r.metrics;
        println!("clip                 {}", r.files.join(" + "));
        println!("persons × frames     {} × {} @ {} fps", m.persons, m.frames, m.fps);
        println!("penetration          {:.2} mm", m.penetration_mm);
        println!(
            "float                {:.2} mm (contact frames {}, other frames {})",
            m.float_mm,
            opt1(r.float_contact_mm),
            opt1(r.float_flight_mm)
        );
        println!("foot contact         {:.2} mm", m.foot_contact_mm);
        println!("skate                {:.2} cm/s", m.skate_cm_s);
        println!("PFC                  {:.3}", m.pfc);
        match m.interpenetration_cm3 {
            Some(v) => println!("interpenetration     {v:.2} cm³"),
            None => println!("interpenetration     – (one person)"),
        }
        println!("MPJPE pos-vs-rot     {:.3} mm", m.mpjpe_pos_rot_mm);
        println!("jerk                 {:.1} m/s³", m.jerk);
        if let Some(h) = r.hand_contact_frames {
            println!("hand contact frames  {:.1} %", h * 100.0);
        }
    }
    Ok(())
}
