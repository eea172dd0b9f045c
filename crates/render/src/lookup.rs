//! The per-calibration lookup: for every projector pixel, what its centre ray meets on the proxy
//! and what that means on the target. Built once ([`Lookup::build`]); every frame is then a
//! gather through it (`gather`).

use std::sync::Mutex;

use geometry::{Mesh, Plate, RayCaster, SegmentMap};
use glam::{DVec2, DVec3};
use rayon::prelude::*;
use rig::PlacedRig;

use crate::gain::{Gain, Hot, LEVELS, inverse_table, level_table};
use crate::gather::Plan;
use crate::{ProjectorModel, RenderError, Response, Result, Throughput};

/// What one projector pixel shows ([`Lookup::pixel`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PixelInfo {
    /// The proxy face its centre ray meets first (the same index on the target).
    pub face: u32,
    /// Where (mm, plate frame, `z > 0`).
    pub proxy: DVec3,
    /// The target point the plate images it onto: the mirror `(x, y, -z)`.
    pub target: DVec3,
    /// Content coordinates `(u, v)` (`u` right, `v` up over `[0, 1]`) of the target point.
    pub uv: DVec2,
    /// Its segment's label, where a segment map was given.
    pub segment: Option<u32>,
    /// Whether the plate sees the proxy point (see [`Lookup::build`]).
    pub plate_sees: bool,
    /// The light, as a fraction of white, that content white asks of this pixel (0 where it
    /// is not lit; see [`Gain`]).
    pub gain: f64,
    /// The projector's falloff on the proxy at the hit, `cos / d^2` (1/mm^2): the proxy's
    /// irradiance per unit of the pixel's radiant intensity.
    pub falloff: f64,
    /// The plate's converging throughput at the target point, where the lookup was built with
    /// one ([`Throughput`]).
    pub throughput: Option<f64>,
}

/// The lookup of one projector over one rig, stored as a struct of arrays over the pixels whose
/// centre ray meets the proxy (sorted by pixel), with the arrays the per-frame gather reads
/// (the lit pixels' gains and runs) kept apart.
#[derive(Debug)]
pub struct Lookup {
    pub(crate) width: usize,
    pub(crate) height: usize,
    pub(crate) response: Response,
    /// Per hit: row-major pixel index.
    pub(crate) pixel: Vec<u32>,
    /// Per hit: the proxy (and target) face.
    pub(crate) face: Vec<u32>,
    /// Per hit: the proxy point (mm).
    pub(crate) proxy: Vec<[f32; 3]>,
    /// Per hit: content coordinates.
    pub(crate) uv: Vec<[f32; 2]>,
    /// Per hit: the segment label (`u32::MAX` without a segment map).
    pub(crate) segment: Vec<u32>,
    /// Per hit: whether the plate sees the point.
    pub(crate) plate_sees: Vec<bool>,
    /// Per hit: the projector's falloff on the proxy, `cos / d^2` (1/mm^2).
    pub(crate) falloff: Vec<f32>,
    /// Per hit: the plate's throughput at the target point, where one was given.
    pub(crate) throughput: Option<Vec<f32>>,
    /// The segments' names, where a segment map was given.
    pub(crate) segment_names: Option<Vec<String>>,
    /// The gain settings and what the gather reads.
    pub(crate) gain: Gain,
    pub(crate) hot: Hot,
    /// The 8-bit pixel value for light `i / 65535` of white (the response inverted).
    pub(crate) inverse: Box<[u8; 65536]>,
    /// The 8-bit pixel value per gain level and content code (`gain::level_table`).
    pub(crate) table: Box<[u8; LEVELS * 256]>,
    /// Texel indices of the lit pixels, per texture size bound so far.
    pub(crate) plans: Mutex<Vec<Plan>>,
}

impl Lookup {
    /// Build the lookup of projector `model` over the rig's proxy (`placed.proxy`, the mirror of
    /// `placed.target`) under `plate`.
    ///
    /// For each pixel centre (rays through the lens, distortion included; in parallel) it keeps
    /// the first proxy hit if it lies on the proxy's side (`z > 0`) on a face turned toward the
    /// projector. For each such hit it stores:
    /// - the face, the proxy point and the target point (its mirror);
    /// - the content coordinates: the target mesh's UVs interpolated with the target point's
    ///   barycentrics where the mesh has UVs, else a planar projection along the plate normal:
    ///   `u = (x - x_min) / (x_max - x_min)`, `v = (y - y_min) / (y_max - y_min)` over the
    ///   target's bounding box (the content mapping of `optics::surface_uv`, so a simulation
    ///   and the projector agree on where content goes; sides steeper than the plate see a
    ///   stretched image, and surfaces one above the other share content);
    /// - its segment (`segments`, checked against the target's faces);
    /// - whether the plate sees it: its face turned toward some part of the plate (a plate
    ///   corner in front of its plane, as `optics::Scene::active_elements` decides) and its
    ///   footprint, the point's orthogonal projection onto the plate's plane, on the plate
    ///   ([`Plate::contains`]);
    /// - the projector's falloff `cos / d^2` and, where `throughput` is given, the plate's
    ///   throughput at the target point; the gain ([`Gain`]) follows from them.
    ///
    /// Errors: an invalid model, plate or mesh; a proxy that is not the target's mirror; a
    /// segment map or throughput of another target; a projector that lights nothing.
    pub fn build(
        model: &ProjectorModel,
        placed: &PlacedRig,
        plate: &Plate,
        segments: Option<&SegmentMap>,
        throughput: Option<&Throughput>,
    ) -> Result<Lookup> {
        model.validate()?;
        plate.validate()?;
        let (target, proxy) = (&placed.target, &placed.proxy);
        check_meshes(target, proxy)?;
        if let Some(s) = segments
            && s.faces() != target.triangles.len()
        {
            return Err(RenderError::Segments {
                what: format!("the map labels {} faces but the target has {}", s.faces(), target.triangles.len()),
                fix: "use the segment map made for this target mesh (one label per face)".into(),
            });
        }
        if let Some(t) = throughput {
            t.check_target(target)?;
        }
        let hits = cast(model, proxy);
        let n = hits.len();
        let mut lookup = Lookup {
            width: model.width(),
            height: model.height(),
            response: model.response,
            pixel: Vec::with_capacity(n),
            face: Vec::with_capacity(n),
            proxy: Vec::with_capacity(n),
            uv: Vec::with_capacity(n),
            segment: Vec::with_capacity(n),
            plate_sees: Vec::with_capacity(n),
            falloff: Vec::with_capacity(n),
            throughput: throughput.map(|_| Vec::with_capacity(n)),
            segment_names: segments.map(|s| s.segments().to_vec()),
            gain: Gain::for_throughput(throughput.is_some()),
            hot: Hot::default(),
            inverse: inverse_table(&model.response),
            table: level_table(&model.response),
            plans: Mutex::new(Vec::new()),
        };
        let uvs = content_coordinates(target, &hits);
        let [hx, hy] = plate.half_size();
        let corners = [[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]].map(|[x, y]| DVec3::new(x, y, 0.0));
        let tputs: Option<Vec<f32>> = throughput.map(|t| {
            hits.par_iter()
                .map(|h| {
                    let n = proxy.cross(h.face as usize).normalize_or_zero();
                    t.at(plate.mirror(h.point), h.face, DVec3::new(n.x, n.y, -n.z)) as f32
                })
                .collect()
        });
        for (i, h) in hits.iter().enumerate() {
            let n = proxy.cross(h.face as usize).normalize_or_zero();
            let sees = corners.iter().any(|c| (*c - h.point).dot(n) > 0.0) && plate.contains(h.point.x, h.point.y);
            lookup.pixel.push(h.pixel);
            lookup.face.push(h.face);
            lookup.proxy.push(h.point.as_vec3().to_array());
            lookup.uv.push(uvs[i]);
            lookup.segment.push(segments.and_then(|s| s.label_of(h.face)).unwrap_or(u32::MAX));
            lookup.plate_sees.push(sees);
            lookup.falloff.push(h.falloff);
        }
        lookup.throughput = tputs;
        let gain = lookup.gain;
        lookup.set_gain(gain)?;
        Ok(lookup)
    }

    /// Projector width (pixels).
    pub fn width(&self) -> usize {
        self.width
    }

    /// Projector height (pixels).
    pub fn height(&self) -> usize {
        self.height
    }

    /// The projector's response the gather inverts.
    pub fn response(&self) -> Response {
        self.response
    }

    /// How many pixels' centre rays meet the proxy (on its side, facing the projector).
    pub fn hits(&self) -> usize {
        self.pixel.len()
    }

    /// How many pixels are lit: they meet the proxy, the plate sees the point, and the gain is
    /// positive.
    pub fn lit(&self) -> usize {
        self.hot.entry.len()
    }

    /// The segments' names, where the lookup was built with a segment map.
    pub fn segment_names(&self) -> Option<&[String]> {
        self.segment_names.as_deref()
    }

    /// What pixel `(x, y)` shows, or `None` where its centre ray meets no proxy.
    pub fn pixel(&self, x: usize, y: usize) -> Option<PixelInfo> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let p = (y * self.width + x) as u32;
        self.pixel.binary_search(&p).ok().map(|i| self.info(i))
    }

    /// Every pixel that meets the proxy: its row-major index and what it shows.
    pub fn iter(&self) -> impl Iterator<Item = (usize, PixelInfo)> + '_ {
        (0..self.pixel.len()).map(|i| (self.pixel[i] as usize, self.info(i)))
    }

    fn info(&self, i: usize) -> PixelInfo {
        let proxy = glam::Vec3::from_array(self.proxy[i]).as_dvec3();
        PixelInfo {
            face: self.face[i],
            proxy,
            target: DVec3::new(proxy.x, proxy.y, -proxy.z),
            uv: DVec2::new(f64::from(self.uv[i][0]), f64::from(self.uv[i][1])),
            segment: (self.segment[i] != u32::MAX).then_some(self.segment[i]),
            plate_sees: self.plate_sees[i],
            gain: self.hot.gain_of(i),
            falloff: f64::from(self.falloff[i]),
            throughput: self.throughput.as_ref().map(|t| f64::from(t[i])),
        }
    }

    /// A typed error unless this lookup is for a `width x height` projector.
    pub fn check_resolution(&self, width: usize, height: usize) -> Result<()> {
        if (self.width, self.height) == (width, height) {
            return Ok(());
        }
        Err(RenderError::Resolution {
            what: "the lookup (built from the projector calibration)".into(),
            expected_width: self.width,
            expected_height: self.height,
            got_width: width,
            got_height: height,
            fix: format!(
                "give a {} x {} frame, or build the lookup from a calibration made at {width} x {height}",
                self.width, self.height
            ),
        })
    }
}

/// One pixel's first proxy hit.
struct PixelHit {
    pixel: u32,
    face: u32,
    point: DVec3,
    falloff: f32,
}

/// Every pixel's first proxy hit on the proxy's side, on a face turned toward the projector.
fn cast(model: &ProjectorModel, proxy: &Mesh) -> Vec<PixelHit> {
    let caster = RayCaster::new(proxy);
    let (w, h) = (model.width(), model.height());
    let origin = model.lens.pinhole.position;
    let rows: Vec<Vec<PixelHit>> = (0..h)
        .into_par_iter()
        .map(|y| {
            let mut row = Vec::new();
            for x in 0..w {
                let dir = model.lens.ray(DVec2::new(x as f64 + 0.5, y as f64 + 0.5));
                let Some(hit) = caster.first_hit(origin, dir, 0.0, f64::INFINITY, None) else { continue };
                let point = origin + dir * hit.t;
                let n = proxy.cross(hit.triangle as usize).normalize_or_zero();
                let cos = -n.dot(dir);
                if point.z <= 0.0 || cos <= 0.0 || hit.t <= 0.0 {
                    continue;
                }
                let falloff = (cos / (hit.t * hit.t)) as f32;
                row.push(PixelHit { pixel: (y * w + x) as u32, face: hit.triangle, point, falloff });
            }
            row
        })
        .collect();
    rows.into_iter().flatten().collect()
}

/// Content coordinates of each hit's target point (see [`Lookup::build`]).
fn content_coordinates(target: &Mesh, hits: &[PixelHit]) -> Vec<[f32; 2]> {
    let bb = target.aabb();
    hits.par_iter()
        .map(|h| {
            let q = DVec3::new(h.point.x, h.point.y, -h.point.z);
            match (&target.uvs, bb) {
                (Some(uvs), _) => {
                    let [a, b, c] = target.corners(h.face as usize);
                    let [w0, w1, w2] = barycentrics(q, a, b, c);
                    let t = target.triangles[h.face as usize].map(|i| uvs[i as usize]);
                    let uv = t[0] * w0 + t[1] * w1 + t[2] * w2;
                    [uv.x as f32, uv.y as f32]
                }
                (None, Some(b)) => {
                    let s = b.size();
                    [((q.x - b.min.x) / s.x.max(1e-12)) as f32, ((q.y - b.min.y) / s.y.max(1e-12)) as f32]
                }
                (None, None) => [0.5, 0.5],
            }
        })
        .collect()
}

/// Barycentric weights of `p` (projected onto the triangle's plane) in triangle `a b c`.
fn barycentrics(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> [f64; 3] {
    let (e1, e2, d) = (b - a, c - a, p - a);
    let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let (d1, d2) = (d.dot(e1), d.dot(e2));
    let det = d11 * d22 - d12 * d12;
    if det.abs() < f64::MIN_POSITIVE {
        return [1.0, 0.0, 0.0];
    }
    let w1 = (d22 * d1 - d12 * d2) / det;
    let w2 = (d11 * d2 - d12 * d1) / det;
    [1.0 - w1 - w2, w1, w2]
}

/// A typed error unless `proxy` is `target`'s mirror in the plate: the same faces over the same
/// vertices, each vertex reflected (`z -> -z`, within 1e-6 mm), the target under the plate.
fn check_meshes(target: &Mesh, proxy: &Mesh) -> Result<()> {
    target.validate("target")?;
    proxy.validate("proxy")?;
    let bad = |what: String| RenderError::Meshes {
        what,
        fix: "give the placed target and its proxy (rig::Rig::place, or geometry::proxy_of of the target)".into(),
    };
    if target.positions.len() != proxy.positions.len() || target.triangles.len() != proxy.triangles.len() {
        return Err(bad(format!(
            "the proxy has {} vertices and {} faces, the target {} and {}",
            proxy.positions.len(),
            proxy.triangles.len(),
            target.positions.len(),
            target.triangles.len()
        )));
    }
    if let Some(i) = target
        .positions
        .iter()
        .zip(&proxy.positions)
        .position(|(t, p)| (DVec3::new(t.x, t.y, -t.z) - *p).length() > 1e-6)
    {
        return Err(bad(format!("proxy vertex {i} is not the mirror of target vertex {i}")));
    }
    if let Some(f) = target.triangles.iter().zip(&proxy.triangles).position(|(t, p)| {
        let (mut a, mut b) = (*t, *p);
        a.sort_unstable();
        b.sort_unstable();
        a != b
    }) {
        return Err(bad(format!("proxy face {f} does not join the vertices of target face {f}")));
    }
    if target.aabb().is_none_or(|b| b.max.z >= 0.0) {
        return Err(bad("the target reaches above the plate (z >= 0)".into()));
    }
    Ok(())
}
