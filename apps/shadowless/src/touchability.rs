//! `shadowless touchability`: the touch map of a rig ([`studies::touchability`], where the
//! judgement is described): `touchability.json` (per segment the touchable share of what the
//! plate sees, every map point's margins, the check against touch-eval's frames), the target
//! coloured by class (`touchability.obj`, vertex colours) and a picture of it
//! (`touchability.png`: the target as the default viewer sees it, beside its view from the plate).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use geometry::{Pinhole, RayCaster};
use glam::{DVec2, DVec3};
use rayon::prelude::*;
use reports::TouchClass;
use touch::DetectorConfig;

/// Arguments of `shadowless touchability`.
#[derive(clap::Args)]
pub struct Args {
    /// Rig file (TOML) or built-in rig name.
    #[arg(long, default_value = "bunny-two-cameras")]
    rig: String,
    /// A segment map of the target (JSON, e.g. fixtures/segments/bunny.json): the touchable
    /// share is reported per segment; the whole target is one segment without it.
    #[arg(long)]
    segments: Option<PathBuf>,
    /// The map's grid step across the plate (mm).
    #[arg(long, default_value_t = 5.0)]
    step_mm: f64,
    /// Points a segment checked on full simulated frames with camera noise (touch-eval's points
    /// and hands); 0 skips the check.
    #[arg(long, default_value_t = 4)]
    check_per_segment: usize,
    /// Frames with camera noise the detector also runs on, per hand and camera, besides the
    /// noise-free one (a touch counts where it is found in half of them, a hover or a second
    /// blob where one of them shows it); 0: the noise-free frame alone.
    #[arg(long, default_value_t = studies::NOISY_FRAMES)]
    noisy_frames: usize,
    /// Renders of each camera's frames, each with its own jitter of the plate's samples (and
    /// its own background and noise); per camera the worst counts. The map's time grows with
    /// it. With --optimise, the search renders once and the map of the rig found this often.
    #[arg(long, default_value_t = 1)]
    renders: usize,
    /// The simulated IR cameras' sensor, `ELECTRONS_PER_DN,READ_NOISE_DN` (by default the
    /// paper's camera, 10 and 1 DN): a map for a noisier camera.
    #[arg(long)]
    sim_ir_noise: Option<String>,
    /// Plate samples per side of the IR gather.
    #[arg(long, default_value_t = 12)]
    plate_samples: usize,
    /// Detector settings (TOML, keys of touch::DetectorConfig); the defaults otherwise.
    #[arg(long)]
    detector: Option<PathBuf>,
    /// Seed of the plate integration and the cameras' noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Search the IR cameras and LEDs (studies::optimise: the candidates and mounting limits
    /// are stated there) for the most touchable area per segment, write the rig found
    /// (`rig.toml`) and what was tried (`placement.json`), then map the rig found.
    #[arg(long)]
    optimise: bool,
    /// At most this many IR cameras, with --optimise.
    #[arg(long, default_value_t = 2)]
    max_cameras: usize,
    /// Output folder, written as a whole.
    #[arg(long)]
    out: PathBuf,
}

/// The colour of a class (the touchable ones shaded by margin in [`face_colour`]).
pub fn class_colour(class: TouchClass) -> [u8; 3] {
    match class {
        TouchClass::HiddenFromPlate => [70, 70, 70],
        TouchClass::NoHandPose => [140, 100, 60],
        TouchClass::NotSeen => [120, 140, 200],
        TouchClass::TooDim => [150, 80, 190],
        TouchClass::HoverTaken => [220, 40, 40],
        TouchClass::SecondTouch => [230, 110, 190],
        TouchClass::NoEdge => [240, 160, 40],
        TouchClass::NoisyEdge => [245, 215, 120],
        TouchClass::Touchable => [40, 190, 70],
    }
}

/// A face's colour: its class's, the touchable ones darker green the more their edge clears
/// the threshold (margin 1 light, 3 and more dark).
fn face_colour(class: TouchClass, margin: f64) -> [u8; 3] {
    if class != TouchClass::Touchable {
        return class_colour(class);
    }
    let f = ((margin - 1.0) / 2.0).clamp(0.0, 1.0);
    let mix = |a: f64, b: f64| (a + (b - a) * f).round() as u8;
    [mix(150.0, 20.0), mix(230.0, 140.0), mix(150.0, 50.0)]
}

pub fn run(args: &Args) -> Result<ExitCode> {
    let staged = base::StagedDir::new(&args.out).context("--out")?;
    let config = args.detector.as_deref().map(DetectorConfig::load).transpose()?.unwrap_or_default();
    let settings = studies::Touchability {
        step_mm: args.step_mm,
        plate_samples: args.plate_samples,
        seed: args.seed,
        segments: args.segments.clone(),
        check_per_segment: args.check_per_segment,
        noisy_frames: args.noisy_frames,
        renders: args.renders,
        sensor: args
            .sim_ir_noise
            .as_deref()
            .map(base::camera::parse_sensor)
            .transpose()
            .map_err(|e| anyhow::anyhow!("--sim-ir-noise {e}"))?,
    };
    settings.validate()?;
    // The rig and the segment map checked before any work.
    let placed = rig::Rig::load_or_builtin(&args.rig)?.place().with_context(|| format!("--rig {}", args.rig))?;
    if let Some(path) = &args.segments {
        geometry::SegmentMap::load(path, placed.target.triangles.len())
            .with_context(|| format!("--segments {} on --rig {}", path.display(), args.rig))?;
    }
    if !(1..=rig::MAX_IR_CAMERAS).contains(&args.max_cameras) {
        anyhow::bail!("--max-cameras {}: give 1 to {} IR cameras", args.max_cameras, rig::MAX_IR_CAMERAS);
    }
    // With --optimise: the search, its rig file, and then the map of that file.
    let spec = if args.optimise {
        let bar = crate::mask::bar_of(&format!("placement search on {}", args.rig), "point maps");
        let placed = studies::optimise(&args.rig, &settings, &config, args.max_cameras, &bar)?;
        bar.0.finish_and_clear();
        print_search(&placed.report);
        let path = staged.path().join("rig.toml");
        base::write_atomic(&path, |w| w.write_all(placed.rig_toml.as_bytes()))?;
        crate::sink::write_report(&staged.path().join("placement.json"), &placed.report)?;
        // Where no placement tried reaches: green where some candidate makes a touch
        // touchable, orange where none does, brown without a hand pose.
        write_map(&placed.reachable, &staged.path().join("reachable"))?;
        path.display().to_string()
    } else {
        args.rig.clone()
    };
    let bar = crate::mask::bar_of(&format!("touchability {spec}"), "points");
    let map = studies::touchability(&spec, &settings, &config, &bar)?;
    bar.0.finish_and_clear();
    let r = &map.report;
    println!(
        "touchability of rig {}: {} map points {} mm apart, {} IR camera(s), {} IR LEDs ({:.0} s)",
        r.rig,
        r.points.len(),
        r.step_mm,
        r.cameras.len(),
        r.leds,
        r.map_seconds
    );
    for s in &r.segments {
        let share = |c: TouchClass| {
            let a = s.by_class.iter().find(|e| e.0 == c).map_or(0.0, |e| e.1);
            if s.seen_by_plate_mm2 > 0.0 { 100.0 * a / s.seen_by_plate_mm2 + 0.0 } else { 0.0 }
        };
        println!(
            "  {:<10} {:>6.0} mm^2, {:>5.0} seen by the plate: touchable {:>5.1} %; no edge {:.0} %, noisy edge {:.0} %, hover taken {:.0} %, second touch {:.0} %, too dim {:.0} %, not seen by a camera {:.0} %, no hand pose {:.0} %",
            s.segment,
            s.area_mm2,
            s.seen_by_plate_mm2,
            100.0 * s.touchable_fraction + 0.0,
            share(TouchClass::NoEdge),
            share(TouchClass::NoisyEdge),
            share(TouchClass::HoverTaken),
            share(TouchClass::SecondTouch),
            share(TouchClass::TooDim),
            share(TouchClass::NotSeen),
            share(TouchClass::NoHandPose)
        );
        if s.touchable_mm2 <= 0.0 && s.seen_by_plate_mm2 > 0.0 {
            println!("    no part of {} is touchable with this rig's LEDs and cameras", s.segment);
        }
    }
    if let Some(a) = &r.agreement {
        println!(
            "  against touch-eval on {} points (full frames, camera noise): touches with an edge {} found / {} missed, without {} found / {} missed; hovers predicted taken {} reported / {} clean, predicted clean {} reported / {} clean; agreement {:.2}; second touches beside the contact predicted {} reported / {} clean, not predicted {} reported / {} clean",
            r.check.len(),
            a.edge_found,
            a.edge_missed,
            a.no_edge_found,
            a.no_edge_missed,
            a.hover_predicted_reported,
            a.hover_predicted_clean,
            a.hover_clean_reported,
            a.hover_clean_clean,
            a.agreement,
            a.second_predicted_reported,
            a.second_predicted_clean,
            a.second_clean_reported,
            a.second_clean_clean
        );
    }
    write_map(&map, &staged.path().join("touchability"))?;
    crate::sink::write_report(&staged.path().join("touchability.json"), r)?;
    staged.commit().context("--out")?;
    println!(
        "  colours: green touchable (darker: more margin), orange no edge, pale orange noisy edge (found without noise only), red hover taken, pink second touch, purple too dim, blue not seen by a camera, brown no hand pose, dark grey hidden from the plate"
    );
    println!("  wrote {}", args.out.join("touchability.{json,obj,png}").display());
    if args.optimise {
        println!(
            "  wrote {} (the rig found), placement.json and reachable.{{obj,png}} (green: touchable by some candidate)",
            args.out.join("rig.toml").display()
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// `map`'s coloured mesh (`STEM.obj`) and picture (`STEM.png`).
fn write_map(map: &studies::TouchMap, stem: &std::path::Path) -> Result<()> {
    let colours: Vec<[u8; 3]> = map.face_class.iter().zip(&map.face_margin).map(|(c, m)| face_colour(*c, *m)).collect();
    geometry::io::write_obj_face_colours(&map.target, &colours, &stem.with_extension("obj"))?;
    let (w, h, rgb) = picture(map)?;
    base::png::write_rgb8(&stem.with_extension("png"), w, h, &rgb)?;
    Ok(())
}

/// What the search tried, per LED option its best camera set, what it chose, and what no
/// candidate reaches.
fn print_search(p: &reports::PlacementReport) {
    println!(
        "placement search on rig {}: {} camera candidates (at most {} at once), {} LED options, {} placements scored ({:.0} s)",
        p.rig,
        p.cameras.len(),
        p.max_cameras,
        p.led_options.len(),
        p.tried.len(),
        p.seconds
    );
    for d in &p.cameras_dropped {
        println!("  dropped {d}");
    }
    let shares = |f: &[f64]| -> String {
        p.segments.iter().zip(f).map(|(s, f)| format!("{s} {:.0} %", 100.0 * f)).collect::<Vec<_>>().join(", ")
    };
    for (l, (name, count)) in p.led_options.iter().enumerate() {
        let best = p
            .tried
            .iter()
            .filter(|t| t.leds == l)
            .max_by(|a, b| a.least.total_cmp(&b.least).then(a.mean.total_cmp(&b.mean)));
        if let Some(t) = best {
            println!("  LEDs {name} ({count}): best cameras {:?}: {}", t.cameras, shares(&t.touchable_fraction));
        }
    }
    if let Some(t) = p.tried.get(p.chosen) {
        println!(
            "  chosen: cameras {:?} with LEDs {}: {}",
            t.cameras,
            p.led_options.get(t.leds).map_or("?", |l| l.0.as_str()),
            shares(&t.touchable_fraction)
        );
    }
    for (segment, share) in &p.touchable_by_some_candidate {
        if *share < 1.0 {
            println!(
                "  {segment}: {:.0} % of what the plate sees is touchable by no candidate camera under any LED option tried{}",
                100.0 * (1.0 - share),
                if *share <= 0.0 { " (none of it: no placement tried makes it touchable)" } else { "" }
            );
        }
    }
}

/// Width, height and RGB pixels of the picture: the target as the default viewer sees it
/// (left) and as the plate sees it, along its normal (right), 480 x 480 each, each pixel
/// coloured by the map point nearest the surface it sees (dark grey where the plate does not
/// see that surface) and shaded by the angle to the eye.
fn picture(map: &studies::TouchMap) -> Result<(usize, usize, Vec<u8>)> {
    const SIDE: usize = 480;
    let target = &map.target;
    let bb = target.aabb().context("the target has no triangles")?;
    // The default viewer's position, its lens framing the target's bounding sphere.
    let eye = simrig::Viewer::for_target(target, SIDE, SIDE)?.pinhole.position;
    let (centre, radius) = (bb.center(), 0.5 * bb.size().length());
    let fov = 2.0 * (radius / (centre - eye).length()).clamp(0.05, 0.95).asin() * 1.05;
    let up = if (centre - eye).normalize_or_zero().z.abs() > 0.9 { DVec3::Y } else { DVec3::Z };
    let viewer = Pinhole::looking_at(eye, centre, up, SIDE, SIDE, fov)?;
    let caster = RayCaster::new(target);
    let top = bb.max.z + 1.0;
    let shade = |p: DVec3, face: u32, ray: DVec3| -> [u8; 3] {
        let from_plate = caster.first_hit(DVec3::new(p.x, p.y, top), DVec3::NEG_Z, 0.0, f64::INFINITY, None);
        let seen = from_plate.is_some_and(|h| (top - h.t - p.z).abs() < 0.5);
        let colour = match map.at(p).filter(|_| seen) {
            Some(point) => face_colour(point.class, studies::best_touch(point)),
            None => class_colour(TouchClass::HiddenFromPlate),
        };
        let n = target.cross(face as usize).normalize_or(DVec3::Z);
        let lambert = 0.35 + 0.65 * n.dot(-ray).abs();
        colour.map(|c| (f64::from(c) * lambert).round().clamp(0.0, 255.0) as u8)
    };
    let persp = |pin: &Pinhole, x: usize, y: usize| -> [u8; 3] {
        let u = pin.ray(DVec2::new(x as f64 + 0.5, y as f64 + 0.5));
        caster
            .first_hit(pin.position, u, 0.0, f64::INFINITY, None)
            .map_or([255; 3], |h| shade(pin.position + u * h.t, h.triangle, u))
    };
    // From the plate: orthographic along -z over the target's extent (x right, y up).
    let span = bb.size().x.max(bb.size().y) * 1.05;
    let ortho = |x: usize, y: usize| -> [u8; 3] {
        let px = centre.x + (x as f64 + 0.5 - SIDE as f64 / 2.0) / SIDE as f64 * span;
        let py = centre.y - (y as f64 + 0.5 - SIDE as f64 / 2.0) / SIDE as f64 * span;
        caster
            .first_hit(DVec3::new(px, py, top), DVec3::NEG_Z, 0.0, f64::INFINITY, None)
            .map_or([255; 3], |h| shade(DVec3::new(px, py, top - h.t), h.triangle, DVec3::NEG_Z))
    };
    let (w, h) = (2 * SIDE, SIDE);
    let rgb: Vec<u8> = (0..w * h)
        .into_par_iter()
        .flat_map_iter(|i| {
            let (x, y) = (i % w, i / w);
            if x < SIDE { persp(&viewer, x, y) } else { ortho(x - SIDE, y) }
        })
        .collect();
    Ok((w, h, rgb))
}
