//! The frame the detector takes ([`Frame`]) and the part of it that it processes
//! ([`Region`]).

use crate::{Result, TouchError};

/// An 8-bit grayscale frame, row-major, row 0 at the top.
#[derive(Debug, Clone, Copy)]
pub struct Frame<'a> {
    /// Width (pixels).
    pub width: usize,
    /// Height (pixels).
    pub height: usize,
    /// `width * height` pixel values.
    pub pixels: &'a [u8],
}

impl Frame<'_> {
    pub(crate) fn check(&self, name: &str) -> Result<()> {
        if self.width == 0 || self.height == 0 {
            return Err(TouchError::BadFrame {
                frame: name.into(),
                reason: format!("empty ({} x {})", self.width, self.height),
                fix: "frames need at least one pixel".into(),
            });
        }
        if self.pixels.len() != self.width * self.height {
            return Err(TouchError::BadFrame {
                frame: name.into(),
                reason: format!("{} bytes for {} x {} pixels", self.pixels.len(), self.width, self.height),
                fix: "an 8-bit grayscale frame has one byte per pixel".into(),
            });
        }
        if self.width > base::limits::MAX_IMAGE_SIDE_PX || self.height > base::limits::MAX_IMAGE_SIDE_PX {
            return Err(TouchError::BadFrame {
                frame: name.into(),
                reason: format!("{} x {} pixels", self.width, self.height),
                fix: format!("at most {} pixels a side", base::limits::MAX_IMAGE_SIDE_PX),
            });
        }
        Ok(())
    }
}

/// The rectangle of the frame that the detector processes
/// ([`Detector::region`](crate::Detector::region)): the bounding box of the valid region (the
/// whole frame without a background). In frame pixels: the columns `x..x + width` and the rows
/// `y..y + height`. The debug stages cover it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
pub struct Region {
    /// Its left column (pixels from the frame's left edge).
    pub x: usize,
    /// Its top row (pixels from the frame's top edge).
    pub y: usize,
    /// Width (pixels).
    pub width: usize,
    /// Height (pixels).
    pub height: usize,
}
