//! The hand's soft shadow lifted in the loop (`--lift-shadow`): where the hand stands between
//! the plate and the target, each projector pixel's light is raised by the inverse of what its
//! target point still sees of the plate ([`compensation::ShadowLift`]), within white.
//!
//! The hand (`--shadow-hand`): by default estimated from the touches the loop found
//! ([`simrig::script::hand_at_touches`]: a touching fingertip at each touch's surface point,
//! two close ones fingers of one hand, the arm assumed to come in as the touch studies' arm
//! does), which works on any rig but knows nothing of a hand that hovers or of the arm's true
//! direction; or, on the simulated rig, the scripted hand itself (an oracle of where the hand
//! is, as the compensation issue allows: "capsules from the simulated hand"). A new map is asked
//! for when a touch comes, goes or moves more than [`MOVE_MM`].
//!
//! Its visibility map takes far longer than a frame
//! ([`compensation::ShadowLift::visibility`] over the lit blocks; its time is in
//! `docs/interactive.md`), so it is computed on threads
//! of its own for each new pose of the hand, and the presenter lifts each frame by the latest
//! map made for the hand under way: the loop never waits for it, and the first frames of a
//! touch, and a drag's shadow, trail the hand by the map's time. The animation lifts each of its
//! frames as the loop did (by the map the loop had then, or not at all), so what
//! `session.json` measures holds that lag.
//!
//! Assumptions, named: the twins light every hole (no mask), so every hole counts; the lift is
//! open loop and leaves some of the shadow (the forward model also loses the stray light the
//! hand cuts; `session.json`'s `shadow` measures what the view keeps).

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use compensation::ShadowLift;
use glam::DVec3;

use crate::queue::Latest;

/// Projector pixels a block of the lift, across and down (about 4 mm on the paper's plane, 3
/// on the bunny: the penumbra is tens of millimetres). A map's time goes with the blocks.
const BLOCK_PX: usize = 16;

/// A touch that moved this far (mm) from where its map was made for asks for a new map.
pub(crate) const MOVE_MM: f64 = 3.0;
/// A map made for touches each within this distance (mm) of the touches now is still this
/// hand's (one that lifted off and came down elsewhere is not).
const SAME_HAND_MM: f64 = 15.0;

/// Where the lift's hand comes from (`--shadow-hand`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum ShadowHand {
    /// Estimated from the touches the loop found (any rig).
    Touches,
    /// The simulated rig's scripted hand (an oracle, to compare with).
    Script,
}

/// `--shadow-hand` checked against `--lift-shadow` and the session (`scripted`: the simulated
/// IR camera follows a script).
pub(crate) fn check_hand(lift_shadow: bool, hand: Option<ShadowHand>, scripted: bool) -> Result<()> {
    anyhow::ensure!(
        hand.is_none() || lift_shadow,
        "--shadow-hand says whose shadow --lift-shadow lifts; give both, or neither"
    );
    anyhow::ensure!(
        hand != Some(ShadowHand::Script) || scripted,
        "--shadow-hand script follows the simulated IR camera's scripted hand; on a rig with an IR camera device use --shadow-hand touches"
    );
    Ok(())
}

/// What a map was made for: the script's event and drag step, or the touches found (their
/// surface points on a 0.5 mm grid).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub(crate) enum MapKey {
    Script(usize, usize),
    Touches(Vec<[i64; 3]>),
}

impl MapKey {
    fn of_touches(spots: &[DVec3]) -> MapKey {
        MapKey::Touches(spots.iter().map(|p| (*p * 2.0).round().as_i64vec3().to_array()).collect())
    }

    fn touches(&self) -> Vec<DVec3> {
        match self {
            MapKey::Script(..) => Vec::new(),
            MapKey::Touches(q) => q.iter().map(|q| glam::I64Vec3::from_array(*q).as_dvec3() / 2.0).collect(),
        }
    }

    /// Whether a map made for `self` still shows the hand of `now`: the same event of the
    /// script; or every touch of `now` within [`SAME_HAND_MM`] of one of the map's (a finger
    /// that lifted off first leaves the map in use; one that came down elsewhere does not).
    fn same_hand(&self, now: &MapKey) -> bool {
        match (self, now) {
            (MapKey::Script(a, _), MapKey::Script(b, _)) => a == b,
            (MapKey::Touches(_), MapKey::Touches(_)) => {
                let (a, b) = (self.touches(), now.touches());
                b.iter().all(|p| a.iter().any(|q| q.distance(*p) <= SAME_HAND_MM))
            }
            _ => false,
        }
    }

    /// Whether the hand `now` needs a map of its own, the last asked for being `asked`: a new
    /// event or drag step of the script; touches that came, went or moved more than
    /// [`MOVE_MM`] from those asked for.
    fn asks_anew(asked: Option<&MapKey>, now: Option<&MapKey>) -> bool {
        match (asked, now) {
            (Some(a @ MapKey::Touches(_)), Some(n @ MapKey::Touches(_))) => {
                let (a, n) = (a.touches(), n.touches());
                a.len() != n.len() || n.iter().any(|p| a.iter().all(|q| q.distance(*p) > MOVE_MM))
            }
            (a, n) => a != n,
        }
    }
}

/// A visibility map: what it was made for, the moment it was made for, and each block's
/// visibility.
#[derive(Clone)]
pub(crate) struct Map {
    pub(crate) key: MapKey,
    pub(crate) t_s: f64,
    vis: Arc<Vec<f32>>,
}

/// The lift and the hand it follows.
pub(crate) struct Lifter<'a> {
    lift: ShadowLift,
    /// The scripted hand, where the lift follows it; else the touches.
    script: Option<&'a simrig::HandScript>,
    scene: &'a optics::Scene,
    pool: rayon::ThreadPool,
}

impl<'a> Lifter<'a> {
    /// The lift over `lookup`'s lit pixels over `scene`, following `script`'s hand where one is
    /// given, else the touches found.
    pub(crate) fn new(
        lookup: &render::Lookup,
        script: Option<&'a simrig::HandScript>,
        scene: &'a optics::Scene,
    ) -> Result<Lifter<'a>> {
        let lift =
            ShadowLift::new(lookup, scene, None, BLOCK_PX, render::Response::default()).context("--lift-shadow")?;
        let pool = crate::queue::own_pool("shadow", "--lift-shadow")?;
        Ok(Lifter { lift, script, scene, pool })
    }

    /// What the hand is at `t_s`, with the touches found on the frame `spots`: the script's
    /// event and drag step, or the touches; `None` where there is no hand to lift for.
    fn key_at(&self, t_s: f64, spots: &[DVec3]) -> Option<MapKey> {
        match self.script {
            Some(s) => s.pose_at(t_s).map(|(e, k)| MapKey::Script(e, k)),
            None if spots.is_empty() => None,
            None => Some(MapKey::of_touches(spots)),
        }
    }

    /// The visibility of each block past the hand of `key` at `t_s`; `None` where there is no
    /// such hand (the target not under its fingertips).
    pub(crate) fn map(&self, key: &MapKey, t_s: f64) -> Option<Map> {
        let hand = match (key, self.script) {
            (MapKey::Script(e, _), Some(s)) => simrig::script::hand_of_at(self.scene, s.events.get(*e)?, t_s)?,
            (MapKey::Touches(_), _) => simrig::script::hand_at_touches(self.scene, &key.touches())?,
            (MapKey::Script(..), None) => return None,
        };
        let occluder = hand.occluder();
        let vis = self.pool.install(|| self.lift.visibility(&occluder));
        Some(Map { key: key.clone(), t_s, vis: Arc::new(vis) })
    }

    /// Lift `rgb` (a frame of the lookup's size) by `map`.
    pub(crate) fn lift(&self, map: &Map, rgb: &mut [u8]) -> Result<compensation::LiftStats> {
        Ok(self.lift.lift_rgb8(&map.vis, rgb)?)
    }

    /// Make the map of each hand asked for on `requests` (the latest only, when they come
    /// faster than it works), leaving it in `latest`, until `requests` closes.
    pub(crate) fn serve(&self, requests: &Latest<(MapKey, f64)>, latest: &Mutex<Option<Map>>) {
        while let Some(item) = requests.pop(Duration::from_millis(100)) {
            let Some((key, t_s)) = item else { continue };
            let map = self.map(&key, t_s);
            *latest.lock().unwrap_or_else(|e| e.into_inner()) = map;
        }
    }
}

/// The presenter's side: asks for a map when the hand changes, and lifts each frame by the
/// latest map made for the hand under way.
pub(crate) struct Follow<'l, 'a> {
    lifter: &'l Lifter<'a>,
    requests: &'l Latest<(MapKey, f64)>,
    latest: &'l Mutex<Option<Map>>,
    asked: Option<MapKey>,
    /// Per frame lifted (ms).
    pub(crate) lift_ms: Vec<f64>,
}

impl<'l, 'a> Follow<'l, 'a> {
    pub(crate) fn new(
        lifter: &'l Lifter<'a>,
        requests: &'l Latest<(MapKey, f64)>,
        latest: &'l Mutex<Option<Map>>,
    ) -> Self {
        Follow { lifter, requests, latest, asked: None, lift_ms: Vec::new() }
    }

    /// The map to lift the frame shown at session time `t_s` by, the frame's touches found at
    /// `spots`: the latest made for the hand under way, if one is there yet (asking for the
    /// hand's own when it is new: a new event of the script, or touches that came, went or
    /// moved more than [`MOVE_MM`] from those of the last asked).
    pub(crate) fn map_for(&mut self, t_s: f64, spots: &[DVec3]) -> Option<Map> {
        let now = self.lifter.key_at(t_s, spots);
        if MapKey::asks_anew(self.asked.as_ref(), now.as_ref()) {
            if let Some(k) = &now {
                self.requests.push((k.clone(), t_s));
            }
            self.asked = now.clone();
        }
        let now = now?;
        let map = self.latest.lock().unwrap_or_else(|e| e.into_inner()).clone();
        // A map of another hand (an earlier event, touches elsewhere) is not this one's shadow.
        map.filter(|m| m.key.same_hand(&now))
    }

    /// Lift `rgb` by `map`, timed.
    pub(crate) fn lift(&mut self, map: &Map, rgb: &mut [u8]) -> Result<()> {
        let t0 = Instant::now();
        self.lifter.lift(map, rgb)?;
        self.lift_ms.push(t0.elapsed().as_secs_f64() * 1e3);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_map_is_asked_for_when_the_hand_changes_and_kept_while_it_is_the_same_hand() {
        let at =
            |points: &[[f64; 3]]| MapKey::of_touches(&points.iter().map(|p| DVec3::from_array(*p)).collect::<Vec<_>>());
        let one = at(&[[0.0, 0.0, -300.0]]);
        // A finger that moved 2 mm asks for nothing; 4 mm, a map of its own.
        assert!(!MapKey::asks_anew(Some(&one), Some(&at(&[[2.0, 0.0, -300.0]]))));
        assert!(MapKey::asks_anew(Some(&one), Some(&at(&[[4.0, 0.0, -300.0]]))));
        // A touch that comes, one more, one fewer, the hand gone, the script's next step.
        assert!(MapKey::asks_anew(None, Some(&one)));
        let two = at(&[[0.0, 0.0, -300.0], [22.0, 0.0, -300.0]]);
        assert!(MapKey::asks_anew(Some(&one), Some(&two)) && MapKey::asks_anew(Some(&two), Some(&one)));
        assert!(!MapKey::asks_anew(None, None));
        // The hand gone: the change is noted (nothing is asked for), so its next touch asks.
        assert!(MapKey::asks_anew(Some(&one), None));
        assert!(MapKey::asks_anew(Some(&MapKey::Script(0, 0)), Some(&MapKey::Script(0, 1))));
        assert!(!MapKey::asks_anew(Some(&MapKey::Script(2, 1)), Some(&MapKey::Script(2, 1))));
        // The map stays in use for the same hand: within 15 mm, or one of its two fingers up.
        assert!(one.same_hand(&at(&[[10.0, 0.0, -300.0]])) && two.same_hand(&at(&[[21.0, 0.0, -300.0]])));
        // Not for a touch that came down 20 mm away, nor for a second finger the map lacks.
        assert!(
            !one.same_hand(&at(&[[20.0, 0.0, -300.0]]))
                && !one.same_hand(&at(&[[0.0, 0.0, -300.0], [40.0, 0.0, -300.0]]))
        );
        // The script's map is its event's, whatever the drag's step; never a touches' map.
        assert!(
            MapKey::Script(3, 0).same_hand(&MapKey::Script(3, 5))
                && !MapKey::Script(3, 0).same_hand(&MapKey::Script(4, 0))
        );
        assert!(!MapKey::Script(0, 0).same_hand(&one) && !one.same_hand(&MapKey::Script(0, 0)));
        // The key keeps the touches to 0.5 mm.
        assert!(at(&[[1.26, -3.0, -300.1]]).touches()[0].distance(DVec3::new(1.5, -3.0, -300.0)) < 1e-9);
    }
}
