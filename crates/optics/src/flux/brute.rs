//! The reference the fast path is held to: every hole evaluated directly
//! ([`compute_fluxes_brute_force`]), the alphas of Eq. 3 and Eq. 1's visibility by ray casting
//! against the target and the proxy meshes (`geometry::RayCaster`). Slow; for tests on reduced
//! plates.

use geometry::{Element, RayCaster};
use glam::{DVec2, DVec3};
use rayon::prelude::*;

use super::nodes::HoleFlux;
use super::scene::Scene;
use crate::Result;
use crate::layer::{PathClass, exit_direction};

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
    let reference = Reference::new(scene);
    let per_hole: Vec<Vec<f64>> = ids.par_iter().map(|&id| reference.hole(radiances, id)).collect();
    let sets = radiances.len();
    Ok((0..sets)
        .map(|j| HoleFlux {
            stray: per_hole.iter().map(|v| v[2 * j] as f32).collect(),
            converging: per_hole.iter().map(|v| v[2 * j + 1] as f32).collect(),
        })
        .collect())
}

/// What every hole's evaluation reads: the scene, ray casters against the target and the
/// proxy, the active elements and the hole area.
struct Reference<'a> {
    scene: &'a Scene,
    target_rc: RayCaster,
    proxy_rc: RayCaster,
    active: Vec<usize>,
    hole_area: f64,
}

impl<'a> Reference<'a> {
    fn new(scene: &'a Scene) -> Self {
        let target_rc = RayCaster::new(scene.target());
        let proxy = geometry::proxy_of(scene.target());
        let proxy_rc = RayCaster::new(&proxy);
        Reference { scene, target_rc, proxy_rc, active: scene.active_elements(), hole_area: scene.holes().hole_area() }
    }

    /// `[stray_0, converging_0, stray_1, converging_1, ...]` of hole `id`, summed over the
    /// active elements, the visibility and the alphas by ray casting.
    fn hole(&self, radiances: &[Vec<f32>], id: usize) -> Vec<f64> {
        let scene = self.scene;
        let sets = radiances.len();
        let hp = scene.holes().position(id);
        let h = DVec3::new(hp.x, hp.y, 0.0);
        let mut acc = vec![0f64; 2 * sets];
        for &k in &self.active {
            let e = scene.proxy_element(k);
            let d = h - e.center;
            let dist2 = d.length_squared();
            let u = d / dist2.sqrt();
            let cos_out = u.dot(e.normal);
            if cos_out <= 0.0 {
                continue;
            }
            // Eq. 1's visibility: the segment from the element to the hole is free of the proxy.
            if self.proxy_rc.any_hit(e.center, d, 1e-6, 1.0 - 1e-9, Some(e.triangle)) {
                continue;
            }
            let phi = element_hole_flux(&e, hp, self.hole_area);
            let paths = scene.optics().paths(u);
            let hits = |c: PathClass| self.target_rc.any_hit(h, exit_direction(u, c), 0.0, f64::INFINITY, None);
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
    }
}
