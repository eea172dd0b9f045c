//! The plate's ray model (the paper's Sec. 3.2.1): mirror holes, the flux from each proxy surface
//! element into each hole (Eq. 1), the fraction each mirror layer deflects (Eq. 2), and the
//! stray and converging flux of every hole (Eq. 3, 4), for a uniform or an image radiance on the
//! proxy. Also an explicit micro-mirror ray tracer that checks Eq. 2 without using it.
//!
//! Invariants: pure computation. No file, device or window IO here; progress is reported
//! through the [`Progress`] trait. Lengths in millimetres, angles in radians.

mod appearance;
mod content;
mod error;
mod flux;
pub mod holes;
mod layer;
mod reverse;
pub mod tracer;

pub use appearance::{
    Appearance, AppearanceConfig, Capsule, GnomonicBox, Occluder, Psf, SurfaceImage, TargetImage, TargetView,
    converging_offset, layer_offsets, stray_landings, stray_transport, target_appearance, traced_offsets,
};
pub use content::{Content, LinearImage, element_radiance, surface_uv};
pub use error::{OpticsError, Result};
pub use flux::{
    FluxConfig, HoleFlux, Scene, compute_fluxes, compute_fluxes_brute_force, element_hole_flux, flux_workload,
};
pub use holes::HoleGrid;
pub use layer::{PathClass, Paths, PlateOptics, Split, deflected_fraction, exit_direction};
pub use reverse::{GatherConfig, ProxyPoint, TargetSide, gather_on_proxy};

/// Receives progress of long computations (the apps put a progress bar behind it).
pub trait Progress: Sync {
    /// `total` units of work are coming.
    fn start(&self, _total: u64) {}
    /// `n` more units are done.
    fn advance(&self, _n: u64) {}
}

/// No progress reporting.
impl Progress for () {}
