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
//!
//! Where touches are found and where they cannot be, measured on the simulated rigs:
//! `docs/touch-limits.md`.
//!
//! # Example
//!
//! A sharp-edged dark square on a flat background gives one blob at the square's centre, and
//! a blob seen in two frames in a row is a touch:
//!
//! ```
//! use glam::DVec2;
//! use touch::{Detector, DetectorConfig, Frame, Region, Tracker, TrackerConfig};
//!
//! let (w, h) = (120, 90);
//! let background = vec![200u8; w * h];
//! // A 30 x 30 px square 100 DN darker, over x 40..70 and y 30..60: its centre is (55, 45).
//! let inside = |i: usize| (40..70).contains(&(i % w)) && (30..60).contains(&(i / w));
//! let touched: Vec<u8> = (0..w * h).map(|i| if inside(i) { 100 } else { 200 }).collect();
//!
//! let bg = Frame { width: w, height: h, pixels: &background };
//! let mut detector = Detector::new(DetectorConfig::default(), w, h, Some(bg))?;
//! // The region processed: the frame less the valid region's 6 px border (`border_px`).
//! assert_eq!(detector.region(), Region { x: 6, y: 6, width: w - 12, height: h - 12 });
//! let blobs = detector.detect(Frame { width: w, height: h, pixels: &touched }, "frame 1")?;
//! assert_eq!(blobs.len(), 1);
//! assert!((blobs[0].centroid - DVec2::new(55.0, 45.0)).length() < 0.5, "{:?}", blobs[0]);
//!
//! // Two frames (down_frames = 2) put it down, with the first id.
//! let mut tracker = Tracker::try_new(TrackerConfig::default())?;
//! for k in 0..2 {
//!     tracker.update(k as f64 / 120.0, &[blobs[0].centroid]);
//! }
//! let active: Vec<_> = tracker.active().collect();
//! assert_eq!(active.len(), 1);
//! assert_eq!((active[0].id, active[0].position), (1, blobs[0].centroid));
//! # Ok::<(), touch::TouchError>(())
//! ```

mod detect;
mod error;
mod mapping;
mod noise;
mod source;
mod track;
mod tuio;

pub use detect::{Blob, Detector, DetectorConfig, Frame, Region};
/// Test hooks (the `test-hooks` feature): the connected components by the run-length labeller
/// and by OpenCV, for the tests that hold one to the other.
#[cfg(any(test, feature = "test-hooks"))]
pub use detect::{opencv_components, run_components};
pub use error::{Result, TouchError};
pub use mapping::{FUSE_MM, Locator, MAX_LOCATOR_SHIFT_MM, Mapping, SurfacePoint, fuse};
pub use noise::NoiseModel;
pub use source::{FrameSource, OwnedFrame};
pub use track::{ActiveTouch, OneEuro, TouchEvent, TouchPhase, Tracker, TrackerConfig};
pub use tuio::{TuioSender, TuioTouch, tuio_bundle};

/// Limit OpenCV to `n` threads (1 for the per-core benchmark).
pub fn set_threads(n: i32) -> Result<()> {
    use error::CvContext;
    opencv::core::set_num_threads(n).cv("thread count")
}
