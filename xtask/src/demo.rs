//! `cargo xtask demo`: the main job on the built-in bunny rig, step by step (the proxy, the mask,
//! a hand over the bunny, the IR camera's frames, the calibration and a texture rendered with it,
//! scripted sessions of the interactive rig (on paper-bunny, and on bunny-touch where its touch
//! map predicts touch works)), written to
//! `<workspace root>/target/demo/` with a summary of each step. The steps whose results do not
//! change between runs (the calibrations, the mask, the hand experiment, the touch map) are
//! skipped when their folder holds what the same binary wrote from the same inputs
//! (`run_cached`); the sessions always run.

use std::path::Path;
use std::process::Command;

use anyhow::{Context, Result, bail};

use crate::ci::{SYSTEM_PACKAGES, ensure_system_packages};
use crate::dirs::{Bin, Dirs};
use crate::util::{cargo, describe, read_json, read_report, run};

/// Build the binaries (run from the target directory), then run each step into
/// `<workspace root>/target/demo/`.
pub fn demo(dirs: &Dirs) -> Result<()> {
    ensure_system_packages(SYSTEM_PACKAGES)?;
    run(cargo().args(["build", "--release", "--package", "shadowless", "--package", "shadowless-interactive"]))?;
    let exe = dirs.release_bin("shadowless", "shadowless");
    let interactive = dirs.release_bin("shadowless-interactive", "shadowless-interactive");
    let out = dirs.results("demo");
    proxy_step(&exe, &out)?;
    mask_step(&exe, &out)?;
    hand_step(&exe, &out)?;
    ir_step(&exe, &out)?;
    calibrate_step(&dirs.root, &exe, &out)?;
    interactive_step(&dirs.root, &exe, &interactive, &out)
}

/// The interactive rig of the paper's Fig. 1c on the simulated bunny, with the calibration just
/// made. Twice: first on `paper-bunny`, the default script (two touches and a hover per
/// segment at points chosen from the geometry alone, a drag and a two-finger touch), through
/// its one IR camera and four LED bars, which find few touches on the bunny (docs/touch-limits.md); then on the built-in
/// `bunny-touch`, the same plate, target and projector with the two IR cameras and LED rings
/// that `shadowless touchability --optimise` found for the bunny (under its map's near look),
/// calibrated (its calibration
/// names its rig), its touch map made, and the session scripted where the map predicts a touch
/// works (`--touch-map`). Each prints its score against the script, its latency and where its
/// animation is. The second fails on a segment its touches never changed, and on a look
/// changed on a hover or where nothing touched.
fn interactive_step(root: &Path, exe: &Bin, app: &Bin, out: &Path) -> Result<()> {
    let calibration = out.join("calibration").join("calibration.yaml");
    println!("  the interactive rig (Fig. 1c), scripted sessions on the simulated bunny:");
    session(root, app, &calibration, "paper-bunny", None, &out.join("session"))?;
    let rig = "bunny-touch";
    let cal = out.join("calibration-touch");
    run_cached(exe.command()?.args(["calibrate", "--rig", rig, "--poses", "8", "--out"]).arg(&cal), &cal)?;
    // The touch map of the placement found for the bunny's touch (10 mm grid; its check
    // against full frames is touchability's own, not rerun here), rendered twice with two
    // jitters of the plate's samples: a point counts where both find the touch, so the session
    // does not hang on its own render matching the map's (docs/touch-limits.md).
    let map_dir = out.join("touch-map");
    run_cached(
        exe.command()?
            .args(["touchability", "--rig", rig])
            .arg("--segments")
            .arg(root.join("fixtures/segments/bunny.json"))
            .args(["--step-mm", "10", "--check-per-segment", "0", "--renders", "2", "--out"])
            .arg(&map_dir),
        &map_dir,
    )?;
    let map: reports::TouchabilityReport = read_report(&map_dir.join("touchability.json"))?;
    let shares: Vec<String> =
        map.segments.iter().map(|s| format!("{} {:.0} %", s.segment, 100.0 * s.touchable_fraction)).collect();
    println!(
        "  bunny-touch's touch map: touchable share of what the plate sees: {} ({})",
        shares.join(", "),
        map_dir.join("touchability.png").display()
    );
    let report =
        session(root, app, &cal.join("calibration.yaml"), rig, Some(&map_dir), &out.join("session-touch-map"))?;
    // The map classes points of every segment touchable: two touches each; then a drag and a
    // two-finger touch where its touchable points cover the way.
    let single = report.script.iter().filter(|e| e.pose == "touch" && e.fingers == 1).count();
    if single != 6 {
        bail!(
            "the session on {rig} scripted {single} one-finger touches from its touch map, not 6 (two on each of body, \
             head and ears): the map found a segment with no touchable point; see {}",
            map_dir.join("touchability.png").display()
        );
    }
    let fate = |e: Option<&reports::ScriptedEvent>| match e {
        None => "not scripted (no room on the map's touchable points)".to_string(),
        Some(e) => format!(
            "on {}, {}",
            e.segment.as_deref().unwrap_or("no segment"),
            if e.changed { "changed it" } else { "missed" }
        ),
    };
    println!(
        "    drag: {}; two fingers at once: {}",
        fate(report.script.iter().find(|e| e.pose == "drag")),
        fate(report.script.iter().find(|e| e.fingers == 2))
    );
    // Where the map says touch works, the loop changed 5 or 6 of the 6 on seven seeds, every
    // segment at least once (docs/interactive.md): a segment never changed is a regression.
    // Counted on the one-finger touches: a drag or two fingers that changed the body must not
    // hide that its touches did not.
    let unchanged: Vec<&str> = report
        .segments
        .iter()
        .map(|s| s.segment.as_str())
        .filter(|name| {
            !report
                .script
                .iter()
                .any(|e| e.pose == "touch" && e.fingers == 1 && e.changed && e.segment.as_deref() == Some(*name))
        })
        .collect();
    if !unchanged.is_empty() {
        bail!(
            "the session on {rig}, scripted where its touch map predicts touch works, changed no look of {} on its \
             touches (every segment changed before: a regression; see docs/interactive.md)",
            unchanged.join(", ")
        );
    }
    // Since the map looks for a hover's blobs and a touch's second blobs within 45 mm across the
    // plate (its far look), none of seeds 1 to 6 changed a look on a hover or off a touch, the
    // demo's seed 1 among them (seed 7 stepped the body twice on a touch the tracker lost and
    // found again: docs/interactive.md).
    if report.hover_changes > 0 || report.false_changes > 0 {
        bail!(
            "the session on {rig}, scripted where its touch map predicts touch works, changed a look {} time(s) on a \
             hover and {} time(s) where nothing touched it (none before, on the demo's seed: a regression; see the \
             events above and docs/interactive.md)",
            report.hover_changes,
            report.false_changes
        );
    }
    Ok(())
}

/// One scripted session of the interactive app on `rig`, scripted by default or, with
/// `touch_map` (a folder of `touchability.json`), where that map predicts touch works.
fn session(
    root: &Path,
    app: &Bin,
    calibration: &Path,
    rig: &str,
    touch_map: Option<&Path>,
    session: &Path,
) -> Result<reports::SessionReport> {
    let mut cmd = app.command()?;
    cmd.args(["--rig", rig, "--calibration"])
        .arg(calibration)
        .arg("--segments")
        .arg(root.join("fixtures/segments/bunny.json"))
        .arg("--scene")
        .arg(root.join("fixtures/scenes/bunny.toml"))
        .arg("--out")
        .arg(session);
    if let Some(m) = touch_map {
        cmd.arg("--touch-map").arg(m.join("touchability.json"));
    }
    run(&mut cmd)?;
    let report: reports::SessionReport = read_report(&session.join("session.json"))?;
    let how = if touch_map.is_some() { "scripted where its touch map predicts touch works" } else { "default script" };
    println!(
        "  session on {rig} ({how}): {} of {} scripted touches changed their segment, {} false changes, {} on hovers; latency p50 {:.2} ms, p99 {:.2} ms",
        report.segment_changes_correct,
        report.touches_scripted,
        report.false_changes,
        report.hover_changes,
        report.latency_ms.p50,
        report.latency_ms.p99
    );
    let per: Vec<String> = report
        .segments
        .iter()
        .map(|s| format!("{} {} of {} ({} hover scripted)", s.segment, s.changes_correct, s.touches_scripted, s.hovers))
        .collect();
    println!("    per segment: {}", per.join(", "));
    if let Some(a) = &report.animation {
        println!("    the target as a viewer sees it, beside the IR frames: {}", session.join(a).display());
    }
    Ok(report)
}

/// Calibrate the simulated bunny rig (a simulated person holds the board), then render a
/// texture onto the bunny with the calibration just made: the projector image and the predicted
/// target beside the content; and calibrate the captures it saved again from disk, as captures
/// of another tool would be (`calibrate procam`).
fn calibrate_step(root: &Path, exe: &Bin, out: &Path) -> Result<()> {
    let cal = out.join("calibration");
    run_cached(exe.command()?.args(["calibrate", "--rig", "paper-bunny", "--poses", "8", "--out"]).arg(&cal), &cal)?;
    let report: reports::CalibrationReport = serde_json::from_value(read_json(&cal.join("report.json"))?)?;
    let content = root.join("fixtures").join("natural").join("astronaut.png");
    let shown = out.join("render");
    run(exe
        .command()?
        .args(["render", "--rig", "paper-bunny", "--calibration"])
        .arg(cal.join("calibration.yaml"))
        .arg("--content")
        .arg(&content)
        .arg("--out")
        .arg(&shown))?;
    println!(
        "  calibration: {} (camera {:.3} px, projector {:.3} px RMS, proxy aligned to {:.3} mm)",
        cal.join("calibration.yaml").display(),
        report.camera_reprojection_rms_px,
        report.projector_reprojection_rms_px,
        report.proxy_alignment_rms_mm
    );
    if let Some(t) = &report.truth {
        println!("    against the simulated truth: projector {:.3} mm, {:.4} deg", t.pose_error_mm, t.pose_error_deg);
    }
    println!(
        "  rendered with it: {} (projector image), {} (predicted target), {} (content)",
        shown.join("projector.png").display(),
        shown.join("target.png").display(),
        shown.join("content.png").display()
    );
    // The captures it saved, calibrated again from disk as another tool's would be.
    let again = out.join("procam");
    run(exe
        .command()?
        .args(["calibrate", "procam", "--captures"])
        .arg(cal.join("captures"))
        .args(["--projector-size", "1366x768", "--gray-step", "2", "--board-corners", "9x6", "--square-mm", "20"])
        .arg("--out")
        .arg(&again))?;
    let procam: reports::ProcamReport = serde_json::from_value(read_json(&again.join("report.json"))?)?;
    println!(
        "  the saved captures calibrated again from disk: {} (stereo {:.3} px RMS, {} poses, pictures in {})",
        again.join("calibration.yaml").display(),
        procam.stereo_rms_px,
        procam.poses.iter().filter(|p| p.skipped.is_none()).count(),
        again.join("poses").display()
    );
    Ok(())
}

/// The bunny's proxy, to print, and its placement report.
fn proxy_step(exe: &Bin, out: &Path) -> Result<()> {
    let bunny = out.join("bunny");
    run(exe.command()?.args(["proxy", "--rig", "paper-bunny", "--out"]).arg(&bunny))?;
    let report = read_json(&bunny.join("placement.json"))?;
    println!();
    println!("demo: the built-in bunny rig (paper-bunny)");
    println!(
        "  proxy to print: {} ({} triangles, {:.0} mm^3)",
        bunny.join("proxy.stl").display(),
        report["proxy"]["triangles"],
        report["proxy"]["volume_mm3"].as_f64().unwrap_or(f64::NAN)
    );
    println!(
        "  placement report: {} (all checks passed: {})",
        bunny.join("placement.json").display(),
        report["passed"]
    );
    Ok(())
}

/// The universal stray-light mask, to print.
fn mask_step(exe: &Bin, out: &Path) -> Result<()> {
    let mask_dir = out.join("bunny-mask");
    run_cached(exe.command()?.args(["mask", "--rig", "paper-bunny", "--out"]).arg(&mask_dir), &mask_dir)?;
    let m: reports::MaskReport = read_report(&mask_dir.join("mask.json"))?;
    println!(
        "  universal mask: lambda* = {:.2}, E = {:.4}, covers {:.1} % of the holes",
        m.lambda,
        m.energy,
        100.0 * m.covered_fraction
    );
    println!("    print at 100 %: {} ({} sheets)", mask_dir.join("mask-print.pdf").display(), m.print.pdf.sheets.len());
    println!("    600 dpi raster: {}", mask_dir.join("mask-600dpi.png").display());
    println!(
        "    ratio map: {}, E(lambda): {}",
        mask_dir.join("rho.png").display(),
        mask_dir.join("energy.svg").display()
    );
    Ok(())
}

/// What the bunny shows with a hand over it.
fn hand_step(exe: &Bin, out: &Path) -> Result<()> {
    let hand_dir = out.join("bunny-hand");
    // Coarser than the defaults (4 mm elements, nodes every 8 holes: about 30 s instead of 3 min).
    run_cached(
        exe.command()?
            .args([
                "simulate",
                "--rig",
                "paper-bunny",
                "--experiment",
                "hand",
                "--element-mm",
                "4",
                "--node-stride",
                "8",
                "--out",
            ])
            .arg(&hand_dir),
        &hand_dir,
    )?;
    let h: reports::HandReport = read_report(&hand_dir.join("hand.json"))?;
    let r = h.shadow_retention;
    println!(
        "  hand over the bunny: light kept in its shadow: normal projection {:.3}, shadowless {:.3}, with the mask {:.3}",
        r.normal, r.no_mask, r.mask
    );
    if let Some(c) = h.compensated {
        println!(
            "    compensated: {:.3} (one closed-loop step; all points turned down to {:.2} of white to make room)",
            c.retention, c.gain
        );
    }

    println!("    images: {}", hand_dir.join("hand-{normal,no_mask,mask}.png").display());
    Ok(())
}

/// What the IR camera sees of a two-finger touch and a hover.
fn ir_step(exe: &Bin, out: &Path) -> Result<()> {
    let ir_dir = out.join("bunny-ir");
    run(exe.command()?.args(["simulate", "--rig", "paper-bunny", "--experiment", "ir", "--out"]).arg(&ir_dir))?;
    let ir: reports::IrReport = read_report(&ir_dir.join("ir.json"))?;
    let touched: Vec<String> = ir
        .frames
        .first()
        .map(|f| f.truth.iter().map(|t| serde_json::to_string(&t.target_mm).unwrap_or_default()).collect())
        .unwrap_or_default();
    println!(
        "  IR frames of a two-finger touch and a hover on the bunny: {} (truth in ir.json: touched at {} mm)",
        ir_dir.join("ir-{touch,hover}.png").display(),
        touched.join(" and ")
    );
    Ok(())
}

/// Run `cmd`, which writes the folder `out`, unless `out` holds what the same command wrote
/// before: the same binary (its bytes, which hold the built-in rigs and fixtures), the same
/// arguments, working directory and environment it sets, and the same bytes of every file named
/// among them (a folder among them other than `out` is an error: its files would not be keyed).
/// Otherwise `out` is removed first, so that a step that writes in place (`calibrate`) leaves
/// no file of an earlier run. The steps that do not change between runs (the calibrations,
/// the mask, the hand experiment, the touch map) then take no time on a second demo. The key is
/// kept beside the folder (`<out>.demo-key`), written after the run succeeds (`base::write_atomic`).
fn run_cached(cmd: &mut Command, out: &Path) -> Result<()> {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    // The program by its path, or found on the PATH as the command would find it.
    let named = Path::new(cmd.get_program());
    let program = if named.components().count() > 1 {
        named.to_path_buf()
    } else {
        std::env::var_os("PATH")
            .and_then(|paths| std::env::split_paths(&paths).map(|d| d.join(named)).find(|p| p.is_file()))
            .with_context(|| format!("cannot find {} on the PATH", named.display()))?
    };
    std::fs::read(&program).with_context(|| format!("cannot read {}", program.display()))?.hash(&mut h);
    for a in cmd.get_args() {
        a.hash(&mut h);
        let p = Path::new(a);
        if p.is_file() {
            std::fs::read(p).with_context(|| format!("cannot read {}", p.display()))?.hash(&mut h);
        } else if p.is_dir() && p != out {
            bail!("run_cached cannot key {} by a folder among its arguments ({})", describe(cmd), p.display());
        }
    }
    cmd.get_current_dir().hash(&mut h);
    for (k, v) in cmd.get_envs() {
        (k, v).hash(&mut h);
    }
    let key = format!("{:016x}\n", h.finish());
    let mut key_file = out.as_os_str().to_owned();
    key_file.push(".demo-key");
    let key_file = std::path::PathBuf::from(key_file);
    if out.is_dir() && std::fs::read_to_string(&key_file).is_ok_and(|k| k == key) {
        eprintln!("$ {} (skipped: {} holds its results, same binary and inputs)", describe(cmd), out.display());
        return Ok(());
    }
    // A run that fails leaves no key, so the next demo runs it again.
    match std::fs::remove_file(&key_file) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            return Err(e).with_context(|| format!("cannot remove {}", key_file.display()));
        }
        _ => {}
    }
    if out.is_dir() {
        std::fs::remove_dir_all(out).with_context(|| format!("cannot remove {} to run it again", out.display()))?;
    }
    run(cmd)?;
    base::write_atomic(&key_file, |w| std::io::Write::write_all(w, key.as_bytes())).map_err(anyhow::Error::msg)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A step that copies `input` to `out/result` and appends a line to `runs` (named by its
    /// environment, not among its arguments: a file there would be keyed) each time it runs.
    fn step(out: &Path, input: &Path, runs: &Path) -> Command {
        let mut cmd = Command::new("sh");
        cmd.arg("-c")
            .arg("mkdir -p \"$1\" && cat \"$2\" > \"$1/result\" && echo ran >> \"$RUNS\"")
            .arg("step")
            .arg(out)
            .arg(input)
            .env("RUNS", runs);
        cmd
    }

    fn runs(path: &Path) -> usize {
        std::fs::read_to_string(path).map_or(0, |s| s.lines().count())
    }

    #[test]
    fn a_step_runs_again_only_when_its_inputs_change() {
        let dir = std::env::temp_dir().join(format!("xtask-run-cached-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let (out, input, count) = (dir.join("out"), dir.join("input.txt"), dir.join("runs"));
        std::fs::write(&input, "one").unwrap();
        run_cached(&mut step(&out, &input, &count), &out).unwrap();
        run_cached(&mut step(&out, &input, &count), &out).unwrap();
        assert_eq!(runs(&count), 1, "the second run is skipped");
        // A file among the arguments changes: it runs again, in a fresh folder.
        std::fs::write(out.join("stale"), "left over").unwrap();
        std::fs::write(&input, "two").unwrap();
        run_cached(&mut step(&out, &input, &count), &out).unwrap();
        assert_eq!(runs(&count), 2);
        assert_eq!(std::fs::read_to_string(out.join("result")).unwrap(), "two");
        assert!(!out.join("stale").exists(), "the folder is cleared before the step runs again");
        // The folder gone: it runs again.
        std::fs::remove_dir_all(&out).unwrap();
        run_cached(&mut step(&out, &input, &count), &out).unwrap();
        assert_eq!(runs(&count), 3);
        // A step that fails leaves no key: the next call runs it.
        let mut failing = Command::new("sh");
        failing.args(["-c", "exit 3"]);
        let other = dir.join("other");
        assert!(run_cached(&mut failing, &other).is_err());
        let mut key = other.as_os_str().to_owned();
        key.push(".demo-key");
        assert!(!Path::new(&key).exists());
        // A folder among the arguments cannot be keyed.
        let mut with_dir = step(&out, &input, &count);
        with_dir.arg(&dir);
        let e = run_cached(&mut with_dir, &out).unwrap_err().to_string();
        assert!(e.contains("folder"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
