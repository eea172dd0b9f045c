//! One mirror layer and the two crossed layers: the paper's Eq. 2 and the four path classes.
//!
//! A layer is a row of parallel mirrors of pitch `w` and height `h`. A ray crossing it travels
//! sideways (along the mirror normal) by `h tan(phi)`, `phi` being the incidence angle projected
//! onto the plane perpendicular to the mirrors. With `q = h tan(phi) / w`, `N = floor(q)`,
//! `f = q - N`, a fraction `1 - f` of the rays entering the slot is reflected `N` times and `f`
//! reflected `N + 1` times; an odd count deflects the ray (flips its component along the mirror
//! normal). So the deflected fraction is the triangle wave `t = 1 - |(q mod 2) - 1|`
//! (`../shared/paper/NOTES.md`). With mirror reflectance `R < 1` every reflection keeps `R` of
//! the energy, and with glass of index `n` the angle inside the glass is the refracted one.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::holes::{E_BOTTOM, E_TOP};
use crate::{OpticsError, Result};

/// The optical constants of a plate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlateOptics {
    /// Mirror pitch `w` (mm).
    pub pitch_mm: f64,
    /// Mirror height `h` of each layer (mm).
    pub mirror_height_mm: f64,
    /// Refractive index of the glass between the mirrors (1 = the paper's model).
    pub refractive_index: f64,
    /// Fraction of the energy each reflection keeps (1 = the paper's model).
    pub reflectance: f64,
}

/// How a layer splits the energy of the rays that enter it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Split {
    /// Energy fraction leaving deflected (odd number of reflections).
    pub deflected: f64,
    /// Energy fraction leaving undeflected (even number, zero included).
    pub straight: f64,
}

/// The energy fractions of the four path classes through both layers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Paths {
    /// Deflected by both layers: converging light, toward the plane-symmetric point.
    pub both: f64,
    /// Deflected by the top layer only (stray).
    pub top_only: f64,
    /// Deflected by the bottom layer only (stray).
    pub bottom_only: f64,
    /// Deflected by neither (stray).
    pub neither: f64,
}

/// A path class.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PathClass {
    /// Both layers.
    Both,
    /// Top layer only.
    TopOnly,
    /// Bottom layer only.
    BottomOnly,
    /// Neither layer.
    Neither,
}

/// The triangle wave of Eq. 2: the fraction of rays a layer deflects for `q = h tan(phi) / w`.
pub fn deflected_fraction(q: f64) -> f64 {
    let m = q.abs().rem_euclid(2.0);
    1.0 - (m - 1.0).abs()
}

impl PlateOptics {
    /// The paper's model: no refraction, perfect mirrors.
    pub fn paper(plate: &geometry::Plate) -> Self {
        Self {
            pitch_mm: plate.pitch_mm,
            mirror_height_mm: plate.mirror_height_mm,
            refractive_index: 1.0,
            reflectance: 1.0,
        }
    }

    /// A physical preset: glass index 1.52, mirror reflectance 0.87 (a published MMAP model;
    /// [`geometry::GLASS_REFRACTIVE_INDEX`], [`geometry::MEASURED_MIRROR_REFLECTANCE`]).
    pub fn physical(plate: &geometry::Plate) -> Self {
        Self {
            refractive_index: geometry::GLASS_REFRACTIVE_INDEX,
            reflectance: geometry::MEASURED_MIRROR_REFLECTANCE,
            ..Self::paper(plate)
        }
    }

    /// Check the values.
    pub fn validate(&self) -> Result<()> {
        let check = |field: &str, v: f64, ok: bool, fix: &str| {
            if v.is_finite() && ok {
                Ok(())
            } else {
                Err(OpticsError::InvalidValue { field: field.into(), value: v.to_string(), fix: fix.into() })
            }
        };
        check("plate.pitch_mm", self.pitch_mm, self.pitch_mm > 0.0, "must be a length > 0 mm (0.5 on the ASUKA3D488)")?;
        check(
            "plate.mirror_height_mm",
            self.mirror_height_mm,
            self.mirror_height_mm > 0.0,
            "must be a length > 0 mm (1.5 on the ASUKA3D488)",
        )?;
        check(
            "optics.refractive_index",
            self.refractive_index,
            self.refractive_index >= 1.0,
            &format!("must be >= 1 (1 = the paper's model, {} = glass)", geometry::GLASS_REFRACTIVE_INDEX),
        )?;
        check(
            "optics.reflectance",
            self.reflectance,
            self.reflectance > 0.0 && self.reflectance <= 1.0,
            &format!(
                "must lie in (0, 1] (1 = the paper's model, {} = a measured MMAP)",
                geometry::MEASURED_MIRROR_REFLECTANCE
            ),
        )
    }

    /// `h / w`.
    pub fn aspect(&self) -> f64 {
        self.mirror_height_mm / self.pitch_mm
    }

    /// The tangents of the projected incidence angles `(tan phi_top, tan phi_bottom)` inside the
    /// glass, for a unit direction `u` crossing the plate.
    pub fn projected_tangents(&self, u: DVec3) -> (f64, f64) {
        let n = self.refractive_index;
        let (ux, uy) = (u.x / n, u.y / n);
        let uz = (1.0 - ux * ux - uy * uy).max(1e-300).sqrt();
        let (t, b) = ((ux * E_TOP.x + uy * E_TOP.y).abs(), (ux * E_BOTTOM.x + uy * E_BOTTOM.y).abs());
        (t / uz, b / uz)
    }

    /// How one layer splits the energy for `q = h tan(phi) / w`.
    pub fn split(&self, q: f64) -> Split {
        let q = q.abs();
        let n = q.floor();
        let f = q - n;
        let r = self.reflectance;
        let (rn, rn1) = if r == 1.0 { (1.0, 1.0) } else { (r.powf(n), r.powf(n + 1.0)) };
        // (1 - f) of the rays are reflected N times, f of them N + 1 times.
        if (n as u64).is_multiple_of(2) {
            Split { deflected: f * rn1, straight: (1.0 - f) * rn }
        } else {
            Split { deflected: (1.0 - f) * rn, straight: f * rn1 }
        }
    }

    /// Splits of the top and bottom layer for a unit direction `u` crossing the plate.
    pub fn layer_splits(&self, u: DVec3) -> (Split, Split) {
        let (tt, tb) = self.projected_tangents(u);
        (self.split(self.aspect() * tt), self.split(self.aspect() * tb))
    }

    /// The energy fractions of the four path classes for a unit direction `u` (Eq. 3, 4).
    pub fn paths(&self, u: DVec3) -> Paths {
        let (t, b) = self.layer_splits(u);
        Paths {
            both: t.deflected * b.deflected,
            top_only: t.deflected * b.straight,
            bottom_only: t.straight * b.deflected,
            neither: t.straight * b.straight,
        }
    }
}

/// The direction a ray leaves the plate with, for incoming direction `u` and path class `c`:
/// each deflecting layer flips the component along its mirror normal.
pub fn exit_direction(u: DVec3, c: PathClass) -> DVec3 {
    let flip = |v: DVec3, e: glam::DVec2| {
        let d = v.x * e.x + v.y * e.y;
        DVec3::new(v.x - 2.0 * d * e.x, v.y - 2.0 * d * e.y, v.z)
    };
    match c {
        PathClass::Both => DVec3::new(-u.x, -u.y, u.z),
        PathClass::TopOnly => flip(u, E_TOP),
        PathClass::BottomOnly => flip(u, E_BOTTOM),
        PathClass::Neither => u,
    }
}
