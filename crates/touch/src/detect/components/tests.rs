//! Components against statistics summed pixel by pixel, and [`merge_near`] against sums done by
//! hand.

use super::*;

/// A component of the pixels `(x, y, weight)`, its statistics summed pixel by pixel (no closed
/// forms), its runs one per pixel in the order given.
fn brute(pixels: &[(usize, usize, u8)]) -> Component {
    let mut c = Component {
        area: 0,
        x0: usize::MAX,
        y0: usize::MAX,
        x1: 0,
        y1: 0,
        w: 0.0,
        wx: 0.0,
        wy: 0.0,
        m: [0.0; 5],
        peak: 0,
        runs: Vec::new(),
    };
    for &(x, y, v) in pixels {
        let (fx, fy, wt) = (x as f64 + 0.5, y as f64 + 0.5, v as f64);
        c.area += 1;
        (c.x0, c.y0, c.x1, c.y1) = (c.x0.min(x), c.y0.min(y), c.x1.max(x + 1), c.y1.max(y + 1));
        c.w += wt;
        c.wx += wt * fx;
        c.wy += wt * fy;
        c.m = [c.m[0] + fx, c.m[1] + fy, c.m[2] + fx * fx, c.m[3] + fy * fy, c.m[4] + fx * fy];
        c.peak = c.peak.max(v);
        c.runs.push((y, x, x + 1));
    }
    c
}

/// The pixels of the rectangle `[x0, x1) x [y0, y1)`, all of weight `v`, row by row.
fn rect(x0: usize, y0: usize, x1: usize, y1: usize, v: u8) -> Vec<(usize, usize, u8)> {
    (y0..y1).flat_map(|y| (x0..x1).map(move |x| (x, y, v))).collect()
}

#[test]
fn two_components_within_the_gap_merge_and_their_statistics_add() {
    // A: 2 x 2 at x 0..2, y 0..2, weight 3. B: 3 x 1 at x 4..7, y 1, weight 5. Columns 2 and 3
    // lie between them: the boxes are 2 px apart in x and overlap in y.
    let (a, b) = (brute(&rect(0, 0, 2, 2, 3)), brute(&rect(4, 1, 7, 2, 5)));
    let merged = merge_near(vec![a.clone(), b.clone()], 2);
    assert_eq!(merged.len(), 1, "{merged:?}");
    let m = &merged[0];
    assert_eq!(m.area, 4 + 3);
    assert_eq!((m.x0, m.y0, m.x1, m.y1), (0, 0, 7, 2));
    // Weights: 4 pixels of 3 and 3 of 5.
    assert_eq!(m.w, 4.0 * 3.0 + 3.0 * 5.0);
    // Weighted x: 3 x (0.5 + 1.5) x 2 rows + 5 x (4.5 + 5.5 + 6.5) = 12 + 82.5.
    assert_eq!(m.wx, 94.5);
    // Weighted y: 3 x (0.5 x 2 + 1.5 x 2) + 5 x 1.5 x 3 = 12 + 22.5.
    assert_eq!(m.wy, 34.5);
    assert_eq!(m.peak, 5);
    // Unweighted sums: x 4 + 16.5, y 4 + 4.5, x^2 (0.25 + 2.25) x 2 + (20.25 + 30.25 + 42.25),
    // y^2 (0.25 x 2 + 2.25 x 2) + 2.25 x 3, x y (0.25 + 0.75 + 0.75 + 2.25) + 1.5 x 16.5.
    assert_eq!(m.m, [20.5, 8.5, 5.0 + 92.75, 5.0 + 6.75, 4.0 + 24.75]);
    // The runs of both, the first component's first.
    assert_eq!(m.runs, [a.runs, b.runs].concat());
}

#[test]
fn components_beyond_the_gap_stay_apart() {
    let (a, b) = (brute(&rect(0, 0, 2, 2, 3)), brute(&rect(4, 1, 7, 2, 5)));
    // 2 px apart: a gap of 1 does not join them, and 0 merges nothing, not even boxes that touch.
    assert_eq!(merge_near(vec![a.clone(), b.clone()], 1), vec![a.clone(), b.clone()]);
    let touching = brute(&rect(2, 0, 3, 2, 7));
    assert_eq!(merge_near(vec![a.clone(), touching.clone()], 0), vec![a.clone(), touching]);
    // Within the gap across, 10 px apart down: apart.
    let below = brute(&rect(3, 12, 5, 13, 1));
    assert_eq!(merge_near(vec![a.clone(), below.clone()], 2), vec![a, below]);
}

#[test]
fn a_chain_of_near_components_merges_into_one() {
    // A and C are 6 px apart, B lies 2 px from each: all three join.
    let (a, b, c) = (brute(&rect(0, 0, 2, 2, 1)), brute(&rect(4, 0, 6, 2, 1)), brute(&rect(8, 0, 10, 2, 1)));
    let merged = merge_near(vec![a, c, b], 2);
    assert_eq!(merged.len(), 1, "{merged:?}");
    assert_eq!((merged[0].area, merged[0].x0, merged[0].x1), (12, 0, 10));
}

#[test]
fn labelled_runs_have_the_statistics_of_their_pixels() {
    // A seeded random image against a flood fill, pixel by pixel.
    let (w, h) = (41, 29);
    let mut s = 7u64;
    let mut next = || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (s >> 33) as u32
    };
    let bin: Vec<u8> = (0..w * h).map(|_| if next() % 100 < 30 { 255 } else { 0 }).collect();
    let weights: Vec<u8> = (0..w * h).map(|_| (next() % 256) as u8).collect();
    let mut label = vec![usize::MAX; w * h];
    let mut expected = Vec::new();
    // Raster order of each component's first pixel is the order of its first run.
    for start in 0..w * h {
        if bin[start] == 0 || label[start] != usize::MAX {
            continue;
        }
        let mut pixels = Vec::new();
        let mut stack = vec![start];
        label[start] = expected.len();
        while let Some(k) = stack.pop() {
            pixels.push(k);
            let (x, y) = ((k % w) as i64, (k / w) as i64);
            for (dx, dy) in (-1..=1).flat_map(|dy| (-1..=1).map(move |dx| (dx, dy))) {
                let (i, j) = (x + dx, y + dy);
                if i >= 0 && j >= 0 && (i as usize) < w && (j as usize) < h {
                    let n = j as usize * w + i as usize;
                    if bin[n] != 0 && label[n] == usize::MAX {
                        label[n] = expected.len();
                        stack.push(n);
                    }
                }
            }
        }
        pixels.sort();
        expected.push(brute(&pixels.iter().map(|&k| (k % w, k / w, weights[k])).collect::<Vec<_>>()));
    }
    let got = label_runs(&bin, &weights, w, h);
    assert_eq!(got.len(), expected.len());
    assert!(got.len() > 20, "{} components", got.len());
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs().max(1.0);
    for (g, e) in got.iter().zip(&expected) {
        assert_eq!((g.area, g.x0, g.y0, g.x1, g.y1, g.peak), (e.area, e.x0, e.y0, e.x1, e.y1, e.peak));
        assert!(close(g.w, e.w) && close(g.wx, e.wx) && close(g.wy, e.wy), "{g:?} vs {e:?}");
        assert!(g.m.iter().zip(&e.m).all(|(a, b)| close(*a, *b)), "{:?} vs {:?}", g.m, e.m);
        // The same pixels: the runs cover exactly the component's.
        let mut covered: Vec<usize> = g.runs.iter().flat_map(|&(y, xa, xb)| (xa..xb).map(move |x| y * w + x)).collect();
        covered.sort();
        let mut own: Vec<usize> = e.runs.iter().map(|&(y, x, _)| y * w + x).collect();
        own.sort();
        assert_eq!(covered, own);
    }
}
