//! A scripted hand: touches and hovers over time, for the simulated IR camera and for scripted
//! sessions of the live apps. A script is a TOML file:
//!
//! ```toml
//! [[event]]
//! start_s = 0.5          # from the session's start (simulated time: frame number / fps)
//! end_s = 0.8
//! at_mm = [0.0, 20.0]    # the plate point (x, y) over the target the fingertip goes to
//! pose = "touch"         # or "hover", `hover_mm` above the surface (default 10)
//! fingers = 1            # 1: the index finger; 2: index and middle, 22 mm apart
//! to_mm = [30.0, 20.0]   # optional: a drag, the fingertip moving on the surface from at_mm
//!                        # to to_mm at an even speed over the event (touch only)
//! ```
//! Between events no hand is in view. Events may not overlap (one hand). The arm comes from
//! -y, turned about the plate's normal where the fingers would otherwise reach into the target
//! (as in the `ir` experiment).

use glam::DVec3;
use serde::Deserialize;

use crate::{Hand, HandPose, Result, SimError, surface_under, two_fingers_from};

/// How the scripted finger meets the target.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ScriptPose {
    /// Touching.
    Touch,
    /// Hovering `hover_mm` above.
    Hover,
}

/// One touch or hover.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct HandEvent {
    /// When the hand arrives (s).
    pub start_s: f64,
    /// When it leaves (s).
    pub end_s: f64,
    /// The plate point over the target (mm).
    pub at_mm: [f64; 2],
    /// Touch or hover.
    pub pose: ScriptPose,
    /// The hover's height (mm).
    #[serde(default = "default_hover")]
    pub hover_mm: f64,
    /// Extended fingers, 1 or 2.
    #[serde(default = "one")]
    pub fingers: usize,
    /// A drag's end (plate point, mm): the fingertip moves from `at_mm` to here.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub to_mm: Option<[f64; 2]>,
    /// Pose the hand as the touch studies pose it ([`crate::experiments::ir::clear_pose`]: the
    /// arm turned, the finger steeper, clear of the rest of the target), whatever the arm's
    /// direction would give: the hand that `touch-eval --segments` and `shadowless
    /// touchability` pose at the point, so that a script can replay the map's prediction. One
    /// finger only; where no such pose exists, as without it. On a drag, each step keeps the
    /// start's arm and rise where that hand stays clear there, else is posed clear anew.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub clear: bool,
}

/// How far a dragged fingertip moves between the simulated hand's poses (mm): the hand is
/// posed anew every [`DRAG_STEP_MM`] along the drag, not every frame, so that a simulated
/// camera recomputes its frame at most once a step.
pub const DRAG_STEP_MM: f64 = 2.0;

impl HandEvent {
    /// The drag's step at time `t_s` (0 for an event that is not a drag, or before it starts).
    pub fn step_at(&self, t_s: f64) -> usize {
        let Some(to) = self.to_mm else { return 0 };
        let length = (glam::DVec2::from_array(to) - glam::DVec2::from_array(self.at_mm)).length();
        let steps = (length / DRAG_STEP_MM).ceil().max(1.0);
        let f = ((t_s - self.start_s) / (self.end_s - self.start_s)).clamp(0.0, 1.0);
        (f * steps).round() as usize
    }

    /// The plate point under the fingertip at time `t_s`: `at_mm`, or along a drag in steps of
    /// [`DRAG_STEP_MM`].
    pub fn position_at(&self, t_s: f64) -> [f64; 2] {
        let Some(to) = self.to_mm else { return self.at_mm };
        let (a, b) = (glam::DVec2::from_array(self.at_mm), glam::DVec2::from_array(to));
        let steps = ((b - a).length() / DRAG_STEP_MM).ceil().max(1.0);
        a.lerp(b, self.step_at(t_s) as f64 / steps).to_array()
    }
}

fn default_hover() -> f64 {
    10.0
}
fn one() -> usize {
    1
}

/// A hand's script.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct HandScript {
    /// The events, in time order.
    #[serde(default, rename = "event")]
    pub events: Vec<HandEvent>,
}

impl HandScript {
    /// Parse and validate a script's text; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<HandScript> {
        let script: HandScript = toml::from_str(text).map_err(|e| SimError::InvalidValue {
            field: origin.into(),
            value: String::new(),
            fix: format!("not a hand script: {}", e.to_string().trim_end()),
        })?;
        script.validate(origin)?;
        Ok(script)
    }

    /// Check times, order, heights and finger counts.
    pub fn validate(&self, origin: &str) -> Result<()> {
        let mut last_end = f64::NEG_INFINITY;
        for (k, e) in self.events.iter().enumerate() {
            let field = |name: &str| format!("{origin}: event[{k}].{name}");
            let bad = |name: &str, value: String, fix: &str| SimError::InvalidValue {
                field: field(name),
                value,
                fix: fix.into(),
            };
            if !(e.start_s.is_finite() && e.end_s.is_finite() && e.start_s >= 0.0 && e.end_s > e.start_s) {
                return Err(bad(
                    "end_s",
                    format!("{}..{}", e.start_s, e.end_s),
                    "times are finite, start_s >= 0, end_s > start_s",
                ));
            }
            if e.start_s < last_end {
                return Err(bad(
                    "start_s",
                    e.start_s.to_string(),
                    "events are in time order and do not overlap (one hand)",
                ));
            }
            last_end = e.end_s;
            if !e.at_mm.iter().all(|v| v.is_finite() && v.abs() < 10_000.0) {
                return Err(bad("at_mm", format!("{:?}", e.at_mm), "a plate point in mm, within 10 m"));
            }
            if !(e.hover_mm.is_finite() && (0.5..=200.0).contains(&e.hover_mm)) {
                return Err(bad("hover_mm", e.hover_mm.to_string(), "a hover between 0.5 and 200 mm"));
            }
            if !(1..=2).contains(&e.fingers) {
                return Err(bad("fingers", e.fingers.to_string(), "1 (index) or 2 (index and middle)"));
            }
            if let Some(to) = e.to_mm {
                if !to.iter().all(|v| v.is_finite() && v.abs() < 10_000.0) {
                    return Err(bad("to_mm", format!("{to:?}"), "a plate point in mm, within 10 m"));
                }
                if e.pose != ScriptPose::Touch {
                    return Err(bad("to_mm", format!("{to:?}"), "a drag is a touch that moves: pose = \"touch\""));
                }
            }
            if e.clear && e.fingers != 1 {
                return Err(bad(
                    "clear",
                    "true".into(),
                    "`clear` poses a one-finger touch, hover or drag: drop `clear`, or `fingers`",
                ));
            }
        }
        Ok(())
    }

    /// The event under way at time `t_s`, if any.
    pub fn event_at(&self, t_s: f64) -> Option<&HandEvent> {
        self.events.iter().find(|e| e.start_s <= t_s && t_s < e.end_s)
    }

    /// What the hand's pose at time `t_s` depends on: the event under way (its index) and a
    /// drag's step along it; `None` between events. Two times with the same key show the same
    /// hand, so a renderer may keep what it made of one for the other.
    pub fn pose_at(&self, t_s: f64) -> Option<(usize, usize)> {
        let k = self.events.iter().position(|e| e.start_s <= t_s && t_s < e.end_s)?;
        Some((k, self.events[k].step_at(t_s)))
    }

    /// The hand at time `t_s` over `scene`'s target, if an event is under way and the target lies
    /// under its fingertips.
    pub fn hand_at(&self, scene: &optics::Scene, t_s: f64) -> Option<Hand> {
        let e = self.event_at(t_s)?;
        hand_of_at(scene, e, t_s)
    }

    /// The script's length (the last event's end, s).
    pub fn duration_s(&self) -> f64 {
        self.events.iter().map(|e| e.end_s).fold(0.0, f64::max)
    }
}

/// The hand of event `e` on `scene`'s target, at its start.
pub fn hand_of(scene: &optics::Scene, e: &HandEvent) -> Option<Hand> {
    hand_of_at(scene, e, e.start_s)
}

/// The hand of event `e` on `scene`'s target at time `t_s` (along a drag, [`HandEvent::position_at`];
/// the arm keeps the direction it came in from at the drag's start).
///
/// A one-finger touch or hover in place whose hand, pointing from the arm's direction, would
/// come within [`crate::experiments::ir::SEGMENT_CLEARANCE_MM`] of another part of the target
/// (a knuckle on the bunny's other ear: a touch there too) is posed as the touch studies pose
/// it ([`crate::experiments::ir::clear_pose`]: the arm turned, the finger steeper), where such
/// a pose exists; a hand cannot rest on the target where no touch is meant. An event with
/// [`HandEvent::clear`] is posed so whatever the arm's direction would give; a clear drag keeps
/// its start's clear pose along the path where that stays clear.
pub fn hand_of_at(scene: &optics::Scene, e: &HandEvent, t_s: f64) -> Option<Hand> {
    use crate::experiments::ir::SEGMENT_HOVER_MM;
    let pose = match e.pose {
        ScriptPose::Touch => HandPose::Touching,
        ScriptPose::Hover => HandPose::Hovering(e.hover_mm),
    };
    let [x0, y0] = e.at_mm;
    let (c, c_normal) = surface_under(scene, x0, y0)?;
    let from = crate::experiments::ir::arm_direction(scene, DVec3::new(x0, y0, c.z));
    let [x, y] = e.position_at(t_s);
    if e.fingers == 2 {
        return two_fingers_from(scene, x, y, from, pose);
    }
    let (p, n) = surface_under(scene, x, y)?;
    if e.to_mm.is_some() && e.clear {
        return Some(clear_drag(scene, (c, c_normal), (p, n), (from, pose)));
    }
    if e.to_mm.is_some() {
        return Some(Hand::pointing(p, n, from, pose));
    }
    // The hover checked as the touch studies check it: at their hover height or higher.
    let hover_mm = match e.pose {
        ScriptPose::Hover => e.hover_mm.max(SEGMENT_HOVER_MM),
        ScriptPose::Touch => SEGMENT_HOVER_MM,
    };
    Some(one_finger_clear(scene, (p, n), from, pose, (hover_mm, e.clear)))
}

/// One finger at surface point `p` (normal `n`), the arm from `from`, in `pose`: pointing as
/// it comes, unless its touching pose comes within the studies' clearance of another part of
/// the target (or `clear` asks for it), then posed as the studies pose it (`clear_posing`,
/// checked at `hover_mm`) where such a pose exists. The clearance is asked of the touching
/// pose, so that a hover over the point is the same hand lifted.
fn one_finger_clear(
    scene: &optics::Scene,
    (p, n): (DVec3, DVec3),
    from: DVec3,
    pose: HandPose,
    (hover_mm, clear): (f64, bool),
) -> Hand {
    use crate::experiments::ir::{SEGMENT_APART_MM, SEGMENT_CLEARANCE_MM, clear_posing};
    let pointing = Hand::pointing(p, n, from, pose);
    let touching = Hand::pointing(p, n, from, HandPose::Touching);
    if !clear && touching.clearance(scene.target(), SEGMENT_APART_MM) >= SEGMENT_CLEARANCE_MM {
        return pointing;
    }
    match clear_posing(scene, p, n, hover_mm) {
        Some((from, rise)) => Hand::rising(&[(p, n)], from, pose, rise),
        None => pointing,
    }
}

/// A clear drag's hand at surface point `p` (normal `n`), the drag having started at
/// `start` (its point and normal): the start's clear arm and rise (`clear_posing`) where that
/// hand reaches into the target nowhere and keeps the studies' clearance there, else posed clear
/// at `p` anew, else pointing from `from` (as a drag without `clear`), in `pose`. So the arm
/// may turn along a drag where the start's pose would reach into the target; a script that
/// wants one pose throughout checks each step's hand (the touch map's script does).
fn clear_drag(
    scene: &optics::Scene,
    start: (DVec3, DVec3),
    (p, n): (DVec3, DVec3),
    (from, pose): (DVec3, HandPose),
) -> Hand {
    use crate::experiments::ir::{SEGMENT_APART_MM, SEGMENT_CLEARANCE_MM, SEGMENT_HOVER_MM, clear_posing};
    let clear = |h: &Hand| {
        h.penetration(scene.target()) == 0.0 && h.clearance(scene.target(), SEGMENT_APART_MM) >= SEGMENT_CLEARANCE_MM
    };
    let kept = clear_posing(scene, start.0, start.1, SEGMENT_HOVER_MM)
        .map(|(from, rise)| Hand::rising(&[(p, n)], from, pose, rise))
        .filter(clear);
    kept.or_else(|| clear_posing(scene, p, n, SEGMENT_HOVER_MM).map(|(f, rise)| Hand::rising(&[(p, n)], f, pose, rise)))
        .unwrap_or_else(|| Hand::pointing(p, n, from, pose))
}

/// Touches this close (mm) are taken for two fingers of one hand by [`hand_at_touches`] (the
/// script's two fingers are 22 mm apart).
pub const ONE_HAND_MM: f64 = 30.0;

/// A hand estimated from where touches were found on `scene`'s target (`touches`, mm, plate
/// frame): what a rig knows of the hand without an oracle, for the shadow's lift. Each touch is
/// a touching fingertip at the first surface under its plate point; two within
/// [`ONE_HAND_MM`] are two fingers of one hand, the index on the left of the arm as
/// [`two_fingers_from`] has it. The arm is assumed to come in as the touch studies' arm does
/// (from -y, the paper's Fig. 12, turned where the fingers would reach into the target), since
/// the IR frames do not say where it is; a lone finger whose hand would then come near another
/// part of the target is posed as [`hand_of_at`] poses a scripted touch there (the arm turned,
/// the finger steeper), but a hand the user holds otherwise is not known. The hands' capsules
/// are merged into one. `None` without touches, or where no touch lies over the target.
pub fn hand_at_touches(scene: &optics::Scene, touches: &[DVec3]) -> Option<Hand> {
    use crate::experiments::ir::{SEGMENT_HOVER_MM, arm_direction};
    let on: Vec<(DVec3, DVec3)> = touches.iter().filter_map(|t| surface_under(scene, t.x, t.y)).collect();
    let mut used = vec![false; on.len()];
    let mut merged: Option<Hand> = None;
    for i in 0..on.len() {
        if used[i] {
            continue;
        }
        used[i] = true;
        let partner = (0..on.len())
            .filter(|&j| !used[j] && on[j].0.distance(on[i].0) <= ONE_HAND_MM)
            .min_by(|&a, &b| on[a].0.distance(on[i].0).total_cmp(&on[b].0.distance(on[i].0)));
        let hand = match partner {
            Some(j) => {
                used[j] = true;
                let centre = (on[i].0 + on[j].0) / 2.0;
                let from = arm_direction(scene, centre);
                // The index first: on the side of -(z x arm), as `two_fingers_from` puts it.
                let across = DVec3::Z.cross(DVec3::new(from.x, from.y, 0.0));
                let (a, b) = if (on[j].0 - on[i].0).dot(across) >= 0.0 { (on[i], on[j]) } else { (on[j], on[i]) };
                Hand::with_fingers(&[a, b], from, HandPose::Touching)
            }
            None => {
                let from = arm_direction(scene, on[i].0);
                one_finger_clear(scene, on[i], from, HandPose::Touching, (SEGMENT_HOVER_MM, false))
            }
        };
        merged = Some(match merged {
            None => hand,
            Some(mut m) => {
                m.capsules.extend(hand.capsules);
                m.fingertips.extend(hand.fingertips);
                m.contacts.extend(hand.contacts);
                m
            }
        });
    }
    merged
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_clear_drag_starts_as_a_clear_touch_and_follows_its_path() {
        let rig = rig::Rig::builtin("paper-bunny").unwrap();
        let scene = crate::scene_of(&rig, None, &optics::FluxConfig::preview()).unwrap();
        // Along the bunny's body (the map-scripted session's drag).
        let e = HandEvent {
            start_s: 0.0,
            end_s: 2.0,
            at_mm: [23.6, -2.9],
            pose: ScriptPose::Touch,
            hover_mm: 10.0,
            fingers: 1,
            to_mm: Some([43.6, -2.9]),
            clear: true,
        };
        let touch = HandEvent { to_mm: None, end_s: 1.0, ..e.clone() };
        // At its start, the clear touch's hand at that point.
        assert_eq!(hand_of_at(&scene, &e, 0.0), hand_of(&scene, &touch));
        // At each step, one fingertip on the surface under the step's point, touching.
        for k in 0..=e.step_at(e.end_s) {
            let t = k as f64 / e.step_at(e.end_s) as f64 * 2.0;
            let [x, y] = e.position_at(t);
            let hand = hand_of_at(&scene, &e, t).unwrap();
            let under = surface_under(&scene, x, y).unwrap().0;
            assert_eq!(hand.contacts.len(), 1);
            assert!(hand.contacts[0].distance(under) < 1e-9, "step {k}");
            assert_eq!(hand.pose, HandPose::Touching);
        }
    }

    #[test]
    fn a_hand_from_touches_puts_a_fingertip_on_each_and_pairs_the_near_ones() {
        let rig = rig::Rig::builtin("paper-plane").unwrap();
        let scene = crate::scene_of(&rig, None, &optics::FluxConfig::preview()).unwrap();
        assert!(hand_at_touches(&scene, &[]).is_none());
        // Off the target: no hand.
        assert!(hand_at_touches(&scene, &[DVec3::new(5000.0, 0.0, 0.0)]).is_none());
        let at = |x: f64, y: f64| surface_under(&scene, x, y).unwrap().0;
        // One touch: one extended finger, its contact the surface under the touch.
        let one = hand_at_touches(&scene, &[at(0.0, 0.0)]).unwrap();
        assert_eq!(one.contacts.len(), 1);
        assert!(one.contacts[0].distance(at(0.0, 0.0)) < 1e-9);
        // Two 22 mm apart: one hand of two fingers (one palm); two 100 mm apart: two hands.
        let pair = hand_at_touches(&scene, &[at(-11.0, 0.0), at(11.0, 0.0)]).unwrap();
        let apart = hand_at_touches(&scene, &[at(-50.0, 0.0), at(50.0, 0.0)]).unwrap();
        assert_eq!((pair.contacts.len(), apart.contacts.len()), (2, 2));
        let palms = |h: &Hand| h.capsules.iter().filter(|c| c.radius == 25.0).count();
        assert_eq!((palms(&one), palms(&pair), palms(&apart)), (1, 1, 2));
        // A pair is the two-finger hand the script poses there, whichever touch comes first.
        let two = crate::two_fingers_from(&scene, 0.0, -20.0, -DVec3::Y, HandPose::Touching).unwrap();
        for order in [[0, 1], [1, 0]] {
            let estimated = hand_at_touches(&scene, &order.map(|k| two.contacts[k])).unwrap();
            assert_eq!(estimated.capsules.len(), two.capsules.len());
            for (e, t) in estimated.capsules.iter().zip(&two.capsules) {
                assert!(e.a.distance(t.a) < 1e-6 && e.b.distance(t.b) < 1e-6 && e.radius == t.radius, "{order:?}");
            }
        }
        // Each fingertip sits over its contact, the fingertip's sphere meeting the surface.
        for h in [&one, &pair, &apart] {
            for (tip, c) in h.fingertips.iter().zip(&h.contacts) {
                let d = tip.distance(*c);
                assert!(d > 5.0 && d < 8.0, "fingertip {d:.2} mm from its contact");
            }
        }
    }

    #[test]
    fn scripts_parse_and_bad_ones_name_the_event() {
        let s = HandScript::parse(
            "[[event]]\nstart_s = 0.1\nend_s = 0.3\nat_mm = [0, 0]\npose = \"touch\"\n\
             [[event]]\nstart_s = 0.4\nend_s = 0.6\nat_mm = [10, 0]\npose = \"hover\"\nhover_mm = 12\nfingers = 2\n",
            "s.toml",
        )
        .unwrap();
        assert_eq!(s.event_at(0.2).map(|e| e.pose), Some(ScriptPose::Touch));
        assert!(s.event_at(0.35).is_none());
        assert_eq!(s.event_at(0.5).map(|e| e.hover_mm), Some(12.0));
        assert_eq!(s.duration_s(), 0.6);
        let overlap = "[[event]]\nstart_s = 0\nend_s = 1\nat_mm = [0, 0]\npose = \"touch\"\n\
                       [[event]]\nstart_s = 0.5\nend_s = 2\nat_mm = [0, 0]\npose = \"touch\"\n";
        let e = HandScript::parse(overlap, "s.toml").unwrap_err().to_string();
        assert!(e.contains("event[1].start_s"), "{e}");
        // A drag moves its fingertip in even steps of DRAG_STEP_MM and is a touch.
        let drag = HandScript::parse(
            "[[event]]\nstart_s = 1\nend_s = 2\nat_mm = [0, 0]\nto_mm = [10, 0]\npose = \"touch\"\n",
            "s.toml",
        )
        .unwrap();
        let d = &drag.events[0];
        assert_eq!((d.position_at(1.0), d.position_at(1.5), d.position_at(2.0)), ([0.0, 0.0], [6.0, 0.0], [10.0, 0.0]));
        assert_eq!((d.step_at(0.0), d.step_at(1.24), d.step_at(1.35), d.step_at(9.0)), (0, 1, 2, 5));
        let e = HandScript::parse(
            "[[event]]\nstart_s = 0\nend_s = 1\nat_mm = [0, 0]\nto_mm = [5, 0]\npose = \"hover\"\n",
            "s.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("event[0].to_mm") && e.contains("touch"), "{e}");
        let e = HandScript::parse("[[event]]\nstart_s = 0\nend_s = 1\nat_mm = [0, 0]\npose = \"poke\"\n", "s.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("s.toml"), "{e}");
        // `clear` is for one finger (a clear drag is fine).
        HandScript::parse(
            "[[event]]\nstart_s = 0\nend_s = 1\nat_mm = [0, 0]\nto_mm = [5, 0]\npose = \"touch\"\nclear = true\n",
            "s.toml",
        )
        .unwrap();
        let e = HandScript::parse(
            "[[event]]\nstart_s = 0\nend_s = 1\nat_mm = [0, 0]\nfingers = 2\npose = \"touch\"\nclear = true\n",
            "s.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("event[0].clear"), "{e}");
    }
}
