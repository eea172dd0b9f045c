//! The simulated twins behave like the hardware, checked against independent evidence: light is
//! additive (the frame of all bars is the sum of each bar's alone), a bar off darkens the frame
//! where that bar lit, a scripted touch shows where its ground truth says, what the projector
//! shows reaches the visible camera, and a render that outlasts the timeout is an error.

#![allow(clippy::unwrap_used)]

use std::time::Duration;

use devices::sim::{Quality, SimConfig, World};
use devices::{Camera, CameraSettings, DeviceError, IrLeds, Projector, RgbFrame};

fn mean(px: &[u8]) -> f64 {
    px.iter().map(|&p| f64::from(p)).sum::<f64>() / px.len() as f64
}

fn world(rig: &str, config: SimConfig) -> World {
    World::new(&rig::Rig::builtin(rig).unwrap(), config).unwrap()
}

#[test]
fn led_bars_add_up_and_each_lights_its_own_side() {
    let w = world("paper-plane", SimConfig::default());
    let mut cam = w.ir_camera().unwrap();
    let mut leds = w.leds();
    assert_eq!(leds.state().unwrap(), vec![0; 4], "the LEDs start off, as the firmware does");
    let t = std::time::Instant::now();
    let dark = cam.grab().unwrap();
    eprintln!("first IR frame (preview) rendered in {:?}", t.elapsed());
    assert!(mean(&dark.pixels) < 2.0, "no LED on: only read noise ({})", mean(&dark.pixels));
    leds.all(255).unwrap();
    let all = mean(&cam.grab().unwrap().pixels);
    let mut each = Vec::new();
    for bar in 0..leds.bars() {
        leds.all(0).unwrap();
        leds.set(bar, 255).unwrap();
        each.push(cam.grab().unwrap().pixels);
    }
    let sum: f64 = each.iter().map(|p| mean(p)).sum();
    // Superposition: the noise means agree to a fraction of a DN; clipping at 255 can only lower `all`.
    assert!((sum - all).abs() < 0.03 * all + 0.5, "sum of bars {sum:.2} DN against all bars {all:.2} DN");
    // Half power (PWM 128) halves the signal.
    leds.all(128).unwrap();
    let half = mean(&cam.grab().unwrap().pixels);
    assert!((half / all - 128.0 / 255.0).abs() < 0.03, "half {half:.2} of all {all:.2}");
    // Bar 0 runs along the plate's -y edge, bar 1 along +y: each lights its own side of the
    // proxy more than the other does, in the camera's frame as in the plate's (read by rows
    // through the camera's pose would need the pose; compare the two frames' difference
    // instead: it changes sign across the frame).
    let (w_px, h_px) = cam.size();
    let diff: Vec<f64> = each[0].iter().zip(&each[1]).map(|(a, b)| f64::from(*a) - f64::from(*b)).collect();
    assert!(diff.iter().any(|d| *d > 5.0) && diff.iter().any(|d| *d < -5.0), "bars 0 and 1 light different parts");
    assert_eq!(diff.len(), w_px * h_px);
    assert_eq!(leds.state().unwrap(), vec![128; 4]);
    assert!(matches!(leds.set(4, 1), Err(DeviceError::InvalidValue { .. })));
}

#[test]
fn a_scripted_touch_shows_in_the_frames_while_it_lasts() {
    let script = simrig::HandScript::parse(
        "[[event]]\nstart_s = 0.1\nend_s = 0.2\nat_mm = [0, 0]\npose = \"touch\"\n",
        "test script",
    )
    .unwrap();
    let w = world("paper-plane", SimConfig { fps: 10.0, script, ..SimConfig::default() });
    let mut leds = w.leds();
    leds.all(255).unwrap();
    let mut cam = w.ir_camera().unwrap();
    let before = cam.grab().unwrap(); // t = 0
    let during = cam.grab().unwrap(); // t = 0.1
    let after = cam.grab().unwrap(); // t = 0.2
    // Two exposures of one scene differ by noise of sigma <= 7 DN (shot noise at 200 DN, 10 e-/DN,
    // in both): more than 40 DN is a 6-sigma event, about none of 390 000 pixels.
    let changed =
        |a: &[u8], b: &[u8]| a.iter().zip(b).filter(|(x, y)| (i16::from(**x) - i16::from(**y)).abs() > 40).count();
    assert!(changed(&before.pixels, &during.pixels) > 200, "the hand changes the frame");
    let (moved, stayed) = (changed(&before.pixels, &during.pixels), changed(&before.pixels, &after.pixels));
    assert!(stayed < 5, "and leaves it as it was (noise only): {stayed} pixels changed, {moved} with the hand");
    assert_eq!((before.seq, during.seq, after.seq), (0, 1, 2));
    assert!(during.timestamp > before.timestamp);
}

#[test]
fn what_the_projector_shows_reaches_the_visible_camera() {
    let w = world("paper-plane", SimConfig::default());
    let mut cam = w.viewer_camera().unwrap();
    let mut projector = w.projector();
    let (pw, ph) = projector.size();
    let black = mean(&cam.grab().unwrap().pixels);
    projector.show(&RgbFrame::uniform(pw, ph, [255, 255, 255])).unwrap();
    let white = mean(&cam.grab().unwrap().pixels);
    // Half the projector's columns white: the target receives about half the light (the
    // projector is centred on the proxy), through the gamma-less luma (128 -> 0.5^2.2 of white).
    projector.show(&RgbFrame::from_fn(pw, ph, |x, _| if x < pw / 2 { [255; 3] } else { [0; 3] })).unwrap();
    let half = mean(&cam.grab().unwrap().pixels);
    assert!(black < 1.0 && white > 20.0, "black {black:.2}, white {white:.2}");
    assert!(half > 0.2 * white && half < 0.8 * white, "half {half:.2} of white {white:.2}");
    assert!(matches!(projector.show(&RgbFrame::uniform(10, 10, [0; 3])), Err(DeviceError::InvalidValue { .. })));
}

#[test]
fn a_render_longer_than_the_timeout_is_an_error_and_its_late_frame_is_dropped() {
    let w = world("paper-plane", SimConfig { quality: Quality::Preview, ..SimConfig::default() });
    w.leds().all(255).unwrap();
    let mut cam = w.ir_camera().unwrap();
    cam.configure(&CameraSettings { timeout: Duration::from_micros(10), ..CameraSettings::default() }).unwrap();
    // The LEDs at 255 but the cache is cold: the first frame renders, far past 10 us.
    assert!(matches!(cam.grab(), Err(DeviceError::Timeout { .. })));
    cam.configure(&CameraSettings { timeout: Duration::from_secs(30), ..CameraSettings::default() }).unwrap();
    let f = cam.grab().unwrap();
    assert_eq!(f.seq, 1);
    assert_eq!(cam.dropped(), 1, "the first grab's frame came late and was dropped");
}

#[test]
fn the_led_twin_drives_every_channel_the_rig_uses_and_each_ir_camera_has_a_twin() {
    // bunny-two-cameras: four bars on channels 0 to 3 and three rings on 4 to 6, two cameras.
    let rig = rig::Rig::load_or_builtin(fixtures::path("rigs/bunny-two-cameras.toml").to_str().unwrap()).unwrap();
    let w = World::new(&rig, SimConfig::default()).unwrap();
    let mut leds = w.leds();
    assert_eq!(leds.bars(), 7);
    assert!(matches!(leds.set(7, 1), Err(DeviceError::InvalidValue { .. })));
    let mut cam = w.ir_camera().unwrap();
    let mut other = w.extra_ir_camera(0).unwrap();
    assert!(w.extra_ir_camera(1).is_err(), "the rig has one further camera");
    assert_ne!(cam.describe(), other.describe());
    leds.all(255).unwrap();
    let (all, all_other) = (mean(&cam.grab().unwrap().pixels), mean(&other.grab().unwrap().pixels));
    // The rings off: each camera sees less light (the rings light the bunny from the side).
    for ring in 4..7 {
        leds.set(ring, 0).unwrap();
    }
    let (bars, bars_other) = (mean(&cam.grab().unwrap().pixels), mean(&other.grab().unwrap().pixels));
    assert!(
        bars < 0.9 * all && bars_other < 0.9 * all_other,
        "all {all:.1} / {all_other:.1}, bars {bars:.1} / {bars_other:.1}"
    );
    // The two cameras see the proxy from different sides: their frames differ.
    assert_eq!(other.size(), cam.size());
    let (a, b) = (cam.grab().unwrap().pixels, other.grab().unwrap().pixels);
    let differ = a.iter().zip(&b).filter(|(p, q)| p.abs_diff(**q) > 20).count();
    assert!(differ > a.len() / 50, "{differ} pixels differ");
}
