//! `shadowless devices` (what devices this machine has) and `shadowless hil` (the
//! hardware-in-the-loop checks of [`devices::hil`] on what a rig's `[devices]` names, the
//! simulated twins by default).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context, Result};

/// Arguments of `shadowless devices`.
#[derive(clap::Args)]
pub struct ListArgs {
    /// Print JSON instead of lines.
    #[arg(long)]
    json: bool,
}

/// What `shadowless devices` finds.
#[derive(serde::Serialize)]
struct Found {
    cameras: Vec<String>,
    serial_ports: Vec<String>,
    displays: Vec<String>,
}

pub fn list(args: &ListArgs) -> Result<ExitCode> {
    let found =
        Found { cameras: devices::opencv_camera::list_cameras(), serial_ports: serial_ports(), displays: displays() };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&found)?);
        return Ok(ExitCode::SUCCESS);
    }
    let show = |what: &str, v: &[String], how: &str| {
        println!("{what}:");
        if v.is_empty() {
            println!("  none found");
        }
        for s in v {
            println!("  {s}");
        }
        println!("  (in a rig file: {how})");
    };
    show("cameras", &found.cameras, "ir_camera = \"opencv:/dev/videoN\" or \"opencv:N\"");
    show("serial ports", &found.serial_ports, "ir_leds = \"serial:PORT\"");
    show("displays", &found.displays, "projector = \"window:N\"");
    Ok(ExitCode::SUCCESS)
}

fn serial_ports() -> Vec<String> {
    #[cfg(feature = "serial")]
    return devices::serial::list_ports();
    #[cfg(not(feature = "serial"))]
    vec!["(this build has no serial backend)".into()]
}

fn displays() -> Vec<String> {
    #[cfg(feature = "window")]
    return match devices::window::list_monitors() {
        Ok(m) => m.iter().map(|m| format!("{m:?}")).collect(),
        Err(e) => vec![format!("({e})")],
    };
    #[cfg(not(feature = "window"))]
    vec!["(this build has no window backend)".into()]
}

/// Arguments of `shadowless hil`.
#[derive(clap::Args)]
pub struct HilArgs {
    /// Rig file (TOML) or built-in rig name; its `[devices]` says what to check.
    #[arg(long, default_value = "paper-plane")]
    rig: String,
    /// Output folder (report.json).
    #[arg(long)]
    out: PathBuf,
    /// Seconds over which the IR camera's frame rate is measured.
    #[arg(long, default_value_t = 2.0)]
    camera_seconds: f64,
    /// Lowest acceptable IR frame rate.
    #[arg(long, default_value_t = 1.0)]
    min_fps: f64,
    /// Largest acceptable projector-to-camera latency (ms); the simulated camera renders each changed frame.
    #[arg(long, default_value_t = 60_000.0)]
    max_latency_ms: f64,
    /// Largest acceptable LED read-back round trip (ms).
    #[arg(long, default_value_t = 50.0)]
    max_round_trip_ms: f64,
}

pub fn hil(args: &HilArgs) -> Result<ExitCode> {
    if !(args.camera_seconds.is_finite() && (0.1..=600.0).contains(&args.camera_seconds)) {
        anyhow::bail!("--camera-seconds {}: give 0.1 to 600 seconds", args.camera_seconds);
    }
    for (name, v) in [
        ("--min-fps", args.min_fps),
        ("--max-latency-ms", args.max_latency_ms),
        ("--max-round-trip-ms", args.max_round_trip_ms),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            anyhow::bail!("{name} {v}: give a finite value >= 0");
        }
    }
    let out = args.out.join("report.json");
    std::fs::create_dir_all(&args.out).with_context(|| format!("--out {}: cannot create it", args.out.display()))?;
    let rig = rig::Rig::load_or_builtin(&args.rig)?;
    println!("hil on rig {}: opening its devices", rig.name);
    let mut devs = devices::Devices::open(&rig, devices::sim::SimConfig::default())?;
    let options = devices::hil::HilOptions {
        camera_time: Duration::from_secs_f64(args.camera_seconds),
        min_fps: args.min_fps,
        max_latency_ms: args.max_latency_ms,
        max_round_trip_ms: args.max_round_trip_ms,
        ..Default::default()
    };
    let report = devices::hil::run(&mut devs, &rig, &options, &|s| println!("  {s}"));
    crate::sink::write_report(&out, &report)?;
    println!(
        "hil: camera {:.1} fps, {} dropped; projector latency {:.1} ms (jitter {:.1}); LEDs {} of {} bars seen, round trip {:.3} ms -> {}",
        report.camera.fps,
        report.camera.dropped,
        report.projector.latency_ms,
        report.projector.jitter_ms,
        report.leds.bars_seen,
        report.leds.bars,
        report.leds.round_trip_ms,
        out.display()
    );
    if report.passed {
        println!("hil: passed");
        Ok(ExitCode::SUCCESS)
    } else {
        for f in &report.failures {
            eprintln!("hil: FAILED: {f}");
        }
        Ok(ExitCode::from(2))
    }
}
