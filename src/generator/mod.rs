//! The generator runtime: text in, (physics-corrected) two-person interaction out — the model
//! bundle, ONNX Runtime sessions, text encoder, DDIM sampler, post-processing, and jobs.
//!
//! ```no_run
//! use physiinter::generator::{Generator, GeneratorConfig, Request};
//! let gen = Generator::new(&GeneratorConfig::new("models/default"))?;
//! let req = Request { seconds: Some(4.0), seed: 7, ..Request::new("two people shake hands") };
//! let (clip, report) = gen.generate(&req, |p| { eprintln!("{:.0}%", 100.0 * p.fraction); true })?;
//! # Ok::<(), physiinter::Error>(())
//! ```
//!
//! A [`Generator`] is `Send + Sync`: share it (`Arc`) between threads; calls on it serialize
//! only on the ONNX sessions. For hosts that must not block, [`Generator::submit`] runs a
//! request on a worker thread and returns a [`Job`].

pub mod bundle;
pub mod job;
pub mod post;
pub mod runtime;
pub mod sampler;
pub mod text;

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;

pub use bundle::{Bundle, Manifest, FORMAT_VERSION};
pub use job::Job;
pub use post::Reconstruction;
pub use runtime::{Runtime, ORT_LIB_ENV};
pub use text::TextInfo;

use crate::error::{Error, Result};
use crate::metrics::ClipMetrics;
use crate::motion::Clip;
use crate::skeleton::Skeleton;
use crate::tracker::{BodyModel, MapReport, TrackerConfig};

/// Environment variable naming the default model bundle folder.
pub const MODEL_DIR_ENV: &str = "PHYSIINTER_MODEL";

/// The default bundle folder: `$PHYSIINTER_MODEL`, else `models/default` in the repository.
pub fn default_model_dir() -> PathBuf {
    match std::env::var_os(MODEL_DIR_ENV) {
        Some(v) if !v.is_empty() => PathBuf::from(v),
        _ => Path::new(env!("CARGO_MANIFEST_DIR")).join("models/default"),
    }
}

/// Default clip length when a request gives neither seconds nor frames.
pub const DEFAULT_SECONDS: f32 = 5.0;

/// How to open a generator.
#[derive(Clone, Debug)]
pub struct GeneratorConfig {
    /// The model bundle folder (docs/bundle-format.md).
    pub model_dir: PathBuf,
    /// The ONNX Runtime shared library (absolute path); `None` = `$PHYSIINTER_ORT_LIB`, then
    /// the setup location `.ort/libonnxruntime.so` in the repository.
    pub ort_library: Option<PathBuf>,
    /// Intra-op threads per ONNX session; 0 = the number of available cores (at most 8).
    pub threads: usize,
    /// The physical mapping's settings (used when a request has `physics` on).
    pub tracker: TrackerConfig,
}

impl GeneratorConfig {
    /// A configuration for the bundle at `model_dir`, everything else default.
    pub fn new(model_dir: impl Into<PathBuf>) -> GeneratorConfig {
        GeneratorConfig {
            model_dir: model_dir.into(),
            ort_library: None,
            threads: 0,
            tracker: TrackerConfig::default(),
        }
    }
}

impl Default for GeneratorConfig {
    fn default() -> Self {
        GeneratorConfig::new(default_model_dir())
    }
}

/// One generation request.
#[derive(Clone, Debug, PartialEq)]
pub struct Request {
    /// The prompt (trimmed; must not be empty).
    pub text: String,
    /// Persons in the output: `None` = the model's count; `Some(n)` with `1 ≤ n ≤` the model's
    /// count keeps the first `n` of the generated persons.
    pub persons: Option<usize>,
    /// Length in seconds (at the model's fps). Give this or `frames`, not both; neither means
    /// [`DEFAULT_SECONDS`].
    pub seconds: Option<f32>,
    /// Length in frames.
    pub frames: Option<usize>,
    /// Noise seed: the same request with the same seed gives the same clip.
    pub seed: u64,
    /// DDIM steps; `None` = the bundle's default.
    pub steps: Option<usize>,
    /// Guidance scale; `None` = the bundle's default.
    pub guidance: Option<f32>,
    /// Run the physical mapping (the tracker) on the result; on by default.
    pub physics: bool,
    /// How the clip is built from the raw prediction.
    pub reconstruction: Reconstruction,
    /// Put each person's clip on the floor before the physical mapping
    /// ([`post::ground_on_floor`]: one vertical shift per person, reported as
    /// [`Report::ground_shift_mm`]); on by default. Off keeps the model's own heights.
    pub ground: bool,
    /// σ, in frames, of the zero-phase Gaussian smoothing of the predicted joint positions
    /// before the clip is built ([`post::smooth_positions`]); 0 = none. Default
    /// [`DEFAULT_SMOOTHING_FRAMES`].
    pub smoothing_frames: f32,
}

/// Default [`Request::smoothing_frames`]: σ = 1 frame (33 ms at 30 fps).
///
/// The model's raw clips are 4–6× as jerky as real motion capture (mean joint jerk 700–1300
/// m/s³ against 160–310 for the CMU clips, `docs/metrics-cmu.md`); σ = 1 frame brings them to
/// 100–220, inside the capture range, and keeps 82 % of a 3 Hz motion's amplitude. σ = 1.5
/// already smooths below real motion (26–89 m/s³). Measured on the evaluation prompts with the
/// default bundle, with grounding: Float after physical mapping 10.7 mm without smoothing, 6.8
/// with σ = 1 (`python3 -m training.evaluate models/default --out e.json [--smooth 0]`).
pub const DEFAULT_SMOOTHING_FRAMES: f32 = 1.0;

/// Largest accepted [`Request::smoothing_frames`] (σ = 10 frames, a third of a second, already
/// flattens most motion).
pub const MAX_SMOOTHING_FRAMES: f32 = 10.0;

impl Request {
    /// A request for `text` with every other field default (model's persons, 5 s, seed 0,
    /// bundle's steps and guidance, physics on, reconstruction from positions).
    pub fn new(text: impl Into<String>) -> Request {
        Request {
            text: text.into(),
            persons: None,
            seconds: None,
            frames: None,
            seed: 0,
            steps: None,
            guidance: None,
            physics: true,
            reconstruction: Reconstruction::default(),
            ground: true,
            smoothing_frames: DEFAULT_SMOOTHING_FRAMES,
        }
    }
}

/// Which part of a generation is running.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    /// Not started (a queued job).
    Queued,
    /// Encoding the prompt.
    Text,
    /// Denoising.
    Denoise,
    /// Building the clip.
    Post,
    /// Physical mapping.
    Physics,
    /// Finished (successfully or not).
    Done,
}

/// Progress of a generation, passed to the callback and returned by [`Job::progress`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Progress {
    /// Current stage.
    pub stage: Stage,
    /// Denoising steps done.
    pub step: usize,
    /// Denoising steps in total.
    pub total_steps: usize,
    /// Overall fraction done, 0..=1.
    pub fraction: f32,
}

impl Progress {
    fn at(stage: Stage, step: usize, total: usize) -> Progress {
        let d = if total == 0 { 0.0 } else { step as f32 / total as f32 };
        let fraction = match stage {
            Stage::Queued => 0.0,
            Stage::Text => 0.02,
            Stage::Denoise => 0.05 + 0.75 * d,
            Stage::Post => 0.82,
            Stage::Physics => 0.85,
            Stage::Done => 1.0,
        };
        Progress { stage, step, total_steps: total, fraction }
    }
}

/// Wall-clock timings of one generation, milliseconds.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Timings {
    /// Prompt encoding (≈0 when cached).
    pub text_ms: f64,
    /// All denoising steps.
    pub denoise_ms: f64,
    /// Mean per denoising step.
    pub per_step_ms: f64,
    /// De-normalization and clip construction.
    pub post_ms: f64,
    /// Physical mapping (0 when off).
    pub physics_ms: f64,
}

/// What a generation did, returned with the clip (serde: the CLI's `--json` report).
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// Bundle name.
    pub model: String,
    /// The prompt as used (trimmed).
    pub text: String,
    /// Persons in the clip.
    pub persons: usize,
    /// Frames in the clip.
    pub frames: usize,
    /// Frame rate.
    pub fps: f32,
    /// DDIM steps run.
    pub steps: usize,
    /// Guidance scale used.
    pub guidance: f32,
    /// Seed used.
    pub seed: u64,
    /// Prompt tokenization facts.
    pub text_info: TextInfo,
    /// Things the caller should know (e.g. the prompt was truncated).
    pub warnings: Vec<String>,
    /// How the clip was built.
    pub reconstruction: Reconstruction,
    /// The raw prediction's pos-vs-rot MPJPE (mm): its position block vs FK of its rotation
    /// block (the paper's consistency metric; the returned clip is consistent by construction).
    pub raw_pos_rot_mpjpe_mm: f32,
    /// Mean distance (mm) between the clip's positions (after smoothing, before grounding and
    /// physics) and the predicted ones.
    pub reconstruction_shift_mm: f32,
    /// Vertical shift (mm, + up) that put each person on the floor ([`Request::ground`]); zeros
    /// when grounding was off.
    pub ground_shift_mm: Vec<f32>,
    /// Whether physical mapping ran.
    pub physics: bool,
    /// Metrics of the clip as built from the model's prediction, before grounding and physical
    /// mapping (DESIGN.md §5). (`mapping.before` holds those of the mapping's input, the grounded
    /// clip.)
    pub before: ClipMetrics,
    /// Metrics of the returned clip (after grounding and physical mapping, whichever ran).
    pub after: ClipMetrics,
    /// The tracker's report (tracking error, success rate, assist, failures) when physics ran.
    pub mapping: Option<MapReport>,
    /// Timings.
    pub timings: Timings,
    /// Total wall-clock time, seconds.
    pub seconds_wall: f64,
}

/// A loaded model bundle ready to generate. `Send + Sync`.
pub struct Generator {
    runtime: Runtime,
    bundle: Bundle,
    text: text::TextEncoder,
    skeleton: Skeleton,
    body: BodyModel,
    tracker: TrackerConfig,
    load_seconds: f64,
}

impl std::fmt::Debug for Generator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Generator").field("bundle", &self.bundle).field("runtime", &self.runtime).finish()
    }
}

fn auto_threads(n: usize) -> usize {
    if n > 0 {
        return n.min(64);
    }
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1).min(8)
}

impl Generator {
    /// Loads the runtime library (once per process) and the bundle at `cfg.model_dir`.
    ///
    /// Errors: [`Error::Model`] for a missing/wrong runtime library or a missing/invalid bundle,
    /// [`Error::Runtime`] when ONNX Runtime rejects a model.
    pub fn new(cfg: &GeneratorConfig) -> Result<Generator> {
        let t0 = Instant::now();
        let body = BodyModel::standard(&cfg.tracker)?;
        let runtime = runtime::load(cfg.ort_library.as_deref())?;
        let bundle = Bundle::open(&runtime, &cfg.model_dir, auto_threads(cfg.threads))?;
        let text = text::TextEncoder::new(&bundle.tokenizer_path, &bundle.manifest.text_encoder)?;
        Ok(Generator {
            runtime,
            bundle,
            text,
            skeleton: Skeleton::standard(),
            body,
            tracker: cfg.tracker.clone(),
            load_seconds: t0.elapsed().as_secs_f64(),
        })
    }

    /// The bundle's manifest.
    pub fn manifest(&self) -> &Manifest {
        &self.bundle.manifest
    }

    /// The loaded ONNX Runtime.
    pub fn runtime(&self) -> &Runtime {
        &self.runtime
    }

    /// Seconds [`Generator::new`] took.
    pub fn load_seconds(&self) -> f64 {
        self.load_seconds
    }

    /// Frames the request asks for, checked against the bundle (before rounding up to a
    /// multiple of `frames_per_token`).
    pub fn request_frames(&self, req: &Request) -> Result<usize> {
        let m = &self.bundle.manifest;
        let frames = match (req.seconds, req.frames) {
            (Some(_), Some(_)) => {
                return Err(Error::invalid("give the length in seconds or in frames, not both"))
            }
            (None, Some(f)) => f,
            (s, None) => {
                let s = s.unwrap_or(DEFAULT_SECONDS);
                if !s.is_finite() || s <= 0.0 {
                    return Err(Error::invalid(format!("seconds must be positive, got {s}")));
                }
                let f = (s as f64 * m.fps as f64).round();
                if f > m.max_frames as f64 {
                    return Err(Error::Limit(format!(
                        "{s} s is {f} frames; this model generates at most {} frames ({:.1} s)",
                        m.max_frames,
                        m.max_frames as f32 / m.fps
                    )));
                }
                f as usize
            }
        };
        if frames == 0 {
            return Err(Error::invalid("a clip needs at least one frame"));
        }
        if frames < m.min_frames {
            return Err(Error::invalid(format!(
                "{frames} frames is shorter than this model's minimum of {} frames ({:.2} s)",
                m.min_frames,
                m.min_frames as f32 / m.fps
            )));
        }
        if frames > m.max_frames {
            return Err(Error::Limit(format!(
                "{frames} frames exceed this model's maximum of {} frames ({:.1} s)",
                m.max_frames,
                m.max_frames as f32 / m.fps
            )));
        }
        Ok(frames)
    }

    fn check_request(&self, req: &Request) -> Result<(usize, usize, usize, f32)> {
        let m = &self.bundle.manifest;
        let persons = req.persons.unwrap_or(m.persons);
        if persons == 0 || persons > m.persons {
            return Err(Error::invalid(format!(
                "persons must be in 1..={} for this model, got {persons}",
                m.persons
            )));
        }
        let frames = self.request_frames(req)?;
        let steps = req.steps.unwrap_or(m.sampler.steps);
        if steps == 0 || steps > m.diffusion.train_steps {
            return Err(Error::invalid(format!(
                "steps must be in 1..={}, got {steps}",
                m.diffusion.train_steps
            )));
        }
        let guidance = req.guidance.unwrap_or(m.sampler.guidance_scale);
        if !guidance.is_finite() || !(0.0..=100.0).contains(&guidance) {
            return Err(Error::invalid(format!("guidance must be in [0, 100], got {guidance}")));
        }
        if !(0.0..=MAX_SMOOTHING_FRAMES).contains(&req.smoothing_frames) {
            return Err(Error::invalid(format!(
                "smoothing_frames must be in [0, {MAX_SMOOTHING_FRAMES}], got {}",
                req.smoothing_frames
            )));
        }
        Ok((persons, frames, steps, guidance))
    }

    /// Generates one clip. `progress` is called on the calling thread at each stage and after
    /// every denoising step; returning `false` cancels ([`Error::Cancelled`]) before the next
    /// step. Every error leaves the generator usable.
    pub fn generate(
        &self,
        req: &Request,
        mut progress: impl FnMut(&Progress) -> bool,
    ) -> Result<(Clip, Report)> {
        self.generate_dyn(req, &mut progress)
    }

    fn generate_dyn(
        &self,
        req: &Request,
        progress: &mut dyn FnMut(&Progress) -> bool,
    ) -> Result<(Clip, Report)> {
        let t0 = Instant::now();
        let m = &self.bundle.manifest;
        let text = text::TextEncoder::check_prompt(&req.text)?;
        let (persons, frames, steps, guidance) = self.check_request(req)?;
        let mut timings = Timings::default();
        let mut warnings = Vec::new();

        if !progress(&Progress::at(Stage::Text, 0, steps)) {
            return Err(Error::Cancelled);
        }
        let tt = Instant::now();
        let (emb, text_info) = self.text.encode(&self.bundle.text_encoder, text)?;
        timings.text_ms = tt.elapsed().as_secs_f64() * 1e3;
        if text_info.truncated {
            warnings.push(format!(
                "the prompt needed {} tokens; it was truncated to the encoder's limit of {}",
                text_info.tokens_full, m.text_encoder.max_tokens
            ));
        }

        let fpt = m.frames_per_token;
        let model_frames = frames.div_ceil(fpt) * fpt;
        let ts = sampler::timesteps(m.diffusion.train_steps, steps);
        let spec = sampler::SampleSpec {
            persons: m.persons,
            frames: model_frames,
            text: &emb,
            guidance,
            timesteps: &ts,
            alphas_cumprod: &m.diffusion.alphas_cumprod,
            seed: req.seed,
        };
        let td = Instant::now();
        let mut on_step = |done: usize, total: usize| progress(&Progress::at(Stage::Denoise, done, total));
        let mut x = sampler::sample(&self.bundle.denoiser, &m.denoiser, &spec, &mut on_step)?;
        timings.denoise_ms = td.elapsed().as_secs_f64() * 1e3;
        timings.per_step_ms = timings.denoise_ms / ts.len() as f64;

        if !progress(&Progress::at(Stage::Post, ts.len(), ts.len())) {
            return Err(Error::Cancelled);
        }
        let tp = Instant::now();
        post::denormalize(&mut x, &m.mean, &m.std);
        // Keep the requested persons and frames of the model's output.
        let mut raw = Vec::with_capacity(persons * frames * crate::motion::FEATURE_DIM);
        for p in 0..persons {
            let base = p * model_frames * crate::motion::FEATURE_DIM;
            raw.extend_from_slice(&x[base..base + frames * crate::motion::FEATURE_DIM]);
        }
        let raw_clip = Clip::from_raw(m.fps, persons, frames, raw)?;
        let raw_mpjpe = raw_clip.consistency(&self.skeleton).1;
        let build = |data: &[f32]| post::build_clip(&self.skeleton, m.fps, persons, frames, data, req.reconstruction);
        // `before` describes the model's own clip: built from the prediction as it is.
        let mut clip = build(raw_clip.data())?;
        let model_metrics = crate::metrics::compute(&clip)?;
        if req.smoothing_frames > 0.0 {
            let mut smoothed = raw_clip.data().to_vec();
            post::smooth_positions(&mut smoothed, persons, frames, req.smoothing_frames);
            clip = build(&smoothed)?;
        }
        let shift = post::position_shift(&clip, raw_clip.data());
        let ground_shift = if req.ground { post::ground_on_floor(&mut clip)? } else { vec![0.0; persons] };
        timings.post_ms = tp.elapsed().as_secs_f64() * 1e3;

        let (before, after, mapping) = if req.physics {
            if !progress(&Progress::at(Stage::Physics, ts.len(), ts.len())) {
                return Err(Error::Cancelled);
            }
            let tm = Instant::now();
            let (mapped, rep) = crate::tracker::map_clip(&self.body, &self.tracker, &clip)?;
            timings.physics_ms = tm.elapsed().as_secs_f64() * 1e3;
            if !rep.failed_frames.is_empty() {
                warnings.push(format!(
                    "the physical mapping lost track {} time(s) and recovered; success rate {:.1}%",
                    rep.recoveries.max(rep.failed_frames.len()),
                    100.0 * rep.success_rate
                ));
            }
            clip = mapped;
            (model_metrics, rep.after.clone(), Some(rep))
        } else {
            (model_metrics, crate::metrics::compute(&clip)?, None)
        };
        clip.text = Some(text.to_string());
        progress(&Progress::at(Stage::Done, ts.len(), ts.len()));
        let report = Report {
            model: m.name.clone(),
            text: text.to_string(),
            persons,
            frames,
            fps: m.fps,
            steps: ts.len(),
            guidance,
            seed: req.seed,
            text_info,
            warnings,
            reconstruction: req.reconstruction,
            raw_pos_rot_mpjpe_mm: raw_mpjpe * 1e3,
            reconstruction_shift_mm: shift * 1e3,
            ground_shift_mm: ground_shift.iter().map(|d| d * 1e3).collect(),
            physics: req.physics,
            before,
            after,
            mapping,
            timings,
            seconds_wall: t0.elapsed().as_secs_f64(),
        };
        Ok((clip, report))
    }
}

#[allow(dead_code)]
fn assert_send_sync() {
    fn is<T: Send + Sync>() {}
    is::<Generator>();
    is::<Job>();
}
