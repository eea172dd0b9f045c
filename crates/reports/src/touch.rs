//! The touch sensor's output (`shadowless-touch --json`, one JSON object a line) and the touch
//! accuracy study's report (`touch-eval.json`).

use serde::{Deserialize, Serialize};

use crate::nan_if_null;

/// A touch's phase.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum TouchPhase {
    /// It began.
    Down,
    /// It moved.
    Move,
    /// It ended.
    Up,
}

/// One tracker event, as `shadowless-touch --json` prints it (one a line).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TouchEvent {
    /// The frame it came in (its file name, or index in a video).
    pub frame: String,
    /// Down, move or up.
    pub phase: TouchPhase,
    /// The tracker's stable id.
    pub id: u32,
    /// Where, in camera pixels (continuous coordinates).
    pub pixel: [f64; 2],
    /// Where on the target (mm, plate frame), with `--rig` and where the map places it.
    pub surface_mm: Option<[f64; 3]>,
    /// The touched segment, with `--segments` and where the map places it.
    pub segment: Option<String>,
}

/// The closing line of `shadowless-touch --json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TouchRunSummary {
    /// Frames processed.
    pub frames: usize,
    /// Frames that failed (reported and skipped).
    pub failed: usize,
    /// Median frame-to-event latency (ms): detection, tracking, TUIO.
    #[serde(deserialize_with = "nan_if_null")]
    pub median_latency_ms: f64,
}

/// A line of `shadowless-touch --json`: an event, or the summary at the end.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TouchLine {
    /// A tracker event.
    Event(TouchEvent),
    /// The run's summary.
    Summary(TouchRunSummary),
}

/// One blob the detector found in a study frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyBlob {
    /// Sub-pixel centroid.
    pub centroid_px: [f64; 2],
    /// Area (pixels).
    pub area_px: i64,
    /// Its strongest edge.
    pub peak_edge: f64,
    /// Elongation of the blob.
    pub elongation: f64,
    /// Elongation of the edge traced on at half the threshold.
    pub traced_elongation: f64,
}

/// One frame of the touch study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudySample {
    /// Which target point.
    pub point: usize,
    /// A hover (10 mm up) rather than a touch.
    pub hover: bool,
    /// The point a user was asked to touch (mm).
    pub indicated_mm: [f64; 3],
    /// Where the finger met the surface (mm).
    pub contact_mm: [f64; 3],
    /// The contact's camera pixel, when the camera sees it.
    pub truth_px: Option<[f64; 2]>,
    /// What the detector found.
    pub blobs: Vec<StudyBlob>,
    /// The located touch's error against the contact (mm), when found.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error_mm: Option<f64>,
    /// The same in camera pixels.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error_px: Option<f64>,
}

/// The touch study's files of one rig (relative to the report).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyFrames {
    /// The background frame.
    pub background: String,
    /// The first touch's frame.
    pub touch: String,
    /// The first hover's frame.
    pub hover: String,
    /// Every stage of the first touch's detection.
    pub stages: String,
}

/// The camera noise of a study: fitted from the background's frames, and the simulated truth.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyNoise {
    /// `touch::NoiseModel` as fitted.
    pub fitted: serde_json::Value,
    /// The simulated camera's.
    pub simulated: SimulatedNoise,
}

/// The simulated camera's noise.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SimulatedNoise {
    /// Photo-electrons per DN.
    pub electrons_per_dn: f64,
    /// Read noise (DN).
    pub read_dn: f64,
}

/// The touch study on one rig.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RigTouchEval {
    /// The rig's name.
    pub rig: String,
    /// The IR camera's position (mm).
    pub camera_position_mm: [f64; 3],
    /// `homography` or `lookup map`.
    pub mapping: String,
    /// The camera's noise.
    pub camera_noise: StudyNoise,
    /// Calibration touches that were found.
    pub calibration_touches: usize,
    /// The calibrated shift from edge blob to contact (mm).
    pub calibrated_offset_mm: [f64; 3],
    /// On a lookup map, the fitted vector whose tangent projection is the shift.
    pub calibrated_tangent_offset_mm: Option<[f64; 3]>,
    /// Target points.
    pub points: usize,
    /// Touch frames.
    pub touches: usize,
    /// Touches found.
    pub detected: usize,
    /// Hover frames.
    pub hovers: usize,
    /// Error against the contact (mm): mean.
    pub mean_error_mm: f64,
    /// Its standard deviation.
    pub sd_error_mm: f64,
    /// Error in camera pixels: mean.
    pub mean_error_px: f64,
    /// Its standard deviation.
    pub sd_error_px: f64,
    /// Error against the indicated point (mm): mean.
    pub mean_error_to_indicated_mm: f64,
    /// Its standard deviation.
    pub sd_error_to_indicated_mm: f64,
    /// Touches found over touches.
    pub recall: f64,
    /// Blobs other than the touch's, per touch frame.
    pub false_touches_per_frame: f64,
    /// Hover frames with any blob, over hover frames.
    pub hover_false_positive_rate: f64,
    /// The example frames.
    pub frames: StudyFrames,
    /// Every frame's outcome.
    pub samples: Vec<StudySample>,
}

/// `touch-eval.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TouchEvalReport {
    /// Each rig's study.
    pub rigs: Vec<RigTouchEval>,
    /// The detector's settings (`touch::DetectorConfig`).
    pub detector: serde_json::Value,
    /// The paper's figures.
    pub paper: serde_json::Value,
    /// Touches per target point.
    pub touches_per_point: usize,
    /// The finger's scatter around the indicated point (mm, standard deviation).
    pub scatter_mm: f64,
    /// Plate samples per side of the IR gather.
    pub plate_samples: usize,
    /// The seed.
    pub seed: u64,
}
