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
//!   interpolated bilinearly between block centres. Each cell then takes its own share: a
//!   receiving factor, its own element's stray light under white over the interpolation's, so
//!   that a cell turned away from the stray light (or shadowed by the target itself) inside a
//!   block that receives much gets its own little.
//! - an optional **visibility** per cell (the fraction of the plate a target point still sees
//!   past an occluder, [`crate::plate_visibility`]) that multiplies the converging term: a hand's soft
//!   shadow.
//!
//! What it leaves out (stated, not hidden): stray light finer than a block (the ghosts' own
//! edges), an occluder's effect on stray light, colour (one luminance channel: the simulated
//! plate is gray), and the content's detail finer than a cell in the solve (it passes
//! through uncorrected at full resolution).

use glam::{DVec2, DVec3};
use optics::{AppearanceConfig, FluxConfig, Psf, Scene, stray_transport};
use rayon::prelude::*;
use render::Lookup;

use crate::blur::{Kernel, kernel_in_cells};
use crate::index::PointIndex;
use crate::operator::Scratch;
use crate::{CompensationError, Result};

/// The largest receiving factor a cell's stray light may take over its blocks' (a cell that
/// the blocks' interpolation gives almost nothing and its own element a little).
const MAX_STRAY_GAIN: f64 = 20.0;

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
    /// Per cell, the mean outward normal of its lit pixels' target faces (zero where none).
    pub(crate) normal: Vec<DVec3>,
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
    /// Per cell: its own receiving factor on the blocks' interpolated stray light (1 where
    /// none is known; see the module docs' stray term).
    pub(crate) stray_gain: Vec<f32>,
    /// Per cell: the converging visibility (1 without an occluder).
    pub(crate) visible: Option<Vec<f32>>,
    pub(crate) black: f32,
    pub(crate) psf_rms_mm: (f64, f64),
    /// An upper bound of `|A|^2` over the lit cells (the solver's step).
    pub(crate) norm2: f32,
    /// The lit cells, in order.
    pub(crate) lit_list: Vec<u32>,
    /// Per row of cells: where its lit cells start in `lit_list` (`ch + 1` entries).
    pub(crate) lit_row_start: Vec<usize>,
    /// Per cell: its block.
    pub(crate) cell_block: Vec<u32>,
    /// Per cell: its blur tile.
    pub(crate) cell_tile: Vec<u32>,
    /// Per lit cell (in `lit_list` order): its receiver blocks and bilinear weights, times its
    /// receiving factor.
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
            normal: normal.clone(),
            tile: config.tile_cells,
            tx: cw.div_ceil(config.tile_cells),
            kernels: Vec::new(),
            block: config.block_cells,
            bw: cw.div_ceil(config.block_cells),
            bh: ch.div_ceil(config.block_cells),
            block_weight: vec![0.0; nc],
            stray: Vec::new(),
            stray_gain: vec![1.0; nc],
            visible: None,
            black: black as f32,
            psf_rms_mm: (0.0, 0.0),
            norm2: 1.0,
            lit_list: Vec::new(),
            lit_row_start: Vec::new(),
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
        (t.stray, t.stray_gain) = t.stray_matrix(scene, flux, open, &sum_f, &count, &normal, r_ref)?;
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

    /// Per cell, the mean outward normal of its lit pixels' target faces (unit; zero where
    /// none): with [`Transport::cell_targets`], what [`crate::plate_visibility`] takes.
    pub fn cell_normals(&self) -> &[DVec3] {
        &self.normal
    }

    /// Per cell, whether the plate sees what it lights.
    pub fn cell_lit(&self) -> &[bool] {
        &self.lit
    }

    /// The converging visibility per cell (see [`crate::plate_visibility`]): the soft shadow of an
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

    pub(crate) fn block_of(&self, c: usize) -> usize {
        let (cx, cy) = (c % self.cw, c / self.cw);
        (cy / self.block) * self.bw + cx / self.block
    }

    pub(crate) fn tile_of(&self, cx: usize, cy: usize) -> usize {
        (cy / self.tile) * self.tx + cx / self.tile
    }

    /// One kernel per tile: the plate's PSF at the tile's lit centre, mapped to cells.
    fn blur_kernels(&mut self, scene: &Scene, open: Option<&[bool]>, config: &TransportConfig) -> Vec<Kernel> {
        let ty = self.ch.div_ceil(self.tile);
        let dirs: Vec<DVec3> = Psf::residual_directions();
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
    /// proxy light (white), read at each block's lit cells; and each lit cell's receiving
    /// factor, its own stray light under white over what the blocks' interpolation gives it.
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
    ) -> Result<(Vec<f32>, Vec<f32>)> {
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
        // Each lit cell's receiving element: the nearest that faces as the cell's surface
        // does (as the sources must): a cell by a board's edge must not take the edge's narrow
        // side face, whose grazing stray flux over its small area is no light the cell sees
        // (`docs/compensation.md`, the stray hot spot).
        let centers: Vec<DVec3> = els.iter().map(|e| e.center).collect();
        let elements = PointIndex::new(&centers, &vec![true; els.len()], flux.element_mm);
        let receiver: Vec<Option<usize>> = (0..self.d.len())
            .map(|c| {
                if !self.lit[c] {
                    return None;
                }
                elements.nearest_where(self.target[c], 2.0 * flux.element_mm, |e| els[e].normal.dot(normal[c]) > 0.5)
            })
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
        // Each cell's receiving factor: the stray light a block's mean hands every cell in it
        // is not what each receives (on a curved target a cell turned from where the stray
        // light comes from, or shadowed by the target itself, gets a small part of its
        // neighbours'); the factor makes the term exact per cell under white and keeps the
        // blocks' spread over the sources.
        let mut gain = vec![1f32; self.d.len()];
        for c in 0..self.d.len() {
            let Some(e) = receiver[c] else { continue };
            let own: f64 = (0..nb).map(|b| f64::from(s[b * ne + e])).sum::<f64>() / r_ref;
            let interpolated: f64 = self
                .bilinear(c)
                .iter()
                .map(|(r, wt)| {
                    f64::from(*wt)
                        * m[*r as usize * nb..(*r as usize + 1) * nb].iter().map(|v| f64::from(*v)).sum::<f64>()
                })
                .sum();
            if interpolated > 0.0 && own.is_finite() {
                gain[c] = (own / interpolated).min(MAX_STRAY_GAIN) as f32;
            }
        }
        Ok((m, gain))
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
}
