//! The study's points: the planar target's frame and grid, the curved target's well-seen
//! points, the points spread over each segment of a segment map, and the pixel -> surface map.

use glam::{DVec2, DVec3};
use optics::Scene;
use simrig::{DetectorReach, Hand, IrRig, surface_under, touchable_points};
use touch::{DetectorConfig, Mapping, SurfacePoint};

use crate::{Result, StudyError};

/// A test point of the study.
#[derive(Debug, Clone)]
pub(super) struct StudyPoint {
    /// On the target (mm).
    pub(super) at: DVec3,
    /// The target's normal there, toward the plate.
    pub(super) normal: DVec3,
    /// Its segment, with a segment map.
    pub(super) segment: Option<u32>,
    /// A touching and a hovering hand that keep clear of the rest of the target
    /// (`simrig::clear_pose`), with a segment map.
    pub(super) poses: Option<(Hand, Hand)>,
}

/// Per segment of `map`, up to `count` points spread (farthest-point sampling) over what of the
/// segment the plate sees (a 2 mm grid of the surface seen along the plate normal), each with a
/// hand pose that reaches into the target nowhere and keeps clear of its other parts. Every
/// point a user could touch is a candidate, whether the IR camera sees it or not: the study
/// reports which it sees. Points without a clear pose are skipped.
pub(super) fn segment_points(scene: &Scene, map: &geometry::SegmentMap, count: usize) -> Vec<StudyPoint> {
    let mut grid: Vec<Vec<(DVec3, DVec3)>> = vec![Vec::new(); map.segments().len()];
    for (p, n, face) in geometry::surface_grid(scene.target(), 2.0) {
        if let Some(l) = map.label_of(face) {
            grid[l as usize].push((p, n));
        }
    }
    let mut out = Vec::new();
    for (l, pts) in grid.iter().enumerate() {
        let order = simrig::spread(&pts.iter().map(|p| p.0).collect::<Vec<_>>(), pts.len().min(8 * count));
        let mut kept = 0;
        for k in order {
            if kept == count {
                break;
            }
            let (at, normal) = pts[k];
            if let Some(poses) = simrig::clear_pose(scene, at, normal) {
                out.push(StudyPoint { at, normal, segment: Some(l as u32), poses: Some(poses) });
                kept += 1;
            }
        }
    }
    out
}

/// A planar target: its front face's centre and in-plane axes scaled to its half-size, when all
/// of the target's faces toward the plate share one normal.
pub(super) fn plane_frame(scene: &Scene) -> Option<(DVec3, DVec3, DVec3)> {
    // Planar: one normal holds at least 90 % of the area facing the plate (a board's thin
    // sides are the rest).
    let facing: Vec<_> = scene.target_elements().iter().filter(|e| e.normal.z > 0.2).collect();
    let total: f64 = facing.iter().map(|e| e.area).sum();
    let (n, _) = facing
        .iter()
        .map(|e| (e.normal, facing.iter().filter(|f| f.normal.dot(e.normal) > 0.9999).map(|f| f.area).sum::<f64>()))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .filter(|(_, a)| *a >= 0.9 * total)?;
    let front: Vec<_> = facing.into_iter().filter(|e| e.normal.dot(n) > 0.9999).collect();
    let area: f64 = front.iter().map(|e| e.area).sum();
    let c = front.iter().map(|e| e.center * e.area).sum::<DVec3>() / area;
    let e1 = n.cross(DVec3::Y).normalize_or(n.any_orthonormal_vector());
    let e2 = n.cross(e1);
    // Half the face's extent along each axis.
    let half = |e: DVec3| front.iter().map(|el| (el.center - c).dot(e).abs()).fold(0.0, f64::max);
    Some((c, e1 * half(e1) / 100.0, e2 * half(e2) / 100.0))
}

/// Plane coordinates (mm) of `p` in the frame of [`plane_frame`].
pub(super) fn to_metric_plane(p: DVec3, c: DVec3, e1: DVec3, e2: DVec3) -> DVec3 {
    DVec3::new((p - c).dot(e1.normalize()), (p - c).dot(e2.normalize()), 0.0)
}

/// What the detector of `config` ignores, with `extra` pixels more around each point.
pub(super) fn reach(config: &DetectorConfig, extra: usize) -> DetectorReach {
    DetectorReach { clear_px: config.border_px.max(0) as usize + extra, min_background: config.min_background }
}

/// Points of a curved target (with their normals) for the study, spread out by farthest-point
/// sampling from the middle point of the [`touchable_points`] of a 4 mm grid that the
/// projector sees too.
pub(super) fn well_seen_points(
    scene: &Scene,
    ir: &IrRig,
    background: &[u8],
    config: &DetectorConfig,
    rig: &str,
    projector_too: bool,
) -> Result<Vec<(DVec3, DVec3)>> {
    let pts: Vec<(DVec3, DVec3)> = touchable_points(scene, ir, background, 4.0, reach(config, 4), 50.0)?
        .into_iter()
        .filter(|t| t.projector_sees || !projector_too)
        .map(|t| (t.point, t.normal))
        .collect();
    if pts.len() < 12 {
        return Err(StudyError::Unsuitable {
            rig: rig.into(),
            reason: format!("the camera and the projector see too little of the target ({} points)", pts.len()),
        });
    }
    let chosen = simrig::spread(&pts.iter().map(|p| p.0).collect::<Vec<_>>(), 12);
    // The test points are the first 8 (the middle one and seven spread out), calibration the
    // 4 after, in the gaps.
    Ok(chosen.into_iter().map(|k| pts[k]).collect())
}

/// The pixel -> surface map of the study: on a planar target a homography fitted to a 5 x 5
/// grid of the plane's points as the camera sees them (in the plane's 2-D coordinates), on a
/// curved one the rig's lookup map.
pub(super) fn mapping_of(ir: &IrRig<'_>, plane: Option<(DVec3, DVec3, DVec3)>) -> Result<Mapping> {
    let (w, h) = (ir.camera.pinhole.width, ir.camera.pinhole.height);
    Ok(match plane {
        Some((c, e1, e2)) => {
            let mut pairs = Vec::new();
            for j in 0..5 {
                for i in 0..5 {
                    let p = c + e1 * (-80.0 + 40.0 * i as f64) + e2 * (-80.0 + 40.0 * j as f64);
                    let q = DVec3::new(p.x, p.y, -p.z);
                    if let Some(px) = ir.camera.pinhole.project(q).filter(|px| ir.camera.pinhole.inside(*px)) {
                        let m = to_metric_plane(p, c, e1, e2);
                        pairs.push((px, DVec2::new(m.x, m.y)));
                    }
                }
            }
            Mapping::homography(&pairs)?
        }
        None => Mapping::lookup(
            w,
            h,
            ir.surface_map()
                .into_iter()
                .map(|s| s.map(|(p, face)| SurfacePoint { position: p, face: Some(face) }))
                .collect(),
        )?,
    })
}

/// A point on the target (mm) and the target's normal there.
pub(super) type PointNormal = (DVec3, DVec3);

/// The study's points with their normals: the test points (on a plane a 3 x 3 grid at 50 % of
/// its half-size, on a curved target the first 8 of `curved`) and the calibration points (on a
/// plane the 4 diagonals at 25 %, else the 4 after).
pub(super) fn study_points(
    scene: &Scene,
    plane: Option<(DVec3, DVec3, DVec3)>,
    curved: &[(DVec3, DVec3)],
) -> (Vec<PointNormal>, Vec<PointNormal>) {
    match plane {
        Some((pc, e1, e2)) => {
            let at = |i: f64, j: f64, r: f64| {
                let p = pc + e1 * (r * i) + e2 * (r * j);
                surface_under(scene, p.x, p.y)
            };
            let grid = [-1.0, 0.0, 1.0];
            let targets = grid.iter().flat_map(|&j| grid.iter().filter_map(move |&i| at(i, j, 50.0))).collect();
            let calib = [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)]
                .iter()
                .filter_map(|&(i, j)| at(i, j, 25.0))
                .collect();
            (targets, calib)
        }
        None => (curved.iter().copied().take(8).collect(), curved.iter().copied().skip(8).take(4).collect()),
    }
}
