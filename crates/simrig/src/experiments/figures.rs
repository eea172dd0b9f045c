//! The paper's projection experiments on the simulated rig, each returning its report and handing
//! its images to a [`Sink`]: Table 1 (a checker), the hand (Fig. 1b), a 10 mm dot through the
//! masks of this target and of a 50 mm square (Fig. 6), a content image at three thresholds
//! (Fig. 8), and the universal mask against each image's optimal mask (Fig. 9).

use std::time::Instant;

use optics::{
    AppearanceConfig, Content, FluxConfig, LinearImage, Scene, TargetView, element_radiance, target_appearance,
};
use reports::{
    CapsuleReport, Fig6Condition, Fig6Report, Fig8Image, Fig8Report, Fig9Image, Fig9Paper, Fig9Report, HandReport,
    Retention, Table1Paper, Table1Report,
};

use super::images::keep_luminance;
use super::sink::Sink;
use crate::{HandPose, Measure, Result, SimError, SimRig};

fn measure(m: Measure) -> reports::Measure {
    reports::Measure { peak_luminance: m.peak_luminance, ansi_contrast: m.ansi_contrast }
}

fn flux_value(flux: &FluxConfig) -> serde_json::Value {
    serde_json::to_value(flux).unwrap_or_default()
}

/// Table 1: a 4 x 4 checker, peak luminance and ANSI contrast for normal projection, the rig
/// without a mask and with the universal mask; images `table1-{normal,no_mask,mask}.png`.
pub fn table1_experiment(
    scene: &Scene,
    rig: &str,
    flux: FluxConfig,
    view: &TargetView,
    sink: &dyn Sink,
) -> Result<Table1Report> {
    let t0 = Instant::now();
    let (c, [normal, no_mask, mask]) = {
        let pb = sink.phase("simulate", "nodes");
        let sim = SimRig::new(scene, flux, &*pb)?;
        sim.table1(&*pb)?
    };
    for (name, l) in [("normal", &c.normal), ("no_mask", &c.no_mask), ("mask", &c.mask)] {
        keep_luminance(sink, &format!("table1-{name}.png"), scene, l, view, flux.element_mm)?;
    }
    let paper = Table1Paper::PAPER;
    sink.say(&format!("table 1 on rig {rig} (luminance relative to normal-projection white):"));
    for (name, m, p) in
        [("normal", normal, paper.normal), ("no mask", no_mask, paper.no_mask), ("mask", mask, paper.mask)]
    {
        sink.say(&format!(
            "  {name:<8} peak luminance {:.3} (paper {:.3}), ANSI contrast {:.1}:1 (paper {:.0}:1)",
            m.peak_luminance, p.peak_luminance, m.ansi_contrast, p.ansi_contrast
        ));
    }
    Ok(Table1Report {
        rig: rig.into(),
        normal: measure(normal),
        no_mask: measure(no_mask),
        mask: measure(mask),
        paper,
        note: "luminance relative to normal-projection white; the model has no ambient light, so normal projection's contrast is the projector's 1 / black level".into(),
        flux: flux_value(&flux),
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// The hand (Fig. 1b): a hand touching the target's centre, arm from -y, and how much light its
/// shadow keeps; images `hand-*.png`, `nohand-*.png`, `hand-shadow-region.png`.
pub fn hand_experiment(
    scene: &Scene,
    rig: &str,
    flux: FluxConfig,
    view: &TargetView,
    sink: &dyn Sink,
) -> Result<HandReport> {
    let t0 = Instant::now();
    let pb = sink.phase("simulate", "nodes");
    let sim = SimRig::new(scene, flux, &*pb)?;
    let hand = sim.hand_at_centre(HandPose::Touching);
    let (with, without, region, [rn, rs, rm]) = sim.hand(&hand, &*pb)?;
    drop(pb);
    for (name, w, wo) in [
        ("normal", &with.normal, &without.normal),
        ("no_mask", &with.no_mask, &without.no_mask),
        ("mask", &with.mask, &without.mask),
    ] {
        keep_luminance(sink, &format!("hand-{name}.png"), scene, w, view, flux.element_mm)?;
        keep_luminance(sink, &format!("nohand-{name}.png"), scene, wo, view, flux.element_mm)?;
    }
    let region_f: Vec<f64> = region.iter().map(|r| f64::from(u8::from(*r))).collect();
    keep_luminance(sink, "hand-shadow-region.png", scene, &region_f, view, flux.element_mm)?;
    let pb = sink.phase("compensate", "nodes");
    let (comp, row) = sim.compensate_shadow(&hand, &without.mask, &region, &*pb)?;
    drop(pb);
    keep_luminance(sink, "hand-compensated.png", scene, &comp, view, flux.element_mm)?;
    sink.say(&format!(
        "hand on rig {rig}: shadow region {:.0} mm^2; light kept in it: normal projection {:.3}, shadowless {:.3}, with the universal mask {:.3}, compensated {:.3} from the plate's visibility, {:.3} after one closed-loop step (gain {:.3}, the rest {:+.1} %)",
        rn.region_mm2, rn.retention, rs.retention, rm.retention, row.open_loop_retention, row.retention, row.gain, 100.0 * row.rest_change
    ));
    Ok(HandReport {
        rig: rig.into(),
        pose: "touching the target's centre, arm from -y".into(),
        shadow_region_mm2: rn.region_mm2,
        shadow_retention: Retention { normal: rn.retention, no_mask: rs.retention, mask: rm.retention },
        compensated: Some(row),
        capsules: hand
            .capsules
            .iter()
            .map(|c| CapsuleReport { a: c.a.to_array(), b: c.b.to_array(), radius_mm: c.radius })
            .collect(),
        flux: flux_value(&flux),
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// The brightest 1 % of `values` (its 99th percentile), for one gain over several images.
fn percentile99(values: &[f32]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f32::total_cmp);
    v.get(v.len() * 99 / 100).copied().unwrap_or(0.0) as f64
}

/// Fig. 6: a white 10 mm dot at the centre of the target's surface coordinates; the ratio map,
/// the lambda = 0 masks for this target and for the 50 mm square `small` (the same plate, so the
/// same holes), and the dot seen through no mask and each; images `fig6-*.png` but the ratio
/// map, whose data come back with the report (the mask crate draws plates).
pub fn fig6_experiment(
    scene: &Scene,
    small: &Scene,
    rig: &str,
    flux: FluxConfig,
    view: &TargetView,
    sink: &dyn Sink,
) -> Result<(Fig6Report, RatioMap)> {
    let extent_of = |t: &Scene| t.target().aabb().map_or(1.0, |b| b.size().x.max(b.size().y).max(1e-9));
    let extent = extent_of(scene);
    let dot = |t: &Scene| -> Vec<f32> {
        let extent = extent_of(t);
        optics::surface_uv(t.target(), t.target_elements())
            .into_iter()
            .map(|(u, v)| f32::from(u8::from(((u - 0.5).hypot(v - 0.5)) * extent <= 5.0)))
            .collect()
    };
    let pb = sink.phase("simulate", "nodes");
    let l = dot(scene);
    let fl = optics::compute_fluxes(scene, std::slice::from_ref(&l), &flux, &*pb)?.remove(0);
    let first = mask::solve(&fl, mask::Normalisation::Max, 0.01, Some(0.0)).map_err(mask_err)?;
    let lit: Vec<bool> = fl.stray.iter().zip(&fl.converging).map(|(s, c)| *s > 0.0 || *c > 0.0).collect();
    let fl50 = optics::compute_fluxes(small, &[dot(small)], &flux, &*pb)?.remove(0);
    let second = mask::solve(&fl50, mask::Normalisation::Max, 0.01, Some(0.0)).map_err(mask_err)?;
    let open_of = |m: &mask::Mask| (0..scene.holes().len()).map(|i| !m.covered(i)).collect::<Vec<bool>>();
    let config = AppearanceConfig { flux, idealised: false };
    let mut conditions = Vec::new();
    let mut gain = 1.0;
    for (name, open) in
        [("no_mask", None), ("mask200", Some(open_of(&first.mask))), ("mask50", Some(open_of(&second.mask)))]
    {
        let app = target_appearance(scene, &l, open.as_deref(), None, &config, &*pb)?;
        if name == "no_mask" {
            // Gain for visible stray light: the no-mask stray's 99th percentile shows as white.
            gain = 1.0 / percentile99(&app.stray).max(1e-12);
        }
        let total: Vec<f64> = app.total().map(|v| v * gain).collect();
        keep_luminance(sink, &format!("fig6-{name}.png"), scene, &total, view, flux.element_mm)?;
        // Stray light inside and outside the central 50 mm of the target (surface coordinates).
        let (mut inside, mut outside) = (0.0, 0.0);
        for ((e, s), (u, v)) in scene
            .target_elements()
            .iter()
            .zip(&app.stray)
            .zip(optics::surface_uv(scene.target(), scene.target_elements()))
        {
            let f = *s as f64 * e.area;
            if ((u - 0.5).abs() * extent <= 25.0) && ((v - 0.5).abs() * extent <= 25.0) {
                inside += f
            } else {
                outside += f
            }
        }
        conditions.push(Fig6Condition {
            condition: name.into(),
            image: format!("fig6-{name}.png"),
            stray_inside_50mm: inside,
            stray_outside_50mm: outside,
            converging_flux: app.converging_flux,
        });
    }
    drop(pb);
    sink.say(&format!(
        "fig6 on rig {rig}: masks at lambda = 0 cover {:.1} % (this target) and {:.1} % (50 mm square) of the holes",
        100.0 * first.covered_fraction,
        100.0 * second.covered_fraction
    ));
    for r in &conditions {
        sink.say(&format!(
            "  {:<8} stray inside the central 50 mm {:.3e}, outside {:.3e}",
            r.condition, r.stray_inside_50mm, r.stray_outside_50mm
        ));
    }
    let report = Fig6Report {
        rig: rig.into(),
        dot_diameter_mm: 10.0,
        mask200_covered_fraction: first.covered_fraction,
        mask50_covered_fraction: second.covered_fraction,
        conditions,
        note: "images share one gain, set so the no-mask stray light is visible".into(),
    };
    Ok((report, RatioMap { ratio: first.ratio, lit }))
}

/// A mask's normalised ratio per hole, and which holes any light reaches (for `rho.png`).
#[derive(Debug, Clone, PartialEq)]
pub struct RatioMap {
    /// Per hole, the normalised ratio.
    pub ratio: Vec<f32>,
    /// Per hole, whether light reaches it.
    pub lit: Vec<bool>,
}

/// Fig. 8: the content image `img` (named `content`) at lambda = 1, lambda* and 0.1, all scaled by
/// the stray-free appearance's brightest 1 %; images `fig8-{target,lambda1,lambda_star,lambda0.1}.png`.
/// The E(lambda) curve comes back for the chart.
pub fn fig8_experiment(
    scene: &Scene,
    rig: &str,
    img: &LinearImage,
    content: &str,
    flux: FluxConfig,
    view: &TargetView,
    sink: &dyn Sink,
) -> Result<(Fig8Report, Vec<(f64, f64)>)> {
    let pb = sink.phase("simulate", "nodes");
    let l = element_radiance(scene.target(), scene.target_elements(), Content::Image(img));
    let fl = optics::compute_fluxes(scene, std::slice::from_ref(&l), &flux, &*pb)?.remove(0);
    let sol = mask::solve(&fl, mask::Normalisation::Max, 0.01, None).map_err(mask_err)?;
    let config = AppearanceConfig { flux, idealised: false };
    let free = target_appearance(scene, &l, None, None, &config, &*pb)?;
    let gain = 1.0 / percentile99(&free.converging).max(1e-12);
    let conv: Vec<f64> = free.converging.iter().map(|v| *v as f64 * gain).collect();
    keep_luminance(sink, "fig8-target.png", scene, &conv, view, flux.element_mm)?;
    let mut images = Vec::new();
    for (name, lambda) in [("lambda1", 1.0), ("lambda_star", sol.search.lambda_star), ("lambda0.1", 0.1)] {
        let s = mask::solve_at(&fl, &sol.ratio, lambda).map_err(mask_err)?;
        let open: Vec<bool> = (0..scene.holes().len()).map(|i| !s.mask.covered(i)).collect();
        let app = target_appearance(scene, &l, Some(&open), None, &config, &*pb)?;
        let total: Vec<f64> = app.total().map(|v| v * gain).collect();
        keep_luminance(sink, &format!("fig8-{name}.png"), scene, &total, view, flux.element_mm)?;
        images.push(Fig8Image { image: format!("fig8-{name}.png"), lambda, energy: s.energy });
    }
    drop(pb);
    sink.say(&format!("fig8 on rig {rig}: lambda* = {:.2}", sol.search.lambda_star));
    Ok((Fig8Report { content: content.into(), lambda_star: sol.search.lambda_star, images }, sol.search.curve))
}

/// Fig. 9: the universal mask (uniform gray) against each image's optimal mask, for `images`
/// (name, image); the masks come back for their pictures (the mask crate draws plates).
pub fn fig9_experiment(
    scene: &Scene,
    rig: &str,
    images: &[(String, LinearImage)],
    flux: &FluxConfig,
    sink: &dyn Sink,
) -> Result<(Fig9Report, Fig9Masks)> {
    let mut sets = vec![element_radiance(scene.target(), scene.target_elements(), Content::Uniform(0.5))];
    for (_, img) in images {
        sets.push(element_radiance(scene.target(), scene.target_elements(), Content::Image(img)));
    }
    let fluxes = {
        let pb = sink.phase("flux", "nodes");
        optics::compute_fluxes(scene, &sets, flux, &*pb)?
    };
    let universal = mask::solve(&fluxes[0], mask::Normalisation::Max, 0.01, None).map_err(mask_err)?;
    let (mut rows, mut optimal) = (Vec::new(), Vec::new());
    for ((name, _), fl) in images.iter().zip(&fluxes[1..]) {
        let best = mask::solve(fl, mask::Normalisation::Max, 0.01, None).map_err(mask_err)?;
        let eu = mask::energy_of(fl, &universal.mask);
        let stem = name.rsplit_once('.').map_or(name.as_str(), |s| s.0).to_owned();
        rows.push(Fig9Image {
            image: name.clone(),
            universal_energy: eu,
            optimal_energy: best.energy,
            optimal_lambda: best.search.lambda_star,
            optimal_mask: format!("fig9-optimal-{stem}.png"),
        });
        optimal.push(best.mask);
    }
    let n = rows.len().max(1) as f64;
    let mu = rows.iter().map(|r| r.universal_energy).sum::<f64>() / n;
    let mo = rows.iter().map(|r| r.optimal_energy).sum::<f64>() / n;
    sink.say(&format!("fig9 on rig {rig}: mean E universal {mu:.4}, optimal {mo:.4} (the paper: 0.661, 0.656)"));
    let report = Fig9Report {
        rig: rig.into(),
        encoding: "display".into(),
        universal_lambda: universal.search.lambda_star,
        universal_mask: "fig9-universal.png".into(),
        images: rows,
        chart: "fig9-energy.svg".into(),
        mean_universal_energy: mu,
        mean_optimal_energy: mo,
        paper: Fig9Paper { mean_universal_energy: 0.661, mean_optimal_energy: 0.656 },
    };
    Ok((report, Fig9Masks { universal: universal.mask, optimal }))
}

/// The masks of Fig. 9, for their pictures: the universal one and each image's optimal one.
#[derive(Debug, Clone)]
pub struct Fig9Masks {
    /// The universal mask.
    pub universal: mask::Mask,
    /// Each image's optimal mask, in the report's order.
    pub optimal: Vec<mask::Mask>,
}

fn mask_err(e: mask::MaskError) -> SimError {
    SimError::Mask(e)
}
