//! `shadowless simulate`: the paper's experiments on the simulated rig. The experiments are
//! `simrig`'s; this parses, loads the content, calls, and writes the reports, the images (through
//! [`OutputSink`]) and the mask pictures.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use optics::{Scene, TargetView};
use simrig::{SimRig, Sink};

use crate::content::ContentImage;
use crate::sink::{OutputSink, write_report};

/// Arguments of `shadowless simulate`.
#[derive(clap::Args)]
pub struct Args {
    /// Rig file (TOML), or the name of a built-in rig.
    #[arg(long, default_value = "paper-plane")]
    rig: String,
    /// The experiment: `table1` (checker: peak luminance, ANSI contrast), `hand` (shadow
    /// retention), `fig6` (a 10 mm dot: ratio map, masks for this target and for a 50 mm square,
    /// the dot seen with each), `fig8` (a content image at lambda = 1, lambda*, 0.1), `ir` (the IR
    /// camera's frames of the proxy: no hand, a two-finger touch, a 10 mm hover; Fig. 12),
    /// `appearance` (a content image on the target: along the plate normal, through a virtual
    /// camera, and in preview mode, timed), `psf` (a 5 x 5 dot pattern through the universal
    /// mask: each dot's point spread function; Fig. 11a), `fig9` (the universal mask against
    /// each natural image's optimal mask: energies and masks).
    #[arg(long)]
    experiment: Experiment,
    /// Folder of content images for `fig9` (the nine built-in natural images, those of
    /// `fixtures/natural`, when left out).
    #[arg(long)]
    images: Option<PathBuf>,
    /// Content image for `fig8` and `appearance` (the built-in `astronaut.png` when left out).
    #[arg(long)]
    content: Option<PathBuf>,
    /// Largest proxy surface element (mm).
    #[arg(long, default_value_t = 2.0)]
    element_mm: f64,
    /// Exact evaluation every this many holes.
    #[arg(long, default_value_t = 4)]
    node_stride: usize,
    /// Plate samples per side of the IR gather (`ir`; 20, the default, gives 400 samples).
    #[arg(long)]
    plate_samples: Option<usize>,
    /// With `ir`: a segment map (JSON) of the target mesh, and ...
    #[arg(long)]
    segments: Option<PathBuf>,
    /// ... the segment to touch with one finger, at points spread over what the IR camera sees
    /// of it, each touch followed by a 10 mm hover of the same hand: writes the frame sequence
    /// `ir-segment/` for `shadowless-touch` (each touch's frames, hover frames and truth in
    /// ir.json's `segment_touch`).
    #[arg(long, requires = "segments")]
    touch_segment: Option<String>,
    /// Seed of the IR camera noise and the plate sample jitter.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Pixels along the longer side of the images.
    #[arg(long, default_value_t = 512)]
    pixels: usize,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum Experiment {
    Table1,
    Hand,
    Fig6,
    Fig8,
    Ir,
    Appearance,
    Psf,
    Fig9,
}

impl Experiment {
    fn name(self) -> &'static str {
        match self {
            Experiment::Table1 => "table1",
            Experiment::Hand => "hand",
            Experiment::Fig6 => "fig6",
            Experiment::Fig8 => "fig8",
            Experiment::Ir => "ir",
            Experiment::Appearance => "appearance",
            Experiment::Psf => "psf",
            Experiment::Fig9 => "fig9",
        }
    }
}

/// The most pixels along an image's longer side (`--pixels`): 4096 makes 16-megapixel images.
const MAX_PIXELS: usize = 4096;

/// Everything checked before any work: ranges, and options the experiment does not use.
fn validate(args: &Args) -> Result<()> {
    if !(16..=MAX_PIXELS).contains(&args.pixels) {
        bail!(
            "--pixels {}: images take 16 to {MAX_PIXELS} pixels along their longer side (512 is the default)",
            args.pixels
        );
    }
    crate::flux_config(args.element_mm, args.node_stride)?;
    let name = args.experiment.name();
    let unused = |flag: &str, given: bool, users: &str| -> Result<()> {
        if given {
            bail!("{flag} is for {users}; `{name}` does not use it (leave it out)");
        }
        Ok(())
    };
    use Experiment::*;
    unused(
        "--content",
        args.content.is_some() && !matches!(args.experiment, Fig8 | Appearance),
        "fig8 and appearance",
    )?;
    unused("--images", args.images.is_some() && !matches!(args.experiment, Fig9), "fig9")?;
    unused("--segments", args.segments.is_some() && !matches!(args.experiment, Ir), "ir")?;
    unused("--plate-samples", args.plate_samples.is_some() && !matches!(args.experiment, Ir), "ir")?;
    if let Some(p) = &args.images {
        anyhow::ensure!(p.is_dir(), "--images {}: no such folder", p.display());
    }
    if let Some(p) = &args.segments {
        anyhow::ensure!(p.is_file(), "--segments {}: no such file", p.display());
    }
    Ok(())
}

pub fn run(args: &Args) -> Result<ExitCode> {
    validate(args)?;
    let content = ContentImage::file_or_builtin(args.content.as_deref(), "astronaut.png", "--content")?;
    let staged = base::StagedDir::new(&args.out).context("--out")?;
    let out = staged.path();
    let t0 = Instant::now();
    let flux = crate::flux_config(args.element_mm, args.node_stride)?;
    let (rig, scene) = crate::prepare_scene(&args.rig, None, &flux)?;
    let view = TargetView::of(scene.target(), args.pixels);
    let sink = OutputSink { out: out.to_owned() };
    let report = |name: &str| out.join(format!("{name}.json"));
    match args.experiment {
        Experiment::Table1 => {
            let r = simrig::table1_experiment(&scene, &rig.name, flux, &view, &sink)?;
            write_report(&report("table1"), &r)?;
        }
        Experiment::Hand => {
            let r = simrig::hand_experiment(&scene, &rig.name, flux, &view, &sink)?;
            write_report(&report("hand"), &r)?;
        }
        Experiment::Fig6 => {
            // The second mask: the same dot on the 50 mm square (the same plate, so the same holes).
            let (_, small) = crate::prepare_scene("square-50", Some(&|_| scene.optics()), &flux)?;
            let (r, rho) = simrig::fig6_experiment(&scene, &small, &rig.name, flux, &view, &sink)?;
            mask::files::write_ratio_png(&out.join("fig6-rho.png"), scene.holes(), &rho.ratio, &rho.lit, 2.0)?;
            write_report(&report("fig6"), &r)?;
        }
        Experiment::Fig8 => {
            let img = content.load(512, mask::Encoding::Linear).context("--content")?;
            let (r, curve) = simrig::fig8_experiment(&scene, &rig.name, &img, &content.describe(), flux, &view, &sink)?;
            mask::files::write_energy_svg(&out.join("fig8-energy.svg"), &curve, r.lambda_star, "E(lambda)")?;
            write_report(&report("fig8"), &r)?;
            println!("  images in {}", args.out.display());
        }
        Experiment::Appearance => {
            let img = content.load(512, mask::Encoding::Linear).context("--content")?;
            let r = simrig::appearance_experiment(
                &scene,
                &args.rig,
                &img,
                &content.describe(),
                args.pixels,
                &view,
                flux,
                &sink,
            )?;
            write_report(&report("appearance"), &r)?;
        }
        Experiment::Psf => {
            let open = {
                let pb = sink.phase("simulate", "nodes");
                SimRig::new(&scene, flux, &*pb)?.open
            };
            let r = simrig::psf_experiment(&scene, &rig.name, &open, args.seed, &sink)?;
            write_report(&report("psf"), &r)?;
        }
        Experiment::Fig9 => {
            let mut images = Vec::new();
            for image in crate::content::images_in(args.images.as_deref()).context("--images")? {
                images.push((image.file_name(), image.load(512, mask::Encoding::Display).context("--images")?));
            }
            let (r, masks) = simrig::fig9_experiment(&scene, &rig.name, &images, &flux, &sink)?;
            let preview = |file: &str, m: &mask::Mask| {
                mask::files::write_mask_preview_png(&out.join(file), scene.holes(), m, 0.5)
            };
            preview(&r.universal_mask, &masks.universal)?;
            for (row, m) in r.images.iter().zip(&masks.optimal) {
                preview(&row.optimal_mask, m)?;
            }
            let names: Vec<String> = r
                .images
                .iter()
                .map(|i| i.image.rsplit_once('.').map_or(i.image.as_str(), |s| s.0).to_owned())
                .collect();
            let eu: Vec<f64> = r.images.iter().map(|i| i.universal_energy).collect();
            let eo: Vec<f64> = r.images.iter().map(|i| i.optimal_energy).collect();
            mask::files::write_pair_bars_svg(
                &out.join(&r.chart),
                "E per image: universal mask against the image's optimal mask (lower is better)",
                &names,
                [("universal", &eu), ("optimal", &eo)],
            )?;
            write_report(&report("fig9"), &r)?;
        }
        Experiment::Ir => {
            let r = run_ir(&scene, &rig, args, &sink)?;
            write_report(&report("ir"), &r)?;
        }
    }
    staged.commit().context("--out")?;
    println!("  {:.1} s; wrote {}", t0.elapsed().as_secs_f64(), args.out.display());
    Ok(ExitCode::SUCCESS)
}

/// The `ir` experiment ([`simrig::ir_experiment`]), with the segment study when asked for (its
/// frames go to a fresh folder: the output folder is written as a whole).
fn run_ir(scene: &Scene, rig: &rig::Rig, args: &Args, sink: &OutputSink) -> Result<reports::IrReport> {
    let segment = match (&args.segments, &args.touch_segment) {
        (Some(path), Some(name)) => {
            let segments = geometry::SegmentMap::load(path, scene.target().triangles.len())?;
            // The study's frames are for the default detector and tracker.
            let (detector, tracker) = (touch::DetectorConfig::default(), touch::TrackerConfig::default());
            Some(simrig::SegmentStudy {
                segments,
                name: name.clone(),
                reach: simrig::DetectorReach {
                    clear_px: detector.border_px.max(0) as usize,
                    min_background: detector.min_background,
                },
                down_frames: tracker.down_frames as usize,
                up_frames: tracker.up_frames as usize,
            })
        }
        _ => None,
    };
    let gather =
        optics::GatherConfig { plate_samples: args.plate_samples.unwrap_or(20), seed: args.seed, ..Default::default() };
    let config = simrig::IrExperiment { gather, seed: args.seed, segment };
    Ok(simrig::ir_experiment(scene, rig, &config, sink)?)
}
