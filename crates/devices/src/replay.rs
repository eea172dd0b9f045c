//! The replay camera: a folder of PNG frames (8- or 16-bit, gray or colour, converted to gray),
//! delivered in name order, as a recorded session played back. At the end of the recording a
//! grab is [`DeviceError::Gone`]. With a frame rate configured, frames are paced at it.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use crate::{Camera, CameraSettings, DeviceError, GrayFrame, Result};

/// Frames from a folder of PNGs.
pub struct ReplayCamera {
    dir: PathBuf,
    files: Vec<PathBuf>,
    next: usize,
    size: (usize, usize),
    settings: CameraSettings,
    last: Option<Instant>,
}

impl ReplayCamera {
    /// The PNGs in `dir`, sorted by name; the first one fixes the frame size.
    pub fn open(dir: &Path) -> Result<ReplayCamera> {
        let device = format!("file:{}", dir.display());
        let entries = std::fs::read_dir(dir).map_err(|e| DeviceError::Open {
            device: device.clone(),
            reason: e.to_string(),
            fix: "give a folder of PNG frames (or a video file)".into(),
        })?;
        let mut files: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("png")))
            .collect();
        files.sort();
        let Some(first) = files.first() else {
            return Err(DeviceError::Open {
                device,
                reason: "the folder holds no .png files".into(),
                fix: "record frames into it first, or point the rig's [devices] at another camera".into(),
            });
        };
        let (w, h) = image::image_dimensions(first).map_err(|e| DeviceError::Open {
            device: device.clone(),
            reason: format!("{}: {e}", first.display()),
            fix: "frames must be PNG images".into(),
        })?;
        if (w as usize).saturating_mul(h as usize) > base::limits::MAX_CAMERA_PIXELS {
            return Err(DeviceError::Open {
                device: device.clone(),
                reason: format!(
                    "{}: {w} x {h} is more than the {} megapixels a camera frame may have",
                    first.display(),
                    base::limits::MAX_CAMERA_PIXELS / 1_000_000
                ),
                fix: "record the frames at the camera's own resolution".into(),
            });
        }
        Ok(ReplayCamera {
            dir: dir.to_owned(),
            files,
            next: 0,
            size: (w as usize, h as usize),
            settings: CameraSettings::default(),
            last: None,
        })
    }

    /// Frames in the recording.
    pub fn len(&self) -> usize {
        self.files.len()
    }

    /// Whether the recording is empty (never: [`ReplayCamera::open`] refuses an empty folder).
    pub fn is_empty(&self) -> bool {
        self.files.is_empty()
    }

    fn device(&self) -> String {
        format!("file:{}", self.dir.display())
    }
}

impl Camera for ReplayCamera {
    fn describe(&self) -> String {
        format!("{} (replay of {} PNG frames, {} x {})", self.device(), self.files.len(), self.size.0, self.size.1)
    }

    fn size(&self) -> (usize, usize) {
        self.size
    }

    fn configure(&mut self, settings: &CameraSettings) -> Result<CameraSettings> {
        if let Some(fps) = settings.fps.filter(|f| !(f.is_finite() && *f > 0.0 && *f <= 10_000.0)) {
            return Err(DeviceError::InvalidValue {
                device: self.device(),
                field: "fps".into(),
                value: fps.to_string(),
                fix: "a frame rate above 0 and at most 10000".into(),
            });
        }
        // A recording has no exposure or gain to change.
        self.settings = CameraSettings { exposure_us: None, gain_db: None, ..*settings };
        Ok(self.settings)
    }

    fn grab(&mut self) -> Result<GrayFrame> {
        let Some(path) = self.files.get(self.next).cloned() else {
            return Err(DeviceError::Gone {
                device: self.device(),
                reason: format!("the recording ended after {} frames", self.files.len()),
                fix: "replay it again (reopen), or record a longer one".into(),
            });
        };
        if let (Some(fps), Some(last)) = (self.settings.fps, self.last) {
            let due = last + Duration::from_secs_f64(1.0 / fps);
            std::thread::sleep(due.saturating_duration_since(Instant::now()));
        }
        // The header first: a frame of another size is refused before it is decoded.
        let (hw, hh) = image::image_dimensions(&path).map_err(|e| DeviceError::Protocol {
            device: self.device(),
            reason: format!("{}: not a readable PNG: {e}", path.display()),
        })?;
        if (hw as usize, hh as usize) != self.size {
            return Err(DeviceError::Protocol {
                device: self.device(),
                reason: format!(
                    "{} is {hw} x {hh}, the recording's first frame {} x {}",
                    path.display(),
                    self.size.0,
                    self.size.1
                ),
            });
        }
        let img = image::open(&path).map_err(|e| DeviceError::Protocol {
            device: self.device(),
            reason: format!("{}: not a readable PNG: {e}", path.display()),
        })?;
        let (w, h) = (img.width() as usize, img.height() as usize);
        if (w, h) != self.size {
            return Err(DeviceError::Protocol {
                device: self.device(),
                reason: format!(
                    "{} is {w} x {h}, the recording's first frame {} x {}",
                    path.display(),
                    self.size.0,
                    self.size.1
                ),
            });
        }
        let wide = matches!(img.color().bytes_per_pixel() / img.color().channel_count(), 2);
        let pixels16 = wide.then(|| img.to_luma16().into_raw());
        let pixels = img.to_luma8().into_raw();
        let seq = self.next as u64;
        self.next += 1;
        let now = Instant::now();
        self.last = Some(now);
        Ok(GrayFrame { seq, timestamp: now, width: w, height: h, pixels, pixels16 })
    }

    fn dropped(&self) -> u64 {
        0
    }
}
