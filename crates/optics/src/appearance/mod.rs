//! The forward simulation of what the target shows: where the light that leaves the plate lands
//! on the target, as an irradiance image over the target seen along the plate normal.
//!
//! It walks the same (node, element) pairs as [`crate::compute_fluxes`], so its energy is that of
//! Eq. 3 and 4, and deposits each pair's light where it lands:
//! - converging light at the mirror point of the proxy element (then blurred by the plate's
//!   point spread function, [`Psf`], measured with the explicit micro-mirror tracer);
//! - each stray class where its ray meets the target (the per-node direction raster gives the
//!   nearest target surface along the ray);
//! - through the open holes only (a mask), and not where an [`Occluder`] (a hand) cuts the ray
//!   between the plate and the target.
//!
//! The result is an irradiance per target surface element (flux per mm^2 of target surface, in
//! units of radiance x sr), rendered on demand as an image along the plate normal
//! ([`Appearance::render`]).
//!
//! The parts: [`occluder`] (capsules in the light's way and the ray tests against them),
//! [`psf`] (the converging light's blur), [`deposit`] (the walk over (node, element) pairs and
//! where each path class lands), [`render`] (per-element values as images, and sampling them)
//! and [`index`] (the nearest target element to a point, which both the deposit and the
//! rendering look up).

mod deposit;
mod index;
mod occluder;
mod psf;
mod render;

pub use deposit::{
    Appearance, AppearanceConfig, converging_offset, layer_offsets, stray_landings, stray_transport, target_appearance,
};
pub(crate) use deposit::{shifted_depth, stray_classes};
pub use occluder::{Capsule, GnomonicBox, Occluder};
pub use psf::{Psf, traced_offsets};
pub use render::{SurfaceImage, TargetImage, TargetView};
