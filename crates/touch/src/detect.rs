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
//! The camera's noise: the flat field divides by the background, so where the proxy is dimly
//! lit it multiplies the noise, and a soft shadow's border with noise on it crosses a
//! threshold that suits the bright parts, in pieces. Each piece is short, so it passes the
//! shape test. On the simulated hemisphere, such pieces of the finger's and the hand's
//! shadows were the hovers taken for touches. A noise model
//! ([`DetectorConfig::noise_electrons_per_dn`], measured by [`crate::NoiseModel::fit`]) holds
//! one false-alarm rate over the frame, and tracing each blob's edge on at half the threshold
//! ([`DetectorConfig::trace_fraction`]) shows a piece of a long straight border for what it is.
//!
//! Why edges: a hand darkens a large part of the proxy's IR image, since it shadows the LEDs as
//! well as the plate. So a darker area alone does not locate a touch. Only where a finger meets
//! the surface is the dark area's border in focus on the proxy, and so sharp. A hovering finger
//! gives a blurred border, whose gradient stays under the threshold.
//!
//! The proxy's own edges: the flat field takes out smooth shading, but not a depth edge (one
//! part of the proxy in front of another), a crease or a facet, where the background itself
//! has a sharp edge. A hand's light and shadow change such an edge's contrast without any
//! touch, so a frame's edge must exceed `background_edge_factor` times the background's own
//! edge there as well as the threshold ([`DetectorConfig::background_edge_factor`]).
//!
//! Where it cannot work: a fingertip on a surface that faces the plate hides its contact from
//! the whole plate (every ray from the contact to the plate passes through the finger). Only
//! the finger's outline, several millimetres up, reaches the proxy, blurred by the plate's
//! aperture. On the simulated rigs, touches are found where the surface is tilted 45 deg or
//! more from the plate (the paper's tilted plane, the hemisphere's flanks), rarely within
//! about 35 deg of facing it (the hemisphere's top), and through the default camera not at all
//! on the bunny: there the plate sees the lit top of the fingertip over the contact, inside a
//! soft ring of the hand's shadow, and no edge near the contact is sharper than the bunny's own
//! shading. A camera aimed at the ears finds a few (below).
//!
//! On its ears, measured with temporary probes (not kept), with hand poses that would run
//! through the bunny left out (simrig's `Hand::penetration`). Seen head-on at 0.2 mm a
//! pixel, the proxy's own irradiance (no camera, no detector), flat-fielded: over 24 points
//! spread over the ears, the arm from 4 sides, a touch's steepest edge within 8 mm is 1.0 to
//! 7.7 times a 10 mm hover's (the tilted plane's: 2.2). It is high on the ears' steep flanks
//! (tilted 65 deg or more from the plate) and outer rims, which the LEDs light dimly and the
//! camera sees obliquely, at the valid region's edge; at 5 of the points the demo touches
//! (tilted 33 to 55 deg, well seen) it is 1.0 to 1.5. Through the rig's camera and this
//! detector's defaults, 1 of 82 touches (26 points, the arm from 4 sides) gave a blob within
//! 25 px of its contact (19 px off), and none a false one. The same camera with an 8 deg lens
//! (3.5 times the pixels on the ears) found none (measured before the poses were checked): the
//! thresholds are per pixel, for the default camera's scale.
//!
//! A second camera aimed at the ears (the `bunny-ears` rig: 0.16 mm a pixel, exposed for the
//! ears alone) with settings for its scale (`fixtures/detectors/bunny-ears.toml`) finds some.
//! `cargo xtask demo` touches 12 points spread over what it sees of the ears (within 75 deg of
//! their normal, inside the valid region), each for 12 frames (100 ms at 120 fps) and then
//! hovering 10 mm above it for as long, with a hand that keeps 5 mm off the bunny beyond 15 mm
//! of the contact (simrig's `Hand::clearance`: a knuckle 1 mm off the other ear gave a touch
//! there). It finds 1 of the 12, 5.8 mm from the contact, named `ears`, with no false touch
//! and no hover reported, on camera-noise seeds 1 to 5 alike (seed 3 also a second, 5.6 mm
//! off, where the ear tip's facets lie near the contact). The same study through the
//! default camera and detector (the `paper-bunny` rig, its own 12 points) finds none. Lower thresholds find 3 or 4, but the ear tip's
//! facets (the 3674-face mesh's faces meet at up to 120 deg there), whose contrast any nearby
//! hand's shadow changes, then also give false touches, and some of the "found" ones are those
//! facets lying by chance near the contact. With 3-frame taps the one touch was missed on
//! seed 1: it lies near the threshold, found in some frames and not others.
//!
//! Speed: on one core, this OpenCV 4.6 build's Gaussian and box filters, Sobel,
//! `connectedComponentsWithStats` and a 3 x 3 closing each take 0.2 to 1.8 ms on a 720 x 540
//! frame. Together they are several times the 0.5 ms budget. So the hot loops (edges, labelling)
//! are written here, in 16-bit lanes, and OpenCV keeps the setup work: the valid region's
//! erosion, optional morphology, homographies and video.

use std::path::Path;

use glam::DVec2;
use opencv::core::{self, Mat, Point, Scalar, Size};
use opencv::imgproc;
use opencv::prelude::*;

use crate::error::CvContext;
use crate::{Result, TouchError};

/// An 8-bit grayscale frame, row-major, row 0 at the top.
#[derive(Debug, Clone, Copy)]
pub struct Frame<'a> {
    /// Width (pixels).
    pub width: usize,
    /// Height (pixels).
    pub height: usize,
    /// `width * height` pixel values.
    pub pixels: &'a [u8],
}

impl Frame<'_> {
    pub(crate) fn check(&self, name: &str) -> Result<()> {
        if self.width == 0 || self.height == 0 {
            return Err(TouchError::BadFrame {
                frame: name.into(),
                reason: format!("empty ({} x {})", self.width, self.height),
                fix: "frames need at least one pixel".into(),
            });
        }
        if self.pixels.len() != self.width * self.height {
            return Err(TouchError::BadFrame {
                frame: name.into(),
                reason: format!("{} bytes for {} x {} pixels", self.pixels.len(), self.width, self.height),
                fix: "an 8-bit grayscale frame has one byte per pixel".into(),
            });
        }
        if self.width > 16_384 || self.height > 16_384 {
            return Err(TouchError::BadFrame {
                frame: name.into(),
                reason: format!("{} x {} pixels", self.width, self.height),
                fix: "at most 16384 pixels a side".into(),
            });
        }
        Ok(())
    }
}

/// The detector's settings. Defaults suit the paper's camera (720 x 540, 8 bit) on the
/// simulated rig; `shadowless touch-eval` measures them.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DetectorConfig {
    /// With a background frame: each frame is divided by it and scaled so the background reads
    /// this level. This takes out the LEDs' falloff and the proxy's shading.
    pub flat_level: f64,
    /// With a background frame: pixels where the background is darker than this (DN) are
    /// ignored (off the proxy, or in its own shadow).
    pub min_background: f64,
    /// With a background frame: the valid region is shrunk by this many pixels, so the proxy's
    /// silhouette never counts as an edge.
    pub border_px: i32,
    /// Extra passes of 3 x 3 binomial smoothing (`[1 2 1]` both ways, variance 0.5 px^2 a
    /// pass) before the edge filter, which smooths by itself (sigma 1.22 px). For noisier
    /// cameras.
    pub smooth_passes: u32,
    /// Edge magnitude threshold, on `|dx| + |dy|` of the 7 x 7 Sobel-like filter of the
    /// flat-fielded frame, scaled to the brightness change per pixel (DN at `flat_level`).
    pub edge_threshold: f64,
    /// With a background frame: where the background has edges of its own (one part of the
    /// proxy in front of another, a crease, a shadow of the proxy on itself), a frame's edge
    /// must exceed both `edge_threshold` and this factor times the background's edge
    /// magnitude there (its largest in 3 x 3). A hand's light and shadow change such an edge's
    /// contrast by a fraction without any touch. Smooth surface, where the background's edges
    /// (the LEDs' falloff, its noise) stay under `edge_threshold / background_edge_factor`,
    /// keeps the plain threshold (0: off). Record the background as the mean of many frames
    /// ([`crate::OwnedFrame::mean`]), so that its noise stays small.
    pub background_edge_factor: f64,
    /// With a background frame: the camera's gain in photo-electrons per DN, for its shot
    /// noise (0: no noise model). The flat field divides by the background, so it amplifies
    /// the camera's noise where the background is dim: there the noise's own edges, and a
    /// soft shadow's border with noise on it, pass a threshold that suits the bright parts.
    /// With the model, a pixel whose flat-fielded noise, `flat_level / b * sqrt(b /
    /// noise_electrons_per_dn + noise_read_dn^2)` at background level `b`, exceeds that of a
    /// pixel at `flat_level` has its edges scaled down by the ratio: the threshold holds the
    /// same false-alarm rate over the frame (brighter pixels keep the plain threshold).
    /// The default is the simulated rig's camera (simrig's `IrCamera`: 10 e-/DN and 1 DN of
    /// read noise); [`crate::NoiseModel::fit`] measures a real camera's from a stack of
    /// background frames.
    pub noise_electrons_per_dn: f64,
    /// Read noise (DN, rms) of the noise model ([`Self::noise_electrons_per_dn`]).
    pub noise_read_dn: f64,
    /// Closing kernel diameter (px): joins the edge pixels of one fingertip (0: none).
    pub close_px: i32,
    /// Opening kernel diameter (px): removes specks of noise (0: none).
    pub open_px: i32,
    /// Components whose bounding boxes come within this many pixels of each other are one
    /// blob (the pieces of one fingertip's edge): a closing's job, on the few components
    /// instead of every pixel (0: no merging).
    pub merge_px: i32,
    /// Smallest blob (px).
    pub min_area_px: i32,
    /// Largest blob (px).
    pub max_area_px: i32,
    /// Largest bounding-box aspect ratio (long side over short side).
    pub max_aspect: f64,
    /// Largest elongation ([`Blob::elongation`]), in any orientation. A fingertip's outline
    /// is a short arc (3 to 6); the straight edge of a hand's shadow is a long stroke. Each LED
    /// is a point, so where an edge of the hand runs parallel to an LED array, its shadow
    /// on the target is sharp however far the hand is, and a threshold on sharpness alone
    /// takes it for a touch.
    pub max_elongation: f64,
    /// Hysteresis for the shape test: a blob's edge is followed, 8-connected, through pixels
    /// whose edge magnitude exceeds this fraction of `edge_threshold`, up to
    /// `trace_radius_px` from the blob's centroid, and that traced edge must also keep within
    /// `max_elongation` (0: off). Where a long, straight, soft border (a finger's or the hand's
    /// shadow, parallel to an LED bar) crosses the threshold, only a short piece of it does, and
    /// that piece is no longer than a fingertip's arc. Followed further at a lower level, it
    /// shows itself as the stroke it is; a fingertip's arc stays a curve (it joins, at most,
    /// the finger's shadow sides into a U or an L).
    pub trace_fraction: f64,
    /// How far the edge is followed from the blob's centroid (px).
    pub trace_radius_px: i32,
}

impl Default for DetectorConfig {
    fn default() -> Self {
        Self {
            flat_level: 128.0,
            min_background: 50.0,
            border_px: 6,
            smooth_passes: 0,
            edge_threshold: 5.0,
            background_edge_factor: 2.0,
            noise_electrons_per_dn: 10.0,
            noise_read_dn: 1.0,
            close_px: 0,
            open_px: 0,
            merge_px: 3,
            min_area_px: 16,
            max_area_px: 4000,
            max_aspect: 8.0,
            max_elongation: 7.0,
            trace_fraction: 0.5,
            trace_radius_px: 40,
        }
    }
}

impl DetectorConfig {
    /// Check the values.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &str, value: String, fix: &str| {
            Err(TouchError::InvalidValue { field: format!("detector.{field}"), value, fix: fix.into() })
        };
        if !(self.flat_level.is_finite() && self.flat_level > 0.0 && self.flat_level <= 255.0) {
            return bad("flat_level", self.flat_level.to_string(), "must lie in (0, 255]");
        }
        if !(self.min_background.is_finite() && (0.0..255.0).contains(&self.min_background)) {
            return bad("min_background", self.min_background.to_string(), "must lie in [0, 255)");
        }
        if !(0..=100).contains(&self.border_px) {
            return bad("border_px", self.border_px.to_string(), "must lie in 0..=100");
        }
        if self.smooth_passes > 16 {
            return bad("smooth_passes", self.smooth_passes.to_string(), "must lie in 0..=16");
        }
        if !(self.edge_threshold.is_finite() && self.edge_threshold > 0.0) {
            return bad("edge_threshold", self.edge_threshold.to_string(), "must be positive");
        }
        if !(self.background_edge_factor.is_finite() && self.background_edge_factor >= 0.0) {
            return bad(
                "background_edge_factor",
                self.background_edge_factor.to_string(),
                "must be finite and >= 0 (0: off)",
            );
        }
        if !(self.noise_electrons_per_dn.is_finite() && self.noise_electrons_per_dn >= 0.0) {
            return bad(
                "noise_electrons_per_dn",
                self.noise_electrons_per_dn.to_string(),
                "must be finite and >= 0 (0: no noise model)",
            );
        }
        if !(self.noise_read_dn.is_finite() && self.noise_read_dn >= 0.0) {
            return bad("noise_read_dn", self.noise_read_dn.to_string(), "must be finite and >= 0");
        }
        if !(0..=50).contains(&self.close_px) || !(0..=50).contains(&self.open_px) || !(0..=50).contains(&self.merge_px)
        {
            return bad(
                "close_px/open_px/merge_px",
                format!("{}/{}/{}", self.close_px, self.open_px, self.merge_px),
                "must lie in 0..=50",
            );
        }
        if !(self.min_area_px >= 1 && self.max_area_px >= self.min_area_px) {
            return bad(
                "min_area_px/max_area_px",
                format!("{}/{}", self.min_area_px, self.max_area_px),
                "need 1 <= min <= max",
            );
        }
        if !(self.max_aspect.is_finite() && self.max_aspect >= 1.0) {
            return bad("max_aspect", self.max_aspect.to_string(), "must be >= 1");
        }
        if self.max_elongation.is_nan() || self.max_elongation < 1.0 {
            return bad("max_elongation", self.max_elongation.to_string(), "must be >= 1 (inf: no limit)");
        }
        if !(self.trace_fraction.is_finite() && (0.0..=1.0).contains(&self.trace_fraction)) {
            return bad("trace_fraction", self.trace_fraction.to_string(), "must lie in [0, 1] (0: off)");
        }
        if !(1..=500).contains(&self.trace_radius_px) {
            return bad("trace_radius_px", self.trace_radius_px.to_string(), "must lie in 1..=500");
        }
        Ok(())
    }

    /// Read a config from a TOML file; missing keys keep their defaults.
    pub fn load(path: &Path) -> Result<DetectorConfig> {
        let text = std::fs::read_to_string(path).map_err(|e| TouchError::Io { path: path.to_path_buf(), source: e })?;
        DetectorConfig::from_toml(&text, &path.display().to_string())
    }

    /// Read a config from TOML text (`origin` names the file in errors); missing keys keep
    /// their defaults.
    pub fn from_toml(text: &str, origin: &str) -> Result<DetectorConfig> {
        let c: DetectorConfig = toml::from_str(text).map_err(|e| TouchError::InvalidValue {
            field: origin.into(),
            value: e.message().into(),
            fix: "see the keys of touch::DetectorConfig".into(),
        })?;
        c.validate()?;
        Ok(c)
    }
}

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
    size: (usize, usize),
    /// The background over the region of interest and the valid region there (255 = use).
    background: Option<(Mat, Mat)>,
    /// The region processed: the bounding box of the valid region (the whole frame without a
    /// background), as `(x, y, width, height)`.
    roi: (usize, usize, usize, usize),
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
fn crop(pixels: &[u8], width: usize, roi: (usize, usize, usize, usize)) -> Result<Mat> {
    let (x0, y0, w, h) = roi;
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
        if width == 0 || height == 0 || width > 16_384 || height > 16_384 {
            probe.check("detector size")?;
        }
        // The valid region and its bounding box.
        let mut roi = (0, 0, width, height);
        let mut bg_valid = None;
        if let Some(bg) = background {
            bg.check("background")?;
            if (bg.width, bg.height) != (width, height) {
                return Err(TouchError::BadFrame {
                    frame: "background".into(),
                    reason: format!("{} x {}", bg.width, bg.height),
                    fix: format!("the background must be {width} x {height} like the frames"),
                });
            }
            let mut valid = zeros(height, width, core::CV_8UC1)?;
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
            let v = valid.data_bytes().cv("background mask")?;
            let (mut x0, mut y0, mut x1, mut y1) = (width, height, 0, 0);
            for y in 0..height {
                for x in 0..width {
                    if v[y * width + x] != 0 {
                        x0 = x0.min(x);
                        y0 = y0.min(y);
                        x1 = x1.max(x + 1);
                        y1 = y1.max(y + 1);
                    }
                }
            }
            if x1 <= x0 || y1 <= y0 {
                return Err(TouchError::BadFrame {
                    frame: "background".into(),
                    reason: format!("no pixel reaches min_background = {}", config.min_background),
                    fix: "the background frame must show the lit proxy (or lower detector.min_background)".into(),
                });
            }
            roi = (x0, y0, x1 - x0, y1 - y0);
            bg_valid = Some((crop(bg.pixels, width, roi)?, crop(v, width, roi)?));
        }
        let (rw, rh) = (roi.2, roi.3);
        let mut gain: Vec<u16> = match &bg_valid {
            Some((bg, valid)) => {
                let (b, v) = (bg.data_bytes().cv("background")?, valid.data_bytes().cv("valid")?);
                b.iter()
                    .zip(v)
                    .map(|(&b, &v)| {
                        if v != 0 {
                            let g = config.flat_level / b as f64 * noise_scale(&config, b as f64);
                            (g * GAIN_ONE).round().clamp(1.0, 65535.0) as u16
                        } else {
                            0
                        }
                    })
                    .collect()
            }
            None => vec![GAIN_ONE as u16; rw * rh],
        };
        let spans: Vec<(usize, usize)> = gain
            .chunks(rw)
            .map(|row| {
                let first = row.iter().position(|g| *g != 0).unwrap_or(rw);
                let last = row.iter().rposition(|g| *g != 0).map_or(first, |l| l + 1);
                (first, last)
            })
            .collect();
        if let (Some((bg, _)), true) = (&bg_valid, config.background_edge_factor > 0.0) {
            background_edge_gain(&config, bg.data_bytes().cv("background")?, &mut gain, &spans, rw, rh);
        }
        let d = Detector {
            gain,
            spans,
            scratch: Vec::new(),
            visited: vec![false; rw * rh],
            config,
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
        let (x0, y0, rw, rh) = self.roi;
        // The edge filter reads a 7 x 7 window, so each pixel takes the largest footprint
        // there: a window that straddles a depth edge counts as one (separable max filter;
        // non-finite values count as infinite).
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
        let at = |k: usize| window[(y0 + k / rw) * w + x0 + k % rw];
        let mut used: Vec<f32> =
            (0..rw * rh).filter(|&k| self.gain[k] != 0).map(at).filter(|f| f.is_finite() && *f > 0.0).collect();
        if used.is_empty() {
            return Err(TouchError::BadFrame {
                frame: "surface footprint".into(),
                reason: "no finite footprint over the valid region".into(),
                fix: "the mapping must cover the pixels that see the proxy".into(),
            });
        }
        let mid = used.len() / 2;
        let (_, &mut median, _) = used.select_nth_unstable_by(mid, f32::total_cmp);
        for k in 0..rw * rh {
            let f = at(k);
            let factor = if f.is_finite() && f > 0.0 {
                (median / f).min(1.0)
            } else if f == 0.0 {
                1.0
            } else {
                0.0
            };
            self.gain[k] = (self.gain[k] as f32 * factor).round() as u16;
        }
        Ok(())
    }

    /// The region processed, `(x, y, width, height)`: the valid region's bounding box.
    pub fn region(&self) -> (usize, usize, usize, usize) {
        self.roi
    }

    /// The settings.
    pub fn config(&self) -> &DetectorConfig {
        &self.config
    }

    /// Touch candidates in `frame` (`name` identifies it in errors).
    pub fn detect(&mut self, frame: Frame<'_>, name: &str) -> Result<Vec<Blob>> {
        self.run(frame, name, None)
    }

    /// [`Self::detect`], writing each stage's image into `dir` as 8-bit PNG (over the region
    /// processed: the valid region's bounding box):
    /// `1-input`, `2-normalised`, `3-smoothed`, `4-edges` (magnitude x 8), `5-threshold`,
    /// `6-morphology`, `7-blobs` (kept blobs white, rejected gray).
    pub fn detect_debug(&mut self, frame: Frame<'_>, name: &str, dir: &Path) -> Result<Vec<Blob>> {
        self.run(frame, name, Some(dir))
    }

    fn run(&mut self, frame: Frame<'_>, name: &str, debug: Option<&Path>) -> Result<Vec<Blob>> {
        frame.check(name)?;
        if (frame.width, frame.height) != self.size {
            return Err(TouchError::BadFrame {
                frame: name.into(),
                reason: format!("{} x {}", frame.width, frame.height),
                fix: format!("this detector takes {} x {} frames", self.size.0, self.size.1),
            });
        }
        let c = self.config;
        let (x0, y0, rw, rh) = self.roi;
        {
            let d = self.input.data_bytes_mut().cv("input")?;
            for y in 0..rh {
                let src = (y0 + y) * self.size.0 + x0;
                d[y * rw..(y + 1) * rw].copy_from_slice(&frame.pixels[src..src + rw]);
            }
        }
        let dump = |m: &Mat, stage: &str| -> Result<()> {
            if let Some(dir) = debug {
                write_png(&dir.join(format!("{stage}.png")), m)?;
            }
            Ok(())
        };
        dump(&self.input, "1-input")?;
        if let (Some(dir), Some((bg, _))) = (debug, &self.background) {
            let mut shown = Mat::default();
            core::divide2(&self.input, bg, &mut shown, c.flat_level, -1).cv("flat field")?;
            write_png(&dir.join("2-normalised.png"), &shown)?;
        }
        self.input.copy_to(&mut self.blur).cv("copy")?;
        {
            let b = self.blur.data_bytes_mut().cv("smoothing")?;
            for _ in 0..c.smooth_passes {
                smooth_121(b, &mut self.scratch, rw, rh);
            }
        }
        dump(&self.blur, "3-smoothed")?;
        // Edge magnitude of the flat-fielded frame, thresholded, in one pass.
        let threshold = (c.edge_threshold * EDGE_STEPS_PER_DN).round().min(255.0) as u8;
        sobel_flat_threshold(
            self.blur.data_bytes().cv("smoothed")?,
            &self.gain,
            &self.spans,
            rw,
            rh,
            threshold,
            self.mag.data_bytes_mut().cv("magnitude")?,
            self.bin.data_bytes_mut().cv("binary")?,
        );
        if debug.is_some() {
            let mut shown = Mat::default();
            self.mag.convert_to(&mut shown, core::CV_8U, 8.0 / EDGE_STEPS_PER_DN, 0.0).cv("edges image")?;
            dump(&shown, "4-edges")?;
        }
        dump(&self.bin, "5-threshold")?;
        let anchor = Point::new(-1, -1);
        let border = imgproc::morphology_default_border_value().cv("border value")?;
        if c.close_px > 1 {
            imgproc::morphology_ex(
                &self.bin,
                &mut self.tmp,
                imgproc::MORPH_CLOSE,
                &self.close_kernel,
                anchor,
                1,
                core::BORDER_CONSTANT,
                border,
            )
            .cv("closing")?;
            std::mem::swap(&mut self.bin, &mut self.tmp);
        }
        if c.open_px > 1 {
            imgproc::morphology_ex(
                &self.bin,
                &mut self.tmp,
                imgproc::MORPH_OPEN,
                &self.open_kernel,
                anchor,
                1,
                core::BORDER_CONSTANT,
                border,
            )
            .cv("opening")?;
            std::mem::swap(&mut self.bin, &mut self.tmp);
        }
        dump(&self.bin, "6-morphology")?;
        let width = rw;
        let bin = self.bin.data_bytes().cv("binary")?;
        let mag = self.mag.data_bytes().cv("magnitude")?;
        let components = merge_near(label_runs(bin, mag, width, rh), c.merge_px.max(0) as usize);
        let mut blobs = Vec::new();
        let mut kept = vec![false; components.len()];
        // Over `low`, as the threshold keeps what is over `threshold`.
        let low = (c.trace_fraction * c.edge_threshold * EDGE_STEPS_PER_DN).round().clamp(0.0, 255.0) as u8;
        for (i, comp) in components.iter().enumerate() {
            let (w, h) = (comp.x1 - comp.x0, comp.y1 - comp.y0);
            let aspect = w.max(h) as f64 / w.min(h).max(1) as f64;
            if comp.area < c.min_area_px as u32
                || comp.area > c.max_area_px as u32
                || aspect > c.max_aspect
                || comp.w <= 0.0
                || comp.elongation() > c.max_elongation
            {
                continue;
            }
            let traced = if c.trace_fraction > 0.0 {
                let centre = (comp.wx / comp.w, comp.wy / comp.w);
                trace_elongation(mag, width, rh, comp, centre, low, c.trace_radius_px as usize, &mut self.visited)
            } else {
                comp.elongation()
            };
            if traced > c.max_elongation {
                continue;
            }
            kept[i] = true;
            // Back from the region processed to frame pixels.
            blobs.push(Blob {
                centroid: DVec2::new(comp.wx / comp.w + x0 as f64, comp.wy / comp.w + y0 as f64),
                area: comp.area as i32,
                bbox: [(comp.x0 + x0) as i32, (comp.y0 + y0) as i32, w as i32, h as i32],
                peak_edge: (comp.peak as f64 / EDGE_STEPS_PER_DN) as f32,
                elongation: comp.elongation() as f32,
                traced_elongation: traced as f32,
            });
        }
        if let Some(dir) = debug {
            let mut shown = zeros(rh, rw, core::CV_8UC1)?;
            let out = shown.data_bytes_mut().cv("blobs image")?;
            for (comp, k) in components.iter().zip(&kept) {
                for &(y, xa, xb) in &comp.runs {
                    out[y * rw + xa..y * rw + xb].fill(if *k { 255 } else { 90 });
                }
            }
            write_png(&dir.join("7-blobs.png"), &shown)?;
        }
        Ok(blobs)
    }
}

/// An 8-bit single-channel Mat as a grayscale PNG, written atomically.
fn write_png(path: &Path, m: &Mat) -> Result<()> {
    let (w, h) = (m.cols() as u32, m.rows() as u32);
    let data = m.data_bytes().cv("debug image")?.to_vec();
    Ok(base::png::write_gray8(path, w as usize, h as usize, &data)?)
}

/// One 8-connected component of a binary image, with its statistics.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Component {
    /// Pixels.
    pub(crate) area: u32,
    /// Bounding box, half-open.
    pub(crate) x0: usize,
    pub(crate) y0: usize,
    pub(crate) x1: usize,
    pub(crate) y1: usize,
    /// Sums of weight, weight x (x + 0.5), weight x (y + 0.5) (weights from `weights`).
    pub(crate) w: f64,
    pub(crate) wx: f64,
    pub(crate) wy: f64,
    /// Unweighted sums of x, y, x^2, y^2, x y over the pixel centres (for the shape).
    pub(crate) m: [f64; 5],
    /// Largest weight.
    pub(crate) peak: u8,
    /// Its runs `(row, x start, x end)`.
    pub(crate) runs: Vec<(usize, usize, usize)>,
}

/// The 8-connected components of the non-zero pixels of `bin` (`width x height`), by runs
/// and union-find, with statistics weighted by `weights`. This replaces OpenCV's
/// `connectedComponentsWithStats`: on one core, OpenCV 4.6 takes 1.8 ms for a 600 x 450
/// frame whatever its content (0.55 ms with BBDT). The edge image is nearly empty, and this
/// takes a few hundredths of a millisecond. A test holds the two to the same components.
pub(crate) fn label_runs(bin: &[u8], weights: &[u8], width: usize, height: usize) -> Vec<Component> {
    // Runs, row by row; rows without any set pixel are skipped with one max-reduction.
    let mut runs: Vec<(usize, usize, usize)> = Vec::new();
    let mut row_start = Vec::with_capacity(height + 1);
    for y in 0..height {
        row_start.push(runs.len());
        let row = &bin[y * width..(y + 1) * width];
        if row.iter().copied().max().unwrap_or(0) == 0 {
            continue;
        }
        let mut x = 0;
        while x < width {
            if row[x] != 0 {
                let s = x;
                while x < width && row[x] != 0 {
                    x += 1;
                }
                runs.push((y, s, x));
            } else {
                x += 1;
            }
        }
    }
    row_start.push(runs.len());
    // Union-find over runs: a run joins the previous row's runs it touches (8-connected).
    let mut parent: Vec<usize> = (0..runs.len()).collect();
    fn find(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    for y in 1..height {
        let (prev, cur) = (row_start[y - 1]..row_start[y], row_start[y]..row_start[y + 1]);
        let mut j = prev.start;
        for i in cur {
            let (_, s, e) = runs[i];
            while j < prev.end && runs[j].2 < s {
                j += 1; // ends before this run's start - 1 (no touch even diagonally)
            }
            let mut k = j;
            while k < prev.end && runs[k].1 <= e {
                let (a, b) = (find(&mut parent, i), find(&mut parent, k));
                if a != b {
                    parent[a.max(b)] = a.min(b);
                }
                k += 1;
            }
        }
    }
    // Statistics per root, in order of first appearance (top to bottom).
    let mut index = vec![usize::MAX; runs.len()];
    let mut out: Vec<Component> = Vec::new();
    for (i, &(y, s, e)) in runs.iter().enumerate() {
        let r = find(&mut parent, i);
        if index[r] == usize::MAX {
            index[r] = out.len();
            out.push(Component {
                area: 0,
                x0: s,
                y0: y,
                x1: e,
                y1: y + 1,
                w: 0.0,
                wx: 0.0,
                wy: 0.0,
                m: [0.0; 5],
                peak: 0,
                runs: Vec::new(),
            });
        }
        let c = &mut out[index[r]];
        c.area += (e - s) as u32;
        c.x0 = c.x0.min(s);
        c.x1 = c.x1.max(e);
        c.y1 = c.y1.max(y + 1);
        for x in s..e {
            let m = weights[y * width + x];
            let wt = m as f64;
            c.w += wt;
            c.wx += wt * (x as f64 + 0.5);
            c.wy += wt * (y as f64 + 0.5);
            c.peak = c.peak.max(m);
        }
        // Run sums of x and x^2 over centres s + 0.5 .. e - 0.5, in closed form.
        let (n, yc) = ((e - s) as f64, y as f64 + 0.5);
        let (a, b) = (s as f64, e as f64);
        let sx = 0.5 * (b * b - a * a);
        let sxx = (b * b * b - a * a * a) / 3.0 - n / 12.0;
        c.m[0] += sx;
        c.m[1] += n * yc;
        c.m[2] += sxx;
        c.m[3] += n * yc * yc;
        c.m[4] += sx * yc;
        c.runs.push((y, s, e));
    }
    out
}

impl Component {
    /// Elongation: the square root of the ratio of the pixel positions' principal variances
    /// (1 for a disc or a ring, about length / (width / sqrt 3) for a straight stroke), in any
    /// orientation, unlike the bounding box's aspect ratio.
    pub(crate) fn elongation(&self) -> f64 {
        elongation(self.area, &self.m)
    }
}

/// [`Component::elongation`] of `area` pixels with unweighted sums `m` of x, y, x^2, y^2, x y
/// over their centres.
fn elongation(area: u32, m: &[f64; 5]) -> f64 {
    let n = area as f64;
    let (mx, my) = (m[0] / n, m[1] / n);
    // Each pixel is a unit square: add its own variance, 1/12 a side.
    let (vxx, vyy, vxy) = (m[2] / n - mx * mx + 1.0 / 12.0, m[3] / n - my * my + 1.0 / 12.0, m[4] / n - mx * my);
    let tr = 0.5 * (vxx + vyy);
    let d = (0.25 * (vxx - vyy).powi(2) + vxy * vxy).sqrt();
    ((tr + d) / (tr - d).max(1e-12)).sqrt()
}

/// The elongation ([`Component::elongation`]) of the edge that `comp` is a piece of: the
/// pixels 8-connected to it through edge magnitudes over `low` in `mag` (`width x
/// height`), within `radius` px (a square) of `centre` (region pixels). `visited` is
/// `width * height` marks, all false, and is left so.
#[allow(clippy::too_many_arguments)]
fn trace_elongation(
    mag: &[u8],
    width: usize,
    height: usize,
    comp: &Component,
    centre: (f64, f64),
    low: u8,
    radius: usize,
    visited: &mut [bool],
) -> f64 {
    let (cx, cy) = (centre.0.max(0.0) as usize, centre.1.max(0.0) as usize);
    let (x0, x1) = (cx.saturating_sub(radius), (cx + radius + 1).min(width));
    let (y0, y1) = (cy.saturating_sub(radius), (cy + radius + 1).min(height));
    let mut stack: Vec<(usize, usize)> = Vec::new();
    let mut seen: Vec<usize> = Vec::new();
    for &(y, xa, xb) in &comp.runs {
        if !(y0..y1).contains(&y) {
            continue;
        }
        for x in xa.max(x0)..xb.min(x1) {
            let k = y * width + x;
            if !visited[k] {
                visited[k] = true;
                seen.push(k);
                stack.push((x, y));
            }
        }
    }
    let mut m = [0.0f64; 5];
    while let Some((x, y)) = stack.pop() {
        let (fx, fy) = (x as f64 + 0.5, y as f64 + 0.5);
        m[0] += fx;
        m[1] += fy;
        m[2] += fx * fx;
        m[3] += fy * fy;
        m[4] += fx * fy;
        for j in y.saturating_sub(1).max(y0)..(y + 2).min(y1) {
            for i in x.saturating_sub(1).max(x0)..(x + 2).min(x1) {
                let k = j * width + i;
                if !visited[k] && mag[k] > low {
                    visited[k] = true;
                    seen.push(k);
                    stack.push((i, j));
                }
            }
        }
    }
    for k in &seen {
        visited[*k] = false;
    }
    if seen.is_empty() {
        return comp.elongation();
    }
    elongation(seen.len() as u32, &m)
}

/// The components' `(area, bounding box)` by OpenCV's `connectedComponentsWithStats`, sorted:
/// the reference for tests of [`label_runs`].
#[doc(hidden)]
pub fn opencv_components(bin: &[u8], width: usize, height: usize) -> Result<Vec<(u32, [usize; 4])>> {
    let mut m = zeros(height, width, core::CV_8UC1)?;
    m.data_bytes_mut().cv("binary")?.copy_from_slice(bin);
    let (mut labels, mut stats, mut centroids) = (Mat::default(), Mat::default(), Mat::default());
    let n = imgproc::connected_components_with_stats(&m, &mut labels, &mut stats, &mut centroids, 8, core::CV_32S)
        .cv("connected components")?;
    let mut out = Vec::new();
    for i in 1..n {
        let st = |k: i32| stats.at_2d::<i32>(i, k).copied().cv("stats");
        let (x, y, w, h, a) = (
            st(imgproc::CC_STAT_LEFT)? as usize,
            st(imgproc::CC_STAT_TOP)? as usize,
            st(imgproc::CC_STAT_WIDTH)? as usize,
            st(imgproc::CC_STAT_HEIGHT)? as usize,
            st(imgproc::CC_STAT_AREA)? as u32,
        );
        out.push((a, [x, y, x + w, y + h]));
    }
    out.sort();
    Ok(out)
}

/// [`label_runs`]'s `(area, bounding box)`, sorted, for the tests.
#[doc(hidden)]
pub fn run_components(bin: &[u8], width: usize, height: usize) -> Vec<(u32, [usize; 4])> {
    let mut v: Vec<_> =
        label_runs(bin, bin, width, height).iter().map(|c| (c.area, [c.x0, c.y0, c.x1, c.y1])).collect();
    v.sort();
    v
}

/// Scale `gain` down where the background (`bg`, the region's crop) has edges of its own, so
/// that the threshold there becomes `max(edge_threshold, background_edge_factor * e)`. `e` is the
/// background's edge magnitude through the same pipeline (smoothing, filter, flat-field gain),
/// its largest in 3 x 3.
fn background_edge_gain(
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
    let t = config.edge_threshold * EDGE_STEPS_PER_DN;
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

/// The flat-field gain's fixed point: 1.0 reads 2048 (5.11 bits), so the edge pass scales by
/// it with one 16 x 16 bit high multiply.
const GAIN_ONE: f64 = 2048.0;

/// Edge magnitudes are stored as `u8` in quarters of a DN per pixel: a ramp of 1 DN a pixel
/// reads 4, and 63.75 DN a pixel saturates.
pub const EDGE_STEPS_PER_DN: f64 = 4.0;

/// The edge magnitude `(|gx| + |gy|)`, scaled so that a unit ramp gives
/// [`EDGE_STEPS_PER_DN`] (the brightness change per pixel, in quarter DN), times the flat-field `gain` (5.11 fixed point). The filter is 7 x 7
/// Sobel-like: binomial smoothing `1 6 15 20 15 6 1` across (sigma 1.22 px), derivative
/// `1 4 5 0 -5 -4 -1` along, each the 5 x 5 Sobel's convolved with `1 2 1`. It goes into `mag`
/// (saturated to 255), and `bin` is 255 where it exceeds `threshold`. The three-pixel border
/// is 0. Only each row's valid span (`spans`) is computed.
///
/// This is one fused, row-streaming pass in 16-bit lanes. On one core, OpenCV's blur, Sobel,
/// abs, add, mask and threshold take eight passes over the frame and more than the whole 0.5 ms
/// budget.
///
/// Smoothing the raw frame and scaling the gradient by the gain equals the gradient of the
/// flat-fielded frame up to the gain's own gradient. The background changes over tens of
/// pixels, a fingertip's edge over a few.
#[doc(hidden)]
#[allow(clippy::too_many_arguments, clippy::needless_range_loop)] // indexed lanes vectorise
pub fn sobel_flat_threshold(
    img: &[u8],
    gain: &[u16],
    spans: &[(usize, usize)],
    w: usize,
    h: usize,
    threshold: u8,
    mag: &mut [u8],
    bin: &mut [u8],
) {
    mag.fill(0);
    bin.fill(0);
    if w < 7 || h < 7 {
        return;
    }
    // Vertical sums, scaled down by 16 to stay in 16 bits after the horizontal pass:
    // s <= 64 * 255 / 16 = 1020, |t| <= 10 * 255 / 16 = 159; |gx| + |gy| <= 20400.
    let mut s = vec![0i16; w];
    let mut t = vec![0i16; w];
    for y in 3..h - 3 {
        let (first, last) = spans[y];
        if first >= last {
            continue;
        }
        let (lo, hi) = (first.saturating_sub(3), (last + 3).min(w));
        // Exact-length slices, so the loop has no bounds checks and vectorises.
        let len = hi - lo;
        let r = |k: usize| &img[k * w + lo..][..len];
        let (r0, r1, r2, r3, r4, r5, r6) = (r(y - 3), r(y - 2), r(y - 1), r(y), r(y + 1), r(y + 2), r(y + 3));
        let (sw, tw) = (&mut s[lo..][..len], &mut t[lo..][..len]);
        for i in 0..len {
            let (a, b, c, d, e, f, g) =
                (r0[i] as i16, r1[i] as i16, r2[i] as i16, r3[i] as i16, r4[i] as i16, r5[i] as i16, r6[i] as i16);
            // 1 6 15 20 15 6 1 and 1 4 5 0 -5 -4 -1 (down minus up), / 16 rounded (a plain
            // shift floors, and the derivative's -1/2 step a sum would bias gy by a quarter
            // DN per pixel, times the gain: most in the dim parts).
            sw[i] = ((a + g) + 6 * (b + f) + 15 * (c + e) + 20 * d + 8) >> 4;
            tw[i] = ((g - a) + 4 * (f - b) + 5 * (e - c) + 8) >> 4;
        }
        let (x0, x1) = (first.max(3), last.min(w - 3));
        if x0 >= x1 {
            continue;
        }
        let n = x1 - x0;
        let o = y * w + x0;
        let (m, bn, gn) = (&mut mag[o..o + n], &mut bin[o..o + n], &gain[o..o + n]);
        let k = x0 - 3;
        let sl = |j: usize| &s[k + j..k + j + n];
        let tl = |j: usize| &t[k + j..k + j + n];
        let (s0, s1, s2, s4, s5, s6) = (sl(0), sl(1), sl(2), sl(4), sl(5), sl(6));
        let (t0, t1, t2, t3, t4, t5, t6) = (tl(0), tl(1), tl(2), tl(3), tl(4), tl(5), tl(6));
        for x in 0..n {
            let gx = (s6[x] - s0[x]) + 4 * (s5[x] - s1[x]) + 5 * (s4[x] - s2[x]);
            let gy = (t0[x] + t6[x]) + 6 * (t1[x] + t5[x]) + 15 * (t2[x] + t4[x]) + 20 * t3[x];
            let sum = gx.unsigned_abs() + gy.unsigned_abs();
            // A unit ramp gives 32 * 64 / 16 = 128 each: 4 * (sum / 128) * (gain / 2048) is
            // the high half of the 16 x 16 bit product (one instruction a lane).
            let v = ((((sum as u32) * (gn[x] as u32)) >> 16) as u16).min(255) as u8;
            m[x] = v;
            bn[x] = if v > threshold { 255 } else { 0 };
        }
    }
}

/// One pass of 3 x 3 binomial smoothing (`[1 2 1] / 4` across, then down), in place, borders
/// replicated, rounded. In 16-bit lanes; OpenCV's 3 x 3 box filter takes 0.4 ms on one core
/// here, this a few hundredths.
#[allow(clippy::needless_range_loop)] // indexed lanes vectorise
fn smooth_121(img: &mut [u8], scratch: &mut Vec<u16>, w: usize, h: usize) {
    if w < 3 || h < 3 {
        return;
    }
    // Across: each row into `scratch` (values x 4).
    scratch.resize(w * h, 0);
    for y in 0..h {
        let r = &img[y * w..(y + 1) * w];
        let o = &mut scratch[y * w..(y + 1) * w];
        o[0] = 3 * r[0] as u16 + r[1] as u16;
        o[w - 1] = r[w - 2] as u16 + 3 * r[w - 1] as u16;
        let (a, b, c) = (&r[0..w - 2], &r[1..w - 1], &r[2..w]);
        let om = &mut o[1..w - 1];
        for i in 0..w - 2 {
            om[i] = a[i] as u16 + 2 * b[i] as u16 + c[i] as u16;
        }
    }
    // Down: back into `img` (x 16 in all, rounded).
    for y in 0..h {
        let (ya, yc) = (y.saturating_sub(1), (y + 1).min(h - 1));
        let (a, b, c) = (&scratch[ya * w..(ya + 1) * w], &scratch[y * w..(y + 1) * w], &scratch[yc * w..(yc + 1) * w]);
        let o = &mut img[y * w..(y + 1) * w];
        for i in 0..w {
            o[i] = ((a[i] + 2 * b[i] + c[i] + 8) >> 4) as u8;
        }
    }
}

/// Merge components whose bounding boxes come within `gap` pixels (repeatedly, so chains join).
fn merge_near(mut comps: Vec<Component>, gap: usize) -> Vec<Component> {
    if gap == 0 || comps.len() < 2 {
        return comps;
    }
    let near = |a: &Component, b: &Component| {
        a.x0 <= b.x1 + gap && b.x0 <= a.x1 + gap && a.y0 <= b.y1 + gap && b.y0 <= a.y1 + gap
    };
    let mut merged = true;
    while merged {
        merged = false;
        'outer: for i in 0..comps.len() {
            for j in i + 1..comps.len() {
                if near(&comps[i], &comps[j]) {
                    let b = comps.swap_remove(j);
                    let a = &mut comps[i];
                    a.area += b.area;
                    a.x0 = a.x0.min(b.x0);
                    a.y0 = a.y0.min(b.y0);
                    a.x1 = a.x1.max(b.x1);
                    a.y1 = a.y1.max(b.y1);
                    a.w += b.w;
                    a.wx += b.wx;
                    a.wy += b.wy;
                    a.peak = a.peak.max(b.peak);
                    for (x, y) in a.m.iter_mut().zip(b.m) {
                        *x += y;
                    }
                    a.runs.extend(b.runs);
                    merged = true;
                    break 'outer;
                }
            }
        }
    }
    comps
}
