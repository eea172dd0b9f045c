//! The plate's blur on the cell grid: [`Kernel`], and the PSF in millimetres mapped to cells.

use glam::DVec2;
use optics::Psf;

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
    pub(crate) fn identity() -> Kernel {
        Kernel { radius: 0, weights: vec![1.0] }
    }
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
