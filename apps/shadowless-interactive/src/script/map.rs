//! The session scripted from a touch map ([`map_script`]): touches, hovers, a drag and two
//! fingers where the rig's touch map predicts touch works.

use geometry::{RayCaster, SegmentMap};
use glam::DVec3;
use simrig::{HandScript, ScriptPose};

use super::{EVENT_S, GAP_S, inside_margin, path_stays_on, scripted, surface_under};

/// Map points of one segment this far apart at least (mm) make its two touches and its hover.
const MAP_APART_MM: f64 = 20.0;
/// The shortest drag a map script makes (mm).
pub const DRAG_MIN_MM: f64 = 15.0;
/// The longest drag a map script makes (mm): a finger's stroke across a segment, not a tour.
pub const DRAG_MAX_MM: f64 = 40.0;
/// A segment's touchable points tried as a drag's ends (its first, deepest inside it) and as
/// the two fingers' centre (those nearest its middle), at most, each at least
/// [`CANDIDATE_APART_MM`] from those taken before it: a fine map's thousands of points would
/// make the search slow, and its first 64 would bunch into one patch.
const CANDIDATES: usize = 64;
/// How far apart the candidates are at least (mm): half the shortest drag.
const CANDIDATE_APART_MM: f64 = DRAG_MIN_MM / 2.0;

/// The first [`CANDIDATES`] of `ranked`, each at least [`CANDIDATE_APART_MM`] from those taken.
fn spread(ranked: impl Iterator<Item = DVec3>) -> Vec<DVec3> {
    let mut taken: Vec<DVec3> = Vec::new();
    for p in ranked {
        if taken.len() == CANDIDATES {
            break;
        }
        if taken.iter().all(|q| q.distance(p) >= CANDIDATE_APART_MM) {
            taken.push(p);
        }
    }
    taken
}

/// Whether surface point `q` is touchable on segment `l` by the map's points `mapped` (each its
/// plate point and, if classed touchable, the segment it lands on): the map point nearest it
/// across the plate (the map's grid is laid across the plate), no farther than half a grid
/// cell's diagonal of `step_mm`, is touchable on `l` (a point farther from every map point is
/// not mapped, so not touchable).
fn touchable_near(mapped: &[([f64; 2], Option<u32>)], step_mm: f64, l: u32) -> impl Fn(DVec3) -> bool + Copy + '_ {
    let reach = step_mm * std::f64::consts::FRAC_1_SQRT_2 * 1.01;
    move |q: DVec3| {
        mapped
            .iter()
            .map(|(at, on)| ((at[0] - q.x).hypot(at[1] - q.y), *on))
            .filter(|(d, _)| *d <= reach)
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .is_some_and(|(_, on)| on == Some(l))
    }
}

/// The session for `scene`'s target (placed) and its segments that touches where a touch map
/// of this rig (`shadowless touchability`'s `touchability.json`) predicts a touch works, starting at
/// `start_s`: per segment, two touches and a hover at its map points classed `touchable`, each
/// hand posed as the map posed it ([`HandEvent::clear`](simrig::HandEvent::clear)). The points
/// are the segment's touchable ones, ranked deepest inside the segment first (the default script's margins, so
/// that the locator's few millimetres of error do not carry a touch over the segment's border),
/// then by the strongest edge (the best camera's touch margin): the first, then the first at
/// least [`MAP_APART_MM`] from it, and the hover at the first left that far from both (on a
/// small segment, the first left, else over the first touch: the map found no hover taken at a
/// touchable point). Segments with no touchable point are left out and named in the second
/// value.
///
/// Then a drag and a touch of two fingers at once, as the default script ends, where the map
/// says they work: each surface point takes the class of the map point nearest it across the
/// plate (within half a grid cell's diagonal; farther, none), and the map's touchable points
/// must cover the way.
/// - The drag ([`DRAG_S`](super::DRAG_S), posed clear as its start's touch is:
///   [`HandEvent::clear`](simrig::HandEvent::clear)) goes between two touchable points of one
///   segment [`DRAG_MIN_MM`] to [`DRAG_MAX_MM`] apart (the longest such among its first
///   [`CANDIDATES`]) whose straight path stays on the segment
///   without a step in depth, every millimetre of it touchable, and whose hand, as the session
///   poses it at each 2 mm step, rests on the target nowhere but at the fingertip; on the
///   segment with the most touchable points that has one.
/// - The two fingers go on the segment with the most touchable points that has room for them:
///   at the touchable point nearest its touchable points' middle (of the [`CANDIDATES`]
///   nearest) where both fingertips of the hand the session poses there
///   ([`simrig::script::hand_of`]: 22 mm apart across the arm, the arm from where the touch
///   studies' arm comes) land on touchable points of the segment, each reached from the
///   event's point without a step in depth, the hand resting on the target nowhere else. The
///   map poses one finger; it does not predict a
///   two-finger hand, so this touch tests more than the map says.
///
/// What finds no such place is left out and named in the third value.
///
/// This replays the map's prediction in the live loop: it says what the rig does where the map
/// says touch works, not what it does on the rest of the target (the map's other classes, and
/// `touch-eval`, say that).
pub fn map_script(
    map: &reports::TouchabilityReport,
    rig_name: &str,
    scene: &optics::Scene,
    segments: &SegmentMap,
    start_s: f64,
) -> Result<(HandScript, Vec<String>, Vec<&'static str>), String> {
    let target = scene.target();
    let remap = format!(
        "map this rig: `shadowless touchability --rig {rig_name} --segments S --renders 2` with the session's \
         segment map"
    );
    if map.rig != rig_name {
        return Err(format!("it is a map of rig `{}`, not `{rig_name}`; {remap}", map.rig));
    }
    if !(map.step_mm.is_finite() && map.step_mm > 0.0) {
        return Err(format!("its step_mm is {}, not a grid step in mm; {remap}", map.step_mm));
    }
    let caster = RayCaster::new(target);
    // Every touchable point, on the segment the session's own map gives the face it lands on
    // (the map was made for this target, placed as it is now), with how far inside that
    // segment it lies and its edge.
    let mut per_segment: Vec<Vec<(DVec3, f64, f64)>> = vec![Vec::new(); segments.segments().len()];
    // Every map point across the plate, with the segment a touchable one lands on (the drag's
    // and the two fingers' test).
    let mut mapped: Vec<([f64; 2], Option<u32>)> = map
        .points
        .iter()
        .filter(|p| p.class != reports::TouchClass::Touchable && p.at_mm[0].is_finite() && p.at_mm[1].is_finite())
        .map(|p| ([p.at_mm[0], p.at_mm[1]], None))
        .collect();
    for p in map.points.iter().filter(|p| p.class == reports::TouchClass::Touchable) {
        let at = DVec3::from_array(p.at_mm);
        if !at.is_finite() {
            return Err(format!("a touchable point is not finite ({:?}); {remap}", p.at_mm));
        }
        let landed = surface_under(&caster, target, at.x, at.y).filter(|(q, _, _)| q.distance(at) < 1.0);
        let Some((_, _, face)) = landed else {
            return Err(format!(
                "its point ({:.1}, {:.1}, {:.1}) mm is not on this rig's target there: the map is of another \
                 placement; {remap}",
                at.x, at.y, at.z
            ));
        };
        let Some(l) = segments.label_of(face) else {
            mapped.push(([at.x, at.y], None));
            continue;
        };
        mapped.push(([at.x, at.y], Some(l)));
        let ours = &segments.segments()[l as usize];
        if let Some(theirs) = p.segment.as_deref()
            && theirs != ours
        {
            return Err(format!(
                "its point ({:.1}, {:.1}, {:.1}) mm is on segment `{theirs}` there, on `{ours}` in the session's \
                 segment map: the map was made with another one; {remap}",
                at.x, at.y, at.z
            ));
        }
        let edge = p.cameras.iter().map(|c| c.touch).fold(0.0, f64::max);
        let inside = inside_margin(&caster, target, segments, at, l).unwrap_or(0.0);
        per_segment[l as usize].push((at, inside, edge));
    }
    if per_segment.iter().all(Vec::is_empty) {
        return Err("it classes no point of this target touchable: there is nothing to script (the map's other \
                    classes say why; `shadowless touchability --optimise` searches for a rig where touch works)"
            .into());
    }
    let mut events = Vec::new();
    let mut missing = Vec::new();
    let mut t = start_s;
    // Deepest inside the segment first (the locator's error must not carry a touch over its
    // border), then the strongest edge.
    for points in &mut per_segment {
        points.sort_by(|a, b| b.1.total_cmp(&a.1).then(b.2.total_cmp(&a.2)));
    }
    for (name, points) in segments.segments().iter().zip(&per_segment) {
        let Some(&(first, _, _)) = points.first() else {
            missing.push(name.clone());
            continue;
        };
        let apart = |q: DVec3, from: &[DVec3]| from.iter().all(|f| f.distance(q) >= MAP_APART_MM);
        let second = points.iter().map(|p| p.0).find(|&q| apart(q, &[first]));
        let chosen: Vec<DVec3> = std::iter::once(first).chain(second).collect();
        // The hover: a third point, else over the first touch's (the map found no hover
        // taken at any touchable point).
        let hover = points
            .iter()
            .map(|p| p.0)
            .find(|&q| apart(q, &chosen))
            .or_else(|| points.iter().map(|p| p.0).find(|q| !chosen.contains(q)))
            .unwrap_or(first);
        let touches = if chosen.len() == 2 { chosen.clone() } else { vec![first, first] };
        for (at, pose) in touches.iter().map(|&a| (a, ScriptPose::Touch)).chain([(hover, ScriptPose::Hover)]) {
            events.push(scripted(t, at, None, (pose, 1), true));
            t += EVENT_S + GAP_S;
        }
    }
    // The drag and the two fingers, on the segments with the most touchable points first.
    let mut by_size: Vec<usize> = (0..per_segment.len()).filter(|&l| !per_segment[l].is_empty()).collect();
    by_size.sort_by_key(|&l| std::cmp::Reverse(per_segment[l].len()));
    let mut left_out = Vec::new();
    // A hand that rests on the target nowhere but at its contacts.
    let clear_of_target = |hand: Option<simrig::Hand>| hand.is_some_and(|h| h.penetration(target) == 0.0);
    let drag = by_size.iter().find_map(|&l| {
        let touchable = touchable_near(&mapped, map.step_mm, l as u32);
        let points = spread(per_segment[l].iter().map(|p| p.0));
        let mut pairs: Vec<(DVec3, DVec3)> = (0..points.len())
            .flat_map(|i| (i + 1..points.len()).map(move |j| (i, j)))
            .map(|(i, j)| (points[i], points[j]))
            .filter(|(a, b)| (DRAG_MIN_MM..=DRAG_MAX_MM).contains(&a.distance(*b)))
            .collect();
        pairs.sort_by(|p, q| q.0.distance(q.1).total_cmp(&p.0.distance(p.1)));
        pairs.into_iter().find_map(|(a, b)| {
            // The way touchable, and the hand as the session poses it clear of the target at
            // each of its steps.
            let e = scripted(t, a, Some(b), (ScriptPose::Touch, 1), true);
            let steps = e.step_at(e.end_s).max(1);
            let at_step = |k: usize| e.start_s + k as f64 / steps as f64 * (e.end_s - e.start_s);
            (path_stays_on(&caster, target, segments, (a, b), l as u32, touchable)
                && (0..=steps).all(|k| clear_of_target(simrig::script::hand_of_at(scene, &e, at_step(k)))))
            .then_some(e)
        })
    });
    match drag {
        Some(e) => {
            t = e.end_s + GAP_S;
            events.push(e);
        }
        None => left_out.push("drag"),
    }
    let two = by_size.iter().find_map(|&l| {
        let touchable = touchable_near(&mapped, map.step_mm, l as u32);
        let points: Vec<DVec3> = per_segment[l].iter().map(|p| p.0).collect();
        let mid = points.iter().copied().sum::<DVec3>() / points.len() as f64;
        let mut near = points;
        near.sort_by(|a, b| a.distance(mid).total_cmp(&b.distance(mid)));
        spread(near.into_iter()).into_iter().find_map(|at| {
            // Both fingertips where the session puts them, each on a touchable point of the
            // segment reached from the event's point without a step in depth, and the hand
            // resting on the target nowhere else.
            let e = scripted(t, at, None, (ScriptPose::Touch, 2), false);
            let hand = simrig::script::hand_of(scene, &e)?;
            (hand.contacts.len() == 2
                && hand.penetration(target) == 0.0
                && hand
                    .contacts
                    .iter()
                    .all(|&c| touchable(c) && path_stays_on(&caster, target, segments, (at, c), l as u32, |_| true)))
            .then_some(e)
        })
    });
    match two {
        Some(e) => events.push(e),
        None => left_out.push("two-finger touch"),
    }
    Ok((HandScript { events }, missing, left_out))
}

#[cfg(test)]
mod tests {
    use super::super::tests::bunny;
    use super::*;
    use geometry::Mesh;
    use simrig::HandEvent;

    /// The placed bunny's optics scene (its target is `bunny()`'s).
    fn bunny_scene() -> optics::Scene {
        let rig = rig::Rig::builtin("paper-bunny").unwrap();
        simrig::scene_of(&rig, None, &optics::FluxConfig::preview()).unwrap()
    }

    /// A touch map of the placed bunny with every grid point of `touchable` segments classed
    /// touchable, the edge margin rising along x.
    fn map_of(target: &Mesh, map: &SegmentMap, touchable: &[&str]) -> reports::TouchabilityReport {
        let points = geometry::surface_grid(target, 5.0)
            .into_iter()
            .map(|(p, _, f)| {
                let segment = map.name_of(f).map(str::to_owned);
                let on = segment.as_deref().is_some_and(|s| touchable.contains(&s));
                reports::TouchPoint {
                    at_mm: p.to_array(),
                    face: f,
                    segment,
                    class: if on { reports::TouchClass::Touchable } else { reports::TouchClass::NoEdge },
                    cameras: vec![reports::CameraMargin {
                        camera: 0,
                        touch: 1.0 + (p.x + 200.0) / 100.0,
                        hover: 0.2,
                        touch_blobs: 1,
                        hover_blobs: 0,
                        touch_far_blobs: 0,
                        dim: false,
                        sees_contact: true,
                        noisy_frames: 0,
                        touch_found_noisy: 0,
                        hover_noisy: 0,
                        second_noisy: 0,
                    }],
                    area_mm2: 25.0,
                }
            })
            .collect();
        reports::TouchabilityReport {
            rig: "paper-bunny".into(),
            step_mm: 5.0,
            cameras: vec![[0.0; 3]],
            leds: 120,
            segments: Vec::new(),
            points,
            check: Vec::new(),
            agreement: None,
            seed: 1,
            noisy_frames: 6,
            renders: 2,
            sensor: None,
            map_seconds: 0.0,
        }
    }

    #[test]
    fn a_map_script_touches_where_the_map_says_touch_works_and_only_there() {
        let (target, map) = bunny();
        let scene = bunny_scene();
        let touch_map = map_of(&target, &map, &["body", "ears"]);
        let (script, missing, _) = map_script(&touch_map, "paper-bunny", &scene, &map, 1.0).unwrap();
        script.validate("map script").unwrap();
        assert_eq!(missing, ["head"]);
        // Two touches and a hover on each of body and ears, then the drag and the two fingers.
        assert_eq!(script.events.len(), 8);
        let caster = RayCaster::new(&target);
        for (k, seg) in [(0, "body"), (3, "ears")] {
            let e = &script.events[k..k + 3];
            assert_eq!(
                e.iter().map(|e| e.pose).collect::<Vec<_>>(),
                [ScriptPose::Touch, ScriptPose::Touch, ScriptPose::Hover]
            );
            assert!(e.iter().all(|e| e.clear && e.fingers == 1 && e.to_mm.is_none()));
            for ev in e {
                let f = surface_under(&caster, &target, ev.at_mm[0], ev.at_mm[1]).unwrap().2;
                assert_eq!(map.name_of(f), Some(seg));
            }
            // First the strongest edge (here the largest x) of the points deepest inside the
            // segment, then points at least MAP_APART_MM from those before.
            let l = map.segments().iter().position(|s| s == seg).unwrap() as u32;
            let inside: Vec<(f64, f64)> = touch_map
                .points
                .iter()
                .filter(|p| p.segment.as_deref() == Some(seg))
                .map(|p| {
                    let at = DVec3::from_array(p.at_mm);
                    (inside_margin(&caster, &target, &map, at, l).unwrap_or(0.0), at.x)
                })
                .collect();
            let deepest = inside.iter().map(|m| m.0).fold(0.0, f64::max);
            assert!(deepest >= 2.0, "{seg}: {deepest}");
            let best = inside.iter().filter(|m| m.0 == deepest).map(|m| m.1).fold(f64::MIN, f64::max);
            assert!((e[0].at_mm[0] - best).abs() < 1e-9, "{seg}: the deepest, strongest point first");
            let on = |ev: &HandEvent| surface_under(&caster, &target, ev.at_mm[0], ev.at_mm[1]).unwrap().0;
            let (a, b, h) = (on(&e[0]), on(&e[1]), on(&e[2]));
            assert!(a.distance(b) >= MAP_APART_MM, "{seg}: touches {:.1} mm apart", a.distance(b));
            assert!(h.distance(a).min(h.distance(b)) >= MAP_APART_MM, "{seg}: the hover beside a touch");
        }
        // A map of another placement (every point 30 mm off) is refused, with the fix.
        let mut moved = touch_map.clone();
        for p in &mut moved.points {
            p.at_mm[0] += 30.0;
        }
        let e = map_script(&moved, "paper-bunny", &scene, &map, 1.0).unwrap_err();
        assert!(e.contains("another placement") && e.contains("--rig paper-bunny"), "{e}");
        // A map of another rig, by its name.
        let e = map_script(&touch_map, "bunny-touch", &scene, &map, 1.0).unwrap_err();
        assert!(e.contains("`paper-bunny`, not `bunny-touch`"), "{e}");
        // A map made with another segment map, and one made without any (its points carry no
        // segment: the session's map names them).
        let mut renamed = touch_map.clone();
        for p in renamed.points.iter_mut().filter(|p| p.segment.as_deref() == Some("ears")) {
            p.segment = Some("tail".into());
        }
        let e = map_script(&renamed, "paper-bunny", &scene, &map, 1.0).unwrap_err();
        assert!(e.contains("`tail`") && e.contains("another one"), "{e}");
        let mut unnamed = touch_map.clone();
        unnamed.points.iter_mut().for_each(|p| p.segment = None);
        assert_eq!(map_script(&unnamed, "paper-bunny", &scene, &map, 1.0).unwrap().0, script);
        // Nothing touchable: an error, not an empty session.
        let mut none = touch_map.clone();
        none.points.iter_mut().for_each(|p| p.class = reports::TouchClass::NoEdge);
        assert!(map_script(&none, "paper-bunny", &scene, &map, 1.0).unwrap_err().contains("no point"));
        // NaN in the map is an error, not a NaN in the script.
        let mut bad = touch_map;
        bad.points.iter_mut().find(|p| p.class == reports::TouchClass::Touchable).unwrap().at_mm[1] = f64::NAN;
        assert!(map_script(&bad, "paper-bunny", &scene, &map, 1.0).unwrap_err().contains("not finite"));
    }

    #[test]
    fn a_map_script_drags_and_puts_two_fingers_down_only_where_the_map_covers_the_way() {
        let (target, map) = bunny();
        let scene = bunny_scene();
        // Body and ears touchable, but only the body's half toward +y.
        let mut touch_map = map_of(&target, &map, &["body", "ears"]);
        let body: Vec<f64> =
            touch_map.points.iter().filter(|p| p.segment.as_deref() == Some("body")).map(|p| p.at_mm[1]).collect();
        let mut sorted = body.clone();
        sorted.sort_by(f64::total_cmp);
        let median = sorted[sorted.len() / 2];
        for p in touch_map.points.iter_mut().filter(|p| p.segment.as_deref() == Some("body") && p.at_mm[1] < median) {
            p.class = reports::TouchClass::NoEdge;
        }
        let (script, _, left_out) = map_script(&touch_map, "paper-bunny", &scene, &map, 1.0).unwrap();
        script.validate("map script").unwrap();
        assert!(left_out.is_empty(), "{left_out:?}");
        let caster = RayCaster::new(&target);
        // What the test takes for touchable: the map point nearest across the plate (its grid
        // is laid across the plate), within half a cell's diagonal, is, on the body.
        let across = |p: &reports::TouchPoint, q: DVec3| (p.at_mm[0] - q.x).hypot(p.at_mm[1] - q.y);
        let touchable_body = |q: DVec3| {
            let nearest = touch_map.points.iter().min_by(|a, b| across(a, q).total_cmp(&across(b, q))).unwrap();
            across(nearest, q) <= touch_map.step_mm * 0.7072
                && nearest.class == reports::TouchClass::Touchable
                && nearest.segment.as_deref() == Some("body")
        };
        let drag = script.events.iter().find(|e| e.to_mm.is_some()).expect("a drag");
        assert!(drag.clear && drag.fingers == 1 && drag.pose == ScriptPose::Touch);
        let (a, b) = (glam::DVec2::from_array(drag.at_mm), glam::DVec2::from_array(drag.to_mm.unwrap()));
        let on = |v: glam::DVec2| surface_under(&caster, &target, v.x, v.y).unwrap().0;
        let length = on(a).distance(on(b));
        assert!((DRAG_MIN_MM..=DRAG_MAX_MM).contains(&length), "{length}");
        // Every millimetre across the plate (between those samples the nearest map point may
        // change over a sliver).
        let n = a.distance(b).ceil();
        for i in 0..=n as u32 {
            let q = on(a.lerp(b, f64::from(i) / n));
            assert!(touchable_body(q), "the drag crosses {q:?}, which the map does not class touchable");
        }
        // The drag's hand, posed clear, rests on the bunny nowhere along the way.
        for i in 0..=4 {
            let t = drag.start_s + f64::from(i) / 4.0 * (drag.end_s - drag.start_s);
            let hand = simrig::script::hand_of_at(&scene, drag, t).expect("the drag's hand");
            assert_eq!(hand.penetration(scene.target()), 0.0, "at {t} s");
        }
        // Two fingers, each fingertip as the session poses it on a touchable body point.
        let two = script.events.iter().find(|e| e.fingers == 2).expect("a two-finger touch");
        assert!(two.start_s > drag.end_s && two.pose == ScriptPose::Touch && two.to_mm.is_none());
        let hand = simrig::script::hand_of(&scene, two).expect("a two-finger hand");
        assert_eq!(hand.contacts.len(), 2);
        for c in &hand.contacts {
            assert!(touchable_body(*c), "a fingertip at {c:?}");
        }
        // Only a strip of the body touchable, 8 mm wide along y: a drag fits along it, two
        // fingers 22 mm apart across the arm (from -y here) do not.
        let mut strip = map_of(&target, &map, &["body"]);
        let xs: Vec<f64> =
            strip.points.iter().filter(|p| p.class == reports::TouchClass::Touchable).map(|p| p.at_mm[0]).collect();
        let mid_x = xs.iter().sum::<f64>() / xs.len() as f64;
        for p in strip.points.iter_mut().filter(|p| (p.at_mm[0] - mid_x).abs() > 4.0) {
            p.class = reports::TouchClass::NoEdge;
        }
        let (s, _, left_out) = map_script(&strip, "paper-bunny", &scene, &map, 1.0).unwrap();
        assert_eq!(left_out, ["two-finger touch"]);
        assert!(s.events.iter().all(|e| e.fingers == 1) && s.events.iter().any(|e| e.to_mm.is_some()));
        // The same with the body's other points left out of the map, not classed: a point that
        // no map point reaches is not touchable either.
        let body = map.segments().iter().position(|n| n == "body").unwrap() as u32;
        strip.points.retain(|p| map.label_of(p.face) != Some(body) || p.class == reports::TouchClass::Touchable);
        let (s2, _, left_out) = map_script(&strip, "paper-bunny", &scene, &map, 1.0).unwrap();
        assert_eq!(left_out, ["two-finger touch"]);
        assert!(s2.events.iter().any(|e| e.to_mm.is_some()));
    }

    #[test]
    fn on_a_small_segment_the_map_script_touches_what_there_is() {
        let (target, map) = bunny();
        let scene = bunny_scene();
        let full = map_of(&target, &map, &["head"]);
        let head: Vec<&reports::TouchPoint> =
            full.points.iter().filter(|p| p.class == reports::TouchClass::Touchable).collect();
        // One touchable point: both touches and the hover over it.
        let one = reports::TouchabilityReport { points: vec![head[0].clone()], ..full.clone() };
        let (s, missing, _) = map_script(&one, "paper-bunny", &scene, &map, 1.0).unwrap();
        assert_eq!(missing, ["body", "ears"]);
        assert_eq!(s.events.len(), 3);
        assert!(s.events.iter().all(|e| e.at_mm == [head[0].at_mm[0], head[0].at_mm[1]]));
        assert_eq!(s.events[2].pose, ScriptPose::Hover);
        // Two points closer than MAP_APART_MM: both touches on the first, the hover over the
        // other.
        let a = DVec3::from_array(head[0].at_mm);
        let b = head.iter().find(|p| {
            let d = DVec3::from_array(p.at_mm).distance(a);
            d > 1.0 && d < MAP_APART_MM
        });
        let b = b.expect("a second head point within 20 mm");
        let two = reports::TouchabilityReport { points: vec![head[0].clone(), (*b).clone()], ..full };
        let (s, _, _) = map_script(&two, "paper-bunny", &scene, &map, 1.0).unwrap();
        assert_eq!(s.events.len(), 3);
        assert_eq!(s.events[0].at_mm, s.events[1].at_mm);
        assert_ne!(s.events[2].at_mm, s.events[0].at_mm);
        assert_eq!(s.events[2].pose, ScriptPose::Hover);
    }
}
