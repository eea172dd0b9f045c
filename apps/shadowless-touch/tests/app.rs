//! `shadowless-touch` on frames whose content is known: a background, frames with a sharp dark
//! disc (a touch), and a broken frame in the middle of the stream.

#![allow(clippy::unwrap_used)]

use std::process::Command;

fn write_gray(path: &std::path::Path, w: u32, h: u32, px: &[u8], depth: png::BitDepth) {
    let file = std::fs::File::create(path).unwrap();
    let mut enc = png::Encoder::new(file, w, h);
    enc.set_color(png::ColorType::Grayscale);
    enc.set_depth(depth);
    enc.write_header().unwrap().write_image_data(px).unwrap();
}

#[test]
fn a_touch_goes_down_and_a_broken_frame_is_skipped() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (160u32, 120u32);
    let bg = vec![200u8; (w * h) as usize];
    let mut touch = bg.clone();
    for y in 0..h {
        for x in 0..w {
            if ((x as f64 - 80.0).powi(2) + (y as f64 - 60.0).powi(2)).sqrt() < 20.0 {
                touch[(y * w + x) as usize] = 100;
            }
        }
    }
    write_gray(&dir.path().join("000.png"), w, h, &bg, png::BitDepth::Eight);
    for k in 1..=3 {
        write_gray(&dir.path().join(format!("00{k}.png")), w, h, &touch, png::BitDepth::Eight);
    }
    write_gray(&dir.path().join("002b.png"), 4, 4, &[0u8; 32], png::BitDepth::Sixteen);
    let o = Command::new(env!("CARGO_BIN_EXE_shadowless-touch")).arg("--frames").arg(dir.path()).output().unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "a failed frame sets the exit status: {stdout}\n{stderr}");
    assert!(stderr.contains("002b.png") && stderr.contains("skipped"), "{stderr}");
    assert!(stdout.contains("Down id 1 at (80."), "{stdout}");
    assert!(stdout.contains("003.png: Move id 1"), "the stream went on after the broken frame: {stdout}");
    // Bad arguments are errors, not panics.
    let o = Command::new(env!("CARGO_BIN_EXE_shadowless-touch"))
        .args(["--frames", "/no/such/dir", "--tuio", "127.0.0.1:3333"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("/no/such/dir"));
}

#[test]
fn a_background_from_several_frames_and_the_debug_stages() {
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().join("frames");
    std::fs::create_dir_all(&frames).unwrap();
    let (w, h) = (160u32, 120u32);
    // Three background frames (alternating 199 / 201: their mean is 200), then a touch.
    for k in 0..3u8 {
        let bg: Vec<u8> = (0..w * h).map(|i| if (i + k as u32).is_multiple_of(2) { 199 } else { 201 }).collect();
        write_gray(&frames.join(format!("00{k}.png")), w, h, &bg, png::BitDepth::Eight);
    }
    let touch: Vec<u8> = (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f64, (i / w) as f64);
            if ((x - 80.0).powi(2) + (y - 60.0).powi(2)).sqrt() < 20.0 { 100 } else { 200 }
        })
        .collect();
    for k in 3..6 {
        write_gray(&frames.join(format!("00{k}.png")), w, h, &touch, png::BitDepth::Eight);
    }
    let debug = dir.path().join("debug");
    let o = Command::new(env!("CARGO_BIN_EXE_shadowless-touch"))
        .arg("--frames")
        .arg(&frames)
        .args(["--background-frames", "3", "--debug"])
        .arg(&debug)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}{}", String::from_utf8_lossy(&o.stderr));
    // The three background frames are not processed as frames; the touch is.
    assert!(stdout.contains("Down id 1 at (80."), "{stdout}");
    assert!(stdout.contains("3 frames, 0 failed"), "{stdout}");
    for stage in ["1-input", "4-edges", "5-threshold", "7-blobs"] {
        assert!(debug.join("003").join(format!("{stage}.png")).is_file(), "{stage}");
    }
    // More background frames than there are is an error that says so.
    let o = Command::new(env!("CARGO_BIN_EXE_shadowless-touch"))
        .arg("--frames")
        .arg(&frames)
        .args(["--background-frames", "9"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--background-frames"));
}

#[test]
fn the_cameras_noise_is_measured_from_the_background_frames() {
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().join("frames");
    std::fs::create_dir_all(&frames).unwrap();
    let (w, h) = (160u32, 120u32);
    // Six background frames of a ramp (30 to 220 DN) with the noise of a camera of 5 electrons
    // per DN and 1.5 DN of read noise (seeded Gaussian), then a touch on it (three frames: the
    // tracker debounces).
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let mut gauss = move || -> f64 { rng.sample(rand_distr::StandardNormal) };
    let level = |i: u32| 30.0 + 190.0 * (i % w) as f64 / (w - 1) as f64;
    for k in 0..6 {
        let bg: Vec<u8> = (0..w * h)
            .map(|i| {
                let l = level(i);
                (l + (l / 5.0 + 2.25).sqrt() * gauss()).round().clamp(0.0, 255.0) as u8
            })
            .collect();
        write_gray(&frames.join(format!("00{k}.png")), w, h, &bg, png::BitDepth::Eight);
    }
    let touch: Vec<u8> = (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f64, (i / w) as f64);
            let l = if ((x - 110.0).powi(2) + (y - 60.0).powi(2)).sqrt() < 20.0 { 0.5 * level(i) } else { level(i) };
            l.round() as u8
        })
        .collect();
    for k in 6..9 {
        write_gray(&frames.join(format!("00{k}.png")), w, h, &touch, png::BitDepth::Eight);
    }
    let o = Command::new(env!("CARGO_BIN_EXE_shadowless-touch"))
        .arg("--frames")
        .arg(&frames)
        .args(["--background-frames", "6", "--fit-noise"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}{}", String::from_utf8_lossy(&o.stderr));
    let electrons: f64 = stdout
        .split("camera noise from 6 background frames: ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("{stdout}"));
    assert!((electrons / 5.0 - 1.0).abs() < 0.15, "{electrons} electrons per DN, drawn with 5: {stdout}");
    // The touch, where it is (the ramp pulls the edge-weighted centroid toward the brighter
    // side, by about a pixel).
    let at: Vec<f64> = stdout
        .split("Down id 1 at (")
        .nth(1)
        .and_then(|r| r.split(')').next())
        .map(|xy| xy.split(',').filter_map(|v| v.trim().parse().ok()).collect())
        .unwrap_or_else(|| panic!("{stdout}"));
    assert!(at.len() == 2 && (at[0] - 110.0).abs() < 2.0 && (at[1] - 60.0).abs() < 2.0, "{stdout}");
    // Too few frames to fit is an error that says what to give.
    let o = Command::new(env!("CARGO_BIN_EXE_shadowless-touch"))
        .arg("--frames")
        .arg(&frames)
        .args(["--background-frames", "2", "--fit-noise"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--background-frames 4"));
}

#[test]
fn with_json_each_event_and_the_summary_is_a_typed_line() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (160u32, 120u32);
    let bg = vec![200u8; (w * h) as usize];
    // A dark disc of radius 20 px centred at (60, 50): a sharp-edged "touch".
    let touch: Vec<u8> = (0..w * h)
        .map(|i| if ((i % w) as f64 - 60.0).hypot((i / w) as f64 - 50.0) < 20.0 { 100 } else { 200 })
        .collect();
    write_gray(&dir.path().join("000.png"), w, h, &bg, png::BitDepth::Eight);
    for k in 1..=4 {
        write_gray(&dir.path().join(format!("00{k}.png")), w, h, &touch, png::BitDepth::Eight);
    }
    let o = Command::new(env!("CARGO_BIN_EXE_shadowless-touch"))
        .arg("--frames")
        .arg(dir.path())
        .arg("--json")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}{}", String::from_utf8_lossy(&o.stderr));
    let lines: Vec<reports::TouchLine> =
        stdout.lines().map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{l}: {e}"))).collect();
    let downs: Vec<&reports::TouchEvent> = lines
        .iter()
        .filter_map(|l| match l {
            reports::TouchLine::Event(e) if e.phase == reports::TouchPhase::Down => Some(e),
            _ => None,
        })
        .collect();
    assert_eq!(downs.len(), 1, "{stdout}");
    // The disc's edge is symmetric about its centre, so the edge blob's centroid is the centre.
    let [x, y] = downs[0].pixel;
    assert!((x - 60.0).abs() < 1.5 && (y - 50.0).abs() < 1.5, "{:?}", downs[0]);
    assert_eq!((downs[0].surface_mm.as_ref(), downs[0].segment.as_ref()), (None, None), "no --rig: pixels only");
    let Some(reports::TouchLine::Summary(s)) = lines.last() else { panic!("no summary last: {stdout}") };
    assert_eq!((s.frames, s.failed), (4, 0), "the first frame is the background");
}

#[test]
fn a_run_that_detects_nothing_fails_and_a_frame_of_another_size_ends_it_once() {
    let dir = tempfile::tempdir().unwrap();
    let run = |frames: &std::path::Path| {
        Command::new(env!("CARGO_BIN_EXE_shadowless-touch")).arg("--frames").arg(frames).output().unwrap()
    };
    let (w, h) = (160u32, 120u32);
    let bg = vec![200u8; (w * h) as usize];
    // One frame: it is the background, and no frame is left to detect in.
    let one = dir.path().join("one");
    std::fs::create_dir(&one).unwrap();
    write_gray(&one.join("000.png"), w, h, &bg, png::BitDepth::Eight);
    let o = run(&one);
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("no frame to detect touches in") && e.contains("--background-frames"), "{e}");
    // Frames of another size than the background: one message, not one a frame.
    let other = dir.path().join("other");
    std::fs::create_dir(&other).unwrap();
    write_gray(&other.join("000.png"), w, h, &bg, png::BitDepth::Eight);
    for k in 1..=5 {
        write_gray(&other.join(format!("00{k}.png")), 80, 60, &[200u8; 80 * 60], png::BitDepth::Eight);
    }
    let o = run(&other);
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("001.png: the frame is 80 x 60 but the background is 160 x 120"), "{e}");
    assert_eq!(e.trim().lines().count(), 1, "{e}");
    // Saturated frames are detected in, with one warning and a count at the end.
    let bright = dir.path().join("bright");
    std::fs::create_dir(&bright).unwrap();
    write_gray(&bright.join("000.png"), w, h, &bg, png::BitDepth::Eight);
    let mut clipped = bg.clone();
    clipped[..(w * h / 20) as usize].fill(255);
    for k in 1..=4 {
        write_gray(&bright.join(format!("00{k}.png")), w, h, &clipped, png::BitDepth::Eight);
    }
    let o = run(&bright);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{e}");
    assert_eq!(e.matches("saturated (255)").count(), 1, "{e}");
    assert!(e.contains("4 of 4 frames had more than 1 % of their pixels saturated"), "{e}");
    // A frame whose header claims 16000 x 16000 is refused from the header (it used to be
    // decoded: 2.7 GiB).
    let huge = dir.path().join("huge");
    std::fs::create_dir(&huge).unwrap();
    {
        let file = std::fs::File::create(huge.join("000.png")).unwrap();
        let mut enc = png::Encoder::new(file, 16_000, 16_000);
        enc.set_color(png::ColorType::Grayscale);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc.write_header().unwrap();
        writer.write_chunk(png::chunk::IDAT, &[0x78, 0x9c, 0x03, 0x00]).unwrap();
    }
    let o = run(&huge);
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("16000 x 16000, more than the 16 megapixels"), "{e}");
}
