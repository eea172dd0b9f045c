//! A colour frame compensated by one solve of its luminance ([`Compensator::frame_rgb_by_luminance`]).

use super::Compensator;
use crate::pixels::RgbIo;
use crate::{CompensationError, FrameStats, Result};

impl Compensator<'_> {
    /// Compensate a rendered colour projector image by its luminance alone: `rgb` is the light
    /// of each pixel's red, green and blue (interleaved, row-major, fractions of white, black
    /// level included), its luminance (Rec. 709 weights on linear light) is solved as
    /// [`Self::frame_light`] solves a channel, and each pixel's three lights above black are
    /// scaled by what the solve did to its luminance (a pixel the solve lights from black
    /// gets that light gray). Writes the compensated lights into `out` (the same layout). Only
    /// the pixels that light the target are read, as in [`Self::frame_light`].
    ///
    /// One solve a frame instead of three: the plate's optics are the same for every colour
    /// (the simulated plate is gray), so what changes between the channels is only the
    /// content, and where the colour is locally even the scaled channels are what three solves
    /// would give. Where it changes sharply (a colour edge) the stray light and blur that cross
    /// the edge are corrected as the luminance's, not each colour's.
    pub fn frame_rgb_by_luminance(&mut self, rgb: &[f32], out: &mut Vec<f32>) -> Result<FrameStats> {
        let t = self.t;
        check_rgb_len(t, rgb.len(), "projector light")?;
        let colour = |p: usize| [rgb[3 * p], rgb[3 * p + 1], rgb[3 * p + 2]];
        let io = RgbIo { colour, value: |l: f32| l, black: t.black };
        self.rgb_by_luminance(&io, out)
    }

    /// [`Self::frame_rgb_by_luminance`] for an 8-bit projector frame, converted at the lit pixels
    /// only: `rgb` holds each pixel's red, green and blue values (interleaved, row-major),
    /// `light_of` the light of each value (the projector's response, black level included),
    /// and `value_of` the value that shows a light; `out` gets the compensated values, 0 where a
    /// pixel lights nothing (black). Where a frame's pixels outnumber its lit ones (a proxy that
    /// fills part of the projector), converting only those is most of the saving over
    /// converting the whole frame to light and back.
    pub fn frame_rgb8_by_luminance(
        &mut self,
        rgb: &[u8],
        light_of: &[f32; 256],
        value_of: impl Fn(f32) -> u8 + Sync,
        out: &mut Vec<u8>,
    ) -> Result<FrameStats> {
        let t = self.t;
        check_rgb_len(t, rgb.len(), "projector frame")?;
        let colour = |p: usize| {
            [light_of[rgb[3 * p] as usize], light_of[rgb[3 * p + 1] as usize], light_of[rgb[3 * p + 2] as usize]]
        };
        let io = RgbIo { colour, value: value_of, black: 0u8 };
        self.rgb_by_luminance(&io, out)
    }

    /// The luminance solve of a colour frame read and written through `io`.
    fn rgb_by_luminance<C, V, T>(&mut self, io: &RgbIo<C, V, T>, out: &mut Vec<T>) -> Result<FrameStats>
    where
        C: Fn(usize) -> [f32; 3] + Sync,
        V: Fn(f32) -> T + Sync,
        T: Copy + Send + Sync,
    {
        let t = self.t;
        let (luminance, px, cells) = crate::pixels::content_of_rgb(t, &self.pixels, self.gain, &io.colour)
            .ok_or_else(super::non_finite_light)?;
        let solved = self.solve_cells(&cells);
        let bound = Some(&solved.bound[..]);
        let counts = crate::pixels::full_resolution_rgb(
            (t, &self.pixels, self.gain),
            (&px, &solved.delta, bound),
            &luminance,
            io,
            out,
        );
        Ok(solved.stats(super::clipped_shares(counts)))
    }
}

/// Refuse a colour frame (`field`) of `len` values that is not three per projector pixel.
fn check_rgb_len(t: &crate::Transport, len: usize, field: &str) -> Result<()> {
    if len == 3 * t.width * t.height {
        return Ok(());
    }
    Err(CompensationError::InvalidValue {
        field: field.into(),
        value: format!("{len} values"),
        fix: format!("give three values (red, green, blue) per projector pixel ({} x {} x 3)", t.width, t.height),
    })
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

    /// A compensator over `t` and the photometric light of a ramp that stays inside the
    /// projector's range.
    fn gray_ramp(t: &crate::Transport) -> (Compensator<'_>, Vec<f32>) {
        let ramp = LinearImage::new(8, 8, (0..64).map(|i| 0.1 + 0.25 * (i / 8) as f32 / 7.0).collect()).unwrap();
        let mut a = Compensator::new(t, SolverConfig::default()).unwrap();
        let gray = a.photometric_image(&ramp).unwrap().light;
        (a, gray)
    }

    #[test]
    fn a_colour_image_compensated_by_its_luminance_is_what_each_channel_would_be_where_its_colour_is_even() {
        let t = transport();
        let (mut a, gray) = gray_ramp(&t);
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
        // A non-finite colour where a pixel lights the target is refused; where it lights
        // nothing it is not read, and the pixel stays black.
        let lit_pixel = t.pixel_d.iter().position(|d| *d > 0.0).unwrap();
        let dark_pixel = t.pixel_d.iter().position(|d| *d <= 0.0).unwrap();
        let mut bad = rgb.clone();
        bad[3 * lit_pixel + 2] = f32::NAN;
        assert!(a.frame_rgb_by_luminance(&bad, &mut out).is_err());
        let mut bad = rgb.clone();
        bad[3 * dark_pixel] = f32::INFINITY;
        a.frame_rgb_by_luminance(&bad, &mut out).unwrap();
        assert!(out.iter().all(|v| v.is_finite()));
        assert_eq!(&out[3 * dark_pixel..3 * dark_pixel + 3], &[black; 3]);
    }

    #[test]
    fn an_8_bit_frame_is_compensated_as_its_light_is_and_converted_at_the_lit_pixels() {
        let t = transport();
        let (mut a, gray) = gray_ramp(&t);
        // A projector response: black level, gamma 2.2; its table and its inverse.
        let black = t.black;
        let light_of: [f32; 256] = std::array::from_fn(|v| black + (1.0 - black) * (v as f32 / 255.0).powf(2.2));
        let value_of = |l: f32| (((l - black) / (1.0 - black)).clamp(0.0, 1.0).powf(1.0 / 2.2) * 255.0).round() as u8;
        let rgb8: Vec<u8> =
            gray.iter().flat_map(|l| [0.6f32, 1.0, 0.8].map(|k| value_of(black + k * (l - black)))).collect();
        let rgb: Vec<f32> = rgb8.iter().map(|v| light_of[*v as usize]).collect();
        let mut b = a.clone();
        let (mut out8, mut out) = (Vec::new(), Vec::new());
        for _ in 0..3 {
            a.frame_rgb8_by_luminance(&rgb8, &light_of, value_of, &mut out8).unwrap();
            b.frame_rgb_by_luminance(&rgb, &mut out).unwrap();
        }
        let expect: Vec<u8> = out.iter().map(|l| value_of(*l)).collect();
        assert_eq!(out8, expect);
        assert!(out8.iter().any(|v| *v > 0), "the board is lit");
        assert!(a.frame_rgb8_by_luminance(&rgb8[1..], &light_of, value_of, &mut out8).is_err());
    }
}
