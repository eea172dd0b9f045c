//! The full-resolution side of a frame, the part that scales with the projector's pixels rather
//! than with the cells: sampling the content at every lit pixel, each cell's mean of it, and
//! the image that adds the cells' correction back at every pixel.
//!
//! What makes it fast (`cargo bench -p shadowless-benches --bench compensation`, numbers in
//! `docs/compensation.md`): only the lit pixels are visited, listed once per transport
//! ([`PixelTable`]); the content's bilinear taps are planned once per content size
//! ([`SamplePlan`]: one texel index and two weights a pixel, where
//! [`optics::LinearImage::sample`] clamps and floors in `f64` at every call); and the cells'
//! means are summed in parallel over rows of cells. The arithmetic of each value is that of the
//! straightforward version, term for term, so the results are the same to the bit.

use optics::LinearImage;
use rayon::prelude::*;

use crate::transport::Transport;

/// The lit pixels of a transport (those whose light reaches a target point the plate sees),
/// built once.
#[derive(Debug, Clone)]
pub(crate) struct PixelTable {
    /// Lit pixel indices, row-major.
    pub(crate) index: Vec<u32>,
    /// Per pixel row: where its lit pixels start in `index` (`height + 1` entries), so that
    /// a pass over a row knows each pixel's column without a division.
    pub(crate) row_start: Vec<usize>,
    /// Per pixel column: the cells left and right of it (bilinear between cell centres) and
    /// the right one's weight.
    pub(crate) column: Vec<(u32, u32, f32)>,
    /// Per pixel column: the cell column it lies in.
    pub(crate) column_cell: Vec<u32>,
}

impl PixelTable {
    pub(crate) fn new(t: &Transport) -> PixelTable {
        let mut index = Vec::new();
        let mut row_start = Vec::with_capacity(t.height + 1);
        for y in 0..t.height {
            row_start.push(index.len());
            for x in 0..t.width {
                let p = y * t.width + x;
                if t.pixel_d[p] > 0.0 {
                    index.push(p as u32);
                }
            }
        }
        row_start.push(index.len());
        let cell = t.cell as f32;
        let column = (0..t.width)
            .map(|x| {
                let fx = ((x as f32 + 0.5) / cell - 0.5).clamp(0.0, (t.cw - 1) as f32);
                let x0 = fx.floor() as usize;
                let x1 = (x0 + 1).min(t.cw - 1);
                (x0 as u32, x1 as u32, fx - x0 as f32)
            })
            .collect();
        let column_cell = (0..t.width).map(|x| (x / t.cell) as u32).collect();
        PixelTable { index, row_start, column, column_cell }
    }

    /// The pixel rows of the cell row `cy`, each with the range of its lit pixels in `index`.
    fn pixel_rows(&self, t: &Transport, cy: usize) -> impl Iterator<Item = (usize, std::ops::Range<usize>)> + '_ {
        let rows = cy * t.cell..((cy + 1) * t.cell).min(t.height);
        rows.map(move |y| (y, self.row_start[y]..self.row_start[y + 1]))
    }
}

/// The bilinear taps of one content size at every lit pixel ([`LinearImage::sample`]'s, planned).
#[derive(Debug, Clone)]
pub(crate) struct SamplePlan {
    /// The content size it is for.
    pub(crate) size: (usize, usize),
    /// Per lit pixel (in [`PixelTable::index`] order): the top-left texel.
    texel: Vec<u32>,
    /// Per lit pixel: the weights of the right and the lower texels.
    weight: Vec<[f32; 2]>,
    /// The step to the right texel (0 for a one-pixel-wide content) and to the lower one.
    step: (usize, usize),
}

impl SamplePlan {
    pub(crate) fn new(t: &Transport, table: &PixelTable, width: usize, height: usize) -> SamplePlan {
        // As `LinearImage::sample`: the texel position clamped into the image; a tap on its last
        // column (row), whose right (lower) neighbour is itself, is taken as the one before it
        // with full weight on the last, which is the same value and keeps every read inside.
        let axis = |s: f64, n: usize| -> (usize, f32) {
            let f = (s * n as f64 - 0.5).clamp(0.0, (n - 1) as f64);
            let i = f.floor() as usize;
            let w = (f - i as f64) as f32;
            if n > 1 && i == n - 1 { (n - 2, 1.0) } else { (i, w) }
        };
        let (texel, weight): (Vec<u32>, Vec<[f32; 2]>) = table
            .index
            .par_iter()
            .map(|&p| {
                let uv = t.pixel_uv[p as usize];
                let (x0, fx) = axis(f64::from(uv[0]).clamp(0.0, 1.0), width);
                let (y0, fy) = axis(1.0 - f64::from(uv[1]).clamp(0.0, 1.0), height);
                ((y0 * width + x0) as u32, [fx, fy])
            })
            .unzip();
        let step = (usize::from(width > 1), if height > 1 { width } else { 0 });
        SamplePlan { size: (width, height), texel, weight, step }
    }

    /// The content at every lit pixel (clamped into `[0, 1]`), and each cell's mean over its
    /// lit pixels.
    pub(crate) fn sample(&self, t: &Transport, table: &PixelTable, content: &LinearImage) -> (Vec<f32>, Vec<f32>) {
        let px: Vec<f32> = self
            .texel
            .par_iter()
            .zip(&self.weight)
            .map(|(&k, &[fx, fy])| {
                let k = k as usize;
                let p = &content.pixels;
                let (dx, dy) = self.step;
                let top = p[k] * (1.0 - fx) + p[k + dx] * fx;
                let bottom = p[k + dy] * (1.0 - fx) + p[k + dy + dx] * fx;
                (top * (1.0 - fy) + bottom * fy).clamp(0.0, 1.0)
            })
            .collect();
        let cells = cell_means(t, table, &px);
        (px, cells)
    }
}

/// The content a photometric projector image asks for: per lit pixel `light D / gain` (the
/// target's light over the gain), clamped into `[0, 1]`, and each cell's mean over its lit
/// pixels; `None` if a lit pixel's light is not finite (the pixels that light nothing are not
/// read).
pub(crate) fn content_of_light(
    t: &Transport,
    table: &PixelTable,
    gain: f32,
    light: &[f32],
) -> Option<(Vec<f32>, Vec<f32>)> {
    let px: Vec<f32> = table
        .index
        .par_iter()
        .map(|&p| {
            let p = p as usize;
            let l = light[p];
            // NaN marks a non-finite input (clamp keeps NaN; infinity would clamp to white).
            if l.is_finite() { (l * t.pixel_d[p] / gain).clamp(0.0, 1.0) } else { f32::NAN }
        })
        .collect();
    if px.par_iter().any(|v| v.is_nan()) {
        return None;
    }
    let cells = cell_means(t, table, &px);
    Some((px, cells))
}

/// Rec. 709 luminance weights on linear light (red, green, blue).
pub(crate) const LUMA: [f32; 3] = [0.2126, 0.7152, 0.0722];

/// [`content_of_light`] for a colour image by its luminance (Rec. 709 on linear light), with
/// each lit pixel's luminance; `colour(p)` is pixel `p`'s light of red, green and blue. `None`
/// if a colour of a lit pixel is not finite.
pub(crate) fn content_of_rgb(
    t: &Transport,
    table: &PixelTable,
    gain: f32,
    colour: impl Fn(usize) -> [f32; 3] + Sync,
) -> Option<(Vec<f32>, Vec<f32>, Vec<f32>)> {
    let (luminance, px): (Vec<f32>, Vec<f32>) = table
        .index
        .par_iter()
        .map(|&p| {
            let p = p as usize;
            let c = colour(p);
            if c.iter().all(|v| v.is_finite()) {
                let l = LUMA[0] * c[0] + LUMA[1] * c[1] + LUMA[2] * c[2];
                (l, (l * t.pixel_d[p] / gain).clamp(0.0, 1.0))
            } else {
                (f32::NAN, f32::NAN)
            }
        })
        .unzip();
    if px.par_iter().any(|v| v.is_nan()) {
        return None;
    }
    let cells = cell_means(t, table, &px);
    Some((luminance, px, cells))
}

/// Each cell's mean of `px` over its lit pixels.
fn cell_means(t: &Transport, table: &PixelTable, px: &[f32]) -> Vec<f32> {
    let mut cells = vec![0f32; t.d.len()];
    cells.par_chunks_mut(t.cw).enumerate().for_each(|(cy, row)| {
        let mut n = vec![0u32; t.cw];
        for (y, lit) in table.pixel_rows(t, cy) {
            let start = y * t.width;
            for i in lit {
                let cx = table.column_cell[table.index[i] as usize - start] as usize;
                row[cx] += px[i];
                n[cx] += 1;
            }
        }
        row.iter_mut().zip(&n).for_each(|(c, k)| *c /= (*k).max(1) as f32);
    });
    cells
}

/// The corrected light of the lit pixels of cell row `cy`: per lit pixel `gain c / D` plus the
/// cells' `delta` interpolated bilinearly and divided by the pixel's `D`, clamped into
/// `[black, 1]`, handed to `emit(i, p, light)` (`i` in the table's order, `p` the pixel); and the
/// row's counts of lit, clipped and clipped-at-white pixels. With `bound` (per cell: -1 where
/// the solve asked for less than black, +1 for more than white), a pixel of such a cell counts
/// as clipped too (at black only where its content asks for light).
struct Correction<'a> {
    t: &'a Transport,
    table: &'a PixelTable,
    gain: f32,
    px: &'a [f32],
    delta: &'a [f32],
    bound: Option<&'a [i8]>,
}

impl Correction<'_> {
    fn row(&self, cy: usize, mut emit: impl FnMut(usize, usize, f32)) -> [usize; 3] {
        let (t, table) = (self.t, self.table);
        let cell = t.cell as f32;
        let eps = 2e-3;
        let mut k = [0usize; 3];
        for (y, lit) in table.pixel_rows(t, cy) {
            let fy = ((y as f32 + 0.5) / cell - 0.5).clamp(0.0, (t.ch - 1) as f32);
            let y0 = fy.floor() as usize;
            let y1 = (y0 + 1).min(t.ch - 1);
            let ay = fy - y0 as f32;
            let (row0, row1) = (&self.delta[y0 * t.cw..(y0 + 1) * t.cw], &self.delta[y1 * t.cw..(y1 + 1) * t.cw]);
            let bound = self.bound.map(|b| &b[cy * t.cw..(cy + 1) * t.cw]);
            let start = y * t.width;
            for i in lit {
                let p = table.index[i] as usize;
                let x = p - start;
                let d = t.pixel_d[p];
                let (x0, x1, ax) = table.column[x];
                let (x0, x1) = (x0 as usize, x1 as usize);
                let corr =
                    (row0[x0] * (1.0 - ax) + row0[x1] * ax) * (1.0 - ay) + (row1[x0] * (1.0 - ax) + row1[x1] * ax) * ay;
                let plain = self.gain * self.px[i] / d;
                // The cells' correction is light on the target: each pixel gives its share
                // through its own response (faces within a cell differ on a faceted proxy).
                let raw = plain + corr / d;
                k[0] += 1;
                let wants = bound.map_or(0, |b| b[table.column_cell[x] as usize]);
                if raw > 1.0 + eps || wants > 0 {
                    k[1] += 1;
                    k[2] += 1;
                } else if (raw < t.black - eps || wants < 0) && plain > t.black {
                    k[1] += 1;
                }
                emit(i, p, raw.clamp(t.black, 1.0));
            }
        }
        k
    }
}

fn sum_counts(counts: Vec<[usize; 3]>) -> [usize; 3] {
    counts.iter().fold([0usize; 3], |a, b| [a[0] + b[0], a[1] + b[1], a[2] + b[2]])
}

/// Per lit pixel `gain c / D` plus the cells' `delta` interpolated bilinearly and divided by the
/// pixel's `D`, clamped into `[black, 1]`, black elsewhere; and the counts of lit, clipped and
/// clipped-at-white pixels (see [`crate::Compensator`]'s `full_resolution`). With `bound` (per
/// cell: -1 where the solve asked for less than black, +1 for more than white), a pixel of such
/// a cell counts as clipped too (at black only where its content asks for light).
pub(crate) fn full_resolution(
    t: &Transport,
    table: &PixelTable,
    gain: f32,
    px: &[f32],
    delta: &[f32],
    bound: Option<&[i8]>,
) -> (Vec<f32>, [usize; 3]) {
    let correction = Correction { t, table, gain, px, delta, bound };
    let mut light = vec![t.black; t.width * t.height];
    // Rows of cells own disjoint bands of pixel rows: write each band in parallel.
    let band = t.width * t.cell;
    let counts: Vec<[usize; 3]> = light
        .par_chunks_mut(band)
        .enumerate()
        .map(|(cy, out)| {
            let base = cy * band;
            correction.row(cy, |_, p, v| out[p - base] = v)
        })
        .collect();
    (light, sum_counts(counts))
}

/// What [`full_resolution_rgb`] reads and writes: each pixel's colours (`colour(p)`, light of
/// red, green and blue) and the values it writes (`value(light)`; `black` where a pixel lights
/// nothing).
pub(crate) struct RgbIo<C, V, T> {
    pub(crate) colour: C,
    pub(crate) value: V,
    pub(crate) black: T,
}

/// [`full_resolution`] for a colour image solved by its luminance: each lit pixel's colours
/// above black scaled by what the correction did to its luminance (`luminance`, in the table's
/// order), written as `io.value` of that light into `out` (`3 width height` values, interleaved),
/// `io.black` elsewhere; a pixel the correction lights from black gets that light gray.
pub(crate) fn full_resolution_rgb<C, V, T>(
    correction: (&Transport, &PixelTable, f32),
    solved: (&[f32], &[f32], Option<&[i8]>),
    luminance: &[f32],
    io: &RgbIo<C, V, T>,
    out: &mut Vec<T>,
) -> [usize; 3]
where
    C: Fn(usize) -> [f32; 3] + Sync,
    V: Fn(f32) -> T + Sync,
    T: Copy + Send + Sync,
{
    let (t, table, gain) = correction;
    let (px, delta, bound) = solved;
    let correction = Correction { t, table, gain, px, delta, bound };
    let black = t.black;
    out.resize(3 * t.width * t.height, io.black);
    let band = 3 * t.width * t.cell;
    let counts: Vec<[usize; 3]> = out
        .par_chunks_mut(band)
        .enumerate()
        .map(|(cy, dst)| {
            dst.fill(io.black);
            let base = cy * band;
            correction.row(cy, |i, p, s| {
                let o = &mut dst[3 * p - base..3 * p - base + 3];
                let above = luminance[i] - black;
                if above > 1e-6 {
                    let k = (s - black).max(0.0) / above;
                    for (o, c) in o.iter_mut().zip((io.colour)(p)) {
                        *o = (io.value)((black + (c - black).max(0.0) * k).clamp(black, 1.0));
                    }
                } else {
                    o.fill((io.value)(s));
                }
            })
        })
        .collect();
    sum_counts(counts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::TransportConfig;

    /// The crate example's rig with 6-pixel cells, so that the last row and column of cells
    /// are partial.
    fn transport() -> Transport {
        crate::testing::board_transport(&TransportConfig { cell_px: 6, ..TransportConfig::default() })
    }

    #[test]
    fn the_planned_pixels_are_the_straightforward_ones_to_the_bit() {
        let t = transport();
        let table = PixelTable::new(&t);
        assert!(table.index.len() > 1000, "the board lights {} pixels", table.index.len());
        for (w, h) in [(7usize, 5usize), (1, 4), (6, 1), (1, 1), (512, 300)] {
            let content =
                LinearImage::new(w, h, (0..w * h).map(|i| ((i * 37 % 101) as f32 / 100.0).powi(2)).collect()).unwrap();
            let plan = SamplePlan::new(&t, &table, w, h);
            let (px, cells) = plan.sample(&t, &table, &content);
            // The straightforward version: every pixel through `LinearImage::sample`, the
            // cells summed serially in pixel order.
            let mut sums = vec![0f32; t.d.len()];
            let mut n = vec![0u32; t.d.len()];
            for (i, &p) in table.index.iter().enumerate() {
                let p = p as usize;
                let uv = t.pixel_uv[p];
                let v = content.sample(f64::from(uv[0]), f64::from(uv[1])).clamp(0.0, 1.0);
                assert_eq!(px[i].to_bits(), v.to_bits(), "{w} x {h}: pixel {p}");
                let c = (p / t.width / t.cell) * t.cw + (p % t.width) / t.cell;
                sums[c] += v;
                n[c] += 1;
            }
            for c in 0..t.d.len() {
                assert_eq!(cells[c].to_bits(), (sums[c] / n[c].max(1) as f32).to_bits(), "{w} x {h}: cell {c}");
            }
            // The full-resolution image, against the per-pixel loop over the whole projector.
            let delta: Vec<f32> = (0..t.d.len()).map(|c| ((c * 13 % 29) as f32 - 14.0) / 4.0).collect();
            let gain = 0.7;
            let (light, counts) = full_resolution(&t, &table, gain, &px, &delta, None);
            let cell = t.cell as f32;
            let mut k = [0usize; 3];
            let mut lit_i = 0;
            for (p, (&l, &d)) in light.iter().zip(&t.pixel_d).enumerate() {
                if d <= 0.0 {
                    assert_eq!(l, t.black);
                    continue;
                }
                let (y, x) = (p / t.width, p % t.width);
                let bil = |f: f32, n: usize| {
                    let f = (f / cell - 0.5).clamp(0.0, (n - 1) as f32);
                    let i = f.floor() as usize;
                    (i, (i + 1).min(n - 1), f - i as f32)
                };
                let (x0, x1, ax) = bil(x as f32 + 0.5, t.cw);
                let (y0, y1, ay) = bil(y as f32 + 0.5, t.ch);
                let at = |cx: usize, cy: usize| delta[cy * t.cw + cx];
                let corr = (at(x0, y0) * (1.0 - ax) + at(x1, y0) * ax) * (1.0 - ay)
                    + (at(x0, y1) * (1.0 - ax) + at(x1, y1) * ax) * ay;
                let plain = gain * px[lit_i] / d;
                let raw = plain + corr / d;
                lit_i += 1;
                k[0] += 1;
                if raw > 1.0 + 2e-3 {
                    k[1] += 1;
                    k[2] += 1;
                } else if raw < t.black - 2e-3 && plain > t.black {
                    k[1] += 1;
                }
                assert_eq!(l.to_bits(), raw.clamp(t.black, 1.0).to_bits(), "pixel {p}");
            }
            assert_eq!(counts, k);
            assert!(k[1] > 0 && k[1] < k[0], "the deltas clip some pixels, not all: {k:?}");
        }
    }

    #[test]
    fn a_cell_whose_solve_asked_for_less_than_black_counts_its_pixels_clipped() {
        let t = transport();
        let table = PixelTable::new(&t);
        let (w, h) = (t.width, t.height);
        let content = LinearImage::new(w, h, vec![0.5; w * h]).unwrap();
        let plan = SamplePlan::new(&t, &table, w, h);
        let (px, _) = plan.sample(&t, &table, &content);
        let zero = vec![0f32; t.d.len()];
        let none = full_resolution(&t, &table, 0.5, &px, &zero, None).1;
        assert_eq!(none[1], 0, "the plain image clips nothing");
        // One lit cell asked below black, another above white: their lit pixels count.
        let lit: Vec<usize> = (0..t.d.len()).filter(|&c| t.lit[c]).collect();
        let (low, high) = (lit[lit.len() / 3], lit[2 * lit.len() / 3]);
        let mut bound = vec![0i8; t.d.len()];
        bound[low] = -1;
        bound[high] = 1;
        let pixels_of = |c: usize| {
            (0..w * h).filter(|&p| t.pixel_d[p] > 0.0 && (p / w / t.cell) * t.cw + (p % w) / t.cell == c).count()
        };
        let (light, counts) = full_resolution(&t, &table, 0.5, &px, &zero, Some(&bound));
        assert_eq!(counts, [none[0], pixels_of(low) + pixels_of(high), pixels_of(high)]);
        // The image is the same: the count says what the projector could not show.
        assert_eq!(light, full_resolution(&t, &table, 0.5, &px, &zero, None).0);
    }
}
