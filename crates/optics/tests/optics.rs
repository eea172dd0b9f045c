//! The ray model against independent evidence: an explicit micro-mirror tracer, an analytic
//! form factor, brute-force ray casting, and the symmetry of symmetric rigs.

#![allow(clippy::unwrap_used)]

use geometry::{Element, Mesh, Placement, Plate, targets};
use glam::{DVec2, DVec3};
use optics::{
    Content, FluxConfig, HoleGrid, PathClass, PlateOptics, Scene, compute_fluxes, compute_fluxes_brute_force,
    deflected_fraction, element_hole_flux, element_radiance, exit_direction, tracer,
};

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn direction(theta: f64, azimuth: f64) -> DVec3 {
    DVec3::new(theta.sin() * azimuth.cos(), theta.sin() * azimuth.sin(), -theta.cos())
}

#[test]
fn triangle_wave_values_from_the_notes() {
    // w = 0.5, h = 1.5: t = 0 at normal incidence, 1 at 18.43 deg, 0 at 33.69 deg.
    let q = |deg: f64| 3.0 * deg.to_radians().tan();
    assert!(deflected_fraction(q(0.0)).abs() < 1e-12);
    assert!((deflected_fraction(q(18.434948822922)) - 1.0).abs() < 1e-9);
    assert!(deflected_fraction(q(33.690067525979785)).abs() < 1e-9);
    assert!((deflected_fraction(0.25) - 0.25).abs() < 1e-12);
    assert!((deflected_fraction(1.25) - 0.75).abs() < 1e-12);
}

/// Eq. 2 against the explicit tracer, 0-60 deg, both layers, both presets.
#[test]
fn eq2_agrees_with_the_explicit_tracer_within_one_percent() {
    let plate = Plate::default();
    let mut rng = Rng(7);
    for optics in [PlateOptics::paper(&plate), PlateOptics::physical(&plate)] {
        let mut worst: f64 = 0.0;
        for step in 0..=30 {
            let theta = (2.0 * step as f64).to_radians();
            for azimuth_deg in [0.0, 30.0, 45.0, 110.0] {
                let u = direction(theta, f64::to_radians(azimuth_deg));
                let n = 60_000;
                let (mut top, mut bottom) = (0.0, 0.0);
                let (mut top_straight, mut bottom_straight) = (0.0, 0.0);
                for _ in 0..n {
                    let entry = DVec2::new(rng.next() * 50.0, rng.next() * 50.0);
                    let r = tracer::trace(&optics, entry, u);
                    // Energy carried by each outcome of each layer, from the counted reflections.
                    let rt = optics.reflectance.powi(r.top_reflections as i32);
                    let rb = optics.reflectance.powi(r.bottom_reflections as i32);
                    if r.top_reflections % 2 == 1 {
                        top += rt
                    } else {
                        top_straight += rt
                    }
                    if r.bottom_reflections % 2 == 1 { bottom += rb } else { bottom_straight += rb }
                }
                let (t, b) = optics.layer_splits(u);
                let n = n as f64;
                for (mc, formula) in [
                    (top / n, t.deflected),
                    (bottom / n, b.deflected),
                    (top_straight / n, t.straight),
                    (bottom_straight / n, b.straight),
                ] {
                    worst = worst.max((mc - formula).abs());
                }
            }
        }
        // 60,000 rays give a standard error below 0.0021 (3.5 sigma = 0.0072): within 1 %.
        assert!(worst < 0.01, "{optics:?}: worst deviation {worst}");
    }
}

/// A tighter check at a few angles with many rays: within 1 %.
#[test]
fn eq2_tight_at_selected_angles() {
    let optics = PlateOptics::paper(&Plate::default());
    let mut rng = Rng(99);
    for (theta, az) in [(5.0, 10.0), (12.0, 45.0), (25.0, 80.0), (40.0, 30.0), (60.0, 135.0)] {
        let u = direction(f64::to_radians(theta), f64::to_radians(az));
        let n = 60_000;
        let mut odd = [0usize; 2];
        for _ in 0..n {
            let r = tracer::trace(&optics, DVec2::new(rng.next() * 10.0, rng.next() * 10.0), u);
            odd[0] += (r.top_reflections % 2) as usize;
            odd[1] += (r.bottom_reflections % 2) as usize;
        }
        let (t, b) = optics.layer_splits(u);
        assert!((odd[0] as f64 / n as f64 - t.deflected).abs() < 0.01, "top at {theta} deg");
        assert!((odd[1] as f64 / n as f64 - b.deflected).abs() < 0.01, "bottom at {theta} deg");
    }
}

#[test]
fn path_fractions_sum_to_one_and_directions_follow_the_tracer() {
    let plate = Plate::default();
    let paper = PlateOptics::paper(&plate);
    let physical = PlateOptics::physical(&plate);
    let mut rng = Rng(3);
    for _ in 0..2000 {
        let u = direction(rng.next() * 1.3, rng.next() * std::f64::consts::TAU);
        let p = paper.paths(u);
        assert!((p.both + p.top_only + p.bottom_only + p.neither - 1.0).abs() < 1e-12);
        let q = physical.paths(u);
        let total = q.both + q.top_only + q.bottom_only + q.neither;
        assert!(total <= 1.0 + 1e-12 && total > 0.0);
        // The tracer's exit direction matches the class's by its reflection counts.
        let r = tracer::trace(&paper, DVec2::new(rng.next() * 3.0, rng.next() * 3.0), u);
        let class = match (r.top_reflections % 2, r.bottom_reflections % 2) {
            (1, 1) => PathClass::Both,
            (1, 0) => PathClass::TopOnly,
            (0, 1) => PathClass::BottomOnly,
            _ => PathClass::Neither,
        };
        assert!((r.exit_direction - exit_direction(u, class)).length() < 1e-9);
    }
    // Converging light: both in-plane components flipped, the ray heads for the mirror point.
    let u = direction(0.4, 1.0);
    let d = exit_direction(u, PathClass::Both);
    assert!((d - DVec3::new(-u.x, -u.y, u.z)).length() < 1e-15);
}

#[test]
fn converging_rays_land_near_the_mirror_point() {
    // Rays from a point 300 mm over the plate, deflected by both layers, pass within a few
    // pitches of its mirror point: the blur is local.
    let optics = PlateOptics::paper(&Plate::default());
    let p = DVec3::new(10.0, -20.0, 300.0);
    let mut rng = Rng(11);
    let mut n = 0;
    for _ in 0..5000 {
        let h = DVec2::new(rng.next() * 300.0 - 150.0, rng.next() * 300.0 - 150.0);
        let u = (DVec3::new(h.x, h.y, 0.0) - p).normalize();
        let r = tracer::trace(&optics, h, u);
        if r.top_reflections % 2 == 1 && r.bottom_reflections % 2 == 1 {
            let z_exit = -2.0 * optics.mirror_height_mm;
            let s = (-300.0 - z_exit) / r.exit_direction.z;
            let land = DVec3::new(r.exit_point.x, r.exit_point.y, z_exit) + r.exit_direction * s;
            let miss = (land - DVec3::new(p.x, p.y, -p.z)).truncate().length();
            assert!(miss < 10.0 * optics.pitch_mm, "{miss}");
            n += 1;
        }
    }
    assert!(n > 100);
}

#[test]
fn hole_grid_indexes_the_paper_plate() {
    let grid = HoleGrid::new(&Plate::default());
    // 488^2 / 0.5^2 = 952,576 cells of area w^2; the count of centres inside is that within a
    // perimeter's worth.
    let n = grid.len() as f64;
    assert!((n - 952_576.0).abs() < 4.0 * 488.0 / 0.5, "{n}");
    let mut rng = Rng(5);
    for _ in 0..10_000 {
        let id = (rng.next() * n) as usize;
        let p = grid.position(id);
        assert!(p.x.abs() <= 244.0 && p.y.abs() <= 244.0);
        assert_eq!(grid.id_at(p), Some(id));
        let (a, b) = grid.lattice(id);
        assert_eq!(grid.id_of(a, b), Some(id));
    }
    assert_eq!(grid.id_at(DVec2::new(300.0, 0.0)), None);
}

#[test]
fn eq1_integrates_to_the_analytic_form_factor() {
    // A small Lambertian element facing a centred square plate at distance d: the flux into all
    // holes is pi L s F with F = (4/pi) A/sqrt(1+A^2) atan(A/sqrt(1+A^2)), A = a/d.
    let plate = Plate { size_mm: [100.0, 100.0], ..Plate::default() };
    let grid = HoleGrid::new(&plate);
    for d in [40.0, 100.0, 300.0] {
        let e = Element { center: DVec3::new(0.0, 0.0, d), normal: -DVec3::Z, area: 1.0, uv: None, triangle: 0 };
        let sum: f64 = (0..grid.len()).map(|i| element_hole_flux(&e, grid.position(i), grid.hole_area())).sum();
        let a = 50.0 / d;
        let c = a / (1.0 + a * a).sqrt();
        let exact = 4.0 * c * c.atan();
        assert!((sum - exact).abs() / exact < 2e-3, "d = {d}: {sum} vs {exact}");
    }
}

/// A reduced rig: the paper's geometry scaled down (a 120 mm plate, a 50 mm square tilted 45 deg
/// at 75 mm, coarse elements) so that the brute-force reference runs in seconds.
fn reduced_scene(target: Mesh, element_mm: f64) -> (Scene, FluxConfig) {
    let plate = Plate { size_mm: [120.0, 120.0], ..Plate::default() };
    let config = FluxConfig { element_mm, ..FluxConfig::default() };
    (Scene::new(plate, PlateOptics::paper(&plate), target, &config).unwrap(), config)
}

fn rel_l1(a: &[f32], b: &[f32]) -> f64 {
    let num: f64 = a.iter().zip(b).map(|(x, y)| (*x as f64 - *y as f64).abs()).sum();
    let den: f64 = b.iter().map(|y| (*y as f64).abs()).sum();
    num / den
}

#[test]
fn accelerated_fluxes_agree_with_brute_force_on_a_reduced_plate() {
    let board = Placement::new(75.0, [45.0, 0.0, 0.0]).place(&targets::board(50.0, 50.0, 3.0)).unwrap();
    let (scene, config) = reduced_scene(board, 4.0);
    let l = element_radiance(scene.target(), scene.target_elements(), Content::Uniform(1.0));
    let fast = compute_fluxes(&scene, std::slice::from_ref(&l), &config, &()).unwrap();
    let all: Vec<usize> = (0..scene.holes().len()).collect();
    let slow = compute_fluxes_brute_force(&scene, &[l], &all).unwrap();
    let (f, s) = (&fast[0], &slow[0]);
    assert!(s.stray_sum() > 0.0 && s.converging_sum() > 0.0);
    let es = rel_l1(&f.stray, &s.stray);
    let ec = rel_l1(&f.converging, &s.converging);
    assert!(es < 0.02 && ec < 0.01, "relative L1 error: stray {es}, converging {ec}");
    assert!((f.stray_sum() / s.stray_sum() - 1.0).abs() < 0.005);
    assert!((f.converging_sum() / s.converging_sum() - 1.0).abs() < 0.005);
}

#[test]
fn self_occlusion_of_the_bunny_agrees_with_ray_casting() {
    // The bunny scaled to 40 mm: its ears and head shadow parts of the proxy from parts of the plate.
    let bunny = targets::builtin("bunny").unwrap();
    let small = bunny.transformed(glam::DMat3::from_diagonal(DVec3::splat(40.0 / 110.0)), DVec3::ZERO);
    let target = Placement::new(70.0, [90.0, 0.0, 0.0]).place(&small).unwrap();
    let (scene, config) = reduced_scene(target, 3.0);
    assert!(!scene.is_convex());
    let l = element_radiance(scene.target(), scene.target_elements(), Content::Uniform(1.0));
    let fast = compute_fluxes(&scene, std::slice::from_ref(&l), &config, &()).unwrap();
    // Every 13th hole: enough for the statistics, a fraction of the brute force's time.
    let ids: Vec<usize> = (0..scene.holes().len()).step_by(13).collect();
    let slow = compute_fluxes_brute_force(&scene, std::slice::from_ref(&l), &ids).unwrap();
    let pick = |v: &[f32]| ids.iter().map(|&i| v[i]).collect::<Vec<f32>>();
    let es = rel_l1(&pick(&fast[0].stray), &slow[0].stray);
    let ec = rel_l1(&pick(&fast[0].converging), &slow[0].converging);
    assert!(es < 0.03 && ec < 0.02, "relative L1 error: stray {es}, converging {ec}");
    // Occlusion matters here: switching it off (treating the bunny as convex) changes the flux.
    let no_occ = FluxConfig { occlusion_tolerance_mm: 1e6, ..config };
    let loose = compute_fluxes(&scene, &[l], &no_occ, &()).unwrap();
    let gain = loose[0].converging_sum() / fast[0].converging_sum() - 1.0;
    assert!(gain > 0.01, "occlusion should remove some flux: {gain}");
}

#[test]
fn a_mirror_symmetric_rig_gives_a_mirror_symmetric_flux() {
    // The tilted board is symmetric under x -> -x, which swaps the two mirror layers. (Its
    // triangulation is not: one diagonal splits the face, so the surface elements break the
    // symmetry at the scale of an element; 1 mm elements keep that well under the bound.)
    let board = Placement::new(75.0, [45.0, 0.0, 0.0]).place(&targets::board(50.0, 50.0, 3.0)).unwrap();
    let (scene, config) = reduced_scene(board, 1.0);
    let l = element_radiance(scene.target(), scene.target_elements(), Content::Uniform(1.0));
    let f = &compute_fluxes(&scene, &[l], &config, &()).unwrap()[0];
    let mut num = [0.0; 2];
    let mut den = [0.0; 2];
    for id in 0..scene.holes().len() {
        let p = scene.holes().position(id);
        let m = scene.holes().id_at(DVec2::new(-p.x, p.y)).unwrap();
        num[0] += (f.stray[id] - f.stray[m]).abs() as f64;
        num[1] += (f.converging[id] - f.converging[m]).abs() as f64;
        den[0] += f.stray[id] as f64;
        den[1] += f.converging[id] as f64;
    }
    println!("relative asymmetry: stray {:.2e}, converging {:.2e}", num[0] / den[0], num[1] / den[1]);
    assert!(num[0] / den[0] < 0.01 && num[1] / den[1] < 0.01, "{num:?} / {den:?}");
}

#[test]
fn bad_parameters_are_named() {
    let plate = Plate::default();
    let mut o = PlateOptics::paper(&plate);
    o.pitch_mm = f64::NAN;
    assert!(o.validate().unwrap_err().to_string().contains("plate.pitch_mm"));
    let mut o = PlateOptics::paper(&plate);
    o.reflectance = 1.5;
    assert!(o.validate().unwrap_err().to_string().contains("optics.reflectance"));
    let cfg = FluxConfig { node_stride: 0, ..FluxConfig::default() };
    assert!(cfg.validate().unwrap_err().to_string().contains("node_stride"));
    // Elements so small they would be billions: refused before any is made.
    let board = Placement::new(300.0, [0.0, 0.0, 0.0]).place(&targets::board(200.0, 200.0, 3.0)).unwrap();
    let tiny = FluxConfig { element_mm: 0.001, ..FluxConfig::default() };
    let e = Scene::new(plate, PlateOptics::paper(&plate), board.clone(), &tiny).unwrap_err();
    assert!(e.to_string().contains("flux.element_mm"), "{e}");
    // A target reaching into the plate.
    let close = Placement::new(2.0, [0.0, 0.0, 0.0]).place(&targets::board(50.0, 50.0, 3.0)).unwrap();
    assert!(Scene::new(plate, PlateOptics::paper(&plate), close, &FluxConfig::default()).is_err());
    // A target facing away from the plate, behind a wall of its own: nothing sees the plate.
    let away = Placement::new(300.0, [0.0, 0.0, 0.0]).place(&targets::board(50.0, 50.0, 3.0)).unwrap();
    let mut flat = away.clone();
    // Keep only the back face (normal -z, away from the plate).
    flat.triangles = vec![away.triangles[2], away.triangles[3]];
    let e = Scene::new(plate, PlateOptics::paper(&plate), flat, &FluxConfig::default()).unwrap_err();
    assert!(e.to_string().contains("sees the plate"), "{e}");
}
