//! Compensation in the loop (`--compensate`): each rendered frame (the lookup's gather, the
//! plate's throughput divided out) goes through `compensation::Compensator::frame_light`, one
//! compensator per colour channel over one transport (the plate's optics are the same for
//! every colour), before the projector shows it.
//!
//! The scene's looks are still between touches, so the solve does not run on every frame: when
//! the state changes it runs `iterations` FISTA iterations a frame, warm-started, for `frames`
//! frames (the refinement the experiments judge: 6 frames of 4 iterations), and then shows the
//! last solution until the state changes again. The first frame after a change is the
//! photometric image plus `iterations` iterations: the look changes at once and sharpens over
//! the next frames. The spots (`--spot-mm`) go over the compensated frame, uncompensated: they
//! follow the finger on every frame.
//!
//! Colour (`--compensate-colour`): by default the frame's luminance is solved once and each
//! pixel's three colours scaled by what the solve did to it
//! (`Compensator::frame_rgb8_by_luminance`, which converts the 8-bit frame to light and back at
//! the lit pixels only): the plate's optics are the same for every colour,
//! so where a pixel's colour is locally even this is what three solves give, at a third of
//! the work (the per-frame budget, `docs/interactive.md`). `channels` solves each colour.
//!
//! Assumptions, named: the transport is built from the calibrated projector's lookup and the
//! rig's geometry at the preview flux settings (8 mm proxy elements; coarser than the
//! experiments', `docs/compensation.md`), without the mask (the
//! simulated rig's visible twin and projector light every hole); the projector's response is
//! `render::Response::default()`, as the lookup's.

use anyhow::{Context, Result};
use base::frame::RgbFrame;
use compensation::{Compensator, SolverConfig, Transport};
use render::Response;

/// Steps of the light-to-value table: fine enough that the darkest values (where gamma is
/// steep) keep their 8-bit step.
const INVERSE: usize = 1 << 16;

/// The inverse table's step of light `l` (`k` steps per unit of light above `black`): rounded
/// by adding a half (`f32::round` is a library call, and a frame has three million of them).
#[inline]
fn to_step(l: f32, black: f32, k: f32) -> usize {
    ((((l - black) * k).max(0.0) + 0.5) as usize).min(INVERSE)
}

/// How a colour frame is compensated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum Colour {
    /// One solve of the luminance, each colour scaled by it.
    Luminance,
    /// One solve per colour channel.
    Channels,
}

/// The per-channel compensators and the last compensated frame.
pub(crate) struct InLoop<'a> {
    /// One compensator (luminance) or three (channels).
    channels: Vec<Compensator<'a>>,
    colour: Colour,
    /// The light of each 8-bit value.
    lut: [f32; 256],
    /// The 8-bit value of each light, on `INVERSE` steps from black to white.
    inverse: Vec<u8>,
    black: f32,
    light: Vec<f32>,
    out: RgbFrame,
    state: Option<Vec<usize>>,
    /// Its own threads: the simulated twins render on rayon's global pool, and a solve queued
    /// behind a twin's frame waits for it (`docs/interactive.md`).
    pool: rayon::ThreadPool,
    /// Frames of refinement left for the state shown.
    left: usize,
    frames: usize,
}

impl<'a> InLoop<'a> {
    /// The in-loop compensation `args` ask for (`--compensate-iterations`, `--compensate-frames`),
    /// over `transport`, writing frames shaped as `lookup`'s.
    pub(crate) fn for_args(
        args: &crate::Args,
        transport: &'a Transport,
        lookup: &render::Lookup,
    ) -> Result<InLoop<'a>> {
        let (i, f) = (args.compensate_iterations as usize, args.compensate_frames as usize);
        InLoop::new(transport, i, f, args.compensate_colour, Response::default(), lookup.frame())
    }

    /// Compensators over `transport`, `iterations` a frame for `frames` frames after a change.
    pub(crate) fn new(
        transport: &'a Transport,
        iterations: usize,
        frames: usize,
        colour: Colour,
        response: Response,
        blank: RgbFrame,
    ) -> Result<InLoop<'a>> {
        let config = SolverConfig { iterations, ..SolverConfig::default() };
        let one = Compensator::new(transport, config).context("--compensate")?;
        let lut = std::array::from_fn(|v| response.light(v as f64 / 255.0) as f32);
        let black = response.black_level as f32;
        let inverse = (0..=INVERSE)
            .map(|k| {
                let l = f64::from(black) + (1.0 - f64::from(black)) * k as f64 / INVERSE as f64;
                (response.invert(l) * 255.0).round().clamp(0.0, 255.0) as u8
            })
            .collect();
        let (w, h) = transport.size();
        let pool = crate::queue::own_pool("compensate", "--compensate")?;
        Ok(InLoop {
            pool,
            channels: match colour {
                Colour::Luminance => vec![one],
                Colour::Channels => vec![one.clone(), one.clone(), one],
            },
            colour,
            lut,
            inverse,
            black,
            light: vec![0.0; w * h],
            out: blank,
            state: None,
            left: 0,
            frames: frames.max(1),
        })
    }

    /// The compensated frame of `rendered`, the render of `state`: solved on (and the time
    /// it took, ms) while the state's refinement lasts, the last solution otherwise.
    pub(crate) fn frame(&mut self, state: &[usize], rendered: &RgbFrame) -> Result<(&RgbFrame, Option<f64>)> {
        if self.state.as_deref() != Some(state) {
            self.state = Some(state.to_vec());
            self.left = self.frames;
            self.channels.iter_mut().for_each(Compensator::reset);
        }
        if self.left == 0 {
            return Ok((&self.out, None));
        }
        let t0 = std::time::Instant::now();
        self.left -= 1;
        self.out.width = rendered.width;
        self.out.height = rendered.height;
        self.out.rgb.resize(rendered.rgb.len(), 0);
        let (lut, inverse, black) = (&self.lut, &self.inverse, self.black);
        let k = INVERSE as f32 / (1.0 - black);
        let (channels, light, out) = (&mut self.channels, &mut self.light, &mut self.out);
        let colour = self.colour;
        self.pool.install(|| -> Result<()> {
            if colour == Colour::Luminance {
                // The 8-bit frame converted to light and back at the lit pixels only, inside
                // the solve's own passes (over the whole frame, the conversions took as long as
                // the solve).
                let value_of = |l: f32| inverse[to_step(l, black, k)];
                channels[0]
                    .frame_rgb8_by_luminance(&rendered.rgb, lut, value_of, &mut out.rgb)
                    .context("compensating the frame")?;
                return Ok(());
            }
            for (c, comp) in channels.iter_mut().enumerate() {
                for (l, px) in light.iter_mut().zip(rendered.rgb.chunks_exact(3)) {
                    *l = lut[px[c] as usize];
                }
                let (solved, _) = comp.frame_light(light).context("compensating the frame")?;
                for (px, l) in out.rgb.chunks_exact_mut(3).zip(&solved.light) {
                    px[c] = inverse[to_step(*l, black, k)];
                }
            }
            Ok(())
        })?;
        Ok((&self.out, Some(t0.elapsed().as_secs_f64() * 1e3)))
    }

    /// Solve `state` to the end of its refinement (for a still picture of it).
    pub(crate) fn settled(&mut self, state: &[usize], rendered: &RgbFrame) -> Result<&RgbFrame> {
        self.frame(state, rendered)?;
        while self.left > 0 {
            self.frame(state, rendered)?;
        }
        Ok(&self.out)
    }
}

/// `--compensate`'s light transport of the rig's lookup through `scene`, built once before the
/// session (its time said on stderr).
pub(crate) fn transport(
    lookup: &render::Lookup,
    scene: &optics::Scene,
    flux: &optics::FluxConfig,
    black_level: f64,
) -> Result<Transport> {
    let t0 = std::time::Instant::now();
    let t = Transport::build(lookup, scene, flux, None, black_level, &compensation::TransportConfig::default())
        .context("--compensate: building the light transport")?;
    eprintln!("compensation: transport of {} lit cells in {:.1} s", t.lit_cells(), t0.elapsed().as_secs_f64());
    Ok(t)
}
