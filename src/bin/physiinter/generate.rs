//! `physiinter generate`: text → a two-person clip, written as one BVH per person plus a
//! filmstrip PNG, with a report (human-readable or `--json`) and a progress bar on a terminal.

use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::time::Instant;

use clap::Args as ClapArgs;
use physiinter::generator::{Generator, GeneratorConfig, Progress, Reconstruction, Request, Stage};
use physiinter::{Error, Result};

/// Arguments of `physiinter generate`.
#[derive(ClapArgs, Debug)]
pub struct Args {
    /// The prompt, e.g. "two people shake hands".
    pub text: String,
    /// Clip length in seconds (default 5).
    #[arg(long)]
    pub seconds: Option<f32>,
    /// Clip length in frames (instead of --seconds).
    #[arg(long, conflicts_with = "seconds")]
    pub frames: Option<usize>,
    /// Noise seed (same seed + same request = same clip).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// DDIM steps (default: the model's).
    #[arg(long)]
    pub steps: Option<usize>,
    /// Classifier-free guidance scale (default: the model's).
    #[arg(long)]
    pub guidance: Option<f32>,
    /// Number of persons (default: the model's).
    #[arg(long)]
    pub persons: Option<usize>,
    /// Skip the physical mapping.
    #[arg(long)]
    pub no_physics: bool,
    /// Build the clip from the predicted rotations instead of the predicted positions.
    #[arg(long)]
    pub from_rotations: bool,
    /// Model bundle folder (default: $PHYSIINTER_MODEL, else models/default).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// ONNX Runtime library (default: $PHYSIINTER_ORT_LIB, else .ort/libonnxruntime.so).
    #[arg(long)]
    pub ort_lib: Option<PathBuf>,
    /// Intra-op threads (0 = all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Output prefix: writes PREFIX_0.bvh, PREFIX_1.bvh, … and PREFIX.png.
    #[arg(short = 'o', long = "out")]
    pub out: PathBuf,
    /// Print the report as one JSON object.
    #[arg(long)]
    pub json: bool,
}

fn bar(p: &Progress) {
    let width = 30usize;
    let filled = ((p.fraction.clamp(0.0, 1.0)) * width as f32).round() as usize;
    let stage = match p.stage {
        Stage::Queued => "queued",
        Stage::Text => "text",
        Stage::Denoise => "denoise",
        Stage::Post => "build",
        Stage::Physics => "physics",
        Stage::Done => "done",
    };
    let mut err = std::io::stderr().lock();
    let _ = write!(
        err,
        "\r[{}{}] {:3.0}% {stage:<8} step {}/{}",
        "#".repeat(filled),
        " ".repeat(width - filled),
        100.0 * p.fraction,
        p.step,
        p.total_steps
    );
    let _ = err.flush();
}

/// Run `physiinter generate`.
pub fn run(a: Args) -> Result<()> {
    let t0 = Instant::now();
    let cfg = GeneratorConfig {
        model_dir: a.model.clone().unwrap_or_else(physiinter::generator::default_model_dir),
        ort_library: a.ort_lib.clone(),
        threads: a.threads,
    };
    let gen = Generator::new(&cfg)?;
    let req = Request {
        text: a.text.clone(),
        persons: a.persons,
        seconds: a.seconds,
        frames: a.frames,
        seed: a.seed,
        steps: a.steps,
        guidance: a.guidance,
        physics: !a.no_physics,
        reconstruction: if a.from_rotations { Reconstruction::Rotations } else { Reconstruction::Positions },
    };
    let tty = std::io::stderr().is_terminal() && !a.json;
    let (clip, report) = gen.generate(&req, |p| {
        if tty {
            bar(p);
        }
        true
    })?;
    if tty {
        eprintln!();
    }
    if let Some(dir) = a.out.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        }
    }
    let bvhs = physiinter::io::save_bvh_clip(&clip, &a.out)?;
    let png_path = PathBuf::from(format!("{}.png", a.out.display()));
    let png = physiinter::render::filmstrip_png(&clip, &physiinter::render::RenderOptions::default())?;
    std::fs::write(&png_path, png).map_err(|e| Error::io(&png_path, e))?;
    let metrics = physiinter::metrics::compute(&clip)?;
    let seconds_wall = t0.elapsed().as_secs_f64();
    if a.json {
        let mut v = serde_json::to_value(&report).map_err(|e| Error::Runtime(e.to_string()))?;
        let obj = v.as_object_mut().expect("report is an object");
        obj.insert("seconds_wall".into(), seconds_wall.into());
        obj.insert("seconds_generate".into(), report.seconds_wall.into());
        obj.insert("load_seconds".into(), gen.load_seconds().into());
        if !obj.contains_key("after") {
            obj.insert("after".into(), serde_json::to_value(&metrics).map_err(|e| Error::Runtime(e.to_string()))?);
        }
        if !obj.contains_key("before") || obj["before"].is_null() {
            let before = obj["after"].clone();
            obj.insert("before".into(), before);
        }
        let files: Vec<String> =
            bvhs.iter().chain(std::iter::once(&png_path)).map(|p| p.display().to_string()).collect();
        obj.insert("files".into(), files.into());
        println!("{}", serde_json::to_string_pretty(&v).map_err(|e| Error::Runtime(e.to_string()))?);
    } else {
        println!("model       {} (loaded in {:.2} s)", report.model, gen.load_seconds());
        println!("prompt      {:?} ({} tokens)", report.text, report.text_info.tokens);
        for w in &report.warnings {
            println!("warning     {w}");
        }
        println!(
            "clip        {} persons x {} frames at {} fps ({:.1} s)",
            report.persons,
            report.frames,
            report.fps,
            report.frames as f32 / report.fps
        );
        println!(
            "sampler     {} DDIM steps, guidance {}, seed {}",
            report.steps, report.guidance, report.seed
        );
        let t = &report.timings;
        println!(
            "time        {:.2} s total (text {:.0} ms, denoise {:.0} ms = {:.1} ms/step, build {:.0} ms, physics {:.0} ms)",
            seconds_wall, t.text_ms, t.denoise_ms, t.per_step_ms, t.post_ms, t.physics_ms
        );
        println!(
            "consistency raw pos-vs-rot MPJPE {:.1} mm; clip built from {:?}",
            report.raw_pos_rot_mpjpe_mm, report.reconstruction
        );
        println!(
            "metrics     penetration {:.1} mm, float {:.1} mm, skate {:.2} cm/s, interpenetration {} cm3, pos-vs-rot {:.1} mm",
            metrics.penetration_mm,
            metrics.float_mm,
            metrics.skate_cm_s,
            metrics.interpenetration_cm3.map_or("n/a".to_string(), |v| format!("{v:.1}")),
            metrics.mpjpe_pos_rot_mm
        );
        for p in bvhs.iter().chain(std::iter::once(&png_path)) {
            println!("wrote       {}", p.display());
        }
    }
    Ok(())
}
