//! The board's inner corners in a camera image (OpenCV's sector-based detector, refined to
//! sub-pixel),
//! and each corner carried into the projector's image with a local homography over the decoded
//! pixels around it (Moreno and Taubin, 2012): the board is flat, so over a small window the
//! camera-to-projector map is a homography, and fitting one to a few hundred decoded pixels
//! turns whole-pixel Gray codes into a sub-pixel projector corner.

use opencv::core::{Mat, Point2f, Size, Vector};
use opencv::prelude::*;

use crate::error::cv;
use crate::{Decoded, Result};

/// Find the `cols x rows` inner corners of a checkerboard in an 8-bit image (`width x height`,
/// row-major). `None` when the board is not (wholly) in view. Corners are in OpenCV's pixel
/// convention (pixel `i`'s centre at `i`), row by row as [`geometry::Board::corners`].
pub fn find_board(
    image: &[u8],
    width: usize,
    height: usize,
    cols: usize,
    rows: usize,
) -> Result<Option<Vec<[f64; 2]>>> {
    let mat = Mat::new_rows_cols_with_data(height as i32, width as i32, image).map_err(cv("wrap image"))?;
    let mut corners: Vector<Point2f> = Vector::new();
    let size = Size::new(cols as i32, rows as i32);
    let norm = opencv::calib3d::CALIB_CB_NORMALIZE_IMAGE;
    let criteria =
        opencv::core::TermCriteria::new(opencv::core::TermCriteria_EPS + opencv::core::TermCriteria_COUNT, 40, 1e-3)
            .map_err(cv("criteria"))?;
    // The sector detector at half scale (a quarter of the work: 0.1 s rather than 1.2 s on a
    // 1280 x 1024 frame), its corners refined at full scale by `cornerSubPix` (on real captures
    // as accurate as the detector's own upsampling, docs/calibration.md). Where the half-scale
    // pass misses (a board of small squares), the exhaustive, upsampled search at full scale,
    // then the classic detector.
    let mut found = false;
    if width >= 640 && height >= 480 {
        let mut small = Mat::default();
        opencv::imgproc::resize(&mat, &mut small, Size::new(0, 0), 0.5, 0.5, opencv::imgproc::INTER_AREA)
            .map_err(cv("resize"))?;
        found = opencv::calib3d::find_chessboard_corners_sb(&small, size, &mut corners, norm)
            .map_err(cv("findChessboardCornersSB"))?
            || opencv::calib3d::find_chessboard_corners_sb(
                &small,
                size,
                &mut corners,
                norm | opencv::calib3d::CALIB_CB_EXHAUSTIVE,
            )
            .map_err(cv("findChessboardCornersSB"))?;
        if found {
            // Half-scale pixel i covers full-scale pixels 2i and 2i + 1: its centre is 2i + 0.5.
            corners = corners.iter().map(|p| Point2f::new(2.0 * p.x + 0.5, 2.0 * p.y + 0.5)).collect();
            let (mut x0, mut y0, mut x1, mut y1) = (f32::MAX, f32::MAX, f32::MIN, f32::MIN);
            for p in corners.iter() {
                (x0, y0, x1, y1) = (x0.min(p.x), y0.min(p.y), x1.max(p.x), y1.max(p.y));
            }
            // A window of 0.3 squares each side: well inside the squares that meet at a corner.
            let square = (x1 - x0).hypot(y1 - y0) / ((cols - 1) as f32).hypot((rows - 1) as f32);
            let win = ((square * 0.3) as i32).clamp(2, 11);
            opencv::imgproc::corner_sub_pix(&mat, &mut corners, Size::new(win, win), Size::new(-1, -1), criteria)
                .map_err(cv("cornerSubPix"))?;
        }
    }
    if !found {
        found = opencv::calib3d::find_chessboard_corners_sb(
            &mat,
            size,
            &mut corners,
            norm | opencv::calib3d::CALIB_CB_EXHAUSTIVE | opencv::calib3d::CALIB_CB_ACCURACY,
        )
        .map_err(cv("findChessboardCornersSB"))?;
    }
    if !found {
        // The classic detector, refined to sub-pixel, for boards the sector detector misses.
        found = opencv::calib3d::find_chessboard_corners(
            &mat,
            size,
            &mut corners,
            opencv::calib3d::CALIB_CB_ADAPTIVE_THRESH | norm,
        )
        .map_err(cv("findChessboardCorners"))?;
        if found {
            opencv::imgproc::corner_sub_pix(&mat, &mut corners, Size::new(11, 11), Size::new(-1, -1), criteria)
                .map_err(cv("cornerSubPix"))?;
        }
    }
    Ok(found.then(|| corners.iter().map(|p| [p.x as f64, p.y as f64]).collect()))
}

/// One corner carried into the projector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProjectorCorner {
    /// Its index in the board's corner list.
    pub index: usize,
    /// Camera coordinates (OpenCV's convention).
    pub camera: [f64; 2],
    /// Projector coordinates (OpenCV's convention).
    pub projector: [f64; 2],
    /// Decoded pixels the homography was fitted to.
    pub support: usize,
}

/// The projector coordinates of each camera corner, from a homography fitted (RANSAC, 1.5 px,
/// then least squares on the inliers) to the decoded pixels within `half` pixels of it. Corners
/// with fewer than `half^2` decoded pixels around them are left out (the threshold of the
/// common capture tools), as are those whose window leaves the image.
pub fn corners_in_projector(decoded: &Decoded, corners: &[[f64; 2]], half: usize) -> Result<Vec<ProjectorCorner>> {
    let mut out = Vec::new();
    let h = half as i64;
    for (index, c) in corners.iter().enumerate() {
        let (cx, cy) = (c[0].round() as i64, c[1].round() as i64);
        let mut src: Vector<Point2f> = Vector::new();
        let mut dst: Vector<Point2f> = Vector::new();
        for y in cy - h..=cy + h {
            for x in cx - h..=cx + h {
                if x < 0 || y < 0 || x >= decoded.width as i64 || y >= decoded.height as i64 {
                    continue;
                }
                if let Some(p) = decoded.at(x as usize, y as usize) {
                    src.push(Point2f::new(x as f32, y as f32));
                    dst.push(Point2f::new(p[0], p[1]));
                }
            }
        }
        if src.len() < (half * half).max(8) {
            continue;
        }
        let mut mask = Mat::default();
        let hmat = opencv::calib3d::find_homography(&src, &dst, &mut mask, opencv::calib3d::RANSAC, 1.5)
            .map_err(cv("findHomography"))?;
        if hmat.empty() {
            continue;
        }
        let m = |r: i32, k: i32| -> Result<f64> { hmat.at_2d::<f64>(r, k).copied().map_err(cv("homography")) };
        let w = m(2, 0)? * c[0] + m(2, 1)? * c[1] + m(2, 2)?;
        let px = (m(0, 0)? * c[0] + m(0, 1)? * c[1] + m(0, 2)?) / w;
        let py = (m(1, 0)? * c[0] + m(1, 1)? * c[1] + m(1, 2)?) / w;
        if px.is_finite() && py.is_finite() {
            out.push(ProjectorCorner { index, camera: *c, projector: [px, py], support: src.len() });
        }
    }
    Ok(out)
}
