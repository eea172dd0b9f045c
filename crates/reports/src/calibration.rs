//! What `shadowless calibrate` writes beside `calibration.yaml` (`report.json`).

use serde::{Deserialize, Serialize};

/// One board pose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationPose {
    /// Its capture folder (`capture_NN`).
    pub name: String,
    /// Whether the board was found in the white frame.
    pub board_found: bool,
    /// Corners found in the camera.
    pub camera_corners: usize,
    /// Corners carried into the projector (local homographies).
    pub projector_corners: usize,
    /// Share of the camera's pixels decoded.
    pub decoded_coverage: f64,
    /// Camera and projector RMS reprojection error of this pose in the stereo fit (px), when
    /// used.
    pub rms_px: Option<[f64; 2]>,
}

/// How the calibration compares with the simulated rig's truth (simulated rigs only).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationTruth {
    /// Distance of the recovered projector position from the true one (mm).
    pub pose_error_mm: f64,
    /// Angle between the recovered projector orientation and the true one (deg).
    pub pose_error_deg: f64,
    /// The proxy's true shift off its design place (mm).
    pub proxy_shift_mm: [f64; 3],
    /// Distance of the shift found from the true one (mm), when a plate anchor was captured.
    pub proxy_offset_error_mm: Option<f64>,
}

/// `report.json` of `shadowless calibrate`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationReport {
    /// The rig.
    pub rig: String,
    /// The camera's RMS reprojection error over its own calibration (px).
    pub camera_reprojection_rms_px: f64,
    /// The projector's RMS reprojection error after the stereo fit (px).
    pub projector_reprojection_rms_px: f64,
    /// The stereo fit's RMS (px).
    pub stereo_rms_px: f64,
    /// RMS point-to-plane distance of the triangulated proxy to its aligned mesh (mm).
    pub proxy_alignment_rms_mm: f64,
    /// Triangulated proxy points kept by the alignment.
    pub proxy_points: usize,
    /// Share of the camera's pixels decoded on the proxy.
    pub proxy_decoded_coverage: f64,
    /// Share of those the phase-shift fringes refined to sub-pixel coordinates.
    #[serde(default)]
    pub proxy_phase_refined: f64,
    /// How far the proxy stands off its design pose, measured against the plate anchor (mm, the
    /// proxy's centre), when the anchor was captured.
    pub proxy_offset_mm: Option<[f64; 3]>,
    /// The angle of that offset (deg).
    pub proxy_offset_deg: Option<f64>,
    /// The projector's position in the plate frame (mm).
    pub projector_position_mm: [f64; 3],
    /// Per board pose.
    pub poses: Vec<CalibrationPose>,
    /// Against the simulated rig's truth.
    pub truth: Option<CalibrationTruth>,
    /// Seconds taken, capture and solve.
    pub seconds: f64,
}

/// One lens of a calibration from captures, in OpenCV's form.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProcamLens {
    /// Image width and height (pixels).
    pub size: [usize; 2],
    /// `fx`, `fy` (pixels).
    pub focal_px: [f64; 2],
    /// `cx`, `cy` (pixels, OpenCV's convention: pixel `i`'s centre at `i`).
    pub principal_px: [f64; 2],
    /// `k1, k2, p1, p2, k3`.
    pub distortion: [f64; 5],
    /// Standard deviations of `fx, fy, cx, cy` from the device's own calibration (px; how well
    /// the poses determine them), when estimated.
    pub std_px: Option<[f64; 4]>,
}

/// One capture folder of `shadowless calibrate procam`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProcamPose {
    /// The folder's name (`capture_3`).
    pub name: String,
    /// Whether the board was found in the white frame.
    pub board_found: bool,
    /// Corners found in the camera.
    pub camera_corners: usize,
    /// Corners carried into the projector, hence used in the fit.
    pub projector_corners: usize,
    /// Share of the camera's pixels decoded.
    pub decoded_coverage: f64,
    /// The camera's RMS reprojection error of this pose in the stereo fit (px), when used.
    pub camera_rms_px: Option<f64>,
    /// The projector's, likewise.
    pub projector_rms_px: Option<f64>,
    /// Why the pose was left out, when it was.
    pub skipped: Option<String>,
    /// The pose's picture, relative to the report.
    pub picture: String,
}

/// `report.json` of `shadowless calibrate procam`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProcamReport {
    /// The captures folder.
    pub captures: String,
    /// The board: inner corners across and down, square side (its length unit is the
    /// translation's).
    pub board: ([usize; 2], f64),
    /// The Gray code's cell size (projector pixels).
    pub gray_step: usize,
    /// The black and white thresholds of decoding.
    pub thresholds: [u8; 2],
    /// `radial` or `full`.
    pub lens_model: String,
    /// The file the camera's intrinsics were held at, when they were.
    pub camera_fixed_from: Option<String>,
    /// The stereo fit's RMS reprojection error (px, both images).
    pub stereo_rms_px: f64,
    /// The camera's RMS reprojection error (px).
    pub camera_reprojection_rms_px: f64,
    /// The projector's RMS reprojection error (px).
    pub projector_reprojection_rms_px: f64,
    /// The camera.
    pub camera: ProcamLens,
    /// The projector.
    pub projector: ProcamLens,
    /// Camera-to-projector rotation, row-major.
    pub rotation: [[f64; 3]; 3],
    /// Camera-to-projector translation (the board's length unit).
    pub translation: [f64; 3],
    /// Every capture folder, used or not.
    pub poses: Vec<ProcamPose>,
    /// Seconds reading and decoding, and solving.
    pub seconds: [f64; 2],
}
