//! Projector-camera calibration of a shadowless rig, the step a user takes first on a new rig:
//! camera intrinsics from a checkerboard, structured light (Gray code) decoded per camera pixel,
//! the board's corners carried into the projector by local homographies (Moreno and Taubin),
//! projector intrinsics and the stereo pose (OpenCV calib3d), and the proxy's pose (triangulate
//! the proxy, align its mesh by point-to-plane ICP), which puts the projector in the plate
//! frame. Results are written as OpenCV FileStorage ([`Calibration::save`]).
//!
//! Invariants: this is a leaf crate, the one home of OpenCV's calib3d in shadowless. It knows
//! nothing of devices or of the simulation: it takes frames (8-bit, row-major) and meshes and
//! returns numbers, so captures from any tool calibrate here. Lengths in mm; OpenCV's pixel
//! convention (pixel `i`'s centre at `i`) inside, shadowless's (`i + 0.5`) in the lenses it
//! returns ([`lens_of`]).
//!
//! ```
//! use calibration::{GrayCode, Thresholds};
//! // The patterns a 64 x 32 projector shows, and a camera that sees it pixel for pixel.
//! let g = GrayCode::new(64, 32, 1).unwrap();
//! let frames: Vec<Vec<u8>> = (0..g.frame_count()).map(|k| g.frame(k)).collect();
//! let refs: Vec<&[u8]> = frames.iter().map(|f| f.as_slice()).collect();
//! let decoded = g.decode(&refs, 64, 32, Thresholds::default()).unwrap();
//! assert_eq!(decoded.at(17, 9), Some([17.0, 9.0]));
//! ```

mod anchor;
mod captures;
mod corners;
mod error;
mod graycode;
mod phase;
mod proxy;
mod solve;
mod storage;

pub use anchor::{camera_from_anchor, proxy_offset};
pub use captures::{
    CaptureFolder, CapturedPose, MIN_CORNERS, ProcamCalibration, ProcamSettings, calibrate_captures, check_count,
    find_captures, load_pose, pose_picture, read_intrinsics,
};
pub use corners::{ProjectorCorner, corners_in_projector, find_board};
pub use error::{CalibrationError, Result};
pub use geometry::{Board, BoardPose, Distortion};
pub use graycode::{Decoded, GrayCode, Thresholds};
pub use phase::PhaseShift;
pub use proxy::{Alignment, CloudPoint, align, lit_border, triangulate};
pub use solve::{Intrinsics, LensModel, MIN_POSES, PoseCorners, Stereo, calibrate};
pub use storage::{Calibration, lens_of};

/// The frames of one board pose (or of the proxy): the whole Gray code sequence.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseFrames {
    /// A name for reports (the capture folder).
    pub name: String,
    /// Camera width.
    pub width: usize,
    /// Camera height.
    pub height: usize,
    /// The frames, in the sequence's order.
    pub frames: Vec<Vec<u8>>,
}

/// What one board pose gave.
#[derive(Debug, Clone)]
pub struct PoseResult {
    /// The corners (empty when the board was not found).
    pub corners: PoseCorners,
    /// Whether the board was found in the white frame.
    pub board_found: bool,
    /// Share of camera pixels decoded.
    pub coverage: f64,
    /// The corners in the projector, with their support.
    pub projector_corners: Vec<ProjectorCorner>,
    /// The Gray code, decoded per camera pixel.
    pub decoded: Decoded,
}

/// Decode one board pose: the board's corners in the white frame, the Gray code, and the
/// corners carried into the projector over windows of `2 half + 1` pixels (default: the
/// camera's width / 90, as the common tools do with /180 and a smaller board).
pub fn process_pose(
    pose: &PoseFrames,
    board: &Board,
    gray: &GrayCode,
    t: Thresholds,
    half: Option<usize>,
) -> Result<PoseResult> {
    let refs: Vec<&[u8]> = pose.frames.iter().map(|f| f.as_slice()).collect();
    let decoded = gray.decode(&refs, pose.width, pose.height, t).map_err(|e| match e {
        CalibrationError::Capture { reason, fix, .. } => {
            CalibrationError::Capture { pose: pose.name.clone(), reason, fix }
        }
        e => e,
    })?;
    let white = &pose.frames[pose.frames.len() - 2];
    let found = find_board(white, pose.width, pose.height, board.cols, board.rows)?;
    let objects = board.corners();
    let mut corners = PoseCorners { name: pose.name.clone(), camera: Vec::new(), both: Vec::new() };
    let mut projector_corners = Vec::new();
    if let Some(c) = &found {
        corners.camera = objects.iter().zip(c).map(|(o, p)| (o.to_array(), *p)).collect();
        let half = half.unwrap_or((pose.width as f64 / 90.0).ceil() as usize).max(3);
        projector_corners = corners_in_projector(&decoded, c, half)?;
        corners.both = projector_corners.iter().map(|p| (objects[p.index].to_array(), p.camera, p.projector)).collect();
    }
    Ok(PoseResult { corners, board_found: found.is_some(), coverage: decoded.coverage(), projector_corners, decoded })
}
