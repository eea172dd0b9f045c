//! The plate run backward (the paper's Sec. 3.4): light that leaves the target side (the target's
//! surface and whatever is in front of it, such as a hand's skin) crosses the plate and lands on
//! the proxy. A touch sensor sees this on the proxy.
//!
//! This is a gather, where [`crate::target_appearance`] is a deposit. For each proxy point that
//! receives light, it integrates over the plate. For each plate sample and each of the four path
//! classes, it follows the ray back to where it came from: the nearest of the occluder (exact
//! ray-capsule hits) and the target surface (the per-sample direction raster; exact for
//! converging light on a convex target). It then adds that point's radiance, weighted by Eq. 2's
//! class fraction and the geometric term.
//!
//! How a finger's image comes out sharp or blurred, by the geometry alone:
//! - Converging light from target-side point `x` meets again at its mirror point.
//! - A fingertip touching the target sits at the target's surface. It images onto the proxy's
//!   surface, so its edge is sharp.
//! - A finger hovering 10 mm above images 10 mm in front of the proxy. By the time its light
//!   reaches the proxy it has spread over a disc, as wide as the plate seen from there.
//!
//! Sampling: `plate_samples^2` stratified points over the plate, jittered with a seeded generator.
//! Every proxy point sees the same pattern, so images have no noise, only a faint structure. The
//! structure's scale is the sample spacing times (depth offset / distance): about 0.8 mm for a
//! 10 mm hover under the paper's plate at the default 20 x 20 samples.

use glam::{DVec2, DVec3};
use rand::{Rng, SeedableRng};
use rayon::prelude::*;

use crate::flux::{DirectionRaster, gnomonic_splits};
use crate::{Occluder, OpticsError, Progress, Result, Scene, layer_offsets};

/// What the target side shows the plate.
pub trait TargetSide: Sync {
    /// Radiance leaving target surface point `p` (plate frame, on the target) toward the plate.
    fn target_radiance(&self, p: DVec3) -> f32;
    /// The occluder in front of the target, if any.
    fn occluder(&self) -> Option<&Occluder>;
    /// Radiance leaving the occluder's capsule `capsule` at surface point `p` (outward normal `n`).
    fn occluder_radiance(&self, capsule: usize, p: DVec3, n: DVec3) -> f32;
}

/// Settings of [`gather_on_proxy`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GatherConfig {
    /// Plate samples along each side: `plate_samples^2` stratified, jittered points (20: 24 mm
    /// apart on the paper's plate).
    pub plate_samples: usize,
    /// Pixels along the longer side of each sample's direction raster of the target.
    pub direction_raster: usize,
    /// A target surface must be nearer by more than this to hide a converging source (mm).
    pub occlusion_tolerance_mm: f64,
    /// Include the three stray classes (otherwise converging light only: a preview).
    pub stray: bool,
    /// Seed of the sample jitter.
    pub seed: u64,
}

impl Default for GatherConfig {
    fn default() -> Self {
        Self { plate_samples: 20, direction_raster: 128, occlusion_tolerance_mm: 1.0, stray: true, seed: 1 }
    }
}

impl GatherConfig {
    /// Check the values.
    pub fn validate(&self) -> Result<()> {
        if !(2..=512).contains(&self.plate_samples) {
            return Err(OpticsError::InvalidValue {
                field: "gather.plate_samples".into(),
                value: self.plate_samples.to_string(),
                fix: format!(
                    "use 2 to 512 samples per side ({} is the default; `touch-eval` takes 12)",
                    GatherConfig::default().plate_samples
                ),
            });
        }
        if !(8..=2048).contains(&self.direction_raster) {
            return Err(OpticsError::InvalidValue {
                field: "gather.direction_raster".into(),
                value: self.direction_raster.to_string(),
                fix: format!("use 8 to 2048 pixels ({} is the default)", GatherConfig::default().direction_raster),
            });
        }
        if !(self.occlusion_tolerance_mm.is_finite() && self.occlusion_tolerance_mm >= 0.0) {
            return Err(OpticsError::InvalidValue {
                field: "gather.occlusion_tolerance_mm".into(),
                value: self.occlusion_tolerance_mm.to_string(),
                fix: "must be a finite length >= 0".into(),
            });
        }
        Ok(())
    }
}

/// A point of the proxy's surface that receives light: position (`z > 0`) and outward normal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProxyPoint {
    /// Position (plate frame, mm).
    pub position: DVec3,
    /// Outward unit normal.
    pub normal: DVec3,
}

/// The stratified, jittered plate samples of `config` that fall on open holes, with the plate
/// area each stands for (mm^2).
fn plate_samples(scene: &Scene, open: Option<&[bool]>, config: &GatherConfig) -> (Vec<DVec2>, f64) {
    let [hx, hy] = scene.plate().half_size();
    let n = config.plate_samples;
    let (cx, cy) = (2.0 * hx / n as f64, 2.0 * hy / n as f64);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(config.seed);
    let mut out = Vec::with_capacity(n * n);
    for j in 0..n {
        for i in 0..n {
            let p =
                DVec2::new(-hx + (i as f64 + rng.random::<f64>()) * cx, -hy + (j as f64 + rng.random::<f64>()) * cy);
            if let Some(id) = scene.holes().id_at(p)
                && open.is_none_or(|o| o[id])
            {
                out.push(p);
            }
        }
    }
    (out, cx * cy)
}

/// Irradiance (flux per mm^2, in units of radiance x sr) at each proxy point from the target
/// side `side`. The light comes through the open holes (`open[i]`; all of them when `None`).
pub fn gather_on_proxy(
    scene: &Scene,
    points: &[ProxyPoint],
    side: &dyn TargetSide,
    open: Option<&[bool]>,
    config: &GatherConfig,
    progress: &dyn Progress,
) -> Result<Vec<f32>> {
    config.validate()?;
    scene.check_mask(open)?;
    if let Some(p) = points.iter().find(|p| !(p.position.is_finite() && p.position.z > 0.0 && p.normal.is_finite())) {
        return Err(OpticsError::InvalidValue {
            field: "proxy point".into(),
            value: format!("{:?}", p.position),
            fix: "proxy points lie above the plate (z > 0), with finite coordinates".into(),
        });
    }
    let (samples, cell_area) = plate_samples(scene, open, config);
    progress.start(samples.len() as u64);
    let acc = samples
        .par_iter()
        .fold(
            || (vec![0f64; points.len()], Vec::new()),
            |(mut acc, mut scratch), &h| {
                gather_sample(scene, points, side, config, h, &mut scratch, &mut acc);
                progress.advance(1);
                (acc, scratch)
            },
        )
        .map(|(a, _)| a)
        .reduce(
            || vec![0f64; points.len()],
            |mut a, b| {
                a.iter_mut().zip(&b).for_each(|(x, y)| *x += y);
                a
            },
        );
    Ok(acc.into_iter().map(|e| (e * cell_area) as f32).collect())
}

/// One plate sample's contribution (per unit plate area) to every point.
fn gather_sample(
    scene: &Scene,
    points: &[ProxyPoint],
    side: &dyn TargetSide,
    config: &GatherConfig,
    h: DVec2,
    scratch: &mut Vec<DVec3>,
    acc: &mut [f64],
) {
    let raster = DirectionRaster::new(scene.target(), scene.watertight(), h, config.direction_raster, scratch);
    let h3 = DVec3::new(h.x, h.y, 0.0);
    let occluder = side.occluder();
    let tol = config.occlusion_tolerance_mm;
    let convex = scene.is_convex();
    // Where the ray leaving the plate backward from `o` in gnomonic direction `dir` (per unit
    // depth) comes from, at most `depth` deep: the occluder or the target, and its radiance.
    let boxes = occluder.and_then(|o| o.capsule_boxes(h));
    let all = occluder.and_then(|o| o.gnomonic_box(h));
    let source = |o: DVec2, dir: DVec2, depth: Option<f64>| -> f64 {
        let o3 = DVec3::new(o.x, o.y, 0.0);
        if let Some(occ) = occluder
            && all.is_none_or(|b| b.may_hit_from(dir, (o - h).length()))
        {
            let u = DVec3::new(dir.x, dir.y, -1.0);
            let len = u.length();
            let u = u / len;
            let t_max = depth.map_or(1e6, |d| d * len);
            // The ray starts at h shifted by a layer offset.
            let hit = match &boxes {
                Some(b) => occ.first_hit_boxed(o3, u, t_max, dir, (o - h).length(), b),
                None => occ.first_hit(o3, u, t_max),
            };
            if let Some((c, t, n)) = hit {
                return side.occluder_radiance(c, o3 + u * t, n) as f64;
            }
        }
        depth.map_or(0.0, |d| side.target_radiance(DVec3::new(o.x + dir.x * d, o.y + dir.y * d, -d)) as f64)
    };
    for (k, p) in points.iter().enumerate() {
        let v = p.position - h3;
        let d2 = v.length_squared();
        let inv = 1.0 / d2.sqrt();
        let cos_q = -p.normal.dot(v) * inv;
        if cos_q <= 0.0 {
            continue;
        }
        let cos_h = v.z * inv;
        // The exit direction per unit height, and the forward-convention gnomonic of its reverse.
        let g_out = DVec2::new(v.x, v.y) / v.z;
        let gf = -g_out;
        let (td, ts, bd, bs) = gnomonic_splits(&scene.optics(), gf.x as f32, gf.y as f32, cos_h as f32);
        let (off_t, off_b) = layer_offsets(&scene.optics(), gf);
        // Converging: back toward the mirror point, unless a nearer target surface hides it.
        let mut l = 0.0;
        if td * bd > 0.0 {
            let off = off_t + off_b;
            let mut depth = p.position.z;
            if !convex
                && let Some(d) = raster.depth_at(g_out.x as f32, g_out.y as f32)
                && (d as f64) < depth - tol
            {
                depth = d as f64;
            }
            l += td * bd * source(h + off, g_out, Some(depth));
        }
        if config.stray {
            for (dir, frac, off) in crate::appearance::stray_classes(gf, (td, ts, bd, bs), (off_t, off_b)) {
                if frac <= 0.0 {
                    continue;
                }
                let depth = crate::appearance::shifted_depth(&raster, dir, off);
                l += frac * source(h + off, dir, depth);
            }
        }
        if l > 0.0 {
            acc[k] += l * cos_h * cos_q * inv * inv;
        }
    }
}
