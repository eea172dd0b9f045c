//! Render and present: each job of the detection thread through the lookup, the compensation
//! where it is on, the shadow's lift where it is on, and the spots to the projector, with the latency from its IR frame to the
//! projector's presentation.

use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use anyhow::Result;
use devices::Projector;
use glam::DVec3;
use render::Lookup;

use crate::compensate::InLoop;
use crate::queue::Latest;
use crate::scene::Scene;
use crate::shadow::{Follow, Lifter};
use crate::{Args, Job};

/// What the presenter measured.
#[derive(Default)]
pub(crate) struct Shown {
    pub(crate) latency_ms: Vec<f64>,
    pub(crate) render_ms: Vec<f64>,
    pub(crate) compensate_ms: Vec<f64>,
    pub(crate) lift_ms: Vec<f64>,
    /// With the shadow lifted: per frame shown, the map the loop lifted it by (what it was made
    /// for, and the moment), if any.
    pub(crate) lifted_by: crate::animation::LiftedBy,
    pub(crate) dropped: u64,
    pub(crate) last_seq: u64,
}

/// Render each job through the lookup and show it; with `lifter`, its maps made on a thread of
/// their own ([`crate::shadow`]).
#[allow(clippy::too_many_arguments, reason = "the loop's pieces")]
pub(crate) fn present(
    args: &Args,
    scene: &Scene,
    (lookup, transport): (&Lookup, Option<&compensation::Transport>),
    lifter: Option<&Lifter<'_>>,
    projector: &mut Box<dyn Projector>,
    jobs: &Latest<Job>,
    status: &indicatif::ProgressBar,
    touches_now: &std::sync::atomic::AtomicUsize,
    fps: f64,
) -> Result<Shown> {
    let requests = Latest::new(1);
    let latest = std::sync::Mutex::new(None);
    std::thread::scope(|s| {
        if let Some(l) = lifter {
            s.spawn(|| l.serve(&requests, &latest));
        }
        // The map thread ends whatever the loop does, a panic included.
        struct CloseOnDrop<'q, T>(&'q Latest<T>);
        impl<T> Drop for CloseOnDrop<'_, T> {
            fn drop(&mut self) {
                self.0.close();
            }
        }
        let _close = CloseOnDrop(&requests);
        let mut follow = lifter.map(|l| Follow::new(l, &requests, &latest));
        let shown =
            present_loop(args, scene, (lookup, transport), follow.as_mut(), projector, jobs, status, touches_now, fps);
        let mut shown = shown?;
        shown.lift_ms = follow.map(|f| f.lift_ms).unwrap_or_default();
        Ok(shown)
    })
}

#[allow(clippy::too_many_arguments, reason = "the loop's pieces")]
fn present_loop(
    args: &Args,
    scene: &Scene,
    (lookup, transport): (&Lookup, Option<&compensation::Transport>),
    mut follow: Option<&mut Follow<'_, '_>>,
    projector: &mut Box<dyn Projector>,
    jobs: &Latest<Job>,
    status: &indicatif::ProgressBar,
    touches_now: &std::sync::atomic::AtomicUsize,
    fps: f64,
) -> Result<Shown> {
    let mut out = Shown::default();
    let mut frame = lookup.frame();
    let mut comp = transport.map(|t| InLoop::for_args(args, t, lookup)).transpose()?;
    let mut spotted = lookup.frame();
    let white = spot_white(lookup)?;
    let points: Vec<(usize, glam::Vec3)> = match args.spot_mm {
        Some(_) => lookup.iter().filter(|(_, p)| p.gain > 0.0).map(|(k, p)| (k, p.target.as_vec3())).collect(),
        None => Vec::new(),
    };
    let mut last_status = Instant::now();
    let started = Instant::now();
    let mut shown_frames = 0usize;
    while let Some(item) = jobs.pop(Duration::from_millis(100)) {
        // Nothing new (a stop closes the queues from the capture thread down).
        let Some(job) = item else { continue };
        let t0 = Instant::now();
        // Every frame is rendered, as content that moves would need: the figure is the loop's.
        lookup.gather_segments(&scene.contents(&job.state), &mut frame)?;
        out.render_ms.push(t0.elapsed().as_secs_f64() * 1e3);
        let mut show: &base::frame::RgbFrame = &frame;
        if let Some(c) = comp.as_mut() {
            let (done, ms) = c.frame(&job.state, &frame)?;
            out.compensate_ms.extend(ms);
            show = done;
        }
        // The lift and the spots go over a copy: the compensated frame is kept for the frames
        // until the next change.
        let map = follow.as_mut().and_then(|f| f.map_for(job.seq as f64 / fps, &job.spots));
        if map.is_some() || args.spot_mm.is_some() {
            spotted.rgb.copy_from_slice(&show.rgb);
            if let (Some(f), Some(m)) = (follow.as_mut(), map.as_ref()) {
                f.lift(m, &mut spotted.rgb)?;
            }
            if follow.is_some() {
                out.lifted_by.insert(job.seq, map.as_ref().map(|m| (m.key.clone(), m.t_s)));
            }
            if let Some(r) = args.spot_mm {
                overlay_spots(&points, &white, &job.spots, r, &mut spotted);
            }
            show = &spotted;
        }
        let presented = match projector.show(show) {
            Ok(t) => t,
            Err(devices::DeviceError::Timeout { .. }) => continue,
            Err(e) => return Err(e.into()),
        };
        out.last_seq = job.seq;
        out.latency_ms.push(presented.saturating_duration_since(job.captured).as_secs_f64() * 1e3);
        shown_frames += 1;
        if last_status.elapsed() > Duration::from_millis(250) {
            last_status = Instant::now();
            let mut recent: Vec<f64> = out.latency_ms.iter().rev().take(60).copied().collect();
            recent.sort_by(f64::total_cmp);
            status.set_message(format!(
                "{:.1} fps, latency {:.1} ms, {} touch(es), frame {} ({:.1} s)",
                shown_frames as f64 / started.elapsed().as_secs_f64().max(1e-9),
                recent.get(recent.len() / 2).copied().unwrap_or(f64::NAN),
                touches_now.load(Ordering::Relaxed),
                job.seq,
                job.seq as f64 / fps
            ));
            status.tick();
        }
    }
    Ok(out)
}

/// The frame that shows white on every lit pixel, for the spots.
fn spot_white(lookup: &Lookup) -> Result<base::frame::RgbFrame> {
    let mut white = lookup.frame();
    let n = lookup.segment_names().map_or(1, <[String]>::len);
    let contents = vec![render::SegmentContent::Colour([255, 255, 255]); n];
    lookup.gather_segments(&contents, &mut white)?;
    Ok(white)
}

/// White within `radius` mm of each spot; `points` are the lit pixels' target points (index,
/// point), read from the lookup once.
fn overlay_spots(
    points: &[(usize, glam::Vec3)],
    white: &base::frame::RgbFrame,
    spots: &[DVec3],
    radius: f64,
    frame: &mut base::frame::RgbFrame,
) {
    if spots.is_empty() {
        return;
    }
    let r2 = (radius * radius) as f32;
    let spots: Vec<glam::Vec3> = spots.iter().map(|s| s.as_vec3()).collect();
    for &(k, p) in points {
        if spots.iter().any(|s| s.distance_squared(p) <= r2) {
            frame.rgb[3 * k..3 * k + 3].copy_from_slice(&white.rgb[3 * k..3 * k + 3]);
        }
    }
}
