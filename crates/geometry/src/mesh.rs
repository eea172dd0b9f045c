//! Indexed triangle meshes in millimetres, with their integral properties and topology.

use std::collections::HashMap;

use glam::{DMat3, DVec2, DVec3};

use crate::{GeometryError, Result};

/// An indexed triangle mesh. Coordinates are millimetres; triangles are counter-clockwise seen from
/// outside (outward normals by the right-hand rule).
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    /// Vertex positions (mm).
    pub positions: Vec<DVec3>,
    /// Per-vertex texture coordinates, where the mesh has them (same length as `positions`).
    pub uvs: Option<Vec<DVec2>>,
    /// Triangles as indices into `positions`.
    pub triangles: Vec<[u32; 3]>,
}

/// An axis-aligned bounding box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// Smallest corner.
    pub min: DVec3,
    /// Largest corner.
    pub max: DVec3,
}

impl Aabb {
    /// Centre of the box.
    pub fn center(&self) -> DVec3 {
        0.5 * (self.min + self.max)
    }
    /// Edge lengths.
    pub fn size(&self) -> DVec3 {
        self.max - self.min
    }
}

/// Edge topology of a mesh, computed on positions welded exactly (so UV seams do not open it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct Topology {
    /// Edges used by exactly one triangle.
    pub boundary_edges: usize,
    /// Edges used by more than two triangles.
    pub non_manifold_edges: usize,
    /// Interior edges whose two triangles run through them in the same direction (flipped faces).
    pub misoriented_edges: usize,
}

impl Topology {
    /// Closed, edge-manifold and consistently oriented: a printable solid.
    pub fn is_watertight(&self) -> bool {
        self.boundary_edges == 0 && self.non_manifold_edges == 0 && self.misoriented_edges == 0
    }
}

impl Mesh {
    /// A mesh from positions and triangles, without UVs.
    pub fn new(positions: Vec<DVec3>, triangles: Vec<[u32; 3]>) -> Self {
        Self { positions, uvs: None, triangles }
    }

    /// The three corners of triangle `t`.
    pub fn corners(&self, t: usize) -> [DVec3; 3] {
        let [a, b, c] = self.triangles[t];
        [self.positions[a as usize], self.positions[b as usize], self.positions[c as usize]]
    }

    /// The area-weighted normal of triangle `t` (length = twice its area).
    pub fn cross(&self, t: usize) -> DVec3 {
        let [a, b, c] = self.corners(t);
        (b - a).cross(c - a)
    }

    /// Area of triangle `t` (mm^2).
    pub fn triangle_area(&self, t: usize) -> f64 {
        0.5 * self.cross(t).length()
    }

    /// Total surface area (mm^2).
    pub fn area(&self) -> f64 {
        (0..self.triangles.len()).map(|t| self.triangle_area(t)).sum()
    }

    /// Signed volume by the divergence theorem (mm^3): positive for a closed mesh with outward
    /// faces.
    pub fn signed_volume(&self) -> f64 {
        (0..self.triangles.len())
            .map(|t| {
                let [a, b, c] = self.corners(t);
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    }

    /// Bounding box of the vertices used by triangles. `None` for an empty mesh.
    pub fn aabb(&self) -> Option<Aabb> {
        let mut it = self.triangles.iter().flatten().map(|&i| self.positions[i as usize]);
        let first = it.next()?;
        let (min, max) = it.fold((first, first), |(lo, hi), p| (lo.min(p), hi.max(p)));
        Some(Aabb { min, max })
    }

    /// Check that the mesh is usable: not empty, finite, indices in range, no degenerate
    /// triangle (area below `1e-9` of the mesh's squared bounding-box diagonal). `source_name`
    /// names the mesh in errors.
    pub fn validate(&self, source_name: &str) -> Result<()> {
        if self.triangles.is_empty() {
            return Err(GeometryError::Empty { source_name: source_name.to_owned() });
        }
        for (i, p) in self.positions.iter().enumerate() {
            if !p.is_finite() {
                return Err(GeometryError::NonFinite {
                    source_name: source_name.to_owned(),
                    vertex: i,
                    value: p.to_array(),
                });
            }
        }
        if let Some(uvs) = &self.uvs
            && let Some(i) = uvs.iter().position(|uv| !uv.is_finite())
        {
            return Err(GeometryError::NonFinite {
                source_name: format!("{source_name} (texture coordinate)"),
                vertex: i,
                value: [uvs[i].x, uvs[i].y, 0.0],
            });
        }
        let n = self.positions.len();
        for (t, tri) in self.triangles.iter().enumerate() {
            if let Some(&bad) = tri.iter().find(|&&i| i as usize >= n) {
                return Err(GeometryError::BadIndex {
                    source_name: source_name.to_owned(),
                    triangle: t,
                    index: bad as usize,
                    count: n,
                });
            }
        }
        let diag2 = self.aabb().map(|b| b.size().length_squared()).unwrap_or(0.0);
        let tiny = 1e-9 * diag2.max(f64::MIN_POSITIVE);
        for t in 0..self.triangles.len() {
            let area = self.triangle_area(t);
            if area.is_nan() || area <= tiny {
                return Err(GeometryError::Degenerate {
                    source_name: source_name.to_owned(),
                    triangle: t,
                    area_mm2: area,
                });
            }
        }
        Ok(())
    }

    /// Index of each vertex's representative after welding exactly coincident positions.
    fn welded_ids(&self) -> Vec<u32> {
        let mut seen: HashMap<[u64; 3], u32> = HashMap::with_capacity(self.positions.len());
        self.positions
            .iter()
            .enumerate()
            .map(|(i, p)| {
                // -0.0 and 0.0 are the same point.
                let key = p.to_array().map(|c| (c + 0.0).to_bits());
                *seen.entry(key).or_insert(i as u32)
            })
            .collect()
    }

    /// Edge topology: boundary, non-manifold and misoriented edges.
    pub fn topology(&self) -> Topology {
        let weld = self.welded_ids();
        // For each undirected edge: (uses in direction lo->hi, uses in direction hi->lo).
        let mut edges: HashMap<(u32, u32), (u32, u32)> = HashMap::with_capacity(self.triangles.len() * 3 / 2);
        for tri in &self.triangles {
            for k in 0..3 {
                let a = weld[tri[k] as usize];
                let b = weld[tri[(k + 1) % 3] as usize];
                let e = edges.entry((a.min(b), a.max(b))).or_default();
                if a < b { e.0 += 1 } else { e.1 += 1 }
            }
        }
        let mut topo = Topology { boundary_edges: 0, non_manifold_edges: 0, misoriented_edges: 0 };
        for &(fwd, back) in edges.values() {
            match fwd + back {
                1 => topo.boundary_edges += 1,
                2 if fwd != 1 => topo.misoriented_edges += 1,
                2 => {}
                _ => topo.non_manifold_edges += 1,
            }
        }
        topo
    }

    /// Apply `x -> m * x + t` to every vertex. With `det(m) < 0` the winding is reversed so that
    /// faces keep pointing outward.
    pub fn transformed(&self, m: DMat3, t: DVec3) -> Mesh {
        let mut out = self.clone();
        for p in &mut out.positions {
            *p = m * *p + t;
        }
        if m.determinant() < 0.0 {
            for tri in &mut out.triangles {
                tri.swap(1, 2);
            }
        }
        out
    }

    /// Append another mesh (indices shifted). UVs are kept only where both have them.
    pub fn append(&mut self, other: &Mesh) {
        let base = self.positions.len() as u32;
        self.uvs = match (self.uvs.take(), &other.uvs) {
            (Some(mut a), Some(b)) => {
                a.extend_from_slice(b);
                Some(a)
            }
            _ => None,
        };
        self.positions.extend_from_slice(&other.positions);
        self.triangles.extend(other.triangles.iter().map(|t| t.map(|i| i + base)));
    }
}
