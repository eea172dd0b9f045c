//! The IR camera: a pinhole with the paper's camera's exposure and noise, placed where the rig
//! file says or where `rig::default_ir_camera` puts it; and the sharpness of an edge in its
//! image.

use geometry::{Mesh, Pinhole, Plate};
use glam::DVec2;

use crate::{Result, SimError};

/// The IR camera: a pinhole (the paper's Basler acA720-520um: 720 x 540), an exposure (digital
/// numbers per unit proxy radiance), shot noise (`electrons_per_dn`) and Gaussian read noise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IrCamera {
    /// Intrinsics and pose.
    pub pinhole: Pinhole,
    /// Digital numbers per unit radiance.
    pub exposure: f64,
    /// Photo-electrons per digital number (shot noise: variance = signal / this, in DN^2).
    pub electrons_per_dn: f64,
    /// Read noise (DN, standard deviation).
    pub read_noise_dn: f64,
}

impl IrCamera {
    /// The default camera of a rig: 720 x 540, its lens framing the proxy (the proxy's bounding
    /// sphere spans 85 % of the width; 10 to 69 deg horizontal field of view), looking at the
    /// proxy's centre, where [`rig::default_ir_camera`] places it (as a researcher would: beside
    /// the default projector, outside the plate's footprint, seeing the most of the proxy's
    /// plate-facing surface). Exposure 1 until set, for example by [`crate::IrRig::auto_exposure`];
    /// the paper's camera's noise ([`base::camera`]).
    pub fn for_rig(proxy: &Mesh, plate: &Plate) -> Result<IrCamera> {
        Ok(IrCamera::with_pinhole(rig::default_ir_camera(proxy, plate)?))
    }

    /// This camera with another sensor: `electrons_per_dn` photo-electrons per DN and
    /// `read_noise_dn` of read noise, checked ([`IrCamera::validate`]).
    pub fn set_sensor(&mut self, electrons_per_dn: f64, read_noise_dn: f64) -> Result<()> {
        self.electrons_per_dn = electrons_per_dn;
        self.read_noise_dn = read_noise_dn;
        self.validate()
    }

    /// The camera a rig file gives ([`rig::IrCameraSpec`]: pose, field of view, resolution,
    /// checked as the rig file is: errors name `ir_camera.*`), noise and exposure as in
    /// [`IrCamera::for_rig`].
    pub fn posed(spec: &rig::IrCameraSpec) -> Result<IrCamera> {
        Ok(IrCamera::with_pinhole(spec.pinhole()?))
    }

    /// The paper's camera (exposure 1 until set, [`base::camera::SIM_ELECTRONS_PER_DN`],
    /// [`base::camera::SIM_READ_NOISE_DN`]) with `pinhole`'s pose and lens.
    pub fn with_pinhole(pinhole: Pinhole) -> IrCamera {
        IrCamera {
            pinhole,
            exposure: 1.0,
            electrons_per_dn: base::camera::SIM_ELECTRONS_PER_DN,
            read_noise_dn: base::camera::SIM_READ_NOISE_DN,
        }
    }

    /// Set the exposure so that the brightest 0.5 % of `radiance` reaches `level_dn`.
    pub fn auto_exposure(&mut self, radiance: &[f32], level_dn: f64) {
        let mut v: Vec<f32> = radiance.iter().copied().filter(|v| *v > 0.0).collect();
        if v.is_empty() {
            return;
        }
        let k = ((v.len() as f64 * 0.995) as usize).min(v.len() - 1);
        let (_, q, _) = v.select_nth_unstable_by(k, f32::total_cmp);
        self.exposure = level_dn / (*q as f64).max(1e-30);
    }

    /// The 8-bit frame this camera records of `radiance`, with shot and read noise (seeded).
    pub fn expose(&self, radiance: &[f32], seed: u64) -> Vec<u8> {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        radiance
            .iter()
            .map(|&l| {
                let s = self.exposure * l as f64;
                let sigma = (s.max(0.0) / self.electrons_per_dn + self.read_noise_dn * self.read_noise_dn).sqrt();
                let z: f64 = rng.sample(rand_distr::StandardNormal);
                (s + sigma * z).round().clamp(0.0, 255.0) as u8
            })
            .collect()
    }

    /// Check the values.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &str, v: f64, fix: &str| {
            Err(SimError::InvalidValue { field: format!("ir_camera.{field}"), value: v.to_string(), fix: fix.into() })
        };
        if !(self.exposure.is_finite() && self.exposure > 0.0) {
            return bad("exposure", self.exposure, "must be a positive number (DN per unit radiance)");
        }
        if !(self.electrons_per_dn.is_finite() && self.electrons_per_dn > 0.0) {
            return bad("electrons_per_dn", self.electrons_per_dn, "must be positive (about 10 for this camera)");
        }
        if !(self.read_noise_dn.is_finite() && self.read_noise_dn >= 0.0) {
            return bad("read_noise_dn", self.read_noise_dn, "must be >= 0");
        }
        if self.pinhole.width * self.pinhole.height > base::limits::MAX_CAMERA_PIXELS {
            return bad("resolution", (self.pinhole.width * self.pinhole.height) as f64, "at most 16 megapixels");
        }
        Ok(())
    }
}

/// The largest Sobel gradient magnitude of `image` (row-major, `width` wide) within `radius`
/// pixels of `at`: how sharp the sharpest edge there is.
pub fn edge_sharpness(image: &[f32], width: usize, at: DVec2, radius: f64) -> f64 {
    let height = image.len() / width.max(1);
    let px = |x: i64, y: i64| -> f64 {
        let x = x.clamp(0, width as i64 - 1) as usize;
        let y = y.clamp(0, height as i64 - 1) as usize;
        image[y * width + x] as f64
    };
    let r = radius.ceil() as i64;
    let (cx, cy) = (at.x.floor() as i64, at.y.floor() as i64);
    let mut best = 0.0f64;
    for y in (cy - r).max(1)..=(cy + r).min(height as i64 - 2) {
        for x in (cx - r).max(1)..=(cx + r).min(width as i64 - 2) {
            if ((x - cx) as f64).hypot((y - cy) as f64) > radius {
                continue;
            }
            let gx = px(x + 1, y - 1) + 2.0 * px(x + 1, y) + px(x + 1, y + 1)
                - px(x - 1, y - 1)
                - 2.0 * px(x - 1, y)
                - px(x - 1, y + 1);
            let gy = px(x - 1, y + 1) + 2.0 * px(x, y + 1) + px(x + 1, y + 1)
                - px(x - 1, y - 1)
                - 2.0 * px(x, y - 1)
                - px(x + 1, y - 1);
            best = best.max(gx.hypot(gy));
        }
    }
    best
}
