//! The thresholded edge image's 8-connected components, with their statistics ([`label_runs`]:
//! runs and union-find, held to OpenCV's `connectedComponentsWithStats` by a test), the pieces
//! of one edge merged ([`merge_near`]), and the shape tests on them: area, aspect, elongation,
//! and the elongation of the edge traced on at a lower level ([`trace_elongation`]).

use crate::DetectorConfig;

/// One run of set pixels: `(row, x start, x end)`, the end exclusive.
type Run = (usize, usize, usize);

/// One 8-connected component of a binary image, with its statistics.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Component {
    /// Pixels.
    pub(crate) area: u32,
    /// Bounding box, half-open.
    pub(crate) x0: usize,
    pub(crate) y0: usize,
    pub(crate) x1: usize,
    pub(crate) y1: usize,
    /// Sums of weight, weight x (x + 0.5), weight x (y + 0.5) (weights from `weights`).
    pub(crate) w: f64,
    pub(crate) wx: f64,
    pub(crate) wy: f64,
    /// Unweighted sums of x, y, x^2, y^2, x y over the pixel centres (for the shape).
    pub(crate) m: [f64; 5],
    /// Largest weight.
    pub(crate) peak: u8,
    /// Its runs `(row, x start, x end)`.
    pub(crate) runs: Vec<Run>,
}

/// The 8-connected components of the non-zero pixels of `bin` (`width x height`), by runs
/// and union-find, with statistics weighted by `weights`, in order of first appearance (top
/// to bottom). This replaces OpenCV's `connectedComponentsWithStats`, whose time does not
/// depend on the content: the edge image is nearly empty, and this is many times faster on it
/// (the timings: `docs/touch-limits.md`). A test holds the two to the same components.
pub(crate) fn label_runs(bin: &[u8], weights: &[u8], width: usize, height: usize) -> Vec<Component> {
    let (runs, row_start) = find_runs(bin, width, height);
    let mut parent = join_runs(&runs, &row_start, height);
    let mut index = vec![usize::MAX; runs.len()];
    let mut out: Vec<Component> = Vec::new();
    for (i, &(y, s, e)) in runs.iter().enumerate() {
        let r = find(&mut parent, i);
        if index[r] == usize::MAX {
            index[r] = out.len();
            out.push(Component::starting_at((y, s, e)));
        }
        out[index[r]].add_run((y, s, e), weights, width);
    }
    out
}

/// The runs of `bin`, row by row, and where each row's runs start (`height + 1` entries).
/// Rows without any set pixel are skipped with one max-reduction.
fn find_runs(bin: &[u8], width: usize, height: usize) -> (Vec<Run>, Vec<usize>) {
    let mut runs: Vec<Run> = Vec::new();
    let mut row_start = Vec::with_capacity(height + 1);
    for y in 0..height {
        row_start.push(runs.len());
        let row = &bin[y * width..(y + 1) * width];
        if row.iter().copied().max().unwrap_or(0) == 0 {
            continue;
        }
        let mut x = 0;
        while x < width {
            if row[x] != 0 {
                let s = x;
                while x < width && row[x] != 0 {
                    x += 1;
                }
                runs.push((y, s, x));
            } else {
                x += 1;
            }
        }
    }
    row_start.push(runs.len());
    (runs, row_start)
}

/// Union-find over runs: each run joins the previous row's runs it touches (8-connected).
/// Returns the parent links; [`find`] gives a run's root, the smallest run index of its
/// component.
fn join_runs(runs: &[Run], row_start: &[usize], height: usize) -> Vec<usize> {
    let mut parent: Vec<usize> = (0..runs.len()).collect();
    for y in 1..height {
        let (prev, cur) = (row_start[y - 1]..row_start[y], row_start[y]..row_start[y + 1]);
        let mut j = prev.start;
        for i in cur {
            let (_, s, e) = runs[i];
            while j < prev.end && runs[j].2 < s {
                j += 1; // ends before this run's start - 1 (no touch even diagonally)
            }
            let mut k = j;
            while k < prev.end && runs[k].1 <= e {
                let (a, b) = (find(&mut parent, i), find(&mut parent, k));
                if a != b {
                    parent[a.max(b)] = a.min(b);
                }
                k += 1;
            }
        }
    }
    parent
}

/// The root of run `i`, halving the path on the way.
fn find(p: &mut [usize], mut i: usize) -> usize {
    while p[i] != i {
        p[i] = p[p[i]];
        i = p[i];
    }
    i
}

impl Component {
    /// An empty component whose bounding box starts at `run` (its first run, to be added).
    fn starting_at((y, s, e): Run) -> Component {
        Component {
            area: 0,
            x0: s,
            y0: y,
            x1: e,
            y1: y + 1,
            w: 0.0,
            wx: 0.0,
            wy: 0.0,
            m: [0.0; 5],
            peak: 0,
            runs: Vec::new(),
        }
    }

    /// Add the pixels of `run` to the statistics, weighted by `weights` (`width` wide). Runs come
    /// top to bottom, so the box's top is the first run's.
    fn add_run(&mut self, (y, s, e): Run, weights: &[u8], width: usize) {
        self.area += (e - s) as u32;
        self.x0 = self.x0.min(s);
        self.x1 = self.x1.max(e);
        self.y1 = self.y1.max(y + 1);
        for x in s..e {
            let m = weights[y * width + x];
            let wt = m as f64;
            self.w += wt;
            self.wx += wt * (x as f64 + 0.5);
            self.wy += wt * (y as f64 + 0.5);
            self.peak = self.peak.max(m);
        }
        // Run sums of x and x^2 over centres s + 0.5 .. e - 0.5, in closed form.
        let (n, yc) = ((e - s) as f64, y as f64 + 0.5);
        let (a, b) = (s as f64, e as f64);
        let sx = 0.5 * (b * b - a * a);
        let sxx = (b * b * b - a * a * a) / 3.0 - n / 12.0;
        self.m[0] += sx;
        self.m[1] += n * yc;
        self.m[2] += sxx;
        self.m[3] += n * yc * yc;
        self.m[4] += sx * yc;
        self.runs.push((y, s, e));
    }

    /// Add `other`'s pixels and statistics to this component's.
    fn absorb(&mut self, other: Component) {
        self.area += other.area;
        self.x0 = self.x0.min(other.x0);
        self.y0 = self.y0.min(other.y0);
        self.x1 = self.x1.max(other.x1);
        self.y1 = self.y1.max(other.y1);
        self.w += other.w;
        self.wx += other.wx;
        self.wy += other.wy;
        self.peak = self.peak.max(other.peak);
        for (x, y) in self.m.iter_mut().zip(other.m) {
            *x += y;
        }
        self.runs.extend(other.runs);
    }

    /// Elongation: the square root of the ratio of the pixel positions' principal variances
    /// (1 for a disc or a ring, about length / (width / sqrt 3) for a straight stroke), in any
    /// orientation, unlike the bounding box's aspect ratio.
    pub(crate) fn elongation(&self) -> f64 {
        elongation(self.area, &self.m)
    }

    /// The centroid weighted by edge magnitude (region pixels).
    pub(crate) fn centroid(&self) -> (f64, f64) {
        (self.wx / self.w, self.wy / self.w)
    }

    /// Whether its own pixels pass the shape tests of `c`: area, bounding-box aspect,
    /// elongation, and some edge magnitude to weigh the centroid by.
    pub(crate) fn passes_shape(&self, c: &DetectorConfig) -> bool {
        let (w, h) = (self.x1 - self.x0, self.y1 - self.y0);
        let aspect = w.max(h) as f64 / w.min(h).max(1) as f64;
        !(self.area < c.min_area_px as u32
            || self.area > c.max_area_px as u32
            || aspect > c.max_aspect
            || self.w <= 0.0
            || self.elongation() > c.max_elongation)
    }
}

/// [`Component::elongation`] of `area` pixels with unweighted sums `m` of x, y, x^2, y^2, x y
/// over their centres.
fn elongation(area: u32, m: &[f64; 5]) -> f64 {
    let n = area as f64;
    let (mx, my) = (m[0] / n, m[1] / n);
    // Each pixel is a unit square: add its own variance, 1/12 a side.
    let (vxx, vyy, vxy) = (m[2] / n - mx * mx + 1.0 / 12.0, m[3] / n - my * my + 1.0 / 12.0, m[4] / n - mx * my);
    let tr = 0.5 * (vxx + vyy);
    let d = (0.25 * (vxx - vyy).powi(2) + vxy * vxy).sqrt();
    ((tr + d) / (tr - d).max(1e-12)).sqrt()
}

/// The elongation ([`Component::elongation`]) of the edge that `comp` is a piece of: the
/// pixels 8-connected to it through edge magnitudes over `low` in `mag` (`width x
/// height`), within `radius` px (a square) of `centre` (region pixels). `visited` is
/// `width * height` marks, all false, and is left so.
#[allow(clippy::too_many_arguments)]
pub(crate) fn trace_elongation(
    mag: &[u8],
    width: usize,
    height: usize,
    comp: &Component,
    centre: (f64, f64),
    low: u8,
    radius: usize,
    visited: &mut [bool],
) -> f64 {
    let (cx, cy) = (centre.0.max(0.0) as usize, centre.1.max(0.0) as usize);
    let (x0, x1) = (cx.saturating_sub(radius), (cx + radius + 1).min(width));
    let (y0, y1) = (cy.saturating_sub(radius), (cy + radius + 1).min(height));
    let mut stack: Vec<(usize, usize)> = Vec::new();
    let mut seen: Vec<usize> = Vec::new();
    // The seeds: the component's own pixels within the window.
    for &(y, xa, xb) in &comp.runs {
        if !(y0..y1).contains(&y) {
            continue;
        }
        for x in xa.max(x0)..xb.min(x1) {
            let k = y * width + x;
            if !visited[k] {
                visited[k] = true;
                seen.push(k);
                stack.push((x, y));
            }
        }
    }
    // Flood fill through `low`, summing the moments of every pixel reached.
    let mut m = [0.0f64; 5];
    while let Some((x, y)) = stack.pop() {
        let (fx, fy) = (x as f64 + 0.5, y as f64 + 0.5);
        m[0] += fx;
        m[1] += fy;
        m[2] += fx * fx;
        m[3] += fy * fy;
        m[4] += fx * fy;
        for j in y.saturating_sub(1).max(y0)..(y + 2).min(y1) {
            for i in x.saturating_sub(1).max(x0)..(x + 2).min(x1) {
                let k = j * width + i;
                if !visited[k] && mag[k] > low {
                    visited[k] = true;
                    seen.push(k);
                    stack.push((i, j));
                }
            }
        }
    }
    for k in &seen {
        visited[*k] = false;
    }
    if seen.is_empty() {
        return comp.elongation();
    }
    elongation(seen.len() as u32, &m)
}

/// Merge components whose bounding boxes come within `gap` pixels (repeatedly, so chains join).
pub(crate) fn merge_near(mut comps: Vec<Component>, gap: usize) -> Vec<Component> {
    if gap == 0 || comps.len() < 2 {
        return comps;
    }
    let near = |a: &Component, b: &Component| {
        a.x0 <= b.x1 + gap && b.x0 <= a.x1 + gap && a.y0 <= b.y1 + gap && b.y0 <= a.y1 + gap
    };
    let mut merged = true;
    while merged {
        merged = false;
        'outer: for i in 0..comps.len() {
            for j in i + 1..comps.len() {
                if near(&comps[i], &comps[j]) {
                    let b = comps.swap_remove(j);
                    comps[i].absorb(b);
                    merged = true;
                    break 'outer;
                }
            }
        }
    }
    comps
}

/// The components' `(area, bounding box)` by OpenCV's `connectedComponentsWithStats`, sorted:
/// the reference for tests of `label_runs`. A test hook: only with the `test-hooks` feature.
#[cfg(any(test, feature = "test-hooks"))]
pub fn opencv_components(bin: &[u8], width: usize, height: usize) -> crate::Result<Vec<(u32, [usize; 4])>> {
    use opencv::core::{self, Mat};
    use opencv::imgproc;
    use opencv::prelude::*;

    use super::zeros;
    use crate::error::CvContext;
    let mut m = zeros(height, width, core::CV_8UC1)?;
    m.data_bytes_mut().cv("binary")?.copy_from_slice(bin);
    let (mut labels, mut stats, mut centroids) = (Mat::default(), Mat::default(), Mat::default());
    let n = imgproc::connected_components_with_stats(&m, &mut labels, &mut stats, &mut centroids, 8, core::CV_32S)
        .cv("connected components")?;
    let mut out = Vec::new();
    for i in 1..n {
        let st = |k: i32| stats.at_2d::<i32>(i, k).copied().cv("stats");
        let (x, y, w, h, a) = (
            st(imgproc::CC_STAT_LEFT)? as usize,
            st(imgproc::CC_STAT_TOP)? as usize,
            st(imgproc::CC_STAT_WIDTH)? as usize,
            st(imgproc::CC_STAT_HEIGHT)? as usize,
            st(imgproc::CC_STAT_AREA)? as u32,
        );
        out.push((a, [x, y, x + w, y + h]));
    }
    out.sort();
    Ok(out)
}

/// `label_runs`'s `(area, bounding box)`, sorted, for the tests. A test hook: only with the
/// `test-hooks` feature.
#[cfg(any(test, feature = "test-hooks"))]
pub fn run_components(bin: &[u8], width: usize, height: usize) -> Vec<(u32, [usize; 4])> {
    let mut v: Vec<_> =
        label_runs(bin, bin, width, height).iter().map(|c| (c.area, [c.x0, c.y0, c.x1, c.y1])).collect();
    v.sort();
    v
}

#[cfg(test)]
mod tests;
