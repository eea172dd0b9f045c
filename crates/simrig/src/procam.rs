//! The proxy side as a calibration camera sees it: a checkerboard held in front of the
//! projector, or the proxy itself, lit by whatever the projector shows, recorded with the
//! paper's camera noise. The calibration twin renders its frames here, so a calibration can be
//! checked against the poses it should recover.
//!
//! The light model: a surface point of reflectance `a` with normal `n`, at distance `d` from the
//! projector, receives `intensity * s(v) * |cos| / d^2` from the projector pixel `v` that covers
//! it (nearest pixel, no defocus) plus an ambient `ambient` (as a fraction of what projector
//! white gives at the exposure's reference distance); the camera pixel integrates the radiance
//! `a * E / pi` of `samples x samples` points across it (the board's edges are anti-aliased as a
//! real sensor's are). The proxy is matte white ([`PROXY_ALBEDO`]) and shadows itself from the
//! projector (ray cast).

use geometry::{Board, BoardPose, Mesh, Pinhole, RayCaster};
use glam::{DMat3, DVec2, DVec3};
use rand::{Rng, SeedableRng};
use rayon::prelude::*;

use crate::{IrCamera, Projector, ProjectorImage, Result, SimError};

/// The proxy's reflectance (white print, matte).
pub const PROXY_ALBEDO: f64 = 0.8;

/// What the calibration camera looks at.
#[derive(Debug, Clone, Copy)]
pub enum ProcamSurface<'a> {
    /// A checkerboard at a pose (and nothing behind it: the background is dark).
    Board(&'a Board, BoardPose),
    /// The proxy mesh (plate frame).
    Proxy(&'a Mesh),
}

/// One camera-pixel sample: the projector pixel that lights it (row-major index) and the light
/// per unit projector response it reflects; `u32::MAX` where no projector pixel reaches it.
#[derive(Debug, Clone, Copy)]
struct Sample {
    projector_pixel: u32,
    lit: f32,
    ambient: f32,
}

/// The geometry of one camera view, computed once: for every sub-pixel sample what lights it.
/// [`ProcamView::frame`] then records a frame for any projector image cheaply.
#[derive(Debug, Clone)]
pub struct ProcamView {
    camera: IrCamera,
    projector: Projector,
    samples_per_pixel: usize,
    samples: Vec<Sample>,
}

impl ProcamView {
    /// The view of `surface` by `camera` (its pinhole, noise and exposure) under `projector`,
    /// with `samples x samples` samples per pixel and `ambient` light.
    pub fn new(
        camera: &IrCamera,
        projector: &Projector,
        surface: ProcamSurface<'_>,
        samples: usize,
        ambient: f64,
    ) -> Result<ProcamView> {
        camera.validate()?;
        projector.validate()?;
        let n = samples.clamp(1, 4);
        let pin = camera.pinhole;
        let caster = match surface {
            ProcamSurface::Proxy(mesh) => Some(RayCaster::new(mesh)),
            ProcamSurface::Board(b, _) => {
                b.validate_for_stereo().map_err(|e| SimError::InvalidValue {
                    field: "board".into(),
                    value: format!("{b:?}"),
                    fix: e.to_string(),
                })?;
                None
            }
        };
        let proj = projector.pinhole;
        let sample_at = |p: DVec2| -> Sample {
            let none = Sample { projector_pixel: u32::MAX, lit: 0.0, ambient: 0.0 };
            let ray = pin.ray(p);
            let (x, normal, albedo) = match (&surface, &caster) {
                (ProcamSurface::Board(board, pose), _) => {
                    let Some((t, q)) = pose.intersect(pin.position, ray) else { return none };
                    let Some(a) = board.albedo(q) else { return none };
                    (pin.position + t * ray, pose.normal(), a)
                }
                (ProcamSurface::Proxy(mesh), Some(caster)) => {
                    let Some(hit) = caster.first_hit(pin.position, ray, 0.0, f64::INFINITY, None) else { return none };
                    let x = pin.position + hit.t * ray;
                    (x, mesh.cross(hit.triangle as usize).normalize_or_zero(), PROXY_ALBEDO)
                }
                _ => return none,
            };
            let ambient = (albedo * ambient) as f32;
            let to_proj = proj.position - x;
            let d2 = to_proj.length_squared();
            let cos = (to_proj.dot(normal) / d2.sqrt()).abs();
            let shadowed = caster.as_ref().is_some_and(|c| {
                // Lit only from the side the camera sees, and not through the mesh.
                normal.dot(to_proj) * normal.dot(-ray) <= 0.0
                    || c.any_hit(x + to_proj * 1e-6, to_proj, 1e-6, 1.0 - 1e-6, None)
            });
            match proj.project(x).filter(|q| proj.inside(*q)) {
                Some(q) if !shadowed => Sample {
                    projector_pixel: (q.y as usize * proj.width + q.x as usize) as u32,
                    lit: (albedo * projector.intensity * cos / d2) as f32,
                    ambient,
                },
                _ => Sample { ambient, ..none },
            }
        };
        let samples: Vec<Sample> = (0..pin.width * pin.height)
            .into_par_iter()
            .flat_map_iter(|i| {
                let (px, py) = ((i % pin.width) as f64, (i / pin.width) as f64);
                (0..n * n).map(move |k| {
                    DVec2::new(px + ((k % n) as f64 + 0.5) / n as f64, py + ((k / n) as f64 + 0.5) / n as f64)
                })
            })
            .map(sample_at)
            .collect();
        Ok(ProcamView { camera: *camera, projector: *projector, samples_per_pixel: n * n, samples })
    }

    /// The camera's size.
    pub fn size(&self) -> (usize, usize) {
        (self.camera.pinhole.width, self.camera.pinhole.height)
    }

    /// Set the exposure so that projector white on the brightest 0.5 % of the view reaches
    /// `level_dn` ([`IrCamera::auto_exposure`]).
    pub fn auto_expose(&mut self, level_dn: f64) {
        let white = ProjectorImage::uniform(self.projector.pinhole.width, self.projector.pinhole.height, 1.0);
        self.camera.exposure = 1.0;
        let radiance = self.radiance(&white);
        self.camera.auto_exposure(&radiance, level_dn);
    }

    /// The radiance per camera pixel with the projector showing `image` (which must have the
    /// projector's size: a pattern is shown pixel for pixel).
    pub fn radiance(&self, image: &ProjectorImage) -> Vec<f32> {
        let n = self.samples_per_pixel;
        let lut: Vec<f32> = (0..=255).map(|v| self.projector.response(v as f32 / 255.0) as f32).collect();
        let same_size = image.width == self.projector.pinhole.width && image.height == self.projector.pinhole.height;
        self.samples
            .par_chunks(n)
            .map(|px| {
                let s: f32 = px
                    .iter()
                    .map(|s| {
                        let lit = if s.projector_pixel == u32::MAX || !same_size {
                            0.0
                        } else {
                            let v = image.values[s.projector_pixel as usize];
                            s.lit * lut[(v.clamp(0.0, 1.0) * 255.0).round() as usize]
                        };
                        (lit + s.ambient * self.ambient_scale()) / std::f32::consts::PI
                    })
                    .sum();
                s / n as f32
            })
            .collect()
    }

    fn ambient_scale(&self) -> f32 {
        // Ambient is given as a fraction of projector white at the projector's distance to the
        // camera's aim point.
        let d = (self.projector.pinhole.position - self.camera.pinhole.position).length().max(1.0) * 3.0;
        (self.projector.intensity / (d * d)) as f32
    }

    /// A frame of the projector showing `image`: 8-bit, with the camera's shot and read noise
    /// (seeded by `seed`; [`IrCamera::expose`]).
    pub fn frame(&self, image: &ProjectorImage, seed: u64) -> Vec<u8> {
        self.camera.expose(&self.radiance(image), seed)
    }
}

/// `count` board poses a person would hold for a calibration (seeded): the board between the
/// projector and the proxy, 55 to 80 % of the way from the projector to `aim`, its centre
/// scattered across the middle of the projector's view, turned to face between the projector
/// and the camera and tilted by 15 to 40 deg about a random axis in its plane. Only poses where
/// every inner corner (and a square's width around it) is inside both the camera's and the
/// projector's images are kept.
pub fn board_poses(
    camera: &Pinhole,
    projector: &Pinhole,
    board: &Board,
    aim: DVec3,
    count: usize,
    seed: u64,
) -> Vec<BoardPose> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::new();
    let span = (aim - projector.position).length();
    let mut tries = 0;
    while out.len() < count && tries < 2000 * count.max(1) {
        tries += 1;
        let along = span * rng.random_range(0.55..0.8);
        let spread = 0.12 * along;
        let centre = projector.position
            + projector.forward() * along
            + projector.rotation.col(0) * rng.random_range(-spread..spread)
            + projector.rotation.col(1) * rng.random_range(-spread..spread) * 0.6;
        let eye = 0.5 * (camera.position + projector.position);
        let normal = (centre - eye).normalize(); // board z points away from the viewers
        let up = if normal.z.abs() > 0.9 { DVec3::Y } else { DVec3::Z };
        let x = up.cross(normal).normalize();
        let y = normal.cross(x);
        let face = DMat3::from_cols(x, y, normal);
        let roll = rng.random_range(-0.35..0.35);
        let axis_angle = rng.random_range(0.0..std::f64::consts::TAU);
        let tilt = rng.random_range(15f64..40.0).to_radians();
        let axis = DVec3::new(axis_angle.cos(), axis_angle.sin(), 0.0);
        let rotation = face * DMat3::from_axis_angle(axis, tilt) * DMat3::from_rotation_z(roll);
        let origin = centre - rotation * board.center();
        let pose = BoardPose { rotation, origin };
        let margin = board.square_mm;
        let ok = board.corners().iter().all(|c| {
            [
                DVec3::ZERO,
                DVec3::new(margin, margin, 0.0),
                DVec3::new(-margin, -margin, 0.0),
                DVec3::new(margin, -margin, 0.0),
                DVec3::new(-margin, margin, 0.0),
            ]
            .iter()
            .all(|d| {
                let p = pose.to_plate(*c + *d);
                [camera, projector].iter().all(|pin| pin.project(p).is_some_and(|q| pin.inside(q)))
            })
        });
        // Both see the board's front (the side facing them).
        let faces = [camera.position, projector.position].iter().all(|e| (origin - *e).dot(pose.normal()) > 0.0);
        if ok && faces {
            out.push(pose);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_lit_board_shows_its_squares_and_a_dark_projector_leaves_it_dim() {
        let proj = Projector::new(DVec3::new(0.0, -450.0, 150.0), DVec3::new(0.0, 0.0, 150.0)).unwrap();
        let pin =
            Pinhole::looking_at(DVec3::new(150.0, -450.0, 150.0), DVec3::new(0.0, 0.0, 150.0), DVec3::Z, 320, 256, 0.8)
                .unwrap();
        let camera = IrCamera::with_pinhole(pin);
        let board = Board::default();
        let poses = board_poses(&pin, &proj.pinhole, &board, DVec3::new(0.0, 0.0, 150.0), 3, 7);
        assert_eq!(poses.len(), 3);
        let mut view = ProcamView::new(&camera, &proj, ProcamSurface::Board(&board, poses[0]), 2, 0.02).unwrap();
        view.auto_expose(230.0);
        let (w, h) = view.size();
        let white = view.frame(&ProjectorImage::uniform(1366, 768, 1.0), 1);
        let black = view.frame(&ProjectorImage::uniform(1366, 768, 0.0), 2);
        assert_eq!(white.len(), w * h);
        // The corners' image: a white square next to a black one differ by the print's contrast.
        let c = pin.project(poses[0].to_plate(board.corners()[10] + DVec3::new(5.0, 5.0, 0.0))).unwrap();
        let d = pin.project(poses[0].to_plate(board.corners()[10] + DVec3::new(-5.0, 5.0, 0.0))).unwrap();
        let at = |f: &[u8], p: DVec2| f[p.y as usize * w + p.x as usize] as f64;
        let (a, b) = (at(&white, c), at(&white, d));
        assert!(a.max(b) > 5.0 * a.min(b), "{a} {b}");
        assert!(at(&black, c).max(at(&black, d)) < 0.2 * a.max(b));
    }
}

#[cfg(test)]
mod anchor_tests {
    use super::*;

    #[test]
    fn the_default_calibration_camera_sees_a_board_on_the_plate_in_the_paper_rigs() {
        for name in ["paper-plane", "paper-bunny", "paper-hemisphere"] {
            let Ok(rig) = rig::Rig::builtin(name) else { continue };
            let placed = rig.place().unwrap();
            let cam = rig::default_camera(&placed.proxy).unwrap();
            let a = geometry::board::anchor_spot(&cam, &Board::default(), &rig.plate, &placed.proxy);
            assert!(a.is_some(), "{name}");
            // And it sees the whole proxy.
            assert!(placed.proxy.positions.iter().all(|p| cam.project(*p).is_some_and(|q| cam.inside(q))), "{name}");
        }
    }
}
