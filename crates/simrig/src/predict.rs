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
