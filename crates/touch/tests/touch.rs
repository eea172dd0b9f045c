//! The touch pipeline against frames whose answer is known by construction: sharp and blurred
//! edges, a square drawn with sub-pixel coverage, exact projective maps, and the protocol
//! decoded by an independent OSC decoder.

#![allow(clippy::unwrap_used)]

use glam::{DVec2, DVec3};
use touch::{Detector, DetectorConfig, Frame, Mapping, TouchError, TouchPhase, Tracker, TrackerConfig};

const W: usize = 200;
const H: usize = 150;

/// A frame of background 200 with a dark disc (100) of radius 25 at `c`, its edge blurred by a
/// Gaussian of `sigma` pixels (0: a sharp edge with exact area coverage), plus seeded noise.
fn disc(c: DVec2, sigma: f64, noise: f64, seed: u64) -> Vec<u8> {
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut rnd = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut out = vec![0u8; W * H];
    for y in 0..H {
        for x in 0..W {
            // Coverage of the disc in this pixel (4 x 4 supersampling for the sharp edge; the
            // error function profile for the blurred one).
            let inside = if sigma == 0.0 {
                let mut n = 0;
                for sy in 0..4 {
                    for sx in 0..4 {
                        let p = DVec2::new(x as f64 + (sx as f64 + 0.5) / 4.0, y as f64 + (sy as f64 + 0.5) / 4.0);
                        n += usize::from((p - c).length() < 25.0);
                    }
                }
                n as f64 / 16.0
            } else {
                let d = (DVec2::new(x as f64 + 0.5, y as f64 + 0.5) - c).length() - 25.0;
                0.5 * erfc(d / (sigma * std::f64::consts::SQRT_2))
            };
            let v = 200.0 - 100.0 * inside + noise * (rnd() + rnd() + rnd() - 1.5) * 2.0;
            out[y * W + x] = v.round().clamp(0.0, 255.0) as u8;
        }
    }
    out
}

fn erfc(x: f64) -> f64 {
    // Abramowitz and Stegun 7.1.26 (error below 1.5e-7).
    let t = 1.0 / (1.0 + 0.327_591_1 * x.abs());
    let y = t * (0.254_829_592 + t * (-0.284_496_736 + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    let e = y * (-x * x).exp();
    if x >= 0.0 { e } else { 2.0 - e }
}

fn detector() -> Detector {
    let bg = vec![200u8; W * H];
    Detector::new(DetectorConfig::default(), W, H, Some(Frame { width: W, height: H, pixels: &bg })).unwrap()
}

#[test]
fn a_sharp_edge_makes_a_blob_and_a_blurred_one_does_not() {
    let mut d = detector();
    let c = DVec2::new(100.3, 70.7);
    let sharp = disc(c, 0.0, 3.0, 1);
    let blobs = d.detect(Frame { width: W, height: H, pixels: &sharp }, "sharp").unwrap();
    assert_eq!(blobs.len(), 1, "{blobs:?}");
    // The edge ring's centroid is the disc's centre, to a fraction of a pixel.
    assert!((blobs[0].centroid - c).length() < 0.3, "{:?} vs {c:?}", blobs[0].centroid);
    // The same disc with its edge blurred over 10 px (a hovering finger) gives nothing.
    let blurred = disc(c, 10.0, 3.0, 2);
    assert!(d.detect(Frame { width: W, height: H, pixels: &blurred }, "blurred").unwrap().is_empty());
    // Noise alone gives nothing.
    let flat = disc(DVec2::new(-100.0, -100.0), 0.0, 3.0, 3);
    assert!(d.detect(Frame { width: W, height: H, pixels: &flat }, "flat").unwrap().is_empty());
}

#[test]
fn debug_mode_writes_every_stage() {
    let dir = tempfile::tempdir().unwrap();
    let mut d = detector();
    let f = disc(DVec2::new(90.0, 80.0), 0.0, 2.0, 4);
    let a = d.detect_debug(Frame { width: W, height: H, pixels: &f }, "f", dir.path()).unwrap();
    let b = d.detect(Frame { width: W, height: H, pixels: &f }, "f").unwrap();
    assert_eq!(a, b, "debug mode detects the same");
    for s in ["1-input", "2-normalised", "3-smoothed", "4-edges", "5-threshold", "6-morphology", "7-blobs"] {
        // Over the valid region: the frame less the 6 px border.
        let frame = touch::OwnedFrame::read_png(&dir.path().join(format!("{s}.png"))).unwrap();
        assert_eq!((frame.width, frame.height), (W - 12, H - 12), "{s}");
    }
}

#[test]
fn bad_frames_are_typed_errors_and_the_detector_goes_on() {
    let mut d = detector();
    let short = vec![0u8; 10];
    for (f, what) in [
        (Frame { width: W, height: H, pixels: &short }, "bytes"),
        (Frame { width: 0, height: H, pixels: &[] }, "empty"),
        (Frame { width: 10, height: 1, pixels: &short }, "10 x 1"),
    ] {
        match d.detect(f, "bad") {
            Err(TouchError::BadFrame { reason, .. }) => assert!(reason.contains(what), "{reason}"),
            other => panic!("{what}: {other:?}"),
        }
    }
    let ok = disc(DVec2::new(100.0, 75.0), 0.0, 1.0, 5);
    assert_eq!(d.detect(Frame { width: W, height: H, pixels: &ok }, "ok").unwrap().len(), 1);
    // A background with no pixel bright enough (a camera that sees no lit proxy) is a typed
    // error naming the setting, not a panic (it overflowed computing an empty region's width).
    let dark = vec![10u8; W * H];
    let err = Detector::new(DetectorConfig::default(), W, H, Some(Frame { width: W, height: H, pixels: &dark }))
        .err()
        .expect("a dark background is refused");
    assert!(err.to_string().contains("min_background"), "{err}");
    // A 16-bit PNG is not an IR frame.
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("deep.png");
    let file = std::fs::File::create(&p).unwrap();
    let mut enc = png::Encoder::new(file, 4, 4);
    enc.set_color(png::ColorType::Grayscale);
    enc.set_depth(png::BitDepth::Sixteen);
    enc.write_header().unwrap().write_image_data(&[0u8; 32]).unwrap();
    assert!(matches!(touch::OwnedFrame::read_png(&p), Err(TouchError::BadFrame { .. })));
    // Unknown keys are TOML errors from their file, with the parser's error kept as the
    // source (its message names the key); a value out of range is an invalid value, named.
    for (text, key) in [("blur_sigma_px = -1.0", "blur_sigma_px"), ("edge_treshold = 4", "edge_treshold")] {
        let err = DetectorConfig::from_toml(text, "det.toml").unwrap_err();
        assert!(
            matches!(&err, TouchError::Toml { origin, source, .. } if origin == "det.toml" && source.message().contains(key)),
            "{err:?}"
        );
        assert!(std::error::Error::source(&err).is_some(), "{err:?}");
    }
    let err = DetectorConfig::from_toml("edge_threshold = -4.0", "det.toml").unwrap_err();
    assert!(matches!(&err, TouchError::InvalidValue { field, .. } if field == "detector.edge_threshold"), "{err:?}");
    // A file that is not there is an IO error with its cause.
    let missing = DetectorConfig::load(&dir.path().join("none.toml")).unwrap_err();
    assert!(
        matches!(&missing, TouchError::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound),
        "{missing:?}"
    );
    // A file that is no PNG: the decoder's error, kept.
    let junk = dir.path().join("junk.png");
    std::fs::write(&junk, b"not a png").unwrap();
    let err = touch::OwnedFrame::read_png(&junk).unwrap_err();
    assert!(matches!(&err, TouchError::Png { path, .. } if *path == junk), "{err:?}");
    assert!(std::error::Error::source(&err).is_some_and(|s| s.is::<png::DecodingError>()), "{err:?}");
}

#[test]
fn a_homography_from_four_points_reproduces_the_projective_map() {
    // A known projective map, pixels -> mm.
    let h = |p: DVec2| {
        let w = 0.0004 * p.x - 0.0002 * p.y + 1.0;
        DVec2::new((0.5 * p.x + 0.05 * p.y - 40.0) / w, (-0.03 * p.x + 0.45 * p.y + 12.0) / w)
    };
    let px = [DVec2::new(50.0, 40.0), DVec2::new(600.0, 60.0), DVec2::new(620.0, 500.0), DVec2::new(70.0, 480.0)];
    let pairs: Vec<(DVec2, DVec2)> = px.iter().map(|p| (*p, h(*p))).collect();
    let m = Mapping::homography(&pairs).unwrap();
    for p in [DVec2::new(300.0, 300.0), DVec2::new(100.0, 450.0), DVec2::new(550.5, 77.25)] {
        let got = m.map(p).unwrap().position;
        assert!((DVec2::new(got.x, got.y) - h(p)).length() < 1e-3, "{got:?} vs {:?}", h(p));
    }
    // Three on a line and a repeated point: no homography.
    let bad = [
        (DVec2::new(0.0, 0.0), DVec2::ZERO),
        (DVec2::new(1.0, 1.0), DVec2::ONE),
        (DVec2::new(2.0, 2.0), DVec2::splat(2.0)),
        (DVec2::new(2.0, 2.0), DVec2::splat(2.0)),
    ];
    assert!(matches!(Mapping::homography(&bad), Err(TouchError::Mapping { .. })));
    assert!(matches!(Mapping::homography(&pairs[..3]), Err(TouchError::Mapping { .. })));
}

#[test]
fn a_lookup_map_interpolates_and_a_segment_map_must_fit_its_mesh() {
    let (w, h) = (4, 3);
    let points = (0..w * h)
        .map(|i| {
            let p = DVec3::new((i % w) as f64 * 10.0, (i / w) as f64 * 10.0, 5.0);
            Some(touch::SurfacePoint { position: p, face: Some((i % 2) as u32) })
        })
        .collect();
    let m = Mapping::lookup(w, h, points).unwrap();
    let s = m.map(DVec2::new(1.0, 1.5)).unwrap();
    assert!((s.position - DVec3::new(5.0, 10.0, 5.0)).length() < 1e-9, "{s:?}");
    assert!(matches!(Mapping::lookup(w, h, vec![None; 3]), Err(TouchError::Mapping { .. })));
}

#[test]
fn the_tracker_keeps_ids_debounces_and_smooths() {
    let mut t = Tracker::new(TrackerConfig::default());
    let mut downs = Vec::new();
    let mut ups = Vec::new();
    // One finger moving right 5 px a frame at 100 fps, with a one-frame blip elsewhere.
    for k in 0..10 {
        let mut c = vec![DVec2::new(100.0 + 5.0 * k as f64, 200.0)];
        if k == 4 {
            c.push(DVec2::new(500.0, 50.0));
        }
        for e in t.update(k as f64 * 0.01, &c) {
            match e.phase {
                TouchPhase::Down => downs.push(e.id),
                TouchPhase::Up => ups.push(e.id),
                TouchPhase::Move => assert_eq!(Some(&e.id), downs.first(), "one id for the whole stroke"),
            }
        }
    }
    assert_eq!(downs.len(), 1, "the blip never goes down: {downs:?}");
    for k in 10..16 {
        ups.extend(t.update(k as f64 * 0.01, &[]).into_iter().filter(|e| e.phase == TouchPhase::Up).map(|e| e.id));
    }
    assert_eq!(ups, downs, "lifted after the debounce");
    // The 1-euro filter: a still finger with 1 px jitter comes out steadier.
    let mut f = touch::OneEuro::new(1.0, 0.01, 1.0);
    let (mut var_in, mut var_out) = (0.0, 0.0);
    for k in 0..400 {
        let j = if k % 2 == 0 { 1.0 } else { -1.0 };
        let y = f.filter(k as f64 / 500.0, DVec2::new(50.0 + j, 50.0));
        if k > 50 {
            var_in += 1.0;
            var_out += (y.x - 50.0).powi(2);
        }
    }
    assert!(var_out < 0.1 * var_in, "{var_out} vs {var_in}");
}

#[test]
fn tuio_bundles_decode_as_tuio_and_reach_a_udp_listener() {
    let touches = [
        touch::TuioTouch {
            id: 7,
            position: DVec2::new(0.25, 0.5),
            velocity: DVec2::ZERO,
            surface_mm: Some(DVec3::new(1.0, 2.0, -300.0)),
            segment: Some("ears"),
        },
        touch::TuioTouch {
            id: 9,
            position: DVec2::new(0.75, 0.1),
            velocity: DVec2::new(0.1, 0.0),
            surface_mm: None,
            segment: None,
        },
    ];
    let bytes = rosc::encoder::encode(&touch::tuio_bundle(42, &touches)).unwrap();
    let listener = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    listener.set_read_timeout(Some(std::time::Duration::from_secs(5))).unwrap();
    let mut sender = touch::TuioSender::new(&listener.local_addr().unwrap().to_string()).unwrap();
    sender.send(&touches).unwrap();
    let mut buf = [0u8; 4096];
    let n = listener.recv(&mut buf).unwrap();
    assert_eq!(n, bytes.len());
    let (_, packet) = rosc::decoder::decode_udp(&buf[..n]).unwrap();
    let rosc::OscPacket::Bundle(b) = packet else { panic!("not a bundle") };
    let msgs: Vec<rosc::OscMessage> = b
        .content
        .into_iter()
        .map(|p| match p {
            rosc::OscPacket::Message(m) => m,
            rosc::OscPacket::Bundle(_) => panic!("nested"),
        })
        .collect();
    let cmd = |m: &rosc::OscMessage| m.args.first().and_then(|a| a.clone().string()).unwrap_or_default();
    assert!(msgs.iter().all(|m| m.addr == "/tuio/2Dcur" || m.addr == "/shadowless/touch"));
    let alive = msgs.iter().find(|m| cmd(m) == "alive").unwrap();
    assert_eq!(alive.args[1..], [rosc::OscType::Int(7), rosc::OscType::Int(9)]);
    let sets: Vec<_> = msgs.iter().filter(|m| cmd(m) == "set").collect();
    assert_eq!(sets.len(), 2);
    assert_eq!(sets[0].args[2], rosc::OscType::Float(0.25));
    let extra: Vec<_> = msgs.iter().filter(|m| m.addr == "/shadowless/touch").collect();
    assert_eq!(extra[0].args[4], rosc::OscType::String("ears".into()));
    assert_eq!(cmd(msgs.last().unwrap()), "fseq", "fseq closes the bundle");
    // An address that cannot be reached is a clear error, not a panic.
    assert!(matches!(touch::TuioSender::new("no-such-host.invalid:3333"), Err(TouchError::Tuio { .. })));
    assert!(matches!(touch::TuioSender::new("127.0.0.1"), Err(TouchError::Tuio { .. })));
}

#[test]
fn run_labelling_finds_the_components_opencv_finds() {
    // Random blobs and speckles, 8-connected, against OpenCV's connectedComponentsWithStats.
    let (w, h) = (97, 61);
    let mut s = 12345u64;
    for density in [2u64, 10, 35, 60] {
        let mut bin = vec![0u8; w * h];
        for v in bin.iter_mut() {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            if (s >> 33) % 100 < density {
                *v = 255;
            }
        }
        let ours = touch::run_components(&bin, w, h);
        let theirs = touch::opencv_components(&bin, w, h).unwrap();
        assert_eq!(ours, theirs, "density {density} %");
        assert!(!ours.is_empty());
    }
}

/// A sharp straight step across the frame (the shadow edge of a hand parallel to an LED
/// array), darker beyond the line `x + y = 170`, with seeded noise.
fn straight_step(noise_seed: u64) -> Vec<u8> {
    let with_disc = disc(DVec2::new(-100.0, -100.0), 0.0, 3.0, noise_seed);
    with_disc
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            let (x, y) = ((i % W) as f64 + 0.5, (i / W) as f64 + 0.5);
            if x + y > 170.0 { v - 80 } else { v }
        })
        .collect()
}

#[test]
fn a_long_straight_edge_is_no_touch_and_elongation_matches_the_pixels_covariance() {
    let frame = straight_step(5);
    // Without the elongation limit the edge is one blob.
    let bg = vec![200u8; W * H];
    let open = DetectorConfig { max_elongation: f64::INFINITY, ..DetectorConfig::default() };
    let mut d = Detector::new(open, W, H, Some(Frame { width: W, height: H, pixels: &bg })).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let blobs = d.detect_debug(Frame { width: W, height: H, pixels: &frame }, "step", dir.path()).unwrap();
    assert_eq!(blobs.len(), 1, "{blobs:?}");
    // Its elongation from the kept pixels, by brute force over the debug image.
    // (The stages cover the valid region, the frame less its border.)
    let img = touch::OwnedFrame::read_png(&dir.path().join("7-blobs.png")).unwrap();
    let pts: Vec<DVec2> = img
        .pixels
        .iter()
        .enumerate()
        .filter(|(_, v)| **v == 255)
        .map(|(i, _)| DVec2::new((i % img.width) as f64 + 0.5, (i / img.width) as f64 + 0.5))
        .collect();
    let n = pts.len() as f64;
    let m = pts.iter().copied().sum::<DVec2>() / n;
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for p in &pts {
        let q = *p - m;
        sxx += q.x * q.x / n;
        syy += q.y * q.y / n;
        sxy += q.x * q.y / n;
    }
    // Each pixel is a unit square.
    let (sxx, syy) = (sxx + 1.0 / 12.0, syy + 1.0 / 12.0);
    let (tr, det) = (sxx + syy, sxx * syy - sxy * sxy);
    let l1 = 0.5 * tr + (0.25 * tr * tr - det).sqrt();
    let l2 = 0.5 * tr - (0.25 * tr * tr - det).sqrt();
    let brute = (l1 / l2).sqrt();
    assert!(((blobs[0].elongation as f64) - brute).abs() < 1e-3 * brute, "{} vs {brute}", blobs[0].elongation);
    // A diagonal stroke: its bounding box is nearly square, its elongation is large.
    assert!(brute > 15.0, "{brute}");
    let [_, _, bw, bh] = blobs[0].bbox;
    assert!((bw.max(bh) as f64 / bw.min(bh) as f64) < 2.0);
    // With the default limit it is rejected, while a fingertip's ring (1) is kept.
    let mut d = detector();
    assert!(d.detect(Frame { width: W, height: H, pixels: &frame }, "step").unwrap().is_empty());
    let ring = disc(DVec2::new(100.0, 70.0), 0.0, 3.0, 6);
    let kept = d.detect(Frame { width: W, height: H, pixels: &ring }, "ring").unwrap();
    assert_eq!(kept.len(), 1);
    assert!(kept[0].elongation < 1.3, "{}", kept[0].elongation);
}

#[test]
fn footprints_follow_the_mapping_and_scale_the_threshold_per_millimetre() {
    // A homography of 0.5 mm a pixel: every footprint is 0.5.
    let h = Mapping::Homography([0.5, 0.0, 3.0, 0.0, 0.5, -2.0, 0.0, 0.0, 1.0]);
    let f = h.footprint_mm(W, H);
    assert!(f.iter().all(|v| (*v - 0.5).abs() < 1e-6));
    // A lookup map with a depth step between columns 99 and 100: large there, 1 elsewhere.
    let points = (0..W * H)
        .map(|i| {
            let (x, y) = ((i % W) as f64, (i / W) as f64);
            Some(touch::SurfacePoint { position: DVec3::new(x, y, if x < 100.0 { 0.0 } else { 60.0 }), face: None })
        })
        .collect();
    let f = Mapping::lookup(W, H, points).unwrap().footprint_mm(W, H);
    assert!((f[50 * W + 40] - 1.0).abs() < 1e-6);
    assert!(f[50 * W + 99] > 20.0 && f[50 * W + 100] > 20.0, "{} {}", f[50 * W + 99], f[50 * W + 100]);
    // The disc's sharp edge is a touch where pixels span the median footprint, and not where
    // they span six times it (a grazing view: the same edge is six times less steep per mm).
    let c = DVec2::new(100.0, 70.0);
    let frame = disc(c, 0.0, 3.0, 7);
    let mut even = detector();
    even.scale_to_surface(&vec![1.0; W * H]).unwrap();
    assert_eq!(even.detect(Frame { width: W, height: H, pixels: &frame }, "even").unwrap().len(), 1);
    let grazing: Vec<f32> = (0..W * H)
        .map(|i| {
            let p = DVec2::new((i % W) as f64 + 0.5, (i / W) as f64 + 0.5);
            if (p - c).length() < 40.0 { 6.0 } else { 1.0 }
        })
        .collect();
    let mut d = detector();
    d.scale_to_surface(&grazing).unwrap();
    assert!(d.detect(Frame { width: W, height: H, pixels: &frame }, "grazing").unwrap().is_empty());
    // A footprint of the wrong size is an error.
    assert!(matches!(d.scale_to_surface(&[1.0; 3]), Err(TouchError::BadFrame { .. })));
}

#[test]
fn a_video_file_is_read_frame_by_frame_in_gray() {
    use opencv::core::{Mat, Scalar, Size};
    use opencv::prelude::*;
    use opencv::videoio;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("frames.avi");
    let (w, h) = (64usize, 48usize);
    // OpenCV's own MJPEG writer, there in every build.
    let fourcc = videoio::VideoWriter::fourcc('M', 'J', 'P', 'G').unwrap();
    let mut writer = videoio::VideoWriter::new_with_backend(
        &path.to_string_lossy(),
        videoio::CAP_OPENCV_MJPEG,
        fourcc,
        30.0,
        Size::new(w as i32, h as i32),
        true,
    )
    .unwrap();
    assert!(writer.is_opened().unwrap());
    // Three frames: a horizontal ramp, brighter each frame, written as colour.
    let truth: Vec<Vec<u8>> = (0..3).map(|k| (0..w * h).map(|i| (40 + 2 * (i % w) + 30 * k) as u8).collect()).collect();
    for t in &truth {
        let mut bgr =
            Mat::new_rows_cols_with_default(h as i32, w as i32, opencv::core::CV_8UC3, Scalar::all(0.0)).unwrap();
        for (px, v) in bgr.data_bytes_mut().unwrap().chunks_mut(3).zip(t) {
            px.fill(*v);
        }
        writer.write(&bgr).unwrap();
    }
    writer.release().unwrap();
    let frames: Vec<_> = touch::FrameSource::open(&path).unwrap().collect::<Result<_, _>>().unwrap();
    assert_eq!(frames.len(), 3);
    for (f, t) in frames.iter().zip(&truth) {
        assert_eq!((f.width, f.height), (w, h));
        // JPEG is lossy: within a few DN on average.
        let err = f.pixels.iter().zip(t).map(|(a, b)| (*a as f64 - *b as f64).abs()).sum::<f64>() / t.len() as f64;
        assert!(err < 3.0, "{}: mean error {err}", f.name);
    }
    // Not a video: a typed error, not a panic.
    let junk = dir.path().join("junk.avi");
    std::fs::write(&junk, b"not a video").unwrap();
    match touch::FrameSource::open(&junk) {
        Err(_) => {}
        Ok(mut s) => assert!(s.next().is_none_or(|r| r.is_err())),
    }
}

#[test]
fn a_calibration_grid_maps_its_points_exactly_and_blends_between_them() {
    // A tilted plane seen by an affine camera: pixel (u, v) -> (0.4 u + 10, 0.3 v - 5, 0.2 u).
    let surface = |p: DVec2| DVec3::new(0.4 * p.x + 10.0, 0.3 * p.y - 5.0, 0.2 * p.x);
    let grid: Vec<(DVec2, DVec3)> = (0..5)
        .flat_map(|j| (0..5).map(move |i| DVec2::new(20.0 + 40.0 * i as f64, 15.0 + 30.0 * j as f64)))
        .map(|p| (p, surface(p)))
        .collect();
    let m = Mapping::from_calibration(W, H, &grid, 30.0).unwrap();
    // At a grid point's pixel centre: exact.
    let at = m.map(DVec2::new(60.5, 45.5)).unwrap().position;
    assert!((at - surface(DVec2::new(60.0, 45.0))).length() < 0.05 * 0.4, "{at:?}");
    // Between grid points: an inverse-distance blend, within the grid step's variation.
    let p = DVec2::new(80.5, 60.5);
    let e = (m.map(p).unwrap().position - surface(DVec2::new(80.0, 60.0))).length();
    assert!(e < 0.5 * 40.0 * 0.45, "{e}");
    // Beyond the reach of every grid point: unmapped (25 px from the nearest, reach 10).
    let near_only = Mapping::from_calibration(W, H, &grid, 10.0).unwrap();
    assert!(near_only.map(DVec2::new(40.5, 30.5)).is_none());
    assert!(near_only.map(DVec2::new(20.5, 15.5)).is_some());
    // Too few points: an error.
    assert!(Mapping::from_calibration(W, H, &grid[..3], 30.0).is_err());
}

#[test]
fn the_backgrounds_own_edges_need_more_than_the_threshold() {
    // The background has a sharp edge of its own: a darker round part of the proxy (100 DN,
    // one part in front of another) on the brighter rest (200 DN).
    let c = DVec2::new(70.3, 60.7);
    let bg = disc(c, 0.0, 0.0, 1);
    let noise = disc(DVec2::new(-100.0, -100.0), 0.0, 3.0, 7);
    // The hand's light brightens the darker part by 30 %: that edge's contrast changes, and
    // nothing touches it.
    let lit: Vec<u8> = bg
        .iter()
        .zip(&noise)
        .map(|(&b, &n)| (b as f64 + 0.3 * (200.0 - b as f64) + n as f64 - 200.0).round().clamp(0.0, 255.0) as u8)
        .collect();
    let with = |factor: f64| {
        let config = DetectorConfig { background_edge_factor: factor, ..DetectorConfig::default() };
        Detector::new(config, W, H, Some(Frame { width: W, height: H, pixels: &bg })).unwrap()
    };
    // Held to the plain threshold, the changed edge is a round blob: a false touch.
    let plain = with(0.0).detect(Frame { width: W, height: H, pixels: &lit }, "lit").unwrap();
    assert!(plain.iter().any(|b| (b.centroid - c).length() < 3.0), "{plain:?}");
    // With the background's edges counted (the default), it is not.
    let mut d = with(DetectorConfig::default().background_edge_factor);
    assert!(d.detect(Frame { width: W, height: H, pixels: &lit }, "lit").unwrap().is_empty());
    // A fingertip's sharp edge on the smooth part is still found, where it is.
    let c2 = DVec2::new(150.6, 90.2);
    let finger = disc(c2, 0.0, 0.0, 1);
    let touched: Vec<u8> = lit.iter().zip(&finger).map(|(&v, &f)| v.saturating_sub(200 - f)).collect();
    let blobs = d.detect(Frame { width: W, height: H, pixels: &touched }, "touched").unwrap();
    assert_eq!(blobs.len(), 1, "{blobs:?}");
    assert!((blobs[0].centroid - c2).length() < 0.5, "{:?} vs {c2:?}", blobs[0].centroid);
}

#[test]
fn a_background_averaged_over_frames_has_less_noise_and_bad_sets_are_errors() {
    // 16 noisy frames of a flat 200 DN background (noise sigma 4 DN): their mean is within
    // about 1 DN of it (4 / sqrt(16)), a single frame is not.
    let frames: Vec<Vec<u8>> = (0..16u64).map(|s| disc(DVec2::new(-100.0, -100.0), 0.0, 4.0, s + 20)).collect();
    let views: Vec<Frame<'_>> = frames.iter().map(|p| Frame { width: W, height: H, pixels: p }).collect();
    let mean = touch::OwnedFrame::mean("background", &views).unwrap();
    let sd = |p: &[u8]| {
        let m = p.iter().map(|&v| v as f64).sum::<f64>() / p.len() as f64;
        (p.iter().map(|&v| (v as f64 - m).powi(2)).sum::<f64>() / p.len() as f64).sqrt()
    };
    let (one, avg) = (sd(&frames[0]), sd(&mean.pixels));
    assert!(one > 3.0 && avg < 0.45 * one, "one frame {one:.2} DN, mean of 16 {avg:.2} DN");
    assert!(matches!(touch::OwnedFrame::mean("empty", &[]), Err(TouchError::BadFrame { .. })));
    let small = vec![0u8; 4];
    let mixed = [views[0], Frame { width: 2, height: 2, pixels: &small }];
    assert!(matches!(touch::OwnedFrame::mean("mixed", &mixed), Err(TouchError::BadFrame { .. })));
}

/// Seeded standard normal samples.
fn normal_source(seed: u64) -> impl FnMut() -> f64 {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    move || rng.sample(rand_distr::StandardNormal)
}

#[test]
fn the_noise_model_holds_the_false_alarm_rate_in_dim_parts() {
    // A background of three bands, 60, 128 and 200 DN, and frames of it with the noise the
    // model describes (shot noise of 10 electrons per DN and 1 DN of read noise, Gaussian):
    // nothing but noise. The threshold is set low, so that noise alone crosses it often.
    let levels = [60.0, 128.0, 200.0];
    let band = |x: usize| (x * 3 / W).min(2);
    let bg: Vec<u8> = (0..W * H).map(|i| levels[band(i % W)] as u8).collect();
    let mut gauss = normal_source(41);
    let frames: Vec<Vec<u8>> = (0..4)
        .map(|_| {
            bg.iter()
                .map(|&b| {
                    let sd = (b as f64 / 10.0 + 1.0).sqrt();
                    (b as f64 + sd * gauss()).round().clamp(0.0, 255.0) as u8
                })
                .collect()
        })
        .collect();
    // Per band, away from the bands' borders and the frame's: the fraction of pixels over the
    // threshold (stage 5) and the mean edge magnitude (stage 4), over the frames.
    let bands = |config: DetectorConfig| -> ([f64; 3], [f64; 3]) {
        let mut d = Detector::new(config, W, H, Some(Frame { width: W, height: H, pixels: &bg })).unwrap();
        let (mut over, mut sum, mut all) = ([0usize; 3], [0f64; 3], [0usize; 3]);
        for f in &frames {
            let dir = tempfile::tempdir().unwrap();
            d.detect_debug(Frame { width: W, height: H, pixels: f }, "noise", dir.path()).unwrap();
            let bin = touch::OwnedFrame::read_png(&dir.path().join("5-threshold.png")).unwrap();
            let mag = touch::OwnedFrame::read_png(&dir.path().join("4-edges.png")).unwrap();
            let touch::Region { x: x0, y: y0, .. } = d.region();
            for y in 10..H - 10 {
                for x in 10..W - 10 {
                    let b = band(x);
                    if band(x - 8) != b || band(x + 8) != b {
                        continue;
                    }
                    let k = (y - y0) * bin.width + x - x0;
                    all[b] += 1;
                    over[b] += usize::from(bin.pixels[k] != 0);
                    sum[b] += mag.pixels[k] as f64;
                }
            }
        }
        (std::array::from_fn(|b| over[b] as f64 / all[b] as f64), std::array::from_fn(|b| sum[b] / all[b] as f64))
    };
    let low = DetectorConfig { edge_threshold: 1.8, background_edge_factor: 0.0, ..DetectorConfig::default() };
    // Without the model, the flat field amplifies the dim band's noise by the model's
    // 1.52 (sqrt(60 / 10 + 1) * 128 / 60 over sqrt(128 / 10 + 1)), and it crosses the
    // threshold several times as often as at flat_level.
    let ([dim, mid, bright], [m_dim, m_mid, _]) = bands(DetectorConfig { noise_electrons_per_dn: 0.0, ..low });
    assert!(mid > 0.01 && dim > 5.0 * mid && bright < mid, "without the model: {dim:.4} {mid:.4} {bright:.4}");
    // (Magnitudes are whole quarter DN, truncated: half a step off each mean, 5 % here.)
    assert!((m_dim / m_mid / 1.52 - 1.0).abs() < 0.08, "edge noise {m_dim:.2} against {m_mid:.2}");
    // With it, the dim band's edges are as noisy as at flat_level, and it crosses the
    // threshold about as often (the rate is a far tail, so within 60 %); the bright band keeps
    // the plain threshold (its noise is lower).
    let ([dim, mid2, bright], [m_dim, m_mid2, m_bright]) = bands(low);
    assert!((mid2 - mid).abs() < 1e-12 && (m_mid2 - m_mid).abs() < 1e-12, "flat_level keeps its gain");
    assert!((m_dim / m_mid - 1.0).abs() < 0.06, "edge noise {m_dim:.2} against {m_mid:.2}");
    assert!(dim < 1.6 * mid && dim > mid / 1.6, "with the model: {dim:.4} against {mid:.4}");
    assert!(bright < mid && m_bright < m_mid, "{bright:.4} {mid:.4}");
}

#[test]
fn a_long_soft_edge_that_crosses_the_threshold_only_in_a_piece_is_traced_and_rejected() {
    // A straight shadow border across the frame (blurred by 1 px), its contrast 22 DN
    // everywhere but where it rises smoothly to 40 DN, over about 12 px: only that piece
    // crosses the threshold, and it is a short stroke. The rest of the border reaches half
    // the threshold.
    let bg = vec![200u8; W * H];
    let mut gauss = normal_source(3);
    let mut border = |contrast: &dyn Fn(f64) -> f64| -> Vec<u8> {
        (0..W * H)
            .map(|i| {
                let (x, y) = ((i % W) as f64 + 0.5, (i / W) as f64 + 0.5);
                let inside = 0.5 * erfc((y - 75.0) / std::f64::consts::SQRT_2);
                (200.0 - contrast(x) * inside + 1.5 * gauss()).round().clamp(0.0, 255.0) as u8
            })
            .collect()
    };
    let stroke = border(&|x| 22.0 + 18.0 * (-((x - 100.0) / 6.0).powi(2)).exp());
    let frame = Frame { width: W, height: H, pixels: &stroke };
    let with = |trace_fraction: f64| {
        let config = DetectorConfig { trace_fraction, ..DetectorConfig::default() };
        Detector::new(config, W, H, Some(Frame { width: W, height: H, pixels: &bg })).unwrap()
    };
    // Held to its own pixels, the piece passes the shape test: a false touch.
    let untraced = with(0.0).detect(frame, "stroke").unwrap();
    assert_eq!(untraced.len(), 1, "{untraced:?}");
    assert!((untraced[0].centroid - DVec2::new(100.0, 75.0)).length() < 3.0, "{untraced:?}");
    assert!(untraced[0].elongation < 7.0, "{untraced:?}");
    // Traced at half the threshold (the default), it is the 80 px stroke it is.
    let traced = with(DetectorConfig::default().trace_fraction).detect(frame, "stroke").unwrap();
    assert!(traced.is_empty(), "{traced:?}");
    // The same contrast on a fingertip's round edge is kept, its traced shape still round.
    let ring = disc(DVec2::new(100.0, 70.0), 1.0, 1.5, 9);
    let ring: Vec<u8> = ring.iter().map(|&v| (200.0 - (200.0 - v as f64) * 0.4).round() as u8).collect();
    let kept = with(DetectorConfig::default().trace_fraction)
        .detect(Frame { width: W, height: H, pixels: &ring }, "ring")
        .unwrap();
    assert_eq!(kept.len(), 1, "{kept:?}");
    assert!(kept[0].traced_elongation < 2.0, "{kept:?}");
}

#[test]
fn the_photon_transfer_fit_finds_the_cameras_noise_and_bad_stacks_are_errors() {
    // Frames of a still scene (a ramp from 20 to 230 DN across the frame), with shot and read
    // noise drawn for two cameras.
    let scene: Vec<f64> = (0..W * H).map(|i| 20.0 + 210.0 * (i % W) as f64 / (W - 1) as f64).collect();
    // A brighter one, a fifth of it saturated: the pixels that never clip near 255 are the
    // quieter ones, and must not pull the fit.
    let bright: Vec<f64> = (0..W * H).map(|i| 60.0 + 250.0 * (i % W) as f64 / (W - 1) as f64).collect();
    let stack_of = |scene: &[f64], electrons: f64, read: f64, seed: u64| -> Vec<Vec<u8>> {
        let mut gauss = normal_source(seed);
        (0..8)
            .map(|_| {
                scene
                    .iter()
                    .map(|&l| (l + (l / electrons + read * read).sqrt() * gauss()).round().clamp(0.0, 255.0) as u8)
                    .collect()
            })
            .collect()
    };
    let stack = |electrons: f64, read: f64, seed: u64| stack_of(&scene, electrons, read, seed);
    for (electrons, read, saturated) in [(10.0, 1.0, false), (4.0, 2.5, false), (4.0, 2.5, true)] {
        let frames = if saturated { stack_of(&bright, electrons, read, 17) } else { stack(electrons, read, 17) };
        let views: Vec<Frame<'_>> = frames.iter().map(|p| Frame { width: W, height: H, pixels: p }).collect();
        let m = touch::NoiseModel::fit("stack", &views).unwrap();
        // Rounding to whole DN adds 1/12 DN^2 to the read noise's variance.
        let read_q = (read * read + 1.0 / 12.0_f64).sqrt();
        assert!((m.electrons_per_dn / electrons - 1.0).abs() < 0.08, "{m:?} for {electrons} e-/DN");
        assert!((m.read_dn - read_q).abs() < 0.35, "{m:?} for {read_q:.2} DN read noise");
        assert!(m.levels >= 18, "{m:?}");
        let config = m.apply(DetectorConfig::default());
        assert_eq!((config.noise_electrons_per_dn, config.noise_read_dn), (m.electrons_per_dn, m.read_dn));
    }
    let frames = stack(10.0, 1.0, 18);
    let views: Vec<Frame<'_>> = frames.iter().map(|p| Frame { width: W, height: H, pixels: p }).collect();
    // Too few frames, one brightness only, no noise at all, mixed sizes: typed errors.
    assert!(matches!(touch::NoiseModel::fit("few", &views[..3]), Err(TouchError::BadFrame { .. })));
    let flat = vec![vec![120u8; W * H]; 6];
    let flat_views: Vec<Frame<'_>> = flat.iter().map(|p| Frame { width: W, height: H, pixels: p }).collect();
    assert!(matches!(touch::NoiseModel::fit("flat", &flat_views), Err(TouchError::BadFrame { .. })));
    let still = vec![scene.iter().map(|&l| l.round() as u8).collect::<Vec<u8>>(); 6];
    let still_views: Vec<Frame<'_>> = still.iter().map(|p| Frame { width: W, height: H, pixels: p }).collect();
    assert!(matches!(touch::NoiseModel::fit("still", &still_views), Err(TouchError::BadFrame { .. })));
    let small = vec![0u8; 4];
    let mut mixed = views[..4].to_vec();
    mixed.push(Frame { width: 2, height: 2, pixels: &small });
    assert!(matches!(touch::NoiseModel::fit("mixed", &mixed), Err(TouchError::BadFrame { .. })));
}

/// A lookup map of a sphere (radius 80 mm, top 300 mm under the plate) seen straight from
/// above, 0.5 mm a pixel, 400 x 400 pixels.
fn sphere_map() -> (Mapping, impl Fn(DVec2) -> Option<(DVec3, DVec3)>) {
    let (w, h, r, centre) = (400usize, 400usize, 80.0, DVec3::new(0.0, 0.0, -380.0));
    let surface = move |p: DVec2| -> Option<(DVec3, DVec3)> {
        let (x, y) = ((p.x - 200.0) * 0.5, (p.y - 200.0) * 0.5);
        let z2 = r * r - x * x - y * y;
        (z2 > 0.0).then(|| {
            let q = DVec3::new(x, y, centre.z + z2.sqrt());
            (q, (q - centre) / r)
        })
    };
    let points = (0..w * h)
        .map(|k| {
            let p = DVec2::new((k % w) as f64 + 0.5, (k / w) as f64 + 0.5);
            surface(p).map(|(q, _)| touch::SurfacePoint { position: q, face: None })
        })
        .collect();
    (Mapping::lookup(w, h, points).unwrap(), surface)
}

#[test]
fn on_a_curved_target_the_calibrated_shift_follows_the_surface() {
    let (map, surface) = sphere_map();
    // The lookup map's normals against the sphere's own, over the dome (up to 60 deg).
    for (x, y) in [(200.0, 200.0), (260.0, 200.0), (200.0, 120.0), (300.0, 300.0), (110.0, 250.0)] {
        let p = DVec2::new(x, y);
        let (_, n) = surface(p).unwrap();
        let m = map.normal(p).unwrap();
        assert!(m.angle_between(n).to_degrees() < 0.5, "normal at {p}: {m} against {n}");
    }
    // Touches whose blob lies 6 mm from the contact along the surface, toward -y as seen from
    // above (the arm comes in from -y): the contact is the tangent projection of D. This half
    // checks the fit and its use against the model it assumes, not that blobs shift so: that
    // evidence is touch-eval's on the simulated hemisphere (docs/touch-limits.md).
    let d = DVec3::new(0.0, 6.0, 0.0);
    let truth = |p: DVec2| {
        let (q, n) = surface(p).unwrap();
        q + (d - n * n.dot(d))
    };
    let calib: Vec<(DVec2, DVec3)> = [(200.0, 200.0), (280.0, 200.0), (200.0, 280.0), (130.0, 150.0)]
        .map(|(x, y)| (DVec2::new(x, y), truth(DVec2::new(x, y))))
        .to_vec();
    let locator = touch::Locator::calibrate(map.clone(), &calib).unwrap();
    // The calibration cannot fail silently: touches matched to blobs far from their contact
    // (a mean shift longer than a finger's) are refused, naming the shift.
    let far: Vec<(DVec2, DVec3)> = calib.iter().map(|(c, t)| (*c, *t + DVec3::new(30.0, 0.0, 0.0))).collect();
    let err = touch::Locator::calibrate(map.clone(), &far).unwrap_err().to_string();
    assert!(err.contains("mean shift") && err.contains("30."), "{err}");
    let fixed = touch::Locator { tangent_offset_mm: None, ..locator.clone() };
    let (mut worst, mut worst_fixed) = (0f64, 0f64);
    for (x, y) in [(240.0, 240.0), (150.0, 200.0), (200.0, 110.0), (300.0, 150.0), (120.0, 300.0)] {
        let p = DVec2::new(x, y);
        worst = worst.max((locator.locate(p).unwrap().position - truth(p)).length());
        worst_fixed = worst_fixed.max((fixed.locate(p).unwrap().position - truth(p)).length());
    }
    assert!(worst < 0.05, "the tangent shift misses by {worst:.3} mm");
    // One shift in 3-D, the mean of the calibration's, misses by millimetres on the flanks.
    assert!(worst_fixed > 1.0, "the fixed shift misses by {worst_fixed:.3} mm");
}

fn frame(px: &[u8]) -> Frame<'_> {
    Frame { width: W, height: H, pixels: px }
}

#[test]
fn the_edge_peak_is_the_edge_stage_in_units_of_the_threshold() {
    let mut d = detector();
    let c = DVec2::new(100.3, 70.7);
    let all: Vec<usize> = (0..W * H).collect();
    // The sharp disc (found above) clears the threshold; the blurred one (not found) does not.
    let sharp = disc(c, 0.0, 0.0, 1);
    let blurred = disc(c, 10.0, 0.0, 2);
    let p_sharp = d.edge_peak(frame(&sharp), &all, "sharp").unwrap();
    let p_blurred = d.edge_peak(frame(&blurred), &all, "blurred").unwrap();
    assert!(p_sharp > 1.0 && p_blurred < 1.0, "{p_sharp} {p_blurred}");
    assert!(!d.detect(frame(&sharp), "sharp").unwrap().is_empty());
    // Only the pixels asked for count: far from the disc's rim there is no edge.
    let far: Vec<usize> =
        (0..W * H).filter(|&i| (DVec2::new((i % W) as f64 + 0.5, (i / W) as f64 + 0.5) - c).length() > 40.0).collect();
    assert_eq!(d.edge_peak(frame(&sharp), &far, "far").unwrap(), 0.0);
    // Linear in the contrast: a disc half as dark (50 DN under 200 instead of 100) reads half,
    // to the edge image's quarter-DN steps.
    let half: Vec<u8> = sharp.iter().map(|&v| (200.0 - 0.5 * (200.0 - f64::from(v))).round() as u8).collect();
    let p_half = d.edge_peak(frame(&half), &all, "half").unwrap();
    assert!((p_half - 0.5 * p_sharp).abs() <= 0.06 * p_sharp, "{p_half} against {p_sharp} / 2");
    // A frame of the wrong size is a typed error.
    assert!(d.edge_peak(Frame { width: 10, height: 10, pixels: &[0; 100] }, &all, "small").is_err());
}

#[test]
fn a_noisier_camera_raises_the_threshold_over_a_hovers_soft_border_and_keeps_a_touchs_edge() {
    // A round shadow on a background of 128 DN (flat_level, so the flat field is 1): blurred
    // by `blur` px, of `contrast` DN, with the shot and read noise of a camera noisier than
    // the paper's (2.5 e-/DN and 3 DN against 10 and 1), drawn per seed.
    const E: f64 = 2.5;
    const R: f64 = 3.0;
    let bg = vec![128u8; W * H];
    let shadow_with = |(e, r): (f64, f64), contrast: f64, blur: f64, seed: Option<u64>| -> Vec<u8> {
        let mut gauss = normal_source(seed.unwrap_or(0));
        let noise = if seed.is_some() { 1.0 } else { 0.0 };
        (0..W * H)
            .map(|i| {
                let p = DVec2::new((i % W) as f64 + 0.5, (i / W) as f64 + 0.5);
                let d = (p - DVec2::new(100.0, 75.0)).length() - 15.0;
                let l = 128.0 - contrast * 0.5 * erfc(d / (blur * std::f64::consts::SQRT_2));
                (l + noise * (l / e + r * r).sqrt() * gauss()).round().clamp(0.0, 255.0) as u8
            })
            .collect()
    };
    let shadow = |contrast: f64, blur: f64, seed: Option<u64>| shadow_with((E, R), contrast, blur, seed);
    // The camera's noise model, as NoiseModel::fit measures it; `raised` is the default, the
    // other keeps the threshold chosen on the paper's camera.
    let fitted = DetectorConfig { noise_electrons_per_dn: E, noise_read_dn: R, ..DetectorConfig::default() };
    let kept = DetectorConfig { noise_threshold_sigmas: 0.0, ..fitted };
    assert!(fitted.threshold_dn() > fitted.edge_threshold + 1.0, "{}", fitted.threshold_dn());
    let detector =
        |c: DetectorConfig| Detector::new(c, W, H, Some(Frame { width: W, height: H, pixels: &bg })).unwrap();
    let (mut raised, mut plain) = (detector(fitted), detector(kept));
    // Frames with a blob on the shadow (within 8 px of its border: the whole ring's centroid
    // is its centre), of 24 noise draws.
    let found_with = |camera: (f64, f64), d: &mut Detector, contrast: f64, blur: f64| -> usize {
        (0..24u64)
            .filter(|&seed| {
                let f = shadow_with(camera, contrast, blur, Some(100 + seed));
                let blobs = d.detect(Frame { width: W, height: H, pixels: &f }, "shadow").unwrap();
                blobs.iter().any(|b| (b.centroid - DVec2::new(100.0, 75.0)).length() < 23.0)
            })
            .count()
    };
    let found = |d: &mut Detector, contrast: f64, blur: f64| found_with((E, R), d, contrast, blur);
    // Noise-free, in units of the plain threshold.
    let all: Vec<usize> = (0..W * H).collect();
    let peak = |d: &mut Detector, contrast: f64, blur: f64| {
        d.edge_peak(Frame { width: W, height: H, pixels: &shadow(contrast, blur, None) }, &all, "clean").unwrap()
    };
    let (hover_peak, touch_peak) = (peak(&mut plain, 22.0, 2.5), peak(&mut plain, 20.0, 0.8));
    assert!((0.8..0.9).contains(&hover_peak) && touch_peak > 1.45, "peaks: hover {hover_peak}, touch {touch_peak}");
    // A hover's soft border: its edge, noise-free, peaks at 0.9 of the plain threshold (5 DN a
    // pixel; 22 DN over a blur of 2.5 px, with the filter's own 1.22 px: 3.2 DN a pixel, times
    // sqrt 2 where the border runs diagonally, as the magnitude is |gx| + |gy|).
    let (hover_raised, hover_plain) = (found(&mut raised, 22.0, 2.5), found(&mut plain, 22.0, 2.5));
    // A touch's sharp edge (0.8 px), 20 DN: noise-free it peaks at about 1.6 times the plain
    // threshold.
    let (touch_raised, touch_plain) = (found(&mut raised, 20.0, 0.8), found(&mut plain, 20.0, 0.8));
    // The same hover through the paper's camera (10 e-/DN, 1 DN) and the default detector.
    let paper = (base::camera::SIM_ELECTRONS_PER_DN, base::camera::SIM_READ_NOISE_DN);
    let hover_paper = found_with(paper, &mut detector(DetectorConfig::default()), 22.0, 2.5);
    println!("hover: {hover_raised} raised, {hover_plain} plain, {hover_paper} paper's camera");
    println!("touch: {touch_raised} raised, {touch_plain} plain");
    // The plain threshold takes most of the noisy hover's frames for touches; raised, the
    // threshold keeps the hover's margin in units of the noise, so it takes about as few as
    // the paper's camera with the threshold chosen on it.
    assert!(hover_plain >= 12, "the plain threshold takes the noisy hover for a touch: {hover_plain} of 24");
    assert!(hover_raised <= hover_paper + 3 && hover_raised <= 4, "raised: {hover_raised}, paper's: {hover_paper}");
    // And the touch's edge, noise-free 1.55 times the plain threshold and 1.29 times the
    // raised one, is found in every frame either way.
    assert!(touch_raised >= 23 && touch_plain >= 23, "{touch_raised} {touch_plain} of 24");
}
