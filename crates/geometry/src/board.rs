//! The calibration board: a printed checkerboard, as OpenCV's `findChessboardCorners` sees it.
//! The camera calibration finds its inner corners in images; the simulated rig renders it.

use glam::{DMat3, DVec2, DVec3};

use crate::{GeometryError, Mesh, Pinhole, Plate, RayCaster, Result};

/// A checkerboard with `cols x rows` *inner* corners (OpenCV's pattern size), squares of
/// `square_mm`, and a white margin of `margin_mm` around the squares. Its frame has the first
/// inner corner at the origin, `x` along a row of corners, `y` down the columns, the board in
/// `z = 0`: the object points OpenCV's calibration expects, in the same order
/// ([`Board::corners`]).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Board {
    /// Inner corners along a row.
    pub cols: usize,
    /// Inner corners down a column.
    pub rows: usize,
    /// Side of a square (mm).
    pub square_mm: f64,
    /// White margin around the outer squares (mm).
    pub margin_mm: f64,
}

/// The reflectance of the board's black squares (matte print).
pub const BOARD_BLACK: f64 = 0.06;
/// The reflectance of its white squares and margin.
pub const BOARD_WHITE: f64 = 0.85;

impl Default for Board {
    /// A 9 x 6 board of 20 mm squares with a square-wide white margin (240 x 180 mm: A4).
    fn default() -> Self {
        Board { cols: 9, rows: 6, square_mm: 20.0, margin_mm: 20.0 }
    }
}

impl Board {
    /// Check the values, for a board whose orientation must be known (the plate anchor, which
    /// measures where the camera stands): one corner count odd and one even.
    pub fn validate(&self) -> Result<()> {
        self.validate_for_stereo()?;
        if self.cols % 2 == self.rows % 2 {
            return Err(GeometryError::InvalidValue {
                field: "board.corners".into(),
                value: format!("{}x{}", self.cols, self.rows),
                fix: "one count odd and one even (e.g. 9x6), so the board's orientation is unambiguous".into(),
            });
        }
        Ok(())
    }

    /// Check the values for a stereo calibration alone, where a board that looks the same
    /// turned half round (both counts odd or both even) is fine: the camera and the projector
    /// see its corners in the same order.
    pub fn validate_for_stereo(&self) -> Result<()> {
        let bad = |field: &str, value: String, fix: &str| {
            Err(GeometryError::InvalidValue { field: format!("board.{field}"), value, fix: fix.into() })
        };
        if self.cols < 3 || self.rows < 3 || self.cols > 100 || self.rows > 100 {
            return bad(
                "corners",
                format!("{}x{}", self.cols, self.rows),
                "count the inner corners (where four squares meet): 3 to 100 each way, e.g. 9x6",
            );
        }
        if !(self.square_mm.is_finite() && self.square_mm > 0.5 && self.square_mm < 1000.0) {
            return bad("square_mm", self.square_mm.to_string(), "the side of one square in mm (0.5 to 1000)");
        }
        if !(self.margin_mm.is_finite() && self.margin_mm >= 0.0) {
            return bad("margin_mm", self.margin_mm.to_string(), "a non-negative width in mm");
        }
        Ok(())
    }

    /// The inner corners in the board frame (mm, `z = 0`), row by row.
    pub fn corners(&self) -> Vec<DVec3> {
        (0..self.rows)
            .flat_map(|j| (0..self.cols).map(move |i| (i, j)))
            .map(|(i, j)| DVec3::new(i as f64 * self.square_mm, j as f64 * self.square_mm, 0.0))
            .collect()
    }

    /// The board's printed extent in its frame: (min, max) corners of the paper (mm).
    pub fn extent(&self) -> (DVec2, DVec2) {
        let s = self.square_mm;
        let m = self.margin_mm;
        (DVec2::splat(-s - m), DVec2::new(self.cols as f64 * s + m, self.rows as f64 * s + m))
    }

    /// The centre of the corner grid in the board frame.
    pub fn center(&self) -> DVec3 {
        DVec3::new(0.5 * (self.cols - 1) as f64 * self.square_mm, 0.5 * (self.rows - 1) as f64 * self.square_mm, 0.0)
    }

    /// Reflectance at board point `p` (board frame, mm), or `None` off the paper.
    pub fn albedo(&self, p: DVec2) -> Option<f64> {
        let (lo, hi) = self.extent();
        if p.x < lo.x || p.y < lo.y || p.x > hi.x || p.y > hi.y {
            return None;
        }
        let s = self.square_mm;
        let (i, j) = ((p.x / s).floor() + 1.0, (p.y / s).floor() + 1.0);
        if i < 0.0 || j < 0.0 || i > self.cols as f64 || j > self.rows as f64 {
            return Some(BOARD_WHITE);
        }
        // Square (0, 0), left of and above the first corner, is black.
        Some(if (i as i64 + j as i64) % 2 == 0 { BOARD_BLACK } else { BOARD_WHITE })
    }
}

/// Where a board lies: `rotation` maps board axes to plate axes, `origin` is its first inner
/// corner in the plate frame (mm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoardPose {
    /// Board-to-plate rotation.
    pub rotation: DMat3,
    /// The first inner corner (mm, plate frame).
    pub origin: DVec3,
}

impl BoardPose {
    /// A board point in the plate frame.
    pub fn to_plate(&self, p: DVec3) -> DVec3 {
        self.rotation * p + self.origin
    }
    /// The board's normal (plate frame): its `z` axis.
    pub fn normal(&self) -> DVec3 {
        self.rotation.col(2)
    }
    /// Where the ray `o + t u` meets the board's plane: `(t, board-frame point)`, or `None`
    /// when it runs parallel to it or meets it behind `o`.
    pub fn intersect(&self, o: DVec3, u: DVec3) -> Option<(f64, DVec2)> {
        let n = self.normal();
        let denom = n.dot(u);
        if denom.abs() < 1e-12 {
            return None;
        }
        let t = n.dot(self.origin - o) / denom;
        (t > 0.0).then(|| {
            let q = self.rotation.transpose() * (o + t * u - self.origin);
            (t, DVec2::new(q.x, q.y))
        })
    }
}

/// Where a person lays the board flat on the plate to anchor the calibration to the plate
/// frame: printed side up, its rows along the plate's `x`, on the proxy-side face, at the spot
/// (10 mm grid, inside the plate) nearest the middle of `camera`'s image where the camera sees
/// every corner (and a square around it) without the proxy in the way. `None` when no such
/// spot exists for this camera.
pub fn anchor_spot(camera: &Pinhole, board: &Board, plate: &Plate, proxy: &Mesh) -> Option<BoardPose> {
    let caster = RayCaster::new(proxy);
    let face = 0.5 * plate.thickness_mm;
    // Board x along plate x, y along -y, z into the plate (away from the camera above it).
    let rotation = DMat3::from_cols(DVec3::X, -DVec3::Y, -DVec3::Z);
    let [hx, hy] = plate.half_size();
    let (lo, hi) = board.extent();
    let centre_px = DVec2::new(camera.width as f64, camera.height as f64) * 0.5;
    let mut best: Option<(f64, BoardPose)> = None;
    let steps = |h: f64| ((2.0 * h) / 10.0) as i64;
    for i in 0..=steps(hx) {
        for j in 0..=steps(hy) {
            let origin = DVec3::new(-hx + 10.0 * i as f64, -hy + 10.0 * j as f64, face);
            let pose = BoardPose { rotation, origin };
            // The paper lies on the plate.
            let inside =
                [DVec2::new(lo.x, lo.y), DVec2::new(hi.x, hi.y), DVec2::new(lo.x, hi.y), DVec2::new(hi.x, lo.y)]
                    .iter()
                    .all(|c| {
                        let p = pose.to_plate(DVec3::new(c.x, c.y, 0.0));
                        plate.contains(p.x, p.y)
                    });
            if !inside {
                continue;
            }
            let m = board.square_mm;
            let seen = board.corners().iter().all(|c| {
                [
                    DVec3::ZERO,
                    DVec3::new(m, m, 0.0),
                    DVec3::new(-m, -m, 0.0),
                    DVec3::new(m, -m, 0.0),
                    DVec3::new(-m, m, 0.0),
                ]
                .iter()
                .all(|d| {
                    let p = pose.to_plate(*c + *d);
                    let to = p - camera.position;
                    camera.project(p).is_some_and(|q| camera.inside(q))
                        && !caster.any_hit(camera.position, to, 0.0, 1.0 - 1e-6, None)
                })
            });
            if !seen {
                continue;
            }
            let d = camera.project(pose.to_plate(board.center())).map_or(f64::INFINITY, |q| (q - centre_px).length());
            if best.is_none_or(|(b, _)| d < b) {
                best = Some((d, pose));
            }
        }
    }
    best.map(|(_, p)| p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn corners_sit_where_four_squares_meet() {
        let b = Board::default();
        b.validate().unwrap();
        let c = b.corners();
        assert_eq!(c.len(), 54);
        assert_eq!(c[1] - c[0], DVec3::new(20.0, 0.0, 0.0));
        assert_eq!(c[9] - c[0], DVec3::new(0.0, 20.0, 0.0));
        // Around every corner the four squares alternate.
        for p in &c {
            let e = 0.3 * b.square_mm;
            let q = |dx: f64, dy: f64| b.albedo(DVec2::new(p.x + dx, p.y + dy)).unwrap();
            assert_eq!(q(-e, -e), q(e, e));
            assert_eq!(q(e, -e), q(-e, e));
            assert_ne!(q(-e, -e), q(e, -e));
        }
        assert_eq!(b.albedo(DVec2::new(-1000.0, 0.0)), None);
        assert!(Board { cols: 8, rows: 6, ..b }.validate().is_err());
    }

    #[test]
    fn a_ray_meets_the_board_where_the_plane_is() {
        let pose = BoardPose { rotation: DMat3::from_rotation_x(0.3), origin: DVec3::new(10.0, 20.0, 300.0) };
        let target = pose.to_plate(DVec3::new(40.0, 30.0, 0.0));
        let o = DVec3::new(0.0, -400.0, 350.0);
        let (t, q) = pose.intersect(o, (target - o).normalize()).unwrap();
        assert!((q - DVec2::new(40.0, 30.0)).length() < 1e-9);
        assert!((t - (target - o).length()).abs() < 1e-9);
    }
}
