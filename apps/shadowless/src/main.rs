//! `shadowless`: the command-line tool of the shadowless workspace. Thin: it parses arguments,
//! calls the library crates and prints summaries.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod mask;
mod proxy;
mod simulate;
mod touch_eval;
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
}

/// Load a rig, place its target, require its placement checks to pass, and prepare the optics
/// scene with the rig's plate model (or `optics(plate)` when given).
pub fn prepare_scene(
    spec: &str,
    optics: Option<&dyn Fn(&geometry::Plate) -> optics::PlateOptics>,
    flux: &optics::FluxConfig,
) -> anyhow::Result<(rig::Rig, optics::Scene)> {
    use anyhow::Context;
    let rig = rig::Rig::load_or_builtin(spec)?;
    let placed = rig.place()?;
    let report = geometry::check_placement(&placed.target, &placed.proxy, &rig.plate, &rig.placement, &rig.checks);
    report.as_result(&rig.checks).with_context(|| {
        format!(
            "rig {}: the placement fails its checks (run `shadowless proxy --rig {}` for the report)",
            rig.origin, rig.origin
        )
    })?;
    let optics = match optics {
        Some(f) => f(&rig.plate),
        None => {
            let (refractive_index, reflectance) = rig.optics.values();
            optics::PlateOptics { refractive_index, reflectance, ..optics::PlateOptics::paper(&rig.plate) }
        }
    };
    let scene =
        optics::Scene::new(rig.plate, optics, placed.target, flux).with_context(|| format!("rig {}", rig.origin))?;
    Ok((rig, scene))
}

/// The mean of the 5 x 5 pixels of an 8-bit `width`-wide image around continuous pixel
/// coordinates `px`; 0 where that window leaves the image.
pub fn mean_5x5(image: &[u8], width: usize, px: glam::DVec2) -> f64 {
    let height = image.len() / width.max(1);
    let (x, y) = (px.x.floor() as i64, px.y.floor() as i64);
    if x < 2 || y < 2 || x + 2 >= width as i64 || y + 2 >= height as i64 {
        return 0.0;
    }
    let (x, y) = (x as usize, y as usize);
    (y - 2..=y + 2).flat_map(|j| (x - 2..=x + 2).map(move |i| image[j * width + i] as f64)).sum::<f64>() / 25.0
}

/// How many frames the simulated background is averaged over, as one records it at setup
/// (half a second at 120 fps): it flat-fields every frame, and the detector takes its edges as
/// the proxy's own (`touch::DetectorConfig::background_edge_factor`), so its noise should be
/// well under a frame's (an eighth, here).
pub const BACKGROUND_FRAMES: u64 = 64;

/// The background frame of `radiance` (no hand): the mean of [`BACKGROUND_FRAMES`] noisy
/// exposures, seeded from `seed`, and the camera's noise measured from them as at setup
/// (`touch::NoiseModel::fit`, photon transfer), which knows nothing of the simulated camera.
/// The fit can fail (a scene of one brightness) where the mean is still good.
pub fn background_frame(
    ir: &simrig::IrRig<'_>,
    radiance: &[f32],
    seed: u64,
) -> anyhow::Result<(Vec<u8>, touch::Result<touch::NoiseModel>)> {
    let (w, h) = (ir.camera.pinhole.width, ir.camera.pinhole.height);
    let frames: Vec<Vec<u8>> =
        (0..BACKGROUND_FRAMES).map(|k| ir.expose(radiance, base::seed::background(seed, k))).collect();
    let views: Vec<touch::Frame<'_>> = frames.iter().map(|p| touch::Frame { width: w, height: h, pixels: p }).collect();
    let noise = touch::NoiseModel::fit("background frames", &views);
    Ok((touch::OwnedFrame::mean("background", &views)?.pixels, noise))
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
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
