//! Geometry against independent evidence: exact symmetry, the divergence theorem, analytic
//! areas and volumes, file round trips, and every bad input named in the issue.

#![allow(clippy::unwrap_used)]

use std::path::Path;

use geometry::{
    CheckConfig, GeometryError, Mesh, Placement, Plate, RayCaster, check_placement, io, proxy_of, sample_surface,
    targets, visible_area_fraction,
};
use glam::DVec3;

fn placed(name: &str, distance: f64, rot: [f64; 3]) -> Mesh {
    Placement::new(distance, rot).place(&targets::builtin(name).unwrap()).unwrap()
}

#[test]
fn mirroring_twice_gives_the_target_back_exactly() {
    for name in targets::BUILTIN_NAMES {
        let t = placed(name, 300.0, [30.0, 10.0, 5.0]);
        assert_eq!(proxy_of(&proxy_of(&t)), t, "{name}");
    }
}

#[test]
fn proxy_is_plane_symmetric_and_keeps_area_volume_topology() {
    for name in targets::BUILTIN_NAMES {
        let t = placed(name, 300.0, [45.0, 0.0, 0.0]);
        let p = proxy_of(&t);
        for (a, b) in t.positions.iter().zip(&p.positions) {
            assert_eq!(DVec3::new(a.x, a.y, -a.z), *b);
        }
        assert!((t.area() - p.area()).abs() <= 1e-9 * t.area(), "{name}");
        assert!((t.signed_volume() - p.signed_volume()).abs() <= 1e-9 * t.signed_volume().abs(), "{name}");
        assert!(p.signed_volume() > 0.0, "{name}: proxy faces must point outward");
        assert_eq!(t.topology(), p.topology(), "{name}");
        assert!(p.topology().is_watertight(), "{name}");
        // Each proxy triangle's normal is the mirror of the target's.
        for k in 0..t.triangles.len() {
            let (nt, np) = (t.cross(k), p.cross(k));
            assert!((DVec3::new(nt.x, nt.y, -nt.z) - np).length() <= 1e-9 * nt.length(), "{name}");
        }
    }
}

#[test]
fn builtins_have_their_analytic_size_and_outward_faces() {
    let b = targets::builtin("plane-200").unwrap();
    assert!((b.signed_volume() - 200.0 * 200.0 * 3.0).abs() < 1e-6);
    assert!((b.area() - (2.0 * 200.0 * 200.0 + 4.0 * 200.0 * 3.0)).abs() < 1e-6);
    let h = targets::builtin("hemisphere-80").unwrap();
    let exact = 2.0 / 3.0 * std::f64::consts::PI * 80f64.powi(3);
    assert!(h.signed_volume() > 0.0);
    assert!((h.signed_volume() - exact).abs() / exact < 0.01, "{}", h.signed_volume() / exact);
    let bunny = targets::builtin("bunny").unwrap();
    assert_eq!(bunny.triangles.len(), 3674);
    assert!(bunny.signed_volume() > 0.0);
    assert!(bunny.topology().is_watertight());
    let bb = bunny.aabb().unwrap();
    assert!((bb.size().y - 110.0).abs() < 0.5 && bb.min.y.abs() < 1e-3);
}

#[test]
fn a_flipped_triangle_is_found() {
    let mut b = targets::builtin("plane-200").unwrap();
    b.triangles[0].swap(1, 2);
    let topo = b.topology();
    assert!(topo.misoriented_edges > 0);
    assert!(!topo.is_watertight());
    b.triangles.pop();
    assert!(b.topology().boundary_edges > 0);
}

#[test]
fn stl_and_obj_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    for name in targets::BUILTIN_NAMES {
        let t = placed(name, 300.0, [45.0, 0.0, 0.0]);
        let stl = dir.path().join(format!("{name}.stl"));
        io::write_stl(&t, &stl).unwrap();
        let back = io::load_mesh(&stl).unwrap();
        assert_eq!(back.triangles.len(), t.triangles.len(), "{name}");
        assert!((back.signed_volume() - t.signed_volume()).abs() < 1e-4 * t.signed_volume(), "{name}");
        assert!(back.topology().is_watertight(), "{name}: STL welding keeps it closed");
        let obj = dir.path().join(format!("{name}.obj"));
        io::write_obj(&t, &obj).unwrap();
        let back = io::load_mesh(&obj).unwrap();
        assert_eq!(back.triangles.len(), t.triangles.len());
        // tobj may renumber vertices: compare triangle by triangle.
        let max_err = (0..t.triangles.len())
            .flat_map(|k| t.corners(k).into_iter().zip(back.corners(k)))
            .map(|(a, b)| (a - b).length())
            .fold(0.0, f64::max);
        assert!(max_err < 1e-4, "{name}: {max_err}");
        assert_eq!(back.uvs.is_some(), t.uvs.is_some(), "{name}");
    }
}

#[test]
fn ascii_stl_is_read() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("tet.stl");
    let tet = "solid t\n\
        facet normal 0 0 -1\n outer loop\n vertex 0 0 0\n vertex 0 1 0\n vertex 1 0 0\n endloop\n endfacet\n\
        facet normal 0 -1 0\n outer loop\n vertex 0 0 0\n vertex 1 0 0\n vertex 0 0 1\n endloop\n endfacet\n\
        facet normal -1 0 0\n outer loop\n vertex 0 0 0\n vertex 0 0 1\n vertex 0 1 0\n endloop\n endfacet\n\
        facet normal 1 1 1\n outer loop\n vertex 1 0 0\n vertex 0 1 0\n vertex 0 0 1\n endloop\n endfacet\n\
        endsolid t\n";
    std::fs::write(&p, tet).unwrap();
    let m = io::load_mesh(&p).unwrap();
    assert_eq!(m.triangles.len(), 4);
    assert!(m.topology().is_watertight());
    assert!((m.signed_volume() - 1.0 / 6.0).abs() < 1e-9);
}

fn write(dir: &Path, name: &str, content: &[u8]) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, content).unwrap();
    p
}

#[test]
fn bad_meshes_get_typed_errors_naming_the_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let e = io::load_mesh(&write(d, "empty.obj", b"# nothing\n")).unwrap_err();
    assert!(matches!(e, GeometryError::Empty { .. }), "{e}");
    let e = io::load_mesh(&write(d, "nan.obj", b"v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n")).unwrap_err();
    assert!(matches!(e, GeometryError::Parse { line: Some(3), .. }), "{e}");
    assert!(e.to_string().contains("nan.obj:3"), "{e}");
    let e = io::load_mesh(&write(d, "inf.obj", b"v 0 0 0\nv 1 0 inf\nv 0 1 0\nf 1 2 3\n")).unwrap_err();
    assert!(matches!(e, GeometryError::Parse { line: Some(2), .. }), "{e}");
    let e =
        io::load_mesh(&write(d, "uvnan.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt nan 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n"))
            .unwrap_err();
    assert!(matches!(e, GeometryError::NonFinite { .. }) && e.to_string().contains("texture"), "{e}");
    let e =
        io::load_mesh(&write(d, "minidx.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf -9223372036854775808 1 2\n")).unwrap_err();
    assert!(matches!(e, GeometryError::Parse { line: Some(4), .. }), "{e}");
    let e = io::load_mesh(&write(d, "junk.obj", b"v 0 0 zero\n")).unwrap_err();
    assert!(matches!(e, GeometryError::Parse { line: Some(1), .. }), "{e}");
    let e = io::load_mesh(&write(d, "idx.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n")).unwrap_err();
    assert!(matches!(e, GeometryError::Parse { line: Some(4), .. }), "{e}");
    let e =
        io::load_mesh(&write(d, "degen.obj", b"v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 4\n")).unwrap_err();
    assert!(matches!(e, GeometryError::Degenerate { triangle: 0, .. }), "{e}");
    let e = io::load_mesh(&write(d, "none.stl", &[0u8; 84])).unwrap_err();
    assert!(matches!(e, GeometryError::Empty { .. }), "{e}");
    let mut trunc = vec![0u8; 80];
    trunc.extend_from_slice(&5u32.to_le_bytes());
    trunc.extend_from_slice(&[0u8; 30]);
    let e = io::load_mesh(&write(d, "trunc.stl", &trunc)).unwrap_err();
    assert!(matches!(e, GeometryError::Parse { format: "STL", .. }), "{e}");
    // The cause said, not stl_io's "failed to fill whole buffer".
    assert!(e.to_string().contains("promises 5 triangles (334 bytes)") && e.to_string().contains("has 114"), "{e}");
    for empty in [&b""[..], &[0u8; 40][..]] {
        let e = io::load_mesh(&write(d, "empty.stl", empty)).unwrap_err();
        assert!(e.to_string().contains("too short for a binary STL") && !e.to_string().contains("fill"), "{e}");
    }
    // A coordinate past f32 (which the OBJ reader keeps) on its own line, not a later vertex.
    let e = io::load_mesh(&write(d, "huge.obj", b"v 0 0 0\nv 1 0 0\nv 1e308 1 0\nf 1 2 3\n")).unwrap_err();
    assert!(matches!(e, GeometryError::Parse { line: Some(3), .. }) && e.to_string().contains("1e308"), "{e}");
    let e =
        io::load_mesh(&write(d, "bad.stl", b"solid x\nfacet normal 0 0 1\n outer loop\n vertex 0 0\n")).unwrap_err();
    assert!(matches!(e, GeometryError::Parse { format: "STL", .. }), "{e}");
    let e = io::load_mesh(&write(d, "mesh.ply", b"ply\n")).unwrap_err();
    assert!(matches!(e, GeometryError::UnknownFormat { .. }), "{e}");
    let e = io::load_mesh(&d.join("missing.obj")).unwrap_err();
    assert!(matches!(e, GeometryError::Io { .. }) && e.to_string().contains("missing.obj"), "{e}");
    // A NaN that reaches a mesh by another way is caught by validation.
    let m = Mesh::new(vec![DVec3::ZERO, DVec3::X, DVec3::new(f64::NAN, 1.0, 0.0)], vec![[0, 1, 2]]);
    assert!(matches!(m.validate("m"), Err(GeometryError::NonFinite { vertex: 2, .. })));
}

#[test]
fn placement_puts_the_reference_point_under_the_plate() {
    let t = placed("plane-200", 300.0, [45.0, 0.0, 0.0]);
    let bb = t.aabb().unwrap();
    assert!((bb.center() - DVec3::new(0.0, 0.0, -300.0)).length() < 1e-9);
    // Tilted 45 deg about x: the board spans 200 cos 45 + 3 sin 45 in y.
    let expect = 200.0 * 45f64.to_radians().cos() + 3.0 * 45f64.to_radians().sin();
    assert!((bb.size().y - expect).abs() < 1e-9);
    assert!((bb.size().x - 200.0).abs() < 1e-9);
}

#[test]
fn crossing_the_plate_and_out_of_reach_are_errors() {
    let plate = Plate::default();
    let cfg = CheckConfig::default();
    // 30 mm away, the tilted 200 mm board crosses the plate.
    let pl = Placement::new(30.0, [45.0, 0.0, 0.0]);
    let t = pl.place(&targets::builtin("plane-200").unwrap()).unwrap();
    let r = check_placement(&t, &proxy_of(&t), &plate, &pl, &cfg);
    assert!(!r.passed);
    assert!(matches!(r.as_result(&cfg), Err(GeometryError::CrossesPlate { .. })));
    // Far to the side of the plate: out of reach.
    let mut pl = Placement::new(300.0, [0.0, 0.0, 0.0]);
    pl.offset_mm = glam::DVec2::new(2000.0, 0.0);
    let t = pl.place(&targets::builtin("square-50").unwrap()).unwrap();
    let r = check_placement(&t, &proxy_of(&t), &plate, &pl, &cfg);
    assert!(matches!(r.as_result(&cfg), Err(GeometryError::OutOfReach { .. })), "{:?}", r.as_result(&cfg));
    // A dome facing the plate: the dome sees it, the flat base does not (2/3 of the area).
    let pl = Placement::new(300.0, [0.0, 0.0, 0.0]);
    let t = pl.place(&targets::hemisphere(80.0, 48, 16)).unwrap();
    let f = visible_area_fraction(&t, &plate, 5.0, 9);
    let base = std::f64::consts::PI * 80.0 * 80.0;
    assert!((f - (t.area() - base) / t.area()).abs() < 0.01, "only the dome faces the plate: {f}");
    // Impossible placement values.
    assert!(Placement::new(f64::NAN, [0.0; 3]).place(&t).is_err());
    assert!(Placement::new(-5.0, [0.0; 3]).place(&t).is_err());
    for (pl, field) in [
        (Placement::new(1e300, [0.0; 3]), "target.distance_mm"),
        (Placement::new(geometry::MAX_DISTANCE_MM * 1.01, [0.0; 3]), "target.distance_mm"),
        (Placement::new(300.0, [1e308, 0.0, 0.0]), "target.rotation_deg"),
        (Placement::new(300.0, [0.0, 361.0, 0.0]), "target.rotation_deg"),
        (Placement { offset_mm: glam::DVec2::new(0.0, 1e12), ..Placement::new(300.0, [0.0; 3]) }, "target.offset_mm"),
    ] {
        let e = pl.place(&t).unwrap_err();
        assert!(matches!(&e, GeometryError::InvalidValue { field: f, .. } if f == field), "{e}");
    }
    assert!(Placement::new(300.0, [-360.0, 90.0, 360.0]).place(&t).is_ok());
}

#[test]
fn a_plate_too_narrow_seen_from_the_target_fails_its_aperture() {
    let cfg = CheckConfig::default();
    let bunny = targets::builtin("bunny").unwrap();
    let aperture = |plate: &Plate, distance: f64| {
        let pl = Placement::new(distance, [0.0; 3]);
        let t = pl.place(&bunny).unwrap();
        let r = check_placement(&t, &proxy_of(&t), plate, &pl, &cfg);
        let c = r.checks.iter().find(|c| c.name == "plate_aperture").unwrap().clone();
        (c, r)
    };
    // The paper's plate at 300 mm: 2 atan(244 / (300 - 2.65)) = 78.8 deg.
    let (c, r) = aperture(&Plate::default(), 300.0);
    let analytic = 2.0 * (244.0f64 / (300.0 - 2.65)).atan().to_degrees();
    assert!(c.passed && (c.figure - analytic).abs() < 0.05, "{c:?} against {analytic}");
    assert!(r.passed, "{:?}", r.failures().collect::<Vec<_>>());
    // A 2 x 2 mm plate (the footprint check alone let it pass), and the paper's at 1 km.
    let tiny = Plate { size_mm: [2.0, 2.0], ..Plate::default() };
    for (plate, d) in [(&tiny, 300.0), (&Plate::default(), 9000.0)] {
        let (c, r) = aperture(plate, d);
        assert!(!c.passed && c.figure < 5.0, "{c:?}");
        assert!(matches!(r.as_result(&cfg), Err(GeometryError::OutOfReach { why }) if why.contains("spans")));
    }
}

#[test]
fn visible_fraction_of_a_board_facing_the_plate() {
    // A board parallel to the plate: its front sees it, its back does not, its thin sides do
    // (each sees the half of the plate in front of it).
    let t = placed("plane-200", 300.0, [0.0, 0.0, 0.0]);
    let f = visible_area_fraction(&t, &Plate::default(), 5.0, 9);
    let expect = (200.0 * 200.0 + 4.0 * 200.0 * 3.0) / t.area();
    assert!((f - expect).abs() < 1e-9, "{f} vs {expect}");
}

#[test]
fn surface_elements_cover_the_surface() {
    for name in targets::BUILTIN_NAMES {
        let m = placed(name, 300.0, [45.0, 0.0, 0.0]);
        let els = sample_surface(&m, 2.0);
        let area: f64 = els.iter().map(|e| e.area).sum();
        assert!((area - m.area()).abs() < 1e-6 * m.area(), "{name}");
        let c = m.positions.iter().copied().sum::<DVec3>() / m.positions.len() as f64;
        let _ = c;
        for e in &els {
            assert!((e.normal.length() - 1.0).abs() < 1e-9);
            // No element is larger than a 2 mm square.
            assert!(e.area <= 4.0 + 1e-9, "{name}: {}", e.area);
        }
    }
    // The 200 mm board's front (two triangles) splits into about 10,000 pieces of 2 mm squares,
    // its thin sides into a few hundred, not thousands.
    let board = targets::builtin("plane-200").unwrap();
    let els = sample_surface(&board, 2.0);
    let front = els.iter().filter(|e| e.normal.z > 0.99).count();
    assert!((10_000..10_600).contains(&front), "{front}");
    let sides = els.iter().filter(|e| e.normal.z.abs() < 0.01).count();
    assert!(sides < 2_000, "{sides}");
    // The front face of the board, with UVs, gets UVs spanning [0, 1].
    let els = sample_surface(&targets::builtin("plane-200").unwrap(), 10.0);
    let front: Vec<_> = els.iter().filter(|e| e.normal.z > 0.99).collect();
    let umin = front.iter().map(|e| e.uv.unwrap().x).fold(1.0, f64::min);
    let umax = front.iter().map(|e| e.uv.unwrap().x).fold(0.0, f64::max);
    assert!(umin < 0.05 && umax > 0.95);
}

#[test]
fn ray_caster_agrees_with_brute_force() {
    let m = placed("bunny", 300.0, [90.0, 0.0, 0.0]);
    let rc = RayCaster::new(&m);
    let bb = m.aabb().unwrap();
    let mut state = 12345u64;
    let mut rnd = || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut hits = 0;
    for _ in 0..300 {
        let o = DVec3::new(bb.min.x + rnd() * bb.size().x, bb.min.y + rnd() * bb.size().y, 0.0);
        let target = DVec3::new(bb.min.x + rnd() * bb.size().x, bb.min.y + rnd() * bb.size().y, bb.min.z);
        let d = target - o;
        let fast = rc.first_hit(o, d, 0.0, f64::INFINITY, None).map(|h| h.t);
        // Brute force over all triangles, with the plane-and-inside-test formulation.
        let mut best: Option<f64> = None;
        for k in 0..m.triangles.len() {
            let [a, b, c] = m.corners(k);
            let n = (b - a).cross(c - a);
            let denom = n.dot(d);
            if denom.abs() < 1e-15 {
                continue;
            }
            let t = n.dot(a - o) / denom;
            let p = o + d * t;
            let inside = [(a, b), (b, c), (c, a)].iter().all(|(u, v)| (*v - *u).cross(p - *u).dot(n) >= 0.0);
            if inside && t > 0.0 && best.is_none_or(|bt| t < bt) {
                best = Some(t);
            }
        }
        match (fast, best) {
            (Some(f), Some(b)) => {
                assert!((f - b).abs() < 1e-9, "{f} vs {b}");
                hits += 1;
            }
            (None, None) => {}
            other => panic!("ray caster and brute force disagree: {other:?}"),
        }
    }
    assert!(hits > 50, "the test rays must hit the bunny often: {hits}");
}

#[test]
fn rays_along_an_axis_on_a_symmetry_plane_still_hit() {
    // A ray along -z starting exactly on a plane where BVH boxes have faces (y = 0 of a mesh
    // symmetric in y) must not slip through the box test.
    let m = placed("hemisphere-80", 300.0, [0.0, 0.0, 0.0]);
    let rc = RayCaster::new(&m);
    for x in [-60.0, -11.0, 0.0, 5.0, 11.0, 60.0] {
        for y in [0.0, 20.0, -35.0] {
            let hit = rc.first_hit(DVec3::new(x, y, 0.0), DVec3::NEG_Z, 0.0, f64::INFINITY, None);
            assert!(hit.is_some(), "the ray at ({x}, {y}) misses the dome");
        }
    }
}

#[test]
fn a_segment_map_names_faces_and_refuses_labels_of_another_mesh() {
    use geometry::SegmentMap;
    let seg = SegmentMap::new(vec!["body".into(), "ears".into()], vec![0, 1, 1]).unwrap();
    assert_eq!(seg.name_of(2), Some("ears"));
    assert_eq!((seg.label_of(0), seg.label_named("ears"), seg.faces()), (Some(0), Some(1), 3));
    assert!(matches!(SegmentMap::new(vec!["body".into()], vec![0, 3]), Err(GeometryError::SegmentMap { .. })));
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("seg.json");
    seg.save(&p).unwrap();
    assert_eq!(SegmentMap::load(&p, 3).unwrap(), seg);
    let err = SegmentMap::load(&p, 5).unwrap_err();
    assert!(matches!(err, GeometryError::SegmentMap { .. }), "{err}");
    assert!(err.to_string().contains("seg.json") && err.to_string().contains("5"), "{err}");
    assert!(matches!(SegmentMap::load(&dir.path().join("none.json"), 3), Err(GeometryError::Io { .. })));
}
