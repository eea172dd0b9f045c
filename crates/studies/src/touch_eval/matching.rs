//! Which blobs are the touch: matching a camera's blobs to the contact, fusing several
//! cameras' located touches, the calibration's guard, and the figures over samples.

use glam::{DVec2, DVec3};
use reports::StudySample;
use touch::Mapping;

/// How far (mm) a fused touch may lie from the contact and still be that touch (several
/// cameras): the longest shift the locator accepts, [`touch::MAX_LOCATOR_SHIFT_MM`].
pub const MATCH_REACH_MM: f64 = touch::MAX_LOCATOR_SHIFT_MM;

pub use touch::{FUSE_MM, fuse};

/// The study's figures over some of its samples.
pub(super) struct Figures {
    pub(super) touches: usize,
    pub(super) detected: usize,
    pub(super) hovers: usize,
    pub(super) mean_mm: f64,
    pub(super) sd_mm: f64,
    pub(super) mean_px: f64,
    pub(super) sd_px: f64,
    pub(super) mean_ind: f64,
    pub(super) sd_ind: f64,
    pub(super) recall: f64,
    pub(super) false_per_frame: f64,
    pub(super) hover_rate: f64,
}

impl Figures {
    pub(super) fn of(samples: &[StudySample], to_metric: &dyn Fn(DVec3) -> DVec3) -> Figures {
        let touches: Vec<&StudySample> = samples.iter().filter(|s| !s.hover).collect();
        let hovers: Vec<&StudySample> = samples.iter().filter(|s| s.hover).collect();
        let err_mm: Vec<f64> = touches.iter().filter_map(|s| s.error_mm).collect();
        let err_px: Vec<f64> = touches.iter().filter_map(|s| s.error_px).collect();
        let err_ind: Vec<f64> = touches
            .iter()
            .filter_map(|s| {
                Some((DVec3::from_array(s.located_mm?) - to_metric(DVec3::from_array(s.indicated_mm))).length())
            })
            .collect();
        let (mean_mm, sd_mm) = mean_sd(&err_mm);
        let (mean_px, sd_px) = mean_sd(&err_px);
        let (mean_ind, sd_ind) = mean_sd(&err_ind);
        let n = touches.len().max(1) as f64;
        Figures {
            touches: touches.len(),
            detected: err_mm.len(),
            hovers: hovers.len(),
            mean_mm,
            sd_mm,
            mean_px,
            sd_px,
            mean_ind,
            sd_ind,
            recall: err_mm.len() as f64 / n,
            false_per_frame: touches.iter().map(|s| s.false_blobs).sum::<usize>() as f64 / n,
            hover_rate: hovers.iter().filter(|s| s.reported() > 0).count() as f64 / hovers.len().max(1) as f64,
        }
    }
}

/// The locator of the calibration `pairs` (edge blob centroid, contact), or, where none was
/// found or their shift is longer than a finger's ([`touch::MAX_LOCATOR_SHIFT_MM`]), the
/// locator without a shift and why.
pub(super) fn guarded_locator(mapping: Mapping, pairs: &[(DVec2, DVec3)]) -> (touch::Locator, Option<String>) {
    match touch::Locator::calibrate(mapping.clone(), pairs) {
        Ok(locator) => (locator, None),
        Err(e) => (touch::Locator::new(mapping), Some(format!("{} calibration touches found: {e}", pairs.len()))),
    }
}

/// How far (camera pixels) a blob's located point may lie from the contact's pixel and still be
/// that touch: a finger's reach. The edge blob sits some 20 px from the contact.
pub const MATCH_REACH_PX: f64 = 60.0;

/// The blob that is the touch at `truth_px`: of the blob `centroids` shifted by `offset_px` (the
/// calibrated shift from edge blob to contact), the one whose shifted point lies nearest the
/// truth, within [`MATCH_REACH_PX`]. The nearest raw blob can be a piece of the finger's side,
/// hence the shift. `None` when no blob is within reach.
pub fn match_blob(centroids: &[DVec2], truth_px: DVec2, offset_px: DVec2) -> Option<usize> {
    let located = |c: DVec2| (c + offset_px - truth_px).length();
    (0..centroids.len())
        .filter(|&i| located(centroids[i]) < MATCH_REACH_PX)
        .min_by(|&a, &b| located(centroids[a]).total_cmp(&located(centroids[b])))
}

/// Mean and sample standard deviation (0 and 0 for no values, sd 0 for one).
pub fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len().max(1) as f64;
    let m = v.iter().sum::<f64>() / n;
    (m, (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt())
}
