//! Per-frame metric series of a clip (DESIGN.md §5): the sphere bodies of every person-frame and
//! the per-frame values that [`super::ClipMetrics`] averages, for plots and worst-frame searches.

use std::sync::OnceLock;

use glam::Vec3;
use serde::Serialize;

use super::body::{body_spheres_into, bounds, lowest_surface, Sphere, NUM_SPHERES};
use super::lens::{interpenetration_volume_naive, interpenetration_volume_with_bounds};
use crate::error::{Error, Result};
use crate::motion::Clip;
use crate::skeleton::{joint, Skeleton, NUM_BODY_JOINTS, NUM_JOINTS};

/// The standard skeleton, built once (metrics always measure on it).
pub(crate) fn standard_skeleton() -> &'static Skeleton {
    static SK: OnceLock<Skeleton> = OnceLock::new();
    SK.get_or_init(Skeleton::standard)
}

/// Reject clips the metrics cannot measure: no frames, or non-finite values.
pub(crate) fn validate(clip: &Clip) -> Result<()> {
    if clip.frames() == 0 || clip.persons() == 0 {
        return Err(Error::invalid("metrics need a clip with at least one person and one frame"));
    }
    if let Some(i) = clip.data().iter().position(|v| !v.is_finite()) {
        let pf = i / crate::motion::FEATURE_DIM;
        return Err(Error::NonFinite(format!(
            "clip value {} of person {} frame {} is not finite; metrics need finite motion",
            i % crate::motion::FEATURE_DIM,
            pf / clip.frames(),
            pf % clip.frames()
        )));
    }
    Ok(())
}

/// The 24 FK joint positions and the 45 spheres of every person-frame of a clip.
#[derive(Clone, Debug)]
pub struct Bodies {
    persons: usize,
    frames: usize,
    joints: Vec<[Vec3; NUM_JOINTS]>,
    spheres: Vec<[Sphere; NUM_SPHERES]>,
    bounds: Vec<(Vec3, Vec3)>,
}

impl Bodies {
    /// FK joint positions and sphere bodies of every person-frame of `clip` (standard skeleton;
    /// positions from [`Clip::fk_positions`]). Errors on an empty or non-finite clip.
    pub fn of_clip(clip: &Clip) -> Result<Bodies> {
        validate(clip)?;
        let sk = standard_skeleton();
        let n = clip.persons() * clip.frames();
        let mut joints = Vec::with_capacity(n);
        let mut spheres = Vec::with_capacity(n);
        let mut bnds = Vec::with_capacity(n);
        let mut s = [Sphere::default(); NUM_SPHERES];
        for p in 0..clip.persons() {
            for f in 0..clip.frames() {
                let j = clip.fk_positions(sk, p, f);
                body_spheres_into(&j, &mut s);
                joints.push(j);
                spheres.push(s);
                bnds.push(bounds(&s));
            }
        }
        Ok(Bodies { persons: clip.persons(), frames: clip.frames(), joints, spheres, bounds: bnds })
    }

    /// Number of persons.
    pub fn persons(&self) -> usize {
        self.persons
    }

    /// Number of frames.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// The 24 FK joint positions of person `p` at frame `f`.
    pub fn joints(&self, p: usize, f: usize) -> &[Vec3; NUM_JOINTS] {
        &self.joints[p * self.frames + f]
    }

    /// The 45 spheres of person `p` at frame `f`.
    pub fn spheres(&self, p: usize, f: usize) -> &[Sphere; NUM_SPHERES] {
        &self.spheres[p * self.frames + f]
    }

    /// Axis-aligned bounds (min, max) of person `p`'s spheres at frame `f`.
    pub fn bounds(&self, p: usize, f: usize) -> (Vec3, Vec3) {
        self.bounds[p * self.frames + f]
    }

    /// Interpenetration volume between persons `a` and `b` at frame `f`, cubic metres.
    pub fn overlap_volume(&self, a: usize, b: usize, f: usize) -> f32 {
        interpenetration_volume_with_bounds(
            self.spheres(a, f),
            self.bounds(a, f),
            self.spheres(b, f),
            self.bounds(b, f),
        )
    }
}

/// How [`compute_series_with`] computes the interpenetration series.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum InterpenetrationMode {
    /// Bounding-box cull, then exact lens volumes (the default).
    #[default]
    Culled,
    /// Exact lens volumes of all 45 × 45 pairs, no culling (a reference and a benchmark baseline).
    AllPairs,
    /// Not computed (the series is all zeros).
    Skip,
}

/// Options for [`compute_series_with`].
#[derive(Clone, Copy, Debug, Default)]
pub struct MetricsOptions {
    /// How interpenetration is computed.
    pub interpenetration: InterpenetrationMode,
}

/// Per-frame values of every metric. Person-frame series are person-major
/// (`index = person * frames + frame`); frames where a value is undefined hold 0 and are
/// excluded from the clip averages (see each field).
#[derive(Clone, Debug, Serialize)]
pub struct FrameSeries {
    /// Number of persons.
    pub persons: usize,
    /// Number of frames.
    pub frames: usize,
    /// Frames per second.
    pub fps: f32,
    /// Height of the lowest sphere surface above the ground per person-frame, metres (negative
    /// = penetration depth, positive = float height).
    pub lowest_surface_m: Vec<f32>,
    /// Mean horizontal speed of the spheres below the ground in this frame and the previous one,
    /// per person-frame, cm/s (0 where there are none; frame 0 is undefined).
    pub skate_cm_s: Vec<f32>,
    /// Per-frame PFC term per person-frame, before the ×10⁴ (frames 0 and 1 undefined).
    pub pfc_term: Vec<f32>,
    /// Mean joint jerk magnitude per person-frame, m/s³ (third difference ending at this frame;
    /// frames 0..3 undefined).
    pub jerk_m_s3: Vec<f32>,
    /// Mean distance between the position block and FK of the rotation block per person-frame,
    /// over the 22 body joints, mm.
    pub mpjpe_pos_rot_mm: Vec<f32>,
    /// Interpenetration per frame, cm³, summed over person pairs (all 0 for one person).
    pub interpenetration_cm3: Vec<f32>,
}

impl FrameSeries {
    /// Index of person `p`, frame `f` in the person-frame series.
    pub fn index(&self, p: usize, f: usize) -> usize {
        p * self.frames + f
    }

    /// Ground penetration of person `p` at frame `f`, mm.
    pub fn penetration_mm(&self, p: usize, f: usize) -> f32 {
        (-self.lowest_surface_m[self.index(p, f)]).max(0.0) * 1000.0
    }

    /// Float of person `p` at frame `f`, mm.
    pub fn float_mm(&self, p: usize, f: usize) -> f32 {
        self.lowest_surface_m[self.index(p, f)].max(0.0) * 1000.0
    }

    /// The `n` frames with the deepest ground penetration of any person, deepest first
    /// (frame, mm); frames without penetration are left out.
    pub fn worst_penetration_frames(&self, n: usize) -> Vec<(usize, f32)> {
        let mut v: Vec<(usize, f32)> = (0..self.frames)
            .map(|f| {
                let d = (0..self.persons).map(|p| self.penetration_mm(p, f)).fold(0.0, f32::max);
                (f, d)
            })
            .filter(|&(_, d)| d > 0.0)
            .collect();
        v.sort_by(|a, b| b.1.total_cmp(&a.1));
        v.truncate(n);
        v
    }

    /// The `n` frames with the largest interpenetration, largest first (frame, cm³); frames
    /// without interpenetration are left out.
    pub fn worst_interpenetration_frames(&self, n: usize) -> Vec<(usize, f32)> {
        let mut v: Vec<(usize, f32)> = self
            .interpenetration_cm3
            .iter()
            .copied()
            .enumerate()
            .filter(|&(_, x)| x > 0.0)
            .collect();
        v.sort_by(|a, b| b.1.total_cmp(&a.1));
        v.truncate(n);
        v
    }
}

/// Per-frame series of every metric, with the default options.
pub fn compute_series(clip: &Clip) -> Result<FrameSeries> {
    compute_series_with(clip, &MetricsOptions::default())
}

/// Per-frame series of every metric.
pub fn compute_series_with(clip: &Clip, opts: &MetricsOptions) -> Result<FrameSeries> {
    let bodies = Bodies::of_clip(clip)?;
    Ok(series_of_bodies(clip, &bodies, opts))
}

/// Per-frame series from precomputed bodies of `clip`.
pub(crate) fn series_of_bodies(clip: &Clip, b: &Bodies, opts: &MetricsOptions) -> FrameSeries {
    let (np, nf) = (clip.persons(), clip.frames());
    let fps = clip.fps();
    let n = np * nf;
    let mut lowest = vec![0.0f32; n];
    let mut skate = vec![0.0f32; n];
    let mut pfc = vec![0.0f32; n];
    let mut jerk = vec![0.0f32; n];
    let mut mpjpe = vec![0.0f32; n];
    let mut inter = vec![0.0f32; nf];

    for p in 0..np {
        // Ground contact, skate, pos-vs-rot.
        for f in 0..nf {
            let i = p * nf + f;
            let s = b.spheres(p, f);
            lowest[i] = lowest_surface(s);
            if f > 0 {
                let prev = b.spheres(p, f - 1);
                let (mut sum, mut cnt) = (0.0f32, 0u32);
                for (a, c) in prev.iter().zip(s.iter()) {
                    if a.bottom() < 0.0 && c.bottom() < 0.0 {
                        let d = c.center - a.center;
                        sum += (d.x * d.x + d.z * d.z).sqrt();
                        cnt += 1;
                    }
                }
                if cnt > 0 {
                    skate[i] = sum / cnt as f32 * fps * 100.0;
                }
            }
            let fk = b.joints(p, f);
            let mut e = 0.0f32;
            for (j, q) in fk.iter().enumerate().take(NUM_BODY_JOINTS) {
                e += (clip.position(p, f, j) - *q).length();
            }
            mpjpe[i] = e / NUM_BODY_JOINTS as f32 * 1000.0;
        }
        // Jerk: third difference of the 22 body joints, × fps³.
        let fps3 = fps * fps * fps;
        for f in 3..nf {
            let (a, bb, c, d) = (b.joints(p, f - 3), b.joints(p, f - 2), b.joints(p, f - 1), b.joints(p, f));
            let mut sum = 0.0f32;
            for j in 0..NUM_BODY_JOINTS {
                sum += (d[j] - 3.0 * c[j] + 3.0 * bb[j] - a[j]).length();
            }
            jerk[p * nf + f] = sum / NUM_BODY_JOINTS as f32 * fps3;
        }
        pfc_terms(b, p, fps, &mut pfc[p * nf..(p + 1) * nf]);
    }

    if np >= 2 && opts.interpenetration != InterpenetrationMode::Skip {
        for (f, out) in inter.iter_mut().enumerate() {
            let mut v = 0.0f32;
            for pa in 0..np {
                for pb in pa + 1..np {
                    v += match opts.interpenetration {
                        InterpenetrationMode::AllPairs => {
                            interpenetration_volume_naive(b.spheres(pa, f), b.spheres(pb, f))
                        }
                        _ => b.overlap_volume(pa, pb, f),
                    };
                }
            }
            *out = v * 1e6;
        }
    }

    FrameSeries {
        persons: np,
        frames: nf,
        fps,
        lowest_surface_m: lowest,
        skate_cm_s: skate,
        pfc_term: pfc,
        jerk_m_s3: jerk,
        mpjpe_pos_rot_mm: mpjpe,
        interpenetration_cm3: inter,
    }
}

/// Physical foot contact terms (PFC, after EDGE, Tseng et al., CVPR 2023) for one person, as
/// DESIGN.md §5 defines them, written to `out[t]` for t ≥ 2:
/// root acceleration from frames t−2, t−1, t (Y component clamped to ≥ 0, i.e. falling is not
/// penalized, as in EDGE), its magnitude normalized by the clip maximum, times the **smaller** of
/// the left and right feet's horizontal speeds, each foot's speed being the smaller of its ankle
/// and toe joint speeds between frames t−1 and t (EDGE's code multiplies the two feet instead).
/// Speeds are in metres per 1/30 s (EDGE's unit at its 30 fps) computed with the clip's own
/// fps, so a clip and its resampling score alike.
fn pfc_terms(b: &Bodies, p: usize, fps: f32, out: &mut [f32]) {
    let nf = b.frames();
    if nf < 3 {
        return;
    }
    let mut max_a = 0.0f32;
    for (t, o) in out.iter_mut().enumerate().take(nf).skip(2) {
        let r0 = b.joints(p, t - 2)[joint::PELVIS];
        let r1 = b.joints(p, t - 1)[joint::PELVIS];
        let r2 = b.joints(p, t)[joint::PELVIS];
        let mut a = (r2 - 2.0 * r1 + r0) * fps * fps;
        a.y = a.y.max(0.0);
        let m = a.length();
        *o = m;
        max_a = max_a.max(m);
    }
    let scale = 30.0f32.recip() * fps;
    for (t, o) in out.iter_mut().enumerate().take(nf).skip(2) {
        if max_a <= 0.0 {
            *o = 0.0;
            continue;
        }
        let (j0, j1) = (b.joints(p, t - 1), b.joints(p, t));
        let h = |j: usize| {
            let d = j1[j] - j0[j];
            (d.x * d.x + d.z * d.z).sqrt() * scale
        };
        let left = h(joint::LEFT_ANKLE).min(h(joint::LEFT_FOOT));
        let right = h(joint::RIGHT_ANKLE).min(h(joint::RIGHT_FOOT));
        *o = *o / max_a * left.min(right);
    }
}
