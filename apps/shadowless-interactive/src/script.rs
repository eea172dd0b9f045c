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

mod map;
pub use map::map_script;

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
/// no file, none (a touch map then is an error: it scripts the simulated hand). `sim_ir` holds
/// whether the IR camera is simulated, and its sensor (`--sim-ir-noise`; `None`: the paper's):
/// a map made for another sensor is noted on stderr (it predicts another camera's session).
pub fn for_session(
    given: Option<&Path>,
    touch_map: Option<&Path>,
    (sim_ir, sensor): (bool, Option<(f64, f64)>),
    rig_name: &str,
    scene: &optics::Scene,
    segments: &SegmentMap,
    start_s: f64,
) -> anyhow::Result<Option<HandScript>> {
    let target = scene.target();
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
    let (s, missing, left_out) = map_script(&map, rig_name, scene, segments, start_s)
        .map_err(|e| anyhow::anyhow!("--touch-map {}: {e}", p.display()))?;
    let paper = [base::camera::SIM_ELECTRONS_PER_DN, base::camera::SIM_READ_NOISE_DN];
    let (theirs, ours) = (map.sensor.unwrap_or(paper), sensor.map_or(paper, |(e, r)| [e, r]));
    if theirs != ours {
        eprintln!(
            "note: --touch-map {} was made for an IR sensor of {},{} (electrons per DN, read noise DN) and the \
             session's twins have {},{}: it predicts where another camera's touches work (remake it with \
             `shadowless touchability --sim-ir-noise {},{}`, or give this session --sim-ir-noise {},{})",
            p.display(),
            theirs[0],
            theirs[1],
            ours[0],
            ours[1],
            ours[0],
            ours[1],
            theirs[0],
            theirs[1]
        );
    }
    if !missing.is_empty() {
        eprintln!(
            "note: the touch map classes no point of segment(s) {} touchable; the script leaves them out",
            missing.join(", ")
        );
    }
    if !left_out.is_empty() {
        eprintln!(
            "note: the touch map's touchable points leave no room for the {}; the script leaves {} out",
            left_out.join(" or the "),
            if left_out.len() == 1 { "it" } else { "them" }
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
    let mut push = |at: DVec3, to: Option<DVec3>, pose_fingers: (ScriptPose, usize), t: &mut f64| {
        events.push(scripted(*t, at, to, pose_fingers, false));
        *t += if to.is_some() { DRAG_S } else { EVENT_S } + GAP_S;
    };
    let stays_on = |a: DVec3, b: DVec3, l: u32| path_stays_on(&caster, target, segments, (a, b), l, |_| true);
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
    let room = |p: DVec3, l: u32| has_room(&caster, target, segments, p, l);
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

/// A scripted event from `t` (s) at surface point `at`: a drag to `to` ([`DRAG_S`]) or in place
/// ([`EVENT_S`]), in `pose` with `fingers`, posed clear where `clear` says ([`HandEvent::clear`]);
/// hovers 10 mm up.
fn scripted(t: f64, at: DVec3, to: Option<DVec3>, (pose, fingers): (ScriptPose, usize), clear: bool) -> HandEvent {
    let length = if to.is_some() { DRAG_S } else { EVENT_S };
    HandEvent {
        start_s: t,
        end_s: t + length,
        at_mm: [at.x, at.y],
        pose,
        hover_mm: 10.0,
        fingers,
        to_mm: to.map(|p| [p.x, p.y]),
        clear,
    }
}

/// Whether the straight path from `a` to `b` (plate x, y) stays on segment `l` without a step
/// in depth (under 4 mm between samples a millimetre apart), each sample's surface point also
/// passing `ok`.
fn path_stays_on(
    caster: &RayCaster,
    target: &Mesh,
    segments: &SegmentMap,
    (a, b): (DVec3, DVec3),
    l: u32,
    ok: impl Fn(DVec3) -> bool,
) -> bool {
    let n = (a.truncate().distance(b.truncate()).ceil() as usize).max(1);
    let mut last_z = a.z;
    (0..=n).all(|i| {
        let q = a.lerp(b, i as f64 / n as f64);
        surface_under(caster, target, q.x, q.y).is_some_and(|(p, _, f)| {
            let on = segments.label_of(f) == Some(l) && (p.z - last_z).abs() < 4.0 && ok(p);
            last_z = p.z;
            on
        })
    })
}

/// Whether two fingertips [`TWO_FINGER_HALF_SPREAD_MM`] either side of `p` land on segment `l`
/// whichever way the arm comes in: the 16 radii of that circle each stay on it
/// ([`path_stays_on`]).
fn has_room(caster: &RayCaster, target: &Mesh, segments: &SegmentMap, p: DVec3, l: u32) -> bool {
    (0..16).all(|k| {
        let phi = f64::from(k) / 16.0 * std::f64::consts::TAU;
        let q = p + DVec3::new(phi.cos(), phi.sin(), 0.0) * TWO_FINGER_HALF_SPREAD_MM;
        path_stays_on(caster, target, segments, (p, q), l, |_| true)
    })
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
            downs: downs_s.iter().filter(|&&t| window(e, t)).count(),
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

    pub(super) fn bunny() -> (Mesh, SegmentMap) {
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
