//! The tracker against answers worked out by hand: which frame each event comes in, the ids,
//! and where the 1-euro filter puts a touch (a fixed cutoff's step response in closed form, and
//! the steady lag of a ramp at the speed-raised cutoff).

#![allow(clippy::unwrap_used)]

use glam::DVec2;
use touch::{ActiveTouch, TouchError, TouchEvent, TouchPhase, Tracker, TrackerConfig};

/// 100 frames a second.
const DT: f64 = 0.01;

/// The 1-euro filter's smoothing factor for `cutoff_hz` at `DT` (Casiez et al.: `1 / (1 + tau /
/// dt)`, `tau = 1 / (2 pi f)`).
fn alpha(cutoff_hz: f64) -> f64 {
    1.0 / (1.0 + 1.0 / (2.0 * std::f64::consts::PI * cutoff_hz * DT))
}

/// Feed `frames` (each frame's candidates) from frame `first` on; each frame's events.
fn run(t: &mut Tracker, first: usize, frames: &[Vec<DVec2>]) -> Vec<Vec<TouchEvent>> {
    frames.iter().enumerate().map(|(k, c)| t.update((first + k) as f64 * DT, c)).collect()
}

#[test]
fn a_touch_goes_down_after_down_frames_is_smoothed_as_it_moves_and_goes_up_after_up_frames() {
    // A fixed cutoff (beta 0): the filter is a plain exponential one, alpha per frame.
    let config = TrackerConfig { down_frames: 3, up_frames: 2, beta: 0.0, ..TrackerConfig::default() };
    let mut t = Tracker::new(config);
    // Frames 0-4 at (100, 100), frames 5-9 at (110, 100), then nothing.
    let (p0, p1) = (DVec2::new(100.0, 100.0), DVec2::new(110.0, 100.0));
    let mut frames: Vec<Vec<DVec2>> = (0..10).map(|k| vec![if k < 5 { p0 } else { p1 }]).collect();
    frames.extend(std::iter::repeat_n(vec![], 4));
    let mut events = Vec::new();
    for (k, c) in frames.iter().enumerate() {
        let e = t.update(k as f64 * DT, c);
        // What is down and seen now is what moved or went down now.
        let active: Vec<ActiveTouch> = t.active().collect();
        let now: Vec<ActiveTouch> = e
            .iter()
            .filter(|e| e.phase != TouchPhase::Up)
            .map(|e| ActiveTouch { id: e.id, position: e.position, velocity: e.velocity })
            .collect();
        assert_eq!(active, now, "frame {k}");
        events.push(e);
    }
    // Seen in frames 0, 1, 2: down in frame 2, still, with the first id.
    assert!(events[0].is_empty() && events[1].is_empty(), "{events:?}");
    assert_eq!(events[2], [TouchEvent { id: 1, phase: TouchPhase::Down, position: p0, velocity: DVec2::ZERO }]);
    for e in &events[3..5] {
        assert_eq!(e[..], [TouchEvent { id: 1, phase: TouchPhase::Move, position: p0, velocity: DVec2::ZERO }]);
    }
    // From frame 5 it steps 10 px right: n frames after the step the filter has gone
    // 10 (1 - (1 - alpha)^n) of the way, at a velocity of 10 alpha (1 - alpha)^(n - 1) / dt.
    let a = alpha(config.min_cutoff_hz);
    for n in 1..=5 {
        let e = &events[4 + n];
        assert_eq!((e.len(), e[0].id, e[0].phase), (1, 1, TouchPhase::Move), "{e:?}");
        let x = 110.0 - 10.0 * (1.0 - a).powi(n as i32);
        let v = 10.0 * a * (1.0 - a).powi(n as i32 - 1) / DT;
        assert!((e[0].position - DVec2::new(x, 100.0)).length() < 1e-9, "{n}: {e:?} vs x {x}");
        assert!((e[0].velocity - DVec2::new(v, 0.0)).length() < 1e-6, "{n}: {e:?} vs v {v}");
    }
    // Smoothed: one frame after the step it has gone 6 % of the way (alpha = 0.059).
    assert!((a - 0.0591).abs() < 1e-4, "{a}");
    // Missing in frames 10 and 11 (up_frames = 2): nothing; up in frame 12, where it was.
    assert!(events[10].is_empty() && events[11].is_empty(), "{events:?}");
    let last = events[9][0].position;
    assert_eq!(events[12], [TouchEvent { id: 1, phase: TouchPhase::Up, position: last, velocity: DVec2::ZERO }]);
    assert!(events[13].is_empty());
}

#[test]
fn a_fast_touch_lags_less_than_a_fixed_cutoff_would_let_it() {
    // A ramp of 500 px/s (5 px a frame) along x. With a steady lag e, the filter's speed
    // estimate is (e + v dt) / dt, so its cutoff is min_cutoff + beta v / alpha', and the lag
    // of the exponential step with alpha' is e = (1 - alpha') v dt / alpha'. Solved for alpha'
    // by fixed-point iteration.
    let config = TrackerConfig { max_jump_px: 40.0, ..TrackerConfig::default() };
    let v = 500.0;
    let mut a = alpha(config.min_cutoff_hz + config.beta * v);
    for _ in 0..200 {
        a = alpha(config.min_cutoff_hz + config.beta * v / a);
    }
    let lag = (1.0 - a) * v * DT / a;
    // Against a fixed cutoff's lag (beta 0), 79.6 px, the speed term cuts it to 6.4 px.
    let fixed = (1.0 - alpha(config.min_cutoff_hz)) * v * DT / alpha(config.min_cutoff_hz);
    assert!((lag - 6.41).abs() < 0.01 && (fixed - 79.58).abs() < 0.01, "{lag} {fixed}");
    let mut t = Tracker::new(config);
    let frames: Vec<Vec<DVec2>> = (0..400).map(|k| vec![DVec2::new(v * k as f64 * DT, 50.0)]).collect();
    let events = run(&mut t, 0, &frames);
    let all: Vec<&TouchEvent> = events.iter().flatten().collect();
    assert_eq!(all[0].phase, TouchPhase::Down);
    assert!(all.iter().all(|e| e.id == 1), "one id for the whole stroke");
    assert_eq!(all.len(), 399, "down in frame 1, a move in every frame after");
    let end = all.last().unwrap();
    let truth = v * 399.0 * DT;
    assert!((truth - end.position.x - lag).abs() < 1e-6, "lag {} against {lag}", truth - end.position.x);
    assert_eq!(end.position.y, 50.0);
    assert!((end.velocity.x - v).abs() < 1e-6, "{end:?}");
}

#[test]
fn two_touches_at_once_keep_distinct_ids_and_ids_are_not_reused() {
    let mut t = Tracker::new(TrackerConfig::default());
    // A moves right along y = 100 and B up along x = 300, 3 px a frame; the candidates come in
    // either order, so the pairing goes by distance, not by index.
    let a = |k: usize| DVec2::new(100.0 + 3.0 * k as f64, 100.0);
    let b = |k: usize| DVec2::new(300.0, 200.0 - 3.0 * k as f64);
    let frames: Vec<Vec<DVec2>> =
        (0..20).map(|k| if k % 2 == 0 { vec![a(k), b(k)] } else { vec![b(k), a(k)] }).collect();
    let events = run(&mut t, 0, &frames);
    assert!(events[0].is_empty());
    // Down in frame 1 (down_frames = 2), ids in the order the candidates first came.
    let downs: Vec<(u32, TouchPhase)> = events[1].iter().map(|e| (e.id, e.phase)).collect();
    assert_eq!(downs, [(1, TouchPhase::Down), (2, TouchPhase::Down)]);
    for (k, e) in events.iter().enumerate().skip(2) {
        assert_eq!(e.len(), 2, "frame {k}: {e:?}");
        for e in e {
            // Each keeps to its own line (a still coordinate is filtered to itself, exactly),
            // behind its own touch.
            match e.id {
                1 => assert!(e.position.y == 100.0 && e.position.x <= a(k).x && e.position.x > a(0).x, "{e:?}"),
                2 => assert!(e.position.x == 300.0 && e.position.y >= b(k).y && e.position.y < b(0).y, "{e:?}"),
                _ => panic!("frame {k}: a third id {e:?}"),
            }
            assert_eq!(e.phase, TouchPhase::Move);
        }
    }
    // A lifts: up after up_frames = 3 missing frames (in the 4th), while B moves on.
    let frames: Vec<Vec<DVec2>> = (20..25).map(|k| vec![b(k)]).collect();
    let events = run(&mut t, 20, &frames);
    let phases: Vec<Vec<(u32, TouchPhase)>> =
        events.iter().map(|e| e.iter().map(|e| (e.id, e.phase)).collect()).collect();
    let mv = (2, TouchPhase::Move);
    assert_eq!(phases, [vec![mv], vec![mv], vec![mv], vec![(1, TouchPhase::Up), mv], vec![mv]]);
    // A new touch where A was gets a new id, not A's.
    let frames: Vec<Vec<DVec2>> = (25..27).map(|k| vec![b(k), a(0)]).collect();
    let events = run(&mut t, 25, &frames);
    assert!(events[1].iter().any(|e| e.id == 3 && e.phase == TouchPhase::Down), "{events:?}");
}

#[test]
fn a_touch_missing_for_up_frames_keeps_its_id_and_a_brief_candidate_is_never_reported() {
    let config = TrackerConfig { down_frames: 3, ..TrackerConfig::default() };
    let mut t = Tracker::new(config);
    let p = DVec2::new(40.0, 60.0);
    // Seen in 2 frames, fewer than down_frames: never reported, and it takes no id.
    let events = run(&mut t, 0, &[vec![p], vec![p], vec![], vec![]]);
    assert!(events.iter().all(Vec::is_empty), "{events:?}");
    // Down in its third frame, with the first id.
    let events = run(&mut t, 4, &[vec![p], vec![p], vec![p]]);
    assert_eq!(events[2].iter().map(|e| (e.id, e.phase)).collect::<Vec<_>>(), [(1, TouchPhase::Down)]);
    // Missing for up_frames = 3 frames: silent and not active, then back with the same id.
    let events = run(&mut t, 7, &[vec![], vec![], vec![]]);
    assert!(events.iter().all(Vec::is_empty), "{events:?}");
    assert_eq!(t.active().count(), 0);
    let events = run(&mut t, 10, &[vec![p + DVec2::new(2.0, 0.0)]]);
    assert_eq!(events[0].iter().map(|e| (e.id, e.phase)).collect::<Vec<_>>(), [(1, TouchPhase::Move)]);
    assert_eq!(t.active().map(|a| a.id).collect::<Vec<_>>(), [1]);
    // Missing for up_frames + 1: up, and back again it is a new touch (down after 3 frames).
    let events = run(&mut t, 11, &[vec![], vec![], vec![], vec![], vec![p], vec![p], vec![p]]);
    let phases: Vec<(usize, u32, TouchPhase)> =
        events.iter().enumerate().flat_map(|(k, e)| e.iter().map(move |e| (k, e.id, e.phase))).collect();
    assert_eq!(phases, [(3, 1, TouchPhase::Up), (6, 2, TouchPhase::Down)]);
}

#[test]
fn tracker_settings_out_of_range_are_named_errors() {
    let d = TrackerConfig::default();
    assert!(d.validate().is_ok());
    assert!(Tracker::try_new(d).is_ok());
    // No debounce on the way up is a valid choice.
    assert!(TrackerConfig { up_frames: 0, ..d }.validate().is_ok());
    let nan = f64::NAN;
    let inf = f64::INFINITY;
    let cases = [
        (TrackerConfig { max_jump_px: 0.0, ..d }, "max_jump_px"),
        (TrackerConfig { max_jump_px: -5.0, ..d }, "max_jump_px"),
        (TrackerConfig { max_jump_px: nan, ..d }, "max_jump_px"),
        (TrackerConfig { max_jump_px: inf, ..d }, "max_jump_px"),
        (TrackerConfig { down_frames: 0, ..d }, "down_frames"),
        (TrackerConfig { min_cutoff_hz: 0.0, ..d }, "min_cutoff_hz"),
        (TrackerConfig { min_cutoff_hz: -1.0, ..d }, "min_cutoff_hz"),
        (TrackerConfig { min_cutoff_hz: inf, ..d }, "min_cutoff_hz"),
        (TrackerConfig { beta: -0.01, ..d }, "beta"),
        (TrackerConfig { beta: nan, ..d }, "beta"),
        (TrackerConfig { d_cutoff_hz: 0.0, ..d }, "d_cutoff_hz"),
        (TrackerConfig { d_cutoff_hz: nan, ..d }, "d_cutoff_hz"),
    ];
    for (config, key) in cases {
        let want = format!("tracker.{key}");
        let err = config.validate().unwrap_err();
        assert!(matches!(&err, TouchError::InvalidValue { field, .. } if *field == want), "{key}: {err:?}");
        assert!(matches!(Tracker::try_new(config), Err(TouchError::InvalidValue { .. })), "{key}");
    }
}
