//! The target element nearest a point: a uniform grid of cells over the target's x and y, each
//! listing the elements whose centre falls in it, searched by 3-D distance.
//!
//! The forward deposit looks up where each stray ray lands; rendering averages the elements
//! around each pixel's surface point (and walks the cells itself, hence the fields visible to
//! the sibling modules).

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
}
