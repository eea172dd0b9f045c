//! The global print raster: which hole lies under each pixel, and rows of it packed at 1 bit a
//! pixel. The PNG writes all of it; each PDF sheet writes a window of it.

use std::f64::consts::FRAC_1_SQRT_2;
use std::ops::Range;

use optics::HoleGrid;
use rayon::prelude::*;

use super::PrintConfig;
use crate::Mask;

/// Which holes are covered, indexed by lattice cell, for fast lookups by plate position.
pub(super) struct Coverage {
    a_min: i32,
    b_min: i32,
    na: i32,
    nb: i32,
    inv_pitch: f64,
    covered: Vec<bool>,
}

impl Coverage {
    /// The coverage of `mask` over the holes of `holes`.
    pub(super) fn new(holes: &HoleGrid, mask: &Mask) -> Self {
        let a_min = holes.a_min();
        let b_min = (holes.a_min()..=holes.a_max()).map(|a| holes.row_range(a).start).min().unwrap_or(0);
        let b_max = (holes.a_min()..=holes.a_max()).map(|a| holes.row_range(a).end).max().unwrap_or(0);
        let (na, nb) = (holes.rows() as i32, (b_max - b_min).max(0));
        let mut covered = vec![false; (na * nb) as usize];
        let mut id = 0;
        for a in holes.a_min()..=holes.a_max() {
            for b in holes.row_range(a) {
                covered[((a - a_min) * nb + (b - b_min)) as usize] = mask.covered(id);
                id += 1;
            }
        }
        Self { a_min, b_min, na, nb, inv_pitch: 1.0 / holes.pitch(), covered }
    }

    /// Whether the hole under plate point `(x, y)` (mm) is covered (false off the lattice).
    #[inline]
    fn at(&self, x: f64, y: f64) -> bool {
        let s = (x + y) * FRAC_1_SQRT_2 * self.inv_pitch;
        let r = (x - y) * FRAC_1_SQRT_2 * self.inv_pitch;
        let (a, b) = (s.floor() as i32 - self.a_min, r.floor() as i32 - self.b_min);
        a >= 0 && b >= 0 && a < self.na && b < self.nb && self.covered[(a * self.nb + b) as usize]
    }
}

/// The global print raster: pixel size and count over the plate.
#[derive(Debug, Clone, Copy)]
pub(super) struct Raster {
    /// Pixel edge (mm).
    pub(super) px_mm: f64,
    /// Pixels across the plate.
    pub(super) width: usize,
    /// Pixels down the plate.
    pub(super) height: usize,
    /// Half edge lengths of the plate (mm).
    half: [f64; 2],
}

impl Raster {
    /// The raster of `holes`' plate at `cfg.dpi`.
    pub(super) fn new(holes: &HoleGrid, cfg: &PrintConfig) -> Self {
        let px_mm = cfg.pixel_mm();
        let width = (2.0 * holes.half()[0] / px_mm).round() as usize;
        let height = (2.0 * holes.half()[1] / px_mm).round() as usize;
        Self { px_mm, width, height, half: holes.half() }
    }

    /// Pack pixel rows `rows` of columns `cols` at 1 bit per pixel, MSB first, rows padded to a
    /// byte; bit 1 = `open_bit` for open holes. Returns the bytes and the number of black pixels.
    pub(super) fn pack(
        &self,
        cov: &Coverage,
        rows: Range<usize>,
        cols: Range<usize>,
        open_bit: bool,
    ) -> (Vec<u8>, u64) {
        let row_bytes = cols.len().div_ceil(8);
        let chunks: Vec<(Vec<u8>, u64)> = rows
            .collect::<Vec<_>>()
            .par_chunks(256)
            .map(|chunk| {
                let mut out = vec![0u8; chunk.len() * row_bytes];
                let mut black = 0u64;
                for (r, &py) in chunk.iter().enumerate() {
                    let y = self.half[1] - (py as f64 + 0.5) * self.px_mm;
                    let row = &mut out[r * row_bytes..(r + 1) * row_bytes];
                    for (c, px) in cols.clone().enumerate() {
                        let x = -self.half[0] + (px as f64 + 0.5) * self.px_mm;
                        let inside = x.abs() <= self.half[0] && y.abs() <= self.half[1];
                        let covered = inside && cov.at(x, y);
                        black += u64::from(covered);
                        // Ink (covered) is bit 0 when open_bit is set, bit 1 otherwise.
                        if covered != open_bit {
                            row[c / 8] |= 0x80 >> (c % 8);
                        }
                    }
                }
                (out, black)
            })
            .collect();
        let black = chunks.iter().map(|c| c.1).sum();
        (chunks.into_iter().flat_map(|c| c.0).collect(), black)
    }
}
