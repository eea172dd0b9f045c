//! The target element nearest a point: a uniform grid of cells over the target's x and y, each
//! listing the elements whose centre falls in it, searched by 3-D distance.
//!
//! The forward deposit looks up where each stray ray lands; rendering averages the elements
//! around each pixel's surface point (and walks the cells itself, hence the fields visible to
//! the sibling modules).
//!
//! A deposit by nearest element collects the flux that lands anywhere in the element's
//! *catchment*, the part of the surface nearer its centre than any other's, so its irradiance
//! is that flux over the catchment's area ([`ElementIndex::catchment`]), not over the element's
//! own area: the elements are triangles clipped to squares, and a sliver a thousandth of a
//! square's area still collects the light of about a square around its centre.

use glam::DVec3;

use crate::Scene;

/// Finds the target element nearest a point (a grid of cells over x and y, 3-D distance).
pub(super) struct ElementIndex {
    pub(super) x0: f64,
    pub(super) y0: f64,
    pub(super) cell: f64,
    pub(super) nx: usize,
    pub(super) ny: usize,
    pub(super) start: Vec<u32>,
    pub(super) ids: Vec<u32>,
}

impl ElementIndex {
    pub(super) fn new(scene: &Scene, cell: f64) -> Self {
        let bb = scene.target().aabb().unwrap_or(geometry::Aabb { min: DVec3::ZERO, max: DVec3::ONE });
        let nx = ((bb.size().x / cell).ceil() as usize).max(1);
        let ny = ((bb.size().y / cell).ceil() as usize).max(1);
        let cell_of = |p: DVec3| {
            let ix = (((p.x - bb.min.x) / cell) as usize).min(nx - 1);
            let iy = (((p.y - bb.min.y) / cell) as usize).min(ny - 1);
            iy * nx + ix
        };
        let mut count = vec![0u32; nx * ny + 1];
        for e in scene.target_elements() {
            count[cell_of(e.center) + 1] += 1;
        }
        for i in 1..count.len() {
            count[i] += count[i - 1];
        }
        let mut fill = count.clone();
        let mut ids = vec![0u32; scene.target_elements().len()];
        for (k, e) in scene.target_elements().iter().enumerate() {
            let c = cell_of(e.center);
            ids[fill[c] as usize] = k as u32;
            fill[c] += 1;
        }
        ElementIndex { x0: bb.min.x, y0: bb.min.y, cell, nx, ny, start: count, ids }
    }

    pub(super) fn nearest(&self, scene: &Scene, p: DVec3) -> Option<usize> {
        let fx = ((p.x - self.x0) / self.cell).floor() as i64;
        let fy = ((p.y - self.y0) / self.cell).floor() as i64;
        let mut best: Option<(usize, f64)> = None;
        let scan = |ix: i64, iy: i64, best: &mut Option<(usize, f64)>| {
            if ix < 0 || iy < 0 || ix >= self.nx as i64 || iy >= self.ny as i64 {
                return;
            }
            let c = iy as usize * self.nx + ix as usize;
            for &k in &self.ids[self.start[c] as usize..self.start[c + 1] as usize] {
                let d = (scene.target_elements()[k as usize].center - p).length_squared();
                if best.is_none_or(|b| d < b.1) {
                    *best = Some((k as usize, d));
                }
            }
        };
        scan(fx, fy, &mut best);
        // A neighbouring cell can only hold a nearer element if the point is nearer to it (in x
        // and y) than the best so far.
        let (lx, ly) = (p.x - (self.x0 + fx as f64 * self.cell), p.y - (self.y0 + fy as f64 * self.cell));
        for dy in -1i64..=1 {
            for dx in -1i64..=1 {
                if dx == 0 && dy == 0 {
                    continue;
                }
                let gx = match dx {
                    -1 => lx,
                    1 => self.cell - lx,
                    _ => 0.0,
                };
                let gy = match dy {
                    -1 => ly,
                    1 => self.cell - ly,
                    _ => 0.0,
                };
                if best.is_none_or(|b| gx * gx + gy * gy < b.1) {
                    scan(fx + dx, fy + dy, &mut best);
                }
            }
        }
        best.map(|b| b.0)
    }

    /// Per element, the area of the target's surface whose nearest element (as
    /// [`Self::nearest`] finds it) is this one, estimated by splitting every triangle into
    /// pieces at most `spacing` mm on a side and giving each piece's area to the element
    /// nearest its centroid. An element that no piece names keeps its own area (a landing that
    /// finds it then reads as before).
    pub(super) fn catchment(&self, scene: &Scene, spacing: f64) -> Vec<f64> {
        use rayon::prelude::*;
        let mesh = scene.target();
        let ne = scene.target_elements().len();
        let spacing = if spacing.is_finite() && spacing > 0.0 { spacing } else { self.cell / 4.0 };
        let parts: Vec<Vec<f64>> = (0..mesh.triangles.len())
            .collect::<Vec<_>>()
            .par_chunks(64)
            .map(|tris| {
                let mut acc = vec![0f64; ne];
                for &t in tris {
                    let [a, b, c] = mesh.corners(t);
                    let area = 0.5 * (b - a).cross(c - a).length();
                    if area.is_nan() || area <= 0.0 {
                        continue;
                    }
                    let longest = (b - a).length().max((c - b).length()).max((a - c).length());
                    // n x n sub-triangles of equal area (n^2 of them, half pointing each way).
                    let n = ((longest / spacing).ceil() as usize).clamp(1, 4096);
                    let piece = area / (n * n) as f64;
                    let (u, v) = ((b - a) / n as f64, (c - a) / n as f64);
                    for i in 0..n {
                        for j in 0..n - i {
                            let up = a + u * (i as f64 + 1.0 / 3.0) + v * (j as f64 + 1.0 / 3.0);
                            if let Some(k) = self.nearest(scene, up) {
                                acc[k] += piece;
                            }
                            if i + j + 1 < n {
                                let down = a + u * (i as f64 + 2.0 / 3.0) + v * (j as f64 + 2.0 / 3.0);
                                if let Some(k) = self.nearest(scene, down) {
                                    acc[k] += piece;
                                }
                            }
                        }
                    }
                }
                acc
            })
            .collect();
        let mut out = vec![0f64; ne];
        for part in parts {
            out.iter_mut().zip(part).for_each(|(a, b)| *a += b);
        }
        out.iter_mut().zip(scene.target_elements()).for_each(|(a, e)| {
            if *a <= 0.0 {
                *a = e.area;
            }
        });
        out
    }
}
