//! The session as an animated GIF (simulated rig): the visible camera twin's view of each state
//! beside the IR frames, the tracker's touches circled. Where `ffmpeg` is installed (on the
//! `PATH`), the same frames also go to an MP4 (H.264, [`Mp4`]); where it is not, or it fails,
//! the session says so and keeps the GIF.
//!
//! The scripted hand is in the view twice. Its soft shadow on the target is the visible camera
//! twin's: set to the frame's moment ([`devices::sim::ViewerClock`]), the twin renders the
//! target with the hand's capsules cutting the converging and stray light they are in the way
//! of (one render of the simulated plate per state and pose of the hand). And the hand itself
//! is drawn over it: its capsules ray-cast from the visible camera's pose (the twin's,
//! `simrig::Viewer::for_target`), where they lie in front of the target, skin-coloured and
//! shaded by their normal, a picture of where the hand is, not a simulation of the light on
//! it. The IR frames beside show the hand as the touch camera sees it.
//!
//! The shadow is measured on the way ([`reports::SessionShadow`]): per frame with a hand, each
//! view pixel's target point gets the plate's visibility past the hand (on every 8th pixel
//! across and down, [`compensation::PlateWeights`]); where it is below 0.9 the view's
//! light with the hand is summed against the same state's view without it, and likewise
//! where it is above 0.99 (the rest). Pixels the hand covers in the view are left out, and so
//! are pixels darker than 8 DN without the hand (the camera's noise and its clipping at 0).

use std::collections::HashMap;

use anyhow::{Context, Result};
use devices::{Camera, GrayFrame, Projector};
use render::Lookup;

use crate::compensate::InLoop;
use crate::scene::Scene;
use crate::shadow::{Lifter, MapKey};
use crate::{GIF_FPS, Kept};

/// View pixels a visibility sample stands for, across and down (about 2 mm on the target in
/// the default viewer; the penumbra is tens).
const VIS_STEP: usize = 8;
/// Below this visibility a view pixel is in the shadow; above [`REST_VISIBILITY`], the rest.
const SHADOW_VISIBILITY: f32 = 0.9;
const REST_VISIBILITY: f32 = 0.99;
/// View pixels darker than this without the hand (DN) are not counted.
const DARK_DN: u8 = 8;

/// The skin's colour in the view (sRGB), at full light.
const SKIN: [f64; 3] = [235.0, 185.0, 150.0];

/// The scripted hand as the visible camera sees it: per view pixel, the shade (0 to 1) of the
/// hand where it lies in front of the target, `None` elsewhere; and what the target points the
/// view samples see of the plate, for the shadow's measure.
struct HandView {
    viewer: simrig::Viewer,
    /// The distance to the target along each pixel's ray (infinite where it misses).
    depth: Vec<f64>,
    /// Every [`VIS_STEP`]-th pixel across and down: its index among `plate`'s points, where its
    /// ray meets the target.
    at: Vec<Option<usize>>,
    /// Those pixels' target points and what they see of the plate (the hand-free weights).
    plate: compensation::PlateWeights,
}

impl HandView {
    fn new(scene: &optics::Scene, width: usize, height: usize) -> Result<HandView> {
        use rayon::prelude::*;
        let viewer = simrig::Viewer::for_target(scene.target(), width, height)?;
        let caster = geometry::RayCaster::new(scene.target());
        let pin = viewer.pinhole;
        let mesh = scene.target();
        let hits: Vec<Option<geometry::Hit>> = (0..width * height)
            .into_par_iter()
            .map(|i| {
                let u = pin.ray(glam::DVec2::new((i % width) as f64 + 0.5, (i / width) as f64 + 0.5));
                caster.first_hit(pin.position, u, 0.0, f64::INFINITY, None)
            })
            .collect();
        let depth = hits.iter().map(|h| h.as_ref().map_or(f64::INFINITY, |h| h.t)).collect();
        let (sw, sh) = (width.div_ceil(VIS_STEP), height.div_ceil(VIS_STEP));
        let mut at: Vec<Option<usize>> = vec![None; sw * sh];
        let (mut points, mut normals) = (Vec::new(), Vec::new());
        for sy in 0..sh {
            for sx in 0..sw {
                let (x, y) =
                    ((sx * VIS_STEP + VIS_STEP / 2).min(width - 1), (sy * VIS_STEP + VIS_STEP / 2).min(height - 1));
                if let Some(hit) = &hits[y * width + x] {
                    let u = pin.ray(glam::DVec2::new(x as f64 + 0.5, y as f64 + 0.5));
                    at[sy * sw + sx] = Some(points.len());
                    points.push(pin.position + u * hit.t);
                    normals.push(mesh.cross(hit.triangle as usize).normalize_or_zero());
                }
            }
        }
        let plate = compensation::PlateWeights::new(scene, points, normals, None)?;
        Ok(HandView { viewer, depth, at, plate })
    }

    /// The plate's visibility past `hand` at every view pixel's target point (sampled every
    /// [`VIS_STEP`] pixels, each pixel taking its sample's); `None` where the pixel's ray misses
    /// the target.
    fn visibility(&self, hand: &simrig::Hand) -> Vec<Option<f32>> {
        let (w, h) = (self.viewer.pinhole.width, self.viewer.pinhole.height);
        let sw = w.div_ceil(VIS_STEP);
        let vis = self.plate.visibility(&hand.occluder());
        (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                if !self.depth[i].is_finite() {
                    return None;
                }
                self.at[(y / VIS_STEP) * sw + x / VIS_STEP].map(|k| vis[k])
            })
            .collect()
    }

    fn shade(&self, hand: &simrig::Hand) -> Vec<Option<f64>> {
        use rayon::prelude::*;
        let occluder = hand.occluder();
        let pin = self.viewer.pinhole;
        (0..self.depth.len())
            .into_par_iter()
            .map(|i| {
                let u = pin.ray(glam::DVec2::new((i % pin.width) as f64 + 0.5, (i / pin.width) as f64 + 0.5));
                let t_max = if self.depth[i].is_finite() { self.depth[i] } else { 1e6 };
                occluder.first_hit(pin.position, u, t_max).map(|(_, _, n)| 0.3 + 0.7 * n.dot(-u).max(0.0))
            })
            .collect()
    }
}

/// How a state is shown: the scene's looks through the lookup, compensated where it is on, the
/// hand's shadow lifted where that is on.
pub(crate) struct Look<'a, 'b> {
    pub(crate) scene: &'b Scene,
    pub(crate) lookup: &'b Lookup,
    pub(crate) compensate: Option<InLoop<'a>>,
    /// The shadow's lift, and per frame shown the map the loop lifted it by (what it was made
    /// for and the moment; `None` where the loop had no map of the hand yet).
    pub(crate) lift: Option<(&'b Lifter<'b>, &'b LiftedBy)>,
}

/// Per IR frame shown, the map the loop lifted it by.
pub(crate) type LiftedBy = HashMap<u64, Option<(MapKey, f64)>>;

/// A view with the hand or lifted: the state, the scripted hand's pose (none where the loop
/// lifted a frame without a hand in view: a touch the tracker still held after the hand left,
/// or a false one), and what the map the frame was lifted by was made for.
type HandKey = (Vec<usize>, Option<(usize, usize)>, Option<MapKey>);

/// The scripted hand: where it is at each moment, and the visible camera twin's clock (to see
/// its shadow; without one the view shows no shadow).
pub(crate) struct Hand<'a> {
    pub(crate) script: &'a simrig::HandScript,
    pub(crate) scene: &'a optics::Scene,
    pub(crate) clock: Option<&'a devices::sim::ViewerClock>,
}

/// What [`write_animation`] wrote and measured.
pub(crate) struct Written {
    /// Whether the MP4 was written.
    pub(crate) mp4: bool,
    /// The hand's shadow in the view, where a hand was in it.
    pub(crate) shadow: Option<reports::SessionShadow>,
}

/// The map the loop lifted frame `seq` by, where the shadow was lifted.
fn lifted_by(lift: Option<(&Lifter<'_>, &LiftedBy)>, seq: u64) -> Option<(MapKey, f64)> {
    lift.and_then(|(_, by)| by.get(&seq).cloned().flatten())
}

/// Per view pixel, the hand's shade where it covers the target, and the plate's visibility
/// past the hand.
type ViewOfHand = (Vec<Option<f64>>, Vec<Option<f32>>);

/// The shadow's sums over the animation's frames.
#[derive(Default)]
struct ShadowSums {
    frames: usize,
    px: usize,
    shadow: [f64; 2],
    rest: [f64; 2],
    /// Projector pixels lifted, and of those clipped at white.
    lifted: [usize; 2],
}

impl ShadowSums {
    /// Add one frame: `with` and `without` the hand, the visibility and the hand's own pixels.
    fn add(&mut self, with: &GrayFrame, without: &GrayFrame, vis: &[Option<f32>], skin: Option<&Vec<Option<f64>>>) {
        let mut px = 0;
        for (i, v) in vis.iter().enumerate() {
            let (Some(v), a, b) = (*v, without.pixels[i], with.pixels[i]) else { continue };
            if a < DARK_DN || skin.is_some_and(|s| s[i].is_some()) {
                continue;
            }
            let sums = if v < SHADOW_VISIBILITY {
                px += 1;
                &mut self.shadow
            } else if v > REST_VISIBILITY {
                &mut self.rest
            } else {
                continue;
            };
            sums[0] += f64::from(b);
            sums[1] += f64::from(a);
        }
        if px > 0 {
            self.frames += 1;
            self.px += px;
        }
    }

    fn report(&self, lifted: bool) -> Option<reports::SessionShadow> {
        let clipped_fraction = (lifted && self.lifted[0] > 0).then(|| self.lifted[1] as f64 / self.lifted[0] as f64);
        (self.frames > 0 && self.shadow[1] > 0.0 && self.rest[1] > 0.0).then(|| reports::SessionShadow {
            lifted,
            frames: self.frames,
            shadow_px: self.px,
            light_kept: self.shadow[0] / self.shadow[1],
            rest_change: self.rest[0] / self.rest[1] - 1.0,
            clipped_fraction,
        })
    }
}

/// An H.264 video written by an `ffmpeg` child from raw RGB frames on its standard input.
pub(crate) struct Mp4 {
    child: std::process::Child,
    stdin: Option<std::process::ChildStdin>,
    size: (u32, u32),
}

impl Mp4 {
    /// Start `ffmpeg` writing `path` from `width x height` frames at `fps`; `None` where no
    /// `ffmpeg` is on the `PATH`.
    pub(crate) fn start(path: &std::path::Path, width: u32, height: u32, fps: f64) -> Result<Option<Mp4>> {
        use std::process::{Command, Stdio};
        let spawned = Command::new("ffmpeg")
            .args(["-hide_banner", "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24"])
            .args(["-s", &format!("{width}x{height}"), "-r", &format!("{fps}"), "-i", "-"])
            // H.264 in 4:2:0 needs even sides.
            .args(["-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-c:v", "libx264", "-pix_fmt", "yuv420p"])
            .arg(path)
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn();
        let mut child = match spawned {
            Ok(c) => c,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(e).context("starting ffmpeg for the MP4"),
        };
        let stdin = child.stdin.take();
        Ok(Some(Mp4 { child, stdin, size: (width, height) }))
    }

    /// Append one frame (the video's size).
    pub(crate) fn push(&mut self, frame: &image::RgbaImage) -> Result<()> {
        use std::io::Write;
        anyhow::ensure!(frame.dimensions() == self.size, "an MP4 frame of another size");
        let rgb: Vec<u8> = frame.pixels().flat_map(|p| [p[0], p[1], p[2]]).collect();
        let Some(stdin) = self.stdin.as_mut() else { anyhow::bail!("ffmpeg's input is closed") };
        stdin.write_all(&rgb).context("writing a frame to ffmpeg (it stopped?)")
    }

    /// Close the input and wait for `ffmpeg`; its own message where it failed.
    pub(crate) fn finish(mut self) -> Result<()> {
        use std::io::Read;
        drop(self.stdin.take());
        let status = self.child.wait().context("waiting for ffmpeg")?;
        if !status.success() {
            let mut msg = String::new();
            if let Some(mut e) = self.child.stderr.take() {
                let _ = e.read_to_string(&mut msg);
            }
            anyhow::bail!("ffmpeg failed ({status}): {}", msg.trim());
        }
        Ok(())
    }
}

/// Where the session's pictures go: the GIF, and the MP4 beside it (`None` where none was
/// asked for or `ffmpeg` is not installed).
pub(crate) struct Outputs<'p> {
    pub(crate) gif: &'p std::path::Path,
    pub(crate) mp4: Option<&'p std::path::Path>,
}

/// The session as an animated GIF: per kept frame, the target as the visible camera sees the
/// state shown then (with the hand's shadow where a hand is there), beside the IR frame with
/// the touches found marked. A warning is printed where `ffmpeg` was there and failed: the GIF
/// stands.
pub(crate) fn write_animation(
    outputs: Outputs<'_>,
    look: Look<'_, '_>,
    projector: &mut Box<dyn Projector>,
    viewer: &mut Box<dyn Camera>,
    hand: Option<Hand<'_>>,
    kept: &[Kept],
    (w, h): (usize, usize),
) -> Result<Written> {
    use image::codecs::gif::{GifEncoder, Repeat};
    // One view of the target per distinct state without the hand, and one per state and pose
    // of the hand with it (each is a render of the simulated plate).
    let mut views: Vec<(Vec<usize>, GrayFrame)> = Vec::new();
    let mut shown: Vec<(Vec<usize>, base::frame::RgbFrame)> = Vec::new();
    let mut hand_views: HashMap<HandKey, GrayFrame> = HashMap::new();
    let mut maps: HashMap<MapKey, Option<crate::shadow::Map>> = HashMap::new();
    let mut sums = ShadowSums::default();
    let bar = indicatif::ProgressBar::new(kept.len() as u64);
    bar.set_message("the target as the visible camera sees it");
    let Look { scene, lookup, mut compensate, lift } = look;
    let clock = hand.as_ref().and_then(|h| h.clock);
    let pose_of = |t: f64| hand.as_ref().and_then(|h| h.script.pose_at(t));
    let mut frame = lookup.frame();
    for k in kept {
        if !views.iter().any(|(s, _)| *s == k.state) {
            lookup.gather_segments(&scene.contents(&k.state), &mut frame)?;
            // The state as the loop shows it once its refinement has run.
            let state_frame = match compensate.as_mut() {
                Some(c) => c.settled(&k.state, &frame)?.clone(),
                None => frame.clone(),
            };
            projector.show(&state_frame)?;
            if let Some(c) = clock {
                c.set(None);
            }
            let seen = viewer.grab().context("the visible camera")?;
            views.push((k.state.clone(), seen));
            shown.push((k.state.clone(), state_frame));
        }
        let by = lifted_by(lift, k.seq);
        let pose = pose_of(k.t_s);
        if let Some(c) = clock
            && (pose.is_some() || by.is_some())
            && !hand_views.contains_key(&(k.state.clone(), pose, by.as_ref().map(|b| b.0.clone())))
            && let Some((_, state_frame)) = shown.iter().find(|(s, _)| *s == k.state)
        {
            let mut f = state_frame.clone();
            // Lifted as the loop lifted this frame: by the map it had then (made for an earlier
            // moment of the same hand, or none yet).
            if let (Some((l, _)), Some((q, tq))) = (lift, by.clone()) {
                let map = maps.entry(q.clone()).or_insert_with(|| l.map(&q, tq));
                if let Some(map) = map.as_ref() {
                    let stats = l.lift(map, &mut f.rgb)?;
                    sums.lifted[0] += stats.lifted;
                    sums.lifted[1] += stats.clipped;
                }
            }
            projector.show(&f)?;
            c.set(pose.map(|_| k.t_s));
            let seen = viewer.grab().context("the visible camera, with the hand")?;
            c.set(None);
            hand_views.insert((k.state.clone(), pose, by.map(|b| b.0)), seen);
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    // One gain for every view, so that the target's brightest 0.5 % reads 240 and the changes
    // between states stay as they are (the camera is exposed for projector white, which the
    // plate's throughput correction leaves to few pixels).
    let mut lit: Vec<u8> = views.iter().flat_map(|(_, v)| v.pixels.iter().copied().filter(|&p| p > 0)).collect();
    lit.sort_unstable();
    let top = lit.get(lit.len() * 995 / 1000).copied().unwrap_or(u8::MAX).max(1);
    let stretch = |v: u8| (f64::from(v) * 240.0 / f64::from(top)).round().min(255.0) as u8;
    let hand_view = match (&hand, views.first()) {
        (Some(hd), Some((_, v))) if !hand_views.is_empty() => Some(HandView::new(hd.scene, v.width, v.height)?),
        _ => None,
    };
    let mut by_pose: HashMap<(usize, usize), Option<ViewOfHand>> = HashMap::new();
    let path = outputs.gif;
    let file = std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut gif = GifEncoder::new_with_speed(std::io::BufWriter::new(file), 20);
    gif.set_repeat(Repeat::Infinite)?;
    let mut mp4: Option<Mp4> = None;
    let mut mp4_failed: Option<anyhow::Error> = None;
    for k in kept {
        let Some((_, without)) = views.iter().find(|(s, _)| *s == k.state) else { continue };
        let pose = pose_of(k.t_s);
        let by = lifted_by(lift, k.seq).map(|b| b.0);
        let with = (pose.is_some() || by.is_some()).then(|| hand_views.get(&(k.state.clone(), pose, by))).flatten();
        let seen = with.unwrap_or(without);
        let (vw, vh) = (seen.width, seen.height);
        // The IR frame scaled to the view's height, beside it.
        let iw = (w * vh).div_ceil(h);
        let mut rgba = image::RgbaImage::new((vw + iw) as u32, vh as u32);
        // The hand's pixels and the plate's visibility past it, once per pose of the hand.
        let (skin, vis) = match (&hand_view, &hand, pose) {
            (Some(hv), Some(hd), Some(p)) => {
                let seen = by_pose.entry(p).or_insert_with(|| {
                    hd.script.hand_at(hd.scene, k.t_s).map(|hand| (hv.shade(&hand), hv.visibility(&hand)))
                });
                (seen.as_ref().map(|s| &s.0), seen.as_ref().map(|s| &s.1))
            }
            _ => (None, None),
        };
        if let (Some(vis), Some(with)) = (vis, with) {
            sums.add(with, without, vis, skin);
        }
        for y in 0..vh {
            for x in 0..vw {
                let v = stretch(seen.pixels[y * vw + x]);
                let px = match skin.as_ref().and_then(|s| s[y * vw + x]) {
                    Some(shade) => SKIN.map(|c| (c * shade).round() as u8),
                    None => [v, v, v],
                };
                rgba.put_pixel(x as u32, y as u32, image::Rgba([px[0], px[1], px[2], 255]));
            }
            for x in 0..iw {
                let (sx, sy) = ((x * w / iw).min(w - 1), (y * h / vh).min(h - 1));
                let v = k.ir[sy * w + sx];
                rgba.put_pixel((vw + x) as u32, y as u32, image::Rgba([v, v, v, 255]));
            }
        }
        for t in &k.touches {
            let (cx, cy) = (vw as f64 + t.x * iw as f64 / w as f64, t.y * vh as f64 / h as f64);
            for a in 0..64 {
                let phi = a as f64 / 64.0 * std::f64::consts::TAU;
                let (x, y) = (cx + 8.0 * phi.cos(), cy + 8.0 * phi.sin());
                if x >= 0.0 && y >= 0.0 && (x as u32) < rgba.width() && (y as u32) < rgba.height() {
                    rgba.put_pixel(x as u32, y as u32, image::Rgba([255, 40, 40, 255]));
                }
            }
        }
        if mp4.is_none()
            && mp4_failed.is_none()
            && let Some(p) = outputs.mp4
        {
            match Mp4::start(p, rgba.width(), rgba.height(), GIF_FPS) {
                Ok(Some(m)) => mp4 = Some(m),
                Ok(None) => {}
                Err(e) => mp4_failed = Some(e),
            }
        }
        if let Some(m) = mp4.as_mut()
            && let Err(e) = m.push(&rgba)
        {
            mp4_failed = Some(e);
        }
        let delay = image::Delay::from_numer_denom_ms((1000.0 / GIF_FPS) as u32, 1);
        gif.encode_frame(image::Frame::from_parts(rgba, 0, 0, delay))?;
    }
    let mut written = false;
    if let Some(m) = mp4 {
        match m.finish() {
            Ok(()) if mp4_failed.is_none() => written = true,
            Ok(()) => {}
            Err(e) => mp4_failed = Some(e),
        }
    }
    if let Some(e) = mp4_failed {
        eprintln!("warning: no MP4 of the session ({e:#}); the GIF is written");
        if let Some(p) = outputs.mp4 {
            let _ = std::fs::remove_file(p);
        }
        written = false;
    }
    Ok(Written { mp4: written, shadow: sums.report(lift.is_some()) })
}
