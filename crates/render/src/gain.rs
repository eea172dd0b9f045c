//! The per-pixel gain: what each lit pixel's white is turned down to so that a uniform content
//! looks uniform on the target, and the arrays the per-frame gather reads.
//!
//! The target point of pixel `p` receives converging irradiance `E = T(p) L(p)` from its proxy
//! point, whose radiance (a Lambertian white proxy) follows the projector's irradiance there,
//! `L ~ I s cos / d^2`, with `s` the light the pixel emits as a fraction of white. So the
//! target's irradiance follows `s` times the pixel's *response* `R = cos / d^2 * T`. Giving each
//! pixel `s = c g` for content `c`, with gain `g = R_ref / R` (at most 1), makes it `c R_ref`:
//! uniform for uniform content. `R_ref` is the dimmest lit pixel's response by default, which
//! then shows full white; every other pixel is turned down to match it.

use crate::{Lookup, RenderError, Response, Result};

/// What the gain divides out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Compensation {
    /// Nothing: every lit pixel's white is full white (the content as painted on the proxy).
    None,
    /// The projector's own falloff on the proxy, `cos / d^2` at the hit: uniform content looks
    /// uniform on the proxy.
    Projector,
    /// The projector's falloff and the plate's throughput at the target point (a
    /// [`crate::Throughput`] given to [`Lookup::build`]): uniform content looks uniform on the
    /// target.
    #[default]
    ProjectorAndPlate,
}

/// The gain's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gain {
    /// What to divide out.
    pub compensation: Compensation,
    /// Which lit pixel's response is the reference that gets full white, as a quantile of the
    /// lit pixels' responses: 0 (the default) is the dimmest, so no pixel needs more than
    /// white. On a curved proxy the dimmest pixels are grazing ones (`cos` near 0), which turn
    /// everything else down to their level; a quantile such as 0.05 keeps the brightness and
    /// leaves the dimmest 5 % (at full white) dimmer than the rest.
    pub reference_quantile: f64,
    /// The share of each pixel's light kept in reserve, in `[0, 1)` (0, the default, keeps
    /// none): every gain is scaled by `1 - headroom`, so that a later step may raise any lit
    /// pixel by up to `1 / (1 - headroom)` within white (a hand's soft shadow lifted,
    /// `compensation::ShadowLift`), at the price of the whole target's brightness.
    pub headroom: f64,
}

impl Default for Gain {
    fn default() -> Self {
        Gain { compensation: Compensation::ProjectorAndPlate, reference_quantile: 0.0, headroom: 0.0 }
    }
}

impl Gain {
    /// The default for a lookup built with or without a throughput.
    pub(crate) fn for_throughput(with: bool) -> Gain {
        let compensation = if with { Compensation::ProjectorAndPlate } else { Compensation::Projector };
        Gain { compensation, ..Gain::default() }
    }
}

/// A run of consecutive lit pixels: `len` pixels from row-major `pixel`, whose entries in the
/// lit arrays start at `first`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Span {
    pub pixel: u32,
    pub len: u32,
    pub first: u32,
}

/// What the gather reads: per hit the gain (0 where unlit); per lit pixel, in pixel order, its
/// hit, its gain in 1/65535 and its gain's level (see [`LEVELS`]); the runs of lit pixels.
#[derive(Debug, Default)]
pub(crate) struct Hot {
    pub gain: Vec<f32>,
    pub entry: Vec<u32>,
    pub gain16: Vec<u16>,
    pub level: Vec<u16>,
    /// Per lit pixel, its segment's label (`u32::MAX` without a segment map).
    pub segment: Vec<u32>,
    pub spans: Vec<Span>,
}

/// How many gain levels the 8-bit gathers tell apart. Level `k` is the gain
/// `(k / (LEVELS - 1))^gamma`: spaced evenly in pixel value, so that rounding a gain to its level
/// moves content white's pixel value by at most 1/8 of a code value (less for darker content).
pub(crate) const LEVELS: usize = 1024;

/// The gain level (see [`LEVELS`]) nearest to gain `g` for a response of exponent `gamma`.
fn level_of(g: f64, gamma: f64) -> u16 {
    ((LEVELS - 1) as f64 * g.clamp(0.0, 1.0).powf(1.0 / gamma)).round() as u16
}

impl Hot {
    pub fn gain_of(&self, hit: usize) -> f64 {
        self.gain.get(hit).copied().map_or(0.0, f64::from)
    }
}

impl Lookup {
    /// The gain's settings in use.
    pub fn gain(&self) -> Gain {
        self.gain
    }

    /// Change the gain's settings (with or without the plate's throughput, which pixel is the
    /// reference, the headroom). Errors: throughput compensation asked of a lookup built
    /// without one, a quantile or a headroom outside `[0, 1)`.
    pub fn set_gain(&mut self, gain: Gain) -> Result<()> {
        if !(gain.reference_quantile.is_finite() && (0.0..1.0).contains(&gain.reference_quantile)) {
            return Err(RenderError::Throughput {
                what: format!("reference quantile {}", gain.reference_quantile),
                fix: "the gain's reference quantile must lie in [0, 1) (0: the dimmest lit pixel gets white)".into(),
            });
        }
        if !(gain.headroom.is_finite() && (0.0..1.0).contains(&gain.headroom)) {
            return Err(RenderError::Throughput {
                what: format!("headroom {}", gain.headroom),
                fix: "the gain's headroom must lie in [0, 1) (0: none kept in reserve)".into(),
            });
        }
        let tput = match (gain.compensation, &self.throughput) {
            (Compensation::ProjectorAndPlate, None) => {
                return Err(RenderError::Throughput {
                    what: "compensation of the plate's throughput asked of a lookup built without one".into(),
                    fix: "compute one with render::Throughput::compute from the rig's optics scene and give it to Lookup::build, or use Compensation::Projector".into(),
                });
            }
            (Compensation::ProjectorAndPlate, Some(t)) => Some(t.as_slice()),
            _ => None,
        };
        let response: Vec<f64> = (0..self.pixel.len())
            .map(|i| {
                let r = match gain.compensation {
                    Compensation::None => 1.0,
                    _ => f64::from(self.falloff[i]) * tput.map_or(1.0, |t| f64::from(t[i])),
                };
                if self.plate_sees[i] && r.is_finite() && r > 0.0 { r } else { 0.0 }
            })
            .collect();
        let mut lit: Vec<f64> = response.iter().copied().filter(|r| *r > 0.0).collect();
        if lit.is_empty() {
            return Err(RenderError::NothingLit {
                width: self.width,
                height: self.height,
                hits: self.pixel.len(),
                fix: "check the projector's pose and lens (a calibration of another rig?), the proxy's placement, and that the plate sees the proxy".into(),
            });
        }
        let k = ((gain.reference_quantile * lit.len() as f64) as usize).min(lit.len() - 1);
        let reference = *lit.select_nth_unstable_by(k, f64::total_cmp).1;
        let mut hot = Hot { gain: vec![0.0; self.pixel.len()], ..Hot::default() };
        for (i, r) in response.iter().enumerate() {
            if *r <= 0.0 {
                continue;
            }
            let g = (reference / r).min(1.0) * (1.0 - gain.headroom);
            hot.gain[i] = g as f32;
            let pixel = self.pixel[i];
            let n = hot.entry.len() as u32;
            match hot.spans.last_mut() {
                Some(s) if s.pixel + s.len == pixel => s.len += 1,
                _ => hot.spans.push(Span { pixel, len: 1, first: n }),
            }
            hot.entry.push(i as u32);
            hot.gain16.push((g * 65535.0).round() as u16);
            hot.level.push(level_of(g, self.response.gamma));
            hot.segment.push(self.segment[i]);
        }
        self.hot = hot;
        self.gain = gain;
        self.plans.lock().unwrap_or_else(std::sync::PoisonError::into_inner).clear();
        Ok(())
    }
}

/// The 8-bit pixel value for 8-bit sRGB content code `c` at gain level `k` (see [`LEVELS`]), at
/// `k * 256 + c`: the content decoded to linear light, times the level's gain, the response
/// inverted. One load per channel in the gathers' loop.
pub(crate) fn level_table(response: &Response) -> Box<[u8; LEVELS * 256]> {
    let lin: Vec<f64> = (0..=255u8).map(crate::srgb_to_linear).collect();
    let mut t = Box::new([0u8; LEVELS * 256]);
    for (k, row) in t.chunks_exact_mut(256).enumerate() {
        let g = (k as f64 / (LEVELS - 1) as f64).powf(response.gamma);
        for (v, l) in row.iter_mut().zip(&lin) {
            *v = (response.invert(g * l) * 255.0).round() as u8;
        }
    }
    t
}

/// The 8-bit pixel value for each light level `i / 65535` of white: `response` inverted.
pub(crate) fn inverse_table(response: &Response) -> Box<[u8; 65536]> {
    let mut t = Box::new([0u8; 65536]);
    for (i, v) in t.iter_mut().enumerate() {
        *v = (response.invert(i as f64 / 65535.0) * 255.0).round() as u8;
    }
    t
}
