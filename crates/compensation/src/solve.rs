//! The per-frame solve: the projector light that makes `A x` the desired target.
//!
//! **Desired target.** The content (linear luminance in `[0, 1]`, mapped by the lookup's content
//! coordinates) times one global gain `g`: the level that the rig reaches everywhere, from `A`
//! applied to full white (its 2 % quantile over the lit cells by default,
//! [`SolverConfig::reach_quantile`], less a headroom that leaves room
//! to sharpen), so that the content is scaled into what the rig can show. The gain is chosen
//! once per transport and reported.
//!
//! **Model-based compensation** ([`Compensator::frame`]): minimise
//! `1/2 |W^(1/2) (A x - g c)|^2 + mu/2 |grad x|^2` over the lit cells subject to
//! `black <= x <= 1` (`W` per cell: the share of its light under white that is its own
//! converging light, at least 0.05, [`SolverConfig::weight_by_control`]; 1 without it), by
//! FISTA (an accelerated projected gradient, step `1 / (|A|^2 + 8 mu)`, restarted when the
//! momentum points uphill), warm-started from the previous frame's solution (a cold start begins
//! at the photometric image `g c / D`). The full-resolution image is the photometric image at
//! every pixel plus the cells' correction as light on the target (`D (x - x0)` per cell: the
//! solution minus the cells' photometric image), interpolated bilinearly and divided by each
//! pixel's own response (a cell on a faceted proxy spans faces of different throughput),
//! clamped into the projector's range.
//!
//! **Closed loop** ([`Compensator::observe`]): a calibrated camera's view of the target while
//! a frame's light is shown, per cell, gives the model's error `e = s o - A x` (its scale `s`
//! fitted by least squares); the following frames solve for `A x + e = g c`. This is iterative
//! refinement: it converges where the error changes more slowly with `x` than `A` does (the
//! transport's coarse stray blocks and kernels are near the truth), and it cannot correct what
//! the camera does not see, nor what the bounds forbid.
//!
//! **Baseline** ([`Compensator::wiener`]): a spatially varying Wiener (Tikhonov) deconvolution
//! of the desired target by the tiles' blur kernels, `(K^T K + nsr) z = K^T g c` by conjugate
//! gradient, then divided by `D` and clipped; it knows neither the stray light nor the bounds.

use optics::LinearImage;

use crate::operator::Scratch;
use crate::pixels::{PixelTable, SamplePlan, full_resolution};
use crate::transport::Transport;
use crate::{CompensationError, Result};

mod colour;
mod wiener;

/// Settings of the solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverConfig {
    /// FISTA iterations per frame.
    pub iterations: usize,
    /// The smoothness weight `mu`, relative to `|A|^2`.
    pub smoothness: f32,
    /// Fraction of the reachable level kept free for sharpening (the gain is `1 - headroom`
    /// of it).
    pub headroom: f32,
    /// The Wiener baseline's noise-to-signal ratio (relative to `|K|^2 = 1`).
    pub wiener_nsr: f32,
    /// Which lit cell's reach (its light on the target for full white) sets the gain, as a
    /// quantile: 0.02, the default, suits a plane; a curved, faceted proxy has grazing cells
    /// that reach almost nothing, and wants more (0.1), leaving those below the content.
    pub reach_quantile: f32,
    /// The stray floor: the desired target is lifted by the level below which this quantile of
    /// the lit cells' predicted stray light (of the photometric image) lies beyond the content,
    /// so that the darkest parts ask for light the rig can reach instead of clipping at
    /// black; 0 turns the lift off.
    pub floor_quantile: f32,
    /// Weigh each cell's error by the share of its light under full white that is its own
    /// converging light (the rest is stray light from elsewhere, which the cell's pixels do not
    /// control): where stray light dominates, the solve does not darken everything around to
    /// chase a target the cell cannot reach. On by default (what it does on the plane and the
    /// bunny: `docs/compensation.md`).
    pub weight_by_control: bool,
}

impl Default for SolverConfig {
    fn default() -> Self {
        SolverConfig {
            iterations: 4,
            smoothness: 0.002,
            headroom: 0.1,
            wiener_nsr: 0.01,
            reach_quantile: 0.02,
            floor_quantile: 0.0,
            weight_by_control: true,
        }
    }
}

impl SolverConfig {
    /// Check the values.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &str, value: String, fix: &str| {
            Err(CompensationError::InvalidValue { field: format!("solver.{field}"), value, fix: fix.into() })
        };
        if !(1..=10_000).contains(&self.iterations) {
            return bad("iterations", self.iterations.to_string(), "must lie in 1..=10000 (4 is the default)");
        }
        if !(self.smoothness.is_finite() && (0.0..=10.0).contains(&self.smoothness)) {
            return bad("smoothness", self.smoothness.to_string(), "must lie in [0, 10] (0.002 is the default)");
        }
        if !(self.headroom.is_finite() && (0.0..0.9).contains(&self.headroom)) {
            return bad("headroom", self.headroom.to_string(), "must lie in [0, 0.9) (0.1 is the default)");
        }
        if !(self.wiener_nsr.is_finite() && self.wiener_nsr > 0.0 && self.wiener_nsr <= 10.0) {
            return bad("wiener_nsr", self.wiener_nsr.to_string(), "must lie in (0, 10] (0.01 is the default)");
        }
        if !(self.reach_quantile.is_finite() && (0.0..0.5).contains(&self.reach_quantile)) {
            return bad(
                "reach_quantile",
                self.reach_quantile.to_string(),
                "must lie in [0, 0.5) (0.02 is the default; 0.1 for curved proxies)",
            );
        }
        if !(self.floor_quantile.is_finite() && (0.0..=1.0).contains(&self.floor_quantile)) {
            return bad(
                "floor_quantile",
                self.floor_quantile.to_string(),
                "must lie in [0, 1] (0, the default, turns the lift off; 0.99 lifts past 99 % of the cells)",
            );
        }
        Ok(())
    }
}

/// What one frame's solve did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameStats {
    /// Iterations run.
    pub iterations: usize,
    /// The relative residual `|A x - g c| / |g c|` over the lit cells, at the end.
    pub relative_residual: f64,
    /// The same for the photometric image (the start of a cold solve).
    pub photometric_residual: f64,
    /// Fraction of lit pixels clipped: asked for more than white, or for less than black
    /// where the content asks for light (pushed below black by the correction, or in a cell
    /// whose solve asked for less than black).
    pub clipped_fraction: f64,
    /// Of those, the fraction asked for more than white.
    pub clipped_white: f64,
    /// The stray floor the desired target was lifted by (units of the gain).
    pub floor: f64,
}

/// A projector image as the light each pixel emits, a fraction of white (black level
/// included), row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct LightImage {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `width * height` values in `[black, 1]` (black where a pixel lights nothing).
    pub light: Vec<f32>,
}

impl LightImage {
    /// The pixel values (before gamma: `v` in `[0, 1]`) of a projector with black level `black`
    /// and response `black + (1 - black) v^gamma`.
    pub fn values(&self, black: f32, gamma: f32) -> Vec<f32> {
        self.light.iter().map(|l| (((l - black) / (1.0 - black)).clamp(0.0, 1.0)).powf(1.0 / gamma)).collect()
    }
}

/// The per-frame compensation over one [`Transport`], holding the previous frame's solution
/// for a warm start.
#[derive(Debug, Clone)]
pub struct Compensator<'a> {
    t: &'a Transport,
    config: SolverConfig,
    gain: f32,
    mu: f32,
    step: f32,
    /// Per cell, the weight of its error (1 without `weight_by_control`).
    weight: Vec<f32>,
    warm: Option<Vec<f32>>,
    /// The model's error a camera measured at the last observed frame (per cell, target
    /// light in the transport's units; 0 where the camera does not see the cell).
    correction: Option<Vec<f32>>,
    s: Scratch,
    pixels: PixelTable,
    plan: Option<SamplePlan>,
}

impl<'a> Compensator<'a> {
    /// A compensator over `transport`; the gain is chosen here (see the module docs).
    pub fn new(transport: &'a Transport, config: SolverConfig) -> Result<Compensator<'a>> {
        config.validate()?;
        let t = transport;
        if let Some(v) = &t.visible {
            let seen = t.lit_list.iter().filter(|&&c| v[c as usize] > 0.05).count();
            if seen * 50 < t.lit_list.len() {
                return Err(CompensationError::Unsuitable {
                    what: format!(
                        "the occluder hides the plate from {} of {} lit cells",
                        t.lit_list.len() - seen,
                        t.lit_list.len()
                    ),
                    fix: "nothing can light the target there; show the image without the occluder's compensation (`Transport::set_visibility(None)`)".into(),
                });
            }
        }
        let ones: Vec<f32> = t.lit.iter().map(|l| if *l { 1.0 } else { t.black }).collect();
        let mut y = vec![0f32; ones.len()];
        let mut s = Scratch::default();
        t.apply(&ones, &mut y, &mut s);
        let mut reach: Vec<f32> = y.iter().zip(&t.lit).filter(|(_, l)| **l).map(|(v, _)| *v).collect();
        reach.sort_by(f32::total_cmp);
        let k = ((reach.len().saturating_sub(1)) as f32 * config.reach_quantile).round() as usize;
        let level = reach.get(k).copied().unwrap_or(0.0);
        if !(level.is_finite() && level > 0.0) {
            return Err(CompensationError::Unsuitable {
                what: "the rig reaches no light level on the target (white projects to nothing)".into(),
                fix: "check that the plate sees the proxy and the occluder leaves some of the plate in view".into(),
            });
        }
        let gain = level * (1.0 - config.headroom);
        let mu = config.smoothness * t.norm2;
        let step = 1.0 / (t.norm2 + 8.0 * mu);
        let pixels = PixelTable::new(t);
        let weight = if config.weight_by_control {
            let mut stray = vec![0f32; ones.len()];
            t.add_stray(&ones, &mut stray, &mut s);
            y.iter()
                .zip(&stray)
                .map(|(all, st)| if *all > 0.0 { ((all - st) / all).clamp(0.05, 1.0) } else { 1.0 })
                .collect()
        } else {
            vec![1.0; ones.len()]
        };
        Ok(Compensator { t, config, gain, mu, step, weight, warm: None, correction: None, s, pixels, plan: None })
    }

    /// The global gain: the target level that content white asks for (units of the median
    /// lit cell's converging response to white).
    pub fn gain(&self) -> f32 {
        self.gain
    }

    /// Forget the previous frame (the next one starts cold) and the camera's last observation.
    pub fn reset(&mut self) {
        self.warm = None;
        self.correction = None;
    }

    /// Closed loop: what a calibrated camera saw of the target while the last frame's light
    /// (this compensator's last [`Self::frame`]) was shown, per cell of the transport (the
    /// light at [`Transport::cell_targets`], any units; NaN where the camera does not see the
    /// cell). The camera's scale onto the model is fitted over the cells it sees (least
    /// squares; its exposure need not be known), and the model's error there, `s o - A x`, is
    /// kept: the following frames solve for `A x + e = g c`, so that what the camera sees,
    /// not what the model predicts, approaches the content. The error is assumed to change
    /// slowly with the light (the model's blur, stray and throughput are close, not exact),
    /// so one observation serves several frames; each observation replaces the last.
    /// Returns the fitted scale and the model's relative error over the seen cells.
    pub fn observe(&mut self, seen: &[f32]) -> Result<(f64, f64)> {
        let t = self.t;
        let nc = t.d.len();
        if seen.len() != nc {
            return Err(CompensationError::InvalidValue {
                field: "observed cells".into(),
                value: format!("{} values", seen.len()),
                fix: format!("give one value per cell of the transport ({nc}, NaN where the camera does not see it)"),
            });
        }
        let Some(x) = self.warm.as_ref() else {
            return Err(CompensationError::Unsuitable {
                what: "an observation before any frame was shown".into(),
                fix: "call `frame` first and show its light; then observe what the camera saw".into(),
            });
        };
        let mut y = vec![0f32; nc];
        t.apply(x, &mut y, &mut self.s);
        let (mut yo, mut oo, mut yy, mut n) = (0.0f64, 0.0f64, 0.0f64, 0usize);
        for &c in &t.lit_list {
            let c = c as usize;
            let o = seen[c];
            if o.is_finite() {
                yo += f64::from(y[c]) * f64::from(o);
                oo += f64::from(o) * f64::from(o);
                yy += f64::from(y[c]) * f64::from(y[c]);
                n += 1;
            }
        }
        if n * 2 < t.lit_list.len() || oo <= 0.0 || yo.is_nan() || yo <= 0.0 {
            return Err(CompensationError::Unsuitable {
                what: format!("the camera sees {n} of {} lit cells, or sees them dark", t.lit_list.len()),
                fix: "aim the camera at the target so that it sees at least half of what the projector lights, and check its calibration".into(),
            });
        }
        let scale = yo / oo;
        let mut e = vec![0f32; nc];
        let mut ee = 0.0f64;
        for &c in &t.lit_list {
            let c = c as usize;
            if seen[c].is_finite() {
                e[c] = (scale * f64::from(seen[c])) as f32 - y[c];
                ee += f64::from(e[c]).powi(2);
            }
        }
        self.correction = Some(e);
        Ok((scale, (ee / yy.max(f64::MIN_POSITIVE)).sqrt()))
    }

    /// Content per lit pixel (in the pixel table's order) and per cell (mean of its lit
    /// pixels), with the content checked; the sampling plan is kept for the next frame of
    /// the same size.
    fn sample(&mut self, content: &LinearImage) -> Result<(Vec<f32>, Vec<f32>)> {
        check_content(content)?;
        let size = (content.width, content.height);
        let plan = match self.plan.take() {
            Some(p) if p.size == size => p,
            _ => SamplePlan::new(self.t, &self.pixels, size.0, size.1),
        };
        let sampled = plan.sample(self.t, &self.pixels, content);
        self.plan = Some(plan);
        Ok(sampled)
    }

    /// The photometric image on the cells: `g c / D`, clamped into the projector's range.
    fn photometric(&self, cells: &[f32]) -> Vec<f32> {
        let t = self.t;
        (0..t.d.len())
            .map(|c| if t.lit[c] { (self.gain * cells[c] / t.d[c]).clamp(t.black, 1.0) } else { t.black })
            .collect()
    }

    fn residual(&mut self, x: &[f32], desired: &[f32], y: &mut [f32]) -> f64 {
        self.t.apply(x, y, &mut self.s);
        let (mut num, mut den) = (0.0f64, 0.0f64);
        for c in 0..x.len() {
            if self.t.lit[c] {
                num += f64::from(y[c] - desired[c]).powi(2);
                den += f64::from(desired[c]).powi(2);
            }
        }
        (num / den.max(f64::MIN_POSITIVE)).sqrt()
    }

    /// The stray floor (see [`SolverConfig::floor_quantile`]) for the photometric image `x0`.
    fn floor(&mut self, x0: &[f32], cells: &[f32], y: &mut [f32]) -> f32 {
        if self.config.floor_quantile <= 0.0 {
            return 0.0;
        }
        y.iter_mut().for_each(|v| *v = 0.0);
        self.t.add_stray(x0, y, &mut self.s);
        let mut excess: Vec<f32> =
            (0..x0.len()).filter(|&c| self.t.lit[c]).map(|c| (y[c] - self.gain * cells[c]).max(0.0)).collect();
        if excess.is_empty() {
            return 0.0;
        }
        excess.sort_by(f32::total_cmp);
        let k = ((excess.len() - 1) as f32 * self.config.floor_quantile).round() as usize;
        excess[k.min(excess.len() - 1)]
    }

    /// Compensate one frame of `content`: the projector light, and what the solve did.
    /// Warm-started from the previous frame.
    pub fn frame(&mut self, content: &LinearImage) -> Result<(LightImage, FrameStats)> {
        let (px, cells) = self.sample(content)?;
        self.solve(&px, &cells)
    }

    /// The target the solve asks for `content`, per cell (the content's mean over the cell's
    /// lit pixels times the gain, in the transport's units; 0 where no pixel is lit): what a
    /// closed loop's camera should see, up to its scale.
    pub fn desired(&mut self, content: &LinearImage) -> Result<Vec<f32>> {
        let (_, cells) = self.sample(content)?;
        let t = self.t;
        Ok(cells.iter().zip(&t.lit).map(|(c, l)| if *l { self.gain * c } else { 0.0 }).collect())
    }

    /// Compensate a projector image that a renderer made without knowing the plate's blur and
    /// stray light (the photometric image, e.g. `render::Lookup`'s gather with the plate's
    /// throughput divided out): `light` per projector pixel (row-major, a fraction of white,
    /// black level included) says what each lit pixel's target point should show, `light D`
    /// (`D` its converging response); that target, scaled by this compensator's gain and
    /// clamped into `[0, 1]` of it (what the rig reaches everywhere), is solved for as
    /// [`Self::frame`] solves for content. The result keeps the renderer's brightness where
    /// the rig reaches it. Warm-started; one compensator per colour channel. Only the pixels
    /// that light the target are read (the others stay black): a non-finite light there is
    /// an error, elsewhere it is ignored.
    pub fn frame_light(&mut self, light: &[f32]) -> Result<(LightImage, FrameStats)> {
        let t = self.t;
        if light.len() != t.width * t.height {
            return Err(CompensationError::InvalidValue {
                field: "projector light".into(),
                value: format!("{} values", light.len()),
                fix: format!("give one value per projector pixel ({} x {})", t.width, t.height),
            });
        }
        let (px, cells) =
            crate::pixels::content_of_light(t, &self.pixels, self.gain, light).ok_or_else(non_finite_light)?;
        self.solve(&px, &cells)
    }

    /// The bounded solve for the content `px` at the lit pixels and `cells` per cell, and its
    /// full-resolution image.
    fn solve(&mut self, px: &[f32], cells: &[f32]) -> Result<(LightImage, FrameStats)> {
        let solved = self.solve_cells(cells);
        let (image, clipped) = self.full_resolution(px, &solved.delta, Some(&solved.bound));
        Ok((image, solved.stats(clipped)))
    }

    /// The bounded solve on the cells for `cells` (the content per cell).
    fn solve_cells(&mut self, cells: &[f32]) -> Solved {
        let t = self.t;
        let nc = t.d.len();
        let x0 = self.photometric(cells);
        let mut y = vec![0f32; nc];
        let floor = self.floor(&x0, cells, &mut y);
        let mut desired: Vec<f32> = cells.iter().map(|c| self.gain * c + floor).collect();
        if let Some(e) = self.correction.as_ref().filter(|e| e.len() == nc) {
            desired.iter_mut().zip(e).for_each(|(d, e)| *d -= e);
        }
        let photometric_residual = self.residual(&x0, &desired, &mut y);
        let mut x = self.warm.take().filter(|w| w.len() == nc).unwrap_or_else(|| x0.clone());
        let mut prev = x.clone();
        let mut z = x.clone();
        let mut g = vec![0f32; nc];
        let mut tk = 1.0f32;
        // Per cell, whether the last step asked it for less than black (-1) or more than
        // white (+1): the cells the projector cannot show as solved.
        let mut bound = vec![0i8; nc];
        for _ in 0..self.config.iterations {
            // Gradient at z: A^T (A z - d) + mu (-laplacian z), lit cells only.
            t.apply(&z, &mut y, &mut self.s);
            for &c in &t.lit_list {
                let c = c as usize;
                y[c] = (y[c] - desired[c]) * self.weight[c];
            }
            t.adjoint(&y, &mut g, &mut self.s);
            if self.mu > 0.0 {
                add_smoothness(t, &z, self.mu, &mut g);
            }
            std::mem::swap(&mut prev, &mut x);
            let mut uphill = 0.0f32;
            for &c in &t.lit_list {
                let c = c as usize;
                let wanted = z[c] - self.step * g[c];
                bound[c] = if wanted < t.black - BOUND_TOLERANCE {
                    -1
                } else if wanted > 1.0 + BOUND_TOLERANCE {
                    1
                } else {
                    0
                };
                x[c] = wanted.clamp(t.black, 1.0);
                // The step and the momentum disagree: restart.
                uphill += (z[c] - x[c]) * (x[c] - prev[c]);
            }
            let t_next = if uphill > 0.0 { 1.0 } else { (1.0 + (1.0 + 4.0 * tk * tk).sqrt()) / 2.0 };
            let beta = if uphill > 0.0 { 0.0 } else { (tk - 1.0) / t_next };
            tk = t_next;
            for &c in &t.lit_list {
                let c = c as usize;
                z[c] = (x[c] + beta * (x[c] - prev[c])).clamp(t.black, 1.0);
            }
        }
        let relative_residual = self.residual(&x, &desired, &mut y);
        let delta: Vec<f32> = (0..nc).map(|c| t.d[c] * (x[c] - x0[c])).collect();
        self.warm = Some(x);
        Solved {
            delta,
            bound,
            iterations: self.config.iterations,
            relative_residual,
            photometric_residual,
            floor: f64::from(floor / self.gain),
        }
    }

    /// The plain photometric image at full resolution (`g c / D` per pixel): the rendering
    /// crate's gain, in this transport's units; what the target shows uncompensated.
    pub fn photometric_image(&mut self, content: &LinearImage) -> Result<LightImage> {
        let (px, _) = self.sample(content)?;
        Ok(self.full_resolution(&px, &vec![0.0; self.t.d.len()], None).0)
    }

    /// Per pixel: `g c / D` plus the cells' `delta` (a change of the target's light,
    /// `D_cell (x - x0)`) interpolated bilinearly and divided by the pixel's own `D`, clamped; and the
    /// fraction of lit pixels clipped: asked for more than white, or pushed below black by the
    /// correction (content black asks for no light, which black already is: not clipped).
    fn full_resolution(&self, px: &[f32], delta: &[f32], bound: Option<&[i8]>) -> (LightImage, [f64; 2]) {
        let t = self.t;
        let (light, counts) = full_resolution(t, &self.pixels, self.gain, px, delta, bound);
        (LightImage { width: t.width, height: t.height, light }, clipped_shares(counts))
    }
}

/// The clipped fraction of the lit pixels and the share of it at white, from the counts of lit,
/// clipped and clipped-at-white pixels.
fn clipped_shares([lit, clipped, white]: [usize; 3]) -> [f64; 2] {
    [clipped as f64 / lit.max(1) as f64, white as f64 / clipped.max(1) as f64]
}

/// What the solve on the cells gives the full-resolution step, and its statistics.
struct Solved {
    /// Per cell, the correction as light on the target, `D (x - x0)`.
    delta: Vec<f32>,
    /// Per cell, whether the last step asked for less than black (-1) or more than white (+1).
    bound: Vec<i8>,
    iterations: usize,
    relative_residual: f64,
    photometric_residual: f64,
    floor: f64,
}

impl Solved {
    fn stats(&self, [clipped_fraction, clipped_white]: [f64; 2]) -> FrameStats {
        FrameStats {
            iterations: self.iterations,
            relative_residual: self.relative_residual,
            photometric_residual: self.photometric_residual,
            clipped_fraction,
            clipped_white,
            floor: self.floor,
        }
    }
}

/// The error for a projector image with a non-finite light where a pixel lights the target.
fn non_finite_light() -> CompensationError {
    CompensationError::InvalidValue {
        field: "projector light".into(),
        value: "a non-finite pixel".into(),
        fix: "give the light of each pixel as a finite fraction of white".into(),
    }
}

/// How far past a bound a cell's last step must ask for it to count as clipped (a fraction
/// of white).
const BOUND_TOLERANCE: f32 = 1e-3;

/// Refuse content with a non-finite pixel.
fn check_content(content: &LinearImage) -> Result<()> {
    if content.pixels.iter().any(|v| !v.is_finite()) {
        return Err(CompensationError::InvalidValue {
            field: "content".into(),
            value: "a non-finite pixel".into(),
            fix: "give a content image of finite linear luminances in [0, 1]".into(),
        });
    }
    Ok(())
}

/// `g += mu (-laplacian x)` over the lit cells (neighbours that are lit).
fn add_smoothness(t: &Transport, x: &[f32], mu: f32, g: &mut [f32]) {
    let (cw, ch) = (t.cw, t.ch);
    for &c in &t.lit_list {
        let c = c as usize;
        let (cx, cy) = (c % cw, c / cw);
        {
            let mut acc = 0.0;
            for (dx, dy) in [(1i64, 0i64), (-1, 0), (0, 1), (0, -1)] {
                let (nx, ny) = (cx as i64 + dx, cy as i64 + dy);
                if nx < 0 || ny < 0 || nx >= cw as i64 || ny >= ch as i64 {
                    continue;
                }
                let n = ny as usize * cw + nx as usize;
                if t.lit[n] {
                    acc += x[c] - x[n];
                }
            }
            g[c] += mu * acc;
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;
    use crate::TransportConfig;

    fn transport() -> Transport {
        crate::testing::board_transport(&TransportConfig::default())
    }

    /// Relative error of what `truth` shows for the cells' solution against the desired target,
    /// after the least-squares scale onto it (the camera's exposure is not known, so the loop
    /// corrects the pattern, not the level).
    fn truth_error(truth: &Transport, x: &[f32], desired: &[f32]) -> f64 {
        let mut y = vec![0f32; x.len()];
        truth.apply(x, &mut y, &mut Scratch::default());
        let lit = || (0..x.len()).filter(|&c| truth.lit[c]);
        let yd: f64 = lit().map(|c| f64::from(y[c]) * f64::from(desired[c])).sum();
        let yy: f64 = lit().map(|c| f64::from(y[c]).powi(2)).sum();
        let s = yd / yy;
        let num: f64 = lit().map(|c| (s * f64::from(y[c]) - f64::from(desired[c])).powi(2)).sum();
        let den: f64 = lit().map(|c| f64::from(desired[c]).powi(2)).sum();
        (num / den).sqrt()
    }

    #[test]
    fn the_closed_loop_corrects_a_model_that_is_wrong_and_refuses_what_it_cannot_use() {
        let model = transport();
        // The rig as built differs from its model: the left half of the proxy throws back 25 %
        // more light than modelled (the solve can reach that; less would put the gain out of
        // reach, which no loop mends), and the stray light is half as strong again.
        let d: Vec<f32> = (0..model.d.len()).map(|c| if c % model.cw < model.cw / 2 { 1.25 } else { 1.0 }).collect();
        let truth = Transport {
            d: model.d.iter().zip(&d).map(|(a, b)| a * b).collect(),
            stray: model.stray.iter().map(|s| 1.5 * s).collect(),
            ..model.clone()
        };
        // A ramp that tops at 0.8 of the gain: at 0.9, 3 % of the cells asked the truth for more
        // than white (the half not brightened, with its stronger stray light), and a loop cannot
        // mend what the projector cannot show.
        let ramp = LinearImage::new(8, 8, (0..64).map(|i| 0.3 + 0.5 * (i % 8) as f32 / 7.0).collect()).unwrap();
        let mut comp = Compensator::new(&model, SolverConfig { iterations: 8, ..SolverConfig::default() }).unwrap();
        let nc = model.d.len();
        assert!(comp.observe(&vec![1.0; nc]).is_err(), "no frame shown yet");
        for _ in 0..6 {
            comp.frame(&ramp).unwrap();
        }
        let (_, cells) = comp.sample(&ramp).unwrap();
        let desired: Vec<f32> = cells.iter().map(|c| comp.gain() * c).collect();
        let open = truth_error(&truth, comp.warm.as_ref().unwrap(), &desired);
        let mut errors = Vec::new();
        for _ in 0..3 {
            // The camera: the truth's light, at an exposure the compensator does not know.
            let mut seen = vec![0f32; nc];
            truth.apply(comp.warm.as_ref().unwrap(), &mut seen, &mut Scratch::default());
            seen.iter_mut().for_each(|v| *v *= 3.0);
            let (scale, _) = comp.observe(&seen).unwrap();
            assert!(scale > 0.2 && scale < 0.5, "the camera's scale is fitted: {scale}");
            for _ in 0..6 {
                comp.frame(&ramp).unwrap();
            }
            errors.push(truth_error(&truth, comp.warm.as_ref().unwrap(), &desired));
        }
        println!("open loop {open:.4}, closed loop {errors:?}");
        assert!(open > 0.05, "the model's error shows: {open}");
        assert!(errors[2] < 0.3 * open, "open {open}, closed {errors:?}");
        // A camera that sees too little, or the wrong number of cells, is refused.
        assert!(comp.observe(&vec![f32::NAN; nc]).is_err());
        assert!(comp.observe(&vec![1.0; nc + 1]).is_err());
        let out = comp.frame(&ramp).unwrap().0;
        assert!(out.light.iter().all(|l| l.is_finite()));
    }

    #[test]
    fn a_rendered_projector_image_is_compensated_as_its_content_is() {
        let t = transport();
        // Content whose photometric image stays inside the projector's range (here, with the
        // plate's stray light in the reach, white content would ask some pixels for more than
        // white), so that the rendered image holds the content exactly.
        let ramp = LinearImage::new(8, 8, (0..64).map(|i| 0.1 + 0.25 * (i / 8) as f32 / 7.0).collect()).unwrap();
        let mut a = Compensator::new(&t, SolverConfig::default()).unwrap();
        let mut b = a.clone();
        let rendered = a.photometric_image(&ramp).unwrap();
        let (mut from_content, mut from_light) = (None, None);
        for _ in 0..4 {
            from_content = Some(a.frame(&ramp).unwrap().0);
            from_light = Some(b.frame_light(&rendered.light).unwrap().0);
        }
        let (x, y) = (from_content.unwrap(), from_light.unwrap());
        let worst = x.light.iter().zip(&y.light).map(|(p, q)| (p - q).abs()).fold(0f32, f32::max);
        let off = x.light.iter().zip(&y.light).filter(|(p, q)| (*p - *q).abs() > 1e-3).count();
        let clamped = rendered.light.iter().filter(|l| **l >= 1.0).count();
        let lit = rendered.light.iter().filter(|l| **l > t.black).count();
        println!("worst {worst}, {off} pixels off of {lit} lit; {clamped} rendered at white");
        assert_eq!(clamped, 0, "the test's content fits the projector's range");
        assert!(worst < 1e-4, "the same projector light from the content and from its rendered image: {worst}");
        assert!(b.frame_light(&rendered.light[1..]).is_err());
        // A non-finite light where a pixel lights the target is refused; where it lights
        // nothing it is not read, and the image stays finite.
        let lit_pixel = t.pixel_d.iter().position(|d| *d > 0.0).unwrap();
        let dark_pixel = t.pixel_d.iter().position(|d| *d <= 0.0).unwrap();
        let mut nan = rendered.light.clone();
        nan[lit_pixel] = f32::NAN;
        assert!(b.frame_light(&nan).is_err());
        nan[lit_pixel] = f32::INFINITY;
        assert!(b.frame_light(&nan).is_err());
        let mut nan = rendered.light.clone();
        nan[dark_pixel] = f32::NAN;
        let (image, _) = b.frame_light(&nan).unwrap();
        assert!(image.light.iter().all(|l| l.is_finite()));
        assert_eq!(image.light[dark_pixel], t.black);
    }
}
