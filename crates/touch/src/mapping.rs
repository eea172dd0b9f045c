//! Camera pixel to target surface point (mm).

use glam::{DVec2, DVec3};
use opencv::calib3d;
use opencv::core::{Mat, Point2f, Vector};
use opencv::prelude::*;

use crate::error::CvContext;
use crate::{Result, TouchError};

/// A point of the target's surface: position (plate frame, mm) and, where known, the face.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SurfacePoint {
    /// Position (mm). For a homography: the point in the plane's own 2-D coordinates, z = 0.
    pub position: DVec3,
    /// The mesh face there, when the mapping knows it.
    pub face: Option<u32>,
}

/// How camera pixels map to the target's surface.
#[derive(Debug, Clone, PartialEq)]
pub enum Mapping {
    /// A planar target: a homography from pixels to the plane's 2-D coordinates (mm),
    /// row-major 3 x 3.
    Homography([f64; 9]),
    /// Any target: the surface point each pixel sees (from the rig's geometry or a calibration
    /// grid), looked up with bilinear interpolation between the pixels that see the surface.
    Lookup {
        /// Map width (the camera's).
        width: usize,
        /// Map height.
        height: usize,
        /// Per pixel: the surface point its centre sees.
        points: Vec<Option<SurfacePoint>>,
    },
}

impl Mapping {
    /// A homography from at least four `(pixel, plane point in mm)` correspondences (OpenCV's
    /// `findHomography`, least squares over all of them). Fails when they are fewer than four,
    /// degenerate (three on a line) or give a singular matrix.
    pub fn homography(pairs: &[(DVec2, DVec2)]) -> Result<Mapping> {
        if pairs.len() < 4 {
            return Err(TouchError::Mapping {
                reason: format!("{} correspondences", pairs.len()),
                fix: "a homography needs at least four pixel / plane-point pairs".into(),
            });
        }
        if pairs.iter().any(|(a, b)| !(a.is_finite() && b.is_finite())) {
            return Err(TouchError::Mapping {
                reason: "a correspondence is not finite".into(),
                fix: "give finite pixel and millimetre coordinates".into(),
            });
        }
        // Degenerate sets: fewer than four distinct points, or all on one line.
        let spread = |pts: &[DVec2]| -> (usize, f64) {
            let mut distinct: Vec<DVec2> = Vec::new();
            for p in pts {
                if distinct.iter().all(|q| (*q - *p).length() > 1e-9 * (1.0 + p.length())) {
                    distinct.push(*p);
                }
            }
            let n = pts.len() as f64;
            let m = pts.iter().copied().sum::<DVec2>() / n;
            let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
            for p in pts {
                let d = *p - m;
                sxx += d.x * d.x;
                syy += d.y * d.y;
                sxy += d.x * d.y;
            }
            let tr = sxx + syy;
            let disc = ((sxx - syy).powi(2) / 4.0 + sxy * sxy).sqrt();
            (distinct.len(), (tr / 2.0 - disc) / (tr / 2.0 + disc).max(f64::MIN_POSITIVE))
        };
        let (src_pts, dst_pts): (Vec<DVec2>, Vec<DVec2>) = pairs.iter().copied().unzip();
        for (pts, what) in [(&src_pts, "pixels"), (&dst_pts, "plane points")] {
            let (distinct, flatness) = spread(pts);
            if distinct < 4 || flatness < 1e-6 {
                return Err(TouchError::Mapping {
                    reason: format!(
                        "the {what} are degenerate ({distinct} distinct, all near one line: {})",
                        flatness < 1e-6
                    ),
                    fix: "use four or more points spread over the plane, no three on a line".into(),
                });
            }
        }
        let src: Vector<Point2f> = pairs.iter().map(|(p, _)| Point2f::new(p.x as f32, p.y as f32)).collect();
        let dst: Vector<Point2f> = pairs.iter().map(|(_, q)| Point2f::new(q.x as f32, q.y as f32)).collect();
        let mut mask = Mat::default();
        let h = calib3d::find_homography(&src, &dst, &mut mask, 0, 3.0).cv("findHomography")?;
        if h.rows() != 3 || h.cols() != 3 {
            return Err(TouchError::Mapping {
                reason: "the correspondences are degenerate (collinear or repeated points)".into(),
                fix: "use four or more points spread over the plane, no three on a line".into(),
            });
        }
        let mut m = [0.0; 9];
        for (k, v) in m.iter_mut().enumerate() {
            *v = *h.at_2d::<f64>((k / 3) as i32, (k % 3) as i32).cv("homography entry")?;
        }
        let det = m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6])
            + m[2] * (m[3] * m[7] - m[4] * m[6]);
        let scale = m.iter().map(|v| v.abs()).fold(0.0, f64::max).powi(3);
        if !(det.is_finite() && det.abs() > 1e-12 * scale) {
            return Err(TouchError::Mapping {
                reason: format!("singular homography (determinant {det:.3e})"),
                fix: "use four or more points spread over the plane, no three on a line".into(),
            });
        }
        Ok(Mapping::Homography(m))
    }

    /// A lookup map of `width x height` pixels.
    pub fn lookup(width: usize, height: usize, points: Vec<Option<SurfacePoint>>) -> Result<Mapping> {
        if width == 0 || height == 0 || points.len() != width * height {
            return Err(TouchError::Mapping {
                reason: format!("{} entries for {width} x {height} pixels", points.len()),
                fix: "a lookup map has one entry per camera pixel".into(),
            });
        }
        if points.iter().flatten().all(|_| false) {
            return Err(TouchError::Mapping {
                reason: "no pixel sees the surface".into(),
                fix: "the camera must see the proxy".into(),
            });
        }
        Ok(Mapping::Lookup { width, height, points })
    }

    /// A lookup map from a per-pixel surface map of `(point, face)` entries (the form
    /// `geometry::surface_map` gives, built from a rig's geometry).
    pub fn lookup_faces(width: usize, height: usize, map: Vec<Option<(DVec3, u32)>>) -> Result<Mapping> {
        let points =
            map.into_iter().map(|s| s.map(|(position, face)| SurfacePoint { position, face: Some(face) })).collect();
        Mapping::lookup(width, height, points)
    }

    /// A lookup map from a calibration grid of touched points `(pixel, surface point)`: each
    /// pixel takes the inverse-distance-squared blend of its four nearest grid points (exact at
    /// the grid points). Pixels farther than `reach_px` from every grid point map to nothing.
    pub fn from_calibration(width: usize, height: usize, grid: &[(DVec2, DVec3)], reach_px: f64) -> Result<Mapping> {
        if grid.len() < 4 {
            return Err(TouchError::Mapping {
                reason: format!("{} calibration points", grid.len()),
                fix: "touch at least four points spread over the target".into(),
            });
        }
        let mut points = Vec::with_capacity(width * height);
        for j in 0..height {
            for i in 0..width {
                let c = DVec2::new(i as f64 + 0.5, j as f64 + 0.5);
                let mut near: Vec<(f64, DVec3)> = grid.iter().map(|(p, x)| ((*p - c).length_squared(), *x)).collect();
                near.sort_by(|a, b| a.0.total_cmp(&b.0));
                near.truncate(4);
                if near[0].0.sqrt() > reach_px {
                    points.push(None);
                    continue;
                }
                if near[0].0 < 1e-12 {
                    points.push(Some(SurfacePoint { position: near[0].1, face: None }));
                    continue;
                }
                let (mut acc, mut w) = (DVec3::ZERO, 0.0);
                for (d2, x) in &near {
                    acc += *x / *d2;
                    w += 1.0 / *d2;
                }
                points.push(Some(SurfacePoint { position: acc / w, face: None }));
            }
        }
        Mapping::lookup(width, height, points)
    }

    /// Per pixel of a `width x height` frame (row-major): how many millimetres of surface the
    /// pixel spans, the larger of its two central differences (the foreshortened direction).
    /// Infinite where the mapping does not cover a neighbour. At a depth edge of a lookup map
    /// the neighbours lie on different surfaces, and the span is large.
    pub fn footprint_mm(&self, width: usize, height: usize) -> Vec<f32> {
        let mut out = Vec::with_capacity(width * height);
        for j in 0..height {
            for i in 0..width {
                let c = DVec2::new(i as f64 + 0.5, j as f64 + 0.5);
                let at = |d: DVec2| self.map(c + d).map(|s| s.position);
                let span = |a: Option<DVec3>, b: Option<DVec3>| match (a, b) {
                    (Some(a), Some(b)) => (a - b).length(),
                    _ => f64::INFINITY,
                };
                let sx = span(at(DVec2::new(0.5, 0.0)), at(DVec2::new(-0.5, 0.0)));
                let sy = span(at(DVec2::new(0.0, 0.5)), at(DVec2::new(0.0, -0.5)));
                out.push(sx.max(sy) as f32);
            }
        }
        out
    }

    /// The surface's unit normal at continuous pixel coordinates `p`, turned toward the plate
    /// (+z), from the lookup map's central differences 1.5 px either way; `None` for a
    /// homography (its plane is its own frame) and where the map does not cover the four.
    pub fn normal(&self, p: DVec2) -> Option<DVec3> {
        let Mapping::Lookup { .. } = self else { return None };
        let at = |d: DVec2| self.map(p + d).map(|s| s.position);
        let dx = at(DVec2::new(1.5, 0.0))? - at(DVec2::new(-1.5, 0.0))?;
        let dy = at(DVec2::new(0.0, 1.5))? - at(DVec2::new(0.0, -1.5))?;
        let n = dx.cross(dy).try_normalize()?;
        Some(if n.z < 0.0 { -n } else { n })
    }

    /// The surface point at continuous pixel coordinates `p`, if the mapping covers it.
    pub fn map(&self, p: DVec2) -> Option<SurfacePoint> {
        match self {
            Mapping::Homography(m) => {
                let w = m[6] * p.x + m[7] * p.y + m[8];
                if w.abs() < 1e-12 {
                    return None;
                }
                let x = (m[0] * p.x + m[1] * p.y + m[2]) / w;
                let y = (m[3] * p.x + m[4] * p.y + m[5]) / w;
                Some(SurfacePoint { position: DVec3::new(x, y, 0.0), face: None })
            }
            Mapping::Lookup { width, height, points } => {
                let fx = p.x - 0.5;
                let fy = p.y - 0.5;
                let (ix, iy) = (fx.floor(), fy.floor());
                let (tx, ty) = (fx - ix, fy - iy);
                let (mut acc, mut w, mut best) = (DVec3::ZERO, 0.0, (f64::NEG_INFINITY, None));
                for (dx, dy, wt) in
                    [(0, 0, (1.0 - tx) * (1.0 - ty)), (1, 0, tx * (1.0 - ty)), (0, 1, (1.0 - tx) * ty), (1, 1, tx * ty)]
                {
                    let (x, y) = (ix as i64 + dx, iy as i64 + dy);
                    if x < 0 || y < 0 || x >= *width as i64 || y >= *height as i64 {
                        continue;
                    }
                    if let Some(s) = points[y as usize * width + x as usize] {
                        acc += s.position * wt;
                        w += wt;
                        if wt > best.0 {
                            best = (wt, s.face);
                        }
                    }
                }
                (w > 0.0).then(|| SurfacePoint { position: acc / w, face: best.1 })
            }
        }
    }
}

/// A [`Mapping`] with the calibrated shift from where the edge pipeline puts a touch to where
/// the finger really meets the surface. The sharp edge is the fingertip's outline at the
/// contact, about a finger radius from the contact point. Which way depends on how hands
/// come in and how the camera looks, so the shift is measured once. The user touches known
/// points; [`Locator::calibrate`] takes the mean of (true point - mapped centroid), in the
/// mapping's millimetres.
///
/// On a curved target (a lookup map) one shift in 3-D does not fit: the blob lies beside the
/// contact along the surface, and the surface turns. There the shift is taken to follow the
/// surface: a fixed vector `D` of the plate frame projected into the tangent plane at the
/// touch, `D - n (n . D)`. That holds when users' arms come in from one side of the rig, as
/// they do at a rig with a front, so the finger and its blob keep their direction as seen from
/// above. `D` is fitted to the calibration touches by least squares.
///
/// The calibration cannot fail silently: a mean shift longer than [`MAX_LOCATOR_SHIFT_MM`] (the
/// touches disagree, or were matched to other blobs) is an error, and a fitted `D` longer than
/// that (too few touches, or normals too alike to fix it: its component along them is free) is
/// dropped for the mean shift.
#[derive(Debug, Clone, PartialEq)]
pub struct Locator {
    /// Pixel to surface.
    pub mapping: Mapping,
    /// The mean shift, added to the mapped centroid (mm) where no tangent shift applies.
    pub offset_mm: DVec3,
    /// On a lookup map: the vector `D` (plate frame, mm) whose projection into the tangent plane
    /// is the shift.
    pub tangent_offset_mm: Option<DVec3>,
}

/// The longest shift from a touch's edge blob to its contact that [`Locator::calibrate`]
/// accepts (mm): the edge lies on the fingertip's outline, about a finger's radius (8 mm) from
/// the contact, 6 to 9 mm off on the simulated bunny.
pub const MAX_LOCATOR_SHIFT_MM: f64 = 20.0;

impl Locator {
    /// A locator without a shift.
    pub fn new(mapping: Mapping) -> Self {
        Self { mapping, offset_mm: DVec3::ZERO, tangent_offset_mm: None }
    }

    /// Calibrate the shift from `(detected centroid, true surface point)` pairs, the surface
    /// point in the mapping's coordinates. Centroids the mapping does not cover are skipped.
    pub fn calibrate(mapping: Mapping, pairs: &[(DVec2, DVec3)]) -> Result<Locator> {
        let usable: Vec<(DVec3, Option<DVec3>)> = pairs
            .iter()
            .filter(|(c, t)| c.is_finite() && t.is_finite())
            .filter_map(|(c, t)| mapping.map(*c).map(|m| (*t - m.position, mapping.normal(*c))))
            .collect();
        if usable.is_empty() {
            return Err(TouchError::Mapping {
                reason: format!("{} usable calibration touches", usable.len()),
                fix: "touch at least one known point (four spread over the target is better)".into(),
            });
        }
        let offset_mm = usable.iter().map(|u| u.0).sum::<DVec3>() / usable.len() as f64;
        // Least squares for D over the touches where the map gives a normal (a lookup map, away
        // from its edge), with projections P_i = I - n_i n_i^T: (sum P_i) D = sum P_i s_i, held
        // off singular (a plane's normal direction) by a small ridge.
        let with_normal: Vec<(DVec3, DVec3)> = usable.iter().filter_map(|(s, n)| n.map(|n| (*s, n))).collect();
        let tangent_offset_mm = (!with_normal.is_empty()).then(|| {
            let (mut a, mut b) = (glam::DMat3::ZERO, DVec3::ZERO);
            for (s, n) in &with_normal {
                let p = glam::DMat3::IDENTITY - glam::DMat3::from_cols(n * n.x, n * n.y, n * n.z);
                a += p;
                b += p * *s;
            }
            a += glam::DMat3::IDENTITY * (1e-6 * with_normal.len() as f64);
            a.inverse() * b
        });
        if offset_mm.length().is_nan() || offset_mm.length() > MAX_LOCATOR_SHIFT_MM {
            return Err(TouchError::Mapping {
                reason: format!(
                    "the calibration touches' mean shift from blob to contact is {:.1} mm, more than a finger's {MAX_LOCATOR_SHIFT_MM} mm",
                    offset_mm.length()
                ),
                fix: "touch the known points again, exactly, one finger at a time; check that the calibration's points are those touched".into(),
            });
        }
        let tangent_offset_mm = tangent_offset_mm.filter(|d| d.is_finite() && d.length() <= MAX_LOCATOR_SHIFT_MM);
        Ok(Locator { mapping, offset_mm, tangent_offset_mm })
    }

    /// The surface point of a touch whose edge blob has centroid `centroid`.
    pub fn locate(&self, centroid: DVec2) -> Option<SurfacePoint> {
        let s = self.mapping.map(centroid)?;
        let shift = match (self.tangent_offset_mm, self.mapping.normal(centroid)) {
            (Some(d), Some(n)) => d - n * n.dot(d),
            _ => self.offset_mm,
        };
        Some(SurfacePoint { position: s.position + shift, face: s.face })
    }
}

/// How near (mm) two cameras' located touches must lie to be one touch ([`fuse`]): a fingertip
/// is about as wide, and the touch studies pose other fingers and knuckles 15 mm off
/// (`simrig::SEGMENT_APART_MM`).
pub const FUSE_MM: f64 = 15.0;

/// Touches located by several cameras (mm), fused into one per finger: greedily, each point
/// joins the first cluster whose mean lies within [`FUSE_MM`], else starts one. The clusters'
/// means, with how many points each holds.
pub fn fuse(points: &[DVec3]) -> Vec<(DVec3, usize)> {
    let mut clusters: Vec<(DVec3, usize)> = Vec::new();
    for &p in points {
        match clusters.iter_mut().find(|(c, n)| (*c / *n as f64 - p).length() < FUSE_MM) {
            Some((sum, n)) => {
                *sum += p;
                *n += 1;
            }
            None => clusters.push((p, 1)),
        }
    }
    clusters.into_iter().map(|(sum, n)| (sum / n as f64, n)).collect()
}
