//! Reading a content image into the linear luminance the optics integrates.

use std::path::Path;

use image::imageops::FilterType;
use optics::LinearImage;

use crate::{MaskError, Result};

/// How pixel values become radiance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Encoding {
    /// sRGB-decoded linear luminance: what a projector with the sRGB transfer curve emits (the
    /// default, physically meaningful).
    #[default]
    Linear,
    /// The pixel values themselves (luma of the encoded values) taken as radiance, as the paper
    /// "took the image as the surface radiance map".
    Display,
}

/// Decode an sRGB PNG or JPEG into linear luminance (Rec. 709 weights), box-filtered down so its
/// longer side has at most `max_side` pixels (the surface elements are a few mm; finer detail
/// would only alias).
pub fn load_content_image(path: &Path, max_side: u32) -> Result<LinearImage> {
    load_content_image_as(path, max_side, Encoding::Linear)
}

/// [`load_content_image`] with a choice of [`Encoding`].
pub fn load_content_image_as(path: &Path, max_side: u32, encoding: Encoding) -> Result<LinearImage> {
    let err = |source: image::ImageError| MaskError::Image { path: path.to_owned(), source };
    let reader = image::ImageReader::open(path).and_then(|r| r.with_guessed_format()).map_err(|e| err(e.into()))?;
    decode(reader, path, max_side, encoding)
}

/// [`load_content_image_as`] on the bytes of a PNG or JPEG file (an embedded image, say);
/// `name` names it in errors.
pub fn decode_content_image(bytes: &[u8], name: &Path, max_side: u32, encoding: Encoding) -> Result<LinearImage> {
    let reader = image::ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| MaskError::Image { path: name.to_owned(), source: e.into() })?;
    decode(reader, name, max_side, encoding)
}

fn decode<R: std::io::BufRead + std::io::Seek>(
    mut reader: image::ImageReader<R>,
    path: &Path,
    max_side: u32,
    encoding: Encoding,
) -> Result<LinearImage> {
    let err = |source: image::ImageError| MaskError::Image { path: path.to_owned(), source };
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(base::limits::MAX_IMAGE_SIDE_PX as u32);
    limits.max_image_height = Some(base::limits::MAX_IMAGE_SIDE_PX as u32);
    limits.max_alloc = Some(512 << 20);
    reader.limits(limits);
    let decoder = reader.into_decoder().map_err(err)?;
    // The size from the header, before anything is allocated for the pixels.
    let (w, h) = image::ImageDecoder::dimensions(&decoder);
    if (w as usize).saturating_mul(h as usize) > base::limits::MAX_CONTENT_PIXELS {
        return Err(MaskError::ImageTooLarge {
            path: path.to_owned(),
            width: w,
            height: h,
            most_megapixels: base::limits::MAX_CONTENT_PIXELS / 1_000_000,
        });
    }
    let mut img = image::DynamicImage::from_decoder(decoder).map_err(err)?;
    // Shrink large images in 16-bit first so the float copy below stays small (at most 4x the
    // final size in each direction: the sRGB decoding then sees nearly final pixels).
    let cap = 4 * max_side.max(1);
    if img.width().max(img.height()) > cap {
        img = image::DynamicImage::ImageRgb16(img.to_rgb16()).resize(cap, cap, FilterType::Triangle);
    }
    let rgb = img.to_rgb32f();
    let (w, h) = rgb.dimensions();
    if w == 0 || h == 0 {
        return Err(MaskError::EmptyImage { path: path.to_owned() });
    }
    let lin = |c: f32| match encoding {
        Encoding::Display => c,
        Encoding::Linear if c <= 0.04045 => c / 12.92,
        Encoding::Linear => ((c + 0.055) / 1.055).powf(2.4),
    };
    let luma: image::ImageBuffer<image::Luma<f32>, Vec<f32>> = image::ImageBuffer::from_fn(w, h, |x, y| {
        let p = rgb.get_pixel(x, y).0;
        image::Luma([0.2126 * lin(p[0]) + 0.7152 * lin(p[1]) + 0.0722 * lin(p[2])])
    });
    let scale = (max_side.max(1) as f64 / w.max(h) as f64).min(1.0);
    let (nw, nh) = (((w as f64 * scale).round() as u32).max(1), ((h as f64 * scale).round() as u32).max(1));
    let small = if scale < 1.0 { image::imageops::resize(&luma, nw, nh, FilterType::Triangle) } else { luma };
    let (sw, sh) = small.dimensions();
    LinearImage::new(sw as usize, sh as usize, small.into_raw())
        .map_err(|source| MaskError::ImagePixels { path: path.to_owned(), source })
}

/// Refuse a content image with no light in it ([`MaskError::BlackContent`]): its fluxes are all
/// zero, and the mask search would otherwise report that no light reaches the plate, which
/// blames the rig for what is the image's fault.
pub fn require_light(path: &Path, img: &LinearImage) -> Result<()> {
    if img.pixels.iter().all(|&p| p <= 0.0) {
        return Err(MaskError::BlackContent { path: path.to_owned() });
    }
    Ok(())
}
