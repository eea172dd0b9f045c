//! The hand's soft shadow lifted in the loop (`--lift-shadow`): where the hand stands between
//! the plate and the target, each projector pixel's light is raised by the inverse of what its
//! target point still sees of the plate ([`compensation::ShadowLift`]), within white.
//!
//! The hand: the loop does not estimate it from the IR frames, so the lift needs the simulated
//! rig's scripted hand (an oracle of where the hand is, as the compensation issue allows:
//! "capsules from the simulated hand"). Its visibility map takes far longer than a frame
//! ([`compensation::ShadowLift::visibility`] over the lit blocks; its time is in
//! `docs/interactive.md`), so it is computed on threads
//! of its own for each new pose of the hand, and the presenter lifts each frame by the latest
//! map made for the event under way: the loop never waits for it, and the first frames of a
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

use crate::queue::Latest;

/// Projector pixels a block of the lift, across and down (about 4 mm on the paper's plane, 3
/// on the bunny: the penumbra is tens of millimetres). A map's time goes with the blocks.
const BLOCK_PX: usize = 16;

/// A visibility map: the pose (the script's event, a drag's step) and the moment it was made
/// for, and each block's visibility.
#[derive(Clone)]
pub(crate) struct Map {
    pub(crate) pose: (usize, usize),
    pub(crate) t_s: f64,
    vis: Arc<Vec<f32>>,
}

/// The lift and the hand it follows.
pub(crate) struct Lifter<'a> {
    lift: ShadowLift,
    script: &'a simrig::HandScript,
    scene: &'a optics::Scene,
    pool: rayon::ThreadPool,
}

impl<'a> Lifter<'a> {
    /// The lift over `lookup`'s lit pixels, following `script`'s hand over `scene`.
    pub(crate) fn new(
        lookup: &render::Lookup,
        script: &'a simrig::HandScript,
        scene: &'a optics::Scene,
    ) -> Result<Lifter<'a>> {
        let lift =
            ShadowLift::new(lookup, scene, None, BLOCK_PX, render::Response::default()).context("--lift-shadow")?;
        let pool = crate::own_pool("shadow", "--lift-shadow")?;
        Ok(Lifter { lift, script, scene, pool })
    }

    /// The pose of the hand at `t_s` (the script's event and drag step), if one is under way.
    pub(crate) fn pose_at(&self, t_s: f64) -> Option<(usize, usize)> {
        self.script.pose_at(t_s)
    }

    /// The visibility of each block past the hand of `pose` at `t_s`; `None` where the script
    /// poses no hand there (the target not under its fingertips).
    pub(crate) fn map(&self, pose: (usize, usize), t_s: f64) -> Option<Map> {
        let event = self.script.events.get(pose.0)?;
        let hand = simrig::script::hand_of_at(self.scene, event, t_s)?;
        let occluder = hand.occluder();
        let vis = self.pool.install(|| self.lift.visibility(&occluder));
        Some(Map { pose, t_s, vis: Arc::new(vis) })
    }

    /// Lift `rgb` (a frame of the lookup's size) by `map`.
    pub(crate) fn lift(&self, map: &Map, rgb: &mut [u8]) -> Result<compensation::LiftStats> {
        Ok(self.lift.lift_rgb8(&map.vis, rgb)?)
    }

    /// Make the map of each pose asked for on `requests` (the latest only, when they come
    /// faster than it works), leaving it in `latest`, until `requests` closes.
    pub(crate) fn serve(&self, requests: &Latest<((usize, usize), f64)>, latest: &Mutex<Option<Map>>) {
        while let Some(item) = requests.pop(Duration::from_millis(100)) {
            let Some((pose, t_s)) = item else { continue };
            let map = self.map(pose, t_s);
            *latest.lock().unwrap_or_else(|e| e.into_inner()) = map;
        }
    }
}

/// The presenter's side: asks for a map when the hand's pose changes, and lifts each frame by
/// the latest map made for the event under way.
pub(crate) struct Follow<'l, 'a> {
    lifter: &'l Lifter<'a>,
    requests: &'l Latest<((usize, usize), f64)>,
    latest: &'l Mutex<Option<Map>>,
    asked: Option<(usize, usize)>,
    /// Per frame lifted (ms).
    pub(crate) lift_ms: Vec<f64>,
}

impl<'l, 'a> Follow<'l, 'a> {
    pub(crate) fn new(
        lifter: &'l Lifter<'a>,
        requests: &'l Latest<((usize, usize), f64)>,
        latest: &'l Mutex<Option<Map>>,
    ) -> Self {
        Follow { lifter, requests, latest, asked: None, lift_ms: Vec::new() }
    }

    /// The map to lift the frame shown at session time `t_s` by: the latest made for the event
    /// under way, if one is there yet (asking for the pose's own when it is new).
    pub(crate) fn map_for(&mut self, t_s: f64) -> Option<Map> {
        let pose = self.lifter.pose_at(t_s);
        if pose != self.asked {
            if let Some(p) = pose {
                self.requests.push((p, t_s));
            }
            self.asked = pose;
        }
        let pose = pose?;
        let map = self.latest.lock().unwrap_or_else(|e| e.into_inner()).clone();
        // A map of an earlier event is another hand's shadow: not this one's.
        map.filter(|m| m.pose.0 == pose.0)
    }

    /// Lift `rgb` by `map`, timed.
    pub(crate) fn lift(&mut self, map: &Map, rgb: &mut [u8]) -> Result<()> {
        let t0 = Instant::now();
        self.lifter.lift(map, rgb)?;
        self.lift_ms.push(t0.elapsed().as_secs_f64() * 1e3);
        Ok(())
    }
}
