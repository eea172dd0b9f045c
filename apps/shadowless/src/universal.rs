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
    /// Folder of content images (PNG, JPEG); every image in it is used (the nine built-in
    /// natural images, those of `fixtures/natural`, when left out).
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

/// Fluxes of uniform gray and of each image in one pass, then the universal mask against each
/// image's optimal mask.
pub fn experiment(
    scene: &optics::Scene,
    images: &[(String, optics::LinearImage)],
    config: &FluxConfig,
) -> Result<Outcome> {
    let mut sets = vec![element_radiance(scene.target(), scene.target_elements(), Content::Uniform(0.5))];
    for (_, img) in images {
        sets.push(element_radiance(scene.target(), scene.target_elements(), Content::Image(img)));
    }
    let pb = crate::mask::bar("flux");
    let fluxes = compute_fluxes(scene, &sets, config, &pb)?;
    pb.0.finish();
    let universal = mask::solve(&fluxes[0], mask::Normalisation::Max, 0.01, None)?;
    let mut rows = Vec::new();
    for ((name, _), flux) in images.iter().zip(&fluxes[1..]) {
        let optimal = mask::solve(flux, mask::Normalisation::Max, 0.01, None)?;
        let eu = mask::energy_of(flux, &universal.mask);
        rows.push((name.clone(), optimal, eu));
    }
    Ok(Outcome { universal, images: rows })
}

pub fn run(args: &Args) -> Result<ExitCode> {
    let t0 = Instant::now();
    let staged = base::StagedDir::new(&args.out).context("--out")?;
    let encoding = match args.encoding.as_str() {
        "display" => mask::Encoding::Display,
        "linear" => mask::Encoding::Linear,
        other => anyhow::bail!("--encoding {other:?}: use `display` or `linear`"),
    };
    let config = crate::flux_config(args.element_mm, args.node_stride)?;
    let mut loaded = Vec::new();
    for image in crate::content::images_in(args.images.as_deref()).context("--images")? {
        loaded.push((image.file_name(), image.load(512, encoding).context("--images")?));
    }
    let (rig, scene) = crate::prepare_scene(&args.rig, None, &config)?;
    let Outcome { universal, images } = experiment(&scene, &loaded, &config)?;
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
    crate::sink::write_report(&staged.path().join("universal.json"), &report)?;
    staged.commit().context("--out")?;
    println!("  wrote {}", args.out.join("universal.json").display());
    Ok(ExitCode::SUCCESS)
}
