//! The map checked against touch-eval on full frames at touch-eval's own points and hands.

use glam::DVec3;
use optics::Progress;
use reports::{TouchabilityAgreement, TouchabilityCheck};
use simrig::{Hand, HandPose, surface_under};
use touch::DetectorConfig;

use super::{MapCamera, Touchability, found_by, predict};
use crate::{Result, TouchEval, touch_eval};

/// The check's points are numbered from here for their noisy frames' seeds, apart from the
/// grid's.
const CHECK_POINTS: u64 = 1 << 40;

/// touch-eval on full frames (camera noise on, one touch a point without scatter, a hover),
/// its points' predictions by the map, and how they agree.
pub(super) fn check_against_frames(
    spec: &str,
    settings: &Touchability,
    config: &DetectorConfig,
    scene: &optics::Scene,
    cameras: &mut [Vec<MapCamera<'_>>],
    progress: &dyn Progress,
) -> Result<(Vec<TouchabilityCheck>, TouchabilityAgreement)> {
    let study = TouchEval {
        touches: 1,
        scatter_mm: 0.0,
        plate_samples: settings.plate_samples,
        seed: settings.seed,
        segments: settings.segments.clone(),
        points_per_segment: settings.check_per_segment.max(1),
        sensor: settings.sensor,
    };
    let eval = touch_eval(spec, &study, config, &crate::Files::none(), progress)?;
    let mut check = Vec::new();
    for (n, touch) in eval.samples.iter().filter(|s| !s.hover).enumerate() {
        let Some(hover) = eval.samples.iter().find(|s| s.hover && s.point == touch.point) else { continue };
        let at = DVec3::from_array(touch.contact_mm);
        let normal = surface_under(scene, at.x, at.y).map_or(DVec3::Z, |s| s.1);
        // touch-eval's hands: posed clear of the target with a segment map, else pointing.
        let hands = if settings.segments.is_some() {
            simrig::clear_pose(scene, at, normal)
        } else {
            Some((
                Hand::pointing(at, normal, -DVec3::Y, HandPose::Touching),
                Hand::pointing(at, normal, -DVec3::Y, HandPose::Hovering(10.0)),
            ))
        };
        let margins = match &hands {
            // Numbered apart from the grid's points.
            Some((t, h)) => predict(cameras, CHECK_POINTS + n as u64, at, t, h)?.1,
            None => Vec::new(),
        };
        let touch_margin = margins.iter().map(|m| m.touch).fold(0.0, f64::max);
        let hover_margin = margins.iter().map(|m| m.hover).fold(0.0, f64::max);
        check.push(TouchabilityCheck {
            at_mm: touch.contact_mm,
            segment: touch.segment.clone(),
            predicted_edge: margins.iter().any(found_by),
            predicted_hover: margins.iter().any(|m| m.hover_blobs > 0 || m.hover_noisy > 0),
            touch_margin,
            hover_margin,
            found: touch.error_mm.is_some(),
            hover_reported: hover.reported() > 0,
            predicted_second: margins.iter().any(|m| m.touch_far_blobs > 0 || m.second_noisy > 0),
            second_reported: touch.error_mm.is_some() && touch.false_blobs > 0,
        });
    }
    let agreement = agreement_of(&check);
    Ok((check, agreement))
}

/// The confusion counts of `check` and the share of predictions that agree.
pub fn agreement_of(check: &[TouchabilityCheck]) -> TouchabilityAgreement {
    let count = |f: &dyn Fn(&TouchabilityCheck) -> bool| check.iter().filter(|c| f(c)).count();
    let a = TouchabilityAgreement {
        edge_found: count(&|c| c.predicted_edge && c.found),
        edge_missed: count(&|c| c.predicted_edge && !c.found),
        no_edge_found: count(&|c| !c.predicted_edge && c.found),
        no_edge_missed: count(&|c| !c.predicted_edge && !c.found),
        hover_predicted_reported: count(&|c| c.predicted_hover && c.hover_reported),
        hover_predicted_clean: count(&|c| c.predicted_hover && !c.hover_reported),
        hover_clean_reported: count(&|c| !c.predicted_hover && c.hover_reported),
        hover_clean_clean: count(&|c| !c.predicted_hover && !c.hover_reported),
        second_predicted_reported: count(&|c| c.predicted_second && c.second_reported),
        second_predicted_clean: count(&|c| c.predicted_second && !c.second_reported),
        second_clean_reported: count(&|c| !c.predicted_second && c.second_reported),
        second_clean_clean: count(&|c| !c.predicted_second && !c.second_reported),
        agreement: f64::NAN,
    };
    let agree = a.edge_found + a.no_edge_missed + a.hover_predicted_reported + a.hover_clean_clean;
    let all = 2 * check.len();
    TouchabilityAgreement { agreement: if all > 0 { agree as f64 / all as f64 } else { f64::NAN }, ..a }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn agreement_counts_touches_and_hovers() {
        let c = |predicted_edge, found, predicted_hover, hover_reported| TouchabilityCheck {
            at_mm: [0.0; 3],
            segment: None,
            predicted_edge,
            predicted_hover,
            touch_margin: 0.0,
            hover_margin: 0.0,
            found,
            hover_reported,
            predicted_second: predicted_hover,
            second_reported: hover_reported,
        };
        let a = agreement_of(&[c(true, true, false, false), c(true, false, false, true), c(false, false, true, true)]);
        assert_eq!((a.edge_found, a.edge_missed, a.no_edge_missed), (1, 1, 1));
        assert_eq!((a.hover_clean_clean, a.hover_clean_reported, a.hover_predicted_reported), (1, 1, 1));
        // Second blobs (here predicted and reported as the hovers are).
        assert_eq!((a.second_clean_clean, a.second_clean_reported, a.second_predicted_reported), (1, 1, 1));
        assert_eq!(a.second_predicted_clean, 0);
        // Agreeing: 2 touches of 3 and 2 hovers of 3.
        assert!((a.agreement - 4.0 / 6.0).abs() < 1e-12);
        assert!(agreement_of(&[]).agreement.is_nan());
    }
}
