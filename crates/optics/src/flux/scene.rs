//! A rig prepared for the flux computation ([`Scene`]: the plate, its holes, the placed target
//! and its surface elements) and the computation's settings ([`FluxConfig`]).
//!
//! Preparing checks everything once (the target under the plate, a bounded number of elements,
//! some element facing the plate) and finds what lets the fast path skip work: whether the
//! target is closed (only triangles facing a viewpoint can be nearest) and convex (no
//! self-occlusion at all).

use geometry::{Element, Mesh, Plate, sample_surface};
use glam::DVec3;

use crate::holes::HoleGrid;
use crate::layer::PlateOptics;
use crate::{OpticsError, Result};

/// Resolution and acceleration settings.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FluxConfig {
    /// Largest surface element (longest edge, mm): the paper's setup uses at most 2 mm.
    pub element_mm: f64,
    /// Nodes every this many holes along each lattice axis (1 = every hole exactly).
    pub node_stride: usize,
    /// Pixels along the longer side of the per-node direction raster.
    pub direction_raster: usize,
    /// A proxy surface must be nearer to the plate by more than this to occlude (mm).
    pub occlusion_tolerance_mm: f64,
}

impl Default for FluxConfig {
    fn default() -> Self {
        Self { element_mm: 2.0, node_stride: 4, direction_raster: 128, occlusion_tolerance_mm: 1.0 }
    }
}

impl FluxConfig {
    /// Settings for interactive previews: elements of 8 mm, nodes every 32 holes (16 mm on the
    /// paper's plate), a 48-pixel direction raster. What it loses: detail finer than 8 mm on
    /// the target, and the plate's structure finer than 16 mm, so stray images and soft shadows
    /// are smoothed and slightly misplaced. Energy stays that of Eq. 3 and 4 for the radiance
    /// the elements sample, but a content image is sampled every 8 mm: the astronaut's total
    /// light differs by 0.8 % on the paper's 200 mm plane and by 10 % on a 50 mm square.
    pub fn preview() -> FluxConfig {
        FluxConfig { element_mm: 8.0, node_stride: 32, direction_raster: 48, occlusion_tolerance_mm: 1.0 }
    }

    /// Check the values.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &str, value: String, fix: &str| OpticsError::InvalidValue {
            field: format!("flux.{field}"),
            value,
            fix: fix.into(),
        };
        // Finer than 0.1 mm is a fifth of the mirror pitch and costs hours; coarser than 50 mm
        // leaves no element on a hand-sized target.
        if !(self.element_mm.is_finite() && (0.1..=50.0).contains(&self.element_mm)) {
            return Err(bad(
                "element_mm",
                format!("{:?}", self.element_mm),
                "must be a length of 0.1 to 50 mm (2 in the paper; 4 for a quick look)",
            ));
        }
        if self.node_stride == 0 || self.node_stride > 64 {
            return Err(bad("node_stride", self.node_stride.to_string(), "must lie in 1..=64 (1 = every hole)"));
        }
        if !(8..=4096).contains(&self.direction_raster) {
            return Err(bad("direction_raster", self.direction_raster.to_string(), "must lie in 8..=4096"));
        }
        if !(self.occlusion_tolerance_mm.is_finite() && self.occlusion_tolerance_mm >= 0.0) {
            return Err(bad("occlusion_tolerance_mm", self.occlusion_tolerance_mm.to_string(), "must be >= 0 mm"));
        }
        Ok(())
    }
}

/// A rig prepared for the flux computation.
///
/// Its parts stay consistent because only [`Scene::new`] builds them: the holes are the
/// plate's, the elements sample the target, and the target's closedness and convexity are
/// those of that mesh. Read them with the accessors.
#[derive(Debug)]
pub struct Scene {
    /// The plate.
    plate: Plate,
    /// Its optics.
    optics: PlateOptics,
    /// Its holes.
    holes: HoleGrid,
    /// The target as placed (z < 0).
    target: Mesh,
    /// Surface elements of the target; proxy element k is the mirror of target element k.
    target_elements: Vec<Element>,
    /// Whether the target is closed (only triangles facing a viewpoint can be nearest).
    watertight: bool,
    /// Whether the target is convex (no self-occlusion at all).
    convex: bool,
}

impl Scene {
    /// Prepare a scene. The target must lie wholly under the plate.
    pub fn new(plate: Plate, optics: PlateOptics, target: Mesh, config: &FluxConfig) -> Result<Scene> {
        plate.validate()?;
        target.validate("target")?;
        optics.validate()?;
        config.validate()?;
        let max_z = target.aabb().map_or(f64::NAN, |b| b.max.z);
        if max_z.is_nan() || max_z >= -0.5 * plate.thickness_mm {
            return Err(OpticsError::TargetCrossesPlate { max_z_mm: max_z });
        }
        // Bound the work before sampling: a mesh in the wrong unit would ask for billions.
        check_element_count(&target, config)?;
        let target_elements = sample_surface(&target, config.element_mm);
        let watertight = target.topology().is_watertight();
        let convex = watertight && is_convex(&target);
        let scene = Scene { holes: HoleGrid::new(&plate), plate, optics, target, target_elements, watertight, convex };
        if scene.active_elements().is_empty() {
            return Err(OpticsError::NothingSeesThePlate { elements: scene.target_elements.len() });
        }
        Ok(scene)
    }

    /// The plate.
    pub fn plate(&self) -> Plate {
        self.plate
    }

    /// The plate's optics (pitch, mirror height, glass index, reflectance).
    pub fn optics(&self) -> PlateOptics {
        self.optics
    }

    /// The plate's holes.
    pub fn holes(&self) -> &HoleGrid {
        &self.holes
    }

    /// The target as placed (z < 0).
    pub fn target(&self) -> &Mesh {
        &self.target
    }

    /// Surface elements of the target (the paper's *k*); proxy element `k` is the mirror of
    /// target element `k` ([`Scene::proxy_element`]).
    pub fn target_elements(&self) -> &[Element] {
        &self.target_elements
    }

    /// A typed error unless `open` (if given) has one entry per hole.
    pub(crate) fn check_mask(&self, open: Option<&[bool]>) -> Result<()> {
        match open {
            Some(o) if o.len() != self.holes.len() => Err(OpticsError::InvalidValue {
                field: "mask".into(),
                value: format!("{} holes", o.len()),
                fix: format!("the mask must have one entry per hole of the plate ({})", self.holes.len()),
            }),
            _ => Ok(()),
        }
    }

    /// Whether the target is convex (then the proxy cannot shadow itself).
    pub fn is_convex(&self) -> bool {
        self.convex
    }

    /// Whether the target is closed.
    pub fn watertight(&self) -> bool {
        self.watertight
    }

    /// Proxy element `k`: the mirror of target element `k`.
    pub fn proxy_element(&self, k: usize) -> Element {
        let e = self.target_elements[k];
        Element {
            center: DVec3::new(e.center.x, e.center.y, -e.center.z),
            normal: DVec3::new(e.normal.x, e.normal.y, -e.normal.z),
            ..e
        }
    }

    /// Indices of the proxy elements that face some part of the plate (the others send nothing).
    pub fn active_elements(&self) -> Vec<usize> {
        let [hx, hy] = self.plate.half_size();
        let corners =
            [DVec3::new(-hx, -hy, 0.0), DVec3::new(hx, -hy, 0.0), DVec3::new(hx, hy, 0.0), DVec3::new(-hx, hy, 0.0)];
        (0..self.target_elements.len())
            .filter(|&k| {
                let e = self.proxy_element(k);
                corners.iter().any(|c| (*c - e.center).dot(e.normal) > 0.0)
            })
            .collect()
    }

    pub(super) fn check_radiances(&self, radiances: &[Vec<f32>]) -> Result<()> {
        for (set, r) in radiances.iter().enumerate() {
            if r.len() != self.target_elements.len() {
                return Err(OpticsError::RadianceLength { set, got: r.len(), expected: self.target_elements.len() });
            }
        }
        Ok(())
    }
}

/// The most surface elements a scene may have.
pub const MAX_ELEMENTS: f64 = 2.0e6;

/// A typed error when `target` would split into more than [`MAX_ELEMENTS`] elements of
/// `config.element_mm` (estimated from its area, before sampling).
fn check_element_count(target: &Mesh, config: &FluxConfig) -> Result<()> {
    let estimate = target.area() / (config.element_mm * config.element_mm);
    if estimate > MAX_ELEMENTS {
        return Err(OpticsError::InvalidValue {
            field: "flux.element_mm".into(),
            value: config.element_mm.to_string(),
            fix: format!(
                "splits the target ({:.0} mm^2) into about {estimate:.2e} elements, more than {MAX_ELEMENTS:.0e}; use larger elements (the paper: 2 mm) or check that the mesh is in millimetres",
                target.area()
            ),
        });
    }
    Ok(())
}

/// All vertices on the inner side of every face plane (within a small tolerance). Meshes too big
/// to test cheaply count as non-convex (the occlusion test then runs: correct, only slower).
fn is_convex(mesh: &Mesh) -> bool {
    if mesh.triangles.len() as f64 * mesh.positions.len() as f64 > 5.0e7 {
        return false;
    }
    let scale = mesh.aabb().map(|b| b.size().length()).unwrap_or(1.0);
    (0..mesh.triangles.len()).all(|t| {
        let n = mesh.cross(t).normalize_or_zero();
        let a = mesh.corners(t)[0];
        mesh.positions.iter().all(|p| (*p - a).dot(n) <= 1e-9 * scale)
    })
}
