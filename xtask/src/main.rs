//! Workspace automation. `cargo xtask ci` runs everything CI checks; `cargo xtask demo` runs the
//! main job on the built-in default rig; `cargo xtask bench` runs the benchmarks and prints the
//! figures; `cargo xtask paper` regenerates the paper's experiments into a report.

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(about = "shadowless workspace tasks")]
struct Cli {
    #[command(subcommand)]
    task: Task,
}

#[derive(Subcommand)]
enum Task {
    /// Everything CI checks: system packages, fmt, clippy, tests, bench build, layering.
    Ci,
    /// The main job on the built-in default rig (the bunny), written to target/demo/.
    Demo,
    /// Run the criterion benchmarks and print their medians.
    Bench,
    /// Regenerate the paper's experiments on the simulated rig into target/paper/, with a
    /// Markdown report (REPORT.md) beside the paper's numbers.
    Paper {
        /// Coarser settings (4 mm elements, nodes every 8 holes, 12 x 12 IR plate samples):
        /// minutes instead of most of an hour.
        #[arg(long)]
        quick: bool,
    },
    /// Only the layering check.
    Layering,
}

/// Debian packages the workspace needs to build: OpenCV 4 and libclang for the `opencv` crate
/// (the `touch` crate).
const SYSTEM_PACKAGES: &[&str] = &["libopencv-dev", "clang", "libclang-dev"];

/// Crates that must never be below the pure computation crates, even transitively.
const FORBIDDEN_BELOW_CORE: &[&str] = &[
    "opencv",
    "serialport",
    "winit",
    "sdl2",
    "glutin",
    "glfw",
    "minifb",
    "eframe",
    "egui-winit",
    "wayland-client",
    "x11",
    "x11rb",
    "softbuffer",
    "pixels",
];

/// The pure computation crates (package names) held to [`FORBIDDEN_BELOW_CORE`].
const CORE_CRATES: &[&str] =
    &["shadowless-geometry", "shadowless-rig", "shadowless-optics", "shadowless-mask", "shadowless-simrig"];

fn main() -> Result<()> {
    let cli = Cli::parse();
    let root = workspace_root();
    std::env::set_current_dir(&root)?;
    match cli.task {
        Task::Ci => ci(),
        Task::Demo => demo(&root),
        Task::Bench => bench(&root),
        Task::Paper { quick } => paper(&root, quick),
        Task::Layering => layering(),
    }
}

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("xtask sits in the workspace").to_path_buf()
}

fn run(cmd: &mut Command) -> Result<()> {
    eprintln!("$ {}", describe(cmd));
    let status = cmd.status().with_context(|| format!("cannot start {}", describe(cmd)))?;
    if !status.success() {
        bail!("`{}` failed with {status}", describe(cmd));
    }
    Ok(())
}

fn describe(cmd: &Command) -> String {
    std::iter::once(cmd.get_program().to_string_lossy().into_owned())
        .chain(cmd.get_args().map(|a| a.to_string_lossy().into_owned()))
        .collect::<Vec<_>>()
        .join(" ")
}

fn cargo() -> Command {
    Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
}

fn ci() -> Result<()> {
    ensure_system_packages(SYSTEM_PACKAGES)?;
    run(cargo().args(["fmt", "--all", "--check"]))?;
    run(cargo().args(["clippy", "--workspace", "--all-targets", "--", "-D", "warnings"]))?;
    run(cargo().args(["test", "--workspace"]))?;
    run(cargo().args(["bench", "--package", "shadowless-benches", "--no-run"]))?;
    layering()?;
    eprintln!("xtask ci: all checks passed");
    Ok(())
}

/// Install missing Debian packages with apt-get when root; otherwise print the command and stop.
fn ensure_system_packages(packages: &[&str]) -> Result<()> {
    let missing: Vec<&str> = packages
        .iter()
        .copied()
        .filter(|p| {
            !Command::new("dpkg-query")
                .args(["-W", "-f=${Status}", p])
                .output()
                .is_ok_and(|o| String::from_utf8_lossy(&o.stdout).contains("install ok installed"))
        })
        .collect();
    if missing.is_empty() {
        return Ok(());
    }
    let is_root = Command::new("id").arg("-u").output().is_ok_and(|o| o.stdout.starts_with(b"0"));
    let has_apt = Path::new("/usr/bin/apt-get").exists();
    if !(is_root && has_apt) {
        bail!("missing system packages; install them with:\n  sudo apt-get install -y {}", missing.join(" "));
    }
    run(Command::new("apt-get").arg("update"))?;
    run(Command::new("apt-get").args(["install", "-y", "--no-install-recommends"]).args(&missing))?;
    Ok(())
}

/// Fail when a pure computation crate depends, even transitively, on a device or window crate.
fn layering() -> Result<()> {
    let mut problems = Vec::new();
    for krate in CORE_CRATES {
        let out = cargo()
            .args(["tree", "--package", krate, "--edges", "normal,build", "--prefix", "none", "--format", "{p}"])
            .output()
            .context("cargo tree")?;
        if !out.status.success() {
            bail!("cargo tree -p {krate} failed: {}", String::from_utf8_lossy(&out.stderr));
        }
        for line in String::from_utf8_lossy(&out.stdout).lines() {
            let name = line.split_whitespace().next().unwrap_or("");
            if FORBIDDEN_BELOW_CORE.contains(&name) {
                problems.push(format!("{krate} depends on {name}"));
            }
        }
    }
    if !problems.is_empty() {
        bail!(
            "layering violated (optics, geometry, mask, compensation stay free of OpenCV, serial ports and windows):\n  {}",
            problems.join("\n  ")
        );
    }
    eprintln!("layering: {} core crates free of {}", CORE_CRATES.len(), FORBIDDEN_BELOW_CORE.join(", "));
    Ok(())
}

fn demo(root: &Path) -> Result<()> {
    ensure_system_packages(SYSTEM_PACKAGES)?;
    run(cargo().args(["build", "--release", "--package", "shadowless", "--package", "shadowless-touch-app"]))?;
    let exe = root.join("target/release/shadowless");
    let out = root.join("target/demo");
    let bunny = out.join("bunny");
    run(Command::new(&exe).args(["proxy", "--rig", "paper-bunny", "--out"]).arg(&bunny))?;
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(bunny.join("placement.json"))?)?;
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
    let mask_dir = out.join("bunny-mask");
    run(Command::new(&exe).args(["mask", "--rig", "paper-bunny", "--out"]).arg(&mask_dir))?;
    let m: serde_json::Value = serde_json::from_slice(&std::fs::read(mask_dir.join("mask.json"))?)?;
    println!(
        "  universal mask: lambda* = {:.2}, E = {:.4}, covers {:.1} % of the holes",
        m["lambda"].as_f64().unwrap_or(f64::NAN),
        m["energy"].as_f64().unwrap_or(f64::NAN),
        100.0 * m["covered_fraction"].as_f64().unwrap_or(f64::NAN)
    );
    println!(
        "    print at 100 %: {} ({} sheets)",
        mask_dir.join("mask-print.pdf").display(),
        m["print"]["pdf"]["sheets"].as_array().map_or(0, |a| a.len())
    );
    println!("    600 dpi raster: {}", mask_dir.join("mask-600dpi.png").display());
    println!(
        "    ratio map: {}, E(lambda): {}",
        mask_dir.join("rho.png").display(),
        mask_dir.join("energy.svg").display()
    );
    // What the bunny shows with a hand over it, and what the IR camera sees of a touch.
    let hand_dir = out.join("bunny-hand");
    // Coarser than the defaults (4 mm elements, nodes every 8 holes: about 30 s instead of 3 min).
    run(Command::new(&exe)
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
    let h: serde_json::Value = serde_json::from_slice(&std::fs::read(hand_dir.join("hand.json"))?)?;
    println!(
        "  hand over the bunny: light kept in its shadow: normal projection {:.3}, shadowless {:.3}, with the mask {:.3}",
        h["shadow_retention"]["normal"].as_f64().unwrap_or(f64::NAN),
        h["shadow_retention"]["no_mask"].as_f64().unwrap_or(f64::NAN),
        h["shadow_retention"]["mask"].as_f64().unwrap_or(f64::NAN)
    );
    println!("    images: {}", hand_dir.join("hand-{normal,no_mask,mask}.png").display());
    let ir_dir = out.join("bunny-ir");
    let segments = root.join("fixtures/segments/bunny.json");
    run(Command::new(&exe).args(["simulate", "--rig", "paper-bunny", "--experiment", "ir", "--out"]).arg(&ir_dir))?;
    let ir: serde_json::Value = serde_json::from_slice(&std::fs::read(ir_dir.join("ir.json"))?)?;
    let truth = &ir["frames"][0]["truth"];
    println!(
        "  IR frames of a two-finger touch and a hover on the bunny: {} (truth in ir.json: touched at {} and {} mm)",
        ir_dir.join("ir-{touch,hover}.png").display(),
        truth[0]["target_mm"],
        truth[1]["target_mm"]
    );
    // Touches on the bunny's ears, seen by a second IR camera aimed at them (the bunny-ears
    // rig: the paper-bunny rig with that camera; the default one, framing the whole bunny,
    // finds none there), and the touch sensor on those frames with its detector settings.
    let ears_dir = out.join("bunny-ears-ir");
    run(Command::new(&exe)
        .args(["simulate", "--rig", "bunny-ears", "--experiment", "ir", "--touch-segment", "ears", "--segments"])
        .arg(&segments)
        .arg("--out")
        .arg(&ears_dir))?;
    let ir: serde_json::Value = serde_json::from_slice(&std::fs::read(ears_dir.join("ir.json"))?)?;
    let o = Command::new(root.join("target/release/shadowless-touch"))
        .arg("--frames")
        .arg(ears_dir.join("ir-segment"))
        .args(["--rig", "bunny-ears", "--segments"])
        .arg(&segments)
        .arg("--detector")
        .arg(root.join("fixtures/detectors/bunny-ears.toml"))
        .output()
        .context("running shadowless-touch")?;
    let stdout = String::from_utf8_lossy(&o.stdout);
    if !o.status.success() {
        bail!("shadowless-touch failed: {stdout}{}", String::from_utf8_lossy(&o.stderr));
    }
    // Each Down against the touch whose frames it came in (ir.json's segment_touch), by the
    // distance on the surface (the reported point in mm against the touched one).
    let seg = &ir["segment_touch"];
    let name = seg["segment"].as_str().context("ir.json: segment_touch.segment is missing")?;
    let touches = seg["touches"].as_array().cloned().unwrap_or_default();
    if touches.is_empty() {
        bail!("ir.json: segment_touch.touches is empty or missing");
    }
    // The touch (or, `true`, the hover of the same hand) whose frames `frame` is one of,
    // and the touched point.
    let truth_of = |frame: &str| -> Option<(usize, [f64; 3], bool)> {
        touches.iter().enumerate().find_map(|(k, t)| {
            let has = |key: &str| t[key].as_array().is_some_and(|fs| fs.iter().any(|f| f.as_str() == Some(frame)));
            let hover = has("hover_frames");
            let p = &t["truth"][0]["target_mm"];
            (hover || has("frames")).then(|| (k, [0, 1, 2].map(|i| p[i].as_f64().unwrap_or(f64::NAN)), hover))
        })
    };
    let numbers = |text: &str| -> Vec<f64> { text.split(',').filter_map(|v| v.trim().parse().ok()).collect() };
    // shadowless-touch runs without a calibrated shift (touch::Locator::new), so its point is
    // the edge blob's, beside the contact. A report within the fingertip's radius (8 mm) of
    // the touched point is that touch; within the study's `apart_mm` (15 mm, about twice the
    // paper's mean error on the plane, 7.6 mm), near it; one the map cannot place, in a
    // touch's frames, unplaced. In a hover's frames, a report within `apart_mm` of the point
    // under the finger is the hover taken for a touch. Any other, or one while nothing
    // touches, is a false touch.
    let touch_mm = 8.0;
    let near_mm = seg["apart_mm"].as_f64().context("ir.json: segment_touch.apart_mm is missing")?;
    let hover_mm = seg["hover_mm"].as_f64().context("ir.json: segment_touch.hover_mm is missing")?;
    let mut found: Vec<Option<(f64, String)>> = vec![None; touches.len()];
    let (mut near, mut false_touches, mut misnamed) = (Vec::new(), Vec::new(), Vec::new());
    let mut hovers: Vec<(usize, String)> = Vec::new();
    for l in stdout.lines().filter(|l| l.contains(": Down id ")) {
        // "DIR/NNNN.png: Down id N at (x, y) px -> (x, y, z) mm, segment S"
        let frame = l.split(": Down").next().and_then(|p| Path::new(p).file_name()).and_then(|f| f.to_str());
        let mm = numbers(l.split(" -> (").nth(1).and_then(|r| r.split(") mm").next()).unwrap_or(""));
        let segment = l.split(", segment ").nth(1).unwrap_or("none").to_string();
        let Some((k, t, hover)) = frame.and_then(truth_of) else {
            false_touches.push(l.to_string());
            continue;
        };
        let [x, y, z] = mm[..] else {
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
    let hits = found.iter().flatten().count();
    println!("  {} touches spread over the bunny's {name}, as shadowless-touch reports them:", touches.len());
    for (k, (d, s)) in found.iter().enumerate().filter_map(|(k, f)| f.as_ref().map(|f| (k, f))) {
        println!("    touch {}: found {d:.1} mm from the touched point, segment {s}", k + 1);
    }
    let missed: Vec<String> = (0..found.len()).filter(|&k| found[k].is_none()).map(|k| (k + 1).to_string()).collect();
    if !missed.is_empty() {
        println!("    not found: touch {}", missed.join(", "));
    }
    for l in &near {
        println!("    near, not on it: {l}");
    }
    println!(
        "  {name}: {hits} of {} touches found within {touch_mm} mm; {} more report(s) within {near_mm} mm; {} false touch(es); \
         {} of {} hovers {hover_mm} mm up reported as touches",
        touches.len(),
        near.len(),
        false_touches.len(),
        hovers.iter().map(|h| h.0).collect::<std::collections::BTreeSet<_>>().len(),
        touches.iter().filter(|t| t["hover_frames"].as_array().is_some_and(|f| !f.is_empty())).count()
    );
    if hits < touches.len() {
        println!(
            "  Known limit (issue #5): near most contacts on the bunny's ears the sharp edge that the detector needs is \
             missing, even for a camera aimed at them; see \"Where it cannot work\" in the touch crate's detect.rs"
        );
    }
    // One touch of the 12 is found, near the detector's threshold (found in some of its frames,
    // not in others): a change of OpenCV build or platform may tip it. That fails here, to be
    // looked at, rather than passing unseen.
    if hits == 0 {
        bail!(
            "no touch on the bunny's {name} was found (the demo found one before: a regression, or the one touch \
               near the threshold tipped; see \"Where it cannot work\" in the touch crate's detect.rs)"
        );
    }
    if !false_touches.is_empty() {
        bail!(
            "shadowless-touch reported {} touch(es) where there is none:\n{}",
            false_touches.len(),
            false_touches.join("\n")
        );
    }
    if !hovers.is_empty() {
        let lines: Vec<&str> = hovers.iter().map(|h| h.1.as_str()).collect();
        bail!("shadowless-touch took hovers for touches:\n{}", lines.join("\n"));
    }
    if !misnamed.is_empty() {
        bail!("shadowless-touch named touches on the {name} as another segment:\n{}", misnamed.join("\n"));
    }
    Ok(())
}

fn bench(root: &Path) -> Result<()> {
    run(cargo().args(["bench", "--package", "shadowless-benches"]))?;
    // End-to-end figures at the paper's resolution, with the release binary.
    run(cargo().args(["build", "--release", "--package", "shadowless"]))?;
    let exe = root.join("target/release/shadowless");
    let out = root.join("target/bench");
    let mut lines = Vec::new();
    for rig in ["paper-plane", "paper-bunny"] {
        let dir = out.join(rig);
        let t = std::time::Instant::now();
        let o = Command::new(&exe).args(["mask", "--rig", rig, "--out"]).arg(&dir).output()?;
        let wall = t.elapsed().as_secs_f64();
        if !o.status.success() {
            bail!("shadowless mask --rig {rig} failed: {}", String::from_utf8_lossy(&o.stderr));
        }
        let m: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.join("mask.json"))?)?;
        let stdout = String::from_utf8_lossy(&o.stdout);
        let peak =
            stdout.split("peak memory ").nth(1).map(|s| s.split_whitespace().take(2).collect::<Vec<_>>().join(" "));
        lines.push(format!(
            "  {rig:<12} universal mask end to end {wall:.1} s (flux {:.1} s), {:.2e} hole x element pairs/s, peak memory {}",
            m["meta"]["flux_seconds"].as_f64().unwrap_or(f64::NAN),
            m["meta"]["hole_element_pairs_per_second"].as_f64().unwrap_or(f64::NAN),
            peak.unwrap_or_else(|| "n/a".into())
        ));
    }
    let t = std::time::Instant::now();
    let o = Command::new(&exe)
        .args(["universal", "--rig", "paper-plane", "--images"])
        .arg(root.join("fixtures/natural"))
        .arg("--out")
        .arg(out.join("universal"))
        .output()?;
    if !o.status.success() {
        bail!("shadowless universal failed: {}", String::from_utf8_lossy(&o.stderr));
    }
    let u: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("universal/universal.json"))?)?;
    lines.push(format!(
        "  universal-mask experiment (9 images + gray, one pass): {:.1} s; mean E universal {:.4}, optimal {:.4} (paper 0.661, 0.656)",
        t.elapsed().as_secs_f64(),
        u["mean_universal_energy"].as_f64().unwrap_or(f64::NAN),
        u["mean_optimal_energy"].as_f64().unwrap_or(f64::NAN)
    ));
    // The simulation's targets: a 512 x 512 appearance image of the paper's plane, its preview,
    // and a 720 x 540 IR frame.
    let sim = |exp: &str| -> Result<serde_json::Value> {
        let dir = out.join(exp);
        let o = Command::new(&exe)
            .args(["simulate", "--rig", "paper-plane", "--experiment", exp, "--out"])
            .arg(&dir)
            .output()?;
        if !o.status.success() {
            bail!("shadowless simulate --experiment {exp} failed: {}", String::from_utf8_lossy(&o.stderr));
        }
        Ok(serde_json::from_slice(&std::fs::read(dir.join(format!("{exp}.json")))?)?)
    };
    let a = sim("appearance")?;
    lines.push(format!(
        "  paper-plane {}^2 surface appearance image, all holes, 2 mm elements: {:.1} s (limit 60 s); preview {:.0} ms median (limit 200 ms), relative RMS difference {:.3}",
        a["size"],
        a["seconds"].as_f64().unwrap_or(f64::NAN),
        a["preview"]["median_ms"].as_f64().unwrap_or(f64::NAN),
        a["preview"]["relative_rms_difference"].as_f64().unwrap_or(f64::NAN)
    ));
    let ir = sim("ir")?;
    lines.push(format!(
        "  paper-plane 720 x 540 IR frame: {:.1} s without a hand, {:.1} s with the two-finger touch (limit 10 s)",
        ir["seconds_per_frame"].as_f64().unwrap_or(f64::NAN),
        ir["frames"][0]["seconds"].as_f64().unwrap_or(f64::NAN)
    ));
    println!("\nend-to-end ({}):", machine());
    for l in &lines {
        println!("{l}");
    }
    let dir = root.join("target/criterion");
    println!("\nbenchmark medians ({}):", machine());
    let mut rows = Vec::new();
    collect_estimates(&dir, &dir, &mut rows)?;
    rows.sort_by(|a, b| a.0.cmp(&b.0));
    for (name, median_ns) in rows {
        println!("  {name:<50} {}", human_time(median_ns));
    }
    Ok(())
}

fn collect_estimates(base: &Path, dir: &Path, rows: &mut Vec<(String, f64)>) -> Result<()> {
    let Ok(entries) = std::fs::read_dir(dir) else { return Ok(()) };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            let est = p.join("new/estimates.json");
            if est.is_file() {
                let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&est)?)?;
                let name = p.strip_prefix(base).unwrap_or(&p).display().to_string();
                rows.push((name, v["median"]["point_estimate"].as_f64().unwrap_or(f64::NAN)));
            } else if p.file_name().is_some_and(|n| n != "report") {
                collect_estimates(base, &p, rows)?;
            }
        }
    }
    Ok(())
}

fn human_time(ns: f64) -> String {
    match ns {
        n if n >= 1e9 => format!("{:.3} s", n / 1e9),
        n if n >= 1e6 => format!("{:.3} ms", n / 1e6),
        n if n >= 1e3 => format!("{:.3} us", n / 1e3),
        n => format!("{n:.1} ns"),
    }
}

fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines().find(|l| l.starts_with("model name")).map(|l| l.split(':').nth(1).unwrap_or("").trim().to_owned())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    format!("{cpu}, {} cores", std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1))
}

/// Run `shadowless simulate` for each experiment of the paper and write target/paper/REPORT.md.
fn paper(root: &Path, quick: bool) -> Result<()> {
    run(cargo().args(["build", "--release", "--package", "shadowless"]))?;
    let exe = root.join("target/release/shadowless");
    let out = root.join("target/paper");
    let coarse: &[&str] =
        if quick { &["--element-mm", "4", "--node-stride", "8", "--plate-samples", "12"] } else { &[] };
    let mut seconds = Vec::new();
    let runs: &[(&str, &str, &str)] = &[
        ("table1", "paper-plane", "table1"),
        ("hand", "paper-plane", "hand"),
        ("fig6", "paper-plane", "fig6"),
        ("fig8", "paper-plane", "fig8"),
        ("fig9", "paper-plane", "fig9"),
        ("psf", "paper-plane", "psf"),
        ("ir", "paper-plane", "ir"),
        ("ir-hemisphere", "hemisphere", "ir"),
        ("appearance", "paper-plane", "appearance"),
    ];
    for (dir, rig, exp) in runs {
        let t = std::time::Instant::now();
        run(Command::new(&exe)
            .args(["simulate", "--rig", rig, "--experiment", exp])
            .args(coarse)
            .arg("--out")
            .arg(out.join(dir)))?;
        seconds.push((dir.to_string(), t.elapsed().as_secs_f64()));
    }
    let t = std::time::Instant::now();
    let mut te = Command::new(&exe);
    te.args(["touch-eval", "--out"]).arg(out.join("touch-eval"));
    if quick {
        te.args(["--touches", "1", "--plate-samples", "8"]);
    }
    run(&mut te)?;
    seconds.push(("touch-eval".into(), t.elapsed().as_secs_f64()));
    let read = |dir: &str, file: &str| -> Result<serde_json::Value> {
        let p = out.join(dir).join(file);
        Ok(serde_json::from_slice(&std::fs::read(&p).with_context(|| format!("{}", p.display()))?)?)
    };
    let f = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
    let mut md = String::new();
    use std::fmt::Write as _;
    writeln!(md, "# The paper's experiments on the simulated rig\n")?;
    writeln!(
        md,
        "Generated by `cargo xtask paper{}` on {}. Every number comes from the ray model (`optics`) and the simulated rig (`simrig`); nothing is tuned to the paper. Settings: {}.\n",
        if quick { " --quick" } else { "" },
        machine(),
        if quick {
            "4 mm elements, nodes every 8 holes, 12 x 12 IR plate samples"
        } else {
            "2 mm elements, nodes every 4 holes, 20 x 20 IR plate samples (the defaults)"
        }
    )?;
    // Table 1.
    let t1 = read("table1", "table1.json")?;
    writeln!(md, "## Table 1: checker on the tilted plane\n")?;
    writeln!(
        md,
        "| Condition | Peak luminance (ours) | Peak luminance (paper) | ANSI contrast (ours) | ANSI contrast (paper) |"
    )?;
    writeln!(md, "|---|---|---|---|---|")?;
    for k in ["normal", "no_mask", "mask"] {
        writeln!(
            md,
            "| {k} | {:.3} | {:.3} | {:.1}:1 | {:.0}:1 |",
            f(&t1[k]["peak_luminance"]),
            f(&t1["paper"][k]["peak_luminance"]),
            f(&t1[k]["ansi_contrast"]),
            f(&t1["paper"][k]["ansi_contrast"])
        )?;
    }
    writeln!(
        md,
        "\n![normal](table1/table1-normal.png) ![no mask](table1/table1-no_mask.png) ![mask](table1/table1-mask.png)\n"
    )?;
    writeln!(
        md,
        "Why it differs: the model has no ambient light and no camera flare, so normal projection's contrast is the projector's 1 / black level (500:1) where the paper measured 43:1 in a room. Without a mask the model predicts less peak luminance and more contrast than measured; it has no ambient light, no scattering in the plate and no camera flare, which all add light to a real measurement and lower its contrast. With the universal mask the peak luminance agrees.\n"
    )?;
    // Hand.
    let h = read("hand", "hand.json")?;
    writeln!(md, "## Fig. 1b: a hand over the target\n")?;
    writeln!(
        md,
        "Shadow region (where the hand shadows normal projection): {:.0} mm^2. Light kept in it: normal projection {:.3}, shadowless without a mask {:.3}, with the universal mask {:.3}.\n",
        f(&h["shadow_region_mm2"]),
        f(&h["shadow_retention"]["normal"]),
        f(&h["shadow_retention"]["no_mask"]),
        f(&h["shadow_retention"]["mask"])
    )?;
    writeln!(md, "![normal](hand/hand-normal.png) ![no mask](hand/hand-no_mask.png) ![mask](hand/hand-mask.png)\n")?;
    writeln!(
        md,
        "The paper shows this as images only; the shadow turns soft, with a dark spot where the finger meets the surface, as in its Fig. 1b.\n"
    )?;
    // Fig. 6.
    let f6 = read("fig6", "fig6.json")?;
    writeln!(md, "## Fig. 6: masks for a 10 mm dot\n")?;
    writeln!(md, "| Condition | Stray light inside the central 50 mm | outside |")?;
    writeln!(md, "|---|---|---|")?;
    for c in f6["conditions"].as_array().into_iter().flatten() {
        writeln!(
            md,
            "| {} | {:.3e} | {:.3e} |",
            c["condition"].as_str().unwrap_or(""),
            f(&c["stray_inside_50mm"]),
            f(&c["stray_outside_50mm"])
        )?;
    }
    writeln!(
        md,
        "\nThe lambda = 0 mask of the 200 mm square covers {:.1} % of the holes, that of the 50 mm square {:.1} %. As the paper says, the 50 mm mask removes stray light inside the 50 mm region only.\n",
        100.0 * f(&f6["mask200_covered_fraction"]),
        100.0 * f(&f6["mask50_covered_fraction"])
    )?;
    writeln!(
        md,
        "![rho](fig6/fig6-rho.png) ![no mask](fig6/fig6-no_mask.png) ![200 mm mask](fig6/fig6-mask200.png) ![50 mm mask](fig6/fig6-mask50.png)\n"
    )?;
    // Fig. 8.
    let f8 = read("fig8", "fig8.json")?;
    writeln!(md, "## Fig. 8: one image at lambda = 1, lambda*, 0.1\n")?;
    writeln!(
        md,
        "lambda* = {:.2} (the paper: 0.25 in the text, 0.24 in the caption, for its image A). [E(lambda)](fig8/fig8-energy.svg)\n",
        f(&f8["lambda_star"])
    )?;
    writeln!(
        md,
        "![target](fig8/fig8-target.png) ![lambda 1](fig8/fig8-lambda1.png) ![lambda*](fig8/fig8-lambda_star.png) ![lambda 0.1](fig8/fig8-lambda0.1.png)\n"
    )?;
    // Fig. 9.
    let f9 = read("fig9", "fig9.json")?;
    writeln!(md, "## Fig. 9: the universal mask against each image's optimal mask\n")?;
    writeln!(md, "| Image | E universal | E optimal | ratio |")?;
    writeln!(md, "|---|---|---|---|")?;
    for r in f9["images"].as_array().into_iter().flatten() {
        let (u, o) = (f(&r["universal_energy"]), f(&r["optimal_energy"]));
        writeln!(md, "| {} | {u:.4} | {o:.4} | {:.3} |", r["image"].as_str().unwrap_or(""), u / o)?;
    }
    writeln!(
        md,
        "\nMean: universal {:.4}, optimal {:.4} (the paper: 0.661 and 0.656, on its own nine images). [Bars](fig9/fig9-energy.svg)\n",
        f(&f9["mean_universal_energy"]),
        f(&f9["mean_optimal_energy"])
    )?;
    writeln!(md, "![universal mask](fig9/fig9-universal.png)\n")?;
    // PSF.
    let p = read("psf", "psf.json")?;
    writeln!(md, "## Fig. 11a: the point spread function of a dot pattern\n")?;
    writeln!(
        md,
        "25 dots through the universal mask: rms blur {:.2} to {:.2} mm (the explicit tracer's residual alone: {:.2} mm). The blur varies over the target, as the paper observed; its shape comes from the two layers reflecting about their own middles (an astigmatic image) and from the mask.\n",
        f(&p["rms_min_mm"]),
        f(&p["rms_max_mm"]),
        f(&p["residual_rms_mm"])
    )?;
    writeln!(md, "![kernels](psf/psf-kernels.png)\n")?;
    // IR.
    writeln!(md, "## Fig. 12: IR frames of a two-finger touch and a 10 mm hover\n")?;
    for (dir, name) in [("ir", "tilted plane"), ("ir-hemisphere", "hemisphere")] {
        let ir = read(dir, "ir.json")?;
        let s = &ir["touch_over_hover_sharpness"];
        writeln!(
            md,
            "On the {name}: the sharpest edge within 20 px of each touched point is {:.2} and {:.2} times that of the hover. One frame takes {:.1} s without the hand.\n",
            f(&s[0]),
            f(&s[1]),
            f(&ir["seconds_per_frame"])
        )?;
        writeln!(
            md,
            "![background]({dir}/ir-background.png) ![touch]({dir}/ir-touch.png) ![hover]({dir}/ir-hover.png)\n"
        )?;
        writeln!(md, "![touch edges]({dir}/ir-touch-sobel.png) ![hover edges]({dir}/ir-hover-sobel.png)\n")?;
    }
    writeln!(
        md,
        "As in the paper, the hand darkens a larger area than the touch (it shadows the LEDs), and only the touching fingertips give a sharp edge.\n"
    )?;
    // Touch accuracy.
    let te = read("touch-eval", "touch-eval.json")?;
    writeln!(md, "## Sec. 4.4: touch accuracy\n")?;
    writeln!(
        md,
        "| Rig | Error (mm) | Error (px) | From the indicated point (mm) | Recall | Hovers reported | Paper |"
    )?;
    writeln!(md, "|---|---|---|---|---|---|---|")?;
    for r in te["rigs"].as_array().into_iter().flatten() {
        let name = r["rig"].as_str().unwrap_or("");
        let paper = if name.contains("plane") { "7.6 +- 2.9 mm, 20.8 +- 8.5 px" } else { "27.8 +- 13.8 px" };
        writeln!(
            md,
            "| {name} | {:.1} +- {:.1} | {:.1} +- {:.1} | {:.1} +- {:.1} | {:.2} | {:.2} | {paper} |",
            f(&r["mean_error_mm"]),
            f(&r["sd_error_mm"]),
            f(&r["mean_error_px"]),
            f(&r["sd_error_px"]),
            f(&r["mean_error_to_indicated_mm"]),
            f(&r["sd_error_to_indicated_mm"]),
            f(&r["recall"]),
            f(&r["hover_false_positive_rate"])
        )?;
    }
    writeln!(
        md,
        "\nThe paper measured against the indicated point, with its users' own scatter (under 5 mm by its estimate). Ours adds a 2 mm scatter; the first column measures against the true contact.\n"
    )?;
    // Appearance.
    let a = read("appearance", "appearance.json")?;
    writeln!(md, "## A content image on the target\n")?;
    writeln!(
        md,
        "A {}-pixel surface image in {:.1} s; the preview in {:.0} ms (relative RMS difference {:.3}).\n",
        a["size"],
        f(&a["seconds"]),
        f(&a["preview"]["median_ms"]),
        f(&a["preview"]["relative_rms_difference"])
    )?;
    writeln!(
        md,
        "![surface](appearance/appearance.png) ![camera](appearance/appearance-camera.png) ![preview](appearance/appearance-preview.png)\n"
    )?;
    writeln!(md, "## Run times\n")?;
    for (d, t) in &seconds {
        writeln!(md, "- {d}: {t:.1} s")?;
    }
    let tmp = out.join(".REPORT.md.tmp");
    std::fs::write(&tmp, md)?;
    std::fs::rename(&tmp, out.join("REPORT.md"))?;
    println!("\npaper: wrote {}", out.join("REPORT.md").display());
    Ok(())
}
