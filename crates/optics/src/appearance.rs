//! The forward simulation of what the target shows: where the light that leaves the plate lands
//! on the target, as an irradiance image over the target seen along the plate normal.
//!
//! It walks the same (node, element) pairs as [`crate::compute_fluxes`], so its energy is that of
//! Eq. 3 and 4, and deposits each pair's light where it lands:
//! - converging light at the mirror point of the proxy element (then blurred by the plate's
//!   point spread function, [`Psf`], measured with the explicit micro-mirror tracer);
//! - each stray class where its ray meets the target (the per-node direction raster gives the
//!   nearest target surface along the ray);
//! - through the open holes only (a mask), and not where an [`Occluder`] (a hand) cuts the ray
//!   between the plate and the target.
//!
//! The result is an irradiance per target surface element (flux per mm^2 of target surface, in
//! units of radiance x sr), rendered on demand as an image along the plate normal
//! ([`Appearance::render`]).

use geometry::Mesh;
use glam::{DVec2, DVec3};
use rayon::prelude::*;

use crate::flux::{DirectionRaster, Elements, Nodes, node_weights};
use crate::holes::{E_BOTTOM, E_TOP};
use crate::{FluxConfig, OpticsError, PlateOptics, Progress, Result, Scene, tracer};

/// A capsule: the points within `radius` of the segment `a`-`b` (mm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capsule {
    /// One end of the axis.
    pub a: DVec3,
    /// The other end.
    pub b: DVec3,
    /// Radius.
    pub radius: f64,
}

/// Something in the light's way between the plate and the target, made of capsules (a hand:
/// palm and fingers).
#[derive(Debug, Clone, PartialEq)]
pub struct Occluder {
    capsules: Vec<Capsule>,
    /// A sphere around all capsules, for a quick miss.
    bound: Capsule,
}

impl Occluder {
    /// An occluder of these capsules.
    pub fn new(capsules: Vec<Capsule>) -> Occluder {
        let pts: Vec<DVec3> = capsules.iter().flat_map(|c| [c.a, c.b]).collect();
        let center = pts.iter().copied().sum::<DVec3>() / pts.len().max(1) as f64;
        let radius = capsules
            .iter()
            .map(|c| (c.a - center).length().max((c.b - center).length()) + c.radius)
            .fold(0.0, f64::max);
        Occluder { capsules, bound: Capsule { a: center, b: center, radius } }
    }

    /// Its capsules.
    pub fn capsules(&self) -> &[Capsule] {
        &self.capsules
    }

    /// Whether the segment from `o` to `o + d` passes through any capsule.
    pub fn blocks(&self, o: DVec3, d: DVec3) -> bool {
        segment_hits_capsule(o, d, &self.bound) && self.capsules.iter().any(|c| segment_hits_capsule(o, d, c))
    }

    /// A box in gnomonic coordinates seen from plate point `h` (a direction `g` is the ray
    /// `h + g d`, `z = -d`) that holds every direction through the occluder: a ray whose direction
    /// lies outside it cannot meet it (see [`GnomonicBox::may_hit_from`] for rays starting
    /// elsewhere). `None` when a capsule reaches within its radius of the plate plane (then every
    /// ray must be tested).
    pub fn gnomonic_box(&self, h: DVec2) -> Option<GnomonicBox> {
        let boxes = self.capsule_boxes(h)?;
        let mut all = GnomonicBox {
            lo: DVec2::splat(f64::INFINITY),
            hi: DVec2::splat(f64::NEG_INFINITY),
            nearest: f64::INFINITY,
        };
        for b in &boxes {
            all = GnomonicBox { lo: all.lo.min(b.lo), hi: all.hi.max(b.hi), nearest: all.nearest.min(b.nearest) };
        }
        Some(all)
    }

    /// [`Self::gnomonic_box`] of each capsule.
    pub fn capsule_boxes(&self, h: DVec2) -> Option<Vec<GnomonicBox>> {
        self.capsules
            .iter()
            .map(|c| {
                let (da, db) = (-c.a.z, -c.b.z);
                let near = da.min(db) - c.radius;
                if near <= 1e-6 * c.radius.max(1.0) {
                    return None;
                }
                let ga = (DVec2::new(c.a.x, c.a.y) - h) / da;
                let gb = (DVec2::new(c.b.x, c.b.y) - h) / db;
                // A sphere of radius r at depth d seen in direction g spans at most
                // (r / (d - r)) (1 + |g|^2) in gnomonic units (radially stretched by sec^2); the
                // segment's projection is the segment between its ends', so the worst end bounds it.
                let g2 = ga.length_squared().max(gb.length_squared());
                let rho = 1.6 * c.radius / near * (1.0 + g2);
                Some(GnomonicBox {
                    lo: ga.min(gb) - DVec2::splat(rho),
                    hi: ga.max(gb) + DVec2::splat(rho),
                    nearest: near,
                })
            })
            .collect()
    }

    /// [`Self::first_hit`] for a ray of gnomonic direction `g` that starts at most `offset_mm`
    /// from the plate point of `boxes` (from [`Self::capsule_boxes`]): capsules whose box the
    /// direction misses are skipped.
    pub fn first_hit_boxed(
        &self,
        o: DVec3,
        u: DVec3,
        t_max: f64,
        g: DVec2,
        offset_mm: f64,
        boxes: &[GnomonicBox],
    ) -> Option<(usize, f64, DVec3)> {
        let mut best: Option<(usize, f64, DVec3)> = None;
        for (i, (c, b)) in self.capsules.iter().zip(boxes).enumerate() {
            if !b.may_hit_from(g, offset_mm) {
                continue;
            }
            if let Some(t) = ray_capsule(o, u, c)
                && t <= t_max
                && best.is_none_or(|b| t < b.1)
            {
                best = Some((i, t, c.normal_at(o + u * t)));
            }
        }
        best
    }

    /// The nearest surface of the occluder along the ray `o + t u` (`u` unit) with
    /// `0 < t <= t_max`, seen from outside: `(capsule index, t, outward unit normal)`.
    pub fn first_hit(&self, o: DVec3, u: DVec3, t_max: f64) -> Option<(usize, f64, DVec3)> {
        if !segment_hits_capsule(o, u * t_max, &self.bound) {
            return None;
        }
        let mut best: Option<(usize, f64, DVec3)> = None;
        for (i, c) in self.capsules.iter().enumerate() {
            if let Some(t) = ray_capsule(o, u, c)
                && t <= t_max
                && best.is_none_or(|b| t < b.1)
            {
                best = Some((i, t, c.normal_at(o + u * t)));
            }
        }
        best
    }
}

/// See [`Occluder::gnomonic_box`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GnomonicBox {
    /// Lower corner.
    pub lo: DVec2,
    /// Upper corner.
    pub hi: DVec2,
    /// The least depth of any point of the occluder (mm).
    pub nearest: f64,
}

impl GnomonicBox {
    /// Whether direction `g` may meet the occluder.
    #[inline(always)]
    pub fn may_hit(&self, g: DVec2) -> bool {
        g.x >= self.lo.x && g.x <= self.hi.x && g.y >= self.lo.y && g.y <= self.hi.y
    }

    /// Whether a ray of direction `g` starting at most `offset_mm` from the box's plate point
    /// (in the plate plane) may meet the occluder: seen from that point, the ray's points at
    /// depth `d >= nearest` lie within `offset / d` of `g`.
    #[inline(always)]
    pub fn may_hit_from(&self, g: DVec2, offset_mm: f64) -> bool {
        let e = offset_mm / self.nearest;
        g.x >= self.lo.x - e && g.x <= self.hi.x + e && g.y >= self.lo.y - e && g.y <= self.hi.y + e
    }
}

impl Capsule {
    /// The parameter in `[0, 1]` of the axis point nearest `p`.
    pub fn axis_param(&self, p: DVec3) -> f64 {
        let ab = self.b - self.a;
        let l2 = ab.length_squared();
        if l2 <= 1e-18 { 0.0 } else { ((p - self.a).dot(ab) / l2).clamp(0.0, 1.0) }
    }

    /// The outward unit normal at (or the direction toward) surface point `p`.
    pub fn normal_at(&self, p: DVec3) -> DVec3 {
        let c = self.a + (self.b - self.a) * self.axis_param(p);
        (p - c).normalize_or(DVec3::Z)
    }
}

/// The first `t > 0` where the ray `o + t u` (`u` unit) enters capsule `c`, if it does (a ray
/// starting inside gets `None`).
fn ray_capsule(o: DVec3, u: DVec3, c: &Capsule) -> Option<f64> {
    let sphere = |center: DVec3| -> Option<f64> {
        let oc = o - center;
        let b = u.dot(oc);
        let h = b * b - (oc.length_squared() - c.radius * c.radius);
        (h >= 0.0).then(|| -b - h.sqrt()).filter(|t| *t > 0.0)
    };
    let ba = c.b - c.a;
    let baba = ba.length_squared();
    if baba <= 1e-18 {
        return sphere(c.a);
    }
    let oa = o - c.a;
    let (bard, baoa, rdoa, oaoa) = (ba.dot(u), ba.dot(oa), u.dot(oa), oa.length_squared());
    let a = baba - bard * bard;
    let b = baba * rdoa - baoa * bard;
    let cc = baba * oaoa - baoa * baoa - c.radius * c.radius * baba;
    if a > 1e-12 * baba {
        let h = b * b - a * cc;
        if h < 0.0 {
            return None;
        }
        let t = (-b - h.sqrt()) / a;
        let y = baoa + t * bard;
        if y > 0.0 && y < baba {
            return (t > 0.0).then_some(t);
        }
    }
    // The caps (or a ray along the axis).
    match (sphere(c.a), sphere(c.b)) {
        (Some(x), Some(y)) => Some(x.min(y)),
        (x, y) => x.or(y),
    }
}

/// Whether the segment `o + t d`, `t in [0, 1]`, comes within `c.radius` of the capsule's axis.
fn segment_hits_capsule(o: DVec3, d: DVec3, c: &Capsule) -> bool {
    // Closest points between two segments (Ericson, Real-Time Collision Detection, 5.1.9).
    let (p1, q1, p2, q2) = (o, o + d, c.a, c.b);
    let (d1, d2, r) = (q1 - p1, q2 - p2, p1 - p2);
    let (a, e, f) = (d1.length_squared(), d2.length_squared(), d2.dot(r));
    let (s, t);
    if a <= 1e-18 && e <= 1e-18 {
        return r.length_squared() <= c.radius * c.radius;
    }
    if a <= 1e-18 {
        s = 0.0;
        t = (f / e).clamp(0.0, 1.0);
    } else {
        let cc = d1.dot(r);
        if e <= 1e-18 {
            t = 0.0;
            s = (-cc / a).clamp(0.0, 1.0);
        } else {
            let b = d1.dot(d2);
            let denom = a * e - b * b;
            let mut s0 = if denom > 1e-18 { ((b * f - cc * e) / denom).clamp(0.0, 1.0) } else { 0.0 };
            let mut t0 = (b * s0 + f) / e;
            if t0 < 0.0 {
                t0 = 0.0;
                s0 = (-cc / a).clamp(0.0, 1.0);
            } else if t0 > 1.0 {
                t0 = 1.0;
                s0 = ((b - cc) / a).clamp(0.0, 1.0);
            }
            s = s0;
            t = t0;
        }
    }
    let (c1, c2) = (p1 + d1 * s, p2 + d2 * t);
    (c1 - c2).length_squared() <= c.radius * c.radius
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

/// A blur kernel on a square grid of `cell_mm`, centred, weights summing to 1.
#[derive(Debug, Clone, PartialEq)]
pub struct Psf {
    /// Grid cell (mm).
    pub cell_mm: f64,
    /// Kernel half-width in cells: the kernel is `(2 r + 1)^2`.
    pub radius: usize,
    /// Weights, row-major from (-r, +r) (row 0 at +y), summing to 1.
    pub weights: Vec<f64>,
    /// Mean displacement of the samples (mm).
    pub mean_mm: DVec2,
    /// Root-mean-square displacement (mm).
    pub rms_mm: f64,
}

impl Psf {
    /// A kernel from weighted displacement samples (mm).
    pub fn from_samples(samples: &[(DVec2, f64)], cell_mm: f64) -> Psf {
        let total: f64 = samples.iter().map(|s| s.1).sum::<f64>().max(f64::MIN_POSITIVE);
        let mean = samples.iter().map(|(d, w)| *d * *w).sum::<DVec2>() / total;
        let rms = (samples.iter().map(|(d, w)| d.length_squared() * w).sum::<f64>() / total).sqrt();
        let reach = samples.iter().map(|(d, _)| d.x.abs().max(d.y.abs())).fold(0.0, f64::max);
        let radius = ((reach / cell_mm).round() as usize).min(64);
        let side = 2 * radius + 1;
        let mut weights = vec![0.0; side * side];
        for (d, w) in samples {
            let ix = ((d.x / cell_mm).round() as i64 + radius as i64).clamp(0, side as i64 - 1) as usize;
            let iy = ((-d.y / cell_mm).round() as i64 + radius as i64).clamp(0, side as i64 - 1) as usize;
            weights[iy * side + ix] += w / total;
        }
        if samples.is_empty() {
            weights[radius * side + radius] = 1.0;
        }
        Psf { cell_mm, radius, weights, mean_mm: mean, rms_mm: rms }
    }

    /// The part of the converging blur that [`converging_offset`] does not explain: trace
    /// `rays` both-deflected rays per direction in `directions` (unit, `z < 0`) through one
    /// hole with the explicit tracer and histogram where each really leaves the plate (followed
    /// back to the mid-plane), minus the ideal point, minus the systematic offset. Seeded.
    pub fn residual_from_tracer(
        optics: &PlateOptics,
        directions: &[DVec3],
        rays: usize,
        cell_mm: f64,
        seed: u64,
    ) -> Psf {
        let samples: Vec<(DVec2, f64)> = directions
            .iter()
            .flat_map(|&u| traced_offsets(optics, u, rays, seed))
            .map(|(d, u)| (d - converging_offset(optics, u), 1.0))
            .collect();
        Psf::from_samples(&samples, cell_mm)
    }

    /// The converging light's blur at target point `x` (on an element with normal `normal`): the
    /// flux-weighted spread of [`converging_offset`] over the open holes the light comes through
    /// (every `step`-th hole), convolved with the tracer's `residual`.
    pub fn at_point(scene: &Scene, x: DVec3, open: Option<&[bool]>, residual: &Psf, step: usize) -> Psf {
        // Light reaching x comes from its mirror point p on the proxy.
        let p = DVec3::new(x.x, x.y, -x.z);
        let mut samples = Vec::new();
        for id in (0..scene.holes.len()).step_by(step.max(1)) {
            if open.is_some_and(|o| !o[id]) {
                continue;
            }
            let h = scene.holes.position(id);
            let d = DVec3::new(h.x, h.y, 0.0) - p;
            let u = d.normalize();
            let paths = scene.optics.paths(u);
            let w = paths.both * (-u.z) / d.length_squared();
            if w > 0.0 {
                let off = converging_offset(&scene.optics, u);
                // Spread each hole's sample over the residual kernel.
                let side = 2 * residual.radius + 1;
                for (i, rw) in residual.weights.iter().enumerate() {
                    if *rw > 0.0 {
                        let kx = (i % side) as f64 - residual.radius as f64;
                        let ky = residual.radius as f64 - (i / side) as f64;
                        samples.push((off + DVec2::new(kx, ky) * residual.cell_mm, w * rw));
                    }
                }
            }
        }
        Psf::from_samples(&samples, residual.cell_mm)
    }

    /// Convolve a `width x height` image with the kernel resampled to `pixel_mm` (zero outside).
    pub fn apply(&self, img: &[f32], width: usize, height: usize, pixel_mm: f64) -> Vec<f32> {
        // Resample the kernel to the image's pixels.
        let side = 2 * self.radius + 1;
        let r = ((self.radius as f64 * self.cell_mm / pixel_mm).round() as i64).max(0);
        let kside = (2 * r + 1) as usize;
        let mut k = vec![0.0; kside * kside];
        for (i, w) in self.weights.iter().enumerate() {
            let dx = ((i % side) as f64 - self.radius as f64) * self.cell_mm / pixel_mm;
            let dy = ((i / side) as f64 - self.radius as f64) * self.cell_mm / pixel_mm;
            let (x, y) = ((dx.round() as i64 + r) as usize, (dy.round() as i64 + r) as usize);
            k[y * kside + x] += w;
        }
        let mut out = vec![0f32; img.len()];
        out.par_chunks_mut(width).enumerate().for_each(|(y, row)| {
            for (x, o) in row.iter_mut().enumerate() {
                let mut acc = 0.0;
                for ky in -r..=r {
                    // Light displaced by +ky rows came from ky rows back.
                    let sy = y as i64 - ky;
                    if sy < 0 || sy >= height as i64 {
                        continue;
                    }
                    for kx in -r..=r {
                        let sx = x as i64 - kx;
                        if sx < 0 || sx >= width as i64 {
                            continue;
                        }
                        acc += k[((ky + r) as usize) * kside + (kx + r) as usize]
                            * img[sy as usize * width + sx as usize] as f64;
                    }
                }
                *o = acc as f32;
            }
        });
        out
    }
}

/// `(real - ideal exit point at the mid-plane, u)` of both-deflected rays traced through one hole.
pub fn traced_offsets(optics: &PlateOptics, u: DVec3, rays: usize, seed: u64) -> Vec<(DVec2, DVec3)> {
    let mut state = base::seed::jitter_state(seed);
    let mut rnd = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let h = optics.mirror_height_mm;
    let n = optics.refractive_index;
    let mut out = Vec::new();
    for _ in 0..rays {
        // A random point in one hole (the unit cell of the two layers), at the top (z = 0).
        let entry = E_TOP * (rnd() * optics.pitch_mm) + E_BOTTOM * (rnd() * optics.pitch_mm);
        let t = tracer::trace(optics, entry, u);
        if t.top_reflections % 2 == 1 && t.bottom_reflections % 2 == 1 {
            // Inside the glass the in-plane slope is scaled by 1/n; follow both rays to z = -h.
            let slope = |d: DVec3| {
                let (dx, dy) = (d.x / n, d.y / n);
                DVec2::new(dx, dy) / (1.0 - dx * dx - dy * dy).max(1e-300).sqrt()
            };
            let ideal = entry + slope(u) * h;
            let real = t.exit_point - slope(t.exit_direction) * h;
            out.push((real - ideal, u));
        }
    }
    out
}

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

/// Finds the target element nearest a point (a grid of cells over x and y, 3-D distance).
struct ElementIndex {
    x0: f64,
    y0: f64,
    cell: f64,
    nx: usize,
    ny: usize,
    start: Vec<u32>,
    ids: Vec<u32>,
}

impl ElementIndex {
    fn new(scene: &Scene, cell: f64) -> Self {
        let bb = scene.target.aabb().unwrap_or(geometry::Aabb { min: DVec3::ZERO, max: DVec3::ONE });
        let nx = ((bb.size().x / cell).ceil() as usize).max(1);
        let ny = ((bb.size().y / cell).ceil() as usize).max(1);
        let cell_of = |p: DVec3| {
            let ix = (((p.x - bb.min.x) / cell) as usize).min(nx - 1);
            let iy = (((p.y - bb.min.y) / cell) as usize).min(ny - 1);
            iy * nx + ix
        };
        let mut count = vec![0u32; nx * ny + 1];
        for e in &scene.target_elements {
            count[cell_of(e.center) + 1] += 1;
        }
        for i in 1..count.len() {
            count[i] += count[i - 1];
        }
        let mut fill = count.clone();
        let mut ids = vec![0u32; scene.target_elements.len()];
        for (k, e) in scene.target_elements.iter().enumerate() {
            let c = cell_of(e.center);
            ids[fill[c] as usize] = k as u32;
            fill[c] += 1;
        }
        ElementIndex { x0: bb.min.x, y0: bb.min.y, cell, nx, ny, start: count, ids }
    }

    fn nearest(&self, scene: &Scene, p: DVec3) -> Option<usize> {
        let fx = ((p.x - self.x0) / self.cell).floor() as i64;
        let fy = ((p.y - self.y0) / self.cell).floor() as i64;
        let mut best: Option<(usize, f64)> = None;
        let scan = |ix: i64, iy: i64, best: &mut Option<(usize, f64)>| {
            if ix < 0 || iy < 0 || ix >= self.nx as i64 || iy >= self.ny as i64 {
                return;
            }
            let c = iy as usize * self.nx + ix as usize;
            for &k in &self.ids[self.start[c] as usize..self.start[c + 1] as usize] {
                let d = (scene.target_elements[k as usize].center - p).length_squared();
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
    /// Converging irradiance per target element (the thin-plate landing; see [`Psf`] for the blur).
    pub converging: Vec<f32>,
    /// Stray irradiance per target element.
    pub stray: Vec<f32>,
    /// Converging flux that reached the target (sum of the deposits).
    pub converging_flux: f64,
    /// Stray flux that reached the target.
    pub stray_flux: f64,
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
    /// Converging plus stray irradiance per target element.
    pub fn total(&self) -> impl Iterator<Item = f64> + '_ {
        self.converging.iter().zip(&self.stray).map(|(c, s)| (c + s) as f64)
    }

    /// Render per-element values (e.g. `converging`, or their sum with `stray`) as an image:
    /// each pixel takes the value of the target surface nearest to the plate above it, smoothed
    /// over the elements around it (a tent of one element size, weighted by element area), then
    /// blurred by `psf` if given.
    pub fn render(scene: &Scene, values: &[f32], view: &TargetView, element_mm: f64, psf: Option<&Psf>) -> TargetImage {
        let caster = geometry::RayCaster::new(&scene.target);
        let z_top = scene.target.aabb().map_or(0.0, |b| b.max.z) + 1.0;
        let points: Vec<Option<(DVec3, u32)>> = (0..view.width * view.height)
            .into_par_iter()
            .map(|i| {
                let c = view.center(i % view.width, i / view.width);
                // The surface seen from the plate side along -z.
                caster
                    .first_hit(DVec3::new(c.x, c.y, z_top), DVec3::NEG_Z, 0.0, f64::INFINITY, None)
                    .map(|hit| (DVec3::new(c.x, c.y, z_top - hit.t), hit.triangle))
            })
            .collect();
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
        let size = size.clamp(1, 16_384);
        let mesh = &scene.target;
        let mut points: Vec<Option<(DVec3, u32)>> = vec![None; size * size];
        let bb = mesh.aabb().unwrap_or(geometry::Aabb { min: DVec3::ZERO, max: DVec3::ONE });
        match &mesh.uvs {
            Some(uvs) => {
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
            }
            None => {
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
            }
        }
        let (pixels, covered) = shade(scene, values, &points, element_mm);
        SurfaceImage { size, pixels, covered }
    }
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
            let n_tri = scene.target.cross(tri as usize);
            let (mut acc, mut wsum) = (0.0, 0.0);
            let fx = ((p.x - index.x0) / index.cell).floor() as i64;
            let fy = ((p.y - index.y0) / index.cell).floor() as i64;
            for iy in (fy - 1).max(0)..=(fy + 1).min(index.ny as i64 - 1) {
                for ix in (fx - 1).max(0)..=(fx + 1).min(index.nx as i64 - 1) {
                    let cell = iy as usize * index.nx + ix as usize;
                    for &k in &index.ids[index.start[cell] as usize..index.start[cell + 1] as usize] {
                        let e = &scene.target_elements[k as usize];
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
    if radiance.len() != scene.target_elements.len() {
        return Err(OpticsError::RadianceLength { set: 0, got: radiance.len(), expected: scene.target_elements.len() });
    }
    scene.check_mask(open)?;
    let ne = scene.target_elements.len();
    let active = scene.active_elements();
    let els = Elements::new(scene, std::slice::from_ref(&radiance.to_vec()));
    let index = ElementIndex::new(scene, config.flux.element_mm);
    let nodes = Nodes::new(&scene.holes, config.flux.node_stride);
    let weights = node_weights(scene, &nodes, open);
    progress.start(nodes.active.len() as u64);
    let ctx = DepositContext { scene, els: &els, active: &active, occluder, config, index: &index };
    let (conv, stray) = nodes
        .active
        .par_chunks(32)
        .enumerate()
        .fold(
            || (vec![0f64; ne], vec![0f64; ne]),
            |(mut conv, mut stray), (c, chunk)| {
                let mut scratch = Vec::new();
                for (n, &(i, j)) in chunk.iter().enumerate() {
                    let weight = weights[c * 32 + n];
                    if weight <= 0.0 {
                        continue;
                    }
                    let a = nodes.a0 + nodes.stride * i as i32;
                    let b = nodes.b0 + nodes.stride * j as i32;
                    let h = scene.holes.cell_center(a as f64, b as f64);
                    ctx.deposit_node(h, weight, &mut scratch, &mut conv, &mut stray);
                }
                progress.advance(chunk.len() as u64);
                (conv, stray)
            },
        )
        .reduce(
            || (vec![0f64; ne], vec![0f64; ne]),
            |(mut a, mut b), (c, d)| {
                a.iter_mut().zip(&c).for_each(|(x, y)| *x += y);
                b.iter_mut().zip(&d).for_each(|(x, y)| *x += y);
                (a, b)
            },
        );
    let per_area =
        |v: &[f64]| -> Vec<f32> { v.iter().zip(&scene.target_elements).map(|(f, e)| (f / e.area) as f32).collect() };
    Ok(Appearance {
        converging: per_area(&conv),
        stray: per_area(&stray),
        converging_flux: conv.iter().sum(),
        stray_flux: stray.iter().sum(),
    })
}

struct DepositContext<'a> {
    scene: &'a Scene,
    els: &'a Elements,
    active: &'a [usize],
    occluder: Option<&'a Occluder>,
    config: &'a AppearanceConfig,
    index: &'a ElementIndex,
}

impl DepositContext<'_> {
    fn deposit_node(&self, h: DVec2, weight: f64, scratch: &mut Vec<DVec3>, conv: &mut [f64], stray: &mut [f64]) {
        let scene = self.scene;
        let els = self.els;
        let raster =
            DirectionRaster::new(&scene.target, scene.watertight(), h, self.config.flux.direction_raster, scratch);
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
                let land = scene.target_elements[target_k].center;
                if !blocked(land) {
                    conv[target_k] += e_conv;
                }
            }
            if self.config.idealised {
                continue;
            }
            // Stray: where each class's ray meets the target, leaving the plate shifted by the
            // offset of the layer that deflected it.
            let offsets = layer_offsets(&scene.optics, pair.g);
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
                    stray[t] += pair.geo * frac * l;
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
    let raster = DirectionRaster::new(&scene.target, scene.watertight(), h, config.direction_raster, &mut scratch);
    let g = DVec2::new(h.x - p.x, h.y - p.y) / p.z;
    stray_classes(g, (1.0, 1.0, 1.0, 1.0), layer_offsets(&scene.optics, g)).map(|(gc, _, off)| {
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
