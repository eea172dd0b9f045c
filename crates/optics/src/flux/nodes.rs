//! Eq. 1, 3 and 4 evaluated exactly at the nodes and interpolated bilinearly to every hole
//! ([`compute_fluxes`]).
//!
//! The inner loop runs over (node, element) pairs: [`pair_terms`] gives Eq. 1 and 2 for a pair
//! (with the visibility from the node's direction raster), and [`node_flux`] adds up the
//! stray classes that meet the target and the converging part. Elements are held in
//! structure-of-arrays f32 form ([`Elements`]) for that loop. The forward deposit
//! ([`crate::target_appearance`]) walks the same nodes and pairs.

use glam::{DVec2, DVec3};
use rayon::prelude::*;

use super::raster::DirectionRaster;
use super::scene::{FluxConfig, Scene};
use crate::holes::HoleGrid;
use crate::layer::PlateOptics;
use crate::{Progress, Result};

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
        let hole_area = scene.holes().hole_area();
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
        let a0 = holes.a_min();
        let b0 = (holes.a_min()..=holes.a_max()).map(|a| holes.row_range(a).start).min().unwrap_or(0);
        let b_max = (holes.a_min()..=holes.a_max()).map(|a| holes.row_range(a).end - 1).max().unwrap_or(0);
        let na = ((holes.a_max() - a0) / g + 2) as usize;
        let nb = ((b_max - b0) / g + 2) as usize;
        let mut need = vec![false; na * nb];
        for a in holes.a_min()..=holes.a_max() {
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
    (Nodes::new(scene.holes(), config.node_stride).active.len(), scene.active_elements().len())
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
    let nodes = Nodes::new(scene.holes(), config.node_stride);
    let values = node_values(scene, &els, &nodes, config, progress);
    Ok(interpolate(scene, &nodes, &values, radiances.len()))
}

/// [`node_flux`] at every active node, in parallel over chunks of nodes: `2 * sets` values per
/// node, in `nodes.active` order.
fn node_values(scene: &Scene, els: &Elements, nodes: &Nodes, config: &FluxConfig, progress: &dyn Progress) -> Vec<f64> {
    let sets = els.sets;
    progress.start(nodes.active.len() as u64);
    nodes
        .active
        .par_chunks(64)
        .flat_map_iter(|chunk| {
            let mut scratch = Vec::new();
            let mut out = Vec::with_capacity(chunk.len() * 2 * sets);
            for &(i, j) in chunk {
                let a = nodes.a0 + nodes.stride * i as i32;
                let b = nodes.b0 + nodes.stride * j as i32;
                let h = scene.holes().cell_center(a as f64, b as f64);
                out.extend(node_flux(scene, els, h, config, &mut scratch));
            }
            progress.advance(chunk.len() as u64);
            out
        })
        .collect()
}

/// The node values (from [`node_values`]) interpolated bilinearly to every hole, one
/// [`HoleFlux`] per radiance set.
fn interpolate(scene: &Scene, nodes: &Nodes, values: &[f64], sets: usize) -> Vec<HoleFlux> {
    // Node values on the full node grid.
    let mut grid = vec![0f64; nodes.na * nodes.nb * 2 * sets];
    for (n, &(i, j)) in nodes.active.iter().enumerate() {
        let dst = (i as usize * nodes.nb + j as usize) * 2 * sets;
        grid[dst..dst + 2 * sets].copy_from_slice(&values[n * 2 * sets..(n + 1) * 2 * sets]);
    }
    // Bilinear interpolation to every hole.
    let nh = scene.holes().len();
    let mut result: Vec<HoleFlux> =
        (0..sets).map(|_| HoleFlux { stray: vec![0.0; nh], converging: vec![0.0; nh] }).collect();
    nodes.for_each_hole(scene.holes(), |id, corners| {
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
    result
}

impl Nodes {
    /// Call `f(hole id, [(node grid index, bilinear weight); 4])` for every hole, in id order.
    fn for_each_hole(&self, holes: &HoleGrid, mut f: impl FnMut(usize, [(usize, f64); 4])) {
        let g = self.stride as f64;
        let mut id = 0usize;
        for a in holes.a_min()..=holes.a_max() {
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
    nodes.for_each_hole(scene.holes(), |id, corners| {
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
    let o = &scene.optics();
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
    if !scene.is_convex() && pz > raster.nearest_depth_bound(-gx, -gy) + tol {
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
    let raster = DirectionRaster::new(scene.target(), scene.watertight(), h, config.direction_raster, scratch);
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
