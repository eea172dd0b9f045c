//! The experiments' pictures: per-element luminance rendered along the plate normal, target and
//! surface images, and gray values, as 8-bit sRGB (background dark blue).

use optics::{Appearance, Scene, SurfaceImage, TargetImage, TargetView};

use super::sink::{Image, Sink, keep};
use crate::Result;

/// The background of a picture, where no target is.
const BACKGROUND: [u8; 3] = [10, 20, 40];

/// Linear [0, 1] to an 8-bit sRGB value.
pub fn srgb8(v: f64) -> u8 {
    let v = v.clamp(0.0, 1.0);
    let s = if v <= 0.0031308 { 12.92 * v } else { 1.055 * v.powf(1.0 / 2.4) - 0.055 };
    (s * 255.0).round() as u8
}

/// A target image as 8-bit sRGB gray (`gain` maps values to [0, 1]), background dark blue.
pub(crate) fn keep_target_image(sink: &dyn Sink, name: &str, img: &TargetImage, gain: f64) -> Result<()> {
    let mut rgb = vec![0u8; img.view.width * img.view.height * 3];
    for (i, (p, c)) in img.pixels.iter().zip(&img.covered).enumerate() {
        let px = if *c {
            let g = srgb8(*p as f64 * gain);
            [g, g, g]
        } else {
            BACKGROUND
        };
        rgb[i * 3..i * 3 + 3].copy_from_slice(&px);
    }
    keep(sink, name, Image::Rgb { width: img.view.width, height: img.view.height, pixels: &rgb })
}

/// Per-element relative luminance along the plate normal (1 = white).
pub(crate) fn keep_luminance(
    sink: &dyn Sink,
    name: &str,
    scene: &Scene,
    values: &[f64],
    view: &TargetView,
    element_mm: f64,
) -> Result<()> {
    let v32: Vec<f32> = values.iter().map(|v| *v as f32).collect();
    let img = Appearance::render(scene, &v32, view, element_mm, None);
    keep_target_image(sink, name, &img, 1.0)
}

/// A surface image (`gain` maps values to [0, 1]).
pub(crate) fn keep_surface_image(sink: &dyn Sink, name: &str, img: &SurfaceImage, gain: f64) -> Result<()> {
    let view = TargetView { x0: 0.0, y0: 0.0, pixel_mm: 1.0, width: img.size, height: img.size };
    keep_target_image(sink, name, &TargetImage { view, pixels: img.pixels.clone(), covered: img.covered.clone() }, gain)
}

/// Values as 8-bit sRGB gray (`gain` maps them to [0, 1]).
pub(crate) fn keep_gray(sink: &dyn Sink, name: &str, w: usize, h: usize, values: &[f32], gain: f64) -> Result<()> {
    let g: Vec<u8> = values.iter().map(|v| srgb8(*v as f64 * gain)).collect();
    keep(sink, name, Image::Gray { width: w, height: h, pixels: &g })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_encoding_meets_its_published_points() {
        // IEC 61966-2-1: 0 -> 0, 1 -> 255, the linear toe below 0.0031308, 0.5 -> 0.7354 (188).
        assert_eq!((srgb8(0.0), srgb8(1.0), srgb8(2.0), srgb8(-1.0)), (0, 255, 255, 0));
        assert_eq!(srgb8(0.5), 188);
        assert_eq!(srgb8(0.003), (12.92f64 * 0.003 * 255.0).round() as u8);
    }
}
