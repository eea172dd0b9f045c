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
    // 20 mm under the plate, the 110 mm bunny crosses it: exit code 2, report but no proxy.
    let o = shadowless()
        .args(["proxy", "--target"])
        .arg(&bunny)
        .args(["--distance-mm", "20", "--rotation-deg", "90,0,0", "--out"])
        .arg(out.path())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stdout));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("distance_mm"), "{stderr}");
    assert!(out.path().join("placement.json").is_file());
    assert!(!out.path().join("proxy.stl").exists());
    // --force writes it anyway.
    let o = shadowless()
        .args(["proxy", "--target"])
        .arg(&bunny)
        .args(["--distance-mm", "20", "--rotation-deg", "90,0,0", "--force", "--out"])
        .arg(out.path())
        .output()
        .unwrap();
    assert!(o.status.success());
    assert!(out.path().join("proxy.stl").is_file());
}

#[test]
fn bad_input_is_a_clear_error_not_a_panic() {
    let out = tempfile::tempdir().unwrap();
    let bad = out.path().join("bad.obj");
    std::fs::write(&bad, "v 0 0 0\nv 1 0 0\nf 1 2 3\n").unwrap();
    let o = shadowless().args(["proxy", "--target"]).arg(&bad).arg("--out").arg(out.path()).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("bad.obj:3") && !stderr.contains("panicked"), "{stderr}");
    let o = shadowless().args(["proxy", "--rig", "no-such-rig", "--out"]).arg(out.path()).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no-such-rig"));
    assert_eq!(std::fs::read_dir(out.path()).unwrap().count(), 1, "nothing written but the input");
}
