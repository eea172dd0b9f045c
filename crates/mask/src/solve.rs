//! Eq. 5 and 6: the ratio, the threshold mask, the weighted energy and the search for lambda*.
//!
//! **Normalisation.** `rho(i) = Phi_s(i) / Phi_c(i)` is normalised by its largest finite value
//! (`rho / max rho`, [`Normalisation::Max`], as in `../shared/paper/NOTES.md`), so lambda = 1
//! covers no hole and `E(1) = 1` exactly. A hole with stray light but no converging light gets
//! 1 (covered for every lambda < 1: it blocks nothing useful); a hole with no light at all gets
//! 0 (never covered: covering it changes nothing). [`Normalisation::Rank`] instead uses the
//! fraction of lit holes with a smaller ratio, which spreads lambda evenly over the holes.
//!
//! Covering hole i costs `w_c Phi_c(i)` and saves `w_s Phi_s(i)` in `E`, so the exact optimum
//! covers the holes with `rho > sum Phi_s / sum Phi_c`; the linear search finds the best lambda
//! on its grid, which the tests hold against that analytic optimum.
//!
//! **Results.** [`solve`] gives a [`MaskSolution`]: the mask thresholded at one `lambda` (the one
//! asked for, else `lambda*`) with its figures, and apart from it the [`LambdaSearch`] (the curve
//! `E(lambda)`, `lambda*`, the exact optimum), which does not depend on the lambda asked for.
//! [`solve_at`] thresholds a given ratio without searching and gives a [`Thresholded`].

use optics::HoleFlux;
use serde::{Deserialize, Serialize};

use crate::{MaskError, Result};

/// How `rho` is mapped to `[0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Normalisation {
    /// `rho / max(rho)` over the holes with converging light (the default).
    #[default]
    Max,
    /// The rank of `rho` among the lit holes, as a fraction.
    Rank,
}

/// A binary mask: one bit per hole id, set where the hole is covered.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Mask {
    bits: Vec<u64>,
    len: usize,
}

impl Mask {
    /// A mask of `len` open holes.
    pub fn open(len: usize) -> Self {
        Self { bits: vec![0; len.div_ceil(64)], len }
    }
    /// Number of holes.
    pub fn len(&self) -> usize {
        self.len
    }
    /// Whether there are no holes.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// Whether hole `i` is covered.
    #[inline]
    pub fn covered(&self, i: usize) -> bool {
        self.bits[i / 64] >> (i % 64) & 1 == 1
    }
    /// Cover or open hole `i`.
    pub fn set(&mut self, i: usize, covered: bool) {
        if covered {
            self.bits[i / 64] |= 1 << (i % 64);
        } else {
            self.bits[i / 64] &= !(1 << (i % 64));
        }
    }
    /// Number of covered holes.
    pub fn count(&self) -> usize {
        self.bits.iter().map(|b| b.count_ones() as usize).sum()
    }
    /// Holes where the two masks differ.
    pub fn differences(&self, other: &Mask) -> usize {
        self.bits.iter().zip(&other.bits).map(|(a, b)| (a ^ b).count_ones() as usize).sum()
    }
}

/// The normalised ratio `rho~(i)` of every hole.
pub fn normalised_ratio(flux: &HoleFlux, normalisation: Normalisation) -> Vec<f32> {
    let rho: Vec<f64> = flux
        .stray
        .iter()
        .zip(&flux.converging)
        .map(|(&s, &c)| match (s > 0.0, c > 0.0) {
            (_, true) => s as f64 / c as f64,
            (true, false) => f64::INFINITY,
            (false, false) => f64::NAN, // no light at all
        })
        .collect();
    match normalisation {
        Normalisation::Max => {
            let max = rho.iter().copied().filter(|r| r.is_finite()).fold(0.0, f64::max);
            rho.iter()
                .map(|&r| {
                    if r.is_nan() {
                        0.0
                    } else if r.is_infinite() || max == 0.0 {
                        1.0
                    } else {
                        (r / max) as f32
                    }
                })
                .collect()
        }
        Normalisation::Rank => {
            let mut lit: Vec<(f64, usize)> =
                rho.iter().copied().enumerate().filter(|(_, r)| !r.is_nan()).map(|(i, r)| (r, i)).collect();
            lit.sort_by(|a, b| a.0.total_cmp(&b.0));
            let mut out = vec![0f32; rho.len()];
            let n = lit.len().max(2) - 1;
            for (rank, (_, i)) in lit.iter().enumerate() {
                out[*i] = rank as f32 / n as f32;
            }
            out
        }
    }
}

/// The mask of Eq. 5: hole `i` covered iff `rho~(i) > lambda`.
pub fn threshold(ratio: &[f32], lambda: f64) -> Mask {
    let mut m = Mask::open(ratio.len());
    for (i, &r) in ratio.iter().enumerate() {
        if r as f64 > lambda {
            m.set(i, true);
        }
    }
    m
}

/// `E` of Eq. 6 for a given mask: unblocked stray light plus blocked converging light, each
/// weighted by the inverse of its total.
pub fn energy_of(flux: &HoleFlux, mask: &Mask) -> f64 {
    let (mut s_open, mut c_cov) = (0.0, 0.0);
    for i in 0..mask.len() {
        if mask.covered(i) {
            c_cov += flux.converging[i] as f64;
        } else {
            s_open += flux.stray[i] as f64;
        }
    }
    s_open / flux.stray_sum() + c_cov / flux.converging_sum()
}

/// A mask thresholded at one lambda (Eq. 5) with its figures: what [`solve_at`] returns.
#[derive(Debug, Clone, PartialEq)]
pub struct Thresholded {
    /// The threshold the mask was made with: hole `i` is covered iff `rho~(i) > lambda`.
    pub lambda: f64,
    /// `E(lambda)` of this mask (Eq. 6).
    pub energy: f64,
    /// The mask.
    pub mask: Mask,
    /// Fraction of holes covered.
    pub covered_fraction: f64,
    /// Sum of `Phi_s` without mask.
    pub stray_before: f64,
    /// Sum of `Phi_s` through the open holes.
    pub stray_after: f64,
    /// Sum of `Phi_c` without mask.
    pub converging_before: f64,
    /// Sum of `Phi_c` through the open holes.
    pub converging_after: f64,
}

/// The linear search of lambda: `E` over the grid, its minimiser `lambda*`, and the exact
/// optimum to compare with. It does not depend on the lambda a mask is then thresholded at.
#[derive(Debug, Clone, PartialEq)]
pub struct LambdaSearch {
    /// `(lambda, E(lambda))` over the whole grid `0, step', 2 step', ..., 1`.
    pub curve: Vec<(f64, f64)>,
    /// `lambda*`: the grid's minimiser of `E` (the first, where several tie).
    pub lambda_star: f64,
    /// `E` of the exact optimum (cover iff `rho > sum Phi_s / sum Phi_c`), for comparison.
    pub exact_optimum_energy: f64,
}

impl LambdaSearch {
    /// `E(lambda*)`, read off the curve (`None` only for an empty curve).
    pub fn energy_at_lambda_star(&self) -> Option<f64> {
        self.curve.iter().find(|c| c.0 == self.lambda_star).map(|c| c.1)
    }
}

/// What [`solve`] returns: the search of lambda and the mask thresholded at one lambda, the one
/// asked for or else `lambda*`. `lambda` and the figures beside it describe that mask (as in
/// [`Thresholded`]); `search.lambda_star` is the search's optimum, the same value only when no
/// lambda was asked for.
#[derive(Debug, Clone, PartialEq)]
pub struct MaskSolution {
    /// The threshold the mask was made with: the lambda given to [`solve`], else
    /// `search.lambda_star`.
    pub lambda: f64,
    /// `E(lambda)` of this mask (Eq. 6).
    pub energy: f64,
    /// The mask.
    pub mask: Mask,
    /// Fraction of holes covered.
    pub covered_fraction: f64,
    /// Sum of `Phi_s` without mask.
    pub stray_before: f64,
    /// Sum of `Phi_s` through the open holes.
    pub stray_after: f64,
    /// Sum of `Phi_c` without mask.
    pub converging_before: f64,
    /// Sum of `Phi_c` through the open holes.
    pub converging_after: f64,
    /// The normalised ratio per hole, which the mask thresholds.
    pub ratio: Vec<f32>,
    /// The search of lambda on the ratio.
    pub search: LambdaSearch,
}

fn check_flux(flux: &HoleFlux) -> Result<(f64, f64)> {
    let (s, c) = (flux.stray_sum(), flux.converging_sum());
    if !(s > 0.0 && c > 0.0 && s.is_finite() && c.is_finite()) {
        return Err(MaskError::NoLight { stray: s, converging: c });
    }
    Ok((s, c))
}

/// The curve `E(lambda)` on the grid `0, step', 2 step', ..., 1` (`step' = 1 / ceil(1 / step)`,
/// so the grid ends on 1 and its step is at most `step`).
fn curve(flux: &HoleFlux, ratio: &[f32], step: f64, totals: (f64, f64)) -> Vec<(f64, f64)> {
    // Sort holes by ratio once; E(lambda) then comes from prefix sums.
    let mut order: Vec<usize> = (0..ratio.len()).collect();
    order.sort_by(|&a, &b| ratio[a].total_cmp(&ratio[b]));
    let sorted: Vec<f32> = order.iter().map(|&i| ratio[i]).collect();
    let mut cum_s = Vec::with_capacity(order.len() + 1);
    let mut cum_c = Vec::with_capacity(order.len() + 1);
    let (mut s, mut c) = (0.0, 0.0);
    cum_s.push(0.0);
    cum_c.push(0.0);
    for &i in &order {
        s += flux.stray[i] as f64;
        c += flux.converging[i] as f64;
        cum_s.push(s);
        cum_c.push(c);
    }
    let n = (1.0 / step).ceil() as usize;
    (0..=n)
        .map(|k| {
            let lambda = k as f64 / n as f64;
            // Holes with ratio <= lambda stay open: they are the first `open` in the order.
            let open = sorted.partition_point(|&r| r as f64 <= lambda);
            let stray_open = cum_s[open];
            let conv_covered = c - cum_c[open];
            (lambda, stray_open / totals.0 + conv_covered / totals.1)
        })
        .collect()
}

/// Solve: normalise, search lambda on a grid of step at most `step`, and threshold at `lambda`
/// when given, else at `lambda*`.
pub fn solve(flux: &HoleFlux, normalisation: Normalisation, step: f64, lambda: Option<f64>) -> Result<MaskSolution> {
    if !(step > 0.0 && step <= 0.01) {
        return Err(MaskError::Step { value: step });
    }
    if let Some(l) = lambda {
        check_lambda(l)?;
    }
    let totals = check_flux(flux)?;
    let ratio = normalised_ratio(flux, normalisation);
    let search = search(flux, &ratio, step, totals);
    let Thresholded {
        lambda,
        energy,
        mask,
        covered_fraction,
        stray_before,
        stray_after,
        converging_before,
        converging_after,
    } = thresholded(flux, &ratio, lambda.unwrap_or(search.lambda_star), totals);
    Ok(MaskSolution {
        lambda,
        energy,
        mask,
        covered_fraction,
        stray_before,
        stray_after,
        converging_before,
        converging_after,
        ratio,
        search,
    })
}

/// Threshold a given normalised ratio at `lambda` (no search).
pub fn solve_at(flux: &HoleFlux, ratio: &[f32], lambda: f64) -> Result<Thresholded> {
    check_lambda(lambda)?;
    let totals = check_flux(flux)?;
    Ok(thresholded(flux, ratio, lambda, totals))
}

fn check_lambda(lambda: f64) -> Result<()> {
    if !(0.0..=1.0).contains(&lambda) {
        return Err(MaskError::Lambda { value: lambda });
    }
    Ok(())
}

/// The search: the curve, its minimiser and the exact optimum's `E`.
fn search(flux: &HoleFlux, ratio: &[f32], step: f64, totals: (f64, f64)) -> LambdaSearch {
    let curve = curve(flux, ratio, step, totals);
    let (lambda_star, _) =
        curve.iter().copied().fold((f64::NAN, f64::INFINITY), |best, (l, e)| if e < best.1 { (l, e) } else { best });
    let exact_optimum_energy = {
        let cut = totals.0 / totals.1;
        let mut m = Mask::open(ratio.len());
        for i in 0..ratio.len() {
            let (s, c) = (flux.stray[i] as f64, flux.converging[i] as f64);
            if s > cut * c {
                m.set(i, true);
            }
        }
        energy_of(flux, &m)
    };
    LambdaSearch { curve, lambda_star, exact_optimum_energy }
}

/// The mask at `lambda` and its figures; `totals` are the flux sums without mask.
fn thresholded(flux: &HoleFlux, ratio: &[f32], lambda: f64, totals: (f64, f64)) -> Thresholded {
    let (stray_before, converging_before) = totals;
    let mask = threshold(ratio, lambda);
    let (mut stray_after, mut converging_after) = (0.0, 0.0);
    for i in 0..mask.len() {
        if !mask.covered(i) {
            stray_after += flux.stray[i] as f64;
            converging_after += flux.converging[i] as f64;
        }
    }
    let energy = stray_after / stray_before + (converging_before - converging_after) / converging_before;
    Thresholded {
        lambda,
        energy,
        covered_fraction: mask.count() as f64 / mask.len().max(1) as f64,
        mask,
        stray_before,
        stray_after,
        converging_before,
        converging_after,
    }
}
