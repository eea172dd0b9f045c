//! The detector's settings: [`DetectorConfig`], its defaults, its checks and its TOML form.

use std::path::Path;

use crate::{Result, TouchError};

/// The detector's settings. Defaults suit the paper's camera (720 x 540, 8 bit) on the
/// simulated rig; `shadowless touch-eval` measures them.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DetectorConfig {
    /// With a background frame: each frame is divided by it and scaled so the background reads
    /// this level. This takes out the LEDs' falloff and the proxy's shading.
    pub flat_level: f64,
    /// With a background frame: pixels where the background is darker than this (DN) are
    /// ignored (off the proxy, or in its own shadow).
    pub min_background: f64,
    /// With a background frame: the valid region is shrunk by this many pixels, so the proxy's
    /// silhouette never counts as an edge.
    pub border_px: i32,
    /// Extra passes of 3 x 3 binomial smoothing (`[1 2 1]` both ways, variance 0.5 px^2 a
    /// pass) before the edge filter, which smooths by itself (sigma 1.22 px). For noisier
    /// cameras.
    pub smooth_passes: u32,
    /// Edge magnitude threshold, on `|dx| + |dy|` of the 7 x 7 Sobel-like filter of the
    /// flat-fielded frame, scaled to the brightness change per pixel (DN at `flat_level`).
    pub edge_threshold: f64,
    /// With a background frame: where the background has edges of its own (one part of the
    /// proxy in front of another, a crease, a shadow of the proxy on itself), a frame's edge
    /// must exceed both `edge_threshold` and this factor times the background's edge
    /// magnitude there (its largest in 3 x 3). A hand's light and shadow change such an edge's
    /// contrast by a fraction without any touch. Smooth surface, where the background's edges
    /// (the LEDs' falloff, its noise) stay under `edge_threshold / background_edge_factor`,
    /// keeps the plain threshold (0: off). Record the background as the mean of many frames
    /// ([`crate::OwnedFrame::mean`]), so that its noise stays small.
    pub background_edge_factor: f64,
    /// With a background frame: the camera's gain in photo-electrons per DN, for its shot
    /// noise (0: no noise model). The flat field divides by the background, so it amplifies
    /// the camera's noise where the background is dim: there the noise's own edges, and a
    /// soft shadow's border with noise on it, pass a threshold that suits the bright parts.
    /// With the model, a pixel whose flat-fielded noise, `flat_level / b * sqrt(b /
    /// noise_electrons_per_dn + noise_read_dn^2)` at background level `b`, exceeds that of a
    /// pixel at `flat_level` has its edges scaled down by the ratio: the threshold holds the
    /// same false-alarm rate over the frame (brighter pixels keep the plain threshold).
    /// The default is the simulated rig's camera (simrig's `IrCamera`: 10 e-/DN and 1 DN of
    /// read noise); [`crate::NoiseModel::fit`] measures a real camera's from a stack of
    /// background frames.
    pub noise_electrons_per_dn: f64,
    /// Read noise (DN, rms) of the noise model ([`Self::noise_electrons_per_dn`]).
    pub noise_read_dn: f64,
    /// How far the threshold rises with a camera noisier than the paper's, in units of the
    /// edge filter's noise: the threshold that pixels must pass is `edge_threshold +
    /// noise_threshold_sigmas * (n - n_paper)` where `n` is the rms of one gradient component
    /// of the filter on this noise model's noise at `flat_level` (after the extra smoothing),
    /// `n_paper` the same for the paper's camera (simrig's: 10 e-/DN, 1 DN), and the rise is
    /// never negative ([`Self::threshold_dn`]). Why: `edge_threshold` was chosen on the paper's
    /// camera, between the sharpest hover's shadow border and the weakest touch's edge. A
    /// hover's border lies under the threshold by a margin, and noise on it crosses that margin
    /// in short pieces, each small enough to pass the shape test, when the camera is noisier.
    /// The rise keeps the margin in units of the noise. A threshold scaled in proportion to the
    /// noise instead (the same crossing rate for the noise alone) loses the touches first
    /// (docs/touch-limits.md). The default, 2, was chosen on the paper plane's touch-eval with
    /// a 2.5 e-/DN, 3 DN camera (thresholds 5, 6 and 7: 6 the one with all touches and no
    /// hover); the hemisphere, the bunny and other sensors test it (0: off).
    pub noise_threshold_sigmas: f64,
    /// Closing kernel diameter (px): joins the edge pixels of one fingertip (0: none).
    pub close_px: i32,
    /// Opening kernel diameter (px): removes specks of noise (0: none).
    pub open_px: i32,
    /// Components whose bounding boxes come within this many pixels of each other are one
    /// blob (the pieces of one fingertip's edge): a closing's job, on the few components
    /// instead of every pixel (0: no merging).
    pub merge_px: i32,
    /// Smallest blob (px).
    pub min_area_px: i32,
    /// Largest blob (px).
    pub max_area_px: i32,
    /// Largest bounding-box aspect ratio (long side over short side).
    pub max_aspect: f64,
    /// Largest elongation ([`Blob::elongation`](crate::Blob::elongation)), in any orientation. A fingertip's outline
    /// is a short arc (3 to 6); the straight edge of a hand's shadow is a long stroke. Each LED
    /// is a point, so where an edge of the hand runs parallel to an LED array, its shadow
    /// on the target is sharp however far the hand is, and a threshold on sharpness alone
    /// takes it for a touch.
    pub max_elongation: f64,
    /// Hysteresis for the shape test: a blob's edge is followed, 8-connected, through pixels
    /// whose edge magnitude exceeds this fraction of the threshold ([`Self::threshold_dn`]), up to
    /// `trace_radius_px` from the blob's centroid, and that traced edge must also keep within
    /// `max_elongation` (0: off). Where a long, straight, soft border (a finger's or the hand's
    /// shadow, parallel to an LED bar) crosses the threshold, only a short piece of it does, and
    /// that piece is no longer than a fingertip's arc. Followed further at a lower level, it
    /// shows itself as the stroke it is; a fingertip's arc stays a curve (it joins, at most,
    /// the finger's shadow sides into a U or an L).
    pub trace_fraction: f64,
    /// How far the edge is followed from the blob's centroid (px).
    pub trace_radius_px: i32,
}

impl Default for DetectorConfig {
    fn default() -> Self {
        Self {
            flat_level: 128.0,
            min_background: 50.0,
            border_px: 6,
            smooth_passes: 0,
            edge_threshold: 5.0,
            background_edge_factor: 2.0,
            noise_electrons_per_dn: base::camera::SIM_ELECTRONS_PER_DN,
            noise_read_dn: base::camera::SIM_READ_NOISE_DN,
            noise_threshold_sigmas: 2.0,
            close_px: 0,
            open_px: 0,
            merge_px: 3,
            min_area_px: 16,
            max_area_px: 4000,
            max_aspect: 8.0,
            max_elongation: 7.0,
            trace_fraction: 0.5,
            trace_radius_px: 40,
        }
    }
}

impl DetectorConfig {
    /// Check the values.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &str, value: String, fix: &str| {
            Err(TouchError::InvalidValue { field: format!("detector.{field}"), value, fix: fix.into() })
        };
        if !(self.flat_level.is_finite() && self.flat_level > 0.0 && self.flat_level <= 255.0) {
            return bad("flat_level", self.flat_level.to_string(), "must lie in (0, 255]");
        }
        if !(self.min_background.is_finite() && (0.0..255.0).contains(&self.min_background)) {
            return bad("min_background", self.min_background.to_string(), "must lie in [0, 255)");
        }
        if !(0..=100).contains(&self.border_px) {
            return bad("border_px", self.border_px.to_string(), "must lie in 0..=100");
        }
        if self.smooth_passes > 16 {
            return bad("smooth_passes", self.smooth_passes.to_string(), "must lie in 0..=16");
        }
        if !(self.edge_threshold.is_finite() && self.edge_threshold > 0.0) {
            return bad("edge_threshold", self.edge_threshold.to_string(), "must be positive");
        }
        if !(self.background_edge_factor.is_finite() && self.background_edge_factor >= 0.0) {
            return bad(
                "background_edge_factor",
                self.background_edge_factor.to_string(),
                "must be finite and >= 0 (0: off)",
            );
        }
        if !(self.noise_electrons_per_dn.is_finite() && self.noise_electrons_per_dn >= 0.0) {
            return bad(
                "noise_electrons_per_dn",
                self.noise_electrons_per_dn.to_string(),
                "must be finite and >= 0 (0: no noise model)",
            );
        }
        if !(self.noise_read_dn.is_finite() && self.noise_read_dn >= 0.0) {
            return bad("noise_read_dn", self.noise_read_dn.to_string(), "must be finite and >= 0");
        }
        if !(self.noise_threshold_sigmas.is_finite() && (0.0..=10.0).contains(&self.noise_threshold_sigmas)) {
            return bad(
                "noise_threshold_sigmas",
                self.noise_threshold_sigmas.to_string(),
                "must lie in [0, 10] (0: off)",
            );
        }
        if !(0..=50).contains(&self.close_px) || !(0..=50).contains(&self.open_px) || !(0..=50).contains(&self.merge_px)
        {
            return bad(
                "close_px/open_px/merge_px",
                format!("{}/{}/{}", self.close_px, self.open_px, self.merge_px),
                "must lie in 0..=50",
            );
        }
        if !(self.min_area_px >= 1 && self.max_area_px >= self.min_area_px) {
            return bad(
                "min_area_px/max_area_px",
                format!("{}/{}", self.min_area_px, self.max_area_px),
                "need 1 <= min <= max",
            );
        }
        if !(self.max_aspect.is_finite() && self.max_aspect >= 1.0) {
            return bad("max_aspect", self.max_aspect.to_string(), "must be >= 1");
        }
        if self.max_elongation.is_nan() || self.max_elongation < 1.0 {
            return bad("max_elongation", self.max_elongation.to_string(), "must be >= 1 (inf: no limit)");
        }
        if !(self.trace_fraction.is_finite() && (0.0..=1.0).contains(&self.trace_fraction)) {
            return bad("trace_fraction", self.trace_fraction.to_string(), "must lie in [0, 1] (0: off)");
        }
        if !(1..=500).contains(&self.trace_radius_px) {
            return bad("trace_radius_px", self.trace_radius_px.to_string(), "must lie in 1..=500");
        }
        Ok(())
    }

    /// The edge threshold that pixels must pass (DN a pixel at `flat_level`): `edge_threshold`,
    /// raised for a camera noisier than the paper's ([`Self::noise_threshold_sigmas`]).
    pub fn threshold_dn(&self) -> f64 {
        let paper = DetectorConfig {
            noise_electrons_per_dn: base::camera::SIM_ELECTRONS_PER_DN,
            noise_read_dn: base::camera::SIM_READ_NOISE_DN,
            ..*self
        };
        let rise = (self.edge_noise_dn() - paper.edge_noise_dn()).max(0.0);
        self.edge_threshold + self.noise_threshold_sigmas * rise
    }

    /// The rms of one gradient component of the edge filter (after the extra smoothing) on
    /// white noise of the noise model's rms at `flat_level`, in DN a pixel (0 without a noise
    /// model).
    pub fn edge_noise_dn(&self) -> f64 {
        let e = self.noise_electrons_per_dn;
        if e <= 0.0 {
            return 0.0;
        }
        let sigma = (self.flat_level / e + self.noise_read_dn * self.noise_read_dn).sqrt();
        sigma * filter_noise_gain(self.smooth_passes)
    }

    /// Read a config from a TOML file; missing keys keep their defaults.
    pub fn load(path: &Path) -> Result<DetectorConfig> {
        let text = std::fs::read_to_string(path).map_err(|e| TouchError::Io { path: path.to_path_buf(), source: e })?;
        DetectorConfig::from_toml(&text, &path.display().to_string())
    }

    /// Read a config from TOML text (`origin` names the file in errors); missing keys keep
    /// their defaults.
    pub fn from_toml(text: &str, origin: &str) -> Result<DetectorConfig> {
        let c: DetectorConfig = toml::from_str(text).map_err(|e| TouchError::Toml {
            origin: origin.into(),
            fix: "see the keys of touch::DetectorConfig".into(),
            source: Box::new(e),
        })?;
        c.validate()?;
        Ok(c)
    }
}

/// The rms of one gradient component of the edge filter (the 7 x 7 Sobel-like filter, scaled
/// so that a unit ramp reads 1, after `smooth_passes` passes of `[1 2 1] / 4` both ways) on
/// white noise of unit rms: the product of the norms of its two separable factors.
pub(crate) fn filter_noise_gain(smooth_passes: u32) -> f64 {
    let conv = |a: &[f64], b: &[f64]| -> Vec<f64> {
        let mut out = vec![0.0; a.len() + b.len() - 1];
        for (i, x) in a.iter().enumerate() {
            for (j, y) in b.iter().enumerate() {
                out[i + j] += x * y;
            }
        }
        out
    };
    let mut along: Vec<f64> = [1.0, 4.0, 5.0, 0.0, -5.0, -4.0, -1.0].iter().map(|v| v / 32.0).collect();
    let mut across: Vec<f64> = [1.0, 6.0, 15.0, 20.0, 15.0, 6.0, 1.0].iter().map(|v| v / 64.0).collect();
    for _ in 0..smooth_passes {
        along = conv(&along, &[0.25, 0.5, 0.25]);
        across = conv(&across, &[0.25, 0.5, 0.25]);
    }
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    norm(&along) * norm(&across)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The filter's noise gain against a direct measurement: the rms of one gradient
    /// component of the filter's taps applied to seeded white noise.
    #[test]
    fn the_filter_noise_gain_matches_the_filter_on_white_noise() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let (w, h) = (160usize, 160usize);
        let img: Vec<f64> = (0..w * h).map(|_| rng.random::<f64>() * 12f64.sqrt() - 3f64.sqrt()).collect();
        let d = [1.0, 4.0, 5.0, 0.0, -5.0, -4.0, -1.0];
        let s = [1.0, 6.0, 15.0, 20.0, 15.0, 6.0, 1.0];
        let mut sum2 = 0.0;
        let mut n = 0.0;
        for y in 3..h - 3 {
            for x in 3..w - 3 {
                let mut g = 0.0;
                for (j, sj) in s.iter().enumerate() {
                    for (i, di) in d.iter().enumerate() {
                        g += sj * di * img[(y + j - 3) * w + x + i - 3];
                    }
                }
                sum2 += (g / (32.0 * 64.0)).powi(2);
                n += 1.0;
            }
        }
        let measured = (sum2 / n).sqrt();
        let gain = filter_noise_gain(0);
        assert!((measured / gain - 1.0).abs() < 0.03, "measured {measured}, gain {gain}");
        // Smoothing lowers it, and by less each pass.
        let g: Vec<f64> = (0..4).map(filter_noise_gain).collect();
        assert!(g.windows(2).all(|p| p[1] < p[0]), "{g:?}");
        assert!((g[0] - g[1]) > (g[1] - g[2]), "{g:?}");
    }

    /// The paper's camera keeps the threshold it was chosen on; a noisier one raises it by the
    /// stated number of noise units, a quieter one keeps it, and 0 turns the rise off.
    #[test]
    fn the_threshold_rises_with_a_noisier_camera_only() {
        let paper = DetectorConfig::default();
        assert_eq!(paper.threshold_dn(), paper.edge_threshold);
        let noisy = DetectorConfig { noise_electrons_per_dn: 2.5, noise_read_dn: 3.0, ..paper };
        let rise = noisy.threshold_dn() - paper.edge_threshold;
        let expected = 2.0 * filter_noise_gain(0) * ((128.0f64 / 2.5 + 9.0).sqrt() - (12.8f64 + 1.0).sqrt());
        assert!((rise - expected).abs() < 1e-9 && rise > 1.0, "{rise} {expected}");
        let quiet = DetectorConfig { noise_electrons_per_dn: 40.0, noise_read_dn: 0.5, ..paper };
        assert_eq!(quiet.threshold_dn(), paper.edge_threshold);
        let off = DetectorConfig { noise_threshold_sigmas: 0.0, ..noisy };
        assert_eq!(off.threshold_dn(), paper.edge_threshold);
        let no_model = DetectorConfig { noise_electrons_per_dn: 0.0, ..paper };
        assert_eq!(no_model.threshold_dn(), paper.edge_threshold);
    }
}
