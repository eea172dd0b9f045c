//! Tracking touches across frames: stable ids, down / move / up events, a 1-euro filter against
//! jitter (Casiez, Roussel and Vogel, CHI 2012), and debounce.

use glam::DVec2;

use crate::{Result, TouchError};

/// The 1-euro filter of one coordinate pair: a low-pass filter whose cutoff rises with speed,
/// so slow motion is smoothed and fast motion is not delayed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OneEuro {
    min_cutoff: f64,
    beta: f64,
    d_cutoff: f64,
    last: Option<(f64, DVec2, DVec2)>,
}

impl OneEuro {
    /// A filter with minimum cutoff `min_cutoff` (Hz), speed coefficient `beta` and derivative
    /// cutoff `d_cutoff` (Hz).
    pub fn new(min_cutoff: f64, beta: f64, d_cutoff: f64) -> Self {
        Self { min_cutoff, beta, d_cutoff, last: None }
    }

    fn alpha(cutoff: f64, dt: f64) -> f64 {
        let tau = 1.0 / (2.0 * std::f64::consts::PI * cutoff);
        1.0 / (1.0 + tau / dt)
    }

    /// Filter sample `x` taken at time `t` (seconds).
    pub fn filter(&mut self, t: f64, x: DVec2) -> DVec2 {
        let Some((t0, x0, dx0)) = self.last else {
            self.last = Some((t, x, DVec2::ZERO));
            return x;
        };
        let dt = (t - t0).max(1e-6);
        let dx = (x - x0) / dt;
        let a_d = Self::alpha(self.d_cutoff, dt);
        let dx_hat = dx0 + (dx - dx0) * a_d;
        let cutoff = self.min_cutoff + self.beta * dx_hat.length();
        let a = Self::alpha(cutoff, dt);
        let x_hat = x0 + (x - x0) * a;
        self.last = Some((t, x_hat, dx_hat));
        x_hat
    }
}

/// The tracker's settings.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackerConfig {
    /// Farthest a touch moves between frames and keeps its id (px).
    pub max_jump_px: f64,
    /// Frames a candidate must be seen in a row before it goes down (debounce).
    pub down_frames: u32,
    /// Frames a touch may be missing before it goes up (debounce).
    pub up_frames: u32,
    /// 1-euro minimum cutoff (Hz).
    pub min_cutoff_hz: f64,
    /// 1-euro speed coefficient (per px/s).
    pub beta: f64,
    /// 1-euro derivative cutoff (Hz).
    pub d_cutoff_hz: f64,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        Self { max_jump_px: 40.0, down_frames: 2, up_frames: 3, min_cutoff_hz: 1.0, beta: 0.01, d_cutoff_hz: 1.0 }
    }
}

impl TrackerConfig {
    /// Check the values: `max_jump_px`, `min_cutoff_hz` and `d_cutoff_hz` finite and positive,
    /// `beta` finite and not negative, `down_frames` at least 1. Any `up_frames` is valid (0: a
    /// touch goes up in the first frame it is missing).
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &str, value: String, fix: &str| {
            Err(TouchError::InvalidValue { field: format!("tracker.{field}"), value, fix: fix.into() })
        };
        if !(self.max_jump_px.is_finite() && self.max_jump_px > 0.0) {
            return bad("max_jump_px", self.max_jump_px.to_string(), "must be finite and positive (px)");
        }
        if self.down_frames == 0 {
            return bad("down_frames", self.down_frames.to_string(), "must be at least 1 (frames seen before down)");
        }
        if !(self.min_cutoff_hz.is_finite() && self.min_cutoff_hz > 0.0) {
            return bad("min_cutoff_hz", self.min_cutoff_hz.to_string(), "must be finite and positive (Hz)");
        }
        if !(self.beta.is_finite() && self.beta >= 0.0) {
            return bad("beta", self.beta.to_string(), "must be finite and >= 0 (0: a fixed cutoff)");
        }
        if !(self.d_cutoff_hz.is_finite() && self.d_cutoff_hz > 0.0) {
            return bad("d_cutoff_hz", self.d_cutoff_hz.to_string(), "must be finite and positive (Hz)");
        }
        Ok(())
    }
}

/// What happened to a touch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum TouchPhase {
    /// It started.
    Down,
    /// It moved (or stayed).
    Move,
    /// It ended.
    Up,
}

/// One touch's event in a frame.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TouchEvent {
    /// Stable id (session id in TUIO terms).
    pub id: u32,
    /// Down, move or up.
    pub phase: TouchPhase,
    /// Filtered position (px).
    pub position: DVec2,
    /// Velocity of the filtered position (px/s).
    pub velocity: DVec2,
}

/// A touch that is down now ([`Tracker::active`]).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ActiveTouch {
    /// Stable id (as in its [`TouchEvent`]s).
    pub id: u32,
    /// Filtered position (px).
    pub position: DVec2,
    /// Velocity of the filtered position (px/s).
    pub velocity: DVec2,
}

#[derive(Debug, Clone)]
struct Track {
    id: u32,
    raw: DVec2,
    filtered: DVec2,
    velocity: DVec2,
    seen: u32,
    missing: u32,
    down: bool,
    filter: OneEuro,
    t: f64,
}

/// Stable ids over frames.
#[derive(Debug, Clone)]
pub struct Tracker {
    config: TrackerConfig,
    tracks: Vec<Track>,
    next_id: u32,
}

impl Tracker {
    /// A tracker with these settings, taken as they are (a `down_frames` of 0 acts as 1); see
    /// [`Self::try_new`] for one that checks them.
    pub fn new(config: TrackerConfig) -> Self {
        Self { config, tracks: Vec::new(), next_id: 1 }
    }

    /// A tracker with these settings, once they pass [`TrackerConfig::validate`].
    pub fn try_new(config: TrackerConfig) -> Result<Self> {
        config.validate()?;
        Ok(Self::new(config))
    }

    /// The touches that are down now (and were seen in the last frame).
    pub fn active(&self) -> impl Iterator<Item = ActiveTouch> + '_ {
        self.tracks.iter().filter(|t| t.down && t.missing == 0).map(|t| ActiveTouch {
            id: t.id,
            position: t.filtered,
            velocity: t.velocity,
        })
    }

    /// Feed the touch candidates of the frame at time `t` (seconds); get this frame's events.
    pub fn update(&mut self, t: f64, candidates: &[DVec2]) -> Vec<TouchEvent> {
        let matched = self.follow(t, candidates);
        self.start(t, candidates, &matched);
        self.report()
    }

    /// Pair the tracks with `candidates`, greedily, closest pairs first, within `max_jump_px`
    /// of where each was last seen; filter the paired ones to their new position and count the
    /// others missing. Returns which candidates were paired.
    fn follow(&mut self, t: f64, candidates: &[DVec2]) -> Vec<bool> {
        let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
        for (ti, tr) in self.tracks.iter().enumerate() {
            for (ci, p) in candidates.iter().enumerate() {
                let d = (*p - tr.raw).length();
                if d <= self.config.max_jump_px {
                    pairs.push((d, ti, ci));
                }
            }
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (mut track_used, mut cand_used) = (vec![false; self.tracks.len()], vec![false; candidates.len()]);
        for (_, ti, ci) in pairs {
            if track_used[ti] || cand_used[ci] {
                continue;
            }
            track_used[ti] = true;
            cand_used[ci] = true;
            let tr = &mut self.tracks[ti];
            let p = candidates[ci];
            let f = tr.filter.filter(t, p);
            let dt = (t - tr.t).max(1e-6);
            tr.velocity = (f - tr.filtered) / dt;
            tr.filtered = f;
            tr.raw = p;
            tr.seen += 1;
            tr.missing = 0;
            tr.t = t;
        }
        for (ti, used) in track_used.iter().enumerate() {
            if !used {
                self.tracks[ti].missing += 1;
                self.tracks[ti].seen = 0;
            }
        }
        cand_used
    }

    /// A new track, not yet down, for each candidate that `matched` says no track took.
    fn start(&mut self, t: f64, candidates: &[DVec2], matched: &[bool]) {
        let c = self.config;
        for (ci, used) in matched.iter().enumerate() {
            if !used {
                let p = candidates[ci];
                let mut filter = OneEuro::new(c.min_cutoff_hz, c.beta, c.d_cutoff_hz);
                filter.filter(t, p);
                self.tracks.push(Track {
                    id: 0,
                    raw: p,
                    filtered: p,
                    velocity: DVec2::ZERO,
                    seen: 1,
                    missing: 0,
                    down: false,
                    filter,
                    t,
                });
            }
        }
    }

    /// This frame's events: down for a candidate seen `down_frames` frames in a row, move for a
    /// touch seen now, up for one missing more than `up_frames` (then dropped); a candidate
    /// missed before it went down is dropped unreported.
    fn report(&mut self) -> Vec<TouchEvent> {
        let c = self.config;
        let mut events = Vec::new();
        let mut next_id = self.next_id;
        self.tracks.retain_mut(|tr| {
            if tr.down {
                if tr.missing > c.up_frames {
                    events.push(TouchEvent {
                        id: tr.id,
                        phase: TouchPhase::Up,
                        position: tr.filtered,
                        velocity: DVec2::ZERO,
                    });
                    return false;
                }
                if tr.missing == 0 {
                    events.push(TouchEvent {
                        id: tr.id,
                        phase: TouchPhase::Move,
                        position: tr.filtered,
                        velocity: tr.velocity,
                    });
                }
                true
            } else if tr.missing > 0 {
                false // a candidate that did not last: never reported
            } else {
                if tr.seen >= c.down_frames.max(1) {
                    tr.down = true;
                    tr.id = next_id;
                    next_id += 1;
                    events.push(TouchEvent {
                        id: tr.id,
                        phase: TouchPhase::Down,
                        position: tr.filtered,
                        velocity: tr.velocity,
                    });
                }
                true
            }
        });
        self.next_id = next_id;
        events
    }
}
