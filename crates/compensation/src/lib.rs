//! Compensation for a shadowless rig: the projector image that makes the *target* show the
//! content despite the plate's blur, the stray light the mask lets through and a hand's soft
//! shadow.
//!
//! - [`Transport`] ([`transport`]): the linear light transport `y = A x` from projector pixels
//!   to the target, built from the optics: per cell of pixels the converging response (the
//!   projector's falloff on the proxy times the plate's throughput), the plate's spatially
//!   varying blur as tiled kernels, and a coarse stray term from one grouped walk of the
//!   forward model; [`plate_visibility`] gives a hand's soft shadow as a visibility per point,
//!   and [`ShadowLift`] raises a projector image there within white.
//! - [`Compensator`] ([`solve`]): per frame, the bounded least-squares solve by FISTA, warm
//!   started, with the global gain chosen from what the rig reaches; the photometric image
//!   (the renderer's gain alone) and a Wiener deconvolution as baselines;
//!   [`Compensator::frame_light`] compensates a projector image a renderer already made (one
//!   compensator per colour channel), and [`Compensator::observe`] closes the loop with a
//!   calibrated camera's view of the target.
//! - [`metrics`]: PSNR and SSIM over a mask.
//!
//! Invariants: pure computation. No OpenCV, no devices, no windows, no file IO. Millimetres
//! and radians; light as a fraction of projector white; every error a [`CompensationError`]
//! that names the value and the fix; no NaN reaches a projector image (content and
//! visibilities are checked, the light is clamped into the projector's range).
//!
//! ```
//! use compensation::{Compensator, SolverConfig, Transport, TransportConfig};
//! use geometry::{Lens, Pinhole, Placement, Plate, proxy_of, targets};
//! use glam::DVec3;
//! use optics::{FluxConfig, LinearImage, PlateOptics, Scene};
//! use render::{Lookup, ProjectorModel, Response, Throughput};
//!
//! // A 100 mm board 200 mm under a 200 mm plate, tilted 30 deg; a small projector on its proxy.
//! let plate = Plate { size_mm: [200.0, 200.0], ..Plate::default() };
//! let target = Placement::new(200.0, [30.0, 0.0, 0.0]).place(&targets::board(100.0, 100.0, 3.0))?;
//! let flux = FluxConfig::preview();
//! let scene = Scene::new(plate, PlateOptics::paper(&plate), target.clone(), &flux)?;
//! let placed = rig::PlacedRig { proxy: proxy_of(&target), target };
//! let at = DVec3::new(0.0, -350.0, 150.0);
//! let pinhole = Pinhole::looking_at(at, DVec3::new(0.0, 0.0, 200.0), DVec3::Z, 160, 90, 0.6)?;
//! let model = ProjectorModel { lens: Lens::ideal(pinhole), response: Response::default() };
//! let throughput = Throughput::compute(&scene, &flux, None)?;
//! let lookup = Lookup::build(&model, &placed, &plate, None, Some(&throughput))?;
//! let transport = Transport::build(&lookup, &scene, &flux, None, 0.002, &TransportConfig::default())?;
//! let mut comp = Compensator::new(&transport, SolverConfig::default())?;
//! // A vertical ramp as content: the solve brings the model's target closer to it.
//! let ramp = LinearImage::new(8, 8, (0..64).map(|i| (i / 8) as f32 / 7.0).collect())?;
//! let (light, stats) = comp.frame(&ramp)?;
//! assert_eq!((light.width, light.height), (160, 90));
//! assert!(stats.relative_residual < stats.photometric_residual);
//! assert!(light.light.iter().all(|l| l.is_finite() && *l <= 1.0));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod blur;
mod error;
mod index;
pub mod metrics;
mod operator;
mod pixels;
mod shadow;
pub mod solve;
pub mod transport;

pub use blur::Kernel;
pub use error::{CompensationError, Result};
pub use operator::Scratch;
pub use shadow::{LiftStats, PlateWeights, ShadowLift, plate_visibility};
pub use solve::{Compensator, FrameStats, LightImage, SolverConfig};
pub use transport::{Transport, TransportConfig};

#[cfg(test)]
mod testing {
    #![allow(clippy::unwrap_used)]
    use crate::{Transport, TransportConfig};
    use geometry::{Lens, Pinhole, Placement, Plate, proxy_of, targets};
    use glam::DVec3;
    use optics::{FluxConfig, PlateOptics, Scene};
    use render::{Lookup, ProjectorModel, Response, Throughput};

    /// The crate example's rig: a 100 mm board 200 mm under a 200 mm plate, tilted 30 deg, and
    /// a 160 x 90 projector on its proxy, at the preview flux settings: its lookup and scene.
    pub(crate) fn board_lookup() -> (Lookup, Scene) {
        let plate = Plate { size_mm: [200.0, 200.0], ..Plate::default() };
        let target = Placement::new(200.0, [30.0, 0.0, 0.0]).place(&targets::board(100.0, 100.0, 3.0)).unwrap();
        let flux = FluxConfig::preview();
        let scene = Scene::new(plate, PlateOptics::paper(&plate), target.clone(), &flux).unwrap();
        let placed = rig::PlacedRig { proxy: proxy_of(&target), target };
        let at = DVec3::new(0.0, -350.0, 150.0);
        let pinhole = Pinhole::looking_at(at, DVec3::new(0.0, 0.0, 200.0), DVec3::Z, 160, 90, 0.6).unwrap();
        let model = ProjectorModel { lens: Lens::ideal(pinhole), response: Response::default() };
        let throughput = Throughput::compute(&scene, &flux, None).unwrap();
        (Lookup::build(&model, &placed, &plate, None, Some(&throughput)).unwrap(), scene)
    }

    /// [`board_lookup`]'s transport.
    pub(crate) fn board_transport(config: &TransportConfig) -> Transport {
        let (lookup, scene) = board_lookup();
        Transport::build(&lookup, &scene, &FluxConfig::preview(), None, 0.002, config).unwrap()
    }
}
