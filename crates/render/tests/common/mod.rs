//! A planar target whose every answer is known in closed form: a 200 x 150 mm quad 260 mm
//! under the plate, tilted 30 deg toward -y, with UVs along its edges; and a small projector at
//! the rig's default viewpoint.

#![allow(dead_code, clippy::unwrap_used)]

use geometry::{Lens, Mesh, Pinhole, proxy_of};
use glam::{DVec2, DVec3};
use render::{ProjectorModel, Response};

/// The quad's centre, edge directions (u along `eu`, v along `ev`) and half sizes.
pub struct Quad {
    pub centre: DVec3,
    pub eu: DVec3,
    pub ev: DVec3,
    pub half: DVec2,
}

impl Quad {
    pub fn new() -> Quad {
        let t = 30f64.to_radians();
        Quad {
            centre: DVec3::new(10.0, 5.0, -260.0),
            eu: DVec3::X,
            ev: DVec3::new(0.0, t.cos(), t.sin()),
            half: DVec2::new(100.0, 75.0),
        }
    }

    /// The target's outward normal (toward the plate, and -y).
    pub fn normal(&self) -> DVec3 {
        self.eu.cross(self.ev)
    }

    /// The target mesh: two triangles, corner 0 at (u, v) = (0, 0), UVs (u, v) on the corners.
    pub fn target(&self) -> Mesh {
        let corners = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)];
        let positions =
            corners.iter().map(|(a, b)| self.centre + a * self.half.x * self.eu + b * self.half.y * self.ev).collect();
        let uvs = corners.iter().map(|(a, b)| DVec2::new(0.5 * (a + 1.0), 0.5 * (b + 1.0))).collect();
        Mesh { positions, uvs: Some(uvs), triangles: vec![[0, 1, 2], [0, 2, 3]] }
    }

    pub fn placed(&self) -> rig::PlacedRig {
        let target = self.target();
        rig::PlacedRig { proxy: proxy_of(&target), target }
    }

    /// The analytic content coordinates of a target point on the quad.
    pub fn uv(&self, q: DVec3) -> DVec2 {
        let d = q - self.centre;
        DVec2::new(d.dot(self.eu) / (2.0 * self.half.x) + 0.5, d.dot(self.ev) / (2.0 * self.half.y) + 0.5)
    }

    /// Where the ray `o + t d` meets the proxy's plane (the quad mirrored), analytically.
    pub fn proxy_hit(&self, o: DVec3, d: DVec3) -> DVec3 {
        let m = |p: DVec3| DVec3::new(p.x, p.y, -p.z);
        let (c, n) = (m(self.centre), m(self.normal()));
        o + d * ((c - o).dot(n) / d.dot(n))
    }
}

/// A `width x height` projector with a 40 deg field of view at the proxy's default viewpoint.
pub fn small_model(proxy: &Mesh, width: usize, height: usize) -> ProjectorModel {
    let (at, centre) = rig::default_viewpoint(proxy).unwrap();
    let pin = Pinhole::looking_at(at, centre, DVec3::Z, width, height, 40f64.to_radians()).unwrap();
    ProjectorModel { lens: Lens::ideal(pin), response: Response::default() }
}
