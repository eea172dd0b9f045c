//! Gray code structured light in the order OpenCV's `structured_light::GrayCodePattern`
//! generates it, widened by a *gray step* as the common capture layout does (each code cell
//! `step x step` projector pixels, against moire): for each column bit, most significant first,
//! the pattern and its inverse; then the row bits likewise; then a white and a black frame. So
//! captures taken by other tools decode here, and ours decode there.
//!
//! Decoding is per camera pixel and written by hand (the hot loop; rayon over rows): a pixel is
//! *lit* where white minus black exceeds the black threshold (in shadow or off the proxy
//! otherwise); each bit is the sign of pattern minus inverse, and the pixel is rejected where
//! any bit's difference is below the white threshold (it straddles a stripe edge, or the
//! signal is too weak to tell). Decoded coordinates are the centre of the code cell, in
//! OpenCV's pixel convention (pixel `i`'s centre at `i`): `step * code + (step - 1) / 2`.

use rayon::prelude::*;

use crate::{CalibrationError, Result};

/// A Gray code sequence for a projector of `width x height` pixels, cells `step` pixels wide.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GrayCode {
    /// Projector width (pixels).
    pub width: usize,
    /// Projector height (pixels).
    pub height: usize,
    /// Code cell size (pixels).
    pub step: usize,
}

/// The thresholds of decoding (8-bit levels), with the common layout's defaults.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Thresholds {
    /// White minus black must exceed this for a pixel to count as lit (default 40).
    pub black: u8,
    /// Each bit's |pattern - inverse| must reach this (default 5).
    pub white: u8,
}

impl Default for Thresholds {
    fn default() -> Self {
        Thresholds { black: 40, white: 5 }
    }
}

fn bits(n: usize) -> usize {
    (usize::BITS - (n.max(1) - 1).leading_zeros()) as usize
}

/// A projector resolution any pattern sequence accepts: 2 to 16384 pixels a side.
pub(crate) fn check_projector_size(width: usize, height: usize) -> Result<()> {
    if width < 2 || height < 2 || width > base::limits::MAX_IMAGE_SIDE_PX || height > base::limits::MAX_IMAGE_SIDE_PX {
        return Err(CalibrationError::InvalidValue {
            field: "projector size".into(),
            value: format!("{width}x{height}"),
            fix: "the projector's resolution, WxH, 2 to 16384 a side".into(),
        });
    }
    Ok(())
}

impl GrayCode {
    /// A sequence; errors name the field.
    pub fn new(width: usize, height: usize, step: usize) -> Result<GrayCode> {
        check_projector_size(width, height)?;
        if step == 0 || step > width.min(height) / 2 {
            return Err(CalibrationError::InvalidValue {
                field: "gray step".into(),
                value: step.to_string(),
                fix: "1 or more (the code cell's size in projector pixels; 1 unless the captures show moire)".into(),
            });
        }
        Ok(GrayCode { width, height, step })
    }

    /// The code's width and height in cells.
    pub fn cells(&self) -> (usize, usize) {
        ((self.width - 1) / self.step + 1, (self.height - 1) / self.step + 1)
    }

    /// Column and row bits.
    pub fn bits(&self) -> (usize, usize) {
        let (w, h) = self.cells();
        (bits(w), bits(h))
    }

    /// Frames in the sequence: the patterns, their inverses, white and black.
    pub fn frame_count(&self) -> usize {
        let (c, r) = self.bits();
        2 * (c + r) + 2
    }

    /// Frame `k` of the sequence as projector pixels (0 or 255, row-major).
    pub fn frame(&self, k: usize) -> Vec<u8> {
        let (cb, rb) = self.bits();
        let n = self.frame_count();
        let mut out = vec![0u8; self.width * self.height];
        if k + 2 == n {
            out.fill(255);
            return out;
        }
        if k + 1 >= n {
            return out;
        }
        let (column, bit, total) = if k < 2 * cb { (true, k / 2, cb) } else { (false, (k - 2 * cb) / 2, rb) };
        let inverse = k % 2 == 1;
        let on = |cell: usize| -> bool {
            let g = cell ^ (cell >> 1);
            ((g >> (total - 1 - bit)) & 1 == 1) != inverse
        };
        for y in 0..self.height {
            for x in 0..self.width {
                let cell = if column { x / self.step } else { y / self.step };
                out[y * self.width + x] = if on(cell) { 255 } else { 0 };
            }
        }
        out
    }

    /// Decode `frames` (the whole sequence, each `width x height` camera pixels) into projector
    /// coordinates per camera pixel.
    pub fn decode(&self, frames: &[&[u8]], width: usize, height: usize, t: Thresholds) -> Result<Decoded> {
        let n = self.frame_count();
        if frames.len() != n {
            return Err(CalibrationError::Capture {
                pose: "pattern sequence".into(),
                reason: format!("{} frames where a {}x{} projector with gray step {} gives {n}", frames.len(), self.width, self.height, self.step),
                fix: "capture the whole sequence (patterns and inverses, columns then rows, then white and black), or give the projector size and gray step it was made with".into(),
            });
        }
        if let Some(k) = frames.iter().position(|f| f.len() != width * height) {
            return Err(CalibrationError::Capture {
                pose: format!("frame {k}"),
                reason: format!("{} pixels where the others have {width}x{height}", frames[k].len()),
                fix: "every frame of a pose must come from the same camera at the same resolution".into(),
            });
        }
        let (cb, rb) = self.bits();
        let (cw, ch) = self.cells();
        let (white, black) = (frames[n - 2], frames[n - 1]);
        let half = (self.step as f32 - 1.0) * 0.5;
        let mut proj = vec![[f32::NAN; 2]; width * height];
        let mut lit = vec![false; width * height];
        proj.par_chunks_mut(width).zip(lit.par_chunks_mut(width)).enumerate().for_each(|(y, (row, lit_row))| {
            for x in 0..width {
                let i = y * width + x;
                if (white[i] as i32 - black[i] as i32) <= t.black as i32 {
                    continue;
                }
                lit_row[x] = true;
                let read = |first: usize, count: usize| -> Option<usize> {
                    let mut g = 0usize;
                    for b in 0..count {
                        let (p, q) = (frames[first + 2 * b][i] as i32, frames[first + 2 * b + 1][i] as i32);
                        if (p - q).abs() < t.white as i32 {
                            return None;
                        }
                        g = (g << 1) | usize::from(p > q);
                    }
                    // Gray to binary.
                    let mut v = g;
                    let mut s = g >> 1;
                    while s != 0 {
                        v ^= s;
                        s >>= 1;
                    }
                    Some(v)
                };
                let (Some(cx), Some(cy)) = (read(0, cb), read(2 * cb, rb)) else { continue };
                if cx < cw && cy < ch {
                    row[x] = [cx as f32 * self.step as f32 + half, cy as f32 * self.step as f32 + half];
                }
            }
        });
        Ok(Decoded { width, height, proj, lit })
    }
}

/// Projector coordinates per camera pixel.
#[derive(Debug, Clone)]
pub struct Decoded {
    /// Camera width.
    pub width: usize,
    /// Camera height.
    pub height: usize,
    /// Per camera pixel (row-major) the projector coordinates (OpenCV's convention), `NaN`
    /// where the pixel did not decode.
    pub proj: Vec<[f32; 2]>,
    /// Whether the pixel is lit by the projector (white - black above the black threshold).
    pub lit: Vec<bool>,
}

impl Decoded {
    /// The projector coordinates of camera pixel `(x, y)`, when it decoded.
    pub fn at(&self, x: usize, y: usize) -> Option<[f32; 2]> {
        let p = *self.proj.get(y * self.width + x)?;
        p[0].is_finite().then_some(p)
    }
    /// Share of lit pixels that decoded.
    pub fn coverage_of_lit(&self) -> f64 {
        let lit = self.lit.iter().filter(|l| **l).count();
        let ok = self.proj.iter().filter(|p| p[0].is_finite()).count();
        ok as f64 / lit.max(1) as f64
    }
    /// Share of all camera pixels that decoded.
    pub fn coverage(&self) -> f64 {
        self.proj.iter().filter(|p| p[0].is_finite()).count() as f64 / self.proj.len().max(1) as f64
    }

    /// [`CalibrationError::Coverage`] unless at least `needed` (a share of the camera's pixels)
    /// decoded. `what` names the view and `fix` says what to capture differently; the error
    /// adds what the lit pixels tell: none lit (the projector's light did not reach the camera),
    /// or lit but undecided (stripes too fine, or too little contrast).
    pub fn require_coverage(&self, what: &str, needed: f64, fix: &str) -> Result<()> {
        let have = self.coverage();
        if have >= needed {
            return Ok(());
        }
        let lit = self.lit.iter().filter(|l| **l).count() as f64 / self.lit.len().max(1) as f64;
        let seen = if lit < needed {
            format!("{:.1} % of the pixels were lit (white above black by the black threshold)", 100.0 * lit)
        } else {
            format!(
                "{:.1} % were lit but only {:.0} % of those decoded (the finest stripes too narrow for the camera, or too little contrast between a pattern and its inverse)",
                100.0 * lit,
                100.0 * self.coverage_of_lit()
            )
        };
        Err(CalibrationError::Coverage {
            what: what.into(),
            coverage_percent: 100.0 * have,
            needed_percent: 100.0 * needed,
            fix: format!("{seen}; {fix}"),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sequence_has_opencvs_length_and_decodes_to_every_cell() {
        let g = GrayCode::new(1366, 768, 1).unwrap();
        assert_eq!(g.bits(), (11, 10));
        assert_eq!(g.frame_count(), 44);
        let g4 = GrayCode::new(1920, 1080, 4).unwrap();
        assert_eq!(g4.cells(), (480, 270));
        assert_eq!(g4.frame_count(), 2 * (9 + 9) + 2);
        // A camera that sees the projector pixel for pixel decodes each pixel to itself.
        let g = GrayCode::new(200, 120, 3).unwrap();
        let frames: Vec<Vec<u8>> = (0..g.frame_count()).map(|k| g.frame(k)).collect();
        let refs: Vec<&[u8]> = frames.iter().map(|f| f.as_slice()).collect();
        let d = g.decode(&refs, 200, 120, Thresholds::default()).unwrap();
        for (x, y) in [(0, 0), (5, 7), (199, 119), (100, 60)] {
            let p = d.at(x, y).unwrap();
            assert_eq!(p, [(x / 3 * 3) as f32 + 1.0, (y / 3 * 3) as f32 + 1.0]);
        }
        assert_eq!(d.coverage(), 1.0);
        // Adjacent cells differ in one bit (the Gray property).
        let g = GrayCode::new(64, 64, 1).unwrap();
        let f: Vec<Vec<u8>> = (0..g.frame_count()).map(|k| g.frame(k)).collect();
        for x in 0..63 {
            let changed = (0..6).filter(|b| f[2 * b][x] != f[2 * b][x + 1]).count();
            assert_eq!(changed, 1);
        }
        assert!(g.decode(&refs[..3], 200, 120, Thresholds::default()).is_err());
    }

    #[test]
    fn a_sequence_with_too_little_decoded_says_whether_light_or_contrast_was_missing() {
        let g = GrayCode::new(200, 120, 1).unwrap();
        let frames: Vec<Vec<u8>> = (0..g.frame_count()).map(|k| g.frame(k)).collect();
        let decode = |f: &[Vec<u8>]| {
            let refs: Vec<&[u8]> = f.iter().map(|f| f.as_slice()).collect();
            g.decode(&refs, 200, 120, Thresholds::default()).unwrap()
        };
        let fix = "aim the projector at the proxy";
        decode(&frames).require_coverage("the proxy", 0.5, fix).unwrap();
        // The projector was off: every frame dark.
        let dark = vec![vec![12u8; 200 * 120]; g.frame_count()];
        let e = decode(&dark).require_coverage("the proxy", 0.01, fix).unwrap_err();
        let msg = e.to_string();
        assert!(matches!(e, CalibrationError::Coverage { coverage_percent, .. } if coverage_percent == 0.0), "{msg}");
        assert!(
            msg.contains("the proxy") && msg.contains("0.0 % of the pixels were lit") && msg.contains(fix),
            "{msg}"
        );
        // Lit, but a pattern and its inverse look alike (a projector stuck on white).
        let mut stuck = vec![vec![200u8; 200 * 120]; g.frame_count()];
        *stuck.last_mut().unwrap() = vec![10u8; 200 * 120];
        let e = decode(&stuck).require_coverage("pose capture_03", 0.01, fix).unwrap_err();
        assert!(e.to_string().contains("100.0 % were lit but only 0 % of those decoded"), "{e}");
    }
}
