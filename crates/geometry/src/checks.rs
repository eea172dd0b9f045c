//! Whether a placement works: every check with its figure, never silently skipped.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::{GeometryError, Mesh, Placement, Plate, RayCaster, sample_surface};

/// Limits the placement checks apply.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CheckConfig {
    /// Least distance between the plate's surface and both target and proxy (mm).
    pub clearance_mm: f64,
    /// The working volume the target must fit (edge lengths of its bounding box, mm).
    #[serde(deserialize_with = "crate::exact::array")]
    pub working_volume_mm: [f64; 3],
    /// Least fraction of the target's surface area that must see the plate.
    pub min_visible_fraction: f64,
    /// Element size for the visibility estimate (mm).
    pub visibility_element_mm: f64,
    /// Plate sample points per side for the visibility estimate.
    pub plate_samples: usize,
    /// Least angle the plate must span, seen from the target's centre, along its narrower
    /// direction (degrees; full angle). The light that forms each target point converges from
    /// the whole plate: a narrow plate (far away, or small) gives a dim image that any hand
    /// near the target blocks whole, the opposite of shadowless. The paper's rig spans 78 deg.
    pub min_aperture_deg: f64,
}

impl Default for CheckConfig {
    /// 5 mm clearance, a 200 mm cube, 20 % of the surface seeing the plate, 5 mm elements tested
    /// against a 9 x 9 grid of plate points, a plate spanning at least 20 deg.
    fn default() -> Self {
        Self {
            clearance_mm: 5.0,
            working_volume_mm: [200.0; 3],
            min_visible_fraction: 0.2,
            visibility_element_mm: 5.0,
            plate_samples: 9,
            min_aperture_deg: 20.0,
        }
    }
}

impl CheckConfig {
    /// Check the values.
    pub fn validate(&self) -> crate::Result<()> {
        let bad = |field: &str, value: String, fix: &str| GeometryError::InvalidValue {
            field: format!("checks.{field}"),
            value,
            fix: fix.into(),
        };
        if !(self.clearance_mm.is_finite() && self.clearance_mm >= 0.0) {
            return Err(bad("clearance_mm", self.clearance_mm.to_string(), "must be a finite length >= 0 mm"));
        }
        if !self.working_volume_mm.iter().all(|v| v.is_finite() && *v > 0.0) {
            return Err(bad(
                "working_volume_mm",
                format!("{:?}", self.working_volume_mm),
                "must be three finite lengths > 0 mm",
            ));
        }
        if !(0.0..=1.0).contains(&self.min_visible_fraction) {
            return Err(bad("min_visible_fraction", self.min_visible_fraction.to_string(), "must lie in [0, 1]"));
        }
        if !(self.visibility_element_mm.is_finite() && self.visibility_element_mm > 0.0) {
            return Err(bad("visibility_element_mm", self.visibility_element_mm.to_string(), "must be > 0 mm"));
        }
        if !(2..=64).contains(&self.plate_samples) {
            return Err(bad("plate_samples", self.plate_samples.to_string(), "must lie in 2..=64"));
        }
        if !(self.min_aperture_deg.is_finite() && (0.0..180.0).contains(&self.min_aperture_deg)) {
            return Err(bad(
                "min_aperture_deg",
                self.min_aperture_deg.to_string(),
                "must be an angle in degrees from 0 to under 180 (20 is the default)",
            ));
        }
        Ok(())
    }
}

/// One check and its figure.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Check {
    /// Short machine name.
    pub name: String,
    /// Whether it passed.
    pub passed: bool,
    /// The measured figure.
    pub figure: f64,
    /// Unit of the figure and the limit.
    pub unit: String,
    /// The limit the figure was held against, in words ("<= 0", ">= 5").
    pub limit: String,
    /// A sentence for people.
    pub detail: String,
}

/// Size figures of a mesh.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeshStats {
    /// Number of triangles.
    pub triangles: usize,
    /// Surface area (mm^2).
    pub area_mm2: f64,
    /// Signed volume (mm^3), positive for outward faces.
    pub volume_mm3: f64,
    /// Bounding box corners (mm).
    pub bbox_min_mm: [f64; 3],
    /// Bounding box corners (mm).
    pub bbox_max_mm: [f64; 3],
}

impl MeshStats {
    /// The figures of `mesh`.
    pub fn of(mesh: &Mesh) -> Self {
        let bb = mesh.aabb();
        Self {
            triangles: mesh.triangles.len(),
            area_mm2: mesh.area(),
            volume_mm3: mesh.signed_volume(),
            bbox_min_mm: bb.map(|b| b.min.to_array()).unwrap_or_default(),
            bbox_max_mm: bb.map(|b| b.max.to_array()).unwrap_or_default(),
        }
    }
}

/// The plate as the report states it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlateReport {
    /// A point of the plate's mid-plane (mm).
    pub origin_mm: [f64; 3],
    /// Its unit normal, toward the proxy.
    pub normal: [f64; 3],
    /// The plate itself.
    #[serde(flatten)]
    pub plate: Plate,
}

/// Everything `check_placement` found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlacementReport {
    /// True when every check passed.
    pub passed: bool,
    /// The plate.
    pub plate: PlateReport,
    /// Distance of the reference point under the plate (mm).
    pub distance_mm: f64,
    /// Rotation about x, y, z (degrees).
    pub rotation_deg: [f64; 3],
    /// In-plane offset (mm).
    pub offset_mm: [f64; 2],
    /// The target as placed.
    pub target: MeshStats,
    /// The proxy.
    pub proxy: MeshStats,
    /// Every check, in order.
    pub checks: Vec<Check>,
}

impl PlacementReport {
    /// The failed checks.
    pub fn failures(&self) -> impl Iterator<Item = &Check> {
        self.checks.iter().filter(|c| !c.passed)
    }

    /// The first failed check as a typed error, or `Ok` when all passed.
    pub fn as_result(&self, config: &CheckConfig) -> crate::Result<()> {
        let Some(c) = self.failures().next() else { return Ok(()) };
        Err(match c.name.as_str() {
            "target_clearance" | "proxy_clearance" => GeometryError::CrossesPlate {
                gap_mm: c.figure + 0.5 * self.plate.plate.thickness_mm,
                needed_mm: 0.5 * self.plate.plate.thickness_mm + config.clearance_mm,
            },
            "plate_footprint" | "visible_fraction" | "plate_aperture" => {
                GeometryError::OutOfReach { why: c.detail.clone() }
            }
            _ => GeometryError::InvalidValue {
                field: format!("check {}", c.name),
                value: format!("{} {}", c.figure, c.unit),
                fix: c.detail.clone(),
            },
        })
    }
}

/// The fraction of `mesh`'s surface area that sees the plate: elements (at most `element_mm`)
/// whose normal faces at least one of `n x n` plate points with an unblocked line of sight
/// (ray cast against the mesh itself). The rest gets no light through the plate.
pub fn visible_area_fraction(mesh: &Mesh, plate: &Plate, element_mm: f64, n: usize) -> f64 {
    let caster = RayCaster::new(mesh);
    let points = plate.sample_points(n);
    let elements = sample_surface(mesh, element_mm);
    let scale = mesh.aabb().map(|b| b.size().length()).unwrap_or(1.0);
    let (mut seen, mut total) = (0.0, 0.0);
    for e in &elements {
        total += e.area;
        let origin = e.center + e.normal * (1e-7 * scale);
        let sees = points.iter().any(|p| {
            let d = *p - origin;
            d.dot(e.normal) > 0.0 && !caster.any_hit(origin, d, 1e-9, 1.0, Some(e.triangle))
        });
        if sees {
            seen += e.area;
        }
    }
    if total > 0.0 { seen / total } else { 0.0 }
}

/// Run every check on a placed target and its proxy.
pub fn check_placement(
    target: &Mesh,
    proxy: &Mesh,
    plate: &Plate,
    placement: &Placement,
    config: &CheckConfig,
) -> PlacementReport {
    let mut checks = Vec::new();
    let half = 0.5 * plate.thickness_mm;

    let topo = target.topology();
    let bad_edges = topo.boundary_edges + topo.non_manifold_edges + topo.misoriented_edges;
    checks.push(Check {
        name: "watertight".into(),
        passed: bad_edges == 0,
        figure: bad_edges as f64,
        unit: "edges".into(),
        limit: "= 0".into(),
        detail: format!(
            "{} boundary, {} non-manifold, {} misoriented edges (the proxy has the same topology)",
            topo.boundary_edges, topo.non_manifold_edges, topo.misoriented_edges
        ),
    });
    let volume = target.signed_volume();
    checks.push(Check {
        name: "outward_faces".into(),
        passed: volume > 0.0,
        figure: volume,
        unit: "mm^3".into(),
        limit: "> 0".into(),
        detail: "signed volume by the divergence theorem; negative means inward-facing triangles".into(),
    });

    let max_z = target.positions.iter().map(|p| p.z).fold(f64::NEG_INFINITY, f64::max);
    let gap_t = -max_z - half;
    checks.push(Check {
        name: "target_clearance".into(),
        passed: gap_t >= config.clearance_mm,
        figure: gap_t,
        unit: "mm".into(),
        limit: format!(">= {}", config.clearance_mm),
        detail: "gap between the target and the plate's target-side surface".into(),
    });
    let min_z = proxy.positions.iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
    let gap_p = min_z - half;
    checks.push(Check {
        name: "proxy_clearance".into(),
        passed: gap_p >= config.clearance_mm,
        figure: gap_p,
        unit: "mm".into(),
        limit: format!(">= {}", config.clearance_mm),
        detail: "gap between the proxy and the plate's proxy-side surface".into(),
    });

    let size = target.aabb().map(|b| b.size()).unwrap_or(DVec3::ZERO);
    let wv = DVec3::from_array(config.working_volume_mm);
    let ratio = (size / wv).max_element();
    checks.push(Check {
        name: "working_volume".into(),
        passed: ratio <= 1.0 + 1e-9,
        figure: ratio,
        unit: "x working volume".into(),
        limit: "<= 1".into(),
        detail: format!(
            "bounding box {:.1} x {:.1} x {:.1} mm against {:?} mm",
            size.x, size.y, size.z, config.working_volume_mm
        ),
    });

    let footprint = target
        .aabb()
        .map(|b| {
            let [hx, hy] = plate.half_size();
            // Per axis: the overlapping part of the target's extent (a flat extent counts whole
            // when it lies over the plate).
            let axis = |lo: f64, hi: f64, h: f64| {
                let overlap = hi.min(h) - lo.max(-h);
                if hi - lo > 1e-9 { (overlap / (hi - lo)).clamp(0.0, 1.0) } else { f64::from(u8::from(overlap >= 0.0)) }
            };
            axis(b.min.x, b.max.x, hx) * axis(b.min.y, b.max.y, hy)
        })
        .unwrap_or(0.0);
    checks.push(Check {
        name: "plate_footprint".into(),
        passed: footprint > 0.0,
        figure: footprint,
        unit: "fraction".into(),
        limit: "> 0".into(),
        detail: format!(
            "{:.0} % of the target's outline (seen along the plate normal) lies over the plate",
            100.0 * footprint
        ),
    });

    // The plate's angular span from the target's centre, along x and along y (full angles).
    let aperture = target
        .aabb()
        .map(|b| {
            let c = b.center();
            let d = (-c.z - half).max(1e-9);
            let [hx, hy] = plate.half_size();
            let span = |o: f64, h: f64| ((h - o) / d).atan() - ((-h - o) / d).atan();
            span(c.x, hx).min(span(c.y, hy)).to_degrees()
        })
        .unwrap_or(0.0);
    checks.push(Check {
        name: "plate_aperture".into(),
        passed: aperture >= config.min_aperture_deg,
        figure: aperture,
        unit: "deg".into(),
        limit: format!(">= {}", config.min_aperture_deg),
        detail: format!(
            "the plate spans {aperture:.1} deg seen from the target's centre (the narrower way); the light of each target point converges from it, so a narrow plate is a dim image that a hand blocks whole: bring the target closer or use a larger plate"
        ),
    });

    // Elements of at least the configured size, and no more than a million of them.
    let element_mm = config.visibility_element_mm.max((target.area() / 1.0e6).sqrt());
    let visible = visible_area_fraction(target, plate, element_mm, config.plate_samples);
    checks.push(Check {
        name: "visible_fraction".into(),
        passed: visible >= config.min_visible_fraction && visible > 0.0,
        figure: visible,
        unit: "fraction of area".into(),
        limit: format!(">= {}", config.min_visible_fraction),
        detail: format!(
            "{:.1} % of the target's surface faces the plate with a free line of sight; no light reaches the rest",
            100.0 * visible
        ),
    });

    PlacementReport {
        passed: checks.iter().all(|c| c.passed),
        plate: PlateReport { origin_mm: plate.origin().to_array(), normal: plate.normal().to_array(), plate: *plate },
        distance_mm: placement.distance_mm,
        rotation_deg: placement.rotation_rad.to_array().map(f64::to_degrees),
        offset_mm: placement.offset_mm.to_array(),
        target: MeshStats::of(target),
        proxy: MeshStats::of(proxy),
        checks,
    }
}
