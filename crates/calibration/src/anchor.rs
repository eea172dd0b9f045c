//! The plate anchor: a board laid flat on the plate's proxy-side face at a known spot, seen by
//! the calibrated camera. Its pose (solvePnP) puts the camera in the plate frame without taking
//! the proxy as the reference, so that a proxy mounted off its design pose shows up as the
//! difference between the two ([`proxy_offset`]) instead of being absorbed into the projector's
//! pose.

use geometry::BoardPose;
use glam::{DMat3, DVec3};
use opencv::core::{Mat, Point2f, Point3f, Vector};
use opencv::prelude::*;

use crate::error::cv;
use crate::{CalibrationError, Intrinsics, Result};

/// The camera's pose in the plate frame (camera-to-plate rotation, position in mm) from the
/// board corners it found (`corners`: board point, camera pixel) while the board lay at
/// `anchor`. For [`proxy_offset`] give `camera` as the stereo fit's camera
/// ([`crate::Stereo::camera`]), the lens the proxy's cloud is triangulated with: an error in
/// that lens then moves the plate and the proxy alike and cancels in the offset (on the
/// simulated bunny the moved proxy is found 0.06 to 0.24 mm off this way, 0.20 to 0.86 mm with
/// the camera's own calibration; `docs/calibration.md`).
pub fn camera_from_anchor(
    camera: &Intrinsics,
    corners: &[([f64; 3], [f64; 2])],
    anchor: &BoardPose,
) -> Result<(DMat3, DVec3)> {
    if corners.len() < 6 {
        return Err(CalibrationError::Capture {
            pose: "plate anchor".into(),
            reason: format!("{} board corners found", corners.len()),
            fix: "lay the board flat on the plate at the anchor spot, wholly in the camera's view, and light the room"
                .into(),
        });
    }
    let o: Vector<Point3f> =
        corners.iter().map(|c| Point3f::new(c.0[0] as f32, c.0[1] as f32, c.0[2] as f32)).collect();
    let i: Vector<Point2f> = corners.iter().map(|c| Point2f::new(c.1[0] as f32, c.1[1] as f32)).collect();
    let k = Mat::from_slice_2d(&camera.matrix).map_err(cv("matrix"))?;
    let d = Mat::from_slice(&camera.distortion).map_err(cv("matrix"))?.try_clone().map_err(cv("matrix"))?;
    let (mut rvec, mut tvec) = (Mat::default(), Mat::default());
    opencv::calib3d::solve_pnp(&o, &i, &k, &d, &mut rvec, &mut tvec, false, opencv::calib3d::SOLVEPNP_ITERATIVE)
        .map_err(cv("solvePnP"))?;
    let mut r = Mat::default();
    opencv::calib3d::rodrigues(&rvec, &mut r, &mut opencv::core::no_array()).map_err(cv("Rodrigues"))?;
    let at = |m: &Mat, a: i32, b: i32| -> Result<f64> { m.at_2d::<f64>(a, b).copied().map_err(cv("pose")) };
    let mut rows = [[0.0; 3]; 3];
    for (a, row) in rows.iter_mut().enumerate() {
        for (b, v) in row.iter_mut().enumerate() {
            *v = at(&r, a as i32, b as i32)?;
        }
    }
    // x_cam = R_bc x_board + t_bc; x_plate = R_a x_board + o_a.
    let r_bc = DMat3::from_cols_array_2d(&rows).transpose();
    let t_bc = DVec3::new(at(&tvec, 0, 0)?, at(&tvec, 1, 0)?, at(&tvec, 2, 0)?);
    // x_board = R_bc^T (x_cam - t_bc)  =>  x_plate = R_a R_bc^T x_cam + (o_a - R_a R_bc^T t_bc).
    let rot = anchor.rotation * r_bc.transpose();
    Ok((rot, anchor.origin - rot * t_bc))
}

/// Where the proxy really stands against its design pose: the rigid motion that takes the
/// design proxy onto the measured one, from the camera pose the anchor gives and the one the
/// proxy alignment gives (which takes the proxy as designed). Returns the motion's rotation,
/// its translation of the proxy's design centre `centre` (mm), and its angle (radians).
pub fn proxy_offset(anchor: (DMat3, DVec3), aligned: (DMat3, DVec3), centre: DVec3) -> (DMat3, DVec3, f64) {
    // Camera frame -> plate: A x = Ra x + pa (true), B x = Rb x + pb (proxy as designed). The
    // measured proxy is A B^-1 applied to the design proxy.
    let (ra, pa) = anchor;
    let (rb, pb) = aligned;
    let r = ra * rb.transpose();
    let t = pa - r * pb;
    let moved = r * centre + t - centre;
    let angle = ((r.x_axis.x + r.y_axis.y + r.z_axis.z - 1.0) * 0.5).clamp(-1.0, 1.0).acos();
    (r, moved, angle)
}
