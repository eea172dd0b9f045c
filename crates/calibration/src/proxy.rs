//! The proxy's pose: the decoded correspondences on the proxy triangulated into a point cloud
//! in the camera's frame, and the proxy mesh aligned to it by point-to-plane ICP started from
//! the camera's design pose. The alignment gives the camera's (and, through the stereo pose,
//! the projector's) pose in the plate frame, taking the proxy as the rig's reference: it was
//! printed from the rig file and mounted where the rig file says.
//!
//! Correspondences are projective (as KinectFusion's): under the current pose, each cloud
//! point's camera ray is cast onto the mesh (BVH), and the point is pulled onto the tangent
//! plane where the ray meets it. Pairs farther apart than three robust standard deviations
//! (and than 1 mm after the first iterations) are dropped, so points off the proxy (its
//! stand, the table) do not bend the pose.

use geometry::{Mesh, RayCaster};
use glam::{DMat3, DVec2, DVec3};
use nalgebra::{Matrix6, Vector6};
use rayon::prelude::*;

use crate::{Decoded, Distortion, Stereo};

/// The camera pixels at the edge of the lit region: lit and decoded, with an unlit neighbour along a
/// row or column. Where such a pixel lies on a sharp edge of the proxy, it
/// pins the proxy's pose along the surface, which the surface alone leaves free on flat parts
/// (a plane slides in itself).
pub fn lit_border(decoded: &Decoded) -> Vec<bool> {
    let (w, h) = (decoded.width as i64, decoded.height as i64);
    (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            decoded.proj[i as usize][0].is_finite()
                && [(1, 0), (-1, 0), (0, 1), (0, -1)].iter().any(|(dx, dy)| {
                    let (u, v) = (x + dx, y + dy);
                    u < 0 || v < 0 || u >= w || v >= h || !decoded.lit[(v * w + u) as usize]
                })
        })
        .collect()
}

/// The proxy's feature edges: boundary edges and creases (faces meeting at more than 50 deg),
/// as segments.
fn feature_edges(mesh: &Mesh) -> Vec<(DVec3, DVec3)> {
    use std::collections::HashMap;
    let key = |p: DVec3| p.to_array().map(|c| (c + 0.0).to_bits());
    type Key = ([u64; 3], [u64; 3]);
    let mut edges: HashMap<Key, (DVec3, DVec3, Vec<DVec3>)> = HashMap::new();
    for (t, tri) in mesh.triangles.iter().enumerate() {
        let n = mesh.cross(t).normalize_or_zero();
        for k in 0..3 {
            let (a, b) = (mesh.positions[tri[k] as usize], mesh.positions[tri[(k + 1) % 3] as usize]);
            let (ka, kb) = (key(a), key(b));
            let e = if ka < kb { (ka, kb) } else { (kb, ka) };
            edges.entry(e).or_insert_with(|| (a, b, Vec::new())).2.push(n);
        }
    }
    let crease = 50f64.to_radians().cos();
    edges.into_values().filter(|(_, _, n)| n.len() != 2 || n[0].dot(n[1]) < crease).map(|(a, b, _)| (a, b)).collect()
}

/// A triangulated point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CloudPoint {
    /// Camera pixel (row-major index).
    pub pixel: usize,
    /// The point in the camera frame (mm).
    pub point: DVec3,
    /// How far the camera and projector rays pass each other (mm).
    pub gap: f64,
}

fn normalised(k: &[[f64; 3]; 3], d: &[f64; 5], p: DVec2) -> DVec3 {
    let q = DVec2::new((p.x - k[0][2]) / k[0][0], (p.y - k[1][2]) / k[1][1]);
    let n = Distortion::from_array(*d).undistort(q);
    DVec3::new(n.x, n.y, 1.0)
}

/// Triangulate every decoded pixel (midpoint of the two rays); pixels whose rays pass farther
/// than `max_gap_mm` apart are left out.
pub fn triangulate(stereo: &Stereo, decoded: &Decoded, max_gap_mm: f64) -> Vec<CloudPoint> {
    let r = DMat3::from_cols_array_2d(&stereo.rotation).transpose();
    let t = DVec3::from_array(stereo.translation);
    let centre_p = -(r.transpose() * t);
    (0..decoded.width * decoded.height)
        .into_par_iter()
        .filter_map(|i| {
            let p = decoded.proj[i];
            if !p[0].is_finite() {
                return None;
            }
            let c = DVec2::new((i % decoded.width) as f64, (i / decoded.width) as f64);
            let dc = normalised(&stereo.camera.matrix, &stereo.camera.distortion, c).normalize();
            let dp = (r.transpose()
                * normalised(
                    &stereo.projector.matrix,
                    &stereo.projector.distortion,
                    DVec2::new(p[0] as f64, p[1] as f64),
                ))
            .normalize();
            // Closest approach of o1 + a dc and o2 + b dp (o1 = 0).
            let w = -centre_p;
            let (b_, d_, e_) = (dc.dot(dp), dc.dot(w), dp.dot(w));
            let denom = 1.0 - b_ * b_;
            if denom < 1e-9 {
                return None;
            }
            let a = (b_ * e_ - d_) / denom;
            let b = (e_ - b_ * d_) / denom;
            let x1 = a * dc;
            let x2 = centre_p + b * dp;
            let gap = (x1 - x2).length();
            (a > 0.0 && b > 0.0 && gap <= max_gap_mm).then(|| CloudPoint { pixel: i, point: 0.5 * (x1 + x2), gap })
        })
        .collect()
}

/// The result of aligning the proxy.
#[derive(Debug, Clone, PartialEq)]
pub struct Alignment {
    /// Camera-to-plate rotation.
    pub rotation: DMat3,
    /// The camera's position in the plate frame (mm).
    pub position: DVec3,
    /// RMS point-to-plane distance over the pairs kept (mm).
    pub rms_mm: f64,
    /// Pairs kept in the last iteration.
    pub inliers: usize,
    /// Per cloud point (same order as the cloud): signed distance to the proxy along its normal
    /// (mm, positive off the surface toward the camera), `NaN` where its ray misses the proxy.
    pub residuals_mm: Vec<f64>,
    /// Iterations run.
    pub iterations: usize,
}

/// How much one border point's edge distance weighs against one surface point's.
const EDGE_WEIGHT: f64 = 4.0;

fn skew_exp(w: DVec3) -> DMat3 {
    let angle = w.length();
    if angle < 1e-15 { DMat3::IDENTITY } else { DMat3::from_axis_angle(w / angle, angle) }
}

/// Align `proxy` (plate frame) to `cloud` (camera frame, with its pixels' rays from `stereo`'s
/// camera), starting from the camera pose `rotation`, `position`.
///
/// `border` (per camera pixel, from [`lit_border`]) marks the pixels at the edge of the lit
/// region; those within 3 mm of one of the proxy's feature edges are also pulled onto that
/// edge (point-to-line), so flat proxies are pinned along their surface too.
pub fn align(
    proxy: &Mesh,
    stereo: &Stereo,
    width: usize,
    cloud: &[CloudPoint],
    border: &[bool],
    rotation: DMat3,
    position: DVec3,
) -> Alignment {
    let caster = RayCaster::new(proxy);
    let edges = feature_edges(proxy);
    let on_border: Vec<usize> =
        (0..cloud.len()).filter(|&i| border.get(cloud[i].pixel).copied().unwrap_or(false)).collect();
    let k = stereo.camera.matrix;
    let d = stereo.camera.distortion;
    let rays: Vec<DVec3> = cloud
        .iter()
        .map(|c| normalised(&k, &d, DVec2::new((c.pixel % width) as f64, (c.pixel / width) as f64)).normalize())
        .collect();
    let (mut rc, mut pc) = (rotation, position);
    let pair = |rc: DMat3, pc: DVec3, i: usize| -> Option<(DVec3, DVec3, f64)> {
        let x = rc * cloud[i].point + pc;
        let u = rc * rays[i];
        let hit = caster.first_hit(pc, u, 0.0, f64::INFINITY, None)?;
        let m = pc + hit.t * u;
        let mut n = proxy.cross(hit.triangle as usize).normalize_or_zero();
        if n.dot(u) > 0.0 {
            n = -n;
        }
        Some((x, n, (x - m).dot(n)))
    };
    let edge_terms = |rc: DMat3, pc: DVec3, reach: f64| -> Vec<(DVec3, DVec3)> {
        on_border
            .par_iter()
            .filter_map(|&i| {
                let x = rc * cloud[i].point + pc;
                let near = edges
                    .iter()
                    .map(|&(p, q)| {
                        let e = q - p;
                        let s = ((x - p).dot(e) / e.length_squared()).clamp(0.0, 1.0);
                        p + s * e
                    })
                    .min_by(|a, b| (x - *a).length_squared().total_cmp(&(x - *b).length_squared()))?;
                ((x - near).length() <= reach).then_some((x, x - near))
            })
            .collect()
    };
    // Truncated least squares: a pair beyond the cut (or a ray that misses) costs the cut's
    // square, so dropping points never pays.
    let cost = |rc: DMat3, pc: DVec3, cut: f64, reach: f64, use_edges: bool| -> f64 {
        let surface: f64 = (0..cloud.len())
            .into_par_iter()
            .map(|i| pair(rc, pc, i).map_or(cut * cut, |p| (p.2 * p.2).min(cut * cut)))
            .sum();
        let edge: f64 = if use_edges {
            let terms = edge_terms(rc, pc, reach);
            let near: f64 = terms.iter().map(|(_, r)| r.length_squared()).sum();
            near + (on_border.len() - terms.len()) as f64 * reach * reach
        } else {
            0.0
        };
        surface + EDGE_WEIGHT * edge
    };
    let mut iterations = 0;
    let mut cut = f64::INFINITY;
    for it in 0..150 {
        iterations = it + 1;
        let pairs: Vec<Option<(DVec3, DVec3, f64)>> =
            (0..cloud.len()).into_par_iter().map(|i| pair(rc, pc, i)).collect();
        let mut abs: Vec<f64> = pairs.iter().flatten().map(|p| p.2.abs()).collect();
        if abs.len() < 6 {
            break;
        }
        let mid = abs.len() / 2;
        let (_, med, _) = abs.select_nth_unstable_by(mid, f64::total_cmp);
        let sigma = 1.4826 * *med;
        cut = (3.0 * sigma).max(0.05);
        if it >= 5 {
            cut = cut.min(1.0f64.max(3.0 * sigma.min(0.33)));
        }
        // Rotations about the kept points' centroid, so that rotation and translation do not
        // trade off against each other across the 400 mm from the plate's origin.
        let kept: Vec<DVec3> = pairs.iter().flatten().filter(|p| p.2.abs() <= cut).map(|p| p.0).collect();
        let centre = kept.iter().copied().sum::<DVec3>() / kept.len().max(1) as f64;
        let (mut a, mut b) = (Matrix6::<f64>::zeros(), Vector6::<f64>::zeros());
        for (x, n, r) in pairs.iter().flatten() {
            if r.abs() > cut {
                continue;
            }
            let x = *x - centre;
            let j = Vector6::new(x.cross(*n).x, x.cross(*n).y, x.cross(*n).z, n.x, n.y, n.z);
            a += j * j.transpose();
            b -= j * *r;
        }
        // Feature edges are matched within 3 mm at first, then within three standard
        // deviations of the surface fit (at least 1 mm), so a border point does not hop
        // between two edges of a thin part.
        let reach = if it < 8 { 3.0 } else { (3.0 * sigma).clamp(1.0, 3.0) };
        let use_edges = it >= 3 && !edges.is_empty();
        if use_edges {
            for (x, r) in edge_terms(rc, pc, reach) {
                // Residual: the distance from x to the nearest point on an edge; its
                // derivative along the pose is that of x across the edge (the nearest point
                // slides along it).
                let d = r.normalize_or_zero();
                if d == DVec3::ZERO {
                    continue;
                }
                let x = x - centre;
                let j = Vector6::new(x.cross(d).x, x.cross(d).y, x.cross(d).z, d.x, d.y, d.z);
                a += EDGE_WEIGHT * j * j.transpose();
                b -= EDGE_WEIGHT * j * r.length();
            }
        }
        // A little damping (Levenberg) keeps directions the data leave free (a plane sliding
        // in itself, before the edges come in) where they are instead of making the system
        // singular.
        let trace = a.trace().max(1e-12);
        for d in 0..6 {
            a[(d, d)] += 1e-3 * a[(d, d)] + 1e-9 * trace;
        }
        let Some(step) = a.lu().solve(&b) else { break };
        let w = DVec3::new(step[0], step[1], step[2]);
        let tau = DVec3::new(step[3], step[4], step[5]);
        if std::env::var_os("SHADOWLESS_ICP_TRACE").is_some() {
            eprintln!("icp {it}: |w| {:.2e} |tau| {:.2e} cut {cut:.3} sigma {sigma:.3}", w.length(), tau.length());
        }
        // Take the Gauss-Newton step where it lowers the (truncated) cost; halve it where it
        // does not, and stop when even a small step does not help.
        let before = cost(rc, pc, cut, reach, use_edges);
        let mut accepted = false;
        let mut scale = 1.0;
        for _ in 0..6 {
            let e = skew_exp(w * scale);
            let (r2, p2) = (e * rc, e * (pc - centre) + centre + tau * scale);
            if cost(r2, p2, cut, reach, use_edges) < before {
                (rc, pc) = (r2, p2);
                accepted = true;
                break;
            }
            scale *= 0.5;
        }
        let small = w.length() * scale < 1e-7 && tau.length() * scale < 1e-4;
        if it > 8 && (!accepted || small) {
            break;
        }
    }
    let residuals_mm: Vec<f64> = (0..cloud.len()).map(|i| pair(rc, pc, i).map_or(f64::NAN, |p| p.2)).collect();
    let kept: Vec<f64> = residuals_mm.iter().copied().filter(|r| r.is_finite() && r.abs() <= cut).collect();
    let rms_mm = (kept.iter().map(|r| r * r).sum::<f64>() / kept.len().max(1) as f64).sqrt();
    Alignment { rotation: rc, position: pc, rms_mm, inliers: kept.len(), residuals_mm, iterations }
}
