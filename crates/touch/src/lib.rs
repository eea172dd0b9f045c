//! Touch sensing through the plate (the paper's Sec. 3.4). The IR camera watches the proxy. The
//! plate carries the target side's IR image onto it, and a finger that touches the target gives
//! a sharp edge there; a hovering finger gives none.
//!
//! The crate runs the per-frame edge pipeline on OpenCV ([`Detector`]). It maps camera pixels to
//! the target's surface in millimetres ([`Mapping`]: a homography for planar targets, a per-pixel
//! lookup map for curved ones), each point with the mesh face it lies on, which names the
//! touched segment (a `geometry::SegmentMap` in the app). It tracks touches across frames ([`Tracker`]: stable ids, down / move / up, a 1-euro filter,
//! debounce), and sends them as TUIO 1.1 ([`TuioSender`]).
//!
//! Invariants: this crate and the camera backend of `devices` are the only places OpenCV may
//! appear; the core crates (geometry, optics, mask, simrig) never depend on it. A frame that
//! fails gives a typed error and leaves the detector ready for the next frame. Pixel
//! coordinates are continuous: pixel `(i, j)` spans `[i, i + 1) x [j, j + 1)`. Millimetres
//! throughout.

mod detect;
mod error;
mod mapping;
mod noise;
mod source;
mod track;
mod tuio;

pub use detect::{Blob, Detector, DetectorConfig, Frame, opencv_components, run_components, sobel_flat_threshold};
pub use error::{Result, TouchError};
pub use mapping::{Locator, Mapping, SurfacePoint};
pub use noise::NoiseModel;
pub use source::{FrameSource, OwnedFrame};
pub use track::{OneEuro, TouchEvent, TouchPhase, Tracker, TrackerConfig};
pub use tuio::{TuioSender, TuioTouch, tuio_bundle};

/// Limit OpenCV to `n` threads (1 for the per-core benchmark).
pub fn set_threads(n: i32) -> Result<()> {
    use error::CvContext;
    opencv::core::set_num_threads(n).cv("thread count")
}
