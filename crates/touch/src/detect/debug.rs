//! The debug mode's output ([`crate::Detector::detect_debug`]): each stage's image over the
//! region processed, as an 8-bit PNG named after the stage.

use std::path::Path;

use opencv::core::{self, Mat};
use opencv::prelude::*;

use super::components::Component;
use super::edges::EDGE_STEPS_PER_DN;
use super::zeros;
use crate::Result;
use crate::error::CvContext;

/// Where the stages go: a folder, or nowhere (then every call does nothing).
#[derive(Debug, Clone, Copy)]
pub(super) struct Stages<'a> {
    dir: Option<&'a Path>,
}

impl<'a> Stages<'a> {
    /// Stages into `dir`, if any.
    pub(super) fn new(dir: Option<&'a Path>) -> Self {
        Stages { dir }
    }

    /// Whether stages are written.
    pub(super) fn on(&self) -> bool {
        self.dir.is_some()
    }

    /// Stage `stage`: the 8-bit image `m` as it is.
    pub(super) fn image(&self, m: &Mat, stage: &str) -> Result<()> {
        match self.dir {
            Some(dir) => write_png(&dir.join(format!("{stage}.png")), m),
            None => Ok(()),
        }
    }

    /// `2-normalised`: `input` flat-fielded by `background` to `flat_level` (with a background
    /// only).
    pub(super) fn normalised(&self, input: &Mat, background: Option<&Mat>, flat_level: f64) -> Result<()> {
        if let (Some(_), Some(bg)) = (self.dir, background) {
            let mut shown = Mat::default();
            core::divide2(input, bg, &mut shown, flat_level, -1).cv("flat field")?;
            self.image(&shown, "2-normalised")?;
        }
        Ok(())
    }

    /// `4-edges`: the edge magnitude `mag` (quarter DN a pixel) times 8 per DN.
    pub(super) fn edges(&self, mag: &Mat) -> Result<()> {
        if self.on() {
            let mut shown = Mat::default();
            mag.convert_to(&mut shown, core::CV_8U, 8.0 / EDGE_STEPS_PER_DN, 0.0).cv("edges image")?;
            self.image(&shown, "4-edges")?;
        }
        Ok(())
    }

    /// `7-blobs`: the `components` over the `width x height` region, white where `kept`, gray
    /// where rejected.
    pub(super) fn blobs(&self, components: &[Component], kept: &[bool], width: usize, height: usize) -> Result<()> {
        if self.on() {
            let mut shown = zeros(height, width, core::CV_8UC1)?;
            let out = shown.data_bytes_mut().cv("blobs image")?;
            for (comp, k) in components.iter().zip(kept) {
                for &(y, xa, xb) in &comp.runs {
                    out[y * width + xa..y * width + xb].fill(if *k { 255 } else { 90 });
                }
            }
            self.image(&shown, "7-blobs")?;
        }
        Ok(())
    }
}

/// An 8-bit single-channel Mat as a grayscale PNG, written atomically.
fn write_png(path: &Path, m: &Mat) -> Result<()> {
    let (w, h) = (m.cols() as u32, m.rows() as u32);
    let data = m.data_bytes().cv("debug image")?.to_vec();
    Ok(base::png::write_gray8(path, w as usize, h as usize, &data)?)
}
