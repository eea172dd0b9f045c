//! 8-bit PNG writing (camera frames, figures), atomically through [`crate::write_atomic`], with
//! fast compression.

use std::path::Path;

use crate::{BaseError, Result, write_atomic};

/// An 8-bit grayscale PNG of `width x height` pixels (`gray` row-major), written atomically.
pub fn write_gray8(path: &Path, width: usize, height: usize, gray: &[u8]) -> Result<()> {
    write_8bit(path, width, height, gray, ::png::ColorType::Grayscale, 1)
}

/// An 8-bit RGB PNG of `width x height` pixels (`rgb` row-major, 3 bytes a pixel), atomically.
pub fn write_rgb8(path: &Path, width: usize, height: usize, rgb: &[u8]) -> Result<()> {
    write_8bit(path, width, height, rgb, ::png::ColorType::Rgb, 3)
}

fn write_8bit(
    path: &Path,
    width: usize,
    height: usize,
    data: &[u8],
    color: ::png::ColorType,
    channels: usize,
) -> Result<()> {
    if width.checked_mul(height).and_then(|n| n.checked_mul(channels)) != Some(data.len()) {
        return Err(BaseError::ImageSize { path: path.to_owned(), width, height, channels, len: data.len() });
    }
    write_atomic(path, |out| {
        let mut enc = ::png::Encoder::new(out, width as u32, height as u32);
        enc.set_color(color);
        enc.set_depth(::png::BitDepth::Eight);
        // Camera frames are written by the hundred (a calibration's captures): fast DEFLATE,
        // a few times quicker than the default for files about a tenth larger.
        enc.set_compression(::png::Compression::Fast);
        let mut writer = enc.write_header().map_err(std::io::Error::other)?;
        writer.write_image_data(data).map_err(std::io::Error::other)?;
        writer.finish().map_err(std::io::Error::other)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pixels_come_back_as_written_and_a_wrong_buffer_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("rgb.png");
        let rgb: Vec<u8> = (0..2 * 3 * 3).map(|v| (v * 13) as u8).collect();
        write_rgb8(&p, 3, 2, &rgb).unwrap();
        let mut reader =
            ::png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&p).unwrap())).read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height, info.color_type), (3, 2, ::png::ColorType::Rgb));
        assert_eq!(&buf[..info.buffer_size()], &rgb[..]);
        let bad = write_gray8(&dir.path().join("bad.png"), 3, 2, &[0; 5]);
        assert!(matches!(bad, Err(BaseError::ImageSize { len: 5, channels: 1, .. })));
        assert!(!dir.path().join("bad.png").exists());
    }
}
