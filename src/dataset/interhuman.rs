//! Reader for the InterHuman dataset layout, so a user who has InterHuman can train on it:
//! `ROOT/motions/person1/ID.npy`, `ROOT/motions/person2/ID.npy` (float32/float64 `[T, D]`,
//! D ≥ 66, the first 66 values of a row = the 22 SMPL joint positions in metres, **Z up** as
//! InterHuman stores them; converted to Y up with InterGen's matrix `(x, y, z) → (x, z, −y)`),
//! and `ROOT/annots/ID.txt` (one caption per non-empty line).

use std::path::{Path, PathBuf};

use glam::Vec3;

use super::npy::read_npy_f32;
use crate::error::{Error, Result};
use crate::motion::Clip;
use crate::skeleton::{Skeleton, NUM_BODY_JOINTS};

/// One InterHuman sample: its id, the two-person clip (on the standard skeleton, at the
/// source rate) and its captions.
#[derive(Clone, Debug)]
pub struct InterHumanSample {
    /// Sample id (file stem).
    pub id: String,
    /// The clip, 2 persons.
    pub clip: Clip,
    /// Captions from `annots/ID.txt`.
    pub captions: Vec<String>,
}

/// True when `root` looks like an InterHuman folder (`motions/person1` and `annots` exist).
pub fn is_interhuman(root: &Path) -> bool {
    root.join("motions/person1").is_dir() && root.join("annots").is_dir()
}

fn read_person(path: &Path) -> Result<Vec<Vec3>> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let name = path.display().to_string();
    let (shape, v) = read_npy_f32(&bytes, &name)?;
    if shape.len() != 2 || shape[1] < 3 * NUM_BODY_JOINTS {
        return Err(Error::Parse {
            source_name: name,
            line: 0,
            message: format!("expected a [frames, >=66] array, got shape {shape:?}"),
        });
    }
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(Error::NonFinite(format!("{name}: value {i} (frame {}) is not finite", i / shape[1])));
    }
    let (t, d) = (shape[0], shape[1]);
    let mut out = Vec::with_capacity(t * NUM_BODY_JOINTS);
    for f in 0..t {
        for j in 0..NUM_BODY_JOINTS {
            let o = f * d + 3 * j;
            out.push(Vec3::new(v[o], v[o + 2], -v[o + 1]));
        }
    }
    Ok(out)
}

/// Reads every sample of an InterHuman-layout folder, sorted by id. `fps` is the data's rate.
/// A sample without its second person or its caption file is an error (naming the file).
pub fn read_interhuman(root: &Path, fps: f32, sk: &Skeleton) -> Result<Vec<InterHumanSample>> {
    let dir = root.join("motions/person1");
    let rd = std::fs::read_dir(&dir).map_err(|e| Error::io(&dir, e))?;
    let mut ids: Vec<String> = rd
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "npy"))
        .filter_map(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()))
        .collect();
    ids.sort();
    if ids.is_empty() {
        return Err(Error::invalid(format!("{}: no .npy files", dir.display())));
    }
    let mut out = Vec::with_capacity(ids.len());
    for id in ids {
        let p1 = root.join(format!("motions/person1/{id}.npy"));
        let p2: PathBuf = root.join(format!("motions/person2/{id}.npy"));
        let ann = root.join(format!("annots/{id}.txt"));
        if !p2.exists() {
            return Err(Error::invalid(format!("InterHuman sample {id}: {} is missing", p2.display())));
        }
        let text = std::fs::read_to_string(&ann).map_err(|e| Error::io(&ann, e))?;
        let captions: Vec<String> =
            text.lines().map(str::trim).filter(|l| !l.is_empty()).map(String::from).collect();
        if captions.is_empty() {
            return Err(Error::invalid(format!("{}: no captions", ann.display())));
        }
        let a = read_person(&p1)?;
        let b = read_person(&p2)?;
        if a.len() != b.len() {
            return Err(Error::invalid(format!(
                "InterHuman sample {id}: person1 has {} frames, person2 {}",
                a.len() / NUM_BODY_JOINTS,
                b.len() / NUM_BODY_JOINTS
            )));
        }
        let clip = Clip::from_positions(sk, fps, NUM_BODY_JOINTS, &[a, b])?;
        out.push(InterHumanSample { id, clip, captions });
    }
    Ok(out)
}
