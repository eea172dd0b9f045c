//! The interactive app end to end on the simulated rig: a scripted hand through the devices'
//! twins, the real detector and renderer, the session scored against the script.

#![allow(clippy::unwrap_used, reason = "a test helper")]

use std::process::Command;

fn app() -> Command {
    Command::new(env!("CARGO_BIN_EXE_shadowless-interactive"))
}

/// A calibration of `rig_name` that holds its design camera and projector exactly (the
/// simulated rig's projector twin stands at the design pose).
fn design_calibration(rig_name: &str) -> calibration::Calibration {
    let rig = rig::Rig::builtin(rig_name).unwrap();
    let placed = rig.place().unwrap();
    let p = simrig::Projector::for_proxy(&placed.proxy).unwrap().pinhole;
    let c = rig::default_camera(&placed.proxy).unwrap();
    calibration::Calibration::of_poses(&p, &c, Some(&rig.name))
}

#[test]
fn a_touch_on_the_plane_changes_its_look_and_a_hover_does_not() {
    let dir = tempfile::tempdir().unwrap();
    let cal = dir.path().join("calibration.yaml");
    design_calibration("paper-plane").save(&cal).unwrap();
    // The plane's centre touched and hovered over, another point touched, two fingers at once,
    // then a 60 mm drag across the plane (the tilted plane: the touch study's best case,
    // 0.84 mm).
    let script = dir.path().join("hand.toml");
    std::fs::write(
        &script,
        "[[event]]\nstart_s = 0.6\nend_s = 1.4\nat_mm = [0, 0]\npose = \"touch\"\n\
         [[event]]\nstart_s = 2.0\nend_s = 2.8\nat_mm = [0, 0]\npose = \"hover\"\n\
         [[event]]\nstart_s = 3.4\nend_s = 4.2\nat_mm = [20, 20]\npose = \"touch\"\n\
         [[event]]\nstart_s = 4.8\nend_s = 5.6\nat_mm = [0, -20]\npose = \"touch\"\nfingers = 2\n\
         [[event]]\nstart_s = 6.2\nend_s = 8.2\nat_mm = [-30, 10]\nto_mm = [30, 10]\npose = \"touch\"\n",
    )
    .unwrap();
    let out = dir.path().join("session");
    let o = app()
        .args(["--rig", "paper-plane", "--calibration"])
        .arg(&cal)
        .arg("--script")
        .arg(&script)
        .args(["--spot-mm", "15", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&o.stderr));
    let r: reports::SessionReport = reports::read(&out.join("session.json")).unwrap();
    assert_eq!(r.touches_scripted, 4);
    assert_eq!(r.touches_detected, 4, "{stdout}");
    assert_eq!(r.segment_changes_correct, 4, "{stdout}");
    assert_eq!((r.false_changes, r.hover_changes), (0, 0), "{stdout}");
    // The camera's noise model, fitted to its background frames, is the twin's: 10 e-/DN and
    // about 1 DN of read noise (the 8-bit rounding adds 1/12 DN^2, which 8 frames do not
    // resolve).
    let cam = &r.ir_cameras[0];
    assert!(cam.noise_from.starts_with("fitted"), "{cam:?}");
    assert!((cam.noise_electrons_per_dn / 10.0 - 1.0).abs() < 0.1, "{cam:?}");
    assert!((cam.noise_read_dn - (1.0f64 + 1.0 / 12.0).sqrt()).abs() < 0.2, "{cam:?}");
    // The look it stepped to: the default scene's four colours, 0 -> 1 -> 2 -> 3 -> 0; the two
    // fingers on one segment stepped it once, and so did the drag, the tracker following the
    // finger over 60 mm (an `extra` change would be a false one).
    let looks: Vec<usize> = r.changes.iter().map(|c| c.look).collect();
    assert_eq!(looks, [1, 2, 3, 0]);
    assert_eq!(r.script.iter().filter(|e| e.pose == "drag").count(), 1);
    // The script it followed, written beside the report, is the one given.
    let written = std::fs::read_to_string(out.join("script.toml")).unwrap();
    let given = std::fs::read_to_string(&script).unwrap();
    assert_eq!(
        simrig::HandScript::parse(&written, "script.toml").unwrap(),
        simrig::HandScript::parse(&given, "hand.toml").unwrap()
    );
    // Every frame shown was measured, from its IR frame to the projector.
    assert!(r.latency_ms.frames > 100 && r.latency_ms.p50 > 0.0 && r.latency_ms.p99 >= r.latency_ms.p50, "{r:?}");
    assert_eq!(r.latency_ms.histogram.iter().sum::<usize>(), r.latency_ms.frames);
    // The animation: one frame per 0.2 s of the session.
    let gif = std::fs::read(out.join("session.gif")).unwrap();
    assert_eq!(&gif[..6], b"GIF89a");
    let frames =
        image::AnimationDecoder::into_frames(image::codecs::gif::GifDecoder::new(std::io::Cursor::new(gif)).unwrap())
            .count();
    assert!(frames >= 20, "{frames} frames");
    // The MP4 where ffmpeg is installed (`cargo xtask ci` installs it): the same frames.
    let ffmpeg = std::process::Command::new("ffmpeg").arg("-version").output().is_ok_and(|o| o.status.success());
    if ffmpeg {
        assert_eq!(r.video.as_deref(), Some("session.mp4"), "{stdout}");
        let probe = std::process::Command::new("ffprobe")
            .args(["-v", "error", "-count_frames", "-select_streams", "v:0"])
            .args(["-show_entries", "stream=nb_read_frames,codec_name", "-of", "csv=p=0"])
            .arg(out.join("session.mp4"))
            .output()
            .unwrap();
        let probed = String::from_utf8_lossy(&probe.stdout).trim().to_string();
        assert_eq!(probed, format!("h264,{frames}"), "ffprobe of session.mp4");
    } else {
        assert_eq!(r.video, None);
        assert!(!out.join("session.mp4").exists());
    }
    println!("{stdout}"); // the session's log, for `--nocapture`
}

#[test]
fn with_compensation_a_touch_still_changes_the_look_and_each_change_is_solved_over_its_frames() {
    let dir = tempfile::tempdir().unwrap();
    let cal = dir.path().join("calibration.yaml");
    design_calibration("paper-plane").save(&cal).unwrap();
    let script = dir.path().join("hand.toml");
    std::fs::write(&script, "[[event]]\nstart_s = 0.6\nend_s = 1.4\nat_mm = [0, 0]\npose = \"touch\"\n").unwrap();
    let out = dir.path().join("session");
    let o = app()
        .args(["--rig", "paper-plane", "--calibration"])
        .arg(&cal)
        .arg("--script")
        .arg(&script)
        // A camera noisier than the paper's (4 e-/DN, 2 DN of read noise, against 10 and 1).
        .args(["--sim-ir-noise", "4,2"])
        .args(["--compensate", "--compensate-frames", "6", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&o.stderr));
    let r: reports::SessionReport = reports::read(&out.join("session.json")).unwrap();
    assert_eq!((r.touches_scripted, r.segment_changes_correct, r.false_changes), (1, 1, 0), "{stdout}");
    // Its detector's noise model was fitted to its own background frames: the twin's sensor.
    let cam = &r.ir_cameras[0];
    assert!(cam.noise_from.starts_with("fitted to 8 background frames"), "{cam:?}");
    assert!((cam.noise_electrons_per_dn / 4.0 - 1.0).abs() < 0.1, "{cam:?}");
    assert!((cam.noise_read_dn - (4.0f64 + 1.0 / 12.0).sqrt()).abs() < 0.2, "{cam:?}");
    // Two looks (the first, and the one the touch stepped to), each solved over at most 6
    // frames (fewer for the second where the session ends first, on a busy machine); the
    // frames between show the last solution.
    let c = r.compensate_ms.clone().expect("compensation timed");
    assert!((7..=12).contains(&c.frames), "{c:?}");
    assert!(c.p50 > 0.0 && r.latency_ms.frames > c.frames, "{r:?}");
    assert!(stdout.contains(&format!("compensation: {} frames solved", c.frames)), "{stdout}");
}

#[test]
fn with_two_ir_cameras_a_touch_that_both_see_steps_its_segment_once() {
    let dir = tempfile::tempdir().unwrap();
    let cal = dir.path().join("calibration.yaml");
    design_calibration("paper-plane").save(&cal).unwrap();
    // The plane's rig with two IR cameras: the default one, and one 80 mm to its right looking
    // at the same point, so that both see every touch and the session must fuse them.
    let rig = rig::Rig::builtin("paper-plane").unwrap();
    let placed = rig.place().unwrap();
    let first = rig::default_ir_camera(&placed.proxy, &rig.plate).unwrap();
    let forward = first.rotation.col(2);
    let look_at = first.position + forward * 300.0;
    let hfov = 2.0 * (0.5 * first.width as f64 / first.fx).atan().to_degrees();
    let camera = |p: glam::DVec3| {
        format!(
            "[[ir_camera]]\nposition_mm = [{}, {}, {}]\nlook_at_mm = [{}, {}, {}]\nhfov_deg = {hfov}\n",
            p.x, p.y, p.z, look_at.x, look_at.y, look_at.z
        )
    };
    let text = std::fs::read_to_string(fixtures::path("rigs/paper-plane.toml")).unwrap();
    let file = dir.path().join("rig.toml");
    let second = first.position + first.rotation.col(0) * 80.0;
    std::fs::write(&file, format!("{text}\n{}{}", camera(first.position), camera(second))).unwrap();
    let script = dir.path().join("hand.toml");
    std::fs::write(
        &script,
        "[[event]]\nstart_s = 0.6\nend_s = 1.4\nat_mm = [0, 0]\npose = \"touch\"\n\
         [[event]]\nstart_s = 2.0\nend_s = 2.8\nat_mm = [0, 0]\npose = \"hover\"\n\
         [[event]]\nstart_s = 3.4\nend_s = 4.2\nat_mm = [20, 20]\npose = \"touch\"\n",
    )
    .unwrap();
    let out = dir.path().join("session");
    let o = app()
        .arg("--rig")
        .arg(&file)
        .arg("--calibration")
        .arg(&cal)
        .arg("--script")
        .arg(&script)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stdout}\n{stderr}");
    assert!(stderr.contains("2 IR camera(s)"), "{stderr}");
    let r: reports::SessionReport = reports::read(&out.join("session.json")).unwrap();
    assert_eq!(r.devices.iter().filter(|d| d.contains("IR camera")).count(), 2, "{:?}", r.devices);
    assert_eq!((r.touches_scripted, r.touches_detected, r.segment_changes_correct), (2, 2, 2), "{stdout}");
    assert_eq!((r.false_changes, r.hover_changes), (0, 0), "{stdout}");
    // Each touch stepped the look once: the two cameras' blobs of one finger are one touch.
    let looks: Vec<usize> = r.changes.iter().map(|c| c.look).collect();
    assert_eq!(looks, [1, 2], "{stdout}");
}

/// A touch held on the plane's centre: the hand's soft shadow as the visible camera twin sees
/// it (the forward model, with the hand's capsules cutting the plate's light), then lifted (the
/// visibility model; the animation's frames by their own pose's map, the loop's by the latest
/// map made). The shadow is soft (the plate lights the target from its
/// whole area: some of the light stays), and the lift, with light kept in reserve, brings it
/// close to the light without the hand while leaving the rest within a few per cent.
#[test]
fn a_held_touch_casts_a_soft_shadow_and_lifting_it_brings_its_light_back() {
    let dir = tempfile::tempdir().unwrap();
    let cal = dir.path().join("calibration.yaml");
    design_calibration("paper-plane").save(&cal).unwrap();
    let script = dir.path().join("hand.toml");
    std::fs::write(&script, "[[event]]\nstart_s = 0.6\nend_s = 5.0\nat_mm = [0, 0]\npose = \"touch\"\n").unwrap();
    let session = |extra: &[&str], name: &str| {
        let out = dir.path().join(name);
        let o = app()
            .args(["--rig", "paper-plane", "--calibration"])
            .arg(&cal)
            .arg("--script")
            .arg(&script)
            .args(extra)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
        assert!(o.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&o.stderr));
        let r: reports::SessionReport = reports::read(&out.join("session.json")).unwrap();
        (r, stdout)
    };
    let (plain, stdout) = session(&[], "plain");
    let shadow = plain.shadow.clone().expect("the shadow measured");
    assert!(!shadow.lifted && shadow.frames >= 3 && shadow.shadow_px > 1000, "{shadow:?}");
    assert!((0.4..0.9).contains(&shadow.light_kept), "a soft shadow: {shadow:?}");
    assert!(shadow.rest_change.abs() < 0.01, "{shadow:?}");
    assert!(plain.lift_ms.is_none() && shadow.clipped_fraction.is_none());
    assert!(stdout.contains("the hand's soft shadow:"), "{stdout}");
    // The hand estimated from the touch found (the default), and the scripted hand (the
    // oracle): both lift the shadow.
    let (oracle, _) = session(&["--lift-shadow", "--lift-headroom", "0.3", "--shadow-hand", "script"], "oracle");
    let o = oracle.shadow.clone().expect("the shadow measured");
    assert!(o.lifted && o.light_kept > 0.8 && o.light_kept > shadow.light_kept + 0.05, "{o:?} against {shadow:?}");
    let (lifted, stdout) = session(&["--lift-shadow", "--lift-headroom", "0.3"], "lifted");
    let l = lifted.shadow.clone().expect("the shadow measured");
    assert!(l.lifted && l.frames == shadow.frames, "{l:?}");
    // As the loop showed it: its first frames unlifted while the touch is found and the map
    // made (beside the IR twin's render of the new pose, 0.3 to 1.1 s on a 2-core VM; the
    // touch is held 4.4 s). With the scripted hand 0.88 to 0.91 was measured alone, 0.75
    // unlifted; the bound leaves room for a busier machine.
    assert!(l.light_kept > 0.8 && l.light_kept > shadow.light_kept + 0.05, "{l:?} against {shadow:?}");
    assert!(l.rest_change.abs() < 0.05, "{l:?}");
    // The shadow's core asks for more than the headroom gives.
    assert!(l.clipped_fraction.is_some_and(|c| c > 0.0 && c < 0.5), "{l:?}");
    // The loop lifted frames of the touch (its map made on its own thread while it lasted).
    let ms = lifted.lift_ms.clone().expect("the lift timed");
    assert!(ms.frames > 0, "{ms:?}\n{stdout}");
    assert_eq!(lifted.segment_changes_correct, 1, "{stdout}");
}

#[test]
fn bad_input_is_refused_before_any_device_opens() {
    let dir = tempfile::tempdir().unwrap();
    let cal = dir.path().join("calibration.yaml");
    design_calibration("paper-plane").save(&cal).unwrap();
    let run = |extra: &[&str]| {
        let o = app().args(["--rig", "paper-plane", "--calibration"]).arg(&cal).args(extra).output().unwrap();
        assert_eq!(o.status.code(), Some(1), "{extra:?}");
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let out = dir.path().join("o").display().to_string();
    let e = run(&["--fps", "0", "--out", &out]);
    assert!(e.contains("--fps"), "{e}");
    let e = run(&["--spot-mm", "nan", "--out", &out]);
    assert!(e.contains("--spot-mm"), "{e}");
    let e = run(&["--script", "nope.toml", "--out", &out]);
    assert!(e.contains("nope.toml"), "{e}");
    let scene = dir.path().join("scene.toml");
    std::fs::write(&scene, "[[segment]]\nname = \"body\"\nlooks = [\"#ffffff\"]\n").unwrap();
    let e = run(&["--scene", scene.to_str().unwrap(), "--out", &out]);
    assert!(e.contains("segment[0].name") && e.contains("target"), "{e}");
    let e = run(&["--lift-headroom", "0.3", "--out", &out]);
    assert!(e.contains("--lift-shadow"), "{e}");
    let e = run(&["--lift-shadow", "--lift-headroom", "1.5", "--out", &out]);
    assert!(e.contains("--lift-headroom"), "{e}");
    let e = run(&["--shadow-hand", "script", "--out", &out]);
    assert!(e.contains("--shadow-hand") && e.contains("--lift-shadow"), "{e}");
    let e = run(&["--sim-ir-noise", "nan,1", "--out", &out]);
    assert!(e.contains("--sim-ir-noise") && e.contains("electrons per DN"), "{e}");
    let e = run(&["--sim-ir-noise", "10", "--out", &out]);
    assert!(e.contains("--sim-ir-noise") && e.contains("two numbers"), "{e}");
    // A script whose first touch falls inside the background frames.
    let script = dir.path().join("early.toml");
    std::fs::write(&script, "[[event]]\nstart_s = 0.1\nend_s = 0.5\nat_mm = [0, 0]\npose = \"touch\"\n").unwrap();
    let e = run(&["--script", script.to_str().unwrap(), "--out", &out]);
    assert!(e.contains("background"), "{e}");
    // A touch map that is none, and one of another target (its point is not on the plane).
    let e = run(&["--touch-map", script.to_str().unwrap(), "--out", &out]);
    assert!(e.contains("--touch-map") && e.contains("early.toml"), "{e}");
    let mut map = reports::TouchabilityReport {
        rig: "paper-plane".into(),
        step_mm: 10.0,
        cameras: vec![[0.0; 3]],
        leds: 120,
        segments: Vec::new(),
        points: vec![reports::TouchPoint {
            at_mm: [5.0, 5.0, -250.0],
            face: 0,
            segment: Some("target".into()),
            class: reports::TouchClass::Touchable,
            cameras: Vec::new(),
            area_mm2: 100.0,
        }],
        check: Vec::new(),
        agreement: None,
        seed: 1,
        noisy_frames: 6,
        renders: 2,
        sensor: None,
        map_seconds: 1.0,
    };
    let map_path = dir.path().join("touchability.json");
    std::fs::write(&map_path, serde_json::to_string(&map).unwrap()).unwrap();
    let e = run(&["--touch-map", map_path.to_str().unwrap(), "--out", &out]);
    assert!(e.contains("--touch-map") && e.contains("another placement"), "{e}");
    map.rig = "paper-bunny".into();
    std::fs::write(&map_path, serde_json::to_string(&map).unwrap()).unwrap();
    let e = run(&["--touch-map", map_path.to_str().unwrap(), "--out", &out]);
    assert!(e.contains("`paper-bunny`, not `paper-plane`"), "{e}");
    // A map of this rig made for another IR sensor than the session's twins: noted, then the
    // run goes on (here to a refused flag).
    let placed = rig::Rig::builtin("paper-plane").unwrap().place().unwrap();
    let caster = geometry::RayCaster::new(&placed.target);
    let (on, _, _) = geometry::surface_under(&caster, &placed.target, 5.0, 5.0).unwrap();
    map.rig = "paper-plane".into();
    map.points[0].at_mm = on.to_array();
    map.sensor = Some([2.5, 3.0]);
    std::fs::write(&map_path, serde_json::to_string(&map).unwrap()).unwrap();
    let e = run(&["--touch-map", map_path.to_str().unwrap(), "--lift-headroom", "0.3", "--out", &out]);
    assert!(e.contains("sensor of 2.5,3") && e.contains("have 10,1") && e.contains("--sim-ir-noise 10,1"), "{e}");
    assert!(e.contains("--lift-shadow"), "{e}");
    // Another rig's calibration.
    let o = app().args(["--rig", "paper-bunny", "--calibration"]).arg(&cal).arg("--out").arg(&out).output().unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && e.contains("made for rig `paper-plane`"), "{e}");
    assert!(!dir.path().join("o").exists(), "a refused run wrote its folder");
}

#[test]
fn ctrl_c_ends_a_session_with_the_projector_black_and_the_report_written() {
    use std::io::{BufRead, BufReader};
    let dir = tempfile::tempdir().unwrap();
    let cal = dir.path().join("calibration.yaml");
    design_calibration("paper-plane").save(&cal).unwrap();
    // The plane's rig with its projector writing every frame it shows as a PNG (the image-sink
    // backend), so that what it was left showing can be read.
    let shown = dir.path().join("shown");
    let rig = dir.path().join("rig.toml");
    let text = std::fs::read_to_string(fixtures::path("rigs/paper-plane.toml")).unwrap();
    std::fs::write(&rig, format!("{text}\n[devices]\nprojector = \"images:{}\"\n", shown.display())).unwrap();
    let out = dir.path().join("session");
    let mut child = app()
        .arg("--rig")
        .arg(&rig)
        .arg("--calibration")
        .arg(&cal)
        // Too few background frames for the noise fit: the given model, said.
        .args(["--sim-quality", "preview", "--background-frames", "2", "--out"])
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // The default script would run about 13 s; the loop is interrupted 2 s after it starts.
    let stderr = child.stderr.take().unwrap();
    let mut lines = BufReader::new(stderr).lines();
    let mut said = Vec::new();
    for line in lines.by_ref() {
        let line = line.unwrap();
        let running = line.starts_with("running on");
        said.push(line);
        if running {
            break;
        }
    }
    assert!(said.last().is_some_and(|l| l.starts_with("running on")), "{said:?}");
    std::thread::sleep(std::time::Duration::from_secs(2));
    let pid = child.id().to_string();
    assert!(Command::new("kill").args(["-INT", &pid]).status().unwrap().success());
    let rest: Vec<String> = lines.map_while(Result::ok).collect();
    let status = child.wait().unwrap();
    assert!(status.success(), "{said:?} {rest:?}");
    let r: reports::SessionReport = reports::read(&out.join("session.json")).unwrap();
    assert!(r.frames > 0 && r.duration_s < 8.0, "{r:?}");
    assert!(r.animation.is_none(), "the animation needs the projector twin");
    assert!(r.ir_cameras[0].noise_from.starts_with("given (no fit"), "{:?}", r.ir_cameras);
    assert!(said.iter().chain(&rest).any(|l| l.contains("keeps the given noise model")), "{said:?} {rest:?}");
    // The last frame the projector showed is black; the ones before it were not.
    let mut frames: Vec<_> = std::fs::read_dir(&shown).unwrap().map(|e| e.unwrap().path()).collect();
    frames.sort();
    assert!(frames.len() >= 3, "{} frames shown", frames.len());
    let lit = |p: &std::path::Path| image::open(p).unwrap().to_rgb8().pixels().filter(|q| q.0 != [0, 0, 0]).count();
    assert_eq!(lit(frames.last().unwrap()), 0);
    assert!(lit(&frames[frames.len() / 2]) > 100_000);
}
