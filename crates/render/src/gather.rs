//! The per-frame gather: each lit pixel reads its content (a texel, a segment's colour or
//! texture, a function of its target point), scales the content's linear light by its gain,
//! inverts the projector's response through a table and writes 8-bit RGB; every other pixel is
//! black.
//!
//! The hot loop is written for one core: the texel each lit pixel reads is found once per
//! texture size (nearest texel, the plan cached in the lookup), the content decoded from sRGB
//! through a 256-entry table, the light scaled in 16-bit fixed point and inverted through a
//! 65,536-entry table; the output is written run by run of consecutive lit pixels, the gaps
//! zeroed, so every byte is written once.

use std::sync::{Arc, PoisonError};

use base::frame::RgbFrame;
use glam::DVec3;
use rayon::prelude::*;

use crate::texture::SRGB_TO_LINEAR16;
use crate::{Lookup, RenderError, Result, Texture};

/// What one segment shows ([`Lookup::gather_segments`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SegmentContent<'a> {
    /// Nothing: black.
    Off,
    /// One 8-bit sRGB colour.
    Colour([u8; 3]),
    /// A texture, through the content coordinates.
    Texture(&'a Texture),
}

/// A segment's content as the loop reads it.
enum Source<'a> {
    Off,
    Colour([u32; 3]),
    Texture(&'a [u32], Arc<Vec<u32>>),
}

/// The texture size a plan was made for, and the texel index of each lit pixel.
pub(crate) type Plan = (usize, usize, Arc<Vec<u32>>);

/// The most texture sizes whose plans a lookup keeps.
const MAX_PLANS: usize = 8;

impl Lookup {
    /// A black frame of this lookup's size, to gather into.
    pub fn frame(&self) -> RgbFrame {
        RgbFrame::uniform(self.width, self.height, [0, 0, 0])
    }

    /// Find, once, the texel (nearest) that each lit pixel reads from a `width x height`
    /// texture; later gathers from textures of that size reuse it. A gather binds its texture's
    /// size itself: this only moves the work (a few milliseconds) out of the first frame.
    pub fn bind(&self, width: usize, height: usize) {
        self.plan(width, height);
    }

    fn plan(&self, width: usize, height: usize) -> Arc<Vec<u32>> {
        let mut plans = self.plans.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some((_, _, p)) = plans.iter().find(|(w, h, _)| (*w, *h) == (width, height)) {
            return Arc::clone(p);
        }
        let plan: Vec<u32> = self
            .hot
            .entry
            .par_iter()
            .map(|&e| {
                let [u, v] = self.uv[e as usize];
                Texture::index_of(width, height, u, v)
            })
            .collect();
        let plan = Arc::new(plan);
        if plans.len() >= MAX_PLANS {
            plans.remove(0);
        }
        let entry: Plan = (width, height, Arc::clone(&plan));
        plans.push(entry);
        plan
    }

    /// The projector image that shows `texture` on the target through the content
    /// coordinates, gain and response applied; black where a pixel is not lit. Single-threaded.
    pub fn gather_texture(&self, texture: &Texture, out: &mut RgbFrame) -> Result<()> {
        self.check_frame(out)?;
        let plan = self.plan(texture.width(), texture.height());
        let texels = texture.packed();
        let (lin, inv, gain) = (&*SRGB_TO_LINEAR16, self.inverse(), &self.hot.gain16[..]);
        self.scatter(&mut out.rgb, |i| {
            let t = texels[plan[i] as usize];
            let g = u32::from(gain[i]);
            let c = |s: u32| inv[((u32::from(lin[((t >> s) & 0xff) as usize]) * g) >> 16) as u16 as usize];
            [c(0), c(8), c(16)]
        });
        Ok(())
    }

    /// The projector image that shows, on each segment of the target, its entry of
    /// `per_segment` (in the segment map's label order). Errors: a lookup built without a
    /// segment map, or one entry too many or too few. Single-threaded.
    pub fn gather_segments(&self, per_segment: &[SegmentContent<'_>], out: &mut RgbFrame) -> Result<()> {
        self.check_frame(out)?;
        let Some(names) = &self.segment_names else {
            return Err(RenderError::Segments {
                what: "the lookup was built without a segment map".into(),
                fix: "give the target's segment map to Lookup::build".into(),
            });
        };
        if per_segment.len() != names.len() {
            return Err(RenderError::Segments {
                what: format!("{} contents for {} segments ({})", per_segment.len(), names.len(), names.join(", ")),
                fix: "give one content per segment, in the segment map's order".into(),
            });
        }
        let lin = &*SRGB_TO_LINEAR16;
        let sources: Vec<Source<'_>> = per_segment
            .iter()
            .map(|c| match c {
                SegmentContent::Off => Source::Off,
                SegmentContent::Colour(rgb) => Source::Colour(rgb.map(|v| u32::from(lin[v as usize]))),
                SegmentContent::Texture(t) => Source::Texture(t.packed(), self.plan(t.width(), t.height())),
            })
            .collect();
        let (inv, gain) = (self.inverse(), &self.hot.gain16[..]);
        let (entry, segment) = (&self.hot.entry[..], &self.segment[..]);
        self.scatter(&mut out.rgb, |i| {
            let g = u32::from(gain[i]);
            let scale = |l: u32| inv[((l * g) >> 16) as u16 as usize];
            match &sources[segment[entry[i] as usize] as usize] {
                Source::Off => [0, 0, 0],
                Source::Colour(c) => c.map(scale),
                Source::Texture(texels, plan) => {
                    let t = texels[plan[i] as usize];
                    [0, 8, 16].map(|s| scale(u32::from(lin[((t >> s) & 0xff) as usize])))
                }
            }
        });
        Ok(())
    }

    /// The projector image that shows `f(target point, face)` on the target: `f` gives linear
    /// RGB in `[0, 1]` (clamped; a non-finite value is black). `f` runs in parallel.
    pub fn gather_fn(&self, f: impl Fn(DVec3, u32) -> [f32; 3] + Sync, out: &mut RgbFrame) -> Result<()> {
        self.check_frame(out)?;
        let inv = self.inverse();
        let values: Vec<[u8; 3]> = self
            .hot
            .entry
            .par_iter()
            .zip(&self.hot.gain16)
            .map(|(&e, &g)| {
                let [x, y, z] = self.proxy[e as usize];
                let c = f(DVec3::new(f64::from(x), f64::from(y), -f64::from(z)), self.face[e as usize]);
                let g = f32::from(g);
                c.map(|v| {
                    let v = if v.is_finite() { v.clamp(0.0, 1.0) } else { 0.0 };
                    inv[(v * g).round() as u16 as usize]
                })
            })
            .collect();
        self.scatter(&mut out.rgb, |i| values[i]);
        Ok(())
    }

    /// A typed error unless `out` is this lookup's size; its buffer made to fit.
    fn check_frame(&self, out: &mut RgbFrame) -> Result<()> {
        self.check_resolution(out.width, out.height)?;
        out.rgb.resize(3 * self.width * self.height, 0);
        Ok(())
    }

    /// The response's inverse as a table of 65,536 entries.
    fn inverse(&self) -> &[u8; 65536] {
        &self.inverse
    }

    /// Write `value(i)` for the `i`th lit pixel, black elsewhere: run by run, each byte once.
    #[inline(always)]
    fn scatter(&self, rgb: &mut [u8], mut value: impl FnMut(usize) -> [u8; 3]) {
        let mut cursor = 0;
        for s in &self.hot.spans {
            let start = 3 * s.pixel as usize;
            let end = start + 3 * s.len as usize;
            rgb[cursor..start].fill(0);
            let first = s.first as usize;
            for (k, px) in rgb[start..end].chunks_exact_mut(3).enumerate() {
                px.copy_from_slice(&value(first + k));
            }
            cursor = end;
        }
        rgb[cursor..].fill(0);
    }
}
