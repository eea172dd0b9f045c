//! The per-pixel gain the edge pass multiplies by, set up once per detector: the valid region
//! of the background, the flat field (`flat_level / background`) held down where it would
//! amplify the camera's noise, then lowered where the background has edges of its own, and,
//! on request, where a pixel spans more surface than the median one.

use opencv::core::{self, Mat, Point, Scalar, Size};
use opencv::imgproc;
use opencv::prelude::*;

use super::edges::{EDGE_STEPS_PER_DN, smooth_121, sobel_flat_threshold};
use super::{Frame, Region, crop, zeros};
use crate::error::CvContext;
use crate::{DetectorConfig, Result, TouchError};

/// The flat-field gain's fixed point: 1.0 reads 2048 (5.11 bits), so the edge pass scales by
/// it with one 16 x 16 bit high multiply.
pub(super) const GAIN_ONE: f64 = 2048.0;

/// The background's valid region: where it reaches `min_background`, shrunk by `border_px`.
/// Returns the region's bounding box with the background and the valid mask (255 = use)
/// cropped to it. `bg` must be `width x height`.
pub(super) fn valid_region(
    config: &DetectorConfig,
    bg: Frame<'_>,
    width: usize,
    height: usize,
) -> Result<(Region, Mat, Mat)> {
    bg.check("background")?;
    if (bg.width, bg.height) != (width, height) {
        return Err(TouchError::BadFrame {
            frame: "background".into(),
            reason: format!("{} x {}", bg.width, bg.height),
            fix: format!("the background must be {width} x {height} like the frames"),
        });
    }
    let valid = valid_mask(config, bg)?;
    let v = valid.data_bytes().cv("background mask")?;
    let Some(roi) = bounding_box(v, width, height) else {
        return Err(TouchError::BadFrame {
            frame: "background".into(),
            reason: format!("no pixel reaches min_background = {}", config.min_background),
            fix: "the background frame must show the lit proxy (or lower detector.min_background)".into(),
        });
    };
    Ok((roi, crop(bg.pixels, width, roi)?, crop(v, width, roi)?))
}

/// 255 where the background reaches `min_background`, eroded by an ellipse of radius
/// `border_px` so that the proxy's silhouette never counts as an edge; 0 elsewhere.
fn valid_mask(config: &DetectorConfig, bg: Frame<'_>) -> Result<Mat> {
    let mut valid = zeros(bg.height, bg.width, core::CV_8UC1)?;
    {
        let v = valid.data_bytes_mut().cv("background mask")?;
        for (v, &b) in v.iter_mut().zip(bg.pixels) {
            if b as f64 >= config.min_background {
                *v = 255;
            }
        }
    }
    if config.border_px > 0 {
        let k = imgproc::get_structuring_element(
            imgproc::MORPH_ELLIPSE,
            Size::new(2 * config.border_px + 1, 2 * config.border_px + 1),
            Point::new(-1, -1),
        )
        .cv("structuring element")?;
        let src = valid.clone();
        imgproc::erode(&src, &mut valid, &k, Point::new(-1, -1), 1, core::BORDER_CONSTANT, Scalar::all(0.0))
            .cv("shrinking the valid region")?;
    }
    Ok(valid)
}

/// The bounding box of the non-zero pixels of `mask` (`width x height`), if any.
fn bounding_box(mask: &[u8], width: usize, height: usize) -> Option<Region> {
    let (mut x0, mut y0, mut x1, mut y1) = (width, height, 0, 0);
    for y in 0..height {
        for x in 0..width {
            if mask[y * width + x] != 0 {
                x0 = x0.min(x);
                y0 = y0.min(y);
                x1 = x1.max(x + 1);
                y1 = y1.max(y + 1);
            }
        }
    }
    (x1 > x0 && y1 > y0).then(|| Region { x: x0, y: y0, width: x1 - x0, height: y1 - y0 })
}

/// The flat-field gain over the region (`len` pixels): with a background and its valid mask,
/// `flat_level / b` times [`noise_scale`] in 5.11 fixed point on valid pixels and 0 off them;
/// without one, 1.0 everywhere.
pub(super) fn flat_gain(config: &DetectorConfig, bg_valid: Option<&(Mat, Mat)>, len: usize) -> Result<Vec<u16>> {
    let Some((bg, valid)) = bg_valid else {
        return Ok(vec![GAIN_ONE as u16; len]);
    };
    let (b, v) = (bg.data_bytes().cv("background")?, valid.data_bytes().cv("valid")?);
    Ok(b.iter()
        .zip(v)
        .map(|(&b, &v)| {
            if v != 0 {
                let g = config.flat_level / b as f64 * noise_scale(config, b as f64);
                (g * GAIN_ONE).round().clamp(1.0, 65535.0) as u16
            } else {
                0
            }
        })
        .collect())
}

/// Per row of the `width`-wide `gain`: the columns `[first, last)` where it is non-zero
/// (`(width, width)` for a row without any).
pub(super) fn row_spans(gain: &[u16], width: usize) -> Vec<(usize, usize)> {
    gain.chunks(width)
        .map(|row| {
            let first = row.iter().position(|g| *g != 0).unwrap_or(width);
            let last = row.iter().rposition(|g| *g != 0).map_or(first, |l| l + 1);
            (first, last)
        })
        .collect()
}

/// Scale `gain` down where the background (`bg`, the region's crop) has edges of its own, so
/// that the threshold there becomes `max(threshold, background_edge_factor * e)` (the threshold:
/// [`DetectorConfig::threshold_dn`]). `e` is the
/// background's edge magnitude through the same pipeline (smoothing, filter, flat-field gain),
/// its largest in 3 x 3.
pub(super) fn background_edge_gain(
    config: &DetectorConfig,
    bg: &[u8],
    gain: &mut [u16],
    spans: &[(usize, usize)],
    w: usize,
    h: usize,
) {
    let mut b = bg.to_vec();
    let mut scratch = Vec::new();
    for _ in 0..config.smooth_passes {
        smooth_121(&mut b, &mut scratch, w, h);
    }
    let (mut mag, mut bin) = (vec![0u8; w * h], vec![0u8; w * h]);
    sobel_flat_threshold(&b, gain, spans, w, h, 255, &mut mag, &mut bin);
    let t = config.threshold_dn() * EDGE_STEPS_PER_DN;
    // `mag` is read, `gain` written: one pass.
    for y in 0..h {
        for x in 0..w {
            let k = y * w + x;
            if gain[k] == 0 {
                continue;
            }
            let e = (y.saturating_sub(1)..(y + 2).min(h))
                .flat_map(|j| (x.saturating_sub(1)..(x + 2).min(w)).map(move |i| j * w + i))
                .map(|i| mag[i])
                .max()
                .unwrap_or(0) as f64;
            let factor = t / t.max(config.background_edge_factor * e);
            gain[k] = ((gain[k] as f64 * factor).round() as u16).max(1);
        }
    }
}

/// The factor (at most 1) on the flat-field gain of a pixel whose background reads `b` DN:
/// the flat-fielded noise at `flat_level` over that at `b` ([`DetectorConfig::noise_electrons_per_dn`]).
fn noise_scale(config: &DetectorConfig, b: f64) -> f64 {
    let e = config.noise_electrons_per_dn;
    if e <= 0.0 || b <= 0.0 {
        return 1.0;
    }
    let r2 = config.noise_read_dn * config.noise_read_dn;
    let at = |level: f64| (level / e + r2).sqrt() / level;
    (at(config.flat_level) / at(b)).min(1.0)
}

/// Each pixel's largest footprint in the edge filter's 7 x 7 window around it, over the
/// `w x h` frame: a window that straddles a depth edge counts as one (a separable max filter;
/// NaN counts as infinite).
pub(super) fn window_max(footprint_mm: &[f32], w: usize, h: usize) -> Vec<f32> {
    let clean: Vec<f32> = footprint_mm.iter().map(|f| if f.is_nan() { f32::INFINITY } else { *f }).collect();
    let mut across = vec![0f32; w * h];
    for y in 0..h {
        for x in 0..w {
            let (a, b) = (x.saturating_sub(3), (x + 4).min(w));
            across[y * w + x] = clean[y * w + a..y * w + b].iter().copied().fold(0.0, f32::max);
        }
    }
    let mut window = vec![0f32; w * h];
    for y in 0..h {
        let (a, b) = (y.saturating_sub(3), (y + 4).min(h));
        for x in 0..w {
            window[y * w + x] = (a..b).map(|j| across[j * w + x]).fold(0.0, f32::max);
        }
    }
    window
}

/// Scale the region's `gain` by `median / footprint` where a pixel's windowed footprint
/// (`window`, over the `frame_width`-wide frame) exceeds the median over the valid region; to 0
/// where it is infinite (no surface next to it) or negative. Fails when no valid pixel has a
/// finite one.
pub(super) fn scale_gain_to_surface(gain: &mut [u16], window: &[f32], roi: Region, frame_width: usize) -> Result<()> {
    let Region { x: x0, y: y0, width: rw, height: rh } = roi;
    let at = |k: usize| window[(y0 + k / rw) * frame_width + x0 + k % rw];
    let mut used: Vec<f32> =
        (0..rw * rh).filter(|&k| gain[k] != 0).map(at).filter(|f| f.is_finite() && *f > 0.0).collect();
    if used.is_empty() {
        return Err(TouchError::BadFrame {
            frame: "surface footprint".into(),
            reason: "no finite footprint over the valid region".into(),
            fix: "the mapping must cover the pixels that see the proxy".into(),
        });
    }
    let mid = used.len() / 2;
    let (_, &mut median, _) = used.select_nth_unstable_by(mid, f32::total_cmp);
    for (k, g) in gain.iter_mut().enumerate() {
        let f = at(k);
        let factor = if f.is_finite() && f > 0.0 {
            (median / f).min(1.0)
        } else if f == 0.0 {
            1.0
        } else {
            0.0
        };
        *g = (*g as f32 * factor).round() as u16;
    }
    Ok(())
}
