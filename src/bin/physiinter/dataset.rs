//! `physiinter dataset build SRC... -o data.npz [--raw]`: build a training set (see
//! `physiinter::dataset`) and print a JSON summary.

use std::path::PathBuf;
use std::time::Instant;

use std::io::Write as _;

use clap::{Args as ClapArgs, Subcommand};
use physiinter::dataset::{self, BuildOptions};
use physiinter::Result;

/// Arguments of `physiinter dataset`.
#[derive(ClapArgs)]
pub struct Args {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Build an .npz training set from source folders (CMU BVH + captions, DeepMimic, InterHuman).
    Build(BuildArgs),
}

#[derive(ClapArgs)]
struct BuildArgs {
    /// Source folders: BVH files (with a caption file), DeepMimic humanoid3d_*.txt files (with a
    /// caption file), or an InterHuman-layout folder (motions/person1|2/*.npy + annots/*.txt).
    #[arg(required = true)]
    sources: Vec<PathBuf>,
    /// Output .npz file.
    #[arg(short, long)]
    out: PathBuf,
    /// Caption file for the i-th BVH/DeepMimic folder (repeat in source order; default: the
    /// folder's captions.json).
    #[arg(short, long)]
    captions: Vec<PathBuf>,
    /// Skip physical mapping (baseline data).
    #[arg(long)]
    raw: bool,
    /// Longest sample in frames (longer clips are cut into windows).
    #[arg(long, default_value_t = 300)]
    max_frames: usize,
    /// Composed pairs per single-person clip.
    #[arg(long, default_value_t = 3)]
    compose: usize,
    /// Frame rate of InterHuman-layout sources.
    #[arg(long, default_value_t = 30.0)]
    interhuman_fps: f32,
    /// Do not add mirrored copies.
    #[arg(long)]
    no_mirror: bool,
    /// Do not add role-swapped copies.
    #[arg(long)]
    no_swap: bool,
    /// Smallest tracker success rate for a mapped clip to be kept.
    #[arg(long, default_value_t = 0.9)]
    min_success: f32,
    /// Threads for physical mapping (0 = all cores).
    #[arg(long, default_value_t = 0)]
    threads: usize,
}

/// Runs `physiinter dataset`.
pub fn run(a: Args) -> Result<()> {
    match a.cmd {
        Cmd::Build(b) => build(b),
    }
}

fn build(b: BuildArgs) -> Result<()> {
    let t0 = Instant::now();
    let opts = BuildOptions {
        raw: b.raw,
        captions: b.captions,
        max_frames: b.max_frames,
        compose_per_clip: b.compose,
        interhuman_fps: b.interhuman_fps,
        mirror: !b.no_mirror,
        swap: !b.no_swap,
    };
    let (ds, stats) = if b.raw {
        (dataset::build(&b.sources, &opts, None)?, None)
    } else {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(b.threads)
            .build()
            .map_err(|e| physiinter::Error::invalid(format!("thread pool: {e}")))?;
        let (map, stats) = dataset::tracker_mapping(b.min_success)?;
        let ds = pool.install(|| dataset::build(&b.sources, &opts, Some(&map)))?;
        let st = stats.lock().clone();
        (ds, Some(st))
    };
    let build_s = t0.elapsed().as_secs_f64();
    ds.write_npz(&b.out)?;
    for (name, why) in &ds.dropped {
        eprintln!("physiinter: dropped {name}: {why}");
    }
    let count = |f: &dyn Fn(&dataset::Sample) -> bool| ds.samples.iter().filter(|s| f(s)).count();
    let summary = serde_json::json!({
        "out": b.out.display().to_string(),
        "samples": ds.samples.len(),
        "composed": count(&|s| s.composed),
        "mirrored": count(&|s| s.mirrored),
        "swapped": count(&|s| s.swapped),
        "mapped": count(&|s| s.mapped),
        "frames_total": ds.samples.iter().map(|s| s.clip.frames()).sum::<usize>(),
        "max_frames": ds.max_frames(),
        "dropped": ds.dropped.iter().map(|(n, w)| serde_json::json!({"name": n, "reason": w})).collect::<Vec<_>>(),
        "mapping": stats,
        "build_seconds": build_s,
        "total_seconds": t0.elapsed().as_secs_f64(),
    });
    let _ = writeln!(std::io::stdout(), "{}", serde_json::to_string_pretty(&summary).unwrap_or_default());
    Ok(())
}
