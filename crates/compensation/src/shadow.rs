//! A hand's soft shadow: how much of the plate each target point still sees past an occluder.

use crate::{CompensationError, Result};
use glam::{DVec2, DVec3};
use optics::{Occluder, Scene};
use rayon::prelude::*;

/// The fraction of the converging light that still reaches each target point in `points` (with
/// its outward unit normal in `normals`) past `occluder`: over the open holes at the points of a
/// `spacing_mm` grid on the plate, each weighted by its converging flux from the point's
/// mirror on the proxy (Eq. 2's both-deflected fraction, the Lambertian proxy's emission cosine,
/// the incidence cosine, `1 / d^2`; nothing from a hole behind the point's tangent plane, or,
/// on a target that is not convex, one the target itself hides from the point), the share
/// whose ray from the hole to the point the occluder does not cut. 1 where nothing is in the
/// way; 0 where the point sees no open hole. A zero normal counts every hole in front of the
/// plate. The visibility varies over the shadow's penumbra, tens of mm, so a grid of 10 mm
/// (about 2,400 holes on the paper's plate) is enough.
///
/// Errors: `normals` of another length than `points`, a mask of another length than the
/// plate's holes.
pub fn plate_visibility(
    scene: &Scene,
    points: &[DVec3],
    normals: &[DVec3],
    open: Option<&[bool]>,
    occluder: &Occluder,
    spacing_mm: f64,
) -> Result<Vec<f32>> {
    check_points(points, normals)?;
    let sight = PlateSight::new(scene, open, spacing_mm)?;
    let cutter = Cutter::new(occluder, &sight.samples);
    Ok(points
        .par_iter()
        .zip(normals)
        .map(|(x, n)| {
            let (mut all, mut seen) = (0.0f64, 0.0f64);
            for (s, h3) in sight.samples.iter().enumerate() {
                let Some(w) = sight.weight(*x, *n, *h3) else { continue };
                all += w;
                if !cutter.cuts(occluder, s, *h3, *x) {
                    seen += w;
                }
            }
            if all > 0.0 { (seen / all) as f32 } else { 0.0 }
        })
        .collect())
}

/// Which rays from the plate's sample holes an occluder cuts: per sample hole, each capsule's
/// box of directions (a hand's arm spans far more directions than its finger, so the capsules
/// are culled one by one), and each capsule as an occluder of its own.
struct Cutter {
    boxes: Vec<Option<Vec<optics::GnomonicBox>>>,
    singles: Vec<Occluder>,
}

impl Cutter {
    fn new(occluder: &Occluder, samples: &[DVec3]) -> Cutter {
        Cutter {
            boxes: samples.iter().map(|h| occluder.capsule_boxes(h.truncate())).collect(),
            singles: occluder.capsules().iter().map(|c| Occluder::new(vec![*c])).collect(),
        }
    }

    /// Whether `occluder` cuts the ray from sample hole `s` (at `h3`) to target point `x`.
    fn cuts(&self, occluder: &Occluder, s: usize, h3: DVec3, x: DVec3) -> bool {
        let d = x - h3;
        match &self.boxes[s] {
            Some(cb) => {
                let g = DVec2::new(d.x, d.y) / -x.z;
                cb.iter().zip(&self.singles).any(|(bx, one)| bx.may_hit(g) && one.blocks(h3, d))
            }
            None => occluder.blocks(h3, d),
        }
    }
}

fn check_points(points: &[DVec3], normals: &[DVec3]) -> Result<()> {
    if normals.len() != points.len() {
        return Err(CompensationError::InvalidValue {
            field: "plate visibility normals".into(),
            value: format!("{} normals for {} points", normals.len(), points.len()),
            fix: "give one outward normal per target point (zero where unknown)".into(),
        });
    }
    Ok(())
}

/// What a target point sees of the plate: the open holes on a grid, and the target to test the
/// rays against where it may hide holes from its own points.
struct PlateSight<'s> {
    scene: &'s Scene,
    samples: Vec<DVec3>,
    /// The target, where it is not convex.
    caster: Option<geometry::RayCaster>,
}

impl<'s> PlateSight<'s> {
    /// The open holes at the points of a `spacing_mm` grid (10 mm where the spacing is not a
    /// positive number).
    fn new(scene: &'s Scene, open: Option<&[bool]>, spacing_mm: f64) -> Result<PlateSight<'s>> {
        if let Some(o) = open
            && o.len() != scene.holes().len()
        {
            return Err(CompensationError::InvalidValue {
                field: "plate visibility mask".into(),
                value: format!("{} holes", o.len()),
                fix: format!("one entry per hole of the plate ({})", scene.holes().len()),
            });
        }
        let holes = scene.holes();
        let plate = scene.plate();
        let spacing = if spacing_mm.is_finite() && spacing_mm > 0.0 { spacing_mm } else { 10.0 };
        let (nx, ny) = ((plate.size_mm[0] / spacing).ceil() as usize, (plate.size_mm[1] / spacing).ceil() as usize);
        let mut samples = Vec::new();
        for j in 0..ny {
            for i in 0..nx {
                let p = DVec2::new(
                    -plate.size_mm[0] / 2.0 + (i as f64 + 0.5) * spacing,
                    -plate.size_mm[1] / 2.0 + (j as f64 + 0.5) * spacing,
                );
                if let Some(id) = holes.id_at(p)
                    && open.is_none_or(|o| o.get(id).copied().unwrap_or(false))
                {
                    let h = holes.position(id);
                    samples.push(DVec3::new(h.x, h.y, 0.0));
                }
            }
        }
        let caster = (!scene.is_convex()).then(|| geometry::RayCaster::new(scene.target()));
        Ok(PlateSight { scene, samples, caster })
    }

    /// The converging flux from hole `h3` to target point `x` (outward normal `n`), relative;
    /// `None` where the hole sends it none.
    fn weight(&self, x: DVec3, n: DVec3, h3: DVec3) -> Option<f64> {
        // On the proxy: the mirror point and normal; the hole seen from there.
        let p = DVec3::new(x.x, x.y, -x.z);
        let d = h3 - p;
        let len = d.length();
        let u = d / len;
        let cos_out = if n == DVec3::ZERO { 1.0 } else { DVec3::new(n.x, n.y, -n.z).dot(u) };
        let w = self.scene.optics().paths(u).both * (-u.z) * cos_out / (len * len);
        if w.is_nan() || w <= 0.0 {
            return None;
        }
        // The mirror of the proxy's ray to the hole is the target's ray from the hole: one
        // test of the target for both (0.01 mm off the point, past its own face).
        if let Some(c) = &self.caster {
            let r = h3 - x;
            let t = r.length();
            if c.any_hit(x, r / t, 0.01, t - 0.01, None) {
                return None;
            }
        }
        Some(w)
    }
}

/// What each of a set of target points sees of the plate, kept: per point and sample hole of
/// [`plate_visibility`]'s 10 mm grid, the converging weight (the target's own occlusion
/// included, one ray cast a pair where the target is not convex). They do not depend on the
/// hand, so [`PlateWeights::visibility`] then tests only the hand's rays: the same values as
/// [`plate_visibility`], in a fraction of its time. 4 bytes a point and hole (about 2,400 holes
/// on the paper's plate).
#[derive(Debug, Clone)]
pub struct PlateWeights {
    points: Vec<DVec3>,
    normals: Vec<DVec3>,
    samples: Vec<DVec3>,
    /// Point-major: point `b`'s weights are `weights[b * samples.len()..][..samples.len()]`.
    weights: Vec<f32>,
    totals: Vec<f64>,
}

impl PlateWeights {
    /// The weights of `points` (outward unit `normals`, zero where unknown) on `scene`'s plate
    /// through the holes `open` (every hole where `None`). Errors as [`plate_visibility`]'s.
    pub fn new(scene: &Scene, points: Vec<DVec3>, normals: Vec<DVec3>, open: Option<&[bool]>) -> Result<PlateWeights> {
        check_points(&points, &normals)?;
        let sight = PlateSight::new(scene, open, VISIBILITY_SPACING_MM)?;
        let bytes = points.len().saturating_mul(sight.samples.len()).saturating_mul(4);
        if bytes > MAX_WEIGHT_BYTES {
            return Err(CompensationError::InvalidValue {
                field: "plate weights".into(),
                value: format!("{} points x {} holes ({} MiB)", points.len(), sight.samples.len(), bytes >> 20),
                fix: format!("at most {} MiB: fewer points (larger blocks)", MAX_WEIGHT_BYTES >> 20),
            });
        }
        let weights: Vec<f32> = points
            .par_iter()
            .zip(&normals)
            .flat_map_iter(|(x, n)| sight.samples.iter().map(|h| sight.weight(*x, *n, *h).unwrap_or(0.0) as f32))
            .collect();
        let samples = sight.samples;
        let n = samples.len();
        let totals =
            (0..points.len()).map(|b| weights[b * n..(b + 1) * n].iter().map(|&v| f64::from(v)).sum()).collect();
        Ok(PlateWeights { points, normals, samples, weights, totals })
    }

    /// The points.
    pub fn points(&self) -> &[DVec3] {
        &self.points
    }

    /// Their normals.
    pub fn normals(&self) -> &[DVec3] {
        &self.normals
    }

    /// The visibility of each point past `occluder`: [`plate_visibility`] from the weights kept.
    pub fn visibility(&self, occluder: &Occluder) -> Vec<f32> {
        let n = self.samples.len();
        let cutter = Cutter::new(occluder, &self.samples);
        self.points
            .par_iter()
            .enumerate()
            .map(|(b, x)| {
                let all = self.totals[b];
                if all <= 0.0 {
                    return 0.0;
                }
                let mut cut = 0.0f64;
                for (s, h3) in self.samples.iter().enumerate() {
                    let w = self.weights[b * n + s];
                    if w > 0.0 && cutter.cuts(occluder, s, *h3, *x) {
                        cut += f64::from(w);
                    }
                }
                ((all - cut) / all).clamp(0.0, 1.0) as f32
            })
            .collect()
    }
}

/// The shadow's lift of a projector image: a hand's soft shadow compensated by raising each
/// projector pixel's light by the inverse of what its target point still sees of the plate
/// ([`plate_visibility`]), within white. The paper names this (raising the projector's
/// brightness in the soft shadow around a touching hand) as its crucial future work.
///
/// The lit pixels (those content white asks light of) are grouped into square blocks of
/// `block_px`; each block's visibility is taken at one target point, that of its lit pixel
/// nearest the block's centre: the visibility varies over the penumbra's tens of millimetres,
/// far more than a block. A pixel's light is raised by `1 / v` and its three colours keep their
/// proportions: where the lift would take a colour past white, the pixel is raised only as far
/// as its brightest colour reaches white (counted as clipped).
///
/// The lift is open loop (the visibility model alone: the forward model also loses the stray
/// light the hand cuts, so it leaves a little of the shadow; `docs/compensation.md`) and
/// multiplies the image it is given: over a compensated frame it assumes the blur's correction
/// is the same with and without the hand, which the visibility's slow variation makes nearly so.
#[derive(Debug, Clone)]
pub struct ShadowLift {
    width: usize,
    height: usize,
    /// One target point a block (with its outward normal), and what it sees of the plate.
    plate: PlateWeights,
    /// The lit pixels (row-major index), grouped by block: block `b`'s are
    /// `pixels[starts[b]..starts[b + 1]]`.
    pixels: Vec<u32>,
    starts: Vec<u32>,
    /// The light of each 8-bit value.
    light_of: [f32; 256],
    /// The 8-bit value of each light, on [`LIFT_STEPS`] steps from black to white.
    value_of: Vec<u8>,
    black: f32,
}

/// The spacing of the plate's sample holes for a visibility (mm): the visibility varies over
/// the penumbra's tens of millimetres.
const VISIBILITY_SPACING_MM: f64 = 10.0;

/// The most memory [`PlateWeights`] may hold (1 GiB: the compensation issue's budget).
const MAX_WEIGHT_BYTES: usize = 1 << 30;

/// Steps of the lift's light-to-value table: fine enough that the darkest values (where gamma
/// is steep) keep their 8-bit step.
const LIFT_STEPS: usize = 1 << 16;

/// What one lift did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LiftStats {
    /// Lit pixels raised (their block sees less than 99.9 % of its plate).
    pub lifted: usize,
    /// Of those, the pixels that white stopped short of the lift.
    pub clipped: usize,
}

impl ShadowLift {
    /// The blocks of `block_px` (1 to 64) over `lookup`'s lit pixels, for a projector with
    /// `response`, on `scene`'s plate with the holes `open` (every hole where `None`).
    ///
    /// It keeps each block point's weight from each of the plate's sample holes
    /// ([`PlateWeights`]: 10 mm apart, about 2,400 on the paper's plate, 4 bytes each; 19 MB for
    /// the 2,000 blocks of 16 px that light the paper's plane), so that
    /// [`ShadowLift::visibility`] only tests which of them the hand cuts. Errors: a block size
    /// outside 1 to 64, a response out of range, a mask of the wrong length, weights over
    /// 1 GiB.
    pub fn new(
        lookup: &render::Lookup,
        scene: &Scene,
        open: Option<&[bool]>,
        block_px: usize,
        response: render::Response,
    ) -> Result<ShadowLift> {
        if !(1..=64).contains(&block_px) {
            return Err(CompensationError::InvalidValue {
                field: "shadow lift block_px".into(),
                value: block_px.to_string(),
                fix: "a block of 1 to 64 projector pixels (8 is finer than the penumbra)".into(),
            });
        }
        response.validate().map_err(|e| CompensationError::InvalidValue {
            field: "shadow lift response".into(),
            value: format!("{response:?}"),
            fix: e.to_string(),
        })?;
        let (width, height) = (lookup.width(), lookup.height());
        let bw = width.div_ceil(block_px);
        // Per block: its lit pixels, and the one nearest its centre.
        let mesh = scene.target();
        let normal_of = |f: u32| {
            if (f as usize) < mesh.triangles.len() { mesh.cross(f as usize).normalize_or_zero() } else { DVec3::ZERO }
        };
        let mut of_block: Vec<(usize, u32, (DVec3, DVec3), f64)> = lookup
            .iter()
            .filter(|(_, p)| p.gain > 0.0)
            .map(|(k, p)| {
                let (x, y) = (k % width, k / width);
                let b = (y / block_px) * bw + x / block_px;
                let c = (block_px as f64 - 1.0) / 2.0;
                let d = ((x % block_px) as f64 - c).powi(2) + ((y % block_px) as f64 - c).powi(2);
                (b, k as u32, (p.target, normal_of(p.face)), d)
            })
            .collect();
        of_block.sort_by_key(|&(b, k, _, _)| (b, k));
        let (mut points, mut normals, mut pixels, mut starts) =
            (Vec::new(), Vec::new(), Vec::with_capacity(of_block.len()), vec![0u32]);
        for run in of_block.chunk_by(|a, b| a.0 == b.0) {
            let centre = run.iter().min_by(|a, b| a.3.total_cmp(&b.3)).map_or((DVec3::ZERO, DVec3::ZERO), |r| r.2);
            points.push(centre.0);
            normals.push(centre.1);
            pixels.extend(run.iter().map(|r| r.1));
            starts.push(pixels.len() as u32);
        }
        let light_of = std::array::from_fn(|v| response.light(v as f64 / 255.0) as f32);
        let black = response.black_level;
        let value_of = (0..=LIFT_STEPS)
            .map(|k| {
                let l = black + (1.0 - black) * k as f64 / LIFT_STEPS as f64;
                (response.invert(l) * 255.0).round().clamp(0.0, 255.0) as u8
            })
            .collect();
        let plate = PlateWeights::new(scene, points, normals, open)?;
        Ok(ShadowLift { width, height, plate, pixels, starts, light_of, value_of, black: black as f32 })
    }

    /// One target point per block, where [`ShadowLift::lift_rgb8`] wants its visibility.
    pub fn points(&self) -> &[DVec3] {
        self.plate.points()
    }

    /// The outward normal at each of [`ShadowLift::points`] (its pixel's target face).
    pub fn normals(&self) -> &[DVec3] {
        self.plate.normals()
    }

    /// The visibility of each block's point past `occluder` ([`PlateWeights::visibility`]).
    pub fn visibility(&self, occluder: &Occluder) -> Vec<f32> {
        self.plate.visibility(occluder)
    }

    /// Raise the 8-bit colour frame `rgb` (row-major, 3 bytes a pixel, the lookup's size) in
    /// place by each block's `visibility` (one per [`ShadowLift::points`]; a block seeing
    /// nothing of the plate, or a visibility that is not a number, is left as it is: no light
    /// can reach it).
    pub fn lift_rgb8(&self, visibility: &[f32], rgb: &mut [u8]) -> Result<LiftStats> {
        if rgb.len() != 3 * self.width * self.height {
            return Err(CompensationError::InvalidValue {
                field: "the frame to lift".into(),
                value: format!("{} bytes", rgb.len()),
                fix: format!(
                    "a frame of the lookup's {} x {} pixels, 3 bytes each ({} bytes)",
                    self.width,
                    self.height,
                    3 * self.width * self.height
                ),
            });
        }
        if visibility.len() != self.plate.points.len() {
            return Err(CompensationError::InvalidValue {
                field: "shadow lift visibility".into(),
                value: format!("{} values", visibility.len()),
                fix: format!("one per block point ({}): ShadowLift::visibility", self.plate.points.len()),
            });
        }
        let mut stats = LiftStats::default();
        for (b, &v) in visibility.iter().enumerate() {
            // Nothing to lift where the plate is all seen, nothing possible where none is.
            if !(v > 0.0 && v < 0.999) {
                continue;
            }
            let gain = 1.0 / v;
            let per_step = LIFT_STEPS as f32 / (1.0 - self.black);
            for &k in &self.pixels[self.starts[b] as usize..self.starts[b + 1] as usize] {
                let px = &mut rgb[3 * k as usize..3 * k as usize + 3];
                let light =
                    [self.light_of[px[0] as usize], self.light_of[px[1] as usize], self.light_of[px[2] as usize]];
                let top = light[0].max(light[1]).max(light[2]);
                let room = if top > 0.0 { 1.0 / top } else { gain };
                let g = gain.min(room);
                stats.lifted += 1;
                if room < gain {
                    stats.clipped += 1;
                }
                for (c, l) in px.iter_mut().zip(light) {
                    // Rounded by adding a half: a frame has a million of these.
                    let step = ((((l * g - self.black) * per_step).max(0.0) + 0.5) as usize).min(LIFT_STEPS);
                    *c = self.value_of[step];
                }
            }
        }
        Ok(stats)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn lifted(block_px: usize) -> (render::Lookup, Scene, ShadowLift) {
        let (lookup, scene) = crate::testing::board_lookup();
        let lift = ShadowLift::new(&lookup, &scene, None, block_px, render::Response::default()).unwrap();
        (lookup, scene, lift)
    }

    #[test]
    fn every_lit_pixel_is_in_one_block_and_each_block_point_is_one_of_its_pixels_targets() {
        let (lookup, _, lift) = lifted(8);
        let lit: Vec<usize> = lookup.iter().filter(|(_, p)| p.gain > 0.0).map(|(k, _)| k).collect();
        let mut grouped: Vec<usize> = lift.pixels.iter().map(|&k| k as usize).collect();
        grouped.sort_unstable();
        assert_eq!(grouped, lit);
        for b in 0..lift.points().len() {
            let run = &lift.pixels[lift.starts[b] as usize..lift.starts[b + 1] as usize];
            let (x0, y0) = (run[0] as usize % 160 / 8, run[0] as usize / 160 / 8);
            assert!(run.iter().all(|&k| (k as usize % 160 / 8, k as usize / 160 / 8) == (x0, y0)));
            let targets: Vec<DVec3> =
                run.iter().map(|&k| lookup.pixel(k as usize % 160, k as usize / 160).unwrap().target).collect();
            assert!(targets.contains(&lift.points()[b]));
        }
    }

    #[test]
    fn the_lift_raises_light_by_the_inverse_visibility_keeps_colour_and_stops_at_white() {
        let response = render::Response::default();
        let (lookup, _, lift) = lifted(8);
        let (w, h) = (lookup.width(), lookup.height());
        let mut rgb = vec![0u8; 3 * w * h];
        for (k, _) in lookup.iter() {
            rgb[3 * k..3 * k + 3].copy_from_slice(&[100, 50, 20]);
        }
        let before = rgb.clone();
        // Every block at half its plate, but the first at 0.1 (more than white can give).
        let mut vis = vec![0.5f32; lift.points().len()];
        vis[0] = 0.1;
        let stats = lift.lift_rgb8(&vis, &mut rgb).unwrap();
        assert_eq!(stats.lifted, lift.pixels.len());
        let first = (lift.starts[1] - lift.starts[0]) as usize;
        assert_eq!(stats.clipped, first);
        let light = |v: u8| response.light(f64::from(v) / 255.0);
        for (b, &v) in vis.iter().enumerate() {
            for &k in &lift.pixels[lift.starts[b] as usize..lift.starts[b + 1] as usize] {
                let (o, n) = (&before[3 * k as usize..][..3], &rgb[3 * k as usize..][..3]);
                let ratios: Vec<f64> = (0..3).map(|c| light(n[c]) / light(o[c])).collect();
                if v == 0.1 {
                    // The brightest colour at white, the others in proportion.
                    assert_eq!(n[0], 255);
                    let want = 1.0 / light(100);
                    assert!(ratios.iter().all(|r| (r / want - 1.0).abs() < 0.06), "{ratios:?}");
                } else {
                    // Within the 8-bit step of each colour (the darkest one's is coarse).
                    assert!(ratios.iter().all(|r| (r / 2.0 - 1.0).abs() < 0.06), "{ratios:?}");
                }
            }
        }
        // Pixels outside the lookup's lit ones are untouched.
        let lit: std::collections::HashSet<usize> = lift.pixels.iter().map(|&k| k as usize).collect();
        assert!((0..w * h).filter(|k| !lit.contains(k)).all(|k| rgb[3 * k..3 * k + 3] == before[3 * k..3 * k + 3]));
    }

    #[test]
    fn full_visibility_nan_and_wrong_sizes_leave_the_frame_or_are_errors() {
        let (lookup, scene, lift) = lifted(8);
        let (w, h) = (lookup.width(), lookup.height());
        let mut rgb = vec![77u8; 3 * w * h];
        let mut vis = vec![1.0f32; lift.points().len()];
        vis[0] = f32::NAN;
        vis[1] = 0.0;
        assert_eq!(lift.lift_rgb8(&vis, &mut rgb).unwrap(), LiftStats::default());
        assert!(rgb.iter().all(|&v| v == 77));
        assert!(lift.lift_rgb8(&vis[1..], &mut rgb).is_err());
        assert!(lift.lift_rgb8(&vis, &mut rgb[3..]).is_err());
        assert!(ShadowLift::new(&lookup, &scene, None, 0, render::Response::default()).is_err());
        let bad = render::Response { gamma: f64::NAN, black_level: 0.002 };
        assert!(ShadowLift::new(&lookup, &scene, None, 8, bad).is_err());
        // A mask that closes every hole: nothing seen, nothing lifted, no panic.
        let closed = vec![false; scene.holes().len()];
        let dark = ShadowLift::new(&lookup, &scene, Some(&closed), 8, render::Response::default()).unwrap();
        let occluder = Occluder::new(vec![optics::Capsule { a: DVec3::ZERO, b: DVec3::ZERO, radius: 1.0 }]);
        assert!(dark.visibility(&occluder).iter().all(|v| *v == 0.0));
        assert!(ShadowLift::new(&lookup, &scene, Some(&[true]), 8, render::Response::default()).is_err());
    }

    /// A base board under the plate with a wall standing on it: a point on the base beside the
    /// wall sees no hole behind the wall, so a hand that only stands in the wall's own shadow
    /// (between the wall and the holes behind it) takes none of its light; and the holes behind
    /// its tangent plane never count.
    #[test]
    fn what_the_target_hides_from_a_point_and_what_lies_behind_it_do_not_count() {
        use glam::DMat3;
        let mut target =
            geometry::targets::board(160.0, 160.0, 4.0).transformed(DMat3::IDENTITY, DVec3::new(0.0, 0.0, -202.0));
        // The wall: 4 mm thick along x at x = 20, from the base's top (z = -200) up 60 mm.
        let wall = geometry::targets::board(60.0, 160.0, 4.0)
            .transformed(DMat3::from_rotation_y(std::f64::consts::FRAC_PI_2), DVec3::new(22.0, 0.0, -170.0));
        target.append(&wall);
        let plate = geometry::Plate { size_mm: [300.0, 300.0], ..geometry::Plate::default() };
        let flux = optics::FluxConfig::preview();
        let scene = Scene::new(plate, optics::PlateOptics::paper(&plate), target, &flux).unwrap();
        assert!(!scene.is_convex());
        let p = DVec3::new(10.0, 0.0, -200.0);
        let up = DVec3::Z;
        // A capsule beyond the wall, 50 mm over the base, on the rays to the holes near x = 100:
        // every ray from a hole through it to the point crosses the wall first (the wall's top
        // is 60 mm up at 10 mm from the point; the capsule 50 mm up at 22.5 mm).
        let hidden = Occluder::new(vec![optics::Capsule {
            a: DVec3::new(32.5, -20.0, -150.0),
            b: DVec3::new(32.5, 20.0, -150.0),
            radius: 3.0,
        }]);
        let v = plate_visibility(&scene, &[p], &[up], None, &hidden, 10.0).unwrap();
        assert_eq!(v, vec![1.0], "the hand stands where the wall already hides the plate");
        // Unoriented and with the target's occlusion ignored (a convex twin of the same plate:
        // the base alone), the same capsule would cut light: the test can tell the difference.
        let base =
            geometry::targets::board(160.0, 160.0, 4.0).transformed(DMat3::IDENTITY, DVec3::new(0.0, 0.0, -202.0));
        let open_scene = Scene::new(plate, optics::PlateOptics::paper(&plate), base, &flux).unwrap();
        let v_open = plate_visibility(&open_scene, &[p], &[up], None, &hidden, 10.0).unwrap();
        assert!(v_open[0] < 0.999, "{v_open:?}");
        // The same capsule in front of the wall, over the point, cuts light there.
        let open = Occluder::new(vec![optics::Capsule {
            a: DVec3::new(0.0, -20.0, -180.0),
            b: DVec3::new(0.0, 20.0, -180.0),
            radius: 5.0,
        }]);
        let v = plate_visibility(&scene, &[p], &[up], None, &open, 10.0).unwrap();
        assert!(v[0] < 0.95, "{v:?}");
        // A point on the wall's face toward -x: holes behind the wall's plane (x > 20) give it
        // nothing, so a hand there takes none of its light.
        let q = DVec3::new(20.0, 0.0, -160.0);
        let behind = Occluder::new(vec![optics::Capsule {
            a: DVec3::new(80.0, -20.0, -60.0),
            b: DVec3::new(80.0, 20.0, -60.0),
            radius: 10.0,
        }]);
        let v = plate_visibility(&scene, &[q], &[-DVec3::X], None, &behind, 10.0).unwrap();
        assert_eq!(v, vec![1.0]);
        let v_unoriented = plate_visibility(&open_scene, &[q], &[DVec3::ZERO], None, &behind, 10.0).unwrap();
        assert!(v_unoriented[0] < 0.999, "{v_unoriented:?}");
        // The kept weights agree.
        let kept = PlateWeights::new(&scene, vec![p, q], vec![up, -DVec3::X], None).unwrap();
        assert_eq!(kept.visibility(&hidden)[0], 1.0);
        assert!(kept.visibility(&open)[0] < 0.95);
        assert!(plate_visibility(&scene, &[p], &[], None, &open, 10.0).is_err());
    }

    #[test]
    fn the_kept_weights_give_the_plate_visibility_and_a_finger_over_the_board_shadows_it() {
        let (_, scene, lift) = lifted(4);
        // A finger 15 mm over the board's centre, pointing along it, its hand above.
        // The board's lit face: its points' centre, and the normal of the faces toward the plate.
        let c = lift.points().iter().sum::<DVec3>() / lift.points().len() as f64;
        let mesh = scene.target();
        let n = (0..mesh.triangles.len()).map(|t| mesh.cross(t)).filter(|x| x.z > 0.0).sum::<DVec3>().normalize();
        let occluder = Occluder::new(vec![
            optics::Capsule { a: c + n * 15.0, b: c + n * 15.0 + DVec3::new(0.0, 60.0, 20.0), radius: 8.0 },
            optics::Capsule {
                a: c + n * 15.0 + DVec3::new(0.0, 60.0, 20.0),
                b: c + n * 60.0 + DVec3::new(0.0, 120.0, 60.0),
                radius: 25.0,
            },
        ]);
        let kept = lift.visibility(&occluder);
        let direct = plate_visibility(&scene, lift.points(), lift.normals(), None, &occluder, 10.0).unwrap();
        assert_eq!(kept.len(), direct.len());
        assert!(kept.iter().zip(&direct).all(|(a, b)| (a - b).abs() < 1e-4), "the same visibility");
        // Under the finger the board sees less of the plate; 40 mm and more away on the side
        // the hand is not, nearly all of it.
        let (under, far): (Vec<_>, Vec<_>) = lift.points().iter().zip(&kept).partition(|(p, _)| p.distance(c) < 10.0);
        assert!(!under.is_empty() && under.iter().all(|(_, v)| **v < 0.95), "{under:?}");
        let far: Vec<f32> =
            far.iter().filter(|(p, _)| p.distance(c) > 40.0 && (p.y - c.y) < 0.0).map(|(_, v)| **v).collect();
        assert!(!far.is_empty() && far.iter().all(|v| *v > 0.98), "{far:?}");
    }
}
