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
    /// Beam exponent (1 = Lambertian; 1.5 gives a half-power half-angle of 51 deg).
    pub exponent: f64,
    /// The bar it belongs to (one driver channel, one PWM pin of the LED board).
    pub bar: usize,
}

/// LEDs per array in [`IrLeds::beside_plate`].
pub const LEDS_PER_ARRAY: usize = 30;

/// Bars (arrays) in [`IrLeds::beside_plate`]: 0 along the plate's -y edge, 1 along +y, 2 along
/// -x, 3 along +x. Each is one channel of the LED board.
pub const LED_BARS: usize = 4;

/// The radiant intensity of one bar of [`IrLeds::beside_plate`], all its LEDs together
/// (relative units; the camera's auto-exposure takes it to grey levels).
pub const BAR_INTENSITY: f64 = 8.0e4;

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
                    intensity: BAR_INTENSITY / n as f64,
                    exponent: rig::leds::DEFAULT_BEAM_EXPONENT,
                    bar,
                });
            }
        }
        IrLeds { leds }
    }

    /// The LEDs a rig file's `[ir_leds]` states ([`rig::IrLedsSpec`]): each group's power is
    /// in units of one of [`Self::beside_plate`]'s bars (8e4 per bar, whatever its count);
    /// LEDs without an aim of their own point at `aim` (the target's centre).
    pub fn from_spec(spec: &rig::IrLedsSpec, aim: DVec3) -> IrLeds {
        let leds = spec
            .leds()
            .into_iter()
            .map(|l| IrLed {
                position: l.position,
                axis: (l.aim.unwrap_or(aim) - l.position).normalize_or(-DVec3::Z),
                intensity: BAR_INTENSITY * l.power,
                exponent: l.exponent,
                bar: l.channel,
            })
            .collect();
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_builtin_rigs_state_the_default_leds_and_a_rig_file_changes_them() {
        let aim = DVec3::new(0.0, 0.0, -300.0);
        for name in rig::Rig::builtin_names() {
            let r = rig::Rig::builtin(name).unwrap();
            // Rigs that add rings (bunny-two-cameras) state the default bars, and the rings.
            let mut spec = r.ir_leds.clone().expect("the built-in rigs state their LEDs");
            spec.ring.clear();
            let stated = IrLeds::from_spec(&spec, aim);
            let default = IrLeds::beside_plate(&r.plate, aim);
            assert_eq!(stated.leds.len(), default.leds.len(), "{name}");
            // The same LEDs, in another order (bar by bar).
            for d in &default.leds {
                let s = stated
                    .leds
                    .iter()
                    .find(|s| (s.position - d.position).length() < 1e-9)
                    .unwrap_or_else(|| panic!("{name}: no stated LED at {:?}", d.position));
                assert!((s.axis - d.axis).length() < 1e-12 && s.bar == d.bar, "{name}: {s:?} against {d:?}");
                assert!((s.intensity / d.intensity - 1.0).abs() < 1e-12 && s.exponent == d.exponent);
            }
        }
        // A ring of 12 LEDs of twice a bar's power, aimed at a point of its own.
        let spec: rig::IrLedsSpec = toml::from_str(
            "[[ring]]\ncentre_mm = [0, 0, -30]\nradius_mm = 320\ncount = 12\nchannel = 5\npower = 2\naim_mm = [0, 50, -300]\n",
        )
        .unwrap();
        let ring = IrLeds::from_spec(&spec, aim);
        assert_eq!(ring.leds.len(), 12);
        let total: f64 = ring.leds.iter().map(|l| l.intensity).sum();
        assert!((total / (2.0 * BAR_INTENSITY) - 1.0).abs() < 1e-12);
        for l in &ring.leds {
            let to_aim = (DVec3::new(0.0, 50.0, -300.0) - l.position).normalize();
            assert!((l.axis - to_aim).length() < 1e-12 && l.bar == 5);
        }
    }
}
