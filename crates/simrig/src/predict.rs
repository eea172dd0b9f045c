//! What the target shows for a projector image: the projector lights the proxy (its own
//! shadows included), the white proxy's radiance (Lambertian, `E / pi`) goes through the plate's
//! forward model (`optics::target_appearance`), and the light that lands is read per target
//! element or rendered along the plate normal. The visible camera twin (`devices::sim`) sees
//! the same chain.

use std::f64::consts::PI;

use optics::{Appearance, AppearanceConfig, FluxConfig, Scene, TargetImage, TargetView, target_appearance};

use crate::{Projector, ProjectorImage, Result};

/// The target's irradiance per element when `projector` shows `image` on the proxy of `scene`'s
/// target, through the holes with `open[i]` true (all when `None`), with stray light.
/// `flux` must be the settings the scene was built with.
pub fn predict_appearance(
    scene: &Scene,
    projector: &Projector,
    image: &ProjectorImage,
    flux: &FluxConfig,
    open: Option<&[bool]>,
) -> Result<Appearance> {
    projector.validate()?;
    let proxy = geometry::proxy_of(scene.target());
    let elements: Vec<geometry::Element> = (0..scene.target_elements().len()).map(|k| scene.proxy_element(k)).collect();
    let irradiance = projector.irradiance(&proxy, &elements, image, &|_, _| false);
    let radiance: Vec<f32> = irradiance.iter().map(|e| (e / PI) as f32).collect();
    let config = AppearanceConfig { flux: *flux, idealised: false };
    Ok(target_appearance(scene, &radiance, open, None, &config, &())?)
}

/// [`predict_appearance`] rendered along the plate normal on `view` (converging plus stray
/// light, without the plate's blur): the predicted target image.
pub fn predict_target(
    scene: &Scene,
    projector: &Projector,
    image: &ProjectorImage,
    view: &TargetView,
    flux: &FluxConfig,
) -> Result<TargetImage> {
    let app = predict_appearance(scene, projector, image, flux, None)?;
    let total: Vec<f32> = app.total().map(|v| v as f32).collect();
    Ok(Appearance::render(scene, &total, view, flux.element_mm, None))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projector_models_convert_both_ways_and_distortion_is_refused() {
        let proxy = geometry::proxy_of(
            &geometry::Placement::new(300.0, [45.0, 0.0, 0.0])
                .place(&geometry::targets::board(200.0, 200.0, 3.0))
                .unwrap(),
        );
        let p = Projector::for_proxy(&proxy).unwrap();
        let back = Projector::from_model(&p.model(), p.intensity).unwrap();
        assert_eq!(back, p);
        // The render crate's default projector is the simulated one.
        assert_eq!(render::ProjectorModel::for_proxy(&proxy).unwrap(), p.model());
        let mut m = p.model();
        m.lens.distortion.k1 = -0.1;
        assert!(Projector::from_model(&m, 1e5).is_err());
        assert!(Projector::from_model(&p.model(), f64::NAN).is_err());
    }

    #[test]
    fn a_black_frame_predicts_the_black_level_and_white_more() {
        let flux = FluxConfig::preview();
        let (rig, scene) = crate::prepare_scene("square-50", None, &flux).unwrap();
        let placed = rig.place().unwrap();
        let p = Projector::for_proxy(&placed.proxy).unwrap();
        let (w, h) = (p.pinhole.width, p.pinhole.height);
        let black = predict_appearance(&scene, &p, &ProjectorImage::uniform(w, h, 0.0), &flux, None).unwrap();
        let white = predict_appearance(&scene, &p, &ProjectorImage::uniform(w, h, 1.0), &flux, None).unwrap();
        // Linear in the proxy's radiance: black is the black level's share of white.
        let ratio = black.converging_flux / white.converging_flux;
        assert!((ratio - p.black_level).abs() < 1e-6 * p.black_level.max(1.0), "{ratio}");
        let view = TargetView::of(scene.target(), 64);
        let img = predict_target(&scene, &p, &ProjectorImage::uniform(w, h, 1.0), &view, &flux).unwrap();
        assert!(img.covered.iter().any(|c| *c) && img.pixels.iter().any(|v| *v > 0.0));
    }
}
