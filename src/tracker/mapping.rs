//! Per-clip physical mapping: runs a [`World`] over a whole clip at its frame rate and returns the
//! corrected clip with a [`MapReport`] (metrics before and after, tracking, failures, assist).

use std::time::Instant;

use glam::Quat;
use rayon::prelude::*;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::metrics::{self, ClipMetrics};
use crate::motion::{Clip, RotationTrack};
use crate::skeleton::{NUM_BODY_JOINTS, NUM_JOINTS};

use super::body::BodyModel;
use super::config::TrackerConfig;
use super::footlock::{lock_feet, FootLock};
use super::world::{AgentPose, PoseOut, Targets, World, MAX_AGENTS, POSITION_FLOATS, ROTATION_FLOATS};

/// Hand contacts of the input (hand within 5 cm of the other person) and how many stay within
/// 8 cm in the output.
pub const HAND_KEEP_M: f32 = 0.08;

/// A range of frames `[start, end)` of one person affected by a failure (tracking lost, then
/// recovered by blending back to the reference).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct FrameRange {
    /// Person index.
    pub person: usize,
    /// First affected frame.
    pub start: usize,
    /// One past the last affected frame.
    pub end: usize,
}

/// How much the root assist was used (a quality figure: less is more physical).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct AssistReport {
    /// Mean assist force magnitude over physics steps, as a fraction of body weight.
    pub mean_force_fraction: f32,
    /// Mean upward assist force, as a fraction of body weight (always below the configured cap,
    /// itself below 1).
    pub mean_up_fraction: f32,
    /// Mean assist torque, N·m.
    pub mean_torque_nm: f32,
}

/// How much foot locking edited the simulated motion (see [`crate::tracker::footlock`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct FootLockReport {
    /// Share of the output's foot joint-frames (ankles and toes) held in place.
    pub held_share: f32,
    /// Mean horizontal move of a held joint from where the simulation put it, mm.
    pub mean_shift_mm: f32,
    /// Largest such move, mm.
    pub max_shift_mm: f32,
}

/// Everything [`map_clip`] measured.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MapReport {
    /// Metrics of the input clip.
    pub before: ClipMetrics,
    /// Metrics of the corrected clip.
    pub after: ClipMetrics,
    /// Mean joint distance between corrected and input clip, mm.
    pub tracking_error_mm: f32,
    /// Share of person-frames not affected by a failure.
    pub success_rate: f32,
    /// Clip seconds simulated per wall-clock second (simulation loop only, one thread).
    pub realtime_factor: f32,
    /// Frame ranges affected by failures.
    pub failed_frames: Vec<FrameRange>,
    /// Number of failures recovered from.
    pub recoveries: usize,
    /// Root-assist use.
    pub assist: AssistReport,
    /// Float over the input's foot-contact person-frames, before and after, mm.
    pub float_contact_mm: [f32; 2],
    /// Float over the input's flight person-frames (no foot down), before and after, mm.
    pub float_flight_mm: [f32; 2],
    /// Person-frames with a foot down in the input.
    pub contact_frames: usize,
    /// Frames where the input has a hand within 5 cm of the other person.
    pub hand_contact_frames: usize,
    /// Of those, the share where the output keeps that hand gap within 8 cm (1 when none).
    pub hand_contact_kept: f32,
    /// Foot locking ([`TrackerConfig::foot_lock_speed`]): how much of the output it edited.
    pub foot_lock: FootLockReport,
    /// Physics rate used, Hz.
    pub physics_hz: f32,
    /// Wall-clock seconds of the simulation loop.
    pub wall_s: f32,
}

/// The target pose of person `p` at frame `f` (22 clip rotations + identity hands).
fn frame_pose(clip: &Clip, p: usize, f: usize) -> AgentPose {
    let mut local = [Quat::IDENTITY; NUM_JOINTS];
    for (j, q) in local.iter_mut().enumerate().take(NUM_BODY_JOINTS) {
        *q = clip.local_rotation(p, f, j);
    }
    AgentPose {
        root: clip.root(p, f),
        local,
        root_velocity: clip.velocity(p, f.saturating_sub(1).min(clip.frames() - 1), 0) * clip.fps(),
    }
}

/// Map one clip: simulate its persons (1 to [`MAX_AGENTS`]) tracking it at the clip's frame
/// rate, and return the corrected clip (built from the simulated root and local rotations, so
/// positions, velocities and rotations agree) and the report.
pub fn map_clip(model: &BodyModel, cfg: &TrackerConfig, clip: &Clip) -> Result<(Clip, MapReport)> {
    let (np, nf) = (clip.persons(), clip.frames());
    if np > MAX_AGENTS {
        return Err(Error::invalid(format!("the tracker simulates at most {MAX_AGENTS} persons, the clip has {np}")));
    }
    let fps = clip.fps();
    if !(5.0..=1000.0).contains(&fps) {
        return Err(Error::invalid(format!("map_clip needs a clip rate in [5, 1000] fps, got {fps}")));
    }
    let mut world = World::unprimed(model, cfg, np)?;
    let dt = 1.0 / fps;
    let mut root = vec![0.0f32; 3 * np];
    let mut local = vec![0.0f32; ROTATION_FLOATS * np];
    let mut pos = vec![0.0f32; POSITION_FLOATS * np];
    let mut out_local = vec![0.0f32; ROTATION_FLOATS * np];
    let mut vel = vec![0.0f32; 3 * np];
    let mut tracks: Vec<RotationTrack> = (0..np)
        .map(|_| RotationTrack { root: Vec::with_capacity(nf), local: Vec::with_capacity(nf * NUM_BODY_JOINTS) })
        .collect();
    let mut affected = vec![false; np * nf];
    let t0 = Instant::now();
    for p in 0..np {
        world.reset(p, &frame_pose(clip, p, 0))?;
    }
    for f in 0..nf {
        for p in 0..np {
            let pose = frame_pose(clip, p, f);
            root[3 * p..3 * p + 3].copy_from_slice(&pose.root.to_array());
            for j in 0..NUM_JOINTS {
                let b = p * ROTATION_FLOATS + 4 * j;
                local[b..b + 4].copy_from_slice(&pose.local[j].to_array());
            }
        }
        let mut out = PoseOut { positions: &mut pos, local: &mut out_local, root_velocity: &mut vel };
        world.step(&Targets::Rotations { root: &root, local: &local }, dt, &mut out)?;
        for (p, track) in tracks.iter_mut().enumerate() {
            let r = glam::Vec3::from_slice(&pos[p * POSITION_FLOATS..p * POSITION_FLOATS + 3]);
            track.root.push(r);
            for j in 0..NUM_BODY_JOINTS {
                let b = p * ROTATION_FLOATS + 4 * j;
                track.local.push(Quat::from_slice(&out_local[b..b + 4]));
            }
            let s = world.status(p)?;
            affected[p * nf + f] = s.failed || s.recovering;
        }
    }
    for track in &mut tracks {
        smooth_track(track, nf, cfg.clip_smoothing_frames);
    }
    let lock = FootLock { speed: cfg.foot_lock_speed, height: cfg.foot_lock_height, blend: cfg.foot_lock_blend_frames };
    let held = lock_feet(model.skeleton(), &mut tracks, fps, &lock, &affected, Some(clip));
    let wall = t0.elapsed().as_secs_f32();
    let mut out = Clip::from_rotations(model.skeleton(), fps, &tracks)?;
    out.text = clip.text.clone();

    let mut failed_frames = Vec::new();
    for p in 0..np {
        let mut f = 0;
        while f < nf {
            if affected[p * nf + f] {
                let start = f;
                while f < nf && affected[p * nf + f] {
                    f += 1;
                }
                failed_frames.push(FrameRange { person: p, start, end: f });
            } else {
                f += 1;
            }
        }
    }
    let mut assist = AssistReport::default();
    let mut recoveries = 0;
    for p in 0..np {
        let s = world.status(p)?;
        let n = s.steps.max(1) as f64;
        assist.mean_force_fraction += (s.assist_force_sum / n) as f32 / np as f32;
        assist.mean_up_fraction += (s.assist_up_sum / n) as f32 / np as f32;
        assist.mean_torque_nm += (s.assist_torque_sum / n) as f32 / np as f32;
        recoveries += s.failures as usize;
    }
    let before = metrics::compute(clip)?;
    let after = metrics::compute(&out)?;
    let tracking_error_mm = metrics::tracking_error_mm(&out, clip)?;
    let mask = metrics::contact_mask(clip)?;
    let fb = metrics::float_split_mm(clip, &mask)?;
    let fa = metrics::float_split_mm(&out, &mask)?;
    let (mut hand_frames, mut kept) = (0usize, 0usize);
    if np >= 2 {
        let gi = metrics::hand_gaps_m(clip)?;
        let go = metrics::hand_gaps_m(&out)?;
        for (a, b) in gi.iter().zip(&go) {
            if *a <= metrics::HAND_CONTACT_M {
                hand_frames += 1;
                kept += (*b <= HAND_KEEP_M) as usize;
            }
        }
    }
    let affected_n = affected.iter().filter(|&&a| a).count();
    let report = MapReport {
        before,
        after,
        tracking_error_mm,
        success_rate: 1.0 - affected_n as f32 / (np * nf) as f32,
        realtime_factor: clip.duration() / wall.max(1e-9),
        failed_frames,
        recoveries,
        assist,
        float_contact_mm: [fb.0, fa.0],
        float_flight_mm: [fb.1, fa.1],
        contact_frames: mask.iter().filter(|&&m| m).count(),
        hand_contact_frames: hand_frames,
        hand_contact_kept: if hand_frames == 0 { 1.0 } else { kept as f32 / hand_frames as f32 },
        foot_lock: FootLockReport {
            held_share: held.held as f32 / (4 * np * nf) as f32,
            mean_shift_mm: if held.held == 0 { 0.0 } else { (held.shift_sum_m / held.held as f64 * 1e3) as f32 },
            max_shift_mm: held.max_shift_m * 1e3,
        },
        physics_hz: cfg.physics_hz,
        wall_s: wall,
    };
    Ok((out, report))
}

/// Zero-phase Gaussian smoothing (standard deviation `sigma` frames) of a rotation track's root
/// positions and local rotations (sign-aligned normalized quaternion averages).
fn smooth_track(track: &mut RotationTrack, nf: usize, sigma: f32) {
    if sigma <= 0.0 || nf < 3 {
        return;
    }
    let radius = (3.0 * sigma).ceil() as usize;
    let w: Vec<f32> = (0..=radius).map(|k| (-0.5 * (k as f32 / sigma).powi(2)).exp()).collect();
    let root = track.root.clone();
    let local = track.local.clone();
    for f in 0..nf {
        let lo = f.saturating_sub(radius);
        let hi = (f + radius).min(nf - 1);
        let mut acc = glam::Vec3::ZERO;
        let mut ws = 0.0;
        for g in lo..=hi {
            let wg = w[g.abs_diff(f)];
            acc += root[g] * wg;
            ws += wg;
        }
        track.root[f] = acc / ws;
        for j in 0..NUM_BODY_JOINTS {
            let c = local[f * NUM_BODY_JOINTS + j];
            let mut q = glam::Vec4::ZERO;
            for g in lo..=hi {
                let x = local[g * NUM_BODY_JOINTS + j];
                let x = if x.dot(c) < 0.0 { -x } else { x };
                q += glam::Vec4::from(x) * w[g.abs_diff(f)];
            }
            let q = Quat::from_vec4(q);
            track.local[f * NUM_BODY_JOINTS + j] = if q.length_squared() > 1e-12 { q.normalize() } else { c };
        }
    }
}

/// Map many clips in parallel (one clip per rayon task; each clip itself runs on one thread).
pub fn map_clips(model: &BodyModel, cfg: &TrackerConfig, clips: &[Clip]) -> Vec<Result<(Clip, MapReport)>> {
    clips.par_iter().map(|c| map_clip(model, cfg, c)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Development probe: map every CMU pair and print the report and diagnostics (`--
    /// --ignored --nocapture`; `PI_CFG=field=value,...` changes the config, `PI_ONLY=08` maps one
    /// take).
    #[test]
    #[ignore]
    fn probe_cmu_pairs() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/cmu/");
        let pairs = [("20", "21", "02"), ("20", "21", "08"), ("20", "21", "11"), ("22", "23", "04"), ("22", "23", "08"), ("22", "23", "12"), ("22", "23", "16"), ("22", "23", "25")];
        // PI_CFG="field=value,field=value" changes TrackerConfig fields by name.
        let cfg = match std::env::var("PI_CFG") {
            Ok(v) => TrackerConfig::default().with_overrides(v.split(',').map(|kv| kv.split_once('=').expect("PI_CFG: field=value"))).unwrap(),
            Err(_) => TrackerConfig::default(),
        };
        let model = BodyModel::standard(&cfg).unwrap();
        let only = std::env::var("PI_ONLY").ok();
        for (a, b, t) in pairs {
            if let Some(o) = &only { if o != t { continue; } }
            let files = [format!("{dir}{a}_{t}.bvh"), format!("{dir}{b}_{t}.bvh")];
            let clip = crate::io::load_bvh_clip(&files, &crate::io::ImportOptions::default()).unwrap();
            let (o, r) = map_clip(&model, &cfg, &clip).unwrap();
            let (mut er, mut el, mut ey) = (0.0f64, 0.0f64, 0.0f64);
            for p in 0..2 { for f in 0..clip.frames() {
                let d = o.root(p, f) - clip.root(p, f);
                er += d.length() as f64; ey += d.y as f64;
                for j in 0..22 { el += ((o.position(p, f, j) - o.root(p, f)) - (clip.position(p, f, j) - clip.root(p, f))).length() as f64 / 22.0; }
            }}
            let n = (2 * clip.frames()) as f64;
            let mut ang = [0.0f64; 22];
            for p in 0..2 { for f in 0..clip.frames() { for j in 0..22 {
                ang[j] += o.local_rotation(p, f, j).angle_between(clip.local_rotation(p, f, j)).to_degrees() as f64 / n;
            }}}
            for (name, c) in [("in", &clip), ("out", &o)] {
                let (mut sa, mut sv, mut mx) = (0.0f64, 0.0f64, 0.0f32);
                let nf = c.frames();
                let mut acc = vec![0.0f32; nf];
                for p in 0..2 { for t in 2..nf {
                    let mut a = (c.root(p, t) - 2.0 * c.root(p, t - 1) + c.root(p, t - 2)) * 900.0; a.y = a.y.max(0.0); acc[t] = a.length(); mx = mx.max(acc[t]);
                }}
                for p in 0..2 { for t in 2..nf {
                    let h = |j: usize| { let d = c.position(p, t, j) - c.position(p, t - 1, j); (d.x * d.x + d.z * d.z).sqrt() };
                    let v = (h(7).min(h(10))).min(h(8).min(h(11)));
                    sa += (acc[t] / mx) as f64; sv += v as f64;
                }}
                eprintln!("  pfc parts {name}: mean acc/max {:.3} max {:.1} mean min-foot {:.4}", sa / (2 * nf) as f64, mx, sv / (2 * nf) as f64);
            }
            {
                let sk = model.skeleton();
                let (mut d, mut n0, mut mlow, mut clow) = (0.0f64, 0usize, 0.0f64, 0.0f64);
                for p in 0..o.persons() { for f in 0..o.frames() {
                    let mut local = [Quat::IDENTITY; NUM_JOINTS];
                    for j in 0..NUM_BODY_JOINTS { local[j] = o.local_rotation(p, f, j); }
                    let mut pos = [glam::Vec3::ZERO; NUM_JOINTS];
                    let mut g = [Quat::IDENTITY; NUM_JOINTS];
                    crate::motion::kinematics::forward(sk, o.root(p, f), &local, &mut pos, Some(&mut g));
                    let m = crate::metrics::body::lowest_surface(&crate::metrics::body::body_spheres(&pos));
                    let c = model.lowest_point(&pos, &g);
                    d += (m - c) as f64; mlow += m as f64; clow += c as f64; n0 += 1;
                }}
                eprintln!("  output: metric lowest {:.1} mm, collider lowest {:.1} mm, diff {:.1} mm", mlow / n0 as f64 * 1e3, clow / n0 as f64 * 1e3, d / n0 as f64 * 1e3);
            }
            eprintln!("  angle err deg: {}", ang.iter().map(|a| format!("{a:.1}")).collect::<Vec<_>>().join(" "));
            eprintln!("  root err {:.1} mm (dy {:.1}), local err {:.1} mm", er / n * 1e3, ey / n * 1e3, el / n * 1e3);
            let (x, y) = (&r.before, &r.after);
            eprintln!(
                "{a}/{b}_{t}: pen {:.1}->{:.1} flt {:.1}->{:.1} fc {:.1}->{:.1} ff {:.1}->{:.1} skate {:.2}->{:.2} pfc {:.2}->{:.2} inter {:.1}->{:.1} jerk {:.1}->{:.1} track {:.1} succ {:.3} rt {:.0} hand {}/{:.2} assist {:.2}/{:.2}",
                x.penetration_mm, y.penetration_mm, x.float_mm, y.float_mm, r.float_contact_mm[0], r.float_contact_mm[1], r.float_flight_mm[0], r.float_flight_mm[1],
                x.skate_cm_s, y.skate_cm_s, x.pfc, y.pfc, x.interpenetration_cm3.unwrap_or(0.0), y.interpenetration_cm3.unwrap_or(0.0), x.jerk, y.jerk,
                r.tracking_error_mm, r.success_rate, r.realtime_factor, r.hand_contact_frames, r.hand_contact_kept, r.assist.mean_force_fraction, r.assist.mean_up_fraction
            );
            eprintln!("  foot lock: {:?}", r.foot_lock);
        }
    }
}
