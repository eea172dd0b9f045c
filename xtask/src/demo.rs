//! `cargo xtask demo`: the main job on the built-in bunny rig, step by step (the proxy, the mask,
//! a hand over the bunny, the IR camera's frames, the calibration and a texture rendered with it,
//! scripted sessions of the interactive rig (on paper-bunny, and on bunny-touch where its touch
//! map predicts touch works), the touch study on its ears), written to
//! `<workspace root>/target/demo/` with a summary of each step.

use std::path::Path;

use anyhow::{Context, Result, bail};

use crate::ci::{SYSTEM_PACKAGES, ensure_system_packages};
use crate::dirs::{Bin, Dirs};
use crate::util::{cargo, read_json, read_report, run, run_captured};

/// Build the binaries (run from the target directory), then run each step into
/// `<workspace root>/target/demo/`.
pub fn demo(dirs: &Dirs) -> Result<()> {
    ensure_system_packages(SYSTEM_PACKAGES)?;
    run(cargo().args([
        "build",
        "--release",
        "--package",
        "shadowless",
        "--package",
        "shadowless-touch-app",
        "--package",
        "shadowless-interactive",
    ]))?;
    let exe = dirs.release_bin("shadowless", "shadowless");
    let touch_app = dirs.release_bin("shadowless-touch-app", "shadowless-touch");
    let interactive = dirs.release_bin("shadowless-interactive", "shadowless-interactive");
    let out = dirs.results("demo");
    proxy_step(&exe, &out)?;
    mask_step(&exe, &out)?;
    hand_step(&exe, &out)?;
    ir_step(&exe, &out)?;
    calibrate_step(&dirs.root, &exe, &out)?;
    interactive_step(&dirs.root, &exe, &interactive, &out)?;
    ear_study(&dirs.root, &exe, &touch_app, &out)
}

/// The interactive rig of the paper's Fig. 1c on the simulated bunny, with the calibration just
/// made. Twice: first on `paper-bunny`, the default script (two touches and a hover per
/// segment at points chosen from the geometry alone), through its one IR camera and four LED
/// bars, which find few touches on the bunny (docs/touch-limits.md); then on the built-in
/// `bunny-touch`, the same plate, target and projector with the two IR cameras and LED rings
/// that `shadowless touchability --optimise` found for the bunny, calibrated (its calibration
/// names its rig), its touch map made, and the session scripted where the map predicts a touch
/// works (`--touch-map`). Each prints its score against the script, its latency and where its
/// animation is.
fn interactive_step(root: &Path, exe: &Bin, app: &Bin, out: &Path) -> Result<()> {
    let calibration = out.join("calibration").join("calibration.yaml");
    println!("  the interactive rig (Fig. 1c), scripted sessions on the simulated bunny:");
    session(root, app, &calibration, "paper-bunny", None, &out.join("session"))?;
    let rig = "bunny-touch";
    let cal = out.join("calibration-touch");
    run(exe.command()?.args(["calibrate", "--rig", rig, "--poses", "8", "--out"]).arg(&cal))?;
    // The touch map of the placement found for the bunny's touch (10 mm grid; its check
    // against full frames is touchability's own, not rerun here).
    let map_dir = out.join("touch-map");
    run(exe
        .command()?
        .args(["touchability", "--rig", rig])
        .arg("--segments")
        .arg(root.join("fixtures/segments/bunny.json"))
        .args(["--step-mm", "10", "--check-per-segment", "0", "--out"])
        .arg(&map_dir))?;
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
    // The map classes points of every segment touchable: two touches each.
    if report.touches_scripted != 6 {
        bail!(
            "the session on {rig} scripted {} touches from its touch map, not 6 (two on each of body, head and ears): \
             the map found a segment with no touchable point; see {}",
            report.touches_scripted,
            map_dir.join("touchability.png").display()
        );
    }
    // Where the map says touch works, the loop changed 5 or 6 of the 6 on three seeds, every
    // segment at least once (docs/interactive.md): a segment never changed is a regression.
    let unchanged: Vec<&str> =
        report.segments.iter().filter(|s| s.changes_correct == 0).map(|s| s.segment.as_str()).collect();
    if !unchanged.is_empty() {
        bail!(
            "the session on {rig}, scripted where its touch map predicts touch works, changed no look of {} on its \
             touches (every segment changed before: a regression; see docs/interactive.md)",
            unchanged.join(", ")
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
    run(exe.command()?.args(["calibrate", "--rig", "paper-bunny", "--poses", "8", "--out"]).arg(&cal))?;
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
    run(exe.command()?.args(["mask", "--rig", "paper-bunny", "--out"]).arg(&mask_dir))?;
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
    run(exe
        .command()?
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
        .arg(&hand_dir))?;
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

/// Touches on the bunny's ears, seen by a second IR camera aimed at them (the bunny-ears rig: the
/// paper-bunny rig with that camera; the default one, framing the whole bunny, finds none there),
/// and the touch sensor on those frames with its detector settings. Fails on a false touch, a
/// hover taken for a touch, a misnamed segment, or no touch found.
fn ear_study(root: &Path, exe: &Bin, touch_app: &Bin, out: &Path) -> Result<()> {
    let segments = root.join("fixtures/segments/bunny.json");
    let ears_dir = out.join("bunny-ears-ir");
    run(exe
        .command()?
        .args(["simulate", "--rig", "bunny-ears", "--experiment", "ir", "--touch-segment", "ears", "--segments"])
        .arg(&segments)
        .arg("--out")
        .arg(&ears_dir))?;
    let ir: reports::IrReport = read_report(&ears_dir.join("ir.json"))?;
    let o = run_captured(
        touch_app
            .command()?
            .arg("--frames")
            .arg(ears_dir.join("ir-segment"))
            .args(["--rig", "bunny-ears", "--segments"])
            .arg(&segments)
            .arg("--detector")
            .arg(root.join("fixtures/detectors/bunny-ears.toml"))
            .arg("--json"),
    )?;
    let mut events = Vec::new();
    for line in String::from_utf8_lossy(&o.stdout).lines() {
        match serde_json::from_str::<reports::TouchLine>(line) {
            Ok(reports::TouchLine::Event(e)) => events.push(e),
            Ok(reports::TouchLine::Summary(_)) => {}
            Err(e) => bail!("shadowless-touch --json printed a line that is no reports::TouchLine ({e}): {line}"),
        }
    }
    let study = Study::from_ir(&ir)?;
    let score = score_reports(&study, &events);
    print_score(&study, &score);
    judge(&study, &score)
}

/// The touches of the ear study, as ir.json's `segment_touch` gives them.
struct Study {
    /// The segment touched.
    segment: String,
    /// Each touch, in order.
    touches: Vec<StudyTouch>,
    /// Reports this near a touched point (mm) count as near it, not as false touches.
    apart_mm: f64,
    /// How high the hand hovers after each touch (mm).
    hover_mm: f64,
}

/// One touch of the ear study, and the hover of the same hand after it.
struct StudyTouch {
    /// The frames (file names) in which the finger touches.
    frames: Vec<String>,
    /// The frames in which the same hand hovers.
    hover_frames: Vec<String>,
    /// The touched point on the target (mm).
    point_mm: [f64; 3],
}

impl Study {
    /// ir.json's `segment_touch`: the only place the ear study reads ir.json.
    fn from_ir(ir: &reports::IrReport) -> Result<Self> {
        let seg = ir.segment_touch.as_ref().context("ir.json: no segment_touch (run with --touch-segment)")?;
        if seg.touches.is_empty() {
            bail!("ir.json: segment_touch.touches is empty");
        }
        let touches = seg
            .touches
            .iter()
            .map(|t| StudyTouch {
                frames: t.frames.clone(),
                hover_frames: t.hover_frames.clone(),
                point_mm: t.truth.first().map_or([f64::NAN; 3], |t| t.target_mm),
            })
            .collect();
        Ok(Self { segment: seg.segment.clone(), touches, apart_mm: seg.apart_mm, hover_mm: seg.hover_mm })
    }

    /// The touch (or, `true`, the hover of the same hand) whose frames `frame` is one of, and the
    /// touched point.
    fn truth_of(&self, frame: &str) -> Option<(usize, [f64; 3], bool)> {
        self.touches.iter().enumerate().find_map(|(k, t)| {
            let hover = t.hover_frames.iter().any(|f| f == frame);
            (hover || t.frames.iter().any(|f| f == frame)).then_some((k, t.point_mm, hover))
        })
    }
}

/// The reports of shadowless-touch, sorted against the study's touches.
struct Score {
    /// Per touch: the first report that found it (distance in mm, segment named).
    found: Vec<Option<(f64, String)>>,
    /// Reports near a touch but not on it, or in a touch's frames and not placed.
    near: Vec<String>,
    /// Reports where nothing touches.
    false_touches: Vec<String>,
    /// Reports of a touch named as another segment.
    misnamed: Vec<String>,
    /// Hovers reported as touches: the touch's index and the report.
    hovers: Vec<(usize, String)>,
    /// Reports within this distance (mm) of the touched point found it.
    touch_mm: f64,
}

/// Each Down against the touch whose frames it came in (ir.json's segment_touch), by the distance
/// on the surface (the reported point in mm against the touched one).
fn score_reports(study: &Study, events: &[reports::TouchEvent]) -> Score {
    // shadowless-touch runs without a calibrated shift (touch::Locator::new), so its point is
    // the edge blob's, beside the contact. A report within the fingertip's radius (8 mm) of
    // the touched point is that touch; within the study's `apart_mm` (15 mm, about twice the
    // paper's mean error on the plane, 7.6 mm), near it; one the map cannot place, in a
    // touch's frames, unplaced. In a hover's frames, a report within `apart_mm` of the point
    // under the finger is the hover taken for a touch. Any other, or one while nothing
    // touches, is a false touch.
    let touch_mm = 8.0;
    let near_mm = study.apart_mm;
    let name = study.segment.as_str();
    let mut found: Vec<Option<(f64, String)>> = vec![None; study.touches.len()];
    let (mut near, mut false_touches, mut misnamed) = (Vec::new(), Vec::new(), Vec::new());
    let mut hovers: Vec<(usize, String)> = Vec::new();
    for e in events.iter().filter(|e| e.phase == reports::TouchPhase::Down) {
        let l = &describe_event(e);
        let frame = Path::new(&e.frame).file_name().and_then(|f| f.to_str());
        let segment = e.segment.clone().unwrap_or_else(|| "none".into());
        let Some((k, t, hover)) = frame.and_then(|f| study.truth_of(f)) else {
            false_touches.push(l.to_string());
            continue;
        };
        let Some([x, y, z]) = e.surface_mm else {
            if hover {
                hovers.push((k, format!("hover {}: {l} [not placed on the surface]", k + 1)));
            } else {
                near.push(format!("touch {}: {l} [not placed on the surface]", k + 1));
            }
            continue;
        };
        let d = ((x - t[0]).powi(2) + (y - t[1]).powi(2) + (z - t[2]).powi(2)).sqrt();
        if hover {
            if d <= near_mm {
                hovers.push((k, format!("hover {}: {l} [{d:.1} mm from the point under the finger]", k + 1)));
            } else {
                false_touches.push(l.to_string());
            }
            continue;
        }
        if d <= near_mm && segment != name {
            misnamed.push(l.to_string());
        }
        if d <= touch_mm {
            found[k].get_or_insert((d, segment));
        } else if d <= near_mm {
            near.push(format!("touch {}: {l} [{d:.1} mm from the touched point]", k + 1));
        } else {
            false_touches.push(l.to_string());
        }
    }
    Score { found, near, false_touches, misnamed, hovers, touch_mm }
}

/// An event as shadowless-touch prints it without `--json`: "DIR/NNNN.png: Down id N at (x, y) px
/// -> (x, y, z) mm, segment S".
fn describe_event(e: &reports::TouchEvent) -> String {
    let mm = e.surface_mm.map_or(String::new(), |[x, y, z]| format!(" -> ({x:.1}, {y:.1}, {z:.1}) mm"));
    let seg = e.segment.as_ref().map_or(String::new(), |n| format!(", segment {n}"));
    format!("{}: {:?} id {} at ({:.1}, {:.1}) px{mm}{seg}", e.frame, e.phase, e.id, e.pixel[0], e.pixel[1])
}

/// What was found, what was near, and the summary line.
fn print_score(study: &Study, score: &Score) {
    let (name, touches, found) = (&study.segment, &study.touches, &score.found);
    let hits = found.iter().flatten().count();
    println!("  {} touches spread over the bunny's {name}, as shadowless-touch reports them:", touches.len());
    for (k, (d, s)) in found.iter().enumerate().filter_map(|(k, f)| f.as_ref().map(|f| (k, f))) {
        println!("    touch {}: found {d:.1} mm from the touched point, segment {s}", k + 1);
    }
    let missed: Vec<String> = (0..found.len()).filter(|&k| found[k].is_none()).map(|k| (k + 1).to_string()).collect();
    if !missed.is_empty() {
        println!("    not found: touch {}", missed.join(", "));
    }
    for l in &score.near {
        println!("    near, not on it: {l}");
    }
    let (touch_mm, near_mm, hover_mm) = (score.touch_mm, study.apart_mm, study.hover_mm);
    println!(
        "  {name}: {hits} of {} touches found within {touch_mm} mm; {} more report(s) within {near_mm} mm; {} false touch(es); \
         {} of {} hovers {hover_mm} mm up reported as touches",
        touches.len(),
        score.near.len(),
        score.false_touches.len(),
        score.hovers.iter().map(|h| h.0).collect::<std::collections::BTreeSet<_>>().len(),
        touches.iter().filter(|t| !t.hover_frames.is_empty()).count()
    );
    if hits < touches.len() {
        println!(
            "  Known limit (issue #5): near most contacts on the bunny's ears the sharp edge that the detector needs is \
             missing, even for a camera aimed at them; see docs/touch-limits.md"
        );
    }
}

/// Fail on no touch found, a false touch, a hover taken for a touch, or a misnamed segment.
fn judge(study: &Study, score: &Score) -> Result<()> {
    let name = &study.segment;
    // One touch of the 12 is found, near the detector's threshold (found in some of its frames,
    // not in others): a change of OpenCV build or platform may tip it. That fails here, to be
    // looked at, rather than passing unseen.
    if score.found.iter().flatten().count() == 0 {
        bail!(
            "no touch on the bunny's {name} was found (the demo found one before: a regression, or the one touch \
               near the threshold tipped; see docs/touch-limits.md)"
        );
    }
    if !score.false_touches.is_empty() {
        bail!(
            "shadowless-touch reported {} touch(es) where there is none:\n{}",
            score.false_touches.len(),
            score.false_touches.join("\n")
        );
    }
    if !score.hovers.is_empty() {
        let lines: Vec<&str> = score.hovers.iter().map(|h| h.1.as_str()).collect();
        bail!("shadowless-touch took hovers for touches:\n{}", lines.join("\n"));
    }
    if !score.misnamed.is_empty() {
        bail!("shadowless-touch named touches on the {name} as another segment:\n{}", score.misnamed.join("\n"));
    }
    Ok(())
}

#[cfg(test)]
#[path = "demo_tests.rs"]
mod tests;
