//! The touch accuracy study of one rig (see the crate's docs).

use std::path::{Path, PathBuf};

use glam::{DVec2, DVec3};
use optics::GatherConfig;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use reports::SegmentTouchEval;
use reports::{RigTouchEval, SimulatedNoise, StudyBlob, StudyFrames, StudyNoise, StudySample};
use simrig::{Hand, HandPose, IrRig, surface_under};
use touch::{Detector, DetectorConfig, Frame};

use crate::{Result, StudyError};

mod matching;
mod points;

pub use matching::{FUSE_MM, MATCH_REACH_MM, MATCH_REACH_PX, fuse, match_blob, mean_sd};
use matching::{Figures, guarded_locator};
use points::{StudyPoint, mapping_of, plane_frame, segment_points, study_points, to_metric_plane, well_seen_points};

/// The study's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct TouchEval {
    /// Touches per target point.
    pub touches: usize,
    /// Standard deviation of where the finger lands around the indicated point (mm).
    pub scatter_mm: f64,
    /// Plate samples per side of the IR gather.
    pub plate_samples: usize,
    /// Seed of the finger scatter and the camera noise.
    pub seed: u64,
    /// A segment map of the target (JSON, `geometry::SegmentMap`): the test points are then
    /// spread over each segment, `points_per_segment` a segment, and the report gives the
    /// figures per segment.
    pub segments: Option<PathBuf>,
    /// Test points a segment with `segments`.
    pub points_per_segment: usize,
    /// The simulated IR cameras' sensor: photo-electrons per DN and read noise (DN); `None`:
    /// the paper's camera ([`base::camera::SIM_ELECTRONS_PER_DN`],
    /// [`base::camera::SIM_READ_NOISE_DN`]).
    pub sensor: Option<(f64, f64)>,
}

impl TouchEval {
    /// Check the settings, naming the one out of range.
    pub fn validate(&self) -> Result<()> {
        if !(self.scatter_mm.is_finite() && (0.0..=50.0).contains(&self.scatter_mm)) {
            return Err(StudyError::InvalidValue {
                field: "scatter_mm".into(),
                value: self.scatter_mm.to_string(),
                fix: "a finger's scatter around the indicated point: 0 to 50 mm".into(),
            });
        }
        if self.touches == 0 {
            return Err(StudyError::InvalidValue {
                field: "touches".into(),
                value: "0".into(),
                fix: "at least 1 touch a point".into(),
            });
        }
        if self.plate_samples == 0 {
            return Err(StudyError::InvalidValue {
                field: "plate_samples".into(),
                value: "0".into(),
                fix: "at least 1 plate sample a side (12 is the study's default)".into(),
            });
        }
        if self.points_per_segment == 0 || self.points_per_segment > 1000 {
            return Err(StudyError::InvalidValue {
                field: "points_per_segment".into(),
                value: self.points_per_segment.to_string(),
                fix: "1 to 1000 test points a segment (12 is the study's default)".into(),
            });
        }
        check_sensor(self.sensor)
    }
}

/// Check a simulated camera's sensor (electrons per DN, read noise DN), naming the field.
pub(crate) fn check_sensor(sensor: Option<(f64, f64)>) -> Result<()> {
    match sensor {
        Some((e, r)) if !(e.is_finite() && e > 0.0 && r.is_finite() && r >= 0.0) => Err(StudyError::InvalidValue {
            field: "sensor".into(),
            value: format!("{e}, {r}"),
            fix: "a positive gain (electrons per DN) and a read noise of 0 DN or more (the paper's camera: 10, 1)"
                .into(),
        }),
        _ => Ok(()),
    }
}

impl Default for TouchEval {
    fn default() -> Self {
        Self {
            touches: 3,
            scatter_mm: 2.0,
            plate_samples: 12,
            seed: 1,
            segments: None,
            points_per_segment: 12,
            sensor: None,
        }
    }
}

/// Where the study writes its example frames and detector stages (under `dir/RIG/`), and
/// whether every frame (`all_frames`); nowhere with [`Files::none`].
#[derive(Debug, Clone, PartialEq)]
pub struct Files {
    /// The folder, or none.
    pub dir: Option<PathBuf>,
    /// Write every frame too, as `RIG/frames/point-K-touch-T.png` and `point-K-hover.png`.
    pub all_frames: bool,
}

impl Files {
    /// Write nothing.
    pub fn none() -> Files {
        Files { dir: None, all_frames: false }
    }

    fn gray(&self, rel: &str, w: usize, h: usize, px: &[u8]) -> Result<()> {
        if let Some(d) = &self.dir {
            base::png::write_gray8(&d.join(rel), w, h, px)?;
        }
        Ok(())
    }

    fn stages(&self, rel: &str) -> Result<Option<PathBuf>> {
        let Some(d) = &self.dir else { return Ok(None) };
        let p = d.join(rel);
        std::fs::create_dir_all(&p).map_err(|e| StudyError::InvalidValue {
            field: "output folder".into(),
            value: p.display().to_string(),
            fix: format!("cannot be created ({e}): give a writable --out"),
        })?;
        Ok(Some(p))
    }
}

fn detect(detector: &mut Detector, frame: Frame<'_>, name: &str, stages: Option<&Path>) -> Result<Vec<touch::Blob>> {
    Ok(match stages {
        Some(dir) => detector.detect_debug(frame, name, dir)?,
        None => detector.detect(frame, name)?,
    })
}

/// One IR camera of the study, set up as a user would: its background and noise measured, its
/// detector, its pixel -> surface map and its calibrated locator.
struct View<'a> {
    ir: IrRig<'a>,
    detector: Detector,
    locator: touch::Locator,
    /// The calibration's mean shift in pixels from edge blob to contact (zero when rejected).
    offset_px: DVec2,
    noise: touch::NoiseModel,
    calibration_touches: usize,
    calibration_rejected: Option<String>,
    /// Where its files go under the rig's folder: "" for the first camera, "camera-K/" else.
    prefix: String,
    /// Its index, for the seeds of its frames.
    index: u64,
}

impl View<'_> {
    fn size(&self) -> (usize, usize) {
        (self.ir.camera.pinhole.width, self.ir.camera.pinhole.height)
    }

    /// The frame of `hand` through this camera, its seed drawn from `seed` apart per camera.
    fn frame(&self, hand: &Hand, seed: u64) -> Result<simrig::IrFrame> {
        Ok(self.ir.frame(Some(hand), base::seed::camera(seed, self.index), &())?.0)
    }
}

/// One IR camera set up as a user would set it up: its exposure, its background (the mean of
/// its noisy background frames), its noise model fitted to those frames, the detector with
/// that noise model, flat-fielded by the background and held to the surface's scale, and its
/// pixel -> surface map.
pub(crate) struct CameraSetup<'a> {
    pub(crate) ir: IrRig<'a>,
    pub(crate) detector: Detector,
    pub(crate) noise: touch::NoiseModel,
    /// The background frame.
    pub(crate) background: Vec<u8>,
    /// Its noise-free radiance.
    pub(crate) background_radiance: Vec<f32>,
    pub(crate) mapping: touch::Mapping,
    /// The detector's settings with the noise model applied.
    pub(crate) config: DetectorConfig,
}

/// Camera `index` of `rig` (`spec`, the default camera with none), set up ([`CameraSetup`]) for
/// detector settings `config`; its noise drawn from `seed`, with `sensor`'s gain (e-/DN) and
/// read noise (DN) where given, else the paper's camera's.
#[allow(clippy::too_many_arguments)]
pub(crate) fn camera_setup<'a>(
    scene: &'a optics::Scene,
    rig: &rig::Rig,
    spec: Option<&rig::IrCameraSpec>,
    index: usize,
    gather: GatherConfig,
    seed: u64,
    (config, sensor): (&DetectorConfig, Option<(f64, f64)>),
    plane: Option<(DVec3, DVec3, DVec3)>,
) -> Result<CameraSetup<'a>> {
    let mut ir = IrRig::for_rig_camera(scene, rig, spec, gather)?;
    if let Some((electrons_per_dn, read_noise_dn)) = sensor {
        ir.camera.set_sensor(electrons_per_dn, read_noise_dn)?;
    }
    let background_radiance = ir.radiance(None, &())?;
    ir.auto_exposure(&background_radiance, 200.0);
    // Pixel -> surface.
    let mapping = mapping_of(&ir, plane)?;
    let footprint = mapping.footprint_mm(ir.camera.pinhole.width, ir.camera.pinhole.height);
    let set_up =
        detector_at_setup(&ir, &background_radiance, base::seed::camera(seed, index as u64), config, &footprint)?;
    let SetUp { detector, noise, background, config } = set_up;
    Ok(CameraSetup { ir, detector, noise, background, background_radiance, mapping, config })
}

/// A camera's detector as set up on a rig: its background and noise model from background
/// frames of `background_radiance`.
pub(crate) struct SetUp {
    pub(crate) detector: Detector,
    pub(crate) noise: touch::NoiseModel,
    /// The background frame (the mean of the background exposures).
    pub(crate) background: Vec<u8>,
    /// The detector's settings with the noise model applied.
    pub(crate) config: DetectorConfig,
}

/// The detector that camera `ir` sets up for `config` from background frames of
/// `background_radiance` with noise drawn from `seed`, scaled to the surface by `footprint`
/// (mm a pixel): the background, and the camera's noise measured from its frames, as at setup
/// (the detector's noise model then holds its false-alarm rate: touch::DetectorConfig).
pub(crate) fn detector_at_setup(
    ir: &IrRig<'_>,
    background_radiance: &[f32],
    seed: u64,
    config: &DetectorConfig,
    footprint: &[f32],
) -> Result<SetUp> {
    let (w, h) = (ir.camera.pinhole.width, ir.camera.pinhole.height);
    let exposures = simrig::background_exposures(ir, background_radiance, seed);
    let frames: Vec<Frame<'_>> = exposures.iter().map(|p| Frame { width: w, height: h, pixels: p }).collect();
    let noise = touch::NoiseModel::fit("background frames", &frames)?;
    let background = touch::OwnedFrame::mean("background", &frames)?.pixels;
    let config = noise.apply(*config);
    let mut detector = Detector::new(config, w, h, Some(Frame { width: w, height: h, pixels: &background }))?;
    detector.scale_to_surface(footprint)?;
    Ok(SetUp { detector, noise, background, config })
}

/// The touch accuracy study of rig `spec` (a file or a built-in name) with `settings` and the
/// detector `config` (its noise model then measured from the background's frames). Offsets
/// below are in percent of the plane's half-size (the axes of the plane frame are scaled so):
/// for the paper's 200 mm square, millimetres.
///
/// A rig with several IR cameras (`[[ir_camera]]`) is studied through all of them: each has
/// its own background, noise model, detector and calibration; each frame's blobs of every
/// camera are located on the surface and fused ([`fuse`]); the fused touch nearest the contact,
/// within [`MATCH_REACH_MM`], is the touch, the others are false touches. The report's
/// `per_camera` then gives each camera's figures alone, from the same frames.
pub fn touch_eval(
    spec: &str,
    settings: &TouchEval,
    config: &DetectorConfig,
    files: &Files,
    progress: &dyn optics::Progress,
) -> Result<RigTouchEval> {
    let args = settings;
    args.validate()?;
    let flux = simrig::TOUCH_FLUX;
    let (rig, scene) = simrig::prepare_scene(spec, None, &flux)?;
    let gather = GatherConfig { plate_samples: args.plate_samples, seed: args.seed, ..Default::default() };
    let plane = plane_frame(&scene);
    let name = rig.name.clone();
    // Where the error is measured: in the plane's 2-D coordinates or in 3-D.
    let to_metric = |p: DVec3| -> DVec3 {
        match plane {
            Some((c, e1, e2)) => to_metric_plane(p, c, e1, e2),
            None => p,
        }
    };
    let specs: Vec<Option<&rig::IrCameraSpec>> =
        std::iter::once(rig.ir_camera.as_ref()).chain(rig.extra_ir_cameras.iter().map(Some)).collect();
    let mut views = Vec::new();
    let mut first_points = Vec::new();
    for (index, spec) in specs.iter().enumerate() {
        let CameraSetup { ir, mut detector, noise, background: bg, mapping, config, .. } =
            camera_setup(&scene, &rig, *spec, index, gather, args.seed, (config, args.sensor), plane)?;
        let (w, h) = (ir.camera.pinhole.width, ir.camera.pinhole.height);
        let prefix = if index == 0 { String::new() } else { format!("camera-{index}/") };
        files.gray(&format!("{name}/{prefix}background.png"), w, h, &bg)?;
        // The indicated points: on a curved target, 8 test points then 4 calibration points
        // spread over what the camera and the projector both see well.
        // A further camera's calibration points need not be lit by the projector (it may see a
        // side the projector does not); where it sees too few, it goes without the shift.
        let curved_points = match (plane, index) {
            (Some(_), _) => Vec::new(),
            (None, 0) => well_seen_points(&scene, &ir, &bg, &config, &rig.name, true)?,
            (None, _) => well_seen_points(&scene, &ir, &bg, &config, &rig.name, false).unwrap_or_default(),
        };
        let (targets, calib) = study_points(&scene, plane, &curved_points);
        if index == 0 {
            first_points = targets;
        }
        // Calibration: four touches, exactly on known points away from the test points, measure
        // the shift from the edge blob to the contact.
        let (mut pairs, mut px_shift) = (Vec::new(), Vec::new());
        for (k, &(p, n)) in calib.iter().enumerate() {
            // With a segment map (where the test hands are posed clear of the rest of the
            // target) the calibration's hands are posed so too.
            let clear = args.segments.as_ref().and_then(|_| simrig::clear_pose(&scene, p, n)).map(|(h, _)| h);
            let hand = clear.unwrap_or_else(|| Hand::pointing(p, n, -DVec3::Y, HandPose::Touching));
            let seed = base::seed::camera(base::seed::calibration_touch(args.seed, k as u64), index as u64);
            let (frame, _) = ir.frame(Some(&hand), seed, &())?;
            let fr = Frame { width: w, height: h, pixels: &frame.pixels };
            let blobs = if k == 0 {
                let stages = files.stages(&format!("{name}/{prefix}stages-calibration"))?;
                files.gray(&format!("{name}/{prefix}calibration.png"), w, h, &frame.pixels)?;
                detect(&mut detector, fr, "calibration 0", stages.as_deref())?
            } else {
                detector.detect(fr, &format!("calibration {k}"))?
            };
            let centroids: Vec<DVec2> = blobs.iter().map(|b| b.centroid).collect();
            if let Some(truth) = frame.truth.first().and_then(|t| t.pixel)
                && let Some(b) = match_blob(&centroids, truth, DVec2::ZERO)
            {
                pairs.push((centroids[b], to_metric(p)));
                px_shift.push(truth - centroids[b]);
            }
        }
        let (locator, calibration_rejected) = guarded_locator(mapping, &pairs);
        if calibration_rejected.is_some() {
            px_shift.clear();
        }
        // The same shift in pixels, for the error in camera pixels.
        let offset_px = px_shift.iter().sum::<DVec2>() / px_shift.len().max(1) as f64;
        views.push(View {
            ir,
            detector,
            locator,
            offset_px,
            noise,
            calibration_touches: pairs.len(),
            calibration_rejected,
            prefix,
            index: index as u64,
        });
    }
    let segment_map = match &args.segments {
        Some(path) => Some(geometry::SegmentMap::load(path, scene.target().triangles.len())?),
        None => None,
    };
    let targets: Vec<StudyPoint> = match &segment_map {
        Some(map) => segment_points(&scene, map, args.points_per_segment),
        None => {
            first_points.into_iter().map(|(at, normal)| StudyPoint { at, normal, segment: None, poses: None }).collect()
        }
    };
    if targets.is_empty() {
        return Err(StudyError::Unsuitable {
            rig: rig.name,
            reason: "no target point lies under the plate's view".into(),
        });
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(args.seed);
    let scatter = Normal::new(0.0, args.scatter_mm).map_err(|e| StudyError::InvalidValue {
        field: "scatter_mm".into(),
        value: args.scatter_mm.to_string(),
        fix: e.to_string(),
    })?;
    let mut frame_index = 0;
    // Every frame's outcome, fused and per camera, for the JSON.
    let (mut samples, mut camera_samples) = (Vec::new(), vec![Vec::new(); views.len()]);
    let seg_name = |l: Option<u32>| l.and_then(|l| segment_map.as_ref().map(|m| m.segments()[l as usize].clone()));
    let located_segment =
        |face: Option<u32>| face.and_then(|f| segment_map.as_ref().and_then(|m| m.name_of(f).map(str::to_owned)));
    progress.start((targets.len() * (args.touches + 1)) as u64);
    for (k, point) in targets.iter().enumerate() {
        let (indicated, n) = (point.at, point.normal);
        for t in 0..=args.touches {
            let hover = t == args.touches;
            let contact = if hover {
                indicated
            } else {
                let e1 = n.any_orthonormal_vector();
                let e2 = n.cross(e1);
                let p = indicated + e1 * scatter.sample(&mut rng) + e2 * scatter.sample(&mut rng);
                surface_under(&scene, p.x, p.y).map_or(indicated, |s| s.0)
            };
            let normal = surface_under(&scene, contact.x, contact.y).map_or(n, |s| s.1);
            let pose = if hover { HandPose::Hovering(10.0) } else { HandPose::Touching };
            // With a segment map, hands posed clear of the rest of the target: at the scattered
            // contact where such a pose exists, else the point's own.
            let (contact, hand) = match &point.poses {
                None => (contact, Hand::pointing(contact, normal, -DVec3::Y, pose)),
                Some((_, hovering)) if hover => (contact, hovering.clone()),
                Some((touching, _)) => match simrig::clear_pose(&scene, contact, normal) {
                    Some((h, _)) => (contact, h),
                    None => (indicated, touching.clone()),
                },
            };
            frame_index += 1;
            let mut located_all = Vec::new();
            for (c, view) in views.iter_mut().enumerate() {
                let (w, h) = view.size();
                let frame = view.frame(&hand, base::seed::study_touch(args.seed, frame_index))?;
                let fr = Frame { width: w, height: h, pixels: &frame.pixels };
                let p = &view.prefix;
                let blobs = if k == 0 && t == 0 {
                    let stages = files.stages(&format!("{name}/{p}stages"))?;
                    files.gray(&format!("{name}/{p}touch.png"), w, h, &frame.pixels)?;
                    detect(&mut view.detector, fr, "touch", stages.as_deref())?
                } else {
                    if k == 0 && hover {
                        files.gray(&format!("{name}/{p}hover.png"), w, h, &frame.pixels)?;
                    }
                    view.detector.detect(fr, &format!("point {k} touch {t}"))?
                };
                if files.all_frames {
                    let file = if hover { format!("point-{k}-hover.png") } else { format!("point-{k}-touch-{t}.png") };
                    files.gray(&format!("{name}/{p}frames/{file}"), w, h, &frame.pixels)?;
                }
                let truth_px = frame.truth.first().and_then(|t| t.pixel);
                let mut sample = StudySample {
                    point: k,
                    hover,
                    indicated_mm: indicated.to_array(),
                    contact_mm: contact.to_array(),
                    truth_px: truth_px.map(|p| p.to_array()),
                    blobs: blobs
                        .iter()
                        .map(|b| StudyBlob {
                            centroid_px: b.centroid.to_array(),
                            area_px: i64::from(b.area),
                            peak_edge: f64::from(b.peak_edge),
                            elongation: f64::from(b.elongation),
                            traced_elongation: f64::from(b.traced_elongation),
                        })
                        .collect(),
                    error_mm: None,
                    error_px: None,
                    segment: seg_name(point.segment),
                    located_segment: None,
                    false_blobs: 0,
                    located_mm: None,
                    fused_mm: None,
                };
                located_all.extend(blobs.iter().filter_map(|b| view.locator.locate(b.centroid)));
                if !hover {
                    // The touch is the blob whose located point (shifted by the calibrated
                    // offset) lies nearest the truth, within a finger's reach: the edge blob
                    // sits some 20 px from the contact, so the blob nearest the contact can be
                    // a piece of the finger's side. The others count as false touches.
                    let centroids: Vec<DVec2> = blobs.iter().map(|b| b.centroid).collect();
                    sample.false_blobs = blobs.len();
                    if let Some(truth_px) = truth_px
                        && let Some(b) = match_blob(&centroids, truth_px, view.offset_px).map(|i| &blobs[i])
                    {
                        sample.false_blobs -= 1;
                        if let Some(est) = view.locator.locate(b.centroid) {
                            sample.error_px = Some((b.centroid + view.offset_px - truth_px).length());
                            sample.error_mm = Some((est.position - to_metric(contact)).length());
                            sample.located_mm = Some(est.position.to_array());
                            sample.located_segment = located_segment(est.face);
                        }
                    }
                }
                camera_samples[c].push(sample);
            }
            progress.advance(1);
            // One camera: its samples are the study's (taken after the loop).
            if views.len() == 1 {
                continue;
            }
            // Several cameras: the located touches of all, fused; the one nearest the contact
            // within reach is the touch.
            let fused = fuse(&located_all.iter().map(|s| s.position).collect::<Vec<_>>());
            let truth_mm = to_metric(contact);
            let nearest = (0..fused.len())
                .filter(|&i| (fused[i].0 - truth_mm).length() <= MATCH_REACH_MM)
                .min_by(|&a, &b| (fused[a].0 - truth_mm).length().total_cmp(&(fused[b].0 - truth_mm).length()));
            // The frame's own fields (points, contact, segment) as the first camera recorded them.
            let Some(mut sample) = camera_samples[0].last().cloned() else { continue };
            // The fused sample: every camera's blobs (each in its own camera's pixels) and the
            // fused touches on the surface.
            sample.blobs =
                camera_samples.iter().flat_map(|s| s.last().map(|s| s.blobs.clone()).unwrap_or_default()).collect();
            sample.fused_mm = Some(fused.iter().map(|f| f.0.to_array()).collect());
            sample.located_mm = None;
            sample.truth_px = camera_samples.iter().find_map(|s| s.last().and_then(|s| s.truth_px));
            sample.error_px = None;
            sample.error_mm = None;
            sample.located_segment = None;
            sample.false_blobs = if hover { 0 } else { fused.len() - usize::from(nearest.is_some()) };
            if !hover && let Some(i) = nearest {
                sample.error_mm = Some((fused[i].0 - truth_mm).length());
                sample.located_mm = Some(fused[i].0.to_array());
                // The segment of the camera-located point nearest the fused one.
                sample.located_segment = located_all
                    .iter()
                    .min_by(|a, b| (a.position - fused[i].0).length().total_cmp(&(b.position - fused[i].0).length()))
                    .and_then(|s| located_segment(s.face));
            }
            samples.push(sample);
        }
    }
    if views.len() == 1 {
        samples = std::mem::take(&mut camera_samples[0]);
    }
    let figures = |samples: &[StudySample]| Figures::of(samples, &to_metric);
    let all = figures(&samples);
    let segments_of = |samples: &[StudySample]| -> Vec<SegmentTouchEval> {
        segment_map
            .as_ref()
            .map(|m| {
                m.segments()
                    .iter()
                    .enumerate()
                    .map(|(l, name)| {
                        let points = targets.iter().filter(|p| p.segment == Some(l as u32)).count();
                        SegmentTouchEval::of(name, samples, points)
                    })
                    .collect()
            })
            .unwrap_or_default()
    };
    let per_camera = if views.len() > 1 {
        views
            .iter()
            .zip(&camera_samples)
            .map(|(v, s)| {
                let f = figures(s);
                reports::CameraTouchEval {
                    camera_position_mm: v.ir.camera.pinhole.position.to_array(),
                    calibration_touches: v.calibration_touches,
                    calibration_rejected: v.calibration_rejected.clone(),
                    detected: f.detected,
                    recall: f.recall,
                    mean_error_mm: f.mean_mm,
                    false_touches_per_frame: f.false_per_frame,
                    hover_false_positive_rate: f.hover_rate,
                    segments: segments_of(s),
                }
            })
            .collect()
    } else {
        Vec::new()
    };
    let first = &views[0];
    Ok(RigTouchEval {
        rig: rig.name.clone(),
        camera_position_mm: first.ir.camera.pinhole.position.to_array(),
        mapping: if plane.is_some() { "homography" } else { "lookup map" }.into(),
        camera_noise: StudyNoise {
            fitted: serde_json::to_value(first.noise).unwrap_or_default(),
            simulated: SimulatedNoise {
                electrons_per_dn: first.ir.camera.electrons_per_dn,
                read_dn: first.ir.camera.read_noise_dn,
            },
        },
        calibration_touches: first.calibration_touches,
        calibrated_offset_mm: first.locator.offset_mm.to_array(),
        calibrated_tangent_offset_mm: first.locator.tangent_offset_mm.map(|d| d.to_array()),
        points: targets.len(),
        touches: all.touches,
        detected: all.detected,
        hovers: all.hovers,
        mean_error_mm: all.mean_mm,
        sd_error_mm: all.sd_mm,
        mean_error_px: all.mean_px,
        sd_error_px: all.sd_px,
        mean_error_to_indicated_mm: all.mean_ind,
        sd_error_to_indicated_mm: all.sd_ind,
        recall: all.recall,
        false_touches_per_frame: all.false_per_frame,
        hover_false_positive_rate: all.hover_rate,
        seed: args.seed,
        segments: segments_of(&samples),
        calibration_rejected: first.calibration_rejected.clone(),
        per_camera,
        frames: StudyFrames {
            background: format!("{name}/background.png"),
            touch: format!("{name}/touch.png"),
            hover: format!("{name}/hover.png"),
            stages: format!("{name}/stages"),
        },
        samples,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_touch_is_the_blob_whose_shifted_point_lies_nearest_within_reach() {
        let truth = DVec2::new(100.0, 100.0);
        // Blob 0 sits on the contact, blob 1 20 px below it, where the calibrated shift of
        // (0, -20) puts it onto the contact: blob 1 is the touch, blob 0 a piece of the finger.
        let blobs = [DVec2::new(100.0, 100.0), DVec2::new(100.0, 120.0), DVec2::new(300.0, 300.0)];
        assert_eq!(match_blob(&blobs, truth, DVec2::new(0.0, -20.0)), Some(1));
        assert_eq!(match_blob(&blobs, truth, DVec2::ZERO), Some(0));
        // Beyond a finger's reach, none.
        assert_eq!(match_blob(&[DVec2::new(100.0, 160.5)], truth, DVec2::ZERO), None);
        assert_eq!(match_blob(&[DVec2::new(100.0, 159.5)], truth, DVec2::ZERO), Some(0));
        assert_eq!(match_blob(&[], truth, DVec2::ZERO), None);
    }

    #[test]
    fn two_cameras_views_of_one_finger_fuse_and_two_fingers_stay_apart() {
        // Camera 0 and camera 1 locate the same finger 4 mm apart, and a second finger 40 mm off.
        let a = DVec3::new(0.0, 0.0, -300.0);
        let fused = fuse(&[a, a + DVec3::new(4.0, 0.0, 0.0), a + DVec3::new(40.0, 0.0, 0.0)]);
        assert_eq!(fused.len(), 2);
        assert!((fused[0].0 - (a + DVec3::new(2.0, 0.0, 0.0))).length() < 1e-12 && fused[0].1 == 2);
        assert_eq!(fused[1], (a + DVec3::new(40.0, 0.0, 0.0), 1));
        // Just beyond the fusing distance, two touches.
        assert_eq!(fuse(&[a, a + DVec3::new(FUSE_MM + 0.1, 0.0, 0.0)]).len(), 2);
        assert!(fuse(&[]).is_empty());
    }

    #[test]
    fn mean_and_sample_deviation() {
        // 2, 4, 4, 4, 5, 5, 7, 9: mean 5, sample variance 32 / 7.
        let (m, sd) = mean_sd(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]);
        assert!((m - 5.0).abs() < 1e-12 && (sd - (32.0f64 / 7.0).sqrt()).abs() < 1e-12);
        assert_eq!(mean_sd(&[]), (0.0, 0.0));
        assert_eq!(mean_sd(&[3.0]), (3.0, 0.0));
    }

    #[test]
    fn settings_out_of_range_are_named() {
        let bad = |s: TouchEval, field: &str| {
            assert!(matches!(s.validate(), Err(StudyError::InvalidValue { field: f, .. }) if f == field));
        };
        bad(TouchEval { scatter_mm: f64::NAN, ..Default::default() }, "scatter_mm");
        bad(TouchEval { scatter_mm: 1e308, ..Default::default() }, "scatter_mm");
        bad(TouchEval { touches: 0, ..Default::default() }, "touches");
        bad(TouchEval { plate_samples: 0, ..Default::default() }, "plate_samples");
        bad(TouchEval { sensor: Some((0.0, 1.0)), ..Default::default() }, "sensor");
        bad(TouchEval { sensor: Some((10.0, f64::NAN)), ..Default::default() }, "sensor");
        TouchEval::default().validate().unwrap();
        TouchEval { sensor: Some((2.5, 3.0)), ..Default::default() }.validate().unwrap();
    }
}
