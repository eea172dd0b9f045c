//! Scripted sessions: a default script for a rig and its segments, and the score of a session
//! against its script.
//!
//! The default script ([`default_script`]) touches every segment twice and hovers over it once,
//! at plate points found from the rig's geometry alone: a grid of points over the target, each
//! kept where the first surface under it faces the plate (within 60 deg of the plate's normal)
//! and the surface 8 mm around it in x and y lies on the same segment without a step in depth
//! (so the fingertip lands inside the segment); a segment with no such point (a thin one, as
//! the bunny's ears) takes the points of a looser rule (70 deg and 4 mm, then 80 deg and 2 mm).
//! The two touches of a segment are kept points far apart, pulled a quarter of the way toward
//! the segment's middle. It does not ask whether the IR camera sees the point well: that is
//! the touchability question of the touch issue, and the session's score shows the answer.
//!
//! After them, one drag ([`DRAG_S`] long): on the segment with the most such points, from one
//! of its touches to the other where the straight path between them stays on the segment
//! without a step in depth (else from a touch to the middle point). A segment steps on a touch
//! coming down, so a drag steps the segment it starts on once, and nothing it moves over: a
//! tracker that loses the moving finger and finds it again shows as an extra or wrong change.
//!
//! Last, one touch with two fingers at once (index and middle, 22 mm apart: `fingers = 2`),
//! on the largest segment (the most kept points) that has a point with room for it, at the
//! point nearest its middle whose circle of
//! [`TWO_FINGER_HALF_SPREAD_MM`] stays on the segment without a step in depth, so that both
//! fingertips land on it whichever way the arm comes in; none where no segment has such a point
//! (the bunny's ears and head are too small). Two fingers on one segment step it once.

use std::path::Path;

use anyhow::Context;
use geometry::{Mesh, RayCaster, SegmentMap};
use glam::DVec3;
use reports::{ScriptedEvent, SegmentChange, SessionSegment};
use simrig::{HandEvent, HandScript, ScriptPose};

/// How long each scripted event lasts, and the gap after it (s).
pub const EVENT_S: f64 = 1.2;
/// The margins tried around a point (mm), largest first.
const MARGINS_MM: [f64; 3] = [8.0, 4.0, 2.0];
/// The rules a default script's point must meet, strictest first: the surface's tilt from the
/// plate (deg) at most, and the margin inside the segment (mm) at least.
const RULES: [(f64, f64); 3] = [(60.0, 8.0), (70.0, 4.0), (80.0, 2.0)];
/// The gap between events (s): the hand out of view.
pub const GAP_S: f64 = 0.8;
/// How long the default script's drag lasts (s).
pub const DRAG_S: f64 = 2.0;
/// Half the spread of a two-finger hand's fingertips (mm; `simrig::two_fingers_from`'s 22 mm).
pub const TWO_FINGER_HALF_SPREAD_MM: f64 = 11.0;
/// How long after its end a scripted touch may still be credited with a change (s): the
/// tracker's debounce and the loop's latency.
pub const CREDIT_S: f64 = 0.5;

/// The first surface under plate point `(x, y)` and its face ([`geometry::surface_under`]).
pub fn surface_under(caster: &RayCaster, target: &Mesh, x: f64, y: f64) -> Option<(DVec3, DVec3, u32)> {
    geometry::surface_under(caster, target, x, y)
}

/// The session's script: the file given (`--script`); with the simulated IR camera and none
/// given, [`map_script`] of the touch map given (`--touch-map`) or else [`default_script`],
/// starting at `start_s`, each segment left out named on stderr; with a device IR camera and
/// no file, none (a touch map then is an error: it scripts the simulated hand).
pub fn for_session(
    given: Option<&Path>,
    touch_map: Option<&Path>,
    sim_ir: bool,
    rig_name: &str,
    target: &Mesh,
    segments: &SegmentMap,
    start_s: f64,
) -> anyhow::Result<Option<HandScript>> {
    anyhow::ensure!(
        touch_map.is_none() || sim_ir,
        "--touch-map scripts the simulated IR camera's hand; this rig's IR camera is a device (give the script a person follows with --script)"
    );
    if let Some(p) = given {
        let text = std::fs::read_to_string(p).with_context(|| format!("--script: reading {}", p.display()))?;
        return Ok(Some(HandScript::parse(&text, &p.display().to_string())?));
    }
    if !sim_ir {
        return Ok(None);
    }
    let Some(p) = touch_map else {
        let (s, missing) = default_script(target, segments, start_s);
        if !missing.is_empty() {
            eprintln!("note: no point to touch inside segment(s) {} of the default script", missing.join(", "));
        }
        return Ok(Some(s));
    };
    let map: reports::TouchabilityReport = reports::read(p).map_err(|e| {
        anyhow::anyhow!(
            "--touch-map: {e} (give the touchability.json that `shadowless touchability --rig R --segments S` writes)"
        )
    })?;
    let (s, missing) = map_script(&map, rig_name, target, segments, start_s)
        .map_err(|e| anyhow::anyhow!("--touch-map {}: {e}", p.display()))?;
    if !missing.is_empty() {
        eprintln!(
            "note: the touch map classes no point of segment(s) {} touchable; the script leaves them out",
            missing.join(", ")
        );
    }
    Ok(Some(s))
}

/// How far inside segment `l` the surface point `p` lies: the largest of [`MARGINS_MM`] whose
/// four neighbours across the plate (that far in x and y) are on the segment without a step in
/// depth; `None` when not even the smallest is.
fn inside_margin(caster: &RayCaster, target: &Mesh, segments: &SegmentMap, p: DVec3, l: u32) -> Option<f64> {
    let on = |x: f64, y: f64, d: f64| {
        surface_under(caster, target, x, y)
            .is_some_and(|(q, _, f)| segments.label_of(f) == Some(l) && (q.z - p.z).abs() < d.max(4.0))
    };
    MARGINS_MM
        .iter()
        .copied()
        .find(|&d| [(d, 0.0), (-d, 0.0), (0.0, d), (0.0, -d)].iter().all(|(dx, dy)| on(p.x + dx, p.y + dy, d)))
}

/// The default session for `target` (placed) and its segments, starting at `start_s`: per
/// segment, two touches and a hover. Segments with no point to touch are left out and named in
/// the second value.
pub fn default_script(target: &Mesh, segments: &SegmentMap, start_s: f64) -> (HandScript, Vec<String>) {
    let caster = RayCaster::new(target);
    if target.aabb().is_none() {
        return (HandScript::default(), segments.segments().to_vec());
    }
    const STEP: f64 = 2.0;
    let label = |x: f64, y: f64| {
        surface_under(&caster, target, x, y).and_then(|(p, _, f)| segments.label_of(f).map(|l| (p, l)))
    };
    // The grid's points, each with its segment, normal and how far inside the segment it lies.
    let mut grid: Vec<(DVec3, DVec3, u32, f64)> = Vec::new();
    for (p, n, f) in geometry::surface_grid(target, STEP) {
        let Some(l) = segments.label_of(f) else { continue };
        if let Some(m) = inside_margin(&caster, target, segments, p, l) {
            grid.push((p, n, l, m));
        }
    }
    // Per segment, the points of the strictest rule that leaves any: facing the plate within
    // 60 deg and 8 mm inside; else within 70 deg and 4 mm; else within 80 deg and 2 mm (thin
    // parts such as the bunny's ears).
    let per_segment: Vec<Vec<DVec3>> = (0..segments.segments().len() as u32)
        .map(|l| {
            RULES
                .iter()
                .map(|&(deg, margin)| {
                    let min_cos = f64::to_radians(deg).cos();
                    grid.iter()
                        .filter(|g| g.2 == l && g.1.z >= min_cos && g.3 >= margin)
                        .map(|g| g.0)
                        .collect::<Vec<_>>()
                })
                .find(|v| !v.is_empty())
                .unwrap_or_default()
        })
        .collect();
    let mut events = Vec::new();
    let mut missing = Vec::new();
    let mut t = start_s;
    let mut push = |at: DVec3, to: Option<DVec3>, (pose, fingers): (ScriptPose, usize), t: &mut f64| {
        let length = if to.is_some() { DRAG_S } else { EVENT_S };
        events.push(HandEvent {
            start_s: *t,
            end_s: *t + length,
            at_mm: [at.x, at.y],
            pose,
            hover_mm: 10.0,
            fingers,
            to_mm: to.map(|p| [p.x, p.y]),
            clear: false,
        });
        *t += length + GAP_S;
    };
    // Whether the straight path from `a` to `b` (plate x, y) stays on segment `l` without a
    // step in depth, sampled every millimetre.
    let stays_on = |a: DVec3, b: DVec3, l: u32| {
        let n = (a.truncate().distance(b.truncate()).ceil() as usize).max(1);
        let mut last_z = a.z;
        (0..=n).all(|i| {
            let q = a.lerp(b, i as f64 / n as f64);
            label(q.x, q.y).is_some_and(|(p, m)| {
                let ok = m == l && (p.z - last_z).abs() < 4.0;
                last_z = p.z;
                ok
            })
        })
    };
    let mut drag: Option<(usize, DVec3, DVec3)> = None;
    for (l, points) in per_segment.iter().enumerate() {
        let Some(centre) = points.first() else {
            missing.push(segments.segments()[l].clone());
            continue;
        };
        // The two points farthest apart (one far from the first, then one far from it).
        let far = |from: DVec3| points.iter().copied().max_by(|a, b| a.distance(from).total_cmp(&b.distance(from)));
        let a = far(*centre).unwrap_or(*centre);
        let b = far(a).unwrap_or(a);
        // Pulled a quarter of the way toward the segment's middle, away from its border.
        let mid = points.iter().copied().sum::<DVec3>() / points.len() as f64;
        let nearest =
            |q: DVec3| points.iter().copied().min_by(|u, v| u.distance(q).total_cmp(&v.distance(q))).unwrap_or(q);
        let (a, b, m) = (nearest(a.lerp(mid, 0.25)), nearest(b.lerp(mid, 0.25)), nearest(mid));
        push(a, None, (ScriptPose::Touch, 1), &mut t);
        push(b, None, (ScriptPose::Touch, 1), &mut t);
        push(m, None, (ScriptPose::Hover, 1), &mut t);
        let l32 = l as u32;
        let path = [(a, b), (a, m), (b, m)].into_iter().find(|&(p, q)| p.distance(q) > 4.0 && stays_on(p, q, l32));
        if let Some((p, q)) = path
            && drag.is_none_or(|(k, _, _)| per_segment[k].len() < points.len())
        {
            drag = Some((l, p, q));
        }
    }
    if let Some((_, p, q)) = drag {
        push(p, Some(q), (ScriptPose::Touch, 1), &mut t);
    }
    // Two fingers at once: on the segment with the most points, the point nearest its middle
    // whose circle of the fingertips' half spread stays on it: 16 radii, each without a step.
    let room = |p: DVec3, l: u32| {
        (0..16).all(|k| {
            let phi = f64::from(k) / 16.0 * std::f64::consts::TAU;
            stays_on(p, p + DVec3::new(phi.cos(), phi.sin(), 0.0) * TWO_FINGER_HALF_SPREAD_MM, l)
        })
    };
    let mut by_size: Vec<usize> = (0..per_segment.len()).filter(|&l| !per_segment[l].is_empty()).collect();
    by_size.sort_by_key(|&l| std::cmp::Reverse(per_segment[l].len()));
    let two = by_size.into_iter().find_map(|l| {
        let points = &per_segment[l];
        let mid = points.iter().copied().sum::<DVec3>() / points.len() as f64;
        let mut near: Vec<DVec3> = points.clone();
        near.sort_by(|a, b| a.distance(mid).total_cmp(&b.distance(mid)));
        near.into_iter().find(|&p| room(p, l as u32))
    });
    if let Some(p) = two {
        push(p, None, (ScriptPose::Touch, 2), &mut t);
    }
    (HandScript { events }, missing)
}

/// Map points of one segment this far apart at least (mm) make its two touches and its hover.
const MAP_APART_MM: f64 = 20.0;

/// The session for `target` (placed) and its segments that touches where a touch map of this
/// rig (`shadowless touchability`'s `touchability.json`) predicts a touch works, starting at
/// `start_s`: per segment, two touches and a hover at its map points classed `touchable`, each
/// hand posed as the map posed it ([`HandEvent::clear`]). The points are the segment's
/// touchable ones, ranked deepest inside the segment first (the default script's margins, so
/// that the locator's few millimetres of error do not carry a touch over the segment's border),
/// then by the strongest edge (the best camera's touch margin): the first, then the first at
/// least [`MAP_APART_MM`] from it, and the hover at the first left that far from both (on a
/// small segment, the first left, else over the first touch: the map found no hover taken at a
/// touchable point). Segments with no touchable point are left out and named in the second
/// value. No drag: the map predicts points, not
/// the paths between them.
///
/// This replays the map's prediction in the live loop: it says what the rig does where the map
/// says touch works, not what it does on the rest of the target (the map's other classes, and
/// `touch-eval`, say that).
pub fn map_script(
    map: &reports::TouchabilityReport,
    rig_name: &str,
    target: &Mesh,
    segments: &SegmentMap,
    start_s: f64,
) -> Result<(HandScript, Vec<String>), String> {
    let remap = format!(
        "map this rig: `shadowless touchability --rig {rig_name} --segments S --renders 2` with the session's \
         segment map"
    );
    if map.rig != rig_name {
        return Err(format!("it is a map of rig `{}`, not `{rig_name}`; {remap}", map.rig));
    }
    let caster = RayCaster::new(target);
    // Every touchable point, on the segment the session's own map gives the face it lands on
    // (the map was made for this target, placed as it is now), with how far inside that
    // segment it lies and its edge.
    let mut per_segment: Vec<Vec<(DVec3, f64, f64)>> = vec![Vec::new(); segments.segments().len()];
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
        let Some(l) = segments.label_of(face) else { continue };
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
    for (name, mut points) in segments.segments().iter().zip(per_segment) {
        // Deepest inside the segment first (the locator's error must not carry a touch over
        // its border), then the strongest edge.
        points.sort_by(|a, b| b.1.total_cmp(&a.1).then(b.2.total_cmp(&a.2)));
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
            events.push(HandEvent {
                start_s: t,
                end_s: t + EVENT_S,
                at_mm: [at.x, at.y],
                pose,
                hover_mm: 10.0,
                fingers: 1,
                to_mm: None,
                clear: true,
            });
            t += EVENT_S + GAP_S;
        }
    }
    Ok((HandScript { events }, missing))
}

/// What a session made of its script.
pub struct Score {
    /// The events, each with its truth and fate.
    pub script: Vec<ScriptedEvent>,
    /// Per segment.
    pub segments: Vec<SessionSegment>,
    /// The figures of `session.json`.
    pub touches_scripted: usize,
    /// Scripted touches with a touch-down during them.
    pub touches_detected: usize,
    /// Scripted touches that changed their own segment.
    pub segment_changes_correct: usize,
    /// Changes nothing asked for.
    pub false_changes: usize,
    /// Changes during hovers.
    pub hover_changes: usize,
}

/// Score `changes` and the touch-downs' times `downs_s` against `script` on `target`.
/// Each change gets its verdict written into it.
pub fn score(
    script: &HandScript,
    target: &Mesh,
    segments: &SegmentMap,
    changes: &mut [SegmentChange],
    downs_s: &[f64],
) -> Score {
    let caster = RayCaster::new(target);
    let names = segments.segments();
    let truth: Vec<Option<String>> = script
        .events
        .iter()
        .map(|e| {
            surface_under(&caster, target, e.at_mm[0], e.at_mm[1])
                .and_then(|(_, _, f)| segments.name_of(f))
                .map(str::to_owned)
        })
        .collect();
    let window = |e: &HandEvent, t: f64| e.start_s <= t && t <= e.end_s + CREDIT_S;
    let mut credited = vec![false; script.events.len()];
    let (mut false_changes, mut hover_changes) = (0, 0);
    for c in changes.iter_mut() {
        let during = script.events.iter().position(|e| window(e, c.t_s));
        let verdict = match during {
            None => {
                false_changes += 1;
                "unscripted"
            }
            Some(k) if script.events[k].pose == ScriptPose::Hover => {
                hover_changes += 1;
                "hover"
            }
            Some(k) if truth[k].as_deref() != Some(c.segment.as_str()) => {
                false_changes += 1;
                "wrong_segment"
            }
            Some(k) if credited[k] => {
                false_changes += 1;
                "extra"
            }
            Some(k) => {
                credited[k] = true;
                "correct"
            }
        };
        c.verdict = Some(verdict.into());
    }
    let scripted: Vec<ScriptedEvent> = script
        .events
        .iter()
        .zip(&truth)
        .enumerate()
        .map(|(k, (e, seg))| ScriptedEvent {
            start_s: e.start_s,
            end_s: e.end_s,
            pose: match (e.pose, e.to_mm) {
                (ScriptPose::Touch, None) => "touch".into(),
                (ScriptPose::Touch, Some(_)) => "drag".into(),
                (ScriptPose::Hover, _) => "hover".into(),
            },
            to_mm: e.to_mm,
            fingers: e.fingers,
            at_mm: e.at_mm,
            segment: seg.clone(),
            detected: downs_s.iter().any(|&t| window(e, t)),
            changed: credited[k] || changes.iter().any(|c| window(e, c.t_s) && seg.as_deref() == Some(&c.segment)),
        })
        .collect();
    // Drags are touches too (each should step the segment it starts on).
    let touches: Vec<&ScriptedEvent> = scripted.iter().filter(|e| e.pose != "hover").collect();
    let per_segment = names
        .iter()
        .map(|name| SessionSegment {
            segment: name.clone(),
            touches_scripted: touches.iter().filter(|e| e.segment.as_deref() == Some(name)).count(),
            changes_correct: touches.iter().filter(|e| e.segment.as_deref() == Some(name) && e.changed).count(),
            hovers: scripted.iter().filter(|e| e.pose == "hover" && e.segment.as_deref() == Some(name)).count(),
        })
        .collect();
    Score {
        touches_scripted: touches.len(),
        touches_detected: touches.iter().filter(|e| e.detected).count(),
        segment_changes_correct: credited.iter().filter(|&&c| c).count(),
        false_changes,
        hover_changes,
        script: scripted,
        segments: per_segment,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bunny() -> (Mesh, SegmentMap) {
        let rig = rig::Rig::builtin("paper-bunny").unwrap();
        let placed = rig.place().unwrap();
        let map = SegmentMap::load(&fixtures::path("segments/bunny.json"), placed.target.triangles.len()).unwrap();
        (placed.target, map)
    }

    #[test]
    fn the_default_script_touches_each_segment_inside_it() {
        let (target, map) = bunny();
        let (script, missing) = default_script(&target, &map, 1.0);
        script.validate("default script").unwrap();
        assert!(missing.is_empty(), "{missing:?}");
        assert_eq!(script.events.len(), 11);
        let caster = RayCaster::new(&target);
        // Then one drag, whose path stays on the segment it starts on.
        let drag = &script.events[9];
        let (to, from) = (drag.to_mm.expect("the tenth event is a drag"), drag.at_mm);
        let start = map.label_of(surface_under(&caster, &target, from[0], from[1]).unwrap().2);
        for i in 0..=20 {
            let f = i as f64 / 20.0;
            let (x, y) = (from[0] + f * (to[0] - from[0]), from[1] + f * (to[1] - from[1]));
            assert_eq!(
                map.label_of(surface_under(&caster, &target, x, y).unwrap().2),
                start,
                "the drag leaves its segment"
            );
        }
        for (k, e) in script.events[..9].iter().enumerate() {
            let (_, n, f) = surface_under(&caster, &target, e.at_mm[0], e.at_mm[1]).unwrap();
            // Events come per segment in label order: touch, touch, hover.
            assert_eq!(map.label_of(f), Some((k / 3) as u32), "event {k}");
            assert!(n.z >= 80f64.to_radians().cos(), "event {k}: the surface faces away from the plate");
        }
        assert_eq!(script.events.iter().filter(|e| e.pose == ScriptPose::Hover).count(), 3);
        // Last, two fingers at once, both fingertips on one segment (the body, the largest) as
        // the session poses the hand.
        let two = script.events.last().unwrap();
        assert_eq!((two.fingers, two.pose, two.to_mm), (2, ScriptPose::Touch, None));
        let rig = rig::Rig::builtin("paper-bunny").unwrap();
        let scene = simrig::scene_of(&rig, None, &optics::FluxConfig::preview()).unwrap();
        let hand = simrig::script::hand_of(&scene, two).expect("a two-finger hand");
        assert_eq!(hand.contacts.len(), 2);
        for c in &hand.contacts {
            let f = surface_under(&caster, &target, c.x, c.y).unwrap().2;
            assert_eq!(map.name_of(f), Some("body"), "a fingertip at {c:?}");
        }
        // And the hand does not rest on the bunny where no touch is meant.
        assert_eq!(hand.penetration(scene.target()), 0.0);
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
        let touch_map = map_of(&target, &map, &["body", "ears"]);
        let (script, missing) = map_script(&touch_map, "paper-bunny", &target, &map, 1.0).unwrap();
        script.validate("map script").unwrap();
        assert_eq!(missing, ["head"]);
        assert_eq!(script.events.len(), 6);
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
        let e = map_script(&moved, "paper-bunny", &target, &map, 1.0).unwrap_err();
        assert!(e.contains("another placement") && e.contains("--rig paper-bunny"), "{e}");
        // A map of another rig, by its name.
        let e = map_script(&touch_map, "bunny-touch", &target, &map, 1.0).unwrap_err();
        assert!(e.contains("`paper-bunny`, not `bunny-touch`"), "{e}");
        // A map made with another segment map, and one made without any (its points carry no
        // segment: the session's map names them).
        let mut renamed = touch_map.clone();
        for p in renamed.points.iter_mut().filter(|p| p.segment.as_deref() == Some("ears")) {
            p.segment = Some("tail".into());
        }
        let e = map_script(&renamed, "paper-bunny", &target, &map, 1.0).unwrap_err();
        assert!(e.contains("`tail`") && e.contains("another one"), "{e}");
        let mut unnamed = touch_map.clone();
        unnamed.points.iter_mut().for_each(|p| p.segment = None);
        assert_eq!(map_script(&unnamed, "paper-bunny", &target, &map, 1.0).unwrap().0, script);
        // Nothing touchable: an error, not an empty session.
        let mut none = touch_map.clone();
        none.points.iter_mut().for_each(|p| p.class = reports::TouchClass::NoEdge);
        assert!(map_script(&none, "paper-bunny", &target, &map, 1.0).unwrap_err().contains("no point"));
        // NaN in the map is an error, not a NaN in the script.
        let mut bad = touch_map;
        bad.points.iter_mut().find(|p| p.class == reports::TouchClass::Touchable).unwrap().at_mm[1] = f64::NAN;
        assert!(map_script(&bad, "paper-bunny", &target, &map, 1.0).unwrap_err().contains("not finite"));
    }

    #[test]
    fn on_a_small_segment_the_map_script_touches_what_there_is() {
        let (target, map) = bunny();
        let full = map_of(&target, &map, &["head"]);
        let head: Vec<&reports::TouchPoint> =
            full.points.iter().filter(|p| p.class == reports::TouchClass::Touchable).collect();
        // One touchable point: both touches and the hover over it.
        let one = reports::TouchabilityReport { points: vec![head[0].clone()], ..full.clone() };
        let (s, missing) = map_script(&one, "paper-bunny", &target, &map, 1.0).unwrap();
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
        let (s, _) = map_script(&two, "paper-bunny", &target, &map, 1.0).unwrap();
        assert_eq!(s.events.len(), 3);
        assert_eq!(s.events[0].at_mm, s.events[1].at_mm);
        assert_ne!(s.events[2].at_mm, s.events[0].at_mm);
        assert_eq!(s.events[2].pose, ScriptPose::Hover);
    }

    #[test]
    fn changes_are_scored_against_the_script() {
        let (target, map) = bunny();
        let (script, _) = default_script(&target, &map, 1.0);
        let at = |k: usize| script.events[k].start_s + 0.3;
        let change = |t_s: f64, segment: &str| SegmentChange {
            frame: 0,
            t_s,
            segment: segment.into(),
            look: 1,
            surface_mm: [0.0; 3],
            verdict: None,
        };
        let mut changes = vec![
            change(at(0), "body"), // correct
            change(at(0), "body"), // a second change on the same touch
            change(at(1), "head"), // the wrong segment
            change(at(2), "body"), // during the hover
            change(0.1, "ears"),   // before any event
            change(at(3), "head"), // correct
        ];
        let s = score(&script, &target, &map, &mut changes, &[at(0), at(3), at(4)]);
        let verdicts: Vec<_> = changes.iter().map(|c| c.verdict.clone().unwrap()).collect();
        assert_eq!(verdicts, ["correct", "extra", "wrong_segment", "hover", "unscripted", "correct"]);
        // Six touches, the drag and the two-finger touch (touches too), which found no
        // touch-down.
        assert_eq!((s.touches_scripted, s.touches_detected, s.segment_changes_correct), (8, 3, 2));
        assert_eq!((s.false_changes, s.hover_changes), (3, 1));
        assert_eq!(s.script[9].pose, "drag");
        assert_eq!((s.script[10].pose.as_str(), s.script[10].fingers), ("touch", 2));
        assert!(!s.script[9].detected && !s.script[10].detected);
        assert_eq!(s.segments.iter().map(|x| x.touches_scripted).sum::<usize>(), 8);
        assert_eq!(s.segments[0].changes_correct, 1);
        assert_eq!(s.segments[1].changes_correct, 1);
        assert_eq!(s.segments[2].changes_correct, 0);
    }
}
