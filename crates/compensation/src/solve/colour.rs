//! A colour frame compensated by one solve of its luminance ([`Compensator::frame_rgb_by_luminance`]).

use super::Compensator;
use crate::{CompensationError, FrameStats, Result};

/// Rec. 709 luminance weights on linear light (red, green, blue).
const LUMA: [f32; 3] = [0.2126, 0.7152, 0.0722];

impl Compensator<'_> {
    /// Compensate a rendered colour projector image by its luminance alone: `rgb` is the light
    /// of each pixel's red, green and blue (interleaved, row-major, fractions of white, black
    /// level included), its luminance (Rec. 709 weights on linear light) is solved as
    /// [`Self::frame_light`] solves a channel, and each pixel's three lights above black are
    /// scaled by what the solve did to its luminance (a pixel the solve lights from black
    /// gets that light gray). Writes the compensated lights into `out` (the same layout).
    ///
    /// One solve a frame instead of three: the plate's optics are the same for every colour
    /// (the simulated plate is gray), so what changes between the channels is only the
    /// content, and where the colour is locally even the scaled channels are what three solves
    /// would give. Where it changes sharply (a colour edge) the stray light and blur that cross
    /// the edge are corrected as the luminance's, not each colour's.
    pub fn frame_rgb_by_luminance(&mut self, rgb: &[f32], out: &mut Vec<f32>) -> Result<FrameStats> {
        let t = self.t;
        let n = t.width * t.height;
        if rgb.len() != 3 * n {
            return Err(CompensationError::InvalidValue {
                field: "projector light".into(),
                value: format!("{} values", rgb.len()),
                fix: format!(
                    "give three values (red, green, blue) per projector pixel ({} x {} x 3)",
                    t.width, t.height
                ),
            });
        }
        use rayon::prelude::*;
        // Rows of pixels in parallel, both ways (a million pixels each).
        let w = t.width;
        let mut luminance = vec![0f32; n];
        luminance.par_chunks_mut(w).zip(rgb.par_chunks(3 * w)).for_each(|(row, src)| {
            for (y, p) in row.iter_mut().zip(src.chunks_exact(3)) {
                *y = LUMA[0] * p[0] + LUMA[1] * p[1] + LUMA[2] * p[2];
            }
        });
        let (solved, stats) = self.frame_light(&luminance)?;
        let black = t.black;
        out.resize(3 * n, 0.0);
        out.par_chunks_mut(3 * w)
            .zip(rgb.par_chunks(3 * w))
            .zip(luminance.par_chunks(w).zip(solved.light.par_chunks(w)))
            .for_each(|((dst, src), (lum, sol))| {
                for (((o, p), y), s) in dst.chunks_exact_mut(3).zip(src.chunks_exact(3)).zip(lum).zip(sol) {
                    let above = y - black;
                    if above > 1e-6 {
                        let k = (s - black).max(0.0) / above;
                        for (o, c) in o.iter_mut().zip(p) {
                            *o = (black + (c - black).max(0.0) * k).clamp(black, 1.0);
                        }
                    } else {
                        o.fill(*s);
                    }
                }
            });
        Ok(stats)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;
    use crate::{SolverConfig, TransportConfig};
    use optics::LinearImage;

    fn transport() -> crate::Transport {
        crate::testing::board_transport(&TransportConfig::default())
    }

    #[test]
    fn a_colour_image_compensated_by_its_luminance_is_what_each_channel_would_be_where_its_colour_is_even() {
        let t = transport();
        let ramp = LinearImage::new(8, 8, (0..64).map(|i| 0.1 + 0.25 * (i / 8) as f32 / 7.0).collect()).unwrap();
        let mut a = Compensator::new(&t, SolverConfig::default()).unwrap();
        let gray = a.photometric_image(&ramp).unwrap().light;
        // One colour over the whole image: each channel the gray image's light above black
        // times its own factor.
        let tint = [0.6f32, 1.0, 0.8];
        let black = t.black;
        let rgb: Vec<f32> = gray.iter().flat_map(|l| tint.map(|k| black + k * (l - black))).collect();
        let mut by_channel: Vec<Compensator> = (0..3).map(|_| a.clone()).collect();
        let mut out = Vec::new();
        let mut expect = vec![Vec::new(); 3];
        for _ in 0..4 {
            a.frame_rgb_by_luminance(&rgb, &mut out).unwrap();
            for (c, comp) in by_channel.iter_mut().enumerate() {
                let channel: Vec<f32> = rgb.iter().skip(c).step_by(3).copied().collect();
                expect[c] = comp.frame_light(&channel).unwrap().0.light;
            }
        }
        let worst = (0..gray.len())
            .flat_map(|p| (0..3).map(move |c| (p, c)))
            .map(|(p, c)| (out[3 * p + c] - expect[c][p]).abs())
            .fold(0f32, f32::max);
        println!("luminance against three solves: worst {worst}");
        assert!(worst < 2e-3, "{worst}");
        // The compensation did something: the image is not the rendered one.
        let moved = out.iter().zip(&rgb).filter(|(a, b)| (*a - *b).abs() > 1e-3).count();
        assert!(moved * 20 > out.len() / 3, "{moved} of {} values changed", out.len());
        assert!(a.frame_rgb_by_luminance(&rgb[1..], &mut out).is_err());
    }
}
