//! `compensate`: the projector image that makes the target show a content, built by the
//! compensation crate from the optics, judged by the forward simulation.
//!
//! Protocol. The rig's default projector lights the proxy through the universal mask. For each
//! content image, three projector images: the photometric image (the renderer's gain alone),
//! the Wiener baseline and the model-based compensation (after `frames` warm-started frames of
//! the same content, as a still content shows at 60 fps within 0.1 s). Each goes through the
//! simulated plate, which the compensation never calls per frame: the projector twin lights
//! the proxy (its image averaged over each surface element's footprint, as a surface element
//! integrates it), `optics::target_appearance` carries the light through the plate (converging
//! and stray), and the view along the plate normal is blurred by the plate's PSF at the
//! target's centre (traced with 20,000 rays a direction, not the transport's kernels). The
//! reference is the content on the same view as a perfect plate would show it. Each prediction
//! is scaled by the least-squares gain onto the reference (so brightness is not judged, only
//! fidelity: blur, stray light, unevenness) and compared over the lit view, 3 px in from its
//! edge: PSNR and SSIM.
//!
//! Closed loop ([`CompensateSettings::closed_loop_steps`]): a camera along the plate normal
//! sees the compensated target (the judge's view with the camera's own noise), the compensator
//! fits its scale and keeps the model's error at the cells it sees
//! ([`compensation::Compensator::observe`]), and `frames` more frames are solved; repeated.
//! The camera sees the forward simulation the judge uses, as a camera in the rig sees the
//! target itself: the closed loop corrects what the model gets wrong, and is reported beside
//! the model-based image, not in place of it.

use std::time::Instant;

use compensation::{Compensator, LightImage, SolverConfig, Transport, TransportConfig, metrics};
use glam::DVec3;
use optics::{Appearance, Content, FluxConfig, LinearImage, Psf, TargetImage, TargetView, element_radiance};
use reports::{ClosedLoop, CompensateReport, CompensatedImage, Quality};

use super::SimRig;
use super::images::keep_target_image;
use super::sink::{Image, Sink, keep};
use crate::{ProjectorImage, Result};

/// Settings of [`compensate_experiment`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompensateSettings {
    /// The transport's settings.
    pub transport: TransportConfig,
    /// The solver's.
    pub solver: SolverConfig,
    /// Warm-started frames before the one judged and timed.
    pub frames: usize,
    /// Side of the judged view (pixels).
    pub view_pixels: usize,
    /// Closed-loop camera observations after the model-based frames (0: none). After each,
    /// `frames` more frames are solved with the error it measured (the camera reports every
    /// `frames`-th projector frame: 10 Hz at 60 fps with the default 6).
    pub closed_loop_steps: usize,
    /// The camera's noise per view pixel, as a fraction of the median lit pixel's white.
    pub camera_noise: f64,
}

impl Default for CompensateSettings {
    fn default() -> Self {
        CompensateSettings {
            transport: TransportConfig::default(),
            solver: SolverConfig::default(),
            frames: 6,
            view_pixels: 256,
            closed_loop_steps: 2,
            camera_noise: 0.005,
        }
    }
}

/// The node stride of the transport's converging throughput (see [`compensate_experiment`]).
pub const THROUGHPUT_NODE_STRIDE: usize = 16;

/// Run the experiment on `sim` (its scene placed as `placed`), for each `(name, content)`.
/// Images per content: `<name>-projector.png` (the compensated projector image; the closed
/// loop's where it ran),
/// `<name>-target-{uncompensated,wiener,compensated}.png` and `<name>-compare.png` (content,
/// uncompensated, Wiener, compensated and, where it ran, the closed loop side by side, as the
/// paper's Fig. 11b); `<name>-target-closed-loop.png`.
pub fn compensate_experiment(
    sim: &SimRig<'_>,
    rig: &str,
    placed: &rig::PlacedRig,
    plate: &geometry::Plate,
    contents: &[(String, LinearImage)],
    settings: &CompensateSettings,
    sink: &dyn Sink,
) -> Result<CompensateReport> {
    let scene = sim.scene;
    let flux = sim.flux;
    let t0 = Instant::now();
    // The converging throughput is a sum over the plate's holes, smooth in the hole: exact
    // every 16th hole (interpolated between) it is within 0.23 % (plane) and 1.8 % (bunny) of
    // every 4th at the 99th percentile of the lit pixels, in 2 s instead of 34 (2-core EPYC;
    // docs/compensation.md). The stray walk is not: on the bunny it moves by 8 % (median), so
    // the transport keeps the simulation's own stride.
    let throughput_flux = FluxConfig { node_stride: flux.node_stride.max(THROUGHPUT_NODE_STRIDE), ..flux };
    let throughput = render::Throughput::compute(scene, &throughput_flux, Some(&sim.open))?;
    let model = sim.projector.model();
    let lookup = render::Lookup::build(&model, placed, plate, None, Some(&throughput))?;
    let transport =
        Transport::build(&lookup, scene, &flux, Some(&sim.open), sim.projector.black_level, &settings.transport)?;
    let transport_seconds = t0.elapsed().as_secs_f64();
    let (cw, ch) = transport.cells();
    sink.say(&format!(
        "compensate on rig {rig}: transport of {cw} x {ch} cells ({} lit) in {transport_seconds:.1} s; blur {:.2} to {:.2} mm rms",
        transport.lit_cells(),
        transport.psf_rms_mm().0,
        transport.psf_rms_mm().1
    ));
    // The judge: the PSF at the target's centre, the view, the lit region.
    let view = TargetView::of(scene.target(), settings.view_pixels);
    let centre = scene.target().aabb().map_or(DVec3::ZERO, |b| b.center());
    let residual = Psf::residual_from_tracer(&scene.optics(), &Psf::residual_directions(), 20_000, 0.05, 7);
    let psf = Psf::at_point(scene, centre, Some(&sim.open), &residual, 23);
    let footprint = footprint_px(&transport, flux.element_mm);
    let gamma = sim.projector.gamma as f32;
    let black = sim.projector.black_level as f32;
    let predict = |light: &LightImage| -> Result<TargetImage> {
        let values = box_filter(&light.values(black, gamma), light.width, light.height, footprint);
        let image = ProjectorImage { width: light.width, height: light.height, values };
        let app = crate::predict_appearance(scene, &sim.projector, &image, &flux, Some(&sim.open))?;
        let total: Vec<f32> = app.total().map(|v| v as f32).collect();
        Ok(Appearance::render(scene, &total, &view, flux.element_mm, Some(&psf)))
    };
    let mut comp = Compensator::new(&transport, settings.solver)?;
    let white = LinearImage::new(1, 1, vec![1.0])?;
    let lit_view = predict(&comp.photometric_image(&white)?)?;
    let mask = judged_region(&lit_view);
    let camera = Camera::new(scene.target(), &transport, &lit_view, &mask, settings.camera_noise);
    let mut images = Vec::new();
    for (name, content) in contents {
        let l = element_radiance(scene.target(), scene.target_elements(), Content::Image(content));
        let reference = Appearance::render(scene, &l, &view, flux.element_mm, None);
        let unc = comp.photometric_image(content)?;
        let wie = comp.wiener(content)?;
        comp.reset();
        let mut times = Vec::new();
        let mut last = None;
        for _ in 0..settings.frames.max(1) {
            let t = Instant::now();
            let out = comp.frame(content)?;
            times.push(t.elapsed().as_secs_f64() * 1e3);
            last = Some(out);
        }
        let Some((light, stats)) = last else { continue };
        // The first frame starts cold: time the warm ones.
        let mut warm: Vec<f64> = times.iter().skip(1).copied().collect();
        if warm.is_empty() {
            warm = times.clone();
        }
        warm.sort_by(f64::total_cmp);
        let ms = warm[warm.len() / 2];
        let mut judged = Vec::new();
        for (label, img) in [("uncompensated", &unc), ("wiener", &wie), ("compensated", &light)] {
            let seen = predict(img)?;
            let q = quality(&seen, &reference, &mask);
            keep_target_image(sink, &format!("{name}-target-{label}.png"), &seen, q.1)?;
            judged.push((q.0, seen, q.1));
        }
        // Closed loop: the camera sees what the judge sees (with its own noise) and the
        // compensator corrects the model's error at the cells it sees.
        let mut closed = None;
        if settings.closed_loop_steps > 0 {
            let mut shown = judged[2].1.clone();
            let mut last = (light.clone(), stats);
            let mut errors = Vec::new();
            for step in 0..settings.closed_loop_steps {
                let observed = camera.observe(&shown, step as u64);
                errors.push(comp.observe(&observed)?.1);
                for _ in 0..settings.frames.max(1) {
                    last = comp.frame(content)?;
                }
                shown = predict(&last.0)?;
            }
            // (the last frame's light and stats, the judged view as the compare figure takes it,
            // the model's error at each observation)
            let (q, scale) = quality(&shown, &reference, &mask);
            keep_target_image(sink, &format!("{name}-target-closed-loop.png"), &shown, scale)?;
            closed = Some((last, (q, shown, scale), errors));
        }
        let shown_light = closed.as_ref().map_or(&light, |c| &c.0.0);
        keep_projector(sink, &format!("{name}-projector.png"), shown_light, black, gamma)?;
        let mut panels: Vec<(Quality, TargetImage, f64)> = judged.clone();
        panels.extend(closed.as_ref().map(|c| c.1.clone()));
        keep_compare(sink, &format!("{name}-compare.png"), &reference, &panels)?;
        let row = CompensatedImage {
            content: name.clone(),
            uncompensated: judged[0].0,
            wiener: judged[1].0,
            compensated: judged[2].0,
            clipped_fraction: stats.clipped_fraction,
            model_residual: [stats.photometric_residual, stats.relative_residual],
            ms_per_frame: ms,
            frames: settings.frames.max(1),
            iterations: stats.iterations,
            closed_loop: closed.map(|((_, stats), (quality, ..), model_error)| ClosedLoop {
                quality,
                steps: settings.closed_loop_steps,
                clipped_fraction: stats.clipped_fraction,
                model_error,
            }),
        };
        sink.say(&format!(
            "  {name}: PSNR {:.2} / {:.2} / {:.2} dB, SSIM {:.3} / {:.3} / {:.3} (uncompensated / Wiener / compensated); clipped {:.2} % ({:.0} % of it at white); floor {:.3}; {:.1} ms a frame",
            row.uncompensated.psnr_db,
            row.wiener.psnr_db,
            row.compensated.psnr_db,
            row.uncompensated.ssim,
            row.wiener.ssim,
            row.compensated.ssim,
            100.0 * row.clipped_fraction,
            100.0 * stats.clipped_white,
            stats.floor,
            ms
        ));
        if let Some(c) = &row.closed_loop {
            sink.say(&format!(
                "  {name}: closed loop ({} camera observations): PSNR {:.2} dB, SSIM {:.3}; clipped {:.2} %; the model's error where the camera looked {}",
                c.steps,
                c.quality.psnr_db,
                c.quality.ssim,
                100.0 * c.clipped_fraction,
                c.model_error.iter().map(|e| format!("{e:.3}")).collect::<Vec<_>>().join(", ")
            ));
        }
        images.push(row);
    }
    let n = images.len().max(1) as f64;
    let mean = |f: &dyn Fn(&CompensatedImage) -> Quality| Quality {
        psnr_db: images.iter().map(|i| f(i).psnr_db).sum::<f64>() / n,
        ssim: images.iter().map(|i| f(i).ssim).sum::<f64>() / n,
    };
    let closed_loop_mean = if !images.is_empty() && images.iter().all(|i| i.closed_loop.is_some()) {
        Some(mean(&|i: &CompensatedImage| i.closed_loop.as_ref().map_or(i.compensated, |c| c.quality)))
    } else {
        None
    };
    let mean = [mean(&|i| i.uncompensated), mean(&|i| i.wiener), mean(&|i| i.compensated)];
    Ok(CompensateReport {
        rig: rig.into(),
        protocol: "forward simulation (projector twin averaged over each element, optics::target_appearance with stray light, the plate's PSF at the target's centre) through the universal mask; each prediction scaled by its least-squares gain onto the content as a perfect plate shows it; PSNR and SSIM over the lit view, 3 px in from its edge".into(),
        gain: f64::from(comp.gain()),
        cells: [cw, ch, transport.lit_cells()],
        psf_rms_mm: [transport.psf_rms_mm().0, transport.psf_rms_mm().1],
        transport_seconds,
        images,
        mean,
        closed_loop_mean,
    })
}

/// The closed loop's camera: it looks along the plate normal at the target, as the judge's view
/// does (its calibration is the view's grid, exact), and reports each cell's light at its
/// target point where it sees that point (the first surface along the view's ray, within
/// 1 mm, inside the judged region), with seeded Gaussian noise per pixel. A cell's value is the
/// view's at the cell's target point, where the transport predicts the cell's light (a mean
/// over the cell's footprint was tried and was worse: `docs/compensation.md`).
struct Camera {
    /// Per cell: its target point, where the camera sees it.
    points: Vec<Option<DVec3>>,
    /// The noise's standard deviation (the view's units).
    sigma: f32,
}

impl Camera {
    fn new(target: &geometry::Mesh, t: &Transport, white: &TargetImage, judged: &[bool], noise: f64) -> Camera {
        let caster = geometry::RayCaster::new(target);
        let top = target.aabb().map_or(0.0, |b| b.max.z) + 1.0;
        let points = t
            .cell_targets()
            .iter()
            .zip(t.cell_lit())
            .map(|(p, lit)| {
                let inside = white.view.pixel(p.x, p.y).is_some_and(|i| judged[i]);
                let first = caster.first_hit(DVec3::new(p.x, p.y, top), DVec3::NEG_Z, 0.0, f64::INFINITY, None);
                let seen = first.is_some_and(|h| ((top - h.t) - p.z).abs() < 1.0);
                (*lit && inside && seen).then_some(*p)
            })
            .collect();
        let mut lit: Vec<f32> = white.pixels.iter().zip(judged).filter(|(_, j)| **j).map(|(v, _)| *v).collect();
        lit.sort_by(f32::total_cmp);
        let median = lit.get(lit.len() / 2).copied().unwrap_or(0.0);
        Camera { points, sigma: (noise * f64::from(median)) as f32 }
    }

    /// Per cell what the camera sees of `shown` (NaN where it does not see the cell).
    fn observe(&self, shown: &TargetImage, seed: u64) -> Vec<f32> {
        use rand::SeedableRng;
        use rand_distr::Distribution;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x00c1_05ed ^ seed);
        let normal = rand_distr::Normal::new(0.0f32, self.sigma.max(0.0)).ok();
        let mut noisy = shown.clone();
        if let Some(n) = normal {
            noisy.pixels.iter_mut().for_each(|v| *v += n.sample(&mut rng));
        }
        self.points.iter().map(|p| p.map_or(f32::NAN, |p| noisy.sample(p))).collect()
    }
}

/// The median distance between neighbouring lit cells' target points (mm).
fn cell_pitch_mm(t: &Transport) -> Option<f64> {
    let (cw, ch) = t.cells();
    let (targets, lit) = (t.cell_targets(), t.cell_lit());
    let mut steps = Vec::new();
    for cy in 0..ch {
        for cx in 0..cw.saturating_sub(1) {
            let c = cy * cw + cx;
            if lit[c] && lit[c + 1] {
                steps.push((targets[c + 1] - targets[c]).length());
            }
        }
    }
    steps.sort_by(f64::total_cmp);
    steps.get(steps.len() / 2).copied()
}

/// Half the side, in projector pixels, of a surface element's footprint on the proxy.
fn footprint_px(t: &Transport, element_mm: f64) -> usize {
    let cw = t.cells().0;
    let cell_mm = cell_pitch_mm(t).unwrap_or(element_mm);
    let px_mm = cell_mm / t.size().0.div_ceil(cw).max(1) as f64;
    ((element_mm / px_mm.max(1e-9)) / 2.0).round().clamp(0.0, 64.0) as usize
}

/// A box filter of half-side `r` (separable, clamped at the border).
fn box_filter(v: &[f32], w: usize, h: usize, r: usize) -> Vec<f32> {
    if r == 0 {
        return v.to_vec();
    }
    let pass = |src: &[f32], horizontal: bool| -> Vec<f32> {
        let mut out = vec![0f32; src.len()];
        let (n, m) = if horizontal { (h, w) } else { (w, h) };
        for line in 0..n {
            let at = |i: usize| if horizontal { line * w + i } else { i * w + line };
            let mut prefix = vec![0f64; m + 1];
            for i in 0..m {
                prefix[i + 1] = prefix[i] + f64::from(src[at(i)]);
            }
            for i in 0..m {
                let (a, b) = (i.saturating_sub(r), (i + r + 1).min(m));
                out[at(i)] = ((prefix[b] - prefix[a]) / (b - a) as f64) as f32;
            }
        }
        out
    };
    pass(&pass(v, true), false)
}

/// The view's pixels the projector's white lights (above a third of their median), 3 px in.
fn judged_region(white: &TargetImage) -> Vec<bool> {
    let mut lit: Vec<f32> = white.pixels.iter().zip(&white.covered).filter(|(_, c)| **c).map(|(p, _)| *p).collect();
    lit.sort_by(f32::total_cmp);
    let median = lit.get(lit.len() / 2).copied().unwrap_or(0.0);
    let on: Vec<bool> = white.pixels.iter().zip(&white.covered).map(|(p, c)| *c && *p > median / 3.0).collect();
    let (w, h) = (white.view.width, white.view.height);
    let mut out = on.clone();
    for y in 0..h {
        for x in 0..w {
            let mut keep = on[y * w + x];
            for dy in -3i64..=3 {
                for dx in -3i64..=3 {
                    let (xx, yy) = (x as i64 + dx, y as i64 + dy);
                    if xx < 0 || yy < 0 || xx >= w as i64 || yy >= h as i64 || !on[yy as usize * w + xx as usize] {
                        keep = false;
                    }
                }
            }
            out[y * w + x] = keep;
        }
    }
    out
}

/// PSNR and SSIM of `seen`, scaled by its least-squares gain onto `reference`, over `mask`;
/// and the gain.
fn quality(seen: &TargetImage, reference: &TargetImage, mask: &[bool]) -> (Quality, f64) {
    let (mut sy, mut yy) = (0.0f64, 0.0f64);
    for ((a, b), m) in seen.pixels.iter().zip(&reference.pixels).zip(mask) {
        if *m {
            sy += f64::from(*a) * f64::from(*b);
            yy += f64::from(*a) * f64::from(*a);
        }
    }
    let s = if yy > 0.0 { sy / yy } else { 0.0 };
    let scaled: Vec<f32> = seen.pixels.iter().map(|v| (f64::from(*v) * s) as f32).collect();
    let (w, h) = (seen.view.width, seen.view.height);
    (
        Quality {
            psnr_db: metrics::psnr(&scaled, &reference.pixels, mask),
            ssim: metrics::ssim(&scaled, &reference.pixels, mask, w, h),
        },
        s,
    )
}

/// The projector image as 8-bit gray.
fn keep_projector(sink: &dyn Sink, name: &str, light: &LightImage, black: f32, gamma: f32) -> Result<()> {
    let v: Vec<u8> = light.values(black, gamma).iter().map(|v| (v * 255.0).round() as u8).collect();
    let rgb: Vec<u8> = v.iter().flat_map(|g| [*g, *g, *g]).collect();
    keep(sink, name, Image::Rgb { width: light.width, height: light.height, pixels: &rgb })
}

/// Content, uncompensated, Wiener, compensated (and the closed loop) side by side (each scaled by
/// its own gain).
fn keep_compare(
    sink: &dyn Sink,
    name: &str,
    reference: &TargetImage,
    judged: &[(Quality, TargetImage, f64)],
) -> Result<()> {
    let (w, h) = (reference.view.width, reference.view.height);
    let panels: Vec<(&TargetImage, f64)> =
        std::iter::once((reference, 1.0)).chain(judged.iter().map(|(_, img, s)| (img, *s))).collect();
    let gap = 4;
    let total_w = panels.len() * w + (panels.len() - 1) * gap;
    let mut rgb = vec![255u8; total_w * h * 3];
    for (i, (img, s)) in panels.iter().enumerate() {
        for y in 0..h {
            for x in 0..w {
                let k = y * w + x;
                let px = if img.covered[k] {
                    let g = super::images::srgb8(f64::from(img.pixels[k]) * s);
                    [g, g, g]
                } else {
                    [10, 20, 40]
                };
                let o = (y * total_w + i * (w + gap) + x) * 3;
                rgb[o..o + 3].copy_from_slice(&px);
            }
        }
    }
    keep(sink, name, Image::Rgb { width: total_w, height: h, pixels: &rgb })
}
