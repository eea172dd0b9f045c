//! The target side as the plate sees it in IR: the target's LED-lit radiance tabulated along
//! the plate normal, and each capsule of the hand textured with its lit skin.

use std::f64::consts::PI;

use geometry::{RayCaster, SmoothNormals};
use glam::DVec3;
use optics::{Occluder, Scene, TargetImage, TargetSide, TargetView};
use rayon::prelude::*;

use super::{IrLeds, IrMaterials};
use crate::Hand;

/// The target side lit by the LEDs: the target's radiance on a grid, the hand's on a texture.
pub(super) struct LitTargetSide {
    target: TargetImage,
    occluder: Option<Occluder>,
    skin: Vec<CapsuleTexture>,
}

/// A capsule's radiance over `(axial coordinate, angle)`: the axial coordinate runs from `-r`
/// (the far side of cap `a`) to `L + r`, so each texel is one surface point.
struct CapsuleTexture {
    a: DVec3,
    axis: DVec3,
    e1: DVec3,
    e2: DVec3,
    u0: f64,
    du: f64,
    nu: usize,
    values: Vec<f32>,
}

const TEXTURE_ANGLES: usize = 48;

impl CapsuleTexture {
    fn lookup(&self, p: DVec3) -> f32 {
        let r = p - self.a;
        let u = r.dot(self.axis);
        let phi = r.dot(self.e2).atan2(r.dot(self.e1));
        let iu = (((u - self.u0) / self.du).round().max(0.0) as usize).min(self.nu - 1);
        let ia = ((phi / (2.0 * PI) + 1.0) * TEXTURE_ANGLES as f64).round() as usize % TEXTURE_ANGLES;
        self.values[iu * TEXTURE_ANGLES + ia]
    }
}

impl LitTargetSide {
    pub(super) fn new(
        scene: &Scene,
        normals: &SmoothNormals,
        leds: &IrLeds,
        materials: &IrMaterials,
        hand: Option<&Hand>,
    ) -> LitTargetSide {
        let occluder = hand.map(Hand::occluder);
        let target = scene.target();
        let bb = target.aabb().unwrap_or(geometry::Aabb { min: DVec3::ZERO, max: DVec3::ONE });
        let pixels = ((bb.size().x.max(bb.size().y) / 0.5).ceil() as usize).clamp(16, 2048);
        let view = TargetView::of(target, pixels);
        let caster = RayCaster::new(target);
        let scale = bb.size().length().max(1.0);
        let z_top = bb.max.z + 1.0;
        let convex = scene.is_convex();
        let hand_blocks = |a: DVec3, b: DVec3| occluder.as_ref().is_some_and(|o| o.blocks(a, b - a));
        let albedo = materials.target / PI;
        let (radiance, covered): (Vec<f32>, Vec<bool>) = (0..view.width * view.height)
            .into_par_iter()
            .map(|i| {
                let c = view.center(i % view.width, i / view.width);
                let Some((p, n, o, face)) = shading_point(&caster, target, normals, c, z_top, scale) else {
                    return (0.0, false);
                };
                let e = leds.irradiance(p, n, &|_, led| {
                    hand_blocks(o, led) || (!convex && caster.any_hit(o, led - o, 1e-9, 1.0, Some(face)))
                });
                ((albedo * e) as f32, true)
            })
            .unzip();
        let skin = match (&occluder, hand) {
            (Some(occ), Some(_)) => skin_textures(occ, leds, materials),
            _ => Vec::new(),
        };
        LitTargetSide { target: TargetImage { view, pixels: radiance, covered }, occluder, skin }
    }
}

impl LitTargetSide {
    /// This side (lit without a hand) with `hand` on the target: within `radius_mm` of
    /// `centre` (across the plate) the target's radiance loses the LEDs the hand blocks,
    /// exactly as [`LitTargetSide::new`] with the hand computes it there; farther out it keeps its
    /// radiance without the hand (the hand's shadow there is left out). The hand's skin is
    /// textured whole. What a camera sees near `centre` comes from there, through the
    /// converging light, and that is what a touch map needs, at a fraction of a frame's cost:
    /// the LEDs the hand blocks are subtracted (`e = e_without - sum over the LEDs the hand
    /// blocks and the target does not`), so the target's own shadow test runs only for those.
    pub(super) fn near(
        &self,
        scene: &Scene,
        normals: &SmoothNormals,
        leds: &IrLeds,
        materials: &IrMaterials,
        hand: &Hand,
        (centre, radius_mm): (DVec3, f64),
    ) -> LitTargetSide {
        let occ = hand.occluder();
        let target = scene.target();
        let view = &self.target.view;
        let caster = RayCaster::new(target);
        let bb = target.aabb().unwrap_or(geometry::Aabb { min: DVec3::ZERO, max: DVec3::ONE });
        let scale = bb.size().length().max(1.0);
        let z_top = bb.max.z + 1.0;
        let convex = scene.is_convex();
        let albedo = materials.target / PI;
        let mut pixels = self.target.pixels.clone();
        let r2 = radius_mm * radius_mm;
        let changed: Vec<(usize, f32)> = (0..view.width * view.height)
            .into_par_iter()
            .filter_map(|i| {
                let c = view.center(i % view.width, i / view.width);
                let (dx, dy) = (c.x - centre.x, c.y - centre.y);
                if !self.target.covered[i] || dx * dx + dy * dy > r2 {
                    return None;
                }
                let (p, n, o, face) = shading_point(&caster, target, normals, c, z_top, scale)?;
                // The light of the LEDs that the hand blocks and the target itself does not.
                let lost = leds.irradiance(p, n, &|_, led| {
                    !occ.blocks(o, led - o) || (!convex && caster.any_hit(o, led - o, 1e-9, 1.0, Some(face)))
                });
                (lost > 0.0).then(|| (i, (self.target.pixels[i] - (albedo * lost) as f32).max(0.0)))
            })
            .collect();
        for (i, v) in changed {
            pixels[i] = v;
        }
        let skin = skin_textures(&occ, leds, materials);
        LitTargetSide {
            target: TargetImage { view: *view, pixels, covered: self.target.covered.clone() },
            occluder: Some(occ),
            skin,
        }
    }
}

/// The target's surface under grid centre `c` (seen from `z_top` along the plate normal): the
/// point, its shading normal toward the plate, the point nudged off the surface for shadow
/// rays (by `1e-6 scale`), and the face.
fn shading_point(
    caster: &RayCaster,
    target: &geometry::Mesh,
    normals: &SmoothNormals,
    c: glam::DVec2,
    z_top: f64,
    scale: f64,
) -> Option<(DVec3, DVec3, DVec3, u32)> {
    let hit = caster.first_hit(DVec3::new(c.x, c.y, z_top), DVec3::NEG_Z, 0.0, f64::INFINITY, None)?;
    let p = DVec3::new(c.x, c.y, z_top - hit.t);
    let flat = target.cross(hit.triangle as usize);
    let n = normals.at(target, hit.triangle as usize, p);
    let n = if flat.z < 0.0 { -n } else { n };
    Some((p, n, p + n * (1e-6 * scale), hit.triangle))
}

/// Each capsule of `occ` textured with its LED-lit skin (the hand shadows its own skin).
fn skin_textures(occ: &Occluder, leds: &IrLeds, materials: &IrMaterials) -> Vec<CapsuleTexture> {
    occ.capsules()
        .iter()
        .map(|c| {
            let axis = (c.b - c.a).normalize_or(DVec3::Z);
            let e1 = axis.any_orthonormal_vector();
            let e2 = axis.cross(e1);
            let len = (c.b - c.a).length();
            let du = 1.0;
            let nu = ((len + 2.0 * c.radius) / du).ceil() as usize + 1;
            let u0 = -c.radius;
            let values = (0..nu * TEXTURE_ANGLES)
                .into_par_iter()
                .map(|t| {
                    let u = u0 + (t / TEXTURE_ANGLES) as f64 * du;
                    let phi = (t % TEXTURE_ANGLES) as f64 / TEXTURE_ANGLES as f64 * 2.0 * PI;
                    let radial = e1 * phi.cos() + e2 * phi.sin();
                    let (p, n) = if u < 0.0 || u > len {
                        let end = if u < 0.0 { c.a } else { c.b };
                        let du_end = if u < 0.0 { u } else { u - len };
                        let rr = (c.radius * c.radius - du_end * du_end).max(0.0).sqrt();
                        let p = end + axis * du_end + radial * rr;
                        (p, (p - end) / c.radius)
                    } else {
                        (c.a + axis * u + radial * c.radius, radial)
                    };
                    let o = p + n * 0.05;
                    let e = leds.irradiance(p, n, &|_, led| occ.blocks(o, led - o));
                    (materials.skin / PI * e) as f32
                })
                .collect();
            CapsuleTexture { a: c.a, axis, e1, e2, u0, du, nu, values }
        })
        .collect()
}

impl TargetSide for LitTargetSide {
    fn target_radiance(&self, p: DVec3) -> f32 {
        self.target.sample(p)
    }

    fn occluder(&self) -> Option<&Occluder> {
        self.occluder.as_ref()
    }

    fn occluder_radiance(&self, capsule: usize, p: DVec3, _n: DVec3) -> f32 {
        self.skin.get(capsule).map_or(0.0, |t| t.lookup(p))
    }
}
