//! Where frames come from: a folder of 8-bit grayscale PNGs (sorted by name) or a video file
//! (OpenCV's videoio, converted to gray). A live camera comes with the devices crate.

use std::path::{Path, PathBuf};

use opencv::core::Mat;
use opencv::prelude::*;
use opencv::{imgproc, videoio};

use crate::error::CvContext;
use crate::{Frame, Result, TouchError};

/// A frame that owns its pixels, with a name for messages.
#[derive(Debug, Clone, PartialEq)]
pub struct OwnedFrame {
    /// File name or frame number.
    pub name: String,
    /// Width.
    pub width: usize,
    /// Height.
    pub height: usize,
    /// Pixels.
    pub pixels: Vec<u8>,
}

impl OwnedFrame {
    /// Borrow it as a [`Frame`].
    pub fn frame(&self) -> Frame<'_> {
        Frame { width: self.width, height: self.height, pixels: &self.pixels }
    }

    /// The pixel-wise mean of `frames` (rounded), named `name`: a background frame with less
    /// noise, as one records it at setup (the noise falls with the square root of their
    /// number). They must all have one size.
    pub fn mean(name: &str, frames: &[Frame<'_>]) -> Result<OwnedFrame> {
        let Some(first) = frames.first() else {
            return Err(TouchError::BadFrame {
                frame: name.into(),
                reason: "no frames to average".into(),
                fix: "give at least one frame".into(),
            });
        };
        let mut sum = vec![0u32; first.width * first.height];
        for (k, f) in frames.iter().enumerate() {
            f.check(&format!("{name}, frame {k}"))?;
            if (f.width, f.height) != (first.width, first.height) {
                return Err(TouchError::BadFrame {
                    frame: format!("{name}, frame {k}"),
                    reason: format!("{} x {}", f.width, f.height),
                    fix: format!("all frames must be {} x {} like the first", first.width, first.height),
                });
            }
            for (s, &p) in sum.iter_mut().zip(f.pixels) {
                *s += p as u32;
            }
        }
        let n = frames.len() as u32;
        let pixels = sum.into_iter().map(|s| ((s + n / 2) / n) as u8).collect();
        Ok(OwnedFrame { name: name.into(), width: first.width, height: first.height, pixels })
    }

    /// Read an 8-bit grayscale PNG.
    pub fn read_png(path: &Path) -> Result<OwnedFrame> {
        let name = path.display().to_string();
        let file = std::fs::File::open(path).map_err(|e| TouchError::Io { path: path.to_path_buf(), source: e })?;
        let bad = |reason: String| TouchError::BadFrame {
            frame: name.clone(),
            reason,
            fix: "frames are 8-bit grayscale PNGs (the IR camera's format)".into(),
        };
        let undecodable = |e| TouchError::Png { path: path.to_path_buf(), source: e };
        let mut reader = png::Decoder::new(std::io::BufReader::new(file)).read_info().map_err(undecodable)?;
        let info = reader.info();
        if info.color_type != png::ColorType::Grayscale || info.bit_depth != png::BitDepth::Eight {
            return Err(bad(format!("{:?} at {:?} bits", info.color_type, info.bit_depth)));
        }
        let (w, h) = (info.width as usize, info.height as usize);
        // From the header, before the pixels are allocated.
        too_large(w, h).map_err(bad)?;
        let mut buf = vec![0u8; reader.output_buffer_size().ok_or_else(|| bad("too large".into()))?];
        let out = reader.next_frame(&mut buf).map_err(undecodable)?;
        buf.truncate(out.buffer_size());
        if buf.len() != w * h {
            return Err(bad(format!("{} bytes for {w} x {h}", buf.len())));
        }
        Ok(OwnedFrame { name, width: w, height: h, pixels: buf })
    }
}

/// `Err(reason)` for a frame of more than [`base::limits::MAX_CAMERA_PIXELS`]: an IR camera's
/// frame is a megapixel or two, and the detector holds several copies of one.
fn too_large(width: usize, height: usize) -> std::result::Result<(), String> {
    if width.saturating_mul(height) > base::limits::MAX_CAMERA_PIXELS {
        return Err(format!(
            "{width} x {height}, more than the {} megapixels a camera frame may have",
            base::limits::MAX_CAMERA_PIXELS / 1_000_000
        ));
    }
    Ok(())
}

/// A stream of frames.
pub enum FrameSource {
    /// PNG files, in name order.
    Folder(std::vec::IntoIter<PathBuf>),
    /// A video file.
    Video {
        /// The capture.
        capture: videoio::VideoCapture,
        /// Frames read so far.
        index: usize,
    },
}

impl FrameSource {
    /// Frames from `path`: a folder of PNGs, or a video file.
    pub fn open(path: &Path) -> Result<FrameSource> {
        if path.is_dir() {
            let mut files: Vec<PathBuf> = std::fs::read_dir(path)
                .map_err(|e| TouchError::Io { path: path.to_path_buf(), source: e })?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("png")))
                .collect();
            files.sort();
            return Ok(FrameSource::Folder(files.into_iter()));
        }
        if !path.is_file() {
            return Err(TouchError::Io {
                path: path.to_path_buf(),
                source: std::io::Error::new(std::io::ErrorKind::NotFound, "no such folder or video file"),
            });
        }
        let capture =
            videoio::VideoCapture::from_file(&path.to_string_lossy(), videoio::CAP_ANY).cv("opening the video")?;
        if !capture.is_opened().cv("opening the video")? {
            return Err(TouchError::BadFrame {
                frame: path.display().to_string(),
                reason: "OpenCV cannot open it as a video".into(),
                fix: "give a folder of PNG frames or a video OpenCV can read".into(),
            });
        }
        // The frame size the container states, refused before a frame is decoded.
        let side = |prop| capture.get(prop).map(|v| if v.is_finite() && v > 0.0 { v as usize } else { 0 });
        let (w, h) = (
            side(videoio::CAP_PROP_FRAME_WIDTH).cv("frame width")?,
            side(videoio::CAP_PROP_FRAME_HEIGHT).cv("frame height")?,
        );
        too_large(w, h).map_err(|reason| TouchError::BadFrame {
            frame: path.display().to_string(),
            reason,
            fix: "record the IR camera at its own resolution (a megapixel or two)".into(),
        })?;
        Ok(FrameSource::Video { capture, index: 0 })
    }
}

impl Iterator for FrameSource {
    type Item = Result<OwnedFrame>;

    fn next(&mut self) -> Option<Self::Item> {
        match self {
            FrameSource::Folder(files) => files.next().map(|p| OwnedFrame::read_png(&p)),
            FrameSource::Video { capture, index } => {
                let mut m = Mat::default();
                match capture.read(&mut m) {
                    Ok(true) if !m.empty() => {}
                    Ok(_) => return None,
                    Err(e) => {
                        return Some(Err(TouchError::OpenCv { context: "reading a video frame".into(), source: e }));
                    }
                }
                *index += 1;
                let name = format!("frame {index}");
                Some((|| {
                    let mut gray = Mat::default();
                    if m.channels() == 1 {
                        m.convert_to(&mut gray, opencv::core::CV_8U, 1.0, 0.0).cv("8-bit")?;
                    } else {
                        imgproc::cvt_color_def(&m, &mut gray, imgproc::COLOR_BGR2GRAY).cv("to gray")?;
                    }
                    let (w, h) = (gray.cols() as usize, gray.rows() as usize);
                    too_large(w, h).map_err(|reason| TouchError::BadFrame {
                        frame: name.clone(),
                        reason,
                        fix: "record the IR camera at its own resolution".into(),
                    })?;
                    let pixels = gray.data_bytes().cv("frame data")?.to_vec();
                    Ok(OwnedFrame { name, width: w, height: h, pixels })
                })())
            }
        }
    }
}
