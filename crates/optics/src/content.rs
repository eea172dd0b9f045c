//! What the projector paints on the proxy, as a radiance per surface element.
//!
//! A content image is mapped onto the *target* (through the mesh's UVs where it has them, else
//! orthographically along the plate normal over the target's bounding box in x and y, the image
//! stretched to it, row 0 at +y) and carried to the proxy by the plane symmetry: proxy element k
//! is the mirror of target element k and has its radiance.

use geometry::{Element, Mesh};

use crate::{OpticsError, Result};

/// A single-channel image of linear luminance, row-major, row 0 at the top.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearImage {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `width * height` linear luminances.
    pub pixels: Vec<f32>,
}

impl LinearImage {
    /// Check the dimensions.
    pub fn new(width: usize, height: usize, pixels: Vec<f32>) -> Result<Self> {
        if width == 0 || height == 0 || pixels.len() != width * height || pixels.iter().any(|p| !p.is_finite()) {
            return Err(OpticsError::BadImage { width, height, pixels: pixels.len() });
        }
        Ok(Self { width, height, pixels })
    }

    /// Bilinear sample at `(u, v)`, `u` right and `v` up over `[0, 1]`, clamped at the border.
    pub fn sample(&self, u: f64, v: f64) -> f32 {
        let x = (u.clamp(0.0, 1.0) * self.width as f64 - 0.5).clamp(0.0, (self.width - 1) as f64);
        let y = ((1.0 - v.clamp(0.0, 1.0)) * self.height as f64 - 0.5).clamp(0.0, (self.height - 1) as f64);
        let (x0, y0) = (x.floor() as usize, y.floor() as usize);
        let (x1, y1) = ((x0 + 1).min(self.width - 1), (y0 + 1).min(self.height - 1));
        let (fx, fy) = ((x - x0 as f64) as f32, (y - y0 as f64) as f32);
        let p = |xx: usize, yy: usize| self.pixels[yy * self.width + xx];
        let top = p(x0, y0) * (1.0 - fx) + p(x1, y0) * fx;
        let bottom = p(x0, y1) * (1.0 - fx) + p(x1, y1) * fx;
        top * (1.0 - fy) + bottom * fy
    }
}

/// What the proxy shows.
#[derive(Debug, Clone, Copy)]
pub enum Content<'a> {
    /// The same radiance everywhere (the universal mask's uniform gray).
    Uniform(f32),
    /// An image mapped onto the target.
    Image(&'a LinearImage),
}

/// The surface coordinate `(u, v)` (v up, `[0, 1]^2`) of each target element: its UV where the
/// mesh has them, else its position over the target's bounding box along the plate normal.
pub fn surface_uv(target: &Mesh, elements: &[Element]) -> Vec<(f64, f64)> {
    let bb = target.aabb();
    elements
        .iter()
        .map(|e| match (e.uv, bb) {
            (Some(uv), _) => (uv.x, uv.y),
            (None, Some(b)) => {
                let s = b.size();
                ((e.center.x - b.min.x) / s.x.max(1e-12), (e.center.y - b.min.y) / s.y.max(1e-12))
            }
            (None, None) => (0.5, 0.5),
        })
        .collect()
}

/// The radiance of each target element (and so of its mirror on the proxy).
pub fn element_radiance(target: &Mesh, elements: &[Element], content: Content<'_>) -> Vec<f32> {
    match content {
        Content::Uniform(l) => vec![l; elements.len()],
        Content::Image(img) => surface_uv(target, elements).into_iter().map(|(u, v)| img.sample(u, v)).collect(),
    }
}
