//! A content image on the target (`appearance`: along the plate normal, through a viewer
//! camera, and the interactive preview, timed) and the blur of a dot pattern (`psf`, the paper's
//! Fig. 11a), each returning its report and handing its images to a [`Sink`].

use std::time::Instant;

use optics::{
    Appearance, AppearanceConfig, Content, FluxConfig, LinearImage, Scene, TargetView, element_radiance,
    target_appearance,
};
use reports::{AppearanceReport, PreviewReport, PsfDot, PsfReport};

use super::images::{keep_gray, keep_surface_image, keep_target_image};
use super::sink::Sink;
use crate::{Result, SimError};

/// The `appearance` experiment: `--content` on the target through all holes, rendered along the
/// plate normal and through the default viewer camera, then the same in preview mode, timed.
///
/// `img` is the content (named `content`), `pixels` the surface image's side; `rig` the rig
/// file or name, from which the preview's coarse scene is prepared. Images `appearance.png`,
/// `appearance-plate-view.png`, `appearance-camera.png`, `appearance-preview.png`.
#[allow(clippy::too_many_arguments)]
pub fn appearance_experiment(
    scene: &Scene,
    rig: &str,
    img: &LinearImage,
    content: &str,
    pixels: usize,
    view: &TargetView,
    flux: FluxConfig,
    sink: &dyn Sink,
) -> Result<AppearanceReport> {
    let l = element_radiance(scene.target(), scene.target_elements(), Content::Image(img));
    let config = AppearanceConfig { flux, idealised: false };
    let pb = sink.phase("appearance", "nodes");
    let t = Instant::now();
    let app = target_appearance(scene, &l, None, None, &config, &*pb)?;
    let total: Vec<f32> = app.total().map(|v| v as f32).collect();
    let surface = Appearance::render_surface(scene, &total, pixels, flux.element_mm);
    let full_seconds = t.elapsed().as_secs_f64();
    drop(pb);
    // One gain for every image: the surface image's brightest 1 % is white.
    let mut sorted: Vec<f32> =
        surface.pixels.iter().zip(&surface.covered).filter(|(_, c)| **c).map(|(p, _)| *p).collect();
    sorted.sort_by(f32::total_cmp);
    let gain = 1.0 / sorted.get(sorted.len() * 99 / 100).copied().unwrap_or(1.0).max(1e-12) as f64;
    keep_surface_image(sink, "appearance.png", &surface, gain)?;
    let along = Appearance::render(scene, &total, view, flux.element_mm, None);
    keep_target_image(sink, "appearance-plate-view.png", &along, gain)?;
    let viewer = crate::Viewer::for_target(scene.target(), 800, 600)?;
    let seen = viewer.view(scene.target(), &along);
    keep_gray(sink, "appearance-camera.png", 800, 600, &seen, gain)?;
    // Preview: a coarse scene of the same rig, a 256-pixel surface image, timed over 5 frames.
    let pflux = optics::FluxConfig::preview();
    let (coarse_rig, coarse) = crate::prepare_scene(rig, Some(&|_| scene.optics()), &pflux)?;
    let lc = element_radiance(coarse.target(), coarse.target_elements(), Content::Image(img));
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
    let preview = preview
        .ok_or_else(|| SimError::Unsuitable { what: "the preview".into(), fix: "no frame was rendered".into() })?;
    keep_surface_image(sink, "appearance-preview.png", &preview, gain)?;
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
    let rig_name = coarse_rig.name;
    sink.say(&format!(
        "appearance on rig {rig_name}: {s} x {s} surface image in {full_seconds:.1} s; preview {:.0} ms (median of 5), relative RMS difference {rel_rms:.3}, total flux ratio {flux_ratio:.3}",
        times[2],
        s = surface.size,
    ));
    Ok(AppearanceReport {
        rig: rig_name,
        content: content.into(),
        size: surface.size,
        seconds: full_seconds,
        flux: serde_json::to_value(flux).unwrap_or_default(),
        preview: PreviewReport {
            flux: serde_json::to_value(pflux).unwrap_or_default(),
            size: psize,
            median_ms: times[2],
            relative_rms_difference: rel_rms,
            total_flux_ratio: flux_ratio,
        },
        images: ["appearance.png", "appearance-plate-view.png", "appearance-camera.png", "appearance-preview.png"]
            .map(String::from)
            .to_vec(),
    })
}

/// The `psf` experiment (Fig. 11a): a 5 x 5 pattern of dots on the target, through the universal
/// mask. Each dot's blur is the flux-weighted spread of where its converging rays leave the plate
/// (the layer offsets over the open holes), convolved with the explicit tracer's residual.
///
/// `open` says which holes the mask leaves open; the tracer's rays are seeded with `seed`.
/// Image `psf-kernels.png`.
pub fn psf_experiment(scene: &Scene, rig: &str, open: &[bool], seed: u64, sink: &dyn Sink) -> Result<PsfReport> {
    use glam::{DVec2, DVec3};
    use optics::Psf;
    // The tracer's residual over directions spanning the plate as seen from the target.
    let dirs: Vec<DVec3> = Psf::residual_directions();
    let cell = 0.05;
    let residual = Psf::residual_from_tracer(&scene.optics(), &dirs, 20_000, cell, seed);
    let uv = optics::surface_uv(scene.target(), scene.target_elements());
    let grid = [0.1, 0.3, 0.5, 0.7, 0.9];
    let tile = 160; // pixels per tile: +-4 mm at 0.05 mm
    let mut montage = vec![0f32; 5 * tile * 5 * tile];
    let mut rows = Vec::new();
    for (j, &v) in grid.iter().rev().enumerate() {
        for (i, &u) in grid.iter().enumerate() {
            let Some(k) = (0..scene.target_elements().len())
                .filter(|&k| scene.target_elements()[k].normal.z > 0.3)
                .min_by(|&a, &b| {
                    let da = (uv[a].0 - u).hypot(uv[a].1 - v);
                    let db = (uv[b].0 - u).hypot(uv[b].1 - v);
                    da.total_cmp(&db)
                })
            else {
                continue;
            };
            let x = scene.target_elements()[k].center;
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
            rows.push(PsfDot {
                u,
                v,
                position_mm: x.to_array(),
                rms_mm: psf.rms_mm,
                mean_offset_mm: psf.mean_mm.to_array(),
                sigma_major_mm: major,
                sigma_minor_mm: minor,
                major_axis_deg: angle.to_degrees(),
            });
        }
    }
    keep_gray(sink, "psf-kernels.png", 5 * tile, 5 * tile, &montage, 1.0)?;
    let rms: Vec<f64> = rows.iter().map(|r| r.rms_mm).collect();
    let (lo, hi) = (rms.iter().copied().fold(f64::INFINITY, f64::min), rms.iter().copied().fold(0.0, f64::max));
    sink.say(&format!(
        "psf on rig {rig}: {} dots through the universal mask; rms blur {lo:.2} to {hi:.2} mm (tracer residual {:.2} mm rms); kernels in psf-kernels.png (tiles +-4 mm)",
        rows.len(),
        residual.rms_mm
    ));
    Ok(PsfReport {
        rig: rig.into(),
        dots: rows,
        rms_min_mm: lo,
        rms_max_mm: hi,
        residual_rms_mm: residual.rms_mm,
        kernel_cell_mm: cell,
        image: "psf-kernels.png".into(),
        note: "blur in the plate plane (x, y); each tile spans +-4 mm around the dot's mean landing, peak-normalised"
            .into(),
    })
}
