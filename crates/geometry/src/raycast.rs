//! Ray casting against a triangle mesh, accelerated by the `bvh` crate's bounding volume
//! hierarchy. Exact triangle tests (Moller-Trumbore) in f64.

use bvh::aabb::{Aabb as BvhAabb, Bounded};
use bvh::bounding_hierarchy::BHShape;
use bvh::bvh::Bvh;
use bvh::ray::Ray;
use glam::DVec3;
use nalgebra::{Point3, Vector3};

use crate::Mesh;

struct Tri {
    corners: [DVec3; 3],
    index: u32,
    node: usize,
}

impl Bounded<f64, 3> for Tri {
    fn aabb(&self) -> BvhAabb<f64, 3> {
        let [a, b, c] = self.corners;
        let lo = a.min(b).min(c);
        let hi = a.max(b).max(c);
        BvhAabb::with_bounds(Point3::new(lo.x, lo.y, lo.z), Point3::new(hi.x, hi.y, hi.z))
    }
}

impl BHShape<f64, 3> for Tri {
    fn set_bh_node_index(&mut self, index: usize) {
        self.node = index;
    }
    fn bh_node_index(&self) -> usize {
        self.node
    }
}

/// A ray hit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Ray parameter: the hit is at `origin + t * dir`.
    pub t: f64,
    /// The triangle hit.
    pub triangle: u32,
}

/// A mesh prepared for ray casting.
pub struct RayCaster {
    tris: Vec<Tri>,
    bvh: Bvh<f64, 3>,
}

impl std::fmt::Debug for RayCaster {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RayCaster").field("triangles", &self.tris.len()).finish()
    }
}

impl RayCaster {
    /// Build the hierarchy over `mesh`'s triangles.
    pub fn new(mesh: &Mesh) -> Self {
        let mut tris: Vec<Tri> =
            (0..mesh.triangles.len()).map(|t| Tri { corners: mesh.corners(t), index: t as u32, node: 0 }).collect();
        let bvh = Bvh::build(&mut tris);
        Self { tris, bvh }
    }

    /// The nearest hit with `t` in `(t_min, t_max)`, on a triangle other than `skip`.
    pub fn first_hit(&self, origin: DVec3, dir: DVec3, t_min: f64, t_max: f64, skip: Option<u32>) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        self.for_candidates(origin, dir, |i, tri| {
            if Some(i) == skip {
                return false;
            }
            if let Some(t) = intersect(origin, dir, tri)
                && t > t_min
                && t < t_max
                && best.is_none_or(|b| t < b.t)
            {
                best = Some(Hit { t, triangle: i });
            }
            false
        });
        best
    }

    /// Whether any triangle other than `skip` is hit with `t` in `(t_min, t_max)`.
    pub fn any_hit(&self, origin: DVec3, dir: DVec3, t_min: f64, t_max: f64, skip: Option<u32>) -> bool {
        let mut hit = false;
        self.for_candidates(origin, dir, |i, tri| {
            if Some(i) != skip && intersect(origin, dir, tri).is_some_and(|t| t > t_min && t < t_max) {
                hit = true;
            }
            hit
        });
        hit
    }

    /// Call `f` on every triangle whose box the ray crosses, until it returns true.
    fn for_candidates(&self, origin: DVec3, dir: DVec3, mut f: impl FnMut(u32, &[DVec3; 3]) -> bool) {
        // A zero direction component makes the slab test compute 0 * inf = NaN for a ray that
        // starts exactly on a box face (a ray along -z at y = 0 over a mesh symmetric in y), and
        // the box is wrongly skipped. A tilt of 1e-12 for the box test only avoids it; the
        // triangle test uses the true direction.
        let tiny = 1e-12 * dir.length().max(f64::MIN_POSITIVE);
        let nudge = |c: f64| if c == 0.0 { tiny } else { c };
        let ray =
            Ray::new(Point3::new(origin.x, origin.y, origin.z), Vector3::new(nudge(dir.x), nudge(dir.y), nudge(dir.z)));
        for tri in self.bvh.traverse_iterator(&ray, &self.tris) {
            if f(tri.index, &tri.corners) {
                return;
            }
        }
    }
}

/// Moller-Trumbore, two-sided. Returns the ray parameter.
fn intersect(o: DVec3, d: DVec3, [a, b, c]: &[DVec3; 3]) -> Option<f64> {
    let e1 = *b - *a;
    let e2 = *c - *a;
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-14 * e1.length_squared().max(e2.length_squared()) * d.length() {
        return None;
    }
    let inv = 1.0 / det;
    let s = o - *a;
    // A hair of tolerance on the barycentric bounds, so that a ray along a shared edge cannot
    // slip between the two triangles through rounding.
    const EPS: f64 = 1e-9;
    let u = s.dot(p) * inv;
    if !(-EPS..=1.0 + EPS).contains(&u) {
        return None;
    }
    let q = s.cross(e1);
    let v = d.dot(q) * inv;
    if v < -EPS || u + v > 1.0 + EPS {
        return None;
    }
    Some(e2.dot(q) * inv)
}

/// The first surface of `mesh` under plate point `(x, y)`, looking along the plate normal from
/// above the mesh (the surface the plate sees there): the point, its face's unit normal turned
/// toward the plate (+z), and the face. `caster` is `mesh`'s.
pub fn surface_under(caster: &RayCaster, mesh: &Mesh, x: f64, y: f64) -> Option<(DVec3, DVec3, u32)> {
    let top = mesh.aabb()?.max.z + 1.0;
    let hit = caster.first_hit(DVec3::new(x, y, top), DVec3::NEG_Z, 0.0, f64::INFINITY, None)?;
    let n = mesh.cross(hit.triangle as usize).normalize_or(DVec3::Z);
    Some((DVec3::new(x, y, top - hit.t), if n.z < 0.0 { -n } else { n }, hit.triangle))
}

/// The surface of `mesh` the plate sees, on a `step_mm` grid across the plate from the corner
/// of the mesh's bounding box: [`surface_under`] at each node that has a surface, row by row.
/// What studies and scripts spread their points over.
pub fn surface_grid(mesh: &Mesh, step_mm: f64) -> Vec<(DVec3, DVec3, u32)> {
    let Some(bb) = mesh.aabb() else { return Vec::new() };
    if !(step_mm.is_finite() && step_mm > 0.0) {
        return Vec::new();
    }
    let caster = RayCaster::new(mesh);
    let (nx, ny) = ((bb.size().x / step_mm) as usize, (bb.size().y / step_mm) as usize);
    (0..=ny)
        .flat_map(|j| (0..=nx).map(move |i| (bb.min.x + i as f64 * step_mm, bb.min.y + j as f64 * step_mm)))
        .filter_map(|(x, y)| surface_under(&caster, mesh, x, y))
        .collect()
}
