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

use std::f64::consts::PI;

use geometry::{Mesh, Plate, RayCaster, SmoothNormals};
use glam::{DVec2, DVec3};
use optics::{
    GatherConfig, Occluder, Progress, ProxyPoint, Scene, TargetImage, TargetSide, TargetView, gather_on_proxy,
};
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use rayon::prelude::*;

use geometry::Pinhole;

use crate::{Hand, Result, SimError};

/// One IR LED: radiant intensity `intensity * cos(angle to axis)^exponent`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct IrLed {
    /// Position (plate frame, mm).
    pub position: DVec3,
    /// Unit axis of its beam.
    pub axis: DVec3,
    /// On-axis radiant intensity (relative units).
    pub intensity: f64,
    /// Beam exponent (1 = Lambertian; 1.5 gives a half-power half-angle of about 52 deg).
    pub exponent: f64,
}

/// LEDs per array in [`IrLeds::beside_plate`].
pub const LEDS_PER_ARRAY: usize = 30;

/// The LED arrays.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct IrLeds {
    /// The LEDs.
    pub leds: Vec<IrLed>,
}

impl IrLeds {
    /// The default: four 1D arrays of [`LEDS_PER_ARRAY`] LEDs, one along each edge of the
    /// plate, 20 mm outside it and 10 mm under its lower face, all aimed at `aim` (the target's
    /// centre). This is "next to the MMAP to illuminate the target object from wide
    /// directions" (Sec. 4.1). The paper does not say how many LEDs; an 850 nm LED bar has about
    /// 60 a metre, 30 along the plate's 488 mm edge. How many matters: each LED is a point,
    /// and casts the hand's shadow sharp on the target. With few LEDs, a hovering hand's shadow
    /// is a staircase of a few sharp steps; with a bar's many, the steps are small and most of
    /// the shadow's border is a ramp. Not where an edge of the hand runs parallel to a bar,
    /// though: the shadows from all of that bar's LEDs coincide, and that border stays sharp at
    /// any height. The touch detector rejects such long straight edges by their shape.
    pub fn beside_plate(plate: &Plate, aim: DVec3) -> IrLeds {
        let [hx, hy] = plate.half_size();
        let z = -0.5 * plate.thickness_mm - 10.0;
        let mut leds = Vec::new();
        let n = LEDS_PER_ARRAY;
        for i in 0..n {
            let f = (i as f64 + 0.5) / n as f64 * 2.0 - 1.0;
            for p in [
                DVec3::new(f * hx, -hy - 20.0, z),
                DVec3::new(f * hx, hy + 20.0, z),
                DVec3::new(-hx - 20.0, f * hy, z),
                DVec3::new(hx + 20.0, f * hy, z),
            ] {
                leds.push(IrLed {
                    position: p,
                    axis: (aim - p).normalize_or(-DVec3::Z),
                    // 8e4 in all per array, whatever the count.
                    intensity: 8.0e4 / n as f64,
                    exponent: 1.5,
                });
            }
        }
        IrLeds { leds }
    }

    /// Irradiance at surface point `p` with unit normal `n`, skipping LEDs for which
    /// `blocked(p, led)` holds.
    pub fn irradiance(&self, p: DVec3, n: DVec3, blocked: &dyn Fn(DVec3, DVec3) -> bool) -> f64 {
        let mut e = 0.0;
        for led in &self.leds {
            let d = led.position - p;
            let d2 = d.length_squared();
            let u = d / d2.sqrt();
            let cos_s = n.dot(u);
            let cos_l = -led.axis.dot(u);
            if cos_s <= 0.0 || cos_l <= 0.0 || blocked(p, led.position) {
                continue;
            }
            e += led.intensity * cos_l.powf(led.exponent) * cos_s / d2;
        }
        e
    }
}

/// IR reflectance (albedo) of the surfaces at 850 nm.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct IrMaterials {
    /// The target's surface.
    pub target: f64,
    /// Skin.
    pub skin: f64,
    /// The proxy's surface.
    pub proxy: f64,
}

impl Default for IrMaterials {
    fn default() -> Self {
        Self { target: 0.85, skin: 0.55, proxy: 0.85 }
    }
}

/// The IR camera: a pinhole (the paper's Basler acA720-520um: 720 x 540), an exposure (digital
/// numbers per unit proxy radiance), shot noise (`electrons_per_dn`) and Gaussian read noise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IrCamera {
    /// Intrinsics and pose.
    pub pinhole: Pinhole,
    /// Digital numbers per unit radiance.
    pub exposure: f64,
    /// Photo-electrons per digital number (shot noise: variance = signal / this, in DN^2).
    pub electrons_per_dn: f64,
    /// Read noise (DN, standard deviation).
    pub read_noise_dn: f64,
}

impl IrCamera {
    /// The default camera of a rig: 720 x 540, its lens framing the proxy (the proxy's bounding
    /// sphere spans 85 % of the width; 10 to 69 deg horizontal field of view), looking at the
    /// proxy's centre, where [`rig::default_ir_camera`] places it (as a researcher would: beside
    /// the default projector, outside the plate's footprint, seeing the most of the proxy's
    /// plate-facing surface). Exposure 1 until set, for example by [`IrRig::auto_exposure`];
    /// the paper's camera's noise ([`base::camera`]).
    pub fn for_rig(proxy: &Mesh, plate: &Plate) -> Result<IrCamera> {
        Ok(IrCamera::with_pinhole(rig::default_ir_camera(proxy, plate)?))
    }

    /// The camera a rig file gives ([`rig::IrCameraSpec`]: pose, field of view, resolution,
    /// checked as the rig file is: errors name `ir_camera.*`), noise and exposure as in
    /// [`IrCamera::for_rig`].
    pub fn posed(spec: &rig::IrCameraSpec) -> Result<IrCamera> {
        Ok(IrCamera::with_pinhole(spec.pinhole()?))
    }

    /// The paper's camera (exposure 1 until set, [`base::camera::SIM_ELECTRONS_PER_DN`],
    /// [`base::camera::SIM_READ_NOISE_DN`]) with `pinhole`'s pose and lens.
    pub fn with_pinhole(pinhole: Pinhole) -> IrCamera {
        IrCamera {
            pinhole,
            exposure: 1.0,
            electrons_per_dn: base::camera::SIM_ELECTRONS_PER_DN,
            read_noise_dn: base::camera::SIM_READ_NOISE_DN,
        }
    }

    /// Check the values.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &str, v: f64, fix: &str| {
            Err(SimError::InvalidValue { field: format!("ir_camera.{field}"), value: v.to_string(), fix: fix.into() })
        };
        if !(self.exposure.is_finite() && self.exposure > 0.0) {
            return bad("exposure", self.exposure, "must be a positive number (DN per unit radiance)");
        }
        if !(self.electrons_per_dn.is_finite() && self.electrons_per_dn > 0.0) {
            return bad("electrons_per_dn", self.electrons_per_dn, "must be positive (about 10 for this camera)");
        }
        if !(self.read_noise_dn.is_finite() && self.read_noise_dn >= 0.0) {
            return bad("read_noise_dn", self.read_noise_dn, "must be >= 0");
        }
        if self.pinhole.width * self.pinhole.height > base::limits::MAX_CAMERA_PIXELS {
            return bad("resolution", (self.pinhole.width * self.pinhole.height) as f64, "at most 16 megapixels");
        }
        Ok(())
    }
}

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

    /// Set the exposure so that the brightest 0.5 % of `radiance` (a frame without a hand)
    /// reaches `level_dn`.
    pub fn auto_exposure(&mut self, radiance: &[f32], level_dn: f64) {
        let mut v: Vec<f32> = radiance.iter().copied().filter(|v| *v > 0.0).collect();
        if v.is_empty() {
            return;
        }
        let k = ((v.len() as f64 * 0.995) as usize).min(v.len() - 1);
        let (_, q, _) = v.select_nth_unstable_by(k, f32::total_cmp);
        self.camera.exposure = level_dn / (*q as f64).max(1e-30);
    }

    /// The 8-bit frame the camera records of `radiance`, with shot and read noise (seeded).
    pub fn expose(&self, radiance: &[f32], seed: u64) -> Vec<u8> {
        let cam = &self.camera;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        radiance
            .iter()
            .map(|&l| {
                let s = cam.exposure * l as f64;
                let sigma = (s.max(0.0) / cam.electrons_per_dn + cam.read_noise_dn * cam.read_noise_dn).sqrt();
                let z: f64 = rng.sample(StandardNormal);
                let v = s + sigma * z;
                v.round().clamp(0.0, 255.0) as u8
            })
            .collect()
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

/// The target side lit by the LEDs: the target's radiance on a grid, the hand's on a texture.
struct LitTargetSide {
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
    fn new(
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
                let Some(hit) = caster.first_hit(DVec3::new(c.x, c.y, z_top), DVec3::NEG_Z, 0.0, f64::INFINITY, None)
                else {
                    return (0.0, false);
                };
                let p = DVec3::new(c.x, c.y, z_top - hit.t);
                let flat = target.cross(hit.triangle as usize);
                let n = normals.at(target, hit.triangle as usize, p);
                let n = if flat.z < 0.0 { -n } else { n };
                let o = p + n * (1e-6 * scale);
                let e = leds.irradiance(p, n, &|_, led| {
                    hand_blocks(o, led) || (!convex && caster.any_hit(o, led - o, 1e-9, 1.0, Some(hit.triangle)))
                });
                ((albedo * e) as f32, true)
            })
            .unzip();
        let skin = match (&occluder, hand) {
            (Some(occ), Some(_)) => occ
                .capsules()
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
                .collect(),
            _ => Vec::new(),
        };
        LitTargetSide { target: TargetImage { view, pixels: radiance, covered }, occluder, skin }
    }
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

/// The largest Sobel gradient magnitude of `image` (row-major, `width` wide) within `radius`
/// pixels of `at`: how sharp the sharpest edge there is.
pub fn edge_sharpness(image: &[f32], width: usize, at: DVec2, radius: f64) -> f64 {
    let height = image.len() / width.max(1);
    let px = |x: i64, y: i64| -> f64 {
        let x = x.clamp(0, width as i64 - 1) as usize;
        let y = y.clamp(0, height as i64 - 1) as usize;
        image[y * width + x] as f64
    };
    let r = radius.ceil() as i64;
    let (cx, cy) = (at.x.floor() as i64, at.y.floor() as i64);
    let mut best = 0.0f64;
    for y in (cy - r).max(1)..=(cy + r).min(height as i64 - 2) {
        for x in (cx - r).max(1)..=(cx + r).min(width as i64 - 2) {
            if ((x - cx) as f64).hypot((y - cy) as f64) > radius {
                continue;
            }
            let gx = px(x + 1, y - 1) + 2.0 * px(x + 1, y) + px(x + 1, y + 1)
                - px(x - 1, y - 1)
                - 2.0 * px(x - 1, y)
                - px(x - 1, y + 1);
            let gy = px(x - 1, y + 1) + 2.0 * px(x, y + 1) + px(x + 1, y + 1)
                - px(x - 1, y - 1)
                - 2.0 * px(x, y - 1)
                - px(x + 1, y - 1);
            best = best.max(gx.hypot(gy));
        }
    }
    best
}
