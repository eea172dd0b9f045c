//! The IR LEDs that light the target for the touch sensor (`[ir_leds]` in a rig file): bars of
//! LEDs spread evenly along a segment, and rings of LEDs around a centre, each driven by one bar
//! of the LED board (its `channel`).
//!
//! ```toml
//! [[ir_leds.bar]]                  # 30 LEDs spread evenly from `from_mm` to `to_mm`
//! from_mm = [-244.0, -264.0, -12.65]
//! to_mm = [244.0, -264.0, -12.65]
//! count = 30
//! channel = 0                      # the LED board's bar that drives it (0 to 15)
//! power = 1.0                      # radiant power, relative to the paper rig's bar (optional)
//! half_angle_deg = 60.0            # optional: each LED's half-power half-angle, from its
//!                                  # datasheet; a cos^1.5 beam (51 deg) otherwise
//! aim_mm = [0.0, 0.0, -300.0]      # optional: where they point; the target's centre otherwise
//! [[ir_leds.ring]]                 # `count` LEDs on a circle
//! centre_mm = [0.0, 0.0, -12.65]
//! radius_mm = 300.0
//! normal = [0.0, 0.0, 1.0]         # optional: the circle's axis (the plate normal)
//! count = 24
//! channel = 1
//! ```
//!
//! Positions are in the plate frame (mm): LEDs light the target, so they stand on its side of
//! the plate (z under the plate's lower face). Without `[ir_leds]` the simulation uses its
//! default, four bars beside the plate (`simrig::IrLeds::beside_plate`), which the built-in rigs
//! state explicitly.

use geometry::{GeometryError, Plate};
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// The most LEDs in one bar or ring.
pub const MAX_LEDS: usize = 1000;
/// The most LEDs in all (each one is a shadow ray per lit point in the simulation).
pub const MAX_TOTAL_LEDS: usize = 10_000;
/// Bars an LED board drives (`docs/ir-leds-protocol.md`: 1 to 16).
pub const MAX_CHANNELS: usize = 16;
/// The beam exponent when no half-angle is given: `cos^1.5`, a half-power half-angle of 51 deg.
pub const DEFAULT_BEAM_EXPONENT: f64 = 1.5;

/// `[ir_leds]`: the rig's IR LEDs.
#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct IrLedsSpec {
    /// Straight bars.
    #[serde(default)]
    pub bar: Vec<LedBar>,
    /// Rings.
    #[serde(default)]
    pub ring: Vec<LedRing>,
}

/// The settings every LED group shares (a bar's or ring's `count`, `channel`, `power`,
/// `half_angle_deg`, `aim_mm`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LedBeam {
    /// LEDs in the group.
    pub count: usize,
    /// The LED board's bar that drives the group (one PWM channel).
    pub channel: usize,
    /// The group's radiant power relative to one bar of the paper rig (spread over its LEDs).
    pub power: f64,
    /// Each LED's half-power half-angle (degrees); a `cos^1.5` beam when absent.
    pub half_angle_deg: Option<f64>,
    /// Where the LEDs point (plate frame, mm); the target's centre when absent.
    pub aim_mm: Option<[f64; 3]>,
}

fn one() -> f64 {
    1.0
}

fn optional_array<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<[f64; 3]>, D::Error> {
    geometry::exact::array(d).map(Some)
}

// `LedBar` and `LedRing` repeat the shared keys rather than flatten a `LedBeam` into both:
// with `#[serde(flatten)]` the file's errors lose their key (`invalid length 2` at the
// `[[ir_leds.bar]]` header instead of at `aim_mm`), and `deny_unknown_fields` stops working.

/// A straight bar: `count` LEDs at the centres of `count` equal parts of `from_mm .. to_mm`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LedBar {
    /// One end (plate frame, mm).
    #[serde(deserialize_with = "geometry::exact::array")]
    pub from_mm: [f64; 3],
    /// The other end.
    #[serde(deserialize_with = "geometry::exact::array")]
    pub to_mm: [f64; 3],
    /// LEDs in the group.
    pub count: usize,
    /// The LED board's bar that drives the group (one PWM channel).
    #[serde(default)]
    pub channel: usize,
    /// The group's radiant power relative to one bar of the paper rig (spread over its LEDs).
    #[serde(default = "one")]
    pub power: f64,
    /// Each LED's half-power half-angle (degrees); a `cos^1.5` beam when absent.
    #[serde(default)]
    pub half_angle_deg: Option<f64>,
    /// Where the LEDs point (plate frame, mm); the target's centre when absent.
    #[serde(default, deserialize_with = "optional_array")]
    pub aim_mm: Option<[f64; 3]>,
}

/// A ring: `count` LEDs evenly on a circle of `radius_mm` around `centre_mm`, in the plane
/// normal to `normal`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LedRing {
    /// The circle's centre (plate frame, mm).
    #[serde(deserialize_with = "geometry::exact::array")]
    pub centre_mm: [f64; 3],
    /// Its radius (mm).
    pub radius_mm: f64,
    /// Its axis (the plate normal when absent).
    #[serde(default = "plate_normal", deserialize_with = "geometry::exact::array")]
    pub normal: [f64; 3],
    /// LEDs in the group.
    pub count: usize,
    /// The LED board's bar that drives the group (one PWM channel).
    #[serde(default)]
    pub channel: usize,
    /// The group's radiant power relative to one bar of the paper rig (spread over its LEDs).
    #[serde(default = "one")]
    pub power: f64,
    /// Each LED's half-power half-angle (degrees); a `cos^1.5` beam when absent.
    #[serde(default)]
    pub half_angle_deg: Option<f64>,
    /// Where the LEDs point (plate frame, mm); the target's centre when absent.
    #[serde(default, deserialize_with = "optional_array")]
    pub aim_mm: Option<[f64; 3]>,
}

fn plate_normal() -> [f64; 3] {
    [0.0, 0.0, 1.0]
}

/// One LED as a group places it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlacedLed {
    /// Position (plate frame, mm).
    pub position: DVec3,
    /// Where it points, when the group says.
    pub aim: Option<DVec3>,
    /// Its share of the group's power (the group's `power / count`).
    pub power: f64,
    /// Its beam exponent (`cos^e`).
    pub exponent: f64,
    /// The board bar that drives it.
    pub channel: usize,
}

macro_rules! beam_of {
    ($group:ty) => {
        impl $group {
            /// Its count, channel, power, beam and aim.
            pub fn beam(&self) -> LedBeam {
                LedBeam {
                    count: self.count,
                    channel: self.channel,
                    power: self.power,
                    half_angle_deg: self.half_angle_deg,
                    aim_mm: self.aim_mm,
                }
            }
        }
    };
}
beam_of!(LedBar);
beam_of!(LedRing);

impl LedBeam {
    fn validate(&self, key: &str) -> Result<(), GeometryError> {
        let bad = |field: &str, value: String, fix: String| GeometryError::InvalidValue {
            field: format!("{key}.{field}"),
            value,
            fix,
        };
        if !(1..=MAX_LEDS).contains(&self.count) {
            return Err(bad("count", self.count.to_string(), format!("give 1 to {MAX_LEDS} LEDs")));
        }
        if self.channel >= MAX_CHANNELS {
            return Err(bad(
                "channel",
                self.channel.to_string(),
                format!("an LED board drives bars 0 to {}", MAX_CHANNELS - 1),
            ));
        }
        if !(self.power.is_finite() && self.power > 0.0 && self.power <= 100.0) {
            return Err(bad(
                "power",
                format!("{:?}", self.power),
                "a relative power above 0 and at most 100 (1 is one bar of the paper rig)".into(),
            ));
        }
        if let Some(a) = self.half_angle_deg
            && !(a.is_finite() && a > 1.0 && a < 89.0)
        {
            return Err(bad(
                "half_angle_deg",
                format!("{a:?}"),
                "the LED's half-power half-angle in degrees, above 1 and under 89 (its datasheet's viewing angle halved)".into(),
            ));
        }
        if let Some(p) = self.aim_mm {
            finite_point(&format!("{key}.aim_mm"), p)?;
        }
        Ok(())
    }

    /// The beam exponent `e` of `cos^e` whose half-power half-angle is `half_angle_deg`.
    pub fn exponent(&self) -> f64 {
        match self.half_angle_deg {
            Some(a) => 0.5f64.ln() / a.to_radians().cos().ln(),
            None => DEFAULT_BEAM_EXPONENT,
        }
    }

    fn led(&self, position: DVec3) -> PlacedLed {
        PlacedLed {
            position,
            aim: self.aim_mm.map(DVec3::from_array),
            power: self.power / self.count as f64,
            exponent: self.exponent(),
            channel: self.channel,
        }
    }
}

fn finite_point(field: &str, p: [f64; 3]) -> Result<DVec3, GeometryError> {
    let v = DVec3::from_array(p);
    if !v.is_finite() || v.abs().max_element() > geometry::MAX_DISTANCE_MM {
        return Err(GeometryError::InvalidValue {
            field: field.into(),
            value: format!("{p:?}"),
            fix: format!("a point in the plate frame, in mm, within {} mm of the plate", geometry::MAX_DISTANCE_MM),
        });
    }
    Ok(v)
}

/// An LED must stand on the target's side of the plate, under its lower face.
fn under_plate(field: &str, p: DVec3, plate: &Plate) -> Result<(), GeometryError> {
    let face = -0.5 * plate.thickness_mm;
    if p.z >= face {
        return Err(GeometryError::InvalidValue {
            field: field.into(),
            value: format!("{:?}", p.to_array()),
            fix: format!(
                "IR LEDs light the target, so they stand on its side of the plate: z under the plate's lower face (z = {face} mm)"
            ),
        });
    }
    Ok(())
}

impl IrLedsSpec {
    /// How many of the LED board's channels the groups use: one past the highest `channel`.
    pub fn channels(&self) -> usize {
        self.bar.iter().map(|b| b.channel).chain(self.ring.iter().map(|r| r.channel)).max().map_or(0, |c| c + 1)
    }

    /// Check every group against `plate` (errors name `ir_leds.bar[K].field`).
    pub fn validate(&self, plate: &Plate) -> Result<(), GeometryError> {
        if self.bar.is_empty() && self.ring.is_empty() {
            return Err(GeometryError::InvalidValue {
                field: "ir_leds".into(),
                value: "no [[ir_leds.bar]] and no [[ir_leds.ring]]".into(),
                fix: "give at least one bar or ring, or leave [ir_leds] out for the default four bars".into(),
            });
        }
        let total: usize =
            self.bar.iter().map(|b| b.count.min(MAX_LEDS)).chain(self.ring.iter().map(|r| r.count.min(MAX_LEDS))).sum();
        if total > MAX_TOTAL_LEDS {
            return Err(GeometryError::InvalidValue {
                field: "ir_leds".into(),
                value: format!("{total} LEDs in {} groups", self.bar.len() + self.ring.len()),
                fix: format!("at most {MAX_TOTAL_LEDS} LEDs in all"),
            });
        }
        for (k, b) in self.bar.iter().enumerate() {
            let key = format!("ir_leds.bar[{k}]");
            b.beam().validate(&key)?;
            let (from, to) =
                (finite_point(&format!("{key}.from_mm"), b.from_mm)?, finite_point(&format!("{key}.to_mm"), b.to_mm)?);
            if b.count > 1 && (to - from).length() < 1.0 {
                return Err(GeometryError::InvalidValue {
                    field: format!("{key}.to_mm"),
                    value: format!("{:?}", b.to_mm),
                    fix: "a bar of several LEDs needs its ends at least 1 mm apart".into(),
                });
            }
            under_plate(&format!("{key}.from_mm"), from, plate)?;
            under_plate(&format!("{key}.to_mm"), to, plate)?;
        }
        for (k, r) in self.ring.iter().enumerate() {
            let key = format!("ir_leds.ring[{k}]");
            r.beam().validate(&key)?;
            let c = finite_point(&format!("{key}.centre_mm"), r.centre_mm)?;
            if !(r.radius_mm.is_finite() && r.radius_mm > 0.0 && r.radius_mm <= geometry::MAX_DISTANCE_MM) {
                return Err(GeometryError::InvalidValue {
                    field: format!("{key}.radius_mm"),
                    value: format!("{:?}", r.radius_mm),
                    fix: format!("a radius above 0 and at most {} mm", geometry::MAX_DISTANCE_MM),
                });
            }
            let n = DVec3::from_array(r.normal);
            if !(n.is_finite() && n.length() > 1e-9) {
                return Err(GeometryError::InvalidValue {
                    field: format!("{key}.normal"),
                    value: format!("{:?}", r.normal),
                    fix: "the ring's axis, a non-zero vector ([0, 0, 1]: the plate normal)".into(),
                });
            }
            // The circle's lowest and highest points must both be under the plate.
            let n = n.normalize();
            let reach = r.radius_mm * (1.0 - n.z * n.z).max(0.0).sqrt();
            under_plate(&format!("{key}.centre_mm"), c + DVec3::Z * reach, plate)?;
        }
        Ok(())
    }

    /// Every LED of every group, bars first, in file order.
    pub fn leds(&self) -> Vec<PlacedLed> {
        let mut out = Vec::new();
        for b in &self.bar {
            let (from, to) = (DVec3::from_array(b.from_mm), DVec3::from_array(b.to_mm));
            let (beam, n) = (b.beam(), b.count);
            for i in 0..n {
                let f = (i as f64 + 0.5) / n as f64;
                out.push(beam.led(from + (to - from) * f));
            }
        }
        for r in &self.ring {
            let c = DVec3::from_array(r.centre_mm);
            let n = DVec3::from_array(r.normal).normalize();
            let u = n.any_orthonormal_vector();
            let v = n.cross(u);
            let (beam, count) = (r.beam(), r.count);
            for i in 0..count {
                let a = std::f64::consts::TAU * (i as f64 + 0.5) / count as f64;
                out.push(beam.led(c + r.radius_mm * (a.cos() * u + a.sin() * v)));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<IrLedsSpec, String> {
        let spec: IrLedsSpec = toml::from_str(text).map_err(|e| e.to_string())?;
        spec.validate(&Plate::default()).map_err(|e| e.to_string())?;
        Ok(spec)
    }

    #[test]
    fn a_bar_spreads_its_leds_evenly_and_a_ring_keeps_them_on_its_circle() {
        let spec = parse(
            "[[bar]]\nfrom_mm = [-100, -300, -20]\nto_mm = [100, -300, -20]\ncount = 4\nchannel = 2\npower = 2\n\
             [[ring]]\ncentre_mm = [0, 0, -50]\nradius_mm = 250\ncount = 8\nhalf_angle_deg = 60\n",
        )
        .unwrap();
        let leds = spec.leds();
        assert_eq!(leds.len(), 12);
        let xs: Vec<f64> = leds[..4].iter().map(|l| l.position.x).collect();
        assert_eq!(xs, [-75.0, -25.0, 25.0, 75.0]);
        assert!(leds[..4].iter().all(|l| l.channel == 2 && l.power == 0.5 && l.exponent == DEFAULT_BEAM_EXPONENT));
        for l in &leds[4..] {
            let d = l.position - DVec3::new(0.0, 0.0, -50.0);
            assert!((d.length() - 250.0).abs() < 1e-9 && d.z.abs() < 1e-9, "{d:?}");
            // cos(60 deg)^e = 1/2.
            assert!((60f64.to_radians().cos().powf(l.exponent) - 0.5).abs() < 1e-12);
            assert_eq!(l.channel, 0);
        }
        // Evenly round the circle: the ring's LEDs sum to its centre.
        let sum: DVec3 = leds[4..].iter().map(|l| l.position).sum();
        assert!((sum / 8.0 - DVec3::new(0.0, 0.0, -50.0)).length() < 1e-9);
    }

    #[test]
    fn bad_leds_name_the_key_and_the_fix() {
        let bar =
            |extra: &str| format!("[[bar]]\nfrom_mm = [-100, -300, -20]\nto_mm = [100, -300, -20]\ncount = 4\n{extra}");
        for (text, needle) in [
            (bar("channel = 16\n"), "ir_leds.bar[0].channel"),
            (bar("power = -1\n"), "ir_leds.bar[0].power"),
            (bar("half_angle_deg = 95\n"), "ir_leds.bar[0].half_angle_deg"),
            (bar("aim_mm = [0, 0]\n"), "aim_mm"),
            (bar("colour = 850\n"), "colour"),
            (bar("").replace("count = 4", "count = 0"), "ir_leds.bar[0].count"),
            (bar("").replace("-300, -20]\nto", "-300, 20]\nto"), "ir_leds.bar[0].from_mm"),
            (bar("").replace("[100, -300, -20]", "[-100, -300, -20]"), "at least 1 mm apart"),
            (
                "[[ring]]\ncentre_mm = [0, 0, -20]\nradius_mm = 100\nnormal = [1, 0, 0]\ncount = 3\n".into(),
                "ring[0].centre_mm",
            ),
            ("[[ring]]\ncentre_mm = [0, 0, -20]\nradius_mm = 0\ncount = 3\n".into(), "ring[0].radius_mm"),
            (String::new(), "no [[ir_leds.bar]]"),
            (bar("").replace("count = 4", "count = 1000").repeat(11), "at most 10000 LEDs in all"),
        ] {
            let e = parse(&text).unwrap_err();
            assert!(e.contains(needle), "expected {needle:?} in {e:?}");
        }
    }
}
