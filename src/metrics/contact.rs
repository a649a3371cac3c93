//! Contact analysis on the sphere body: foot-contact masks of a reference clip, Float split into
//! contact and flight frames, and hand-to-other-person gaps (the tracker's contact keeping).

use super::body::{FOOT_SPHERES, HAND_SPHERES};
use super::series::Bodies;
use crate::error::{Error, Result};
use crate::motion::Clip;

/// A foot sphere counts as "down" when its lowest point is below this height, metres.
pub const FOOT_DOWN_HEIGHT_M: f32 = 0.03;
/// ... and its centre moves slower than this, metres per second.
pub const FOOT_DOWN_SPEED_M_S: f32 = 0.5;
/// A hand is "in contact" with another person when its sphere surface is within this distance
/// of any of the other person's spheres, metres.
pub const HAND_CONTACT_M: f32 = 0.05;

/// Per person-frame foot contact of a (reference) clip, person-major (`person * frames +
/// frame`): true where some foot sphere (ankle, heel, mid-foot or toe) has its lowest point
/// within [`FOOT_DOWN_HEIGHT_M`] of the ground (or below it) and moves slower than
/// [`FOOT_DOWN_SPEED_M_S`] (central differences at the clip's fps).
pub fn contact_mask(clip: &Clip) -> Result<Vec<bool>> {
    let b = Bodies::of_clip(clip)?;
    let (np, nf) = (clip.persons(), clip.frames());
    let fps = clip.fps();
    let mut mask = vec![false; np * nf];
    for p in 0..np {
        for f in 0..nf {
            let (f0, f1) = (f.saturating_sub(1), (f + 1).min(nf - 1));
            let dt = (f1 - f0) as f32 / fps;
            let (s0, s, s1) = (b.spheres(p, f0), b.spheres(p, f), b.spheres(p, f1));
            mask[p * nf + f] = FOOT_SPHERES.iter().any(|&i| {
                let speed = if dt > 0.0 { (s1[i].center - s0[i].center).length() / dt } else { 0.0 };
                s[i].bottom() < FOOT_DOWN_HEIGHT_M && speed < FOOT_DOWN_SPEED_M_S
            });
        }
    }
    Ok(mask)
}

/// Float (mm, as in [`super::ClipMetrics::float_mm`]) averaged separately over contact and
/// flight person-frames: returns `(contact, flight)`.
///
/// `contact_mask` is per person-frame (length `persons × frames`, person-major, as
/// [`contact_mask`] returns for the reference clip) or per frame (length `frames`, shared by all
/// persons). A class with no frames averages to 0.
pub fn float_split_mm(clip: &Clip, contact_mask: &[bool]) -> Result<(f32, f32)> {
    let (np, nf) = (clip.persons(), clip.frames());
    if contact_mask.len() != np * nf && contact_mask.len() != nf {
        return Err(Error::invalid(format!(
            "contact mask has {} entries; expected persons × frames = {} or frames = {}",
            contact_mask.len(),
            np * nf,
            nf
        )));
    }
    let b = Bodies::of_clip(clip)?;
    let (mut sc, mut nc, mut sf, mut nfl) = (0.0f64, 0usize, 0.0f64, 0usize);
    for p in 0..np {
        for f in 0..nf {
            let m = if contact_mask.len() == nf { contact_mask[f] } else { contact_mask[p * nf + f] };
            let h = super::body::lowest_surface(b.spheres(p, f)).max(0.0) as f64 * 1000.0;
            if m {
                sc += h;
                nc += 1;
            } else {
                sf += h;
                nfl += 1;
            }
        }
    }
    let avg = |s: f64, n: usize| if n == 0 { 0.0 } else { (s / n as f64) as f32 };
    Ok((avg(sc, nc), avg(sf, nfl)))
}

/// Per frame, the smallest surface-to-surface distance between a hand sphere of one person and
/// any sphere of another person, metres (negative when they overlap). Needs ≥ 2 persons.
pub fn hand_gaps_m(clip: &Clip) -> Result<Vec<f32>> {
    if clip.persons() < 2 {
        return Err(Error::invalid(format!(
            "hand contact needs at least 2 persons, the clip has {}",
            clip.persons()
        )));
    }
    let b = Bodies::of_clip(clip)?;
    let np = clip.persons();
    Ok((0..clip.frames())
        .map(|f| {
            let mut best = f32::INFINITY;
            for p in 0..np {
                for q in (0..np).filter(|&q| q != p) {
                    let other = b.spheres(q, f);
                    for &h in &HAND_SPHERES {
                        let hs = b.spheres(p, f)[h];
                        for s in other {
                            best = best.min(hs.gap(s));
                        }
                    }
                }
            }
            best
        })
        .collect())
}

/// Per frame, whether some person's hand is within [`HAND_CONTACT_M`] of another person
/// (surface to surface on the sphere body). Needs ≥ 2 persons.
pub fn hand_contact_mask(clip: &Clip) -> Result<Vec<bool>> {
    Ok(hand_gaps_m(clip)?.into_iter().map(|g| g <= HAND_CONTACT_M).collect())
}
