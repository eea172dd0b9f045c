//! The typed contracts between shadowless's binaries: what `shadowless simulate`, `touch-eval`,
//! `shadowless hil` and `shadowless-touch --json` write, and what `cargo xtask demo` and `paper` read. A field
//! renamed on one side is a compile error on the other, not a NaN in a report.
//!
//! Each type serialises to the JSON the tools have always written (same keys). Plain data only:
//! arrays for vectors (mm, plate frame), so that this crate stays cheap for the xtask to build.
//! Settings blobs that nothing reads back (flux, gather, detector settings) travel as
//! [`serde_json::Value`]. Figures that can be undefined (a ratio over nothing) are written as
//! `null` and read back as NaN ([`nan_if_null`]).
//!
//! ```
//! use reports::{TouchEvent, TouchPhase};
//! let e = TouchEvent { frame: "0001.png".into(), phase: TouchPhase::Down, id: 3, pixel: [10.0, 20.0], surface_mm: None, segment: None };
//! let back: TouchEvent = serde_json::from_str(&serde_json::to_string(&e).unwrap()).unwrap();
//! assert_eq!(back, e);
//! ```

mod calibration;
mod experiments;
mod hil;
mod session;
mod touch;
mod touchability;

pub use calibration::*;
pub use experiments::*;
pub use hil::*;
pub use session::*;
pub use touch::*;
pub use touchability::*;

use serde::{Deserialize, Deserializer, Serialize};

/// Read a number that was written as `null` because it was not finite (serde_json writes NaN
/// and infinities as `null`) back as NaN.
pub fn nan_if_null<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// [`nan_if_null`] for each element of a list.
pub fn nans_if_null<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    Ok(Vec::<Option<f64>>::deserialize(d)?.into_iter().map(|v| v.unwrap_or(f64::NAN)).collect())
}

/// A figure of the paper beside ours.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PaperMeasure {
    /// Peak luminance relative to normal-projection white.
    pub peak_luminance: f64,
    /// ANSI contrast (x:1).
    pub ansi_contrast: f64,
}

/// Read a JSON report written by one of the tools, naming the file in the error.
pub fn read<T: serde::de::DeserializeOwned>(path: &std::path::Path) -> Result<T, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_slice(&bytes).map_err(|e| format!("{}: not the report this tool expects: {e}", path.display()))
}
