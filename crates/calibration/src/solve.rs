//! Intrinsics of the camera and the projector (the projector calibrated as an inverse camera
//! from its corners), then their stereo pose, all by OpenCV's calib3d. Everything here is in
//! OpenCV's conventions: pixel `i`'s centre at `i`; `rotation`, `translation` take camera
//! coordinates to projector coordinates (`x_p = R x_c + t`), in the board's length unit (mm).
//! The lens model is radial (`k1`, `k2`; `k3` and the tangential terms held at zero) by default,
//! or OpenCV's full five coefficients ([`LensModel`]).

use opencv::core::{Mat, Point2f, Point3f, Size, TermCriteria, Vector};
use opencv::prelude::*;

use crate::error::cv;
use crate::{CalibrationError, Result};

/// A lens's intrinsics in OpenCV's form.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Intrinsics {
    /// Image width and height (pixels).
    pub size: [usize; 2],
    /// The camera matrix, row-major.
    pub matrix: [[f64; 3]; 3],
    /// `k1, k2, p1, p2, k3`.
    pub distortion: [f64; 5],
}

/// The corners of one board pose.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseCorners {
    /// A name for reports (the capture folder).
    pub name: String,
    /// Every inner corner the camera found, with its board point (mm).
    pub camera: Vec<([f64; 3], [f64; 2])>,
    /// Those also carried into the projector: board point, camera and projector coordinates.
    pub both: Vec<([f64; 3], [f64; 2], [f64; 2])>,
}

/// A calibrated projector-camera pair.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Stereo {
    /// The camera, as refined with the projector.
    pub camera: Intrinsics,
    /// The camera from its own calibration (every board view it saw, the plate anchor's
    /// included), before the stereo refinement: what views the camera alone saw are measured
    /// with ([`crate::camera_from_anchor`]).
    pub camera_alone: Intrinsics,
    /// The projector.
    pub projector: Intrinsics,
    /// Camera-to-projector rotation, row-major.
    pub rotation: [[f64; 3]; 3],
    /// Camera-to-projector translation (mm).
    pub translation: [f64; 3],
    /// The stereo calibration's RMS reprojection error (px, both images).
    pub rms: f64,
    /// The camera's RMS reprojection error over its own calibration (px).
    pub camera_rms: f64,
    /// The projector's RMS reprojection error after the stereo refinement (px).
    pub projector_rms: f64,
    /// Per pose: the camera's and the projector's RMS reprojection error (px).
    pub per_pose_rms: Vec<[f64; 2]>,
    /// Standard deviations of the camera's `fx, fy, cx, cy` (px) from its own calibration (how
    /// well the poses determine them; NaN when the camera was held fixed).
    #[serde(default = "nan4")]
    pub camera_std: [f64; 4],
    /// The same for the projector.
    #[serde(default = "nan4")]
    pub projector_std: [f64; 4],
}

fn nan4() -> [f64; 4] {
    [f64::NAN; 4]
}

/// Which distortion coefficients the calibration fits.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LensModel {
    /// `k1`, `k2` only: `k3` and the tangential terms trade off against the principal point
    /// with a few board poses (and are negligible in projector and machine-vision lenses), so
    /// they are held at zero. The default.
    #[default]
    Radial,
    /// OpenCV's default model, `k1, k2, p1, p2, k3` (what the common capture tools fit): for
    /// lenses with strong distortion, and to compare with calibrations made that way.
    Full,
}

impl LensModel {
    fn flags(self) -> i32 {
        match self {
            LensModel::Radial => opencv::calib3d::CALIB_FIX_K3 | opencv::calib3d::CALIB_ZERO_TANGENT_DIST,
            LensModel::Full => 0,
        }
    }
}

impl std::str::FromStr for LensModel {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "radial" => Ok(LensModel::Radial),
            "full" => Ok(LensModel::Full),
            _ => Err(format!("`{s}`: `radial` (k1, k2) or `full` (k1, k2, p1, p2, k3)")),
        }
    }
}

impl std::fmt::Display for LensModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            LensModel::Radial => "radial",
            LensModel::Full => "full",
        })
    }
}

/// The fewest board poses calibration accepts (OpenCV needs three for a stable projector).
pub const MIN_POSES: usize = 3;

fn obj(v: &[[f64; 3]]) -> Vector<Point3f> {
    v.iter().map(|p| Point3f::new(p[0] as f32, p[1] as f32, p[2] as f32)).collect()
}
fn img(v: &[[f64; 2]]) -> Vector<Point2f> {
    v.iter().map(|p| Point2f::new(p[0] as f32, p[1] as f32)).collect()
}
fn to_mat3(m: &[[f64; 3]; 3]) -> Result<Mat> {
    Mat::from_slice_2d(m).map_err(cv("matrix"))
}
fn from_mat3(m: &Mat) -> Result<[[f64; 3]; 3]> {
    let mut out = [[0.0; 3]; 3];
    for (r, row) in out.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            *v = *m.at_2d::<f64>(r as i32, c as i32).map_err(cv("matrix"))?;
        }
    }
    Ok(out)
}
fn from_vec<const N: usize>(m: &Mat) -> Result<[f64; N]> {
    let mut out = [0.0; N];
    let flat = m.reshape(1, 1).map_err(cv("vector"))?;
    for (i, v) in out.iter_mut().enumerate() {
        if (i as i32) < flat.cols() {
            *v = *flat.at_2d::<f64>(0, i as i32).map_err(cv("vector"))?;
        }
    }
    Ok(out)
}
fn dist_mat(d: &[f64; 5]) -> Mat {
    Mat::from_slice(d).map(|m| m.try_clone().unwrap_or_default()).unwrap_or_default()
}

/// Calibrate the camera (unless `fixed_camera` gives its intrinsics), the projector of
/// `projector_size`, and their stereo pose from the corners of several poses. `camera_only`
/// adds board views that only the camera saw (the plate anchor): they help the camera's
/// intrinsics where those views lie in its image. With `fixed_camera`, the projector's
/// intrinsics come from its own calibration and the stereo fit refines the pose alone.
pub fn calibrate(
    poses: &[PoseCorners],
    camera_only: &[Vec<([f64; 3], [f64; 2])>],
    camera_size: [usize; 2],
    projector_size: [usize; 2],
    fixed_camera: Option<&Intrinsics>,
    lens: LensModel,
) -> Result<Stereo> {
    let usable: Vec<&PoseCorners> = poses.iter().filter(|p| p.both.len() >= 6).collect();
    if usable.len() < MIN_POSES {
        return Err(CalibrationError::TooFewPoses {
            found: usable.len(),
            needed: MIN_POSES,
            fix: format!(
                "capture {} more pose(s) with the whole board in view of both the camera and the projector, tilted differently each time (15 to 40 deg)",
                MIN_POSES - usable.len()
            ),
        });
    }
    let criteria = TermCriteria::new(opencv::core::TermCriteria_COUNT + opencv::core::TermCriteria_EPS, 100, 1e-9)
        .map_err(cv("criteria"))?;
    let flags = lens.flags();
    let csize = Size::new(camera_size[0] as i32, camera_size[1] as i32);
    let psize = Size::new(projector_size[0] as i32, projector_size[1] as i32);

    // The camera, from every corner it found.
    let (mut cam_k, mut cam_d, camera_rms, camera_std): (Mat, Mat, f64, [f64; 4]) = match fixed_camera {
        Some(i) => (to_mat3(&i.matrix)?, dist_mat(&i.distortion), f64::NAN, nan4()),
        None => {
            let views: Vec<&Vec<([f64; 3], [f64; 2])>> =
                usable.iter().map(|p| &p.camera).chain(camera_only.iter().filter(|v| v.len() >= 6)).collect();
            let o: Vector<Vector<Point3f>> =
                views.iter().map(|v| obj(&v.iter().map(|c| c.0).collect::<Vec<_>>())).collect();
            let i: Vector<Vector<Point2f>> =
                views.iter().map(|v| img(&v.iter().map(|c| c.1).collect::<Vec<_>>())).collect();
            let (mut k, mut d) = (Mat::default(), Mat::default());
            let (mut r, mut t) = (Vector::<Mat>::new(), Vector::<Mat>::new());
            let (mut si, mut se, mut pv) = (Mat::default(), Mat::default(), Mat::default());
            let rms = opencv::calib3d::calibrate_camera_extended(
                &o, &i, csize, &mut k, &mut d, &mut r, &mut t, &mut si, &mut se, &mut pv, flags, criteria,
            )
            .map_err(cv("calibrateCamera (camera)"))?;
            let std = from_vec::<4>(&si)?;
            (k, d, rms, std)
        }
    };
    let camera_alone = Intrinsics { size: camera_size, matrix: from_mat3(&cam_k)?, distortion: from_vec(&cam_d)? };
    // The projector as an inverse camera.
    let o: Vector<Vector<Point3f>> =
        usable.iter().map(|p| obj(&p.both.iter().map(|c| c.0).collect::<Vec<_>>())).collect();
    let ic: Vector<Vector<Point2f>> =
        usable.iter().map(|p| img(&p.both.iter().map(|c| c.1).collect::<Vec<_>>())).collect();
    let ip: Vector<Vector<Point2f>> =
        usable.iter().map(|p| img(&p.both.iter().map(|c| c.2).collect::<Vec<_>>())).collect();
    let (mut proj_k, mut proj_d) = (Mat::default(), Mat::default());
    let (mut r, mut t) = (Vector::<Mat>::new(), Vector::<Mat>::new());
    let (mut si, mut se, mut pv) = (Mat::default(), Mat::default(), Mat::default());
    opencv::calib3d::calibrate_camera_extended(
        &o,
        &ip,
        psize,
        &mut proj_k,
        &mut proj_d,
        &mut r,
        &mut t,
        &mut si,
        &mut se,
        &mut pv,
        flags,
        criteria,
    )
    .map_err(cv("calibrateCamera (projector)"))?;
    let projector_std = from_vec::<4>(&si)?;
    // Both together.
    let (mut rot, mut tr, mut e, mut f, mut per_view) =
        (Mat::default(), Mat::default(), Mat::default(), Mat::default(), Mat::default());
    let mut sflags = opencv::calib3d::CALIB_USE_INTRINSIC_GUESS | flags;
    if fixed_camera.is_some() {
        sflags |= opencv::calib3d::CALIB_FIX_INTRINSIC;
    }
    let rms = opencv::calib3d::stereo_calibrate_extended(
        &o,
        &ic,
        &ip,
        &mut cam_k,
        &mut cam_d,
        &mut proj_k,
        &mut proj_d,
        csize,
        &mut rot,
        &mut tr,
        &mut e,
        &mut f,
        &mut per_view,
        sflags,
        criteria,
    )
    .map_err(cv("stereoCalibrate"))?;
    let mut per_pose_rms = Vec::new();
    let (mut sum, mut count) = (0.0, 0usize);
    for (k, p) in usable.iter().enumerate() {
        let c = *per_view.at_2d::<f64>(k as i32, 0).map_err(cv("per-view errors"))?;
        let q = *per_view.at_2d::<f64>(k as i32, 1).map_err(cv("per-view errors"))?;
        per_pose_rms.push([c, q]);
        sum += q * q * p.both.len() as f64;
        count += p.both.len();
    }
    let camera_rms = if camera_rms.is_nan() {
        let s: f64 = usable.iter().zip(&per_pose_rms).map(|(p, e)| e[0] * e[0] * p.both.len() as f64).sum();
        (s / count.max(1) as f64).sqrt()
    } else {
        camera_rms
    };
    Ok(Stereo {
        camera: Intrinsics { size: camera_size, matrix: from_mat3(&cam_k)?, distortion: from_vec(&cam_d)? },
        camera_alone,
        projector: Intrinsics { size: projector_size, matrix: from_mat3(&proj_k)?, distortion: from_vec(&proj_d)? },
        rotation: from_mat3(&rot)?,
        translation: from_vec(&tr)?,
        rms,
        camera_rms,
        projector_rms: (sum / count.max(1) as f64).sqrt(),
        per_pose_rms,
        camera_std,
        projector_std,
    })
}
