//! The pinhole camera model (shared by projectors and cameras, simulated or real) and the
//! ray-cast map from a camera's pixels to the surface it sees: what a live touch sensor needs to
//! turn pixels into millimetres, with no simulation involved.

use glam::{DMat3, DVec2, DVec3};
use rayon::prelude::*;

use crate::{GeometryError, Mesh, RayCaster, Result};

/// A pinhole: intrinsics in pixels and a pose in the plate frame. The camera frame has `x` right,
/// `y` down, `z` forward; `rotation` maps camera axes to plate axes (its columns are them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pinhole {
    /// Image width (pixels).
    pub width: usize,
    /// Image height (pixels).
    pub height: usize,
    /// Focal lengths (pixels).
    pub fx: f64,
    /// Focal lengths (pixels).
    pub fy: f64,
    /// Principal point (pixels).
    pub cx: f64,
    /// Principal point (pixels).
    pub cy: f64,
    /// Centre of projection (mm).
    pub position: DVec3,
    /// Camera-to-plate rotation (may include a reflection for a mirrored pose).
    pub rotation: DMat3,
}

impl Pinhole {
    /// A pinhole at `position` looking at `target`, with horizontal field of view `hfov_rad`,
    /// square pixels and the principal point at the centre; `up` picks the roll.
    pub fn looking_at(
        position: DVec3,
        target: DVec3,
        up: DVec3,
        width: usize,
        height: usize,
        hfov_rad: f64,
    ) -> Result<Pinhole> {
        let forward = (target - position).normalize_or_zero();
        let right = forward.cross(up).normalize_or_zero();
        if forward == DVec3::ZERO || right == DVec3::ZERO || width == 0 || height == 0 {
            return Err(GeometryError::InvalidValue {
                field: "pinhole pose".into(),
                value: format!("{position:?} -> {target:?}"),
                fix: "the pinhole must look at a point other than its own position, not along `up`, with a non-empty image".into(),
            });
        }
        if !(hfov_rad > 0.01 && hfov_rad < 3.0) {
            return Err(GeometryError::InvalidValue {
                field: "field of view".into(),
                value: hfov_rad.to_degrees().to_string(),
                fix: "must lie between 0.6 and 170 degrees".into(),
            });
        }
        let down = forward.cross(right);
        let f = 0.5 * width as f64 / (0.5 * hfov_rad).tan();
        Ok(Pinhole {
            width,
            height,
            fx: f,
            fy: f,
            cx: 0.5 * width as f64,
            cy: 0.5 * height as f64,
            position,
            rotation: DMat3::from_cols(right, down, forward),
        })
    }

    /// The same pinhole seen in the plate: position and axes reflected in the mid-plane. A
    /// projector mirrored this way paints on the target what the original paints on the proxy.
    pub fn mirrored(&self) -> Pinhole {
        let m = DMat3::from_diagonal(DVec3::new(1.0, 1.0, -1.0));
        Pinhole { position: m * self.position, rotation: m * self.rotation, ..*self }
    }

    /// Pixel coordinates of plate point `x` (continuous; pixel `(i, j)` spans `[i, i+1) x [j, j+1)`),
    /// or `None` behind the pinhole.
    pub fn project(&self, x: DVec3) -> Option<DVec2> {
        let c = self.rotation.inverse() * (x - self.position);
        (c.z > 1e-9).then(|| DVec2::new(self.fx * c.x / c.z + self.cx, self.fy * c.y / c.z + self.cy))
    }

    /// Whether continuous pixel coordinates fall inside the image.
    pub fn inside(&self, p: DVec2) -> bool {
        p.x >= 0.0 && p.y >= 0.0 && p.x < self.width as f64 && p.y < self.height as f64
    }

    /// The unit direction (plate frame) of the ray through continuous pixel coordinates `p`.
    pub fn ray(&self, p: DVec2) -> DVec3 {
        (self.rotation * DVec3::new((p.x - self.cx) / self.fx, (p.y - self.cy) / self.fy, 1.0)).normalize()
    }

    /// The pose as a rigid transform that takes plate points into this pinhole's frame: `R^T (x - position)`.
    pub fn to_camera(&self, x: DVec3) -> DVec3 {
        self.rotation.inverse() * (x - self.position)
    }

    /// The optical axis (plate frame).
    pub fn forward(&self) -> DVec3 {
        self.rotation.col(2)
    }
}

/// Lens distortion in OpenCV's five-coefficient model (`k1, k2, p1, p2, k3`): a point
/// `(x, y)` on the normalised image plane (`z = 1`) is seen at
/// `x (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2)` and
/// `y (1 + k1 r^2 + k2 r^4 + k3 r^6) + p1 (r^2 + 2 y^2) + 2 p2 x y`. The order of the coefficients is
/// OpenCV's, so a `distortion` row read from a calibration file drops in unchanged.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Distortion {
    /// Radial, `r^2`.
    pub k1: f64,
    /// Radial, `r^4`.
    pub k2: f64,
    /// Tangential.
    pub p1: f64,
    /// Tangential.
    pub p2: f64,
    /// Radial, `r^6`.
    pub k3: f64,
}

impl Distortion {
    /// The coefficients in OpenCV's order.
    pub fn to_array(&self) -> [f64; 5] {
        [self.k1, self.k2, self.p1, self.p2, self.k3]
    }
    /// From OpenCV's order.
    pub fn from_array(c: [f64; 5]) -> Distortion {
        Distortion { k1: c[0], k2: c[1], p1: c[2], p2: c[3], k3: c[4] }
    }
    /// Where the lens puts normalised point `p`.
    pub fn distort(&self, p: DVec2) -> DVec2 {
        let (x, y) = (p.x, p.y);
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        DVec2::new(
            x * radial + 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x),
            y * radial + self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y,
        )
    }
    /// The normalised point the lens puts at `q` (fixed-point iteration, as OpenCV's
    /// `undistortPoints`; exact for no distortion, converged to 1e-12 for the mild lenses of
    /// cameras and projectors).
    pub fn undistort(&self, q: DVec2) -> DVec2 {
        if *self == Distortion::default() {
            return q;
        }
        let mut p = q;
        for _ in 0..50 {
            let next = p + (q - self.distort(p));
            if (next - p).length_squared() < 1e-24 {
                return next;
            }
            p = next;
        }
        p
    }
}

/// A calibrated lens: a [`Pinhole`] and its [`Distortion`]. What calibration recovers for a
/// camera or a projector, and what rendering casts its rays with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lens {
    /// Intrinsics and pose.
    pub pinhole: Pinhole,
    /// Its distortion.
    pub distortion: Distortion,
}

impl Lens {
    /// A lens without distortion.
    pub fn ideal(pinhole: Pinhole) -> Lens {
        Lens { pinhole, distortion: Distortion::default() }
    }
    /// Pixel coordinates of plate point `x`, or `None` behind the lens.
    pub fn project(&self, x: DVec3) -> Option<DVec2> {
        let pin = &self.pinhole;
        let c = pin.rotation.inverse() * (x - pin.position);
        (c.z > 1e-9).then(|| {
            let d = self.distortion.distort(DVec2::new(c.x / c.z, c.y / c.z));
            DVec2::new(pin.fx * d.x + pin.cx, pin.fy * d.y + pin.cy)
        })
    }
    /// The unit direction (plate frame) of the ray that the lens images at pixel coordinates `p`.
    pub fn ray(&self, p: DVec2) -> DVec3 {
        let pin = &self.pinhole;
        let n = self.distortion.undistort(DVec2::new((p.x - pin.cx) / pin.fx, (p.y - pin.cy) / pin.fy));
        (pin.rotation * DVec3::new(n.x, n.y, 1.0)).normalize()
    }
}

/// What one camera pixel's centre ray meets first on a mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraHit {
    /// Row-major pixel index.
    pub pixel: usize,
    /// The point met (mm, plate frame).
    pub point: DVec3,
    /// The mesh face it lies on.
    pub triangle: u32,
    /// The ray's unit direction.
    pub ray: DVec3,
}

/// For each pixel of `pin` whose centre ray meets `mesh`, the first point it meets (ray cast
/// with the BVH; in parallel). Pixels that see nothing are left out.
pub fn camera_hits(pin: &Pinhole, mesh: &Mesh) -> Vec<CameraHit> {
    let caster = RayCaster::new(mesh);
    (0..pin.width * pin.height)
        .into_par_iter()
        .filter_map(|pixel| {
            let p = DVec2::new((pixel % pin.width) as f64 + 0.5, (pixel / pin.width) as f64 + 0.5);
            let ray = pin.ray(p);
            let hit = caster.first_hit(pin.position, ray, 0.0, f64::INFINITY, None)?;
            Some(CameraHit { pixel, point: pin.position + ray * hit.t, triangle: hit.triangle, ray })
        })
        .collect()
}

/// A touch camera's pixel-to-surface map: per pixel of `pin` (row-major), the target point whose
/// image the pixel sees on the proxy (the plate mirrors the proxy point at the pixel's centre,
/// `(x, y, z) -> (x, y, -z)`) and the face it lies on (the same index in target and proxy), or
/// `None` where the pixel sees no proxy on the proxy's side of the plate (`z > 0`). Built from
/// the rig's geometry alone, so a live sensor and the simulated rig share it.
pub fn surface_map(pin: &Pinhole, proxy: &Mesh) -> Vec<Option<(DVec3, u32)>> {
    let mut out = vec![None; pin.width * pin.height];
    for h in camera_hits(pin, proxy).into_iter().filter(|h| h.point.z > 0.0) {
        out[h.pixel] = Some((DVec3::new(h.point.x, h.point.y, -h.point.z), h.triangle));
    }
    out
}

#[cfg(test)]
mod lens_tests {
    use super::*;

    #[test]
    fn undistort_inverts_distort_and_the_lens_round_trips() {
        let d = Distortion { k1: -0.12, k2: 0.03, p1: 0.001, p2: -0.0015, k3: 0.0 };
        for &(x, y) in &[(0.0, 0.0), (0.3, -0.2), (-0.45, 0.35), (0.5, 0.4)] {
            let p = DVec2::new(x, y);
            assert!((d.undistort(d.distort(p)) - p).length() < 1e-10, "{p}");
        }
        let pin =
            Pinhole::looking_at(DVec3::new(0.0, -400.0, 300.0), DVec3::new(0.0, 0.0, 150.0), DVec3::Z, 1366, 768, 0.7)
                .unwrap();
        let lens = Lens { pinhole: pin, distortion: d };
        for &(u, v) in &[(10.5, 20.5), (683.0, 384.0), (1300.2, 700.7)] {
            let p = DVec2::new(u, v);
            let x = pin.position + 500.0 * lens.ray(p);
            assert!((lens.project(x).unwrap() - p).length() < 1e-7, "{p}");
        }
        // Without distortion the lens is its pinhole.
        let ideal = Lens::ideal(pin);
        let x = DVec3::new(30.0, 20.0, 140.0);
        assert!((ideal.project(x).unwrap() - pin.project(x).unwrap()).length() < 1e-9);
    }
}
