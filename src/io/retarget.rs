//! Retargeting: parsed BVH files (the persons of one clip, one world frame) onto the standard
//! skeleton — joint map, unit scale, converter T-pose removal, proportion-aware root scaling,
//! IK → FK on the standard skeleton, resampling and floor calibration from the feet.
//!
//! The steps, per file: pick the joint map (given, or detected from the joint names); take the
//! frame rate from [`ImportOptions::fps_override`] or the header; drop frame 0 if it is a
//! converter T-pose (detected: a jump from frame 0 to 1 far larger than the clip's ordinary
//! frame-to-frame motion); FK the source skeleton and read the mapped points in metres.
//! Then for the clip: one common scale `s` for all persons (the mean over persons of standard
//! leg length / source leg length) multiplies every source position, so the root trajectory
//! matches the standard legs (no skating from the proportion change) while the persons keep
//! their relative placement; [`Clip::from_positions`] solves IK → FK on the standard skeleton
//! (standard bone lengths); each person is shifted vertically by the median gap between its
//! source and retargeted feet heights; [`ops::resample`] brings every person to the target
//! rate; persons must then agree in length (≤ 1 frame apart: truncated to the shorter); last,
//! one common vertical offset puts the feet on the floor: the [`FLOOR_PERCENTILE`] of the
//! per-frame lowest foot joint (ankles and toes, all persons pooled) lands at
//! [`REST_FOOT_JOINT_HEIGHT`].

use glam::{Quat, Vec3};
use serde::Serialize;

use super::bvh::Bvh;
use super::joint_map::{detect_joint_map, JointMap, ResolvedMap};
use crate::error::{Error, Result};
use crate::motion::{ops, Clip, RotationTrack};
use crate::skeleton::{joint, Skeleton, FOOT_JOINTS, REST_FOOT_JOINT_HEIGHT};

/// Fraction of frames whose lowest foot joint may lie below the calibrated rest height.
pub const FLOOR_PERCENTILE: f32 = 0.05;

/// How a BVH import proceeds. `Default`: header frame rate, resample to 30 fps, detect the
/// joint map, calibrate the floor.
#[derive(Clone, Debug, PartialEq)]
pub struct ImportOptions {
    /// Frame rate of the source files, overriding their `Frame Time` (needed where a header is
    /// wrong, e.g. CMU 18_01 says 30 fps for a 120 fps capture).
    pub fps_override: Option<f32>,
    /// Rate of the resulting clip (`None`: keep the source rate). Default `Some(30.0)`.
    pub target_fps: Option<f32>,
    /// Joint map to use for every file (`None`: detect one per file from its joint names).
    pub joint_map: Option<JointMap>,
    /// Shift the clip vertically so the feet stand on y = 0 (default `true`).
    pub calibrate_floor: bool,
}

impl Default for ImportOptions {
    fn default() -> Self {
        ImportOptions { fps_override: None, target_fps: Some(30.0), joint_map: None, calibrate_floor: true }
    }
}

/// What the import did with one file.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FileReport {
    /// Source name.
    pub source: String,
    /// Joint map used.
    pub joint_map: String,
    /// Frame rate used for the source (override or header), fps.
    pub source_fps: f32,
    /// Frames in the file.
    pub source_frames: usize,
    /// Whether frame 0 was dropped as a converter T-pose.
    pub dropped_tpose: bool,
    /// Standard leg length / this file's leg length (after unit scale).
    pub leg_ratio: f32,
    /// Vertical shift (m) that made the retargeted feet follow the source feet.
    pub feet_bias_m: f32,
}

/// What an import did, for logs and the `info` command.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ImportReport {
    /// One entry per file (= per person).
    pub files: Vec<FileReport>,
    /// Common factor applied to all source positions (mean of the leg ratios).
    pub position_scale: f32,
    /// Common vertical floor offset applied to all persons, metres (0 when not calibrated).
    pub floor_offset_m: f32,
    /// Frames dropped from the end of longer persons so that all have the same length.
    pub truncated_frames: usize,
}

/// Per-file intermediate: mapped positions in metres, frames × n joints.
struct Source {
    report: FileReport,
    n_joints: usize,
    positions: Vec<Vec3>,
}

fn check_fps(fps: f32, what: &str) -> Result<f32> {
    if fps.is_finite() && fps > 0.0 && fps <= 1000.0 {
        Ok(fps)
    } else {
        Err(Error::invalid(format!("{what} must be in (0, 1000] fps, got {fps}")))
    }
}

/// True when frame 0 of `bvh` is a pose the converter added: the jump from frame 0 to 1
/// (largest root-relative joint displacement) exceeds 20 % of the skeleton's size and ten
/// times the median frame-to-frame displacement of the following frames.
pub fn has_leading_tpose(bvh: &Bvh) -> bool {
    let n = bvh.frames();
    if n < 3 {
        return false;
    }
    let size = bvh.rest_positions().iter().map(|p| p.length()).fold(0.0f32, f32::max);
    let rel = |f: usize| -> Vec<Vec3> {
        let mut p = vec![Vec3::ZERO; bvh.len()];
        let mut q = vec![Quat::IDENTITY; bvh.len()];
        bvh.forward(f, &mut p, &mut q);
        let r = p[0];
        p.iter().map(|x| *x - r).collect()
    };
    let dist = |a: &[Vec3], b: &[Vec3]| a.iter().zip(b).map(|(x, y)| (*x - *y).length()).fold(0.0f32, f32::max);
    let last = n.min(65);
    let frames: Vec<Vec<Vec3>> = (0..last).map(rel).collect();
    let d01 = dist(&frames[0], &frames[1]);
    let mut rest: Vec<f32> = (1..last - 1).map(|f| dist(&frames[f], &frames[f + 1])).collect();
    rest.sort_by(f32::total_cmp);
    let median = rest[rest.len() / 2];
    d01 > 0.2 * size && d01 > 10.0 * median
}

/// A header rate within 0.01 % of a whole number is that number (`Frame Time: .0083333` is
/// 120 fps, not 120.0005).
fn snap_fps(fps: f64) -> f32 {
    let r = fps.round();
    if r > 0.0 && ((fps - r) / r).abs() < 1e-4 {
        r as f32
    } else {
        fps as f32
    }
}

fn leg_length(map: &ResolvedMap, rest: &[Vec3]) -> f32 {
    let mut pts = vec![Vec3::ZERO; map.n_joints()];
    map.map_positions(rest, &mut pts);
    let side = |hip: usize, knee: usize, ankle: usize| (pts[knee] - pts[hip]).length() + (pts[ankle] - pts[knee]).length();
    0.5 * (side(joint::LEFT_HIP, joint::LEFT_KNEE, joint::LEFT_ANKLE)
        + side(joint::RIGHT_HIP, joint::RIGHT_KNEE, joint::RIGHT_ANKLE))
}

fn prepare(bvh: &Bvh, opts: &ImportOptions, sk: &Skeleton) -> Result<Source> {
    let name = &bvh.source_name;
    let map = match &opts.joint_map {
        Some(m) => m.clone(),
        None => detect_joint_map(bvh)?,
    };
    let resolved = map.resolve(bvh)?;
    let fps = match opts.fps_override {
        Some(f) => check_fps(f, "fps_override")?,
        None => check_fps(snap_fps(bvh.header_fps()), &format!("the frame rate in {name}'s header"))?,
    };
    if bvh.frames() == 0 {
        return Err(Error::invalid(format!("{name} has no frames")));
    }
    let dropped = has_leading_tpose(bvh);
    let first = usize::from(dropped);
    let n = resolved.n_joints();
    let frames = bvh.frames() - first;
    let mut positions = vec![Vec3::ZERO; frames * n];
    let mut p = vec![Vec3::ZERO; bvh.len()];
    let mut q = vec![Quat::IDENTITY; bvh.len()];
    for (k, f) in (first..bvh.frames()).enumerate() {
        bvh.forward(f, &mut p, &mut q);
        resolved.map_positions(&p, &mut positions[k * n..(k + 1) * n]);
    }
    if let Some(i) = positions.iter().position(|v| !v.is_finite()) {
        return Err(Error::NonFinite(format!(
            "{name}: joint positions overflow in frame {} (offsets or positions too large)",
            i / n + first
        )));
    }
    let src_leg = leg_length(&resolved, &bvh.rest_positions());
    if !(src_leg.is_finite() && src_leg > 1e-4) {
        return Err(Error::invalid(format!(
            "{name}: the mapped legs have no length ({src_leg} m); check the joint map and the scale"
        )));
    }
    let std_leg = sk.bone_length(joint::LEFT_KNEE) + sk.bone_length(joint::LEFT_ANKLE);
    Ok(Source {
        report: FileReport {
            source: name.clone(),
            joint_map: map.name.clone(),
            source_fps: fps,
            source_frames: bvh.frames(),
            dropped_tpose: dropped,
            leg_ratio: std_leg / src_leg,
            feet_bias_m: 0.0,
        },
        n_joints: n,
        positions,
    })
}

fn lowest_foot(p: &[Vec3], feet: &[usize]) -> f32 {
    feet.iter().map(|&j| p[j].y).fold(f32::INFINITY, f32::min)
}

fn median(mut v: Vec<f32>) -> f32 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f32::total_cmp);
    v[v.len() / 2]
}

/// Shift each person `p` vertically by `dy[p]` (positions, velocities unchanged).
fn shift_persons(sk: &Skeleton, clip: &Clip, dy: &[f32]) -> Result<Clip> {
    let tracks: Vec<RotationTrack> = (0..clip.persons())
        .map(|p| {
            let mut t = clip.rotation_track(p);
            for r in &mut t.root {
                r.y += dy[p];
            }
            t
        })
        .collect();
    let mut c = Clip::from_rotations(sk, clip.fps(), &tracks)?;
    c.text = clip.text.clone();
    Ok(c)
}

/// Retarget parsed files (the persons of one clip, in one world frame) onto the standard
/// skeleton; see the module documentation for the steps.
pub fn retarget(files: &[Bvh], opts: &ImportOptions) -> Result<Clip> {
    retarget_with_report(files, opts).map(|(c, _)| c)
}

/// [`retarget`], also returning what was done (maps, T-poses, scales, floor offset).
pub fn retarget_with_report(files: &[Bvh], opts: &ImportOptions) -> Result<(Clip, ImportReport)> {
    if files.is_empty() {
        return Err(Error::invalid("no BVH files given"));
    }
    if files.len() > crate::motion::MAX_PERSONS {
        return Err(Error::invalid(format!(
            "{} files given; a clip holds at most {} persons",
            files.len(),
            crate::motion::MAX_PERSONS
        )));
    }
    if let Some(t) = opts.target_fps {
        check_fps(t, "target_fps")?;
    }
    let sk = Skeleton::standard();
    let mut sources = files.iter().map(|b| prepare(b, opts, &sk)).collect::<Result<Vec<_>>>()?;
    let scale = sources.iter().map(|s| s.report.leg_ratio).sum::<f32>() / sources.len() as f32;

    let mut persons = Vec::with_capacity(sources.len());
    for s in &mut sources {
        for v in &mut s.positions {
            *v *= scale;
        }
        let c = Clip::from_positions(&sk, s.report.source_fps, s.n_joints, std::slice::from_ref(&s.positions))?;
        // Source feet: the points the map gives for the ankles and toes.
        let n = s.n_joints;
        let gaps: Vec<f32> = (0..c.frames())
            .map(|f| {
                let src = lowest_foot(&s.positions[f * n..(f + 1) * n], &FOOT_JOINTS);
                let dst = lowest_foot(&c.positions(0, f), &FOOT_JOINTS);
                src - dst
            })
            .collect();
        s.report.feet_bias_m = median(gaps);
        let c = match opts.target_fps {
            Some(t) if (t - c.fps()).abs() > 1e-4 => ops::resample(&sk, &c, t)?,
            // Already at the target rate (up to the header's rounding): keep the frames.
            Some(t) if t != c.fps() => Clip::from_raw(t, c.persons(), c.frames(), c.data().to_vec())?,
            _ => c,
        };
        persons.push(c);
    }

    let fps0 = persons[0].fps();
    if let Some((i, c)) = persons.iter().enumerate().find(|(_, c)| (c.fps() - fps0).abs() > 1e-3) {
        return Err(Error::invalid(format!(
            "{} runs at {} fps but {} at {fps0} fps; set a target_fps to resample them",
            sources[i].report.source,
            c.fps(),
            sources[0].report.source
        )));
    }
    let min_frames = persons.iter().map(Clip::frames).min().unwrap_or(0);
    let max_frames = persons.iter().map(Clip::frames).max().unwrap_or(0);
    if max_frames > min_frames + 1 {
        let lens: Vec<String> = persons
            .iter()
            .zip(&sources)
            .map(|(c, s)| format!("{} has {} frames ({:.3} s)", s.report.source, c.frames(), c.duration()))
            .collect();
        return Err(Error::invalid(format!(
            "the persons of one clip must have the same duration: {}",
            lens.join(", ")
        )));
    }
    if max_frames > min_frames {
        for c in &mut persons {
            if c.frames() > min_frames {
                *c = c.slice_frames(0, min_frames)?;
            }
        }
    }
    let clip = Clip::stack(&persons)?;

    let bias: Vec<f32> = sources.iter().map(|s| s.report.feet_bias_m).collect();
    let floor = if opts.calibrate_floor {
        let mut lows = Vec::with_capacity(clip.persons() * clip.frames());
        for (p, b) in bias.iter().enumerate() {
            for f in 0..clip.frames() {
                lows.push(lowest_foot(&clip.positions(p, f), &FOOT_JOINTS) + b);
            }
        }
        lows.sort_by(f32::total_cmp);
        let k = ((lows.len() as f32 * FLOOR_PERCENTILE) as usize).min(lows.len() - 1);
        REST_FOOT_JOINT_HEIGHT - lows[k]
    } else {
        0.0
    };
    let dy: Vec<f32> = bias.iter().map(|b| b + floor).collect();
    let clip = shift_persons(&sk, &clip, &dy)?;
    let report = ImportReport {
        files: sources.into_iter().map(|s| s.report).collect(),
        position_scale: scale,
        floor_offset_m: floor,
        truncated_frames: max_frames - min_frames,
    };
    Ok((clip, report))
}
