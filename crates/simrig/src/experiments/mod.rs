//! The paper's projection experiments on a simulated rig: Table 1 (peak luminance and ANSI
//! contrast of a checker for normal projection, the shadowless rig without and with the universal
//! mask) and the hand (how much light the shadow of a hand keeps), here; the IR experiment
//! ([`ir`]), where a study may touch ([`touchable`]), and how experiments hand over their images
//! ([`sink`]) in the submodules. Each returns a report from the `reports` crate, which the apps
//! write as JSON.

pub mod appearance;
pub mod compensate;
pub mod figures;
mod images;
pub mod ir;
pub mod sink;
pub mod touchable;

use std::f64::consts::PI;

use geometry::Element;
use glam::DVec3;
use optics::{
    AppearanceConfig, Content, FluxConfig, Progress, Scene, compute_fluxes, element_radiance, target_appearance,
};

use crate::{
    Checker, Hand, HandPose, Projector, ProjectorImage, Result, ShadowRetention, ansi_contrast, checker_radiance,
    shadow_region,
};

/// Luminance per target element for the three conditions, relative to normal-projection white.
#[derive(Debug, Clone, PartialEq)]
pub struct Conditions {
    /// The projector lighting the target directly.
    pub normal: Vec<f64>,
    /// The shadowless rig without a mask.
    pub no_mask: Vec<f64>,
    /// The shadowless rig with the universal mask.
    pub mask: Vec<f64>,
}

/// Peak luminance and ANSI contrast of one condition.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Measure {
    /// Mean luminance of the white squares (relative: normal-projection white = 1).
    pub peak_luminance: f64,
    /// White-square mean over black-square mean.
    pub ansi_contrast: f64,
}

/// The rig as the experiments need it.
pub struct SimRig<'a> {
    /// The optics scene.
    pub scene: &'a Scene,
    /// Flux settings.
    pub flux: FluxConfig,
    /// The projector lighting the proxy.
    pub projector: Projector,
    /// The universal mask's open holes.
    pub open: Vec<bool>,
    /// Proxy irradiance of projector white, per element.
    proxy_white: Vec<f64>,
    /// Target irradiance of the mirrored projector's white, per element (normal projection).
    normal_white: Vec<f64>,
    /// Normal-projection white over the lit target front: the unit of luminance.
    reference: f64,
}

impl<'a> SimRig<'a> {
    /// Set the rig up: the default projector, the universal mask (uniform gray, lambda*).
    pub fn new(scene: &'a Scene, flux: FluxConfig, progress: &dyn Progress) -> Result<SimRig<'a>> {
        let proxy = geometry::proxy_of(scene.target());
        let projector = Projector::for_proxy(&proxy)?;
        projector.validate()?;
        let proxy_elements: Vec<Element> = (0..scene.target_elements().len()).map(|k| scene.proxy_element(k)).collect();
        let white = ProjectorImage::uniform(1, 1, 1.0);
        let proxy_white = projector.irradiance(&proxy, &proxy_elements, &white, &|_, _| false);
        let mirrored = Projector { pinhole: projector.pinhole.mirrored(), ..projector };
        let normal_white = mirrored.irradiance(scene.target(), scene.target_elements(), &white, &|_, _| false);
        let (mut s, mut a) = (0.0, 0.0);
        for (e, w) in scene.target_elements().iter().zip(&normal_white) {
            if *w > 0.0 {
                s += w * e.area;
                a += e.area;
            }
        }
        let gray = element_radiance(scene.target(), scene.target_elements(), Content::Uniform(0.5));
        let flux_gray = compute_fluxes(scene, &[gray], &flux, progress)?.remove(0);
        let universal = mask::solve(&flux_gray, mask::Normalisation::Max, 0.01, None).map_err(|e| {
            crate::SimError::InvalidValue { field: "universal mask".into(), value: String::new(), fix: e.to_string() }
        })?;
        let open = (0..scene.holes().len()).map(|i| !universal.mask.covered(i)).collect();
        Ok(SimRig { scene, flux, projector, open, proxy_white, normal_white, reference: s / a.max(f64::MIN_POSITIVE) })
    }

    /// The elements normal projection lights: where the measures are taken.
    pub fn lit(&self) -> Vec<bool> {
        self.normal_white.iter().map(|w| *w > 0.0).collect()
    }

    /// Relative luminance of the target for the proxy showing `factor[k]` of projector white
    /// (after the projector's response), through the mask or not, with an optional hand.
    fn shadowless(
        &self,
        factor: &[f64],
        masked: bool,
        hand: Option<&Hand>,
        progress: &dyn Progress,
    ) -> Result<Vec<f64>> {
        // A white Lambertian proxy: radiance = irradiance / pi.
        let radiance: Vec<f32> = self.proxy_white.iter().zip(factor).map(|(e, f)| (e * f / PI) as f32).collect();
        let occluder = hand.map(Hand::occluder);
        let config = AppearanceConfig { flux: self.flux, idealised: false };
        let app = target_appearance(
            self.scene,
            &radiance,
            masked.then_some(self.open.as_slice()),
            occluder.as_ref(),
            &config,
            progress,
        )?;
        Ok(app.total().map(|v| v / self.reference).collect())
    }

    /// Relative luminance of normal projection for `factor`, with an optional hand in the way.
    fn normal(&self, factor: &[f64], hand: Option<&Hand>) -> Vec<f64> {
        let white = match hand {
            None => self.normal_white.clone(),
            Some(hand) => {
                let mirrored = Projector { pinhole: self.projector.pinhole.mirrored(), ..self.projector };
                mirrored.irradiance(
                    self.scene.target(),
                    self.scene.target_elements(),
                    &ProjectorImage::uniform(1, 1, 1.0),
                    &|a, b| hand.blocks(a, b),
                )
            }
        };
        white.iter().zip(factor).map(|(w, f)| w * f / self.reference).collect()
    }

    /// Table 1: a 4 x 4 checker in the three conditions.
    pub fn table1(&self, progress: &dyn Progress) -> Result<(Conditions, [Measure; 3])> {
        let squares = checker_radiance(self.scene.target(), self.scene.target_elements(), Checker { n: 4 });
        let (white, black) = (self.projector.response(1.0), self.projector.response(0.0));
        let factor: Vec<f64> = squares.iter().map(|(_, w)| if *w { white } else { black }).collect();
        let c = Conditions {
            normal: self.normal(&factor, None),
            no_mask: self.shadowless(&factor, false, None, progress)?,
            mask: self.shadowless(&factor, true, None, progress)?,
        };
        let lit = self.lit();
        let measure = |l: &[f64]| {
            let (peak, contrast) = ansi_contrast(self.scene.target_elements(), &squares, l, &lit);
            Measure { peak_luminance: peak, ansi_contrast: contrast }
        };
        let m = [measure(&c.normal), measure(&c.no_mask), measure(&c.mask)];
        Ok((c, m))
    }

    /// A hand touching (or hovering over) the target's centre, the arm coming from `-y`.
    pub fn hand_at_centre(&self, pose: HandPose) -> Hand {
        let bb = self.scene.target().aabb().unwrap_or(geometry::Aabb { min: DVec3::ZERO, max: DVec3::ZERO });
        // The front element nearest the centre of the bounding box, seen from the plate.
        let c = bb.center();
        let e = self
            .scene
            .target_elements()
            .iter()
            .filter(|e| e.normal.z > 0.3)
            .min_by(|a, b| {
                let da = (a.center.x - c.x).hypot(a.center.y - c.y) - 1e-3 * a.center.z;
                let db = (b.center.x - c.x).hypot(b.center.y - c.y) - 1e-3 * b.center.z;
                da.total_cmp(&db)
            })
            .copied()
            .unwrap_or(self.scene.target_elements()[0]);
        Hand::pointing(e.center, e.normal, -DVec3::Y, pose)
    }

    /// The hand experiment: white projection, the hand touching the centre; the shadow region is
    /// where it shadows normal projection. Returns the conditions with the hand, without it, the
    /// region, and the retention for normal, no mask, mask.
    #[allow(clippy::type_complexity)]
    pub fn hand(
        &self,
        hand: &Hand,
        progress: &dyn Progress,
    ) -> Result<(Conditions, Conditions, Vec<bool>, [ShadowRetention; 3])> {
        let factor = vec![self.projector.response(1.0); self.scene.target_elements().len()];
        let without = Conditions {
            normal: self.normal(&factor, None),
            no_mask: self.shadowless(&factor, false, None, progress)?,
            mask: self.shadowless(&factor, true, None, progress)?,
        };
        let with = Conditions {
            normal: self.normal(&factor, Some(hand)),
            no_mask: self.shadowless(&factor, false, Some(hand), progress)?,
            mask: self.shadowless(&factor, true, Some(hand), progress)?,
        };
        let region = shadow_region(&without.normal, &with.normal);
        let els = self.scene.target_elements();
        let r = [
            ShadowRetention::of(els, &region, &with.normal, &without.normal),
            ShadowRetention::of(els, &region, &with.no_mask, &without.no_mask),
            ShadowRetention::of(els, &region, &with.mask, &without.mask),
        ];
        Ok((with, without, region, r))
    }

    /// The hand's soft shadow compensated, through the universal mask: each element's light
    /// divided by the plate's visibility past the hand (`compensation::plate_visibility`, its
    /// own count over the holes, not the forward model's), under one global gain chosen so
    /// that at most 1 % of the lit elements would need more than white (open loop); then one
    /// closed-loop step: a camera seeing the target (the simulated plate stands in for it, per
    /// element) gives each element's measured visibility, the light it kept of what it was
    /// sent, and the gain and each element's light are chosen again by the same rule on it.
    /// The measured visibility is lower than the model's in the shadow (the hand also cuts
    /// stray light the model does not count), so the gain drops. Returns the luminance
    /// with the hand and the report row, against `without` (the mask condition without the
    /// hand at full white) over `region`.
    pub fn compensate_shadow(
        &self,
        hand: &Hand,
        without: &[f64],
        region: &[bool],
        progress: &dyn Progress,
    ) -> Result<(Vec<f64>, reports::CompensatedShadow)> {
        let els = self.scene.target_elements();
        let centers: Vec<DVec3> = els.iter().map(|e| e.center).collect();
        let normals: Vec<DVec3> = els.iter().map(|e| e.normal).collect();
        let occluder = hand.occluder();
        let vis = compensation::plate_visibility(self.scene, &centers, &normals, Some(&self.open), &occluder, 10.0)?;
        let lit = self.lit();
        let mut seen: Vec<f32> = vis.iter().zip(&lit).filter(|(v, l)| **l && **v > 0.05).map(|(v, _)| *v).collect();
        seen.sort_by(f32::total_cmp);
        let gain = f64::from(seen.get(seen.len() / 100).copied().unwrap_or(1.0)).clamp(0.05, 1.0);
        let white = self.projector.response(1.0);
        let mut clipped = 0usize;
        let factor: Vec<f64> = vis
            .iter()
            .zip(&lit)
            .map(|(v, l)| {
                let want = gain / f64::from(v.max(1e-3));
                if *l && want > 1.0 {
                    clipped += 1;
                }
                white * want.min(1.0)
            })
            .collect();
        let open_loop = self.shadowless(&factor, true, Some(hand), progress)?;
        let reference: Vec<f64> = without.iter().map(|v| v * gain).collect();
        let open_retention = ShadowRetention::of(els, region, &open_loop, &reference).retention;
        // One closed-loop step: a camera that sees the target (here the simulated plate's
        // own prediction of it, per element) tells what each element keeps of the light it
        // was sent, its measured visibility `m` (the model's `plate_visibility` misses the
        // stray light the hand also cuts). The gain is chosen again by the open loop's rule on
        // the measured visibility (at most 1 % of the lit elements wanting more than white),
        // and each element is sent `gain / m`, within white.
        let measured: Vec<f64> = factor
            .iter()
            .zip(open_loop.iter().zip(without))
            .map(|(f, (seen, full))| if *f > 0.0 && *full > 0.0 { seen * white / (f * full) } else { 0.0 })
            .collect();
        let mut seen_m: Vec<f64> =
            measured.iter().zip(&lit).filter(|(m, l)| **l && **m > 0.05).map(|(m, _)| *m).collect();
        seen_m.sort_by(f64::total_cmp);
        let gain = seen_m.get(seen_m.len() / 100).copied().unwrap_or(gain).clamp(0.05, 1.0);
        let mut clipped = 0usize;
        let factor: Vec<f64> = measured
            .iter()
            .zip(&lit)
            .zip(&factor)
            .map(|((m, l), f)| {
                if !*l || *m <= 0.0 {
                    return *f;
                }
                let want = gain / m.max(1e-3);
                if want > 1.0 {
                    clipped += 1;
                }
                white * want.min(1.0)
            })
            .collect();
        let reference: Vec<f64> = without.iter().map(|v| v * gain).collect();
        let with = self.shadowless(&factor, true, Some(hand), progress)?;
        let retention = ShadowRetention::of(els, region, &with, &reference).retention;
        let rest: Vec<bool> = lit.iter().zip(region).map(|(l, r)| *l && !*r).collect();
        let rest_change = ShadowRetention::of(els, &rest, &with, &reference).retention - 1.0;
        let (mut vs, mut area) = (0.0, 0.0);
        for (k, e) in els.iter().enumerate() {
            if region[k] {
                vs += f64::from(vis[k]) * e.area;
                area += e.area;
            }
        }
        let row = reports::CompensatedShadow {
            open_loop_retention: open_retention,
            retention,
            rest_change,
            gain,
            clipped_fraction: clipped as f64 / lit.iter().filter(|l| **l).count().max(1) as f64,
            region_visibility: if area > 0.0 { vs / area } else { f64::NAN },
        };
        Ok((with, row))
    }
}
