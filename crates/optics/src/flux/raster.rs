//! The target seen from a point of the plate plane ([`DirectionRaster`]): a small raster in
//! gnomonic coordinates `(X - H)_xy / -X_z` holding, per direction, the depth of the nearest
//! target surface.
//!
//! One raster per node answers every shape question of the node's (node, element) pairs: where
//! the stray classes meet the target, and, because the proxy is the target's mirror, whether
//! the proxy hides an element from the node. Building it is a z-buffer rasterisation of the
//! target's triangles (1/depth is affine in gnomonic coordinates for a planar triangle).

use geometry::Mesh;
use glam::{DVec2, DVec3};

/// The target seen from a point of the plate plane: per direction pixel, the distance under the
/// plate (`-z`) of the nearest target surface, `INFINITY` where none.
pub(crate) struct DirectionRaster {
    g0: DVec2,
    inv_cell: f64,
    nx: usize,
    ny: usize,
    depth: Vec<f32>,
    /// `g0` and `inv_cell` in f32 for the lookups.
    g0f: [f32; 2],
    inv_cell_f: f32,
}

impl DirectionRaster {
    /// The raster of `target` seen from plate point `h`, `resolution` pixels along its longer
    /// side; `scratch` holds the vertices' gnomonic coordinates (reused across nodes).
    pub(crate) fn new(target: &Mesh, watertight: bool, h: DVec2, resolution: usize, scratch: &mut Vec<DVec3>) -> Self {
        // Gnomonic coordinates and depth of every vertex.
        scratch.clear();
        scratch.extend(target.positions.iter().map(|x| {
            let d = -x.z;
            DVec3::new((x.x - h.x) / d, (x.y - h.y) / d, d)
        }));
        let mut r = DirectionRaster::empty(scratch, resolution);
        let h3 = DVec3::new(h.x, h.y, 0.0);
        for (t, tri) in target.triangles.iter().enumerate() {
            if watertight {
                // Only triangles facing the viewpoint can be nearest on a closed mesh.
                let a = target.positions[tri[0] as usize];
                if target.cross(t).dot(h3 - a) <= 0.0 {
                    continue;
                }
            }
            let v = tri.map(|i| scratch[i as usize]);
            r.fill_triangle(v);
        }
        r
    }

    /// An empty raster (every depth `INFINITY`) just covering the gnomonic coordinates of
    /// `vertices` (x, y; z is the depth), square pixels, `resolution` along the longer side.
    fn empty(vertices: &[DVec3], resolution: usize) -> Self {
        let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
        for v in vertices {
            lo = lo.min(v.truncate());
            hi = hi.max(v.truncate());
        }
        let size = (hi - lo).max(DVec2::splat(1e-12));
        let cell = size.max_element() / resolution as f64;
        let nx = ((size.x / cell).ceil() as usize).clamp(1, resolution);
        let ny = ((size.y / cell).ceil() as usize).clamp(1, resolution);
        DirectionRaster {
            g0: lo,
            inv_cell: 1.0 / cell,
            nx,
            ny,
            depth: vec![f32::INFINITY; nx * ny],
            g0f: [lo.x as f32, lo.y as f32],
            inv_cell_f: (1.0 / cell) as f32,
        }
    }

    /// Rasterise one triangle (gnomonic x, y and depth), sampling pixel centres, keeping the
    /// nearest depth (1/depth is affine in gnomonic coordinates for a planar triangle). Row by
    /// row: the covered span of each row comes from the three edges' half-planes.
    fn fill_triangle(&mut self, v: [DVec3; 3]) {
        let p = v.map(|q| (q.truncate() - self.g0) * self.inv_cell);
        let area = (p[1] - p[0]).perp_dot(p[2] - p[0]);
        if area.abs() < 1e-18 {
            return;
        }
        // Orient counter-clockwise so that inside means every edge function >= 0.
        let (p, w) = if area > 0.0 {
            (p, v.map(|q| 1.0 / q.z))
        } else {
            ([p[0], p[2], p[1]], [1.0 / v[0].z, 1.0 / v[2].z, 1.0 / v[1].z])
        };
        let area = area.abs();
        // 1/depth as an affine function of pixel coordinates: w = w0 + wx x + wy y.
        let (e1, e2) = (p[1] - p[0], p[2] - p[0]);
        let wx = ((w[1] - w[0]) * e2.y - (w[2] - w[0]) * e1.y) / area;
        let wy = ((w[2] - w[0]) * e1.x - (w[1] - w[0]) * e2.x) / area;
        let w0 = w[0] - wx * p[0].x - wy * p[0].y;
        let lo_y = p[0].y.min(p[1].y).min(p[2].y);
        let hi_y = p[0].y.max(p[1].y).max(p[2].y);
        let y0 = (lo_y - 0.5).ceil().max(0.0) as usize;
        let y1 = ((hi_y - 0.5).floor() as i64).min(self.ny as i64 - 1);
        if y1 < y0 as i64 {
            return;
        }
        for y in y0..=y1 as usize {
            let cy = y as f64 + 0.5;
            let (xl, xr) = row_span(&p, cy);
            if xr < xl {
                continue;
            }
            let x0 = (xl - 0.5).ceil().max(0.0) as usize;
            let x1 = ((xr - 0.5).floor() as i64).min(self.nx as i64 - 1);
            if x1 < x0 as i64 {
                continue;
            }
            let row = &mut self.depth[y * self.nx..(y + 1) * self.nx];
            let mut wv = w0 + wx * (x0 as f64 + 0.5) + wy * cy;
            for d in &mut row[x0..=x1 as usize] {
                let depth = (1.0 / wv) as f32;
                if depth < *d {
                    *d = depth;
                }
                wv += wx;
            }
        }
    }

    #[inline(always)]
    pub(super) fn covered(&self, gx: f32, gy: f32) -> bool {
        self.depth_at(gx, gy).is_some()
    }

    /// The depth (`-z`) of the nearest target surface in direction `g`, if any.
    #[inline(always)]
    pub(crate) fn depth_at(&self, gx: f32, gy: f32) -> Option<f32> {
        let qx = (gx - self.g0f[0]) * self.inv_cell_f;
        let qy = (gy - self.g0f[1]) * self.inv_cell_f;
        if !(qx >= 0.0 && qy >= 0.0) {
            return None;
        }
        let (x, y) = (qx as usize, qy as usize);
        if x >= self.nx || y >= self.ny {
            return None;
        }
        let d = self.depth[y * self.nx + x];
        (d < f32::INFINITY).then_some(d)
    }

    /// The largest nearest-depth of the 2 x 2 pixel centres around `g` (`INFINITY` where one is
    /// empty or outside): a point at depth `z` is hidden only if `z` exceeds this.
    #[inline(always)]
    pub(super) fn nearest_depth_bound(&self, gx: f32, gy: f32) -> f32 {
        let qx = (gx - self.g0f[0]) * self.inv_cell_f - 0.5;
        let qy = (gy - self.g0f[1]) * self.inv_cell_f - 0.5;
        if !(qx >= 0.0 && qy >= 0.0) {
            return f32::INFINITY;
        }
        let (x0, y0) = (qx as usize, qy as usize);
        if x0 + 1 >= self.nx || y0 + 1 >= self.ny {
            return f32::INFINITY;
        }
        let i = y0 * self.nx + x0;
        self.depth[i].max(self.depth[i + 1]).max(self.depth[i + self.nx]).max(self.depth[i + self.nx + 1])
    }
}

/// The span `(xl, xr)` of pixel x coordinates inside the counter-clockwise triangle `p` on the
/// row at `cy` (empty when `xr < xl`): the intersection of the three edges' half-planes.
#[inline(always)]
fn row_span(p: &[DVec2; 3], cy: f64) -> (f64, f64) {
    let (mut xl, mut xr) = (f64::NEG_INFINITY, f64::INFINITY);
    for k in 0..3 {
        let (a, b) = (p[k], p[(k + 1) % 3]);
        // Inside: (b - a) x (c - a) >= 0, linear in c.x: dx_e * (cy - a.y) - dy_e * (c.x - a.x) >= 0.
        let (ex, ey) = (b.x - a.x, b.y - a.y);
        let rhs = ex * (cy - a.y);
        if ey > 0.0 {
            xr = xr.min(a.x + rhs / ey);
        } else if ey < 0.0 {
            xl = xl.max(a.x + rhs / ey);
        } else if rhs < 0.0 {
            xr = f64::NEG_INFINITY;
        }
    }
    (xl, xr)
}
