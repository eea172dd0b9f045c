//! End-to-end tests of the `shadowless` binary.

#![allow(clippy::unwrap_used)]

use std::process::Command;

fn shadowless() -> Command {
    Command::new(env!("CARGO_BIN_EXE_shadowless"))
}

#[test]
fn proxy_of_the_bunny_rig_end_to_end() {
    let out = tempfile::tempdir().unwrap();
    let rig = fixtures::path("rigs/paper-bunny.toml");
    let o = shadowless().args(["proxy", "--rig"]).arg(&rig).arg("--out").arg(out.path()).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("visible_fraction"), "{stdout}");
    for f in ["proxy.stl", "proxy.obj", "target.stl", "placement.json"] {
        assert!(out.path().join(f).is_file(), "{f} missing");
    }
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.path().join("placement.json")).unwrap()).unwrap();
    assert_eq!(report["passed"], true);
    assert_eq!(report["plate"]["normal"], serde_json::json!([0.0, 0.0, 1.0]));
    assert_eq!(report["plate"]["origin_mm"], serde_json::json!([0.0, 0.0, 0.0]));
    assert_eq!(report["target"]["triangles"], 3674);
    let proxy = geometry::io::load_mesh(&out.path().join("proxy.stl")).unwrap();
    let target = geometry::io::load_mesh(&out.path().join("target.stl")).unwrap();
    assert!(proxy.topology().is_watertight());
    assert!(proxy.signed_volume() > 0.0);
    let (pb, tb) = (proxy.aabb().unwrap(), target.aabb().unwrap());
    assert!((pb.center().z + tb.center().z).abs() < 1e-3, "proxy mirrors the target");
    assert!(pb.min.z > 0.0 && tb.max.z < 0.0);
}

#[test]
fn quick_run_with_a_mesh_and_a_failing_placement() {
    let out = tempfile::tempdir().unwrap();
    let bunny = fixtures::path("bunny.obj");
    let proxy = |force: bool| {
        let mut c = shadowless();
        c.args(["proxy", "--target"]).arg(&bunny).args(["--distance-mm", "20", "--rotation-deg", "90,0,0"]);
        if force {
            c.arg("--force");
        }
        c.arg("--out").arg(out.path()).output().unwrap()
    };
    // 20 mm under the plate, the 110 mm bunny crosses it: exit code 2, the checks printed,
    // nothing written.
    let o = proxy(false);
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stdout));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("distance_mm") && stderr.contains("nothing written"), "{stderr}");
    assert!(String::from_utf8_lossy(&o.stdout).contains("[FAIL]"));
    assert_eq!(std::fs::read_dir(out.path()).unwrap().count(), 0);
    // --force writes it anyway, the report saying it failed.
    assert!(proxy(true).status.success());
    let forced = std::fs::read(out.path().join("placement.json")).unwrap();
    assert!(out.path().join("proxy.stl").is_file());
    // Failing again without --force leaves what the forced run wrote, whole and matching.
    assert_eq!(proxy(false).status.code(), Some(2));
    assert_eq!(std::fs::read(out.path().join("placement.json")).unwrap(), forced);
    assert!(out.path().join("proxy.stl").is_file() && out.path().join("target.stl").is_file());
}

#[test]
fn a_results_folder_is_replaced_whole_and_a_folder_of_other_files_never() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let bunny = fixtures::path("bunny.obj");
    let proxy = |distance: &str, out: &std::path::Path| {
        shadowless()
            .args(["proxy", "--target"])
            .arg(&bunny)
            .args(["--distance-mm", distance, "--out"])
            .arg(out)
            .output()
            .unwrap()
    };
    assert!(proxy("300", &out).status.success());
    std::fs::write(out.join("notes-from-an-earlier-run.txt"), "x").unwrap();
    // The next run replaces the folder: no file of the earlier one is left beside the new.
    assert!(proxy("250", &out).status.success());
    assert!(!out.join("notes-from-an-earlier-run.txt").exists() && out.join("proxy.stl").is_file());
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("placement.json")).unwrap()).unwrap();
    assert_eq!(report["distance_mm"], 250.0, "{report}");
    // A folder that no run wrote (`--out ~/Documents` by mistake) is refused before any work,
    // and nothing in it changes.
    let mine = dir.path().join("documents");
    std::fs::create_dir(&mine).unwrap();
    std::fs::write(mine.join("thesis.tex"), "years of work").unwrap();
    let o = proxy("300", &mine);
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("--out") && e.contains("thesis.tex") && e.contains("new or empty folder"), "{e}");
    assert_eq!(std::fs::read_dir(&mine).unwrap().count(), 1);
    // A folder named like a built-in rig in the working directory does not hide it, and a
    // mistyped name lists the built-in ones.
    std::fs::create_dir(dir.path().join("paper-plane")).unwrap();
    let o = shadowless()
        .current_dir(dir.path())
        .args(["proxy", "--rig", "paper-plane", "--out", "plane"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = shadowless()
        .current_dir(dir.path())
        .args(["proxy", "--rig", "paper-plain", "--out", "plain"])
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.code() == Some(1) && e.contains("paper-plane, paper-bunny"), "{e}");
    std::fs::remove_dir(dir.path().join("paper-plane")).unwrap();
    std::fs::remove_dir_all(dir.path().join("plane")).unwrap();
    // `--out` naming a file.
    let o = proxy("300", &mine.join("thesis.tex"));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.code() == Some(1) && e.contains("not a folder"), "{e}");
    // No staging folder is left behind by any of it.
    let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(left.len(), 2, "{left:?}");
}

#[test]
fn meaningless_values_and_unused_options_are_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let bunny = fixtures::path("bunny.obj");
    let b = bunny.to_str().unwrap();
    for (args, code, says) in [
        (&["proxy", "--target", b, "--distance-mm", "1e300"][..], 1, "target.distance_mm = 1e300"),
        (&["proxy", "--target", b, "--rotation-deg", "1e308,0,0"][..], 1, "within -360..=360"),
        // A negative distance reaches the check (the argument parser used to take it for a flag).
        (&["proxy", "--target", b, "--distance-mm", "-300"][..], 1, "target.distance_mm = -300"),
        (&["mask", "--rig", "paper-plane", "--element-mm", "1e6"][..], 1, "flux.element_mm = 1000000.0"),
        // 9 m under the paper's plate: a plate 3 deg wide seen from the target.
        (&["proxy", "--target", b, "--distance-mm", "9000"][..], 2, "plate_aperture"),
        (&["simulate", "--experiment", "table1", "--pixels", "20000"][..], 1, "--pixels 20000"),
        (&["simulate", "--experiment", "table1", "--pixels", "0"][..], 1, "16 to 4096"),
        (&["simulate", "--experiment", "table1", "--element-mm", "1e6"][..], 1, "flux.element_mm = 1000000.0"),
        (&["simulate", "--experiment", "table1", "--content", b][..], 1, "--content is for fig8 and appearance"),
        (&["simulate", "--experiment", "hand", "--plate-samples", "8"][..], 1, "`hand` does not use it"),
        (&["simulate", "--experiment", "fig8", "--content", "nope.png"][..], 1, "--content nope.png: no such file"),
        (&["touch-eval", "--rig", "paper-plane", "no-such-rig"][..], 1, "no-such-rig"),
        (&["touch-eval", "--scatter-mm", "nan"][..], 1, "scatter_mm = NaN"),
        (&["touch-eval", "--touches", "0"][..], 1, "at least 1 touch"),
        (&["touch-eval", "--points-per-segment", "0"][..], 1, "points_per_segment = 0"),
        (&["touch-eval", "--rig", "paper-bunny", "--segments", "nope.json"][..], 1, "--segments nope.json"),
        (&["touch-eval", "--sim-ir-noise", "0,1"][..], 1, "--sim-ir-noise"),
        (&["touchability", "--step-mm", "0"][..], 1, "step_mm = 0"),
        (&["touchability", "--plate-samples", "0"][..], 1, "plate_samples = 0"),
        (&["touchability", "--rig", "no-such-rig"][..], 1, "no-such-rig"),
        (&["touchability", "--rig", "paper-bunny", "--segments", "nope.json"][..], 1, "--segments nope.json"),
    ] {
        let o = shadowless().args(args).arg("--out").arg(&out).output().unwrap();
        let text = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
        assert_eq!(o.status.code(), Some(code), "{args:?}: {text}");
        assert!(text.contains(says) && !text.contains("panicked"), "{args:?}: {text}");
        // Refused up front: nothing written, and no study or experiment begun (each prints a
        // line when it ends: `touch-eval on rig ...`, `... s; wrote ...`, `  wrote ...`).
        assert!(!out.exists(), "{args:?}: {text}");
        assert!(
            !text.contains("touch-eval on rig") && !text.contains("; wrote ") && !text.contains("  wrote "),
            "{args:?}: {text}"
        );
    }
    // One line, its cause said once (it was said two or three times, the source's text after
    // the message that already quoted it).
    let o = shadowless().args(["proxy", "--target", "nope.obj", "--out"]).arg(&out).output().unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert_eq!(e.matches("os error 2").count(), 1, "{e}");
    assert!(e.trim().starts_with("error: ") && e.contains("nope.obj") && e.trim().lines().count() == 1, "{e}");
    // A missing --segments file is found before the experiment (it used to be found after it).
    let o = shadowless()
        .args(["simulate", "--experiment", "ir", "--segments", "nope.json", "--touch-segment", "ears", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert_eq!(e.trim(), "error: --segments nope.json: no such file");
}

const SMALL_RIG: &str = "name = \"small\"\n[plate]\nsize_mm = [120.0, 120.0]\n[target]\nbuiltin = \"square-50\"\ndistance_mm = 75.0\nrotation_deg = [45.0, 0.0, 0.0]\n[checks]\nworking_volume_mm = [60.0, 60.0, 60.0]\n";

#[test]
fn mask_end_to_end_on_a_small_rig() {
    let dir = tempfile::tempdir().unwrap();
    let rig = dir.path().join("small.toml");
    std::fs::write(&rig, SMALL_RIG).unwrap();
    let out = dir.path().join("out");
    let o =
        shadowless().args(["mask", "--rig"]).arg(&rig).args(["--element-mm", "4", "--out"]).arg(&out).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["mask.json", "rho.png", "energy.svg", "mask-600dpi.png", "mask-print.pdf", "mask-cut.svg"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let m: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("mask.json")).unwrap()).unwrap();
    let lambda = m["lambda"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&lambda));
    assert_eq!(m["curve"].as_array().unwrap().len(), 101);
    assert!(m["energy"].as_f64().unwrap() < 1.0);
    assert_eq!(m["meta"]["plate"]["size_mm"], serde_json::json!([120.0, 120.0]));
    // With a content image and a fixed lambda.
    let o = shadowless()
        .args(["mask", "--rig"])
        .arg(&rig)
        .args(["--element-mm", "4", "--lambda", "0.5", "--content"])
        .arg(fixtures::path("natural/camera.png"))
        .arg("--out")
        .arg(dir.path().join("cam"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("cam/mask.json")).unwrap()).unwrap();
    assert_eq!(m["lambda"].as_f64(), Some(0.5));
}

#[test]
fn mask_bad_input_is_named_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let rig = dir.path().join("small.toml");
    std::fs::write(&rig, SMALL_RIG).unwrap();
    let out = dir.path().join("out");
    let o =
        shadowless().args(["mask", "--rig"]).arg(&rig).args(["--lambda", "1.5", "--out"]).arg(&out).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--lambda"));
    let o = shadowless()
        .args(["mask", "--rig"])
        .arg(&rig)
        .args(["--content", "no-such-image.png", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no-such-image.png"));
    // A black content image is the image's fault, not the rig's ("does the target face the
    // plate?" was said).
    let black = dir.path().join("black.png");
    base::png::write_gray8(&black, 32, 32, &[0; 32 * 32]).unwrap();
    let o = shadowless()
        .args(["mask", "--rig"])
        .arg(&rig)
        .arg("--content")
        .arg(&black)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("black.png") && e.contains("black everywhere") && !e.contains("face the plate"), "{e}");
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, SMALL_RIG.replace("size_mm = [120.0, 120.0]", "size_mm = [120.0, 120.0]\npitch_mm = 0.0"))
        .unwrap();
    let o = shadowless().args(["mask", "--rig"]).arg(&bad).arg("--out").arg(&out).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("plate.pitch_mm"));
    assert!(!out.exists(), "nothing written");
}

#[test]
fn simulate_table1_and_hand_on_a_small_rig() {
    let dir = tempfile::tempdir().unwrap();
    let rig = dir.path().join("small.toml");
    std::fs::write(&rig, SMALL_RIG).unwrap();
    for exp in ["table1", "hand"] {
        let out = dir.path().join(exp);
        let o = shadowless()
            .args(["simulate", "--rig"])
            .arg(&rig)
            .args(["--experiment", exp, "--element-mm", "4", "--node-stride", "2", "--pixels", "64", "--out"])
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{exp}: {}", String::from_utf8_lossy(&o.stderr));
    }
    let t: reports::Table1Report = reports::read(&dir.path().join("table1/table1.json")).unwrap();
    // Normal projection: white is 1 by definition of the unit, and with no ambient light its
    // contrast is the projector's 1 / black level (0.002: 500:1).
    assert!((t.normal.peak_luminance - 1.0).abs() < 0.02, "{t:?}");
    assert!((t.normal.ansi_contrast / 500.0 - 1.0).abs() < 0.05, "{t:?}");
    // Through the plate less light arrives than by direct projection, and the mask, which only
    // blocks light, takes more away and raises the contrast.
    assert!(t.no_mask.peak_luminance < 1.0 && t.mask.peak_luminance < t.no_mask.peak_luminance, "{t:?}");
    assert!(t.mask.ansi_contrast > t.no_mask.ansi_contrast, "{t:?}");
    let h: reports::HandReport = reports::read(&dir.path().join("hand/hand.json")).unwrap();
    // The hand's hard shadow keeps little of normal projection's light; the plate lights the
    // region from its whole area, so more is kept there.
    let r = h.shadow_retention;
    assert!(h.shadow_region_mm2 > 0.0 && r.normal < 0.2 && r.no_mask > r.normal + 0.2, "{h:?}");
}

#[test]
fn simulate_fig6_the_50mm_mask_removes_stray_light_in_the_50mm_region_only() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("fig6");
    let o = shadowless()
        .args([
            "simulate",
            "--rig",
            "paper-plane",
            "--experiment",
            "fig6",
            "--element-mm",
            "4",
            "--node-stride",
            "8",
            "--pixels",
            "64",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("fig6.json")).unwrap()).unwrap();
    let c = v["conditions"].as_array().unwrap();
    let get = |i: usize, k: &str| c[i][k].as_f64().unwrap();
    // [no_mask, mask200, mask50]
    assert!(
        get(1, "stray_inside_50mm") + get(1, "stray_outside_50mm")
            < 0.01 * (get(0, "stray_inside_50mm") + get(0, "stray_outside_50mm"))
    );
    assert!(get(2, "stray_inside_50mm") < 0.1 * get(0, "stray_inside_50mm"));
    assert!(get(2, "stray_outside_50mm") > 0.5 * get(0, "stray_outside_50mm"));
    assert!(out.join("fig6-rho.png").is_file() && out.join("fig6-mask50.png").is_file());
}

fn simulate(rig: &std::path::Path, experiment: &str, out: &std::path::Path, extra: &[&str]) -> serde_json::Value {
    let o = shadowless()
        .args(["simulate", "--rig"])
        .arg(rig)
        .args(["--experiment", experiment, "--element-mm", "4", "--node-stride", "8", "--pixels", "64"])
        .args(extra)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{experiment}: {}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&std::fs::read(out.join(format!("{experiment}.json"))).unwrap()).unwrap()
}

#[test]
fn simulate_ir_psf_fig9_and_appearance_write_their_figures() {
    let dir = tempfile::tempdir().unwrap();
    let rig = dir.path().join("small.toml");
    std::fs::write(&rig, SMALL_RIG).unwrap();
    let out = dir.path().join("out");
    // IR: three frames, the truth of both fingers seen by the camera.
    let ir = simulate(&rig, "ir", &out, &["--plate-samples", "8"]);
    for f in ["ir-background.png", "ir-touch.png", "ir-hover.png", "ir-touch-sobel.png"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let truth = ir["frames"][0]["truth"].as_array().unwrap();
    assert_eq!(truth.len(), 2);
    assert!(truth.iter().all(|t| t["pixel"].is_array() && t["touching"] == true));
    assert!(ir["seconds_per_frame"].as_f64().unwrap() > 0.0);
    // PSF: 25 dots, blurs of the order of a mirror height.
    let psf = simulate(&rig, "psf", &out, &[]);
    assert_eq!(psf["dots"].as_array().unwrap().len(), 25);
    let (lo, hi) = (psf["rms_min_mm"].as_f64().unwrap(), psf["rms_max_mm"].as_f64().unwrap());
    assert!(lo > 0.1 && hi < 5.0 && lo <= hi, "{lo} .. {hi}");
    assert!(out.join("psf-kernels.png").is_file());
    // Fig. 9: the nine images, never better than their optimum.
    let images = fixtures::path("natural");
    let fig9 = simulate(&rig, "fig9", &out, &["--images", images.to_str().unwrap()]);
    let rows = fig9["images"].as_array().unwrap();
    assert_eq!(rows.len(), 9);
    for r in rows {
        let (u, o) = (r["universal_energy"].as_f64().unwrap(), r["optimal_energy"].as_f64().unwrap());
        assert!(u >= o - 1e-9, "{r}");
    }
    assert!(out.join("fig9-energy.svg").is_file() && out.join("fig9-universal.png").is_file());
    // Appearance: the surface image, the camera view, the preview with its fidelity.
    let content = fixtures::path("natural/astronaut.png");
    let app = simulate(&rig, "appearance", &out, &["--content", content.to_str().unwrap()]);
    assert_eq!(app["size"], 64);
    let ratio = app["preview"]["total_flux_ratio"].as_f64().unwrap();
    // The preview samples the content every 8 mm: on a 50 mm square that shifts the astronaut's
    // total light by about 10 % (0.8 % on the paper's 200 mm plane).
    assert!((ratio - 1.0).abs() < 0.15, "the preview keeps about the energy: {ratio}");
    for f in ["appearance.png", "appearance-camera.png", "appearance-preview.png"] {
        assert!(out.join(f).is_file(), "{f}");
    }
}

#[test]
fn touch_eval_on_the_paper_plane_reports_accuracy_and_hovers() {
    // The paper's plane at coarse settings (one touch per point, 8 x 8 plate samples). The
    // detector's threshold is in DN per pixel, so it suits the paper's camera framing; a small
    // rig framed closer shows the same edges over more pixels.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("eval");
    let o = shadowless()
        .args(["touch-eval", "--rig", "paper-plane", "--touches", "1", "--plate-samples", "8", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("touch-eval.json")).unwrap()).unwrap();
    let r = &v["rigs"][0];
    for k in ["mean_error_mm", "sd_error_mm", "mean_error_px", "sd_error_px", "recall", "hover_false_positive_rate"] {
        assert!(r[k].is_number(), "{k}: {r}");
    }
    assert_eq!(r["mapping"], "homography", "the square is planar");
    assert!(r["recall"].as_f64().unwrap() >= 0.5, "{r}");
    assert!(r["mean_error_mm"].as_f64().unwrap() < 7.6, "better than the paper: {r}");
    assert!(out.join("paper-plane/stages/7-blobs.png").is_file());
    // The noise measured from the background's frames is the simulated camera's (photon
    // transfer against the camera model; the fit sees only the frames).
    let noise = &r["camera_noise"];
    let (fit, truth) = (&noise["fitted"], &noise["simulated"]);
    let ratio = fit["electrons_per_dn"].as_f64().unwrap() / truth["electrons_per_dn"].as_f64().unwrap();
    assert!((ratio - 1.0).abs() < 0.1, "{noise}");
    assert!((fit["read_dn"].as_f64().unwrap() - truth["read_dn"].as_f64().unwrap()).abs() < 0.5, "{noise}");
}

/// Render board poses as a camera would record them into `dir` in the common capture layout
/// (`capture_N/graycode_NN.png`): a 640 x 512 camera (half the default's resolution), the
/// default 1366 x 768 projector, Gray step 4. Returns the camera's and projector's true fx.
/// The paper-bunny rig with two IR cameras: the default one and one turned 180 deg about the
/// vertical through the proxy's centre.
const TWO_CAMERA_BUNNY: &str = "name = \"two-cameras\"\n[target]\nbuiltin = \"bunny\"\ndistance_mm = 300.0\nrotation_deg = [90.0, 0.0, 0.0]\n\
[[ir_camera]]\nposition_mm = [267.38, -364.64, 38.94]\nlook_at_mm = [0.06, -0.08, 299.94]\nhfov_deg = 22.86\n\
[[ir_camera]]\nposition_mm = [-267.38, 364.64, 38.94]\nlook_at_mm = [-0.06, 0.08, 299.94]\nhfov_deg = 22.86\n";

#[test]
fn touch_eval_per_segment_through_two_cameras() {
    // Coarse (2 points a segment, one touch and one hover each, 6 x 6 plate samples): the
    // report's bookkeeping per segment and per camera, on frames of both cameras.
    let dir = tempfile::tempdir().unwrap();
    let rig = dir.path().join("two.toml");
    std::fs::write(&rig, TWO_CAMERA_BUNNY).unwrap();
    let out = dir.path().join("eval");
    let o = shadowless()
        .args(["touch-eval", "--touches", "1", "--plate-samples", "6", "--points-per-segment", "2", "--rig"])
        .arg(&rig)
        .arg("--segments")
        .arg(fixtures::path("segments/bunny.json"))
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{text}{}", String::from_utf8_lossy(&o.stderr));
    assert!(text.contains("fused over 2 IR cameras") && text.contains("camera 1 alone"), "{text}");
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("touch-eval.json")).unwrap()).unwrap();
    let r = &v["rigs"][0];
    let names: Vec<&str> = r["segments"].as_array().unwrap().iter().map(|s| s["segment"].as_str().unwrap()).collect();
    assert_eq!(names, ["body", "head", "ears"], "{r}");
    for s in r["segments"].as_array().unwrap() {
        assert_eq!(
            (s["points"].as_u64(), s["touches"].as_u64(), s["hovers"].as_u64()),
            (Some(2), Some(2), Some(2)),
            "{s}"
        );
        // Found touches are at most those of the two cameras alone together.
        let alone: u64 = (0..2)
            .map(|k| {
                r["per_camera"][k]["segments"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .find(|c| c["segment"] == s["segment"])
                    .unwrap()["detected"]
                    .as_u64()
                    .unwrap()
            })
            .sum();
        assert!(s["detected"].as_u64().unwrap() <= alone, "{s} against {alone}");
    }
    assert_eq!(r["per_camera"].as_array().unwrap().len(), 2);
    assert_eq!(r["points"], 6);
    // Every frame gives the fused touches and the segment it was on; the first camera's
    // example frames are written under the rig's folder, the second's under camera-1/.
    for sample in r["samples"].as_array().unwrap() {
        assert!(sample["fused_mm"].is_array() && sample["segment"].is_string(), "{sample}");
    }
    assert!(
        out.join("two-cameras/background.png").is_file() && out.join("two-cameras/camera-1/background.png").is_file()
    );
    assert_eq!(v["per_segment"][0]["segments"].as_array().unwrap().len(), 3);
}

fn render_procam_captures(dir: &std::path::Path, poses: usize) -> (f64, f64) {
    use simrig::{IrCamera, ProcamSurface, ProcamView, Projector, ProjectorImage};
    let rig = rig::Rig::builtin("paper-plane").unwrap();
    let placed = rig.place().unwrap();
    let projector = Projector::for_proxy(&placed.proxy).unwrap();
    let mut cam = rig::default_camera(&placed.proxy).unwrap();
    (cam.width, cam.height, cam.fx, cam.fy, cam.cx, cam.cy) =
        (640, 512, cam.fx / 2.0, cam.fy / 2.0, cam.cx / 2.0, cam.cy / 2.0);
    let board = calibration::Board::default();
    let gray = calibration::GrayCode::new(1366, 768, 4).unwrap();
    let aim = placed.proxy.aabb().unwrap().center();
    for (k, pose) in simrig::board_poses(&cam, &projector.pinhole, &board, aim, poses, 7).iter().enumerate() {
        let mut view =
            ProcamView::new(&IrCamera::with_pinhole(cam), &projector, ProcamSurface::Board(&board, *pose), 2, 0.02)
                .unwrap();
        view.auto_expose(230.0);
        let folder = dir.join(format!("capture_{k}"));
        for f in 0..gray.frame_count() {
            let values = gray.frame(f).iter().map(|&v| v as f32 / 255.0).collect();
            let frame = view.frame(&ProjectorImage { width: 1366, height: 768, values }, (k * 100 + f) as u64);
            base::png::write_gray8(&folder.join(format!("graycode_{f:02}.png")), 640, 512, &frame).unwrap();
        }
    }
    (cam.fx, projector.pinhole.fx)
}

#[test]
fn calibrate_procam_from_saved_captures_and_a_failed_run_keeps_the_last_results() {
    let dir = tempfile::tempdir().unwrap();
    let captures = dir.path().join("captures");
    let (camera_fx, projector_fx) = render_procam_captures(&captures, 4);
    let out = dir.path().join("procam");
    let procam = |extra: &[&str]| {
        shadowless()
            .args(["calibrate", "procam", "--captures"])
            .arg(&captures)
            .args(["--board-corners", "9x6", "--square-mm", "20", "--gray-step", "4", "--out"])
            .arg(&out)
            .args(extra)
            .output()
            .unwrap()
    };
    let o = procam(&["--projector-size", "1366x768"]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("4 of 4 poses used"), "{stdout}");
    let cal = calibration::Calibration::load(&out.join("calibration.yaml")).unwrap();
    let (cfx, pfx) = (cal.stereo.camera.matrix[0][0], cal.stereo.projector.matrix[0][0]);
    assert!((cfx / camera_fx - 1.0).abs() < 0.01, "camera fx {cfx} against {camera_fx}");
    assert!((pfx / projector_fx - 1.0).abs() < 0.01, "projector fx {pfx} against {projector_fx}");
    assert_eq!(cal.stereo.projector.size, [1366, 768]);
    let report: reports::ProcamReport =
        serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(report.poses.len(), 4);
    for p in &report.poses {
        assert!(p.projector_corners >= 40 && p.projector_rms_px.is_some(), "{p:?}");
        assert!(out.join(&p.picture).is_file());
    }
    eprintln!(
        "stereo {:.3}, camera {:.3}, projector {:.3} px RMS; fx {cfx:.2} / {camera_fx:.2}, {pfx:.2} / {projector_fx:.2}",
        report.stereo_rms_px, report.camera_reprojection_rms_px, report.projector_reprojection_rms_px
    );
    // A camera pixel spans about 3.4 projector pixels here: 1 px of both is a fifth of a
    // camera pixel on the projector's side.
    assert!(report.stereo_rms_px < 1.0, "{}", report.stereo_rms_px);
    // The nodes other tools read, in OpenCV's FileStorage.
    let yaml = std::fs::read_to_string(out.join("calibration.yaml")).unwrap();
    for node in [
        "camera_matrix",
        "camera_distortion",
        "projector_matrix",
        "projector_distortion",
        "rotation",
        "translation",
        "image_size",
        "projector_size",
        "rms",
    ] {
        assert!(yaml.contains(&format!("{node}:")), "{node} missing");
    }

    // A wrong projector size fails before any work, names the folder, and leaves the results.
    let o = procam(&["--projector-size", "1024x768"]);
    assert_eq!(o.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("capture_0") && stderr.contains("--projector-size"), "{stderr}");
    assert_eq!(std::fs::read_to_string(out.join("calibration.yaml")).unwrap(), yaml);
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2, "no partial folder left behind");
    // The camera held at intrinsics of another resolution: refused by name.
    let k = dir.path().join("camera.json");
    std::fs::write(&k, r#"{"camera": {"P": [700, 0, 320, 0, 700, 240, 0, 0, 1], "distortion": [0, 0, 0, 0, 0], "width": 1280, "height": 960}}"#).unwrap();
    let o = procam(&["--projector-size", "1366x768", "--camera-intrinsics", k.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && stderr.contains("1280x960") && stderr.contains("640x512"), "{stderr}");
    assert_eq!(std::fs::read_to_string(out.join("calibration.yaml")).unwrap(), yaml);
    // --out naming a file is refused before any work.
    let file = dir.path().join("camera.json");
    let o = shadowless()
        .args(["calibrate", "procam", "--captures"])
        .arg(&captures)
        .args(["--projector-size", "1366x768", "--board-corners", "9x6", "--square-mm", "20", "--out"])
        .arg(&file)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && stderr.contains("--out") && stderr.contains("not a folder"), "{stderr}");
    // Options of the rig calibration do not mix with the captures'.
    let o = shadowless().args(["calibrate", "--poses", "4", "procam", "--captures", "x"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
}

/// A calibration of `rig_name` that holds its design camera and projector exactly.
fn design_calibration(rig_name: &str) -> calibration::Calibration {
    let rig = rig::Rig::builtin(rig_name).unwrap();
    let placed = rig.place().unwrap();
    let p = simrig::Projector::for_proxy(&placed.proxy).unwrap().pinhole;
    let c = rig::default_camera(&placed.proxy).unwrap();
    calibration::Calibration::of_poses(&p, &c, Some(&rig.name))
}

#[test]
fn render_with_a_calibration_and_the_calibrations_that_do_not_fit() {
    let dir = tempfile::tempdir().unwrap();
    let cal_path = dir.path().join("calibration.yaml");
    design_calibration("paper-plane").save(&cal_path).unwrap();
    let content = fixtures::path("natural/astronaut.png");
    let render = |cal: &std::path::Path, rig: &str, content: &std::path::Path, out: &std::path::Path| {
        shadowless()
            .args(["render", "--rig", rig, "--calibration"])
            .arg(cal)
            .arg("--content")
            .arg(content)
            .arg("--out")
            .arg(out)
            .output()
            .unwrap()
    };
    let out = dir.path().join("render");
    let o = render(&cal_path, "paper-plane", &content, &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["projector.png", "target.png", "content.png"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let img = image::open(out.join("projector.png")).unwrap().to_rgb8();
    assert_eq!((img.width(), img.height()), (1366, 768));
    // `--show` puts it on the rig's projector (here its simulated twin) and waits for Enter.
    let o = shadowless()
        .args(["render", "--rig", "paper-plane", "--show", "--calibration"])
        .arg(&cal_path)
        .arg("--content")
        .arg(&content)
        .arg("--out")
        .arg(dir.path().join("shown"))
        .stdin(std::process::Stdio::null())
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success() && e.contains("shown on sim"), "{e}");
    let lit = img.pixels().filter(|p| p.0 != [0, 0, 0]).count();
    assert!(lit > 1366 * 768 / 20, "{lit} projector pixels lit");

    // Each misfit is refused with its file, the reason and the fix, before any output.
    let fresh = dir.path().join("fresh");
    let o = render(&cal_path, "paper-bunny", &content, &fresh);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && e.contains("made for rig `paper-plane`, not `paper-bunny`"), "{e}");
    let o = render(&cal_path, "paper-plane", &dir.path().join("nope.png"), &fresh);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && e.contains("nope.png"), "{e}");
    let o = render(&dir.path().join("none.yaml"), "paper-plane", &content, &fresh);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && e.contains("none.yaml") && e.contains("shadowless calibrate"), "{e}");
    // A calibration from `calibrate procam` has no pose in the plate frame.
    let mut loose = design_calibration("paper-plane");
    loose.camera_in_plate = None;
    let loose_path = dir.path().join("loose.yaml");
    loose.save(&loose_path).unwrap();
    let o = render(&loose_path, "paper-plane", &content, &fresh);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && e.contains("no pose in the plate frame"), "{e}");
    std::fs::write(&loose_path, "%YAML:1.0\n---\ncamera_matrix: 3\n").unwrap();
    let o = render(&loose_path, "paper-plane", &content, &fresh);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && e.contains("loose.yaml"), "{e}");
    // `--show` on a projector of another resolution than the calibration's (the rig's
    // simulated projector is 1366 x 768).
    let mut other = design_calibration("paper-plane");
    other.stereo.projector.size = [1280, 720];
    let other_path = dir.path().join("other.yaml");
    other.save(&other_path).unwrap();
    let o = shadowless()
        .args(["render", "--rig", "paper-plane", "--show", "--calibration"])
        .arg(&other_path)
        .arg("--content")
        .arg(&content)
        .arg("--out")
        .arg(&fresh)
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && e.contains("made for a 1280x720 projector") && e.contains("1366x768"), "{e}");
    assert!(!fresh.join("projector.png").exists());
}

#[test]
fn calibrate_refuses_impossible_settings_before_capturing() {
    let out = tempfile::tempdir().unwrap();
    for (args, says) in [
        (&["--poses", "2"][..], "at least 3 board poses"),
        (&["--board-corners", "9x7"][..], "one count odd and one even"),
        (&["--board-corners", "nine"][..], "COLSxROWS"),
        (&["--square-mm", "-3"][..], "square_mm"),
        (&["--gray-step", "0"][..], "gray step"),
        (&["--sim-proxy-shift-mm", "1,2"][..], "x,y,z"),
        (&["--sim-proxy-shift-mm", "-1,0,90"][..], "within 50 mm"),
        (&["--rig", "paper-plain"][..], "paper-plain"),
    ] {
        let o = shadowless().arg("calibrate").args(args).arg("--out").arg(out.path()).output().unwrap();
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {e}");
        assert!(e.contains(says), "{args:?}: {e}");
        assert!(!e.contains("panicked"), "{e}");
    }
    assert_eq!(std::fs::read_dir(out.path()).unwrap().count(), 0, "nothing written");
}

#[test]
fn compensate_writes_the_projector_image_and_its_metrics_and_refuses_misfits_before_work() {
    let dir = tempfile::tempdir().unwrap();
    let cal_path = dir.path().join("calibration.yaml");
    design_calibration("paper-plane").save(&cal_path).unwrap();
    let content = fixtures::path("natural/chelsea.png");
    let compensate = |extra: &[&str], content: &std::path::Path, out: &std::path::Path| {
        shadowless()
            .args(["compensate", "--element-mm", "4", "--node-stride", "8", "--frames", "2"])
            .args(extra)
            .arg("--content")
            .arg(content)
            .arg("--out")
            .arg(out)
            .output()
            .unwrap()
    };
    let out = dir.path().join("comp");
    let cal = cal_path.to_str().unwrap();
    let o = compensate(&["--rig", "paper-plane", "--calibration", cal], &content, &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: reports::CompensateReport =
        serde_json::from_slice(&std::fs::read(out.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(report.images.len(), 1);
    let row = &report.images[0];
    assert!(row.compensated.psnr_db > row.uncompensated.psnr_db, "{row:?}");
    assert!(report.gain > 0.0 && row.ms_per_frame > 0.0);
    for f in ["chelsea-projector.png", "chelsea-compare.png", "chelsea-target-compensated.png"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let img = image::open(out.join("chelsea-projector.png")).unwrap().to_rgb8();
    assert_eq!((img.width(), img.height()), (1366, 768));

    // Misfits are refused with the reason, and nothing is written.
    let fresh = dir.path().join("fresh");
    let o = compensate(&["--rig", "paper-bunny", "--calibration", cal], &content, &fresh);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && e.contains("made for rig `paper-plane`, not `paper-bunny`"), "{e}");
    let o = compensate(&["--rig", "paper-plane"], &dir.path().join("nope.png"), &fresh);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && e.contains("nope.png"), "{e}");
    let o = compensate(&["--rig", "paper-plane", "--iterations", "0"], &content, &fresh);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && e.contains("iterations"), "{e}");
    assert!(!fresh.exists(), "a refused run writes nothing");
}

#[test]
fn touchability_maps_the_paper_plane_and_agrees_with_touch_eval() {
    // The paper's plane, touched everywhere at the default settings (touch-eval: recall 1.00,
    // no hover taken), on a coarse map (20 mm) and a coarse gather; the check runs touch-eval's
    // 9 plane points on full frames with camera noise.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("map");
    let o = shadowless()
        .args(["touchability", "--rig", "paper-plane", "--step-mm", "20", "--plate-samples", "8", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{text}{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("touchability.json")).unwrap()).unwrap();
    let s = &v["segments"][0];
    assert_eq!(s["segment"], "target", "{s}");
    // The plate sees the whole upper face of the square (200 x 200 mm, its sides aside).
    assert!(s["seen_by_plate_mm2"].as_f64().unwrap() > 35_000.0, "{s}");
    let share = s["touchable_fraction"].as_f64().unwrap();
    assert!(share > 0.6, "the plane is touchable over most of it: {s}");
    // The prediction against the detector on full noisy frames.
    let check = v["check"].as_array().unwrap();
    assert_eq!(check.len(), 9, "{v}");
    let agreement = v["agreement"]["agreement"].as_f64().unwrap();
    assert!(agreement >= 0.75, "{}", v["agreement"]);
    // The coloured mesh reads back with the target's faces, and the picture is written.
    let mesh = geometry::io::load_mesh(&out.join("touchability.obj")).unwrap();
    assert_eq!(mesh.triangles.len() * 3, mesh.positions.len(), "a face's own three vertices");
    assert!(out.join("touchability.png").is_file());
}

#[test]
fn touchability_optimise_writes_the_rig_it_found_and_that_rig_maps_as_scored() {
    // The paper's plane, very coarse (a 50 mm grid, 4 x 4 plate samples, one camera at most,
    // no check): the bookkeeping of the search, and that the rig file it writes is the rig it
    // scored (mapped again from the file, with that file's own camera noise).
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("search");
    let o = shadowless()
        .args(["touchability", "--rig", "paper-plane", "--optimise", "--max-cameras", "1", "--step-mm", "50"])
        .args(["--plate-samples", "4", "--check-per-segment", "0", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{text}{}", String::from_utf8_lossy(&o.stderr));
    assert!(text.contains("placement search on rig paper-plane") && text.contains("chosen: cameras"), "{text}");
    let rig = rig::Rig::load(&out.join("rig.toml")).unwrap();
    assert_eq!(rig.name, "paper-plane-optimised");
    assert!(rig.ir_camera.is_some() && rig.extra_ir_cameras.is_empty(), "one camera at most");
    let p: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("placement.json")).unwrap()).unwrap();
    let tried = p["tried"].as_array().unwrap();
    let (cameras, options) = (p["cameras"].as_array().unwrap().len(), p["led_options"].as_array().unwrap().len());
    assert_eq!(tried.len(), cameras * options, "every single camera under every LED option: {p}");
    // Every candidate keeps the mounting limits: outside the plate's footprint by 40 mm.
    for c in p["cameras"].as_array().unwrap() {
        let (x, y) = (c["position_mm"][0].as_f64().unwrap(), c["position_mm"][1].as_f64().unwrap());
        assert!(x.abs() >= 284.0 || y.abs() >= 284.0, "{c}");
    }
    let chosen = &tried[p["chosen"].as_u64().unwrap() as usize];
    let least = chosen["least"].as_f64().unwrap();
    assert!(tried.iter().all(|t| t["least"].as_f64().unwrap() <= least + 1e-12), "the best is chosen");
    // The file's map: the share the search scored for it.
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("touchability.json")).unwrap()).unwrap();
    let share = v["segments"][0]["touchable_fraction"].as_f64().unwrap();
    assert!((share - least).abs() <= 0.15, "mapped {share} against scored {least}");
    assert_eq!(v["rig"], "paper-plane-optimised");
    // Where no candidate reaches, as a map beside it.
    assert!(out.join("reachable.png").is_file() && out.join("reachable.obj").is_file());
}
