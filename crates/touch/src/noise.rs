//! The camera's temporal noise, measured by the photon-transfer method: frames of a still
//! scene give each pixel's mean and variance, and the variance grows linearly with the mean,
//! `var = mean / electrons_per_dn + read_dn^2` (shot noise and read noise; the 8-bit
//! quantisation's 1/12 DN^2 counts as read noise). The detector uses the model to hold its
//! false-alarm rate where the flat field amplifies the noise ([`DetectorConfig::noise_electrons_per_dn`]).

use crate::{DetectorConfig, Frame, Result, TouchError};

/// A camera's noise: variance (DN^2) `level / electrons_per_dn + read_dn^2` at `level` DN.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct NoiseModel {
    /// Photo-electrons per DN (the inverse of the photon-transfer slope).
    pub electrons_per_dn: f64,
    /// Read noise (DN, rms), with the quantisation's.
    pub read_dn: f64,
    /// Brightness levels (8 DN bins) that the fit used.
    pub levels: usize,
}

/// Bin width (DN) of the photon-transfer fit, and the fewest pixels a bin needs.
const BIN_DN: usize = 8;
const MIN_PIXELS: usize = 50;

impl NoiseModel {
    /// Fit the model to at least 4 frames of a still scene (the proxy with no hand, say: the
    /// frames a background is averaged from), named `name` in errors. Each pixel's mean and
    /// unbiased variance over the frames are binned by mean (8 DN bins, the dark and the
    /// saturated ends left out); the bins' mean variances are fitted by a line in the mean,
    /// each bin weighted by its pixel count over its variance squared (the variance of a
    /// variance estimate grows as its square); bins within 3 sigma of 0 or 255 are left out.
    /// The scene needs a range of brightness (at
    /// least two bins 24 DN apart), as a lit proxy has.
    pub fn fit(name: &str, frames: &[Frame<'_>]) -> Result<NoiseModel> {
        let bad = |reason: String, fix: &str| TouchError::BadFrame { frame: name.into(), reason, fix: fix.into() };
        if frames.len() < 4 {
            return Err(bad(
                format!("{} frame(s) for the noise fit", frames.len()),
                "give at least 4 frames of a still scene (more give a steadier fit)",
            ));
        }
        for (k, f) in frames.iter().enumerate() {
            f.check(&format!("{name} frame {k}"))?;
            if (f.width, f.height) != (frames[0].width, frames[0].height) {
                return Err(bad(
                    format!(
                        "frame {k} is {} x {}, frame 0 {} x {}",
                        f.width, f.height, frames[0].width, frames[0].height
                    ),
                    "all frames must have one size",
                ));
            }
        }
        let n = frames.len() as f64;
        let bins = 256 / BIN_DN;
        let (mut count, mut sum_mean, mut sum_var) = (vec![0usize; bins], vec![0f64; bins], vec![0f64; bins]);
        for i in 0..frames[0].pixels.len() {
            let (mut s, mut s2, mut lo, mut hi) = (0f64, 0f64, 255u8, 0u8);
            for f in frames {
                let v = f.pixels[i];
                s += v as f64;
                s2 += (v as f64) * (v as f64);
                lo = lo.min(v);
                hi = hi.max(v);
            }
            // Clipped at either end, the variance is not the camera's.
            if lo == 0 || hi == 255 {
                continue;
            }
            let mean = s / n;
            let var = (s2 - s * mean) / (n - 1.0);
            let b = (mean as usize / BIN_DN).min(bins - 1);
            count[b] += 1;
            sum_mean[b] += mean;
            sum_var[b] += var;
        }
        // The dark end (below 16 DN) is where the black level and clipping bend the line. A
        // bin within 3 sigma of either end of the range is left out too: there the pixels
        // that never clipped are the ones that happened to vary less.
        let points: Vec<(f64, f64, f64)> = (16 / BIN_DN..bins)
            .filter(|&b| count[b] >= MIN_PIXELS)
            .map(|b| {
                let c = count[b] as f64;
                let var = sum_var[b] / c;
                // Below the quantisation's 1/12 DN^2 a variance says nothing more.
                (sum_mean[b] / c, var, c / var.max(1.0 / 12.0).powi(2))
            })
            .filter(|&(mean, var, _)| mean - 3.0 * var.sqrt() > 0.0 && mean + 3.0 * var.sqrt() < 255.0)
            .collect();
        let span = points.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max)
            - points.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
        if points.len() < 2 || span < 24.0 {
            return Err(bad(
                format!("{} brightness level(s) with {MIN_PIXELS} or more unclipped pixels", points.len()),
                "the frames must show a scene with a range of brightness (the lit proxy), neither black nor saturated",
            ));
        }
        // Weighted least squares, var = a * mean + c.
        let (sw, sx, sy) = points.iter().fold((0.0, 0.0, 0.0), |(w, x, y), p| (w + p.2, x + p.2 * p.0, y + p.2 * p.1));
        let (mx, my) = (sx / sw, sy / sw);
        let (sxx, sxy) = points
            .iter()
            .fold((0.0, 0.0), |(xx, xy), p| (xx + p.2 * (p.0 - mx).powi(2), xy + p.2 * (p.0 - mx) * (p.1 - my)));
        let a = sxy / sxx;
        let c = my - a * mx;
        if !(a.is_finite() && a > 0.0) {
            return Err(bad(
                format!("the variance does not grow with brightness (slope {a:.3e} DN)"),
                "the frames must be of a still scene under steady light, taken one after another",
            ));
        }
        Ok(NoiseModel { electrons_per_dn: 1.0 / a, read_dn: c.max(0.0).sqrt(), levels: points.len() })
    }

    /// `config` with this noise model.
    pub fn apply(&self, config: DetectorConfig) -> DetectorConfig {
        DetectorConfig { noise_electrons_per_dn: self.electrons_per_dn, noise_read_dn: self.read_dn, ..config }
    }
}
