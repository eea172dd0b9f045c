//! Eq. 1, 3 and 4 for every hole: how much converging and how much stray light each hole passes.
//!
//! **The accelerated evaluation.** The fluxes are smooth functions of a hole's position (a sum
//! over thousands of elements of smooth terms and of edges that fall elsewhere for each element),
//! so they are evaluated exactly at *nodes*, every `node_stride` holes along both lattice axes,
//! and interpolated bilinearly to every hole. At a node `H`, everything that depends on the
//! target's shape is answered by one small raster: the target seen from `H` through the plate
//! plane (gnomonic coordinates `(X - H)_xy / -X_z`), holding for each direction the depth of the
//! nearest target surface. Because the proxy is the mirror of the target, the same raster is the
//! proxy seen from `H` upward. Then for proxy element `P`, with `g = (H - P)_xy / P_z`:
//! - the stray ray that neither layer deflects leaves along `H - P` and hits the target iff the
//!   raster is covered at `g`; one deflected by the top layer only (its component along
//!   `e_t = (1, 1)/sqrt 2` flipped) iff covered at `R_t g = (-g_y, -g_x)`; by the bottom layer
//!   only iff covered at `R_b g = (g_y, g_x)` (the alphas of Eq. 3);
//! - `P` sees `H` (Eq. 1's visibility) iff no proxy surface is nearer to the plate along the
//!   direction `-g` by more than `occlusion_tolerance_mm` (skipped, exactly, for convex proxies).
//!
//! The converging ray from `H` reaches the mirror point of `P`, and by the symmetry its path is
//! free exactly when `P` sees `H`.
//!
//! [`compute_fluxes_brute_force`] evaluates every hole directly with ray casting against the
//! meshes (`geometry::RayCaster`) and is the reference the tests hold the fast path to.
//!
//! Holes lie in the plate's mid-plane (the plate's 5.3 mm thickness is small against the
//! distances to the objects). Eq. 1 uses the hole's solid angle `w^2 |cos| / d^2`.

use geometry::{Element, Mesh, Plate, RayCaster, sample_surface};
use glam::{DVec2, DVec3};
use rayon::prelude::*;

use crate::holes::HoleGrid;
use crate::layer::{PathClass, PlateOptics, exit_direction};
use crate::{OpticsError, Progress, Result};

/// Resolution and acceleration settings.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FluxConfig {
    /// Largest surface element (longest edge, mm): the paper's setup uses at most 2 mm.
    pub element_mm: f64,
    /// Nodes every this many holes along each lattice axis (1 = every hole exactly).
    pub node_stride: usize,
    /// Pixels along the longer side of the per-node direction raster.
    pub direction_raster: usize,
    /// A proxy surface must be nearer to the plate by more than this to occlude (mm).
    pub occlusion_tolerance_mm: f64,
}

impl Default for FluxConfig {
    fn default() -> Self {
        Self { element_mm: 2.0, node_stride: 4, direction_raster: 128, occlusion_tolerance_mm: 1.0 }
    }
}

impl FluxConfig {
    /// Settings for interactive previews: elements of 8 mm, nodes every 32 holes (16 mm on the
    /// paper's plate), a 48-pixel direction raster. What it loses: detail finer than 8 mm on
    /// the target, and the plate's structure finer than 16 mm, so stray images and soft shadows
    /// are smoothed and slightly misplaced. Energy stays that of Eq. 3 and 4 for the radiance
    /// the elements sample, but a content image is sampled every 8 mm: the astronaut's total
    /// light differs by 0.8 % on the paper's 200 mm plane and by 10 % on a 50 mm square.
    pub fn preview() -> FluxConfig {
        FluxConfig { element_mm: 8.0, node_stride: 32, direction_raster: 48, occlusion_tolerance_mm: 1.0 }
    }

    /// Check the values.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &str, value: String, fix: &str| OpticsError::InvalidValue {
            field: format!("flux.{field}"),
            value,
            fix: fix.into(),
        };
        if !(self.element_mm.is_finite() && self.element_mm > 0.0) {
            return Err(bad("element_mm", self.element_mm.to_string(), "must be a length > 0 mm (2 in the paper)"));
        }
        if self.node_stride == 0 || self.node_stride > 64 {
            return Err(bad("node_stride", self.node_stride.to_string(), "must lie in 1..=64 (1 = every hole)"));
        }
        if !(8..=4096).contains(&self.direction_raster) {
            return Err(bad("direction_raster", self.direction_raster.to_string(), "must lie in 8..=4096"));
        }
        if !(self.occlusion_tolerance_mm.is_finite() && self.occlusion_tolerance_mm >= 0.0) {
            return Err(bad("occlusion_tolerance_mm", self.occlusion_tolerance_mm.to_string(), "must be >= 0 mm"));
        }
        Ok(())
    }
}

/// Stray and converging flux of every hole (indexed by hole id), for one radiance.
#[derive(Debug, Clone, PartialEq)]
pub struct HoleFlux {
    /// `Phi_s(i)` (Eq. 3), in units of radiance x mm^2 x sr.
    pub stray: Vec<f32>,
    /// `Phi_c(i)` (Eq. 4).
    pub converging: Vec<f32>,
}

impl HoleFlux {
    /// Sum of the stray flux.
    pub fn stray_sum(&self) -> f64 {
        self.stray.iter().map(|&v| v as f64).sum()
    }
    /// Sum of the converging flux.
    pub fn converging_sum(&self) -> f64 {
        self.converging.iter().map(|&v| v as f64).sum()
    }
}

/// A rig prepared for the flux computation.
#[derive(Debug)]
pub struct Scene {
    /// The plate.
    pub plate: Plate,
    /// Its optics.
    pub optics: PlateOptics,
    /// Its holes.
    pub holes: HoleGrid,
    /// The target as placed (z < 0).
    pub target: Mesh,
    /// Surface elements of the target; proxy element k is the mirror of target element k.
    pub target_elements: Vec<Element>,
    /// Whether the target is closed (only triangles facing a viewpoint can be nearest).
    watertight: bool,
    /// Whether the target is convex (no self-occlusion at all).
    convex: bool,
}

impl Scene {
    /// Prepare a scene. The target must lie wholly under the plate.
    pub fn new(plate: Plate, optics: PlateOptics, target: Mesh, config: &FluxConfig) -> Result<Scene> {
        plate.validate()?;
        target.validate("target")?;
        optics.validate()?;
        config.validate()?;
        let max_z = target.aabb().map_or(f64::NAN, |b| b.max.z);
        if max_z.is_nan() || max_z >= -0.5 * plate.thickness_mm {
            return Err(OpticsError::TargetCrossesPlate { max_z_mm: max_z });
        }
        // Bound the work before sampling: a mesh in the wrong unit would ask for billions.
        let estimate = target.area() / (config.element_mm * config.element_mm);
        if estimate > MAX_ELEMENTS {
            return Err(OpticsError::InvalidValue {
                field: "flux.element_mm".into(),
                value: config.element_mm.to_string(),
                fix: format!(
                    "splits the target ({:.0} mm^2) into about {estimate:.2e} elements, more than {MAX_ELEMENTS:.0e}; use larger elements (the paper: 2 mm) or check that the mesh is in millimetres",
                    target.area()
                ),
            });
        }
        let target_elements = sample_surface(&target, config.element_mm);
        let watertight = target.topology().is_watertight();
        let convex = watertight && is_convex(&target);
        let scene = Scene { holes: HoleGrid::new(&plate), plate, optics, target, target_elements, watertight, convex };
        if scene.active_elements().is_empty() {
            return Err(OpticsError::NothingSeesThePlate { elements: scene.target_elements.len() });
        }
        Ok(scene)
    }

    /// A typed error unless `open` (if given) has one entry per hole.
    pub(crate) fn check_mask(&self, open: Option<&[bool]>) -> Result<()> {
        match open {
            Some(o) if o.len() != self.holes.len() => Err(OpticsError::InvalidValue {
                field: "mask".into(),
                value: format!("{} holes", o.len()),
                fix: format!("the mask must have one entry per hole of the plate ({})", self.holes.len()),
            }),
            _ => Ok(()),
        }
    }

    /// Whether the target is convex (then the proxy cannot shadow itself).
    pub fn is_convex(&self) -> bool {
        self.convex
    }

    /// Whether the target is closed.
    pub fn watertight(&self) -> bool {
        self.watertight
    }

    /// Proxy element `k`: the mirror of target element `k`.
    pub fn proxy_element(&self, k: usize) -> Element {
        let e = self.target_elements[k];
        Element {
            center: DVec3::new(e.center.x, e.center.y, -e.center.z),
            normal: DVec3::new(e.normal.x, e.normal.y, -e.normal.z),
            ..e
        }
    }

    /// Indices of the proxy elements that face some part of the plate (the others send nothing).
    pub fn active_elements(&self) -> Vec<usize> {
        let [hx, hy] = self.plate.half_size();
        let corners =
            [DVec3::new(-hx, -hy, 0.0), DVec3::new(hx, -hy, 0.0), DVec3::new(hx, hy, 0.0), DVec3::new(-hx, hy, 0.0)];
        (0..self.target_elements.len())
            .filter(|&k| {
                let e = self.proxy_element(k);
                corners.iter().any(|c| (*c - e.center).dot(e.normal) > 0.0)
            })
            .collect()
    }

    fn check_radiances(&self, radiances: &[Vec<f32>]) -> Result<()> {
        for (set, r) in radiances.iter().enumerate() {
            if r.len() != self.target_elements.len() {
                return Err(OpticsError::RadianceLength { set, got: r.len(), expected: self.target_elements.len() });
            }
        }
        Ok(())
    }
}

/// The most surface elements a scene may have.
pub const MAX_ELEMENTS: f64 = 2.0e6;

/// All vertices on the inner side of every face plane (within a small tolerance). Meshes too big
/// to test cheaply count as non-convex (the occlusion test then runs: correct, only slower).
fn is_convex(mesh: &Mesh) -> bool {
    if mesh.triangles.len() as f64 * mesh.positions.len() as f64 > 5.0e7 {
        return false;
    }
    let scale = mesh.aabb().map(|b| b.size().length()).unwrap_or(1.0);
    (0..mesh.triangles.len()).all(|t| {
        let n = mesh.cross(t).normalize_or_zero();
        let a = mesh.corners(t)[0];
        mesh.positions.iter().all(|p| (*p - a).dot(n) <= 1e-9 * scale)
    })
}

/// Proxy elements in structure-of-arrays form for the inner loop (f32: positions to 1e-5 mm).
pub(crate) struct Elements {
    pub(crate) px: Vec<f32>,
    pub(crate) py: Vec<f32>,
    pub(crate) pz: Vec<f32>,
    inv_pz: Vec<f32>,
    nx: Vec<f32>,
    ny: Vec<f32>,
    nz: Vec<f32>,
    /// Element area times hole area.
    aw: Vec<f32>,
    /// Radiance, element-major: `l[k * sets + j]`.
    pub(crate) l: Vec<f32>,
    sets: usize,
}

impl Elements {
    pub(crate) fn new(scene: &Scene, radiances: &[Vec<f32>]) -> Self {
        let active = scene.active_elements();
        let sets = radiances.len();
        let hole_area = scene.holes.hole_area();
        let mut e = Elements {
            px: Vec::with_capacity(active.len()),
            py: Vec::with_capacity(active.len()),
            pz: Vec::with_capacity(active.len()),
            inv_pz: Vec::with_capacity(active.len()),
            nx: Vec::with_capacity(active.len()),
            ny: Vec::with_capacity(active.len()),
            nz: Vec::with_capacity(active.len()),
            aw: Vec::with_capacity(active.len()),
            l: Vec::with_capacity(active.len() * sets),
            sets,
        };
        for &k in &active {
            let p = scene.proxy_element(k);
            e.px.push(p.center.x as f32);
            e.py.push(p.center.y as f32);
            e.pz.push(p.center.z as f32);
            e.inv_pz.push((1.0 / p.center.z) as f32);
            e.nx.push(p.normal.x as f32);
            e.ny.push(p.normal.y as f32);
            e.nz.push(p.normal.z as f32);
            e.aw.push((p.area * hole_area) as f32);
            e.l.extend(radiances.iter().map(|r| r[k]));
        }
        e
    }
}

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
    pub(crate) fn new(target: &Mesh, watertight: bool, h: DVec2, resolution: usize, scratch: &mut Vec<DVec3>) -> Self {
        // Gnomonic coordinates and depth of every vertex.
        scratch.clear();
        scratch.extend(target.positions.iter().map(|x| {
            let d = -x.z;
            DVec3::new((x.x - h.x) / d, (x.y - h.y) / d, d)
        }));
        let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
        for v in scratch.iter() {
            lo = lo.min(v.truncate());
            hi = hi.max(v.truncate());
        }
        let size = (hi - lo).max(DVec2::splat(1e-12));
        let cell = size.max_element() / resolution as f64;
        let nx = ((size.x / cell).ceil() as usize).clamp(1, resolution);
        let ny = ((size.y / cell).ceil() as usize).clamp(1, resolution);
        let mut r = DirectionRaster {
            g0: lo,
            inv_cell: 1.0 / cell,
            nx,
            ny,
            depth: vec![f32::INFINITY; nx * ny],
            g0f: [lo.x as f32, lo.y as f32],
            inv_cell_f: (1.0 / cell) as f32,
        };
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
    fn covered(&self, gx: f32, gy: f32) -> bool {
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
    fn nearest_depth_bound(&self, gx: f32, gy: f32) -> f32 {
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

/// The nodes: lattice points every `stride` holes that some hole interpolates from.
pub(crate) struct Nodes {
    pub(crate) a0: i32,
    pub(crate) b0: i32,
    pub(crate) stride: i32,
    na: usize,
    nb: usize,
    /// `(i, j)` of every node some hole needs.
    pub(crate) active: Vec<(u32, u32)>,
}

impl Nodes {
    pub(crate) fn new(holes: &HoleGrid, stride: usize) -> Self {
        let g = stride as i32;
        let a0 = holes.a_min;
        let b0 = (holes.a_min..=holes.a_max()).map(|a| holes.row_range(a).start).min().unwrap_or(0);
        let b_max = (holes.a_min..=holes.a_max()).map(|a| holes.row_range(a).end - 1).max().unwrap_or(0);
        let na = ((holes.a_max() - a0) / g + 2) as usize;
        let nb = ((b_max - b0) / g + 2) as usize;
        let mut need = vec![false; na * nb];
        for a in holes.a_min..=holes.a_max() {
            let r = holes.row_range(a);
            if r.is_empty() {
                continue;
            }
            let i0 = ((a - a0) / g) as usize;
            let i1 = if (a - a0) % g == 0 { i0 } else { i0 + 1 };
            let j0 = ((r.start - b0) / g) as usize;
            let j1 = ((r.end - 1 - b0 + g - 1) / g) as usize;
            for i in i0..=i1 {
                for j in j0..=j1 {
                    need[i * nb + j] = true;
                }
            }
        }
        let active = (0..na * nb).filter(|&n| need[n]).map(|n| ((n / nb) as u32, (n % nb) as u32)).collect();
        Nodes { a0, b0, stride: g, na, nb, active }
    }
}

/// The work [`compute_fluxes`] does for a scene: `(nodes evaluated, active elements)`; their
/// product is the number of node x element pairs.
pub fn flux_workload(scene: &Scene, config: &FluxConfig) -> (usize, usize) {
    (Nodes::new(&scene.holes, config.node_stride).active.len(), scene.active_elements().len())
}

/// The stray and converging flux of every hole, for each radiance set (`radiances[j][k]` is the
/// radiance of target/proxy element `k` in set `j`, see [`crate::element_radiance`]).
pub fn compute_fluxes(
    scene: &Scene,
    radiances: &[Vec<f32>],
    config: &FluxConfig,
    progress: &dyn Progress,
) -> Result<Vec<HoleFlux>> {
    config.validate()?;
    scene.check_radiances(radiances)?;
    let els = Elements::new(scene, radiances);
    let nodes = Nodes::new(&scene.holes, config.node_stride);
    let sets = radiances.len();
    progress.start(nodes.active.len() as u64);
    let values: Vec<f64> = nodes
        .active
        .par_chunks(64)
        .flat_map_iter(|chunk| {
            let mut scratch = Vec::new();
            let mut out = Vec::with_capacity(chunk.len() * 2 * sets);
            for &(i, j) in chunk {
                let a = nodes.a0 + nodes.stride * i as i32;
                let b = nodes.b0 + nodes.stride * j as i32;
                let h = scene.holes.cell_center(a as f64, b as f64);
                out.extend(node_flux(scene, &els, h, config, &mut scratch));
            }
            progress.advance(chunk.len() as u64);
            out
        })
        .collect();
    // Node values on the full node grid.
    let mut grid = vec![0f64; nodes.na * nodes.nb * 2 * sets];
    for (n, &(i, j)) in nodes.active.iter().enumerate() {
        let dst = (i as usize * nodes.nb + j as usize) * 2 * sets;
        grid[dst..dst + 2 * sets].copy_from_slice(&values[n * 2 * sets..(n + 1) * 2 * sets]);
    }
    // Bilinear interpolation to every hole.
    let nh = scene.holes.len();
    let mut result: Vec<HoleFlux> =
        (0..sets).map(|_| HoleFlux { stray: vec![0.0; nh], converging: vec![0.0; nh] }).collect();
    nodes.for_each_hole(&scene.holes, |id, corners| {
        for q in 0..2 * sets {
            let v: f64 = corners.iter().map(|&(n, w)| w * grid[n * 2 * sets + q]).sum();
            let set = &mut result[q / 2];
            if q % 2 == 0 {
                set.stray[id] = v as f32;
            } else {
                set.converging[id] = v as f32;
            }
        }
    });
    Ok(result)
}

impl Nodes {
    /// Call `f(hole id, [(node grid index, bilinear weight); 4])` for every hole, in id order.
    fn for_each_hole(&self, holes: &HoleGrid, mut f: impl FnMut(usize, [(usize, f64); 4])) {
        let g = self.stride as f64;
        let mut id = 0usize;
        for a in holes.a_min..=holes.a_max() {
            let fa = (a - self.a0) as f64 / g;
            let i0 = fa.floor() as usize;
            let ta = fa - i0 as f64;
            let i1 = (i0 + 1).min(self.na - 1);
            for b in holes.row_range(a) {
                let fb = (b - self.b0) as f64 / g;
                let j0 = fb.floor() as usize;
                let tb = fb - j0 as f64;
                let j1 = (j0 + 1).min(self.nb - 1);
                f(
                    id,
                    [
                        (i0 * self.nb + j0, (1.0 - ta) * (1.0 - tb)),
                        (i0 * self.nb + j1, (1.0 - ta) * tb),
                        (i1 * self.nb + j0, ta * (1.0 - tb)),
                        (i1 * self.nb + j1, ta * tb),
                    ],
                );
                id += 1;
            }
        }
    }
}

/// For each active node (in `nodes.active` order), the sum over the open holes of the node's
/// bilinear weight: what one node value stands for in the sum over holes.
pub(crate) fn node_weights(scene: &Scene, nodes: &Nodes, open: Option<&[bool]>) -> Vec<f64> {
    let mut grid = vec![0f64; nodes.na * nodes.nb];
    nodes.for_each_hole(&scene.holes, |id, corners| {
        if open.is_none_or(|o| o[id]) {
            for (n, w) in corners {
                grid[n] += w;
            }
        }
    });
    nodes.active.iter().map(|&(i, j)| grid[i as usize * nodes.nb + j as usize]).collect()
}

/// The physics of one (node, element) pair.
pub(crate) struct PairTerms {
    /// Eq. 1 per unit radiance: element area x hole solid angle x outgoing cosine.
    pub(crate) geo: f64,
    /// `(top deflected, top straight, bottom deflected, bottom straight)` energy fractions.
    pub(crate) splits: (f64, f64, f64, f64),
    /// Gnomonic coordinate of the undeflected stray ray: `(H - P)_xy / P_z`.
    pub(crate) g: DVec2,
}

/// Eq. 1 and 2 for node `h` and active element `k`; `None` when the element faces away from the
/// node or the proxy hides it (Eq. 1's visibility).
#[inline(always)]
pub(crate) fn pair_terms(
    scene: &Scene,
    els: &Elements,
    raster: &DirectionRaster,
    h: DVec2,
    k: usize,
    tol: f32,
) -> Option<PairTerms> {
    let o = &scene.optics;
    let (hx, hy) = (h.x as f32, h.y as f32);
    let (dx, dy, pz) = (hx - els.px[k], hy - els.py[k], els.pz[k]);
    let d2 = dx * dx + dy * dy + pz * pz;
    let inv_d = 1.0 / d2.sqrt();
    let cos_out = (els.nx[k] * dx + els.ny[k] * dy - els.nz[k] * pz) * inv_d;
    if cos_out <= 0.0 {
        return None;
    }
    let ipz = els.inv_pz[k];
    let (gx, gy) = (dx * ipz, dy * ipz);
    if !scene.convex && pz > raster.nearest_depth_bound(-gx, -gy) + tol {
        return None;
    }
    let cos_in = pz * inv_d;
    let geo = els.aw[k] * cos_out * cos_in * inv_d * inv_d;
    let splits = gnomonic_splits(o, gx, gy, cos_in);
    Some(PairTerms { geo: geo as f64, splits, g: DVec2::new(gx as f64, gy as f64) })
}

/// Eq. 2 for a ray with gnomonic direction `(gx, gy)` (in-plane travel per unit of travel across
/// the plate) meeting the plate at `cos_in` to its normal: `(top deflected, top straight, bottom
/// deflected, bottom straight)`. The same for a ray and for its reverse, and for the four
/// path classes' directions (each keeps `|g . e_t|` and `|g . e_b|`).
#[inline(always)]
pub(crate) fn gnomonic_splits(o: &PlateOptics, gx: f32, gy: f32, cos_in: f32) -> (f64, f64, f64, f64) {
    // Projected incidence tangents, tan(phi) = |g . e| (inside the glass when refracting).
    let scale = if o.refractive_index != 1.0 {
        let n = o.refractive_index as f32;
        let sin2 = 1.0 - cos_in * cos_in;
        cos_in / (n * (1.0 - sin2 / (n * n)).max(1e-30).sqrt())
    } else {
        1.0
    };
    let k_q = (o.aspect() * std::f64::consts::FRAC_1_SQRT_2) as f32 * scale;
    let qt = k_q * (gx + gy).abs();
    let qb = k_q * (gx - gy).abs();
    if o.reflectance == 1.0 {
        let tri = |q: f32| 1.0 - ((q - 2.0 * (0.5 * q).floor()) - 1.0).abs();
        let (t, b) = (tri(qt), tri(qb));
        (t as f64, 1.0 - t as f64, b as f64, 1.0 - b as f64)
    } else {
        let (t, b) = (o.split(qt as f64), o.split(qb as f64));
        (t.deflected, t.straight, b.deflected, b.straight)
    }
}

/// `[stray_0, converging_0, stray_1, converging_1, ...]` at plate point `h`.
fn node_flux(scene: &Scene, els: &Elements, h: DVec2, config: &FluxConfig, scratch: &mut Vec<DVec3>) -> Vec<f64> {
    let raster = DirectionRaster::new(&scene.target, scene.watertight, h, config.direction_raster, scratch);
    let sets = els.sets;
    let mut acc = vec![0f64; 2 * sets];
    let tol = config.occlusion_tolerance_mm as f32;
    for k in 0..els.px.len() {
        let Some(p) = pair_terms(scene, els, &raster, h, k, tol) else { continue };
        let (td, ts, bd, bs) = p.splits;
        let (gx, gy) = (p.g.x as f32, p.g.y as f32);
        let mut stray = 0.0;
        if raster.covered(gx, gy) {
            stray += ts * bs;
        }
        if raster.covered(-gy, -gx) {
            stray += td * bs;
        }
        if raster.covered(gy, gx) {
            stray += ts * bd;
        }
        let (ws, wc) = (p.geo * stray, p.geo * td * bd);
        let l = &els.l[k * sets..(k + 1) * sets];
        for j in 0..sets {
            acc[2 * j] += ws * l[j] as f64;
            acc[2 * j + 1] += wc * l[j] as f64;
        }
    }
    acc
}

/// Eq. 1 without the visibility and the radiance: the flux per unit radiance from element `e`
/// (Lambertian) into a hole of area `hole_area` at plate point `h`: `s_k w^2 |cos_in| cos_out / d^2`.
pub fn element_hole_flux(e: &Element, h: DVec2, hole_area: f64) -> f64 {
    let d = DVec3::new(h.x, h.y, 0.0) - e.center;
    let dist2 = d.length_squared();
    let u = d / dist2.sqrt();
    let cos_out = u.dot(e.normal);
    if cos_out <= 0.0 {
        return 0.0;
    }
    e.area * hole_area * u.z.abs() / dist2 * cos_out
}

/// The reference: the holes `ids` evaluated directly, the alphas and the visibility by ray
/// casting against the target and the proxy meshes. Slow; for tests on reduced plates. The
/// result's vectors follow the order of `ids`.
pub fn compute_fluxes_brute_force(scene: &Scene, radiances: &[Vec<f32>], ids: &[usize]) -> Result<Vec<HoleFlux>> {
    scene.check_radiances(radiances)?;
    let target_rc = RayCaster::new(&scene.target);
    let proxy = geometry::proxy_of(&scene.target);
    let proxy_rc = RayCaster::new(&proxy);
    let active = scene.active_elements();
    let sets = radiances.len();
    let hole_area = scene.holes.hole_area();
    let per_hole: Vec<Vec<f64>> = ids
        .par_iter()
        .map(|&id| {
            let hp = scene.holes.position(id);
            let h = DVec3::new(hp.x, hp.y, 0.0);
            let mut acc = vec![0f64; 2 * sets];
            for &k in &active {
                let e = scene.proxy_element(k);
                let d = h - e.center;
                let dist2 = d.length_squared();
                let u = d / dist2.sqrt();
                let cos_out = u.dot(e.normal);
                if cos_out <= 0.0 {
                    continue;
                }
                // Eq. 1's visibility: the segment from the element to the hole is free of the proxy.
                if proxy_rc.any_hit(e.center, d, 1e-6, 1.0 - 1e-9, Some(e.triangle)) {
                    continue;
                }
                let phi = element_hole_flux(&e, hp, hole_area);
                let paths = scene.optics.paths(u);
                let hits = |c: PathClass| target_rc.any_hit(h, exit_direction(u, c), 0.0, f64::INFINITY, None);
                let stray = paths.neither * f64::from(u8::from(hits(PathClass::Neither)))
                    + paths.top_only * f64::from(u8::from(hits(PathClass::TopOnly)))
                    + paths.bottom_only * f64::from(u8::from(hits(PathClass::BottomOnly)));
                for j in 0..sets {
                    let l = radiances[j][k] as f64;
                    acc[2 * j] += phi * stray * l;
                    acc[2 * j + 1] += phi * paths.both * l;
                }
            }
            acc
        })
        .collect();
    Ok((0..sets)
        .map(|j| HoleFlux {
            stray: per_hole.iter().map(|v| v[2 * j] as f32).collect(),
            converging: per_hole.iter().map(|v| v[2 * j + 1] as f32).collect(),
        })
        .collect())
}
