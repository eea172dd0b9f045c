//! Hardware-in-the-loop checks, through the traits only, so that the same checks run unchanged
//! on the simulated twins (CI) and on a real rig: each device found and what it says it is;
//! each LED bar switched off and seen in the IR camera's brightness (closed loop); the
//! projector-to-camera latency (show white, time until the visible camera sees it) and its
//! jitter; the IR camera's frame rate and dropped frames over a set time; the LED board's
//! read-back round trip.
//!
//! A bar counts as seen when switching it off (the others at full) lowers the IR frame's mean by
//! more than 10 standard errors of that mean's noise (measured on two frames at one state), and
//! by at least 0.2 DN. On the twins, frames whose scene did not change are re-exposed, not
//! re-rendered, so the camera's rate there is the noise model's, not the renderer's.

use std::time::{Duration, Instant};

use reports::{HilCamera, HilDevice, HilLeds, HilProjector, HilReport};

use crate::{Camera, Devices, Projector, Result, RgbFrame};

/// Limits of the checks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HilOptions {
    /// How long the camera's frame rate is measured.
    pub camera_time: Duration,
    /// The lowest acceptable IR frame rate (frames a second).
    pub min_fps: f64,
    /// The largest acceptable fraction of dropped frames.
    pub max_dropped_fraction: f64,
    /// Latency trials.
    pub latency_trials: usize,
    /// The largest acceptable median projector-to-camera latency (ms).
    pub max_latency_ms: f64,
    /// The largest acceptable LED read-back round trip (ms).
    pub max_round_trip_ms: f64,
}

impl Default for HilOptions {
    /// Limits any working rig meets, the simulated one included (its visible camera renders
    /// each changed frame, which takes seconds); a lab sets its own (`shadowless hil --help`).
    fn default() -> Self {
        HilOptions {
            camera_time: Duration::from_secs(2),
            min_fps: 1.0,
            max_dropped_fraction: 0.1,
            latency_trials: 3,
            max_latency_ms: 60_000.0,
            max_round_trip_ms: 50.0,
        }
    }
}

fn mean(px: &[u8]) -> f64 {
    if px.is_empty() {
        return 0.0;
    }
    px.iter().map(|&p| f64::from(p)).sum::<f64>() / px.len() as f64
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Run every check on `devices` (`backends` names them as the rig file does); `say` hears
/// progress. A device error fails its check (named in [`HilReport::failures`]), not the run.
pub fn run(devices: &mut Devices, rig: &rig::Rig, options: &HilOptions, say: &dyn Fn(&str)) -> HilReport {
    let d = &rig.devices;
    let mut failures = Vec::new();
    let found = vec![
        HilDevice { backend: d.ir_camera.to_string(), describe: devices.ir_camera.describe() },
        HilDevice { backend: d.camera.to_string(), describe: devices.camera.describe() },
        HilDevice { backend: d.projector.to_string(), describe: devices.projector.describe() },
        HilDevice { backend: d.ir_leds.to_string(), describe: devices.ir_leds.describe() },
    ];
    for f in &found {
        say(&format!("found {}", f.describe));
    }
    say("LEDs: each bar off in turn, seen by the IR camera");
    let leds = leds_check(devices, options).unwrap_or_else(|e| {
        failures.push(format!("leds: {e}"));
        HilLeds {
            bars: devices.ir_leds.bars(),
            bars_seen: 0,
            drop_dn: Vec::new(),
            threshold_dn: f64::NAN,
            round_trip_ms: f64::NAN,
            read_back_ok: false,
        }
    });
    if leds.bars_seen < leds.bars && !leds.drop_dn.is_empty() {
        failures.push(format!(
            "leds: {} of {} bars seen by the IR camera (drops {:?} DN, threshold {:.2} DN): check the wiring of the others and that the camera sees the proxy",
            leds.bars_seen,
            leds.bars,
            leds.drop_dn.iter().map(|v| (v * 100.0).round() / 100.0).collect::<Vec<_>>(),
            leds.threshold_dn
        ));
    }
    if !leds.read_back_ok && !leds.drop_dn.is_empty() {
        failures.push("leds: the levels read back differ from those set".into());
    }
    if leds.round_trip_ms.is_nan() || leds.round_trip_ms > options.max_round_trip_ms && !leds.drop_dn.is_empty() {
        failures.push(format!("leds: round trip {:.2} ms over {} ms", leds.round_trip_ms, options.max_round_trip_ms));
    }
    say("IR camera: frame rate and dropped frames");
    let camera = camera_check(&mut *devices.ir_camera, options).unwrap_or_else(|e| {
        failures.push(format!("ir camera: {e}"));
        HilCamera { fps: f64::NAN, dropped: 0, frames: 0, seconds: 0.0 }
    });
    if camera.frames > 0 {
        if camera.fps.is_nan() || camera.fps < options.min_fps {
            failures.push(format!("ir camera: {:.1} fps, under the {} fps asked for", camera.fps, options.min_fps));
        }
        let total = (camera.frames + camera.dropped) as f64;
        if camera.dropped as f64 > options.max_dropped_fraction * total {
            failures.push(format!("ir camera: dropped {} of {} frames", camera.dropped, total));
        }
    }
    say("projector to camera latency");
    let projector = latency_check(&mut *devices.projector, &mut *devices.camera, options).unwrap_or_else(|e| {
        failures.push(format!("projector/camera: {e}"));
        HilProjector { latency_ms: f64::NAN, jitter_ms: f64::NAN, trials: 0, black_white_dn: [f64::NAN; 2] }
    });
    if projector.trials > 0 && (projector.latency_ms.is_nan() || projector.latency_ms > options.max_latency_ms) {
        failures.push(format!("projector: latency {:.1} ms over {} ms", projector.latency_ms, options.max_latency_ms));
    }
    HilReport { passed: failures.is_empty(), failures, rig: rig.name.clone(), devices: found, camera, projector, leds }
}

fn leds_check(devices: &mut Devices, _options: &HilOptions) -> Result<HilLeds> {
    let (leds, cam) = (&mut devices.ir_leds, &mut devices.ir_camera);
    let bars = leds.bars();
    leds.all(255)?;
    let full = [cam.grab()?, cam.grab()?];
    let n = full[0].pixels.len().max(1) as f64;
    // Noise of a frame mean, from two frames of one scene: per-pixel sd of their difference / sqrt(2).
    let diffs: Vec<f64> =
        full[0].pixels.iter().zip(&full[1].pixels).map(|(a, b)| f64::from(*a) - f64::from(*b)).collect();
    let md = diffs.iter().sum::<f64>() / n;
    let sd_pixel = (diffs.iter().map(|d| (d - md).powi(2)).sum::<f64>() / n).sqrt() / 2f64.sqrt();
    // A drop compares one frame with the mean of the two full ones.
    let se = sd_pixel * (1.5 / n).sqrt();
    let threshold = (10.0 * se).max(0.2);
    let base = 0.5 * (mean(&full[0].pixels) + mean(&full[1].pixels));
    let mut drop_dn = Vec::new();
    let mut read_back_ok = true;
    for bar in 0..bars {
        leds.set(bar, 0)?;
        let mut want = vec![255u8; bars];
        want[bar] = 0;
        read_back_ok &= leds.state()? == want;
        drop_dn.push(base - mean(&cam.grab()?.pixels));
        leds.set(bar, 255)?;
    }
    let mut times = Vec::new();
    for _ in 0..20 {
        let t = Instant::now();
        read_back_ok &= leds.state()? == vec![255u8; bars];
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let bars_seen = drop_dn.iter().filter(|d| **d > threshold).count();
    Ok(HilLeds { bars, bars_seen, drop_dn, threshold_dn: threshold, round_trip_ms: median(&mut times), read_back_ok })
}

fn camera_check(cam: &mut dyn Camera, options: &HilOptions) -> Result<HilCamera> {
    let dropped0 = cam.dropped();
    let _ = cam.grab()?; // the first frame may come from a changed scene
    let t = Instant::now();
    let mut frames = 0u64;
    while t.elapsed() < options.camera_time {
        cam.grab()?;
        frames += 1;
    }
    let seconds = t.elapsed().as_secs_f64();
    Ok(HilCamera { fps: frames as f64 / seconds, dropped: cam.dropped() - dropped0, frames, seconds })
}

fn latency_check(projector: &mut dyn Projector, cam: &mut dyn Camera, options: &HilOptions) -> Result<HilProjector> {
    let (w, h) = projector.size();
    let white = RgbFrame::uniform(w, h, [255, 255, 255]);
    projector.black()?;
    let black_dn = (0..2).map(|_| cam.grab().map(|f| f.mean())).collect::<Result<Vec<f64>>>()?[1];
    projector.show(&white)?;
    let white_dn = (0..2).map(|_| cam.grab().map(|f| f.mean())).collect::<Result<Vec<f64>>>()?[1];
    if white_dn - black_dn < 5.0 {
        return Err(crate::DeviceError::Protocol {
            device: cam.describe(),
            reason: format!(
                "the camera does not see the projector: {black_dn:.1} DN with black, {white_dn:.1} DN with white; aim the camera at the target and open its aperture"
            ),
        });
    }
    let mid = 0.5 * (black_dn + white_dn);
    let mut lat = Vec::new();
    for _ in 0..options.latency_trials {
        projector.black()?;
        for _ in 0..30 {
            if cam.grab()?.mean() < mid {
                break;
            }
        }
        let shown = projector.show(&white)?;
        for _ in 0..30 {
            let f = cam.grab()?;
            if f.timestamp >= shown && f.mean() > mid {
                lat.push(f.timestamp.duration_since(shown).as_secs_f64() * 1e3);
                break;
            }
        }
    }
    let n = lat.len() as f64;
    let m = lat.iter().sum::<f64>() / n.max(1.0);
    let jitter = (lat.iter().map(|l| (l - m).powi(2)).sum::<f64>() / n.max(1.0)).sqrt();
    Ok(HilProjector {
        latency_ms: median(&mut lat),
        jitter_ms: jitter,
        trials: lat.len(),
        black_white_dn: [black_dn, white_dn],
    })
}
