//! `cargo xtask hil [--rig FILE]`: the hardware-in-the-loop checks (`shadowless hil`) on what the
//! rig file's `[devices]` names, the simulated rig by default; `target/hil/report.json`, a
//! summary, and a non-zero exit naming what failed.

use std::path::Path;

use anyhow::{Result, bail};
use reports::HilReport;

use crate::dirs::Dirs;
use crate::util::{cargo, read_report, run};

/// Build `shadowless` with every backend, run its checks, print the summary.
pub fn hil(dirs: &Dirs, rig: Option<&Path>) -> Result<()> {
    run(cargo().args(["build", "--package", "shadowless", "--all-features"]))?;
    let out = dirs.results("hil");
    let mut cmd = dirs.debug_bin("shadowless", "shadowless").command()?;
    cmd.arg("hil").arg("--out").arg(&out);
    if let Some(rig) = rig {
        cmd.arg("--rig").arg(rig);
    }
    // `shadowless hil` exits 2 when a check fails; its report says which.
    let status = cmd.status()?;
    let report: HilReport = read_report(&out.join("report.json"))?;
    println!("hil on rig {}:", report.rig);
    for d in &report.devices {
        println!("  {:<22} {}", d.backend, d.describe);
    }
    println!(
        "  IR camera: {:.1} fps over {:.1} s, {} dropped of {}",
        report.camera.fps,
        report.camera.seconds,
        report.camera.dropped,
        report.camera.frames + report.camera.dropped
    );
    println!(
        "  projector -> camera: {:.1} ms median, jitter {:.1} ms, {} trials (black {:.1} DN, white {:.1} DN)",
        report.projector.latency_ms,
        report.projector.jitter_ms,
        report.projector.trials,
        report.projector.black_white_dn[0],
        report.projector.black_white_dn[1]
    );
    println!(
        "  LEDs: {} of {} bars seen (drops {:?} DN, threshold {:.2}), read-back round trip {:.3} ms",
        report.leds.bars_seen,
        report.leds.bars,
        report.leds.drop_dn.iter().map(|v| (v * 10.0).round() / 10.0).collect::<Vec<_>>(),
        report.leds.threshold_dn,
        report.leds.round_trip_ms
    );
    if !report.passed || !status.success() {
        bail!("hil failed: {}", report.failures.join("; "));
    }
    println!("hil: passed ({})", out.join("report.json").display());
    Ok(())
}
