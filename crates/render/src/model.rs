//! The projector as rendering sees it: a calibrated lens (intrinsics, distortion, pose in the
//! plate frame) and its response (pixel value to light).

use geometry::{Distortion, Lens, Mesh, Pinhole};
use glam::{DMat3, DVec3};

use crate::{RenderError, Result};

/// How a projector turns a pixel value `v` in `[0, 1]` into light, as a fraction of white:
/// `light = black + (1 - black) v^gamma`. The same law as `simrig::Projector::response`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Response {
    /// The exponent (2.2 for most projectors).
    pub gamma: f64,
    /// Light at pixel value 0, as a fraction of white (0.002 for the paper's projector).
    pub black_level: f64,
}

impl Default for Response {
    /// Gamma 2.2, black level 0.002 (`simrig::Projector`'s defaults).
    fn default() -> Self {
        Response { gamma: 2.2, black_level: 0.002 }
    }
}

impl Response {
    /// The light pixel value `v` makes (`v` clamped to `[0, 1]`).
    pub fn light(&self, v: f64) -> f64 {
        self.black_level + (1.0 - self.black_level) * v.clamp(0.0, 1.0).powf(self.gamma)
    }

    /// The pixel value that makes `light` (a fraction of white): the inverse of
    /// [`Response::light`], 0 at or below the black level, 1 at or above white.
    pub fn invert(&self, light: f64) -> f64 {
        if !light.is_finite() || light <= self.black_level {
            return 0.0;
        }
        ((light - self.black_level) / (1.0 - self.black_level)).min(1.0).powf(1.0 / self.gamma)
    }

    /// Check the values: gamma in (0.1, 10), black level in [0, 1).
    pub fn validate(&self) -> Result<()> {
        if !(self.gamma.is_finite() && self.gamma > 0.1 && self.gamma < 10.0) {
            return Err(RenderError::InvalidModel {
                field: "response.gamma".into(),
                value: self.gamma.to_string(),
                fix: "must lie in (0.1, 10) (2.2 for most projectors)".into(),
            });
        }
        if !(self.black_level.is_finite() && (0.0..1.0).contains(&self.black_level)) {
            return Err(RenderError::InvalidModel {
                field: "response.black_level".into(),
                value: self.black_level.to_string(),
                fix: "must lie in [0, 1) (light at pixel value 0 as a fraction of white; 0.002 for the paper's projector)"
                    .into(),
            });
        }
        Ok(())
    }
}

/// A projector: its calibrated lens (a pinhole with OpenCV's five-coefficient distortion, posed
/// in the plate frame) and its response. What calibration recovers and what a
/// [`crate::Lookup`] is built from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProjectorModel {
    /// Intrinsics, distortion and pose.
    pub lens: Lens,
    /// Pixel value to light.
    pub response: Response,
}

impl ProjectorModel {
    /// The paper's projector (1366 x 768, 40 deg horizontal field of view, no distortion, the
    /// default [`Response`]) at `position`, looking at `target`; `up` is `+z` unless the view is
    /// within 26 deg of vertical, then `+y` (as `simrig::Projector::new` chooses).
    pub fn looking_at(position: DVec3, target: DVec3) -> Result<ProjectorModel> {
        let up = if (target - position).normalize_or_zero().z.abs() > 0.9 { DVec3::Y } else { DVec3::Z };
        let pinhole = Pinhole::looking_at(position, target, up, 1366, 768, 40f64.to_radians())?;
        let model = ProjectorModel { lens: Lens::ideal(pinhole), response: Response::default() };
        model.validate()?;
        Ok(model)
    }

    /// The default projector of a proxy: [`ProjectorModel::looking_at`] from
    /// `rig::default_viewpoint` (where the simulated rig's projector stands).
    pub fn for_proxy(proxy: &Mesh) -> Result<ProjectorModel> {
        let (position, centre) = rig::default_viewpoint(proxy)?;
        ProjectorModel::looking_at(position, centre)
    }

    /// Image width (pixels).
    pub fn width(&self) -> usize {
        self.lens.pinhole.width
    }

    /// Image height (pixels).
    pub fn height(&self) -> usize {
        self.lens.pinhole.height
    }

    /// Check every value: a size within `base::limits`, finite positive focal lengths, a finite
    /// principal point, distortion and position, a rotation (orthonormal columns; a reflection
    /// is allowed) and a valid [`Response`].
    pub fn validate(&self) -> Result<()> {
        let pin = &self.lens.pinhole;
        let bad = |field: &str, value: String, fix: &str| {
            Err(RenderError::InvalidModel { field: field.into(), value, fix: fix.into() })
        };
        let side = base::limits::MAX_IMAGE_SIDE_PX;
        if pin.width == 0 || pin.height == 0 || pin.width > side || pin.height > side {
            return bad(
                "size",
                format!("{} x {}", pin.width, pin.height),
                &format!("each side must lie in 1..={side} pixels (the paper's projector: 1366 x 768)"),
            );
        }
        if pin.width * pin.height > base::limits::MAX_CAMERA_PIXELS {
            return bad(
                "size",
                format!("{} x {}", pin.width, pin.height),
                &format!("at most {} pixels in all", base::limits::MAX_CAMERA_PIXELS),
            );
        }
        for (field, v) in [("fx", pin.fx), ("fy", pin.fy)] {
            if !(v.is_finite() && v > 0.0) {
                return bad(field, v.to_string(), "a focal length must be a finite number of pixels > 0");
            }
        }
        for (field, v) in [("cx", pin.cx), ("cy", pin.cy)] {
            if !v.is_finite() {
                return bad(field, v.to_string(), "the principal point must be finite (pixels)");
            }
        }
        if !pin.position.is_finite() {
            return bad("position", format!("{:?}", pin.position), "the centre of projection must be finite (mm)");
        }
        if !rotation_ok(pin.rotation) {
            return bad(
                "rotation",
                format!("{:?}", pin.rotation),
                "must be a rotation (orthonormal columns: the camera's right, down and forward axes in the plate frame)",
            );
        }
        let d: Distortion = self.lens.distortion;
        if d.to_array().iter().any(|c| !c.is_finite()) {
            return bad("distortion", format!("{:?}", d.to_array()), "the five coefficients must be finite");
        }
        self.response.validate()
    }

    /// A typed error unless this model is for a `width x height` projector: a calibration made
    /// at another resolution does not fit (its intrinsics are in the other mode's pixels).
    pub fn check_resolution(&self, width: usize, height: usize) -> Result<()> {
        if (self.width(), self.height()) == (width, height) {
            return Ok(());
        }
        Err(RenderError::Resolution {
            what: "the projector calibration".into(),
            expected_width: self.width(),
            expected_height: self.height(),
            got_width: width,
            got_height: height,
            fix: format!(
                "set the projector to {} x {} or calibrate it again at {width} x {height}",
                self.width(),
                self.height()
            ),
        })
    }
}

/// Whether `r` has orthonormal columns (within 1e-6) and finite entries.
fn rotation_ok(r: DMat3) -> bool {
    let cols = [r.x_axis, r.y_axis, r.z_axis];
    if cols.iter().any(|c| !c.is_finite()) {
        return false;
    }
    (0..3).all(|i| (0..3).all(|j| (cols[i].dot(cols[j]) - f64::from(u8::from(i == j))).abs() < 1e-6))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_response_inverts_and_is_the_simulated_law() {
        let r = Response::default();
        assert_eq!(r.light(0.0), 0.002);
        assert!((r.light(1.0) - 1.0).abs() < 1e-12);
        // 0.5^2.2 = 0.21764 (by hand: exp(2.2 ln 0.5)).
        assert!((r.light(0.5) - (0.002 + 0.998 * 0.217_637_640_8)).abs() < 1e-9);
        for v in [0.01, 0.2, 0.5, 0.9, 1.0] {
            assert!((r.invert(r.light(v)) - v).abs() < 1e-12, "{v}");
        }
        assert_eq!(r.invert(0.001), 0.0);
        assert_eq!(r.invert(2.0), 1.0);
        assert_eq!(r.invert(f64::NAN), 0.0);
    }

    #[test]
    fn bad_models_are_typed_errors() {
        let good = ProjectorModel::looking_at(DVec3::new(0.0, -450.0, 200.0), DVec3::new(0.0, 0.0, 300.0)).unwrap();
        assert!(good.validate().is_ok());
        let mut m = good;
        m.lens.pinhole.fx = f64::NAN;
        assert!(matches!(m.validate(), Err(RenderError::InvalidModel { field, .. }) if field == "fx"));
        let mut m = good;
        m.lens.pinhole.fy = -3.0;
        assert!(matches!(m.validate(), Err(RenderError::InvalidModel { field, .. }) if field == "fy"));
        let mut m = good;
        m.lens.pinhole.width = 20_000;
        assert!(matches!(m.validate(), Err(RenderError::InvalidModel { field, .. }) if field == "size"));
        let mut m = good;
        m.lens.pinhole.rotation = DMat3::from_diagonal(DVec3::new(1.0, 2.0, 1.0));
        assert!(matches!(m.validate(), Err(RenderError::InvalidModel { field, .. }) if field == "rotation"));
        let mut m = good;
        m.lens.distortion.k1 = f64::INFINITY;
        assert!(matches!(m.validate(), Err(RenderError::InvalidModel { field, .. }) if field == "distortion"));
        let mut m = good;
        m.response.black_level = 1.0;
        assert!(m.validate().is_err());
        let e = good.check_resolution(1920, 1080).unwrap_err();
        assert!(e.to_string().contains("1366 x 768"), "{e}");
        assert!(good.check_resolution(1366, 768).is_ok());
    }
}
