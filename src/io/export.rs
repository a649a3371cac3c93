//! BVH export of the standard skeleton: one file per person, all persons in the same world
//! frame, rotations in the channels.
//!
//! Format written (imported by Blender, MotionBuilder and the usual BVH readers, and by
//! [`super::load_bvh_clip`] with the built-in `standard` joint map):
//! - joints named as in [`crate::skeleton::JOINT_NAMES`], depth first, children in index order;
//!   `OFFSET`s are the standard rest offsets **in metres** (T-pose, Y up, facing +Z);
//! - root `pelvis`: `OFFSET 0 0 0`, `CHANNELS 6 Xposition Yposition Zposition Zrotation
//!   Xrotation Yrotation` (position in metres, the pelvis position itself);
//! - every other joint: `CHANNELS 3 Zrotation Xrotation Yrotation` (local rotation
//!   `Rz · Rx · Ry`, degrees); the hands (no rotation in the representation) write zeros;
//! - leaves (head, toes, hands) end in an `End Site`;
//! - `Frame Time` = 1 / the clip's fps. Values carry 6 decimals (µm, 10⁻⁶ degree).
//!
//! Rotations come from the clip's rotation block (the position block only supplies the root),
//! so a clip whose positions disagree with its rotations exports its FK pose.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use glam::{EulerRot, Quat, Vec3};

use crate::error::{Error, Result};
use crate::motion::Clip;
use crate::skeleton::{Skeleton, NUM_BODY_JOINTS};

/// Depth-first joint order of the standard skeleton (children in index order).
fn dfs_order(sk: &Skeleton) -> Vec<usize> {
    let mut order = Vec::with_capacity(sk.len());
    let mut stack: Vec<usize> = (0..sk.len()).filter(|&j| sk.parent(j).is_none()).rev().collect();
    while let Some(j) = stack.pop() {
        order.push(j);
        let mut kids: Vec<usize> = sk.children(j).collect();
        kids.reverse();
        stack.extend(kids);
    }
    order
}

fn end_site(sk: &Skeleton, j: usize) -> Vec3 {
    match sk.names[j].as_str() {
        "head" => Vec3::new(0.0, 0.10, 0.0),
        "left_foot" | "right_foot" => Vec3::new(0.0, 0.0, 0.05),
        _ => sk.offsets[j].normalize_or_zero() * 0.05,
    }
}

fn write_hierarchy(sk: &Skeleton, out: &mut String) {
    out.push_str("HIERARCHY\n");
    // Recursive writer with an explicit stack of (joint, depth, closing?).
    let mut stack: Vec<(usize, usize, bool)> = (0..sk.len())
        .filter(|&j| sk.parent(j).is_none())
        .map(|j| (j, 0, false))
        .collect();
    while let Some((j, depth, closing)) = stack.pop() {
        let ind = "\t".repeat(depth);
        if closing {
            let _ = writeln!(out, "{ind}}}");
            continue;
        }
        let o = sk.offsets[j];
        if sk.parent(j).is_none() {
            let _ = writeln!(out, "{ind}ROOT {}\n{ind}{{", sk.names[j]);
            let _ = writeln!(out, "{ind}\tOFFSET 0.000000 0.000000 0.000000");
            let _ = writeln!(out, "{ind}\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation");
        } else {
            let _ = writeln!(out, "{ind}JOINT {}\n{ind}{{", sk.names[j]);
            let _ = writeln!(out, "{ind}\tOFFSET {:.6} {:.6} {:.6}", o.x, o.y, o.z);
            let _ = writeln!(out, "{ind}\tCHANNELS 3 Zrotation Xrotation Yrotation");
        }
        let kids: Vec<usize> = sk.children(j).collect();
        stack.push((j, depth, true));
        if kids.is_empty() {
            let e = end_site(sk, j);
            let _ = writeln!(out, "{ind}\tEnd Site\n{ind}\t{{\n{ind}\t\tOFFSET {:.6} {:.6} {:.6}\n{ind}\t}}", e.x, e.y, e.z);
        }
        for &c in kids.iter().rev() {
            stack.push((c, depth + 1, false));
        }
    }
}

/// Write `v` with 6 decimals, never as `-0.000000`.
fn push_num(out: &mut String, v: f32) {
    let v = if v.abs() < 5e-7 { 0.0 } else { v };
    let _ = write!(out, "{v:.6}");
}

/// One person of `clip` as BVH text on the standard skeleton (see the module documentation for
/// the format). `person` out of range gives an empty hierarchy-only text; use
/// [`try_clip_to_bvh_string`] for an error instead.
pub fn clip_to_bvh_string(clip: &Clip, person: usize) -> String {
    try_clip_to_bvh_string(clip, person).unwrap_or_default()
}

/// [`clip_to_bvh_string`] that fails on a person index out of range.
pub fn try_clip_to_bvh_string(clip: &Clip, person: usize) -> Result<String> {
    if person >= clip.persons() {
        return Err(Error::invalid(format!("person {person} of a clip with {} persons", clip.persons())));
    }
    let sk = Skeleton::standard();
    let order = dfs_order(&sk);
    let mut out = String::with_capacity(4096 + clip.frames() * order.len() * 3 * 11);
    write_hierarchy(&sk, &mut out);
    let _ = writeln!(out, "MOTION\nFrames: {}\nFrame Time: {:.8}", clip.frames(), 1.0 / clip.fps() as f64);
    for f in 0..clip.frames() {
        let root = clip.root(person, f);
        let local = clip.local_rotations(person, f);
        for (k, &j) in order.iter().enumerate() {
            if k > 0 {
                out.push(' ');
            }
            if j == 0 {
                for v in [root.x, root.y, root.z] {
                    push_num(&mut out, v);
                    out.push(' ');
                }
            }
            let q = if j < NUM_BODY_JOINTS { local[j] } else { Quat::IDENTITY };
            let (z, x, y) = q.normalize().to_euler(EulerRot::ZXY);
            push_num(&mut out, z.to_degrees());
            out.push(' ');
            push_num(&mut out, x.to_degrees());
            out.push(' ');
            push_num(&mut out, y.to_degrees());
        }
        out.push('\n');
    }
    Ok(out)
}

/// Write one BVH file per person: `{out_prefix}_0.bvh`, `{out_prefix}_1.bvh`, … (all in the
/// same world frame). Returns the paths written. The folder must exist.
pub fn save_bvh_clip(clip: &Clip, out_prefix: &Path) -> Result<Vec<PathBuf>> {
    let file_name = out_prefix
        .file_name()
        .and_then(|s| s.to_str())
        .filter(|s| !s.is_empty())
        .ok_or_else(|| Error::invalid(format!("output prefix '{}' has no file name part", out_prefix.display())))?;
    let mut paths = Vec::with_capacity(clip.persons());
    for p in 0..clip.persons() {
        let path = out_prefix.with_file_name(format!("{file_name}_{p}.bvh"));
        let text = try_clip_to_bvh_string(clip, p)?;
        // Write a temporary file next to the target, then rename it over the target: a full
        // disk or a failed write leaves an existing file as it was and no partial file.
        static SEQ: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let seq = SEQ.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let tmp = out_prefix.with_file_name(format!(".{file_name}_{p}.bvh.{}-{seq}.tmp", std::process::id()));
        std::fs::write(&tmp, text).and_then(|()| std::fs::rename(&tmp, &path)).map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            Error::io(&path, e)
        })?;
        paths.push(path);
    }
    Ok(paths)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::bvh::parse_bvh;
    use crate::skeleton::NUM_JOINTS;

    #[test]
    fn exported_hierarchy_parses_back_with_standard_offsets() {
        let sk = Skeleton::standard();
        let clip = Clip::from_positions(&sk, 30.0, NUM_JOINTS, &[sk.standing_rest_positions()]).unwrap();
        let text = clip_to_bvh_string(&clip, 0);
        let b = parse_bvh("export", &text).unwrap();
        assert_eq!(b.len(), NUM_JOINTS);
        assert_eq!(b.frames(), 1);
        assert_eq!(b.channels(), 6 + 3 * (NUM_JOINTS - 1));
        for j in 0..NUM_JOINTS {
            let i = b.index_of(&sk.names[j]).unwrap();
            assert!((b.joints[i].offset - sk.offsets[j]).length() < 1e-6);
            let parent = b.joints[i].parent.map(|p| b.joints[p].name.clone());
            assert_eq!(parent, sk.parent(j).map(|p| sk.names[p].clone()));
        }
        assert!(clip_to_bvh_string(&clip, 1).is_empty());
        assert!(try_clip_to_bvh_string(&clip, 1).is_err());
    }

    #[test]
    fn euler_order_matches_the_channel_order() {
        // Quat -> ZXY Euler -> compose Rz·Rx·Ry gives the quaternion back.
        let q = Quat::from_euler(EulerRot::YXZ, 2.5, -1.1, 0.7);
        let (z, x, y) = q.to_euler(EulerRot::ZXY);
        let r = Quat::from_rotation_z(z) * Quat::from_rotation_x(x) * Quat::from_rotation_y(y);
        assert!(r.dot(q).abs() > 1.0 - 1e-6);
    }
}
