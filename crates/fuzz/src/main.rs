//! `shadowless-fuzz`: run the fuzz targets (`cargo xtask fuzz` runs it with 1,000,000 inputs a
//! target). Prints a line a target; writes each failing input to `--out`; exits 1 when any
//! input failed.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::Parser;

/// Seeded mutation fuzzing of the parsers and decoders that take a user's bytes.
#[derive(Parser)]
struct Args {
    /// Targets to run (comma-separated; all when left out): obj, stl, rig, detector, segments,
    /// image, serial, firmware.
    #[arg(long, value_delimiter = ',')]
    target: Vec<String>,
    /// Inputs a target.
    #[arg(long, default_value_t = 1_000_000)]
    iterations: u64,
    /// Seed of the mutator.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Where failing inputs are written (`<target>-<n>.bin`, with `<target>-<n>.txt` saying why).
    #[arg(long, default_value = "target/fuzz")]
    out: PathBuf,
    /// Write each input to `<out>/<target>-current.bin` before it runs: the input that stopped
    /// the process (an allocation past the bound aborts it) is then the file left there.
    #[arg(long)]
    trace: bool,
}

fn main() -> ExitCode {
    match run() {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::FAILURE,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run() -> Result<bool> {
    let args = Args::parse();
    let all = fuzz::targets::all();
    let names: Vec<&str> = all.iter().map(|t| t.name).collect();
    for t in &args.target {
        if !names.contains(&t.as_str()) {
            bail!("--target {t}: no such target; the targets are {}", names.join(", "));
        }
    }
    if args.iterations == 0 {
        bail!("--iterations 0: give at least 1");
    }
    std::fs::create_dir_all(&args.out).with_context(|| format!("--out {}", args.out.display()))?;
    eprintln!(
        "fuzzing with seed {} ({} inputs a target); a stop with `memory allocation of N bytes failed` is an input past its target's memory bound: rerun with --trace to keep it",
        args.seed, args.iterations
    );
    let mut clean = true;
    for target in all.iter().filter(|t| args.target.is_empty() || args.target.iter().any(|n| n == t.name)) {
        let bar = indicatif::ProgressBar::new(args.iterations);
        bar.set_style(
            indicatif::ProgressStyle::with_template("{msg:>9} [{bar:40}] {pos}/{len} inputs, {eta} left")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        bar.set_message(target.name);
        let trace = args.trace.then(|| args.out.join(format!("{}-current.bin", target.name)));
        let started = std::time::Instant::now();
        let report = fuzz::run(target, args.iterations, args.seed, trace.as_deref(), |k| bar.set_position(k));
        bar.finish_and_clear();
        println!(
            "{:>9}: {} inputs in {:.1} s, {} accepted, {} refused, {} failed (bound {} MiB) — {}",
            target.name,
            report.inputs,
            started.elapsed().as_secs_f64(),
            report.accepted,
            report.rejected,
            report.failed,
            target.memory_bound >> 20,
            target.what
        );
        for (k, f) in report.failures.iter().enumerate() {
            let stem = args.out.join(format!("{}-{k}", target.name));
            std::fs::write(stem.with_extension("bin"), &f.input)?;
            std::fs::write(stem.with_extension("txt"), &f.what)?;
            println!("    failure {k}: {} ({})", f.what, stem.with_extension("bin").display());
        }
        clean &= report.failed == 0;
    }
    Ok(clean)
}
