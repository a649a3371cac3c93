//! The `physiinter` command-line tool: one subcommand per job, each in its own module under
//! `src/bin/physiinter/`. Errors go to stderr with a non-zero exit code.

use clap::{Parser, Subcommand};

#[path = "physiinter/convert.rs"]
mod convert;
#[path = "physiinter/info.rs"]
mod info;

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
    /// Retarget BVH files (the persons of one clip) to the standard skeleton and write BVH.
    Convert(convert::Args),
    /// Print a JSON summary of BVH files loaded as one clip (persons, frames, fps, ...).
    Info(info::Args),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result: physiinter::Result<()> = match cli.command {
        Command::Convert(a) => convert::run(a),
        Command::Info(a) => info::run(a),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("physiinter: error: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
