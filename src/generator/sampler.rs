//! The diffusion sampler: a seeded Gaussian noise source, the DDIM timestep schedule, and the
//! DDIM (eta 0) loop with classifier-free guidance (conditional and unconditional rows batched
//! into one denoiser call per step).

use ort::value::TensorRef;
use parking_lot::Mutex;

use super::bundle::DenoiserSpec;
use crate::error::{Error, Result};
use crate::motion::FEATURE_DIM;

/// A small deterministic random source (SplitMix64) with Box–Muller normals. The same seed gives
/// the same sequence on every platform.
#[derive(Clone, Debug)]
pub struct Rng {
    state: u64,
    spare: Option<f64>,
}

impl Rng {
    /// A generator seeded with `seed`.
    pub fn new(seed: u64) -> Rng {
        Rng { state: seed ^ 0x5851_f42d_4c95_7f2d, spare: None }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in `(0, 1]` (never 0, so `ln` is finite).
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 1.0) * (1.0 / (1u64 << 53) as f64)
    }

    /// A standard normal sample (Box–Muller, both values used).
    pub fn normal(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let r = (-2.0 * self.uniform().ln()).sqrt();
        let th = std::f64::consts::TAU * self.uniform();
        self.spare = Some(r * th.sin());
        r * th.cos()
    }

    /// Fills `out` with standard normal samples.
    pub fn fill_normal(&mut self, out: &mut [f32]) {
        for v in out {
            *v = self.normal() as f32;
        }
    }
}

/// The DDIM timesteps for `steps` steps over `train_steps`, descending:
/// `t_i = round(i·(T−1)/(steps−1))` for `i = steps−1 … 0` (so the first is `T−1`, the last 0);
/// one step uses `T−1` only.
pub fn timesteps(train_steps: usize, steps: usize) -> Vec<usize> {
    let last = train_steps.saturating_sub(1);
    if steps <= 1 {
        return vec![last];
    }
    let mut ts: Vec<usize> = (0..steps)
        .map(|i| ((i as f64) * last as f64 / (steps - 1) as f64).round() as usize)
        .collect();
    ts.dedup();
    ts.reverse();
    ts
}

/// Everything one sampling run needs.
pub struct SampleSpec<'a> {
    /// Persons the denoiser generates.
    pub persons: usize,
    /// Frames (already a multiple of the bundle's `frames_per_token`).
    pub frames: usize,
    /// Text embedding (conditional).
    pub text: &'a [f32],
    /// Guidance scale `s`: `x0 = uncond + s·(cond − uncond)`; `s = 1` skips the unconditional row.
    pub guidance: f32,
    /// Timesteps, descending (see [`timesteps`]).
    pub timesteps: &'a [usize],
    /// `ᾱ_t` per training timestep.
    pub alphas_cumprod: &'a [f64],
    /// Noise seed.
    pub seed: u64,
}

/// Runs DDIM (eta 0) and returns the final predicted normalized motion `[P, F, 264]`.
///
/// `on_step(done, total)` is called before the first step (`done = 0`) and after each step; it
/// returns `false` to cancel, which ends the loop with [`Error::Cancelled`] before the next
/// denoiser call.
pub fn sample(
    session: &Mutex<ort::session::Session>,
    names: &DenoiserSpec,
    spec: &SampleSpec<'_>,
    on_step: &mut dyn FnMut(usize, usize) -> bool,
) -> Result<Vec<f32>> {
    let n = spec.persons * spec.frames * FEATURE_DIM;
    let dim = spec.text.len();
    let cfg = spec.guidance != 1.0;
    let batch = if cfg { 2 } else { 1 };
    let mut rng = Rng::new(spec.seed);
    let mut x = vec![0.0f32; n];
    rng.fill_normal(&mut x);
    let mut x_in = vec![0.0f32; batch * n];
    let mut t_in = vec![0i64; batch];
    let mut text_in = vec![0.0f32; batch * dim];
    text_in[..dim].copy_from_slice(spec.text);
    let mut x0 = vec![0.0f32; n];
    let total = spec.timesteps.len();
    if !on_step(0, total) {
        return Err(Error::Cancelled);
    }
    let x_shape = [batch, spec.persons, spec.frames, FEATURE_DIM];
    for (k, &t) in spec.timesteps.iter().enumerate() {
        for b in 0..batch {
            x_in[b * n..(b + 1) * n].copy_from_slice(&x);
            t_in[b] = t as i64;
        }
        {
            let xt = TensorRef::from_array_view((x_shape, x_in.as_slice()))
                .map_err(|e| Error::Runtime(format!("denoiser input: {e}")))?;
            let tt = TensorRef::from_array_view(([batch], t_in.as_slice()))
                .map_err(|e| Error::Runtime(format!("denoiser input: {e}")))?;
            let ct = TensorRef::from_array_view(([batch, dim], text_in.as_slice()))
                .map_err(|e| Error::Runtime(format!("denoiser input: {e}")))?;
            let mut s = session.lock();
            let out = s
                .run(ort::inputs![
                    names.inputs.x.as_str() => xt,
                    names.inputs.t.as_str() => tt,
                    names.inputs.text.as_str() => ct,
                ])
                .map_err(|e| Error::Runtime(format!("denoiser failed at step {k} (t = {t}): {e}")))?;
            let (shape, data) = out
                .get(names.output.as_str())
                .ok_or_else(|| Error::Model(format!("denoiser has no output {:?}", names.output)))?
                .try_extract_tensor::<f32>()
                .map_err(|e| Error::Runtime(format!("denoiser output: {e}")))?;
            if data.len() != batch * n {
                return Err(Error::Model(format!(
                    "denoiser returned shape {shape:?}, expected {x_shape:?}"
                )));
            }
            if cfg {
                let (c, u) = data.split_at(n);
                for i in 0..n {
                    x0[i] = u[i] + spec.guidance * (c[i] - u[i]);
                }
            } else {
                x0.copy_from_slice(data);
            }
        }
        if x0.iter().any(|v| !v.is_finite()) {
            return Err(Error::NonFinite(format!("the denoiser produced non-finite values at t = {t}")));
        }
        // DDIM, eta 0: x_prev = sqrt(ab_prev)·x0 + sqrt(1 − ab_prev)·eps.
        if let Some(&t_prev) = spec.timesteps.get(k + 1) {
            let ab = spec.alphas_cumprod[t];
            let ab_prev = spec.alphas_cumprod[t_prev];
            let (sa, s1a) = (ab.sqrt() as f32, (1.0 - ab).sqrt() as f32);
            let (sp, s1p) = (ab_prev.sqrt() as f32, (1.0 - ab_prev).sqrt() as f32);
            for i in 0..n {
                let eps = (x[i] - sa * x0[i]) / s1a;
                x[i] = sp * x0[i] + s1p * eps;
            }
        }
        if !on_step(k + 1, total) && k + 1 < total {
            return Err(Error::Cancelled);
        }
    }
    Ok(x0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timesteps_span_the_schedule() {
        assert_eq!(timesteps(1000, 1), vec![999]);
        let ts = timesteps(1000, 10);
        assert_eq!(ts.len(), 10);
        assert_eq!(ts[0], 999);
        assert_eq!(*ts.last().unwrap(), 0);
        assert!(ts.windows(2).all(|w| w[0] > w[1]));
        // More steps than timesteps collapses duplicates.
        assert_eq!(timesteps(5, 50), vec![4, 3, 2, 1, 0]);
    }

    #[test]
    fn rng_is_deterministic_and_normal() {
        let mut a = Rng::new(7);
        let mut b = Rng::new(7);
        let mut c = Rng::new(8);
        let va: Vec<f64> = (0..20000).map(|_| a.normal()).collect();
        let vb: Vec<f64> = (0..20000).map(|_| b.normal()).collect();
        let vc: Vec<f64> = (0..20000).map(|_| c.normal()).collect();
        assert_eq!(va, vb);
        assert_ne!(va, vc);
        let mean = va.iter().sum::<f64>() / va.len() as f64;
        let var = va.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / va.len() as f64;
        assert!(mean.abs() < 0.03, "mean {mean}");
        assert!((var - 1.0).abs() < 0.05, "var {var}");
        assert!(va.iter().all(|v| v.is_finite()));
    }
}
