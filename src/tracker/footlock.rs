//! Foot locking for per-clip mapping: where the target plants a foot and the simulated foot is
//! on the ground, hold the output's ankle and toe at one place and re-solve the leg by two-bone
//! IK, so the solver's residual foot slide (soft contacts, a swing foot landing a little late
//! and skidding) does not reach the output.
//!
//! A joint (ankle or toe) is held on a frame when the *reference* (the target clip) moves it
//! horizontally slower than `speed` — the reference decides when a foot is planted — and the
//! output's metric foot spheres of that joint (ankle + heel, or mid-foot + toe; the 45-sphere
//! body of [`crate::metrics`]) have their lowest point within `height` of the ground — the
//! simulation decides whether it is down. A run of at least [`MIN_RUN_FRAMES`] such frames is
//! held at the output's mean horizontal position over the run, blending in and out over `blend`
//! frames on each side. Heights are not changed: the hip stays where it is, the knee bends in
//! its own plane, the foot keeps its world orientation (a held toe turns it about the ankle),
//! and the ankle target is raised or lowered so the foot's lowest point stays at the height the
//! simulation gave it (re-tilting the shin moves the heel sphere).

use glam::{Quat, Vec3};

use crate::metrics::body::{body_spheres_into, Sphere, FOOT_SPHERES, NUM_SPHERES};
use crate::motion::kinematics::forward;
use crate::motion::{Clip, RotationTrack};
use crate::skeleton::{joint, Skeleton, NUM_BODY_JOINTS, NUM_JOINTS};

/// Shortest run of planted frames that is held (shorter ones are passing touches).
pub const MIN_RUN_FRAMES: usize = 3;

/// Foot-lock settings (from [`super::TrackerConfig`]).
#[derive(Clone, Copy, Debug)]
pub struct FootLock {
    /// Horizontal speed of the reference's joint below which it counts as planted, m/s
    /// (0 = off).
    pub speed: f32,
    /// Height of the foot spheres' lowest point below which the joint counts as low, metres.
    pub height: f32,
    /// Frames of blending in and out around a held run.
    pub blend: f32,
}

/// What [`lock_feet`] did: joint-frames (ankle or toe, one frame) held, and how far the holds
/// moved those joints horizontally from where the simulation put them.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FootLockStats {
    /// Joint-frames held (with any weight).
    pub held: usize,
    /// Sum of the horizontal moves, metres.
    pub shift_sum_m: f64,
    /// Largest horizontal move, metres.
    pub max_shift_m: f32,
}

/// One side's chain and the metric spheres that decide whether its ankle / toe is down.
struct Side {
    hip: usize,
    knee: usize,
    ankle: usize,
    toe: usize,
    ankle_spheres: [usize; 2],
    toe_spheres: [usize; 2],
}

const SIDES: [Side; 2] = [
    Side {
        hip: joint::LEFT_HIP,
        knee: joint::LEFT_KNEE,
        ankle: joint::LEFT_ANKLE,
        toe: joint::LEFT_FOOT,
        ankle_spheres: [FOOT_SPHERES[0], FOOT_SPHERES[1]],
        toe_spheres: [FOOT_SPHERES[2], FOOT_SPHERES[3]],
    },
    Side {
        hip: joint::RIGHT_HIP,
        knee: joint::RIGHT_KNEE,
        ankle: joint::RIGHT_ANKLE,
        toe: joint::RIGHT_FOOT,
        ankle_spheres: [FOOT_SPHERES[4], FOOT_SPHERES[5]],
        toe_spheres: [FOOT_SPHERES[6], FOOT_SPHERES[7]],
    },
];

/// Per-frame hold weight (0..1) and horizontal anchor of one joint.
fn hold_weights(pos: &[Vec3], reference: Option<&[Vec3]>, low: &[bool], fps: f32, lock: &FootLock, w: &mut [f32], anchor: &mut [Vec3]) {
    let nf = pos.len();
    w.fill(0.0);
    let speed = |p: &[Vec3], f: usize| {
        let (a, b) = (f.saturating_sub(1), (f + 1).min(nf - 1));
        let dt = (b - a) as f32 / fps;
        let d = p[b] - p[a];
        if dt > 0.0 { (d.x * d.x + d.z * d.z).sqrt() / dt } else { 0.0 }
    };
    let timing = reference.unwrap_or(pos);
    let planted: Vec<bool> = (0..nf).map(|f| low[f] && speed(timing, f) < lock.speed).collect();
    let blend = lock.blend.max(0.0);
    let reach = blend.ceil() as usize;
    let mut f = 0;
    while f < nf {
        if !planted[f] {
            f += 1;
            continue;
        }
        let start = f;
        while f < nf && planted[f] {
            f += 1;
        }
        let end = f;
        if end - start < MIN_RUN_FRAMES {
            continue;
        }
        let mean = pos[start..end].iter().fold(Vec3::ZERO, |a, p| a + *p) / (end - start) as f32;
        let lo = start.saturating_sub(reach);
        let hi = (end + reach).min(nf);
        for g in lo..hi {
            let dist = if g < start { start - g } else if g >= end { g + 1 - end } else { 0 };
            let wg = if dist == 0 { 1.0 } else { (1.0 - dist as f32 / (blend + 1.0)).max(0.0) };
            if wg > w[g] {
                w[g] = wg;
                anchor[g] = mean;
            }
        }
    }
}

/// Lowest point of one side's foot spheres (ankle, heel, mid-foot, toe) for joint positions
/// `pos`, metres above the ground; `spheres` is scratch space.
fn side_lowest(pos: &[Vec3; NUM_JOINTS], side: &Side, spheres: &mut [Sphere; NUM_SPHERES]) -> f32 {
    body_spheres_into(pos, spheres);
    side.ankle_spheres.iter().chain(&side.toe_spheres).map(|&i| spheres[i].bottom()).fold(f32::INFINITY, f32::min)
}

/// Rotation taking direction `a` to direction `b` (both non-zero), shortest arc.
fn arc(a: Vec3, b: Vec3) -> Quat {
    match (a.try_normalize(), b.try_normalize()) {
        (Some(a), Some(b)) => Quat::from_rotation_arc(a, b),
        _ => Quat::IDENTITY,
    }
}

/// Two-bone IK: new global rotations of hip and knee putting the ankle at `target`, keeping the
/// knee in the leg's current bending plane (Holden's formulation, world-space rotations).
fn two_bone(h: Vec3, k: Vec3, a: Vec3, target: Vec3, g_hip: Quat, g_knee: Quat) -> (Quat, Quat) {
    let (lab, lcb) = ((k - h).length(), (a - k).length());
    if lab < 1e-6 || lcb < 1e-6 {
        return (g_hip, g_knee);
    }
    let eps = 1e-4;
    let lat = (target - h).length().clamp((lab - lcb).abs() + eps, lab + lcb - eps);
    let ang = |u: Vec3, v: Vec3| u.normalize_or_zero().dot(v.normalize_or_zero()).clamp(-1.0, 1.0).acos();
    let ac_ab_0 = ang(a - h, k - h);
    let ba_bc_0 = ang(h - k, a - k);
    let ac_at_0 = ang(a - h, target - h);
    let ac_ab_1 = ((lcb * lcb - lab * lab - lat * lat) / (-2.0 * lab * lat)).clamp(-1.0, 1.0).acos();
    let ba_bc_1 = ((lat * lat - lab * lab - lcb * lcb) / (-2.0 * lab * lcb)).clamp(-1.0, 1.0).acos();
    let axis0 = (a - h).cross(k - h).try_normalize().unwrap_or_else(|| (g_knee * Vec3::X).normalize());
    let r0 = Quat::from_axis_angle(axis0, ac_ab_1 - ac_ab_0);
    let r1 = Quat::from_axis_angle(axis0, ba_bc_1 - ba_bc_0);
    let r2 = match (a - h).cross(target - h).try_normalize() {
        Some(axis1) => Quat::from_axis_angle(axis1, ac_at_0),
        None => Quat::IDENTITY,
    };
    ((r2 * r0 * g_hip).normalize(), (r2 * r0 * r1 * g_knee).normalize())
}

/// Hold planted feet of every track in place (see the module docs). `tracks` are the output
/// rotation tracks (root + 22 local rotations per frame) at `fps`; `reference` is the target
/// clip they track (same persons and frames; `None`, or a clip of another shape, times the
/// plants by the output's own joint speeds); frames marked in `skip` (person-major, e.g.
/// failure frames) are left alone. Returns how many joint-frames were held and how far.
pub fn lock_feet(
    sk: &Skeleton,
    tracks: &mut [RotationTrack],
    fps: f32,
    lock: &FootLock,
    skip: &[bool],
    reference: Option<&Clip>,
) -> FootLockStats {
    let mut stats = FootLockStats::default();
    if lock.speed.is_nan() || lock.speed <= 0.0 {
        return stats;
    }
    for (p, track) in tracks.iter_mut().enumerate() {
        let nf = track.root.len();
        if nf < MIN_RUN_FRAMES {
            continue;
        }
        let mut pos = vec![[Vec3::ZERO; NUM_JOINTS]; nf];
        let mut spheres = [Sphere::default(); NUM_SPHERES];
        let mut low = vec![[false; 4]; nf];
        for f in 0..nf {
            forward(sk, track.root[f], &track.local[f * NUM_BODY_JOINTS..(f + 1) * NUM_BODY_JOINTS], &mut pos[f], None);
            body_spheres_into(&pos[f], &mut spheres);
            for (s, side) in SIDES.iter().enumerate() {
                let is_low = |ids: [usize; 2]| ids.iter().any(|&i| spheres[i].bottom() < lock.height);
                low[f][2 * s] = is_low(side.ankle_spheres);
                low[f][2 * s + 1] = is_low(side.toe_spheres);
            }
        }
        let mut w = vec![[0.0f32; 4]; nf];
        let mut anchor = vec![[Vec3::ZERO; 4]; nf];
        let (mut jp, mut jl, mut jw, mut ja) = (vec![Vec3::ZERO; nf], vec![false; nf], vec![0.0; nf], vec![Vec3::ZERO; nf]);
        let mut jr = vec![Vec3::ZERO; nf];
        let reference = reference.filter(|c| c.frames() == nf && p < c.persons());
        for (s, side) in SIDES.iter().enumerate() {
            for (k, j) in [side.ankle, side.toe].into_iter().enumerate() {
                let c = 2 * s + k;
                for f in 0..nf {
                    jp[f] = pos[f][j];
                    jl[f] = low[f][c];
                    if let Some(r) = reference {
                        jr[f] = r.position(p, f, j);
                    }
                }
                hold_weights(&jp, reference.map(|_| &jr[..]), &jl, fps, lock, &mut jw, &mut ja);
                for f in 0..nf {
                    w[f][c] = jw[f];
                    anchor[f][c] = ja[f];
                }
            }
        }
        let mut global = [Quat::IDENTITY; NUM_JOINTS];
        let mut fpos = [Vec3::ZERO; NUM_JOINTS];
        for f in 0..nf {
            if skip.get(p * nf + f).copied().unwrap_or(false) || w[f].iter().all(|&x| x <= 0.0) {
                continue;
            }
            let local = &mut track.local[f * NUM_BODY_JOINTS..(f + 1) * NUM_BODY_JOINTS];
            forward(sk, track.root[f], local, &mut fpos, Some(&mut global));
            for (s, side) in SIDES.iter().enumerate() {
                let (wa, wt) = (w[f][2 * s], w[f][2 * s + 1]);
                if wa <= 0.0 && wt <= 0.0 {
                    continue;
                }
                let hold = |cur: Vec3, anc: Vec3, wgt: f32| {
                    let h = cur.lerp(anc, wgt);
                    Vec3::new(h.x, cur.y, h.z)
                };
                let (h, k, a, t) = (fpos[side.hip], fpos[side.knee], fpos[side.ankle], fpos[side.toe]);
                let g_parent = global[sk.parent(side.hip).unwrap_or(joint::PELVIS)];
                let g_ankle = global[side.ankle];
                let toe_target = hold(t, anchor[f][2 * s + 1], wt);
                // The toe can only stay where the ankle lets it: a held toe carries the ankle
                // with it (foot orientation kept), a held ankle takes precedence.
                let from_toe = a + (toe_target - t) * (1.0 - wa);
                let ankle_target = hold(from_toe, anchor[f][2 * s], wa);
                // Solve the leg for an ankle target raised by `dy`; returns the new hip, knee
                // and ankle global rotations and the side's lowest foot-sphere point.
                let solve = |dy: f32| {
                    let target = ankle_target + Vec3::Y * dy;
                    let (g_hip, g_knee) = two_bone(h, k, a, target, global[side.hip], global[side.knee]);
                    let k_new = h + g_hip * sk.offsets[side.knee];
                    let a_new = k_new + g_knee * sk.offsets[side.ankle];
                    let mut g_ankle_new = g_ankle;
                    if wt > 0.0 {
                        let toe_now = a_new + g_ankle * sk.offsets[side.toe];
                        let aim = toe_target + Vec3::Y * dy;
                        g_ankle_new = (arc(toe_now - a_new, aim - a_new) * g_ankle).normalize();
                    }
                    let mut q = fpos;
                    q[side.knee] = k_new;
                    q[side.ankle] = a_new;
                    q[side.toe] = a_new + g_ankle_new * sk.offsets[side.toe];
                    let mut scratch = [Sphere::default(); NUM_SPHERES];
                    (g_hip, g_knee, g_ankle_new, side_lowest(&q, side, &mut scratch), a_new, q[side.toe])
                };
                // Moving the foot re-tilts the shin, which moves the heel sphere: keep the
                // foot's lowest point at the height it had (contact and Float unchanged).
                let low_before = side_lowest(&fpos, side, &mut spheres);
                let (_, _, _, low_first, _, _) = solve(0.0);
                let (g_hip, g_knee, g_ankle_new, _, a_new, t_new) = solve(low_before - low_first);
                for (held_w, before, after) in [(wa, a, a_new), (wt, t, t_new)] {
                    if held_w > 0.0 {
                        let d = Vec3::new(after.x - before.x, 0.0, after.z - before.z).length();
                        stats.held += 1;
                        stats.shift_sum_m += d as f64;
                        stats.max_shift_m = stats.max_shift_m.max(d);
                    }
                }
                local[side.hip] = (g_parent.inverse() * g_hip).normalize();
                local[side.knee] = (g_hip.inverse() * g_knee).normalize();
                local[side.ankle] = (g_knee.inverse() * g_ankle_new).normalize();
            }
        }
    }
    stats
}

#[cfg(test)]
mod tests {
    use super::*;

    fn leg() -> (Vec3, Vec3, Vec3) {
        (Vec3::new(0.0, 0.9, 0.0), Vec3::new(0.0, 0.5, 0.05), Vec3::new(0.0, 0.1, 0.0))
    }

    #[test]
    fn two_bone_reaches_a_reachable_target_and_keeps_bone_lengths() {
        let (h, k, a) = leg();
        let target = Vec3::new(0.05, 0.12, 0.08);
        let (gh, gk) = two_bone(h, k, a, target, Quat::IDENTITY, Quat::IDENTITY);
        let k2 = h + gh * (k - h);
        let a2 = k2 + gk * (a - k);
        assert!((a2 - target).length() < 1e-4, "ankle {a2} target {target}");
        assert!(((k2 - h).length() - (k - h).length()).abs() < 1e-5);
        assert!(((a2 - k2).length() - (a - k).length()).abs() < 1e-5);
        // The knee stays on the side it bent to (forward, +Z).
        assert!(k2.z > 0.0);
    }

    #[test]
    fn two_bone_straightens_toward_an_unreachable_target() {
        let (h, k, a) = leg();
        let target = Vec3::new(0.0, -1.0, 0.0);
        let (gh, gk) = two_bone(h, k, a, target, Quat::IDENTITY, Quat::IDENTITY);
        let k2 = h + gh * (k - h);
        let a2 = k2 + gk * (a - k);
        let full = (k - h).length() + (a - k).length();
        assert!(((a2 - h).length() - full).abs() < 1e-3);
        assert!((a2 - h).normalize().dot(Vec3::NEG_Y) > 0.999);
    }

    #[test]
    fn a_slow_low_run_is_held_at_its_mean_and_fast_frames_are_not() {
        let fps = 30.0;
        let lock = FootLock { speed: 0.3, height: 0.03, blend: 2.0 };
        // 10 frames sliding 3 mm/frame on the ground, then 10 frames swinging at 1.5 m/s.
        let mut pos = Vec::new();
        for f in 0..10 {
            pos.push(Vec3::new(0.003 * f as f32, 0.0, 0.0));
        }
        for f in 0..10 {
            pos.push(Vec3::new(0.027 + 0.05 * (f + 1) as f32, 0.0, 0.0));
        }
        let low = vec![true; 20];
        let (mut w, mut anchor) = (vec![0.0; 20], vec![Vec3::ZERO; 20]);
        hold_weights(&pos, None, &low, fps, &lock, &mut w, &mut anchor);
        for f in 0..9 {
            assert_eq!(w[f], 1.0, "frame {f}");
            assert!((anchor[f].x - 0.012).abs() < 1e-4, "mean of frames 0..9: {}", anchor[f].x);
        }
        assert!(w[15..].iter().all(|&x| x == 0.0));
        // Blend-out right after the run.
        assert!(w[9] > 0.0 && w[9] < 1.0 && w[10] < w[9]);
        // Not low: never held.
        let (mut w2, mut a2) = (vec![0.0; 20], vec![Vec3::ZERO; 20]);
        hold_weights(&pos, None, &[false; 20], fps, &lock, &mut w2, &mut a2);
        assert!(w2.iter().all(|&x| x == 0.0));
    }
}
