//! The projector: a pinhole that emits light, with a black level and a gamma.

use geometry::{Element, Mesh, RayCaster};
use glam::{DVec2, DVec3};

use geometry::Pinhole;
use rig::default_viewpoint;

use crate::{Result, SimError};

/// What the projector shows: `width x height` values in `[0, 1]` (pixel values, before gamma),
/// row-major, row 0 at the top.
#[derive(Debug, Clone, PartialEq)]
pub struct ProjectorImage {
    /// Width.
    pub width: usize,
    /// Height.
    pub height: usize,
    /// Values in `[0, 1]`.
    pub values: Vec<f32>,
}

impl ProjectorImage {
    /// A uniform image.
    pub fn uniform(width: usize, height: usize, v: f32) -> Self {
        Self { width, height, values: vec![v; width * height] }
    }
    /// An image from a function of normalised coordinates `(u, v)` in `[0, 1]^2` (v down).
    pub fn from_fn(width: usize, height: usize, f: impl Fn(f64, f64) -> f32) -> Self {
        let mut values = Vec::with_capacity(width * height);
        for y in 0..height {
            for x in 0..width {
                values.push(f((x as f64 + 0.5) / width as f64, (y as f64 + 0.5) / height as f64).clamp(0.0, 1.0));
            }
        }
        Self { width, height, values }
    }
    /// The image an 8-bit RGB projector frame shows, as the simulated projector sees it: the
    /// Rec. 709 luma of the code values (`base::frame::RgbFrame::luma`, as the projector twin
    /// takes its frames).
    pub fn from_frame(frame: &base::frame::RgbFrame) -> Self {
        Self { width: frame.width, height: frame.height, values: frame.luma() }
    }
    fn at(&self, p: DVec2, pinhole: &Pinhole) -> f32 {
        let x = ((p.x / pinhole.width as f64) * self.width as f64) as usize;
        let y = ((p.y / pinhole.height as f64) * self.height as f64) as usize;
        self.values[y.min(self.height - 1) * self.width + x.min(self.width - 1)]
    }
}

/// A projector: a pinhole whose every pixel emits radiant intensity `intensity * s(v)` along its
/// ray, `s(v) = black + (1 - black) v^gamma` for pixel value `v`. So a surface at distance `d`
/// with normal `n` receives `intensity * s(v) * cos / d^2` (intensity in radiance x mm^2 units;
/// only ratios matter). Defaults: 1366 x 768 (the paper's Laser Beam Pro C200), black level
/// 0.002, gamma 2.2, 40 deg horizontal field of view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projector {
    /// Its pinhole.
    pub pinhole: Pinhole,
    /// Light at pixel value 0, as a fraction of white.
    pub black_level: f64,
    /// Pixel value to light.
    pub gamma: f64,
    /// Radiant intensity of white.
    pub intensity: f64,
}

impl Projector {
    /// The paper's projector at `position`, looking at `target`.
    pub fn new(position: DVec3, target: DVec3) -> Result<Projector> {
        let up = if (target - position).normalize_or_zero().z.abs() > 0.9 { DVec3::Y } else { DVec3::Z };
        Ok(Projector {
            pinhole: Pinhole::looking_at(position, target, up, 1366, 768, 40f64.to_radians())?,
            black_level: 0.002,
            gamma: 2.2,
            intensity: 1.0e5,
        })
    }

    /// The default projector of a rig: at [`default_viewpoint`], looking at the proxy's centre.
    pub fn for_proxy(proxy: &Mesh) -> Result<Projector> {
        let (position, c) = default_viewpoint(proxy)?;
        Projector::new(position, c)
    }

    /// The simulated projector of a calibrated model (`render::ProjectorModel`), emitting
    /// `intensity` at white. The simulated projector is a pinhole: a model with lens distortion
    /// is an error rather than silently straightened.
    pub fn from_model(model: &render::ProjectorModel, intensity: f64) -> Result<Projector> {
        model.validate().map_err(|e| SimError::InvalidValue {
            field: "projector model".into(),
            value: String::new(),
            fix: e.to_string(),
        })?;
        if model.lens.distortion != geometry::Distortion::default() {
            return Err(SimError::InvalidValue {
                field: "projector model distortion".into(),
                value: format!("{:?}", model.lens.distortion.to_array()),
                fix: "the simulated projector is a pinhole; give a model without distortion".into(),
            });
        }
        if !(intensity.is_finite() && intensity > 0.0) {
            return Err(SimError::InvalidValue {
                field: "projector intensity".into(),
                value: intensity.to_string(),
                fix: "must be a finite radiant intensity > 0 (1e5 by default)".into(),
            });
        }
        let p = Projector {
            pinhole: model.lens.pinhole,
            black_level: model.response.black_level,
            gamma: model.response.gamma,
            intensity,
        };
        p.validate()?;
        Ok(p)
    }

    /// The projector as rendering models it: its pinhole as an ideal lens, its gamma and black
    /// level.
    pub fn model(&self) -> render::ProjectorModel {
        render::ProjectorModel {
            lens: geometry::Lens::ideal(self.pinhole),
            response: render::Response { gamma: self.gamma, black_level: self.black_level },
        }
    }

    /// The light a pixel value makes, as a fraction of white.
    pub fn response(&self, v: f32) -> f64 {
        self.black_level + (1.0 - self.black_level) * (v.clamp(0.0, 1.0) as f64).powf(self.gamma)
    }

    /// Check the values.
    pub fn validate(&self) -> Result<()> {
        if !(0.0..1.0).contains(&self.black_level) {
            return Err(SimError::InvalidValue {
                field: "projector.black_level".into(),
                value: self.black_level.to_string(),
                fix: "must lie in [0, 1)".into(),
            });
        }
        if !(self.gamma.is_finite() && self.gamma > 0.1 && self.gamma < 10.0) {
            return Err(SimError::InvalidValue {
                field: "projector.gamma".into(),
                value: self.gamma.to_string(),
                fix: "must lie in (0.1, 10) (2.2 for most projectors)".into(),
            });
        }
        Ok(())
    }

    /// Irradiance on each element of `mesh` (elements `elements`) from the projector showing
    /// `image`, with the mesh's own shadow (ray cast) and an optional extra blocker test
    /// `blocked(from, to)` (a hand).
    pub fn irradiance(
        &self,
        mesh: &Mesh,
        elements: &[Element],
        image: &ProjectorImage,
        blocked: &(dyn Fn(DVec3, DVec3) -> bool + Sync),
    ) -> Vec<f64> {
        use rayon::prelude::*;
        let caster = RayCaster::new(mesh);
        let scale = mesh.aabb().map_or(1.0, |b| b.size().length());
        elements
            .par_iter()
            .map(|e| {
                let to_proj = self.pinhole.position - e.center;
                let d2 = to_proj.length_squared();
                let cos = to_proj.dot(e.normal) / d2.sqrt();
                if cos <= 0.0 {
                    return 0.0;
                }
                let Some(p) = self.pinhole.project(e.center) else { return 0.0 };
                if !self.pinhole.inside(p) {
                    return 0.0;
                }
                let origin = e.center + e.normal * (1e-7 * scale);
                if caster.any_hit(origin, to_proj, 1e-9, 1.0, Some(e.triangle))
                    || blocked(e.center, self.pinhole.position)
                {
                    return 0.0;
                }
                self.intensity * self.response(image.at(p, &self.pinhole)) * cos / d2
            })
            .collect()
    }
}
