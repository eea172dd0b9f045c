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

/// Split every triangle of `mesh` into similar sub-triangles whose longest edge is at most
/// `max_size_mm` (uniform subdivision into `n^2` pieces, `n = ceil(longest edge / max size)`),
/// and return one element per piece. The elements' areas sum to the mesh's area.
pub fn sample_surface(mesh: &Mesh, max_size_mm: f64) -> Vec<Element> {
    let max_size = if max_size_mm.is_finite() && max_size_mm > 0.0 { max_size_mm } else { f64::INFINITY };
    let mut out = Vec::new();
    for t in 0..mesh.triangles.len() {
        let [a, b, c] = mesh.corners(t);
        let cross = (b - a).cross(c - a);
        let len = cross.length();
        if len == 0.0 {
            continue;
        }
        let normal = cross / len;
        let longest = (b - a).length().max((c - b).length()).max((a - c).length());
        let n = ((longest / max_size).ceil() as usize).max(1);
        let area = 0.5 * len / (n * n) as f64;
        let uvs = mesh.uvs.as_ref().map(|uv| {
            let [i, j, k] = mesh.triangles[t];
            [uv[i as usize], uv[j as usize], uv[k as usize]]
        });
        let inv = 1.0 / n as f64;
        // Barycentric lattice: sub-triangles "up" (i, j), (i+1, j), (i, j+1) and "down" ones.
        let mut push = |wb: f64, wc: f64| {
            let wa = 1.0 - wb - wc;
            out.push(Element {
                center: a * wa + b * wb + c * wc,
                normal,
                area,
                uv: uvs.map(|[ua, ub, uc]| ua * wa + ub * wb + uc * wc),
                triangle: t as u32,
            });
        };
        for i in 0..n {
            for j in 0..n - i {
                push((i as f64 + 1.0 / 3.0) * inv, (j as f64 + 1.0 / 3.0) * inv);
                if i + j + 1 < n {
                    push((i as f64 + 2.0 / 3.0) * inv, (j as f64 + 2.0 / 3.0) * inv);
                }
            }
        }
    }
    out
}
