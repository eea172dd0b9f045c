//! What every task shares: running commands, reading the JSON that `shadowless` writes, and the
//! figures' formatting.

use std::path::Path;
use std::process::{Command, Output};

use anyhow::{Context, Result, bail};

/// Print the command, run it with the terminal's stdio, and fail unless it succeeds.
pub fn run(cmd: &mut Command) -> Result<()> {
    eprintln!("$ {}", describe(cmd));
    let status = cmd.status().with_context(|| format!("cannot start {}", describe(cmd)))?;
    if !status.success() {
        bail!("`{}` failed with {status}", describe(cmd));
    }
    Ok(())
}

/// Run the command with its output captured, and fail unless it succeeds: the error says what
/// ran, its status and what it wrote to stderr.
pub fn run_captured(cmd: &mut Command) -> Result<Output> {
    let out = cmd.output().with_context(|| format!("cannot start {}", describe(cmd)))?;
    if !out.status.success() {
        match String::from_utf8_lossy(&out.stderr).trim() {
            "" => bail!("`{}` failed with {}", describe(cmd), out.status),
            said => bail!("`{}` failed with {}: {said}", describe(cmd), out.status),
        }
    }
    Ok(out)
}

/// The command as one would type it (the variables it sets, program and arguments, without
/// quoting).
pub fn describe(cmd: &Command) -> String {
    cmd.get_envs()
        .filter_map(|(k, v)| v.map(|v| format!("{}={}", k.to_string_lossy(), v.to_string_lossy())))
        .chain(std::iter::once(cmd.get_program().to_string_lossy().into_owned()))
        .chain(cmd.get_args().map(|a| a.to_string_lossy().into_owned()))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The cargo that runs xtask (`$CARGO`), or the one on the PATH.
pub fn cargo() -> Command {
    Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
}

/// A JSON file that a run of `shadowless` wrote.
/// A report that a shadowless binary wrote, as its typed contract (`reports`): a renamed or
/// missing field is an error naming the file, not a NaN.
pub fn read_report<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    reports::read(path).map_err(anyhow::Error::msg)
}

/// An untyped JSON file (for reports that have no type in `reports` yet: placement.json,
/// mask.json).
pub fn read_json(path: &Path) -> Result<serde_json::Value> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_slice(&bytes).with_context(|| format!("{} is not JSON", path.display()))
}

/// A duration in nanoseconds in the unit that suits it.
pub fn human_time(ns: f64) -> String {
    match ns {
        n if n >= 1e9 => format!("{:.3} s", n / 1e9),
        n if n >= 1e6 => format!("{:.3} ms", n / 1e6),
        n if n >= 1e3 => format!("{:.3} us", n / 1e3),
        n => format!("{n:.1} ns"),
    }
}

/// The CPU and its cores, for the figures' captions.
pub fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines().find(|l| l.starts_with("model name")).map(|l| l.split(':').nth(1).unwrap_or("").trim().to_owned())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    format!("{cpu}, {} cores", std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1))
}
