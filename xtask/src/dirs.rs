//! Where things are: the workspace, the target directory that cargo builds into, and the folders
//! that xtask writes its results to.
//!
//! Two roots, on purpose:
//! - what cargo builds (the binaries xtask runs, criterion's results) is read from the target
//!   directory that cargo itself reports (`cargo metadata`'s `target_directory`), which honours
//!   `CARGO_TARGET_DIR`, `build.target-dir` in any `.cargo/config.toml`, and the default
//!   `<workspace>/target`;
//! - what xtask makes for the user (`target/demo/`, `target/paper/`, `target/bench/`) stays at
//!   `<workspace root>/target/...`, whatever the target directory, because README sends the user
//!   there.

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result, bail};

use crate::util::{cargo, describe};

/// The workspace and the target directory, found once per run.
pub struct Dirs {
    /// The workspace root: the folder of the top Cargo.toml.
    pub root: PathBuf,
    /// Where cargo puts what it builds, as `cargo metadata` reports it.
    pub target: PathBuf,
}

impl Dirs {
    /// The workspace that this xtask belongs to, and its target directory from `cargo metadata`
    /// (run from `root`, as every cargo command of xtask is, so that all agree on a relative
    /// `CARGO_TARGET_DIR`).
    pub fn resolve() -> Result<Self> {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"))
            .parent()
            .context("xtask's manifest folder has no parent: xtask must sit in the workspace")?
            .to_path_buf();
        let target = target_directory(metadata_command(&root).current_dir(&root))?;
        Ok(Self { root, target })
    }

    /// A binary of `package` that `cargo build --release --package {package}` puts in the target
    /// directory.
    pub fn release_bin(&self, package: &str, name: &str) -> Bin {
        Bin { path: self.target.join("release").join(name), build: format!("cargo build --release -p {package}") }
    }

    /// A binary of `package` in the dev profile (`cargo build --package {package}`).
    pub fn debug_bin(&self, package: &str, name: &str) -> Bin {
        Bin { path: self.target.join("debug").join(name), build: format!("cargo build -p {package}") }
    }

    /// Where criterion writes its results: `CRITERION_HOME` when set (a relative one from the
    /// benches package's folder, where cargo runs the benchmarks), otherwise
    /// `<target directory>/criterion`, as criterion itself decides.
    pub fn criterion(&self) -> PathBuf {
        match std::env::var_os("CRITERION_HOME") {
            Some(home) => self.root.join("benches").join(home),
            None => self.target.join("criterion"),
        }
    }

    /// A folder of results for the user: `<workspace root>/target/{name}`, where README says they
    /// are, even when the target directory is elsewhere.
    pub fn results(&self, name: &str) -> PathBuf {
        self.root.join("target").join(name)
    }
}

/// A binary that cargo builds, and the command that builds it.
pub struct Bin {
    /// Where it is.
    pub path: PathBuf,
    /// The cargo command that puts it there.
    build: String,
}

impl Bin {
    /// A command that runs the binary; an error that says how to build it when it is not there.
    pub fn command(&self) -> Result<Command> {
        if !self.path.is_file() {
            bail!(
                "cannot start {}: no such file; run `{}` or check CARGO_TARGET_DIR and build.target-dir \
                 (xtask looks in the target directory that `cargo metadata` reports)",
                self.path.display(),
                self.build
            );
        }
        Ok(Command::new(&self.path))
    }
}

/// `cargo metadata` for the workspace of `root`, without resolving dependencies (fast, offline).
fn metadata_command(root: &Path) -> Command {
    let mut cmd = cargo();
    cmd.args(["metadata", "--format-version", "1", "--no-deps", "--manifest-path"]).arg(root.join("Cargo.toml"));
    cmd
}

/// The target directory that a `cargo metadata` command reports.
fn target_directory(cmd: &mut Command) -> Result<PathBuf> {
    let out = cmd.output().with_context(|| format!("cannot start {}", describe(cmd)))?;
    if !out.status.success() {
        let stderr = String::from_utf8_lossy(&out.stderr);
        bail!(
            "`{}` failed, so the target directory is unknown: {}",
            describe(cmd),
            stderr.lines().find(|l| !l.trim().is_empty()).unwrap_or("no message").trim()
        );
    }
    parse_target_directory(&out.stdout)
}

/// `target_directory` from the JSON of `cargo metadata --format-version 1`.
fn parse_target_directory(json: &[u8]) -> Result<PathBuf> {
    let v: serde_json::Value = serde_json::from_slice(json).context("cargo metadata printed no JSON")?;
    let dir = v["target_directory"].as_str().context("cargo metadata gave no target_directory")?;
    Ok(PathBuf::from(dir))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_target_directory() {
        let json = br#"{"packages":[],"workspace_members":[],"target_directory":"/x/y/target","version":1,"workspace_root":"/x/y"}"#;
        assert_eq!(parse_target_directory(json).unwrap(), PathBuf::from("/x/y/target"));
        let err = parse_target_directory(br#"{"version":1}"#).unwrap_err();
        assert_eq!(err.to_string(), "cargo metadata gave no target_directory");
        assert!(parse_target_directory(b"warning: not JSON").is_err());
    }

    /// A temporary workspace of one empty package; removed on drop.
    struct TempWorkspace(PathBuf);

    impl TempWorkspace {
        fn new(tag: &str, config: Option<&str>) -> Self {
            let dir = std::env::temp_dir().join(format!("shadowless-xtask-{tag}-{}", std::process::id()));
            let _ = std::fs::remove_dir_all(&dir);
            std::fs::create_dir_all(dir.join("src")).unwrap();
            std::fs::write(
                dir.join("Cargo.toml"),
                "[package]\nname = \"probe\"\nversion = \"0.0.0\"\nedition = \"2024\"\n\n[workspace]\n",
            )
            .unwrap();
            std::fs::write(dir.join("src/lib.rs"), "").unwrap();
            if let Some(config) = config {
                std::fs::create_dir_all(dir.join(".cargo")).unwrap();
                std::fs::write(dir.join(".cargo/config.toml"), config).unwrap();
            }
            Self(dir)
        }

        /// What cargo reports for it, with `CARGO_TARGET_DIR` set to `env` or removed (and
        /// `CARGO_BUILD_TARGET_DIR`, which would override its config, removed).
        fn target(&self, env: Option<&Path>) -> PathBuf {
            let mut cmd = metadata_command(&self.0);
            cmd.current_dir(&self.0).env_remove("CARGO_BUILD_TARGET_DIR");
            match env {
                Some(dir) => cmd.env("CARGO_TARGET_DIR", dir),
                None => cmd.env_remove("CARGO_TARGET_DIR"),
            };
            target_directory(&mut cmd).unwrap()
        }
    }

    impl Drop for TempWorkspace {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    #[test]
    fn cargo_reports_the_environment_and_the_config() {
        // (Not the default `<workspace>/target`: a user's own ~/.cargo/config.toml may move it.)
        let plain = TempWorkspace::new("plain", None);
        let elsewhere = std::env::temp_dir().join("somewhere-else");
        assert_eq!(plain.target(Some(&elsewhere)), elsewhere);
        // build.target-dir, relative to the folder that holds .cargo/.
        let configured = TempWorkspace::new("configured", Some("[build]\ntarget-dir = \"built\"\n"));
        assert_eq!(configured.target(None), configured.0.join("built"));
        // The environment wins over the config.
        assert_eq!(configured.target(Some(&elsewhere)), elsewhere);
    }

    #[test]
    fn results_stay_under_the_workspace_and_binaries_follow_the_target() {
        let dirs = Dirs { root: PathBuf::from("/ws"), target: PathBuf::from("/elsewhere/t") };
        assert_eq!(dirs.results("demo"), PathBuf::from("/ws/target/demo"));
        assert_eq!(dirs.release_bin("shadowless", "shadowless").path, PathBuf::from("/elsewhere/t/release/shadowless"));
        let missing = dirs.release_bin("shadowless", "shadowless").command().unwrap_err().to_string();
        assert!(
            missing.starts_with(
                "cannot start /elsewhere/t/release/shadowless: no such file; run `cargo build --release -p shadowless`"
            ),
            "{missing}"
        );
    }
}
