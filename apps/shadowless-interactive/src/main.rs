//! `shadowless-interactive`: the paper's interactive rig (Fig. 1c). Touch a segment of the target
//! and its look changes: IR frame -> touch detector -> tracker -> segment -> scene state ->
//! render (the calibration's lookup gather) -> projector.
//!
//! The loop runs on three threads joined by bounded queues that drop their oldest item when
//! full ([`queue::Latest`], depth 2 for IR frames, 1 for frames to show): capture (the IR
//! camera's `grab`, never held up), detection and tracking (which also keeps the scene's state),
//! and render and present (here, the main thread). Every IR frame's timestamp travels with it to
//! the projector's `show`: the latency histogram is that difference. A rig with several IR
//! cameras (`[[ir_camera]]` tables; `[devices] extra_ir_cameras` says what drives the further
//! ones) has each grabbed on its own thread every tick, each with its own background and
//! detector (its noise model fitted to its background frames, `--camera-noise`: the
//! thresholds follow the camera's own noise where the flat field amplifies it, while
//! `edge_threshold` stays the one chosen on the paper's camera); their touches are located on
//! the surface and fused into one per finger ([`touch::fuse`], as `touch-eval` fuses them)
//! before the tracker ([`sensed`]). A device that times out is reported and waited out; one
//! that is gone ends the session, as does Ctrl-C; either way the
//! projector is left black and the LEDs off.
//!
//! On the simulated rig (the default `[devices]`), the IR camera twin renders a scripted hand
//! (`--script`, or [`script::default_script`]: two touches and a hover per segment, or with
//! `--touch-map` [`script::map_script`]: the same where the rig's touch map predicts touch
//! works), paced at its frame rate; at the end the session is scored against the script and an animated GIF
//! (and an MP4 where `ffmpeg` is installed) is written of the target as the visible camera twin
//! sees it, beside the IR frames with the touches found; the view shows the scripted hand's
//! soft shadow, measured into `session.json`'s `shadow`. `--compensate` puts the compensation
//! crate's solve between the render and the projector ([`compensate`]); `--lift-shadow` raises
//! the projector's light in the hand's shadow ([`shadow`]), the hand estimated from the touches
//! found (or, to compare with, the simulated rig's scripted hand). Not done yet (named, so that
//! nobody relies on it): a hand seen in the IR frames beyond its touches (a hovering hand, the
//! arm's true direction).

mod animation;
mod compensate;
mod present;
mod queue;
mod scene;
mod script;
mod sensors;
mod shadow;
mod summary;

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, ensure};
use clap::Parser;
use devices::{Camera, GrayFrame, IrLeds, Projector};
use geometry::SegmentMap;
use glam::{DVec2, DVec3};
use present::Shown;
use queue::Latest;
use render::{Compensation, Gain, Lookup, ProjectorModel, Response, Throughput};
use reports::{LatencyMs, SegmentChange, SessionReport};
use scene::Scene;
use sensors::{Sensor, locate_charted, sensed};
use touch::{DetectorConfig, Tracker};

/// Run the interactive rig: touch a segment and its look changes.
#[derive(Parser)]
#[command(version, about, long_about = None)]
struct Args {
    /// A rig file or built-in name; its `[devices]` say which devices (simulated by default).
    #[arg(long, default_value = "paper-bunny")]
    rig: String,
    /// The rig's `calibration.yaml` (`shadowless calibrate`).
    #[arg(long)]
    calibration: PathBuf,
    /// The target's segment map (JSON); without one the whole target is one segment, `target`.
    #[arg(long)]
    segments: Option<PathBuf>,
    /// The scene (TOML): per segment, the looks a touch steps through (see the `scene` module);
    /// without one every segment steps through a few colours.
    #[arg(long)]
    scene: Option<PathBuf>,
    /// The hand's script (TOML, `simrig::HandScript`) for the simulated IR camera; by default
    /// two touches and a hover per segment. With a real camera, the script a person followed,
    /// for the score.
    #[arg(long)]
    script: Option<PathBuf>,
    /// In place of the default script, touch where this touch map of the rig predicts a touch
    /// works (`shadowless touchability --rig R --segments S --renders 2`'s `touchability.json`;
    /// two renders keep the points that do not hang on the plate's sampling): per
    /// segment, two touches and a hover at its `touchable` points, the hand posed as the map
    /// posed it (see the `script` module's `map_script`). Simulated IR camera only.
    #[arg(long, conflicts_with = "script")]
    touch_map: Option<PathBuf>,
    /// Detector settings (TOML with keys of touch::DetectorConfig).
    #[arg(long)]
    detector: Option<PathBuf>,
    /// Each IR camera's noise model (which sets its detector's thresholds where the flat
    /// field amplifies the noise): fitted to its background frames (needs 4 or more), or the
    /// detector file's (or the built-in simulated camera's).
    #[arg(long, value_enum, default_value = "fit")]
    camera_noise: sensors::CameraNoise,
    /// IR frames averaged into the background at the start (the hand out of view).
    #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u32).range(1..=1000))]
    background_frames: u32,
    /// The IR camera's frame rate (the simulated one's, and the tracker's clock); a device
    /// camera is asked for it (a replayed recording, `file:FOLDER`, is paced at it).
    #[arg(long, default_value_t = 30.0)]
    fps: f64,
    /// Stop after this many seconds (by default: the script's end and a second more; without a
    /// script, at Ctrl-C).
    #[arg(long)]
    seconds: Option<f64>,
    /// A white spot of this radius (mm) around each touch, over the segment's look (Fig. 14).
    #[arg(long)]
    spot_mm: Option<f64>,
    /// Send TUIO 1.1 to this address (default 127.0.0.1:3333 when given without a value).
    #[arg(long, num_args = 0..=1, default_missing_value = "127.0.0.1:3333")]
    tuio: Option<String>,
    /// How finely the simulated rig renders: `touch` (IR frames as the touch study renders
    /// them: 12 x 12 plate samples and stray light; the visible camera at preview), `full` (the
    /// experiments' settings throughout: minutes a session) or `preview` (8 x 8 samples, no
    /// stray light: fastest, but a hand's soft shadow breaks into the 64 sharp shadows of its
    /// samples, which the detector may take for a touch's edge).
    #[arg(long, value_enum, default_value = "touch")]
    sim_quality: SimQuality,
    /// The simulated IR cameras' sensor noise, `ELECTRONS_PER_DN,READ_NOISE_DN` (by default
    /// the paper's camera, 10 and 1 DN: what the detector's built-in noise model assumes).
    #[arg(long)]
    sim_ir_noise: Option<String>,
    /// Compensate each rendered frame for the plate's blur and stray light (the compensation
    /// crate, one solve per colour channel, refined over the frames after each change of the
    /// look; see the `compensate` module).
    #[arg(long)]
    compensate: bool,
    /// With `--compensate`: FISTA iterations a frame.
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u32).range(1..=100))]
    compensate_iterations: u32,
    /// With `--compensate`: frames solved after each change of the look (then the last
    /// solution is shown until the next change).
    #[arg(long, default_value_t = 12, value_parser = clap::value_parser!(u32).range(1..=1000))]
    compensate_frames: u32,
    /// With `--compensate`: solve the rendered frame's luminance once and scale each colour
    /// by it (`luminance`, the default), or solve each colour channel (`channels`, three
    /// times the work; see the `compensate` module).
    #[arg(long, value_enum, default_value_t = compensate::Colour::Luminance)]
    compensate_colour: compensate::Colour,
    /// Lift the hand's soft shadow: raise the projector's light where the hand hides part of
    /// the plate from the target, within white (see the `shadow` module).
    #[arg(long)]
    lift_shadow: bool,
    /// With `--lift-shadow`: the hand whose shadow is lifted, estimated from the `touches`
    /// found (any rig; a hovering hand is not seen), or the simulated rig's `script`ed hand
    /// (an oracle, to compare with). By default `touches`.
    #[arg(long, value_enum)]
    shadow_hand: Option<shadow::ShadowHand>,
    /// With `--lift-shadow`: the share of every pixel's light kept in reserve for the lift
    /// (`render::Gain::headroom`): the whole target is dimmer by it, and a shadow can be
    /// lifted by up to `1 / (1 - headroom)`.
    #[arg(long, default_value_t = 0.0)]
    lift_headroom: f64,
    /// Seed of the simulated rig's noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output folder: `session.json`, the script the simulated hand followed (`script.toml`, to
    /// replay with `--script`), `session.gif` and, where `ffmpeg` is installed,
    /// `session.mp4` (simulated rig).
    #[arg(long, default_value = "session")]
    out: PathBuf,
}

/// `--sim-quality`.
#[derive(Clone, Copy, clap::ValueEnum)]
enum SimQuality {
    Touch,
    Full,
    Preview,
}

/// The colours a segment steps through without `--scene`.
const DEFAULT_COLOURS: [[u8; 3]; 4] = [[200, 200, 200], [255, 128, 48], [48, 160, 255], [120, 220, 80]];
/// After a touch on a segment ends, how long (s) before a new touch there steps it again: a
/// touch that the tracker loses for a few frames and finds again is one touch to its user. An
/// assumption (0.4 s: well under a deliberate second tap, which takes about half a second).
const REARM_S: f64 = 0.4;
/// The animation's frame rate (frames a second of the session's time).
const GIF_FPS: f64 = 5.0;

fn main() -> ExitCode {
    match run(&Args::parse()) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", base::message::one_line(e.chain().map(|c| c.to_string())));
            ExitCode::from(1)
        }
    }
}

/// What the detection thread hands the presenter for one IR frame.
struct Job {
    seq: u64,
    captured: Instant,
    state: Vec<usize>,
    spots: Vec<DVec3>,
}

/// What the detection thread keeps of a frame for the animation.
struct Kept {
    /// The IR frame's number.
    seq: u64,
    /// The frame's time in the session (s).
    t_s: f64,
    ir: Vec<u8>,
    touches: Vec<DVec2>,
    state: Vec<usize>,
}

/// What the detection thread found over the session.
#[derive(Default)]
struct Detected {
    frames: usize,
    changes: Vec<SegmentChange>,
    downs_s: Vec<f64>,
    detect_ms: Vec<f64>,
    kept: Vec<Kept>,
    errors: Vec<String>,
}

fn run(args: &Args) -> Result<ExitCode> {
    let ir_noise = args.sim_ir_noise.as_deref().map(sensors::parse_noise).transpose()?;
    ensure!(
        args.fps.is_finite() && args.fps > 0.0 && args.fps <= 1000.0,
        "--fps {}: a frame rate above 0 and at most 1000",
        args.fps
    );
    if let Some(s) = args.seconds {
        ensure!(s.is_finite() && s > 0.0 && s <= 86_400.0, "--seconds {s}: from above 0 to 86400 (a day)");
    }
    if let Some(r) = args.spot_mm {
        ensure!(r.is_finite() && r > 0.0 && r <= 200.0, "--spot-mm {r}: a radius above 0 and at most 200 mm");
    }
    // Everything read and checked before any device opens or anything is written.
    let staged = base::StagedDir::new(&args.out).context("--out")?;
    let rig = rig::Rig::load_or_builtin(&args.rig)?;
    let placed = rig.place()?;
    let faces = placed.target.triangles.len();
    let (cal, lens) = calibration::Calibration::load_for_rig(&args.calibration, &rig.name)?;
    let segments = match &args.segments {
        Some(p) => SegmentMap::load(p, faces)?,
        None => SegmentMap::new(vec!["target".into()], vec![0; faces])?,
    };
    let scene = match &args.scene {
        Some(p) => Scene::load(p, segments.segments())?,
        None => Scene::colours(segments.segments(), &DEFAULT_COLOURS),
    };
    let config = args.detector.as_deref().map(DetectorConfig::load).transpose()?.unwrap_or_default();
    let sim_ir = rig.devices.ir_camera == rig::CameraBackend::Sim;
    let background_s = f64::from(args.background_frames) / args.fps;
    let flux = optics::FluxConfig::preview();
    let optics_scene = simrig::scene_of(&rig, None, &flux)?;
    let script = script::for_session(
        args.script.as_deref(),
        args.touch_map.as_deref(),
        (sim_ir, ir_noise),
        &rig.name,
        &optics_scene,
        &segments,
        background_s + 0.5,
    )?;
    if let Some(s) = &script
        && let Some(first) = s.events.first()
    {
        ensure!(
            first.start_s >= background_s,
            "the script's first event starts at {} s, inside the {} background frames ({background_s:.2} s at --fps {}); start it later or take fewer --background-frames",
            first.start_s,
            args.background_frames,
            args.fps
        );
    }
    ensure!(
        args.lift_headroom.is_finite() && (0.0..=0.9).contains(&args.lift_headroom),
        "--lift-headroom {}: a share of white from 0 to 0.9",
        args.lift_headroom
    );
    ensure!(
        args.lift_headroom == 0.0 || args.lift_shadow,
        "--lift-headroom keeps light in reserve for --lift-shadow; give both, or neither"
    );
    shadow::check_hand(args.lift_shadow, args.shadow_hand, sim_ir && script.is_some())?;
    if args.sim_ir_noise.is_some() && !sim_ir {
        eprintln!(
            "note: --sim-ir-noise sets the simulated IR cameras' sensor; rig {}'s IR camera is a device",
            rig.name
        );
    }
    let seconds = match (args.seconds, &script) {
        (Some(s), _) => Some(s),
        (None, Some(s)) => Some(s.duration_s().max(background_s) + 1.0),
        (None, None) => None,
    };
    // The render: the calibrated projector's lookup, the plate's throughput divided out.
    let model = ProjectorModel { lens, response: Response::default() };
    let throughput = Throughput::compute(&optics_scene, &flux, None)?;
    let mut lookup = Lookup::build(&model, &placed, &rig.plate, Some(&segments), Some(&throughput))?;
    lookup.set_gain(Gain {
        compensation: Compensation::ProjectorAndPlate,
        reference_quantile: 0.05,
        headroom: args.lift_headroom,
    })?;
    let transport = if args.compensate {
        Some(compensate::transport(&lookup, &optics_scene, &flux, model.response.black_level)?)
    } else {
        None
    };
    // The devices.
    let sim = devices::sim::SimConfig {
        fps: args.fps,
        script: script.clone().unwrap_or_default(),
        seed: args.seed,
        quality: match args.sim_quality {
            SimQuality::Touch => devices::sim::Quality::Touch,
            SimQuality::Full => devices::sim::Quality::Full,
            SimQuality::Preview => devices::sim::Quality::Preview,
        },
        ir_noise,
        ..Default::default()
    };
    let devices::Devices {
        ir_camera: mut ir,
        camera: mut viewer,
        mut projector,
        ir_leds: mut leds,
        extra_ir_cameras: mut extra_ir,
        viewer_clock,
    } = devices::Devices::open(&rig, sim)?;
    if rig.extra_ir_cameras.len() > extra_ir.len() {
        eprintln!(
            "note: rig {} has {} further IR camera(s), and [devices] extra_ir_cameras names {}; the session uses those it names",
            rig.name,
            rig.extra_ir_cameras.len(),
            extra_ir.len()
        );
    }
    let mut described = vec![ir.describe(), viewer.describe(), projector.describe(), leds.describe()];
    described.extend(extra_ir.iter().map(|c| c.describe()));
    let (pw, ph) = projector.size();
    ensure!(
        [pw, ph] == cal.stereo.projector.size,
        "{}: made for a {}x{} projector, and {} is {pw}x{ph}; calibrate at the resolution it runs at",
        args.calibration.display(),
        cal.stereo.projector.size[0],
        cal.stereo.projector.size[1],
        projector.describe()
    );
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst)).context("installing the Ctrl-C handler")?;
    }
    let result = session(
        args,
        &rig,
        &placed,
        &segments,
        &scene,
        config,
        (&lookup, transport.as_ref()),
        Devs {
            ir: &mut ir,
            extra_ir: &mut extra_ir,
            viewer: &mut viewer,
            viewer_clock: viewer_clock.as_ref(),
            projector: &mut projector,
            leds: &mut leds,
        },
        script.as_ref(),
        &optics_scene,
        seconds,
        &stop,
        &staged,
    );
    // Whatever happened: the projector black, the LEDs off.
    let _ = projector.black();
    let _ = leds.all(0);
    let mut report = result?;
    report.devices = described;
    let json = serde_json::to_string_pretty(&report)?;
    std::fs::write(staged.path().join("session.json"), json).context("writing session.json")?;
    // The script the simulated hand followed, made here or given, to replay with `--script`.
    if let Some(s) = &script {
        std::fs::write(staged.path().join("script.toml"), toml::to_string(s)?).context("writing script.toml")?;
    }
    staged.commit().context("--out")?;
    summary::print(&report, &args.out);
    Ok(ExitCode::SUCCESS)
}

struct Devs<'a> {
    ir: &'a mut Box<dyn Camera>,
    /// The rig's further IR cameras.
    extra_ir: &'a mut [Box<dyn Camera>],
    viewer: &'a mut Box<dyn Camera>,
    /// Which moment of the script the visible camera twin sees (simulated rig).
    viewer_clock: Option<&'a devices::sim::ViewerClock>,
    projector: &'a mut Box<dyn Projector>,
    leds: &'a mut Box<dyn IrLeds>,
}

#[allow(clippy::too_many_arguments, reason = "one call, from run")]
fn session(
    args: &Args,
    rig: &rig::Rig,
    placed: &rig::PlacedRig,
    segments: &SegmentMap,
    scene: &Scene,
    config: DetectorConfig,
    (lookup, transport): (&Lookup, Option<&compensation::Transport>),
    devs: Devs<'_>,
    script: Option<&simrig::HandScript>,
    optics_scene: &optics::Scene,
    seconds: Option<f64>,
    stop: &AtomicBool,
    staged: &base::StagedDir,
) -> Result<SessionReport> {
    let Devs { ir, extra_ir, viewer, viewer_clock, projector, leds } = devs;
    let lifter = match (args.lift_shadow, args.shadow_hand) {
        (false, _) => None,
        (true, Some(shadow::ShadowHand::Script)) => Some(shadow::Lifter::new(lookup, script, optics_scene)?),
        (true, _) => Some(shadow::Lifter::new(lookup, None, optics_scene)?),
    };
    leds.all(u8::MAX)?;
    // Each IR camera: its background (the first frames, the hand out of view), its pixel ->
    // surface map from the rig's geometry (as the touch app maps it), its detector.
    let mut cameras: Vec<&mut Box<dyn Camera>> = std::iter::once(ir).chain(extra_ir.iter_mut()).collect();
    let sensors: Result<Vec<(Sensor, reports::SessionCamera)>> = cameras
        .iter_mut()
        .enumerate()
        .map(|(k, cam)| {
            Sensor::set_up(k, cam.as_mut(), rig, placed, config, (args.fps, args.background_frames, args.camera_noise))
        })
        .collect();
    let (mut sensors, ir_cameras): (Vec<Sensor>, Vec<reports::SessionCamera>) = sensors?.into_iter().unzip();
    let (w, h) = (sensors[0].pinhole.width, sensors[0].pinhole.height);
    let mut tuio = args.tuio.as_deref().map(touch::TuioSender::new).transpose()?;

    let frames_q: Arc<Latest<Vec<GrayFrame>>> = Arc::new(Latest::new(2));
    let jobs_q: Arc<Latest<Job>> = Arc::new(Latest::new(1));
    let fps = args.fps;
    let pace = rig.devices.ir_camera == rig::CameraBackend::Sim;
    let gif_every = ((fps / GIF_FPS).round() as u64).max(1);
    let status = indicatif::ProgressBar::new_spinner();
    status.set_style(
        indicatif::ProgressStyle::with_template("{spinner} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner()),
    );
    let touches_now = std::sync::atomic::AtomicUsize::new(0);
    let camera_errors = std::sync::Mutex::new(Vec::<String>::new());

    eprintln!(
        "running on {}: {} segment(s), {} IR camera(s){}; Ctrl-C to stop",
        rig.name,
        scene.names().len(),
        sensors.len(),
        seconds.map_or(String::new(), |s| format!(", {s:.1} s"))
    );
    let (detected, shown) = std::thread::scope(|s| -> Result<(Detected, Shown)> {
        // Capture: grab, hand on, never wait for the detector.
        let capture = {
            let frames_q = frames_q.clone();
            let camera_errors = &camera_errors;
            s.spawn(move || {
                let t0 = Instant::now();
                let mut n = 0u64;
                // Timeouts in a row, per camera: each camera gets its 10 tries.
                let mut timeouts = vec![0u32; cameras.len()];
                // Frames of ticks that another camera's timeout cut short.
                let mut discarded = 0u64;
                while !stop.load(Ordering::SeqCst) {
                    if pace {
                        // The simulated camera renders as fast as it can: hold it to its rate.
                        let due = t0 + Duration::from_secs_f64(n as f64 / fps);
                        if let Some(wait) = due.checked_duration_since(Instant::now()) {
                            std::thread::sleep(wait);
                        }
                    }
                    let frames = match sensors::take_tick(sensors::grab_all(&mut cameras), &mut timeouts, camera_errors)
                    {
                        sensors::Tick::Frames(f) => f,
                        sensors::Tick::Skipped(dropped) => {
                            // The other cameras' frames of a tick cut short are dropped, and counted.
                            discarded += dropped;
                            continue;
                        }
                        sensors::Tick::Gone => break,
                    };
                    let t = frames[0].seq as f64 / fps;
                    frames_q.push(frames);
                    n += 1;
                    if seconds.is_some_and(|end| t >= end) {
                        break;
                    }
                }
                frames_q.close();
                (cameras.iter().map(|c| c.dropped()).sum::<u64>() + discarded, n)
            })
        };
        // Detection, tracking and the scene's state.
        let detection = {
            let frames_q = frames_q.clone();
            let jobs_q = jobs_q.clone();
            let touches_now = &touches_now;
            let sensors = &mut sensors;
            s.spawn(move || {
                let mut out = Detected::default();
                let mut tracker = Tracker::new(touch::TrackerConfig::default());
                let mut state = vec![0usize; scene.names().len()];
                let mut on_segment: Vec<(u32, Option<u32>)> = Vec::new();
                let mut last_up: Vec<Option<f64>> = vec![None; scene.names().len()];
                while let Some(item) = frames_q.pop(Duration::from_millis(100)) {
                    let Some(frames) = item else { continue };
                    let frame = &frames[0];
                    let t_s = frame.seq as f64 / fps;
                    let t0 = Instant::now();
                    let touches = sensed(sensors, &frames, &mut out.errors);
                    let events = tracker.update(t_s, &touches.iter().map(|t| t.0).collect::<Vec<_>>());
                    let locate = |p: DVec2| locate_charted(sensors, &touches, p);
                    for e in &events {
                        match e.phase {
                            touch::TouchPhase::Down => {
                                out.downs_s.push(t_s);
                                let sp = locate(e.position);
                                let label = sp.and_then(|p| p.face).and_then(|f| segments.label_of(f));
                                // A segment steps when it goes from untouched to touched: two
                                // fingers on it step it once.
                                // And not again within REARM_S of its last touch's end: a
                                // touch that the tracker loses and finds again is one touch.
                                if let (Some(l), Some(p)) = (label, sp)
                                    && !on_segment.iter().any(|&(_, m)| m == Some(l))
                                    && scene.looks_of(l as usize) > 0
                                    && last_up[l as usize].is_none_or(|u| t_s - u >= REARM_S)
                                {
                                    let look = scene.next(l as usize, state[l as usize]);
                                    state[l as usize] = look;
                                    out.changes.push(SegmentChange {
                                        frame: frame.seq,
                                        t_s,
                                        segment: scene.names()[l as usize].clone(),
                                        look,
                                        surface_mm: p.position.to_array(),
                                        verdict: None,
                                    });
                                }
                                on_segment.push((e.id, label));
                            }
                            touch::TouchPhase::Up => {
                                for &(_, l) in on_segment.iter().filter(|&&(id, _)| id == e.id) {
                                    if let Some(l) = l {
                                        last_up[l as usize] = Some(t_s);
                                    }
                                }
                                on_segment.retain(|&(id, _)| id != e.id);
                            }
                            touch::TouchPhase::Move => {}
                        }
                    }
                    let active: Vec<touch::ActiveTouch> = tracker.active().collect();
                    touches_now.store(active.len(), Ordering::Relaxed);
                    // Where the touches are on the surface: the spots', and the lifted hand's.
                    let spots: Vec<DVec3> = if args.spot_mm.is_some() || args.lift_shadow {
                        active.iter().filter_map(|a| locate(a.position)).map(|p| p.position).collect()
                    } else {
                        Vec::new()
                    };
                    if let Some(t) = &mut tuio {
                        let touches: Vec<touch::TuioTouch<'_>> = active
                            .iter()
                            .map(|a| {
                                let sp = locate(a.position);
                                touch::TuioTouch {
                                    id: a.id,
                                    // With several cameras a touch the first does not frame
                                    // lies outside its image: TUIO's range is 0 to 1, clamped.
                                    position: DVec2::new(
                                        (a.position.x / w as f64).clamp(0.0, 1.0),
                                        (a.position.y / h as f64).clamp(0.0, 1.0),
                                    ),
                                    velocity: DVec2::new(a.velocity.x / w as f64, a.velocity.y / h as f64),
                                    surface_mm: sp.map(|p| p.position),
                                    segment: sp.and_then(|p| p.face).and_then(|f| segments.name_of(f)),
                                }
                            })
                            .collect();
                        if let Err(e) = t.send(&touches) {
                            out.errors.push(format!("TUIO: {e}"));
                        }
                    }
                    out.detect_ms.push(t0.elapsed().as_secs_f64() * 1e3);
                    out.frames += 1;
                    if pace && frame.seq % gif_every == 0 {
                        out.kept.push(Kept {
                            seq: frame.seq,
                            t_s,
                            ir: frame.pixels.clone(),
                            touches: active.iter().map(|a| a.position).collect(),
                            state: state.clone(),
                        });
                    }
                    // The latency runs from the tick's last frame to come: with several cameras
                    // the loop starts when all are in. (The twins deliver a frame when they
                    // have rendered it, and one renders a new hand pose for longer than another:
                    // that skew is the simulation's, where a rig's cameras expose together.)
                    let captured = frames.iter().map(|f| f.timestamp).max().unwrap_or(frame.timestamp);
                    jobs_q.push(Job { seq: frame.seq, captured, state: state.clone(), spots });
                }
                jobs_q.close();
                out
            })
        };
        // Render and present, here.
        let shown = present::present(
            args,
            scene,
            (lookup, transport),
            lifter.as_ref(),
            projector,
            &jobs_q,
            &status,
            &touches_now,
            fps,
        );
        let detected = detection.join().map_err(|_| anyhow::anyhow!("the detection thread panicked"))?;
        let (camera_dropped, _) = capture.join().map_err(|_| anyhow::anyhow!("the capture thread panicked"))?;
        let mut shown = shown?;
        shown.dropped += camera_dropped + frames_q.dropped();
        Ok((detected, shown))
    })?;
    status.finish_and_clear();
    let errors = camera_errors.into_inner().unwrap_or_else(|e| e.into_inner());
    for e in errors.iter().chain(&detected.errors).take(20) {
        eprintln!("warning: {e}");
    }
    let mut changes = detected.changes;
    let scored = script.map(|s| script::score(s, &placed.target, segments, &mut changes, &detected.downs_s));
    // The animation (simulated rig): the target as the visible camera twin sees each state.
    let twins =
        pace && rig.devices.projector == rig::ProjectorBackend::Sim && rig.devices.camera == rig::CameraBackend::Sim;
    let (animation, video, shadow) = if twins && !detected.kept.is_empty() {
        let (gif, mp4_path) = (staged.path().join("session.gif"), staged.path().join("session.mp4"));
        let hand = script.map(|s| animation::Hand { script: s, scene: optics_scene, clock: viewer_clock });
        let comp = transport.map(|t| compensate::InLoop::for_args(args, t, lookup)).transpose()?;
        let lift = lifter.as_ref().map(|l| (l, &shown.lifted_by));
        let look = animation::Look { scene, lookup, compensate: comp, lift };
        let outputs = animation::Outputs { gif: &gif, mp4: Some(&mp4_path) };
        let written = animation::write_animation(outputs, look, projector, viewer, hand, &detected.kept, (w, h))?;
        (Some("session.gif".to_string()), written.mp4.then(|| "session.mp4".to_string()), written.shadow)
    } else {
        (None, None, None)
    };
    let duration_s = shown.last_seq as f64 / fps;
    let names = segments.segments();
    Ok(SessionReport {
        rig: rig.name.clone(),
        devices: Vec::new(),
        frames: detected.frames,
        frames_dropped: shown.dropped,
        duration_s,
        touches_scripted: scored.as_ref().map_or(0, |s| s.touches_scripted),
        touches_detected: scored.as_ref().map_or(0, |s| s.touches_detected),
        segment_changes_correct: scored.as_ref().map_or(0, |s| s.segment_changes_correct),
        false_changes: scored.as_ref().map_or(0, |s| s.false_changes),
        hover_changes: scored.as_ref().map_or(0, |s| s.hover_changes),
        touch_downs: detected.downs_s.len(),
        segments: scored.as_ref().map_or_else(
            || {
                names
                    .iter()
                    .map(|n| reports::SessionSegment {
                        segment: n.clone(),
                        touches_scripted: 0,
                        changes_correct: 0,
                        hovers: 0,
                    })
                    .collect()
            },
            |s| s.segments.clone(),
        ),
        script: scored.map(|s| s.script).unwrap_or_default(),
        changes,
        latency_ms: LatencyMs::of(&shown.latency_ms),
        detect_ms: LatencyMs::of(&detected.detect_ms),
        render_ms: LatencyMs::of(&shown.render_ms),
        compensate_ms: transport.map(|_| LatencyMs::of(&shown.compensate_ms)),
        animation,
        video,
        shadow,
        lift_ms: lifter.as_ref().map(|_| LatencyMs::of(&shown.lift_ms)),
        ir_cameras,
    })
}
