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
    /// The segment the indicated point lies on (with a segment map).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub segment: Option<String>,
    /// The segment of the face the located touch maps to, when found (with a segment map).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub located_segment: Option<String>,
    /// Blobs in a touch frame other than the touch's (false touches); with several cameras,
    /// fused touches other than the touch's.
    #[serde(default)]
    pub false_blobs: usize,
    /// The located touch (mm, the study's metric frame), when found.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub located_mm: Option<[f64; 3]>,
    /// With several cameras: the touches reported after fusing the cameras' located blobs
    /// (mm). `blobs` then holds every camera's blobs, each in its own camera's pixels.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fused_mm: Option<Vec<[f64; 3]>>,
}

impl StudySample {
    /// How many touches the frame reported: its blobs, or with several cameras its fused
    /// touches.
    pub fn reported(&self) -> usize {
        self.fused_mm.as_ref().map_or(self.blobs.len(), Vec::len)
    }
}

/// One camera's figures alone, in a study of a rig with several (the same frames).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CameraTouchEval {
    /// The camera's position (mm).
    pub camera_position_mm: [f64; 3],
    /// Its calibration touches that were found.
    pub calibration_touches: usize,
    /// Why its calibrated shift was not used, if not.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration_rejected: Option<String>,
    /// Touches it found.
    pub detected: usize,
    /// Touches found over touches.
    pub recall: f64,
    /// Mean error against the contact (mm).
    pub mean_error_mm: f64,
    /// Its blobs other than the touch's, per touch frame.
    pub false_touches_per_frame: f64,
    /// Its hover frames with any blob, over hover frames.
    pub hover_false_positive_rate: f64,
    /// Per segment, with a segment map.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub segments: Vec<SegmentTouchEval>,
}

/// The touch study's figures on one segment of the target (`touch-eval --segments`), over the
/// samples of one or several seeds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SegmentTouchEval {
    /// The segment's name.
    pub segment: String,
    /// Target points on it (per seed).
    pub points: usize,
    /// Touch frames.
    pub touches: usize,
    /// Touch frames whose contact the IR camera sees (the rest cannot be found by it).
    pub seen_by_camera: usize,
    /// Touches found (a blob within the finger's reach of the contact, located on the surface).
    pub detected: usize,
    /// Found touches whose located point maps to this segment (what the interactive app steps).
    pub located_in_segment: usize,
    /// Found touches located within 4 mm of the contact.
    pub within_4mm: usize,
    /// `detected / touches`.
    pub recall: f64,
    /// Median error of the found touches against the contact (mm); 0 with none.
    pub median_error_mm: f64,
    /// Mean error (mm); 0 with none.
    pub mean_error_mm: f64,
    /// Hover frames (10 mm over each point).
    pub hovers: usize,
    /// Hover frames with any blob, over hover frames.
    pub hover_false_positive_rate: f64,
    /// Blobs other than the touch's, per touch frame.
    pub false_touches_per_frame: f64,
}

/// The per-segment figures of one rig over every seed studied.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RigSegments {
    /// The rig's name.
    pub rig: String,
    /// The seeds pooled.
    pub seeds: Vec<u64>,
    /// One entry a segment, in the segment map's order.
    pub segments: Vec<SegmentTouchEval>,
}

impl SegmentTouchEval {
    /// The figures of segment `name` over `samples` (of any number of seeds).
    pub fn of<'a>(name: &str, samples: impl IntoIterator<Item = &'a StudySample>, points: usize) -> Self {
        let on: Vec<&StudySample> = samples.into_iter().filter(|s| s.segment.as_deref() == Some(name)).collect();
        let touches: Vec<&&StudySample> = on.iter().filter(|s| !s.hover).collect();
        let hovers: Vec<&&StudySample> = on.iter().filter(|s| s.hover).collect();
        let mut errors: Vec<f64> = touches.iter().filter_map(|s| s.error_mm).collect();
        errors.sort_by(f64::total_cmp);
        let median = match errors.len() {
            0 => 0.0,
            n if n % 2 == 1 => errors[n / 2],
            n => 0.5 * (errors[n / 2 - 1] + errors[n / 2]),
        };
        let n = touches.len().max(1) as f64;
        SegmentTouchEval {
            segment: name.into(),
            points,
            touches: touches.len(),
            seen_by_camera: touches.iter().filter(|s| s.truth_px.is_some()).count(),
            detected: errors.len(),
            located_in_segment: touches
                .iter()
                .filter(|s| s.error_mm.is_some() && s.located_segment.as_deref() == Some(name))
                .count(),
            within_4mm: errors.iter().filter(|e| **e <= 4.0).count(),
            recall: errors.len() as f64 / n,
            median_error_mm: median,
            mean_error_mm: if errors.is_empty() { 0.0 } else { errors.iter().sum::<f64>() / errors.len() as f64 },
            hovers: hovers.len(),
            hover_false_positive_rate: hovers.iter().filter(|s| s.reported() > 0).count() as f64
                / hovers.len().max(1) as f64,
            false_touches_per_frame: touches.iter().map(|s| s.false_blobs).sum::<usize>() as f64 / n,
        }
    }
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
    /// The seed of this study (finger scatter, camera noise, the IR gather).
    #[serde(default)]
    pub seed: u64,
    /// With a segment map: the figures per segment.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub segments: Vec<SegmentTouchEval>,
    /// Why the calibrated shift was not used (too large for a finger's edge blob, or no
    /// calibration touch found): the located points are then the mapped blobs, unshifted.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration_rejected: Option<String>,
    /// With several IR cameras: each camera's figures alone (the top-level figures are the
    /// fused ones).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub per_camera: Vec<CameraTouchEval>,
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
    /// The seed (the first of `seeds`).
    pub seed: u64,
    /// Every seed studied (each rig's study ran once per seed: `rigs` holds one entry each).
    #[serde(default)]
    pub seeds: Vec<u64>,
    /// With a segment map: each rig's figures per segment, pooled over the seeds.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub per_segment: Vec<RigSegments>,
    /// The simulated IR cameras' sensor, `[electrons per DN, read noise DN]`, where one was
    /// given (`--sim-ir-noise`; `None`: the paper's camera, and reports before).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensor: Option<[f64; 2]>,
}
