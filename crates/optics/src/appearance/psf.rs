//! The converging light's blur, the plate's point spread function ([`Psf`]).
//!
//! The thin-plate model puts converging light exactly at the mirror point. The real plate
//! shifts it by a systematic, direction-dependent offset ([`crate::converging_offset`]: each
//! layer reflects about its own middle) and scatters it a little more (the exit point also
//! depends on where in the hole a ray enters). The kernel at a target point is the spread of the systematic offset over the holes
//! the light comes through, convolved with the residual the explicit micro-mirror tracer
//! measures ([`traced_offsets`]); images are blurred with it after rendering.

use glam::{DVec2, DVec3};
use rayon::prelude::*;

use crate::holes::{E_BOTTOM, E_TOP};
use crate::{PlateOptics, Scene, converging_offset, tracer};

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

    /// Five incoming directions (10 to 30 deg off the normal, spread in azimuth) spanning the
    /// plate as a target point sees it: the directions [`Self::residual_from_tracer`] is traced
    /// along for a rig's blur.
    pub fn residual_directions() -> Vec<DVec3> {
        [(10.0f64, 20.0f64), (20.0, 80.0), (30.0, 160.0), (25.0, 250.0), (15.0, 320.0)]
            .iter()
            .map(|&(t, a)| {
                let (t, a) = (t.to_radians(), a.to_radians());
                DVec3::new(t.sin() * a.cos(), t.sin() * a.sin(), -t.cos())
            })
            .collect()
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
        for id in (0..scene.holes().len()).step_by(step.max(1)) {
            if open.is_some_and(|o| !o[id]) {
                continue;
            }
            let h = scene.holes().position(id);
            let d = DVec3::new(h.x, h.y, 0.0) - p;
            let u = d.normalize();
            let paths = scene.optics().paths(u);
            let w = paths.both * (-u.z) / d.length_squared();
            if w > 0.0 {
                // Spread each hole's sample over the residual kernel.
                residual.spread(converging_offset(&scene.optics(), u), w, &mut samples);
            }
        }
        Psf::from_samples(&samples, residual.cell_mm)
    }

    /// Convolve a `width x height` image with the kernel resampled to `pixel_mm` (zero outside).
    pub fn apply(&self, img: &[f32], width: usize, height: usize, pixel_mm: f64) -> Vec<f32> {
        let (k, r) = self.resampled(pixel_mm);
        let kside = (2 * r + 1) as usize;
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

    /// Add one sample at `center` of weight `weight`, spread over this kernel's cells, to `out`.
    fn spread(&self, center: DVec2, weight: f64, out: &mut Vec<(DVec2, f64)>) {
        let side = 2 * self.radius + 1;
        for (i, rw) in self.weights.iter().enumerate() {
            if *rw > 0.0 {
                let kx = (i % side) as f64 - self.radius as f64;
                let ky = self.radius as f64 - (i / side) as f64;
                out.push((center + DVec2::new(kx, ky) * self.cell_mm, weight * rw));
            }
        }
    }

    /// The kernel resampled to square pixels of `pixel_mm`: `(weights, r)`, the weights
    /// row-major on a `(2 r + 1)^2` grid (row 0 at -r, as the image's rows run).
    fn resampled(&self, pixel_mm: f64) -> (Vec<f64>, i64) {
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
        (k, r)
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
