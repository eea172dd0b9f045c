//! The rig's devices behind object-safe traits: [`Camera`] (IR and visible), [`Projector`] and
//! [`IrLeds`], each with backends chosen by the rig file's `[devices]` table
//! ([`rig::DevicesSpec`]) and opened by [`open_camera`], [`open_projector`] and [`open_leds`].
//!
//! | backend | feature | camera | projector | IR LEDs |
//! |---|---|---|---|---|
//! | simulated twins (`sim`) | `sim` | IR frames of the simulated rig, a viewer's camera | lights the simulated proxy | sets the simulated LEDs |
//! | replay / image sink | always | a folder of PNG frames ([`replay`]) | writes PNGs ([`images`]) | |
//! | OpenCV | `opencv` | `VideoCapture`: device, video file, GStreamer | | |
//! | window | `window` | | borderless fullscreen X11 window (x11rb) | |
//! | serial | `serial` | | | the LED board ([`docs/ir-leds-protocol.md`]) |
//!
//! Invariants: the traits carry no OpenCV, window or serial types, so code written against them
//! (calibration, the live apps) runs unchanged on twins in CI and on a real rig. No call blocks
//! past its timeout: a camera that delivers nothing is a [`DeviceError::Timeout`], a device that
//! went away a [`DeviceError::Gone`]. A projector shows black when dropped.
//!
//! Another rig reuses it like this, here with the image-sink projector and a replayed camera:
//! ```
//! use devices::{Camera, Projector};
//! let dir = tempfile::tempdir().unwrap();
//! let mut projector = devices::images::ImageProjector::new(dir.path(), 4, 2).unwrap();
//! projector.show(&base::frame::RgbFrame::uniform(4, 2, [255, 255, 255])).unwrap();
//! drop(projector); // black on drop: a second frame
//! // The frames it wrote, replayed as a camera (converted to gray).
//! let mut camera = devices::replay::ReplayCamera::open(dir.path()).unwrap();
//! assert_eq!(camera.grab().unwrap().pixels, vec![255; 8]);
//! assert_eq!(camera.grab().unwrap().pixels, vec![0; 8]);
//! assert!(camera.grab().is_err()); // the recording is over
//! ```
//!
//! [`docs/ir-leds-protocol.md`]: https://example.invalid/shadowless/docs/ir-leds-protocol.md

mod error;
pub mod hil;
pub mod images;
mod open;
#[cfg(feature = "opencv")]
pub mod opencv_camera;
pub mod operator;
pub mod replay;
#[cfg(feature = "serial")]
pub mod serial;
#[cfg(feature = "sim")]
pub mod sim;
#[cfg(feature = "window")]
pub mod window;

pub use base::frame::{GrayFrame, RgbFrame};
pub use error::{DeviceError, Result};
pub use open::{Devices, SimWorld, open_camera, open_leds, open_projector};
pub use operator::{Operator, Setup, TerminalOperator};

use std::time::{Duration, Instant};

/// What a camera is asked to do; `None` leaves a setting as the device has it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CameraSettings {
    /// Exposure time (microseconds).
    pub exposure_us: Option<f64>,
    /// Analog gain (dB).
    pub gain_db: Option<f64>,
    /// Frame rate (frames a second).
    pub fps: Option<f64>,
    /// How long [`Camera::grab`] waits for a frame before it fails.
    pub timeout: Duration,
}

impl Default for CameraSettings {
    fn default() -> Self {
        CameraSettings { exposure_us: None, gain_db: None, fps: None, timeout: Duration::from_secs(2) }
    }
}

/// A camera: IR (touch) or visible (calibration, closed-loop compensation).
pub trait Camera: Send {
    /// Its name and what it is (backend, model, version where the device says).
    fn describe(&self) -> String;
    /// Frame size (width, height).
    fn size(&self) -> (usize, usize);
    /// Apply `settings` where the device supports them; returns what it now uses (`None` where
    /// it cannot say or cannot set).
    fn configure(&mut self, settings: &CameraSettings) -> Result<CameraSettings>;
    /// The next frame, or a timeout error after [`CameraSettings::timeout`]; never a hang.
    fn grab(&mut self) -> Result<GrayFrame>;
    /// Frames the device produced that were not delivered (gaps in the sequence numbers).
    fn dropped(&self) -> u64;
}

/// A projector.
pub trait Projector: Send {
    /// Its name and what it is.
    fn describe(&self) -> String;
    /// Its size (width, height) in pixels; [`Projector::show`] takes frames of exactly this size.
    fn size(&self) -> (usize, usize);
    /// Show `frame`; returns when it was presented (for a window: after the swap).
    fn show(&mut self, frame: &RgbFrame) -> Result<Instant>;
    /// Show black.
    fn black(&mut self) -> Result<Instant> {
        let (w, h) = self.size();
        self.show(&RgbFrame::uniform(w, h, [0, 0, 0]))
    }
}

/// The IR LED bars beside the plate.
pub trait IrLeds: Send {
    /// Its name and what it is (firmware and protocol version for the board).
    fn describe(&self) -> String;
    /// How many bars it drives.
    fn bars(&self) -> usize;
    /// Set bar `bar` (0-based) to `level` (0 off, 255 full).
    fn set(&mut self, bar: usize, level: u8) -> Result<()>;
    /// Set every bar to `level`.
    fn all(&mut self, level: u8) -> Result<()>;
    /// The levels the device holds now, read back from it.
    fn state(&mut self) -> Result<Vec<u8>>;
}

/// Checks a frame's size against a projector's before it is shown.
pub(crate) fn check_frame(device: &str, size: (usize, usize), frame: &RgbFrame) -> Result<()> {
    if (frame.width, frame.height) != size || !frame.is_consistent() {
        return Err(DeviceError::InvalidValue {
            device: device.into(),
            field: "frame".into(),
            value: format!("{} x {} with {} bytes", frame.width, frame.height, frame.rgb.len()),
            fix: format!("the projector shows {} x {} RGB frames ({} bytes)", size.0, size.1, 3 * size.0 * size.1),
        });
    }
    Ok(())
}

/// Checks a bar index against a bar count.
#[allow(dead_code, reason = "used by the sim and serial backends")]
pub(crate) fn check_bar(device: &str, bar: usize, bars: usize) -> Result<()> {
    if bar >= bars {
        return Err(DeviceError::InvalidValue {
            device: device.into(),
            field: "bar".into(),
            value: bar.to_string(),
            fix: format!("the board drives bars 0..{}", bars.saturating_sub(1)),
        });
    }
    Ok(())
}
