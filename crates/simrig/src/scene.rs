//! A rig made ready for the experiments: loaded, placed, its placement checked, and its optics
//! scene prepared.

use optics::{FluxConfig, PlateOptics, Scene};

use crate::{Result, SimError};

/// Load a rig (a file or a built-in name), place its target, require its placement checks to
/// pass, and prepare the optics scene with the rig's plate model (or `optics(plate)` when
/// given).
pub fn prepare_scene(
    spec: &str,
    optics: Option<&dyn Fn(&geometry::Plate) -> PlateOptics>,
    flux: &FluxConfig,
) -> Result<(rig::Rig, Scene)> {
    let rig = rig::Rig::load_or_builtin(spec)?;
    let scene = scene_of(&rig, optics, flux)?;
    Ok((rig, scene))
}

/// How the touch studies (`touch-eval`, the touch map) prepare a rig's scene (the IR twin of
/// the live loop renders at the coarser `FluxConfig::preview`): 8 mm surface elements (a frame's hand is the change that counts, and the
/// proxy's elements only carry the LEDs' light), the default flux's stray-light nodes (every 4
/// holes) and direction raster.
pub const TOUCH_FLUX: FluxConfig =
    FluxConfig { element_mm: 8.0, node_stride: 4, direction_raster: 128, occlusion_tolerance_mm: 1.0 };

/// The optics scene of a loaded rig (see [`prepare_scene`]).
pub fn scene_of(
    rig: &rig::Rig,
    optics: Option<&dyn Fn(&geometry::Plate) -> PlateOptics>,
    flux: &FluxConfig,
) -> Result<Scene> {
    let placed = rig.place()?;
    let report = geometry::check_placement(&placed.target, &placed.proxy, &rig.plate, &rig.placement, &rig.checks);
    report.as_result(&rig.checks).map_err(|e| SimError::Placement { rig: rig.origin.clone(), cause: Box::new(e) })?;
    let optics = match optics {
        Some(f) => f(&rig.plate),
        None => {
            let rig::PlateMaterial { refractive_index, reflectance } = rig.optics.values();
            PlateOptics { refractive_index, reflectance, ..PlateOptics::paper(&rig.plate) }
        }
    };
    Scene::new(rig.plate, optics, placed.target, flux)
        .map_err(|e| SimError::Scene { rig: rig.origin.clone(), cause: Box::new(e) })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_touch_flux_is_the_default_flux_with_8_mm_elements() {
        // The touch studies' figures were recorded with these settings.
        assert_eq!(TOUCH_FLUX, FluxConfig { element_mm: 8.0, ..FluxConfig::default() });
    }
}
