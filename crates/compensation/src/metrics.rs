//! Image quality against a reference over a mask: PSNR and SSIM, for the compensation's
//! measurements.
//!
//! Both compare `image` with `reference` (same size, linear values, data range 1) over the
//! pixels where `mask` is true. SSIM uses the standard Gaussian window (sigma 1.5 px) and
//! constants (`(0.01)^2`, `(0.03)^2`); the window's statistics are taken over masked pixels
//! only, and the SSIM map is averaged over the masked pixels.

/// PSNR (dB, data range 1) of `image` against `reference` over `mask`; infinite when equal,
/// `NaN` when the mask is empty.
pub fn psnr(image: &[f32], reference: &[f32], mask: &[bool]) -> f64 {
    let (mut se, mut n) = (0.0f64, 0usize);
    for ((a, b), m) in image.iter().zip(reference).zip(mask) {
        if *m {
            se += f64::from(a - b).powi(2);
            n += 1;
        }
    }
    if n == 0 {
        return f64::NAN;
    }
    let mse = se / n as f64;
    if mse == 0.0 { f64::INFINITY } else { -10.0 * mse.log10() }
}

/// Mean SSIM of `image` against `reference` (`width x height`) over `mask`; `NaN` when the mask
/// is empty.
pub fn ssim(image: &[f32], reference: &[f32], mask: &[bool], width: usize, height: usize) -> f64 {
    let (c1, c2) = (1e-4f64, 9e-4f64);
    let r = 5i64;
    let g: Vec<f64> = (-r..=r).map(|i| (-(i * i) as f64 / (2.0 * 1.5 * 1.5)).exp()).collect();
    let m: Vec<f64> = mask.iter().map(|b| f64::from(u8::from(*b))).collect();
    let x: Vec<f64> = image.iter().zip(&m).map(|(v, w)| f64::from(*v) * w).collect();
    let y: Vec<f64> = reference.iter().zip(&m).map(|(v, w)| f64::from(*v) * w).collect();
    let xx: Vec<f64> = x.iter().map(|v| v * v).collect();
    let yy: Vec<f64> = y.iter().map(|v| v * v).collect();
    let xy: Vec<f64> = x.iter().zip(&y).map(|(a, b)| a * b).collect();
    let blur = |v: &[f64]| -> Vec<f64> {
        let mut tmp = vec![0.0; v.len()];
        for yy in 0..height {
            for xx in 0..width {
                let mut acc = 0.0;
                for (k, w) in g.iter().enumerate() {
                    let sx = xx as i64 + k as i64 - r;
                    if sx >= 0 && (sx as usize) < width {
                        acc += w * v[yy * width + sx as usize];
                    }
                }
                tmp[yy * width + xx] = acc;
            }
        }
        let mut out = vec![0.0; v.len()];
        for yy in 0..height {
            for xx in 0..width {
                let mut acc = 0.0;
                for (k, w) in g.iter().enumerate() {
                    let sy = yy as i64 + k as i64 - r;
                    if sy >= 0 && (sy as usize) < height {
                        acc += w * tmp[sy as usize * width + xx];
                    }
                }
                out[yy * width + xx] = acc;
            }
        }
        out
    };
    let (wm, bx, by, bxx, byy, bxy) = (blur(&m), blur(&x), blur(&y), blur(&xx), blur(&yy), blur(&xy));
    let (mut sum, mut n) = (0.0, 0usize);
    for i in 0..mask.len().min(width * height) {
        if !mask[i] || wm[i] <= 0.0 {
            continue;
        }
        let (mx, my) = (bx[i] / wm[i], by[i] / wm[i]);
        let vx = (bxx[i] / wm[i] - mx * mx).max(0.0);
        let vy = (byy[i] / wm[i] - my * my).max(0.0);
        let cxy = bxy[i] / wm[i] - mx * my;
        sum += ((2.0 * mx * my + c1) * (2.0 * cxy + c2)) / ((mx * mx + my * my + c1) * (vx + vy + c2));
        n += 1;
    }
    if n == 0 { f64::NAN } else { sum / n as f64 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identical_images_score_perfectly_and_noise_lowers_both() {
        let (w, h) = (32, 24);
        let a: Vec<f32> = (0..w * h).map(|i| ((i % w) as f32 / w as f32) * 0.8 + 0.1).collect();
        let mask = vec![true; w * h];
        assert!(psnr(&a, &a, &mask).is_infinite());
        assert!((ssim(&a, &a, &mask, w, h) - 1.0).abs() < 1e-9);
        // A uniform error of 0.1: PSNR 20 dB exactly.
        let b: Vec<f32> = a.iter().map(|v| v + 0.1).collect();
        assert!((psnr(&b, &a, &mask) - 20.0).abs() < 1e-4);
        // Noise: structure lost, SSIM falls.
        let c: Vec<f32> = a.iter().enumerate().map(|(i, v)| v + if i % 2 == 0 { 0.1 } else { -0.1 }).collect();
        assert!(ssim(&c, &a, &mask, w, h) < 0.9);
        assert!(psnr(&a, &a, &vec![false; w * h]).is_nan());
    }
}
