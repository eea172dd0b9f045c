//! The IR path for touch sensing (the paper's Sec. 3.4 and 4.4).
//!
//! 1. 850 nm LED arrays beside the plate light the target side: the target and the hand's skin.
//!    The hand shadows the LEDs, and its fingers shadow one another.
//! 2. The plate carries that IR appearance back onto the proxy ([`optics::gather_on_proxy`]:
//!    converging light, the three stray classes, the hand as occluder and as emitter).
//! 3. An IR camera looking at the proxy turns the proxy's radiance into an 8-bit frame, with
//!    exposure, shot noise and read noise. The noise is seeded.
//!
//! Whether a finger's edge comes out sharp or blurred follows from where the finger is, through
//! the ray model. Nothing in this module paints it.
//!
//! Assumptions, all stated for the researcher:
//! - The LEDs aim down at the target. Their direct light into the plate is neglected.
//! - Surfaces are Lambertian at 850 nm: target and proxy albedo 0.85 (white PLA), skin 0.55.
//! - There is no interreflection between hand and target, and no ambient IR.
//! - The camera's visible-cut filter removes the projector.
//! - What the camera sees beyond the proxy is black.
//! - The target's LED-lit radiance is tabulated on a 0.5 mm grid along the plate normal. The
//!   grid holds the surface nearest the plate: exact for height-field targets (plane,
//!   hemisphere), the top layer for overhangs.

mod camera;
mod leds;
mod lit;

pub use camera::{IrCamera, edge_sharpness};
pub use leds::{IrLed, IrLeds, IrMaterials, LED_BARS, LEDS_PER_ARRAY};

use std::f64::consts::PI;

use geometry::{Mesh, Pinhole, RayCaster, SmoothNormals};
use glam::{DVec2, DVec3};
use optics::{GatherConfig, Progress, ProxyPoint, Scene, gather_on_proxy};

use crate::{Hand, Result, SimError};
use lit::LitTargetSide;

/// A touched (or hovered-over) point and where it is: the ground truth of a frame.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TouchTruth {
    /// The point on the target under the fingertip (mm).
    pub target_mm: DVec3,
    /// Its mirror on the proxy, where the camera sees it (mm).
    pub proxy_mm: DVec3,
    /// Its camera pixel (continuous coordinates), when the camera sees that proxy point.
    pub pixel: Option<DVec2>,
    /// Whether the finger touches (rather than hovers).
    pub touching: bool,
}

/// An 8-bit IR frame with its ground truth.
#[derive(Debug, Clone, PartialEq)]
pub struct IrFrame {
    /// Width.
    pub width: usize,
    /// Height.
    pub height: usize,
    /// Pixel values, row-major, row 0 at the top.
    pub pixels: Vec<u8>,
    /// The touched points.
    pub truth: Vec<TouchTruth>,
}

/// The target side lit by the rig's LEDs without a hand ([`IrRig::lit_base`]).
pub struct LitBase(LitTargetSide);

/// The IR side of a rig: LEDs, the camera, materials, and the camera pixels that see the proxy.
pub struct IrRig<'a> {
    /// The optics scene.
    pub scene: &'a Scene,
    /// The LEDs.
    pub leds: IrLeds,
    /// The camera.
    pub camera: IrCamera,
    /// Surface reflectances.
    pub materials: IrMaterials,
    /// The plate integration's settings.
    pub gather: GatherConfig,
    /// The open holes (a mask), all when `None`.
    pub open: Option<Vec<bool>>,
    proxy: Mesh,
    /// `(pixel index, proxy point, proxy face)` for each camera pixel that sees the proxy.
    seen: Vec<(usize, ProxyPoint, u32)>,
    /// The target's shading normals.
    target_normals: SmoothNormals,
}

/// Surfaces are shaded with normals interpolated across edges up to this sharp, not facet by
/// facet ([`SmoothNormals`]): meshes are taken as tessellations of smooth objects, and sharper
/// edges (a board's, the dome's rim: 90 deg) as edges of the object. 60 deg, because the
/// 3674-face bunny's faces meet at up to 120 deg on its thin ears: at 30 deg its IR background
/// stayed stepped at a quarter of its edges, at 60 at a fifteenth, and the steps, which a
/// hand's shadow changes, were taken for touches.
pub const SHADING_CREASE_DEG: f64 = 60.0;

impl<'a> IrRig<'a> {
    /// The IR side of `scene` with the default LEDs and camera.
    pub fn new(scene: &'a Scene, gather: GatherConfig) -> Result<IrRig<'a>> {
        IrRig::with_camera(scene, None, gather)
    }

    /// The IR side of `scene` with the default LEDs and the camera `spec` gives (a rig file's
    /// `[ir_camera]`), or the default camera ([`IrCamera::for_rig`]) without one.
    pub fn with_camera(scene: &'a Scene, spec: Option<&rig::IrCameraSpec>, gather: GatherConfig) -> Result<IrRig<'a>> {
        let proxy = geometry::proxy_of(scene.target());
        let camera = match spec {
            Some(spec) => IrCamera::posed(spec)?,
            None => IrCamera::for_rig(&proxy, &scene.plate())?,
        };
        let aim = scene.target().aabb().map_or(DVec3::new(0.0, 0.0, -200.0), |b| b.center());
        let leds = IrLeds::beside_plate(&scene.plate(), aim);
        let ir = IrRig::with(scene, camera, leds, IrMaterials::default(), gather)?;
        if let Some(spec) = spec.filter(|_| ir.pixels_on_proxy() == 0) {
            // A rig file's camera that misses the proxy would only give black frames.
            return Err(SimError::InvalidValue {
                field: "ir_camera.look_at_mm".into(),
                value: format!("{:?}", spec.look_at_mm),
                fix: "the camera sees none of the proxy: aim it at the proxy (z > 0, the target's mirror), within its field of view".into(),
            });
        }
        Ok(ir)
    }

    /// The IR side of `scene` as `rig` describes it: its `[ir_camera]` and its `[ir_leds]`,
    /// the defaults ([`IrCamera::for_rig`], [`IrLeds::beside_plate`]) where it gives none.
    pub fn for_rig(scene: &'a Scene, rig: &rig::Rig, gather: GatherConfig) -> Result<IrRig<'a>> {
        IrRig::for_rig_camera(scene, rig, rig.ir_camera.as_ref(), gather)
    }

    /// [`IrRig::for_rig`] through camera `spec` (one of the rig's `[[ir_camera]]`; the default
    /// camera with none).
    pub fn for_rig_camera(
        scene: &'a Scene,
        rig: &rig::Rig,
        spec: Option<&rig::IrCameraSpec>,
        gather: GatherConfig,
    ) -> Result<IrRig<'a>> {
        let mut ir = IrRig::with_camera(scene, spec, gather)?;
        if let Some(spec) = &rig.ir_leds {
            let aim = scene.target().aabb().map_or(DVec3::new(0.0, 0.0, -200.0), |b| b.center());
            ir.leds = IrLeds::from_spec(spec, aim);
        }
        Ok(ir)
    }

    /// The IR side with a given camera, LEDs and materials.
    pub fn with(
        scene: &'a Scene,
        camera: IrCamera,
        leds: IrLeds,
        materials: IrMaterials,
        gather: GatherConfig,
    ) -> Result<IrRig<'a>> {
        camera.validate()?;
        gather.validate()?;
        for (name, a) in [("target", materials.target), ("skin", materials.skin), ("proxy", materials.proxy)] {
            if !(0.0..=1.0).contains(&a) {
                return Err(SimError::InvalidValue {
                    field: format!("ir_materials.{name}"),
                    value: a.to_string(),
                    fix: "an albedo lies in [0, 1]".into(),
                });
            }
        }
        let proxy = geometry::proxy_of(scene.target());
        let crease = SHADING_CREASE_DEG.to_radians();
        let seen = camera_hits(&camera.pinhole, &proxy, &SmoothNormals::new(&proxy, crease));
        let target_normals = SmoothNormals::new(scene.target(), crease);
        Ok(IrRig { scene, leds, camera, materials, gather, open: None, proxy, seen, target_normals })
    }

    /// How many camera pixels see the proxy.
    pub fn pixels_on_proxy(&self) -> usize {
        self.seen.len()
    }

    /// Per camera pixel (row-major): the target point whose image the pixel sees on the proxy
    /// (the mirror of the proxy point at the pixel's centre) and the face it lies on (the same
    /// index in target and proxy). The touch sensor's lookup map, from the rig's geometry.
    pub fn surface_map(&self) -> Vec<Option<(DVec3, u32)>> {
        let mut out = vec![None; self.camera.pinhole.width * self.camera.pinhole.height];
        for (i, p, face) in &self.seen {
            let q = p.position;
            out[*i] = Some((DVec3::new(q.x, q.y, -q.z), *face));
        }
        out
    }

    /// The proxy's radiance in each camera pixel (row-major; 0 where the camera sees no proxy),
    /// noise-free, with `hand` (if any) on the target side.
    pub fn radiance(&self, hand: Option<&Hand>, progress: &dyn Progress) -> Result<Vec<f32>> {
        let side = LitTargetSide::new(self.scene, &self.target_normals, &self.leds, &self.materials, hand);
        let points: Vec<ProxyPoint> = self.seen.iter().map(|s| s.1).collect();
        let e = gather_on_proxy(self.scene, &points, &side, self.open.as_deref(), &self.gather, progress)?;
        let mut out = vec![0f32; self.camera.pinhole.width * self.camera.pinhole.height];
        for ((i, _, _), e) in self.seen.iter().zip(e) {
            out[*i] = (self.materials.proxy / PI) as f32 * e;
        }
        Ok(out)
    }

    /// The target side lit without a hand, kept for [`IrRig::radiance_near`].
    pub fn lit_base(&self) -> LitBase {
        LitBase(LitTargetSide::new(self.scene, &self.target_normals, &self.leds, &self.materials, None))
    }

    /// The camera pixels (frame indices, ascending) whose proxy point mirrors to within
    /// `radius_mm` of target point `p`.
    pub fn pixels_near(&self, p: DVec3, radius_mm: f64) -> Vec<usize> {
        let q = DVec3::new(p.x, p.y, -p.z);
        self.pixels_where(|at| (at - q).length() <= radius_mm)
    }

    /// The camera pixels (frame indices, ascending) whose proxy point mirrors to within
    /// `radius_mm` of target point `p` across the plate (in the plate's plane, at any depth).
    pub fn pixels_across(&self, p: DVec3, radius_mm: f64) -> Vec<usize> {
        let r2 = radius_mm * radius_mm;
        self.pixels_where(|at| (at.x - p.x).powi(2) + (at.y - p.y).powi(2) <= r2)
    }

    /// The camera pixels (frame indices, ascending) whose proxy point satisfies `keep`.
    fn pixels_where(&self, keep: impl Fn(DVec3) -> bool) -> Vec<usize> {
        self.seen.iter().filter(|s| keep(s.1.position)).map(|s| s.0).collect()
    }

    /// The noise-free proxy radiance at camera `pixels` (frame indices; 0 for one that sees no
    /// proxy) with `hand` on the target, where the hand's shadow on the target is taken within
    /// `radius_mm` of `centre` and left out farther off (the radiance there is `base`'s).
    /// Equal to [`IrRig::radiance`] at those pixels when the radius holds the whole shadow; near a
    /// contact, where the camera sees the converging light from the contact's neighbourhood, a
    /// radius of some tens of mm gives it at a small part of a frame's cost (a touch map's
    /// hundreds of hands).
    pub fn radiance_near(
        &self,
        base: &LitBase,
        hand: &Hand,
        centre: DVec3,
        radius_mm: f64,
        pixels: &[usize],
    ) -> Result<Vec<f32>> {
        let side =
            base.0.near(self.scene, &self.target_normals, &self.leds, &self.materials, hand, (centre, radius_mm));
        let at: Vec<Option<usize>> = pixels.iter().map(|px| self.seen.binary_search_by_key(px, |s| s.0).ok()).collect();
        let points: Vec<ProxyPoint> = at.iter().flatten().map(|&k| self.seen[k].1).collect();
        let e = gather_on_proxy(self.scene, &points, &side, self.open.as_deref(), &self.gather, &())?;
        let mut e = e.into_iter();
        let scale = (self.materials.proxy / PI) as f32;
        Ok(at.iter().map(|k| k.and_then(|_| e.next()).map_or(0.0, |v| scale * v)).collect())
    }

    /// Set the exposure so that the brightest 0.5 % of `radiance` (a frame without a hand)
    /// reaches `level_dn` ([`IrCamera::auto_exposure`]).
    pub fn auto_exposure(&mut self, radiance: &[f32], level_dn: f64) {
        self.camera.auto_exposure(radiance, level_dn);
    }

    /// The 8-bit frame the camera records of `radiance`, with shot and read noise (seeded;
    /// [`IrCamera::expose`]).
    pub fn expose(&self, radiance: &[f32], seed: u64) -> Vec<u8> {
        self.camera.expose(radiance, seed)
    }

    /// The ground truth of `hand`: its contacts, their proxy mirrors and camera pixels.
    pub fn truth(&self, hand: &Hand) -> Vec<TouchTruth> {
        let caster = RayCaster::new(&self.proxy);
        let pin = &self.camera.pinhole;
        hand.contacts
            .iter()
            .map(|&c| {
                let q = DVec3::new(c.x, c.y, -c.z);
                let pixel = pin.project(q).filter(|p| pin.inside(*p)).filter(|_| {
                    let d = q - pin.position;
                    let len = d.length();
                    // Visible when the first proxy surface along the ray is q itself.
                    caster.first_hit(pin.position, d / len, 0.0, f64::INFINITY, None).is_some_and(|h| h.t > len - 1.0)
                });
                TouchTruth {
                    target_mm: c,
                    proxy_mm: q,
                    pixel,
                    touching: matches!(hand.pose, crate::HandPose::Touching),
                }
            })
            .collect()
    }

    /// A whole frame: radiance with `hand`, exposed with the current exposure, and its truth.
    pub fn frame(&self, hand: Option<&Hand>, seed: u64, progress: &dyn Progress) -> Result<(IrFrame, Vec<f32>)> {
        let radiance = self.radiance(hand, progress)?;
        let pixels = self.expose(&radiance, seed);
        let truth = hand.map(|h| self.truth(h)).unwrap_or_default();
        Ok((IrFrame { width: self.camera.pinhole.width, height: self.camera.pinhole.height, pixels, truth }, radiance))
    }
}

/// The proxy point each camera pixel sees (pixel centres), with its shading normal facing the
/// camera.
fn camera_hits(pin: &Pinhole, proxy: &Mesh, normals: &SmoothNormals) -> Vec<(usize, ProxyPoint, u32)> {
    geometry::camera_hits(pin, proxy)
        .into_iter()
        .filter_map(|h| {
            let flat = proxy.cross(h.triangle as usize);
            let n = normals.at(proxy, h.triangle as usize, h.point);
            let n = if flat.dot(h.ray) > 0.0 { -n } else { n };
            (h.point.z > 0.0 && n != DVec3::ZERO).then_some((
                h.pixel,
                ProxyPoint { position: h.point, normal: n },
                h.triangle,
            ))
        })
        .collect()
}
