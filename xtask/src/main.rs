//! Workspace automation. `cargo xtask ci` runs everything CI checks; `cargo xtask demo` runs the
//! main job on the built-in default rig; `cargo xtask bench` runs the benchmarks and prints the
//! figures; `cargo xtask paper` regenerates the paper's experiments into a report; `cargo xtask
//! fuzz` fuzzes the parsers. Binaries are
//! run from the target directory that cargo reports; results for the user go to
//! `<workspace root>/target/{demo,bench,paper}/` (see `dirs`).

mod bench;
mod ci;
mod demo;
mod dirs;
mod fuzz;
mod hil;
mod paper;
mod util;

use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(about = "shadowless workspace tasks")]
struct Cli {
    #[command(subcommand)]
    task: Task,
}

#[derive(Subcommand)]
enum Task {
    /// Everything CI checks: system packages, fmt, clippy, tests, bench build, layering.
    Ci,
    /// The main job on the built-in default rig (the bunny), written to target/demo/.
    Demo,
    /// Run the criterion benchmarks and print their medians.
    Bench,
    /// Regenerate the paper's experiments on the simulated rig into target/paper/, with a
    /// Markdown report (REPORT.md) beside the paper's numbers.
    Paper {
        /// Coarser settings (4 mm elements, nodes every 8 holes, 12 x 12 IR plate samples):
        /// minutes instead of most of an hour.
        #[arg(long)]
        quick: bool,
    },
    /// Hardware-in-the-loop checks on the devices a rig file names (the simulated rig by
    /// default), into target/hil/report.json.
    Hil {
        /// The rig file whose `[devices]` to check.
        #[arg(long)]
        rig: Option<std::path::PathBuf>,
    },
    /// Fuzz every parser and decoder that takes a user's bytes (OBJ, STL, rig and detector
    /// TOML, segment JSON, images, the LED link and firmware), seeded; failing inputs go to
    /// target/fuzz/.
    Fuzz {
        /// Inputs a target.
        #[arg(long, default_value_t = 1_000_000)]
        iterations: u64,
        /// The mutator's seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
    /// Only the layering check.
    Layering,
    /// Check that xtask runs the binaries where cargo put them: build shadowless (as `cargo test
    /// --workspace` does: free after it) and run `shadowless --version` from the target directory
    /// that `cargo metadata` reports (CARGO_TARGET_DIR, build.target-dir or the default). `ci`
    /// runs it with CARGO_TARGET_DIR naming another path.
    Selftest,
}

/// Run the task; on failure print one line, `error: what failed: why[; what to do]`, and exit
/// with status 1. Never a backtrace: anyhow captures one when RUST_BACKTRACE or RUST_LIB_BACKTRACE
/// is set (CI sets RUST_BACKTRACE=1), and `{:#}` prints the chain of causes without it.
fn main() -> ExitCode {
    match dispatch(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn dispatch(cli: Cli) -> Result<()> {
    let dirs = dirs::Dirs::resolve()?;
    std::env::set_current_dir(&dirs.root)
        .with_context(|| format!("cannot enter the workspace {}", dirs.root.display()))?;
    match cli.task {
        Task::Ci => ci::ci(&dirs),
        Task::Demo => demo::demo(&dirs),
        Task::Bench => bench::bench(&dirs),
        Task::Paper { quick } => paper::paper(&dirs, quick),
        Task::Hil { rig } => hil::hil(&dirs, rig.as_deref()),
        Task::Fuzz { iterations, seed } => fuzz::fuzz(&dirs, iterations, seed),
        Task::Layering => ci::layering(),
        Task::Selftest => ci::selftest(&dirs),
    }
}
