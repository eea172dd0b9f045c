//! Workspace automation. `cargo xtask ci` runs everything CI checks; `cargo xtask demo` runs the
//! main job on the built-in default rig; `cargo xtask bench` runs the benchmarks and prints the
//! figures; `cargo xtask paper` regenerates the paper's experiments into a report.

mod bench;
mod ci;
mod demo;
mod paper;
mod util;

use std::path::{Path, PathBuf};

use anyhow::Result;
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
    /// Only the layering check.
    Layering,
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    let root = workspace_root();
    std::env::set_current_dir(&root)?;
    match cli.task {
        Task::Ci => ci::ci(),
        Task::Demo => demo::demo(&root),
        Task::Bench => bench::bench(&root),
        Task::Paper { quick } => paper::paper(&root, quick),
        Task::Layering => ci::layering(),
    }
}

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("xtask sits in the workspace").to_path_buf()
}
