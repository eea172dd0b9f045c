//! `shadowless simulate`: the paper's projection experiments on the simulated rig.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Result;
use optics::{
    Appearance, AppearanceConfig, Content, FluxConfig, Scene, TargetView, element_radiance, target_appearance,
};
use simrig::{HandPose, SimRig};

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
    /// Folder of content images for `fig9`.
    #[arg(long, default_value = "fixtures/natural")]
    images: PathBuf,
    /// Content image for `fig8` and `appearance`.
    #[arg(long, default_value = "fixtures/natural/astronaut.png")]
    content: PathBuf,
    /// Largest proxy surface element (mm).
    #[arg(long, default_value_t = 2.0)]
    element_mm: f64,
    /// Exact evaluation every this many holes.
    #[arg(long, default_value_t = 4)]
    node_stride: usize,
    /// Plate samples per side of the IR gather (`ir`; 20 gives 400 samples).
    #[arg(long, default_value_t = 20)]
    plate_samples: usize,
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

pub fn run(args: &Args) -> Result<ExitCode> {
    let t0 = Instant::now();
    let flux = FluxConfig { element_mm: args.element_mm, node_stride: args.node_stride, ..FluxConfig::default() };
    let (rig, scene) = crate::prepare_scene(&args.rig, None, &flux)?;
    let view = TargetView::of(&scene.target, args.pixels);
    let pb = crate::mask::bar("simulate");
    match args.experiment {
        Experiment::Table1 => {
            let sim = SimRig::new(&scene, flux, &pb)?;
            let (c, [normal, no_mask, mask]) = sim.table1(&pb)?;
            pb.0.finish_and_clear();
            for (name, l) in [("normal", &c.normal), ("no_mask", &c.no_mask), ("mask", &c.mask)] {
                write_luminance(&args.out.join(format!("table1-{name}.png")), &scene, l, &view, flux.element_mm)?;
            }
            let json = serde_json::json!({
                "rig": rig.name,
                "normal": normal, "no_mask": no_mask, "mask": mask,
                "paper": {
                    "normal": {"peak_luminance": 1.0, "ansi_contrast": 43.0},
                    "no_mask": {"peak_luminance": 35.6 / 220.0, "ansi_contrast": 3.0},
                    "mask": {"peak_luminance": 11.5 / 220.0, "ansi_contrast": 9.0},
                },
                "note": "luminance relative to normal-projection white; the model has no ambient light, so normal projection's contrast is the projector's 1 / black level",
                "flux": flux,
                "seconds": t0.elapsed().as_secs_f64(),
            });
            write_json(&args.out.join("table1.json"), &json)?;
            println!("table 1 on rig {} (luminance relative to normal-projection white):", rig.name);
            for (name, m, paper) in [
                ("normal", normal, (1.0, 43.0)),
                ("no mask", no_mask, (35.6 / 220.0, 3.0)),
                ("mask", mask, (11.5 / 220.0, 9.0)),
            ] {
                println!(
                    "  {name:<8} peak luminance {:.3} (paper {:.3}), ANSI contrast {:.1}:1 (paper {:.0}:1)",
                    m.peak_luminance, paper.0, m.ansi_contrast, paper.1
                );
            }
        }
        Experiment::Hand => {
            let sim = SimRig::new(&scene, flux, &pb)?;
            let hand = sim.hand_at_centre(HandPose::Touching);
            let (with, without, region, [rn, rs, rm]) = sim.hand(&hand, &pb)?;
            pb.0.finish_and_clear();
            for (name, w, wo) in [
                ("normal", &with.normal, &without.normal),
                ("no_mask", &with.no_mask, &without.no_mask),
                ("mask", &with.mask, &without.mask),
            ] {
                write_luminance(&args.out.join(format!("hand-{name}.png")), &scene, w, &view, flux.element_mm)?;
                write_luminance(&args.out.join(format!("nohand-{name}.png")), &scene, wo, &view, flux.element_mm)?;
            }
            let region_f: Vec<f64> = region.iter().map(|r| f64::from(u8::from(*r))).collect();
            write_luminance(&args.out.join("hand-shadow-region.png"), &scene, &region_f, &view, flux.element_mm)?;
            let json = serde_json::json!({
                "rig": rig.name,
                "pose": "touching the target's centre, arm from -y",
                "shadow_region_mm2": rn.region_mm2,
                "shadow_retention": {"normal": rn.retention, "no_mask": rs.retention, "mask": rm.retention},
                "capsules": hand.capsules.iter().map(|c| serde_json::json!({"a": c.a.to_array(), "b": c.b.to_array(), "radius_mm": c.radius})).collect::<Vec<_>>(),
                "flux": flux,
                "seconds": t0.elapsed().as_secs_f64(),
            });
            write_json(&args.out.join("hand.json"), &json)?;
            println!(
                "hand on rig {}: shadow region {:.0} mm^2; light kept in it: normal projection {:.3}, shadowless {:.3}, with the universal mask {:.3}",
                rig.name, rn.region_mm2, rn.retention, rs.retention, rm.retention
            );
        }
        Experiment::Fig6 => {
            // The dot: a white 10 mm circle at the centre of the target's surface coordinates.
            let extent_of = |t: &optics::Scene| t.target.aabb().map_or(1.0, |b| b.size().x.max(b.size().y).max(1e-9));
            let extent = extent_of(&scene);
            let dot = |t: &optics::Scene| -> Vec<f32> {
                let extent = extent_of(t);
                optics::surface_uv(&t.target, &t.target_elements)
                    .into_iter()
                    .map(|(u, v)| f32::from(u8::from(((u - 0.5).hypot(v - 0.5)) * extent <= 5.0)))
                    .collect()
            };
            let l = dot(&scene);
            let fl = optics::compute_fluxes(&scene, std::slice::from_ref(&l), &flux, &pb)?.remove(0);
            let first = mask::solve(&fl, mask::Normalisation::Max, 0.01, Some(0.0))?;
            let lit: Vec<bool> = fl.stray.iter().zip(&fl.converging).map(|(s, c)| *s > 0.0 || *c > 0.0).collect();
            mask::files::write_ratio_png(&args.out.join("fig6-rho.png"), &scene.holes, &first.ratio, &lit, 2.0)?;
            // The second mask: the same dot on the 50 mm square (the same plate, so the same holes).
            let (_, small) = crate::prepare_scene("square-50", Some(&|_| scene.optics), &flux)?;
            let fl50 = optics::compute_fluxes(&small, &[dot(&small)], &flux, &pb)?.remove(0);
            let second = mask::solve(&fl50, mask::Normalisation::Max, 0.01, Some(0.0))?;
            let open_of = |m: &mask::Mask| (0..scene.holes.len()).map(|i| !m.covered(i)).collect::<Vec<bool>>();
            let config = AppearanceConfig { flux, idealised: false };
            let mut rows = Vec::new();
            let mut gain = 1.0;
            for (name, open) in
                [("no_mask", None), ("mask200", Some(open_of(&first.mask))), ("mask50", Some(open_of(&second.mask)))]
            {
                let app = target_appearance(&scene, &l, open.as_deref(), None, &config, &pb)?;
                if name == "no_mask" {
                    // Gain for visible stray light: the no-mask stray's 99th percentile shows as white.
                    let mut st = app.stray.clone();
                    st.sort_by(f32::total_cmp);
                    gain = 1.0 / (st[st.len() * 99 / 100] as f64).max(1e-12);
                }
                let total: Vec<f64> = app.total().map(|v| v * gain).collect();
                write_luminance(&args.out.join(format!("fig6-{name}.png")), &scene, &total, &view, flux.element_mm)?;
                // Stray light inside and outside the central 50 mm of the target (surface coordinates).
                let (mut inside, mut outside) = (0.0, 0.0);
                for ((e, s), (u, v)) in scene
                    .target_elements
                    .iter()
                    .zip(&app.stray)
                    .zip(optics::surface_uv(&scene.target, &scene.target_elements))
                {
                    let f = *s as f64 * e.area;
                    if ((u - 0.5).abs() * extent <= 25.0) && ((v - 0.5).abs() * extent <= 25.0) {
                        inside += f
                    } else {
                        outside += f
                    }
                }
                rows.push(serde_json::json!({"condition": name, "image": format!("fig6-{name}.png"), "stray_inside_50mm": inside, "stray_outside_50mm": outside, "converging_flux": app.converging_flux}));
            }
            pb.0.finish_and_clear();
            write_json(
                &args.out.join("fig6.json"),
                &serde_json::json!({
                    "rig": rig.name, "dot_diameter_mm": 10.0,
                    "mask200_covered_fraction": first.covered_fraction, "mask50_covered_fraction": second.covered_fraction,
                    "conditions": rows, "note": "images share one gain, set so the no-mask stray light is visible",
                }),
            )?;
            println!(
                "fig6 on rig {}: masks at lambda = 0 cover {:.1} % (this target) and {:.1} % (50 mm square) of the holes",
                rig.name,
                100.0 * first.covered_fraction,
                100.0 * second.covered_fraction
            );
            for r in &rows {
                println!(
                    "  {:<8} stray inside the central 50 mm {:.3e}, outside {:.3e}",
                    r["condition"].as_str().unwrap_or(""),
                    r["stray_inside_50mm"].as_f64().unwrap_or(f64::NAN),
                    r["stray_outside_50mm"].as_f64().unwrap_or(f64::NAN)
                );
            }
        }
        Experiment::Fig8 => {
            let img = mask::load_content_image_as(&args.content, 512, mask::Encoding::Linear)?;
            let l = element_radiance(&scene.target, &scene.target_elements, Content::Image(&img));
            let fl = optics::compute_fluxes(&scene, std::slice::from_ref(&l), &flux, &pb)?.remove(0);
            let sol = mask::solve(&fl, mask::Normalisation::Max, 0.01, None)?;
            let config = AppearanceConfig { flux, idealised: false };
            let mut rows = Vec::new();
            // Normalise all images by the stray-free appearance's brightest 1 %.
            let free = target_appearance(&scene, &l, None, None, &config, &pb)?;
            let mut sorted: Vec<f32> = free.converging.clone();
            sorted.sort_by(f32::total_cmp);
            let gain = 1.0 / sorted[(sorted.len() * 99) / 100].max(1e-12) as f64;
            let conv: Vec<f64> = free.converging.iter().map(|v| *v as f64 * gain).collect();
            write_luminance(&args.out.join("fig8-target.png"), &scene, &conv, &view, flux.element_mm)?;
            for (name, lambda) in [("lambda1", 1.0), ("lambda_star", sol.lambda_star), ("lambda0.1", 0.1)] {
                let s = mask::solve_at(&fl, sol.ratio.clone(), lambda)?;
                let open: Vec<bool> = (0..scene.holes.len()).map(|i| !s.mask.covered(i)).collect();
                let app = target_appearance(&scene, &l, Some(&open), None, &config, &pb)?;
                let total: Vec<f64> = app.total().map(|v| v * gain).collect();
                write_luminance(&args.out.join(format!("fig8-{name}.png")), &scene, &total, &view, flux.element_mm)?;
                rows.push(
                    serde_json::json!({"image": format!("fig8-{name}.png"), "lambda": lambda, "energy": s.energy}),
                );
            }
            pb.0.finish_and_clear();
            mask::files::write_energy_svg(&args.out.join("fig8-energy.svg"), &sol.curve, sol.lambda_star, "E(lambda)")?;
            write_json(
                &args.out.join("fig8.json"),
                &serde_json::json!({"content": args.content, "lambda_star": sol.lambda_star, "images": rows}),
            )?;
            println!("fig8 on rig {}: lambda* = {:.2}; images in {}", rig.name, sol.lambda_star, args.out.display());
        }
        Experiment::Appearance => {
            pb.0.finish_and_clear();
            let json = run_appearance(&scene, &rig, args, &view, flux)?;
            write_json(&args.out.join("appearance.json"), &json)?;
        }
        Experiment::Psf => {
            let sim = SimRig::new(&scene, flux, &pb)?;
            pb.0.finish_and_clear();
            let json = run_psf(&scene, &rig.name, &sim.open, args)?;
            write_json(&args.out.join("psf.json"), &json)?;
        }
        Experiment::Fig9 => {
            pb.0.finish_and_clear();
            let paths = crate::universal::image_paths(&args.images)?;
            let out = crate::universal::experiment(&scene, &paths, mask::Encoding::Display, &flux)?;
            mask::files::write_mask_preview_png(
                &args.out.join("fig9-universal.png"),
                &scene.holes,
                &out.universal.mask,
                0.5,
            )?;
            let mut rows = Vec::new();
            let (mut names, mut eu, mut eo) = (Vec::new(), Vec::new(), Vec::new());
            for (name, optimal, e) in &out.images {
                let stem = name.rsplit_once('.').map_or(name.as_str(), |s| s.0).to_owned();
                let file = format!("fig9-optimal-{stem}.png");
                mask::files::write_mask_preview_png(&args.out.join(&file), &scene.holes, &optimal.mask, 0.5)?;
                rows.push(serde_json::json!({"image": name, "universal_energy": e, "optimal_energy": optimal.energy,
                    "optimal_lambda": optimal.lambda_star, "optimal_mask": file}));
                names.push(stem);
                eu.push(*e);
                eo.push(optimal.energy);
            }
            mask::files::write_pair_bars_svg(
                &args.out.join("fig9-energy.svg"),
                "E per image: universal mask against the image's optimal mask (lower is better)",
                &names,
                [("universal", &eu), ("optimal", &eo)],
            )?;
            let n = eu.len().max(1) as f64;
            let (mu, mo) = (eu.iter().sum::<f64>() / n, eo.iter().sum::<f64>() / n);
            println!("fig9 on rig {}: mean E universal {mu:.4}, optimal {mo:.4} (the paper: 0.661, 0.656)", rig.name);
            write_json(
                &args.out.join("fig9.json"),
                &serde_json::json!({
                    "rig": rig.name, "encoding": "display", "universal_lambda": out.universal.lambda_star,
                    "universal_mask": "fig9-universal.png", "images": rows, "chart": "fig9-energy.svg",
                    "mean_universal_energy": mu, "mean_optimal_energy": mo,
                    "paper": {"mean_universal_energy": 0.661, "mean_optimal_energy": 0.656},
                }),
            )?;
        }
        Experiment::Ir => {
            pb.0.finish_and_clear();
            let report = run_ir(&scene, &rig, args)?;
            crate::sink::write_report(&args.out.join("ir.json"), &report)?;
        }
    }
    println!("  {:.1} s; wrote {}", t0.elapsed().as_secs_f64(), args.out.display());
    Ok(ExitCode::SUCCESS)
}

fn write_json(path: &Path, v: &serde_json::Value) -> Result<()> {
    let bytes = serde_json::to_vec_pretty(v)?;
    base::write_atomic(path, |w| w.write_all(&bytes))?;
    Ok(())
}

/// Per-element relative luminance as an 8-bit sRGB gray image along the plate normal (1 = white),
/// background dark blue.
fn write_luminance(path: &Path, scene: &Scene, values: &[f64], view: &TargetView, element_mm: f64) -> Result<()> {
    let v32: Vec<f32> = values.iter().map(|v| *v as f32).collect();
    let img = Appearance::render(scene, &v32, view, element_mm, None);
    let mut rgb = vec![0u8; view.width * view.height * 3];
    for (i, (p, c)) in img.pixels.iter().zip(&img.covered).enumerate() {
        let px = if *c {
            let g = srgb8(*p as f64);
            [g, g, g]
        } else {
            [10, 20, 40]
        };
        rgb[i * 3..i * 3 + 3].copy_from_slice(&px);
    }
    base::png::write_rgb8(path, view.width, view.height, &rgb)?;
    Ok(())
}

/// The `appearance` experiment: `--content` on the target through all holes, rendered along the
/// plate normal and through the default viewer camera, then the same in preview mode, timed.
fn run_appearance(
    scene: &Scene,
    rig: &rig::Rig,
    args: &Args,
    view: &TargetView,
    flux: FluxConfig,
) -> Result<serde_json::Value> {
    let img = mask::load_content_image_as(&args.content, 512, mask::Encoding::Linear)?;
    let l = element_radiance(&scene.target, &scene.target_elements, Content::Image(&img));
    let config = AppearanceConfig { flux, idealised: false };
    let pb = crate::mask::bar("appearance");
    let t = Instant::now();
    let app = target_appearance(scene, &l, None, None, &config, &pb)?;
    let total: Vec<f32> = app.total().map(|v| v as f32).collect();
    let surface = Appearance::render_surface(scene, &total, args.pixels, flux.element_mm);
    let full_seconds = t.elapsed().as_secs_f64();
    pb.0.finish_and_clear();
    // One gain for every image: the surface image's brightest 1 % is white.
    let mut sorted: Vec<f32> =
        surface.pixels.iter().zip(&surface.covered).filter(|(_, c)| **c).map(|(p, _)| *p).collect();
    sorted.sort_by(f32::total_cmp);
    let gain = 1.0 / sorted.get(sorted.len() * 99 / 100).copied().unwrap_or(1.0).max(1e-12) as f64;
    write_surface_image(&args.out.join("appearance.png"), &surface, gain)?;
    let along = Appearance::render(scene, &total, view, flux.element_mm, None);
    write_target_image(&args.out.join("appearance-plate-view.png"), &along, gain)?;
    let viewer = simrig::Viewer::for_target(&scene.target, 800, 600)?;
    let seen = viewer.view(&scene.target, &along);
    write_gray(&args.out.join("appearance-camera.png"), 800, 600, &seen, gain)?;
    // Preview: a coarse scene of the same rig, a 256-pixel surface image, timed over 5 frames.
    let pflux = optics::FluxConfig::preview();
    let (_, coarse) = crate::prepare_scene(&args.rig, Some(&|_| scene.optics), &pflux)?;
    let lc = element_radiance(&coarse.target, &coarse.target_elements, Content::Image(&img));
    let pconfig = AppearanceConfig { flux: pflux, idealised: false };
    let psize = 256;
    let mut times = Vec::new();
    let mut preview = None;
    let mut preview_flux = 0.0;
    for _ in 0..5 {
        let t = Instant::now();
        let a = target_appearance(&coarse, &lc, None, None, &pconfig, &())?;
        let tot: Vec<f32> = a.total().map(|v| v as f32).collect();
        preview = Some(Appearance::render_surface(&coarse, &tot, psize, pflux.element_mm));
        times.push(t.elapsed().as_secs_f64() * 1e3);
        preview_flux = a.converging_flux + a.stray_flux;
    }
    times.sort_by(f64::total_cmp);
    let preview = preview.ok_or_else(|| anyhow::anyhow!("no preview frame"))?;
    write_surface_image(&args.out.join("appearance-preview.png"), &preview, gain)?;
    // Fidelity: relative RMS difference to the full image at the preview's pixels.
    let (mut num, mut den) = (0.0, 0.0);
    for j in 0..psize {
        for i in 0..psize {
            let (fi, fj) = (i * surface.size / psize, j * surface.size / psize);
            let (k, kf) = (j * psize + i, fj * surface.size + fi);
            if preview.covered[k] && surface.covered[kf] {
                num += ((preview.pixels[k] - surface.pixels[kf]) as f64).powi(2);
                den += (surface.pixels[kf] as f64).powi(2);
            }
        }
    }
    let rel_rms = (num / den.max(f64::MIN_POSITIVE)).sqrt();
    let flux_ratio = preview_flux / (app.converging_flux + app.stray_flux);
    println!(
        "appearance on rig {}: {s} x {s} surface image in {full_seconds:.1} s; preview {:.0} ms (median of 5), relative RMS difference {rel_rms:.3}, total flux ratio {flux_ratio:.3}",
        rig.name,
        times[2],
        s = surface.size,
    );
    Ok(serde_json::json!({
        "rig": rig.name, "content": args.content, "size": surface.size,
        "seconds": full_seconds, "flux": flux,
        "preview": {"flux": pflux, "size": psize, "median_ms": times[2], "relative_rms_difference": rel_rms, "total_flux_ratio": flux_ratio},
        "images": ["appearance.png", "appearance-plate-view.png", "appearance-camera.png", "appearance-preview.png"],
    }))
}

/// A target image as 8-bit sRGB gray (`gain` maps values to [0, 1]), background dark blue.
fn write_target_image(path: &Path, img: &optics::TargetImage, gain: f64) -> Result<()> {
    let mut rgb = vec![0u8; img.view.width * img.view.height * 3];
    for (i, (p, c)) in img.pixels.iter().zip(&img.covered).enumerate() {
        let px = if *c {
            let g = srgb8(*p as f64 * gain);
            [g, g, g]
        } else {
            [10, 20, 40]
        };
        rgb[i * 3..i * 3 + 3].copy_from_slice(&px);
    }
    base::png::write_rgb8(path, img.view.width, img.view.height, &rgb)?;
    Ok(())
}

/// A surface image as 8-bit sRGB gray (`gain` maps values to [0, 1]), background dark blue.
fn write_surface_image(path: &Path, img: &optics::SurfaceImage, gain: f64) -> Result<()> {
    let view = TargetView { x0: 0.0, y0: 0.0, pixel_mm: 1.0, width: img.size, height: img.size };
    write_target_image(
        path,
        &optics::TargetImage { view, pixels: img.pixels.clone(), covered: img.covered.clone() },
        gain,
    )
}

fn write_gray(path: &Path, w: usize, h: usize, values: &[f32], gain: f64) -> Result<()> {
    let g: Vec<u8> = values.iter().map(|v| srgb8(*v as f64 * gain)).collect();
    base::png::write_gray8(path, w, h, &g)?;
    Ok(())
}

/// Linear [0, 1] to an 8-bit sRGB value.
fn srgb8(v: f64) -> u8 {
    let v = v.clamp(0.0, 1.0);
    let s = if v <= 0.0031308 { 12.92 * v } else { 1.055 * v.powf(1.0 / 2.4) - 0.055 };
    (s * 255.0).round() as u8
}

/// The `psf` experiment (Fig. 11a): a 5 x 5 pattern of dots on the target, through the universal
/// mask. Each dot's blur is the flux-weighted spread of where its converging rays leave the plate
/// (the layer offsets over the open holes), convolved with the explicit tracer's residual.
fn run_psf(scene: &Scene, rig: &str, open: &[bool], args: &Args) -> Result<serde_json::Value> {
    use glam::{DVec2, DVec3};
    use optics::Psf;
    // The tracer's residual over directions spanning the plate as seen from the target.
    let dirs: Vec<DVec3> = [(10.0f64, 20.0f64), (20.0, 80.0), (30.0, 160.0), (25.0, 250.0), (15.0, 320.0)]
        .iter()
        .map(|&(t, a)| {
            let (t, a) = (t.to_radians(), a.to_radians());
            DVec3::new(t.sin() * a.cos(), t.sin() * a.sin(), -t.cos())
        })
        .collect();
    let cell = 0.05;
    let residual = Psf::residual_from_tracer(&scene.optics, &dirs, 20_000, cell, args.seed);
    let uv = optics::surface_uv(&scene.target, &scene.target_elements);
    let grid = [0.1, 0.3, 0.5, 0.7, 0.9];
    let tile = 160; // pixels per tile: +-4 mm at 0.05 mm
    let mut montage = vec![0f32; 5 * tile * 5 * tile];
    let mut rows = Vec::new();
    for (j, &v) in grid.iter().rev().enumerate() {
        for (i, &u) in grid.iter().enumerate() {
            let Some(k) = (0..scene.target_elements.len()).filter(|&k| scene.target_elements[k].normal.z > 0.3).min_by(
                |&a, &b| {
                    let da = (uv[a].0 - u).hypot(uv[a].1 - v);
                    let db = (uv[b].0 - u).hypot(uv[b].1 - v);
                    da.total_cmp(&db)
                },
            ) else {
                continue;
            };
            let x = scene.target_elements[k].center;
            let psf = Psf::at_point(scene, x, Some(open), &residual, 23);
            // Second moments: the blur's principal axes (the image is astigmatic).
            let side = 2 * psf.radius + 1;
            let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
            for (n, w) in psf.weights.iter().enumerate() {
                let d = DVec2::new((n % side) as f64 - psf.radius as f64, psf.radius as f64 - (n / side) as f64) * cell
                    - psf.mean_mm;
                sxx += w * d.x * d.x;
                syy += w * d.y * d.y;
                sxy += w * d.x * d.y;
            }
            let tr = sxx + syy;
            let disc = ((sxx - syy).powi(2) / 4.0 + sxy * sxy).sqrt();
            let (major, minor) = ((tr / 2.0 + disc).max(0.0).sqrt(), (tr / 2.0 - disc).max(0.0).sqrt());
            let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
            // The tile: the kernel around its mean, peak-normalised.
            let peak = psf.weights.iter().copied().fold(0.0, f64::max).max(1e-300);
            for (n, w) in psf.weights.iter().enumerate() {
                let (kx, ky) = ((n % side) as i64 - psf.radius as i64, (n / side) as i64 - psf.radius as i64);
                let (tx, ty) = (kx + (tile / 2) as i64, ky + (tile / 2) as i64);
                if (0..tile as i64).contains(&tx) && (0..tile as i64).contains(&ty) {
                    let idx = (j * tile + ty as usize) * 5 * tile + i * tile + tx as usize;
                    montage[idx] = (w / peak) as f32;
                }
            }
            rows.push(serde_json::json!({
                "u": u, "v": v, "position_mm": x.to_array(),
                "rms_mm": psf.rms_mm, "mean_offset_mm": psf.mean_mm.to_array(),
                "sigma_major_mm": major, "sigma_minor_mm": minor, "major_axis_deg": angle.to_degrees(),
            }));
        }
    }
    write_gray(&args.out.join("psf-kernels.png"), 5 * tile, 5 * tile, &montage, 1.0)?;
    let rms: Vec<f64> = rows.iter().filter_map(|r| r["rms_mm"].as_f64()).collect();
    let (lo, hi) = (rms.iter().copied().fold(f64::INFINITY, f64::min), rms.iter().copied().fold(0.0, f64::max));
    println!(
        "psf on rig {rig}: {} dots through the universal mask; rms blur {lo:.2} to {hi:.2} mm (tracer residual {:.2} mm rms); kernels in psf-kernels.png (tiles +-4 mm)",
        rows.len(),
        residual.rms_mm
    );
    Ok(serde_json::json!({
        "rig": rig, "dots": rows, "rms_min_mm": lo, "rms_max_mm": hi,
        "residual_rms_mm": residual.rms_mm, "kernel_cell_mm": cell, "image": "psf-kernels.png",
        "note": "blur in the plate plane (x, y); each tile spans +-4 mm around the dot's mean landing, peak-normalised",
    }))
}

/// The `ir` experiment ([`simrig::ir_experiment`]), with the segment study when asked for: a
/// rerun that poses fewer touches must not leave the last run's frames behind, so their folder
/// is cleared first.
fn run_ir(scene: &Scene, rig: &rig::Rig, args: &Args) -> Result<reports::IrReport> {
    let segment = match (&args.segments, &args.touch_segment) {
        (Some(path), Some(name)) => {
            let segments = geometry::SegmentMap::load(path, scene.target.triangles.len())?;
            let dir = args.out.join(simrig::experiments::ir::SEGMENT_FOLDER);
            match std::fs::remove_dir_all(&dir) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                    anyhow::bail!("clearing {}: {e}", dir.display());
                }
                _ => {}
            }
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
    let gather = optics::GatherConfig { plate_samples: args.plate_samples, seed: args.seed, ..Default::default() };
    let config = simrig::IrExperiment { gather, seed: args.seed, segment };
    Ok(simrig::ir_experiment(scene, rig, &config, &crate::sink::OutputSink { out: args.out.clone() })?)
}
