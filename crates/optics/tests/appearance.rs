//! The forward simulation against independent evidence: energy conservation against Eq. 3 and 4,
//! an analytic form factor for an ideal plate, a direct count of the plate area a hand hides, and
//! the explicit tracer for the blur.

#![allow(clippy::unwrap_used)]

use geometry::{Placement, Plate, targets};
use glam::{DVec2, DVec3};
use optics::{
    Appearance, AppearanceConfig, Capsule, Content, FluxConfig, Occluder, PlateOptics, Psf, Scene, TargetView,
    compute_fluxes, converging_offset, element_radiance, stray_transport, target_appearance, traced_offsets,
};

/// The target element nearest `p` among those facing +z (the front of a board facing the plate).
fn front_element(scene: &Scene, p: DVec3) -> usize {
    nearest_facing(scene, p, DVec3::Z, 0.9).unwrap()
}

/// The element of `scene` nearest `p` whose normal lies within `cos` of `n`.
fn nearest_facing(scene: &Scene, p: DVec3, n: DVec3, cos: f64) -> Option<usize> {
    let els = scene.target_elements();
    (0..els.len())
        .filter(|&k| els[k].normal.dot(n) > cos)
        .min_by(|&a, &b| (els[a].center - p).length().total_cmp(&(els[b].center - p).length()))
}

fn scene(rot: [f64; 3], size: f64, element_mm: f64) -> (Scene, AppearanceConfig) {
    let plate = Plate { size_mm: [160.0, 160.0], ..Plate::default() };
    let board = Placement::new(75.0, rot).place(&targets::board(size, size, 3.0)).unwrap();
    let flux = FluxConfig { element_mm, ..FluxConfig::default() };
    let config = AppearanceConfig { flux, idealised: false };
    (Scene::new(plate, PlateOptics::paper(&plate), board, &flux).unwrap(), config)
}

#[test]
fn light_reaching_the_target_is_the_flux_of_eq3_and_eq4() {
    let (scene, config) = scene([45.0, 0.0, 0.0], 50.0, 2.0);
    let l = element_radiance(scene.target(), scene.target_elements(), Content::Uniform(1.0));
    let flux = compute_fluxes(&scene, std::slice::from_ref(&l), &config.flux, &()).unwrap().remove(0);
    let app = target_appearance(&scene, &l, None, None, &config, &()).unwrap();
    let rc = app.converging_flux / flux.converging_sum();
    let rs = app.stray_flux / flux.stray_sum();
    assert!((rc - 1.0).abs() < 0.005 && (rs - 1.0).abs() < 0.005, "converging {rc}, stray {rs}");
    // Through a mask: only the open holes' flux.
    let open: Vec<bool> = (0..scene.holes().len()).map(|i| scene.holes().position(i).x > 0.0).collect();
    let masked = target_appearance(&scene, &l, Some(&open), None, &config, &()).unwrap();
    let expect: f64 = (0..open.len()).filter(|&i| open[i]).map(|i| flux.converging[i] as f64).sum();
    assert!((masked.converging_flux / expect - 1.0).abs() < 0.005, "{} vs {expect}", masked.converging_flux);
}

#[test]
fn an_ideal_plate_gives_the_analytic_irradiance() {
    // A board parallel to the plate, uniform radiance 1, every ray converging: the irradiance at
    // its centre is pi L F, F the form factor to the centred square plate: 4 c atan(c),
    // c = A / sqrt(1 + A^2), A = half side / distance.
    let (scene, mut config) = scene([0.0, 0.0, 0.0], 20.0, 1.0);
    config.idealised = true;
    let l = element_radiance(scene.target(), scene.target_elements(), Content::Uniform(1.0));
    let app = target_appearance(&scene, &l, None, None, &config, &()).unwrap();
    // The front face is at z = -75 + 1.5 (the board is 3 mm thick, centred at 75 mm).
    let d: f64 = 75.0 - 1.5;
    let a = 80.0 / d;
    let c = a / (1.0 + a * a).sqrt();
    let exact = 4.0 * c * c.atan();
    let got = app.converging[front_element(&scene, DVec3::new(0.0, 0.0, -d))] as f64;
    assert!((got / exact - 1.0).abs() < 0.02, "{got} vs {exact}");
    assert!(app.stray_flux == 0.0);
}

#[test]
fn a_hand_leaves_a_soft_shadow_of_the_size_the_plate_predicts() {
    // A capsule 25 mm above the centre of a board parallel to the plate.
    let (scene, mut config) = scene([0.0, 0.0, 0.0], 40.0, 1.0);
    config.idealised = true;
    let finger = Capsule { a: DVec3::new(-8.0, 0.0, -48.0), b: DVec3::new(8.0, 0.0, -48.0), radius: 8.0 };
    let hand = Occluder::new(vec![finger]);
    let l = element_radiance(scene.target(), scene.target_elements(), Content::Uniform(1.0));
    let free = target_appearance(&scene, &l, None, None, &config, &()).unwrap();
    let shadowed = target_appearance(&scene, &l, None, Some(&hand), &config, &()).unwrap();
    let k = front_element(&scene, DVec3::new(0.0, 0.0, -73.5));
    let retention = shadowed.converging[k] as f64 / free.converging[k] as f64;
    // Independent count: the cos-weighted share of the plate's holes seen from the target point
    // (0, 0, -73.5) past the capsule.
    let x = scene.target_elements()[k].center;
    let (mut seen, mut total) = (0.0, 0.0);
    for id in (0..scene.holes().len()).step_by(7) {
        let h = scene.holes().position(id);
        let hp = DVec3::new(h.x, h.y, 0.0);
        let d = hp - x;
        // cos at the target x cos at the plate / d^2 (the planes are parallel: the same cosine).
        let w = (d.z / d.length()).powi(2) / d.length_squared();
        total += w;
        if !hand.blocks(x, d) {
            seen += w;
        }
    }
    let expect = seen / total;
    assert!(retention > 0.3 && retention < 0.99, "shadowless: the shadow keeps light ({retention})");
    assert!((retention - expect).abs() < 0.03, "simulated {retention} vs counted {expect}");
}

#[test]
fn the_tracer_confirms_the_converging_offset_and_a_small_residual_blur() {
    for optics in [PlateOptics::paper(&Plate::default()), PlateOptics::physical(&Plate::default())] {
        let w = optics.pitch_mm;
        for (theta, az) in [(8.0f64, 20.0f64), (15.0, 60.0), (25.0, 135.0), (35.0, 250.0), (40.0, 300.0)] {
            let (t, a) = (theta.to_radians(), az.to_radians());
            let u = DVec3::new(t.sin() * a.cos(), t.sin() * a.sin(), -t.cos());
            let samples = traced_offsets(&optics, u, 40_000, 3);
            if samples.len() < 2000 {
                continue; // hardly any ray converges at this angle
            }
            let mean = samples.iter().map(|s| s.0).sum::<DVec2>() / samples.len() as f64;
            let predicted = converging_offset(&optics, u);
            assert!(
                (mean - predicted).length() < 0.05 * w,
                "{theta} deg: traced mean {mean:?}, predicted {predicted:?}"
            );
        }
    }
    let optics = PlateOptics::paper(&Plate::default());
    let dirs: Vec<DVec3> = [(10.0f64, 20.0f64), (20.0, 60.0), (30.0, 135.0)]
        .iter()
        .map(|&(t, a)| {
            let (t, a) = (t.to_radians(), a.to_radians());
            DVec3::new(t.sin() * a.cos(), t.sin() * a.sin(), -t.cos())
        })
        .collect();
    let residual = Psf::residual_from_tracer(&optics, &dirs, 20_000, 0.05, 42);
    assert!(residual.mean_mm.length() < 0.05 * optics.pitch_mm, "{:?}", residual.mean_mm);
    assert!(
        residual.rms_mm > 0.1 * optics.pitch_mm && residual.rms_mm < 2.0 * optics.pitch_mm,
        "rms {}",
        residual.rms_mm
    );
    assert!((residual.weights.iter().sum::<f64>() - 1.0).abs() < 1e-9);
    assert_eq!(Psf::residual_from_tracer(&optics, &dirs, 20_000, 0.05, 42), residual, "seeded");
    // Blurring conserves energy away from the borders.
    let mut img = vec![0f32; 81 * 81];
    img[40 * 81 + 40] = 1.0;
    let out = residual.apply(&img, 81, 81, 0.05);
    assert!((out.iter().map(|&v| v as f64).sum::<f64>() - 1.0).abs() < 1e-5);
}

#[test]
fn the_converging_blur_of_a_point_spans_about_a_mirror_height() {
    // At the centre of the paper's tilted board, the converging light's spread (the two layers'
    // offsets over all holes) is of the order of h tan(phi): between 0.2 and 3 mm rms.
    let rig = rig::Rig::builtin("paper-plane").unwrap();
    let placed = rig.place().unwrap();
    let flux = FluxConfig { element_mm: 8.0, ..FluxConfig::default() };
    let scene = Scene::new(rig.plate, PlateOptics::paper(&rig.plate), placed.target, &flux).unwrap();
    let dirs = [DVec3::new(0.2, 0.1, -0.97).normalize(), DVec3::new(-0.3, 0.2, -0.93).normalize()];
    let residual = Psf::residual_from_tracer(&scene.optics(), &dirs, 5000, 0.1, 1);
    let x = scene.target().aabb().unwrap().center() + DVec3::new(0.0, 0.0, 1.5);
    let psf = Psf::at_point(&scene, x, None, &residual, 37);
    assert!(psf.rms_mm > 0.2 && psf.rms_mm < 3.0, "rms {} mm", psf.rms_mm);
}

#[test]
fn stray_light_lands_where_the_tracer_and_ray_casting_put_it() {
    // One proxy point, holes across the plate: for each stray class, a ray of that class found
    // with the explicit tracer (random entry points around the hole), its real exit ray cast onto
    // the target mesh, against where the simulation deposits that class.
    let (scene, config) = scene([45.0, 0.0, 0.0], 50.0, 2.0);
    let caster = geometry::RayCaster::new(scene.target());
    let optics = scene.optics();
    let hm = optics.mirror_height_mm;
    let p = DVec3::new(3.0, -4.0, 75.0);
    let mut state = 9u64;
    let mut rnd = move || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut checked = 0;
    let mut worst: f64 = 0.0;
    let grid: Vec<DVec2> =
        (0..49).map(|i| DVec2::new(-60.0 + 20.0 * (i % 7) as f64, -60.0 + 20.0 * (i / 7) as f64)).collect();
    for h in grid {
        let landings = optics::stray_landings(&scene, h, p, &config.flux);
        let u = (DVec3::new(h.x, h.y, 0.0) - p).normalize();
        for (k, want) in [(1u32, 0u32), (0, 1), (0, 0)].iter().enumerate().map(|(i, c)| ([1usize, 2, 0][i], *c)) {
            // The tracer's plate spans z = +h .. -h here (mid-plane at 0): enter at z = +h.
            let found = (0..400).find_map(|_| {
                let at_mid = h + DVec2::new(rnd() - 0.5, rnd() - 0.5) * optics.pitch_mm;
                let entry = at_mid - DVec2::new(u.x, u.y) * (hm / -u.z);
                let t = optics::tracer::trace(&optics, entry, u);
                ((t.top_reflections % 2, t.bottom_reflections % 2) == want).then_some(t)
            });
            let Some(t) = found else { continue };
            let origin = DVec3::new(t.exit_point.x, t.exit_point.y, -hm);
            let hit = caster
                .first_hit(origin, t.exit_direction, 0.0, f64::INFINITY, None)
                .map(|x| origin + t.exit_direction * x.t);
            match (landings[k], hit) {
                (Some(a), Some(b)) => {
                    // How far the simulated landing is from the traced ray (at grazing incidence
                    // a tiny sideways difference moves the hit far along the surface).
                    let dir = t.exit_direction;
                    let off_ray = (a - origin) - dir * (a - origin).dot(dir);
                    worst = worst.max(off_ray.length());
                    assert!(off_ray.length() < 1.0, "class {want:?} at {h:?}: simulated {a:?}, traced {b:?}");
                    checked += 1;
                }
                (None, None) => {}
                // Within a pitch of the target's edge the two may disagree.
                (Some(a), None) | (None, Some(a)) => {
                    let bb = scene.target().aabb().unwrap();
                    let edge = (a.x.abs() - bb.max.x).abs().min((a.y - bb.min.y).abs()).min((a.y - bb.max.y).abs());
                    assert!(edge < 3.0, "class {want:?} at {h:?}: only one of simulation and tracer hits ({a:?})");
                }
            }
        }
    }
    println!("{checked} stray landings checked, worst distance {worst:.2} mm");
    assert!(checked >= 20, "{checked}");
}

#[test]
fn rendering_keeps_values_and_covers_the_target() {
    let (scene, config) = scene([45.0, 0.0, 0.0], 50.0, 2.0);
    let view = TargetView::of(scene.target(), 96);
    let ones = vec![1.0f32; scene.target_elements().len()];
    let img = Appearance::render(&scene, &ones, &view, config.flux.element_mm, None);
    let covered: Vec<f32> = img.pixels.iter().zip(&img.covered).filter(|(_, c)| **c).map(|(p, _)| *p).collect();
    // The tilted board fills its own bounding box seen along the plate normal.
    assert!(covered.len() as f64 > 0.95 * (view.width * view.height) as f64);
    assert!(covered.iter().all(|&v| (v - 1.0).abs() < 1e-5), "a uniform field renders uniform");
    // A field linear in x renders linear in x (the tent average is unbiased inside the board).
    let lin: Vec<f32> = scene.target_elements().iter().map(|e| e.center.x as f32).collect();
    let img = Appearance::render(&scene, &lin, &view, config.flux.element_mm, None);
    let row = view.height / 2;
    for px in (10..view.width - 10).step_by(10) {
        let x = view.center(px, row).x as f32;
        assert!((img.pixels[row * view.width + px] - x).abs() < 1.0, "{} vs {x}", img.pixels[row * view.width + px]);
    }
}

#[test]
fn surface_images_follow_the_uvs() {
    let (scene, config) = scene([45.0, 0.0, 0.0], 50.0, 2.0);
    // Per element: its surface coordinate u (and v), rendered back in surface coordinates.
    let uv = optics::surface_uv(scene.target(), scene.target_elements());
    let us: Vec<f32> = uv.iter().map(|p| p.0 as f32).collect();
    let vs: Vec<f32> = uv.iter().map(|p| p.1 as f32).collect();
    let size = 64;
    let iu = Appearance::render_surface(&scene, &us, size, config.flux.element_mm);
    let iv = Appearance::render_surface(&scene, &vs, size, config.flux.element_mm);
    assert_eq!(iu.pixels.len(), size * size);
    assert!(iu.covered.iter().all(|c| *c), "the board's front face fills its UV square");
    // Inside (away from the tent's reach of the edges), the image reproduces the coordinates.
    for j in (8..size - 8).step_by(7) {
        for i in (8..size - 8).step_by(7) {
            let (u, v) = ((i as f32 + 0.5) / size as f32, 1.0 - (j as f32 + 0.5) / size as f32);
            let (gu, gv) = (iu.pixels[j * size + i], iv.pixels[j * size + i]);
            assert!((gu - u).abs() < 0.01 && (gv - v).abs() < 0.01, "({i}, {j}): ({gu}, {gv}) vs ({u}, {v})");
        }
    }
}

/// A target side of uniform radiance and no occluder.
struct Uniform(f32);
impl optics::TargetSide for Uniform {
    fn target_radiance(&self, _p: DVec3) -> f32 {
        self.0
    }
    fn occluder(&self) -> Option<&Occluder> {
        None
    }
    fn occluder_radiance(&self, _c: usize, _p: DVec3, _n: DVec3) -> f32 {
        0.0
    }
}

#[test]
fn the_plate_run_backward_matches_the_forward_simulation_by_mirror_symmetry() {
    // Uniform radiance on the proxy lights the target exactly as uniform radiance on the target
    // lights the proxy (the rig is plane-symmetric). The forward deposit and the backward gather
    // share no code beyond Eq. 2, so their agreement checks both.
    let (scene, config) = scene([30.0, 0.0, 0.0], 50.0, 2.0);
    let l = element_radiance(scene.target(), scene.target_elements(), Content::Uniform(1.0));
    let app = target_appearance(&scene, &l, None, None, &config, &()).unwrap();
    let centre = scene.target().aabb().unwrap().center();
    let ids: Vec<usize> = (0..scene.target_elements().len())
        .filter(|&k| {
            let e = &scene.target_elements()[k];
            e.normal.z > 0.5 && (e.center - centre).length() < 14.0
        })
        .collect();
    assert!(ids.len() > 50);
    let points: Vec<optics::ProxyPoint> = ids
        .iter()
        .map(|&k| {
            let e = scene.proxy_element(k);
            optics::ProxyPoint { position: e.center, normal: e.normal }
        })
        .collect();
    for stray in [false, true] {
        let gather = optics::GatherConfig { plate_samples: 48, stray, ..Default::default() };
        let back = optics::gather_on_proxy(&scene, &points, &Uniform(1.0), None, &gather, &()).unwrap();
        let mean_back = back.iter().map(|v| *v as f64).sum::<f64>() / back.len() as f64;
        let fwd: Vec<f64> =
            ids.iter().map(|&k| app.converging[k] as f64 + if stray { app.stray[k] as f64 } else { 0.0 }).collect();
        let mean_fwd = fwd.iter().sum::<f64>() / fwd.len() as f64;
        println!("stray {stray}: backward {mean_back}, forward {mean_fwd}");
        assert!((mean_back / mean_fwd - 1.0).abs() < 0.02, "stray {stray}: backward {mean_back}, forward {mean_fwd}");
    }
}

#[test]
fn a_ray_meets_a_capsule_where_marching_along_it_does() {
    let occ = Occluder::new(vec![
        Capsule { a: DVec3::new(0.0, 0.0, -50.0), b: DVec3::new(30.0, 10.0, -40.0), radius: 8.0 },
        Capsule { a: DVec3::new(-20.0, 5.0, -45.0), b: DVec3::new(-20.0, 5.0, -45.0), radius: 6.0 },
    ]);
    let mut hits = 0;
    for i in 0..400 {
        let f = i as f64;
        let o = DVec3::new((f * 0.37).sin() * 40.0, (f * 0.71).cos() * 30.0, 0.0);
        let target = DVec3::new((f * 1.3).sin() * 30.0, (f * 0.23).cos() * 20.0, -60.0);
        let u = (target - o).normalize();
        let t_max = (target - o).length();
        // March in 0.01 mm steps, with the segment test, to the first blocked point.
        let mut marched = None;
        let mut t = 0.0;
        while t < t_max {
            if occ.blocks(o, u * t) {
                marched = Some(t);
                break;
            }
            t += 0.01;
        }
        let got = occ.first_hit(o, u, t_max).map(|h| h.1);
        match (got, marched) {
            (Some(a), Some(b)) => {
                hits += 1;
                assert!((a - b).abs() < 0.02, "ray {i}: {a} vs marched {b}");
                let (c, t, n) = occ.first_hit(o, u, t_max).unwrap();
                let p = o + u * t;
                let cap = occ.capsules()[c];
                assert!((n.length() - 1.0).abs() < 1e-9 && n.dot(u) < 0.0, "outward normal, facing the ray");
                assert!(((p - cap.a - (cap.b - cap.a) * cap.axis_param(p)).length() - cap.radius).abs() < 1e-6);
            }
            (None, None) => {}
            (a, b) => panic!("ray {i}: hit {a:?}, marched {b:?}"),
        }
    }
    assert!(hits > 40, "{hits} rays hit");
}

#[test]
fn the_gnomonic_box_holds_every_ray_that_meets_the_occluder() {
    let occ = Occluder::new(vec![
        Capsule { a: DVec3::new(0.0, 0.0, -250.0), b: DVec3::new(40.0, 30.0, -200.0), radius: 8.0 },
        Capsule { a: DVec3::new(30.0, 60.0, -180.0), b: DVec3::new(70.0, 80.0, -150.0), radius: 25.0 },
        Capsule { a: DVec3::new(-20.0, 5.0, -240.0), b: DVec3::new(-20.0, 5.0, -240.0), radius: 6.0 },
    ]);
    let (mut hits, mut outside) = (0, 0);
    for i in 0..200 {
        let f = i as f64;
        let h = DVec2::new((f * 0.37).sin() * 240.0, (f * 0.71).cos() * 240.0);
        let b = occ.gnomonic_box(h).unwrap();
        for j in 0..200 {
            let g = f64::from(j);
            let end = DVec3::new((g * 1.3).sin() * 300.0, (g * 0.23).cos() * 300.0, -260.0);
            let h3 = DVec3::new(h.x, h.y, 0.0);
            let dir = (DVec2::new(end.x, end.y) - h) / 260.0;
            if occ.blocks(h3, end - h3) {
                hits += 1;
                assert!(b.may_hit(dir), "h {h:?}, ray to {end:?} meets the occluder outside its box");
            } else if !b.may_hit(dir) {
                outside += 1;
            }
            // From a start 3 mm away, in the same direction.
            let o = h3 + DVec3::new(2.0, -2.2, 0.0);
            if occ.blocks(o, DVec3::new(dir.x, dir.y, -1.0) * 260.0) {
                assert!(b.may_hit_from(dir, 3.0), "offset start");
            }
        }
    }
    assert!(hits > 200, "{hits} rays meet the occluder");
    assert!(outside > 10_000, "the box rejects many rays ({outside} of 40000)");
}

#[test]
fn the_grouped_stray_transport_adds_up_to_the_stray_of_each_group_lit_alone() {
    let (scene, config) = scene([45.0, 0.0, 0.0], 50.0, 4.0);
    let ne = scene.target_elements().len();
    let l = element_radiance(scene.target(), scene.target_elements(), Content::Uniform(1.0));
    // Two groups: elements left and right of x = 0; the back faces left out.
    let group: Vec<u32> = scene
        .target_elements()
        .iter()
        .map(|e| if e.normal.z < 0.0 { u32::MAX } else { u32::from(e.center.x > 0.0) })
        .collect();
    let s = stray_transport(&scene, &l, &group, 2, None, &config, &()).unwrap();
    assert_eq!(s.len(), 2 * ne);
    for g in 0..2u32 {
        // The same light, run alone through the forward simulation.
        let alone: Vec<f32> = l.iter().zip(&group).map(|(v, k)| if *k == g { *v } else { 0.0 }).collect();
        let app = target_appearance(&scene, &alone, None, None, &config, &()).unwrap();
        let row = &s[g as usize * ne..(g as usize + 1) * ne];
        let (mut num, mut den) = (0.0f64, 0.0f64);
        for (a, b) in row.iter().zip(&app.stray) {
            num += ((a - b) as f64).powi(2);
            den += (*b as f64).powi(2);
        }
        assert!(den > 0.0 && (num / den).sqrt() < 1e-4, "group {g}: relative difference {}", (num / den).sqrt());
    }
    // Bad groups are refused.
    assert!(stray_transport(&scene, &l, &group[1..], 2, None, &config, &()).is_err());
    assert!(stray_transport(&scene, &l, &group, 1, None, &config, &()).is_err());
}

/// The board of [`scene`] with its front face cut by an interior vertex 0.05 mm off its
/// diagonal: one sliver triangle along the diagonal, 0.05 mm wide, whose elements have a
/// fortieth of a 2 mm square's area or less (the mesh stays closed: no vertex on an edge).
fn sliver_board(size: f64) -> geometry::Mesh {
    let mut m = targets::board(size, size, 3.0);
    let p = m.positions.len() as u32;
    let off = 0.05 / std::f64::consts::SQRT_2;
    m.positions.push(DVec3::new(-off, off, 1.5));
    if let Some(uvs) = m.uvs.as_mut() {
        uvs.push(DVec2::new(0.5 - off / size, 0.5 + off / size));
    }
    // The front face (+z, corners 4 5 6 7): [4, 5, 6] kept, [4, 6, 7] split around the vertex.
    m.triangles.retain(|t| *t != [4, 6, 7]);
    m.triangles.extend([[4, 6, p], [6, 7, p], [7, 4, p]]);
    m
}

#[test]
fn stray_irradiance_does_not_depend_on_how_the_target_is_meshed() {
    // Stray light lands wherever its ray meets the target and is handed to the nearest
    // element; a sliver element collects the light of the surface around its centre, so its
    // irradiance must be that flux over the surface it collects from, not over its own tiny
    // area. The same board meshed two ways must show the same stray light at the same place.
    let (plain, config) = scene([45.0, 0.0, 0.0], 50.0, 2.0);
    let plate = plain.plate();
    let board = Placement::new(75.0, [45.0, 0.0, 0.0]).place(&sliver_board(50.0)).unwrap();
    let cut = Scene::new(plate, PlateOptics::paper(&plate), board, &config.flux).unwrap();
    assert!(cut.watertight());
    let stray = |scene: &Scene| {
        let l = element_radiance(scene.target(), scene.target_elements(), Content::Uniform(1.0));
        target_appearance(scene, &l, None, None, &config, &()).unwrap()
    };
    let (a, b) = (stray(&plain), stray(&cut));
    // Energy is the same either way.
    assert!((b.stray_flux / a.stray_flux - 1.0).abs() < 0.01, "{} vs {}", b.stray_flux, a.stray_flux);
    let sliver = cut.target().triangles.len() as u32 - 3;
    let front_n = cut.target().cross(sliver as usize).normalize();
    let mut ratios = Vec::new();
    let mut sliver_ratios = Vec::new();
    for (k, e) in cut.target_elements().iter().enumerate() {
        // The front face, within 20 mm of its centre (its rim takes light from the side faces).
        let local = (e.center - cut.target().aabb().unwrap().center()).length();
        if e.normal.dot(front_n) < 0.99 || local > 20.0 {
            continue;
        }
        let front = nearest_facing(&plain, e.center, e.normal, 0.99);
        let Some(j) = front else { continue };
        let (vb, va) = (f64::from(b.stray[k]), f64::from(a.stray[j]));
        if va <= 0.0 {
            continue;
        }
        if e.triangle == sliver {
            sliver_ratios.push(vb / va);
        } else {
            ratios.push(vb / va);
        }
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    assert!(sliver_ratios.len() >= 10 && ratios.len() > 100, "{} sliver, {} other", sliver_ratios.len(), ratios.len());
    let (ms, mo) = (median(&mut sliver_ratios), median(&mut ratios));
    let worst = sliver_ratios.iter().copied().fold(0.0f64, f64::max);
    assert!((mo - 1.0).abs() < 0.1, "the rest of the face: median ratio {mo}");
    assert!((0.5..2.0).contains(&ms) && worst < 4.0, "the sliver's elements: median ratio {ms}, largest {worst}");
}
