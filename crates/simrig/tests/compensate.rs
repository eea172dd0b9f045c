//! Compensation against the forward simulation: the transport's prediction of what the target
//! shows (its converging response and its coarse stray term) checked against
//! `optics::target_appearance` run on the projector twin's light, and the compensated image
//! judged by that simulation on content the settings were not chosen on.

#![allow(clippy::unwrap_used)]

use compensation::{Compensator, Scratch, SolverConfig, Transport, TransportConfig};
use optics::{FluxConfig, PlateOptics, Scene};
use simrig::{CompensateSettings, ProjectorImage, SimRig};

fn paper_rig(flux: &FluxConfig) -> (rig::Rig, Scene) {
    let rig = rig::Rig::builtin("paper-plane").unwrap();
    let placed = rig.place().unwrap();
    let scene = Scene::new(rig.plate, PlateOptics::paper(&rig.plate), placed.target, flux).unwrap();
    (rig, scene)
}

/// Per lit cell, the target element nearest its target point.
fn cell_elements(scene: &Scene, t: &Transport) -> Vec<Option<usize>> {
    let els = scene.target_elements();
    t.cell_targets()
        .iter()
        .zip(t.cell_lit())
        .map(|(p, lit)| {
            if !lit {
                return None;
            }
            els.iter()
                .enumerate()
                .filter(|(_, e)| e.normal.z > 0.0)
                .min_by(|a, b| (a.1.center - *p).length_squared().total_cmp(&(b.1.center - *p).length_squared()))
                .map(|(k, _)| k)
        })
        .collect()
}

#[test]
fn the_transport_predicts_the_forward_simulations_light_and_its_stray_light() {
    let flux = FluxConfig { element_mm: 4.0, node_stride: 8, ..FluxConfig::default() };
    let (rig, scene) = paper_rig(&flux);
    let sim = SimRig::new(&scene, flux, &()).unwrap();
    let placed = rig.place().unwrap();
    let throughput = render::Throughput::compute(&scene, &flux, Some(&sim.open)).unwrap();
    let lookup = render::Lookup::build(&sim.projector.model(), &placed, &rig.plate, None, Some(&throughput)).unwrap();
    let config = TransportConfig::default();
    let t = Transport::build(&lookup, &scene, &flux, Some(&sim.open), sim.projector.black_level, &config).unwrap();
    let (cw, ch) = t.cells();
    let cell_el = cell_elements(&scene, &t);
    // The adjoint is exact: <A x, r> = <x, A^T r> for arbitrary x and r on the lit cells.
    let n = cw * ch;
    let x: Vec<f32> = (0..n).map(|i| ((i * 7919) % 101) as f32 / 100.0).collect();
    let r: Vec<f32> =
        (0..n).map(|i| if t.cell_lit()[i] { ((i * 104_729) % 97) as f32 / 96.0 - 0.5 } else { 0.0 }).collect();
    let (mut ax, mut atr, mut s) = (vec![0f32; n], vec![0f32; n], Scratch::default());
    t.apply(&x, &mut ax, &mut s);
    t.adjoint(&r, &mut atr, &mut s);
    let lhs: f64 = (0..n).filter(|&i| t.cell_lit()[i]).map(|i| f64::from(ax[i]) * f64::from(r[i])).sum();
    let rhs: f64 = (0..n).map(|i| f64::from(x[i]) * f64::from(atr[i])).sum();
    assert!((lhs - rhs).abs() < 1e-4 * lhs.abs().max(rhs.abs()), "<Ax, r> = {lhs}, <x, A^T r> = {rhs}");

    // The left half of the projector white, the right half black: the model's light on each
    // half against the forward simulation's (which knows nothing of cells, tiles or blocks).
    let (w, h) = t.size();
    let half = ProjectorImage::from_fn(w, h, |u, _| if u < 0.5 { 1.0 } else { 0.0 });
    let app = simrig::predict_appearance(&scene, &sim.projector, &half, &flux, Some(&sim.open)).unwrap();
    let truth: Vec<f64> = app.total().collect();
    let light: Vec<f32> = (0..n).map(|c| if (c % cw) * 2 < cw { 1.0 } else { t.black() }).collect();
    let mut y = vec![0f32; n];
    t.apply(&light, &mut y, &mut s);
    // Means over the cells well inside each half (a margin of the blur and a block).
    let (mut sums, mut counts) = ([[0.0f64; 2]; 2], [0usize; 2]);
    for c in 0..n {
        let (cx, side) = (c % cw, usize::from((c % cw) * 2 >= cw));
        let margin = 2 * config.block_cells;
        if cx.abs_diff(cw / 2) < margin {
            continue;
        }
        if let Some(k) = cell_el[c] {
            sums[side][0] += f64::from(y[c]);
            sums[side][1] += truth[k];
            counts[side] += 1;
        }
    }
    assert!(counts[0] > 100 && counts[1] > 100, "{counts:?}");
    // The units differ (the model is relative to its median cell): compare the dark half's
    // light (stray light from the bright half, and black) relative to the bright half's.
    let model = sums[1][0] / sums[0][0];
    let forward = sums[1][1] / sums[0][1];
    println!("dark half over bright half: model {model:.4}, forward simulation {forward:.4}");
    assert!(forward > 0.01, "the mask lets some stray light through: {forward}");
    assert!((model / forward - 1.0).abs() < 0.25, "model {model} against forward {forward}");
    // The bright half's shape: model and simulation proportional cell by cell (CV of the
    // ratio), where the converging light dominates.
    let ratios: Vec<f64> = (0..n)
        .filter(|&c| (c % cw) * 2 < cw && (c % cw) + 2 * config.block_cells < cw / 2)
        .filter_map(|c| cell_el[c].map(|k| truth[k] / f64::from(y[c])))
        .filter(|r| r.is_finite())
        .collect();
    let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
    let cv = (ratios.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / ratios.len() as f64).sqrt() / mean;
    println!("bright half: truth / model over {} cells, CV {cv:.3}", ratios.len());
    assert!(cv < 0.1, "the model's bright half follows the simulation's: CV {cv}");

    // Bad input: a non-finite content, a visibility of the wrong length.
    let mut comp = Compensator::new(&t, SolverConfig::default()).unwrap();
    let nan = optics::LinearImage { width: 2, height: 1, pixels: vec![0.5, f32::NAN] };
    assert!(comp.frame(&nan).is_err());
    let mut t2 = t.clone();
    assert!(t2.set_visibility(Some(vec![1.0; 3])).is_err());
    assert!(t2.set_visibility(Some(vec![f32::NAN; n])).is_err());
    assert!(Transport::build(&lookup, &scene, &flux, Some(&sim.open), 1.0, &config).is_err());
    // A hand's soft shadow: the cells it darkens get more light, the model's target is met.
    let hand = sim.hand_at_centre(simrig::HandPose::Touching);
    let vis = compensation::plate_visibility(
        &scene,
        t.cell_targets(),
        t.cell_normals(),
        Some(&sim.open),
        &hand.occluder(),
        10.0,
    )
    .unwrap();
    let mut t3 = t.clone();
    t3.set_visibility(Some(vis.clone())).unwrap();
    let mut c3 = Compensator::new(&t3, SolverConfig::default()).unwrap();
    let white = optics::LinearImage::new(1, 1, vec![1.0]).unwrap();
    let mut last = None;
    for _ in 0..4 {
        last = Some(c3.frame(&white).unwrap());
    }
    let (light, stats) = last.unwrap();
    assert!(stats.relative_residual < 0.5 * stats.photometric_residual, "{stats:?}");
    let (mut shadow, mut clear) = ((0.0f64, 0usize), (0.0f64, 0usize));
    for (p, l) in light.light.iter().enumerate() {
        let c = (p / w / 8) * cw + (p % w) / 8;
        if !t.cell_lit()[c] {
            continue;
        }
        let acc = if vis[c] < 0.8 && vis[c] > 0.3 {
            &mut shadow
        } else if vis[c] > 0.99 {
            &mut clear
        } else {
            continue;
        };
        acc.0 += f64::from(*l);
        acc.1 += 1;
    }
    let (ms, mc) = (shadow.0 / shadow.1.max(1) as f64, clear.0 / clear.1.max(1) as f64);
    println!("soft shadow: light {ms:.3} in the penumbra, {mc:.3} in the clear ({} and {} pixels)", shadow.1, clear.1);
    assert!(shadow.1 > 100 && ms > 1.2 * mc, "{ms} against {mc}");
    // An occluder that hides the whole plate: refused, not a projector image of NaN.
    t2.set_visibility(Some(vec![0.0; n])).unwrap();
    assert!(Compensator::new(&t2, SolverConfig::default()).is_err());
}

#[test]
fn compensation_beats_the_photometric_image_on_content_it_was_not_tuned_on() {
    // Settings were chosen on `astronaut` and `camera`; judged here on `chelsea` and `coffee`.
    let flux = FluxConfig { element_mm: 4.0, node_stride: 8, ..FluxConfig::default() };
    let (rig, scene) = paper_rig(&flux);
    let sim = SimRig::new(&scene, flux, &()).unwrap();
    let placed = rig.place().unwrap();
    let contents: Vec<(String, optics::LinearImage)> = ["chelsea", "coffee"]
        .iter()
        .map(|n| {
            let img = image::open(fixtures::path(&format!("natural/{n}.png"))).unwrap().to_luma8();
            let px = img.as_raw().iter().map(|v| render::srgb_to_linear(*v) as f32).collect();
            (n.to_string(), optics::LinearImage::new(img.width() as usize, img.height() as usize, px).unwrap())
        })
        .collect();
    let settings = CompensateSettings { view_pixels: 128, frames: 3, ..CompensateSettings::default() };
    let report =
        simrig::compensate_experiment(&sim, &rig.name, &placed, &rig.plate, &contents, &settings, &()).unwrap();
    for row in &report.images {
        println!("{row:?}");
        assert!(row.compensated.psnr_db > row.uncompensated.psnr_db, "{}: {row:?}", row.content);
        assert!(row.model_residual[1] < row.model_residual[0]);
        // Clipping counts the pixels of cells whose solve asks for less than black (since
        // 2026-12-24; docs/compensation.md): chelsea 6 %, coffee 26 % on this coarse
        // simulation (22 % on the full one). Not everything clips:
        assert!(row.clipped_fraction < 0.35, "{}: clipped {}", row.content, row.clipped_fraction);
        // The closed loop (a camera seeing the simulated target) keeps what the model gained
        // (chelsea +0.46 dB over the model-based image, coffee +0.07 dB, measured 2026-12-24).
        let closed = row.closed_loop.as_ref().expect("the closed loop ran (2 observations by default)");
        assert_eq!(closed.model_error.len(), 2);
        assert!(closed.quality.psnr_db > row.compensated.psnr_db - 0.3, "{}: {closed:?}", row.content);
    }
}
