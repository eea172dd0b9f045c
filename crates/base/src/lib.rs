//! The small base every shadowless crate may depend on without pulling in anything heavy: atomic
//! file writes ([`write_atomic`]) and folders written as a whole ([`StagedDir`]), 8-bit PNG writing ([`png`]) and the one home of seed
//! derivation ([`seed`]), and the frames devices deliver ([`frame`]). It depends on `png`, `tempfile` and `thiserror` only, so that a crate
//! another rig reuses alone (the touch detector, say) does not drag meshes, ray casting or the
//! embedded fixtures along.
//!
//! Invariants: no meshes, no optics, no devices; a file written here is either wholly there or
//! not changed at all.
//!
//! ```
//! let dir = tempfile::tempdir().unwrap();
//! let path = dir.path().join("frame.png");
//! // A 2 x 1 gray frame, written atomically, then read back.
//! base::png::write_gray8(&path, 2, 1, &[0, 255]).unwrap();
//! let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&path).unwrap()));
//! assert_eq!(decoder.read_info().unwrap().info().width, 2);
//! // Seeds: one stream per purpose, unrelated across neighbouring seeds.
//! assert_ne!(base::seed::splitmix(1, 0), base::seed::splitmix(2, 0));
//! ```

mod atomic;
pub mod camera;
pub mod frame;
pub mod limits;
pub mod message;
pub mod png;
pub mod seed;
mod staged;

pub use atomic::write_atomic;
pub use staged::StagedDir;

use std::path::PathBuf;

/// Everything that can go wrong in the base crate.
#[derive(Debug, thiserror::Error)]
pub enum BaseError {
    /// A file could not be written (nothing at `path` changed).
    #[error("{}: {action} failed: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What was being done ("writing").
        action: &'static str,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// `--out` names a folder that holds files a shadowless run did not write: replacing it as
    /// a whole would delete them.
    #[error(
        "{}: the folder holds files shadowless did not write ({first} among them), and the results replace the folder as a whole; give a new or empty folder",
        path.display()
    )]
    ForeignFolder {
        /// The folder.
        path: PathBuf,
        /// One of the files in it.
        first: String,
    },
    /// An image's pixels do not match its stated size.
    #[error("{}: {len} bytes for a {width} x {height} image of {channels} channel(s): the caller's buffer is wrong", path.display())]
    ImageSize {
        /// The file.
        path: PathBuf,
        /// Pixels across.
        width: usize,
        /// Pixels down.
        height: usize,
        /// Bytes a pixel.
        channels: usize,
        /// Bytes given.
        len: usize,
    },
}

/// Shorthand for results of this crate.
pub type Result<T, E = BaseError> = std::result::Result<T, E>;

/// The pixel-wise mean of equally sized 8-bit frames, rounded to the nearest value (halves up):
/// a background recorded over many exposures, whose noise is then far under a frame's. `None`
/// for no frames or frames of different sizes.
pub fn mean8(frames: &[&[u8]]) -> Option<Vec<u8>> {
    let first = frames.first()?;
    if frames.iter().any(|f| f.len() != first.len()) {
        return None;
    }
    let mut sum = vec![0u32; first.len()];
    for f in frames {
        for (s, &p) in sum.iter_mut().zip(f.iter()) {
            *s += u32::from(p);
        }
    }
    let n = frames.len() as u32;
    Some(sum.into_iter().map(|s| ((s + n / 2) / n) as u8).collect())
}
