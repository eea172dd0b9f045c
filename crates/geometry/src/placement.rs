//! Where the target sits under the plate, and the proxy that mirrors it.

use glam::{DMat3, DVec2, DVec3};
use serde::{Deserialize, Serialize};

use crate::{GeometryError, Mesh, Result};

/// The farthest a target may be placed from the plate, or offset along it (mm): 10 m, far past
/// any plate's useful range (the `plate_aperture` check says where that ends), and near enough
/// that every coordinate stays within a micrometre in the f32 of an STL file.
pub const MAX_DISTANCE_MM: f64 = 10_000.0;

/// A target's placement in the plate frame. Angles are radians inside; the rig file and the
/// command line speak degrees.
///
/// The mesh is first rotated about its own origin, by `rotation_rad.x` about `x`, then `.y` about
/// `y`, then `.z` about `z` (fixed axes). Then it is moved so that its *reference point*, the
/// centre of its bounding box, lies at `(offset_mm.x, offset_mm.y, -distance_mm)`: `distance_mm`
/// under the plate's mid-plane.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Placement {
    /// Distance of the reference point from the plate's mid-plane, on the target side.
    pub distance_mm: f64,
    /// Rotation about the fixed x, y, z axes, in that order (radians).
    pub rotation_rad: DVec3,
    /// In-plane offset of the reference point from the plate's centre.
    pub offset_mm: DVec2,
}

impl Placement {
    /// A placement at `distance_mm` with the given rotation in degrees and no offset.
    pub fn new(distance_mm: f64, rotation_deg: [f64; 3]) -> Self {
        Self { distance_mm, rotation_rad: DVec3::from_array(rotation_deg.map(f64::to_radians)), offset_mm: DVec2::ZERO }
    }

    /// The rotation matrix.
    pub fn rotation(&self) -> DMat3 {
        DMat3::from_rotation_z(self.rotation_rad.z)
            * DMat3::from_rotation_y(self.rotation_rad.y)
            * DMat3::from_rotation_x(self.rotation_rad.x)
    }

    /// Check the values: finite, distance positive and within [`MAX_DISTANCE_MM`], offsets
    /// within it too, angles within a turn either way.
    pub fn validate(&self) -> Result<()> {
        if !(self.distance_mm.is_finite() && self.distance_mm > 0.0 && self.distance_mm <= MAX_DISTANCE_MM) {
            return Err(GeometryError::InvalidValue {
                field: "target.distance_mm".into(),
                value: format!("{:?}", self.distance_mm),
                fix: format!(
                    "must be a distance in mm greater than zero and at most {MAX_DISTANCE_MM} (the paper uses 300)"
                ),
            });
        }
        if !self.rotation_rad.is_finite() || self.rotation_rad.abs().max_element() > std::f64::consts::TAU + 1e-9 {
            return Err(GeometryError::InvalidValue {
                field: "target.rotation_deg".into(),
                value: format!("{:?}", self.rotation_rad.to_array().map(f64::to_degrees)),
                fix: "must be three angles in degrees, each within -360..=360".into(),
            });
        }
        if !self.offset_mm.is_finite() || self.offset_mm.abs().max_element() > MAX_DISTANCE_MM {
            return Err(GeometryError::InvalidValue {
                field: "target.offset_mm".into(),
                value: format!("{:?}", self.offset_mm.to_array()),
                fix: format!("must be two lengths in mm, each within {MAX_DISTANCE_MM} of the plate's centre"),
            });
        }
        Ok(())
    }

    /// The target mesh as placed in the plate frame.
    pub fn place(&self, mesh: &Mesh) -> Result<Mesh> {
        self.validate()?;
        let rotated = mesh.transformed(self.rotation(), DVec3::ZERO);
        let center = rotated.aabb().ok_or(GeometryError::Empty { source_name: "target".into() })?.center();
        let goal = DVec3::new(self.offset_mm.x, self.offset_mm.y, -self.distance_mm);
        Ok(rotated.transformed(DMat3::IDENTITY, goal - center))
    }
}

/// The proxy of a placed target: every vertex reflected in the plate's mid-plane and every
/// triangle's winding reversed, so normals still point outward and the signed volume keeps its
/// sign. Applying it twice gives the target back exactly.
pub fn proxy_of(target: &Mesh) -> Mesh {
    let mut proxy = target.clone();
    for p in &mut proxy.positions {
        p.z = -p.z;
    }
    for t in &mut proxy.triangles {
        t.swap(1, 2);
    }
    proxy
}
