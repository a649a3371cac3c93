//! Model bundles (docs/bundle-format.md): reading and validating `manifest.json`, and opening
//! the bundle's ONNX files as sessions whose input/output names are checked against it.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::runtime::Runtime;
use crate::error::{Error, Result};
use crate::motion::FEATURE_DIM;
use crate::skeleton::NUM_BODY_JOINTS;

/// The bundle format version this reader understands.
pub const FORMAT_VERSION: u32 = 1;

/// Largest manifest accepted (bytes); a real one is ~30 kB.
const MAX_MANIFEST_BYTES: u64 = 16 << 20;

/// The diffusion schedule of a bundle.
#[derive(Clone, Debug, Deserialize, Serialize)]
pub struct Diffusion {
    /// Number of training timesteps `T`.
    pub train_steps: usize,
    /// Name of the schedule rule (informative; `alphas_cumprod` is authoritative).
    pub schedule: String,
    /// `ᾱ_t` for `t = 0..T`, strictly decreasing in `(0, 1)`.
    pub alphas_cumprod: Vec<f64>,
    /// What the denoiser predicts; only `"x0"` is supported.
    pub prediction: String,
}

/// Default sampler settings of a bundle.
#[derive(Clone, Debug, Deserialize, Serialize)]
pub struct SamplerDefaults {
    /// DDIM steps.
    pub steps: usize,
    /// Classifier-free guidance scale `s` (`x0 = uncond + s·(cond − uncond)`).
    pub guidance_scale: f32,
    /// DDIM eta; only 0 is supported.
    #[serde(default)]
    pub eta: f32,
}

/// The text encoder's description.
#[derive(Clone, Debug, Deserialize, Serialize)]
pub struct TextEncoderSpec {
    /// Model name (informative).
    pub model: String,
    /// Longest token sequence (special tokens included); longer prompts are truncated.
    pub max_tokens: usize,
    /// Pooling rule (informative; the ONNX graph does it).
    pub pooling: String,
    /// Whether the embedding is L2-normalized (informative).
    pub normalize: bool,
    /// Embedding width.
    pub dim: usize,
    /// Input names: `[input_ids, attention_mask]`.
    pub inputs: Vec<String>,
    /// Output name.
    pub output: String,
}

/// Input names of the denoiser.
#[derive(Clone, Debug, Deserialize, Serialize)]
pub struct DenoiserInputs {
    /// Noisy normalized motion `[B, P, F, 264]`.
    pub x: String,
    /// Timesteps `[B]` (int64).
    pub t: String,
    /// Text embeddings `[B, dim]`.
    pub text: String,
}

/// The denoiser's description.
#[derive(Clone, Debug, Deserialize, Serialize)]
pub struct DenoiserSpec {
    /// Input names.
    pub inputs: DenoiserInputs,
    /// Output name (predicted clean normalized motion).
    pub output: String,
}

/// `manifest.json`, as documented in docs/bundle-format.md.
#[derive(Clone, Debug, Deserialize, Serialize)]
pub struct Manifest {
    /// Format version; must equal [`FORMAT_VERSION`].
    pub format_version: u32,
    /// Bundle name.
    pub name: String,
    /// Licence of the weights.
    pub license: String,
    /// Where the training data came from.
    pub provenance: String,
    /// Frame rate of generated clips.
    pub fps: f32,
    /// Longest clip (frames).
    pub max_frames: usize,
    /// Shortest clip (frames).
    pub min_frames: usize,
    /// Number of persons the denoiser generates.
    pub persons: usize,
    /// Joints in the representation (22).
    pub joints: usize,
    /// Feature width (264).
    pub feature_dim: usize,
    /// The frame count must be a multiple of this.
    pub frames_per_token: usize,
    /// Per-dimension mean (264).
    pub mean: Vec<f32>,
    /// Per-dimension standard deviation (264, all > 0).
    pub std: Vec<f32>,
    /// Diffusion schedule.
    pub diffusion: Diffusion,
    /// Sampler defaults.
    pub sampler: SamplerDefaults,
    /// Text encoder.
    pub text_encoder: TextEncoderSpec,
    /// Denoiser.
    pub denoiser: DenoiserSpec,
}

fn bad(path: &Path, msg: impl std::fmt::Display) -> Error {
    Error::Model(format!("{}: {msg}", path.display()))
}

impl Manifest {
    /// Reads and validates `path` (a `manifest.json`).
    pub fn load(path: &Path) -> Result<Manifest> {
        let meta = std::fs::metadata(path).map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => bad(path, "manifest not found (is this a model bundle folder?)"),
            _ => Error::io(path, e),
        })?;
        if meta.len() > MAX_MANIFEST_BYTES {
            return Err(bad(path, format!("manifest is {} bytes, larger than any real one", meta.len())));
        }
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Manifest::parse(&text).map_err(|e| match e {
            Error::Model(m) => bad(path, m),
            e => e,
        })
    }

    /// Parses and validates manifest text.
    pub fn parse(text: &str) -> Result<Manifest> {
        // Check the version first so that another format gives a version error, not a field error.
        let raw: serde_json::Value = serde_json::from_str(text)
            .map_err(|e| Error::Model(format!("manifest is not valid JSON: {e}")))?;
        match raw.get("format_version").and_then(|v| v.as_u64()) {
            Some(v) if v == FORMAT_VERSION as u64 => {}
            Some(v) => {
                return Err(Error::Model(format!(
                    "bundle format version {v} is not supported (this library reads version {FORMAT_VERSION})"
                )))
            }
            None => return Err(Error::Model("manifest has no integer format_version".into())),
        }
        let m: Manifest = serde_json::from_value(raw)
            .map_err(|e| Error::Model(format!("manifest does not match format version {FORMAT_VERSION}: {e}")))?;
        m.validate()?;
        Ok(m)
    }

    /// Checks every field against the format's rules.
    pub fn validate(&self) -> Result<()> {
        let e = |m: String| Err(Error::Model(m));
        if self.feature_dim != FEATURE_DIM || self.joints != NUM_BODY_JOINTS {
            return e(format!(
                "feature_dim {} / joints {} do not match the 264-d, 22-joint representation",
                self.feature_dim, self.joints
            ));
        }
        if !(self.fps.is_finite() && self.fps > 0.0 && self.fps <= 1000.0) {
            return e(format!("fps {} is not in (0, 1000]", self.fps));
        }
        if self.persons == 0 || self.persons > crate::motion::MAX_PERSONS {
            return e(format!("persons {} is out of range", self.persons));
        }
        if self.frames_per_token == 0 || self.frames_per_token > 64 {
            return e(format!("frames_per_token {} is out of range", self.frames_per_token));
        }
        if !self.max_frames.is_multiple_of(self.frames_per_token) {
            return e(format!(
                "max_frames {} is not a multiple of frames_per_token {}",
                self.max_frames, self.frames_per_token
            ));
        }
        if self.min_frames == 0 || self.min_frames > self.max_frames || self.max_frames > 100_000 {
            return e(format!(
                "frame range {}..={} is invalid",
                self.min_frames, self.max_frames
            ));
        }
        for (name, v) in [("mean", &self.mean), ("std", &self.std)] {
            if v.len() != FEATURE_DIM {
                return e(format!("{name} has {} values, expected {FEATURE_DIM}", v.len()));
            }
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return e(format!("{name}[{i}] is not finite"));
            }
        }
        if let Some(i) = self.std.iter().position(|&x| x <= 0.0) {
            return e(format!("std[{i}] = {} is not positive", self.std[i]));
        }
        let d = &self.diffusion;
        if d.prediction != "x0" {
            return e(format!("prediction {:?} is not supported (only \"x0\")", d.prediction));
        }
        if d.train_steps < 2 || d.train_steps > 100_000 || d.alphas_cumprod.len() != d.train_steps {
            return e(format!(
                "diffusion has train_steps {} but {} alphas_cumprod values",
                d.train_steps,
                d.alphas_cumprod.len()
            ));
        }
        if let Some(i) = d.alphas_cumprod.iter().position(|&a| !(a.is_finite() && a > 0.0 && a < 1.0)) {
            return e(format!("alphas_cumprod[{i}] = {} is not in (0, 1)", d.alphas_cumprod[i]));
        }
        if let Some(i) = d.alphas_cumprod.windows(2).position(|w| w[1] > w[0]) {
            return e(format!("alphas_cumprod is not monotone (decreasing) at index {}", i + 1));
        }
        let s = &self.sampler;
        if s.steps == 0 || s.steps > d.train_steps {
            return e(format!("sampler steps {} not in 1..={}", s.steps, d.train_steps));
        }
        if !s.guidance_scale.is_finite() || s.eta != 0.0 {
            return e(format!(
                "sampler guidance_scale {} / eta {} unsupported (eta must be 0)",
                s.guidance_scale, s.eta
            ));
        }
        let t = &self.text_encoder;
        if t.max_tokens < 2 || t.max_tokens > 4096 || t.dim == 0 || t.dim > 16384 {
            return e(format!("text_encoder max_tokens {} / dim {} out of range", t.max_tokens, t.dim));
        }
        if t.inputs.len() != 2 || t.inputs.iter().chain([&t.output]).any(|n| n.is_empty()) {
            return e("text_encoder needs two input names (ids, mask) and an output name".into());
        }
        let dn = &self.denoiser;
        if [&dn.inputs.x, &dn.inputs.t, &dn.inputs.text, &dn.output].iter().any(|n| n.is_empty()) {
            return e("denoiser input/output names must not be empty".into());
        }
        Ok(())
    }
}

/// An opened bundle: validated manifest, tokenizer file, and one session per ONNX model.
pub struct Bundle {
    /// The bundle folder.
    pub dir: PathBuf,
    /// The validated manifest.
    pub manifest: Manifest,
    /// Denoiser session (`run` needs `&mut`, hence the lock; one session, reused).
    pub denoiser: parking_lot::Mutex<ort::session::Session>,
    /// Text encoder session.
    pub text_encoder: parking_lot::Mutex<ort::session::Session>,
    /// Path of `tokenizer.json`.
    pub tokenizer_path: PathBuf,
}

impl std::fmt::Debug for Bundle {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Bundle").field("dir", &self.dir).field("name", &self.manifest.name).finish()
    }
}

/// Fails unless every name in `inputs`/`outputs` is one of the session's.
fn check_names(
    s: &ort::session::Session,
    file: &Path,
    inputs: &[&str],
    outputs: &[&str],
) -> Result<()> {
    let have_in: Vec<&str> = s.inputs().iter().map(|o| o.name()).collect();
    let have_out: Vec<&str> = s.outputs().iter().map(|o| o.name()).collect();
    for n in inputs {
        if !have_in.contains(n) {
            return Err(bad(file, format!("declares input {n:?}, but the model's inputs are {have_in:?}")));
        }
    }
    if have_in.len() != inputs.len() {
        return Err(bad(file, format!("model has inputs {have_in:?}, the manifest declares {inputs:?}")));
    }
    for n in outputs {
        if !have_out.contains(n) {
            return Err(bad(file, format!("declares output {n:?}, but the model's outputs are {have_out:?}")));
        }
    }
    Ok(())
}

impl Bundle {
    /// Opens the bundle folder `dir` on `rt` with `threads` intra-op threads per session.
    pub fn open(rt: &Runtime, dir: &Path, threads: usize) -> Result<Bundle> {
        if !dir.is_dir() {
            return Err(Error::Model(format!("model bundle folder not found: {}", dir.display())));
        }
        let manifest = Manifest::load(&dir.join("manifest.json"))?;
        let tokenizer_path = dir.join("tokenizer.json");
        if !tokenizer_path.is_file() {
            return Err(bad(&tokenizer_path, "tokenizer file not found"));
        }
        let den_path = dir.join("denoiser.onnx");
        let denoiser = rt.session(&den_path, threads)?;
        let d = &manifest.denoiser;
        check_names(&denoiser, &den_path, &[&d.inputs.x, &d.inputs.t, &d.inputs.text], &[&d.output])?;
        let te_path = dir.join("text_encoder.onnx");
        let text_encoder = rt.session(&te_path, threads)?;
        let t = &manifest.text_encoder;
        let ins: Vec<&str> = t.inputs.iter().map(|s| s.as_str()).collect();
        check_names(&text_encoder, &te_path, &ins, &[&t.output])?;
        Ok(Bundle {
            dir: dir.to_path_buf(),
            manifest,
            denoiser: parking_lot::Mutex::new(denoiser),
            text_encoder: parking_lot::Mutex::new(text_encoder),
            tokenizer_path,
        })
    }
}
