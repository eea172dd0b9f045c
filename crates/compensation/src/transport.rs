//! The light transport from projector pixels to the target, `y = A x`, built from the optics.
//!
//! The unknown is the light `x` each projector pixel emits, as a fraction of white (its black
//! level included, so `x` lies in `[black, 1]`). It is solved on a grid of *cells*, blocks of
//! `cell_px x cell_px` pixels, where the plate's blur spans a few cells; the full-resolution
//! image adds the cell solution's correction to the plain photometric image
//! ([`crate::Compensator`]). Per cell, [`Transport`] holds:
//! - the **converging response** `D`: the projector's falloff on the proxy (`cos / d^2`, from the
//!   render lookup) times the plate's converging throughput at the mirrored target point
//!   (`render::Throughput`, Eq. 1-4 run once on a uniform proxy), relative to the median lit
//!   cell. Converging light from a cell lands on its mirror point on the target.
//! - the **blur**: the plate's point spread function ([`optics::Psf::at_point`]: the layer
//!   offsets over the open holes, convolved with the explicit tracer's residual) at the centre
//!   of each tile of cells, mapped from millimetres on the plate's plane to cells through the
//!   local Jacobian of the cells' target points. The converging term is
//!   `y_c = sum_k K_tile(c)[k] D_(c-k) x_(c-k)`: a tiled, spatially varying convolution.
//! - the **stray light**: a coarse term. Cells are grouped in blocks (`block_cells` a side); one
//!   walk of the forward model ([`optics::stray_transport`]) gives the stray irradiance that each
//!   block, lit white alone, puts on each target element; read at the blocks' target points it
//!   is a `blocks x blocks` matrix, applied to each block's falloff-weighted mean light and
//!   interpolated bilinearly between block centres.
//! - an optional **visibility** per cell (the fraction of the plate a target point still sees
//!   past an occluder, [`plate_visibility`]) that multiplies the converging term: a hand's soft
//!   shadow.
//!
//! What it leaves out (stated, not hidden): stray light finer than a block (the ghosts' own
//! edges), an occluder's effect on stray light, colour (one luminance channel: the simulated
//! plate is gray), and the content's detail finer than a cell in the solve (it passes
//! through uncorrected at full resolution).

use glam::{DVec2, DVec3};
use optics::{AppearanceConfig, FluxConfig, Occluder, Psf, Scene, stray_transport};
use rayon::prelude::*;
use render::Lookup;

use crate::{CompensationError, Result};

/// Settings of [`Transport::build`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransportConfig {
    /// Projector pixels per cell side (the solve's grid).
    pub cell_px: usize,
    /// Cells per side of a blur tile (one kernel each).
    pub tile_cells: usize,
    /// Cells per side of a stray block.
    pub block_cells: usize,
    /// Every `psf_hole_step`-th hole enters a tile's kernel (397: about 2,400 holes on the
    /// paper's plate; the kernel is the spread of a smooth offset over the plate).
    pub psf_hole_step: usize,
    /// Rays per direction for the tracer's residual blur.
    pub residual_rays: usize,
    /// Seed of the tracer.
    pub seed: u64,
}

impl Default for TransportConfig {
    fn default() -> Self {
        TransportConfig { cell_px: 8, tile_cells: 16, block_cells: 6, psf_hole_step: 397, residual_rays: 4000, seed: 1 }
    }
}

impl TransportConfig {
    /// Check the values.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &str, value: usize, fix: &str| {
            Err(CompensationError::InvalidValue {
                field: format!("transport.{field}"),
                value: value.to_string(),
                fix: fix.into(),
            })
        };
        if !(1..=32).contains(&self.cell_px) {
            return bad(
                "cell_px",
                self.cell_px,
                "must lie in 1..=32 pixels (8, the default, suits a 1366 x 768 projector on a 200 mm target)",
            );
        }
        if !(4..=512).contains(&self.tile_cells) {
            return bad("tile_cells", self.tile_cells, "must lie in 4..=512 cells (16 is the default)");
        }
        if !(2..=256).contains(&self.block_cells) {
            return bad("block_cells", self.block_cells, "must lie in 2..=256 cells (6 is the default)");
        }
        if self.psf_hole_step == 0 {
            return bad("psf_hole_step", 0, "must be at least 1 (397 is the default)");
        }
        if !(1..=1_000_000).contains(&self.residual_rays) {
            return bad("residual_rays", self.residual_rays, "must lie in 1..=1000000 (4000 is the default)");
        }
        Ok(())
    }
}

/// A blur kernel on the cell grid: `(2 r + 1)^2` weights, row-major, offset `(kx, ky)` (cells,
/// x right, y down as the image's rows) at `(ky + r) * (2 r + 1) + kx + r`. Light leaving cell
/// `c` lands, spread by the kernel, around `c + k`.
#[derive(Debug, Clone, PartialEq)]
pub struct Kernel {
    /// Half-width in cells.
    pub radius: usize,
    /// The weights, summing to 1.
    pub weights: Vec<f32>,
}

impl Kernel {
    fn identity() -> Kernel {
        Kernel { radius: 0, weights: vec![1.0] }
    }
}

/// The light transport of one projector over one rig ([`Transport::build`]); see the module
/// docs for its terms.
#[derive(Debug, Clone)]
pub struct Transport {
    pub(crate) width: usize,
    pub(crate) height: usize,
    pub(crate) cell: usize,
    pub(crate) cw: usize,
    pub(crate) ch: usize,
    /// Per cell: whether it lights a proxy point the plate sees (enough of its pixels).
    pub(crate) lit: Vec<bool>,
    /// Per cell: the converging response (relative to the median lit cell).
    pub(crate) d: Vec<f32>,
    /// Per pixel: the converging response (0 where the pixel lights nothing the plate sees).
    pub(crate) pixel_d: Vec<f32>,
    /// Per pixel: content coordinates (u, v).
    pub(crate) pixel_uv: Vec<[f32; 2]>,
    /// Per cell: its mean target point (mm).
    pub(crate) target: Vec<DVec3>,
    pub(crate) tile: usize,
    pub(crate) tx: usize,
    pub(crate) kernels: Vec<Kernel>,
    pub(crate) block: usize,
    pub(crate) bw: usize,
    pub(crate) bh: usize,
    /// Per cell: its weight in its block's mean light.
    pub(crate) block_weight: Vec<f32>,
    /// Stray irradiance at receiver block `r` per unit light of source block `b`: `[r * nb + b]`.
    pub(crate) stray: Vec<f32>,
    /// Per cell: the converging visibility (1 without an occluder).
    pub(crate) visible: Option<Vec<f32>>,
    pub(crate) black: f32,
    pub(crate) psf_rms_mm: (f64, f64),
    /// An upper bound of `|A|^2` over the lit cells (the solver's step).
    pub(crate) norm2: f32,
    /// The lit cells, in order.
    pub(crate) lit_list: Vec<u32>,
    /// Per cell: its block.
    pub(crate) cell_block: Vec<u32>,
    /// Per cell: its blur tile.
    pub(crate) cell_tile: Vec<u32>,
    /// Per lit cell (in `lit_list` order): its receiver blocks and bilinear weights.
    pub(crate) recv: Vec<[(u32, f32); 4]>,
    /// The kernels with each row reversed (the convolution's dot products).
    pub(crate) flipped: Vec<Kernel>,
}

/// Cell-grid geometry shared by the terms.
impl Transport {
    /// Build the transport of `lookup`'s projector (built with a `render::Throughput`) over
    /// `scene` (the lookup's rig, built with `flux`), through the holes with `open[i]` true
    /// (all when `None`), for a projector of black level `black` (a fraction of white).
    ///
    /// Cost: one walk of the forward model for the stray term (about as long as one
    /// `optics::target_appearance`) and one blur kernel per tile; memory about 12 bytes per
    /// projector pixel plus `blocks^2` floats.
    ///
    /// Errors: invalid settings, a lookup without the plate's throughput, a black level outside
    /// `[0, 1)`, a projector that lights no cell the plate sees.
    pub fn build(
        lookup: &Lookup,
        scene: &Scene,
        flux: &FluxConfig,
        open: Option<&[bool]>,
        black: f64,
        config: &TransportConfig,
    ) -> Result<Transport> {
        config.validate()?;
        if !(black.is_finite() && (0.0..1.0).contains(&black)) {
            return Err(CompensationError::InvalidValue {
                field: "black level".into(),
                value: black.to_string(),
                fix:
                    "the projector's light at pixel value 0, as a fraction of white, in [0, 1) (0.002 for the paper's)"
                        .into(),
            });
        }
        let (width, height, cell) = (lookup.width(), lookup.height(), config.cell_px);
        let (cw, ch) = (width.div_ceil(cell), height.div_ceil(cell));
        let nc = cw * ch;
        let mut pixel_d = vec![0f32; width * height];
        let mut pixel_uv = vec![[0f32; 2]; width * height];
        let (mut sum_r, mut count, mut sum_t, mut sum_f) =
            (vec![0f64; nc], vec![0u32; nc], vec![DVec3::ZERO; nc], vec![0f64; nc]);
        let mut sum_n = vec![DVec3::ZERO; nc];
        let mesh = scene.target();
        for (p, info) in lookup.iter() {
            pixel_uv[p] = [info.uv.x as f32, info.uv.y as f32];
            let Some(t) = info.throughput else {
                return Err(CompensationError::Unsuitable {
                    what: "the render lookup has no plate throughput".into(),
                    fix: "build it with `render::Throughput::compute` (the transport's converging term)".into(),
                });
            };
            if !info.plate_sees || t <= 0.0 || info.falloff <= 0.0 {
                continue;
            }
            let r = info.falloff * t;
            pixel_d[p] = r as f32;
            let c = (p / width / cell) * cw + (p % width) / cell;
            sum_r[c] += r;
            sum_f[c] += info.falloff;
            count[c] += 1;
            sum_t[c] += info.target;
            if (info.face as usize) < mesh.triangles.len() {
                sum_n[c] += mesh.cross(info.face as usize).normalize_or_zero();
            }
        }
        let normal: Vec<DVec3> = sum_n.iter().map(|n| n.normalize_or_zero()).collect();
        let need = (cell * cell).div_ceil(2) as u32;
        let lit: Vec<bool> = count.iter().map(|n| *n >= need.max(1)).collect();
        let mut lit_r: Vec<f64> = (0..nc).filter(|&c| lit[c]).map(|c| sum_r[c] / count[c] as f64).collect();
        if lit_r.is_empty() {
            return Err(CompensationError::Unsuitable {
                what: "the projector lights no cell of the proxy that the plate sees".into(),
                fix: "check the projector's pose (calibration) and the rig's placement".into(),
            });
        }
        lit_r.sort_by(f64::total_cmp);
        let r_ref = lit_r[lit_r.len() / 2];
        let d: Vec<f32> =
            (0..nc).map(|c| if lit[c] { (sum_r[c] / count[c] as f64 / r_ref) as f32 } else { 0.0 }).collect();
        pixel_d.iter_mut().for_each(|v| *v = (*v as f64 / r_ref) as f32);
        let target: Vec<DVec3> =
            (0..nc).map(|c| if count[c] > 0 { sum_t[c] / count[c] as f64 } else { DVec3::ZERO }).collect();
        let mut t = Transport {
            width,
            height,
            cell,
            cw,
            ch,
            lit,
            d,
            pixel_d,
            pixel_uv,
            target,
            tile: config.tile_cells,
            tx: cw.div_ceil(config.tile_cells),
            kernels: Vec::new(),
            block: config.block_cells,
            bw: cw.div_ceil(config.block_cells),
            bh: ch.div_ceil(config.block_cells),
            block_weight: vec![0.0; nc],
            stray: Vec::new(),
            visible: None,
            black: black as f32,
            psf_rms_mm: (0.0, 0.0),
            norm2: 1.0,
            lit_list: Vec::new(),
            cell_block: Vec::new(),
            cell_tile: Vec::new(),
            recv: Vec::new(),
            flipped: Vec::new(),
        };
        t.kernels = t.blur_kernels(scene, open, config);
        // Block weights: each lit cell's share of its block's proxy light (falloff x pixels).
        let mut block_sum = vec![0f64; t.bw * t.bh];
        for c in 0..nc {
            if t.lit[c] {
                block_sum[t.block_of(c)] += sum_f[c];
            }
        }
        for c in 0..nc {
            if t.lit[c] {
                t.block_weight[c] = (sum_f[c] / block_sum[t.block_of(c)]) as f32;
            }
        }
        t.stray = t.stray_matrix(scene, flux, open, &sum_f, &count, &normal, r_ref)?;
        t.index_cells();
        t.norm2 = t.estimate_norm2();
        Ok(t)
    }

    /// The projector's width and height in pixels.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// The solve's grid: cells across and down.
    pub fn cells(&self) -> (usize, usize) {
        (self.cw, self.ch)
    }

    /// How many cells the plate sees lit.
    pub fn lit_cells(&self) -> usize {
        self.lit.iter().filter(|l| **l).count()
    }

    /// The blur kernels' rms radius over the tiles (mm): smallest and largest.
    pub fn psf_rms_mm(&self) -> (f64, f64) {
        self.psf_rms_mm
    }

    /// The projector's black level (fraction of white).
    pub fn black(&self) -> f32 {
        self.black
    }

    /// Per cell, the mean target point of its lit pixels (mm; zero where none).
    pub fn cell_targets(&self) -> &[DVec3] {
        &self.target
    }

    /// Per cell, whether the plate sees what it lights.
    pub fn cell_lit(&self) -> &[bool] {
        &self.lit
    }

    /// The converging visibility per cell (see [`plate_visibility`]): the soft shadow of an
    /// occluder, or `None` to remove it. Values are clamped into `[0, 1]`.
    pub fn set_visibility(&mut self, visible: Option<Vec<f32>>) -> Result<()> {
        if let Some(v) = &visible {
            if v.len() != self.d.len() {
                return Err(CompensationError::InvalidValue {
                    field: "visibility".into(),
                    value: format!("{} values", v.len()),
                    fix: format!("give one value per cell ({} x {})", self.cw, self.ch),
                });
            }
            if v.iter().any(|x| !x.is_finite()) {
                return Err(CompensationError::InvalidValue {
                    field: "visibility".into(),
                    value: "a non-finite value".into(),
                    fix: "every cell's visibility must be a number in [0, 1]".into(),
                });
            }
        }
        self.visible = visible.map(|v| v.into_iter().map(|x| x.clamp(0.0, 1.0)).collect());
        Ok(())
    }

    fn block_of(&self, c: usize) -> usize {
        let (cx, cy) = (c % self.cw, c / self.cw);
        (cy / self.block) * self.bw + cx / self.block
    }

    fn tile_of(&self, cx: usize, cy: usize) -> usize {
        (cy / self.tile) * self.tx + cx / self.tile
    }

    /// One kernel per tile: the plate's PSF at the tile's lit centre, mapped to cells.
    fn blur_kernels(&mut self, scene: &Scene, open: Option<&[bool]>, config: &TransportConfig) -> Vec<Kernel> {
        let ty = self.ch.div_ceil(self.tile);
        let dirs: Vec<DVec3> = [(10.0f64, 20.0f64), (20.0, 80.0), (30.0, 160.0), (25.0, 250.0), (15.0, 320.0)]
            .iter()
            .map(|&(t, a)| {
                let (t, a) = (t.to_radians(), a.to_radians());
                DVec3::new(t.sin() * a.cos(), t.sin() * a.sin(), -t.cos())
            })
            .collect();
        let residual = Psf::residual_from_tracer(&scene.optics(), &dirs, config.residual_rays, 0.05, config.seed);
        let tiles: Vec<(usize, usize)> = (0..ty).flat_map(|j| (0..self.tx).map(move |i| (i, j))).collect();
        let this = &*self;
        let made: Vec<(Kernel, f64)> = tiles
            .par_iter()
            .map(|&(i, j)| {
                // The lit cell nearest the tile's centre with lit neighbours (for the Jacobian).
                let (x0, y0) = (i * this.tile, j * this.tile);
                let (x1, y1) = ((x0 + this.tile).min(this.cw), (y0 + this.tile).min(this.ch));
                let (mx, my) = ((x0 + x1) as f64 / 2.0, (y0 + y1) as f64 / 2.0);
                let mut best: Option<(f64, usize, usize)> = None;
                for cy in y0.max(1)..y1.min(this.ch - 1) {
                    for cx in x0.max(1)..x1.min(this.cw - 1) {
                        let ok = [(0i64, 0i64), (1, 0), (-1, 0), (0, 1), (0, -1)].iter().all(|(dx, dy)| {
                            this.lit[((cy as i64 + dy) as usize) * this.cw + (cx as i64 + dx) as usize]
                        });
                        let dist = (cx as f64 + 0.5 - mx).hypot(cy as f64 + 0.5 - my);
                        if ok && best.is_none_or(|b| dist < b.0) {
                            best = Some((dist, cx, cy));
                        }
                    }
                }
                let Some((_, cx, cy)) = best else { return (Kernel::identity(), f64::NAN) };
                let at = |x: usize, y: usize| this.target[y * this.cw + x];
                let jx = (at(cx + 1, cy) - at(cx - 1, cy)) / 2.0;
                let jy = (at(cx, cy + 1) - at(cx, cy - 1)) / 2.0;
                let psf = Psf::at_point(scene, at(cx, cy), open, &residual, config.psf_hole_step);
                (kernel_in_cells(&psf, DVec2::new(jx.x, jx.y), DVec2::new(jy.x, jy.y)), psf.rms_mm)
            })
            .collect();
        let rms: Vec<f64> = made.iter().map(|m| m.1).filter(|r| r.is_finite()).collect();
        self.psf_rms_mm = (rms.iter().copied().fold(f64::INFINITY, f64::min), rms.iter().copied().fold(0.0, f64::max));
        made.into_iter().map(|m| m.0).collect()
    }

    /// The coarse stray matrix: one grouped walk of the forward model with every lit cell's
    /// proxy light (white), read at each block's lit cells.
    #[allow(clippy::too_many_arguments)]
    fn stray_matrix(
        &self,
        scene: &Scene,
        flux: &FluxConfig,
        open: Option<&[bool]>,
        sum_f: &[f64],
        count: &[u32],
        normal: &[DVec3],
        r_ref: f64,
    ) -> Result<Vec<f32>> {
        let nb = self.bw * self.bh;
        let els = scene.target_elements();
        let index = PointIndex::new(&self.target, &self.lit, flux.element_mm);
        // Each target element's source: the lit cell whose target point is nearest its centre.
        let mut radiance = vec![0f32; els.len()];
        let mut group = vec![u32::MAX; els.len()];
        for (k, e) in els.iter().enumerate() {
            // The cell must light this side of the surface: its faces turned as the element.
            if let Some(c) = index.nearest(e.center, 1.5 * flux.element_mm)
                && e.normal.dot(normal[c]) > 0.5
            {
                // Radiance per unit pixel light: the projector's falloff there (white proxy).
                radiance[k] = (sum_f[c] / count[c] as f64) as f32;
                group[k] = self.block_of(c) as u32;
            }
        }
        let config = AppearanceConfig { flux: *flux, idealised: false };
        let s = stray_transport(scene, &radiance, &group, nb, open, &config, &())?;
        // Each lit cell's receiving element.
        let centers: Vec<DVec3> = els.iter().map(|e| e.center).collect();
        let elements = PointIndex::new(&centers, &vec![true; els.len()], flux.element_mm);
        let receiver: Vec<Option<usize>> = (0..self.d.len())
            .map(|c| if self.lit[c] { elements.nearest(self.target[c], 2.0 * flux.element_mm) } else { None })
            .collect();
        let ne = els.len();
        let mut m = vec![0f32; nb * nb];
        let mut filled = vec![false; nb];
        for r in 0..nb {
            let cells: Vec<usize> = (0..self.d.len()).filter(|&c| self.lit[c] && self.block_of(c) == r).collect();
            let recv: Vec<usize> = cells.iter().filter_map(|&c| receiver[c]).collect();
            if recv.is_empty() {
                continue;
            }
            filled[r] = true;
            for b in 0..nb {
                let v: f64 = recv.iter().map(|&e| f64::from(s[b * ne + e])).sum::<f64>() / recv.len() as f64;
                // Relative to the converging response's unit (the median lit cell).
                m[r * nb + b] = (v / r_ref) as f32;
            }
        }
        // Receivers without lit cells copy their nearest filled neighbour (only the bilinear
        // interpolation near the lit region's edge reads them).
        let centres: Vec<(f64, f64)> = (0..nb).map(|r| ((r % self.bw) as f64, (r / self.bw) as f64)).collect();
        for r in 0..nb {
            if filled[r] {
                continue;
            }
            let near = (0..nb).filter(|&q| filled[q]).min_by(|&a, &b| {
                let da = (centres[a].0 - centres[r].0).hypot(centres[a].1 - centres[r].1);
                let db = (centres[b].0 - centres[r].0).hypot(centres[b].1 - centres[r].1);
                da.total_cmp(&db)
            });
            if let Some(q) = near {
                let row: Vec<f32> = m[q * nb..(q + 1) * nb].to_vec();
                m[r * nb..(r + 1) * nb].copy_from_slice(&row);
            }
        }
        Ok(m)
    }

    /// `|A|^2` by power iteration on `A^T W A` (W: the lit cells), with a 10 % margin.
    fn estimate_norm2(&self) -> f32 {
        let mut x: Vec<f32> = self.lit.iter().map(|l| if *l { 1.0 } else { 0.0 }).collect();
        let mut y = vec![0f32; x.len()];
        let mut g = vec![0f32; x.len()];
        let mut s = Scratch::default();
        let mut lambda = 1.0f32;
        for _ in 0..30 {
            self.apply(&x, &mut y, &mut s);
            for (v, l) in y.iter_mut().zip(&self.lit) {
                if !l {
                    *v = 0.0;
                }
            }
            self.adjoint(&y, &mut g, &mut s);
            let n = g.iter().map(|v| v * v).sum::<f32>().sqrt();
            if n <= 0.0 || !n.is_finite() {
                break;
            }
            let xn = x.iter().map(|v| v * v).sum::<f32>().sqrt();
            lambda = n / xn.max(f32::MIN_POSITIVE);
            x.iter_mut().zip(&g).for_each(|(a, b)| *a = b / n);
        }
        1.1 * lambda
    }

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
    /// centres), at the lit cells.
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
    fn bilinear(&self, c: usize) -> [(u32, f32); 4] {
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
    fn index_cells(&mut self) {
        self.lit_list = (0..self.d.len()).filter(|&c| self.lit[c]).map(|c| c as u32).collect();
        self.cell_block = (0..self.d.len()).map(|c| self.block_of(c) as u32).collect();
        self.cell_tile = (0..self.d.len()).map(|c| self.tile_of(c % self.cw, c / self.cw) as u32).collect();
        self.recv = self.lit_list.iter().map(|&c| self.bilinear(c as usize)).collect();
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

    /// The adjoint of [`Self::convolve`]: `g_c = sum_k K_tile(c + k)[k] r_(c + k)`.
    fn correlate(&self, r: &[f32], g: &mut [f32]) {
        let (cw, ch) = (self.cw, self.ch);
        let tile = self.tile;
        let reach = self.max_radius();
        g.par_chunks_mut(cw).enumerate().for_each(|(cy, row)| {
            for (cx, out) in row.iter_mut().enumerate() {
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

/// The plate's PSF (mm on the plate's plane, row 0 at +y) as a kernel on the cell grid whose
/// steps move the target point by `jx` (one cell right) and `jy` (one cell down) in x and y:
/// each weight's displacement `delta` maps to the cell offset `J^-1 delta`, splatted bilinearly.
pub(crate) fn kernel_in_cells(psf: &Psf, jx: DVec2, jy: DVec2) -> Kernel {
    let det = jx.x * jy.y - jy.x * jx.y;
    if !(det.is_finite() && det.abs() > 1e-12) {
        return Kernel::identity();
    }
    let inv = |d: DVec2| DVec2::new((jy.y * d.x - jy.x * d.y) / det, (-jx.y * d.x + jx.x * d.y) / det);
    let side = 2 * psf.radius + 1;
    let mut samples = Vec::new();
    let mut reach = 0.0f64;
    for (i, w) in psf.weights.iter().enumerate() {
        if *w <= 0.0 {
            continue;
        }
        let kx = (i % side) as f64 - psf.radius as f64;
        let ky = psf.radius as f64 - (i / side) as f64;
        let k = inv(DVec2::new(kx, ky) * psf.cell_mm);
        reach = reach.max(k.x.abs()).max(k.y.abs());
        samples.push((k, *w));
    }
    let radius = (reach.ceil() as usize).min(12);
    let ks = 2 * radius + 1;
    let mut weights = vec![0f64; ks * ks];
    for (k, w) in samples {
        let (x, y) = (k.x + radius as f64, k.y + radius as f64);
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        for (dx, dy, wt) in
            [(0, 0, (1.0 - fx) * (1.0 - fy)), (1, 0, fx * (1.0 - fy)), (0, 1, (1.0 - fx) * fy), (1, 1, fx * fy)]
        {
            let (xi, yi) = (x0 as i64 + dx, y0 as i64 + dy);
            if xi >= 0 && yi >= 0 && (xi as usize) < ks && (yi as usize) < ks {
                weights[yi as usize * ks + xi as usize] += w * wt;
            }
        }
    }
    let total: f64 = weights.iter().sum();
    if total <= 0.0 {
        return Kernel::identity();
    }
    // Trim the tails: the smallest square holding 99 % of the weight (the layer offsets'
    // spread has long, faint tails from the plate's far holes; each cell of radius costs
    // (2 r + 1)^2 taps a cell and frame).
    let mut keep = radius;
    for r in 0..=radius {
        let inner: f64 = (radius - r..=radius + r)
            .flat_map(|y| (radius - r..=radius + r).map(move |x| (x, y)))
            .map(|(x, y)| weights[y * ks + x])
            .sum();
        if inner >= 0.99 * total {
            keep = r;
            break;
        }
    }
    let side = 2 * keep + 1;
    let mut trimmed = vec![0f64; side * side];
    for y in 0..side {
        for x in 0..side {
            trimmed[y * side + x] = weights[(y + radius - keep) * ks + x + radius - keep];
        }
    }
    let kept: f64 = trimmed.iter().sum();
    Kernel { radius: keep, weights: trimmed.iter().map(|w| (w / kept) as f32).collect() }
}

/// A hash grid over the lit cells' target points.
struct PointIndex<'a> {
    points: &'a [DVec3],
    size: f64,
    map: std::collections::HashMap<(i64, i64, i64), Vec<usize>>,
}

impl<'a> PointIndex<'a> {
    fn new(points: &'a [DVec3], keep: &[bool], size: f64) -> Self {
        let mut map: std::collections::HashMap<(i64, i64, i64), Vec<usize>> = std::collections::HashMap::new();
        for (i, p) in points.iter().enumerate() {
            if keep[i] {
                map.entry(Self::key(*p, size)).or_default().push(i);
            }
        }
        PointIndex { points, size, map }
    }

    fn key(p: DVec3, size: f64) -> (i64, i64, i64) {
        ((p.x / size).floor() as i64, (p.y / size).floor() as i64, (p.z / size).floor() as i64)
    }

    /// The nearest kept point within `within` mm of `p`.
    fn nearest(&self, p: DVec3, within: f64) -> Option<usize> {
        let (kx, ky, kz) = Self::key(p, self.size);
        let reach = (within / self.size).ceil() as i64;
        let mut best: Option<(f64, usize)> = None;
        for dz in -reach..=reach {
            for dy in -reach..=reach {
                for dx in -reach..=reach {
                    if let Some(list) = self.map.get(&(kx + dx, ky + dy, kz + dz)) {
                        for &i in list {
                            let d = (self.points[i] - p).length();
                            if d <= within && best.is_none_or(|b| d < b.0) {
                                best = Some((d, i));
                            }
                        }
                    }
                }
            }
        }
        best.map(|b| b.1)
    }
}

/// The fraction of the converging light that still reaches each target point in `points` past
/// `occluder`: over the open holes at the points of a `spacing_mm` grid on the plate, each
/// weighted by its converging flux from the point's mirror on the proxy (Eq. 2's
/// both-deflected fraction, the incidence cosine, `1 / d^2`), the share whose ray from the
/// hole to the point the occluder does not cut. 1 where nothing is in the way; 0 where the
/// point sees no open hole. The visibility varies over the shadow's penumbra, tens of mm, so a
/// grid of 10 mm (about 2,400 holes on the paper's plate) is enough.
pub fn plate_visibility(
    scene: &Scene,
    points: &[DVec3],
    open: Option<&[bool]>,
    occluder: &Occluder,
    spacing_mm: f64,
) -> Vec<f32> {
    let holes = scene.holes();
    let plate = scene.plate();
    let spacing = if spacing_mm.is_finite() && spacing_mm > 0.0 { spacing_mm } else { 10.0 };
    let (nx, ny) = ((plate.size_mm[0] / spacing).ceil() as usize, (plate.size_mm[1] / spacing).ceil() as usize);
    let mut samples: Vec<(DVec3, Option<optics::GnomonicBox>)> = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            let p = DVec2::new(
                -plate.size_mm[0] / 2.0 + (i as f64 + 0.5) * spacing,
                -plate.size_mm[1] / 2.0 + (j as f64 + 0.5) * spacing,
            );
            if let Some(id) = holes.id_at(p)
                && open.is_none_or(|o| o.get(id).copied().unwrap_or(false))
            {
                let h = holes.position(id);
                samples.push((DVec3::new(h.x, h.y, 0.0), occluder.gnomonic_box(h)));
            }
        }
    }
    let optics = scene.optics();
    points
        .par_iter()
        .map(|x| {
            let p = DVec3::new(x.x, x.y, -x.z);
            let (mut all, mut seen) = (0.0f64, 0.0f64);
            for (h3, gbox) in &samples {
                let d = *h3 - p;
                let u = d.normalize();
                let w = optics.paths(u).both * (-u.z) / d.length_squared();
                if w.is_nan() || w <= 0.0 {
                    continue;
                }
                all += w;
                // The occluder's directions from this hole bound where it can cut (gnomonic
                // coordinates of the ray toward the point); most rays pass far from it.
                let g = DVec2::new(x.x - h3.x, x.y - h3.y) / -x.z;
                let maybe = gbox.as_ref().is_none_or(|b| b.may_hit(g));
                if !(maybe && occluder.blocks(*h3, *x - *h3)) {
                    seen += w;
                }
            }
            if all > 0.0 { (seen / all) as f32 } else { 0.0 }
        })
        .collect()
}
