//! `shadowless mask`: the stray-light mask of a rig, and its print files.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use mask::files::{PrintConfig, Sheet};
use optics::{Content, PlateOptics, compute_fluxes, element_radiance};

/// Arguments of `shadowless mask`.
#[derive(clap::Args)]
pub struct Args {
    /// Rig file (TOML), or the name of a built-in rig.
    #[arg(long)]
    rig: String,
    /// A content image (PNG or JPEG) for the mask optimal for it; without it, the universal mask
    /// (uniform gray).
    #[arg(long)]
    content: Option<PathBuf>,
    /// Threshold at this lambda in [0, 1] instead of lambda*.
    #[arg(long)]
    lambda: Option<f64>,
    /// The plate model, overriding the rig's [optics]: `paper` (no refraction, perfect mirrors) or
    /// `physical` (glass 1.52, mirrors 0.87).
    #[arg(long)]
    preset: Option<Preset>,
    /// How content pixels become radiance: `linear` (sRGB-decoded, what a projector emits) or
    /// `display` (the pixel values, as the paper took them).
    #[arg(long, default_value = "linear")]
    encoding: EncodingArg,
    /// Largest proxy surface element (mm).
    #[arg(long, default_value_t = 2.0)]
    element_mm: f64,
    /// Exact evaluation every this many holes, interpolated between (1 = every hole).
    #[arg(long, default_value_t = 4)]
    node_stride: usize,
    /// Sheet size of the print PDF.
    #[arg(long, default_value = "a3")]
    sheet: SheetArg,
    /// Normalisation of the ratio.
    #[arg(long, default_value = "max")]
    normalisation: NormArg,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum Preset {
    Paper,
    Physical,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum EncodingArg {
    Linear,
    Display,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum SheetArg {
    A3,
    A4,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum NormArg {
    Max,
    Rank,
}

/// A progress bar behind the optics' progress trait.
pub struct Bar(pub ProgressBar);

impl optics::Progress for Bar {
    fn start(&self, total: u64) {
        self.0.set_length(total);
    }
    fn advance(&self, n: u64) {
        self.0.inc(n);
    }
}

pub fn bar(message: &str) -> Bar {
    bar_of(message, "nodes")
}

/// A progress bar counting `unit`s.
pub fn bar_of(message: &str, unit: &str) -> Bar {
    let pb = ProgressBar::new(0);
    pb.set_style(
        ProgressStyle::with_template(&format!(
            "{{msg}} [{{bar:40}}] {{pos}}/{{len}} {unit}, {{elapsed}} (eta {{eta}})"
        ))
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    pb.set_message(message.to_owned());
    Bar(pb)
}

pub fn run(args: &Args) -> Result<ExitCode> {
    let t0 = Instant::now();
    let staged = base::StagedDir::new(&args.out).context("--out")?;
    if let Some(l) = args.lambda {
        anyhow::ensure!((0.0..=1.0).contains(&l), "--lambda {l}: must lie in [0, 1] (1 = no mask)");
    }
    let paper: &dyn Fn(&geometry::Plate) -> PlateOptics = &PlateOptics::paper;
    let physical: &dyn Fn(&geometry::Plate) -> PlateOptics = &PlateOptics::physical;
    let optics = match args.preset {
        Some(Preset::Paper) => Some(paper),
        Some(Preset::Physical) => Some(physical),
        None => None,
    };
    let config = crate::flux_config(args.element_mm, args.node_stride)?;
    let content = match &args.content {
        Some(path) => {
            let encoding = match args.encoding {
                EncodingArg::Linear => mask::Encoding::Linear,
                EncodingArg::Display => mask::Encoding::Display,
            };
            let img = mask::load_content_image_as(path, 512, encoding).context("--content")?;
            mask::require_light(path, &img).context("--content")?;
            Some((path, img))
        }
        None => None,
    };
    let (rig, scene) = crate::prepare_scene(&args.rig, optics, &config)?;
    let optics = scene.optics();
    let (content_name, radiance) = match &content {
        Some((path, img)) => {
            (path.display().to_string(), element_radiance(scene.target(), scene.target_elements(), Content::Image(img)))
        }
        None => (
            "uniform gray (universal mask)".to_owned(),
            element_radiance(scene.target(), scene.target_elements(), Content::Uniform(0.5)),
        ),
    };
    let (nodes, active) = optics::flux_workload(&scene, &config);
    let pb = bar("flux");
    let flux = compute_fluxes(&scene, &[radiance], &config, &pb)?.remove(0);
    pb.0.finish();
    let t_flux = t0.elapsed();
    let normalisation = match args.normalisation {
        NormArg::Max => mask::Normalisation::Max,
        NormArg::Rank => mask::Normalisation::Rank,
    };
    let sol = mask::solve(&flux, normalisation, 0.01, args.lambda)?;
    let print = PrintConfig {
        sheet: match args.sheet {
            SheetArg::A3 => Sheet::A3,
            SheetArg::A4 => Sheet::A4,
        },
        ..PrintConfig::default()
    };
    let meta = reports::MaskMeta {
        rig: serde_json::json!({ "name": rig.name, "origin": rig.origin }),
        plate: serde_json::to_value(rig.plate)?,
        optics: serde_json::to_value(optics)?,
        flux: serde_json::to_value(config)?,
        placement: serde_json::json!({ "distance_mm": rig.placement.distance_mm, "rotation_deg": rig.placement.rotation_rad.to_array().map(f64::to_degrees), "offset_mm": rig.placement.offset_mm.to_array() }),
        content: content_name.clone(),
        normalisation: serde_json::to_value(normalisation)?,
        elements: scene.target_elements().len(),
        flux_seconds: t_flux.as_secs_f64(),
        nodes,
        active_elements: active,
        node_element_pairs_per_second: (nodes * active) as f64 / t_flux.as_secs_f64(),
        hole_element_pairs_per_second: (scene.holes().len() * active) as f64 / t_flux.as_secs_f64(),
    };
    let title = format!("shadowless mask, rig {}, lambda {:.2}", rig.name, sol.lambda);
    let t1 = Instant::now();
    let files = mask::files::write_mask_dir(staged.path(), scene.holes(), &flux, &sol, meta, &print, &title)?;
    staged.commit().context("--out")?;
    let t_files = t1.elapsed();
    println!("mask for rig {} ({})", rig.name, content_name);
    println!(
        "  {} holes x {} surface elements ({} facing the plate); flux in {:.1} s ({:.2e} hole x element pairs/s, exact at {} nodes), files in {:.1} s{}",
        scene.holes().len(),
        scene.target_elements().len(),
        active,
        t_flux.as_secs_f64(),
        (scene.holes().len() * active) as f64 / t_flux.as_secs_f64(),
        nodes,
        t_files.as_secs_f64(),
        crate::peak_memory().map(|m| format!("; peak memory {m}")).unwrap_or_default()
    );
    println!(
        "  lambda* = {:.2}, E(lambda*) = {:.4} (exact optimum {:.4}); mask at lambda = {:.2}: E = {:.4}, covers {:.1} % of the holes",
        sol.search.lambda_star,
        sol.search.energy_at_lambda_star().unwrap_or(f64::NAN),
        sol.search.exact_optimum_energy,
        sol.lambda,
        sol.energy,
        100.0 * sol.covered_fraction
    );
    println!(
        "  stray light kept {:.1} %, converging light kept {:.1} %",
        100.0 * sol.stray_after / sol.stray_before,
        100.0 * sol.converging_after / sol.converging_before
    );
    println!(
        "  wrote {}: mask.json, rho.png, energy.svg, mask-600dpi.png ({} x {} px), mask-print.pdf ({} sheets {:?}), mask-cut.svg",
        args.out.display(),
        files.png.width,
        files.png.height,
        files.pdf.sheets.len(),
        print.sheet
    );
    Ok(ExitCode::SUCCESS)
}
