//! Calibration from captures saved on disk in the common layout (`capture_*/graycode_*.png`):
//! the simulated rig renders board poses as a camera would record them (a 1024 x 768
//! projector whose principal point is off the image centre, Gray code step 2, a camera a few mm and degrees off
//! its design pose, the paper's camera noise), writes them as PNG folders, and the calibration
//! reads them back. Checked against the lenses and poses the frames were rendered with.

// The shared helpers are test code outside a `#[test]` function.
#![allow(clippy::unwrap_used)]

use std::path::Path;

use calibration::{
    Board, CalibrationError, GrayCode, LensModel, ProcamSettings, Thresholds, calibrate_captures, find_captures,
    read_intrinsics,
};
use geometry::Pinhole;
use glam::{DMat3, DVec3};
use simrig::{IrCamera, ProcamSurface, ProcamView, Projector, ProjectorImage, board_poses};

fn write_sequence(dir: &Path, view: &ProcamView, gray: &GrayCode, seed: u64) {
    std::fs::create_dir_all(dir).unwrap();
    let (w, h) = view.size();
    for k in 0..gray.frame_count() {
        let f = gray.frame(k);
        let img = ProjectorImage {
            width: gray.width,
            height: gray.height,
            values: f.iter().map(|&v| v as f32 / 255.0).collect(),
        };
        let frame = view.frame(&img, base::seed::splitmix(seed, k as u64));
        base::png::write_gray8(&dir.join(format!("graycode_{k:02}.png")), w, h, &frame).unwrap();
    }
}

struct Truth {
    camera: Pinhole,
    projector: Pinhole,
}

impl Truth {
    /// Camera-to-projector: `x_p = R x_c + t`.
    fn stereo(&self) -> (DMat3, DVec3) {
        let (rc, rp) = (self.camera.rotation, self.projector.rotation);
        (rp.transpose() * rc, rp.transpose() * (self.camera.position - self.projector.position))
    }
}

/// Render `poses` board poses (and one folder with no board in view) into `dir`.
fn render_captures(dir: &Path, board: &Board, poses: usize, seed: u64) -> Truth {
    let rig = rig::Rig::builtin("paper-plane").unwrap();
    let placed = rig.place().unwrap();
    let design = Projector::for_proxy(&placed.proxy).unwrap();
    // A 1024 x 768 projector with the design's field of view, its principal point off centre
    // (as a projector's lens shift puts it), standing off its design pose.
    let s = 1024.0 / design.pinhole.width as f64;
    let mut pp = design.pinhole;
    pp.width = 1024;
    pp.height = 768;
    pp.fx *= s;
    pp.fy *= s;
    pp.cx = 512.0 + 14.0;
    pp.cy = 384.0 + 31.0;
    pp.position += DVec3::new(4.0, -3.0, 5.0);
    pp.rotation = DMat3::from_axis_angle(DVec3::new(1.0, 2.0, 0.5).normalize(), 1.5f64.to_radians()) * pp.rotation;
    let projector = Projector { pinhole: pp, ..design };
    let mut cam = rig::default_camera(&placed.proxy).unwrap();
    cam.cx += 9.0;
    cam.cy -= 7.0;
    cam.position += DVec3::new(-6.0, 4.0, -3.0);
    cam.rotation = DMat3::from_axis_angle(DVec3::new(-0.5, 1.0, 2.0).normalize(), 2.0f64.to_radians()) * cam.rotation;
    let camera = IrCamera::with_pinhole(cam);
    // Gray step 2: with cells of one projector pixel the finest stripes are under three camera
    // pixels wide here and few corners decode (the common tools' advice: raise the step).
    let gray = GrayCode::new(1024, 768, 2).unwrap();
    let aim = placed.proxy.aabb().unwrap().center();
    let views = board_poses(&cam, &projector.pinhole, board, aim, poses, seed);
    assert_eq!(views.len(), poses);
    for (k, pose) in views.iter().enumerate() {
        let mut view = ProcamView::new(&camera, &projector, ProcamSurface::Board(board, *pose), 2, 0.02).unwrap();
        view.auto_expose(230.0);
        write_sequence(&dir.join(format!("capture_{}", k + 1)), &view, &gray, seed * 100 + k as u64);
    }
    // Someone captured the proxy without the board: reported and skipped.
    let mut view = ProcamView::new(&camera, &projector, ProcamSurface::Proxy(&placed.proxy), 1, 0.02).unwrap();
    view.auto_expose(230.0);
    write_sequence(&dir.join(format!("capture_{}", poses + 1)), &view, &gray, seed * 100 + 99);
    Truth { camera: cam, projector: pp }
}

fn check(label: &str, s: &calibration::Stereo, truth: &Truth) {
    let (r, t) = truth.stereo();
    for (name, k, p) in [("camera", &s.camera, &truth.camera), ("projector", &s.projector, &truth.projector)] {
        let m = k.matrix;
        let (efx, efy) = ((m[0][0] / p.fx - 1.0).abs(), (m[1][1] / p.fy - 1.0).abs());
        // OpenCV puts pixel i's centre at i, shadowless at i + 0.5.
        let (ecx, ecy) = ((m[0][2] - (p.cx - 0.5)).abs(), (m[1][2] - (p.cy - 0.5)).abs());
        eprintln!(
            "{label}: {name} fx {:.2} (true {:.2}), fy {:.2}, cx {:.2} (true {:.2}), cy {:.2} (true {:.2})",
            m[0][0],
            p.fx,
            m[1][1],
            m[0][2],
            p.cx - 0.5,
            m[1][2],
            p.cy - 0.5
        );
        assert!(
            efx < 0.005 && efy < 0.005,
            "{label}: {name} focal lengths off by {:.3} %, {:.3} %",
            efx * 100.0,
            efy * 100.0
        );
        assert!(ecx < 2.0 && ecy < 2.0, "{label}: {name} principal point off by ({ecx:.2}, {ecy:.2}) px");
    }
    let found = DVec3::from_array(s.translation);
    let rel = (found - t).length() / t.length();
    let rot = DMat3::from_cols_array_2d(&s.rotation).transpose();
    let angle = ((rot * r.transpose()).to_cols_array().iter().step_by(4).sum::<f64>() - 1.0) * 0.5;
    eprintln!(
        "{label}: translation {:?} (true {:?}, off by {:.3} %), rotation off by {:.4} deg, stereo RMS {:.3} px",
        found.to_array(),
        t.to_array(),
        rel * 100.0,
        angle.clamp(-1.0, 1.0).acos().to_degrees(),
        s.rms
    );
    assert!(rel < 0.005, "{label}: translation off by {:.3} %", rel * 100.0);
}

#[test]
fn captures_on_disk_calibrate_to_the_lenses_and_pose_they_were_rendered_with() {
    let dir = tempfile::tempdir().unwrap();
    // Both counts even: a board that looks the same turned half round is fine for a stereo
    // calibration (the camera and the projector see its corners in the same order).
    let board = Board { cols: 8, rows: 6, square_mm: 22.0, margin_mm: 22.0 };
    let truth = render_captures(dir.path(), &board, 6, 3);
    let settings = ProcamSettings {
        projector_size: [1024, 768],
        board,
        gray_step: 2,
        thresholds: Thresholds::default(),
        lens: LensModel::Radial,
        fixed_camera: None,
        window_half: None,
    };
    let mut seen = Vec::new();
    let cal = calibrate_captures(dir.path(), &settings, |pose, frames, _| {
        seen.push((pose.folder.name.clone(), frames.frames.len()));
        Ok(())
    })
    .unwrap();
    assert_eq!(seen.len(), 7);
    assert!(seen.iter().all(|s| s.1 == 38), "{seen:?}");
    for p in &cal.poses {
        eprintln!(
            "{}: board {}, {} camera corners, {} in the projector, {:.0} % decoded, rms {:?}, {:?}",
            p.folder.name,
            p.board_found,
            p.camera_corners,
            p.projector_corners,
            100.0 * p.coverage,
            p.rms_px,
            p.skipped
        );
    }
    let skipped: Vec<&str> = cal.poses.iter().filter(|p| p.skipped.is_some()).map(|p| p.folder.name.as_str()).collect();
    assert_eq!(skipped, ["capture_7"], "only the folder without a board is skipped");
    assert!(cal.poses[6].skipped.as_deref().unwrap().contains("board was not found"));
    assert!(cal.poses.iter().take(6).all(|p| p.rms_px.is_some() && p.projector_corners >= 40));
    check("calibrated", &cal.stereo, &truth);

    // The camera held at its true intrinsics, given as the procam tools' JSON.
    let c = truth.camera;
    let json = format!(
        r#"{{"camera": {{"P": [{}, 0, {}, 0, {}, {}, 0, 0, 1], "distortion": [0, 0, 0, 0, 0], "width": 1280, "height": 1024}}}}"#,
        c.fx,
        c.cx - 0.5,
        c.fy,
        c.cy - 0.5
    );
    let path = dir.path().join("camera.json");
    std::fs::write(&path, json).unwrap();
    let fixed = read_intrinsics(&path).unwrap();
    let cal2 =
        calibrate_captures(dir.path(), &ProcamSettings { fixed_camera: Some(fixed), ..settings.clone() }, |_, _, _| {
            Ok(())
        })
        .unwrap();
    assert_eq!(cal2.stereo.camera.matrix, fixed.matrix, "the camera is held");
    check("camera held", &cal2.stereo, &truth);

    // The intrinsics of another camera are refused by name.
    let other = dir.path().join("other.json");
    std::fs::write(
        &other,
        r#"{"camera": {"P": [700, 0, 320, 0, 700, 240, 0, 0, 1], "distortion": [], "width": 640, "height": 480}}"#,
    )
    .unwrap();
    let e = calibrate_captures(
        dir.path(),
        &ProcamSettings { fixed_camera: Some(read_intrinsics(&other).unwrap()), ..settings.clone() },
        |_, _, _| Ok(()),
    )
    .unwrap_err();
    assert!(e.to_string().contains("the captures are 1280x1024"), "{e}");

    // A wrong projector size is caught before any frame is decoded, naming the folder.
    let mut decoded = 0;
    let e = calibrate_captures(dir.path(), &ProcamSettings { projector_size: [1366, 768], ..settings }, |_, _, _| {
        decoded += 1;
        Ok(())
    })
    .unwrap_err();
    assert_eq!(decoded, 0);
    let msg = e.to_string();
    assert!(msg.contains("capture_1") && msg.contains("38 graycode_* frames") && msg.contains("gives 40"), "{msg}");
    assert_eq!(find_captures(dir.path()).unwrap().len(), 7);

    // A calibration written here holds its camera for the next one.
    let out = dir.path().join("calibration.yaml");
    calibration::Calibration { stereo: cal.stereo.clone(), camera_in_plate: None, rig: None }.save(&out).unwrap();
    let k = read_intrinsics(&out).unwrap();
    assert_eq!(k.size, [1280, 1024]);
    assert!((k.matrix[0][0] - cal.stereo.camera.matrix[0][0]).abs() < 1e-9);
    // SHADOWLESS_KEEP_CAPTURES=DIR keeps the rendered captures, to look at or to calibrate with
    // `shadowless calibrate procam --captures DIR --projector-size 1024x768 --gray-step 2
    // --board-corners 8x6 --square-mm 22`.
    if let Ok(keep) = std::env::var("SHADOWLESS_KEEP_CAPTURES") {
        let _ = std::fs::remove_dir_all(&keep);
        std::fs::rename(dir.path(), &keep).unwrap();
    }
}

/// Tiny folders of blank frames: the checks that come before (and instead of) a calibration.
#[test]
fn malformed_capture_folders_are_refused_with_the_folder_and_the_fix() {
    let dir = tempfile::tempdir().unwrap();
    let gray = GrayCode::new(64, 32, 1).unwrap();
    assert_eq!(gray.frame_count(), 24);
    let settings = ProcamSettings {
        projector_size: [64, 32],
        board: Board { cols: 5, rows: 4, square_mm: 10.0, margin_mm: 10.0 },
        gray_step: 1,
        thresholds: Thresholds::default(),
        lens: LensModel::Radial,
        fixed_camera: None,
        window_half: None,
    };
    let run = |s: &ProcamSettings| calibrate_captures(dir.path(), s, |_, _, _| Ok(()));
    // No folder at all.
    let e = run(&settings).unwrap_err();
    assert!(matches!(&e, CalibrationError::Capture { reason, .. } if reason.contains("no capture_* folders")), "{e}");
    // Natural order, and blank frames: every pose skipped, then too few poses, saying how many more.
    for name in ["capture_10", "capture_2", "capture_1"] {
        let d = dir.path().join(name);
        std::fs::create_dir(&d).unwrap();
        for k in 0..24 {
            base::png::write_gray8(&d.join(format!("graycode_{k}.png")), 80, 60, &[128u8; 80 * 60]).unwrap();
        }
    }
    let names: Vec<String> = find_captures(dir.path()).unwrap().into_iter().map(|f| f.name).collect();
    assert_eq!(names, ["capture_1", "capture_2", "capture_10"]);
    let e = run(&settings).unwrap_err();
    assert!(
        matches!(&e, CalibrationError::TooFewPoses { found: 0, needed: 3, fix } if fix.contains("capture 3 more")),
        "{e}"
    );
    // A missing frame, named with its folder and the count the projector implies.
    std::fs::remove_file(dir.path().join("capture_2").join("graycode_7.png")).unwrap();
    let e = run(&settings).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("capture_2") && msg.contains("23 graycode_* frames") && msg.contains("gives 24"), "{msg}");
    // Two files of one frame number.
    base::png::write_gray8(&dir.path().join("capture_2").join("graycode_07.png"), 80, 60, &[0u8; 80 * 60]).unwrap();
    base::png::write_gray8(&dir.path().join("capture_2").join("graycode_007.png"), 80, 60, &[0u8; 80 * 60]).unwrap();
    let e = find_captures(dir.path()).unwrap_err();
    assert!(e.to_string().contains("are both frame 7"), "{e}");
    std::fs::remove_file(dir.path().join("capture_2").join("graycode_007.png")).unwrap();
    // A frame of another size, and a file that is no image.
    base::png::write_gray8(&dir.path().join("capture_2").join("graycode_07.png"), 81, 60, &[0u8; 81 * 60]).unwrap();
    let e = run(&settings).unwrap_err();
    assert!(e.to_string().contains("is 81x60 where"), "{e}");
    std::fs::write(dir.path().join("capture_2").join("graycode_07.png"), b"not a png").unwrap();
    let e = run(&settings).unwrap_err();
    assert!(matches!(&e, CalibrationError::File { path, .. } if path.ends_with("graycode_07.png")), "{e}");
    // Intrinsics files that do not hold a camera.
    let bad = dir.path().join("k.json");
    std::fs::write(&bad, r#"{"camera": {"P": [1, 2, 3], "distortion": [], "width": 640, "height": 480}}"#).unwrap();
    assert!(read_intrinsics(&bad).unwrap_err().to_string().contains("9 values"));
    std::fs::write(
        &bad,
        r#"{"camera": {"P": [0, 0, 320, 0, 700, 240, 0, 0, 1], "distortion": [], "width": 640, "height": 480}}"#,
    )
    .unwrap();
    assert!(read_intrinsics(&bad).unwrap_err().to_string().contains("fx, fy > 0"));
    let yaml = dir.path().join("k.yaml");
    std::fs::write(&yaml, "%YAML:1.0\n---\nrms: 1.0\n").unwrap();
    assert!(read_intrinsics(&yaml).unwrap_err().to_string().contains("no camera matrix"));
    assert!(read_intrinsics(&dir.path().join("missing.yaml")).is_err());
}

/// A calibration written by shadowless reads back as fixed intrinsics, and so does OpenCV's
/// own calibration sample's layout and the procam tools' XML (`img_shape` rows first).
#[test]
fn intrinsics_read_from_each_common_file_layout() {
    let dir = tempfile::tempdir().unwrap();
    let xml = dir.path().join("calibration_result.xml");
    std::fs::write(
        &xml,
        r#"<?xml version="1.0"?>
<opencv_storage>
<img_shape type_id="opencv-matrix"><rows>2</rows><cols>1</cols><dt>d</dt><data>1024. 1280.</data></img_shape>
<cam_int type_id="opencv-matrix"><rows>3</rows><cols>3</cols><dt>d</dt>
<data>3452.4 0. 587.2 0. 3449.9 521.4 0. 0. 1.</data></cam_int>
<cam_dist type_id="opencv-matrix"><rows>1</rows><cols>5</cols><dt>d</dt><data>-0.22 -0.87 -0.0007 -0.0017 3.13</data></cam_dist>
</opencv_storage>
"#,
    )
    .unwrap();
    let k = read_intrinsics(&xml).unwrap();
    assert_eq!(k.size, [1280, 1024]);
    assert_eq!(k.matrix[0], [3452.4, 0.0, 587.2]);
    assert_eq!(k.distortion[4], 3.13);
    let yaml = dir.path().join("camera.yml");
    std::fs::write(
        &yaml,
        "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 700., 0., 319.5, 0., 701., 239.5, 0., 0., 1. ]\ndistortion_coefficients: !!opencv-matrix\n   rows: 5\n   cols: 1\n   dt: d\n   data: [ 0.1, -0.2, 0., 0., 0.05 ]\n",
    )
    .unwrap();
    let k = read_intrinsics(&yaml).unwrap();
    assert_eq!(k.size, [640, 480]);
    assert_eq!(k.matrix[1], [0.0, 701.0, 239.5]);
    assert_eq!(k.distortion, [0.1, -0.2, 0.0, 0.0, 0.05]);
}
