//! The reports of `shadowless simulate`'s experiments (`table1.json`, `hand.json`, `fig6.json`,
//! `fig8.json`, `fig9.json`, `psf.json`, `appearance.json`, `ir.json`) and of `universal`.

use serde::{Deserialize, Serialize};

use crate::{PaperMeasure, nan_if_null, nans_if_null};

/// Peak luminance and ANSI contrast of one condition.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Measure {
    /// Mean luminance of the white squares (relative: normal-projection white = 1).
    #[serde(deserialize_with = "nan_if_null")]
    pub peak_luminance: f64,
    /// White-square mean over black-square mean.
    #[serde(deserialize_with = "nan_if_null")]
    pub ansi_contrast: f64,
}

/// The paper's Table 1 beside ours.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Table1Paper {
    /// Normal projection.
    pub normal: PaperMeasure,
    /// The rig without a mask.
    pub no_mask: PaperMeasure,
    /// The rig with the universal mask.
    pub mask: PaperMeasure,
}

impl Table1Paper {
    /// The paper's figures (its Table 1; luminances relative to normal projection's 220 cd/m^2).
    pub const PAPER: Table1Paper = Table1Paper {
        normal: PaperMeasure { peak_luminance: 1.0, ansi_contrast: 43.0 },
        no_mask: PaperMeasure { peak_luminance: 35.6 / 220.0, ansi_contrast: 3.0 },
        mask: PaperMeasure { peak_luminance: 11.5 / 220.0, ansi_contrast: 9.0 },
    };
}

/// `table1.json`: a 4 x 4 checker on the target.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Table1Report {
    /// The rig's name.
    pub rig: String,
    /// Normal projection.
    pub normal: Measure,
    /// The rig without a mask.
    pub no_mask: Measure,
    /// The rig with the universal mask.
    pub mask: Measure,
    /// The paper's figures.
    pub paper: Table1Paper,
    /// What the figures mean.
    pub note: String,
    /// The flux settings.
    pub flux: serde_json::Value,
    /// Run time (s).
    pub seconds: f64,
}

/// The hand's soft shadow compensated: each target point's light raised by the plate's
/// visibility past the hand (`compensation::plate_visibility`), within the headroom of one
/// global gain.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CompensatedShadow {
    /// Light kept in the shadow region from the visibility alone (open loop): with the hand
    /// and compensation over without the hand at the same gain (universal mask).
    #[serde(deserialize_with = "nan_if_null")]
    pub open_loop_retention: f64,
    /// The same after one closed-loop step (a camera seeing the target reports what each
    /// point kept of the light it was sent; the gain and the light are chosen again on it).
    #[serde(deserialize_with = "nan_if_null")]
    pub retention: f64,
    /// Mean change of the light outside the region, lit by normal projection (0.01: 1 % brighter).
    #[serde(deserialize_with = "nan_if_null")]
    pub rest_change: f64,
    /// The global gain after the closed-loop step: the level every point is turned down to
    /// so the shadow can be raised.
    pub gain: f64,
    /// Fraction of the lit elements that asked for more than white in the closed-loop step.
    pub clipped_fraction: f64,
    /// The visibility's mean over the shadow region (the light the plate still sends there).
    pub region_visibility: f64,
}

/// Light kept in the hand's shadow, per condition.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Retention {
    /// Normal projection.
    #[serde(deserialize_with = "nan_if_null")]
    pub normal: f64,
    /// The rig without a mask.
    #[serde(deserialize_with = "nan_if_null")]
    pub no_mask: f64,
    /// The rig with the universal mask.
    #[serde(deserialize_with = "nan_if_null")]
    pub mask: f64,
}

/// A capsule of the hand (mm).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CapsuleReport {
    /// One end of the axis.
    pub a: [f64; 3],
    /// The other end.
    pub b: [f64; 3],
    /// Radius.
    pub radius_mm: f64,
}

/// `hand.json`: a hand touching the target's centre.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HandReport {
    /// The rig's name.
    pub rig: String,
    /// The hand's pose, in words.
    pub pose: String,
    /// Area of the region the hand shadows under normal projection (mm^2).
    pub shadow_region_mm2: f64,
    /// Light kept in that region.
    pub shadow_retention: Retention,
    /// The soft shadow compensated (universal mask), where it was run.
    #[serde(default)]
    pub compensated: Option<CompensatedShadow>,
    /// The hand.
    pub capsules: Vec<CapsuleReport>,
    /// The flux settings.
    pub flux: serde_json::Value,
    /// Run time (s).
    pub seconds: f64,
}

/// One condition of Fig. 6.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Fig6Condition {
    /// `no_mask`, `mask200` or `mask50`.
    pub condition: String,
    /// Its image.
    pub image: String,
    /// Stray flux inside the central 50 mm.
    pub stray_inside_50mm: f64,
    /// Stray flux outside it.
    pub stray_outside_50mm: f64,
    /// Converging flux.
    pub converging_flux: f64,
}

/// `fig6.json`: a 10 mm dot, and the masks for this target and for a 50 mm square.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Fig6Report {
    /// The rig's name.
    pub rig: String,
    /// The dot (mm).
    pub dot_diameter_mm: f64,
    /// Holes covered by this target's lambda = 0 mask.
    pub mask200_covered_fraction: f64,
    /// Holes covered by the 50 mm square's.
    pub mask50_covered_fraction: f64,
    /// Each condition.
    pub conditions: Vec<Fig6Condition>,
    /// How the images are scaled.
    pub note: String,
}

/// One image of Fig. 8.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Fig8Image {
    /// The file.
    pub image: String,
    /// The threshold the mask was made with.
    pub lambda: f64,
    /// Its E (Eq. 6).
    pub energy: f64,
}

/// `fig8.json`: one content image at lambda = 1, lambda* and 0.1.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Fig8Report {
    /// The content image.
    pub content: String,
    /// The optimal threshold.
    pub lambda_star: f64,
    /// The images.
    pub images: Vec<Fig8Image>,
}

/// One natural image of Fig. 9.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Fig9Image {
    /// The image's file name.
    pub image: String,
    /// E with the universal mask.
    pub universal_energy: f64,
    /// E with the image's own optimal mask.
    pub optimal_energy: f64,
    /// The optimal mask's lambda.
    pub optimal_lambda: f64,
    /// The optimal mask's preview.
    pub optimal_mask: String,
}

/// The paper's Fig. 9 means.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Fig9Paper {
    /// Mean E with the universal mask.
    pub mean_universal_energy: f64,
    /// Mean E with each image's optimal mask.
    pub mean_optimal_energy: f64,
}

/// `fig9.json`: the universal mask against each natural image's optimal mask.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Fig9Report {
    /// The rig's name.
    pub rig: String,
    /// How the images' values were read.
    pub encoding: String,
    /// The universal mask's lambda.
    pub universal_lambda: f64,
    /// Its preview.
    pub universal_mask: String,
    /// Each image.
    pub images: Vec<Fig9Image>,
    /// The bar chart.
    pub chart: String,
    /// Mean E with the universal mask.
    pub mean_universal_energy: f64,
    /// Mean E with each image's optimal mask.
    pub mean_optimal_energy: f64,
    /// The paper's.
    pub paper: Fig9Paper,
}

/// `universal.json` (`shadowless universal`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UniversalReport {
    /// The rig's name.
    pub rig: String,
    /// How the images' values were read.
    pub encoding: String,
    /// The flux settings.
    pub flux: serde_json::Value,
    /// The universal mask's lambda.
    pub universal_lambda: f64,
    /// Its E on uniform gray.
    pub universal_energy_gray: f64,
    /// Each image (without previews).
    pub images: Vec<serde_json::Value>,
    /// Mean E with the universal mask.
    pub mean_universal_energy: f64,
    /// Mean E with each image's optimal mask.
    pub mean_optimal_energy: f64,
    /// Run time (s).
    pub seconds: f64,
}

/// One dot of Fig. 11a.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PsfDot {
    /// Its surface coordinates.
    pub u: f64,
    /// Its surface coordinates.
    pub v: f64,
    /// Where it is (mm).
    pub position_mm: [f64; 3],
    /// RMS blur (mm).
    pub rms_mm: f64,
    /// Mean landing offset (mm, plate plane).
    pub mean_offset_mm: [f64; 2],
    /// Blur along the major axis (mm, standard deviation).
    pub sigma_major_mm: f64,
    /// Blur along the minor axis.
    pub sigma_minor_mm: f64,
    /// The major axis's angle (deg, from +x).
    pub major_axis_deg: f64,
}

/// `psf.json`: the blur of a 5 x 5 dot pattern through the universal mask.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PsfReport {
    /// The rig's name.
    pub rig: String,
    /// Each dot.
    pub dots: Vec<PsfDot>,
    /// The least RMS blur (mm).
    pub rms_min_mm: f64,
    /// The most.
    pub rms_max_mm: f64,
    /// The explicit tracer's residual (mm, RMS).
    pub residual_rms_mm: f64,
    /// The kernels' cell (mm).
    pub kernel_cell_mm: f64,
    /// The montage of kernels.
    pub image: String,
    /// How to read it.
    pub note: String,
}

/// The interactive preview of `appearance`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PreviewReport {
    /// Its flux settings.
    pub flux: serde_json::Value,
    /// Its surface image's size (pixels a side).
    pub size: usize,
    /// Median frame time (ms) over 5.
    pub median_ms: f64,
    /// Relative RMS difference to the full image.
    #[serde(deserialize_with = "nan_if_null")]
    pub relative_rms_difference: f64,
    /// Its total flux over the full image's.
    #[serde(deserialize_with = "nan_if_null")]
    pub total_flux_ratio: f64,
}

/// `appearance.json`: a content image on the target.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AppearanceReport {
    /// The rig's name.
    pub rig: String,
    /// The content image.
    pub content: String,
    /// The surface image's size (pixels a side).
    pub size: usize,
    /// Time for the full image (s).
    pub seconds: f64,
    /// The flux settings.
    pub flux: serde_json::Value,
    /// The preview.
    pub preview: PreviewReport,
    /// The images written.
    pub images: Vec<String>,
}

/// A touched (or hovered-over) point: the ground truth of an IR frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TruthReport {
    /// The point on the target under the fingertip (mm).
    pub target_mm: [f64; 3],
    /// Its mirror on the proxy (mm).
    pub proxy_mm: [f64; 3],
    /// Its camera pixel, when the camera sees it.
    pub pixel: Option<[f64; 2]>,
    /// Whether the finger touches (rather than hovers).
    pub touching: bool,
}

/// One IR frame with a hand.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IrFrameReport {
    /// The frame's file.
    pub frame: String,
    /// Its edge image.
    pub sobel: String,
    /// `touch` or `hover`.
    pub pose: String,
    /// The fingers' points.
    pub truth: Vec<TruthReport>,
    /// The sharpest edge within 20 px of each seen point (DN a pixel).
    #[serde(deserialize_with = "nans_if_null")]
    pub edge_sharpness_dn_per_px: Vec<f64>,
    /// Time for the frame (s).
    pub seconds: f64,
    /// How deep the hand reaches into the target away from its contacts (mm).
    pub penetration_mm: f64,
}

/// The IR camera of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IrCameraReport {
    /// Pixels across.
    pub width: usize,
    /// Pixels down.
    pub height: usize,
    /// DN per unit radiance.
    pub exposure_dn_per_radiance: f64,
    /// Photo-electrons per DN.
    pub electrons_per_dn: f64,
    /// Read noise (DN).
    pub read_noise_dn: f64,
    /// Where it stands (mm).
    pub position_mm: [f64; 3],
    /// Whether the rig file gave it.
    pub from_rig_file: bool,
}

/// One touch of a segment study, and the hover of the same hand after it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SegmentTouchReport {
    /// Its index.
    pub touch: usize,
    /// Its frames (file names in the study's folder).
    pub frames: Vec<String>,
    /// Its ground truth.
    pub truth: Vec<TruthReport>,
    /// The hover's frames.
    pub hover_frames: Vec<String>,
    /// How near the hand comes to the target beyond `apart_mm` of the contact (mm).
    pub clearance_mm: f64,
    /// How near the hovering hand comes to it anywhere (mm).
    pub hover_clearance_mm: f64,
}

/// Touches spread over one segment (`ir --touch-segment`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SegmentStudyReport {
    /// The segment's name.
    pub segment: String,
    /// The folder of frames.
    pub frames: String,
    /// Each touch.
    pub touches: Vec<SegmentTouchReport>,
    /// Beyond this distance from a contact (mm), a report is another touch's.
    pub apart_mm: f64,
    /// Frames each touch and hover is held.
    pub hold_frames: usize,
    /// The hovers' height (mm).
    pub hover_mm: f64,
}

/// `ir.json`: the IR camera's frames of the proxy.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IrReport {
    /// The segment study, when asked for.
    pub segment_touch: Option<SegmentStudyReport>,
    /// The camera.
    pub camera: IrCameraReport,
    /// How many LEDs light the target.
    pub leds: usize,
    /// Surface reflectances.
    pub materials: serde_json::Value,
    /// The gather's settings.
    pub gather: serde_json::Value,
    /// The rig's name.
    pub rig: String,
    /// The frames with a hand.
    pub frames: Vec<IrFrameReport>,
    /// The background frame's file.
    pub background: String,
    /// Where the two-finger hand's arm comes from (plate plane).
    pub arm_from: [f64; 2],
    /// Per finger, the touch's sharpest edge over the hover's.
    #[serde(deserialize_with = "nans_if_null")]
    pub touch_over_hover_sharpness: Vec<f64>,
    /// Time for a frame without a hand (s).
    pub seconds_per_frame: f64,
    /// The seed.
    pub seed: u64,
}

/// The 1-bit print raster (`mask-600dpi.png`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MaskPngReport {
    /// Pixels across.
    pub width: usize,
    /// Pixels down.
    pub height: usize,
    /// Pixels per metre (pHYs).
    pub pixels_per_metre: u32,
    /// Black (covered) pixels.
    pub black_pixels: u64,
}

/// One sheet of the tiled PDF.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MaskSheetReport {
    /// Label printed on it, e.g. `B2`.
    pub label: String,
    /// The global raster's columns it prints.
    pub columns: [usize; 2],
    /// The global raster's rows it prints.
    pub rows: [usize; 2],
    /// The cell to cut out (plate mm): x range.
    pub cut_x_mm: [f64; 2],
    /// The cell to cut out (plate mm): y range.
    pub cut_y_mm: [f64; 2],
}

/// The tiled PDF (`mask-print.pdf`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MaskPdfReport {
    /// The sheet's size (mm).
    pub sheet_mm: [f64; 2],
    /// Sheets across and down.
    pub grid: [usize; 2],
    /// Each sheet.
    pub sheets: Vec<MaskSheetReport>,
}

/// The print files of a mask.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MaskPrintReport {
    /// The raster's resolution.
    pub dpi: f64,
    /// `mask-600dpi.png`.
    pub png: MaskPngReport,
    /// `mask-print.pdf`.
    pub pdf: MaskPdfReport,
    /// The cut-paper SVG's cell (mm).
    pub cut_cell_mm: f64,
    /// Its black cells.
    pub cut_black_cells: usize,
}

/// The rig and run a mask was computed for (`mask.json`'s `meta`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MaskMeta {
    /// The rig's name and origin.
    pub rig: serde_json::Value,
    /// The plate.
    pub plate: serde_json::Value,
    /// The plate's optics.
    pub optics: serde_json::Value,
    /// The flux settings.
    pub flux: serde_json::Value,
    /// Where the target sits.
    pub placement: serde_json::Value,
    /// The content (`uniform gray` for the universal mask, or the image's file).
    pub content: String,
    /// The ratio's normalisation.
    pub normalisation: serde_json::Value,
    /// Target surface elements.
    pub elements: usize,
    /// Time for the fluxes (s).
    pub flux_seconds: f64,
    /// Nodes evaluated exactly.
    pub nodes: usize,
    /// Elements that send light to the plate.
    pub active_elements: usize,
    /// Node x element pairs a second.
    pub node_element_pairs_per_second: f64,
    /// Hole x element pairs a second (what the interpolation stands for).
    pub hole_element_pairs_per_second: f64,
}

/// `mask.json` (`shadowless mask`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MaskReport {
    /// The threshold the mask was made with.
    pub lambda: f64,
    /// The search's optimum.
    pub lambda_star: f64,
    /// E of this mask (Eq. 6).
    pub energy: f64,
    /// E at lambda*.
    pub energy_at_lambda_star: Option<f64>,
    /// E of the exact optimum.
    #[serde(deserialize_with = "nan_if_null")]
    pub exact_optimum_energy: f64,
    /// Fraction of holes covered.
    pub covered_fraction: f64,
    /// Holes of the plate.
    pub holes: usize,
    /// Holes covered.
    pub covered_holes: usize,
    /// Stray flux without mask.
    pub stray_sum_before: f64,
    /// Stray flux through the open holes.
    pub stray_sum_after: f64,
    /// Converging flux without mask.
    pub converging_sum_before: f64,
    /// Converging flux through the open holes.
    pub converging_sum_after: f64,
    /// `(lambda, E(lambda))` of the search.
    pub curve: Vec<[f64; 2]>,
    /// The print files.
    pub print: MaskPrintReport,
    /// The rig and the run.
    pub meta: MaskMeta,
}

/// How close a predicted target image is to the content (see `CompensateReport`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quality {
    /// PSNR (dB, linear values, data range 1).
    #[serde(deserialize_with = "nan_if_null")]
    pub psnr_db: f64,
    /// Mean SSIM.
    #[serde(deserialize_with = "nan_if_null")]
    pub ssim: f64,
}

/// One content image compensated (`shadowless compensate`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompensatedImage {
    /// The content's name.
    pub content: String,
    /// The renderer's photometric image alone (falloff and throughput divided out).
    pub uncompensated: Quality,
    /// The spatially varying Wiener deconvolution baseline.
    pub wiener: Quality,
    /// The model-based compensation.
    pub compensated: Quality,
    /// Fraction of lit projector pixels the compensation clips.
    pub clipped_fraction: f64,
    /// The model's relative residual, photometric image and compensated.
    pub model_residual: [f64; 2],
    /// Median time of one warm-started frame (ms).
    pub ms_per_frame: f64,
    /// Frames solved before the one measured (warm starts), and iterations per frame.
    pub frames: usize,
    /// FISTA iterations per frame.
    pub iterations: usize,
    /// The closed loop, where it ran: a camera seeing the target corrects the model's error.
    #[serde(default)]
    pub closed_loop: Option<ClosedLoop>,
}

/// The closed loop's result on one content (`shadowless compensate --closed-loop-steps`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClosedLoop {
    /// PSNR and SSIM, judged as the others.
    pub quality: Quality,
    /// Camera observations, each followed by `frames` solved frames.
    pub steps: usize,
    /// Fraction of lit projector pixels clipped in the last frame.
    pub clipped_fraction: f64,
    /// At each observation, the model's relative error over the cells the camera saw
    /// (`|s o - A x| / |A x|`, the camera's scale `s` fitted).
    #[serde(default)]
    pub model_error: Vec<f64>,
}

/// `shadowless compensate`: the projector image that makes the target show the content, against
/// the photometric image and a Wiener baseline, judged by the forward simulation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompensateReport {
    /// The rig's name.
    pub rig: String,
    /// How the images are judged, in words.
    pub protocol: String,
    /// The global gain: the target level content white asks for, as a fraction of the median
    /// lit cell's response to white.
    pub gain: f64,
    /// The transport's grid: cells across and down, and lit cells.
    pub cells: [usize; 3],
    /// The blur kernels' rms radius over the tiles (mm): smallest, largest.
    pub psf_rms_mm: [f64; 2],
    /// Time to build the transport (s).
    pub transport_seconds: f64,
    /// Each content image.
    pub images: Vec<CompensatedImage>,
    /// Means over the images: PSNR (dB) and SSIM for uncompensated, Wiener and compensated.
    pub mean: [Quality; 3],
    /// The closed loop's mean, where it ran on every image.
    #[serde(default)]
    pub closed_loop_mean: Option<Quality>,
}
