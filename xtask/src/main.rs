//! Workspace automation. `cargo xtask ci` runs everything CI checks; `cargo xtask demo` runs the
//! main job on the built-in default rig; `cargo xtask bench` runs the benchmarks and prints the
//! figures.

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
    /// Only the layering check.
    Layering,
}

/// Debian packages the workspace needs to build (none yet: OpenCV arrives with `touch`).
const SYSTEM_PACKAGES: &[&str] = &[];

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
    run(cargo().args(["build", "--release", "--package", "shadowless"]))?;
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
