//! The paper's targets, built in: the 200 mm and 50 mm squares, the 80 mm hemisphere, the bunny.
//!
//! Each is given in its own frame with its *front* (the side that should face the plate) toward
//! `+z`; a placement then turns and moves it under the plate. The squares are thin boards
//! (3 mm thick) so that they, and their proxies, are closed solids that a printer can make.

use std::f64::consts::PI;

use glam::{DVec2, DVec3};

use crate::{GeometryError, Mesh, Result};

/// Thickness of the built-in square boards (mm).
pub const BOARD_THICKNESS_MM: f64 = 3.0;

/// Names of the built-in targets.
pub const BUILTIN_NAMES: &[&str] = &["plane-200", "square-50", "hemisphere-80", "bunny"];

/// A built-in target by name.
pub fn builtin(name: &str) -> Result<Mesh> {
    match name {
        "plane-200" => Ok(board(200.0, 200.0, BOARD_THICKNESS_MM)),
        "square-50" => Ok(board(50.0, 50.0, BOARD_THICKNESS_MM)),
        "hemisphere-80" => Ok(hemisphere(80.0, 96, 32)),
        #[cfg(feature = "builtin")]
        "bunny" => bunny(),
        _ => Err(GeometryError::UnknownBuiltin { name: name.into(), known: BUILTIN_NAMES.join(", ") }),
    }
}

/// The Stanford bunny, 110 mm tall, its `y` (up) as in the file (embedded; the `builtin`
/// feature, on by default).
#[cfg(feature = "builtin")]
pub fn bunny() -> Result<Mesh> {
    let mesh = crate::io::parse_obj(fixtures::BUNNY_OBJ, std::path::Path::new("<built-in bunny.obj>"))?;
    mesh.validate("<built-in bunny.obj>")?;
    Ok(mesh)
}

/// A closed box of `w x h x t` mm centred on the origin, front face (`z = t/2`) toward `+z`, with
/// UVs on the front face running over `[0, 1]^2` (u along x, v along y).
pub fn board(w: f64, h: f64, t: f64) -> Mesh {
    let (x, y, z) = (0.5 * w, 0.5 * h, 0.5 * t);
    let positions = vec![
        DVec3::new(-x, -y, -z),
        DVec3::new(x, -y, -z),
        DVec3::new(x, y, -z),
        DVec3::new(-x, y, -z),
        DVec3::new(-x, -y, z),
        DVec3::new(x, -y, z),
        DVec3::new(x, y, z),
        DVec3::new(-x, y, z),
    ];
    let uvs = positions.iter().map(|p| DVec2::new(p.x / w + 0.5, p.y / h + 0.5)).collect();
    let triangles = vec![
        [4, 5, 6],
        [4, 6, 7], // front, +z
        [0, 2, 1],
        [0, 3, 2], // back, -z
        [0, 1, 5],
        [0, 5, 4], // -y
        [1, 2, 6],
        [1, 6, 5], // +x
        [2, 3, 7],
        [2, 7, 6], // +y
        [3, 0, 4],
        [3, 4, 7], // -x
    ];
    Mesh { positions, uvs: Some(uvs), triangles }
}

/// A hemisphere of radius `r`, dome toward `+z`, closed by a flat base at `z = 0`.
/// `segments` around, `rings` from the rim to the pole.
pub fn hemisphere(r: f64, segments: usize, rings: usize) -> Mesh {
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    // Ring k at polar angle theta_k = (pi/2) * (1 - k / rings); ring 0 is the rim (z = 0).
    for k in 0..rings {
        let theta = 0.5 * PI * (1.0 - k as f64 / rings as f64);
        for s in 0..segments {
            let phi = 2.0 * PI * s as f64 / segments as f64;
            positions.push(DVec3::new(r * theta.sin() * phi.cos(), r * theta.sin() * phi.sin(), r * theta.cos()));
        }
    }
    let pole = positions.len() as u32;
    positions.push(DVec3::new(0.0, 0.0, r));
    let center = positions.len() as u32;
    positions.push(DVec3::ZERO);
    let id = |k: usize, s: usize| (k * segments + s % segments) as u32;
    for k in 0..rings - 1 {
        for s in 0..segments {
            let (a, b, c, d) = (id(k, s), id(k, s + 1), id(k + 1, s + 1), id(k + 1, s));
            triangles.push([a, b, c]);
            triangles.push([a, c, d]);
        }
    }
    for s in 0..segments {
        triangles.push([id(rings - 1, s), id(rings - 1, s + 1), pole]);
        // Base, facing -z.
        triangles.push([id(0, s + 1), id(0, s), center]);
    }
    Mesh::new(positions, triangles)
}
