//! What `shadowless-interactive` writes at the end of a session: `session.json`.

use serde::{Deserialize, Serialize};

/// A latency distribution (ms): quantiles and a histogram of 1 ms bins.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LatencyMs {
    /// Frames measured.
    pub frames: usize,
    /// Median.
    #[serde(deserialize_with = "crate::nan_if_null")]
    pub p50: f64,
    /// 99th percentile.
    #[serde(deserialize_with = "crate::nan_if_null")]
    pub p99: f64,
    /// The largest.
    #[serde(deserialize_with = "crate::nan_if_null")]
    pub max: f64,
    /// Frames per 1 ms bin, from 0 ms; the last bin holds everything beyond it.
    pub histogram: Vec<usize>,
}

/// One change of a segment's look, as the session made it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SegmentChange {
    /// The IR frame whose touch made it.
    pub frame: u64,
    /// Its time in the session (s): the frame number over the IR camera's frame rate.
    pub t_s: f64,
    /// The segment.
    pub segment: String,
    /// The look it stepped to (index into the scene's list for the segment).
    pub look: usize,
    /// The touch's point on the target (mm, plate frame).
    pub surface_mm: [f64; 3],
    /// What the scripted session made of it, where there was a script: `correct` (a scripted
    /// touch of this segment), `wrong_segment`, `hover`, `extra` (a second change during one
    /// touch) or `unscripted`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub verdict: Option<String>,
}

/// A scripted touch or hover and what became of it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScriptedEvent {
    /// When (s).
    pub start_s: f64,
    /// Until (s).
    pub end_s: f64,
    /// `touch`, `drag` or `hover`.
    pub pose: String,
    /// Fingers.
    pub fingers: usize,
    /// The plate point it aimed at (mm); a drag's start.
    pub at_mm: [f64; 2],
    /// A drag's end (mm).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub to_mm: Option<[f64; 2]>,
    /// The segment under that point (the truth), if any.
    pub segment: Option<String>,
    /// Whether a touch came down during it.
    pub detected: bool,
    /// Touch-downs the tracker reported during it (and the short credit after its end). More
    /// than its fingers: the tracker lost a touch and found it again, or saw another one
    /// (reports before 2026-12-25 lack it: 0).
    #[serde(default)]
    pub downs: usize,
    /// Whether its segment changed during it (a touch: what should happen; a hover: a fault).
    pub changed: bool,
}

/// Per segment, the scripted touches and the changes they made.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SessionSegment {
    /// The segment.
    pub segment: String,
    /// Scripted touches on it.
    pub touches_scripted: usize,
    /// Of those, how many changed it.
    pub changes_correct: usize,
    /// Scripted hovers over it.
    pub hovers: usize,
}

/// `session.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SessionReport {
    /// The rig.
    pub rig: String,
    /// The devices, as they describe themselves.
    pub devices: Vec<String>,
    /// IR frames that went through the detector.
    pub frames: usize,
    /// IR frames dropped: by the camera, and by the loop's queues (the oldest, when the
    /// detector fell behind).
    pub frames_dropped: u64,
    /// The session's length (s, the IR camera's time).
    pub duration_s: f64,
    /// Scripted touches (a scripted session only; 0 otherwise).
    pub touches_scripted: usize,
    /// Scripted touches during which a touch came down.
    pub touches_detected: usize,
    /// Scripted touches that changed the segment they were on.
    pub segment_changes_correct: usize,
    /// Changes no scripted touch asked for (a wrong segment, an extra change, none scripted).
    pub false_changes: usize,
    /// Changes during scripted hovers.
    pub hover_changes: usize,
    /// Touch-down events the tracker reported.
    pub touch_downs: usize,
    /// Per segment.
    pub segments: Vec<SessionSegment>,
    /// The scripted events and what became of them.
    pub script: Vec<ScriptedEvent>,
    /// Every change, in order.
    pub changes: Vec<SegmentChange>,
    /// From the IR frame's timestamp to the projector's presentation of the frame made from it.
    pub latency_ms: LatencyMs,
    /// Per frame, detection and tracking alone (ms).
    pub detect_ms: LatencyMs,
    /// Per frame, the render (lookup gather) alone (ms).
    pub render_ms: LatencyMs,
    /// With compensation: per frame that was solved (those after a change of the look), the
    /// compensation alone (ms).
    #[serde(default)]
    pub compensate_ms: Option<LatencyMs>,
    /// The animation of the target as the visible camera saw it, where one was written.
    pub animation: Option<String>,
    /// The same frames as an MP4, where `ffmpeg` was installed to write one.
    #[serde(default)]
    pub video: Option<String>,
    /// The scripted hand's soft shadow on the target as the visible camera saw it, where the
    /// animation was made with a hand in it.
    #[serde(default)]
    pub shadow: Option<SessionShadow>,
    /// With the shadow lifted: per frame the lift was applied to (ms).
    #[serde(default)]
    pub lift_ms: Option<LatencyMs>,
    /// Each IR camera's noise model as its detector used it (sessions before 2026-12-25 did
    /// not record it).
    #[serde(default)]
    pub ir_cameras: Vec<SessionCamera>,
}

/// One IR camera of a session: the noise model its detector's thresholds were set from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SessionCamera {
    /// How the session names it (`the IR camera`, `IR camera 1`, ...).
    pub camera: String,
    /// Photo-electrons per DN of the model used.
    pub noise_electrons_per_dn: f64,
    /// Read noise (DN, rms) of the model used.
    pub noise_read_dn: f64,
    /// Where the model came from: `fitted to N background frames`, or `given` (the detector
    /// file's or the built-in default, which is the simulated camera's) with the reason a fit
    /// was not used.
    pub noise_from: String,
}

/// The hand's soft shadow in the visible camera's view of a session: over the animation's
/// frames with a hand in view, the light the target shows where the plate's visibility past
/// the hand is below 0.9 (the shadow) and above 0.99 (the rest), each against the view of the
/// same state without the hand; the view's pixels that the hand itself covers are left out.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SessionShadow {
    /// Whether the shadow was lifted (`--lift-shadow`). Each animation frame is lifted as the
    /// loop lifted it: by the map the loop had when it showed that frame (made for an earlier
    /// moment of the same hand: the script's event, or touches found near the same points),
    /// or not at all where the loop had none yet, so the figure holds the maps' lag (the first
    /// frames of a touch, a drag's moving shadow). Frames the loop lifted with no hand in view
    /// (a touch the tracker still held, a false one) are shown lifted but not measured.
    pub lifted: bool,
    /// Animation frames with a hand's shadow in view.
    pub frames: usize,
    /// View pixels in the shadow, summed over those frames.
    pub shadow_px: usize,
    /// The light kept in the shadow: its sum with the hand over its sum without.
    pub light_kept: f64,
    /// The change of the light elsewhere (with the hand over without, minus 1).
    pub rest_change: f64,
    /// With the shadow lifted: of the projector pixels lifted over the animation's renders
    /// (one per state, pose of the hand and map it was lifted by, not per frame), the fraction
    /// that white stopped short of their lift.
    #[serde(default)]
    pub clipped_fraction: Option<f64>,
}

impl LatencyMs {
    /// The distribution of `samples` (ms).
    pub fn of(samples: &[f64]) -> LatencyMs {
        let mut v: Vec<f64> = samples.iter().copied().filter(|x| x.is_finite()).collect();
        v.sort_by(f64::total_cmp);
        let q = |p: f64| if v.is_empty() { f64::NAN } else { v[((v.len() - 1) as f64 * p).round() as usize] };
        let max = v.last().copied().unwrap_or(f64::NAN);
        let bins = if v.is_empty() { 0 } else { (max.ceil() as usize + 1).min(200) };
        let mut histogram = vec![0; bins];
        for x in &v {
            let b = (x.max(0.0) as usize).min(bins.saturating_sub(1));
            histogram[b] += 1;
        }
        LatencyMs { frames: v.len(), p50: q(0.5), p99: q(0.99), max, histogram }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn latency_quantiles_and_bins() {
        let l = LatencyMs::of(&[1.5, 2.5, 0.2, 9.9, f64::NAN]);
        assert_eq!(l.frames, 4);
        assert_eq!(l.histogram.iter().sum::<usize>(), 4);
        assert_eq!(l.histogram[0], 1);
        assert_eq!(l.histogram[9], 1);
        assert_eq!(l.max, 9.9);
        let empty = LatencyMs::of(&[]);
        assert!(empty.p50.is_nan() && empty.histogram.is_empty());
        let back: LatencyMs = serde_json::from_str(&serde_json::to_string(&empty).unwrap()).unwrap();
        assert!(back.p99.is_nan());
    }
}
