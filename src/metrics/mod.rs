//! Physical plausibility metrics of motion clips (DESIGN.md §5): the 45-sphere body, ground
//! contact (penetration, float, skate), PFC, interpenetration, pos-vs-rot consistency, jerk,
//! tracking error and FID*, per clip ([`ClipMetrics`]) and per frame ([`FrameSeries`]).
//!
//! All physical metrics measure the sphere body ([`body`]) placed on the 24 FK joint positions
//! of each person-frame ([`crate::Clip::fk_positions`], standard skeleton), ground at y = 0.
//! Per-person values are averaged over frames, then over persons.
//!
//! PFC is DESIGN.md §5's definition: the normalized root acceleration times the *smaller* of
//! the left and right feet's horizontal speeds (each foot the slower of its ankle and toe
//! joints), in EDGE's speed unit (metres per 1/30 s). EDGE's published code
//! (`calc_physical_score`) multiplies the two feet's speeds instead, so its numbers are not
//! directly comparable with ours.

pub mod body;
pub mod contact;
pub mod fid;
pub mod lens;
pub mod series;

use serde::Serialize;

pub use body::{body_spheres, Sphere, NUM_SPHERES};
pub use contact::{contact_mask, float_split_mm, hand_contact_mask, hand_gaps_m, HAND_CONTACT_M};
pub use fid::{fid_star, fid_star_features};
pub use series::{
    compute_series, compute_series_with, Bodies, FrameSeries, InterpenetrationMode, MetricsOptions,
};

use crate::error::{Error, Result};
use crate::motion::Clip;
use crate::skeleton::NUM_BODY_JOINTS;

/// The metrics of one clip (DESIGN.md §5). Serialized with exactly these JSON keys.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClipMetrics {
    /// Number of persons.
    pub persons: usize,
    /// Number of frames.
    pub frames: usize,
    /// Frames per second the rates below use.
    pub fps: f32,
    /// Mean depth of the lowest sphere surface below the ground, mm (0 in frames above it).
    pub penetration_mm: f32,
    /// Mean height of the lowest sphere surface above the ground, mm (0 in frames below it).
    pub float_mm: f32,
    /// Penetration + Float, mm.
    pub foot_contact_mm: f32,
    /// Mean horizontal speed of the spheres below the ground in two consecutive frames, cm/s;
    /// averaged over the frame transitions (frames 1..n), a transition with none counting 0.
    pub skate_cm_s: f32,
    /// Physical foot contact score after EDGE (×10⁴; see [`FrameSeries::pfc_term`]); 0 for clips
    /// shorter than 3 frames or with no root acceleration.
    pub pfc: f32,
    /// Mean total lens volume of sphere pairs across persons per frame, cm³, summed over
    /// person pairs. `None` (JSON `null`) for a one-person clip.
    pub interpenetration_cm3: Option<f32>,
    /// Mean distance between the position block and FK of the rotation block, mm.
    pub mpjpe_pos_rot_mm: f32,
    /// Mean joint jerk magnitude (third difference × fps³ of the 22 FK body joints), m/s³;
    /// 0 for clips shorter than 4 frames.
    pub jerk: f32,
}

fn mean_from(v: &[f32], persons: usize, frames: usize, start: usize) -> f32 {
    if frames <= start {
        return 0.0;
    }
    let mut total = 0.0f64;
    for p in 0..persons {
        let s: f64 = v[p * frames + start..(p + 1) * frames].iter().map(|&x| x as f64).sum();
        total += s / (frames - start) as f64;
    }
    (total / persons as f64) as f32
}

impl ClipMetrics {
    /// Clip averages of a per-frame series.
    pub fn from_series(s: &FrameSeries) -> ClipMetrics {
        let (np, nf) = (s.persons, s.frames);
        let pen: Vec<f32> = s.lowest_surface_m.iter().map(|&h| (-h).max(0.0) * 1000.0).collect();
        let flt: Vec<f32> = s.lowest_surface_m.iter().map(|&h| h.max(0.0) * 1000.0).collect();
        let penetration_mm = mean_from(&pen, np, nf, 0);
        let float_mm = mean_from(&flt, np, nf, 0);
        let inter = if np >= 2 {
            let sum: f64 = s.interpenetration_cm3.iter().map(|&x| x as f64).sum();
            Some((sum / nf as f64) as f32)
        } else {
            None
        };
        ClipMetrics {
            persons: np,
            frames: nf,
            fps: s.fps,
            penetration_mm,
            float_mm,
            foot_contact_mm: penetration_mm + float_mm,
            skate_cm_s: mean_from(&s.skate_cm_s, np, nf, 1),
            pfc: mean_from(&s.pfc_term, np, nf, 2) * 1e4,
            interpenetration_cm3: inter,
            mpjpe_pos_rot_mm: mean_from(&s.mpjpe_pos_rot_mm, np, nf, 0),
            jerk: mean_from(&s.jerk_m_s3, np, nf, 3),
        }
    }
}

/// All metrics of a clip. Errors on a clip with no frames or non-finite values.
pub fn compute(clip: &Clip) -> Result<ClipMetrics> {
    Ok(ClipMetrics::from_series(&compute_series(clip)?))
}

/// Mean distance between corresponding body joints (22, position blocks) of two clips with the
/// same persons and frames, mm — the tracker's corrected motion against its reference.
pub fn tracking_error_mm(a: &Clip, b: &Clip) -> Result<f32> {
    series::validate(a)?;
    series::validate(b)?;
    if a.persons() != b.persons() || a.frames() != b.frames() {
        return Err(Error::invalid(format!(
            "tracking error needs clips of the same shape: {} persons × {} frames vs {} × {}",
            a.persons(),
            a.frames(),
            b.persons(),
            b.frames()
        )));
    }
    let mut sum = 0.0f64;
    for p in 0..a.persons() {
        for f in 0..a.frames() {
            for j in 0..NUM_BODY_JOINTS {
                sum += (a.position(p, f, j) - b.position(p, f, j)).length() as f64;
            }
        }
    }
    let n = (a.persons() * a.frames() * NUM_BODY_JOINTS) as f64;
    Ok((sum / n * 1000.0) as f32)
}
