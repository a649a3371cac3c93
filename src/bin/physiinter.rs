//! The `physiinter` command-line tool: one subcommand per job, each in its own module under
//! `src/bin/physiinter/`. Errors go to stderr with a non-zero exit code.

use clap::{Parser, Subcommand};

#[path = "physiinter/bench.rs"]
mod bench;
#[path = "physiinter/convert.rs"]
mod convert;
#[path = "physiinter/dataset.rs"]
mod dataset;
#[path = "physiinter/generate.rs"]
mod generate;
#[path = "physiinter/info.rs"]
mod info;
#[path = "physiinter/map.rs"]
mod map;
#[path = "physiinter/mapdoc.rs"]
mod mapdoc;
#[path = "physiinter/markers.rs"]
mod markers;
#[path = "physiinter/metrics.rs"]
mod metrics;
#[path = "physiinter/render.rs"]
mod render;
#[path = "physiinter/skeleton.rs"]
mod skeleton;

/// PhysiInter: two-person interaction generation and physical mapping.
#[derive(Parser)]
#[command(name = "physiinter", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    // Each subcommand: `Name(module::Args)`, handled in `main` below. Keep the list sorted.
    /// Speed measurements (`bench tracker`).
    Bench(bench::Args),
    /// Physical mapping of BVH files through the tracker (`map A.bvh [B.bvh] -o OUT_PREFIX`).
    Map(map::Args),
    /// Retarget BVH files (the persons of one clip) to the standard skeleton and write BVH.
    Convert(convert::Args),
    /// Build a training set (`dataset build SRC... -o data.npz [--raw]`).
    Dataset(dataset::Args),
    /// Generate a two-person interaction from text (`generate "TEXT" -o OUT_PREFIX`).
    Generate(generate::Args),
    /// Print a JSON summary of BVH files loaded as one clip (persons, frames, fps, ...).
    Info(info::Args),
    /// Print the 67 surface markers (`markers --json`) used by the training losses.
    Markers(markers::Args),
    /// Print the physical metrics of BVH files loaded as one clip (`--json`, `--markdown`).
    Metrics(metrics::Args),
    /// Write a filmstrip PNG of BVH files loaded as one clip (`-o strip.png [--frames N]`).
    Render(render::Args),
    /// Print the standard skeleton (`skeleton --json`) for the training code.
    Skeleton(skeleton::Args),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result: physiinter::Result<()> = match cli.command {
        Command::Bench(a) => bench::run(a),
        Command::Map(a) => map::run(a),
        Command::Convert(a) => convert::run(a),
        Command::Dataset(a) => dataset::run(a),
        Command::Generate(a) => generate::run(a),
        Command::Info(a) => info::run(a),
        Command::Markers(a) => markers::run(a),
        Command::Metrics(a) => metrics::run(a),
        Command::Render(a) => render::run(a),
        Command::Skeleton(a) => skeleton::run(a),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("physiinter: error: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
