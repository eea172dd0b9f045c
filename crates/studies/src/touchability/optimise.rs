//! The placement search of `shadowless touchability --optimise`: which IR cameras (at most a
//! given number) and which IR LEDs, among stated candidates within stated mounting limits,
//! make the most of each segment touchable.
//!
//! The candidates, and the mounting limits they keep:
//! - **Cameras**: the rig's first IR camera (or the default one, `rig::default_ir_camera`,
//!   which stands beside the projector) and that camera turned about the plate normal through
//!   the point it looks at, in steps of 45 deg, at the same height, distance and lens; and the
//!   rig's other cameras. A candidate must stand outside the plate's footprint by 40 mm (so it
//!   blocks no light between the proxy and the plate) and at least 25 deg in azimuth off the
//!   default projector (out of its beam); the others are dropped, and the report says so.
//! - **LEDs**: the rig's own (`[ir_leds]`, or the default bars beside the plate); the default
//!   bars with three rings of 24 LEDs around the target at 20, 50 and 80 % of its height; and
//!   the same rings 60 mm wider. Each ring's radius clears the volume the plate's light crosses
//!   on its way to the target (every segment from a plate corner to a corner of the target's
//!   lower bounding face, at the ring's height) by 10 mm, so the LEDs cast no shadow of their
//!   own into the shadowless light.
//!
//! Each camera candidate is mapped once per LED option ([`super::MapCamera::map`]), with the
//! settings' noisy frames but one render (`Touchability::renders` is for the map of the rig
//! found, which the command makes after the search); a set of
//! cameras then takes, per point, the class its cameras' margins give together, so every set
//! of up to `max_cameras` candidates is scored without simulating it again. The score is the
//! least touchable share over the segments, then their mean, then fewer cameras, then the
//! LED option listed first.

use std::path::Path;

use glam::{DVec2, DVec3};
use optics::Progress;
use reports::{CameraMargin, PlacementCandidate, PlacementReport, PlacementTried, TouchClass};
use rig::{IrCameraSpec, IrLedsSpec, LedBar, LedRing};
use touch::DetectorConfig;

use super::{Grid, MapCamera, TouchMap, Touchability, class_of, load_segments, segment_areas};
use crate::{Result, StudyError};

/// How far outside the plate's footprint a camera must stand (mm).
pub const FOOTPRINT_MARGIN_MM: f64 = 40.0;

/// How far in azimuth (deg) a camera must stand off the default projector.
pub const PROJECTOR_CLEAR_DEG: f64 = 25.0;

/// A found placement: the rig file, its map, and the search's record.
pub struct Placed {
    /// The rig file (TOML) with the chosen `[[ir_camera]]` and `[ir_leds]`.
    pub rig_toml: String,
    /// The map of the chosen rig (from the search's own frames).
    pub map: TouchMap,
    /// What was tried and found.
    pub report: PlacementReport,
    /// Where some candidate camera under some LED option makes a touch touchable
    /// ([`TouchClass::Touchable`]) and where none does ([`TouchClass::NoEdge`], or no hand pose):
    /// what no placement tried reaches, as a map.
    pub reachable: TouchMap,
}

/// The camera candidates of `rig` with why any were dropped.
fn camera_candidates(rig: &rig::Rig, scene: &optics::Scene) -> Result<(Vec<IrCameraSpec>, Vec<String>)> {
    let proxy = geometry::proxy_of(scene.target());
    let first = match &rig.ir_camera {
        Some(spec) => *spec,
        None => {
            let pin = rig::default_ir_camera(&proxy, &rig.plate)?;
            let (_, centre) = rig::default_viewpoint(&proxy)?;
            let hfov = 2.0 * (0.5 * pin.width as f64 / pin.fx).atan();
            IrCameraSpec {
                position_mm: pin.position.to_array(),
                look_at_mm: centre.to_array(),
                hfov_deg: hfov.to_degrees(),
                resolution: [pin.width, pin.height],
            }
        }
    };
    let (projector, _) = rig::default_viewpoint(&proxy)?;
    let centre = DVec3::from_array(first.look_at_mm);
    let p0 = DVec3::from_array(first.position_mm) - centre;
    let [hx, hy] = rig.plate.half_size().map(|h| h + FOOTPRINT_MARGIN_MM);
    let projector_azimuth = (projector.y - centre.y).atan2(projector.x - centre.x);
    let (mut out, mut dropped) = (Vec::new(), Vec::new());
    let turned = (0..8).map(|k| {
        let (s, c) = (45f64 * k as f64).to_radians().sin_cos();
        let p = centre + DVec3::new(c * p0.x - s * p0.y, s * p0.x + c * p0.y, p0.z);
        (format!("turned {} deg", 45 * k), IrCameraSpec { position_mm: p.to_array(), ..first })
    });
    let extra = rig.extra_ir_cameras.iter().enumerate().map(|(k, s)| (format!("the rig's camera {}", k + 1), *s));
    for (what, spec) in turned.chain(extra) {
        let p = DVec3::from_array(spec.position_mm);
        let look = DVec3::from_array(spec.look_at_mm);
        let azimuth = (p.y - look.y).atan2(p.x - look.x);
        let off = ((azimuth - projector_azimuth).to_degrees() + 540.0).rem_euclid(360.0) - 180.0;
        if p.x.abs() < hx && p.y.abs() < hy {
            dropped.push(format!("{what}: inside the plate's footprint (+{FOOTPRINT_MARGIN_MM} mm)"));
        } else if off.abs() < PROJECTOR_CLEAR_DEG {
            dropped.push(format!("{what}: {off:.0} deg off the projector's azimuth, in its beam"));
        } else if out.iter().any(|s: &IrCameraSpec| (DVec3::from_array(s.position_mm) - p).length() < 1.0) {
            // The same place twice (a rig camera where a turned one stands).
        } else {
            out.push(spec);
        }
    }
    Ok((out, dropped))
}

/// The default bars beside `plate` as rig-file groups (`simrig::IrLeds::beside_plate`'s).
fn default_bars(plate: &geometry::Plate) -> Vec<LedBar> {
    let [hx, hy] = plate.half_size();
    let z = -0.5 * plate.thickness_mm - 10.0;
    let bar = |from: [f64; 3], to: [f64; 3], channel| LedBar {
        from_mm: from,
        to_mm: to,
        count: simrig::LEDS_PER_ARRAY,
        channel,
        power: 1.0,
        half_angle_deg: None,
        aim_mm: None,
    };
    vec![
        bar([-hx, -hy - 20.0, z], [hx, -hy - 20.0, z], 0),
        bar([-hx, hy + 20.0, z], [hx, hy + 20.0, z], 1),
        bar([-hx - 20.0, -hy, z], [-hx - 20.0, hy, z], 2),
        bar([hx + 20.0, -hy, z], [hx + 20.0, hy, z], 3),
    ]
}

/// The radius at height `z` (target side) that clears, by 10 mm, every segment from a plate
/// corner to a corner of the target's lower bounding face, around `axis` (across the plate).
fn ring_clearance(plate: &geometry::Plate, bb: &geometry::Aabb, axis: DVec2, z: f64) -> f64 {
    let [hx, hy] = plate.half_size();
    let s = (z / bb.min.z).clamp(0.0, 1.0);
    let mut r: f64 = 0.0;
    for q in [DVec2::new(-hx, -hy), DVec2::new(hx, -hy), DVec2::new(-hx, hy), DVec2::new(hx, hy)] {
        for t in [
            DVec2::new(bb.min.x, bb.min.y),
            DVec2::new(bb.max.x, bb.min.y),
            DVec2::new(bb.min.x, bb.max.y),
            DVec2::new(bb.max.x, bb.max.y),
        ] {
            r = r.max((q + (t - q) * s - axis).length());
        }
    }
    r + 10.0
}

/// The LED options: the rig's own, then the default bars with three rings around the target,
/// then the same rings 60 mm wider.
fn led_options(rig: &rig::Rig, scene: &optics::Scene) -> Result<Vec<(String, IrLedsSpec)>> {
    let own = rig.ir_leds.clone().unwrap_or(IrLedsSpec { bar: default_bars(&rig.plate), ring: Vec::new() });
    let bb = scene.target().aabb().ok_or_else(|| StudyError::Unsuitable {
        rig: rig.name.clone(),
        reason: "the target has no triangles".into(),
    })?;
    let axis = DVec2::new(bb.center().x, bb.center().y);
    let rings = |extra: f64| -> Vec<LedRing> {
        [0.2, 0.5, 0.8]
            .iter()
            .enumerate()
            .map(|(k, f)| {
                let z = bb.min.z + f * (bb.max.z - bb.min.z);
                LedRing {
                    centre_mm: [axis.x, axis.y, z],
                    radius_mm: ring_clearance(&rig.plate, &bb, axis, z) + extra,
                    normal: [0.0, 0.0, 1.0],
                    count: 24,
                    channel: 4 + k,
                    power: 1.0,
                    half_angle_deg: None,
                    aim_mm: None,
                }
            })
            .collect()
    };
    Ok(vec![
        ("the rig's own".to_owned(), own),
        ("bars and three rings".to_owned(), IrLedsSpec { bar: default_bars(&rig.plate), ring: rings(0.0) }),
        (
            "bars and three rings 60 mm wider".to_owned(),
            IrLedsSpec { bar: default_bars(&rig.plate), ring: rings(60.0) },
        ),
    ])
}

/// Every set of 1 to `max` of `n` items, smallest first.
fn subsets(n: usize, max: usize) -> Vec<Vec<usize>> {
    let mut out: Vec<Vec<usize>> = Vec::new();
    for size in 1..=max.min(n) {
        let mut pick: Vec<usize> = (0..size).collect();
        loop {
            out.push(pick.clone());
            // The next combination in lexicographic order.
            let Some(i) = (0..size).rev().find(|&i| pick[i] < n - size + i) else { break };
            pick[i] += 1;
            for j in i + 1..size {
                pick[j] = pick[j - 1] + 1;
            }
        }
    }
    out
}

/// Search the placements of rig `spec` for at most `max_cameras` IR cameras, with `settings`
/// (its grid step, gather and seed) and detector `config`.
pub fn optimise(
    spec: &str,
    settings: &Touchability,
    config: &DetectorConfig,
    max_cameras: usize,
    progress: &dyn Progress,
) -> Result<Placed> {
    settings.validate()?;
    if !(1..=rig::MAX_IR_CAMERAS).contains(&max_cameras) {
        return Err(StudyError::InvalidValue {
            field: "max_cameras".into(),
            value: max_cameras.to_string(),
            fix: format!("1 to {} IR cameras", rig::MAX_IR_CAMERAS),
        });
    }
    let started = std::time::Instant::now();
    let flux = simrig::TOUCH_FLUX;
    let (rig, scene) = simrig::prepare_scene(spec, None, &flux)?;
    let segment_map = load_segments(settings, &scene)?;
    let grid = Grid::of(&scene, settings.step_mm, &rig.name)?;
    let (cameras, dropped) = camera_candidates(&rig, &scene)?;
    let leds = led_options(&rig, &scene)?;
    progress.start((grid.points.len() * cameras.len() * leds.len()) as u64);
    // margins[l][c][k]: LED option l, camera candidate c, grid point k.
    let mut margins: Vec<Vec<Vec<Option<CameraMargin>>>> = Vec::new();
    let mut dropped = dropped;
    for (name, led) in &leds {
        let variant = rig::Rig { ir_leds: Some(led.clone()), ..rig.clone() };
        let mut per_camera = Vec::new();
        for (c, cam) in cameras.iter().enumerate() {
            // A candidate whose background the detector cannot use (no lit proxy in view)
            // sees nothing here: it stays in the search with no point seen.
            match MapCamera::new(&scene, &variant, Some(cam), c, settings, config) {
                Ok(mut camera) => per_camera.push(camera.map(c, &grid, progress)?),
                Err(StudyError::Touch(e)) => {
                    dropped.push(format!("candidate {c} with LEDs {name} sees nothing usable: {e}"));
                    progress.advance(grid.points.len() as u64);
                    per_camera.push(vec![None; grid.points.len()]);
                }
                Err(e) => return Err(e),
            }
        }
        margins.push(per_camera);
    }
    // Every set of cameras under every LED option, scored from the margins.
    let names: Vec<String> = segment_map.as_ref().map_or_else(|| vec!["target".to_owned()], |m| m.segments().to_vec());
    let mut tried = Vec::new();
    for (l, per_camera) in margins.iter().enumerate() {
        for set in subsets(cameras.len(), max_cameras) {
            let chosen: Vec<Vec<Option<CameraMargin>>> = set.iter().map(|&c| per_camera[c].clone()).collect();
            let points = grid.assemble(&chosen, segment_map.as_ref());
            let shares: Vec<f64> = segment_areas(scene.target(), segment_map.as_ref(), &points)
                .iter()
                .map(|s| if s.touchable_fraction.is_finite() { s.touchable_fraction } else { 0.0 })
                .collect();
            let least = shares.iter().copied().fold(f64::INFINITY, f64::min);
            let mean = shares.iter().sum::<f64>() / shares.len().max(1) as f64;
            tried.push(PlacementTried { cameras: set, leds: l, touchable_fraction: shares, least, mean });
        }
    }
    let better = |a: &PlacementTried, b: &PlacementTried| {
        (a.least, a.mean, std::cmp::Reverse(a.cameras.len()), std::cmp::Reverse(a.leds))
            .partial_cmp(&(b.least, b.mean, std::cmp::Reverse(b.cameras.len()), std::cmp::Reverse(b.leds)))
            .unwrap_or(std::cmp::Ordering::Equal)
    };
    let best = (0..tried.len()).max_by(|&a, &b| better(&tried[a], &tried[b])).unwrap_or(0);
    let choice = tried[best].clone();
    // The chosen rig's map, from the search's own margins.
    let chosen: Vec<Vec<Option<CameraMargin>>> =
        choice.cameras.iter().map(|&c| margins[choice.leds][c].clone()).collect();
    let points = grid.assemble(&chosen, segment_map.as_ref());
    let specs: Vec<IrCameraSpec> = choice.cameras.iter().map(|&c| cameras[c]).collect();
    let led = leds[choice.leds].1.clone();
    let count = led.leds().len();
    let name = format!("{}-optimised", rig.name);
    let mut map = TouchMap::new(
        &scene,
        &name,
        settings,
        segment_map.as_ref(),
        points,
        specs.iter().map(|s| s.position_mm).collect(),
        count,
    );
    map.report.map_seconds = started.elapsed().as_secs_f64();
    // What no candidate makes touchable: per segment, the share of what the plate sees where
    // no camera under any LED option finds the touch without also finding the hover or a
    // second touch.
    let union: Vec<reports::TouchPoint> = grid
        .assemble(&[], segment_map.as_ref())
        .into_iter()
        .enumerate()
        .map(|(k, mut p)| {
            // One camera alone, classed as the map classes a point.
            let any = margins
                .iter()
                .flatten()
                .any(|m| m[k].is_some_and(|m| class_of(std::slice::from_ref(&m)) == TouchClass::Touchable));
            if grid.hands[k].is_some() {
                p.class = if any { TouchClass::Touchable } else { TouchClass::NoEdge };
            }
            p
        })
        .collect();
    let reached: Vec<(String, f64)> = segment_areas(scene.target(), segment_map.as_ref(), &union)
        .into_iter()
        .map(|s| (s.segment, if s.touchable_fraction.is_finite() { s.touchable_fraction } else { 0.0 }))
        .collect();
    let reachable = TouchMap::new(
        &scene,
        &format!("{} (any candidate)", rig.name),
        settings,
        segment_map.as_ref(),
        union,
        Vec::new(),
        0,
    );
    let rig_toml = rig_file(spec, &rig, &name, &specs, &led, &choice, &names)?;
    let report = PlacementReport {
        rig: rig.name.clone(),
        found: name,
        max_cameras,
        cameras: cameras
            .iter()
            .map(|s| PlacementCandidate { position_mm: s.position_mm, look_at_mm: s.look_at_mm })
            .collect(),
        cameras_dropped: dropped,
        led_options: leds.iter().map(|(n, l)| (n.clone(), l.leds().len())).collect(),
        tried,
        chosen: best,
        segments: names,
        touchable_by_some_candidate: reached,
        seconds: started.elapsed().as_secs_f64(),
    };
    Ok(Placed { rig_toml, map, report, reachable })
}

/// The rig file of the found placement: the original rig's text with its `[[ir_camera]]` and
/// `[ir_leds]` replaced, renamed, a relative target mesh made absolute, and read back to check.
fn rig_file(
    spec: &str,
    rig: &rig::Rig,
    name: &str,
    cameras: &[IrCameraSpec],
    leds: &IrLedsSpec,
    choice: &PlacementTried,
    segments: &[String],
) -> Result<String> {
    let text = match fixtures::rig_text(spec).filter(|_| !Path::new(spec).is_file()) {
        Some(t) => t.to_owned(),
        None => std::fs::read_to_string(spec).map_err(|e| StudyError::InvalidValue {
            field: "rig".into(),
            value: spec.into(),
            fix: format!("cannot be read again ({e})"),
        })?,
    };
    let bad =
        |e: String| StudyError::Unsuitable { rig: rig.name.clone(), reason: format!("writing the rig file: {e}") };
    let mut table: toml::Table = toml::from_str(&text).map_err(|e| bad(e.to_string()))?;
    table.insert("name".into(), toml::Value::String(name.to_owned()));
    table.remove("ir_camera");
    table.remove("ir_leds");
    if let (rig::TargetSource::Mesh(path), Some(toml::Value::Table(target))) = (&rig.target, table.get_mut("target")) {
        let absolute = std::path::absolute(path).unwrap_or_else(|_| path.clone());
        target.insert("mesh".into(), toml::Value::String(absolute.display().to_string()));
    }
    let cams: Vec<toml::Value> =
        cameras.iter().map(|c| toml::Value::try_from(c).map_err(|e| bad(e.to_string()))).collect::<Result<_>>()?;
    table.insert("ir_camera".into(), toml::Value::Array(cams));
    table.insert("ir_leds".into(), toml::Value::try_from(leds).map_err(|e| bad(e.to_string()))?);
    let shares: Vec<String> =
        segments.iter().zip(&choice.touchable_fraction).map(|(s, f)| format!("{s} {:.0} %", 100.0 * f)).collect();
    let out = format!(
        "# Found by `shadowless touchability --optimise` from rig {} ({} IR camera(s) at most).\n\
         # Touchable share of what the plate sees, on the search's map: {}.\n{}",
        rig.name,
        cameras.len().max(1),
        shares.join(", "),
        toml::to_string(&table).map_err(|e| bad(e.to_string()))?
    );
    rig::Rig::parse(&out, name, None)?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subsets_are_every_combination_up_to_the_size() {
        assert_eq!(subsets(3, 2), vec![vec![0], vec![1], vec![2], vec![0, 1], vec![0, 2], vec![1, 2]]);
        assert_eq!(subsets(4, 4).len(), 4 + 6 + 4 + 1);
        assert_eq!(subsets(2, 5).len(), 3, "no set larger than the candidates");
    }

    #[test]
    fn a_ring_clears_the_light_from_every_plate_corner_to_the_target() {
        let plate = geometry::Plate::default();
        let bb = geometry::Aabb { min: DVec3::new(-50.0, -50.0, -350.0), max: DVec3::new(50.0, 50.0, -250.0) };
        let axis = DVec2::ZERO;
        // At the target's base the light converges onto the base's corners: 50 sqrt 2 + 10.
        let r = ring_clearance(&plate, &bb, axis, -350.0);
        assert!((r - (50.0 * 2f64.sqrt() + 10.0)).abs() < 1e-9, "{r}");
        // Higher up, nearer the plate, the cone is wider, and every segment's point at that
        // height lies inside the radius.
        let z = -280.0;
        let r = ring_clearance(&plate, &bb, axis, z);
        let [hx, hy] = plate.half_size();
        let s = z / bb.min.z;
        for q in [DVec2::new(hx, hy), DVec2::new(-hx, hy)] {
            for t in [DVec2::new(50.0, 50.0), DVec2::new(-50.0, -50.0)] {
                assert!((q + (t - q) * s).length() < r);
            }
        }
        assert!(r > ring_clearance(&plate, &bb, axis, -350.0));
    }
}
