//! `cargo xtask ci`: everything CI checks. Also the system packages that the demo needs, and the
//! layering check on its own.

use std::path::Path;
use std::process::Command;

use anyhow::{Context, Result, bail};

use crate::util::{cargo, run};

/// Debian packages the workspace needs to build: OpenCV 4 and libclang for the `opencv` crate
/// (the `touch` crate).
pub const SYSTEM_PACKAGES: &[&str] = &["libopencv-dev", "clang", "libclang-dev"];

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

/// System packages, fmt, clippy, tests, bench build, layering.
pub fn ci() -> Result<()> {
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
pub fn ensure_system_packages(packages: &[&str]) -> Result<()> {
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
pub fn layering() -> Result<()> {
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
