//! What `shadowless hil` writes (`target/hil/report.json` under `cargo xtask hil`).

use serde::{Deserialize, Serialize};

/// One device as the run found it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HilDevice {
    /// The rig file's backend string (`sim`, `opencv:0`, ...).
    pub backend: String,
    /// What the device says it is (model, firmware and protocol version).
    pub describe: String,
}

/// The camera check: frames over a set time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HilCamera {
    /// Frames delivered a second.
    #[serde(deserialize_with = "crate::nan_if_null")]
    pub fps: f64,
    /// Frames the camera dropped in that time.
    pub dropped: u64,
    /// Frames delivered.
    pub frames: u64,
    /// Seconds measured.
    pub seconds: f64,
}

/// The projector check: show white, time until the visible camera sees it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HilProjector {
    /// Median latency (ms) from `show` returning to the first frame that sees the change.
    #[serde(deserialize_with = "crate::nan_if_null")]
    pub latency_ms: f64,
    /// Its jitter: the standard deviation over the trials (ms).
    #[serde(deserialize_with = "crate::nan_if_null")]
    pub jitter_ms: f64,
    /// Trials.
    pub trials: usize,
    /// Mean camera level with the projector black and white (DN).
    pub black_white_dn: [f64; 2],
}

/// The LED check: each bar toggled and seen in the IR camera.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HilLeds {
    /// Bars the board drives.
    pub bars: usize,
    /// Bars whose switching off darkened the IR frame significantly.
    pub bars_seen: usize,
    /// Per bar, how much the IR frame's mean fell when it was switched off (DN).
    pub drop_dn: Vec<f64>,
    /// The significance threshold used (DN): 10 standard errors of the frame mean's noise.
    pub threshold_dn: f64,
    /// Median time of a read-back of the LED state (a serial round trip on the board) (ms).
    #[serde(deserialize_with = "crate::nan_if_null")]
    pub round_trip_ms: f64,
    /// The levels read back after each set matched what was set.
    pub read_back_ok: bool,
}

/// The whole report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HilReport {
    /// Whether every check passed.
    pub passed: bool,
    /// What failed, one line each (empty when passed).
    pub failures: Vec<String>,
    /// The rig.
    pub rig: String,
    /// The IR camera, visible camera, projector and LEDs as found.
    pub devices: Vec<HilDevice>,
    /// The IR camera's frame rate.
    pub camera: HilCamera,
    /// The projector-to-camera latency.
    pub projector: HilProjector,
    /// The LEDs.
    pub leds: HilLeds,
}
