//! The plate as pictures: the 1-bit print PNG at exact scale (`mask-600dpi.png`), and small RGB
//! pictures for people (`rho.png`, mask previews) with their colour map.

use std::io::Write;
use std::path::Path;

use base::write_atomic;
use optics::HoleGrid;
use rayon::prelude::*;
use serde::Serialize;

use super::PrintConfig;
use super::raster::{Coverage, Raster};
use crate::{Mask, Result};

/// What [`write_png`] wrote.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PngInfo {
    /// Pixels across.
    pub width: usize,
    /// Pixels down.
    pub height: usize,
    /// Pixels per metre (pHYs).
    pub pixels_per_metre: u32,
    /// Black (covered) pixels.
    pub black_pixels: u64,
}

/// The whole plate as a 1-bit PNG at exact scale: palette index 0 black (covered holes),
/// index 1 fully transparent (open holes), pHYs in pixels per metre.
pub fn write_png(path: &Path, holes: &HoleGrid, mask: &Mask, cfg: &PrintConfig) -> Result<PngInfo> {
    cfg.validate()?;
    let cov = Coverage::new(holes, mask);
    let raster = Raster::new(holes, cfg);
    let ppm = (cfg.dpi / 0.0254).round() as u32;
    let mut black = 0;
    write_atomic(path, |w| {
        let mut enc = ::png::Encoder::new(w, raster.width as u32, raster.height as u32);
        enc.set_color(::png::ColorType::Indexed);
        enc.set_depth(::png::BitDepth::One);
        enc.set_palette(vec![0, 0, 0, 255, 255, 255]);
        enc.set_trns(vec![255u8, 0]);
        enc.set_pixel_dims(Some(::png::PixelDimensions { xppu: ppm, yppu: ppm, unit: ::png::Unit::Meter }));
        enc.set_compression(::png::Compression::Fast);
        let mut writer = enc.write_header().map_err(std::io::Error::other)?;
        let mut stream = writer.stream_writer().map_err(std::io::Error::other)?;
        // Bands of rows, so that only a band's raster is held at a time.
        let band = 1024;
        for start in (0..raster.height).step_by(band) {
            let rows = start..(start + band).min(raster.height);
            let (bytes, b) = raster.pack(&cov, rows, 0..raster.width, true);
            black += b;
            stream.write_all(&bytes)?;
        }
        stream.finish().map_err(std::io::Error::other)?;
        Ok(())
    })?;
    Ok(PngInfo { width: raster.width, height: raster.height, pixels_per_metre: ppm, black_pixels: black })
}

/// A false-colour map of the normalised ratio (blue small, red large), `px_per_mm` pixels per
/// millimetre; holes with no light are dark gray, outside the plate white.
pub fn write_ratio_png(path: &Path, holes: &HoleGrid, ratio: &[f32], lit: &[bool], px_per_mm: f64) -> Result<()> {
    write_plate_png(path, holes, px_per_mm, 255, |id| if lit[id] { colormap(ratio[id]) } else { [60, 60, 60] })
}

/// A small picture of a mask for figures (not for printing): covered holes black, open white,
/// outside the plate light gray, `px_per_mm` pixels a millimetre.
pub fn write_mask_preview_png(path: &Path, holes: &HoleGrid, mask: &Mask, px_per_mm: f64) -> Result<()> {
    write_plate_png(path, holes, px_per_mm, 200, |id| if mask.covered(id) { [0; 3] } else { [255; 3] })
}

/// The plate as an RGB picture: each pixel the colour `colour(hole)` of the hole under it,
/// `outside` (gray level) off the plate.
fn write_plate_png(
    path: &Path,
    holes: &HoleGrid,
    px_per_mm: f64,
    outside: u8,
    colour: impl Fn(usize) -> [u8; 3] + Sync,
) -> Result<()> {
    let w = (2.0 * holes.half()[0] * px_per_mm).round().max(1.0) as usize;
    let h = (2.0 * holes.half()[1] * px_per_mm).round().max(1.0) as usize;
    let mut rgb = vec![outside; w * h * 3];
    rgb.par_chunks_mut(w * 3).enumerate().for_each(|(py, row)| {
        let y = holes.half()[1] - (py as f64 + 0.5) / px_per_mm;
        for px in 0..w {
            let x = -holes.half()[0] + (px as f64 + 0.5) / px_per_mm;
            if let Some(id) = holes.id_at(glam::DVec2::new(x, y)) {
                row[px * 3..px * 3 + 3].copy_from_slice(&colour(id));
            }
        }
    });
    Ok(base::png::write_rgb8(path, w, h, &rgb)?)
}

/// A jet-like colour map over `[0, 1]`: blue, cyan, green, yellow, red.
pub fn colormap(v: f32) -> [u8; 3] {
    let v = v.clamp(0.0, 1.0);
    let ch = |c: f32| ((1.5 - (4.0 * v - c).abs()).clamp(0.0, 1.0) * 255.0) as u8;
    [ch(3.0), ch(2.0), ch(1.0)]
}
