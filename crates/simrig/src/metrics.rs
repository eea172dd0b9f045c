//! The paper's measures of a projection.

use geometry::Element;

/// A `n x n` white/black checker over the target's surface coordinates (UVs, else its bounding
/// box along the plate normal), white in the top-left square.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Checker {
    /// Squares per side (4 for the ANSI contrast).
    pub n: usize,
}

impl Checker {
    /// The square of surface coordinate `(u, v)` (v up) and whether it is white.
    pub fn square(&self, u: f64, v: f64) -> (usize, bool) {
        let i = ((u.clamp(0.0, 1.0 - 1e-12) * self.n as f64) as usize).min(self.n - 1);
        let j = (((1.0 - v).clamp(0.0, 1.0 - 1e-12) * self.n as f64) as usize).min(self.n - 1);
        (j * self.n + i, (i + j).is_multiple_of(2))
    }
}

/// The checker's square and colour for each target element, from its surface coordinate.
pub fn checker_radiance(target: &geometry::Mesh, elements: &[Element], checker: Checker) -> Vec<(usize, bool)> {
    optics::surface_uv(target, elements).into_iter().map(|(u, v)| checker.square(u, v)).collect()
}

/// `(mean luminance of the white squares, ANSI contrast = white mean / black mean)`, area-weighted
/// over the elements that count (`use_element`), from per-element luminance.
pub fn ansi_contrast(
    elements: &[Element],
    squares: &[(usize, bool)],
    luminance: &[f64],
    use_element: &[bool],
) -> (f64, f64) {
    let (mut w, mut wa, mut b, mut ba) = (0.0, 0.0, 0.0, 0.0);
    for (k, e) in elements.iter().enumerate() {
        if !use_element[k] {
            continue;
        }
        if squares[k].1 {
            w += luminance[k] * e.area;
            wa += e.area;
        } else {
            b += luminance[k] * e.area;
            ba += e.area;
        }
    }
    let white = w / wa.max(f64::MIN_POSITIVE);
    let black = b / ba.max(f64::MIN_POSITIVE);
    (white, if black > 0.0 { white / black } else { f64::INFINITY })
}

/// The shadow of a hand in normal projection: the elements lit without the hand and not with it.
pub fn shadow_region(lit_free: &[f64], lit_hand: &[f64]) -> Vec<bool> {
    lit_free.iter().zip(lit_hand).map(|(f, h)| *f > 0.0 && *h <= 1e-3 * f).collect()
}

/// Mean luminance inside a region with the occluder over the same without it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ShadowRetention {
    /// The ratio.
    pub retention: f64,
    /// Area of the region (mm^2).
    pub region_mm2: f64,
}

impl ShadowRetention {
    /// Area-weighted over `region`.
    pub fn of(elements: &[Element], region: &[bool], with: &[f64], without: &[f64]) -> ShadowRetention {
        let (mut a, mut b, mut area) = (0.0, 0.0, 0.0);
        for (k, e) in elements.iter().enumerate() {
            if region[k] {
                a += with[k] * e.area;
                b += without[k] * e.area;
                area += e.area;
            }
        }
        ShadowRetention { retention: if b > 0.0 { a / b } else { f64::NAN }, region_mm2: area }
    }
}
