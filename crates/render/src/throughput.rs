//! The plate's own throughput: how much converging light reaches each target point per unit
//! radiance of its mirror point on the proxy.
//!
//! **What it is.** The optics crate's forward model, [`optics::target_appearance`], takes a
//! radiance per proxy surface element and returns, per target element, the converging
//! irradiance that lands there (and the stray irradiance, apart). Proxy element `k` is the mirror
//! of target element `k`, and converging light from element `k` lands on target element `k`
//! only (the plate images the proxy onto the target). So running it once with radiance 1 on
//! every element gives, in `Appearance::converging[k]`, the factor `T_k` by which target element
//! `k`'s converging irradiance follows its proxy element's radiance: `E_k = T_k L_k` (units: sr).
//! `T` holds everything the plate does to a point: the solid angle of the holes it sees, Eq. 2's
//! fraction deflected by both layers, the mirrors' reflectance, the proxy's self-occlusion, and
//! a mask when one is given. Stray light is left out: it lands elsewhere and is no image of the
//! point (compensating it is a different problem).
//!
//! Between elements `T` is read on the point's own face: the area-weighted tent average (radius
//! one element size) of that face's elements near the point, so it varies smoothly over a large
//! face rather than in element steps, and keeps the steps between faces. Those are real: a
//! printed proxy is as faceted as its mesh, and a facet's throughput follows its orientation
//! (on the bunny, elements of neighbouring faces differ by a factor of two and more; a tent
//! across faces mixes them and leaves the target far from uniform).

use geometry::Mesh;
use glam::DVec3;
use optics::{AppearanceConfig, FluxConfig, Scene, target_appearance};

use crate::{RenderError, Result};

/// The converging throughput of the plate per target element, and an index to read it at any
/// target point ([`Throughput::at`]). Built by [`Throughput::compute`] (or from converging
/// values computed elsewhere, [`Throughput::from_converging`]).
#[derive(Debug, Clone)]
pub struct Throughput {
    centers: Vec<DVec3>,
    normals: Vec<DVec3>,
    triangles: Vec<u32>,
    areas: Vec<f64>,
    values: Vec<f32>,
    radius: f64,
    grid: Grid,
    faces: usize,
    vertices: usize,
}

impl Throughput {
    /// Run a uniform radiance (1 on every proxy element) through the plate's forward model,
    /// through the holes with `open[i]` true (every hole when `None`), and keep the converging
    /// irradiance of each target element. `flux` must be the settings `scene` was built with
    /// (its element size sets the smoothing radius); [`FluxConfig::preview`] is enough for a
    /// gain (8 mm elements: the throughput varies over the plate's scale, not the elements').
    pub fn compute(scene: &Scene, flux: &FluxConfig, open: Option<&[bool]>) -> Result<Throughput> {
        let ones = vec![1.0f32; scene.target_elements().len()];
        let config = AppearanceConfig { flux: *flux, idealised: false };
        let app = target_appearance(scene, &ones, open, None, &config, &())?;
        Throughput::from_converging(scene, &app.converging, flux.element_mm)
    }

    /// From converging irradiances per target element of `scene` for radiance 1 on every proxy
    /// element (`optics::Appearance::converging`), read back with a tent of radius `element_mm`.
    pub fn from_converging(scene: &Scene, converging: &[f32], element_mm: f64) -> Result<Throughput> {
        let els = scene.target_elements();
        if converging.len() != els.len() {
            return Err(RenderError::Throughput {
                what: format!("{} values for {} target elements", converging.len(), els.len()),
                fix: "give one converging value per element of this scene (optics::Appearance::converging)".into(),
            });
        }
        if !(element_mm.is_finite() && element_mm > 0.0) || converging.iter().any(|v| !v.is_finite() || *v < 0.0) {
            return Err(RenderError::Throughput {
                what: format!("element size {element_mm} mm or a value not finite and >= 0"),
                fix: "use the scene's element size (mm > 0) and the optics' converging irradiances".into(),
            });
        }
        let centers: Vec<DVec3> = els.iter().map(|e| e.center).collect();
        // Cells 1.5 elements wide: a point of an element lies within sqrt(2) element sizes of its
        // centre, so the 3 x 3 x 3 cells around a point hold its own element.
        let grid = Grid::new(&centers, 1.5 * element_mm);
        Ok(Throughput {
            normals: els.iter().map(|e| e.normal).collect(),
            triangles: els.iter().map(|e| e.triangle).collect(),
            areas: els.iter().map(|e| e.area).collect(),
            values: converging.to_vec(),
            radius: element_mm,
            grid,
            centers,
            faces: scene.target().triangles.len(),
            vertices: scene.target().positions.len(),
        })
    }

    /// The throughput at target point `p` on target face `face`: the tent average of that
    /// face's elements within one element size, its nearest element where the tent holds none;
    /// where the face has no element near (a point off the face), the same over the elements
    /// near `p` whose normal is on the side of `normal`; 0 where none is near.
    pub fn at(&self, p: DVec3, face: u32, normal: DVec3) -> f64 {
        let own = self.average(p, |k| self.triangles[k] == face);
        own.or_else(|| self.average(p, |k| self.normals[k].dot(normal) > 0.0)).unwrap_or(0.0)
    }

    /// The tent average at `p` of the elements that `keep` admits, or their nearest.
    fn average(&self, p: DVec3, keep: impl Fn(usize) -> bool) -> Option<f64> {
        let (mut acc, mut wsum) = (0.0, 0.0);
        let mut nearest: Option<(f64, f64)> = None;
        self.grid.around(p, |k| {
            if !keep(k) {
                return;
            }
            let d = (self.centers[k] - p).length();
            let w = (1.0 - d / self.radius).max(0.0) * self.areas[k];
            acc += w * f64::from(self.values[k]);
            wsum += w;
            if nearest.is_none_or(|(dn, _)| d < dn) {
                nearest = Some((d, f64::from(self.values[k])));
            }
        });
        if wsum > 0.0 { Some(acc / wsum) } else { nearest.map(|(_, v)| v) }
    }

    /// The largest per-element throughput.
    pub fn max(&self) -> f64 {
        self.values.iter().copied().fold(0.0f32, f32::max).into()
    }

    /// A typed error unless this was computed for `target` (the same face and vertex counts).
    pub(crate) fn check_target(&self, target: &Mesh) -> Result<()> {
        if (self.faces, self.vertices) == (target.triangles.len(), target.positions.len()) {
            return Ok(());
        }
        Err(RenderError::Throughput {
            what: format!(
                "computed for a target of {} faces and {} vertices, used with one of {} and {}",
                self.faces,
                self.vertices,
                target.triangles.len(),
                target.positions.len()
            ),
            fix: "compute the throughput from this rig's optics scene (Throughput::compute)".into(),
        })
    }
}

/// A uniform 3D grid of cells `cell` mm wide over a set of points: each cell's point ids,
/// stored contiguously (`start[c]..start[c + 1]` into `ids`).
#[derive(Debug, Clone)]
struct Grid {
    origin: DVec3,
    cell: f64,
    dims: [usize; 3],
    start: Vec<u32>,
    ids: Vec<u32>,
}

impl Grid {
    fn new(points: &[DVec3], cell: f64) -> Grid {
        let (lo, hi) = points
            .iter()
            .fold((DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)), |(l, h), p| (l.min(*p), h.max(*p)));
        let (lo, hi) = if points.is_empty() { (DVec3::ZERO, DVec3::ZERO) } else { (lo, hi) };
        // At most ~4M cells: coarser cells for a huge scene (still correct, only slower).
        let mut cell = cell;
        let dims = loop {
            let d = ((hi - lo) / cell).floor().as_uvec3();
            let dims = [d.x as usize + 1, d.y as usize + 1, d.z as usize + 1];
            if dims.iter().product::<usize>() <= 1 << 22 {
                break dims;
            }
            cell *= 2.0;
        };
        let mut grid = Grid { origin: lo, cell, dims, start: vec![0; dims.iter().product::<usize>() + 1], ids: vec![] };
        let cells: Vec<usize> = points.iter().map(|p| grid.cell_of(*p).unwrap_or(0)).collect();
        for &c in &cells {
            grid.start[c + 1] += 1;
        }
        for c in 0..grid.start.len() - 1 {
            grid.start[c + 1] += grid.start[c];
        }
        let mut fill = grid.start.clone();
        grid.ids = vec![0; points.len()];
        for (k, &c) in cells.iter().enumerate() {
            grid.ids[fill[c] as usize] = k as u32;
            fill[c] += 1;
        }
        grid
    }

    fn coords(&self, p: DVec3) -> [i64; 3] {
        let c = ((p - self.origin) / self.cell).floor();
        [c.x as i64, c.y as i64, c.z as i64]
    }

    fn cell_of(&self, p: DVec3) -> Option<usize> {
        let c = self.coords(p);
        let inside = (0..3).all(|i| c[i] >= 0 && (c[i] as usize) < self.dims[i]);
        inside.then(|| (c[2] as usize * self.dims[1] + c[1] as usize) * self.dims[0] + c[0] as usize)
    }

    /// Call `f` on every point in the 3 x 3 x 3 cells around `p`.
    fn around(&self, p: DVec3, mut f: impl FnMut(usize)) {
        let c = self.coords(p);
        let range = |i: usize| (c[i] - 1).max(0)..=(c[i] + 1).min(self.dims[i] as i64 - 1);
        for z in range(2) {
            for y in range(1) {
                for x in range(0) {
                    let cell = (z as usize * self.dims[1] + y as usize) * self.dims[0] + x as usize;
                    for &k in &self.ids[self.start[cell] as usize..self.start[cell + 1] as usize] {
                        f(k as usize);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_finds_every_point_near_a_query() {
        let pts: Vec<DVec3> =
            (0..500).map(|i| DVec3::new((i * 37 % 101) as f64, (i * 53 % 89) as f64, (i % 7) as f64 * 3.0)).collect();
        let grid = Grid::new(&pts, 4.0);
        for q in [DVec3::new(10.0, 20.0, 3.0), DVec3::new(99.0, 0.5, 18.0), DVec3::new(-3.0, 50.0, 9.0)] {
            let mut found = vec![];
            grid.around(q, |k| found.push(k));
            // Every point within one cell size is among the candidates (brute force).
            for (k, p) in pts.iter().enumerate() {
                if (*p - q).length() < 4.0 {
                    assert!(found.contains(&k), "{q} misses {p}");
                }
            }
        }
    }
}
