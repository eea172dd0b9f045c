//! Phase shifting: sinusoidal fringes shown after the Gray code make the decoding sub-pixel.
//! The Gray code gives each camera pixel its code cell (`step` projector pixels wide); `steps`
//! fringes of period `period` projector pixels, each shifted by `period / steps`, give the
//! phase within a period, and the Gray code says which period (unwrapping). Columns first, then
//! rows; frames are 8-bit, pixel `i` of the projector showing phase `2 pi i / period` (OpenCV's
//! pixel convention: a camera pixel that sees projector pixel `i`'s centre decodes to `i`).
//!
//! Eight steps by default: with `N` steps the phase is blind to the fringe's harmonics below
//! `N - 1`, and a projector's gamma (2.2 on a typical one, the simulated one's too) puts most of
//! its distortion into the second to fourth, so four steps would bend the phase by about a
//! tenth of a period. The fringes are saved beside the Gray code as `phase_NN.png`; tools that
//! read the common layout's `graycode_*` frames ignore them.

use rayon::prelude::*;

use crate::{CalibrationError, Decoded, Result};

/// A phase-shift sequence.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PhaseShift {
    /// Projector width (pixels).
    pub width: usize,
    /// Projector height (pixels).
    pub height: usize,
    /// Fringe period (projector pixels).
    pub period: usize,
    /// Shifts per axis.
    pub steps: usize,
}

impl PhaseShift {
    /// A sequence for the Gray code of cells `gray_step` wide: the period is 8 cells (at least
    /// 8 pixels), so that the Gray code's own error (half a cell, a cell at stripe edges) stays
    /// well inside half a period, the unwrapping's margin.
    pub fn for_gray(width: usize, height: usize, gray_step: usize) -> Result<PhaseShift> {
        PhaseShift::new(width, height, (8 * gray_step).max(8), 8)
    }

    /// A sequence; errors name the field.
    pub fn new(width: usize, height: usize, period: usize, steps: usize) -> Result<PhaseShift> {
        crate::graycode::check_projector_size(width, height)?;
        if period < 4 || period > width.min(height) {
            return Err(CalibrationError::InvalidValue {
                field: "phase period".into(),
                value: period.to_string(),
                fix: "4 projector pixels or more, and no more than the projector's shorter side".into(),
            });
        }
        if !(3..=32).contains(&steps) {
            return Err(CalibrationError::InvalidValue {
                field: "phase steps".into(),
                value: steps.to_string(),
                fix: "3 to 32 shifts (8 is robust to a projector's gamma)".into(),
            });
        }
        Ok(PhaseShift { width, height, period, steps })
    }

    /// Frames in the sequence (columns, then rows).
    pub fn frame_count(&self) -> usize {
        2 * self.steps
    }

    /// Frame `k` as projector pixels (row-major, 8-bit).
    pub fn frame(&self, k: usize) -> Vec<u8> {
        let columns = k < self.steps;
        let shift = std::f64::consts::TAU * (k % self.steps) as f64 / self.steps as f64;
        let level = |i: usize| -> u8 {
            let phase = std::f64::consts::TAU * i as f64 / self.period as f64 - shift;
            (127.5 + 127.5 * phase.cos()).round().clamp(0.0, 255.0) as u8
        };
        let mut out = vec![0u8; self.width * self.height];
        for (y, row) in out.chunks_mut(self.width).enumerate() {
            for (x, v) in row.iter_mut().enumerate() {
                *v = level(if columns { x } else { y });
            }
        }
        out
    }

    /// Refine `decoded` (from the Gray code) with the fringes `frames` (the whole sequence,
    /// `decoded`'s size): where a pixel's fringe modulation reaches `min_modulation` (8-bit
    /// levels of the sinusoid's amplitude) and the phase agrees with the Gray code within
    /// `gray_step + 1` pixels, its coordinate becomes the phase's; elsewhere it keeps the Gray
    /// code's. Returns the refined decoding and the share of decoded pixels refined.
    pub fn refine(
        &self,
        decoded: &Decoded,
        frames: &[&[u8]],
        gray_step: usize,
        min_modulation: f64,
    ) -> Result<(Decoded, f64)> {
        let (w, h) = (decoded.width, decoded.height);
        if frames.len() != self.frame_count() {
            return Err(CalibrationError::Capture {
                pose: "phase sequence".into(),
                reason: format!(
                    "{} frames where {} steps on two axes give {}",
                    frames.len(),
                    self.steps,
                    self.frame_count()
                ),
                fix: "capture the whole phase-shift sequence (columns, then rows)".into(),
            });
        }
        if let Some(k) = frames.iter().position(|f| f.len() != w * h) {
            return Err(CalibrationError::Capture {
                pose: format!("phase frame {k}"),
                reason: format!("{} pixels where the Gray code's frames have {w}x{h}", frames[k].len()),
                fix: "capture the fringes with the same camera at the same resolution as the Gray code".into(),
            });
        }
        let n = self.steps;
        let (cos, sin): (Vec<f64>, Vec<f64>) = (0..n)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / n as f64;
                (a.cos(), a.sin())
            })
            .unzip();
        let period = self.period as f64;
        let tolerance = gray_step as f64 + 1.0;
        let mut out = decoded.clone();
        let refined: usize = out
            .proj
            .par_chunks_mut(w)
            .enumerate()
            .map(|(y, row)| {
                let mut count = 0;
                for (x, p) in row.iter_mut().enumerate() {
                    if !p[0].is_finite() {
                        continue;
                    }
                    let i = y * w + x;
                    // Pixels at the edge of the lit region keep the Gray code: a camera pixel
                    // that sees the proxy's silhouette and what lies behind mixes two phases.
                    // (Pixels beside a stripe edge the Gray code left undecided are lit and
                    // are refined.)
                    let lit = &decoded.lit;
                    let edge = x == 0
                        || y == 0
                        || x + 1 == w
                        || y + 1 == h
                        || !(lit[i - 1] && lit[i + 1] && lit[i - w] && lit[i + w]);
                    if edge {
                        continue;
                    }
                    let mut better = *p;
                    let mut ok = true;
                    for axis in 0..2 {
                        let (mut s, mut c) = (0.0, 0.0);
                        for k in 0..n {
                            let v = frames[axis * n + k][i] as f64;
                            s += v * sin[k];
                            c += v * cos[k];
                        }
                        let modulation = 2.0 * s.hypot(c) / n as f64;
                        if modulation < min_modulation {
                            ok = false;
                            break;
                        }
                        // I_k = A + B cos(phi - 2 pi k / N): sum I_k sin = N B sin(phi) / 2.
                        let fine = s.atan2(c).rem_euclid(std::f64::consts::TAU) / std::f64::consts::TAU * period;
                        let coarse = p[axis] as f64;
                        let d = (fine - coarse).rem_euclid(period);
                        let d = if d >= period / 2.0 { d - period } else { d };
                        if d.abs() > tolerance {
                            ok = false;
                            break;
                        }
                        better[axis] = (coarse + d) as f32;
                    }
                    if ok {
                        *p = better;
                        count += 1;
                    }
                }
                count
            })
            .sum();
        let total = decoded.proj.iter().filter(|p| p[0].is_finite()).count();
        Ok((out, refined as f64 / total.max(1) as f64))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{GrayCode, Thresholds};

    /// A camera that sees the projector stretched by 1.37 and shifted by a fraction of a pixel,
    /// averaging 4 x 4 samples a pixel, through a gamma of 2.2: the Gray code places each pixel
    /// to its cell (0.74 px RMS), the fringes to a fraction of a pixel (0.15), against the
    /// exact map.
    #[test]
    fn fringes_decode_to_a_fraction_of_a_pixel_through_a_gamma() {
        let (pw, ph, step) = (160, 120, 2);
        let gray = GrayCode::new(pw, ph, step).unwrap();
        let phase = PhaseShift::for_gray(pw, ph, step).unwrap();
        let (cw, chh) = (200, 150);
        let (scale, off) = (1.0 / 1.37, [3.3, 2.7]);
        // Camera pixel (x, y) sees projector coordinate off + scale * (x, y) (OpenCV convention).
        let render = |img: &[u8]| -> Vec<u8> {
            let mut out = vec![0u8; cw * chh];
            for y in 0..chh {
                for x in 0..cw {
                    let mut sum = 0.0;
                    for k in 0..16 {
                        let (sx, sy) = (
                            x as f64 - 0.5 + ((k % 4) as f64 + 0.5) / 4.0,
                            y as f64 - 0.5 + ((k / 4) as f64 + 0.5) / 4.0,
                        );
                        let (u, v) = (off[0] + scale * sx, off[1] + scale * sy);
                        let (i, j) = ((u + 0.5).floor() as usize, (v + 0.5).floor() as usize);
                        let level = img[j.min(ph - 1) * pw + i.min(pw - 1)] as f64 / 255.0;
                        sum += 0.02 + 0.9 * level.powf(2.2);
                    }
                    out[y * cw + x] = (255.0 * sum / 16.0).round() as u8;
                }
            }
            out
        };
        let gf: Vec<Vec<u8>> = (0..gray.frame_count()).map(|k| render(&gray.frame(k))).collect();
        let pf: Vec<Vec<u8>> = (0..phase.frame_count()).map(|k| render(&phase.frame(k))).collect();
        let grefs: Vec<&[u8]> = gf.iter().map(|f| f.as_slice()).collect();
        let prefs: Vec<&[u8]> = pf.iter().map(|f| f.as_slice()).collect();
        let decoded = gray.decode(&grefs, cw, chh, Thresholds::default()).unwrap();
        let (fine, share) = phase.refine(&decoded, &prefs, step, 10.0).unwrap();
        let rms = |d: &Decoded| {
            let (mut s, mut n) = (0.0, 0usize);
            for y in 0..chh {
                for x in 0..cw {
                    if let Some(p) = d.at(x, y) {
                        let truth = [off[0] + scale * x as f64, off[1] + scale * y as f64];
                        s += (p[0] as f64 - truth[0]).powi(2) + (p[1] as f64 - truth[1]).powi(2);
                        n += 1;
                    }
                }
            }
            (s / n.max(1) as f64).sqrt()
        };
        let (coarse, refined) = (rms(&decoded), rms(&fine));
        assert!(share > 0.95, "{share}");
        assert!(coarse > 0.5, "the Gray code alone: {coarse:.3} px");
        // The floor is the projector's square pixels: a camera pixel inside one projector pixel
        // sees one level, whatever part of it it covers (uniform within +-0.5 px: 0.29 RMS,
        // less where a camera pixel straddles two).
        assert!(refined < 0.2 && refined < coarse / 4.0, "with the fringes: {refined:.3} px (Gray alone {coarse:.3})");
        // A sequence of the wrong length is refused.
        assert!(phase.refine(&decoded, &prefs[..5], step, 10.0).is_err());
    }
}
