//! Caption files: which motion files form one clip, at what rate, and its captions.
//!
//! JSON: `{"clips": [{"files": ["20_02.bvh", "21_02.bvh"], "fps": 120, "captions": ["...", ...]},
//! ...]}` — `files` are relative to the source folder (several = the persons of one take, in
//! one world frame), `fps` optionally overrides a wrong file header rate. A caption file must
//! match its folder exactly: every listed file exists and every motion file is listed once.

use std::collections::BTreeSet;
use std::path::Path;

use serde::Deserialize;

use crate::error::{Error, Result};

/// One captioned clip of a source folder.
#[derive(Clone, Debug, Deserialize, PartialEq)]
pub struct CaptionEntry {
    /// Motion files of the clip (one per person), relative to the folder.
    pub files: Vec<String>,
    /// Optional frame-rate override for the files.
    #[serde(default)]
    pub fps: Option<f32>,
    /// Captions (several per clip).
    pub captions: Vec<String>,
}

#[derive(Deserialize)]
struct CaptionFile {
    clips: Vec<CaptionEntry>,
}

/// Parses a caption file's text.
pub fn parse_captions(name: &str, text: &str) -> Result<Vec<CaptionEntry>> {
    let f: CaptionFile = serde_json::from_str(text).map_err(|e| Error::Parse {
        source_name: name.to_string(),
        line: e.line(),
        message: e.to_string(),
    })?;
    for (i, c) in f.clips.iter().enumerate() {
        if c.files.is_empty() {
            return Err(Error::invalid(format!("{name}: clip {i} lists no files")));
        }
        if c.captions.is_empty() || c.captions.iter().any(|s| s.trim().is_empty()) {
            return Err(Error::invalid(format!(
                "{name}: clip {i} ({}) needs at least one non-empty caption",
                c.files.join("+")
            )));
        }
        if let Some(fps) = c.fps {
            if !(fps.is_finite() && fps > 0.0) {
                return Err(Error::invalid(format!("{name}: clip {i} has fps {fps}")));
            }
        }
    }
    Ok(f.clips)
}

/// Reads a caption file and checks it against the motion files (extension `ext`) in `dir`.
pub fn read_and_match(path: &Path, dir: &Path, ext: &str) -> Result<Vec<CaptionEntry>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let name = path.display().to_string();
    let entries = parse_captions(&name, &text)?;
    let rd = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
    let on_disk: BTreeSet<String> = rd
        .filter_map(|e| e.ok())
        .filter(|e| e.path().extension().is_some_and(|x| x.eq_ignore_ascii_case(ext)))
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    let mut listed = BTreeSet::new();
    for e in &entries {
        for f in &e.files {
            if !on_disk.contains(f) {
                return Err(Error::invalid(format!(
                    "caption file {name} does not match {}: it lists {f}, which is not there",
                    dir.display()
                )));
            }
            if !listed.insert(f.clone()) {
                return Err(Error::invalid(format!("caption file {name} lists {f} twice")));
            }
        }
    }
    if let Some(missing) = on_disk.difference(&listed).next() {
        return Err(Error::invalid(format!(
            "caption file {name} does not match {}: {missing} has no captions",
            dir.display()
        )));
    }
    Ok(entries)
}
