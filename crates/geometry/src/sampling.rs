//! Splitting a surface into small area elements: the paper's surface elements `k`.

use glam::{DVec2, DVec3};

use crate::Mesh;

/// A small, flat piece of a surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Element {
    /// Centroid (mm).
    pub center: DVec3,
    /// Unit outward normal.
    pub normal: DVec3,
    /// Area (mm^2).
    pub area: f64,
    /// Texture coordinate at the centroid, where the mesh has UVs.
    pub uv: Option<DVec2>,
    /// The mesh triangle it came from.
    pub triangle: u32,
}

/// Split every triangle of `mesh` into area elements no larger than a `max_size_mm` square:
/// each triangle is cut by a grid of such squares laid in its own plane (one axis along its
/// longest edge), and each non-empty piece (a convex polygon, triangle clipped to a square)
/// becomes an element. A 200 mm board face of two triangles gives about 10,000 elements at 2 mm,
/// its 3 mm wide sides a few hundred. The elements' areas sum to the mesh's area.
pub fn sample_surface(mesh: &Mesh, max_size_mm: f64) -> Vec<Element> {
    let size = if max_size_mm.is_finite() && max_size_mm > 0.0 { max_size_mm } else { f64::INFINITY };
    let mut out = Vec::new();
    for t in 0..mesh.triangles.len() {
        let [a, b, c] = mesh.corners(t);
        let cross = (b - a).cross(c - a);
        let len = cross.length();
        if len == 0.0 {
            continue;
        }
        let normal = cross / len;
        let tri = mesh.triangles[t];
        let uvs = mesh.uvs.as_ref().map(|u| [u[tri[0] as usize], u[tri[1] as usize], u[tri[2] as usize]]);
        // A frame in the triangle's plane, x along its longest edge.
        let edges = [(a, b), (b, c), (c, a)];
        let (o, e) = edges
            .into_iter()
            .max_by(|p, q| (p.1 - p.0).length_squared().total_cmp(&(q.1 - q.0).length_squared()))
            .unwrap_or((a, b));
        let ex = (e - o).normalize();
        let ey = normal.cross(ex);
        let to2 = |p: DVec3| DVec2::new((p - o).dot(ex), (p - o).dot(ey));
        let (p0, p1, p2) = (to2(a), to2(b), to2(c));
        let push = |out: &mut Vec<Element>, poly: &[DVec2]| {
            let (area, centroid) = polygon_area_centroid(poly);
            if area <= 1e-12 * len {
                return;
            }
            // Barycentric coordinates of the centroid, for position and UV.
            let d = (p1 - p0).perp_dot(p2 - p0);
            let wb = (centroid - p0).perp_dot(p2 - p0) / d;
            let wc = (p1 - p0).perp_dot(centroid - p0) / d;
            let wa = 1.0 - wb - wc;
            out.push(Element {
                center: a * wa + b * wb + c * wc,
                normal,
                area,
                uv: uvs.map(|[ua, ub, uc]| ua * wa + ub * wb + uc * wc),
                triangle: t as u32,
            });
        };
        if size.is_infinite() {
            push(&mut out, &[p0, p1, p2]);
            continue;
        }
        let lo = p0.min(p1).min(p2);
        let hi = p0.max(p1).max(p2);
        let nx = (((hi.x - lo.x) / size - 1e-9).ceil() as usize).max(1);
        let ny = (((hi.y - lo.y) / size - 1e-9).ceil() as usize).max(1);
        for j in 0..ny {
            for i in 0..nx {
                let x0 = lo.x + i as f64 * size;
                let y0 = lo.y + j as f64 * size;
                let poly = clip_to_box(&[p0, p1, p2], x0, y0, x0 + size, y0 + size);
                if poly.len() >= 3 {
                    push(&mut out, &poly);
                }
            }
        }
    }
    out
}

/// Sutherland-Hodgman clipping of a convex polygon to an axis-aligned box.
fn clip_to_box(poly: &[DVec2], x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<DVec2> {
    let mut cur: Vec<DVec2> = poly.to_vec();
    // Each half-plane as (inside test value): keep where f(p) >= 0.
    let planes: [&dyn Fn(DVec2) -> f64; 4] = [&|p| p.x - x0, &|p| x1 - p.x, &|p| p.y - y0, &|p| y1 - p.y];
    for f in planes {
        if cur.is_empty() {
            break;
        }
        let mut next = Vec::with_capacity(cur.len() + 2);
        for k in 0..cur.len() {
            let (p, q) = (cur[k], cur[(k + 1) % cur.len()]);
            let (fp, fq) = (f(p), f(q));
            if fp >= 0.0 {
                next.push(p);
            }
            if (fp >= 0.0) != (fq >= 0.0) {
                next.push(p + (q - p) * (fp / (fp - fq)));
            }
        }
        cur = next;
    }
    cur
}

/// Area and centroid of a simple polygon (shoelace).
fn polygon_area_centroid(poly: &[DVec2]) -> (f64, DVec2) {
    let (mut a2, mut c) = (0.0, DVec2::ZERO);
    for k in 0..poly.len() {
        let (p, q) = (poly[k], poly[(k + 1) % poly.len()]);
        let w = p.perp_dot(q);
        a2 += w;
        c += (p + q) * w;
    }
    if a2.abs() < f64::MIN_POSITIVE {
        return (0.0, poly.iter().copied().sum::<DVec2>() / poly.len().max(1) as f64);
    }
    (0.5 * a2.abs(), c / (3.0 * a2))
}
