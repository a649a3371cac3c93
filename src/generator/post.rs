//! Post-processing of the sampler's output: de-normalization and the construction of a
//! consistent [`Clip`] (positions, velocities and rotations that agree) from the raw prediction.

use glam::{Quat, Vec3};

use crate::error::{Error, Result};
use crate::motion::{rotation::quat_from_6d, Clip, RotationTrack, FEATURE_DIM, ROT_OFFSET};
use crate::skeleton::{Skeleton, NUM_BODY_JOINTS};

/// How the final clip is built from the raw 264-d prediction, whose position and rotation parts
/// need not agree.
///
/// Measured (`physiinter bench generate --model models/default --compare 4 --json`, the trained
/// default bundle, 4 prompts, 10 s two-person clips, grounded, smoothed (σ = 1 frame) and
/// mapped; raw pos-vs-rot MPJPE of the model output 55 mm): from positions / from rotations —
/// distance of the clip's joints from the predicted positions 45 / 59 mm, foot contact of the
/// model's own clip 37 / 42 mm, and after physics Float 11.4 / 19.0 mm, Skate 0.32 / 0.73 cm/s,
/// Penetration 0.04 / 0.13 mm, tracking error 68 / 64 mm, success 100 % both; rotations give
/// slightly lower jerk (2187 vs 2324 m/s³ before smoothing) and skate of the model's own clip
/// (18 vs 32 cm/s). Positions are the default: closer to what the model predicted and better
/// after the physical mapping. Either way the returned clip is consistent (positions = FK of
/// rotations, ~1e-4 mm).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Reconstruction {
    /// From the predicted positions `p`: IK gives rotations, FK on the standard skeleton gives
    /// positions (fixes bone lengths; joint twist comes from the IK's continuity rule).
    #[default]
    Positions,
    /// From the predicted rotations `r` and the predicted root position: FK gives positions.
    Rotations,
}

/// `x · std + mean` per dimension, in place (`x` is `[.., 264]`).
pub fn denormalize(x: &mut [f32], mean: &[f32], std: &[f32]) {
    for row in x.chunks_exact_mut(FEATURE_DIM) {
        for ((v, m), s) in row.iter_mut().zip(mean).zip(std) {
            *v = *v * s + m;
        }
    }
}

/// Builds the final clip from de-normalized data `[persons][frames][264]`.
pub fn build_clip(
    sk: &Skeleton,
    fps: f32,
    persons: usize,
    frames: usize,
    raw: &[f32],
    how: Reconstruction,
) -> Result<Clip> {
    if raw.len() != persons * frames * FEATURE_DIM {
        return Err(Error::invalid("raw prediction has the wrong size"));
    }
    if raw.iter().any(|v| !v.is_finite()) {
        return Err(Error::NonFinite("the de-normalized prediction is not finite".into()));
    }
    match how {
        Reconstruction::Positions => {
            let per: Vec<Vec<Vec3>> = (0..persons)
                .map(|p| {
                    (0..frames)
                        .flat_map(|f| {
                            let row = &raw[(p * frames + f) * FEATURE_DIM..];
                            (0..NUM_BODY_JOINTS)
                                .map(move |j| Vec3::new(row[3 * j], row[3 * j + 1], row[3 * j + 2]))
                        })
                        .collect()
                })
                .collect();
            Clip::from_positions(sk, fps, NUM_BODY_JOINTS, &per)
        }
        Reconstruction::Rotations => {
            let tracks: Vec<RotationTrack> = (0..persons)
                .map(|p| {
                    let mut t = RotationTrack {
                        root: Vec::with_capacity(frames),
                        local: Vec::with_capacity(frames * NUM_BODY_JOINTS),
                    };
                    for f in 0..frames {
                        let row = &raw[(p * frames + f) * FEATURE_DIM..(p * frames + f + 1) * FEATURE_DIM];
                        t.root.push(Vec3::new(row[0], row[1], row[2]));
                        for j in 0..NUM_BODY_JOINTS {
                            let o = ROT_OFFSET + 6 * j;
                            let d: [f32; 6] = row[o..o + 6].try_into().expect("six values");
                            let q = quat_from_6d(&d);
                            t.local.push(if q.is_finite() { q } else { Quat::IDENTITY });
                        }
                    }
                    t
                })
                .collect();
            Clip::from_rotations(sk, fps, &tracks)
        }
    }
}

/// Mean distance (metres) between the position block of `clip` and the positions in `raw`.
pub fn position_shift(clip: &Clip, raw: &[f32]) -> f32 {
    let (persons, frames) = (clip.persons(), clip.frames());
    let mut sum = 0.0f64;
    for p in 0..persons {
        for f in 0..frames {
            let row = &raw[(p * frames + f) * FEATURE_DIM..];
            for j in 0..NUM_BODY_JOINTS {
                let r = Vec3::new(row[3 * j], row[3 * j + 1], row[3 * j + 2]);
                sum += (clip.position(p, f, j) - r).length() as f64;
            }
        }
    }
    (sum / (persons * frames * NUM_BODY_JOINTS).max(1) as f64) as f32
}

/// Share of a person's frames that [`ground_on_floor`] treats as standing: the shift puts this
/// quantile of the per-frame lowest sphere heights on the floor.
pub const GROUND_QUANTILE: f32 = 0.1;

/// Moves each person of `clip` vertically, by one constant per person, so that the
/// [`GROUND_QUANTILE`] quantile of its per-frame lowest body-sphere surface (the quantity Float
/// and Penetration measure, DESIGN.md §5) sits on the floor. Returns the shifts, metres (+ up),
/// one per person.
///
/// The model predicts absolute heights less well than it predicts motion: its raw clips float
/// 0–13 cm or sink 1–2 cm as a whole. A physical mapping of a floating target is pulled up by the
/// capped assist for the whole clip, which feels like weaker gravity and stretches every flight
/// phase. One constant per person keeps the motion (jumps stay jumps, relative heights within a
/// person stay) and only removes the offset; a low quantile rather than the minimum makes one
/// deep frame of foot noise not lift the whole clip.
pub fn ground_on_floor(clip: &mut Clip) -> Result<Vec<f32>> {
    let bodies = crate::metrics::series::Bodies::of_clip(clip)?;
    let (np, nf) = (clip.persons(), clip.frames());
    let mut shifts = Vec::with_capacity(np);
    let mut lows = Vec::with_capacity(nf);
    for p in 0..np {
        lows.clear();
        lows.extend((0..nf).map(|f| crate::metrics::body::lowest_surface(bodies.spheres(p, f))));
        let k = ((nf - 1) as f32 * GROUND_QUANTILE).round() as usize;
        let low = *lows.select_nth_unstable_by(k, f32::total_cmp).1;
        let dy = -low;
        for f in 0..nf {
            let mut pos = clip.positions(p, f);
            for v in &mut pos {
                v.y += dy;
            }
            clip.set_positions(p, f, &pos);
        }
        shifts.push(dy);
    }
    Ok(shifts)
}

/// Zero-phase Gaussian smoothing (σ in frames, edges mirrored) of the joint-position block of
/// de-normalized data `[persons][frames][264]`, in place. σ ≤ 0 leaves the data unchanged.
///
/// # Panics
/// If `raw` is shorter than `persons × frames × 264`.
pub fn smooth_positions(raw: &mut [f32], persons: usize, frames: usize, sigma: f32) {
    assert!(raw.len() >= persons * frames * FEATURE_DIM, "smooth_positions: raw holds {} floats, fewer than persons × frames × 264", raw.len());
    if sigma <= 0.0 || frames < 2 {
        return;
    }
    let r = (3.0 * sigma).ceil() as isize;
    let w: Vec<f32> = (-r..=r).map(|k| (-0.5 * (k as f32 / sigma).powi(2)).exp()).collect();
    let wsum: f32 = w.iter().sum();
    let n = frames as isize;
    let mirror = |i: isize| -> usize {
        let mut i = i;
        while i < 0 || i >= n {
            i = if i < 0 { -i } else { 2 * (n - 1) - i };
        }
        i as usize
    };
    let mut col = vec![0.0f32; frames];
    for p in 0..persons {
        let base = p * frames * FEATURE_DIM;
        for d in 0..3 * NUM_BODY_JOINTS {
            for (f, c) in col.iter_mut().enumerate() {
                *c = raw[base + f * FEATURE_DIM + d];
            }
            for f in 0..n {
                let s: f32 = (-r..=r).zip(&w).map(|(k, wk)| wk * col[mirror(f + k)]).sum();
                raw[base + f as usize * FEATURE_DIM + d] = s / wsum;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series(frames: usize, f: impl Fn(usize) -> f32) -> Vec<f32> {
        let mut raw = vec![0.0; 2 * frames * FEATURE_DIM];
        for p in 0..2 {
            for t in 0..frames {
                for d in 0..FEATURE_DIM {
                    raw[(p * frames + t) * FEATURE_DIM + d] = f(t) + d as f32 + 100.0 * p as f32;
                }
            }
        }
        raw
    }

    #[test]
    fn smoothing_keeps_constants_and_lines_and_removes_frame_jitter() {
        let n = 40;
        let pos = 3 * NUM_BODY_JOINTS;
        for (name, f, interior_only) in [
            ("constant", Box::new(|_t: usize| 2.0f32) as Box<dyn Fn(usize) -> f32>, false),
            ("line", Box::new(|t: usize| 0.1 * t as f32), true),
        ] {
            let orig = series(n, &f);
            let mut raw = orig.clone();
            smooth_positions(&mut raw, 2, n, 1.0);
            for p in 0..2 {
                for t in 0..n {
                    for d in 0..FEATURE_DIM {
                        let i = (p * n + t) * FEATURE_DIM + d;
                        let keep = d >= pos || !interior_only || (4..n - 4).contains(&t);
                        if keep {
                            assert!((raw[i] - orig[i]).abs() < 1e-4, "{name}: person {p} frame {t} dim {d}: {} -> {}", orig[i], raw[i]);
                        }
                    }
                }
            }
        }
        // ±1 cm alternating from frame to frame: σ = 1 frame leaves under 2 % of it.
        let orig = series(n, |t| if t % 2 == 0 { 0.01 } else { -0.01 });
        let mut raw = orig.clone();
        smooth_positions(&mut raw, 2, n, 1.0);
        for t in 4..n - 4 {
            let i = t * FEATURE_DIM + 5;
            assert!((raw[i] - 5.0).abs() < 2e-4, "frame {t}: {} (the jitter-free value is 5)", raw[i]);
            let v = t * FEATURE_DIM + pos + 1;
            assert_eq!(raw[v], orig[v], "velocities and rotations are not smoothed");
        }
        let before = orig.clone();
        let mut same = orig;
        smooth_positions(&mut same, 2, n, 0.0);
        assert_eq!(same, before, "σ = 0 changes nothing");
    }
}
