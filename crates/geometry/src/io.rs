//! Mesh files: OBJ (through `tobj`) and STL (ASCII and binary, through `stl_io`), written
//! atomically (`base::write_atomic`) so that a failed run never leaves a half-written file behind.

use std::io::Write;
use std::path::Path;

use glam::{DVec2, DVec3};

use crate::{GeometryError, Mesh, Result};

/// [`base::write_atomic`], its error as this crate's.
fn write_atomic<F>(path: &Path, write: F) -> Result<()>
where
    F: FnOnce(&mut dyn Write) -> std::io::Result<()>,
{
    Ok(base::write_atomic(path, write)?)
}

/// Load a mesh from an `.obj` or `.stl` file (by extension, case-insensitive). OBJ files are
/// triangulated and all their objects merged. The mesh is validated (see [`Mesh::validate`]).
pub fn load_mesh(path: &Path) -> Result<Mesh> {
    let bytes =
        std::fs::read(path).map_err(|source| GeometryError::Io { path: path.to_owned(), action: "reading", source })?;
    let mesh = parse_mesh(&bytes, path)?;
    mesh.validate(&path.display().to_string())?;
    Ok(mesh)
}

/// Parse a mesh file's bytes, OBJ or STL by `path`'s extension (case-insensitive); `path` also
/// names the source in errors. Not validated beyond parsing ([`load_mesh`] validates).
pub fn parse_mesh(bytes: &[u8], path: &Path) -> Result<Mesh> {
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("obj") => {
            let text = std::str::from_utf8(bytes).map_err(|e| GeometryError::Parse {
                path: path.to_owned(),
                format: "OBJ",
                line: None,
                message: format!("not UTF-8 text ({e})"),
            })?;
            parse_obj(text, path)
        }
        Some("stl") => parse_stl(bytes, path),
        _ => Err(GeometryError::UnknownFormat { path: path.to_owned() }),
    }
}

/// Parse OBJ text. `path` only names the source in errors. Not validated beyond parsing.
pub fn parse_obj(text: &str, path: &Path) -> Result<Mesh> {
    let perr = |line: Option<usize>, message: String| GeometryError::Parse {
        path: path.to_owned(),
        format: "OBJ",
        line,
        message,
    };
    // tobj reports no line numbers, so a first pass finds the offending line for the common faults.
    let mut nverts = 0usize;
    for (no, raw) in text.lines().enumerate() {
        let line = raw.trim();
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => {
                let coords: Vec<&str> = words.collect();
                if coords.len() < 3 {
                    return Err(perr(Some(no + 1), format!("vertex needs 3 coordinates: {line:?}")));
                }
                for c in &coords[..3] {
                    match c.parse::<f64>() {
                        // Coordinates are read as f32 (tobj): past its range they would turn
                        // infinite, and be reported later without their line.
                        Ok(v) if v.is_finite() && v.abs() <= f64::from(f32::MAX) => {}
                        Ok(_) => {
                            return Err(perr(
                                Some(no + 1),
                                format!(
                                    "coordinate {c:?} is not a finite number a mesh can hold (at most 3.4e38 mm); repair the mesh"
                                ),
                            ));
                        }
                        Err(_) => return Err(perr(Some(no + 1), format!("bad coordinate {c:?}"))),
                    }
                }
                nverts += 1;
            }
            Some("f") => {
                let refs: Vec<&str> = words.collect();
                if refs.len() < 3 {
                    return Err(perr(Some(no + 1), format!("face needs at least 3 vertices: {line:?}")));
                }
                for r in refs {
                    let idx = r.split('/').next().unwrap_or("");
                    match idx.parse::<i64>() {
                        Ok(i) if i > 0 && i as usize <= nverts => {}
                        Ok(i) if i < 0 && i.unsigned_abs() as usize <= nverts => {}
                        _ => {
                            return Err(perr(
                                Some(no + 1),
                                format!("face refers to vertex {idx:?}, but {nverts} vertices are defined so far"),
                            ));
                        }
                    }
                }
            }
            _ => {}
        }
    }
    let opts = tobj::LoadOptions { triangulate: true, single_index: true, ..Default::default() };
    let mut reader = std::io::BufReader::new(text.as_bytes());
    let (models, _) =
        tobj::load_obj_buf(&mut reader, &opts, |_| Ok(Default::default())).map_err(|e| perr(None, e.to_string()))?;
    let mut mesh = Mesh { positions: Vec::new(), uvs: Some(Vec::new()), triangles: Vec::new() };
    for m in models {
        let mm = m.mesh;
        let part_positions: Vec<DVec3> =
            mm.positions.chunks_exact(3).map(|c| DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64)).collect();
        let part_uvs = (mm.texcoords.len() / 2 == part_positions.len() && !part_positions.is_empty())
            .then(|| mm.texcoords.chunks_exact(2).map(|c| DVec2::new(c[0] as f64, c[1] as f64)).collect::<Vec<_>>());
        let part = Mesh {
            positions: part_positions,
            uvs: part_uvs,
            triangles: mm.indices.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        };
        if mesh.positions.is_empty() {
            mesh = part;
        } else {
            mesh.append(&part);
        }
    }
    Ok(mesh)
}

/// Parse an STL file, ASCII or binary. `path` only names the source in errors.
pub fn parse_stl(bytes: &[u8], path: &Path) -> Result<Mesh> {
    let perr = |message: String| GeometryError::Parse { path: path.to_owned(), format: "STL", line: None, message };
    let ascii = bytes.trim_ascii_start().starts_with(b"solid");
    // A binary STL is an 80-byte header, a triangle count and 50 bytes a triangle; stl_io says
    // only "failed to fill whole buffer" when the file is shorter than that.
    if !ascii {
        if bytes.len() < 84 {
            return Err(perr(format!(
                "{} bytes: too short for a binary STL (an 80-byte header and a 4-byte triangle count at least), and not ASCII STL (`solid ...`); the file is empty or cut off, export it again",
                bytes.len()
            )));
        }
        let count = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64;
        let needed = 84 + 50 * count;
        if (bytes.len() as u64) < needed {
            return Err(perr(format!(
                "cut off: its header promises {count} triangles ({needed} bytes), the file has {} bytes; export it again",
                bytes.len()
            )));
        }
    }
    let mut cursor = std::io::Cursor::new(bytes);
    let stl = stl_io::read_stl(&mut cursor).map_err(|e| perr(e.to_string()))?;
    let positions = stl.vertices.iter().map(|v| DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64)).collect();
    let triangles = stl.faces.iter().map(|f| f.vertices.map(|i| i as u32)).collect();
    Ok(Mesh::new(positions, triangles))
}

/// Write a binary STL file atomically.
pub fn write_stl(mesh: &Mesh, path: &Path) -> Result<()> {
    let tris: Vec<stl_io::Triangle> = (0..mesh.triangles.len())
        .map(|t| {
            let n = mesh.cross(t).normalize_or_zero();
            let v = mesh.corners(t).map(|p| stl_io::Vertex::new(p.as_vec3().to_array()));
            stl_io::Triangle { normal: stl_io::Normal::new(n.as_vec3().to_array()), vertices: v }
        })
        .collect();
    write_atomic(path, |mut w| stl_io::write_stl(&mut w, tris.iter()))
}

/// Write a Wavefront OBJ file atomically (positions, UVs where present, faces).
pub fn write_obj(mesh: &Mesh, path: &Path) -> Result<()> {
    write_atomic(path, |w| {
        writeln!(w, "# written by shadowless; units: mm")?;
        for p in &mesh.positions {
            writeln!(w, "v {} {} {}", p.x, p.y, p.z)?;
        }
        if let Some(uvs) = &mesh.uvs {
            for uv in uvs {
                writeln!(w, "vt {} {}", uv.x, uv.y)?;
            }
        }
        for [a, b, c] in &mesh.triangles {
            let (a, b, c) = (a + 1, b + 1, c + 1);
            if mesh.uvs.is_some() {
                writeln!(w, "f {a}/{a} {b}/{b} {c}/{c}")?;
            } else {
                writeln!(w, "f {a} {b} {c}")?;
            }
        }
        Ok(())
    })
}

/// Write `mesh` as a Wavefront OBJ file with a colour per face (8-bit RGB, one per triangle),
/// atomically: each face gets its own three vertices, written `v x y z r g b` with the colour in
/// [0, 1] (the vertex-colour extension that MeshLab, Blender and `tobj` read), so that a face's
/// colour does not bleed into its neighbours. Errors when `colours` has not one entry a face.
pub fn write_obj_face_colours(mesh: &Mesh, colours: &[[u8; 3]], path: &Path) -> Result<()> {
    if colours.len() != mesh.triangles.len() {
        return Err(GeometryError::InvalidValue {
            field: format!("face colours of {}", path.display()),
            value: format!("{} for {} faces", colours.len(), mesh.triangles.len()),
            fix: "give one colour a face".into(),
        });
    }
    write_atomic(path, |w| {
        writeln!(w, "# written by shadowless; units: mm; a colour per face (vertex colours)")?;
        for (t, c) in colours.iter().enumerate() {
            let [r, g, b] = c.map(|v| f64::from(v) / 255.0);
            for p in mesh.corners(t) {
                writeln!(w, "v {} {} {} {r:.4} {g:.4} {b:.4}", p.x, p.y, p.z)?;
            }
        }
        for t in 0..mesh.triangles.len() {
            let k = 3 * t + 1;
            writeln!(w, "f {} {} {}", k, k + 1, k + 2)?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod colour_tests {
    use super::*;

    #[test]
    fn face_colours_read_back_through_tobj() {
        let mesh =
            Mesh::new(vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::new(1.0, 1.0, 0.0)], vec![[0, 1, 2], [1, 3, 2]]);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.obj");
        write_obj_face_colours(&mesh, &[[255, 0, 0], [0, 128, 255]], &path).unwrap();
        let (models, _) =
            tobj::load_obj(&path, &tobj::LoadOptions { single_index: true, ..Default::default() }).unwrap();
        let m = &models[0].mesh;
        assert_eq!(m.indices.len(), 6);
        // The second face's corners carry its colour, the first's theirs.
        let colour = |v: usize| [m.vertex_color[3 * v], m.vertex_color[3 * v + 1], m.vertex_color[3 * v + 2]];
        assert_eq!(colour(m.indices[0] as usize), [1.0, 0.0, 0.0]);
        assert!((colour(m.indices[4] as usize)[1] - 128.0 / 255.0).abs() < 1e-3);
        // And the positions are the mesh's.
        let back = load_mesh(&path).unwrap();
        assert_eq!(back.triangles.len(), 2);
        assert!(write_obj_face_colours(&mesh, &[[0, 0, 0]], &path).is_err());
    }
}
