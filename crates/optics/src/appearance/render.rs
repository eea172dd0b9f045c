//! Per-element values (an [`crate::Appearance`]'s irradiance, or anything per target element) as
//! images: [`crate::Appearance::render`] along the plate normal on a [`TargetView`] grid,
//! [`crate::Appearance::render_surface`] in the target's surface coordinates, and
//! [`TargetImage::sample`] to read a rendered image back at a point.
//!
//! Each pixel finds the target surface it shows (ray casting along the plate normal, or
//! rasterising the mesh's UVs), then takes an area-weighted tent average of the elements around
//! that point ([`shade`]), so the image holds flux per area without the elements' pattern.

use geometry::Mesh;
use glam::{DVec2, DVec3};
use rayon::prelude::*;

use super::index::ElementIndex;
use crate::{Appearance, Psf, Scene};

/// An orthographic image grid over the target along the plate normal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TargetView {
    /// x of the left edge (mm).
    pub x0: f64,
    /// y of the top edge (mm).
    pub y0: f64,
    /// Pixel size (mm).
    pub pixel_mm: f64,
    /// Pixels across.
    pub width: usize,
    /// Pixels down.
    pub height: usize,
}

impl TargetView {
    /// A view of `target` whose longer side has `pixels` pixels.
    pub fn of(target: &Mesh, pixels: usize) -> TargetView {
        let bb = target.aabb().unwrap_or(geometry::Aabb { min: DVec3::ZERO, max: DVec3::ONE });
        let size = bb.size();
        let pixel_mm = size.x.max(size.y).max(1e-9) / pixels.max(1) as f64;
        TargetView {
            x0: bb.min.x,
            y0: bb.max.y,
            pixel_mm,
            width: ((size.x / pixel_mm).ceil() as usize).clamp(1, pixels.max(1)),
            height: ((size.y / pixel_mm).ceil() as usize).clamp(1, pixels.max(1)),
        }
    }

    /// The pixel a point falls in (points on the far edges count in the last pixel).
    #[inline]
    pub fn pixel(&self, x: f64, y: f64) -> Option<usize> {
        let px = ((x - self.x0) / self.pixel_mm).floor();
        let py = ((self.y0 - y) / self.pixel_mm).floor();
        let tol = 1e-3;
        if px < -tol || py < -tol || px > self.width as f64 + tol || py > self.height as f64 + tol {
            return None;
        }
        let px = (px.max(0.0) as usize).min(self.width - 1);
        let py = (py.max(0.0) as usize).min(self.height - 1);
        Some(py * self.width + px)
    }

    /// Centre of pixel `(px, py)` in plate coordinates.
    pub fn center(&self, px: usize, py: usize) -> DVec2 {
        DVec2::new(self.x0 + (px as f64 + 0.5) * self.pixel_mm, self.y0 - (py as f64 + 0.5) * self.pixel_mm)
    }
}

/// An image of the target along the plate normal.
#[derive(Debug, Clone, PartialEq)]
pub struct TargetImage {
    /// Its grid.
    pub view: TargetView,
    /// Values, row-major; zero where the view sees no target.
    pub pixels: Vec<f32>,
    /// Whether the view sees target surface in each pixel.
    pub covered: Vec<bool>,
}

impl TargetImage {
    /// The image's value at the plate-plane position of `p`: bilinear over the covered pixels
    /// around it, 0 where none is covered.
    pub fn sample(&self, p: DVec3) -> f32 {
        let v = &self.view;
        let fx = (p.x - v.x0) / v.pixel_mm - 0.5;
        let fy = (v.y0 - p.y) / v.pixel_mm - 0.5;
        let (ix, iy) = (fx.floor(), fy.floor());
        let (tx, ty) = (fx - ix, fy - iy);
        // Fast path: all four pixels inside and covered.
        if ix >= 0.0 && iy >= 0.0 && ix + 1.0 < v.width as f64 && iy + 1.0 < v.height as f64 {
            let i = iy as usize * v.width + ix as usize;
            let c = &self.covered;
            if c[i] && c[i + 1] && c[i + v.width] && c[i + v.width + 1] {
                let p = &self.pixels;
                let (tx, ty) = (tx as f32, ty as f32);
                let top = p[i] + (p[i + 1] - p[i]) * tx;
                let bottom = p[i + v.width] + (p[i + v.width + 1] - p[i + v.width]) * tx;
                return top + (bottom - top) * ty;
            }
        }
        let (mut acc, mut w) = (0.0f64, 0.0f64);
        for (dx, dy, wt) in
            [(0, 0, (1.0 - tx) * (1.0 - ty)), (1, 0, tx * (1.0 - ty)), (0, 1, (1.0 - tx) * ty), (1, 1, tx * ty)]
        {
            let (x, y) = (ix as i64 + dx, iy as i64 + dy);
            if x < 0 || y < 0 || x >= v.width as i64 || y >= v.height as i64 {
                continue;
            }
            let i = y as usize * v.width + x as usize;
            if self.covered[i] {
                acc += wt * self.pixels[i] as f64;
                w += wt;
            }
        }
        if w > 0.0 { (acc / w) as f32 } else { 0.0 }
    }
}

impl Appearance {
    /// Render per-element values (e.g. `converging`, or their sum with `stray`) as an image:
    /// each pixel takes the value of the target surface nearest to the plate above it, smoothed
    /// over the elements around it (a tent of one element size, weighted by element area), then
    /// blurred by `psf` if given.
    pub fn render(scene: &Scene, values: &[f32], view: &TargetView, element_mm: f64, psf: Option<&Psf>) -> TargetImage {
        let points = view_points(scene.target(), view);
        let r = element_mm.max(view.pixel_mm);
        let (mut pixels, covered) = shade(scene, values, &points, r);
        if let Some(psf) = psf {
            pixels = psf.apply(&pixels, view.width, view.height, view.pixel_mm);
            for (p, c) in pixels.iter_mut().zip(&covered) {
                if !c {
                    *p = 0.0;
                }
            }
        }
        TargetImage { view: *view, pixels, covered }
    }

    /// Render per-element values as a `size x size` image in the target's surface coordinates
    /// (u right, v up; row 0 at v = 1): through the mesh's UVs where it has them (where two
    /// faces share a UV, the one nearer the plate and facing it shows), else over its bounding
    /// box along the plate normal (as the content mapping does). Smoothed as in [`Self::render`].
    pub fn render_surface(scene: &Scene, values: &[f32], size: usize, element_mm: f64) -> SurfaceImage {
        let size = size.clamp(1, base::limits::MAX_IMAGE_SIDE_PX);
        let mesh = scene.target();
        let points = match &mesh.uvs {
            Some(uvs) => uv_points(mesh, uvs, size),
            None => box_points(mesh, size),
        };
        let (pixels, covered) = shade(scene, values, &points, element_mm);
        SurfaceImage { size, pixels, covered }
    }
}

/// The target surface each pixel of `view` shows, seen from the plate side along -z: the point
/// and its triangle, `None` where the view sees no target.
fn view_points(target: &Mesh, view: &TargetView) -> Vec<Option<(DVec3, u32)>> {
    let caster = geometry::RayCaster::new(target);
    let z_top = target.aabb().map_or(0.0, |b| b.max.z) + 1.0;
    (0..view.width * view.height)
        .into_par_iter()
        .map(|i| {
            let c = view.center(i % view.width, i / view.width);
            // The surface seen from the plate side along -z.
            caster
                .first_hit(DVec3::new(c.x, c.y, z_top), DVec3::NEG_Z, 0.0, f64::INFINITY, None)
                .map(|hit| (DVec3::new(c.x, c.y, z_top - hit.t), hit.triangle))
        })
        .collect()
}

/// The surface point of each pixel of a `size x size` image over the mesh's UVs (row 0 at
/// v = 1): the triangles facing the plate rasterised in UV space, the one nearest the plate
/// kept where two share a pixel.
fn uv_points(mesh: &Mesh, uvs: &[DVec2], size: usize) -> Vec<Option<(DVec3, u32)>> {
    let mut points: Vec<Option<(DVec3, u32)>> = vec![None; size * size];
    let mut best = vec![f64::NEG_INFINITY; size * size];
    for (t, tri) in mesh.triangles.iter().enumerate() {
        if mesh.cross(t).z <= 0.0 {
            continue;
        }
        let q = tri.map(|i| {
            let uv = uvs[i as usize];
            DVec2::new(uv.x * size as f64, (1.0 - uv.y) * size as f64)
        });
        let x = tri.map(|i| mesh.positions[i as usize]);
        let area = (q[1] - q[0]).perp_dot(q[2] - q[0]);
        if area.abs() < 1e-12 {
            continue;
        }
        let lo = q[0].min(q[1]).min(q[2]).floor().max(DVec2::ZERO);
        let hi = q[0].max(q[1]).max(q[2]).ceil().min(DVec2::splat(size as f64));
        for py in lo.y as usize..hi.y as usize {
            for px in lo.x as usize..hi.x as usize {
                let c = DVec2::new(px as f64 + 0.5, py as f64 + 0.5);
                let w1 = (c - q[0]).perp_dot(q[2] - q[0]) / area;
                let w2 = (q[1] - q[0]).perp_dot(c - q[0]) / area;
                let w0 = 1.0 - w1 - w2;
                if w0 < -1e-9 || w1 < -1e-9 || w2 < -1e-9 {
                    continue;
                }
                let p = x[0] * w0 + x[1] * w1 + x[2] * w2;
                let i = py * size + px;
                if p.z > best[i] {
                    best[i] = p.z;
                    points[i] = Some((p, t as u32));
                }
            }
        }
    }
    points
}

/// The surface point of each pixel of a `size x size` image stretched over the mesh's bounding
/// box in x and y (row 0 at the largest y), seen from the plate side along -z.
fn box_points(mesh: &Mesh, size: usize) -> Vec<Option<(DVec3, u32)>> {
    let mut points: Vec<Option<(DVec3, u32)>> = vec![None; size * size];
    let bb = mesh.aabb().unwrap_or(geometry::Aabb { min: DVec3::ZERO, max: DVec3::ONE });
    let caster = geometry::RayCaster::new(mesh);
    let z_top = bb.max.z + 1.0;
    let s = bb.size();
    points.par_iter_mut().enumerate().for_each(|(i, pt)| {
        let x = bb.min.x + ((i % size) as f64 + 0.5) / size as f64 * s.x;
        let y = bb.max.y - ((i / size) as f64 + 0.5) / size as f64 * s.y;
        *pt = caster
            .first_hit(DVec3::new(x, y, z_top), DVec3::NEG_Z, 0.0, f64::INFINITY, None)
            .map(|hit| (DVec3::new(x, y, z_top - hit.t), hit.triangle));
    });
    points
}

/// An image in the target's surface coordinates (see [`Appearance::render_surface`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceImage {
    /// Pixels per side.
    pub size: usize,
    /// Values, row-major, row 0 at v = 1.
    pub pixels: Vec<f32>,
    /// Whether a surface point shows in each pixel.
    pub covered: Vec<bool>,
}

/// The per-element `values` at surface points (each on a triangle): the area-weighted tent
/// average, of radius `r`, of the elements on the same side of the surface, so the pixel holds
/// flux / area over the tent (an element whose binning cell differs from its area counts by its
/// flux); the nearest element where the tent holds none.
fn shade(scene: &Scene, values: &[f32], points: &[Option<(DVec3, u32)>], r: f64) -> (Vec<f32>, Vec<bool>) {
    let index = ElementIndex::new(scene, r);
    points
        .par_iter()
        .map(|pt| {
            let Some((p, tri)) = *pt else { return (0.0, false) };
            let n_tri = scene.target().cross(tri as usize);
            let (mut acc, mut wsum) = (0.0, 0.0);
            let fx = ((p.x - index.x0) / index.cell).floor() as i64;
            let fy = ((p.y - index.y0) / index.cell).floor() as i64;
            for iy in (fy - 1).max(0)..=(fy + 1).min(index.ny as i64 - 1) {
                for ix in (fx - 1).max(0)..=(fx + 1).min(index.nx as i64 - 1) {
                    let cell = iy as usize * index.nx + ix as usize;
                    for &k in &index.ids[index.start[cell] as usize..index.start[cell + 1] as usize] {
                        let e = &scene.target_elements()[k as usize];
                        let d = (e.center - p).length();
                        let w = (1.0 - d / r).max(0.0) * e.area * f64::from(u8::from(e.normal.dot(n_tri) > 0.0));
                        acc += w * values[k as usize] as f64;
                        wsum += w;
                    }
                }
            }
            let v = if wsum > 0.0 { (acc / wsum) as f32 } else { index.nearest(scene, p).map_or(0.0, |k| values[k]) };
            (v, true)
        })
        .unzip()
}
