//! The hot loops of the edge stage, in 16-bit lanes: the fused edge magnitude and threshold
//! ([`sobel_flat_threshold`]) and the optional extra smoothing ([`smooth_121`]).

/// Edge magnitudes are stored as `u8` in quarters of a DN per pixel: a ramp of 1 DN a pixel
/// reads 4, and 63.75 DN a pixel saturates.
pub(crate) const EDGE_STEPS_PER_DN: f64 = 4.0;

/// The edge magnitude `(|gx| + |gy|)`, scaled so that a unit ramp gives
/// [`EDGE_STEPS_PER_DN`] (the brightness change per pixel, in quarter DN), times the
/// flat-field `gain` (5.11 fixed point). The filter is 7 x 7 Sobel-like: binomial smoothing
/// `1 6 15 20 15 6 1` across (sigma 1.22 px), derivative `1 4 5 0 -5 -4 -1` along, each the
/// 5 x 5 Sobel's convolved with `1 2 1`. It goes into `mag` (saturated to 255), and `bin` is
/// 255 where it exceeds `threshold`. The three-pixel border is 0. Only each row's valid span
/// (`spans`) is computed.
///
/// This is one fused, row-streaming pass in 16-bit lanes, where OpenCV's blur, Sobel, abs,
/// add, mask and threshold would take eight passes over the frame, together more than the
/// per-frame budget (the timings: `docs/touch-limits.md`).
///
/// Smoothing the raw frame and scaling the gradient by the gain equals the gradient of the
/// flat-fielded frame up to the gain's own gradient. The background changes over tens of
/// pixels, a fingertip's edge over a few.
#[allow(clippy::too_many_arguments, clippy::needless_range_loop)] // indexed lanes vectorise
pub(crate) fn sobel_flat_threshold(
    img: &[u8],
    gain: &[u16],
    spans: &[(usize, usize)],
    w: usize,
    h: usize,
    threshold: u8,
    mag: &mut [u8],
    bin: &mut [u8],
) {
    mag.fill(0);
    bin.fill(0);
    if w < 7 || h < 7 {
        return;
    }
    // Vertical sums, scaled down by 16 to stay in 16 bits after the horizontal pass:
    // s <= 64 * 255 / 16 = 1020, |t| <= 10 * 255 / 16 = 159; |gx| + |gy| <= 20400.
    let mut s = vec![0i16; w];
    let mut t = vec![0i16; w];
    for y in 3..h - 3 {
        let (first, last) = spans[y];
        if first >= last {
            continue;
        }
        let (lo, hi) = (first.saturating_sub(3), (last + 3).min(w));
        // Exact-length slices, so the loop has no bounds checks and vectorises.
        let len = hi - lo;
        let r = |k: usize| &img[k * w + lo..][..len];
        let (r0, r1, r2, r3, r4, r5, r6) = (r(y - 3), r(y - 2), r(y - 1), r(y), r(y + 1), r(y + 2), r(y + 3));
        let (sw, tw) = (&mut s[lo..][..len], &mut t[lo..][..len]);
        for i in 0..len {
            let (a, b, c, d, e, f, g) =
                (r0[i] as i16, r1[i] as i16, r2[i] as i16, r3[i] as i16, r4[i] as i16, r5[i] as i16, r6[i] as i16);
            // 1 6 15 20 15 6 1 and 1 4 5 0 -5 -4 -1 (down minus up), / 16 rounded (a plain
            // shift floors, and the derivative's -1/2 step a sum would bias gy by a quarter
            // DN per pixel, times the gain: most in the dim parts).
            sw[i] = ((a + g) + 6 * (b + f) + 15 * (c + e) + 20 * d + 8) >> 4;
            tw[i] = ((g - a) + 4 * (f - b) + 5 * (e - c) + 8) >> 4;
        }
        let (x0, x1) = (first.max(3), last.min(w - 3));
        if x0 >= x1 {
            continue;
        }
        let n = x1 - x0;
        let o = y * w + x0;
        let (m, bn, gn) = (&mut mag[o..o + n], &mut bin[o..o + n], &gain[o..o + n]);
        let k = x0 - 3;
        let sl = |j: usize| &s[k + j..k + j + n];
        let tl = |j: usize| &t[k + j..k + j + n];
        let (s0, s1, s2, s4, s5, s6) = (sl(0), sl(1), sl(2), sl(4), sl(5), sl(6));
        let (t0, t1, t2, t3, t4, t5, t6) = (tl(0), tl(1), tl(2), tl(3), tl(4), tl(5), tl(6));
        for x in 0..n {
            let gx = (s6[x] - s0[x]) + 4 * (s5[x] - s1[x]) + 5 * (s4[x] - s2[x]);
            let gy = (t0[x] + t6[x]) + 6 * (t1[x] + t5[x]) + 15 * (t2[x] + t4[x]) + 20 * t3[x];
            let sum = gx.unsigned_abs() + gy.unsigned_abs();
            // A unit ramp gives 32 * 64 / 16 = 128 each: 4 * (sum / 128) * (gain / 2048) is
            // the high half of the 16 x 16 bit product (one instruction a lane).
            let v = ((((sum as u32) * (gn[x] as u32)) >> 16) as u16).min(255) as u8;
            m[x] = v;
            bn[x] = if v > threshold { 255 } else { 0 };
        }
    }
}

/// One pass of 3 x 3 binomial smoothing (`[1 2 1] / 4` across, then down), in place, borders
/// replicated, rounded. In 16-bit lanes, in place of OpenCV's 3 x 3 box filter, which is many
/// times slower (the timings: `docs/touch-limits.md`).
#[allow(clippy::needless_range_loop)] // indexed lanes vectorise
pub(super) fn smooth_121(img: &mut [u8], scratch: &mut Vec<u16>, w: usize, h: usize) {
    if w < 3 || h < 3 {
        return;
    }
    // Across: each row into `scratch` (values x 4).
    scratch.resize(w * h, 0);
    for y in 0..h {
        let r = &img[y * w..(y + 1) * w];
        let o = &mut scratch[y * w..(y + 1) * w];
        o[0] = 3 * r[0] as u16 + r[1] as u16;
        o[w - 1] = r[w - 2] as u16 + 3 * r[w - 1] as u16;
        let (a, b, c) = (&r[0..w - 2], &r[1..w - 1], &r[2..w]);
        let om = &mut o[1..w - 1];
        for i in 0..w - 2 {
            om[i] = a[i] as u16 + 2 * b[i] as u16 + c[i] as u16;
        }
    }
    // Down: back into `img` (x 16 in all, rounded).
    for y in 0..h {
        let (ya, yc) = (y.saturating_sub(1), (y + 1).min(h - 1));
        let (a, b, c) = (&scratch[ya * w..(ya + 1) * w], &scratch[y * w..(y + 1) * w], &scratch[yc * w..(yc + 1) * w]);
        let o = &mut img[y * w..(y + 1) * w];
        for i in 0..w {
            o[i] = ((a[i] + 2 * b[i] + c[i] + 8) >> 4) as u8;
        }
    }
}
