//! The `ir` experiment (the paper's Fig. 12): the IR camera's frames of the proxy with no hand,
//! a two-finger touch and a 10 mm hover at the target's centre, their ground truth, and how
//! sharp the edges are at the touched points; optionally a segment study, touches spread over
//! one segment of the target, each followed by a hover of the same hand, as a frame sequence
//! for `shadowless-touch`.

use std::time::Instant;

use geometry::SegmentMap;
use glam::{DVec2, DVec3};
use optics::{GatherConfig, Scene};
use reports::{IrCameraReport, IrFrameReport, IrReport, SegmentStudyReport, SegmentTouchReport, TruthReport};

use super::sink::{Image, Sink, keep};
use super::touchable::{DetectorReach, spread, touchable_points};
use crate::{FINGER_RISE_DEG, Hand, HandPose, IrRig, Result, SimError, TouchTruth, edge_sharpness, two_fingers_from};

/// How many frames the simulated background is averaged over, as one records it at setup
/// (half a second at 120 fps): it flat-fields every frame, and the detector takes its edges as
/// the proxy's own, so its noise should be well under a frame's (an eighth, here).
pub const BACKGROUND_FRAMES: u64 = 64;

/// The [`BACKGROUND_FRAMES`] noisy exposures of `radiance` (no hand) that make the background,
/// seeded from `seed` ([`base::seed::background`]).
pub fn background_exposures(ir: &IrRig<'_>, radiance: &[f32], seed: u64) -> Vec<Vec<u8>> {
    (0..BACKGROUND_FRAMES).map(|k| ir.expose(radiance, base::seed::background(seed, k))).collect()
}

/// The background frame of `radiance`: the mean of [`background_exposures`].
pub fn background_frame(ir: &IrRig<'_>, radiance: &[f32], seed: u64) -> Vec<u8> {
    let frames = background_exposures(ir, radiance, seed);
    let views: Vec<&[u8]> = frames.iter().map(Vec::as_slice).collect();
    base::mean8(&views).unwrap_or_default()
}

/// The settings of the `ir` experiment.
#[derive(Debug, Clone, PartialEq)]
pub struct IrExperiment {
    /// The plate integration's settings (samples, seed of their jitter).
    pub gather: GatherConfig,
    /// The seed of the camera noise.
    pub seed: u64,
    /// A segment study, when asked for.
    pub segment: Option<SegmentStudy>,
}

/// A segment study's settings: which segment, and what the detector and tracker that will read
/// the frames need (so that each touch lies where the detector looks, and each goes down and
/// up again).
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentStudy {
    /// The target's segments.
    pub segments: SegmentMap,
    /// The segment to touch.
    pub name: String,
    /// What the detector ignores.
    pub reach: DetectorReach,
    /// Frames in a row the tracker needs for a touch to go down.
    pub down_frames: usize,
    /// Frames of absence after which it goes up.
    pub up_frames: usize,
}

/// The turns of a hand's arm about the normal (deg) tried, in order, for a pose clear of the
/// target: none first, then 30 deg at a time either way, to coming from the other side.
pub const ARM_TURNS_DEG: [f64; 12] = [0.0, 30.0, -30.0, 60.0, -60.0, 90.0, -90.0, 120.0, -120.0, 150.0, -150.0, 180.0];

/// How many frames each segment touch and hover lasts: a light tap takes about 100 ms, 12
/// frames at `shadowless-touch`'s default 120 fps. Each frame has its own camera noise; the
/// tracker reports a touch once the detector finds it in enough frames in a row.
pub const SEGMENT_HOLD_FRAMES: usize = 12;

/// How high each segment touch's hover is (mm): the study's, as in `touch-eval`.
pub const SEGMENT_HOVER_MM: f64 = 10.0;

/// The angles (deg) at which [`clear_pose`] tries the finger, in order.
const FINGER_RISES_DEG: [f64; 4] = [FINGER_RISE_DEG, 50.0, 65.0, 80.0];

/// The most oblique view of a segment's point that the segment study touches: the camera sees
/// it within this angle of its normal.
pub const SEGMENT_VIEW_DEG: f64 = 75.0;

/// How far a segment touch's hand stays off the target (mm; [`Hand::clearance`]) farther than
/// [`SEGMENT_APART_MM`] from the contact: half the study's hover height. A knuckle or the palm
/// a millimetre off the bunny's other ear gives the edge of a touch there, and for a sensor that
/// sees light and shadow it is one: the study poses one touch at a time.
pub const SEGMENT_CLEARANCE_MM: f64 = SEGMENT_HOVER_MM / 2.0;

/// Beyond this distance from the contact (mm) a report is another touch, not this one's (the
/// demo's "near" radius): there the rest of the hand keeps [`SEGMENT_CLEARANCE_MM`] off the
/// target. Nearer, the touching finger itself lies close to the surface.
pub const SEGMENT_APART_MM: f64 = 15.0;

/// How many touches the segment study spreads over a segment.
pub const SEGMENT_TOUCHES: usize = 12;

/// The folder (relative to the experiment's images) of the segment study's frames.
pub const SEGMENT_FOLDER: &str = "ir-segment";

fn truth_report(t: &TouchTruth) -> TruthReport {
    TruthReport {
        target_mm: t.target_mm.to_array(),
        proxy_mm: t.proxy_mm.to_array(),
        pixel: t.pixel.map(|p| p.to_array()),
        touching: t.touching,
    }
}

/// Run the `ir` experiment on `scene` of `rig`: the images go to `sink` (`ir-background.png`,
/// `ir-{touch,hover}.png` and their `-sobel.png`, and the segment study's frames under
/// [`SEGMENT_FOLDER`]), the report comes back.
pub fn ir_experiment(scene: &Scene, rig: &rig::Rig, config: &IrExperiment, sink: &dyn Sink) -> Result<IrReport> {
    let mut ir = IrRig::for_rig(scene, rig, config.gather)?;
    let bb = scene.target().aabb().ok_or_else(|| SimError::Unsuitable {
        what: "the target has no triangles".into(),
        fix: "give a target mesh with faces".into(),
    })?;
    let c = bb.center();
    let t = Instant::now();
    let background = {
        let pb = sink.phase("ir background", "nodes");
        ir.radiance(None, &*pb)?
    };
    let frame_seconds = t.elapsed().as_secs_f64();
    ir.auto_exposure(&background, 200.0);
    let (w, h) = (ir.camera.pinhole.width, ir.camera.pinhole.height);
    let bg = background_frame(&ir, &background, config.seed);
    keep(sink, "ir-background.png", Image::Gray { width: w, height: h, pixels: &bg })?;
    let from = arm_direction(scene, c);
    if from != -DVec3::Y {
        sink.say(&format!(
            "  the arm comes from ({:.2}, {:.2}) in the plate's plane: from -y the fingers would reach into the target",
            from.x, from.y
        ));
    }
    let mut frames = Vec::new();
    for (name, pose) in [("touch", HandPose::Touching), ("hover", HandPose::Hovering(10.0))] {
        frames.push(two_finger_frame(scene, &ir, c, from, name, pose, config.seed, sink)?);
    }
    let at = |f: &IrFrameReport, k: usize| f.edge_sharpness_dn_per_px.get(k).copied().unwrap_or(f64::NAN);
    let ratios: Vec<f64> = (0..2).map(|k| at(&frames[0], k) / at(&frames[1], k)).collect();
    sink.say(&format!(
        "ir on rig {}: {} camera pixels see the proxy; one frame {frame_seconds:.1} s",
        rig.name,
        ir.pixels_on_proxy()
    ));
    for (k, &r) in ratios.iter().enumerate() {
        if r.is_finite() {
            sink.say(&format!(
                "  finger {}: sharpest edge within 20 px of the touched point, touch / hover = {r:.2}",
                k + 1
            ));
        } else {
            sink.say(&format!("  finger {}: the camera does not see its touched point", k + 1));
        }
    }
    let segment_touch = match &config.segment {
        Some(study) => Some(segment_frames(scene, &ir, study, (&bg, &background), config.seed, sink)?),
        None => None,
    };
    Ok(IrReport {
        segment_touch,
        camera: IrCameraReport {
            width: w,
            height: h,
            exposure_dn_per_radiance: ir.camera.exposure,
            electrons_per_dn: ir.camera.electrons_per_dn,
            read_noise_dn: ir.camera.read_noise_dn,
            position_mm: ir.camera.pinhole.position.to_array(),
            from_rig_file: rig.ir_camera.is_some(),
        },
        leds: ir.leds.leds.len(),
        materials: serde_json::to_value(ir.materials).unwrap_or_default(),
        gather: serde_json::to_value(ir.gather).unwrap_or_default(),
        rig: rig.name.clone(),
        frames,
        background: "ir-background.png".into(),
        arm_from: [from.x, from.y],
        touch_over_hover_sharpness: ratios,
        seconds_per_frame: frame_seconds,
        seed: config.seed,
    })
}

/// The arm from -y (Fig. 12), unless the touching fingers would reach into the target away from
/// their contacts there (they are posed against the contacts' tangent planes): then turned about
/// the plate's normal, 30 deg at a time either way, to the first clear pose.
pub(crate) fn arm_direction(scene: &Scene, c: DVec3) -> DVec3 {
    ARM_TURNS_DEG
        .into_iter()
        .map(|deg| {
            let (sn, cs) = deg.to_radians().sin_cos();
            DVec3::new(sn, -cs, 0.0)
        })
        .find(|&from| {
            two_fingers_from(scene, c.x, c.y, from, HandPose::Touching)
                .is_some_and(|h| h.penetration(scene.target()) == 0.0)
        })
        .unwrap_or(-DVec3::Y)
}

/// One frame of the two-finger hand at the target's centre `c`, arm from `from`: the frame and
/// its edge image to `sink`, the sharpest edge near each touched point in the report.
#[allow(clippy::too_many_arguments)]
fn two_finger_frame(
    scene: &Scene,
    ir: &IrRig<'_>,
    c: DVec3,
    from: DVec3,
    name: &str,
    pose: HandPose,
    seed: u64,
    sink: &dyn Sink,
) -> Result<IrFrameReport> {
    let (w, h) = (ir.camera.pinhole.width, ir.camera.pinhole.height);
    let hand = two_fingers_from(scene, c.x, c.y, from, pose).ok_or_else(|| SimError::Unsuitable {
        what: "the target is not under the fingertips at its centre".into(),
        fix: "place the target under the plate's centre".into(),
    })?;
    // Where no pose is clear, said, not hidden.
    let penetration = hand.penetration(scene.target());
    if penetration > 0.0 {
        sink.say(&format!("  {name}: the hand reaches {penetration:.1} mm into the target away from its contacts"));
    }
    let t = Instant::now();
    let (frame, radiance) = {
        let pb = sink.phase(&format!("ir {name}"), "nodes");
        ir.frame(Some(&hand), base::seed::experiment_frame(seed), &*pb)?
    };
    let seconds = t.elapsed().as_secs_f64();
    keep(sink, &format!("ir-{name}.png"), Image::Gray { width: w, height: h, pixels: &frame.pixels })?;
    // Sobel magnitude of the noise-free frame (in DN), for the eye.
    let dn: Vec<f32> = radiance.iter().map(|v| (*v as f64 * ir.camera.exposure) as f32).collect();
    let sobel: Vec<u8> = (0..w * h)
        .map(|i| {
            let p = DVec2::new((i % w) as f64, (i / w) as f64);
            (edge_sharpness(&dn, w, p, 0.0) / 4.0).round().clamp(0.0, 255.0) as u8
        })
        .collect();
    keep(sink, &format!("ir-{name}-sobel.png"), Image::Gray { width: w, height: h, pixels: &sobel })?;
    let at: Vec<f64> = frame.truth.iter().filter_map(|t| t.pixel).map(|p| edge_sharpness(&dn, w, p, 20.0)).collect();
    sink.say(&format!("  {name}: frame with the hand in {seconds:.1} s"));
    Ok(IrFrameReport {
        frame: format!("ir-{name}.png"),
        sobel: format!("ir-{name}-sobel.png"),
        pose: name.into(),
        truth: frame.truth.iter().map(truth_report).collect(),
        edge_sharpness_dn_per_px: at,
        seconds,
        penetration_mm: penetration,
    })
}

/// Touches spread over a segment, as frames under [`SEGMENT_FOLDER`] for `shadowless-touch`: the
/// background (`0000-background.png`), then for each touch [`SEGMENT_HOLD_FRAMES`] noisy frames
/// of it followed by one more of the bare proxy than the tracker waits before a touch goes up, so
/// that each touch goes down and up again and no id carries over; then the same for the same
/// hand hovering [`SEGMENT_HOVER_MM`] above the point, which must give none.
///
/// Where a user touches: up to [`SEGMENT_TOUCHES`] points spread (farthest-point sampling) over
/// the segment's touchable points on a 2 mm grid (seen well by the camera, lit, and inside the
/// detector's valid region), each with a hand that reaches into the target nowhere and keeps
/// clear of it away from the contact, touching and hovering ([`clear_pose`]; points without one
/// are passed over). The arm comes from down the slope (away from the plate along the surface)
/// where it can, so the finger lies below the contact as the plate sees it: a fingertip covers
/// its contact from straight above, and only the slope above it shows the plate the sharp edge.
/// Spread rather than picked, so that a study reports how much of the segment the sensor
/// covers, not its best point.
fn segment_frames(
    scene: &Scene,
    ir: &IrRig<'_>,
    study: &SegmentStudy,
    background: (&[u8], &[f32]),
    seed: u64,
    sink: &dyn Sink,
) -> Result<SegmentStudyReport> {
    let name = &study.name;
    let seg = &study.segments;
    let label = seg.label_named(name).ok_or_else(|| SimError::Unsuitable {
        what: format!("segment {name:?}"),
        fix: format!("the segment map has {:?}", seg.segments()),
    })?;
    let touchable: Vec<(DVec3, DVec3)> = touchable_points(scene, ir, background.0, 2.0, study.reach, SEGMENT_VIEW_DEG)?
        .into_iter()
        .filter(|t| seg.label_of(t.triangle) == Some(label))
        .map(|t| (t.point, t.normal))
        .collect();
    if touchable.is_empty() {
        return Err(SimError::Unsuitable {
            what: format!("segment {name}"),
            fix: "the IR camera sees none of it well enough to touch: aim `ir_camera` at it".into(),
        });
    }
    let (w, h) = (ir.camera.pinhole.width, ir.camera.pinhole.height);
    let folder = SEGMENT_FOLDER;
    keep(sink, &format!("{folder}/0000-background.png"), Image::Gray { width: w, height: h, pixels: background.0 })?;
    // In spread order, each point with a pose that keeps the hand clear of the target elsewhere.
    let mut posed = Vec::new();
    let points: Vec<DVec3> = touchable.iter().map(|t| t.0).collect();
    for i in spread(&points, points.len()) {
        if posed.len() == SEGMENT_TOUCHES {
            break;
        }
        let (p, n) = touchable[i];
        if let Some(pair) = clear_pose(scene, p, n) {
            posed.push(pair);
        }
    }
    if posed.is_empty() {
        return Err(SimError::Unsuitable {
            what: format!("segment {name}"),
            fix: "no touchable point has a hand pose clear of the target".into(),
        });
    }
    let pb = sink.phase(&format!("ir touches on {name}"), "touches");
    pb.start(posed.len() as u64);
    // Each touch (and hover) held for SEGMENT_HOLD_FRAMES (at least one frame more than the
    // tracker needs for a Down), then one more bare frame than it waits before an Up.
    let (touch_frames, bare) = (SEGMENT_HOLD_FRAMES.max(study.down_frames + 1), study.up_frames + 1);
    let mut touches = Vec::new();
    let mut index = 1u64;
    for (k, (hand, hover)) in posed.iter().enumerate() {
        // The touch, then the same hand 10 mm up: each held for `touch_frames`, then bare.
        let mut names = [Vec::new(), Vec::new()];
        for (which, pose) in [hand, hover].into_iter().enumerate() {
            let radiance = ir.radiance(Some(pose), &())?;
            for (j, r) in std::iter::repeat_n(&radiance[..], touch_frames)
                .chain(std::iter::repeat_n(background.1, bare))
                .enumerate()
            {
                let file = format!("{index:04}.png");
                // Each frame's noise its own, and no seed's frames another seed's shifted by one.
                let px = ir.expose(r, base::seed::frame(seed, index));
                keep(sink, &format!("{folder}/{file}"), Image::Gray { width: w, height: h, pixels: &px })?;
                if j < touch_frames {
                    names[which].push(file);
                }
                index += 1;
            }
        }
        let [frames, hover_frames] = names;
        touches.push(SegmentTouchReport {
            touch: k,
            frames,
            truth: ir.truth(hand).iter().map(truth_report).collect(),
            hover_frames,
            clearance_mm: hand.clearance(scene.target(), SEGMENT_APART_MM),
            hover_clearance_mm: hover.clearance(scene.target(), 0.0),
        });
        pb.advance(1);
    }
    drop(pb);
    sink.say(&format!("  {} touches spread over the {name}: frames in {folder}", posed.len()));
    Ok(SegmentStudyReport {
        segment: name.clone(),
        frames: folder.into(),
        touches,
        apart_mm: SEGMENT_APART_MM,
        hold_frames: touch_frames,
        hover_mm: SEGMENT_HOVER_MM,
    })
}

/// A touching hand at `p` (surface normal `n`) that reaches into the target nowhere and keeps
/// [`SEGMENT_CLEARANCE_MM`] off it beyond [`SEGMENT_APART_MM`] ([`Hand::clearance`]): the arm
/// from down the slope if that is clear, else turned about the normal, 30 deg at a time either
/// way, up to coming from up the slope; the finger rising at [`FINGER_RISE_DEG`], else steeper,
/// as one reaches for a narrow part. With it, the same hand hovering [`SEGMENT_HOVER_MM`] over
/// `p`.
pub fn clear_pose(scene: &Scene, p: DVec3, n: DVec3) -> Option<(Hand, Hand)> {
    clear_posing(scene, p, n, SEGMENT_HOVER_MM).map(|(from, rise)| {
        let posed = |pose| Hand::rising(&[(p, n)], from, pose, rise);
        (posed(HandPose::Touching), posed(HandPose::Hovering(SEGMENT_HOVER_MM)))
    })
}

/// The arm's direction and the finger's rise (rad) of [`clear_pose`] at `p` (normal `n`), its
/// hover `hover_mm` over `p`.
pub(crate) fn clear_posing(scene: &Scene, p: DVec3, n: DVec3, hover_mm: f64) -> Option<(DVec3, f64)> {
    let down = -(DVec3::Z - n * n.z);
    let down = if down.length() > 0.2 { down.normalize() } else { -DVec3::Y };
    let side = n.cross(down).normalize_or_zero();
    FINGER_RISES_DEG.into_iter().find_map(|rise| {
        ARM_TURNS_DEG.into_iter().find_map(|deg| {
            let (s, c) = deg.to_radians().sin_cos();
            let from = down * c + side * s;
            let posed = |pose| Hand::rising(&[(p, n)], from, pose, rise.to_radians());
            let (hand, hover) = (posed(HandPose::Touching), posed(HandPose::Hovering(hover_mm)));
            // The hover, lifted along the normal, may come nearer another part of the target.
            (hand.penetration(scene.target()) == 0.0
                && hand.clearance(scene.target(), SEGMENT_APART_MM) >= SEGMENT_CLEARANCE_MM
                && hover.clearance(scene.target(), 0.0) >= SEGMENT_CLEARANCE_MM)
                .then_some((from, rise.to_radians()))
        })
    })
}
