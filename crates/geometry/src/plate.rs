//! The micro-mirror array plate (MMAP) as a solid: its plane, extent, thickness and mirror grid.
//!
//! **Frame.** Everything in shadowless lives in the *plate frame*: origin at the centre of the
//! plate's mid-plane, `x` and `y` along the plate's edges, `z` along its normal. The proxy (and the
//! projector) are on the `+z` side, the target (and the viewer, the hand) on the `-z` side, "under
//! the plate". The plane symmetry that the plate realises is `(x, y, z) -> (x, y, -z)`.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::{GeometryError, Result};

/// The most mirror holes a plate may have (`(size / pitch)^2`): 20 million, 21 times the
/// ASUKA3D488's. Bounds memory and time for every per-hole computation.
pub const MAX_HOLES: f64 = 2.0e7;

/// Refractive index of the glass between a plate's mirrors in the physical plate model (1.52,
/// common crown glass). The paper's model has none (index 1). The one home of this value: the
/// optics crate's physical preset and the rig file's `physical` preset both use it.
pub const GLASS_REFRACTIVE_INDEX: f64 = 1.52;

/// Fraction of the energy each mirror reflection keeps in the physical plate model (0.87, a
/// measured MMAP). The paper's model has perfect mirrors (1). The one home of this value, like
/// [`GLASS_REFRACTIVE_INDEX`].
pub const MEASURED_MIRROR_REFLECTANCE: f64 = 0.87;

/// The plate's physical description. All lengths in millimetres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Plate {
    /// Edge lengths along `x` and `y`.
    #[serde(deserialize_with = "crate::exact::array")]
    pub size_mm: [f64; 2],
    /// Thickness of the whole plate (both mirror layers and the glass).
    pub thickness_mm: f64,
    /// Mirror pitch `w`: distance between adjacent mirrors of one layer.
    pub pitch_mm: f64,
    /// Mirror height `h` of each layer.
    pub mirror_height_mm: f64,
}

impl Default for Plate {
    /// The Asukanet ASUKA3D488 of the paper: 488 x 488 x 5.3 mm, w = 0.5 mm, h = 1.5 mm.
    fn default() -> Self {
        Self { size_mm: [488.0, 488.0], thickness_mm: 5.3, pitch_mm: 0.5, mirror_height_mm: 1.5 }
    }
}

impl Plate {
    /// A point on the plate's mid-plane (its centre), in the plate frame.
    pub fn origin(&self) -> DVec3 {
        DVec3::ZERO
    }

    /// The plate's unit normal, pointing to the proxy side.
    pub fn normal(&self) -> DVec3 {
        DVec3::Z
    }

    /// Reflect a point in the plate's mid-plane.
    pub fn mirror(&self, p: DVec3) -> DVec3 {
        DVec3::new(p.x, p.y, -p.z)
    }

    /// Half edge lengths.
    pub fn half_size(&self) -> [f64; 2] {
        [0.5 * self.size_mm[0], 0.5 * self.size_mm[1]]
    }

    /// Whether the in-plane point `(x, y)` lies on the plate.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        let [hx, hy] = self.half_size();
        x.abs() <= hx && y.abs() <= hy
    }

    /// Check every value: finite and positive, thickness no less than the two mirror layers.
    pub fn validate(&self) -> Result<()> {
        let positive = |field: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(GeometryError::InvalidValue {
                    field: format!("plate.{field}"),
                    value: v.to_string(),
                    fix: "must be a finite length in mm greater than zero".into(),
                })
            }
        };
        positive("size_mm[0]", self.size_mm[0])?;
        positive("size_mm[1]", self.size_mm[1])?;
        positive("thickness_mm", self.thickness_mm)?;
        positive("pitch_mm", self.pitch_mm)?;
        positive("mirror_height_mm", self.mirror_height_mm)?;
        if self.thickness_mm < 2.0 * self.mirror_height_mm {
            return Err(GeometryError::InvalidValue {
                field: "plate.thickness_mm".into(),
                value: self.thickness_mm.to_string(),
                fix: format!(
                    "must hold both mirror layers: at least 2 x mirror_height_mm = {} mm",
                    2.0 * self.mirror_height_mm
                ),
            });
        }
        if self.size_mm[0] > 5000.0 || self.size_mm[1] > 5000.0 {
            return Err(GeometryError::InvalidValue {
                field: "plate.size_mm".into(),
                value: format!("{:?}", self.size_mm),
                fix: "at most 5000 mm a side (the ASUKA3D488 is 488 mm); is the unit millimetres?".into(),
            });
        }
        let holes = (self.size_mm[0] / self.pitch_mm) * (self.size_mm[1] / self.pitch_mm);
        if holes > MAX_HOLES {
            return Err(GeometryError::InvalidValue {
                field: "plate.pitch_mm".into(),
                value: self.pitch_mm.to_string(),
                fix: format!(
                    "gives {holes:.3e} mirror holes, more than the {MAX_HOLES:.0e} this software handles; the ASUKA3D488 has pitch 0.5 mm (952,576 holes)"
                ),
            });
        }
        if self.pitch_mm > 0.25 * self.size_mm[0].min(self.size_mm[1]) {
            return Err(GeometryError::InvalidValue {
                field: "plate.pitch_mm".into(),
                value: self.pitch_mm.to_string(),
                fix: "the mirror pitch must be far smaller than the plate (0.5 mm on the ASUKA3D488)".into(),
            });
        }
        Ok(())
    }

    /// Plate sample points on a regular `n x n` grid (corners included), for visibility tests.
    pub fn sample_points(&self, n: usize) -> Vec<DVec3> {
        let [hx, hy] = self.half_size();
        let n = n.max(2);
        let mut pts = Vec::with_capacity(n * n);
        for j in 0..n {
            for i in 0..n {
                let x = -hx + 2.0 * hx * i as f64 / (n - 1) as f64;
                let y = -hy + 2.0 * hy * j as f64 / (n - 1) as f64;
                pts.push(DVec3::new(x, y, 0.0));
            }
        }
        pts
    }
}
