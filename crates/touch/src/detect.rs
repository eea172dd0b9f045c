//! The per-frame pipeline (the paper's Sec. 3.4, done faster): flat-field normalisation by a
//! background frame, Gaussian smoothing, Sobel edge magnitude, threshold, morphology, connected
//! components with statistics, blob filtering by area and shape, sub-pixel centroids.
//!
//! Why edges: a hand darkens a large part of the proxy's IR image, since it shadows the LEDs as
//! well as the plate. So a darker area alone does not locate a touch. Only where a finger meets
//! the surface is the dark area's border in focus on the proxy, and so sharp. A hovering finger
//! gives a blurred border, whose gradient stays under the threshold.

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
    fn check(&self, name: &str) -> Result<()> {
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
    /// Gaussian smoothing before the edge filter, sigma in pixels (0: none). Keeps camera noise
    /// from making edges.
    pub blur_sigma_px: f64,
    /// Sobel aperture: 1, 3, 5 or 7.
    pub sobel_ksize: i32,
    /// Edge magnitude threshold, on `(|dx| + |dy|) / 8` of the Sobel filter (3 x 3: about the
    /// brightness change per pixel, in DN of the normalised frame).
    pub edge_threshold: f64,
    /// Closing kernel diameter (px): joins the edge pixels of one fingertip (0: none).
    pub close_px: i32,
    /// Opening kernel diameter (px): removes specks of noise (0: none).
    pub open_px: i32,
    /// Smallest blob (px).
    pub min_area_px: i32,
    /// Largest blob (px).
    pub max_area_px: i32,
    /// Largest bounding-box aspect ratio (long side over short side).
    pub max_aspect: f64,
}

impl Default for DetectorConfig {
    fn default() -> Self {
        Self {
            flat_level: 128.0,
            min_background: 50.0,
            border_px: 6,
            blur_sigma_px: 1.5,
            sobel_ksize: 3,
            edge_threshold: 4.0,
            close_px: 5,
            open_px: 3,
            min_area_px: 12,
            max_area_px: 4000,
            max_aspect: 8.0,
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
        if !(self.blur_sigma_px.is_finite() && (0.0..=20.0).contains(&self.blur_sigma_px)) {
            return bad("blur_sigma_px", self.blur_sigma_px.to_string(), "must lie in [0, 20]");
        }
        if ![1, 3, 5, 7].contains(&self.sobel_ksize) {
            return bad("sobel_ksize", self.sobel_ksize.to_string(), "must be 1, 3, 5 or 7");
        }
        if !(self.edge_threshold.is_finite() && self.edge_threshold > 0.0) {
            return bad("edge_threshold", self.edge_threshold.to_string(), "must be positive");
        }
        if !(0..=50).contains(&self.close_px) || !(0..=50).contains(&self.open_px) {
            return bad("close_px/open_px", format!("{}/{}", self.close_px, self.open_px), "must lie in 0..=50");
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
        Ok(())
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
    /// Largest edge magnitude in the blob.
    pub peak_edge: f32,
}

/// The pipeline, with its buffers kept between frames.
pub struct Detector {
    config: DetectorConfig,
    size: (usize, usize),
    /// `flat_level / background`, per pixel, and the valid region (255 = use).
    background: Option<(Mat, Mat)>,
    input: Mat,
    norm: Mat,
    blur: Mat,
    dx: Mat,
    dy: Mat,
    ax: Mat,
    ay: Mat,
    mag: Mat,
    bin: Mat,
    tmp: Mat,
    labels: Mat,
    stats: Mat,
    centroids: Mat,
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
    imgproc::get_structuring_element(imgproc::MORPH_ELLIPSE, Size::new(d, d), Point::new(-1, -1))
        .cv("structuring element")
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
        let mut d = Detector {
            config,
            size: (width, height),
            background: None,
            input: zeros(height, width, core::CV_8UC1)?,
            norm: zeros(height, width, core::CV_8UC1)?,
            blur: zeros(height, width, core::CV_8UC1)?,
            dx: zeros(height, width, core::CV_16SC1)?,
            dy: zeros(height, width, core::CV_16SC1)?,
            ax: zeros(height, width, core::CV_8UC1)?,
            ay: zeros(height, width, core::CV_8UC1)?,
            mag: zeros(height, width, core::CV_8UC1)?,
            bin: zeros(height, width, core::CV_8UC1)?,
            tmp: zeros(height, width, core::CV_8UC1)?,
            labels: Mat::default(),
            stats: Mat::default(),
            centroids: Mat::default(),
            close_kernel: kernel(config.close_px)?,
            open_kernel: kernel(config.open_px)?,
        };
        if let Some(bg) = background {
            bg.check("background")?;
            if (bg.width, bg.height) != (width, height) {
                return Err(TouchError::BadFrame {
                    frame: "background".into(),
                    reason: format!("{} x {}", bg.width, bg.height),
                    fix: format!("the background must be {width} x {height} like the frames"),
                });
            }
            let mut gain = zeros(height, width, core::CV_32FC1)?;
            let mut valid = zeros(height, width, core::CV_8UC1)?;
            {
                let g = gain.data_typed_mut::<f32>().cv("background gain")?;
                let v = valid.data_bytes_mut().cv("background mask")?;
                for ((g, v), &b) in g.iter_mut().zip(v.iter_mut()).zip(bg.pixels) {
                    if b as f64 >= config.min_background {
                        *g = (config.flat_level / b as f64) as f32;
                        *v = 255;
                    }
                }
            }
            if config.border_px > 0 {
                let k = kernel(2 * config.border_px + 1)?;
                let src = valid.clone();
                imgproc::erode(&src, &mut valid, &k, Point::new(-1, -1), 1, core::BORDER_CONSTANT, Scalar::all(0.0))
                    .cv("shrinking the valid region")?;
            }
            d.background = Some((gain, valid));
        }
        Ok(d)
    }

    /// The settings.
    pub fn config(&self) -> &DetectorConfig {
        &self.config
    }

    /// Touch candidates in `frame` (`name` identifies it in errors).
    pub fn detect(&mut self, frame: Frame<'_>, name: &str) -> Result<Vec<Blob>> {
        self.run(frame, name, None)
    }

    /// [`Self::detect`], writing each stage's image into `dir` as 8-bit PNG:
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
        self.input.data_bytes_mut().cv("input")?.copy_from_slice(frame.pixels);
        let dump = |m: &Mat, stage: &str| -> Result<()> {
            if let Some(dir) = debug {
                write_png(&dir.join(format!("{stage}.png")), m)?;
            }
            Ok(())
        };
        dump(&self.input, "1-input")?;
        // Flat field.
        if let Some((gain, _)) = &self.background {
            let src = self.input.data_bytes().cv("input")?;
            let g = gain.data_typed::<f32>().cv("gain")?;
            let dst = self.norm.data_bytes_mut().cv("normalised")?;
            for ((d, s), g) in dst.iter_mut().zip(src).zip(g) {
                *d = (*s as f32 * g).round().min(255.0) as u8;
            }
        } else {
            self.input.copy_to(&mut self.norm).cv("copy")?;
        }
        dump(&self.norm, "2-normalised")?;
        if c.blur_sigma_px > 0.0 {
            imgproc::gaussian_blur(
                &self.norm,
                &mut self.blur,
                Size::new(0, 0),
                c.blur_sigma_px,
                c.blur_sigma_px,
                core::BORDER_REPLICATE,
            )
            .cv("smoothing")?;
        } else {
            self.norm.copy_to(&mut self.blur).cv("copy")?;
        }
        dump(&self.blur, "3-smoothed")?;
        // Edge magnitude (|dx| + |dy|) / 8.
        let k = c.sobel_ksize;
        imgproc::sobel(&self.blur, &mut self.dx, core::CV_16S, 1, 0, k, 1.0, 0.0, core::BORDER_REPLICATE)
            .cv("Sobel x")?;
        imgproc::sobel(&self.blur, &mut self.dy, core::CV_16S, 0, 1, k, 1.0, 0.0, core::BORDER_REPLICATE)
            .cv("Sobel y")?;
        let scale = 1.0 / 8.0;
        core::convert_scale_abs(&self.dx, &mut self.ax, scale, 0.0).cv("|dx|")?;
        core::convert_scale_abs(&self.dy, &mut self.ay, scale, 0.0).cv("|dy|")?;
        core::add(&self.ax, &self.ay, &mut self.mag, &core::no_array(), -1).cv("magnitude")?;
        if let Some((_, valid)) = &self.background {
            core::bitwise_and(&self.mag, valid, &mut self.tmp, &core::no_array()).cv("valid region")?;
            std::mem::swap(&mut self.mag, &mut self.tmp);
        }
        if debug.is_some() {
            let mut shown = Mat::default();
            self.mag.convert_to(&mut shown, core::CV_8U, 8.0, 0.0).cv("edges image")?;
            dump(&shown, "4-edges")?;
        }
        imgproc::threshold(&self.mag, &mut self.bin, c.edge_threshold, 255.0, imgproc::THRESH_BINARY)
            .cv("threshold")?;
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
        let n = imgproc::connected_components_with_stats(
            &self.bin,
            &mut self.labels,
            &mut self.stats,
            &mut self.centroids,
            8,
            core::CV_32S,
        )
        .cv("connected components")?;
        let width = self.size.0;
        let labels = self.labels.data_typed::<i32>().cv("labels")?;
        let mag = self.mag.data_bytes().cv("magnitude")?;
        let mut blobs = Vec::new();
        let mut kept = vec![false; n.max(0) as usize];
        for i in 1..n {
            let stat = |k: i32| self.stats.at_2d::<i32>(i, k).copied().cv("component stats");
            let (x, y, w, h, area) = (
                stat(imgproc::CC_STAT_LEFT)?,
                stat(imgproc::CC_STAT_TOP)?,
                stat(imgproc::CC_STAT_WIDTH)?,
                stat(imgproc::CC_STAT_HEIGHT)?,
                stat(imgproc::CC_STAT_AREA)?,
            );
            let aspect = w.max(h) as f64 / w.min(h).max(1) as f64;
            if area < c.min_area_px || area > c.max_area_px || aspect > c.max_aspect {
                continue;
            }
            // Edge-weighted centroid over the blob's pixels.
            let (mut sx, mut sy, mut sw, mut peak) = (0.0f64, 0.0f64, 0.0f64, 0u8);
            for py in y..y + h {
                let row = py as usize * width;
                for px in x..x + w {
                    let j = row + px as usize;
                    if labels[j] == i {
                        let m = mag[j];
                        let wt = m as f64;
                        sx += wt * (px as f64 + 0.5);
                        sy += wt * (py as f64 + 0.5);
                        sw += wt;
                        peak = peak.max(m);
                    }
                }
            }
            if sw <= 0.0 {
                continue;
            }
            kept[i as usize] = true;
            blobs.push(Blob {
                centroid: DVec2::new(sx / sw, sy / sw),
                area,
                bbox: [x, y, w, h],
                peak_edge: peak as f32,
            });
        }
        if let Some(dir) = debug {
            let mut shown = zeros(self.size.1, self.size.0, core::CV_8UC1)?;
            let out = shown.data_bytes_mut().cv("blobs image")?;
            for (o, l) in out.iter_mut().zip(labels) {
                if *l > 0 {
                    *o = if kept[*l as usize] { 255 } else { 90 };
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
    geometry::io::write_atomic(path, |out| {
        let mut enc = png::Encoder::new(out, w, h);
        enc.set_color(png::ColorType::Grayscale);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc.write_header().map_err(std::io::Error::other)?;
        writer.write_image_data(&data).map_err(std::io::Error::other)?;
        writer.finish().map_err(std::io::Error::other)
    })
    .map_err(|e| TouchError::Io { path: path.to_path_buf(), source: std::io::Error::other(e.to_string()) })
}
