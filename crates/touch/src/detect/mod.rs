//! The per-frame pipeline (the paper's Sec. 3.4, done faster):
//! 1. flat-field normalisation by a background frame, over the proxy's valid region only;
//! 2. optional extra smoothing;
//! 3. edge magnitude (a 7 x 7 Sobel-like filter) and threshold, in one fused pass; the
//!    threshold rises where the background has edges of its own, and where the flat field
//!    amplifies the camera's noise (both folded into a per-pixel gain at setup);
//! 4. optional morphology (OpenCV);
//! 5. 8-connected components with statistics (run-length union-find, held to OpenCV's
//!    `connectedComponentsWithStats` by a test), with pieces of one edge merged;
//! 6. blob filtering by area and shape, the shape also of the edge traced on at half the
//!    threshold;
//! 7. sub-pixel centroids weighted by edge magnitude.
//!
//! The settings are [`DetectorConfig`] (`config`); the per-pixel gain is set up once per
//! detector (`gain`); the hot loops of step 3 are in `edges`, steps 5 and 6 in `components`,
//! and the debug mode's images in `debug`.
//!
//! Why edges: a hand darkens a large part of the proxy's IR image, since it shadows the LEDs as
//! well as the plate. So a darker area alone does not locate a touch. Only where a finger meets
//! the surface is the dark area's border in focus on the proxy, and so sharp. A hovering finger
//! gives a blurred border, whose gradient stays under the threshold.
//!
//! The camera's noise: the flat field divides by the background, so where the proxy is dimly
//! lit it multiplies the noise, and a soft shadow's border with noise on it crosses a
//! threshold that suits the bright parts, in pieces. Each piece is short, so it passes the
//! shape test, and a hover's shadow is taken for a touch. A noise model
//! ([`DetectorConfig::noise_electrons_per_dn`], measured by [`crate::NoiseModel::fit`]) holds
//! one false-alarm rate over the frame, and tracing each blob's edge on at half the threshold
//! ([`DetectorConfig::trace_fraction`]) shows a piece of a long straight border for what it is.
//! A camera noisier than the paper's crosses the threshold on the hovers' soft borders
//! everywhere, not only where the flat field amplifies its noise: for it the threshold itself
//! rises, by twice the rise of the edge filter's noise ([`DetectorConfig::threshold_dn`]), so
//! that the margin between a hover's border and the threshold stays the same in units of the
//! noise.
//!
//! The proxy's own edges: the flat field takes out smooth shading, but not a depth edge (one
//! part of the proxy in front of another), a crease or a facet, where the background itself
//! has a sharp edge. A hand's light and shadow change such an edge's contrast without any
//! touch, so a frame's edge must exceed `background_edge_factor` times the background's own
//! edge there as well as the threshold ([`DetectorConfig::background_edge_factor`]).
//!
//! Speed: a frame has 0.5 ms on one core, and OpenCV's filters and labelling, one pass each,
//! take several times that. So the hot loops (edges, labelling) are written here, in 16-bit
//! lanes, and OpenCV keeps the setup work: the valid region's erosion, optional morphology,
//! homographies and video.
//!
//! Where the pipeline finds touches and where it cannot, with the measurements and the
//! commands that reproduce them: `docs/touch-limits.md`.

mod components;
mod config;
mod debug;
mod edges;
mod frame;
mod gain;

use std::path::Path;

use glam::DVec2;
use opencv::core::{self, Mat, Point, Scalar, Size};
use opencv::imgproc;
use opencv::prelude::*;

#[cfg(any(test, feature = "test-hooks"))]
pub use components::{opencv_components, run_components};
pub use config::DetectorConfig;
pub(crate) use edges::sobel_flat_threshold;
pub use frame::{Frame, Region};

use crate::error::CvContext;
use crate::{Result, TouchError};
use components::{Component, label_runs, merge_near, trace_elongation};
use debug::Stages;
use edges::{EDGE_STEPS_PER_DN, smooth_121};

/// One blob of edge pixels: a touch candidate.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Blob {
    /// Sub-pixel centroid, weighted by edge magnitude (pixel coordinates: pixel `(i, j)`
    /// spans `[i, i + 1) x [j, j + 1)`).
    pub centroid: DVec2,
    /// Area (pixels).
    pub area: i32,
    /// Bounding box `(x, y, width, height)` (pixels).
    pub bbox: [i32; 4],
    /// Largest edge magnitude in the blob (DN per pixel at `flat_level`).
    pub peak_edge: f32,
    /// How elongated the blob is, in any orientation: the square root of the ratio of its
    /// pixels' principal variances (1 for a ring, several for a straight stroke).
    pub elongation: f32,
    /// The elongation of its edge traced at the lower level ([`DetectorConfig::trace_fraction`];
    /// the blob's own when that is off).
    pub traced_elongation: f32,
}

/// The pipeline, with its buffers kept between frames.
pub struct Detector {
    config: DetectorConfig,
    /// [`DetectorConfig::threshold_dn`], computed once.
    threshold_dn: f64,
    size: (usize, usize),
    /// The background over the region of interest and the valid region there (255 = use).
    background: Option<(Mat, Mat)>,
    /// The region processed.
    roi: Region,
    /// Per pixel of the region: `flat_level / background` in 5.11 fixed point (so at most
    /// 32), 0 outside the valid region (2048 everywhere without a background).
    gain: Vec<u16>,
    /// Per row of the region: the columns `[first, last)` where the gain is non-zero.
    spans: Vec<(usize, usize)>,
    /// Row buffer of the smoothing.
    scratch: Vec<u16>,
    /// Visited marks of the edge tracing (region-sized, all false between calls).
    visited: Vec<bool>,
    input: Mat,
    blur: Mat,
    mag: Mat,
    bin: Mat,
    tmp: Mat,
    close_kernel: Mat,
    open_kernel: Mat,
}

fn zeros(h: usize, w: usize, typ: i32) -> Result<Mat> {
    Mat::new_rows_cols_with_default(h as i32, w as i32, typ, Scalar::all(0.0)).cv("allocating a buffer")
}

fn kernel(d: i32) -> Result<Mat> {
    if d <= 1 {
        return Ok(Mat::default());
    }
    // Rectangular: OpenCV's fast separable path.
    imgproc::get_structuring_element(imgproc::MORPH_RECT, Size::new(d, d), Point::new(-1, -1)).cv("structuring element")
}

/// The `roi` of a `width`-wide 8-bit image as a continuous Mat.
fn crop(pixels: &[u8], width: usize, roi: Region) -> Result<Mat> {
    let Region { x: x0, y: y0, width: w, height: h } = roi;
    let mut m = zeros(h, w, core::CV_8UC1)?;
    let d = m.data_bytes_mut().cv("crop")?;
    for y in 0..h {
        let src = (y0 + y) * width + x0;
        d[y * w..(y + 1) * w].copy_from_slice(&pixels[src..src + w]);
    }
    Ok(m)
}

impl Detector {
    /// A detector for `width x height` frames, with an optional background frame (the proxy
    /// with no hand) for flat-field normalisation.
    pub fn new(config: DetectorConfig, width: usize, height: usize, background: Option<Frame<'_>>) -> Result<Self> {
        config.validate()?;
        let probe = Frame { width, height, pixels: &[] };
        if width == 0
            || height == 0
            || width > base::limits::MAX_IMAGE_SIDE_PX
            || height > base::limits::MAX_IMAGE_SIDE_PX
        {
            probe.check("detector size")?;
        }
        // The valid region and its bounding box.
        let (roi, bg_valid) = match background {
            Some(bg) => {
                let (roi, bg, valid) = gain::valid_region(&config, bg, width, height)?;
                (roi, Some((bg, valid)))
            }
            None => (Region { x: 0, y: 0, width, height }, None),
        };
        let (rw, rh) = (roi.width, roi.height);
        let mut gain = gain::flat_gain(&config, bg_valid.as_ref(), rw * rh)?;
        let spans = gain::row_spans(&gain, rw);
        if let (Some((bg, _)), true) = (&bg_valid, config.background_edge_factor > 0.0) {
            gain::background_edge_gain(&config, bg.data_bytes().cv("background")?, &mut gain, &spans, rw, rh);
        }
        let d = Detector {
            gain,
            spans,
            scratch: Vec::new(),
            visited: vec![false; rw * rh],
            config,
            threshold_dn: config.threshold_dn(),
            size: (width, height),
            background: bg_valid,
            roi,
            input: zeros(rh, rw, core::CV_8UC1)?,
            blur: zeros(rh, rw, core::CV_8UC1)?,
            mag: zeros(rh, rw, core::CV_8UC1)?,
            bin: zeros(rh, rw, core::CV_8UC1)?,
            tmp: zeros(rh, rw, core::CV_8UC1)?,
            close_kernel: kernel(config.close_px)?,
            open_kernel: kernel(config.open_px)?,
        };
        Ok(d)
    }

    /// Hold edges to one threshold per millimetre of surface rather than per pixel, given each
    /// pixel's surface footprint (`footprint_mm`, row-major over the frame, as from
    /// [`crate::Mapping::footprint_mm`]). Each pixel takes the largest footprint in the edge
    /// filter's 7 x 7 window. Where that is more surface than the median pixel of the valid
    /// region spans, its edge magnitude is scaled down by the ratio, so it needs that much more
    /// contrast; pixels spanning less keep theirs.
    ///
    /// Why: a slow brightness change across the surface (the broad shadow of a hovering hand)
    /// is steep in pixels where the camera sees the surface at a grazing angle, and a depth
    /// edge (one part of the target in front of another) joins surface points far apart. Both
    /// pass a threshold in pixels without any sharp edge on the surface. Pixels with an
    /// infinite or non-finite footprint (no surface next to them) are ignored.
    pub fn scale_to_surface(&mut self, footprint_mm: &[f32]) -> Result<()> {
        let (w, h) = self.size;
        if footprint_mm.len() != w * h {
            return Err(TouchError::BadFrame {
                frame: "surface footprint".into(),
                reason: format!("{} values", footprint_mm.len()),
                fix: format!("one value per pixel of the {w} x {h} frame"),
            });
        }
        // The edge filter reads a 7 x 7 window, so each pixel takes the largest footprint
        // there: a window that straddles a depth edge counts as one.
        let window = gain::window_max(footprint_mm, w, h);
        gain::scale_gain_to_surface(&mut self.gain, &window, self.roi, w)
    }

    /// The region processed: the valid region's bounding box.
    pub fn region(&self) -> Region {
        self.roi
    }

    /// The settings.
    pub fn config(&self) -> &DetectorConfig {
        &self.config
    }

    /// Touch candidates in `frame` (`name` identifies it in errors).
    pub fn detect(&mut self, frame: Frame<'_>, name: &str) -> Result<Vec<Blob>> {
        self.run(frame, name, Stages::new(None))
    }

    /// [`Self::detect`], writing each stage's image into `dir` as 8-bit PNG (over the region
    /// processed: the valid region's bounding box):
    /// `1-input`, `2-normalised`, `3-smoothed`, `4-edges` (magnitude x 8), `5-threshold`,
    /// `6-morphology`, `7-blobs` (kept blobs white, rejected gray).
    pub fn detect_debug(&mut self, frame: Frame<'_>, name: &str, dir: &Path) -> Result<Vec<Blob>> {
        self.run(frame, name, Stages::new(Some(dir)))
    }

    /// The strongest edge of `frame` at `pixels` (frame indices, row-major; those outside
    /// the region processed count as no edge), in units of the threshold each pixel must pass:
    /// the edge stage alone (flat field, smoothing, the edge filter with the per-pixel gain
    /// that holds the noise model's false-alarm rate, the background's own edges and the
    /// surface scale), without morphology or the shape tests. Above 1 the threshold stage
    /// marks a pixel there. A touch map reads this on noise-free frames: how far a touch's edge
    /// clears the threshold near the contact, and whether a hover's does. Saturates at
    /// `255 / (4 threshold)` ([`DetectorConfig::threshold_dn`]; the edge image's 8 bits).
    pub fn edge_peak(&mut self, frame: Frame<'_>, pixels: &[usize], name: &str) -> Result<f64> {
        self.check_frame(frame, name)?;
        self.copy_region(frame)?;
        self.smooth()?;
        self.edges()?;
        let Region { x: x0, y: y0, width, height } = self.roi;
        let mag = self.mag.data_bytes().cv("magnitude")?;
        let w = self.size.0;
        let peak = pixels
            .iter()
            .filter_map(|&i| {
                let (x, y) = ((i % w).checked_sub(x0)?, (i / w).checked_sub(y0)?);
                (x < width && y < height).then(|| mag[y * width + x])
            })
            .max()
            .unwrap_or(0);
        let threshold = (self.threshold_dn * EDGE_STEPS_PER_DN).round().clamp(1.0, 255.0);
        Ok(f64::from(peak) / threshold)
    }

    /// `frame` is a valid frame of this detector's size.
    fn check_frame(&self, frame: Frame<'_>, name: &str) -> Result<()> {
        frame.check(name)?;
        if (frame.width, frame.height) != self.size {
            return Err(TouchError::BadFrame {
                frame: name.into(),
                reason: format!("{} x {}", frame.width, frame.height),
                fix: format!("this detector takes {} x {} frames", self.size.0, self.size.1),
            });
        }
        Ok(())
    }

    /// The pipeline, stage by stage.
    fn run(&mut self, frame: Frame<'_>, name: &str, stages: Stages<'_>) -> Result<Vec<Blob>> {
        self.check_frame(frame, name)?;
        self.copy_region(frame)?;
        stages.image(&self.input, "1-input")?;
        stages.normalised(&self.input, self.background.as_ref().map(|(bg, _)| bg), self.config.flat_level)?;
        self.smooth()?;
        stages.image(&self.blur, "3-smoothed")?;
        self.edges()?;
        stages.edges(&self.mag)?;
        stages.image(&self.bin, "5-threshold")?;
        self.morphology()?;
        stages.image(&self.bin, "6-morphology")?;
        let (components, kept, blobs) = self.blobs()?;
        stages.blobs(&components, &kept, self.roi.width, self.roi.height)?;
        Ok(blobs)
    }

    /// Copy the region processed out of `frame` into `input`.
    fn copy_region(&mut self, frame: Frame<'_>) -> Result<()> {
        let Region { x: x0, y: y0, width: rw, height: rh } = self.roi;
        let d = self.input.data_bytes_mut().cv("input")?;
        for y in 0..rh {
            let src = (y0 + y) * self.size.0 + x0;
            d[y * rw..(y + 1) * rw].copy_from_slice(&frame.pixels[src..src + rw]);
        }
        Ok(())
    }

    /// `input`, smoothed `smooth_passes` times, into `blur`.
    fn smooth(&mut self) -> Result<()> {
        self.input.copy_to(&mut self.blur).cv("copy")?;
        let b = self.blur.data_bytes_mut().cv("smoothing")?;
        for _ in 0..self.config.smooth_passes {
            smooth_121(b, &mut self.scratch, self.roi.width, self.roi.height);
        }
        Ok(())
    }

    /// Edge magnitude of the flat-fielded frame into `mag`, thresholded into `bin`, in one pass.
    fn edges(&mut self) -> Result<()> {
        let threshold = (self.threshold_dn * EDGE_STEPS_PER_DN).round().min(255.0) as u8;
        sobel_flat_threshold(
            self.blur.data_bytes().cv("smoothed")?,
            &self.gain,
            &self.spans,
            self.roi.width,
            self.roi.height,
            threshold,
            self.mag.data_bytes_mut().cv("magnitude")?,
            self.bin.data_bytes_mut().cv("binary")?,
        );
        Ok(())
    }

    /// The optional closing, then opening, of `bin` (OpenCV).
    fn morphology(&mut self) -> Result<()> {
        let anchor = Point::new(-1, -1);
        let border = imgproc::morphology_default_border_value().cv("border value")?;
        for (op, d, kernel, what) in [
            (imgproc::MORPH_CLOSE, self.config.close_px, &self.close_kernel, "closing"),
            (imgproc::MORPH_OPEN, self.config.open_px, &self.open_kernel, "opening"),
        ] {
            if d <= 1 {
                continue;
            }
            imgproc::morphology_ex(&self.bin, &mut self.tmp, op, kernel, anchor, 1, core::BORDER_CONSTANT, border)
                .cv(what)?;
            std::mem::swap(&mut self.bin, &mut self.tmp);
        }
        Ok(())
    }

    /// The components of `bin`, merged, which of them pass the shape tests, and those as
    /// blobs in frame pixels.
    fn blobs(&mut self) -> Result<(Vec<Component>, Vec<bool>, Vec<Blob>)> {
        let c = self.config;
        let Region { x: x0, y: y0, width, height } = self.roi;
        let bin = self.bin.data_bytes().cv("binary")?;
        let mag = self.mag.data_bytes().cv("magnitude")?;
        let components = merge_near(label_runs(bin, mag, width, height), c.merge_px.max(0) as usize);
        let mut blobs = Vec::new();
        let mut kept = vec![false; components.len()];
        // Over `low`, as the threshold keeps what is over `threshold`.
        let low = (c.trace_fraction * self.threshold_dn * EDGE_STEPS_PER_DN).round().clamp(0.0, 255.0) as u8;
        for (i, comp) in components.iter().enumerate() {
            if !comp.passes_shape(&c) {
                continue;
            }
            let traced = if c.trace_fraction > 0.0 {
                let radius = c.trace_radius_px as usize;
                trace_elongation(mag, width, height, comp, comp.centroid(), low, radius, &mut self.visited)
            } else {
                comp.elongation()
            };
            if traced > c.max_elongation {
                continue;
            }
            kept[i] = true;
            blobs.push(blob(comp, traced, x0, y0));
        }
        Ok((components, kept, blobs))
    }
}

/// `comp` as a blob, moved from the region processed (whose corner is `(x0, y0)`) to frame
/// pixels, with its traced elongation `traced`.
fn blob(comp: &Component, traced: f64, x0: usize, y0: usize) -> Blob {
    let (cx, cy) = comp.centroid();
    let (w, h) = (comp.x1 - comp.x0, comp.y1 - comp.y0);
    Blob {
        centroid: DVec2::new(cx + x0 as f64, cy + y0 as f64),
        area: comp.area as i32,
        bbox: [(comp.x0 + x0) as i32, (comp.y0 + y0) as i32, w as i32, h as i32],
        peak_edge: (comp.peak as f64 / EDGE_STEPS_PER_DN) as f32,
        elongation: comp.elongation() as f32,
        traced_elongation: traced as f32,
    }
}
