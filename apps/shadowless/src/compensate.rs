//! `shadowless compensate`: the projector image that makes the target show a content despite
//! the plate's blur and stray light (the compensation crate), judged by the simulated plate
//! against the photometric image and a Wiener baseline (`simrig::compensate_experiment`).
//! Writes, as one folder (staged, then renamed into place), `metrics.json`
//! (`reports::CompensateReport`), per content `<name>-projector.png`, the predicted targets
//! and the side-by-side `<name>-compare.png`.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use simrig::{CompensateSettings, SimRig};

use crate::sink::{OutputSink, write_report};

/// Arguments of `shadowless compensate`.
#[derive(clap::Args)]
pub struct Args {
    /// Rig file (TOML), or the name of a built-in rig.
    #[arg(long, default_value = "paper-plane")]
    rig: String,
    /// The rig's `calibration.yaml` (from `shadowless calibrate`): compensate for the calibrated
    /// projector (its pinhole: the simulated projector has no distortion) instead of the rig's
    /// default projector.
    #[arg(long)]
    calibration: Option<PathBuf>,
    /// Content images (PNG or JPEG), comma-separated; each is compensated in turn.
    #[arg(long, value_delimiter = ',', required = true)]
    content: Vec<PathBuf>,
    /// FISTA iterations per frame.
    #[arg(long, default_value_t = 4)]
    iterations: usize,
    /// Projector pixels per cell side of the solve's grid.
    #[arg(long, default_value_t = 8)]
    cell_px: usize,
    /// Cells per side of a stray-light block (see `compensation::TransportConfig::block_cells`).
    #[arg(long, default_value_t = 6)]
    block_cells: usize,
    /// Which lit cell's reach sets the gain, as a quantile (0.02 for a plane; 0.1 for a curved
    /// proxy, whose grazing cells reach almost nothing).
    #[arg(long, default_value_t = 0.02)]
    reach_quantile: f32,
    /// Fraction of the reachable level kept free for sharpening: the gain is `1 - headroom` of
    /// the reach (see `compensation::SolverConfig::headroom`).
    #[arg(long, default_value_t = 0.1)]
    headroom: f32,
    /// Weigh each cell's error by the share of its light that is its own converging light
    /// (`compensation::SolverConfig::weight_by_control`; on by default).
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    weight_by_control: bool,
    /// The stray floor's quantile (0: no lift; see `compensation::SolverConfig::floor_quantile`).
    #[arg(long, default_value_t = 0.0)]
    floor_quantile: f32,
    /// Warm-started frames of each content before the one judged.
    #[arg(long, default_value_t = 6)]
    frames: usize,
    /// Closed-loop camera observations after the model-based frames (0: none); each is followed
    /// by `--frames` more frames solved with the model's error it measured.
    #[arg(long, default_value_t = 2)]
    closed_loop_steps: usize,
    /// Largest proxy surface element of the judging simulation (mm).
    #[arg(long, default_value_t = 2.0)]
    element_mm: f64,
    /// Exact evaluation every this many holes (judging simulation and stray transport).
    #[arg(long, default_value_t = 4)]
    node_stride: usize,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
}

pub fn run(args: &Args) -> Result<ExitCode> {
    let flux = crate::flux_config(args.element_mm, args.node_stride)?;
    if args.frames == 0 || args.frames > 1000 {
        bail!("--frames {}: give 1..=1000 frames (6 is the default)", args.frames);
    }
    let settings = CompensateSettings {
        solver: compensation::SolverConfig {
            iterations: args.iterations,
            floor_quantile: args.floor_quantile,
            reach_quantile: args.reach_quantile,
            headroom: args.headroom,
            weight_by_control: args.weight_by_control,
            ..Default::default()
        },
        transport: compensation::TransportConfig {
            cell_px: args.cell_px,
            block_cells: args.block_cells,
            ..Default::default()
        },
        frames: args.frames,
        closed_loop_steps: args.closed_loop_steps,
        ..Default::default()
    };
    if args.closed_loop_steps > 100 {
        bail!("--closed-loop-steps {}: give 0..=100 (2 is the default)", args.closed_loop_steps);
    }
    settings.solver.validate().context("--iterations / --headroom / --floor-quantile / --reach-quantile")?;
    settings.transport.validate().context("--cell-px / --block-cells")?;
    // Every content read, and the output folder checked, before any work.
    let mut contents = Vec::new();
    for path in &args.content {
        let img = mask::load_content_image_as(path, 512, mask::Encoding::Linear)
            .with_context(|| format!("--content {}", path.display()))?;
        let name = path.file_stem().map_or_else(|| "content".to_string(), |s| s.to_string_lossy().into_owned());
        if contents.iter().any(|(n, _): &(String, optics::LinearImage)| *n == name) {
            bail!("--content: two images named `{name}`; give each content once");
        }
        contents.push((name, img));
    }
    let staged = base::StagedDir::new(&args.out).context("--out")?;
    let (rig, scene) = crate::prepare_scene(&args.rig, None, &flux)?;
    let placed = rig.place()?;
    // A calibration must be of this rig and hold the projector's pose, checked before work.
    let calibrated = match &args.calibration {
        Some(path) => {
            let (_, lens) = calibration::Calibration::load_for_rig(path, &rig.name)?;
            Some(lens.pinhole)
        }
        None => None,
    };
    let sink = OutputSink { out: staged.path().to_path_buf() };
    let pb = crate::mask::bar_of("universal mask", "nodes");
    let mut sim = SimRig::new(&scene, flux, &pb)?;
    pb.0.finish_and_clear();
    if let Some(pinhole) = calibrated {
        sim.projector = simrig::Projector { pinhole, ..sim.projector };
    }
    let report = simrig::compensate_experiment(&sim, &rig.name, &placed, &rig.plate, &contents, &settings, &sink)?;
    write_report(&staged.path().join("metrics.json"), &report)?;
    staged.commit()?;
    let [u, w, c] = report.mean;
    if let Some(cl) = report.closed_loop_mean {
        println!("closed loop: mean PSNR {:.2} dB, SSIM {:.3}", cl.psnr_db, cl.ssim);
    }
    println!(
        "{}: mean over {} images: PSNR {:.2} / {:.2} / {:.2} dB, SSIM {:.3} / {:.3} / {:.3} (uncompensated / Wiener / compensated); gain {:.3}; wrote {}",
        rig.name,
        report.images.len(),
        u.psnr_db,
        w.psnr_db,
        c.psnr_db,
        u.ssim,
        w.ssim,
        c.ssim,
        report.gain,
        args.out.display()
    );
    Ok(ExitCode::SUCCESS)
}
