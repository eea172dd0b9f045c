//! The CLI's side of an experiment: indicatif bars for its phases, its lines on stdout, its
//! images as PNG files in the output folder (atomically), and its report as JSON.

use std::path::{Path, PathBuf};

use simrig::Image;

/// Writes an experiment's images under `out` and prints its lines.
pub struct OutputSink {
    /// The output folder.
    pub out: PathBuf,
}

/// A bar that clears itself when the phase ends.
struct Phase(crate::mask::Bar);

impl optics::Progress for Phase {
    fn start(&self, total: u64) {
        self.0.start(total);
    }
    fn advance(&self, n: u64) {
        self.0.advance(n);
    }
}

impl Drop for Phase {
    fn drop(&mut self) {
        self.0.0.finish_and_clear();
    }
}

impl simrig::Sink for OutputSink {
    fn phase(&self, what: &str, unit: &str) -> Box<dyn optics::Progress + '_> {
        Box::new(Phase(crate::mask::bar_of(what, unit)))
    }

    fn say(&self, line: &str) {
        println!("{line}");
    }

    fn image(&self, name: &str, image: Image<'_>) -> Result<(), String> {
        let path = self.out.join(name);
        let written = match image {
            Image::Gray { width, height, pixels } => base::png::write_gray8(&path, width, height, pixels),
            Image::Rgb { width, height, pixels } => base::png::write_rgb8(&path, width, height, pixels),
        };
        written.map_err(|e| e.to_string())
    }
}

/// Write `report` as pretty JSON to `path`, atomically.
pub fn write_report<T: serde::Serialize>(path: &Path, report: &T) -> anyhow::Result<()> {
    let bytes = serde_json::to_vec_pretty(report)?;
    base::write_atomic(path, |w| w.write_all(&bytes))?;
    Ok(())
}
