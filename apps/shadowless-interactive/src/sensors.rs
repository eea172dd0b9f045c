//! The session's IR cameras: each one set up (its background, its pixel -> surface map, its
//! detector, whose noise model is fitted to the camera's background frames), one frame of each
//! grabbed at once every tick, and the touch candidates of a tick, located and, with several
//! cameras, fused on the surface.

use std::sync::Mutex;

use anyhow::{Context, Result, ensure};
use devices::{Camera, GrayFrame};
use glam::DVec2;
use touch::{Detector, DetectorConfig, Locator, Mapping, OwnedFrame};

/// Where each IR camera's detector takes its noise model from (`--camera-noise`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum CameraNoise {
    /// Fitted to the camera's own background frames ([`touch::NoiseModel::fit`]), since the
    /// built-in model is the simulated camera's (the edge threshold is not derived from it:
    /// `docs/interactive.md`). Where the fit cannot be made (fewer than 4 background frames, a
    /// scene without a range of brightness), the given model is used and the reason said on
    /// stderr and in `session.json`.
    Fit,
    /// The detector file's model (`--detector`), or the built-in one.
    Given,
}

/// `--sim-ir-noise`'s `ELECTRONS_PER_DN,READ_NOISE_DN`: a positive gain and a read noise of
/// 0 or more.
pub(crate) fn parse_noise(s: &str) -> Result<(f64, f64)> {
    base::camera::parse_sensor(s).map_err(|e| anyhow::anyhow!("--sim-ir-noise {e}"))
}

/// One IR camera of the session, set up: its detector (flat-fielded by its background, held to
/// the surface's scale), its pixel -> surface locator, and its pose and lens.
pub(crate) struct Sensor {
    detector: Detector,
    locator: Locator,
    pub(crate) pinhole: geometry::Pinhole,
}

/// How the session names IR camera `k` in messages.
pub(crate) fn camera_name(k: usize) -> String {
    if k == 0 { "the IR camera".into() } else { format!("IR camera {k}") }
}

/// The touch candidates of one tick (a frame of each camera): where the tracker follows them,
/// and where each lies on the surface. With one camera, its blobs' centroids (pixels), located
/// later from where the tracker has them (as the live touch app does). With several, each
/// camera's blobs are located on the surface by that camera, fused into one per finger
/// ([`touch::fuse`], as `touch-eval` fuses them), and followed in the first camera's image
/// coordinates (the fused point projected through its pinhole, seen by it or not), so that the
/// tracker's settings, the TUIO positions and the animation's circles keep its pixels; each
/// fused touch keeps the face of the member nearest its mean.
pub(crate) fn sensed(
    sensors: &mut [Sensor],
    frames: &[GrayFrame],
    errors: &mut Vec<String>,
) -> Vec<(DVec2, Option<touch::SurfacePoint>)> {
    let mut blobs_of = Vec::with_capacity(sensors.len());
    for (k, (sensor, frame)) in sensors.iter_mut().zip(frames).enumerate() {
        let view = touch::Frame { width: frame.width, height: frame.height, pixels: &frame.pixels };
        blobs_of.push(match sensor.detector.detect(view, &frame.seq.to_string()) {
            Ok(b) => b,
            Err(e) => {
                let camera = if k == 0 { String::new() } else { format!("{}, ", camera_name(k)) };
                errors.push(format!("{camera}frame {}: {e}", frame.seq));
                Vec::new()
            }
        });
    }
    if sensors.len() == 1 {
        return blobs_of[0].iter().map(|b| (b.centroid, None)).collect();
    }
    let located: Vec<touch::SurfacePoint> = sensors
        .iter()
        .zip(&blobs_of)
        .flat_map(|(sensor, blobs)| blobs.iter().filter_map(|b| sensor.locator.locate(b.centroid)))
        .collect();
    touch::fuse(&located.iter().map(|p| p.position).collect::<Vec<_>>())
        .into_iter()
        .filter_map(|(mean, _)| {
            let nearest = located
                .iter()
                .min_by(|a, b| (a.position - mean).length_squared().total_cmp(&(b.position - mean).length_squared()))?;
            let chart = sensors[0].pinhole.project(mean)?;
            Some((chart, Some(touch::SurfacePoint { position: mean, face: nearest.face })))
        })
        .collect()
}

/// The surface point of a touch the tracker has at `p` (the first camera's pixels): located by
/// that camera with one camera; with several, the fused touch of this tick charted nearest `p`
/// within the tracker's reach (none where the touch was missed this tick).
pub(crate) fn locate_charted(
    sensors: &[Sensor],
    touches: &[(DVec2, Option<touch::SurfacePoint>)],
    p: DVec2,
) -> Option<touch::SurfacePoint> {
    if sensors.len() == 1 {
        return sensors[0].locator.locate(p);
    }
    let reach = touch::TrackerConfig::default().max_jump_px;
    touches
        .iter()
        .filter(|(chart, _)| (*chart - p).length() <= reach)
        .min_by(|a, b| (a.0 - p).length().total_cmp(&(b.0 - p).length()))
        .and_then(|t| t.1)
}

impl Sensor {
    /// IR camera `k` of `rig` set up: a device camera asked for `fps` (a twin is paced by the
    /// loop), its background the mean of its first `background_frames` (the hand out of view),
    /// its pixel -> surface map from the rig's geometry (as the touch app maps it), its
    /// detector flat-fielded by the background and held to the surface's scale, its noise
    /// model fitted to the background frames or given (`noise`; what it used is returned).
    pub(crate) fn set_up(
        k: usize,
        cam: &mut dyn Camera,
        rig: &rig::Rig,
        placed: &rig::PlacedRig,
        config: DetectorConfig,
        (fps, background_frames, noise): (f64, u32, CameraNoise),
    ) -> Result<(Sensor, reports::SessionCamera)> {
        let name = camera_name(k);
        let pinhole = match k {
            0 => rig.ir_camera(&placed.proxy)?,
            _ => rig.extra_ir_cameras[k - 1].pinhole()?,
        };
        let backend = if k == 0 { &rig.devices.ir_camera } else { &rig.devices.extra_ir_cameras[k - 1] };
        if *backend != rig::CameraBackend::Sim {
            let asked = devices::CameraSettings { fps: Some(fps), ..Default::default() };
            // One that cannot set it runs at its own rate, said.
            if let Err(e) = cam.configure(&asked) {
                eprintln!("warning: {name}: --fps {fps} not set: {e}");
            }
        }
        let mut first = Vec::new();
        for _ in 0..background_frames {
            first.push(cam.grab().with_context(|| format!("{name}, grabbing the background"))?);
        }
        let (w, h) = (first[0].width, first[0].height);
        ensure!(
            (pinhole.width, pinhole.height) == (w, h),
            "{name} gives {w} x {h} frames but rig {}'s camera there is {} x {}",
            rig.name,
            pinhole.width,
            pinhole.height
        );
        let views: Vec<touch::Frame<'_>> =
            first.iter().map(|f| touch::Frame { width: f.width, height: f.height, pixels: &f.pixels }).collect();
        let background = OwnedFrame::mean("background", &views)?;
        let (config, noise_from) = noise_model(&name, &views, config, noise);
        let used = reports::SessionCamera {
            camera: name,
            noise_electrons_per_dn: config.noise_electrons_per_dn,
            noise_read_dn: config.noise_read_dn,
            noise_from,
        };
        let mapping = Mapping::lookup_faces(w, h, geometry::surface_map(&pinhole, &placed.proxy))?;
        let mut detector = Detector::new(config, w, h, Some(background.frame()))?;
        detector.scale_to_surface(&mapping.footprint_mm(w, h))?;
        Ok((Sensor { detector, locator: Locator::new(mapping), pinhole }, used))
    }
}

/// `config` with camera `name`'s noise model as `noise` asks, and where it came from. A fit
/// that cannot be made falls back to `config`'s model, said on stderr.
fn noise_model(
    name: &str,
    background: &[touch::Frame<'_>],
    config: DetectorConfig,
    noise: CameraNoise,
) -> (DetectorConfig, String) {
    if noise == CameraNoise::Given {
        return (config, "given".into());
    }
    match touch::NoiseModel::fit(&format!("{name}'s background frames"), background) {
        Ok(m) => {
            eprintln!(
                "{name}: noise fitted to {} background frames: {:.2} electrons per DN, read noise {:.2} DN",
                background.len(),
                m.electrons_per_dn,
                m.read_dn
            );
            (m.apply(config), format!("fitted to {} background frames", background.len()))
        }
        Err(e) => {
            eprintln!("warning: {name}: the detector keeps the given noise model: {e}");
            (config, format!("given (no fit: {e})"))
        }
    }
}

/// One frame of each camera, grabbed at once (each camera, or twin, on its own thread), so
/// that none waits for another's exposure.
pub(crate) fn grab_all(cameras: &mut [&mut Box<dyn Camera>]) -> Vec<devices::Result<GrayFrame>> {
    match cameras {
        [one] => vec![one.grab()],
        several => std::thread::scope(|g| {
            let grabs: Vec<_> = several.iter_mut().map(|c| g.spawn(move || c.grab())).collect();
            grabs
                .into_iter()
                .enumerate()
                .map(|(k, h)| {
                    h.join().unwrap_or_else(|_| {
                        Err(devices::DeviceError::Gone {
                            device: camera_name(k),
                            reason: "its grab panicked".into(),
                            fix: "see the message above".into(),
                        })
                    })
                })
                .collect()
        }),
    }
}

/// What one tick's grabs give the loop.
pub(crate) enum Tick {
    /// A frame of every camera.
    Frames(Vec<GrayFrame>),
    /// A camera timed out (and was said); this many frames of the others are dropped.
    Skipped(u64),
    /// A camera is gone (and was said): the session ends.
    Gone,
}

/// One tick's grabs sorted out: a slow camera is waited out for 10 timeouts in a row (its own
/// count in `timeouts`, reset by its next frame), each said in `errors`, the tick skipped.
pub(crate) fn take_tick(
    grabbed: Vec<devices::Result<GrayFrame>>,
    timeouts: &mut [u32],
    errors: &Mutex<Vec<String>>,
) -> Tick {
    let cameras = grabbed.len();
    let mut frames = Vec::with_capacity(cameras);
    let mut gone = false;
    for (k, grab) in grabbed.into_iter().enumerate() {
        match grab {
            Ok(f) => {
                timeouts[k] = 0;
                frames.push(f);
            }
            Err(devices::DeviceError::Timeout { .. }) if timeouts[k] < 10 => {
                timeouts[k] += 1;
                let mut e = errors.lock().unwrap_or_else(|e| e.into_inner());
                e.push(format!("{}: no frame in time (try {} of 10)", camera_name(k), timeouts[k]));
            }
            Err(e) => {
                let mut errs = errors.lock().unwrap_or_else(|e| e.into_inner());
                errs.push(format!("{}: {e}", camera_name(k)));
                gone = true;
            }
        }
    }
    if gone {
        Tick::Gone
    } else if frames.len() < cameras {
        Tick::Skipped(frames.len() as u64)
    } else {
        Tick::Frames(frames)
    }
}
