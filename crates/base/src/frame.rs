//! Owned frames as devices deliver and take them: an 8-bit gray frame (with the 16-bit samples
//! where a camera gives them) and an 8-bit RGB frame, each with a sequence number and a
//! monotonic timestamp. They live here, not in the devices crate, so that touch and calibration
//! take frames without depending on devices.

use std::time::Instant;

/// A gray camera frame: row-major, row 0 at the top.
#[derive(Debug, Clone, PartialEq)]
pub struct GrayFrame {
    /// The camera's frame number, counting from 0 at open; a gap means dropped frames.
    pub seq: u64,
    /// When the frame was captured (or, for a replayed one, read), on the monotonic clock.
    pub timestamp: Instant,
    /// Pixels across.
    pub width: usize,
    /// Pixels down.
    pub height: usize,
    /// 8-bit samples, `width * height` of them.
    pub pixels: Vec<u8>,
    /// The full-depth samples (the low bits carry the extra precision) where the camera gives
    /// more than 8 bits; `pixels` then holds their top 8 bits.
    pub pixels16: Option<Vec<u16>>,
}

impl GrayFrame {
    /// An 8-bit frame stamped now. `None` when `pixels` does not hold `width * height` samples.
    pub fn new(seq: u64, width: usize, height: usize, pixels: Vec<u8>) -> Option<GrayFrame> {
        (width.checked_mul(height) == Some(pixels.len())).then(|| GrayFrame {
            seq,
            timestamp: Instant::now(),
            width,
            height,
            pixels,
            pixels16: None,
        })
    }

    /// The mean sample value (0 for an empty frame).
    pub fn mean(&self) -> f64 {
        if self.pixels.is_empty() {
            return 0.0;
        }
        self.pixels.iter().map(|&p| u64::from(p)).sum::<u64>() as f64 / self.pixels.len() as f64
    }
}

/// An RGB frame (8 bits a channel, interleaved, row-major, row 0 at the top), as a projector
/// shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct RgbFrame {
    /// The frame's number in the stream that made it.
    pub seq: u64,
    /// When the content was made (for a live app: when the IR frame it answers was captured),
    /// so that a projector's presentation time gives the latency.
    pub timestamp: Instant,
    /// Pixels across.
    pub width: usize,
    /// Pixels down.
    pub height: usize,
    /// `3 * width * height` bytes, R G B.
    pub rgb: Vec<u8>,
}

impl RgbFrame {
    /// A frame of one colour, stamped now.
    pub fn uniform(width: usize, height: usize, rgb: [u8; 3]) -> RgbFrame {
        let n = width.saturating_mul(height);
        let mut data = Vec::with_capacity(n.saturating_mul(3));
        for _ in 0..n {
            data.extend_from_slice(&rgb);
        }
        RgbFrame { seq: 0, timestamp: Instant::now(), width, height, rgb: data }
    }

    /// A frame from a function of the pixel (column, row), stamped now.
    pub fn from_fn(width: usize, height: usize, f: impl Fn(usize, usize) -> [u8; 3]) -> RgbFrame {
        let mut data = Vec::with_capacity(width.saturating_mul(height).saturating_mul(3));
        for y in 0..height {
            for x in 0..width {
                data.extend_from_slice(&f(x, y));
            }
        }
        RgbFrame { seq: 0, timestamp: Instant::now(), width, height, rgb: data }
    }

    /// Whether `rgb` holds exactly `3 * width * height` bytes.
    pub fn is_consistent(&self) -> bool {
        self.width.checked_mul(self.height).and_then(|n| n.checked_mul(3)) == Some(self.rgb.len())
    }

    /// The pixel at (column, row).
    pub fn pixel(&self, x: usize, y: usize) -> Option<[u8; 3]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let i = 3 * (y * self.width + x);
        self.rgb.get(i..i + 3).map(|p| [p[0], p[1], p[2]])
    }

    /// Rec. 709 luma of each pixel, 0..1 (on the 8-bit code values, no linearisation).
    pub fn luma(&self) -> Vec<f32> {
        self.rgb
            .chunks_exact(3)
            .map(|p| (0.2126 * f32::from(p[0]) + 0.7152 * f32::from(p[1]) + 0.0722 * f32::from(p[2])) / 255.0)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_check_their_sizes_and_read_back_pixels() {
        assert!(GrayFrame::new(0, 2, 2, vec![0; 3]).is_none());
        let g = GrayFrame::new(3, 2, 1, vec![10, 30]).unwrap();
        assert_eq!(g.mean(), 20.0);
        let f = RgbFrame::from_fn(3, 2, |x, y| [x as u8, y as u8, 7]);
        assert!(f.is_consistent());
        assert_eq!(f.pixel(2, 1), Some([2, 1, 7]));
        assert_eq!(f.pixel(3, 0), None);
        let w = RgbFrame::uniform(2, 2, [255, 255, 255]);
        assert!(w.luma().iter().all(|&l| (l - 1.0).abs() < 1e-5));
    }
}
