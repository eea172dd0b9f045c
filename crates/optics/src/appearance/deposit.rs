//! The forward deposit: [`target_appearance`] walks the same (node, element) pairs as
//! [`crate::compute_fluxes`], so its energy is that of Eq. 3 and 4, and puts each pair's light
//! where it lands on the target: converging light on the mirror point of the proxy element,
//! each stray class where its ray meets the target (the per-node direction raster), shifted by
//! the offset of the layer that deflected it ([`layer_offsets`]). Rays the [`crate::Occluder`]
//! cuts deposit nothing; a mask weighs each node by the open holes it stands for.

use glam::{DVec2, DVec3};
use rayon::prelude::*;

use super::index::ElementIndex;
use crate::flux::{DirectionRaster, Elements, Nodes, node_weights};
use crate::holes::{E_BOTTOM, E_TOP};
use crate::{FluxConfig, Occluder, OpticsError, PlateOptics, Progress, Result, Scene};

/// The pieces that measure each element's catchment ([`ElementIndex::catchment`]) are at most
/// this fraction of the element size on a side.
const CATCHMENT_SPACING: f64 = 0.25;

/// Settings of [`target_appearance`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AppearanceConfig {
    /// The flux evaluation's settings (elements, nodes).
    pub flux: FluxConfig,
    /// Treat the plate as ideal: every ray deflected by both layers (no stray light).
    pub idealised: bool,
}

/// What the target shows: irradiance (flux per mm^2 of target surface, in units of radiance x
/// sr) on each target surface element.
#[derive(Debug, Clone, PartialEq)]
pub struct Appearance {
    /// Converging irradiance per target element (the thin-plate landing; see [`crate::Psf`] for
    /// the blur).
    pub converging: Vec<f32>,
    /// Stray irradiance per target element.
    pub stray: Vec<f32>,
    /// Converging flux that reached the target (sum of the deposits).
    pub converging_flux: f64,
    /// Stray flux that reached the target.
    pub stray_flux: f64,
}

impl Appearance {
    /// Converging plus stray irradiance per target element.
    pub fn total(&self) -> impl Iterator<Item = f64> + '_ {
        self.converging.iter().zip(&self.stray).map(|(c, s)| (c + s) as f64)
    }
}

/// The systematic offset of converging light: a ray deflected by both layers leaves the plate
/// displaced from where the thin-plate model (reflection in the mid-plane) puts it, because each
/// layer reflects about its own middle: along the top layer's normal `e_t` by `-L_t`, along the
/// bottom layer's `e_b` by `+L_b`, with `L = h (u . e) / |u_z|` the sideways travel through one
/// layer (inside the glass). So each in-plane component images as if the mirror plane were the
/// middle of its own layer: the real image is astigmatic, the two foci 2 h apart in depth.
pub fn converging_offset(optics: &PlateOptics, u: DVec3) -> DVec2 {
    let (top, bottom) = layer_offsets(optics, DVec2::new(u.x, u.y) / -u.z);
    top + bottom
}

/// The in-plane offsets `(-L_t e_t, +L_b e_b)` of [`converging_offset`] for the incoming
/// direction with gnomonic coordinate `g` (`u ~ (g_x, g_y, -1)`): a ray the top layer deflects
/// leaves shifted by the first, one the bottom layer deflects by the second (stray classes too).
pub fn layer_offsets(optics: &PlateOptics, g: DVec2) -> (DVec2, DVec2) {
    let u = DVec3::new(g.x, g.y, -1.0).normalize();
    let n = optics.refractive_index;
    let (ux, uy) = (u.x / n, u.y / n);
    let uz = (1.0 - ux * ux - uy * uy).max(1e-300).sqrt();
    let h = optics.mirror_height_mm;
    let lt = h * (ux * E_TOP.x + uy * E_TOP.y) / uz;
    let lb = h * (ux * E_BOTTOM.x + uy * E_BOTTOM.y) / uz;
    (-E_TOP * lt, E_BOTTOM * lb)
}

/// Simulate the target's irradiance for proxy radiance `radiance` (per element, as for
/// [`crate::compute_fluxes`]), through the holes with `open[i]` true (all when `None`), with an
/// optional occluder between the plate and the target.
pub fn target_appearance(
    scene: &Scene,
    radiance: &[f32],
    open: Option<&[bool]>,
    occluder: Option<&Occluder>,
    config: &AppearanceConfig,
    progress: &dyn Progress,
) -> Result<Appearance> {
    config.flux.validate()?;
    if radiance.len() != scene.target_elements().len() {
        return Err(OpticsError::RadianceLength {
            set: 0,
            got: radiance.len(),
            expected: scene.target_elements().len(),
        });
    }
    scene.check_mask(open)?;
    let active = scene.active_elements();
    let els = Elements::new(scene, std::slice::from_ref(&radiance.to_vec()));
    let index = ElementIndex::new(scene, config.flux.element_mm);
    let nodes = Nodes::new(scene.holes(), config.flux.node_stride);
    let weights = node_weights(scene, &nodes, open);
    let ctx = DepositContext { scene, els: &els, active: &active, occluder, config, index: &index };
    let (conv, stray) = ctx.deposit_nodes(&nodes, &weights, progress);
    // Converging flux lands on its own element (the source's mirror): per the element's area.
    // Stray flux lands on the element nearest its landing point: per that element's catchment.
    let converging = conv.iter().zip(scene.target_elements()).map(|(f, e)| (f / e.area) as f32).collect();
    let catchment = index.catchment(scene, CATCHMENT_SPACING * config.flux.element_mm);
    let stray_per_area = stray.iter().zip(&catchment).map(|(f, a)| (f / a) as f32).collect();
    Ok(Appearance {
        converging,
        stray: stray_per_area,
        converging_flux: conv.iter().sum(),
        stray_flux: stray.iter().sum(),
    })
}

/// Where a walk's deposits go: converging flux onto the element it images (the source's
/// own), stray flux from source element `from` onto element `onto`.
trait Deposit {
    fn converging(&mut self, element: usize, flux: f64);
    fn stray(&mut self, from: usize, onto: usize, flux: f64);
}

/// Flux per target element, converging and stray apart.
struct Totals {
    conv: Vec<f64>,
    stray: Vec<f64>,
}

impl Deposit for Totals {
    fn converging(&mut self, element: usize, flux: f64) {
        self.conv[element] += flux;
    }
    fn stray(&mut self, _from: usize, onto: usize, flux: f64) {
        self.stray[onto] += flux;
    }
}

/// Stray flux per (source group, target element): `flux[group * elements + onto]`.
struct GroupedStray<'a> {
    group: &'a [u32],
    elements: usize,
    flux: Vec<f32>,
}

impl Deposit for GroupedStray<'_> {
    fn converging(&mut self, _element: usize, _flux: f64) {}
    fn stray(&mut self, from: usize, onto: usize, flux: f64) {
        let g = self.group[from];
        if g != u32::MAX {
            self.flux[g as usize * self.elements + onto] += flux as f32;
        }
    }
}

/// The stray light's transport, grouped by source: for proxy radiance `radiance` (per element,
/// as for [`target_appearance`]) and a group per element (`u32::MAX`: left out), the stray
/// irradiance each group alone puts on each target element, row-major `[group][element]`
/// (`groups x elements` values). The walk is [`target_appearance`]'s, so the rows add up to its
/// `stray` for the elements in some group: a compensation that sees each group's light as one
/// unknown (a block of projector pixels) reads how much of it lands where.
///
/// Memory: `groups x elements` values per thread. Errors: as [`target_appearance`], and a
/// `group` slice of another length or with an entry `>= groups`.
pub fn stray_transport(
    scene: &Scene,
    radiance: &[f32],
    group: &[u32],
    groups: usize,
    open: Option<&[bool]>,
    config: &AppearanceConfig,
    progress: &dyn Progress,
) -> Result<Vec<f32>> {
    config.flux.validate()?;
    let ne = scene.target_elements().len();
    if radiance.len() != ne {
        return Err(OpticsError::RadianceLength { set: 0, got: radiance.len(), expected: ne });
    }
    if group.len() != ne {
        return Err(OpticsError::InvalidValue {
            field: "stray_transport group".into(),
            value: format!("{} entries", group.len()),
            fix: format!("give one group per target element ({ne})"),
        });
    }
    if let Some(g) = group.iter().find(|g| **g != u32::MAX && **g as usize >= groups) {
        return Err(OpticsError::InvalidValue {
            field: "stray_transport group".into(),
            value: g.to_string(),
            fix: format!("groups are numbered 0..{groups} (u32::MAX leaves an element out)"),
        });
    }
    scene.check_mask(open)?;
    let active = scene.active_elements();
    let els = Elements::new(scene, std::slice::from_ref(&radiance.to_vec()));
    let index = ElementIndex::new(scene, config.flux.element_mm);
    let nodes = Nodes::new(scene.holes(), config.flux.node_stride);
    let weights = node_weights(scene, &nodes, open);
    let ctx = DepositContext { scene, els: &els, active: &active, occluder: None, config, index: &index };
    // One accumulator per thread (not per rayon split): each is groups x elements.
    let threads = rayon::current_num_threads().max(1);
    let per = nodes.active.len().div_ceil(threads).max(1);
    progress.start(nodes.active.len() as u64);
    let parts: Vec<Vec<f32>> = nodes
        .active
        .par_chunks(per)
        .enumerate()
        .map(|(c, chunk)| {
            let mut sink = GroupedStray { group, elements: ne, flux: vec![0f32; groups * ne] };
            for (s, sub) in chunk.chunks(32).enumerate() {
                ctx.deposit_chunk(&nodes, &weights, c * per + s * 32, sub, &mut sink);
                progress.advance(sub.len() as u64);
            }
            sink.flux
        })
        .collect();
    let mut flux = vec![0f32; groups * ne];
    for part in parts {
        flux.iter_mut().zip(part).for_each(|(a, b)| *a += b);
    }
    // Flux to irradiance: per unit area of the receiving element's catchment (as
    // `target_appearance`'s stray).
    let catchment = index.catchment(scene, CATCHMENT_SPACING * config.flux.element_mm);
    for row in flux.chunks_mut(ne.max(1)) {
        for (v, a) in row.iter_mut().zip(&catchment) {
            *v = (*v as f64 / a) as f32;
        }
    }
    Ok(flux)
}

/// Two partial deposits `(converging, stray)` added up.
fn add_deposits((mut a, mut b): (Vec<f64>, Vec<f64>), (c, d): (Vec<f64>, Vec<f64>)) -> (Vec<f64>, Vec<f64>) {
    a.iter_mut().zip(&c).for_each(|(x, y)| *x += y);
    b.iter_mut().zip(&d).for_each(|(x, y)| *x += y);
    (a, b)
}

/// What every node's deposit reads: the scene, its active elements (in [`Elements`] form and
/// as target element ids), the occluder, the settings and the nearest-element index.
struct DepositContext<'a> {
    scene: &'a Scene,
    els: &'a Elements,
    active: &'a [usize],
    occluder: Option<&'a Occluder>,
    config: &'a AppearanceConfig,
    index: &'a ElementIndex,
}

impl DepositContext<'_> {
    /// Every node of positive weight (`weights` in `nodes.active` order) deposited, in
    /// parallel over chunks of nodes: `(converging, stray)` flux per target element.
    fn deposit_nodes(&self, nodes: &Nodes, weights: &[f64], progress: &dyn Progress) -> (Vec<f64>, Vec<f64>) {
        let ne = self.scene.target_elements().len();
        progress.start(nodes.active.len() as u64);
        nodes
            .active
            .par_chunks(32)
            .enumerate()
            .fold(
                || Totals { conv: vec![0f64; ne], stray: vec![0f64; ne] },
                |mut totals, (c, chunk)| {
                    self.deposit_chunk(nodes, weights, c * 32, chunk, &mut totals);
                    progress.advance(chunk.len() as u64);
                    totals
                },
            )
            .map(|t| (t.conv, t.stray))
            .reduce(|| (vec![0f64; ne], vec![0f64; ne]), add_deposits)
    }

    /// The nodes `chunk` (entries `first..` of `nodes.active`) deposited into `sink`.
    fn deposit_chunk(
        &self,
        nodes: &Nodes,
        weights: &[f64],
        first: usize,
        chunk: &[(u32, u32)],
        sink: &mut impl Deposit,
    ) {
        let mut scratch = Vec::new();
        for (n, &(i, j)) in chunk.iter().enumerate() {
            let weight = weights[first + n];
            if weight <= 0.0 {
                continue;
            }
            let a = nodes.a0 + nodes.stride * i as i32;
            let b = nodes.b0 + nodes.stride * j as i32;
            let h = self.scene.holes().cell_center(a as f64, b as f64);
            self.deposit_node(h, weight, &mut scratch, sink);
        }
    }

    /// One node's deposit: each active element's light through the plate point `h`, weighted by
    /// `weight` (the open holes the node stands for), handed to `sink`.
    fn deposit_node(&self, h: DVec2, weight: f64, scratch: &mut Vec<DVec3>, sink: &mut impl Deposit) {
        let scene = self.scene;
        let els = self.els;
        let raster =
            DirectionRaster::new(scene.target(), scene.watertight(), h, self.config.flux.direction_raster, scratch);
        let h3 = DVec3::new(h.x, h.y, 0.0);
        let tol = self.config.flux.occlusion_tolerance_mm as f32;
        // Whether the ray from h to `land` (under the plate) passes through the occluder.
        let gbox = self.occluder.map(|o| o.gnomonic_box(h));
        let blocked = |land: DVec3| -> bool {
            let Some(o) = self.occluder else { return false };
            if let Some(Some(b)) = gbox
                && !b.may_hit((DVec2::new(land.x, land.y) - h) / -land.z)
            {
                return false;
            }
            o.blocks(h3, land - h3)
        };
        for k in 0..els.px.len() {
            let Some(pair) = crate::flux::pair_terms(scene, els, &raster, h, k, tol) else { continue };
            let l = els.l[k] as f64 * weight;
            let target_k = self.active[k];
            let (td, ts, bd, bs) = if self.config.idealised { (1.0, 0.0, 1.0, 0.0) } else { pair.splits };
            // Converging: to the mirror point of the element, which is target element k.
            let e_conv = pair.geo * td * bd * l;
            if e_conv > 0.0 {
                let land = scene.target_elements()[target_k].center;
                if !blocked(land) {
                    sink.converging(target_k, e_conv);
                }
            }
            if self.config.idealised {
                continue;
            }
            // Stray: where each class's ray meets the target, leaving the plate shifted by the
            // offset of the layer that deflected it.
            let offsets = layer_offsets(&scene.optics(), pair.g);
            for (gc, frac, off) in stray_classes(pair.g, (td, ts, bd, bs), offsets) {
                if frac <= 0.0 {
                    continue;
                }
                let Some(d) = shifted_depth(&raster, gc, off) else { continue };
                let land = DVec3::new(h.x + off.x + gc.x * d, h.y + off.y + gc.y * d, -d);
                if blocked(land) {
                    continue;
                }
                if let Some(t) = self.index.nearest(scene, land) {
                    sink.stray(target_k, t, pair.geo * frac * l);
                }
            }
        }
    }
}

/// The three stray classes of a ray of forward gnomonic direction `g` (travel per unit depth
/// under the plate) with Eq. 2's `splits` (top deflected, top straight, bottom deflected, bottom
/// straight) and [`layer_offsets`] `(off_t, off_b)`: for neither, top only and bottom only,
/// the direction it continues in, its fraction, and the in-plane offset it leaves the plate with.
pub(crate) fn stray_classes(
    g: DVec2,
    (td, ts, bd, bs): (f64, f64, f64, f64),
    (off_t, off_b): (DVec2, DVec2),
) -> [(DVec2, f64, DVec2); 3] {
    [(g, ts * bs, DVec2::ZERO), (DVec2::new(-g.y, -g.x), td * bs, off_t), (DVec2::new(g.y, g.x), ts * bd, off_b)]
}

/// Where the three stray classes (neither, top only, bottom only) of the ray from proxy point `p`
/// through plate point `h` meet the target, as the simulation deposits them (from the per-node
/// direction raster); `None` where a class misses the target.
pub fn stray_landings(scene: &Scene, h: DVec2, p: DVec3, config: &FluxConfig) -> [Option<DVec3>; 3] {
    let mut scratch = Vec::new();
    let raster = DirectionRaster::new(scene.target(), scene.watertight(), h, config.direction_raster, &mut scratch);
    let g = DVec2::new(h.x - p.x, h.y - p.y) / p.z;
    stray_classes(g, (1.0, 1.0, 1.0, 1.0), layer_offsets(&scene.optics(), g)).map(|(gc, _, off)| {
        shifted_depth(&raster, gc, off).map(|d| DVec3::new(h.x + off.x + gc.x * d, h.y + off.y + gc.y * d, -d))
    })
}

/// The depth at which a ray in direction `gc` (gnomonic) from the raster's point shifted by
/// `off` meets the target: one fixed-point step, looking the shifted ray's hit up in the
/// unshifted raster.
pub(crate) fn shifted_depth(raster: &DirectionRaster, gc: DVec2, off: DVec2) -> Option<f64> {
    let d1 = raster.depth_at(gc.x as f32, gc.y as f32)? as f64;
    if off == DVec2::ZERO {
        return Some(d1);
    }
    let g2 = gc + off / d1;
    Some(raster.depth_at(g2.x as f32, g2.y as f32).map_or(d1, |d| d as f64))
}
