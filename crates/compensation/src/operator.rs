//! The transport's operators: `A x` ([`Transport::apply`]) and its exact adjoint
//! ([`Transport::adjoint`]), the tiled convolution and the stray term, on the cell grid. The
//! solver's hot loop: each FISTA iteration is one of each.

use rayon::prelude::*;

use crate::blur::Kernel;
use crate::transport::Transport;

impl Transport {
    /// `y = A x` on the cell grid (every cell; only lit cells of `y` mean anything).
    pub fn apply(&self, x: &[f32], y: &mut [f32], s: &mut Scratch) {
        let nc = self.d.len();
        s.z.clear();
        s.z.resize(nc, 0.0);
        for &c in &self.lit_list {
            let c = c as usize;
            s.z[c] = self.d[c] * x[c];
        }
        self.convolve(&s.z, y);
        if let Some(v) = &self.visible {
            y.iter_mut().zip(v).for_each(|(a, b)| *a *= b);
        }
        self.add_stray(x, y, s);
    }

    /// `y += A_stray x`: the stray term alone (block means, the matrix, bilinear between block
    /// centres, times each cell's receiving factor, folded into its weights), at the lit cells.
    pub fn add_stray(&self, x: &[f32], y: &mut [f32], s: &mut Scratch) {
        let nb = self.bw * self.bh;
        s.xb.clear();
        s.xb.resize(nb, 0.0);
        for &c in &self.lit_list {
            let c = c as usize;
            s.xb[self.cell_block[c] as usize] += self.block_weight[c] * x[c];
        }
        s.sr.clear();
        s.sr.resize(nb, 0.0);
        for (r, row) in self.stray.chunks(nb).enumerate() {
            s.sr[r] = dot(row, &s.xb);
        }
        for (i, &c) in self.lit_list.iter().enumerate() {
            let w = &self.recv[i];
            y[c as usize] += w.iter().map(|(r, wt)| s.sr[*r as usize] * wt).sum::<f32>();
        }
    }

    /// `g = A^T r` (the exact adjoint of [`Self::apply`]; `r` is read at the lit cells only,
    /// `g` is zero elsewhere).
    pub fn adjoint(&self, r: &[f32], g: &mut [f32], s: &mut Scratch) {
        let nc = self.d.len();
        s.z.clear();
        s.z.resize(nc, 0.0);
        for &c in &self.lit_list {
            let c = c as usize;
            s.z[c] = match &self.visible {
                Some(v) => r[c] * v[c],
                None => r[c],
            };
        }
        self.correlate(&s.z, g);
        for (v, (l, d)) in g.iter_mut().zip(self.lit.iter().zip(&self.d)) {
            *v = if *l { *v * d } else { 0.0 };
        }
        let nb = self.bw * self.bh;
        s.sr.clear();
        s.sr.resize(nb, 0.0);
        for (i, &c) in self.lit_list.iter().enumerate() {
            let v = r[c as usize];
            for (q, wt) in &self.recv[i] {
                s.sr[*q as usize] += wt * v;
            }
        }
        s.xb.clear();
        s.xb.resize(nb, 0.0);
        for (q, row) in self.stray.chunks(nb).enumerate() {
            let v = s.sr[q];
            if v != 0.0 {
                s.xb.iter_mut().zip(row).for_each(|(a, b)| *a += b * v);
            }
        }
        for &c in &self.lit_list {
            let c = c as usize;
            g[c] += self.block_weight[c] * s.xb[self.cell_block[c] as usize];
        }
    }

    /// The receiver blocks around cell `c` and their bilinear weights.
    pub(crate) fn bilinear(&self, c: usize) -> [(u32, f32); 4] {
        let b = self.block as f32;
        let fx = (((c % self.cw) as f32 + 0.5) / b - 0.5).clamp(0.0, (self.bw - 1) as f32);
        let fy = (((c / self.cw) as f32 + 0.5) / b - 0.5).clamp(0.0, (self.bh - 1) as f32);
        let (x0, y0) = (fx.floor() as usize, fy.floor() as usize);
        let (x1, y1) = ((x0 + 1).min(self.bw - 1), (y0 + 1).min(self.bh - 1));
        let (tx, ty) = (fx - x0 as f32, fy - y0 as f32);
        let id = |x: usize, y: usize| (y * self.bw + x) as u32;
        [
            (id(x0, y0), (1.0 - tx) * (1.0 - ty)),
            (id(x1, y0), tx * (1.0 - ty)),
            (id(x0, y1), (1.0 - tx) * ty),
            (id(x1, y1), tx * ty),
        ]
    }

    /// The per-cell tables the operators read: lit cells, blocks, receivers, flipped kernels.
    pub(crate) fn index_cells(&mut self) {
        self.lit_list = (0..self.d.len()).filter(|&c| self.lit[c]).map(|c| c as u32).collect();
        self.lit_row_start =
            (0..=self.ch).map(|cy| self.lit_list.partition_point(|&c| (c as usize) < cy * self.cw)).collect();
        self.cell_block = (0..self.d.len()).map(|c| self.block_of(c) as u32).collect();
        self.cell_tile = (0..self.d.len()).map(|c| self.tile_of(c % self.cw, c / self.cw) as u32).collect();
        // Each lit cell's receiver weights: bilinear between block centres, times its own
        // receiving factor (one multiply fewer per cell in `apply` and `adjoint`).
        self.recv = self
            .lit_list
            .iter()
            .map(|&c| self.bilinear(c as usize).map(|(r, w)| (r, w * self.stray_gain[c as usize])))
            .collect();
        self.flipped = self
            .kernels
            .iter()
            .map(|k| {
                let side = 2 * k.radius + 1;
                let mut w = k.weights.clone();
                for row in w.chunks_mut(side) {
                    row.reverse();
                }
                Kernel { radius: k.radius, weights: w }
            })
            .collect();
    }

    /// `y_c = sum_k K_tile(c)[k] z_(c - k)`, rows in parallel.
    fn convolve(&self, z: &[f32], y: &mut [f32]) {
        let (cw, ch) = (self.cw, self.ch);
        y.par_chunks_mut(cw).enumerate().for_each(|(cy, row)| {
            for (cx, out) in row.iter_mut().enumerate() {
                let t = self.tile_of(cx, cy);
                let r = self.kernels[t].radius;
                if cx >= r && cx + r < cw && cy >= r && cy + r < ch {
                    // Interior: each kernel row a dot product with the source row (kernel
                    // flipped along x: tap j reads z at cx - r + j).
                    let k = &self.flipped[t];
                    let side = 2 * r + 1;
                    let mut acc = 0.0f32;
                    for (i, krow) in k.weights.chunks(side).enumerate() {
                        // Kernel row i is ky = i - r; it reads source row cy - ky.
                        let sy = cy + r - i;
                        let start = sy * cw + cx - r;
                        acc += dot(krow, &z[start..start + side]);
                    }
                    *out = acc;
                } else {
                    *out = self.convolve_at(z, cx, cy);
                }
            }
        });
    }

    /// [`Self::convolve`] at one cell, with the grid's bounds checked.
    fn convolve_at(&self, z: &[f32], cx: usize, cy: usize) -> f32 {
        let k = &self.kernels[self.tile_of(cx, cy)];
        let r = k.radius as i64;
        let side = 2 * r + 1;
        let mut acc = 0.0f32;
        for ky in -r..=r {
            let sy = cy as i64 - ky;
            if sy < 0 || sy >= self.ch as i64 {
                continue;
            }
            for kx in -r..=r {
                let sx = cx as i64 - kx;
                if sx < 0 || sx >= self.cw as i64 {
                    continue;
                }
                acc += k.weights[((ky + r) * side + kx + r) as usize] * z[sy as usize * self.cw + sx as usize];
            }
        }
        acc
    }

    /// The adjoint of [`Self::convolve`]: `g_c = sum_k K_tile(c + k)[k] r_(c + k)`, at the lit
    /// cells (0 elsewhere: the adjoint keeps only those).
    fn correlate(&self, r: &[f32], g: &mut [f32]) {
        let (cw, ch) = (self.cw, self.ch);
        let tile = self.tile;
        let reach = self.max_radius();
        g.par_chunks_mut(cw).enumerate().for_each(|(cy, row)| {
            row.fill(0.0);
            let lit = &self.lit_list[self.lit_row_start[cy]..self.lit_row_start[cy + 1]];
            for &c in lit {
                let cx = c as usize - cy * cw;
                let out = &mut row[cx];
                let own = self.tile_of(cx, cy);
                let rad = self.kernels[own].radius;
                // Every cell that can reach it (within the largest kernel's radius) in its own
                // tile and on the grid: one kernel, its own.
                let (tx0, ty0) = ((cx / tile) * tile, (cy / tile) * tile);
                let inside = cx >= tx0 + reach
                    && cx + reach < (tx0 + tile).min(cw)
                    && cy >= ty0 + reach
                    && cy + reach < (ty0 + tile).min(ch);
                if inside {
                    let k = &self.kernels[own];
                    let side = 2 * rad + 1;
                    let mut acc = 0.0f32;
                    for (i, krow) in k.weights.chunks(side).enumerate() {
                        // Kernel row i is ky = i - rad; it reads row cy + ky.
                        let start = (cy + i - rad) * cw + cx - rad;
                        acc += dot(krow, &r[start..start + side]);
                    }
                    *out = acc;
                } else {
                    *out = self.correlate_at(r, cx, cy, reach as i64);
                }
            }
        });
    }

    /// [`Self::correlate`] at one cell near a tile's edge: each tap with its own cell's kernel.
    fn correlate_at(&self, r: &[f32], cx: usize, cy: usize, reach: i64) -> f32 {
        let mut acc = 0.0f32;
        for ky in -reach..=reach {
            let sy = cy as i64 + ky;
            if sy < 0 || sy >= self.ch as i64 {
                continue;
            }
            for kx in -reach..=reach {
                let sx = cx as i64 + kx;
                if sx < 0 || sx >= self.cw as i64 {
                    continue;
                }
                let k = &self.kernels[self.cell_tile[sy as usize * self.cw + sx as usize] as usize];
                let r2 = k.radius as i64;
                if kx.abs() > r2 || ky.abs() > r2 {
                    continue;
                }
                let side = 2 * r2 + 1;
                acc += k.weights[((ky + r2) * side + kx + r2) as usize] * r[sy as usize * self.cw + sx as usize];
            }
        }
        acc
    }

    /// The largest blur kernel's half-width (cells).
    pub fn max_radius(&self) -> usize {
        self.kernels.iter().map(|k| k.radius).max().unwrap_or(0)
    }
}

/// `sum a_i b_i` over the shorter of the two.
#[inline]
fn dot(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Buffers [`Transport::apply`] and [`Transport::adjoint`] reuse between calls.
#[derive(Debug, Default, Clone)]
pub struct Scratch {
    z: Vec<f32>,
    xb: Vec<f32>,
    sr: Vec<f32>,
}
