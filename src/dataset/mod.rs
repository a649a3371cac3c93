//! Training-set building: reads motion sources (CMU BVH folders with a caption file, DeepMimic
//! clips, the InterHuman layout), retargets to the standard skeleton, resamples to 30 fps,
//! canonicalizes, composes two-person pairs from single-person clips, runs physical mapping
//! (unless raw), and writes persons × frames × 264 arrays with masks, captions and statistics
//! to an `.npz` file for the Python trainer.
//!
//! Everything is deterministic: sources are read in sorted order and no randomness is used.

pub mod captions;
pub mod compose;
pub mod deepmimic;
pub mod interhuman;
pub mod markers;
pub mod npy;

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::motion::clip::FEATURE_DIM;
use crate::motion::{ops, Clip};
use crate::skeleton::Skeleton;
use compose::Relation;
use npy::NpyArray;

/// Dataset frame rate.
pub const FPS: f32 = 30.0;
/// Shortest clip accepted, frames at 30 fps.
pub const MIN_FRAMES: usize = 15;

/// Options of [`build`].
#[derive(Clone, Debug)]
pub struct BuildOptions {
    /// Skip physical mapping (the ablation's baseline data).
    pub raw: bool,
    /// Caption files: the i-th belongs to the i-th source folder of BVH or DeepMimic files
    /// (a folder's own `captions.json` is used when this list is exhausted).
    pub captions: Vec<PathBuf>,
    /// Longest sample, frames; longer clips are cut into consecutive windows.
    pub max_frames: usize,
    /// Composed pairs per single-person clip (each with the next clips, cycling relations).
    pub compose_per_clip: usize,
    /// Frame rate of InterHuman-layout sources.
    pub interhuman_fps: f32,
    /// Also write a left/right mirrored copy of every sample (flag `mirrored`).
    pub mirror: bool,
    /// Also write a role-swapped copy (persons exchanged, re-canonicalized; flag `swapped`).
    pub swap: bool,
}

impl Default for BuildOptions {
    fn default() -> Self {
        BuildOptions {
            raw: false,
            captions: Vec::new(),
            max_frames: 300,
            compose_per_clip: 3,
            interhuman_fps: 30.0,
            mirror: true,
            swap: true,
        }
    }
}

/// One training sample: a two-person clip at 30 fps, canonicalized, with its captions.
#[derive(Clone, Debug)]
pub struct Sample {
    /// Unique name (source clip, window, relation, mirror).
    pub name: String,
    /// Where it came from (`cmu`, `deepmimic`, `interhuman`, `composed`).
    pub source: String,
    /// The motion, 2 persons.
    pub clip: Clip,
    /// Captions (not yet mirrored or role-swapped: the trainer swaps left/right and
    /// first/second person words for flagged samples).
    pub captions: Vec<String>,
    /// Built from two single-person clips placed in a relation.
    pub composed: bool,
    /// The relation of a composed pair (empty otherwise).
    pub relation: String,
    /// Passed through physical mapping.
    pub mapped: bool,
    /// A left/right mirrored copy.
    pub mirrored: bool,
    /// A role-swapped copy (person A and B exchanged; captions not yet swapped).
    pub swapped: bool,
}

/// A built dataset.
#[derive(Clone, Debug, Default)]
pub struct Dataset {
    /// The samples, in a fixed order.
    pub samples: Vec<Sample>,
    /// Clips dropped because physical mapping failed: (name, reason).
    pub dropped: Vec<(String, String)>,
    /// Per-dimension mean over all valid frames and persons.
    pub mean: Vec<f32>,
    /// Per-dimension standard deviation (floored at 0.01).
    pub std: Vec<f32>,
}

/// A captioned clip before pairing: 1 or 2 persons at 30 fps.
#[derive(Clone, Debug)]
struct Source {
    name: String,
    source: String,
    clip: Clip,
    captions: Vec<String>,
}

/// Physical mapping of many clips: returns, per clip, the mapped clip or why it failed.
pub type MapFn<'a> = dyn Fn(&[Clip]) -> Vec<std::result::Result<Clip, String>> + 'a;

/// What physical mapping did to the dataset's clips (summed over successful clips).
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct MappingStats {
    /// Clips mapped successfully.
    pub mapped: usize,
    /// Clips whose mapping failed (dropped).
    pub failed: usize,
    /// Mean tracking error over mapped clips, mm.
    pub mean_tracking_error_mm: f32,
    /// Mean success rate over mapped clips.
    pub mean_success_rate: f32,
    /// Mean penetration before → after, mm.
    pub penetration_mm: [f32; 2],
    /// Mean float before → after, mm.
    pub float_mm: [f32; 2],
    /// Mean skate before → after, cm/s.
    pub skate_cm_s: [f32; 2],
    /// Mean interpenetration before → after, cm³.
    pub interpenetration_cm3: [f32; 2],
    /// Wall-clock seconds of the whole mapping call.
    pub wall_s: f64,
    /// Threads used (rayon).
    pub threads: usize,
}

/// Physical mapping through the tracker (`tracker::map_clips`, parallel over clips): a clip
/// fails when mapping errors or its success rate is below `min_success`.
pub fn tracker_mapping(
    min_success: f32,
) -> Result<(impl Fn(&[Clip]) -> Vec<std::result::Result<Clip, String>>, std::sync::Arc<parking_lot::Mutex<MappingStats>>)> {
    use crate::tracker::{map_clips, BodyModel, TrackerConfig};
    let cfg = TrackerConfig::default();
    let model = BodyModel::standard(&cfg)?;
    let stats = std::sync::Arc::new(parking_lot::Mutex::new(MappingStats::default()));
    let st = stats.clone();
    let f = move |clips: &[Clip]| {
        let t0 = std::time::Instant::now();
        let res = map_clips(&model, &cfg, clips);
        let mut s = st.lock();
        s.threads = rayon::current_num_threads();
        let mut out = Vec::with_capacity(res.len());
        let mut acc = [0f64; 10];
        for r in res {
            match r {
                Ok((c, rep)) if rep.success_rate >= min_success => {
                    s.mapped += 1;
                    let v = [
                        rep.tracking_error_mm, rep.success_rate, rep.before.penetration_mm,
                        rep.after.penetration_mm, rep.before.float_mm, rep.after.float_mm,
                        rep.before.skate_cm_s, rep.after.skate_cm_s, rep.before.interpenetration_cm3.unwrap_or(0.0),
                        rep.after.interpenetration_cm3.unwrap_or(0.0),
                    ];
                    for (a, x) in acc.iter_mut().zip(v) {
                        *a += x as f64;
                    }
                    out.push(Ok(c));
                }
                Ok((_, rep)) => {
                    s.failed += 1;
                    out.push(Err(format!(
                        "physical mapping lost tracking on {:.0} % of person-frames (success rate {:.2} < {min_success})",
                        (1.0 - rep.success_rate) * 100.0,
                        rep.success_rate
                    )))
                }
                Err(e) => {
                    s.failed += 1;
                    out.push(Err(format!("physical mapping failed: {e}")))
                }
            }
        }
        let n = s.mapped.max(1) as f64;
        let m = |i: usize| (acc[i] / n) as f32;
        s.mean_tracking_error_mm = m(0);
        s.mean_success_rate = m(1);
        s.penetration_mm = [m(2), m(3)];
        s.float_mm = [m(4), m(5)];
        s.skate_cm_s = [m(6), m(7)];
        s.interpenetration_cm3 = [m(8), m(9)];
        s.wall_s = t0.elapsed().as_secs_f64();
        out
    };
    Ok((f, stats))
}

/// Loads the persons of one BVH take (one file per person, one world frame) at 30 fps.
pub fn load_bvh_take(paths: &[PathBuf], fps_override: Option<f32>) -> Result<Clip> {
    let opts = crate::io::ImportOptions { fps_override, ..Default::default() };
    crate::io::load_bvh_clip(paths, &opts)
}

fn check_clip(name: &str, clip: &Clip) -> Result<()> {
    if clip.frames() < MIN_FRAMES {
        return Err(Error::invalid(format!(
            "clip {name} has {} frames at {FPS} fps; at least {MIN_FRAMES} are needed",
            clip.frames()
        )));
    }
    if clip.data().iter().any(|v| !v.is_finite()) {
        return Err(Error::NonFinite(format!("clip {name} contains NaN or infinite values")));
    }
    Ok(())
}

fn to_30fps(sk: &Skeleton, clip: Clip) -> Result<Clip> {
    if (clip.fps() - FPS).abs() < 1e-3 {
        Ok(clip)
    } else {
        ops::resample(sk, &clip, FPS)
    }
}

fn list_files(dir: &Path, pred: impl Fn(&str) -> bool) -> Result<Vec<String>> {
    let rd = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
    let mut v: Vec<String> = rd
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| pred(n))
        .collect();
    v.sort();
    Ok(v)
}

fn read_sources(sk: &Skeleton, srcs: &[PathBuf], opts: &BuildOptions) -> Result<Vec<Source>> {
    let mut out = Vec::new();
    let mut caption_files = opts.captions.iter();
    for src in srcs {
        if !src.is_dir() {
            return Err(Error::invalid(format!("{} is not a folder", src.display())));
        }
        if interhuman::is_interhuman(src) {
            for s in interhuman::read_interhuman(src, opts.interhuman_fps, sk)? {
                let clip = to_30fps(sk, s.clip)?;
                check_clip(&s.id, &clip)?;
                out.push(Source { name: format!("interhuman/{}", s.id), source: "interhuman".into(), clip, captions: s.captions });
            }
            continue;
        }
        let bvh = list_files(src, |n| n.to_ascii_lowercase().ends_with(".bvh"))?;
        let dm = list_files(src, |n| n.starts_with("humanoid3d_") && n.ends_with(".txt"))?;
        let (ext, kind) = match (bvh.is_empty(), dm.is_empty()) {
            (false, true) => ("bvh", "cmu"),
            (true, false) => ("txt", "deepmimic"),
            (true, true) => {
                return Err(Error::invalid(format!(
                    "{}: no BVH files, DeepMimic humanoid3d_*.txt files or InterHuman layout",
                    src.display()
                )))
            }
            _ => return Err(Error::invalid(format!("{}: mixes BVH and DeepMimic files", src.display()))),
        };
        let cap_path = match caption_files.next() {
            Some(p) => p.clone(),
            None => src.join("captions.json"),
        };
        if !cap_path.exists() {
            return Err(Error::invalid(format!(
                "{}: no caption file (give --captions FILE or put captions.json in the folder)",
                src.display()
            )));
        }
        let entries = captions::read_and_match(&cap_path, src, ext)?;
        for e in entries {
            let paths: Vec<PathBuf> = e.files.iter().map(|f| src.join(f)).collect();
            let stem = |f: &str| f.rsplit_once('.').map(|(a, _)| a.to_string()).unwrap_or(f.to_string());
            let name = format!("{kind}/{}", e.files.iter().map(|f| stem(f)).collect::<Vec<_>>().join("+"));
            let clip = if kind == "cmu" {
                load_bvh_take(&paths, e.fps)?
            } else {
                if paths.len() != 1 {
                    return Err(Error::invalid(format!("{name}: DeepMimic clips have one person")));
                }
                let text = std::fs::read_to_string(&paths[0]).map_err(|er| Error::io(&paths[0], er))?;
                deepmimic::parse_deepmimic(&paths[0].display().to_string(), &text, sk)?
            };
            let clip = to_30fps(sk, clip)?;
            check_clip(&name, &clip)?;
            out.push(Source { name, source: kind.into(), clip, captions: e.captions });
        }
    }
    Ok(out)
}

fn windows(clip: &Clip, max: usize) -> Result<Vec<(usize, Clip)>> {
    if clip.frames() <= max {
        return Ok(vec![(0, clip.clone())]);
    }
    let mut v = Vec::new();
    let mut s = 0;
    while s + MIN_FRAMES <= clip.frames() {
        let e = (s + max).min(clip.frames());
        v.push((s, clip.slice_frames(s, e)?));
        s += max;
    }
    Ok(v)
}

/// Builds the dataset from `sources`. `map` is the physical mapping (ignored when
/// `opts.raw`); without it and without `raw` the build fails with a clear message.
pub fn build(sources: &[PathBuf], opts: &BuildOptions, map: Option<&MapFn>) -> Result<Dataset> {
    if sources.is_empty() {
        return Err(Error::invalid("no sources given"));
    }
    if opts.max_frames < MIN_FRAMES {
        return Err(Error::invalid(format!("max frames must be at least {MIN_FRAMES}")));
    }
    if !opts.raw && map.is_none() {
        return Err(Error::invalid(
            "physical mapping (physiinter::tracker) is not available in this build; use --raw",
        ));
    }
    let sk = Skeleton::standard();
    let srcs = read_sources(&sk, sources, opts)?;
    let singles: Vec<&Source> = srcs.iter().filter(|s| s.clip.persons() == 1).collect();
    let mut cands: Vec<Sample> = Vec::new();
    for s in srcs.iter().filter(|s| s.clip.persons() >= 2) {
        for (start, w) in windows(&ops::canonicalize(&sk, &s.clip.select_persons(&[0, 1])?)?, opts.max_frames)? {
            let clip = if start == 0 { w } else { ops::canonicalize(&sk, &w)? };
            cands.push(Sample {
                name: if start == 0 { s.name.clone() } else { format!("{}@{start}", s.name) },
                source: s.source.clone(),
                clip,
                captions: s.captions.clone(),
                composed: false,
                relation: String::new(),
                mapped: false,
                mirrored: false,
                swapped: false,
            });
        }
    }
    let n = singles.len();
    if n >= 2 {
        let mut k = 0usize;
        for i in 0..n {
            for d in 1..=opts.compose_per_clip.min(n - 1) {
                let j = (i + d) % n;
                let rel = Relation::ALL[k % Relation::ALL.len()];
                k += 1;
                let (a, b) = (singles[i], singles[j]);
                let clip = compose::compose(&sk, &a.clip, &b.clip, rel, opts.max_frames)?;
                let m = a.captions.len().max(b.captions.len());
                let captions = (0..m)
                    .map(|c| rel.caption(&a.captions[c % a.captions.len()], &b.captions[c % b.captions.len()]))
                    .collect();
                cands.push(Sample {
                    name: format!("composed/{}|{}|{}", a.name, b.name, rel.name()),
                    source: "composed".into(),
                    clip,
                    captions,
                    composed: true,
                    relation: rel.name().into(),
                    mapped: false,
                    mirrored: false,
                swapped: false,
                });
            }
        }
    }
    if cands.is_empty() {
        return Err(Error::invalid("no two-person samples: give a two-person source or at least two single-person clips"));
    }
    let mut dropped = Vec::new();
    let mut samples = Vec::with_capacity(cands.len() * 2);
    if opts.raw {
        samples = cands;
    } else if let Some(map) = map {
        let clips: Vec<Clip> = cands.iter().map(|c| c.clip.clone()).collect();
        let res = map(&clips);
        if res.len() != cands.len() {
            return Err(Error::Simulation(format!("mapping returned {} clips for {}", res.len(), cands.len())));
        }
        for (mut c, r) in cands.into_iter().zip(res) {
            match r {
                Ok(clip) => match check_clip(&c.name, &clip) {
                    Ok(()) => {
                        c.clip = clip;
                        c.mapped = true;
                        samples.push(c);
                    }
                    Err(e) => dropped.push((c.name, e.to_string())),
                },
                Err(why) => dropped.push((c.name, why)),
            }
        }
    }
    if opts.mirror {
        let mut mirrored = Vec::with_capacity(samples.len());
        for s in &samples {
            let mut m = s.clone();
            m.clip = ops::mirror(&sk, &s.clip)?;
            m.name = format!("{}~mirror", s.name);
            m.mirrored = true;
            mirrored.push(m);
        }
        samples.extend(mirrored);
    }
    if opts.swap {
        let mut swapped = Vec::with_capacity(samples.len());
        for s in &samples {
            let mut m = s.clone();
            m.clip = ops::canonicalize(&sk, &ops::swap_persons(&s.clip)?)?;
            m.name = format!("{}~swap", s.name);
            m.swapped = true;
            swapped.push(m);
        }
        samples.extend(swapped);
    }
    if samples.is_empty() {
        return Err(Error::Simulation("physical mapping failed on every clip".into()));
    }
    let (mean, std) = statistics(&samples);
    Ok(Dataset { samples, dropped, mean, std })
}

fn statistics(samples: &[Sample]) -> (Vec<f32>, Vec<f32>) {
    let mut sum = vec![0f64; FEATURE_DIM];
    let mut sq = vec![0f64; FEATURE_DIM];
    let mut n = 0f64;
    for s in samples {
        for row in s.clip.data().chunks_exact(FEATURE_DIM) {
            for (d, &v) in row.iter().enumerate() {
                sum[d] += v as f64;
                sq[d] += (v as f64) * (v as f64);
            }
            n += 1.0;
        }
    }
    let mean: Vec<f32> = sum.iter().map(|s| (s / n) as f32).collect();
    let std: Vec<f32> = sq
        .iter()
        .zip(&sum)
        .map(|(q, s)| ((q / n - (s / n) * (s / n)).max(0.0).sqrt() as f32).max(0.01))
        .collect();
    (mean, std)
}

impl Dataset {
    /// Longest sample, frames.
    pub fn max_frames(&self) -> usize {
        self.samples.iter().map(|s| s.clip.frames()).max().unwrap_or(0)
    }

    /// The npz arrays: `motion` f32 `[N, 2, F, 264]` (zero-padded), `mask` u8 `[N, F]`,
    /// `lengths` i32 `[N]`, `names`, `sources`, `relations`, `captions` (one string per sample,
    /// captions separated by newlines), `composed`, `mapped`, `mirrored`, `swapped` u8 `[N]`,
    /// `mean`, `std` f32 `[264]`, `dropped` (name: reason).
    pub fn arrays(&self) -> Result<Vec<(&'static str, NpyArray)>> {
        let n = self.samples.len();
        let f = self.max_frames();
        let mut motion = vec![0f32; n * 2 * f * FEATURE_DIM];
        let mut mask = vec![0u8; n * f];
        for (i, s) in self.samples.iter().enumerate() {
            let len = s.clip.frames();
            for p in 0..2 {
                for t in 0..len {
                    let dst = ((i * 2 + p) * f + t) * FEATURE_DIM;
                    motion[dst..dst + FEATURE_DIM].copy_from_slice(s.clip.frame(p, t));
                }
            }
            mask[i * f..i * f + len].fill(1);
        }
        let strs = |g: &dyn Fn(&Sample) -> String| NpyArray::strings(&self.samples.iter().map(g).collect::<Vec<_>>());
        let flags = |g: &dyn Fn(&Sample) -> bool| NpyArray::u8(&[n], &self.samples.iter().map(|s| g(s) as u8).collect::<Vec<_>>());
        let mut dropped: Vec<String> = self.dropped.iter().map(|(a, b)| format!("{a}: {b}")).collect();
        if dropped.is_empty() {
            dropped.push(String::new());
        }
        Ok(vec![
            ("motion", NpyArray::f32(&[n, 2, f, FEATURE_DIM], &motion)?),
            ("mask", NpyArray::u8(&[n, f], &mask)?),
            ("lengths", NpyArray::i32(&[n], &self.samples.iter().map(|s| s.clip.frames() as i32).collect::<Vec<_>>())?),
            ("names", strs(&|s| s.name.clone())),
            ("sources", strs(&|s| s.source.clone())),
            ("relations", strs(&|s| s.relation.clone())),
            ("captions", strs(&|s| s.captions.join("\n"))),
            ("composed", flags(&|s| s.composed)?),
            ("mapped", flags(&|s| s.mapped)?),
            ("mirrored", flags(&|s| s.mirrored)?),
            ("swapped", flags(&|s| s.swapped)?),
            ("mean", NpyArray::f32(&[FEATURE_DIM], &self.mean)?),
            ("std", NpyArray::f32(&[FEATURE_DIM], &self.std)?),
            ("dropped", NpyArray::strings(&dropped)),
        ])
    }

    /// Writes the dataset as `.npz`.
    pub fn write_npz(&self, path: &Path) -> Result<()> {
        npy::write_npz(path, &self.arrays()?)
    }
}
