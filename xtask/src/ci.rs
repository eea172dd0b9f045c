//! `cargo xtask ci`: everything CI checks. Also the system packages that the demo needs, the
//! layering check on its own, and xtask's selftest (it finds the binaries where cargo put them).

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result, bail};

use crate::dirs::Dirs;
use crate::util::{cargo, run, run_captured};

/// Debian packages the workspace needs to build and test: OpenCV 4 and libclang for the
/// `opencv` crate (touch, the devices' camera); avr-gcc and avr-libc for the LED board's
/// firmware; Xvfb for the window projector's test (x11rb speaks X11 itself, no X libraries); GStreamer's base and good
/// plugins for the live camera test (`videotestsrc`); ffmpeg for the interactive session's MP4.
pub const SYSTEM_PACKAGES: &[&str] = &[
    "libopencv-dev",
    "clang",
    "libclang-dev",
    "make",
    "gcc-avr",
    "avr-libc",
    "xvfb",
    "gstreamer1.0-plugins-base",
    "gstreamer1.0-plugins-good",
    "ffmpeg",
];

/// Crates that must never be below the pure computation crates, even transitively.
const FORBIDDEN_BELOW_CORE: &[&str] = &[
    "shadowless-devices",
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
const CORE_CRATES: &[&str] = &[
    "shadowless-base",
    "shadowless-reports",
    "shadowless-geometry",
    "shadowless-rig",
    "shadowless-optics",
    "shadowless-mask",
    "shadowless-render",
    "shadowless-compensation",
    "shadowless-simrig",
];

/// The devices crate with no features: its traits and plain backends, free of every heavy
/// backend (each behind its own feature) and of the simulation.
const DEVICES_CORE: &[&str] = &["opencv", "serialport", "winit", "softbuffer", "x11rb", "shadowless-simrig"];

/// The simulation's crates: the live code (the touch sensor and its app) never carries them, so
/// that the same loop runs on a real rig.
const SIMULATION: &[&str] = &["shadowless-simrig", "shadowless-optics", "shadowless-mask", "shadowless-studies"];

/// Each live crate, and what it must not carry even transitively: the touch crate stays small
/// enough to reuse alone (no meshes, no BVH, no embedded fixtures), and the live touch app
/// carries no simulation.
const LIVE_RULES: &[(&str, &[&str])] = &[
    (
        "shadowless-touch",
        &["shadowless-geometry", "bvh", "shadowless-fixtures", "shadowless-simrig", "shadowless-optics"],
    ),
    ("shadowless-touch-app", SIMULATION),
    ("shadowless-devices", DEVICES_CORE),
    // Calibration takes frames and meshes: captures from any tool calibrate there.
    (
        "shadowless-calibration",
        &["shadowless-devices", "shadowless-simrig", "shadowless-optics", "serialport", "winit", "x11rb"],
    ),
];

/// System packages, fmt, clippy, the firmware build, tests (every backend), xtask's selftest
/// from another target directory, the hardware-in-the-loop checks on the simulated rig, bench
/// build, a short fuzzing run, layering.
pub fn ci(dirs: &Dirs) -> Result<()> {
    ensure_system_packages(SYSTEM_PACKAGES)?;
    run(cargo().args(["fmt", "--all", "--check"]))?;
    run(cargo().args(["clippy", "--workspace", "--all-targets", "--all-features", "--", "-D", "warnings"]))?;
    firmware()?;
    // Every backend's tests, and none of them may skip: the Xvfb window, the GStreamer camera.
    run(cargo()
        .args(["test", "--workspace", "--all-features"])
        .env("SHADOWLESS_REQUIRE_XVFB", "1")
        .env("SHADOWLESS_REQUIRE_GST", "1"))?;
    selftest_elsewhere(dirs)?;
    crate::hil::hil(dirs, None)?;
    run(cargo().args(["bench", "--package", "shadowless-benches", "--no-run"]))?;
    // A short seeded fuzzing run of every parser (`cargo xtask fuzz` runs 20 times as many).
    crate::fuzz::fuzz(dirs, 50_000, 1)?;
    layering()?;
    eprintln!("xtask ci: all checks passed");
    Ok(())
}

/// Build the LED board's firmware with avr-gcc and print its flash and RAM use.
pub fn firmware() -> Result<()> {
    run(Command::new("make").args(["-C", "firmware/ir-leds", "all", "size"]))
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
        bail!("missing system packages {0}; install them with `sudo apt-get install -y {0}`", missing.join(" "));
    }
    run(Command::new("apt-get").arg("update"))?;
    run(Command::new("apt-get").args(["install", "-y", "--no-install-recommends"]).args(&missing))?;
    Ok(())
}

/// Fail when a pure computation crate depends, even transitively, on a device or window crate.
pub fn layering() -> Result<()> {
    let mut problems = Vec::new();
    let rules = CORE_CRATES.iter().map(|k| (*k, FORBIDDEN_BELOW_CORE)).chain(LIVE_RULES.iter().copied());
    for (krate, forbidden) in rules {
        let out = run_captured(cargo().args([
            "tree",
            "--package",
            krate,
            "--edges",
            "normal,build",
            "--prefix",
            "none",
            "--format",
            "{p}",
        ]))?;
        for line in String::from_utf8_lossy(&out.stdout).lines() {
            let name = line.split_whitespace().next().unwrap_or("");
            if forbidden.contains(&name) {
                problems.push(format!("{krate} depends on {name}"));
            }
        }
    }
    if !problems.is_empty() {
        bail!(
            "layering violated (the core crates stay free of OpenCV, serial ports and windows; touch of meshes; the live touch app of the simulation; see ARCHITECTURE.md):\n  {}",
            problems.join("\n  ")
        );
    }
    eprintln!(
        "layering: {} core crates free of {}; touch free of meshes; the touch app free of {}; devices without features free of {}",
        CORE_CRATES.len(),
        FORBIDDEN_BELOW_CORE.join(", "),
        SIMULATION.join(", "),
        DEVICES_CORE.join(", ")
    );
    Ok(())
}

/// `cargo xtask selftest`: build the `shadowless` binary and run `shadowless --version` from the
/// target directory that `cargo metadata` reports, as demo, bench and paper run theirs. With
/// `CARGO_TARGET_DIR` set, first check that the target directory is the one it names.
pub fn selftest(dirs: &Dirs) -> Result<()> {
    if let Some(named) = std::env::var_os("CARGO_TARGET_DIR") {
        // Relative to the workspace root, xtask's working directory and that of every cargo it runs.
        let named = std::path::absolute(&named).context("CARGO_TARGET_DIR")?;
        if dirs.target != named {
            bail!(
                "xtask resolved the target directory to {} but CARGO_TARGET_DIR names {}",
                dirs.target.display(),
                named.display()
            );
        }
    }
    // Built as ci's test step builds it: `cargo test --workspace` unifies features over the whole
    // workspace and its dev-dependencies, and a plain `cargo build -p shadowless` would choose
    // others (serde's, for one) and rebuild most of the graph. After that step this builds
    // nothing; it leaves the binary in `<target>/debug/`, where the CLI's tests need it.
    run(cargo().args(["test", "--workspace", "--no-run"]))?;
    let bin = dirs.debug_bin("shadowless", "shadowless");
    let out = run_captured(bin.command()?.arg("--version"))?;
    let version = String::from_utf8_lossy(&out.stdout);
    if !version.starts_with("shadowless ") {
        bail!("`{} --version` printed {:?}, not `shadowless <version>`", bin.path.display(), version.trim());
    }
    eprintln!("selftest: {} is {}", bin.path.display(), version.trim());
    Ok(())
}

/// Run `cargo xtask selftest` with `CARGO_TARGET_DIR` naming a folder that is not
/// `<workspace>/target`: a symlink, in the system's temporary folder, to the target directory in
/// use, removed afterwards.
///
/// Why a symlink: a fresh, empty target directory would make cargo rebuild every dependency
/// (OpenCV's bindings among them: many minutes on 2 cores). Cargo's fingerprints do not depend on
/// where the target directory is (dep-info is stored relative to it, build scripts' `OUT_DIR` is
/// rewritten), so through the symlink cargo finds what the test step just built and builds
/// nothing, while every path that xtask forms, the binary it starts included, is spelled under the
/// symlink: xtask must take it from `cargo metadata`. The file is the same one that
/// `<workspace>/target/debug/shadowless` names when the target directory is the default, so
/// starting it would not tell a stale path from the right one; the selftest's check that the
/// resolved directory is the one `CARGO_TARGET_DIR` names does.
fn selftest_elsewhere(dirs: &Dirs) -> Result<()> {
    let link = std::env::temp_dir().join(format!("shadowless-xtask-selftest-{}", std::process::id()));
    let _ = std::fs::remove_file(&link);
    #[cfg(unix)]
    std::os::unix::fs::symlink(&dirs.target, &link)
        .with_context(|| format!("cannot make the symlink {} to {}", link.display(), dirs.target.display()))?;
    #[cfg(not(unix))]
    let link = dirs.target.clone(); // No cheap symlink: the target directory itself, named explicitly.
    let _remove = RemoveOnDrop(link.clone());
    run(cargo().args(["xtask", "selftest"]).env("CARGO_TARGET_DIR", &link))
}

/// Removes a symlink when dropped.
struct RemoveOnDrop(PathBuf);

impl Drop for RemoveOnDrop {
    fn drop(&mut self) {
        if self.0.is_symlink() {
            let _ = std::fs::remove_file(&self.0);
        }
    }
}
