//! `shadowless universal`: the paper's Sec. 4.2.2 experiment: the universal mask (uniform gray)
//! against the mask optimal for each content image, on one rig.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result};
use optics::{Content, FluxConfig, compute_fluxes, element_radiance};

/// Arguments of `shadowless universal`.
#[derive(clap::Args)]
pub struct Args {
    /// Rig file (TOML), or the name of a built-in rig.
    #[arg(long, default_value = "paper-plane")]
    rig: String,
    /// Folder of content images (PNG, JPEG); every image in it is used (the nine natural images
    /// of the source tree's `fixtures/natural` when left out).
    #[arg(long)]
    images: Option<PathBuf>,
    /// How pixels become radiance: `display` (the pixel values, as the paper took them) or `linear`.
    #[arg(long, default_value = "display")]
    encoding: String,
    /// Largest proxy surface element (mm).
    #[arg(long, default_value_t = 2.0)]
    element_mm: f64,
    /// Exact evaluation every this many holes.
    #[arg(long, default_value_t = 4)]
    node_stride: usize,
    /// Output folder (universal.json).
    #[arg(long)]
    out: PathBuf,
}

/// The experiment's result: the universal mask and, per image, its optimal mask and both energies.
pub struct Outcome {
    /// The universal mask (uniform gray).
    pub universal: mask::MaskSolution,
    /// `(image file name, optimal solution, E of the universal mask on that image)`.
    pub images: Vec<(String, mask::MaskSolution, f64)>,
}

/// The content images (PNG, JPEG) of a folder, sorted by name.
pub fn image_paths(dir: &std::path::Path) -> Result<Vec<PathBuf>> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("{}: cannot list the image folder", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| matches!(e.to_ascii_lowercase().as_str(), "png" | "jpg" | "jpeg"))
        })
        .collect();
    paths.sort();
    anyhow::ensure!(!paths.is_empty(), "{}: no PNG or JPEG images in the folder", dir.display());
    Ok(paths)
}

/// Fluxes of uniform gray and of each image in one pass, then the universal mask against each
/// image's optimal mask.
pub fn experiment(
    scene: &optics::Scene,
    paths: &[PathBuf],
    encoding: mask::Encoding,
    config: &FluxConfig,
) -> Result<Outcome> {
    let mut sets = vec![element_radiance(scene.target(), scene.target_elements(), Content::Uniform(0.5))];
    for p in paths {
        let img = mask::load_content_image_as(p, 512, encoding)?;
        sets.push(element_radiance(scene.target(), scene.target_elements(), Content::Image(&img)));
    }
    let pb = crate::mask::bar("flux");
    let fluxes = compute_fluxes(scene, &sets, config, &pb)?;
    pb.0.finish();
    let universal = mask::solve(&fluxes[0], mask::Normalisation::Max, 0.01, None)?;
    let mut images = Vec::new();
    for (p, flux) in paths.iter().zip(&fluxes[1..]) {
        let optimal = mask::solve(flux, mask::Normalisation::Max, 0.01, None)?;
        let eu = mask::energy_of(flux, &universal.mask);
        let name = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        images.push((name, optimal, eu));
    }
    Ok(Outcome { universal, images })
}

pub fn run(args: &Args) -> Result<ExitCode> {
    let t0 = Instant::now();
    let encoding = match args.encoding.as_str() {
        "display" => mask::Encoding::Display,
        "linear" => mask::Encoding::Linear,
        other => anyhow::bail!("--encoding {other:?}: use `display` or `linear`"),
    };
    let config = FluxConfig { element_mm: args.element_mm, node_stride: args.node_stride, ..FluxConfig::default() };
    let (rig, scene) = crate::prepare_scene(&args.rig, None, &config)?;
    let paths = image_paths(&args.images.clone().unwrap_or_else(|| fixtures::path("natural")))?;
    let Outcome { universal, images } = experiment(&scene, &paths, encoding, &config)?;
    let mut rows = Vec::new();
    let (mut su, mut so) = (0.0, 0.0);
    println!(
        "universal mask (lambda* = {:.2}) against each image's optimal mask, rig {}:",
        universal.search.lambda_star, rig.name
    );
    for (name, optimal, eu) in &images {
        println!(
            "  {name:<16} universal E = {eu:.4}, optimal E = {:.4} (lambda* {:.2}), universal/optimal = {:.4}",
            optimal.energy,
            optimal.search.lambda_star,
            eu / optimal.energy
        );
        rows.push(serde_json::json!({"image": name, "universal_energy": eu, "optimal_energy": optimal.energy, "optimal_lambda": optimal.search.lambda_star}));
        su += eu;
        so += optimal.energy;
    }
    let n = images.len() as f64;
    println!(
        "  mean: universal {:.4}, optimal {:.4} (the paper: 0.661 and 0.656); {:.1} s",
        su / n,
        so / n,
        t0.elapsed().as_secs_f64()
    );
    let report = reports::UniversalReport {
        rig: rig.name.clone(),
        encoding: args.encoding.clone(),
        flux: serde_json::to_value(config)?,
        universal_lambda: universal.search.lambda_star,
        universal_energy_gray: universal.energy,
        images: rows,
        mean_universal_energy: su / n,
        mean_optimal_energy: so / n,
        seconds: t0.elapsed().as_secs_f64(),
    };
    crate::sink::write_report(&args.out.join("universal.json"), &report)?;
    println!("  wrote {}", args.out.join("universal.json").display());
    Ok(ExitCode::SUCCESS)
}
