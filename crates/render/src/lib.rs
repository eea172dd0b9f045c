//! Projection rendering for a shadowless rig: what the projector must show so that content
//! appears on the *target*, where the plate carries the light the projector paints on the
//! proxy.
//!
//! - [`ProjectorModel`]: the projector as calibrated (a `geometry::Lens`: intrinsics, OpenCV's
//!   five-coefficient distortion, pose in the plate frame) and its [`Response`] (gamma, black
//!   level).
//! - [`Lookup`]: built once per calibration. For every projector pixel, the proxy face and
//!   point its centre ray meets, the mirrored target point, its content coordinates (the
//!   target mesh's UVs, or a planar projection along the plate normal), its segment, whether
//!   the plate sees it, and a gain.
//! - [`Throughput`]: the plate's converging throughput per target point, from the optics
//!   crate's forward model run once on a uniform proxy; the gain divides it out along with the
//!   projector's own falloff on the proxy ([`Gain`], [`Compensation`]), so a uniform content
//!   looks uniform on the target rather than on the proxy.
//! - The per-frame gather ([`Lookup::gather_texture`], [`Lookup::gather_segments`],
//!   [`Lookup::gather_fn`]): content in, gain applied, response inverted through a table, an
//!   8-bit RGB projector frame (`base::frame::RgbFrame`) out, black where a pixel lights no
//!   proxy point the plate sees. Written for one core.
//!
//! Invariants: a pure crate. No OpenCV, no devices, no windows, and no file IO except
//! [`Texture::load`] (feature `image`, on by default), which reads a content image. The plate
//! frame throughout (origin at the plate's mid-plane centre, `z` its normal, proxy at `z > 0`,
//! target at `z < 0`, mirror `(x, y, z) -> (x, y, -z)`); millimetres; radians. Every error is a
//! [`RenderError`] that names what to fix.
//!
//! ```
//! use geometry::{Lens, Pinhole, Placement, Plate, proxy_of, targets};
//! use glam::DVec3;
//! use render::{Lookup, ProjectorModel, Response, Texture};
//!
//! // A 200 mm board, 300 mm under the plate, tilted 45 deg; its proxy above the plate.
//! let target = Placement::new(300.0, [45.0, 0.0, 0.0]).place(&targets::board(200.0, 200.0, 3.0))?;
//! let placed = rig::PlacedRig { proxy: proxy_of(&target), target };
//! // A small projector (160 x 90) looking at the proxy from beside it.
//! let at = DVec3::new(0.0, -450.0, 150.0);
//! let pinhole = Pinhole::looking_at(at, DVec3::new(0.0, 0.0, 300.0), DVec3::Z, 160, 90, 0.7)?;
//! let model = ProjectorModel { lens: Lens::ideal(pinhole), response: Response::default() };
//! let lookup = Lookup::build(&model, &placed, &Plate::default(), None, None)?;
//! assert!(lookup.lit() > 1000);
//! // White content: the dimmest lit pixel gets full white, the others less.
//! let mut frame = lookup.frame();
//! lookup.gather_texture(&Texture::solid([255, 255, 255]), &mut frame)?;
//! assert_eq!(frame.rgb.iter().max(), Some(&255));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod error;
mod gain;
mod gather;
mod lookup;
mod model;
mod texture;
mod throughput;

pub use error::{RenderError, Result};
pub use gain::{Compensation, Gain};
pub use gather::SegmentContent;
pub use lookup::{Lookup, PixelInfo};
pub use model::{ProjectorModel, Response};
pub use texture::{Texture, srgb_to_linear};
pub use throughput::Throughput;
