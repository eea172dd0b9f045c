//! The Wiener (Tikhonov) baseline the compensation is judged against ([`Compensator::wiener`]).

use super::Compensator;
use crate::operator::Scratch;
use crate::{LightImage, Result, Transport};
use optics::LinearImage;

impl Compensator<'_> {
    /// The Wiener baseline at full resolution (see the module docs).
    pub fn wiener(&mut self, content: &LinearImage) -> Result<LightImage> {
        let (px, cells) = self.sample(content)?;
        let t = self.t;
        let nc = t.d.len();
        let b: Vec<f32> = (0..nc).map(|c| if t.lit[c] { self.gain * cells[c] } else { 0.0 }).collect();
        // Solve (K^T K + nsr I) z = K^T b by conjugate gradient, K the blur alone (D = 1).
        let blur_only = Transport { d: vec![1.0; nc], stray: vec![0.0; t.stray.len()], visible: None, ..t.clone() };
        let nsr = self.config.wiener_nsr;
        let mut s = Scratch::default();
        let mut tmp = vec![0f32; nc];
        let normal = |v: &[f32], out: &mut [f32], tmp: &mut [f32], s: &mut Scratch| {
            blur_only.apply(v, tmp, s);
            tmp.iter_mut().zip(&t.lit).filter(|(_, l)| !**l).for_each(|(v, _)| *v = 0.0);
            blur_only.adjoint(tmp, out, s);
            for c in 0..nc {
                out[c] += nsr * v[c];
            }
        };
        let mut rhs = vec![0f32; nc];
        blur_only.adjoint(&b, &mut rhs, &mut s);
        let mut z = b.clone();
        let mut ap = vec![0f32; nc];
        normal(&z, &mut ap, &mut tmp, &mut s);
        let mut r: Vec<f32> = rhs.iter().zip(&ap).map(|(a, b)| a - b).collect();
        let mut p = r.clone();
        let mut rr: f32 = r.iter().map(|v| v * v).sum();
        for _ in 0..50 {
            if rr <= 1e-12 {
                break;
            }
            normal(&p, &mut ap, &mut tmp, &mut s);
            let pap: f32 = p.iter().zip(&ap).map(|(a, b)| a * b).sum();
            if pap <= 0.0 {
                break;
            }
            let alpha = rr / pap;
            z.iter_mut().zip(&p).for_each(|(a, b)| *a += alpha * b);
            r.iter_mut().zip(&ap).for_each(|(a, b)| *a -= alpha * b);
            let rr_next: f32 = r.iter().map(|v| v * v).sum();
            let beta = rr_next / rr;
            rr = rr_next;
            p.iter_mut().zip(&r).for_each(|(a, b)| *a = b + beta * *a);
        }
        let x0 = self.photometric(&cells);
        let delta: Vec<f32> =
            (0..nc).map(|c| if t.lit[c] { (z[c] / t.d[c]).clamp(t.black, 1.0) - x0[c] } else { 0.0 }).collect();
        let delta: Vec<f32> = delta.iter().zip(&t.d).map(|(v, d)| v * d).collect();
        Ok(self.full_resolution(&px, &delta, None).0)
    }
}
