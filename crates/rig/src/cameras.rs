//! Where a rig's projector and IR camera stand when the rig file does not say: the placements a
//! researcher would choose, from the proxy and the plate alone. Both the simulated rig and the
//! live touch sensor take the IR camera from here ([`Rig::ir_camera`]), so that a rig file
//! without `[ir_camera]` means the same camera to both.

use geometry::{GeometryError, Mesh, Pinhole, Plate, RayCaster};
use glam::{DVec2, DVec3};
use rayon::prelude::*;

use crate::{IrCameraSpec, Rig};

/// Where the default projector stands, and the proxy's centre it looks at: on the proxy's side,
/// 450 mm from the proxy's centre in the direction the proxy's plate-facing surface faces (kept
/// on the proxy side: its height is half the proxy centre's).
pub fn default_viewpoint(proxy: &Mesh) -> Result<(DVec3, DVec3), GeometryError> {
    let bb = proxy.aabb().ok_or(GeometryError::InvalidValue {
        field: "proxy".into(),
        value: "empty".into(),
        fix: "the proxy needs triangles".into(),
    })?;
    let c = bb.center();
    // Area-weighted normal of the faces that look toward the plate (-z).
    let mut n = DVec3::ZERO;
    for t in 0..proxy.triangles.len() {
        let a = proxy.cross(t);
        if a.z < 0.0 {
            n += a;
        }
    }
    let side = DVec2::new(n.x, n.y);
    let side = if side.length() > 1e-9 * n.length().max(1e-300) { side.normalize() } else { DVec2::new(0.0, -1.0) };
    Ok((DVec3::new(c.x + 450.0 * side.x, c.y + 450.0 * side.y, 0.5 * c.z), c))
}

/// The default IR camera of a proxy under `plate`: 720 x 540 pixels, its lens fitted to the
/// proxy.
///
/// Where it stands is chosen as a researcher would, from candidates beside the default
/// projector ([`default_viewpoint`]): turned 30 deg either way about the vertical through the
/// proxy's centre, so it neither blocks the projector nor stands in its beam; outside the
/// plate's footprint (40 mm beyond its edge, beyond the LED arrays), so it blocks none of the
/// light between the proxy and the plate; on the proxy's side, 20 mm or more from the plate, 10
/// to 70 deg above the proxy centre's horizontal, at the least distance that allows or 100 or
/// 200 mm farther out.
///
/// It takes the candidate that sees the most of the proxy's plate-facing surface, counted as
/// projected area (area times the cosine of the viewing angle, each face's centre checked for
/// visibility by ray casting). With the lens fitted to the proxy, that is what decides how many
/// pixels carry the target's IR image, and how obliquely. From there, a dome's far half is seen
/// at grazing angles, if at all: no such place looks down on the paper's 80 mm hemisphere 300 mm
/// under the plate steeper than about 45 deg. (Neither does the projector light it.)
pub fn default_ir_camera(proxy: &Mesh, plate: &Plate) -> Result<Pinhole, GeometryError> {
    let (projector, centre) = default_viewpoint(proxy)?;
    let radius = proxy.aabb().map_or(100.0, |b| 0.5 * b.size().length());
    let azimuth0 = (projector.y - centre.y).atan2(projector.x - centre.x);
    let [hx, hy] = plate.half_size().map(|h| h + 40.0);
    let caster = RayCaster::new(proxy);
    // The plate-facing faces (normals toward the plate, -z on the proxy side): centre,
    // area vector.
    let faces: Vec<(DVec3, DVec3)> = (0..proxy.triangles.len())
        .filter_map(|t| {
            let a = 0.5 * proxy.cross(t);
            let [i, j, k] = proxy.triangles[t];
            let c = (proxy.positions[i as usize] + proxy.positions[j as usize] + proxy.positions[k as usize]) / 3.0;
            (a.z < 0.0).then_some((c, a))
        })
        .collect();
    let score = |eye: DVec3| -> f64 {
        faces
            .par_iter()
            .map(|&(c, a)| {
                let d = eye - c;
                let len = d.length();
                let u = d / len;
                let cos = a.dot(u);
                if cos <= 0.0 {
                    return 0.0;
                }
                // Visible when nothing of the proxy lies between the face and the eye.
                let blocked = caster.first_hit(eye, -u, 0.0, len - 1e-3 * len.max(1.0), None).is_some();
                if blocked { 0.0 } else { cos }
            })
            .sum()
    };
    let mut candidates = Vec::new();
    for turn in [30f64, -30.0] {
        let a = azimuth0 + turn.to_radians();
        let dir = DVec2::new(a.cos(), a.sin());
        // The least distance from the centre's vertical that leaves the footprint.
        let tx = if dir.x.abs() > 1e-9 { ((hx * dir.x.signum()) - centre.x) / dir.x } else { f64::INFINITY };
        let ty = if dir.y.abs() > 1e-9 { ((hy * dir.y.signum()) - centre.y) / dir.y } else { f64::INFINITY };
        let d_min = tx.min(ty).max(0.0).max(1.8 * radius);
        for extra in [0.0, 100.0, 200.0] {
            let d = d_min + extra;
            for elevation in (1..=7).map(|k| (10.0 * k as f64).to_radians()) {
                let z = centre.z - d * elevation.tan();
                if z >= 20.0 + 0.5 * plate.thickness_mm {
                    candidates.push(DVec3::new(centre.x + d * dir.x, centre.y + d * dir.y, z));
                }
            }
        }
    }
    let mut best: Option<(f64, DVec3)> = None;
    for eye in candidates {
        let s = score(eye);
        if best.is_none_or(|(b, _)| s > b * (1.0 + 1e-9)) {
            best = Some((s, eye));
        }
    }
    let Some((_, position)) = best else {
        return Err(GeometryError::InvalidValue {
            field: "ir_camera position".into(),
            value: format!("proxy centre {centre:?}"),
            fix: "the proxy must lie farther from the plate for the IR camera to see it".into(),
        });
    };
    let hfov = (2.0 * (radius / (0.85 * (centre - position).length())).atan()).clamp(10f64.to_radians(), 1.2);
    looking(position, centre, 720, 540, hfov)
}

/// The default calibration camera of a proxy: the visible camera that watches the proxy side
/// while the projector shows calibration patterns. 1280 x 1024 pixels with a 60 deg lens,
/// standing 250 mm above the default projector ([`default_viewpoint`]) and looking down at the
/// point 35 % of the way from the proxy's centre down to the plate, so that it sees the proxy,
/// the board held in front of it, and a board laid on the plate under it (the anchor that ties
/// the calibration to the plate; the proxy stands clear of the plate on its mount). 250 mm of baseline to the projector at about
/// 450 mm gives triangulation a useful angle (about 30 deg).
pub fn default_camera(proxy: &Mesh) -> Result<Pinhole, GeometryError> {
    let (projector, centre) = default_viewpoint(proxy)?;
    let position = projector + DVec3::new(0.0, 0.0, 250.0);
    let aim = DVec3::new(centre.x, centre.y, 0.65 * centre.z);
    looking(position, aim, 1280, 1024, 60f64.to_radians())
}

/// A camera at `position` looking at `target`, its roll keeping +z (away from the plate) up in
/// the image, or +y when it looks along z.
fn looking(position: DVec3, target: DVec3, width: usize, height: usize, hfov: f64) -> Result<Pinhole, GeometryError> {
    let up = if (target - position).normalize_or_zero().z.abs() > 0.9 { DVec3::Y } else { DVec3::Z };
    Pinhole::looking_at(position, target, up, width, height, hfov)
}

impl IrCameraSpec {
    /// The pinhole this spec describes, after [`IrCameraSpec::validate`] (errors name
    /// `ir_camera.*`).
    pub fn pinhole(&self) -> Result<Pinhole, GeometryError> {
        self.validate()?;
        let [w, h] = self.resolution;
        looking(
            DVec3::from_array(self.position_mm),
            DVec3::from_array(self.look_at_mm),
            w,
            h,
            self.hfov_deg.to_radians(),
        )
    }
}

impl Rig {
    /// The rig's IR camera for its `proxy`: the rig file's `[ir_camera]`, or the default
    /// placement ([`default_ir_camera`]) without one.
    pub fn ir_camera(&self, proxy: &Mesh) -> Result<Pinhole, GeometryError> {
        match &self.ir_camera {
            Some(spec) => spec.pinhole(),
            None => default_ir_camera(proxy, &self.plate),
        }
    }
}
