//! The simulated twins of the rig's devices, sharing one simulated [`World`]:
//! - [`SimCamera`] from [`World::ir_camera`]: the IR camera's frames of the proxy, rendered through `simrig` at the
//!   rig's IR camera pose (the rig file's `[ir_camera]` or the default one), with the LEDs at the
//!   levels the [`SimLeds`] twin holds and the scripted hand ([`simrig::HandScript`]) at the
//!   frame's time (frame number / frame rate: simulated time, so a run is reproducible).
//! - [`SimLeds`]: one channel per LED bar of the board: the rig's `[ir_leds]` groups' channels
//!   (one past the highest `channel`), or the four default bars along the plate's edges
//!   ([`simrig::LED_BARS`]) where the rig states none, and never fewer than those four; off at
//!   start like the firmware; their levels scale the simulated LEDs' power, so turning a
//!   channel off darkens the IR frame where its LEDs lit, as the optics say.
//! - [`SimProjector`]: 1366 x 768, the rig's default projector pose; what it shows lights the
//!   simulated proxy.
//! - [`SimCamera`] from [`World::viewer_camera`]: a visible camera beside the rig (the default viewer, 640 x 480) that
//!   sees the target lit by the plate from the proxy that the projector lights, and the soft
//!   shadow of the scripted hand at the moment its [`ViewerClock`] is set to (no hand unset).
//!
//! Assumptions, named: the IR camera's exposure is set once, at open, so that the brightest
//! 0.5 % of the background with every bar at full reach 200 DN (as one sets a camera up at
//! install) and then stays fixed; the visible camera's so that projector white reaches 230 DN at
//! its brightest 1 %. The visible camera sees the target through every hole (no mask). Each
//! frame has its own seeded shot and read noise. Rendering runs on a worker thread per camera,
//! so a grab that outlasts [`crate::CameraSettings::timeout`] is a timeout error, not a hang; a
//! frame that arrives after its grab gave up is counted as dropped.

use std::f64::consts::PI;
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, sync_channel};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use optics::{Appearance, AppearanceConfig, FluxConfig, GatherConfig, Scene, TargetView, target_appearance};
use rand::{Rng, SeedableRng};
use simrig::{HandScript, IrRig, Projector as SimProjectorModel, ProjectorImage, Viewer};

use crate::{
    Camera, CameraSettings, DeviceError, GrayFrame, IrLeds, Projector, Result, RgbFrame, check_bar, check_frame,
};

/// How finely the twins render.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Quality {
    /// Coarse elements ([`FluxConfig::preview`]), 8 x 8 plate samples, no stray light in the IR
    /// gather: fast enough for a live loop on a laptop.
    Preview,
    /// For touch in a live loop: the IR frames as the touch study renders them (12 x 12 plate
    /// samples, stray light), the rest at [`Quality::Preview`]. Preview's 8 x 8 samples break a
    /// hovering hand's soft shadow into 64 sharp ones, which a detector may take for a touch.
    Touch,
    /// The experiments' settings ([`FluxConfig::default`], 20 x 20 plate samples, stray light).
    Full,
}

/// How the simulated rig was built, against its design: its projector and calibration camera a
/// little off their design poses, its proxy perhaps off its mount. The calibration twin renders
/// with these; the calibration must find them. The IR and visible twins keep the design poses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AsBuilt {
    /// The projector's shift from its design position (mm).
    pub projector_shift_mm: glam::DVec3,
    /// The axis and angle (degrees) the projector is turned by.
    pub projector_turn: (glam::DVec3, f64),
    /// The calibration camera's shift (mm).
    pub camera_shift_mm: glam::DVec3,
    /// The axis and angle (degrees) it is turned by.
    pub camera_turn: (glam::DVec3, f64),
    /// The proxy's shift off its designed place (mm).
    pub proxy_shift_mm: glam::DVec3,
}

impl Default for AsBuilt {
    /// A few mm and a degree or two, as a rig is set up by hand; the proxy in place.
    fn default() -> Self {
        use glam::DVec3;
        AsBuilt {
            projector_shift_mm: DVec3::new(4.0, -3.0, 5.0),
            projector_turn: (DVec3::new(1.0, 2.0, 0.5), 1.5),
            camera_shift_mm: DVec3::new(-6.0, 4.0, -3.0),
            camera_turn: (DVec3::new(-0.5, 1.0, 2.0), 2.0),
            proxy_shift_mm: DVec3::ZERO,
        }
    }
}

/// Settings of the simulated world.
#[derive(Debug, Clone, PartialEq)]
pub struct SimConfig {
    /// Rendering quality.
    pub quality: Quality,
    /// The IR camera's frame rate: frame `n` shows the script at `n / fps` seconds.
    pub fps: f64,
    /// The scripted hand (no hand when empty).
    pub script: HandScript,
    /// Seed of the noise and the plate samples' jitter.
    pub seed: u64,
    /// The visible camera's size.
    pub viewer_size: (usize, usize),
    /// How the rig was built (the calibration twin's truth).
    pub as_built: AsBuilt,
    /// The IR camera twins' sensor noise: photo-electrons per DN and read noise (DN, rms).
    /// `None`: the paper's camera ([`base::camera::SIM_ELECTRONS_PER_DN`],
    /// [`base::camera::SIM_READ_NOISE_DN`]), which the detector's built-in noise model also
    /// assumes; another value predicts a session with another camera.
    pub ir_noise: Option<(f64, f64)>,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            quality: Quality::Preview,
            fps: 30.0,
            script: HandScript::default(),
            seed: 1,
            viewer_size: (640, 480),
            as_built: AsBuilt::default(),
            ir_noise: None,
        }
    }
}

#[derive(Default)]
struct Shared {
    /// The LED bars' levels.
    levels: Vec<u8>,
    /// The projector's last frame and how many it has shown.
    shown: Option<RgbFrame>,
    generation: u64,
    /// What the calibration camera looks at, set by the operator twin.
    setup: Option<crate::Setup>,
    /// The script's time (s) whose hand the visible camera twin sees ([`ViewerClock`]).
    viewer_hand_s: Option<f64>,
}

/// The simulated rig the twins share: its scene, its LED levels and what its projector shows.
pub struct World {
    rig: rig::Rig,
    scene: Arc<Scene>,
    config: SimConfig,
    flux: FluxConfig,
    shared: Arc<Mutex<Shared>>,
}

fn lock(m: &Mutex<Shared>) -> MutexGuard<'_, Shared> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl World {
    /// The simulated world of `rig`: its scene prepared at `config.quality`.
    pub fn new(rig: &rig::Rig, config: SimConfig) -> Result<World> {
        if !(config.fps.is_finite() && config.fps > 0.0 && config.fps <= 10_000.0) {
            return Err(DeviceError::InvalidValue {
                device: "sim".into(),
                field: "fps".into(),
                value: config.fps.to_string(),
                fix: "a frame rate above 0 and at most 10000".into(),
            });
        }
        let (vw, vh) = config.viewer_size;
        if !(16..=4096).contains(&vw) || !(16..=4096).contains(&vh) {
            return Err(DeviceError::InvalidValue {
                device: "sim".into(),
                field: "viewer_size".into(),
                value: format!("{vw} x {vh}"),
                fix: "each side between 16 and 4096 px".into(),
            });
        }
        config.script.validate("hand script")?;
        let flux = match config.quality {
            Quality::Preview | Quality::Touch => FluxConfig::preview(),
            Quality::Full => FluxConfig::default(),
        };
        let scene = simrig::scene_of(rig, None, &flux)?;
        // Every channel the rig's LEDs use (a ring on channel 6 is lit only if the twin has
        // that channel).
        let channels = rig.ir_leds.as_ref().map_or(0, |l| l.channels()).max(simrig::LED_BARS);
        let shared = Shared { levels: vec![0; channels], ..Default::default() };
        Ok(World { rig: rig.clone(), scene: Arc::new(scene), config, flux, shared: Arc::new(Mutex::new(shared)) })
    }

    /// The optics scene.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    fn gather(&self) -> GatherConfig {
        match self.config.quality {
            Quality::Preview => GatherConfig {
                plate_samples: 8,
                direction_raster: 64,
                stray: false,
                seed: self.config.seed,
                ..Default::default()
            },
            Quality::Touch => GatherConfig { plate_samples: 12, seed: self.config.seed, ..Default::default() },
            Quality::Full => GatherConfig { seed: self.config.seed, ..Default::default() },
        }
    }

    /// The IR camera twin.
    pub fn ir_camera(&self) -> Result<SimCamera> {
        SimIrCamera::spawn(self, 0)
    }

    /// The twin of the rig's further IR camera `k` (its `[[ir_camera]]` table `k + 1`), its
    /// noise seeded apart from the first's.
    pub fn extra_ir_camera(&self, k: usize) -> Result<SimCamera> {
        if k >= self.rig.extra_ir_cameras.len() {
            return Err(DeviceError::Open {
                device: format!("sim IR camera {}", k + 1),
                reason: format!("rig {} has {} further IR camera(s)", self.rig.name, self.rig.extra_ir_cameras.len()),
                fix: "add an [[ir_camera]] table to the rig file for each camera".into(),
            });
        }
        SimIrCamera::spawn(self, k + 1)
    }

    /// The visible camera twin.
    pub fn viewer_camera(&self) -> Result<SimCamera> {
        SimViewerCamera::spawn(self)
    }

    /// The projector twin.
    pub fn projector(&self) -> SimProjector {
        SimProjector { shared: self.shared.clone(), size: (1366, 768) }
    }

    /// The LED twin.
    pub fn leds(&self) -> SimLeds {
        SimLeds { shared: self.shared.clone() }
    }

    /// The visible camera twin's clock: which moment of the hand script it sees.
    pub fn viewer_clock(&self) -> ViewerClock {
        ViewerClock { shared: self.shared.clone() }
    }
}

/// Which moment of the hand script ([`SimConfig::script`]) the visible camera twin sees: the
/// hand at that time stands between the plate and the target, and cuts the converging and the
/// stray light its capsules are in the way of (`optics::target_appearance`'s occluder), so the
/// view shows its soft shadow. Unset (the default), the visible twin sees no hand.
///
/// The IR camera twin keeps its own clock (its frame count over the frame rate): the visible
/// one is grabbed at other moments (after a session, once per state shown), so whoever grabs
/// it says which moment it shows.
#[derive(Clone)]
pub struct ViewerClock {
    shared: Arc<Mutex<Shared>>,
}

impl ViewerClock {
    /// See the hand of the script at `t_s` seconds (`None`: no hand) from the next grab on.
    pub fn set(&self, t_s: Option<f64>) {
        lock(&self.shared).viewer_hand_s = t_s.filter(|t| t.is_finite());
    }
}

mod procam;
pub use procam::{SimOperator, Truth};

/// The twins' default grab timeout: a frame at full quality takes tens of seconds on 2 cores.
pub const SIM_DEFAULT_TIMEOUT: Duration = Duration::from_secs(300);

/// What a grab asks a worker for.
struct Request {
    seq: u64,
    levels: Vec<u8>,
    shown: Option<(u64, RgbFrame)>,
    setup: Option<crate::Setup>,
    /// The visible twin's moment of the hand script.
    hand_s: Option<f64>,
}

type Reply = (u64, std::result::Result<Vec<u8>, String>);

/// A camera twin's worker thread and the channels to it.
struct Worker {
    name: &'static str,
    size: (usize, usize),
    requests: Option<SyncSender<Request>>,
    replies: Receiver<Reply>,
    thread: Option<std::thread::JoinHandle<()>>,
    settings: CameraSettings,
    seq: u64,
    dropped: u64,
}

impl Worker {
    /// Start `body` on its own thread; it reports its size (or why it could not start) first.
    fn spawn<F>(name: &'static str, body: F) -> Result<Worker>
    where
        F: FnOnce(&dyn Fn(std::result::Result<(usize, usize), String>), Receiver<Request>, SyncSender<Reply>)
            + Send
            + 'static,
    {
        let (req_tx, req_rx) = sync_channel::<Request>(1);
        let (rep_tx, rep_rx) = sync_channel::<Reply>(2);
        let (init_tx, init_rx) = sync_channel::<std::result::Result<(usize, usize), String>>(1);
        let thread = std::thread::Builder::new()
            .name(format!("{name} twin"))
            .spawn(move || {
                let init = move |r| {
                    let _ = init_tx.send(r);
                };
                body(&init, req_rx, rep_tx);
            })
            .map_err(|e| DeviceError::Open {
                device: name.into(),
                reason: e.to_string(),
                fix: "free some threads".into(),
            })?;
        let size = match init_rx.recv() {
            Ok(Ok(size)) => size,
            Ok(Err(reason)) => {
                return Err(DeviceError::Open { device: name.into(), reason, fix: "check the rig file".into() });
            }
            Err(_) => {
                return Err(DeviceError::Open {
                    device: name.into(),
                    reason: "the simulation thread stopped while starting".into(),
                    fix: "see the messages above".into(),
                });
            }
        };
        Ok(Worker {
            name,
            size,
            requests: Some(req_tx),
            replies: rep_rx,
            thread: Some(thread),
            // A twin's frame takes as long as it takes to render: a long default, so that only
            // a timeout the caller chose cuts it short.
            settings: CameraSettings { timeout: SIM_DEFAULT_TIMEOUT, ..CameraSettings::default() },
            seq: 0,
            dropped: 0,
        })
    }

    fn grab(
        &mut self,
        levels: Vec<u8>,
        shown: Option<(u64, RgbFrame)>,
        setup: Option<crate::Setup>,
        hand_s: Option<f64>,
    ) -> Result<GrayFrame> {
        let seq = self.seq;
        self.seq += 1;
        let gone = |reason: &str| DeviceError::Gone {
            device: self.name.into(),
            reason: reason.into(),
            fix: "reopen the simulated rig".into(),
        };
        let tx = self.requests.as_ref().ok_or_else(|| gone("closed"))?;
        tx.send(Request { seq, levels, shown, setup, hand_s }).map_err(|_| gone("its simulation thread stopped"))?;
        let deadline = Instant::now() + self.settings.timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.replies.recv_timeout(left) {
                Ok((s, _)) if s != seq => self.dropped += 1, // a late frame of an earlier grab
                Ok((_, Ok(pixels))) => {
                    let (width, height) = self.size;
                    return Ok(GrayFrame { seq, timestamp: Instant::now(), width, height, pixels, pixels16: None });
                }
                Ok((_, Err(reason))) => return Err(DeviceError::Protocol { device: self.name.into(), reason }),
                Err(RecvTimeoutError::Timeout) => {
                    return Err(DeviceError::Timeout {
                        device: self.name.into(),
                        action: format!("rendering frame {seq}"),
                        waited_ms: self.settings.timeout.as_millis() as u64,
                        fix: "raise the camera's timeout, or use Quality::Preview".into(),
                    });
                }
                Err(RecvTimeoutError::Disconnected) => return Err(gone("its simulation thread stopped")),
            }
        }
    }

    fn configure(&mut self, s: &CameraSettings) -> Result<CameraSettings> {
        if s.timeout.is_zero() || s.timeout > Duration::from_secs(600) {
            return Err(DeviceError::InvalidValue {
                device: self.name.into(),
                field: "timeout".into(),
                value: format!("{:?}", s.timeout),
                fix: "between 1 ms and 10 min".into(),
            });
        }
        // The twins' exposure is set at open (see the module docs); the frame rate is the world's.
        self.settings = CameraSettings { exposure_us: None, gain_db: None, fps: None, timeout: s.timeout };
        Ok(self.settings)
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        self.requests = None; // the worker's loop ends
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Shot and read noise on a noise-free signal (DN), rounded to 8 bits.
fn expose(signal: impl Iterator<Item = f64>, seed: u64) -> Vec<u8> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    signal
        .map(|s| {
            let sigma = (s.max(0.0) / base::camera::SIM_ELECTRONS_PER_DN
                + base::camera::SIM_READ_NOISE_DN * base::camera::SIM_READ_NOISE_DN)
                .sqrt();
            let z: f64 = rng.sample(rand_distr::StandardNormal);
            (s + sigma * z).round().clamp(0.0, 255.0) as u8
        })
        .collect()
}

/// What an IR frame's radiance depends on: the LED levels, the script's event under way and a
/// drag's step.
type IrKey = (Vec<u8>, Option<usize>, usize);

/// A camera twin: the IR camera (it sees the LED twin's light and the scripted hand) or the
/// visible one (it sees what the projector twin shows, through the plate).
pub struct SimCamera {
    worker: Worker,
    shared: Arc<Mutex<Shared>>,
    describe: String,
    kind: Kind,
}

/// Which twin a [`SimCamera`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Ir,
    Viewer,
    Calibration,
}

impl Camera for SimCamera {
    fn describe(&self) -> String {
        self.describe.clone()
    }
    fn size(&self) -> (usize, usize) {
        self.worker.size
    }
    fn configure(&mut self, settings: &CameraSettings) -> Result<CameraSettings> {
        self.worker.configure(settings)
    }
    fn grab(&mut self) -> Result<GrayFrame> {
        let (levels, shown, setup, hand_s) = {
            let s = lock(&self.shared);
            match self.kind {
                Kind::Ir => (s.levels.clone(), None, None, None),
                Kind::Viewer => (Vec::new(), s.shown.clone().map(|f| (s.generation, f)), None, s.viewer_hand_s),
                Kind::Calibration => (Vec::new(), s.shown.clone().map(|f| (s.generation, f)), s.setup.clone(), None),
            }
        };
        self.worker.grab(levels, shown, setup, hand_s)
    }
    fn dropped(&self) -> u64 {
        self.worker.dropped
    }
}

/// The IR camera twin's renderer.
struct SimIrCamera;

impl SimIrCamera {
    /// The twin of the rig's IR camera `index` (0: the first, `[ir_camera]` or the default).
    fn spawn(world: &World, index: usize) -> Result<SimCamera> {
        let scene = world.scene.clone();
        let rig = world.rig.clone();
        let gather = world.gather();
        let script = world.config.script.clone();
        let fps = world.config.fps;
        let noise = world.config.ir_noise;
        // The first camera keeps the session's seed; a further one draws its noise apart.
        let seed = if index == 0 { world.config.seed } else { base::seed::camera(world.config.seed, index as u64) };
        // A rig has at most 4 IR cameras (rig::MAX_IR_CAMERAS).
        const NAMES: [&str; 4] = ["sim IR camera", "sim IR camera 1", "sim IR camera 2", "sim IR camera 3"];
        let name = NAMES.get(index).copied().unwrap_or("sim IR camera (further)");
        let worker = Worker::spawn(name, move |init, requests, replies| {
            let spec = if index == 0 { rig.ir_camera.as_ref() } else { rig.extra_ir_cameras.get(index - 1) };
            let mut ir = match IrRig::for_rig_camera(&scene, &rig, spec, gather) {
                Ok(ir) => ir,
                Err(e) => return init(Err(e.to_string())),
            };
            if let Some((electrons_per_dn, read_noise_dn)) = noise
                && let Err(e) = ir.camera.set_sensor(electrons_per_dn, read_noise_dn)
            {
                return init(Err(e.to_string()));
            }
            let full = ir.leds.clone();
            match ir.radiance(None, &()) {
                Ok(bg) => ir.auto_exposure(&bg, 200.0),
                Err(e) => return init(Err(e.to_string())),
            }
            init(Ok((ir.camera.pinhole.width, ir.camera.pinhole.height)));
            // The last noise-free radiance, reused while neither the LEDs nor the hand change.
            let mut cache: Option<(IrKey, Vec<f32>)> = None;
            while let Ok(req) = requests.recv() {
                let t = req.seq as f64 / fps;
                // A drag's hand moves in steps: each step is a new frame.
                let pose = script.pose_at(t);
                let event = pose.map(|p| p.0);
                let key = (req.levels.clone(), event, pose.map_or(0, |p| p.1));
                let radiance = match cache.take() {
                    Some((k, r)) if k == key => Ok(r),
                    _ => {
                        ir.leds = full.dimmed(&req.levels);
                        let hand = event.and_then(|k| simrig::script::hand_of_at(&scene, &script.events[k], t));
                        ir.radiance(hand.as_ref(), &())
                    }
                };
                let reply = match radiance {
                    Ok(r) => {
                        let px = ir.expose(&r, base::seed::splitmix(seed, req.seq));
                        cache = Some((key, r));
                        Ok(px)
                    }
                    Err(e) => Err(e.to_string()),
                };
                if replies.send((req.seq, reply)).is_err() {
                    break;
                }
            }
        })?;
        let (w, h) = worker.size;
        Ok(SimCamera {
            worker,
            shared: world.shared.clone(),
            kind: Kind::Ir,
            describe: if index == 0 {
                format!("sim (IR camera twin of rig {}, {w} x {h}, {:?})", world.rig.name, world.config.quality)
            } else {
                format!("sim (IR camera {index} twin of rig {}, {w} x {h}, {:?})", world.rig.name, world.config.quality)
            },
        })
    }
}

/// What a view of the visible camera twin depends on: the projector's frame (its generation)
/// and the hand's pose (the script's event and drag step).
type ViewKey = (u64, Option<(usize, usize)>);

/// The visible camera twin's renderer: what a camera beside the rig sees of the target.
struct SimViewerCamera;

impl SimViewerCamera {
    fn spawn(world: &World) -> Result<SimCamera> {
        let scene = world.scene.clone();
        let flux = world.flux;
        let (vw, vh) = world.config.viewer_size;
        let seed = world.config.seed;
        let script = world.config.script.clone();
        let worker = Worker::spawn("sim camera", move |init, requests, replies| {
            let proxy = geometry::proxy_of(scene.target());
            let setup = (|| -> simrig::Result<_> {
                let projector = SimProjectorModel::for_proxy(&proxy)?;
                let viewer = Viewer::for_target(scene.target(), vw, vh)?;
                Ok((projector, viewer))
            })();
            let (projector, viewer) = match setup {
                Ok(s) => s,
                Err(e) => return init(Err(e.to_string())),
            };
            let elements: Vec<geometry::Element> =
                (0..scene.target_elements().len()).map(|k| scene.proxy_element(k)).collect();
            let view = TargetView::of(scene.target(), 256);
            let config = AppearanceConfig { flux, idealised: false };
            let see = |image: &ProjectorImage, hand: Option<&simrig::Hand>| -> optics::Result<Vec<f32>> {
                let irr = projector.irradiance(&proxy, &elements, image, &|_, _| false);
                let radiance: Vec<f32> = irr.iter().map(|e| (e / PI) as f32).collect();
                let occluder = hand.map(simrig::Hand::occluder);
                let app = target_appearance(&scene, &radiance, None, occluder.as_ref(), &config, &())?;
                let total: Vec<f32> = app.total().map(|v| v as f32).collect();
                let along = Appearance::render(&scene, &total, &view, flux.element_mm, None);
                Ok(viewer.view(scene.target(), &along))
            };
            // The exposure: white's brightest 1 % at 230 DN.
            let gain = match see(&ProjectorImage::uniform(1, 1, 1.0), None) {
                Ok(white) => {
                    let mut v: Vec<f32> = white.into_iter().filter(|v| *v > 0.0).collect();
                    v.sort_by(f32::total_cmp);
                    230.0 / v.get(v.len() * 99 / 100).copied().unwrap_or(1.0).max(1e-30) as f64
                }
                Err(e) => return init(Err(e.to_string())),
            };
            init(Ok((vw, vh)));
            // The last view, reused while neither the frame shown nor the hand's pose change.
            let mut cache: Option<(ViewKey, Vec<f32>)> = None;
            while let Ok(req) = requests.recv() {
                let generation = req.shown.as_ref().map_or(0, |s| s.0);
                let pose = req.hand_s.and_then(|t| script.pose_at(t));
                let key = (generation, pose);
                let seen = match cache.take() {
                    Some((k, s)) if k == key => Ok(s),
                    _ => {
                        let image = match &req.shown {
                            Some((_, f)) => ProjectorImage { width: f.width, height: f.height, values: f.luma() },
                            None => ProjectorImage::uniform(1, 1, 0.0),
                        };
                        let hand = match (pose, req.hand_s) {
                            (Some((k, _)), Some(t)) => simrig::script::hand_of_at(&scene, &script.events[k], t),
                            _ => None,
                        };
                        see(&image, hand.as_ref())
                    }
                };
                let reply = match seen {
                    Ok(s) => {
                        let px = expose(
                            s.iter().map(|v| f64::from(*v) * gain),
                            base::seed::splitmix(seed ^ 0x5eed, req.seq),
                        );
                        cache = Some((key, s));
                        Ok(px)
                    }
                    Err(e) => Err(e.to_string()),
                };
                if replies.send((req.seq, reply)).is_err() {
                    break;
                }
            }
        })?;
        Ok(SimCamera {
            worker,
            shared: world.shared.clone(),
            kind: Kind::Viewer,
            describe: format!("sim (visible camera twin of rig {}, {vw} x {vh})", world.rig.name),
        })
    }
}

/// The projector twin.
pub struct SimProjector {
    shared: Arc<Mutex<Shared>>,
    size: (usize, usize),
}

impl Projector for SimProjector {
    fn describe(&self) -> String {
        format!("sim (projector twin, {} x {}, lights the simulated proxy)", self.size.0, self.size.1)
    }
    fn size(&self) -> (usize, usize) {
        self.size
    }
    fn show(&mut self, frame: &RgbFrame) -> Result<Instant> {
        check_frame("sim projector", self.size, frame)?;
        let mut s = lock(&self.shared);
        s.shown = Some(frame.clone());
        s.generation += 1;
        Ok(Instant::now())
    }
}

impl Drop for SimProjector {
    fn drop(&mut self) {
        let _ = self.black();
    }
}

/// The LED twin.
pub struct SimLeds {
    shared: Arc<Mutex<Shared>>,
}

impl IrLeds for SimLeds {
    fn describe(&self) -> String {
        format!("sim (IR LED twin, {} channels)", lock(&self.shared).levels.len())
    }
    fn bars(&self) -> usize {
        lock(&self.shared).levels.len()
    }
    fn set(&mut self, bar: usize, level: u8) -> Result<()> {
        let channels = lock(&self.shared).levels.len();
        check_bar("sim IR LEDs", bar, channels)?;
        lock(&self.shared).levels[bar] = level;
        Ok(())
    }
    fn all(&mut self, level: u8) -> Result<()> {
        lock(&self.shared).levels.fill(level);
        Ok(())
    }
    fn state(&mut self) -> Result<Vec<u8>> {
        Ok(lock(&self.shared).levels.clone())
    }
}
