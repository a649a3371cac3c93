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
    /// Keep the model's own heights (no per-person shift onto the floor before physics).
    #[arg(long)]
    pub keep_model_height: bool,
    /// σ in frames of the temporal smoothing of the predicted positions (0 = keep the model's
    /// jitter).
    #[arg(long, default_value_t = physiinter::generator::DEFAULT_SMOOTHING_FRAMES)]
    pub smooth: f32,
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
        ort_library: a.ort_lib.clone(),
        threads: a.threads,
        ..GeneratorConfig::new(a.model.clone().unwrap_or_else(physiinter::generator::default_model_dir))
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
        ground: !a.keep_model_height,
        smoothing_frames: a.smooth,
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
    let metrics = &report.after;
    let seconds_wall = t0.elapsed().as_secs_f64();
    if a.json {
        let mut v = serde_json::to_value(&report).map_err(|e| Error::Runtime(e.to_string()))?;
        let obj = v.as_object_mut().expect("report is an object");
        obj.insert("seconds_wall".into(), seconds_wall.into());
        obj.insert("seconds_generate".into(), report.seconds_wall.into());
        obj.insert("load_seconds".into(), gen.load_seconds().into());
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
        let line = |name: &str, m: &physiinter::metrics::ClipMetrics| {
            println!(
                "{name:<11} penetration {:.1} mm, float {:.1} mm, skate {:.2} cm/s, interpenetration {} cm3, pos-vs-rot {:.2} mm",
                m.penetration_mm,
                m.float_mm,
                m.skate_cm_s,
                m.interpenetration_cm3.map_or("n/a".to_string(), |v| format!("{v:.1}")),
                m.mpjpe_pos_rot_mm
            )
        };
        if let Some(map) = &report.mapping {
            line("before", &report.before);
            line("after", metrics);
            println!(
                "physics     tracking error {:.1} mm, success {:.1}%, assist {:.2} of body weight",
                map.tracking_error_mm,
                100.0 * map.success_rate,
                map.assist.mean_force_fraction
            );
        } else {
            line("metrics", metrics);
        }
        for p in bvhs.iter().chain(std::iter::once(&png_path)) {
            println!("wrote       {}", p.display());
        }
    }
    Ok(())
}

/// Arguments of `physiinter bench generate`.
#[derive(ClapArgs, Debug)]
pub struct BenchArgs {
    /// Model bundle folder (default: $PHYSIINTER_MODEL, else models/default).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// InterGen-sized random denoiser bundle for the ratio (from `python3 -m training.export
    /// --random --intergen --out models/intergen-random`); skipped when missing.
    #[arg(long, default_value = "models/intergen-random")]
    pub intergen: PathBuf,
    /// ONNX Runtime library (default: $PHYSIINTER_ORT_LIB, else .ort/libonnxruntime.so).
    #[arg(long)]
    pub ort_lib: Option<PathBuf>,
    /// Intra-op threads (0 = all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Clip length, seconds.
    #[arg(long, default_value_t = 10.0)]
    pub seconds: f32,
    /// Timed repetitions of the full generation (the median is reported).
    #[arg(long, default_value_t = 5)]
    pub reps: usize,
    /// Skip the physical mapping in the timed generations.
    #[arg(long)]
    pub no_physics: bool,
    /// Clips generated to compare building the clip from the predicted positions with building
    /// it from the predicted rotations (before and after physics); 0 skips the comparison.
    #[arg(long, default_value_t = 4)]
    pub compare: usize,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// Peak resident set size of this process (`VmHWM` from /proc/self/status), MiB.
fn peak_rss_mib() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    if v.is_empty() {
        return f64::NAN;
    }
    v[v.len() / 2]
}

/// Run `physiinter bench generate`.
pub fn bench(a: BenchArgs) -> Result<()> {
    let model_dir = a.model.clone().unwrap_or_else(physiinter::generator::default_model_dir);
    let t = Instant::now();
    let rt = physiinter::generator::runtime::load(a.ort_lib.as_deref())?;
    let runtime_ms = t.elapsed().as_secs_f64() * 1e3;
    let cfg = GeneratorConfig { ort_library: a.ort_lib.clone(), threads: a.threads, ..GeneratorConfig::new(&model_dir) };
    let gen = Generator::new(&cfg)?;
    let load_ms = gen.load_seconds() * 1e3;
    let m = gen.manifest().clone();

    // Text encoding: distinct prompts, so that the cache does not answer.
    let mut text_ms = Vec::new();
    for i in 0..7 {
        let r = Request {
            frames: Some(m.min_frames),
            steps: Some(1),
            physics: false,
            ..Request::new(format!("two people greet each other, variant {i}"))
        };
        let (_, rep) = gen.generate(&r, |_| true)?;
        text_ms.push(rep.timings.text_ms);
    }
    let text_ms = median(&mut text_ms);

    // The full clip: default steps and guidance, physics unless disabled; a warm-up first.
    let req = Request {
        seconds: Some(a.seconds),
        physics: !a.no_physics,
        seed: 1,
        ..Request::new("two people shake hands and then one pushes the other away")
    };
    gen.generate(&Request { seed: 0, ..req.clone() }, |_| true)?;
    let (mut total, mut step, mut denoise, mut post, mut physics, mut text_in_total) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut last = None;
    for k in 0..a.reps.max(1) {
        // A new prompt each time, so each total includes a real text encoding.
        let r = Request { text: format!("{} ({k})", req.text), seed: k as u64, ..req.clone() };
        let t = Instant::now();
        let (clip, rep) = gen.generate(&r, |_| true)?;
        total.push(t.elapsed().as_secs_f64() * 1e3);
        step.push(rep.timings.per_step_ms);
        denoise.push(rep.timings.denoise_ms);
        post.push(rep.timings.post_ms);
        physics.push(rep.timings.physics_ms);
        text_in_total.push(rep.timings.text_ms);
        last = Some((clip, rep));
    }
    let (clip, rep) = last.expect("at least one repetition");
    let peak_mib = peak_rss_mib();
    let metrics = physiinter::metrics::compute(&clip)?;
    let step_ms = median(&mut step);

    // Positions (IK→FK) vs rotations (FK) as the source of the final clip, same raw samples.
    let prompts = [
        "two people shake hands",
        "one person pushes the other",
        "two people dance together",
        "a person hugs the other",
        "two people walk towards each other and wave",
        "one person kicks and the other steps back",
    ];
    let mut cmp = serde_json::Map::new();
    if a.compare > 0 {
        for how in [Reconstruction::Positions, Reconstruction::Rotations] {
            let keys = [
                "shift_from_predicted_positions_mm",
                "raw_pos_rot_mpjpe_mm",
                "skate_cm_s",
                "foot_contact_mm",
                "jerk",
                "after_penetration_mm",
                "after_float_mm",
                "after_skate_cm_s",
                "after_mpjpe_pos_rot_mm",
                "tracking_error_mm",
                "success_rate",
            ];
            let mut acc = vec![0.0f64; keys.len()];
            for k in 0..a.compare {
                let r = Request {
                    text: prompts[k % prompts.len()].to_string(),
                    seed: 1000 + k as u64,
                    reconstruction: how,
                    ..req.clone()
                };
                let (_, rep) = gen.generate(&r, |_| true)?;
                let (b, af) = (&rep.before, &rep.after);
                let (te, sr) = rep.mapping.as_ref().map_or((0.0, 1.0), |m| (m.tracking_error_mm, m.success_rate));
                let vals = [
                    rep.reconstruction_shift_mm,
                    rep.raw_pos_rot_mpjpe_mm,
                    b.skate_cm_s,
                    b.foot_contact_mm,
                    b.jerk,
                    af.penetration_mm,
                    af.float_mm,
                    af.skate_cm_s,
                    af.mpjpe_pos_rot_mm,
                    te,
                    sr,
                ];
                for (s, v) in acc.iter_mut().zip(vals) {
                    *s += v as f64 / a.compare as f64;
                }
            }
            let key = if how == Reconstruction::Positions { "from_positions" } else { "from_rotations" };
            let obj: serde_json::Map<String, serde_json::Value> =
                keys.iter().zip(&acc).map(|(k, v)| (k.to_string(), (*v).into())).collect();
            cmp.insert(key.into(), obj.into());
        }
        cmp.insert("clips".into(), a.compare.into());
        cmp.insert("physics".into(), req.physics.into());
    }

    // One denoising step of the InterGen-sized denoiser through the same runtime.
    let intergen = if a.intergen.join("manifest.json").is_file() {
        let threads = if a.threads == 0 {
            std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1).min(8)
        } else {
            a.threads
        };
        let t = Instant::now();
        let b = physiinter::generator::Bundle::open(&rt, &a.intergen, threads)?;
        let load = t.elapsed().as_secs_f64() * 1e3;
        let im = &b.manifest;
        let frames = (((a.seconds * im.fps).round() as usize).div_ceil(im.frames_per_token) * im.frames_per_token)
            .min(im.max_frames);
        let text = vec![0.05f32; im.text_encoder.dim];
        let mut times = Vec::new();
        for rep in 0..3 {
            let ts = [im.diffusion.train_steps - 1];
            let spec = physiinter::generator::sampler::SampleSpec {
                persons: im.persons,
                frames,
                text: &text,
                guidance: im.sampler.guidance_scale,
                timesteps: &ts,
                alphas_cumprod: &im.diffusion.alphas_cumprod,
                seed: rep,
            };
            let t = Instant::now();
            physiinter::generator::sampler::sample(&b.denoiser, &im.denoiser, &spec, &mut |_, _| true)?;
            if rep > 0 {
                times.push(t.elapsed().as_secs_f64() * 1e3);
            }
        }
        let ms = median(&mut times);
        Some(serde_json::json!({
            "bundle": a.intergen.display().to_string(),
            "frames": frames,
            "load_ms": load,
            "step_ms": ms,
            "ratio_step": ms / step_ms,
            "clip_50_steps_s": ms * 50.0 / 1e3,
            "ratio_clip_50_steps_vs_ours": (ms * 50.0) / median(&mut denoise.clone()),
            "peak_rss_mib_after": peak_rss_mib(),
        }))
    } else {
        None
    };

    let j = serde_json::json!({
        "model": m.name,
        "model_dir": model_dir.display().to_string(),
        "ort_version": rt.version,
        "threads": a.threads,
        "runtime_init_ms": runtime_ms,
        "model_load_ms": load_ms,
        "text_encode_ms": text_ms,
        "seconds": a.seconds,
        "persons": rep.persons,
        "frames": rep.frames,
        "steps": rep.steps,
        "guidance": rep.guidance,
        "physics": rep.physics,
        "reps": a.reps.max(1),
        "total_ms": median(&mut total),
        "per_step_ms": step_ms,
        "denoise_ms": median(&mut denoise),
        "post_ms": median(&mut post),
        "physics_ms": median(&mut physics),
        "text_in_total_ms": median(&mut text_in_total),
        "peak_rss_mib": peak_mib,
        "metrics": metrics,
        "raw_pos_rot_mpjpe_mm": rep.raw_pos_rot_mpjpe_mm,
        "reconstruction_compare": cmp,
        "intergen": intergen,
    });
    if a.json {
        println!("{}", serde_json::to_string_pretty(&j).map_err(|e| Error::Runtime(e.to_string()))?);
    } else {
        println!("generator benchmark: {} ({} fps), ONNX Runtime {}", m.name, m.fps, rt.version);
        println!("  runtime init       {runtime_ms:8.1} ms");
        println!("  model load         {load_ms:8.1} ms (bundle: manifest, tokenizer, 2 sessions)");
        println!("  text encoding      {text_ms:8.2} ms (median, uncached)");
        println!(
            "  {:.0} s clip: {} persons x {} frames, {} steps, guidance {}, physics {}",
            a.seconds, rep.persons, rep.frames, rep.steps, rep.guidance, rep.physics
        );
        println!("  per denoising step {step_ms:8.2} ms");
        println!("  total              {:8.1} ms (median of {})", j["total_ms"].as_f64().unwrap_or(f64::NAN), a.reps.max(1));
        println!(
            "    denoise {:.1} ms, build {:.1} ms, physics {:.1} ms, text {:.1} ms",
            j["denoise_ms"].as_f64().unwrap_or(f64::NAN),
            j["post_ms"].as_f64().unwrap_or(f64::NAN),
            j["physics_ms"].as_f64().unwrap_or(f64::NAN),
            j["text_in_total_ms"].as_f64().unwrap_or(f64::NAN)
        );
        if let Some(p) = peak_mib {
            println!("  peak RSS (VmHWM)   {p:8.1} MiB");
        }
        if let (Some(p), Some(r)) = (cmp.get("from_positions"), cmp.get("from_rotations")) {
            println!("  clip source (mean of {} clips): from positions | from rotations", a.compare);
            for k in [
                "shift_from_predicted_positions_mm",
                "skate_cm_s",
                "foot_contact_mm",
                "jerk",
                "after_penetration_mm",
                "after_float_mm",
                "after_skate_cm_s",
                "tracking_error_mm",
                "success_rate",
            ] {
                println!(
                    "    {k:<34} {:10.2} | {:10.2}",
                    p[k].as_f64().unwrap_or(f64::NAN),
                    r[k].as_f64().unwrap_or(f64::NAN)
                );
            }
            println!("    raw pos-vs-rot MPJPE (model output) {:8.2} mm", p["raw_pos_rot_mpjpe_mm"].as_f64().unwrap_or(f64::NAN));
        }
        match &j["intergen"] {
            serde_json::Value::Null => println!(
                "  InterGen-sized step: skipped ({} missing; python3 -m training.export --random --intergen --out {})",
                a.intergen.display(),
                a.intergen.display()
            ),
            ig => println!(
                "  InterGen-sized step {:8.1} ms = {:.0}x ours; 50 steps = {:.1} s per clip",
                ig["step_ms"].as_f64().unwrap_or(f64::NAN),
                ig["ratio_step"].as_f64().unwrap_or(f64::NAN),
                ig["clip_50_steps_s"].as_f64().unwrap_or(f64::NAN)
            ),
        }
    }
    Ok(())
}
