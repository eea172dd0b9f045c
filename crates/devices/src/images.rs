//! The image-sink projector: every frame it is shown is written as a PNG
//! (`frame_000000.png`, ...) into a folder, atomically. For runs without a projector, and for
//! tests that look at what a loop showed.

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::{Projector, Result, RgbFrame, check_frame};

/// A projector that writes what it shows.
pub struct ImageProjector {
    dir: PathBuf,
    size: (usize, usize),
    shown: u64,
}

impl ImageProjector {
    /// A `width` x `height` projector writing into `dir` (created if missing).
    pub fn new(dir: &Path, width: usize, height: usize) -> Result<ImageProjector> {
        if width == 0
            || height == 0
            || width > base::limits::MAX_IMAGE_SIDE_PX
            || height > base::limits::MAX_IMAGE_SIDE_PX
        {
            return Err(crate::DeviceError::InvalidValue {
                device: format!("images:{}", dir.display()),
                field: "size".into(),
                value: format!("{width} x {height}"),
                fix: format!("each side between 1 and {} px", base::limits::MAX_IMAGE_SIDE_PX),
            });
        }
        std::fs::create_dir_all(dir).map_err(|source| crate::DeviceError::Io {
            path: dir.to_owned(),
            action: "creating the projector's folder",
            source,
        })?;
        Ok(ImageProjector { dir: dir.to_owned(), size: (width, height), shown: 0 })
    }

    /// How many frames it has written.
    pub fn shown(&self) -> u64 {
        self.shown
    }

    /// The file of frame `n`.
    pub fn path_of(&self, n: u64) -> PathBuf {
        self.dir.join(format!("frame_{n:06}.png"))
    }
}

impl Projector for ImageProjector {
    fn describe(&self) -> String {
        format!("images:{} (PNG sink, {} x {})", self.dir.display(), self.size.0, self.size.1)
    }

    fn size(&self) -> (usize, usize) {
        self.size
    }

    fn show(&mut self, frame: &RgbFrame) -> Result<Instant> {
        check_frame(&self.describe(), self.size, frame)?;
        base::png::write_rgb8(&self.path_of(self.shown), frame.width, frame.height, &frame.rgb)?;
        self.shown += 1;
        Ok(Instant::now())
    }
}

impl Drop for ImageProjector {
    fn drop(&mut self) {
        // Black on drop, as every projector; a failure here has nowhere to go.
        let _ = self.black();
    }
}
