//! `shadowless touch-eval`: the paper's touch accuracy study (Sec. 4.4) on frames of the
//! simulated rig. It uses 9 target points on a planar target (a 3 x 3 grid at 25, 50 and 75 %
//! of its surface coordinates) and 8 on a curved one (spread over the surface the camera and
//! the projector see well, [`touchable_points`]). Each point
//! gets 3 touches, with the finger placed off the point by a seeded Gaussian scatter, and one
//! 10 mm hover. The camera adds its noise.
//!
//! Errors are measured against the real contact point, which the simulation knows. They are
//! also measured against the indicated point, as a user study must, where the user's scatter
//! adds in. Planar targets use a homography fitted to 25 points, curved ones the lookup map
//! from the rig's geometry. Four calibration touches on other known points measure the shift
//! from the edge blob to the contact ([`touch::Locator`]). The detector's noise model is
//! measured from the background's frames ([`touch::NoiseModel::fit`]), as a user would with
//! `shadowless-touch --fit-noise`, not taken from the simulated camera.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result};
use glam::{DVec2, DVec3};
use optics::{FluxConfig, GatherConfig, Scene};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use simrig::{Hand, HandPose, IrRig, surface_under};
use touch::{Detector, DetectorConfig, Frame, Mapping, SurfacePoint};

/// Arguments of `shadowless touch-eval`.
#[derive(clap::Args)]
pub struct Args {
    /// Rig files (TOML) or built-in rig names; the paper's plane and hemisphere by default.
    #[arg(long, num_args = 1.., default_values_t = ["paper-plane".to_string(), "hemisphere".to_string()])]
    rig: Vec<String>,
    /// Touches per target point.
    #[arg(long, default_value_t = 3)]
    touches: usize,
    /// Standard deviation of where the finger lands around the indicated point (mm).
    #[arg(long, default_value_t = 2.0)]
    scatter_mm: f64,
    /// Plate samples per side of the IR gather.
    #[arg(long, default_value_t = 12)]
    plate_samples: usize,
    /// Detector settings (TOML, keys of touch::DetectorConfig); the defaults otherwise.
    #[arg(long)]
    detector: Option<PathBuf>,
    /// Seed of the finger scatter and the camera noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Also write every frame, as `RIG/frames/point-K-touch-T.png` and `point-K-hover.png`.
    #[arg(long)]
    all_frames: bool,
    /// Output folder (touch-eval.json, example frames and each stage of one detection).
    #[arg(long)]
    out: PathBuf,
}

pub fn run(args: &Args) -> Result<ExitCode> {
    let config = args.detector.as_deref().map(DetectorConfig::load).transpose()?.unwrap_or_default();
    let mut rigs = Vec::new();
    for spec in &args.rig {
        let t0 = Instant::now();
        let r = eval_rig(spec, args, &config)?;
        println!(
            "touch-eval on rig {}: error {:.1} +- {:.1} mm ({:.1} +- {:.1} px), {:.1} +- {:.1} mm from the indicated point; recall {:.2}; false touches {:.2} a frame; hovers reported as touches {:.2} ({:.0} s)",
            r["rig"].as_str().unwrap_or(""),
            f(&r["mean_error_mm"]),
            f(&r["sd_error_mm"]),
            f(&r["mean_error_px"]),
            f(&r["sd_error_px"]),
            f(&r["mean_error_to_indicated_mm"]),
            f(&r["sd_error_to_indicated_mm"]),
            f(&r["recall"]),
            f(&r["false_touches_per_frame"]),
            f(&r["hover_false_positive_rate"]),
            t0.elapsed().as_secs_f64()
        );
        rigs.push(r);
    }
    let json = serde_json::json!({
        "rigs": rigs,
        "detector": config,
        "paper": {"plane": {"mean_error_mm": 7.6, "sd_error_mm": 2.9, "mean_error_px": 20.8, "sd_error_px": 8.5},
                  "hemisphere": {"mean_error_px": 27.8, "sd_error_px": 13.8}},
        "touches_per_point": args.touches, "scatter_mm": args.scatter_mm, "plate_samples": args.plate_samples, "seed": args.seed,
    });
    let bytes = serde_json::to_vec_pretty(&json)?;
    base::write_atomic(&args.out.join("touch-eval.json"), |w| w.write_all(&bytes))?;
    println!("  wrote {}", args.out.join("touch-eval.json").display());
    Ok(ExitCode::SUCCESS)
}

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

/// A planar target: its front face's centre and in-plane axes scaled to its half-size, when all
/// of the target's faces toward the plate share one normal.
fn plane_frame(scene: &Scene) -> Option<(DVec3, DVec3, DVec3)> {
    // Planar: one normal holds at least 90 % of the area facing the plate (a board's thin
    // sides are the rest).
    let facing: Vec<_> = scene.target_elements.iter().filter(|e| e.normal.z > 0.2).collect();
    let total: f64 = facing.iter().map(|e| e.area).sum();
    let (n, _) = facing
        .iter()
        .map(|e| (e.normal, facing.iter().filter(|f| f.normal.dot(e.normal) > 0.9999).map(|f| f.area).sum::<f64>()))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .filter(|(_, a)| *a >= 0.9 * total)?;
    let front: Vec<_> = facing.into_iter().filter(|e| e.normal.dot(n) > 0.9999).collect();
    let area: f64 = front.iter().map(|e| e.area).sum();
    let c = front.iter().map(|e| e.center * e.area).sum::<DVec3>() / area;
    let e1 = n.cross(DVec3::Y).normalize_or(n.any_orthonormal_vector());
    let e2 = n.cross(e1);
    // Half the face's extent along each axis.
    let half = |e: DVec3| front.iter().map(|el| (el.center - c).dot(e).abs()).fold(0.0, f64::max);
    Some((c, e1 * half(e1) / 100.0, e2 * half(e2) / 100.0))
}

/// Plane coordinates (mm) of `p` in the frame of [`plane_frame`].
fn to_metric_plane(p: DVec3, c: DVec3, e1: DVec3, e2: DVec3) -> DVec3 {
    DVec3::new((p - c).dot(e1.normalize()), (p - c).dot(e2.normalize()), 0.0)
}

/// A point of the target that a user can touch where the IR camera sees it well.
pub(crate) struct Touchable {
    /// On the target (mm).
    pub point: DVec3,
    /// The target's normal there, toward the plate.
    pub normal: DVec3,
    /// The target's face.
    pub triangle: u32,
    /// The projector sees its proxy point within 60 deg of the normal.
    pub projector_sees: bool,
}

/// The touchable points of a `step` mm grid of the target's plate-facing surface (the first
/// surface under the plate): the proxy point is visible to the IR camera within `max_view_deg` of its
/// normal, 25 px inside the frame, lit by the LEDs (the background's 5 x 5 mean at least 40 %
/// of its 99th percentile), and clear of what `config`'s detector ignores: every background
/// pixel within `clear_px` px reads at least `min_background` (`border_px`: the point lies in
/// the detector's valid region; `border_px + 4`, the edge filter's half-width more: so does all
/// that the filter reads around it). [`Touchable::projector_sees`] says whether the projector sees it
/// within 60 deg too, as a study point needs (the projector shows a cross there).
pub(crate) fn touchable_points(
    scene: &Scene,
    ir: &IrRig,
    background: &[u8],
    step: f64,
    config: &DetectorConfig,
    clear_px: usize,
    max_view_deg: f64,
) -> Result<Vec<Touchable>> {
    let target = &scene.target;
    let proxy = geometry::proxy_of(target);
    let bb = target.aabb().context("the target has no triangles")?;
    let (tc, pc) = (geometry::RayCaster::new(target), geometry::RayCaster::new(&proxy));
    let (projector, _) = simrig::default_viewpoint(&proxy)?;
    let pin = &ir.camera.pinhole;
    let sees = |eye: DVec3, q: DVec3, n: DVec3, min_cos: f64| {
        let d = eye - q;
        let len = d.length();
        n.dot(d / len) > min_cos && pc.first_hit(eye, -d / len, 0.0, len - 0.5, None).is_none()
    };
    let mut sorted: Vec<u8> = background.iter().copied().filter(|v| *v > 0).collect();
    sorted.sort_unstable();
    let bright = sorted.get(sorted.len() * 99 / 100).copied().unwrap_or(0) as f64;
    let (w, h) = (pin.width, pin.height);
    let r = clear_px;
    let window_min = |px: DVec2| {
        let (x, y) = (px.x as usize, px.y as usize);
        (y - r..=y + r).flat_map(|j| (x - r..=x + r).map(move |i| background[j * w + i])).min().unwrap_or(0) as f64
    };
    let mut pts = Vec::new();
    let (nx, ny) = ((bb.size().x / step) as usize, (bb.size().y / step) as usize);
    for j in 0..=ny {
        for i in 0..=nx {
            let (x, y) = (bb.min.x + i as f64 * step, bb.min.y + j as f64 * step);
            let Some(hit) = tc.first_hit(DVec3::new(x, y, bb.max.z + 1.0), DVec3::NEG_Z, 0.0, f64::INFINITY, None)
            else {
                continue;
            };
            let p = DVec3::new(x, y, bb.max.z + 1.0 - hit.t);
            let n = target.cross(hit.triangle as usize).normalize_or(DVec3::Z);
            let n = if n.z < 0.0 { -n } else { n };
            let (q, nq) = (DVec3::new(p.x, p.y, -p.z), DVec3::new(n.x, n.y, -n.z));
            let margin = 25f64.max(r as f64 + 1.0);
            let Some(px) = pin
                .project(q)
                .filter(|px| px.x > margin && px.y > margin && px.x < w as f64 - margin && px.y < h as f64 - margin)
            else {
                continue;
            };
            let brightness = crate::mean_5x5(background, w, px);
            let darkest_near = window_min(px);
            if brightness >= 0.4 * bright
                && darkest_near >= config.min_background
                && sees(pin.position, q, nq, max_view_deg.to_radians().cos())
            {
                let projector_sees = sees(projector, q, nq, 0.5);
                pts.push(Touchable { point: p, normal: n, triangle: hit.triangle, projector_sees });
            }
        }
    }
    Ok(pts)
}

/// Up to `count` of `points` spread out: farthest-point sampling from the one nearest their
/// mean. Their indices, in the order chosen.
pub(crate) fn spread(points: &[DVec3], count: usize) -> Vec<usize> {
    if points.is_empty() {
        return Vec::new();
    }
    let mean = points.iter().sum::<DVec3>() / points.len() as f64;
    let first = (0..points.len()).min_by(|&a, &b| (points[a] - mean).length().total_cmp(&(points[b] - mean).length()));
    let mut chosen = vec![first.unwrap_or(0)];
    let mut dist: Vec<f64> = points.iter().map(|p| (*p - points[chosen[0]]).length()).collect();
    while chosen.len() < count.min(points.len()) {
        let Some(k) = (0..points.len()).max_by(|&a, &b| dist[a].total_cmp(&dist[b])) else { break };
        chosen.push(k);
        for (d, p) in dist.iter_mut().zip(points) {
            *d = d.min((*p - points[k]).length());
        }
    }
    chosen
}

/// Points of a curved target (with their normals) for the study, spread out by farthest-point
/// sampling from the middle point of the [`touchable_points`] of a 4 mm grid that the
/// projector sees too.
fn well_seen_points(
    scene: &Scene,
    ir: &IrRig,
    background: &[u8],
    config: &DetectorConfig,
) -> Result<Vec<(DVec3, DVec3)>> {
    let pts: Vec<(DVec3, DVec3)> =
        touchable_points(scene, ir, background, 4.0, config, config.border_px.max(0) as usize + 4, 50.0)?
            .into_iter()
            .filter(|t| t.projector_sees)
            .map(|t| (t.point, t.normal))
            .collect();
    anyhow::ensure!(
        pts.len() >= 12,
        "the camera and the projector see too little of the target ({} points)",
        pts.len()
    );
    let chosen = spread(&pts.iter().map(|p| p.0).collect::<Vec<_>>(), 12);
    // The test points are the first 8 (the middle one and seven spread out), calibration the
    // 4 after, in the gaps.
    Ok(chosen.into_iter().map(|k| pts[k]).collect())
}

/// The touch evaluation of one rig. Offsets below are in percent of the plane's half-size
/// (the axes of [`plane_frame`] are scaled so): for the paper's 200 mm square, millimetres.
fn eval_rig(spec: &str, args: &Args, config: &DetectorConfig) -> Result<serde_json::Value> {
    let flux = FluxConfig { element_mm: 8.0, ..FluxConfig::default() };
    let (rig, scene) = crate::prepare_scene(spec, None, &flux)?;
    let gather = GatherConfig { plate_samples: args.plate_samples, seed: args.seed, ..Default::default() };
    let mut ir = IrRig::with_camera(&scene, rig.ir_camera.as_ref(), gather)?;
    let background = ir.radiance(None, &())?;
    ir.auto_exposure(&background, 200.0);
    let (w, h) = (ir.camera.pinhole.width, ir.camera.pinhole.height);
    // The background, and the camera's noise measured from its frames, as at setup (the
    // detector's noise model then holds its false-alarm rate: touch::DetectorConfig).
    let (bg, noise) = crate::background_frame(&ir, &background, args.seed)?;
    let noise = noise.with_context(|| format!("rig {}: measuring the camera's noise", rig.name))?;
    let config = &noise.apply(*config);
    let dir = args.out.join(&rig.name);
    std::fs::create_dir_all(&dir).with_context(|| format!("{}: cannot create", dir.display()))?;
    base::png::write_gray8(&dir.join("background.png"), w, h, &bg)?;
    let mut detector = Detector::new(*config, w, h, Some(Frame { width: w, height: h, pixels: &bg }))?;
    // Pixel -> surface.
    let plane = plane_frame(&scene);
    let mapping = match plane {
        Some((c, e1, e2)) => {
            let mut pairs = Vec::new();
            for j in 0..5 {
                for i in 0..5 {
                    let p = c + e1 * (-80.0 + 40.0 * i as f64) + e2 * (-80.0 + 40.0 * j as f64);
                    let q = DVec3::new(p.x, p.y, -p.z);
                    if let Some(px) = ir.camera.pinhole.project(q).filter(|px| ir.camera.pinhole.inside(*px)) {
                        let m = to_metric_plane(p, c, e1, e2);
                        pairs.push((px, DVec2::new(m.x, m.y)));
                    }
                }
            }
            Mapping::homography(&pairs)?
        }
        None => Mapping::lookup(
            w,
            h,
            ir.surface_map()
                .into_iter()
                .map(|s| s.map(|(p, face)| SurfacePoint { position: p, face: Some(face) }))
                .collect(),
        )?,
    };
    detector.scale_to_surface(&mapping.footprint_mm(w, h))?;
    // Where the error is measured: in the plane's 2-D coordinates or in 3-D.
    let to_metric = |p: DVec3| -> DVec3 {
        match plane {
            Some((c, e1, e2)) => to_metric_plane(p, c, e1, e2),
            None => p,
        }
    };
    // The indicated points: on a curved target, 8 test points then 4 calibration points spread
    // over what the camera and the projector both see well.
    let curved_points = if plane.is_none() { well_seen_points(&scene, &ir, &bg, config)? } else { Vec::new() };
    let targets: Vec<(DVec3, DVec3)> = match plane {
        Some((pc, e1, e2)) => {
            let mut v = Vec::new();
            for j in [-1.0, 0.0, 1.0] {
                for i in [-1.0, 0.0, 1.0] {
                    let p = pc + e1 * (50.0 * i) + e2 * (50.0 * j);
                    v.extend(surface_under(&scene, p.x, p.y));
                }
            }
            v
        }
        None => curved_points.iter().copied().take(8).collect(),
    };
    anyhow::ensure!(!targets.is_empty(), "rig {}: no target point lies under the plate's view", rig.name);
    // Calibration: four touches, exactly on known points away from the test points, measure the
    // shift from the edge blob to the contact.
    let calib: Vec<(DVec3, DVec3)> = match plane {
        Some((pc, e1, e2)) => [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)]
            .iter()
            .filter_map(|&(i, j)| {
                let p = pc + e1 * (25.0 * i) + e2 * (25.0 * j);
                surface_under(&scene, p.x, p.y)
            })
            .collect(),
        None => curved_points.iter().copied().skip(8).take(4).collect(),
    };
    let (mut pairs, mut px_shift) = (Vec::new(), Vec::new());
    for (k, &(p, n)) in calib.iter().enumerate() {
        let hand = Hand::pointing(p, n, -DVec3::Y, HandPose::Touching);
        let (frame, _) = ir.frame(Some(&hand), base::seed::calibration_touch(args.seed, k as u64), &())?;
        let fr = Frame { width: w, height: h, pixels: &frame.pixels };
        let blobs = if k == 0 {
            let stages = dir.join("stages-calibration");
            std::fs::create_dir_all(&stages)?;
            base::png::write_gray8(&dir.join("calibration.png"), w, h, &frame.pixels)?;
            detector.detect_debug(fr, "calibration 0", &stages)?
        } else {
            detector.detect(fr, &format!("calibration {k}"))?
        };
        if let Some(truth) = frame.truth.first().and_then(|t| t.pixel)
            && let Some(b) = blobs
                .iter()
                .filter(|b| (b.centroid - truth).length() < 60.0)
                .min_by(|a, b| (a.centroid - truth).length().total_cmp(&(b.centroid - truth).length()))
        {
            pairs.push((b.centroid, to_metric(p)));
            px_shift.push(truth - b.centroid);
        }
    }
    let locator = touch::Locator::calibrate(mapping, &pairs)
        .with_context(|| format!("rig {}: no calibration touch was detected", rig.name))?;
    // The same shift in pixels, for the error in camera pixels.
    let offset_px = px_shift.iter().sum::<DVec2>() / px_shift.len().max(1) as f64;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(args.seed);
    let scatter = Normal::new(0.0, args.scatter_mm.max(0.0)).context("--scatter-mm")?;
    let (mut err_mm, mut err_px, mut err_ind) = (Vec::new(), Vec::new(), Vec::new());
    let (mut touches, mut found, mut hovers, mut false_pos) = (0usize, 0usize, 0usize, 0usize);
    let mut false_touches = 0usize;
    let mut frame_index = 0;
    // Every frame's outcome, for the JSON.
    let mut samples = Vec::new();
    let pb = indicatif::ProgressBar::new((targets.len() * (args.touches + 1)) as u64);
    pb.set_message(format!("touch-eval {}", rig.name));
    for (k, &(indicated, n)) in targets.iter().enumerate() {
        for t in 0..=args.touches {
            let hover = t == args.touches;
            let contact = if hover {
                indicated
            } else {
                let e1 = n.any_orthonormal_vector();
                let e2 = n.cross(e1);
                let p = indicated + e1 * scatter.sample(&mut rng) + e2 * scatter.sample(&mut rng);
                surface_under(&scene, p.x, p.y).map_or(indicated, |s| s.0)
            };
            let normal = surface_under(&scene, contact.x, contact.y).map_or(n, |s| s.1);
            let pose = if hover { HandPose::Hovering(10.0) } else { HandPose::Touching };
            let hand = Hand::pointing(contact, normal, -DVec3::Y, pose);
            frame_index += 1;
            let (frame, _) = ir.frame(Some(&hand), base::seed::study_touch(args.seed, frame_index), &())?;
            let fr = Frame { width: w, height: h, pixels: &frame.pixels };
            let blobs = if k == 0 && t == 0 {
                let stages = dir.join("stages");
                std::fs::create_dir_all(&stages)?;
                base::png::write_gray8(&dir.join("touch.png"), w, h, &frame.pixels)?;
                detector.detect_debug(fr, "touch", &stages)?
            } else {
                if k == 0 && hover {
                    base::png::write_gray8(&dir.join("hover.png"), w, h, &frame.pixels)?;
                }
                detector.detect(fr, &format!("point {k} touch {t}"))?
            };
            if args.all_frames {
                let frames = dir.join("frames");
                std::fs::create_dir_all(&frames)?;
                let name = if hover { format!("point-{k}-hover.png") } else { format!("point-{k}-touch-{t}.png") };
                base::png::write_gray8(&frames.join(name), w, h, &frame.pixels)?;
            }
            pb.inc(1);
            let truth_px = frame.truth.first().and_then(|t| t.pixel);
            let mut sample = serde_json::json!({
                "point": k, "hover": hover, "indicated_mm": indicated.to_array(), "contact_mm": contact.to_array(),
                "truth_px": truth_px.map(|p| p.to_array()),
                "blobs": blobs.iter().map(|b| serde_json::json!({"centroid_px": b.centroid.to_array(), "area_px": b.area, "peak_edge": b.peak_edge, "elongation": b.elongation, "traced_elongation": b.traced_elongation})).collect::<Vec<_>>(),
            });
            if hover {
                hovers += 1;
                false_pos += usize::from(!blobs.is_empty());
                samples.push(sample);
                continue;
            }
            touches += 1;
            // Every blob but the one matched to the touch (below) is a false touch.
            let extra = blobs.len();
            let Some(truth_px) = truth_px else {
                false_touches += extra;
                samples.push(sample);
                continue;
            };
            // The touch is the blob whose located point (shifted by the calibrated offset)
            // lies nearest the truth, within a finger's reach: the edge blob sits some 20 px
            // from the contact, so the blob nearest the contact can be a piece of the finger's
            // side. The others count as false touches. (With several blobs, the error is so
            // the best one's.)
            let located = |b: &touch::Blob| (b.centroid + offset_px - truth_px).length();
            let Some(b) = blobs.iter().filter(|b| located(b) < 60.0).min_by(|a, b| located(a).total_cmp(&located(b)))
            else {
                false_touches += extra;
                samples.push(sample);
                continue;
            };
            false_touches += extra - 1;
            let Some(est) = locator.locate(b.centroid) else {
                samples.push(sample);
                continue;
            };
            found += 1;
            err_px.push((b.centroid + offset_px - truth_px).length());
            err_mm.push((est.position - to_metric(contact)).length());
            err_ind.push((est.position - to_metric(indicated)).length());
            sample["error_mm"] = serde_json::json!(err_mm.last());
            sample["error_px"] = serde_json::json!(err_px.last());
            samples.push(sample);
        }
    }
    pb.finish_and_clear();
    let stats = |v: &[f64]| -> (f64, f64) {
        let n = v.len().max(1) as f64;
        let m = v.iter().sum::<f64>() / n;
        (m, (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt())
    };
    let (mm, sm) = stats(&err_mm);
    let (mp, sp) = stats(&err_px);
    let (mi, si) = stats(&err_ind);
    Ok(serde_json::json!({
        "rig": rig.name,
        "camera_position_mm": ir.camera.pinhole.position.to_array(),
        "mapping": if plane.is_some() { "homography" } else { "lookup map" },
        "camera_noise": {"fitted": noise, "simulated": {"electrons_per_dn": ir.camera.electrons_per_dn, "read_dn": ir.camera.read_noise_dn}},
        "calibration_touches": pairs.len(), "calibrated_offset_mm": locator.offset_mm.to_array(), "calibrated_tangent_offset_mm": locator.tangent_offset_mm.map(|d| d.to_array()),
        "points": targets.len(), "touches": touches, "detected": found, "hovers": hovers,
        "mean_error_mm": mm, "sd_error_mm": sm, "mean_error_px": mp, "sd_error_px": sp,
        "mean_error_to_indicated_mm": mi, "sd_error_to_indicated_mm": si,
        "recall": found as f64 / touches.max(1) as f64,
        "false_touches_per_frame": false_touches as f64 / touches.max(1) as f64,
        "hover_false_positive_rate": false_pos as f64 / hovers.max(1) as f64,
        "frames": {"background": format!("{}/background.png", rig.name), "touch": format!("{}/touch.png", rig.name),
                   "hover": format!("{}/hover.png", rig.name), "stages": format!("{}/stages", rig.name)},
        "samples": samples,
    }))
}
