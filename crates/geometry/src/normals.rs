//! Shading normals: per-corner normals averaged over the faces that meet at a vertex, except
//! across creases, interpolated over each triangle. A mesh that tessellates a smooth object
//! (the built-in hemisphere, a scanned bunny) then shades as the object does, not as its
//! facets: under light that changes direction, flat facets show steps at every edge that the
//! real surface does not have.

use glam::DVec3;

use crate::Mesh;

/// Per-corner shading normals of a mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct SmoothNormals {
    corners: Vec<[DVec3; 3]>,
}

impl SmoothNormals {
    /// Corner normals of `mesh`: at each corner, the area-weighted mean of the normals of the
    /// faces around that vertex that lie within `crease_rad` of the corner's own face. Edges
    /// sharper than that stay sharp (a board's 90 deg edges at any crease under 90 deg).
    /// Degenerate faces get their neighbours' normal, or zero.
    pub fn new(mesh: &Mesh, crease_rad: f64) -> SmoothNormals {
        let cos_crease = crease_rad.cos();
        let face: Vec<DVec3> = (0..mesh.triangles.len()).map(|t| mesh.cross(t)).collect();
        let unit: Vec<DVec3> = face.iter().map(|n| n.normalize_or_zero()).collect();
        let mut around: Vec<Vec<u32>> = vec![Vec::new(); mesh.positions.len()];
        for (t, tri) in mesh.triangles.iter().enumerate() {
            for &v in tri {
                around[v as usize].push(t as u32);
            }
        }
        let corners = mesh
            .triangles
            .iter()
            .enumerate()
            .map(|(t, tri)| {
                tri.map(|v| {
                    let n: DVec3 = around[v as usize]
                        .iter()
                        .filter(|&&g| unit[g as usize].dot(unit[t]) >= cos_crease)
                        .map(|&g| face[g as usize])
                        .sum();
                    n.normalize_or(unit[t])
                })
            })
            .collect();
        SmoothNormals { corners }
    }

    /// The shading normal at point `p` of triangle `t` of `mesh` (the mesh given to
    /// [`Self::new`]): the corner normals interpolated barycentrically, unit length.
    pub fn at(&self, mesh: &Mesh, t: usize, p: DVec3) -> DVec3 {
        let [a, b, c] = mesh.corners(t);
        let n = (b - a).cross(c - a);
        let d = n.length_squared();
        if d == 0.0 {
            return self.corners[t][0];
        }
        let wb = (p - a).cross(c - a).dot(n) / d;
        let wc = (b - a).cross(p - a).dot(n) / d;
        let wa = 1.0 - wb - wc;
        let [na, nb, nc] = self.corners[t];
        (na * wa + nb * wb + nc * wc).normalize_or(n / d.sqrt())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::targets;

    #[test]
    fn a_tessellated_sphere_shades_with_its_radial_normal_and_a_board_keeps_its_edges() {
        let r = 80.0;
        let dome = targets::hemisphere(r, 48, 16);
        let normals = SmoothNormals::new(&dome, 30f64.to_radians());
        // Points inside dome triangles: the interpolated normal is close to the radial one,
        // much closer than the face normal is.
        let (mut smooth, mut flat_sum, mut n) = (0f64, 0f64, 0f64);
        for t in (0..dome.triangles.len()).step_by(7) {
            let [a, b, c] = dome.corners(t);
            if a.z < 1.0 && b.z < 1.0 && c.z < 1.0 {
                continue; // the flat base
            }
            let p = (a + 2.0 * b + 3.0 * c) / 6.0;
            let radial = p.normalize();
            let flat = dome.cross(t).normalize();
            smooth += normals.at(&dome, t, p).angle_between(radial);
            flat_sum += flat.angle_between(radial);
            n += 1.0;
        }
        // On average; the rim's corners see faces on one side only.
        let (smooth, flat) = (smooth / n, flat_sum / n);
        assert!(smooth < 0.5 * flat, "smooth {smooth} flat {flat}");
        // The base (90 deg from the rim's faces) stays flat.
        let base = (0..dome.triangles.len())
            .find(|&t| dome.cross(t).z < 0.0 && dome.corners(t).iter().all(|p| p.z.abs() < 1e-9))
            .unwrap();
        let [a, b, c] = dome.corners(base);
        assert!(normals.at(&dome, base, (a + b + c) / 3.0).angle_between(DVec3::NEG_Z) < 1e-9);
        let board = targets::board(20.0, 20.0, 3.0);
        let bn = SmoothNormals::new(&board, 30f64.to_radians());
        for t in 0..board.triangles.len() {
            let [a, b, c] = board.corners(t);
            let flat = board.cross(t).normalize();
            assert!(bn.at(&board, t, a).angle_between(flat) < 1e-9);
            assert!(bn.at(&board, t, (a + b + c) / 3.0).angle_between(flat) < 1e-9);
        }
    }
}
