//! Content images: 8-bit sRGB texels, decoded to linear light through a table when gathered.

use crate::{RenderError, Result};

/// A content image: `width x height` texels of 8-bit sRGB, row-major, row 0 at the top (at
/// content coordinate `v = 1`, as `optics::LinearImage`). Its fields are private so that its
/// size always fits its data; build it with [`Texture::from_srgb8`], [`Texture::from_fn`],
/// [`Texture::solid`] or (feature `image`) [`Texture::load`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Texture {
    width: usize,
    height: usize,
    /// Each texel packed as `r | g << 8 | b << 16`, so that a gather reads it in one load.
    texels: Vec<u32>,
}

impl Texture {
    /// A texture from interleaved 8-bit sRGB bytes (`3 * width * height` of them).
    pub fn from_srgb8(width: usize, height: usize, rgb: &[u8]) -> Result<Texture> {
        check_size(width, height, rgb.len())?;
        let texels = rgb.chunks_exact(3).map(|p| pack([p[0], p[1], p[2]])).collect();
        Ok(Texture { width, height, texels })
    }

    /// A texture from a function of the texel (column, row), giving 8-bit sRGB.
    pub fn from_fn(width: usize, height: usize, f: impl Fn(usize, usize) -> [u8; 3]) -> Result<Texture> {
        check_size(width, height, 3 * width.saturating_mul(height))?;
        let mut texels = Vec::with_capacity(width * height);
        for y in 0..height {
            for x in 0..width {
                texels.push(pack(f(x, y)));
            }
        }
        Ok(Texture { width, height, texels })
    }

    /// A 1 x 1 texture of one sRGB colour (uniform content).
    pub fn solid(rgb: [u8; 3]) -> Texture {
        Texture { width: 1, height: 1, texels: vec![pack(rgb)] }
    }

    /// Read a PNG or JPEG file (through the `image` crate), converted to 8-bit sRGB.
    #[cfg(feature = "image")]
    pub fn load(path: &std::path::Path) -> Result<Texture> {
        let bad =
            |reason: String, fix: &str| RenderError::TextureFile { path: path.to_path_buf(), reason, fix: fix.into() };
        let reader = image::ImageReader::open(path)
            .and_then(|r| r.with_guessed_format())
            .map_err(|e| bad(e.to_string(), "check that the file exists and can be read"))?;
        Texture::decode_from(reader, path)
    }

    /// Decode a PNG or JPEG file's bytes (`path` names it in errors), under the same limits as
    /// [`Texture::load`].
    #[cfg(feature = "image")]
    pub fn decode(bytes: &[u8], path: &std::path::Path) -> Result<Texture> {
        let reader = image::ImageReader::new(std::io::Cursor::new(bytes)).with_guessed_format().map_err(|e| {
            RenderError::TextureFile {
                path: path.to_path_buf(),
                reason: e.to_string(),
                fix: "give a PNG or JPEG image".into(),
            }
        })?;
        Texture::decode_from(reader, path)
    }

    #[cfg(feature = "image")]
    fn decode_from<R: std::io::BufRead + std::io::Seek>(
        mut reader: image::ImageReader<R>,
        path: &std::path::Path,
    ) -> Result<Texture> {
        let bad =
            |reason: String, fix: &str| RenderError::TextureFile { path: path.to_path_buf(), reason, fix: fix.into() };
        let side = base::limits::MAX_IMAGE_SIDE_PX as u32;
        let mut limits = image::Limits::default();
        limits.max_image_width = Some(side);
        limits.max_image_height = Some(side);
        limits.max_alloc = Some(512 << 20);
        reader.limits(limits);
        let fix = format!("give a PNG or JPEG image of at most {side} pixels a side");
        let decoder = reader.into_decoder().map_err(|e| bad(e.to_string(), &fix))?;
        // The size from the header, before anything is allocated for the pixels.
        let (w, h) = image::ImageDecoder::dimensions(&decoder);
        let most = base::limits::MAX_CONTENT_PIXELS;
        if (w as usize).saturating_mul(h as usize) > most {
            return Err(bad(
                format!("{w} x {h} is more than the {} megapixels a content image may have", most / 1_000_000),
                "scale it down first (the projector shows about one megapixel)",
            ));
        }
        let img = image::DynamicImage::from_decoder(decoder).map_err(|e| bad(e.to_string(), &fix))?.into_rgb8();
        Texture::from_srgb8(img.width() as usize, img.height() as usize, img.as_raw())
    }

    /// Width (texels).
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height (texels).
    pub fn height(&self) -> usize {
        self.height
    }

    /// The sRGB texel at (column, row).
    pub fn texel(&self, x: usize, y: usize) -> Option<[u8; 3]> {
        (x < self.width && y < self.height).then(|| unpack(self.texels[y * self.width + x]))
    }

    /// The packed texels (`r | g << 8 | b << 16`), row-major.
    pub(crate) fn packed(&self) -> &[u32] {
        &self.texels
    }

    /// The texel that content coordinate `(u, v)` (`u` right, `v` up over `[0, 1]`) falls in:
    /// nearest, clamped at the border; its index into the row-major texels.
    pub(crate) fn index_of(width: usize, height: usize, u: f32, v: f32) -> u32 {
        let x = ((u * width as f32).floor() as i64).clamp(0, width as i64 - 1);
        let y = (((1.0 - v) * height as f32).floor() as i64).clamp(0, height as i64 - 1);
        (y as usize * width + x as usize) as u32
    }
}

fn check_size(width: usize, height: usize, bytes: usize) -> Result<()> {
    let side = base::limits::MAX_IMAGE_SIDE_PX;
    if width == 0 || height == 0 || width > side || height > side {
        return Err(RenderError::TextureSize {
            width,
            height,
            bytes,
            fix: format!("each side must lie in 1..={side} texels"),
        });
    }
    if width.checked_mul(height).and_then(|n| n.checked_mul(3)) != Some(bytes) {
        return Err(RenderError::TextureSize {
            width,
            height,
            bytes,
            fix: format!("needs 3 x width x height = {} bytes of interleaved R G B", 3 * width * height),
        });
    }
    Ok(())
}

fn pack([r, g, b]: [u8; 3]) -> u32 {
    u32::from(r) | u32::from(g) << 8 | u32::from(b) << 16
}

fn unpack(t: u32) -> [u8; 3] {
    [t as u8, (t >> 8) as u8, (t >> 16) as u8]
}

/// The sRGB transfer function: an 8-bit code value's linear light in `[0, 1]`.
pub fn srgb_to_linear(code: u8) -> f64 {
    let c = f64::from(code) / 255.0;
    if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn textures_check_their_size_and_map_content_coordinates() {
        assert!(Texture::from_srgb8(2, 2, &[0; 11]).is_err());
        assert!(Texture::from_srgb8(0, 2, &[]).is_err());
        let t = Texture::from_fn(4, 2, |x, y| [x as u8, y as u8, 9]).unwrap();
        assert_eq!(t.texel(3, 1), Some([3, 1, 9]));
        assert_eq!(t.texel(4, 0), None);
        // v up: v near 1 is row 0, v near 0 the last row; u = 1 clamps to the last column.
        assert_eq!(Texture::index_of(4, 2, 0.1, 0.9), 0);
        assert_eq!(Texture::index_of(4, 2, 1.0, 0.1), 7);
        assert_eq!(Texture::index_of(4, 2, -0.5, 2.0), 0);
        // The sRGB curve's fixed points and mid-grey (0.5 code = 0.214 linear).
        assert_eq!(srgb_to_linear(0), 0.0);
        assert!((srgb_to_linear(255) - 1.0).abs() < 1e-12);
        assert!((srgb_to_linear(128) - 0.215_861).abs() < 1e-5);
    }
}
