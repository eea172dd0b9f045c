//! The touch map of a rig: where on its target a touch can be told from a hover and from the
//! surface's own edges, for its IR LEDs and cameras, and per segment the touchable share of the
//! area the plate sees.
//!
//! How a point is judged: on a grid over the surface the plate sees (`step_mm` apart across
//! the plate), a hand is posed touching the point and hovering 10 mm over it, clear of the rest
//! of the target (`simrig::clear_pose`, as `touch-eval --segments` poses its hands). For each
//! IR camera that sees the point's mirror on the proxy, or the surface around it within
//! [`FAR_LOOK_MM`] (where the hand's shadow can make a blob it reports), the camera's frame of
//! each hand is
//! simulated around the point alone ([`simrig::IrRig::radiance_near`]: the plate's converging
//! and stray light at the pixels whose surface lies within [`FAR_LOOK_MM`] + [`SEAM_MM`] of the
//! point across the plate, at any depth, the hand's shadow on the target within
//! [`FAR_SHADOW_MM`]), without camera noise, and added to the camera's background frame as the
//! change the hand makes. The camera's own detector, set up as `touch-eval` sets it up
//! (background, noise model fitted to background frames, scale to the surface), runs on that
//! frame: whether it finds a blob centred within [`LOOK_MM`] of the contact (the touch found),
//! one on the touch's frame beyond that but within [`FAR_LOOK_MM`] across the plate (a second
//! touch), one anywhere within [`FAR_LOOK_MM`] on the hover's (a hover's sharp shadow edge taken
//! for a touch, far from the finger as well as near it), and the strongest edge within
//! [`LOOK_MM`] of the contact in units of its threshold there ([`touch::Detector::edge_peak`]),
//! the touch's margin and the hover's. The threshold holds the noise model's false-alarm rate
//! and the allowance for the background's own edges, so a margin above 1 is an edge the
//! detector marks despite both.
//!
//! Camera noise ([`Touchability::noisy_frames`], [`NOISY_FRAMES`] by default): the same hands'
//! radiance is also exposed as the camera records it (shot and read noise, seeded per point,
//! camera, hand and frame), each noisy frame read by the camera set up again from background
//! frames of their own (its background, noise model and threshold, as touch-eval sets them up;
//! a live session sets its own up at its start). A camera finds the touch where its noise-free frame and at least half of
//! its noisy frames have the blob within reach (the tracker needs a blob in frames in a row); a
//! blob on any noisy hover frame is the hover taken, and one beyond reach on any noisy touch
//! frame a second touch: the live loop sees every frame of a hover, so a blob that noise makes
//! now and then steps a segment. A touch found on the noise-free frame only is
//! [`TouchClass::NoisyEdge`].
//!
//! A point is [`TouchClass::Touchable`] where some camera's detector finds the touch, and no
//! camera's finds the hover or a second touch; the other classes say what fails. Faces take the
//! class of their nearest grid point; faces the plate does not see are
//! [`TouchClass::HiddenFromPlate`].
//!
//! The plate's sampling ([`Touchability::renders`]): a frame is the plate's light integrated
//! over jittered samples of its holes, and a live session renders with its own jitter (its
//! `--seed`); what that moves is measured in docs/touch-limits.md ("Camera noise and the
//! plate's sampling in the map"). With `renders` > 1 each camera's frames
//! are rendered again with other jitters, each with its own background and set-up, and per
//! camera the worst render counts ([`worst_of`]): a point counts where the same camera finds
//! the touch in every render.
//!
//! What the map does not see, and the check does: a hand's shadow edges farther than
//! [`FAR_LOOK_MM`] across the plate from the point. So the map is checked against
//! `touch-eval` on full simulated frames with noise, at touch-eval's own points and hands
//! ([`Touchability::check_per_segment`]), and both are reported. The check's frames are
//! rendered with the map's seed (its first render): with `renders` > 1 its predictions are the
//! worst of the renders, its frames one of them.
//!
//! Where the map's set-up differs from the live loop's (`shadowless-interactive`): the map's
//! cameras, as touch-eval's, average 64 background frames and fit the noise model to them; the
//! live loop averages `--background-frames` (8 by default) and takes the detector's noise model
//! as given (the simulated camera's own, by default; docs/touch-limits.md says what a map set up
//! as the live loop found).

use std::path::PathBuf;
use std::time::Instant;

use glam::{DVec2, DVec3};
use optics::{GatherConfig, Progress};
use reports::{CameraMargin, SegmentTouchability, TouchClass, TouchPoint, TouchabilityReport};
use simrig::{Hand, LitBase};
use touch::{DetectorConfig, Frame};

mod check;
mod class;
mod optimise;

pub use check::agreement_of;
use check::check_against_frames;
pub(crate) use class::{class_of, found_by, worst_of};
pub use optimise::{FOOTPRINT_MARGIN_MM, PROJECTOR_CLEAR_DEG, Placed, optimise};

use crate::touch_eval::{CameraSetup, MATCH_REACH_MM, SetUp, camera_setup, detector_at_setup};
use crate::{Result, StudyError};

/// How far from the contact (mm on the target) the map looks for the touch's edge: a finger's
/// reach, as far as touch-eval takes a blob to be the touch ([`MATCH_REACH_MM`]).
pub const LOOK_MM: f64 = MATCH_REACH_MM;

/// How far beyond [`FAR_LOOK_MM`] (across the plate) the map's frames are simulated (mm): the
/// seam where the hand's simulated change ends stays this far from the blobs that count.
pub const SEAM_MM: f64 = 8.0;

/// How far around the contact (mm across the plate) the hand's shadow on the target was
/// recomputed for the map's frames before the far look: the look radius, a finger's width and
/// the plate's blur around it. The far look's radius is set from it.
pub const SHADOW_MM: f64 = 45.0;

/// How far from the point (mm across the plate, at any depth) the map looks for blobs
/// besides the touch's own: on the hover's frame (a hover taken for a touch) and on the
/// touch's frame beyond [`LOOK_MM`] (a second touch reported beside the contact). A hand's
/// shadow edges fall on the surface and are as sharp there as a contact's, so a hover, or the
/// rest of a touching hand, can be reported as a touch far from the finger, at another depth
/// (what was measured: docs/touch-limits.md, "The far look"). touch-eval counts every report of
/// a frame; the map looks as far as it recomputed the touch's shadow before ([`SHADOW_MM`]).
pub const FAR_LOOK_MM: f64 = SHADOW_MM;

/// How far around the point (mm across the plate) the hand's shadow is recomputed for the map's
/// frames: [`FAR_LOOK_MM`] with the same allowance beyond it as [`SHADOW_MM`] had beyond
/// [`LOOK_MM`].
pub const FAR_SHADOW_MM: f64 = FAR_LOOK_MM + SHADOW_MM - LOOK_MM;

/// The map's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct Touchability {
    /// Grid step across the plate (mm).
    pub step_mm: f64,
    /// Plate samples per side of the IR gather (as touch-eval's).
    pub plate_samples: usize,
    /// Seed of the plate integration, the cameras' background noise and the check's frames.
    pub seed: u64,
    /// A segment map of the target (JSON, `geometry::SegmentMap`); the whole target is one
    /// segment, `target`, without one.
    pub segments: Option<PathBuf>,
    /// Points a segment that the check studies on full frames with touch-eval (0: no check;
    /// without a segment map, touch-eval's own points).
    pub check_per_segment: usize,
    /// Frames of each hand with the camera's shot and read noise that the detector also runs
    /// on, besides the noise-free one ([`NOISY_FRAMES`] by default; 0: noise-free only, as maps
    /// were made before).
    pub noisy_frames: usize,
    /// How many times each camera's frames are rendered, each with its own jitter of the
    /// plate's samples (the first with `seed`, as before), and its own background and set-up:
    /// a point's prediction is the worst of them (the weaker edge, the fewer noisy frames
    /// finding the touch, the more blobs beside it or on the hover). A live session renders
    /// with its own jitter (docs/touch-limits.md, "Camera noise and the plate's sampling in
    /// the map"). 1 by default; the map's time grows with it.
    pub renders: usize,
    /// The simulated IR cameras' sensor: photo-electrons per DN and read noise (DN); `None`:
    /// the paper's camera (`base::camera`), which the live twins also draw unless told
    /// otherwise. A map for a camera that is noisier than the paper's.
    pub sensor: Option<(f64, f64)>,
}

/// How many frames with camera noise the map draws of each hand by default. The live loop
/// sees every frame of a touch (36 at 30 fps in a scripted 1.2 s touch) and the tracker takes a
/// blob seen in 2 frames in a row for a touch, so a blob that noise makes in one frame of ten
/// steps a segment in a third of such hovers. Six draws see a blob of that rate at least once
/// in about half of the points where it occurs, a blob of one frame in three nearly always;
/// the detector's cost is small beside the frame's gather, which the draws share.
pub const NOISY_FRAMES: usize = 6;

impl Default for Touchability {
    fn default() -> Self {
        Touchability {
            step_mm: 5.0,
            plate_samples: 12,
            seed: 1,
            segments: None,
            check_per_segment: 4,
            noisy_frames: NOISY_FRAMES,
            renders: 1,
            sensor: None,
        }
    }
}

impl Touchability {
    /// Check the settings, naming the one out of range.
    pub fn validate(&self) -> Result<()> {
        if !(self.step_mm.is_finite() && (0.5..=100.0).contains(&self.step_mm)) {
            return Err(StudyError::InvalidValue {
                field: "step_mm".into(),
                value: self.step_mm.to_string(),
                fix: "the map's grid step: 0.5 to 100 mm (5 is the default)".into(),
            });
        }
        if self.plate_samples == 0 {
            return Err(StudyError::InvalidValue {
                field: "plate_samples".into(),
                value: "0".into(),
                fix: "at least 1 plate sample a side (12 is the default)".into(),
            });
        }
        if self.check_per_segment > 1000 {
            return Err(StudyError::InvalidValue {
                field: "check_per_segment".into(),
                value: self.check_per_segment.to_string(),
                fix: "0 (no check) to 1000 points a segment (4 is the default)".into(),
            });
        }
        crate::touch_eval::check_sensor(self.sensor)?;
        if !(1..=8).contains(&self.renders) {
            return Err(StudyError::InvalidValue {
                field: "renders".into(),
                value: self.renders.to_string(),
                fix: "1 to 8 renders of each camera's frames (1 is the default)".into(),
            });
        }
        if self.noisy_frames > 64 {
            return Err(StudyError::InvalidValue {
                field: "noisy_frames".into(),
                value: self.noisy_frames.to_string(),
                fix: format!("0 (noise-free frames only) to 64 noisy frames a hand ({NOISY_FRAMES} is the default)"),
            });
        }
        Ok(())
    }
}

/// The map: the report, and per face of the target its class and best touch margin (0 where
/// no camera sees it), for the coloured mesh and the picture.
pub struct TouchMap {
    /// `touchability.json`.
    pub report: TouchabilityReport,
    /// Per face of the target.
    pub face_class: Vec<TouchClass>,
    /// Per face: the best touch margin over the cameras at its map point.
    pub face_margin: Vec<f64>,
    /// The target mesh (plate frame, mm), as the rig places it.
    pub target: geometry::Mesh,
    index: GridIndex,
}

impl TouchMap {
    /// The map point nearest target point `p` (within 1.5 grid steps across the plate and
    /// 2 steps in all), if any: what a touch at `p` comes to.
    pub fn at(&self, p: DVec3) -> Option<&TouchPoint> {
        self.index.nearest(&self.report.points, p).map(|k| &self.report.points[k])
    }
}

/// The best touch margin over a point's cameras (0 with none).
pub fn best_touch(p: &TouchPoint) -> f64 {
    p.cameras.iter().map(|m| m.touch).fold(0.0, f64::max)
}

/// The map's points by their grid node across the plate.
struct GridIndex {
    origin: DVec2,
    step: f64,
    nodes: std::collections::HashMap<(i64, i64), Vec<usize>>,
}

impl GridIndex {
    fn new(points: &[TouchPoint], origin: DVec2, step: f64) -> GridIndex {
        let mut nodes: std::collections::HashMap<(i64, i64), Vec<usize>> = std::collections::HashMap::new();
        for (k, p) in points.iter().enumerate() {
            let key =
                (((p.at_mm[0] - origin.x) / step).round() as i64, ((p.at_mm[1] - origin.y) / step).round() as i64);
            nodes.entry(key).or_default().push(k);
        }
        GridIndex { origin, step, nodes }
    }

    fn nearest(&self, points: &[TouchPoint], p: DVec3) -> Option<usize> {
        let (i, j) =
            (((p.x - self.origin.x) / self.step).round() as i64, ((p.y - self.origin.y) / self.step).round() as i64);
        let mut best: Option<(usize, f64)> = None;
        for dj in -2..=2 {
            for di in -2..=2 {
                for &k in self.nodes.get(&(i + di, j + dj)).map_or(&[][..], Vec::as_slice) {
                    let q = DVec3::from_array(points[k].at_mm);
                    let across = DVec2::new(q.x - p.x, q.y - p.y).length();
                    let d = (q - p).length();
                    if across <= 1.5 * self.step && d <= 2.0 * self.step && best.is_none_or(|b| d < b.1) {
                        best = Some((k, d));
                    }
                }
            }
        }
        best.map(|b| b.0)
    }
}

/// One camera of the map.
pub(crate) struct MapCamera<'a> {
    setup: CameraSetup<'a>,
    base: LitBase,
    /// The map's seed, for its noisy frames.
    seed: u64,
    /// Per noisy frame of a hand ([`Touchability::noisy_frames`]), the camera set up again from
    /// background frames of their own, as touch-eval sets it up.
    draws: Vec<SetUp>,
}

impl<'a> MapCamera<'a> {
    /// Camera `index` of `rig` (`spec`; the default camera with none), set up as touch-eval
    /// sets it up.
    pub(crate) fn new(
        scene: &'a optics::Scene,
        rig: &rig::Rig,
        spec: Option<&rig::IrCameraSpec>,
        index: usize,
        settings: &Touchability,
        config: &DetectorConfig,
    ) -> Result<MapCamera<'a>> {
        let gather = GatherConfig { plate_samples: settings.plate_samples, seed: settings.seed, ..Default::default() };
        let setup = camera_setup(scene, rig, spec, index, gather, settings.seed, (config, settings.sensor), None)?;
        let base = setup.ir.lit_base();
        let (w, h) = (setup.ir.camera.pinhole.width, setup.ir.camera.pinhole.height);
        let footprint = setup.mapping.footprint_mm(w, h);
        let draws = (0..settings.noisy_frames as u64)
            .map(|d| {
                let seed = base::seed::map_background(settings.seed, index as u64, d);
                detector_at_setup(&setup.ir, &setup.background_radiance, seed, config, &footprint)
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(MapCamera { setup, base, seed: settings.seed, draws })
    }

    /// This camera's margins at every point of `grid` (`None` where it does not see the point
    /// or no hand reaches it), numbered `index`.
    pub(crate) fn map(
        &mut self,
        index: usize,
        grid: &Grid,
        progress: &dyn Progress,
    ) -> Result<Vec<Option<CameraMargin>>> {
        let mut out = Vec::with_capacity(grid.points.len());
        for (k, (&(at, _, _), hands)) in grid.points.iter().zip(&grid.hands).enumerate() {
            out.push(match hands {
                Some((touching, hovering)) => self.margins(index, k as u64, at, touching, hovering)?,
                None => None,
            });
            progress.advance(1);
        }
        Ok(out)
    }

    /// This camera's margins and blobs for the touching and the hovering hand at `at` (map
    /// point number `point`, which seeds its noisy frames), or `None` where it does not see the
    /// point.
    fn margins(
        &mut self,
        index: usize,
        point: u64,
        at: DVec3,
        touching: &Hand,
        hovering: &Hand,
    ) -> Result<Option<CameraMargin>> {
        let ir = &self.setup.ir;
        let (w, h) = (ir.camera.pinhole.width, ir.camera.pinhole.height);
        let contact = ir.truth(touching).first().and_then(|t| t.pixel);
        let look: Vec<usize> = ir.pixels_near(at, LOOK_MM);
        // The frame is simulated across the far look and its seam (which holds the look's
        // sphere); blobs beyond the look count from the far look's pixels. A camera that does
        // not see the contact is still asked: the hand's shadow edges around it are in its view,
        // and the live loop fuses its reports with the others'.
        let far: Vec<usize> = ir.pixels_across(at, FAR_LOOK_MM);
        if contact.is_none() && far.is_empty() {
            return Ok(None);
        }
        let near = ir.pixels_across(at, FAR_LOOK_MM + SEAM_MM);
        let exposure = ir.camera.exposure as f32;
        let (mut margin, mut blobs, mut far_blobs) = ([0.0; 2], [0usize; 2], 0usize);
        // Per hand, the noisy frames with the blob that counts (the touch's within reach, the
        // hover's anywhere), and the touch's with a blob beyond reach.
        let (mut found_noisy, mut second_noisy) = ([0usize; 2], 0usize);
        let draws = self.draws.len();
        for (k, hand) in [touching, hovering].into_iter().enumerate() {
            let radiance = ir.radiance_near(&self.base, hand, at, FAR_SHADOW_MM, &near)?;
            // The hand's change, noise-free, on the camera's background frame.
            let mut frame = self.setup.background.clone();
            for (&i, &r) in near.iter().zip(&radiance) {
                let change = (r - self.setup.background_radiance[i]) * exposure;
                frame[i] = (f32::from(frame[i]) + change).round().clamp(0.0, 255.0) as u8;
            }
            let fr = Frame { width: w, height: h, pixels: &frame };
            margin[k] = self.setup.detector.edge_peak(fr, &look, "touch map frame")?;
            // The whole pipeline (morphology, shape tests) on the same frame. A hover's blob
            // anywhere is the hover taken; a touch's beyond the finger's reach is a second
            // touch.
            let (inside, beyond) = blobs_of(&mut self.setup.detector, &frame, w, h, &look, &far)?;
            if k == 0 {
                (blobs[0], far_blobs) = (inside, beyond);
            } else {
                blobs[1] = inside + beyond;
            }
            // The same hand as the camera records it, with its shot and read noise over the
            // simulated pixels (elsewhere the background), each frame read by the camera set
            // up from background frames of its own.
            for (d, draw) in self.draws.iter_mut().enumerate() {
                let mut noisy = draw.background.clone();
                let seed = base::seed::map_frame(self.seed, index as u64, point, (2 * d + k) as u64);
                for (&i, v) in near.iter().zip(ir.expose(&radiance, seed)) {
                    noisy[i] = v;
                }
                let (inside, beyond) = blobs_of(&mut draw.detector, &noisy, w, h, &look, &far)?;
                if k == 0 {
                    found_noisy[0] += usize::from(inside > 0);
                    second_noisy += usize::from(beyond > 0);
                } else {
                    found_noisy[1] += usize::from(inside + beyond > 0);
                }
            }
        }
        Ok(Some(CameraMargin {
            camera: index,
            touch: margin[0],
            hover: margin[1],
            touch_blobs: blobs[0],
            hover_blobs: blobs[1],
            touch_far_blobs: far_blobs,
            dim: contact
                .is_some_and(|px| simrig::mean_5x5(&self.setup.background, w, px) < self.setup.config.min_background),
            sees_contact: contact.is_some(),
            noisy_frames: draws,
            touch_found_noisy: found_noisy[0],
            hover_noisy: found_noisy[1],
            second_noisy,
        }))
    }
}

/// The blobs `detector` finds on `frame` (`w` x `h`) centred within the look's pixels `look`
/// and, beyond them, within the far look's `far` (both ascending). Only blobs centred where the
/// frame is simulated, short of its seam, count: the hand's change ends where the simulated
/// pixels do, and that seam is an edge of its own.
fn blobs_of(
    detector: &mut touch::Detector,
    frame: &[u8],
    w: usize,
    h: usize,
    look: &[usize],
    far: &[usize],
) -> Result<(usize, usize)> {
    let (mut inside, mut beyond) = (0, 0);
    for b in detector.detect(Frame { width: w, height: h, pixels: frame }, "touch map frame")? {
        let (x, y) = (b.centroid.x.floor(), b.centroid.y.floor());
        if x < 0.0 || y < 0.0 {
            continue;
        }
        let i = y as usize * w + x as usize;
        if look.binary_search(&i).is_ok() {
            inside += 1;
        } else if far.binary_search(&i).is_ok() {
            beyond += 1;
        }
    }
    Ok((inside, beyond))
}

/// The touch map of rig `spec` (a file or a built-in name) with `settings` and detector
/// `config` (each camera's noise model then fitted to its background frames).
pub fn touchability(
    spec: &str,
    settings: &Touchability,
    config: &DetectorConfig,
    progress: &dyn Progress,
) -> Result<TouchMap> {
    settings.validate()?;
    let started = Instant::now();
    let flux = simrig::TOUCH_FLUX;
    let (rig, scene) = simrig::prepare_scene(spec, None, &flux)?;
    let segment_map = load_segments(settings, &scene)?;
    let grid = Grid::of(&scene, settings.step_mm, &rig.name)?;
    let specs: Vec<Option<&rig::IrCameraSpec>> =
        std::iter::once(rig.ir_camera.as_ref()).chain(rig.extra_ir_cameras.iter().map(Some)).collect();
    let renders = settings.renders.max(1);
    progress.start((grid.points.len() * specs.len() * renders) as u64);
    let mut cameras = Vec::new();
    let mut per_camera = Vec::new();
    for (index, spec) in specs.iter().enumerate() {
        let mut camera = MapCamera::new(&scene, &rig, *spec, index, settings, config)?;
        let mut margins = camera.map(index, &grid, progress)?;
        let mut rendered = vec![camera];
        // The same camera rendered with other jitters of the plate's samples, each with its
        // own background and set-up: the worst of the renders counts.
        for g in 1..renders as u64 {
            let other = Touchability { seed: base::seed::map_render(settings.seed, g), ..settings.clone() };
            let mut again = MapCamera::new(&scene, &rig, *spec, index, &other, config)?;
            for (m, a) in margins.iter_mut().zip(again.map(index, &grid, progress)?) {
                *m = worst_of(*m, a);
            }
            rendered.push(again);
        }
        per_camera.push(margins);
        cameras.push(rendered);
    }
    let points = grid.assemble(&per_camera, segment_map.as_ref());
    let positions = cameras.iter().map(|c| c[0].setup.ir.camera.pinhole.position.to_array()).collect();
    let leds = cameras.first().map_or(0, |c| c[0].setup.ir.leds.leds.len());
    let mut map = TouchMap::new(&scene, &rig.name, settings, segment_map.as_ref(), points, positions, leds);
    map.report.map_seconds = started.elapsed().as_secs_f64();
    if settings.check_per_segment > 0 {
        let (check, agreement) = check_against_frames(spec, settings, config, &scene, &mut cameras, progress)?;
        map.report.check = check;
        map.report.agreement = Some(agreement);
    }
    Ok(map)
}

/// The segment map of `settings`, checked against the scene's target.
pub(crate) fn load_segments(settings: &Touchability, scene: &optics::Scene) -> Result<Option<geometry::SegmentMap>> {
    Ok(match &settings.segments {
        Some(path) => Some(geometry::SegmentMap::load(path, scene.target().triangles.len())?),
        None => None,
    })
}

/// The map's grid over the surface the plate sees, with each point's hands.
pub(crate) struct Grid {
    /// Point, normal (toward the plate), face.
    pub(crate) points: Vec<(DVec3, DVec3, u32)>,
    /// A touching and a 10 mm hovering hand clear of the rest of the target, where there is one.
    pub(crate) hands: Vec<Option<(Hand, Hand)>>,
    step_mm: f64,
}

impl Grid {
    pub(crate) fn of(scene: &optics::Scene, step_mm: f64, rig: &str) -> Result<Grid> {
        let points = geometry::surface_grid(scene.target(), step_mm);
        if points.is_empty() {
            return Err(StudyError::Unsuitable {
                rig: rig.into(),
                reason: "no target surface lies under the plate".into(),
            });
        }
        let hands = points.iter().map(|&(at, n, _)| simrig::clear_pose(scene, at, n)).collect();
        Ok(Grid { points, hands, step_mm })
    }

    /// The map's points from each camera's margins at every grid point (`per_camera[c][k]`;
    /// the cameras renumbered in that order).
    pub(crate) fn assemble(
        &self,
        per_camera: &[Vec<Option<CameraMargin>>],
        segments: Option<&geometry::SegmentMap>,
    ) -> Vec<TouchPoint> {
        self.points
            .iter()
            .enumerate()
            .map(|(k, &(at, normal, face))| {
                let margins: Vec<CameraMargin> = per_camera
                    .iter()
                    .enumerate()
                    .filter_map(|(c, m)| m[k].map(|m| CameraMargin { camera: c, ..m }))
                    .collect();
                let class = if self.hands[k].is_none() { TouchClass::NoHandPose } else { class_of(&margins) };
                // The surface of the point's grid cell: a step squared across the plate, over
                // the cosine of the surface's tilt (at most 5 times: steep flanks are sampled
                // thinly).
                let area_mm2 = self.step_mm * self.step_mm / normal.z.abs().max(0.2);
                let segment = segments.map(|m| m.name_of(face).unwrap_or("unlabelled").to_owned());
                TouchPoint { at_mm: at.to_array(), face, segment, class, cameras: margins, area_mm2 }
            })
            .collect()
    }
}

impl TouchMap {
    /// The map of `points`: faces classed by their nearest point, areas per segment.
    pub(crate) fn new(
        scene: &optics::Scene,
        rig: &str,
        settings: &Touchability,
        segment_map: Option<&geometry::SegmentMap>,
        points: Vec<TouchPoint>,
        cameras: Vec<[f64; 3]>,
        leds: usize,
    ) -> TouchMap {
        let target = scene.target().clone();
        let bb = target.aabb().unwrap_or(geometry::Aabb { min: DVec3::ZERO, max: DVec3::ONE });
        let index = GridIndex::new(&points, DVec2::new(bb.min.x, bb.min.y), settings.step_mm);
        // Faces: the class of the nearest map point where the plate sees the face's centre.
        let caster = geometry::RayCaster::new(&target);
        let top = bb.max.z + 1.0;
        let (mut face_class, mut face_margin) = (Vec::new(), Vec::new());
        for f in 0..target.triangles.len() {
            let c = target.corners(f).iter().sum::<DVec3>() / 3.0;
            let seen = caster
                .first_hit(DVec3::new(c.x, c.y, top), DVec3::NEG_Z, 0.0, f64::INFINITY, None)
                .is_some_and(|h| h.triangle as usize == f || (top - h.t - c.z).abs() < 0.5);
            let (class, margin) = match (seen, index.nearest(&points, c)) {
                (true, Some(k)) => (points[k].class, best_touch(&points[k])),
                _ => (TouchClass::HiddenFromPlate, 0.0),
            };
            face_class.push(class);
            face_margin.push(margin);
        }
        let segments = segment_areas(&target, segment_map, &points);
        let report = TouchabilityReport {
            rig: rig.to_owned(),
            step_mm: settings.step_mm,
            cameras,
            leds,
            segments,
            points,
            check: Vec::new(),
            agreement: None,
            seed: settings.seed,
            noisy_frames: settings.noisy_frames,
            renders: settings.renders.max(1),
            sensor: settings.sensor.map(|(e, r)| [e, r]),
            map_seconds: 0.0,
        };
        TouchMap { report, face_class, face_margin, target, index }
    }
}

/// The class and the cameras' margins at `at` for these hands (`point` seeds the noisy
/// frames): per camera, the worst of its renders.
pub(super) fn predict(
    cameras: &mut [Vec<MapCamera<'_>>],
    point: u64,
    at: DVec3,
    touching: &Hand,
    hovering: &Hand,
) -> Result<(TouchClass, Vec<CameraMargin>)> {
    let mut margins = Vec::new();
    for (index, renders) in cameras.iter_mut().enumerate() {
        let mut worst: Option<Option<CameraMargin>> = None;
        for cam in renders.iter_mut() {
            let m = cam.margins(index, point, at, touching, hovering)?;
            worst = Some(match worst {
                None => m,
                Some(w) => worst_of(w, m),
            });
        }
        if let Some(Some(m)) = worst {
            margins.push(m);
        }
    }
    Ok((class_of(&margins), margins))
}

/// Per segment (one, `target`, without a map): its faces' area, and the area the plate sees
/// by class, each map point standing for the surface of its grid cell
/// ([`TouchPoint::area_mm2`]).
pub(crate) fn segment_areas(
    target: &geometry::Mesh,
    map: Option<&geometry::SegmentMap>,
    points: &[TouchPoint],
) -> Vec<SegmentTouchability> {
    let names: Vec<String> = map.map_or_else(|| vec!["target".to_owned()], |m| m.segments().to_vec());
    let label = |f: u32| -> Option<usize> { map.map_or(Some(0), |m| m.label_of(f).map(|l| l as usize)) };
    names
        .iter()
        .enumerate()
        .map(|(l, name)| {
            let area: f64 = (0..target.triangles.len())
                .filter(|&f| label(f as u32) == Some(l))
                .map(|f| 0.5 * target.cross(f).length())
                .sum();
            let mine: Vec<&TouchPoint> = points.iter().filter(|p| label(p.face) == Some(l)).collect();
            let by_class: Vec<(TouchClass, f64)> = TouchClass::ALL
                .iter()
                .map(|c| (*c, mine.iter().filter(|p| p.class == *c).map(|p| p.area_mm2).sum::<f64>() + 0.0))
                .collect();
            let seen: f64 = mine.iter().map(|p| p.area_mm2).sum();
            let touchable = by_class.iter().find(|e| e.0 == TouchClass::Touchable).map_or(0.0, |e| e.1);
            SegmentTouchability {
                segment: name.clone(),
                area_mm2: area,
                seen_by_plate_mm2: seen,
                touchable_mm2: touchable,
                touchable_fraction: if seen > 0.0 { touchable / seen } else { f64::NAN },
                by_class,
                points: mine.len(),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_out_of_range_are_named() {
        let bad = Touchability { step_mm: 0.0, ..Default::default() };
        assert!(bad.validate().unwrap_err().to_string().contains("step_mm"));
        let bad = Touchability { plate_samples: 0, ..Default::default() };
        assert!(bad.validate().unwrap_err().to_string().contains("plate_samples"));
        let bad = Touchability { sensor: Some((f64::NAN, 1.0)), ..Default::default() };
        assert!(matches!(bad.validate(), Err(StudyError::InvalidValue { field, .. }) if field == "sensor"));
        let bad = Touchability { renders: 0, ..Default::default() };
        assert!(bad.validate().unwrap_err().to_string().contains("renders"));
        let bad = Touchability { noisy_frames: 65, ..Default::default() };
        assert!(bad.validate().unwrap_err().to_string().contains("noisy_frames"));
        Touchability { noisy_frames: 0, ..Default::default() }.validate().unwrap();
        Touchability::default().validate().unwrap();
    }
}
