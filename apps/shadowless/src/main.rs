//! `shadowless`: the command-line tool of the shadowless workspace. Thin: it parses arguments,
//! calls the library crates and prints summaries.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod calibrate;
mod compensate;
mod content;
mod devices_cmd;
mod mask;
mod procam;
mod proxy;
mod render_cmd;
mod simulate;
mod sink;
mod touch_eval;
mod touchability;
mod universal;

/// Design, predict and build shadowless projection-mapping rigs with a micro-mirror array plate.
#[derive(Parser)]
#[command(version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Mirror a target into its printable proxy and check the placement.
    Proxy(proxy::Args),
    /// Compute the stray-light mask of a rig and write its print files.
    Mask(mask::Args),
    /// The universal mask against each image's optimal mask (the paper's Sec. 4.2.2).
    Universal(universal::Args),
    /// Simulate what the target shows and what the IR camera sees: the paper's experiments.
    Simulate(simulate::Args),
    /// The touch accuracy study (Sec. 4.4) on frames of the simulated rig.
    TouchEval(touch_eval::Args),
    /// The touch map of a rig: where on the target a touch can be told from a hover, per segment.
    Touchability(touchability::Args),
    /// Calibrate the projector and camera and find the proxy's pose (the rig's devices; simulated by default).
    Calibrate(calibrate::Args),
    /// The projector image that puts content on the target, from a calibration, and the predicted target.
    Render(render_cmd::Args),
    /// The projector image that makes the target show a content despite the plate's blur and stray light, judged in simulation.
    Compensate(compensate::Args),
    /// List the cameras, displays and serial ports this machine has.
    Devices(devices_cmd::ListArgs),
    /// Hardware-in-the-loop checks of a rig's devices (its `[devices]`; simulated by default).
    Hil(devices_cmd::HilArgs),
}

pub use simrig::prepare_scene;

/// The flux settings of `--element-mm` and `--node-stride`, checked before any work.
pub fn flux_config(element_mm: f64, node_stride: usize) -> anyhow::Result<optics::FluxConfig> {
    let config = optics::FluxConfig { element_mm, node_stride, ..optics::FluxConfig::default() };
    anyhow::Context::context(config.validate(), "--element-mm / --node-stride")?;
    Ok(config)
}

/// Peak resident memory of this process (Linux), for the summaries.
pub fn peak_memory() -> Option<String> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let kb: f64 = status.lines().find(|l| l.starts_with("VmHWM:"))?.split_whitespace().nth(1)?.parse().ok()?;
    Some(format!("{:.0} MiB", kb / 1024.0))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Proxy(args) => proxy::run(&args),
        Command::Mask(args) => mask::run(&args),
        Command::Universal(args) => universal::run(&args),
        Command::Simulate(args) => simulate::run(&args),
        Command::TouchEval(args) => touch_eval::run(&args),
        Command::Touchability(args) => touchability::run(&args),
        Command::Calibrate(args) => calibrate::run(&args),
        Command::Render(args) => render_cmd::run(&args),
        Command::Compensate(args) => compensate::run(&args),
        Command::Devices(args) => devices_cmd::list(&args),
        Command::Hil(args) => devices_cmd::hil(&args),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", base::message::one_line(e.chain().map(|c| c.to_string())));
            ExitCode::FAILURE
        }
    }
}
