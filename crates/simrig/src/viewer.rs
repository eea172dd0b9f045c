//! A virtual camera that looks at the target: what a person beside the rig sees.

use geometry::{Mesh, RayCaster};
use glam::{DVec2, DVec3};
use optics::TargetImage;
use rayon::prelude::*;

use geometry::Pinhole;

use crate::Result;

/// A viewer camera on the target's side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Viewer {
    /// Its pinhole.
    pub pinhole: Pinhole,
}

impl Viewer {
    /// The default viewer of a target: where the mirrored default projector stands (so, where
    /// normal projection would project from), looking at the target's centre, `width x height`
    /// with a 40 deg horizontal field of view.
    pub fn for_target(target: &Mesh, width: usize, height: usize) -> Result<Viewer> {
        let proxy = geometry::proxy_of(target);
        let (p, c) = rig::default_viewpoint(&proxy)?;
        let (p, c) = (DVec3::new(p.x, p.y, -p.z), DVec3::new(c.x, c.y, -c.z));
        let up = if (c - p).normalize_or_zero().z.abs() > 0.9 { DVec3::Y } else { DVec3::Z };
        Ok(Viewer { pinhole: Pinhole::looking_at(p, c, up, width, height, 40f64.to_radians())? })
    }

    /// What the viewer sees of `image` (an irradiance image of `target` along the plate normal):
    /// per pixel, the value of the image where the pixel's ray meets the target (bilinear), or 0
    /// where it misses. The image holds the surface nearest the plate, so surfaces hidden from
    /// the plate (overhangs) show their top layer's value.
    pub fn view(&self, target: &Mesh, image: &TargetImage) -> Vec<f32> {
        let caster = RayCaster::new(target);
        let pin = &self.pinhole;
        (0..pin.width * pin.height)
            .into_par_iter()
            .map(|i| {
                let u = pin.ray(DVec2::new((i % pin.width) as f64 + 0.5, (i / pin.width) as f64 + 0.5));
                caster
                    .first_hit(pin.position, u, 0.0, f64::INFINITY, None)
                    .map_or(0.0, |h| image.sample(pin.position + u * h.t))
            })
            .collect()
    }
}
