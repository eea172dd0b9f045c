//! `shadowless-touch`: touches from IR frames of the proxy. It reads a folder of 8-bit PNG
//! frames or a video file; a live camera comes with the devices crate. It prints down / move /
//! up events, or sends them as TUIO 1.1, and names the touched segment.
//!
//! With `--rig`, camera pixels map to the target's surface through the rig's geometry (the rig
//! file's IR camera, or the default placement, `rig::default_ir_camera`), ray cast against the
//! proxy (`geometry::surface_map`); no simulation is involved. And the detector's edge threshold holds per millimetre of
//! surface ([`touch::Detector::scale_to_surface`]). Without it, events are in pixels only.
//!
//! A frame that cannot be read or detected in is reported and the stream goes on (exit 3 at
//! the end). A frame of another size than the background ends the run with one error (every
//! later one would fail the same way), and so does a run that detected in no frame at all
//! (exit 1): a summary of nothing is not success. Frames past 16 megapixels are refused from
//! their header; frames with more than 1 % of their pixels saturated are warned of once and
//! counted.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Parser;
use geometry::SegmentMap;
use glam::DVec2;
use touch::{Detector, DetectorConfig, FrameSource, Locator, Mapping, OwnedFrame, SurfacePoint, Tracker};

/// Detect touches on the target from the IR camera's frames of the proxy.
#[derive(Parser)]
#[command(version, about, long_about = None)]
struct Args {
    /// A folder of 8-bit grayscale PNG frames (in name order) or a video file.
    #[arg(long)]
    frames: PathBuf,
    /// The background frame (the proxy with no hand, 8-bit PNG) for flat-field normalisation;
    /// by default the first frames (`--background-frames`), which must then show no hand.
    #[arg(long)]
    background: Option<PathBuf>,
    /// Without `--background`: average this many first frames into the background (less
    /// noise in it means fewer of its noise edges counted as the proxy's own).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    background_frames: u32,
    /// Detector settings (TOML with keys of touch::DetectorConfig).
    #[arg(long)]
    detector: Option<PathBuf>,
    /// Measure the camera's noise from the background frames (photon transfer, at least 4:
    /// `--background-frames`) and use it in place of the detector's `noise_*` settings, whose
    /// defaults are the simulated rig's camera. For a real camera.
    #[arg(long)]
    fit_noise: bool,
    /// Rig file or built-in rig: maps pixels to the target's surface (mm) with its geometry.
    #[arg(long)]
    rig: Option<String>,
    /// Segment map (JSON) of the rig's target mesh, to name the touched segment (needs --rig).
    #[arg(long)]
    segments: Option<PathBuf>,
    /// Send TUIO 1.1 to this address (default 127.0.0.1:3333 when given without a value).
    #[arg(long, num_args = 0..=1, default_missing_value = "127.0.0.1:3333")]
    tuio: Option<String>,
    /// Frame rate of the frames (for the tracker's timing and the 1-euro filter).
    #[arg(long, default_value_t = 120.0)]
    fps: f64,
    /// Write each frame's detector stages (normalised, edges, threshold, blobs...) as PNG into
    /// DIR/FRAME/ (FRAME: the frame's file stem); slower, for tuning the detector (latency is then not representative).
    #[arg(long, value_name = "DIR")]
    debug: Option<PathBuf>,
    /// Print each event, and the run's summary at the end, as one JSON object a line
    /// (`reports::TouchLine`) instead of text: for programs that read the events.
    #[arg(long)]
    json: bool,
}

/// A frame with more than this fraction of its pixels at 255 is reported as saturated. A
/// well exposed IR frame of the proxy has none: the simulated paper-plane rig's brightest are
/// 214 DN without a hand and 226 with one (`simulate --experiment ir`).
const SATURATED_FRACTION: f64 = 0.01;

fn main() -> ExitCode {
    match run(&Args::parse()) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", base::message::one_line(e.chain().map(|c| c.to_string())));
            ExitCode::from(1)
        }
    }
}

fn run(args: &Args) -> Result<ExitCode> {
    anyhow::ensure!(
        args.fps.is_finite() && args.fps > 0.0 && args.fps <= 100_000.0,
        "--fps {:?}: must be a frame rate from above 0 to 100000 frames a second (120 is the default)",
        args.fps
    );
    anyhow::ensure!(
        args.segments.is_none() || args.rig.is_some(),
        "--segments needs --rig: the segment map labels the rig's target mesh"
    );
    let mut config = args.detector.as_deref().map(DetectorConfig::load).transpose()?.unwrap_or_default();
    anyhow::ensure!(
        !args.fit_noise || (args.background.is_none() && args.background_frames >= 4),
        "--fit-noise measures the noise over the background frames: give --background-frames 4 or more (and no --background)"
    );
    let mut source = FrameSource::open(&args.frames)?;
    let background = match &args.background {
        Some(p) => OwnedFrame::read_png(p)?,
        None => {
            let mut first = Vec::new();
            for k in 0..args.background_frames {
                let f = source
                    .next()
                    .with_context(|| format!("{}: {k} frames, fewer than --background-frames", args.frames.display()))?
                    .with_context(|| format!("background frame {k}"))?;
                first.push(f);
            }
            let views: Vec<touch::Frame<'_>> = first.iter().map(OwnedFrame::frame).collect();
            if args.fit_noise {
                let noise = touch::NoiseModel::fit("background frames", &views)?;
                println!(
                    "camera noise from {} background frames: {:.2} electrons per DN, read noise {:.2} DN ({} brightness levels)",
                    views.len(),
                    noise.electrons_per_dn,
                    noise.read_dn,
                    noise.levels
                );
                config = noise.apply(config);
            }
            OwnedFrame::mean("background", &views)?
        }
    };
    let (w, h) = (background.width, background.height);
    let mut detector = Detector::new(config, w, h, Some(background.frame()))?;
    // Pixel -> surface, and the segments.
    let (locator, segments) = match &args.rig {
        Some(spec) => {
            let rig = rig::Rig::load_or_builtin(spec)?;
            let placed = rig.place()?;
            let faces = placed.target.triangles.len();
            // The rig's IR camera (its `[ir_camera]`, or the default placement) and the surface
            // each pixel sees through the plate, from the rig's geometry alone.
            let camera = rig.ir_camera(&placed.proxy)?;
            anyhow::ensure!(
                (camera.width, camera.height) == (w, h),
                "the frames are {w} x {h} but rig {}'s IR camera is {} x {}",
                rig.name,
                camera.width,
                camera.height
            );
            let map = geometry::surface_map(&camera, &placed.proxy);
            anyhow::ensure!(
                map.iter().any(Option::is_some),
                "rig {}: its IR camera sees none of the proxy; aim `ir_camera.look_at_mm` at the proxy (z > 0)",
                rig.name
            );
            let segments = args.segments.as_ref().map(|p| SegmentMap::load(p, faces)).transpose()?;
            let mapping = Mapping::lookup_faces(w, h, map)?;
            // Thresholds per millimetre of surface: grazing views and depth edges need more.
            detector.scale_to_surface(&mapping.footprint_mm(w, h))?;
            (Some(Locator::new(mapping)), segments)
        }
        None => (None, None),
    };
    let mut tuio = args.tuio.as_deref().map(touch::TuioSender::new).transpose()?;
    let mut tracker = Tracker::new(touch::TrackerConfig::default());
    let (mut frames, mut failed, mut saturated) = (0usize, 0usize, 0usize);
    let mut latency = Vec::new();
    for (k, item) in source.enumerate() {
        let frame = match item {
            Ok(f) => f,
            Err(e) => {
                eprintln!("skipped: {e}");
                failed += 1;
                continue;
            }
        };
        // A frame of another size than the background is another camera or setting: every
        // later frame would fail the same way, so it ends the run with one message.
        anyhow::ensure!(
            (frame.width, frame.height) == (w, h),
            "{}: the frame is {} x {} but the background is {w} x {h}; record the background with the same camera and settings as the frames",
            frame.name,
            frame.width,
            frame.height
        );
        // Saturated pixels hide the edges the detector looks for: said once, counted.
        let clipped = frame.pixels.iter().filter(|&&p| p == u8::MAX).count() as f64 / frame.pixels.len().max(1) as f64;
        if clipped > SATURATED_FRACTION {
            if saturated == 0 {
                eprintln!(
                    "warning: {}: {:.1} % of the pixels are saturated (255), where edges are lost; lower the IR LEDs' power or the camera's exposure or gain",
                    frame.name,
                    100.0 * clipped
                );
            }
            saturated += 1;
        }
        let t0 = Instant::now();
        let detected = match &args.debug {
            Some(dir) => {
                let stem = std::path::Path::new(&frame.name)
                    .file_stem()
                    .map_or_else(|| format!("{k:06}"), |s| s.to_string_lossy().into_owned());
                let dir = dir.join(stem);
                std::fs::create_dir_all(&dir).with_context(|| format!("--debug: creating {}", dir.display()))?;
                detector.detect_debug(frame.frame(), &frame.name, &dir)
            }
            None => detector.detect(frame.frame(), &frame.name),
        };
        let blobs = match detected {
            Ok(b) => b,
            Err(e) => {
                eprintln!("skipped: {e}");
                failed += 1;
                continue;
            }
        };
        frames += 1;
        let events = tracker.update(k as f64 / args.fps, &blobs.iter().map(|b| b.centroid).collect::<Vec<_>>());
        let surface = |p: DVec2| locator.as_ref().and_then(|l| l.locate(p));
        let segment_of = |s: Option<SurfacePoint>| -> Option<&str> {
            let face = s?.face?;
            segments.as_ref()?.name_of(face)
        };
        if let Some(t) = &mut tuio {
            let active: Vec<_> = tracker.active().collect();
            let touches: Vec<touch::TuioTouch<'_>> = active
                .iter()
                .map(|&touch::ActiveTouch { id, position: p, velocity: v }| {
                    let s = surface(p);
                    touch::TuioTouch {
                        id,
                        position: DVec2::new(p.x / w as f64, p.y / h as f64),
                        velocity: DVec2::new(v.x / w as f64, v.y / h as f64),
                        surface_mm: s.map(|s| s.position),
                        segment: segment_of(s),
                    }
                })
                .collect();
            if let Err(e) = t.send(&touches) {
                eprintln!("frame {}: {e}", frame.name);
            }
        }
        latency.push(t0.elapsed().as_secs_f64() * 1e3);
        for e in events {
            let s = surface(e.position);
            if args.json {
                let line = reports::TouchLine::Event(reports::TouchEvent {
                    frame: frame.name.clone(),
                    phase: match e.phase {
                        touch::TouchPhase::Down => reports::TouchPhase::Down,
                        touch::TouchPhase::Move => reports::TouchPhase::Move,
                        touch::TouchPhase::Up => reports::TouchPhase::Up,
                    },
                    id: e.id,
                    pixel: e.position.to_array(),
                    surface_mm: s.map(|s| s.position.to_array()),
                    segment: segment_of(s).map(str::to_owned),
                });
                println!("{}", serde_json::to_string(&line)?);
                continue;
            }
            let mm = s.map_or(String::new(), |s| {
                format!(" -> ({:.1}, {:.1}, {:.1}) mm", s.position.x, s.position.y, s.position.z)
            });
            let seg = segment_of(s).map_or(String::new(), |n| format!(", segment {n}"));
            println!(
                "{}: {:?} id {} at ({:.1}, {:.1}) px{mm}{seg}",
                frame.name, e.phase, e.id, e.position.x, e.position.y
            );
        }
    }
    // A run that detected in no frame did nothing: an error, not a summary of nothing.
    anyhow::ensure!(
        frames > 0,
        "{}: no frame to detect touches in ({failed} failed{}); give the frames after the background (a folder of 8-bit PNGs or a video)",
        args.frames.display(),
        if args.background.is_none() {
            format!(", the first {} taken for the background (--background-frames)", args.background_frames)
        } else {
            String::new()
        }
    );
    if saturated > 0 {
        eprintln!(
            "warning: {saturated} of {frames} frames had more than {:.0} % of their pixels saturated",
            100.0 * SATURATED_FRACTION
        );
    }
    latency.sort_by(f64::total_cmp);
    let median = latency.get(latency.len() / 2).copied().unwrap_or(f64::NAN);
    if args.json {
        let summary =
            reports::TouchLine::Summary(reports::TouchRunSummary { frames, failed, median_latency_ms: median });
        println!("{}", serde_json::to_string(&summary)?);
    } else {
        println!(
            "{frames} frames, {failed} failed; frame to event latency {median:.2} ms median (detection, tracking, TUIO)"
        );
    }
    Ok(if failed > 0 { ExitCode::from(3) } else { ExitCode::SUCCESS })
}
