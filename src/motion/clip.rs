//! `Clip`: persons × frames × the paper's 264-d representation, plus fps and an optional text.
//!
//! Per person per frame: `[p (22×3) | v (22×3) | r (22×6)]` — global joint positions (m),
//! per-frame velocities `p[t+1] − p[t]` (the last frame repeats the previous one), and local
//! joint rotations in 6D (see [`super::rotation`]). Every clip lives on the standard skeleton.

use glam::{Quat, Vec3};

use super::kinematics;
use super::rotation::{quat_from_6d, quat_to_6d};
use crate::error::{Error, Result};
use crate::skeleton::{Skeleton, NUM_BODY_JOINTS, NUM_JOINTS};

/// Length of one person-frame of the representation.
pub const FEATURE_DIM: usize = 264;
/// Offset of the positions block in a person-frame.
pub const POS_OFFSET: usize = 0;
/// Offset of the velocities block in a person-frame.
pub const VEL_OFFSET: usize = 3 * NUM_BODY_JOINTS;
/// Offset of the 6D local rotations block in a person-frame.
pub const ROT_OFFSET: usize = 6 * NUM_BODY_JOINTS;

/// Largest clip the library accepts: frames per person (about 5.5 hours at 30 fps).
pub const MAX_FRAMES: usize = 600_000;
/// Largest number of persons in one clip.
pub const MAX_PERSONS: usize = 16;

/// A multi-person motion clip in the 264-d representation.
#[derive(Clone, Debug, PartialEq)]
pub struct Clip {
    fps: f32,
    persons: usize,
    frames: usize,
    data: Vec<f32>,
    /// Optional description (the prompt a generated clip came from, or a caption).
    pub text: Option<String>,
}

/// One person's motion as root positions and local rotations (22 per frame).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RotationTrack {
    /// Root (pelvis) position per frame, metres.
    pub root: Vec<Vec3>,
    /// Local rotations per frame, 22 per frame, flattened (`frame * 22 + joint`).
    pub local: Vec<Quat>,
}

fn check_shape(fps: f32, persons: usize, frames: usize) -> Result<()> {
    if !(fps.is_finite() && fps > 0.0 && fps <= 1000.0) {
        return Err(Error::invalid(format!("fps must be in (0, 1000], got {fps}")));
    }
    if persons == 0 || persons > MAX_PERSONS {
        return Err(Error::invalid(format!("persons must be in 1..={MAX_PERSONS}, got {persons}")));
    }
    if frames == 0 {
        return Err(Error::invalid("a clip needs at least one frame"));
    }
    if frames > MAX_FRAMES {
        return Err(Error::Limit(format!("{frames} frames exceed the limit of {MAX_FRAMES}")));
    }
    Ok(())
}

impl Clip {
    /// A clip from raw data (`persons * frames * 264` values, person-major). Validates shape
    /// and finiteness; does not check that p, v and r agree (see [`Clip::consistency`]).
    pub fn from_raw(fps: f32, persons: usize, frames: usize, data: Vec<f32>) -> Result<Clip> {
        check_shape(fps, persons, frames)?;
        if data.len() != persons * frames * FEATURE_DIM {
            return Err(Error::invalid(format!(
                "data has {} values, expected persons*frames*264 = {}",
                data.len(),
                persons * frames * FEATURE_DIM
            )));
        }
        if let Some(i) = data.iter().position(|v| !v.is_finite()) {
            let pf = i / FEATURE_DIM;
            return Err(Error::NonFinite(format!(
                "value {} of person {} frame {} is not finite",
                i % FEATURE_DIM,
                pf / frames,
                pf % frames
            )));
        }
        Ok(Clip { fps, persons, frames, data, text: None })
    }

    /// A clip from rotation tracks (one per person, equal frame counts): positions by FK on
    /// `sk`, velocities by differences.
    pub fn from_rotations(sk: &Skeleton, fps: f32, tracks: &[RotationTrack]) -> Result<Clip> {
        let persons = tracks.len();
        let frames = tracks.first().map(|t| t.root.len()).unwrap_or(0);
        check_shape(fps, persons, frames)?;
        for (i, t) in tracks.iter().enumerate() {
            if t.root.len() != frames || t.local.len() != frames * NUM_BODY_JOINTS {
                return Err(Error::invalid(format!(
                    "person {i}: {} roots and {} rotations for {frames} frames",
                    t.root.len(),
                    t.local.len()
                )));
            }
            if t.root.iter().any(|v| !v.is_finite()) || t.local.iter().any(|q| !q.is_finite()) {
                return Err(Error::NonFinite(format!("person {i} has non-finite values")));
            }
            if t.local.iter().any(|q| q.length_squared() < 1e-12) {
                return Err(Error::invalid(format!("person {i} has a zero-length quaternion")));
            }
        }
        let mut data = vec![0.0f32; persons * frames * FEATURE_DIM];
        let mut pos = [Vec3::ZERO; NUM_JOINTS];
        for (i, t) in tracks.iter().enumerate() {
            for f in 0..frames {
                let local = &t.local[f * NUM_BODY_JOINTS..(f + 1) * NUM_BODY_JOINTS];
                kinematics::forward(sk, t.root[f], local, &mut pos, None);
                let base = (i * frames + f) * FEATURE_DIM;
                let row = &mut data[base..base + FEATURE_DIM];
                for j in 0..NUM_BODY_JOINTS {
                    row[POS_OFFSET + 3 * j..POS_OFFSET + 3 * j + 3]
                        .copy_from_slice(&pos[j].to_array());
                    row[ROT_OFFSET + 6 * j..ROT_OFFSET + 6 * j + 6]
                        .copy_from_slice(&quat_to_6d(local[j].normalize()));
                }
            }
        }
        let mut clip = Clip { fps, persons, frames, data, text: None };
        clip.recompute_velocities();
        Ok(clip)
    }

    /// A clip from joint positions (one `frames × n` array per person, `n` = 22 or 24, joints in
    /// skeleton order): IK gives rotations, FK on `sk` gives positions with `sk`'s bone lengths
    /// (this is the retargeting step when the source has other proportions).
    pub fn from_positions(
        sk: &Skeleton,
        fps: f32,
        n_joints: usize,
        persons: &[Vec<Vec3>],
    ) -> Result<Clip> {
        if n_joints != NUM_BODY_JOINTS && n_joints != NUM_JOINTS {
            return Err(Error::invalid(format!("positions need 22 or 24 joints, got {n_joints}")));
        }
        let mut tracks = Vec::with_capacity(persons.len());
        for (i, p) in persons.iter().enumerate() {
            if p.len() % n_joints != 0 {
                return Err(Error::invalid(format!("person {i}: {} positions", p.len())));
            }
            if p.iter().any(|v| !v.is_finite()) {
                return Err(Error::NonFinite(format!("person {i} has non-finite positions")));
            }
            let frames: Vec<&[Vec3]> = p.chunks_exact(n_joints).collect();
            let local = kinematics::inverse_sequence(sk, &frames, NUM_BODY_JOINTS);
            tracks.push(RotationTrack {
                root: frames.iter().map(|f| f[0]).collect(),
                local: local.into_iter().flatten().collect(),
            });
        }
        Clip::from_rotations(sk, fps, &tracks)
    }

    /// Frames per second.
    pub fn fps(&self) -> f32 {
        self.fps
    }

    /// Number of persons.
    pub fn persons(&self) -> usize {
        self.persons
    }

    /// Number of frames (per person).
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Duration in seconds (`frames / fps`).
    pub fn duration(&self) -> f32 {
        self.frames as f32 / self.fps
    }

    /// All data, person-major: `[person][frame][264]`.
    pub fn data(&self) -> &[f32] {
        &self.data
    }

    /// One person-frame of 264 values.
    pub fn frame(&self, person: usize, frame: usize) -> &[f32] {
        let b = (person * self.frames + frame) * FEATURE_DIM;
        &self.data[b..b + FEATURE_DIM]
    }

    fn frame_mut(&mut self, person: usize, frame: usize) -> &mut [f32] {
        let b = (person * self.frames + frame) * FEATURE_DIM;
        &mut self.data[b..b + FEATURE_DIM]
    }

    /// Global position of body joint `j` (< 22).
    pub fn position(&self, person: usize, frame: usize, j: usize) -> Vec3 {
        let r = self.frame(person, frame);
        Vec3::from_slice(&r[POS_OFFSET + 3 * j..POS_OFFSET + 3 * j + 3])
    }

    /// Global positions of the 22 body joints.
    pub fn positions(&self, person: usize, frame: usize) -> [Vec3; NUM_BODY_JOINTS] {
        std::array::from_fn(|j| self.position(person, frame, j))
    }

    /// Per-frame velocity of body joint `j` (metres per frame).
    pub fn velocity(&self, person: usize, frame: usize, j: usize) -> Vec3 {
        let r = self.frame(person, frame);
        Vec3::from_slice(&r[VEL_OFFSET + 3 * j..VEL_OFFSET + 3 * j + 3])
    }

    /// The 6D local rotation of body joint `j`.
    pub fn rotation_6d(&self, person: usize, frame: usize, j: usize) -> [f32; 6] {
        let r = self.frame(person, frame);
        let mut d = [0.0; 6];
        d.copy_from_slice(&r[ROT_OFFSET + 6 * j..ROT_OFFSET + 6 * j + 6]);
        d
    }

    /// Local rotation of body joint `j` as a unit quaternion.
    pub fn local_rotation(&self, person: usize, frame: usize, j: usize) -> Quat {
        quat_from_6d(&self.rotation_6d(person, frame, j))
    }

    /// Local rotations of the 22 body joints.
    pub fn local_rotations(&self, person: usize, frame: usize) -> [Quat; NUM_BODY_JOINTS] {
        std::array::from_fn(|j| self.local_rotation(person, frame, j))
    }

    /// Root (pelvis) position.
    pub fn root(&self, person: usize, frame: usize) -> Vec3 {
        self.position(person, frame, 0)
    }

    /// All 24 joint positions by FK of the rotation component (root from the position block):
    /// includes the hands, which the representation does not store.
    pub fn fk_positions(&self, sk: &Skeleton, person: usize, frame: usize) -> [Vec3; NUM_JOINTS] {
        let local = self.local_rotations(person, frame);
        let mut p = [Vec3::ZERO; NUM_JOINTS];
        kinematics::forward(sk, self.root(person, frame), &local, &mut p, None);
        p
    }

    /// One person's rotation track (root positions + local rotations).
    pub fn rotation_track(&self, person: usize) -> RotationTrack {
        let mut t = RotationTrack {
            root: Vec::with_capacity(self.frames),
            local: Vec::with_capacity(self.frames * NUM_BODY_JOINTS),
        };
        for f in 0..self.frames {
            t.root.push(self.root(person, f));
            t.local.extend_from_slice(&self.local_rotations(person, f));
        }
        t
    }

    /// Overwrite the position block of one person-frame (velocities are not updated).
    pub fn set_positions(&mut self, person: usize, frame: usize, p: &[Vec3; NUM_BODY_JOINTS]) {
        let row = self.frame_mut(person, frame);
        for (j, v) in p.iter().enumerate() {
            row[POS_OFFSET + 3 * j..POS_OFFSET + 3 * j + 3].copy_from_slice(&v.to_array());
        }
    }

    /// Overwrite one 6D rotation.
    pub fn set_rotation(&mut self, person: usize, frame: usize, j: usize, q: Quat) {
        let row = self.frame_mut(person, frame);
        row[ROT_OFFSET + 6 * j..ROT_OFFSET + 6 * j + 6].copy_from_slice(&quat_to_6d(q));
    }

    /// Recompute the velocity block from the positions: `v[t] = p[t+1] − p[t]`, the last frame
    /// repeating the previous velocity (zero for a one-frame clip).
    pub fn recompute_velocities(&mut self) {
        let frames = self.frames;
        for person in 0..self.persons {
            for f in 0..frames {
                let (a, b) = if frames < 2 {
                    (f, f)
                } else if f + 1 < frames {
                    (f, f + 1)
                } else {
                    (f - 1, f)
                };
                for j in 0..NUM_BODY_JOINTS {
                    let v = self.position(person, b, j) - self.position(person, a, j);
                    let row = self.frame_mut(person, f);
                    row[VEL_OFFSET + 3 * j..VEL_OFFSET + 3 * j + 3].copy_from_slice(&v.to_array());
                }
            }
        }
    }

    /// A clip holding only the given frame range `[start, end)`.
    pub fn slice_frames(&self, start: usize, end: usize) -> Result<Clip> {
        if start >= end || end > self.frames {
            return Err(Error::invalid(format!(
                "frame range {start}..{end} outside 0..{}",
                self.frames
            )));
        }
        let n = end - start;
        let mut data = Vec::with_capacity(self.persons * n * FEATURE_DIM);
        for p in 0..self.persons {
            let b = (p * self.frames + start) * FEATURE_DIM;
            data.extend_from_slice(&self.data[b..b + n * FEATURE_DIM]);
        }
        let mut c = Clip { fps: self.fps, persons: self.persons, frames: n, data, text: self.text.clone() };
        c.recompute_velocities();
        Ok(c)
    }

    /// A clip holding the given persons of this one, in the given order.
    pub fn select_persons(&self, order: &[usize]) -> Result<Clip> {
        check_shape(self.fps, order.len(), self.frames)?;
        let mut data = Vec::with_capacity(order.len() * self.frames * FEATURE_DIM);
        for &p in order {
            if p >= self.persons {
                return Err(Error::invalid(format!("person {p} of {}", self.persons)));
            }
            let b = p * self.frames * FEATURE_DIM;
            data.extend_from_slice(&self.data[b..b + self.frames * FEATURE_DIM]);
        }
        Ok(Clip { fps: self.fps, persons: order.len(), frames: self.frames, data, text: self.text.clone() })
    }

    /// Stack the persons of several clips with equal fps and frame counts into one clip.
    pub fn stack(clips: &[Clip]) -> Result<Clip> {
        let first = clips.first().ok_or_else(|| Error::invalid("no clips to stack"))?;
        let persons: usize = clips.iter().map(|c| c.persons).sum();
        check_shape(first.fps, persons, first.frames)?;
        let mut data = Vec::with_capacity(persons * first.frames * FEATURE_DIM);
        for c in clips {
            if c.frames != first.frames || (c.fps - first.fps).abs() > 1e-3 {
                return Err(Error::invalid(format!(
                    "clips to stack differ: {} frames at {} fps vs {} frames at {} fps",
                    c.frames, c.fps, first.frames, first.fps
                )));
            }
            data.extend_from_slice(&c.data);
        }
        Ok(Clip { fps: first.fps, persons, frames: first.frames, data, text: first.text.clone() })
    }

    /// Largest distance between the position block and FK of the rotation block, and the mean
    /// (metres), over all persons, frames and body joints.
    pub fn consistency(&self, sk: &Skeleton) -> (f32, f32) {
        let mut max = 0.0f32;
        let mut sum = 0.0f64;
        for p in 0..self.persons {
            for f in 0..self.frames {
                let fk = self.fk_positions(sk, p, f);
                for (j, q) in fk.iter().enumerate().take(NUM_BODY_JOINTS) {
                    let e = (self.position(p, f, j) - *q).length();
                    max = max.max(e);
                    sum += e as f64;
                }
            }
        }
        let n = (self.persons * self.frames * NUM_BODY_JOINTS) as f64;
        (max, (sum / n) as f32)
    }
}
