//! An explicit micro-mirror ray tracer: rays are followed through the two crossed mirror layers,
//! mirror by mirror, with each reflection found geometrically. It knows nothing of Eq. 2; the
//! tests use it as independent evidence for the formula, and the simulation for the blur.

use glam::{DVec2, DVec3};

use crate::PlateOptics;
use crate::holes::{E_BOTTOM, E_TOP};

/// What happened to one traced ray.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Traced {
    /// Reflections in the top layer.
    pub top_reflections: u32,
    /// Reflections in the bottom layer.
    pub bottom_reflections: u32,
    /// Direction after leaving the plate (outside the glass).
    pub exit_direction: DVec3,
    /// Where it leaves the bottom layer, in plate coordinates (mm).
    pub exit_point: DVec2,
    /// Energy left after the reflections (reflectance per reflection).
    pub energy: f64,
}

/// Follow a ray that enters the top layer at plate point `entry` with unit direction `u`
/// (`u.z < 0`). The top layer spans `0 >= z >= -h`, the bottom layer `-h >= z >= -2h` (the two
/// layers touch); mirrors stand at `s = k w` (top) and `r = k w` (bottom).
pub fn trace(optics: &PlateOptics, entry: DVec2, u: DVec3) -> Traced {
    let n = optics.refractive_index;
    // Direction inside the glass (Snell at a flat interface): in-plane part scaled by 1/n.
    let (mut vx, mut vy) = (u.x / n, u.y / n);
    let vz = -(1.0 - vx * vx - vy * vy).max(0.0).sqrt();
    let mut p = entry;
    let mut energy = 1.0;
    let mut counts = [0u32; 2];
    for (layer, e) in [E_TOP, E_BOTTOM].into_iter().enumerate() {
        let w = optics.pitch_mm;
        let mut remaining = optics.mirror_height_mm / -vz; // path parameter left in this layer
        // The slot (between mirrors k w and (k + 1) w) the ray enters; reflections keep it there.
        let slot = (p.dot(e) / w).floor();
        let mut guard = 0;
        while remaining > 0.0 && guard < 1_000_000 {
            guard += 1;
            let s = p.dot(e);
            let vs = vx * e.x + vy * e.y;
            let to_wall = if vs > 0.0 {
                ((slot + 1.0) * w - s) / vs
            } else if vs < 0.0 {
                (slot * w - s) / vs
            } else {
                f64::INFINITY
            }
            .max(0.0);
            if to_wall >= remaining {
                p += DVec2::new(vx, vy) * remaining;
                remaining = 0.0;
            } else {
                p += DVec2::new(vx, vy) * to_wall;
                remaining -= to_wall;
                // Reflect in the mirror: flip the velocity component along its normal.
                vx -= 2.0 * vs * e.x;
                vy -= 2.0 * vs * e.y;
                counts[layer] += 1;
                energy *= optics.reflectance;
            }
        }
    }
    // Back out of the glass: the in-plane part scales by n again.
    let (ox, oy) = (vx * n, vy * n);
    let exit_direction = DVec3::new(ox, oy, -(1.0 - ox * ox - oy * oy).max(0.0).sqrt());
    Traced { top_reflections: counts[0], bottom_reflections: counts[1], exit_direction, exit_point: p, energy }
}
