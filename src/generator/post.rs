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
/// default bundle, 4 prompts, 10 s two-person clips, physics on; raw pos-vs-rot MPJPE of the
/// model output 55 mm): from positions / from rotations — distance of the clip's joints from the
/// predicted positions 40 / 55 mm, foot contact before physics 37 / 42 mm, and after physics
/// float 14.7 / 21.6 mm, skate 0.06 / 0.25 cm/s, penetration 0.14 / 0.20 mm, tracking error
/// 106 / 105 mm, success 100 % both; rotations give slightly lower jerk (2187 vs 2324 m/s³) and
/// pre-physics skate (18 vs 32 cm/s). Positions are the default: closer to what the model
/// predicted and better after the physical mapping. Either way the returned clip is consistent
/// (positions = FK of rotations, ~1e-4 mm).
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
