//! The per-frame gather: each lit pixel reads its content (a texel, a segment's colour or
//! texture, a function of its target point), scales the content's linear light by its gain,
//! inverts the projector's response through a table and writes 8-bit RGB; every other pixel is
//! black.
//!
//! The hot loop is written for one core: the texel each lit pixel reads is found once per
//! texture size (nearest texel; the plan, cached in the lookup, packs it with the pixel's gain
//! level so the loop reads one 8-byte word a pixel), and one table of 1024 gain
//! levels by 256 sRGB codes (256 KiB) holds, for each, the pixel value that shows that content
//! at that gain: decoding, scaling and inverting the response are one load a channel. The output
//! is written run by run of consecutive lit pixels, the gaps zeroed, so every byte is written
//! once. [`Lookup::gather_fn`], whose content is linear light, scales in 16-bit fixed point and
//! inverts through a 65,536-entry table.

use std::sync::{Arc, PoisonError};

use base::frame::RgbFrame;
use glam::DVec3;
use rayon::prelude::*;

use crate::gain::LEVELS;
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

/// A segment's content as the loop reads it: a texture's texels and plan, or (an empty plan)
/// a colour packed as a texel.
struct Source<'a> {
    colour: u32,
    texels: &'a [u32],
    plan: &'a [u64],
}

/// The texture size a plan was made for, and the texel index of each lit pixel.
pub(crate) type Plan = (usize, usize, Arc<Vec<u64>>);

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

    fn plan(&self, width: usize, height: usize) -> Arc<Vec<u64>> {
        let mut plans = self.plans.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some((_, _, p)) = plans.iter().find(|(w, h, _)| (*w, *h) == (width, height)) {
            return Arc::clone(p);
        }
        let plan: Vec<u64> = self
            .hot
            .entry
            .par_iter()
            .zip(&self.hot.level)
            .map(|(&e, &k)| {
                let [u, v] = self.uv[e as usize];
                u64::from(Texture::index_of(width, height, u, v)) | u64::from(k) << 32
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
        let (texels, table) = (texture.packed(), &*self.table);
        self.scatter(&mut out.rgb, |dst, lit| {
            for (o, &p) in dst.chunks_exact_mut(3).zip(&plan[lit]) {
                o.copy_from_slice(&shade(table, (p >> 32) as u16, texels[p as u32 as usize]));
            }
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
        // Each segment as a colour (a packed texel; Off is content black, black at any gain)
        // or a texture's texels and plan. The plans are held here, their slices read below.
        let plans: Vec<Option<Arc<Vec<u64>>>> = per_segment
            .iter()
            .map(|c| match c {
                SegmentContent::Texture(t) => Some(self.plan(t.width(), t.height())),
                _ => None,
            })
            .collect();
        let sources: Vec<Source<'_>> = per_segment
            .iter()
            .zip(&plans)
            .map(|(c, plan)| match (c, plan) {
                (SegmentContent::Texture(t), Some(plan)) => Source { colour: 0, texels: t.packed(), plan },
                (SegmentContent::Colour([r, g, b]), _) => {
                    Source { colour: u32::from(*r) | u32::from(*g) << 8 | u32::from(*b) << 16, texels: &[], plan: &[] }
                }
                _ => Source { colour: 0, texels: &[], plan: &[] },
            })
            .collect();
        let (table, level) = (&*self.table, &self.hot.level[..]);
        let segment = &self.hot.segment[..];
        self.scatter(&mut out.rgb, |dst, lit| {
            let first = lit.start;
            let segment = &segment[lit.clone()];
            shade_run(table, dst, &level[lit], |j| {
                let s = &sources[segment[j] as usize];
                if s.plan.is_empty() { s.colour } else { s.texels[s.plan[first + j] as u32 as usize] }
            });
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
        self.scatter(&mut out.rgb, |dst, lit| {
            for (px, v) in dst.chunks_exact_mut(3).zip(&values[lit]) {
                px.copy_from_slice(v);
            }
        });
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

    /// Hand `fill` each run of consecutive lit pixels (its bytes in `rgb` and its range in the
    /// lit arrays) and zero the gaps between runs: every byte written once.
    #[inline(always)]
    fn scatter(&self, rgb: &mut [u8], mut fill: impl FnMut(&mut [u8], std::ops::Range<usize>)) {
        let mut cursor = 0;
        for s in &self.hot.spans {
            let start = 3 * s.pixel as usize;
            let end = start + 3 * s.len as usize;
            rgb[cursor..start].fill(0);
            fill(&mut rgb[start..end], s.first as usize..(s.first + s.len) as usize);
            cursor = end;
        }
        rgb[cursor..].fill(0);
    }
}

/// The 8-bit RGB pixels of a run: pixel `j` shows packed sRGB `texel(j)` at gain level
/// `levels[j]`.
#[inline(always)]
fn shade_run(table: &[u8; LEVELS * 256], dst: &mut [u8], levels: &[u16], texel: impl Fn(usize) -> u32) {
    for (j, (o, &k)) in dst.chunks_exact_mut(3).zip(levels).enumerate() {
        o.copy_from_slice(&shade(table, k, texel(j)));
    }
}

/// The 8-bit RGB pixel for packed sRGB texel `t` (`r | g << 8 | b << 16`) at gain level `k`:
/// one table load a channel (`gain::level_table`; the index provably in range, so no bounds
/// check is left in the loop).
#[inline(always)]
fn shade(table: &[u8; LEVELS * 256], k: u16, t: u32) -> [u8; 3] {
    let row = (usize::from(k) & (LEVELS - 1)) << 8;
    [
        table[row | (t & 0xff) as usize],
        table[row | ((t >> 8) & 0xff) as usize],
        table[row | ((t >> 16) & 0xff) as usize],
    ]
}
