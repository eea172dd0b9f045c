//! The IR LEDs beside the plate (four 850 nm bars of point LEDs) and the surfaces' IR albedo.

use geometry::Plate;
use glam::DVec3;

/// One IR LED: radiant intensity `intensity * cos(angle to axis)^exponent`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct IrLed {
    /// Position (plate frame, mm).
    pub position: DVec3,
    /// Unit axis of its beam.
    pub axis: DVec3,
    /// On-axis radiant intensity (relative units).
    pub intensity: f64,
    /// Beam exponent (1 = Lambertian; 1.5 gives a half-power half-angle of about 52 deg).
    pub exponent: f64,
    /// The bar it belongs to (one driver channel, one PWM pin of the LED board).
    pub bar: usize,
}

/// LEDs per array in [`IrLeds::beside_plate`].
pub const LEDS_PER_ARRAY: usize = 30;

/// Bars (arrays) in [`IrLeds::beside_plate`]: 0 along the plate's -y edge, 1 along +y, 2 along
/// -x, 3 along +x. Each is one channel of the LED board.
pub const LED_BARS: usize = 4;

/// The LED arrays.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct IrLeds {
    /// The LEDs.
    pub leds: Vec<IrLed>,
}

impl IrLeds {
    /// The default: four 1D arrays of [`LEDS_PER_ARRAY`] LEDs, one along each edge of the
    /// plate, 20 mm outside it and 10 mm under its lower face, all aimed at `aim` (the target's
    /// centre). This is "next to the MMAP to illuminate the target object from wide
    /// directions" (Sec. 4.1). The paper does not say how many LEDs; an 850 nm LED bar has about
    /// 60 a metre, 30 along the plate's 488 mm edge. How many matters: each LED is a point,
    /// and casts the hand's shadow sharp on the target. With few LEDs, a hovering hand's shadow
    /// is a staircase of a few sharp steps; with a bar's many, the steps are small and most of
    /// the shadow's border is a ramp. Not where an edge of the hand runs parallel to a bar,
    /// though: the shadows from all of that bar's LEDs coincide, and that border stays sharp at
    /// any height. The touch detector rejects such long straight edges by their shape.
    pub fn beside_plate(plate: &Plate, aim: DVec3) -> IrLeds {
        let [hx, hy] = plate.half_size();
        let z = -0.5 * plate.thickness_mm - 10.0;
        let mut leds = Vec::new();
        let n = LEDS_PER_ARRAY;
        for i in 0..n {
            let f = (i as f64 + 0.5) / n as f64 * 2.0 - 1.0;
            for (bar, p) in [
                DVec3::new(f * hx, -hy - 20.0, z),
                DVec3::new(f * hx, hy + 20.0, z),
                DVec3::new(-hx - 20.0, f * hy, z),
                DVec3::new(hx + 20.0, f * hy, z),
            ]
            .into_iter()
            .enumerate()
            {
                leds.push(IrLed {
                    position: p,
                    axis: (aim - p).normalize_or(-DVec3::Z),
                    // 8e4 in all per array, whatever the count.
                    intensity: 8.0e4 / n as f64,
                    exponent: 1.5,
                    bar,
                });
            }
        }
        IrLeds { leds }
    }

    /// These LEDs with each bar's intensity scaled by `levels[bar] / 255` (a PWM duty cycle: the
    /// mean power follows it linearly); bars beyond `levels` are off.
    pub fn dimmed(&self, levels: &[u8]) -> IrLeds {
        let leds = self
            .leds
            .iter()
            .map(|l| IrLed {
                intensity: l.intensity * f64::from(levels.get(l.bar).copied().unwrap_or(0)) / 255.0,
                ..*l
            })
            .collect();
        IrLeds { leds }
    }

    /// Irradiance at surface point `p` with unit normal `n`, skipping LEDs for which
    /// `blocked(p, led)` holds.
    pub fn irradiance(&self, p: DVec3, n: DVec3, blocked: &dyn Fn(DVec3, DVec3) -> bool) -> f64 {
        let mut e = 0.0;
        for led in &self.leds {
            let d = led.position - p;
            let d2 = d.length_squared();
            let u = d / d2.sqrt();
            let cos_s = n.dot(u);
            let cos_l = -led.axis.dot(u);
            if cos_s <= 0.0 || cos_l <= 0.0 || blocked(p, led.position) {
                continue;
            }
            e += led.intensity * cos_l.powf(led.exponent) * cos_s / d2;
        }
        e
    }
}

/// IR reflectance (albedo) of the surfaces at 850 nm.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct IrMaterials {
    /// The target's surface.
    pub target: f64,
    /// Skin.
    pub skin: f64,
    /// The proxy's surface.
    pub proxy: f64,
}

impl Default for IrMaterials {
    fn default() -> Self {
        Self { target: 0.85, skin: 0.55, proxy: 0.85 }
    }
}
