//! The simulated rig against independent evidence: the inverse-square and cosine laws, the plane
//! symmetry of projector and mirrored projector, and the paper's qualitative findings.

#![allow(clippy::unwrap_used)]

use geometry::{Element, Mesh};
use glam::{DVec2, DVec3};
use optics::{FluxConfig, PlateOptics, Scene};
use simrig::{HandPose, Pinhole, Projector, ProjectorImage, SimRig};

#[test]
fn pinhole_projects_and_casts_rays_consistently() {
    let p = Pinhole::looking_at(DVec3::new(10.0, -300.0, 200.0), DVec3::new(0.0, 0.0, 300.0), DVec3::Z, 1366, 768, 0.7)
        .unwrap();
    for (u, v) in [(0.5, 0.5), (10.0, 700.0), (1300.0, 20.0)] {
        let d = p.ray(DVec2::new(u, v));
        let back = p.project(p.position + d * 123.0).unwrap();
        assert!((back - DVec2::new(u, v)).length() < 1e-6);
    }
    assert!(p.project(p.position - p.forward()).is_none(), "behind the pinhole");
    let m = p.mirrored();
    let x = DVec3::new(5.0, 7.0, 280.0);
    let px = p.project(x).unwrap();
    let mx = m.project(DVec3::new(x.x, x.y, -x.z)).unwrap();
    assert!((px - mx).length() < 1e-9, "the mirrored pinhole sees the mirrored point at the same pixel");
}

fn facing(p: DVec3, toward: DVec3) -> Element {
    Element { center: p, normal: (toward - p).normalize(), area: 1.0, uv: None, triangle: 0 }
}

#[test]
fn projector_light_follows_the_inverse_square_and_cosine_laws() {
    let proj = Projector::new(DVec3::new(0.0, 0.0, 1000.0), DVec3::ZERO).unwrap();
    let empty = Mesh::new(
        vec![DVec3::new(1e4, 1e4, 1e4), DVec3::new(1e4 + 1.0, 1e4, 1e4), DVec3::new(1e4, 1e4 + 1.0, 1e4)],
        vec![[0, 1, 2]],
    );
    let white = ProjectorImage::uniform(1, 1, 1.0);
    let near = facing(DVec3::new(0.0, 0.0, 500.0), proj.pinhole.position);
    let far = facing(DVec3::new(0.0, 0.0, 0.0), proj.pinhole.position);
    let mut tilted = far;
    tilted.normal = DVec3::new(0.0, 60f64.to_radians().sin(), 60f64.to_radians().cos());
    let e = proj.irradiance(&empty, &[near, far, tilted], &white, &|_, _| false);
    assert!((e[0] / e[1] - 4.0).abs() < 1e-9, "half the distance, four times the light");
    assert!((e[2] / e[1] - 0.5).abs() < 1e-9, "60 deg tilt, half the light");
    // Gamma and black level.
    assert!((proj.response(0.0) - 0.002).abs() < 1e-12 && (proj.response(1.0) - 1.0).abs() < 1e-12);
    assert!((proj.response(0.5) - (0.002 + 0.998 * 0.5f64.powf(2.2))).abs() < 1e-12);
    // Blocked light.
    let blocked = proj.irradiance(&empty, &[far], &white, &|_, _| true);
    assert_eq!(blocked[0], 0.0);
}

fn paper_rig(flux: &FluxConfig) -> Scene {
    let rig = rig::Rig::builtin("paper-plane").unwrap();
    let placed = rig.place().unwrap();
    Scene::new(rig.plate, PlateOptics::paper(&rig.plate), placed.target, flux).unwrap()
}

#[test]
fn table1_and_the_hand_reproduce_the_papers_findings() {
    // Coarse (4 mm elements, nodes every 8th hole) to keep the test quick; `shadowless simulate`
    // runs at the paper's resolution.
    let flux = FluxConfig { element_mm: 4.0, node_stride: 8, ..FluxConfig::default() };
    let scene = paper_rig(&flux);
    let sim = SimRig::new(&scene, flux, &()).unwrap();
    let (_, [normal, no_mask, mask]) = sim.table1(&()).unwrap();
    println!("table1: normal {normal:?}\n        no mask {no_mask:?}\n        mask {mask:?}");
    assert!((normal.peak_luminance - 1.0).abs() < 0.1, "normal white is the unit");
    // The paper's ordering: the plate passes a fraction of the light, the mask less still, and
    // the mask buys contrast back.
    assert!(no_mask.peak_luminance < 0.5 * normal.peak_luminance && mask.peak_luminance < no_mask.peak_luminance);
    assert!(mask.ansi_contrast > no_mask.ansi_contrast && normal.ansi_contrast > mask.ansi_contrast);

    let hand = sim.hand_at_centre(HandPose::Touching);
    let (_, _, region, [rn, rs, rm]) = sim.hand(&hand, &()).unwrap();
    println!(
        "hand: shadow region {:.0} mm^2; retention normal {:.3}, no mask {:.3}, mask {:.3}",
        rn.region_mm2, rn.retention, rs.retention, rm.retention
    );
    assert!(region.iter().filter(|r| **r).count() > 10, "the hand casts a shadow in normal projection");
    assert!(rn.retention < 0.01, "normal projection: a hard, black shadow");
    assert!(rs.retention > 0.5, "shadowless: most of the light stays");
    assert!(rm.retention > 0.3);
    // Compensated: the shadow's light raised within the headroom of one gain, the rest unchanged.
    let without = sim.hand(&hand, &()).unwrap().1;
    let (_, row) = sim.compensate_shadow(&hand, &without.mask, &region, &()).unwrap();
    println!("compensated: {row:?}");
    assert!(row.open_loop_retention > rm.retention + 0.1, "{row:?}");
    // The target: at least 0.95 of the light kept in the shadow, the rest within 2 %
    // (0.975 and +0.3 % on this coarse simulation, 0.976 at the experiment's settings).
    assert!(row.retention >= 0.95 && row.rest_change.abs() < 0.02, "{row:?}");
    assert!(row.gain > 0.2 && row.gain < 1.0);
}

/// The paper rig's IR side with a half-resolution camera (360 x 270) and a coarse plate gather.
fn small_ir(scene: &Scene) -> simrig::IrRig<'_> {
    let gather = optics::GatherConfig { plate_samples: 16, ..Default::default() };
    let mut ir = simrig::IrRig::new(scene, gather).unwrap();
    let p = ir.camera.pinhole;
    let camera = simrig::IrCamera {
        pinhole: Pinhole {
            width: 360,
            height: 270,
            fx: p.fx / 2.0,
            fy: p.fy / 2.0,
            cx: p.cx / 2.0,
            cy: p.cy / 2.0,
            ..p
        },
        ..ir.camera
    };
    ir = simrig::IrRig::with(scene, camera, ir.leds.clone(), ir.materials, gather).unwrap();
    ir
}

#[test]
fn ir_frames_show_a_touch_sharply_and_a_hover_blurred() {
    let scene = paper_rig(&FluxConfig { element_mm: 4.0, ..FluxConfig::default() });
    let mut ir = small_ir(&scene);
    assert!(ir.pixels_on_proxy() > 20_000, "the camera sees the proxy");
    let background = ir.radiance(None, &()).unwrap();
    ir.auto_exposure(&background, 200.0);
    let c = scene.target().aabb().unwrap().center();
    let touch = simrig::two_fingers(&scene, c.x, c.y, HandPose::Touching).unwrap();
    let hover = simrig::two_fingers(&scene, c.x, c.y, HandPose::Hovering(10.0)).unwrap();
    let (ft, rt) = ir.frame(Some(&touch), 7, &()).unwrap();
    let (fh, rh) = ir.frame(Some(&hover), 7, &()).unwrap();
    assert_eq!(ft.truth.len(), 2);
    for (k, (t, h)) in ft.truth.iter().zip(&fh.truth).enumerate() {
        assert!(t.touching && !h.touching);
        // The truth is the contact and its mirror, projected by the camera.
        assert!((t.proxy_mm - DVec3::new(t.target_mm.x, t.target_mm.y, -t.target_mm.z)).length() < 1e-9);
        let px = t.pixel.expect("the camera sees the touched point");
        assert!((ir.camera.pinhole.project(t.proxy_mm).unwrap() - px).length() < 1e-9);
        // The finger is where the truth says: the frame there is much darker than without a hand.
        let i = px.y as usize * ft.width + px.x as usize;
        assert!(rt[i] < 0.8 * background[i], "finger {k}: {} vs background {}", rt[i], background[i]);
        // Sharper at the contact when touching: the largest gradient within a finger's radius.
        let st = simrig::edge_sharpness(&rt, ft.width, px, 10.0);
        let sh = simrig::edge_sharpness(&rh, fh.width, px, 10.0);
        println!("finger {k}: sharpness touch {st:.3e}, hover {sh:.3e}, ratio {:.2}", st / sh);
        assert!(st > 1.2 * sh, "finger {k}: touch {st} vs hover {sh}");
    }
    // The 8-bit frames are exposed, not saturated: the background reaches about 200 DN.
    let max = *ft.pixels.iter().max().unwrap();
    assert!((150..=255).contains(&max), "{max}");
}

#[test]
fn the_same_seed_gives_the_same_ir_frame() {
    let scene = paper_rig(&FluxConfig { element_mm: 4.0, ..FluxConfig::default() });
    let ir = small_ir(&scene);
    let a = ir.radiance(None, &()).unwrap();
    let b = ir.radiance(None, &()).unwrap();
    assert_eq!(a, b, "the plate sampling is seeded");
    assert_eq!(ir.expose(&a, 3), ir.expose(&a, 3));
    assert_ne!(ir.expose(&a, 3), ir.expose(&a, 4), "another seed, other noise");
}

/// Over the interior edges of `mesh`: the fraction where the shading normal jumps by more than
/// 1 deg from one face to the other (at the edge's midpoint), and the largest jump (deg).
fn shading_jumps(mesh: &Mesh, crease_deg: f64) -> (f64, f64) {
    let normals = geometry::SmoothNormals::new(mesh, crease_deg.to_radians());
    let mut faces_of = std::collections::HashMap::<(u32, u32), Vec<usize>>::new();
    for (t, tri) in mesh.triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            faces_of.entry((a.min(b), a.max(b))).or_default().push(t);
        }
    }
    let (mut edges, mut jumps, mut largest) = (0usize, 0usize, 0f64);
    for ((a, b), faces) in &faces_of {
        let [f, g] = faces[..] else { continue };
        let m = (mesh.positions[*a as usize] + mesh.positions[*b as usize]) * 0.5;
        let angle = normals.at(mesh, f, m).angle_between(normals.at(mesh, g, m)).to_degrees();
        edges += 1;
        if angle > 1.0 {
            jumps += 1;
        }
        largest = largest.max(angle);
    }
    (jumps as f64 / edges.max(1) as f64, largest)
}

#[test]
fn the_bunny_shades_smooth_and_a_box_keeps_its_edges() {
    // The IR background shades the target and the proxy with these normals. A tessellated
    // smooth object must not show its facets, or the detector sees their steps as the proxy's
    // own edges, which a hand's shadow changes: on the simulated bunny's ears, such a step
    // was reported as a touch 18 mm from the finger. The 3674-face bunny's neighbouring faces
    // meet at up to 120 deg (thin ears, slivers), so no crease under 90 deg makes it wholly
    // smooth; 30 deg left its shading stepped at a quarter of its edges, 45 deg at an eighth.
    let bunny = rig::Rig::builtin("paper-bunny").unwrap().target_mesh().unwrap();
    let (fraction, _) = shading_jumps(&bunny, simrig::SHADING_CREASE_DEG);
    assert!(fraction < 0.1, "the bunny's shading jumps at {:.1} % of its edges", fraction * 100.0);
    // A box's 90 deg edges stay sharp.
    let p = [0.0, 10.0];
    let positions: Vec<DVec3> = (0..8).map(|i| DVec3::new(p[i & 1], p[(i >> 1) & 1], p[(i >> 2) & 1])).collect();
    let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
    let triangles = quads.iter().flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]).collect();
    let (_, largest) = shading_jumps(&Mesh::new(positions, triangles), simrig::SHADING_CREASE_DEG);
    assert!((largest - 90.0).abs() < 1e-6, "the box's edges jump {largest} deg");
}

#[test]
fn two_fingers_sit_across_the_arm_whichever_way_it_comes() {
    let scene = paper_rig(&FluxConfig { element_mm: 8.0, ..FluxConfig::default() });
    let c = scene.target().aabb().unwrap().center();
    let plain = simrig::two_fingers(&scene, c.x, c.y, HandPose::Touching).unwrap();
    let from_y = simrig::two_fingers_from(&scene, c.x, c.y, -DVec3::Y, HandPose::Touching).unwrap();
    assert_eq!(plain, from_y);
    for deg in [30.0f64, 90.0, -120.0] {
        let back = DVec3::new(deg.to_radians().sin(), -deg.to_radians().cos(), 0.0);
        let hand = simrig::two_fingers_from(&scene, c.x, c.y, back, HandPose::Touching).unwrap();
        let d = hand.contacts[1] - hand.contacts[0];
        let flat = DVec2::new(d.x, d.y);
        assert!((flat.length() - 22.0).abs() < 1e-9, "{deg} deg: {flat}");
        assert!(flat.dot(DVec2::new(back.x, back.y)).abs() < 1e-9, "{deg} deg: not across the arm");
        // The index finger keeps its side of the arm, as from -y (where it is at -x).
        assert!(DVec2::new(back.x, back.y).perp_dot(flat) > 0.0, "{deg} deg: fingers swapped");
    }
}

#[test]
fn a_rig_files_ir_camera_stands_where_it_says_and_sees_what_it_aims_at() {
    let rig = rig::Rig::builtin("bunny-ears").unwrap();
    let spec = rig.ir_camera.unwrap();
    let cam = simrig::IrCamera::posed(&spec).unwrap();
    let pin = cam.pinhole;
    assert_eq!((pin.width, pin.height), (720, 540));
    assert!((pin.position - DVec3::from_array(spec.position_mm)).length() < 1e-9);
    // The aimed-at point lands on the image centre; a point at the edge of the field of view
    // on the image's side.
    let at = DVec3::from_array(spec.look_at_mm);
    let centre = pin.project(at).unwrap();
    assert!((centre - DVec2::new(360.0, 270.0)).length() < 1e-6, "{centre:?}");
    let d = (at - pin.position).length();
    let right = pin.ray(DVec2::new(720.0, 270.0));
    let half = right.angle_between(pin.forward());
    assert!((half - 0.5 * spec.hfov_deg.to_radians()).abs() < 1e-9, "half field {half}");
    // Up in the image is +z, away from the plate: a point beyond the aim projects above the
    // centre (row 0 is the top).
    let above = pin.project(at + DVec3::Z * 0.05 * d).unwrap();
    assert!(above.y < centre.y, "{above:?}");
    // The rig's scene through that camera: the proxy (its ears and head) fills much of the frame.
    let flux = FluxConfig { element_mm: 8.0, ..FluxConfig::default() };
    let placed = rig.place().unwrap();
    let scene = Scene::new(rig.plate, PlateOptics::paper(&rig.plate), placed.target, &flux).unwrap();
    let gather = optics::GatherConfig { plate_samples: 4, ..Default::default() };
    let ir = simrig::IrRig::with_camera(&scene, Some(&spec), gather).unwrap();
    assert_eq!(ir.camera.pinhole, pin);
    assert!(ir.pixels_on_proxy() > 720 * 540 / 5, "{} pixels see the proxy", ir.pixels_on_proxy());
    // A camera at its own aim point is refused with the field named.
    let bad = rig::IrCameraSpec { look_at_mm: spec.position_mm, ..spec };
    let e = simrig::IrCamera::posed(&bad).unwrap_err().to_string();
    assert!(e.contains("ir_camera.look_at_mm"), "{e}");
    // One aimed away from the proxy sees none of it: refused, not a run of black frames.
    let away = rig::IrCameraSpec { look_at_mm: [spec.position_mm[0], spec.position_mm[1] - 100.0, 30.0], ..spec };
    let e = simrig::IrRig::with_camera(&scene, Some(&away), gather).err().unwrap().to_string();
    assert!(e.contains("sees none of the proxy"), "{e}");
    // The rig's LEDs light the frame: the radiance is linear in their power (the same bars at
    // twice the power give twice the radiance at every pixel), and one bar alone lights less.
    let gather = optics::GatherConfig { plate_samples: 2, ..Default::default() };
    let base = simrig::IrRig::for_rig(&scene, &rig, gather).unwrap().radiance(None, &()).unwrap();
    let mut brighter = rig.clone();
    let mut spec = brighter.ir_leds.clone().expect("the built-in rig states its LEDs");
    spec.bar.iter_mut().for_each(|b| b.power = 2.0);
    brighter.ir_leds = Some(spec.clone());
    let twice = simrig::IrRig::for_rig(&scene, &brighter, gather).unwrap().radiance(None, &()).unwrap();
    let lit: Vec<usize> = (0..base.len()).filter(|&i| base[i] > 0.0).collect();
    assert!(lit.len() > 720 * 540 / 10);
    assert!(lit.iter().all(|&i| (twice[i] / base[i] - 2.0).abs() < 1e-4), "radiance is linear in the LEDs' power");
    spec.bar.truncate(1);
    brighter.ir_leds = Some(spec);
    let one = simrig::IrRig::for_rig(&scene, &brighter, gather).unwrap().radiance(None, &()).unwrap();
    let (sum_one, sum_base) = (one.iter().sum::<f32>(), base.iter().sum::<f32>());
    assert!(
        sum_one > 0.0 && sum_one < sum_base,
        "one bar at twice the power, half the light of the four, lights less: {sum_one} against {sum_base}"
    );
}

/// The bunny's IR side through a 240 x 180 default camera with a coarse gather.
fn small_bunny_ir(scene: &Scene) -> simrig::IrRig<'_> {
    let gather = optics::GatherConfig { plate_samples: 6, ..Default::default() };
    let ir = simrig::IrRig::new(scene, gather).unwrap();
    let p = ir.camera.pinhole;
    let s = 3.0;
    let pinhole = Pinhole { width: 240, height: 180, fx: p.fx / s, fy: p.fy / s, cx: p.cx / s, cy: p.cy / s, ..p };
    simrig::IrRig::with(scene, simrig::IrCamera { pinhole, ..ir.camera }, ir.leds.clone(), ir.materials, gather)
        .unwrap()
}

#[test]
fn a_frame_near_a_contact_is_the_whole_frame_there() {
    // The touch map's shortcut (`radiance_near`: the LEDs the hand blocks subtracted from the
    // lit target without a hand, only near the contact) against the frame computed whole, on
    // the bunny, whose self-shadowing takes the target's own shadow test.
    let flux = FluxConfig { element_mm: 8.0, ..FluxConfig::default() };
    let (_, scene) = simrig::prepare_scene("paper-bunny", None, &flux).unwrap();
    let ir = small_bunny_ir(&scene);
    let base = ir.lit_base();
    // A contact the camera sees: the proxy point at the middle pixel of what it sees.
    let map = ir.surface_map();
    let seen: Vec<usize> = (0..map.len()).filter(|&i| map[i].is_some()).collect();
    let (p, _) = map[seen[seen.len() / 2]].unwrap();
    let (at, n) = simrig::surface_under(&scene, p.x, p.y).unwrap();
    let (touching, _) = simrig::clear_pose(&scene, at, n).expect("a clear pose there");
    let full = ir.radiance(Some(&touching), &()).unwrap();
    let near = ir.pixels_near(at, 25.0);
    assert!(near.len() > 200, "{} pixels", near.len());
    let peak = near.iter().map(|&i| full[i]).fold(0f32, f32::max);
    // With the whole target in reach, the same values.
    let whole = ir.radiance_near(&base, &touching, at, 1e4, &near).unwrap();
    let worst = near.iter().zip(&whole).map(|(&i, v)| (full[i] - v).abs()).fold(0f32, f32::max);
    assert!(worst < 1e-4 * peak, "whole: worst {worst} of {peak}");
    // With the shadow taken within 45 mm only: within 2 % of the brightest pixel near the
    // contact (the farther shadow reaches these pixels only as stray light).
    let local = ir.radiance_near(&base, &touching, at, 45.0, &near).unwrap();
    let worst = near.iter().zip(&local).map(|(&i, v)| (full[i] - v).abs()).fold(0f32, f32::max);
    println!("local: worst {worst:.3e} of {peak:.3e} ({:.2} %)", 100.0 * worst / peak);
    assert!(worst < 0.02 * peak, "local: worst {worst} of {peak}");
    // The hand changes these pixels (the test is not of a frame without it).
    let background = ir.radiance(None, &()).unwrap();
    let change = near.iter().map(|&i| (full[i] - background[i]).abs()).fold(0f32, f32::max);
    println!("the hand's change near the contact: {change:.3e}");
    assert!(change > 0.05 * peak, "the hand changes the frame near the contact: {change} of {peak}");
    assert!(worst < 0.05 * change, "the shortcut's error is small beside the hand's change: {worst} of {change}");
    // The map's far look (45 and 70 mm: `studies::FAR_LOOK_MM` and `FAR_SHADOW_MM`): the
    // pixels within 45 mm across the plate at any depth, ascending as the map's lookups need,
    // with the shadow taken within 70 mm. Judged where the sphere above does not reach, and
    // only where the hand changes the frame there.
    let far = ir.pixels_across(at, 45.0);
    assert!(far.windows(2).all(|w| w[0] < w[1]), "ascending");
    let beyond: Vec<usize> = far.iter().copied().filter(|i| near.binary_search(i).is_err()).collect();
    assert!(beyond.len() > 200, "{} pixels beyond the sphere", beyond.len());
    let wide = ir.radiance_near(&base, &touching, at, 70.0, &beyond).unwrap();
    let peak = beyond.iter().map(|&i| full[i]).fold(0f32, f32::max);
    let worst = beyond.iter().zip(&wide).map(|(&i, v)| (full[i] - v).abs()).fold(0f32, f32::max);
    let change = beyond.iter().map(|&i| (full[i] - background[i]).abs()).fold(0f32, f32::max);
    println!("far look: worst {worst:.3e} of {peak:.3e}, the hand's change there {change:.3e}");
    assert!(change > 0.02 * peak, "the hand changes the far look's pixels: {change} of {peak}");
    assert!(worst < 0.05 * change, "far look: worst {worst} against the hand's change {change}");
}

#[test]
fn a_clear_event_poses_the_hand_as_the_touch_map_does() {
    // A script event with `clear = true` gets the hand the touch studies (and the touch map)
    // pose at the point, touching and hovering, though the arm's own direction would be clear
    // too; without it, that arm's hand.
    let flux = FluxConfig { element_mm: 8.0, ..FluxConfig::default() };
    let (_, scene) = simrig::prepare_scene("paper-bunny", None, &flux).unwrap();
    // The first point of a 10 mm grid, facing the plate, that has a clear pose.
    let (at, (touching, hovering)) = geometry::surface_grid(scene.target(), 10.0)
        .into_iter()
        .filter(|(_, n, _)| n.z > 0.7)
        .find_map(|(p, n, _)| simrig::clear_pose(&scene, p, n).map(|h| (p, h)))
        .expect("a clear pose on the bunny");
    let c = at;
    assert_eq!(simrig::surface_under(&scene, c.x, c.y).map(|s| s.0), Some(at));
    let event = |pose, clear| simrig::HandEvent {
        start_s: 1.0,
        end_s: 2.0,
        at_mm: [c.x, c.y],
        pose,
        hover_mm: 10.0,
        fingers: 1,
        to_mm: None,
        clear,
    };
    let touch = simrig::script::hand_of(&scene, &event(simrig::ScriptPose::Touch, true)).unwrap();
    let hover = simrig::script::hand_of(&scene, &event(simrig::ScriptPose::Hover, true)).unwrap();
    assert_eq!(touch, touching);
    assert_eq!(hover, hovering);
    let arm = simrig::script::hand_of(&scene, &event(simrig::ScriptPose::Touch, false)).unwrap();
    assert!(arm.contacts[0].distance(at) < 1e-9);
    // The two differ here (else the test says nothing about the flag).
    assert_ne!(arm, touching, "the arm's own hand is the clear pose here: pick another point");
    // The flag is written only when set, and read back.
    let text = toml::to_string(&simrig::HandScript { events: vec![event(simrig::ScriptPose::Touch, true)] }).unwrap();
    assert!(text.contains("clear = true"), "{text}");
    assert!(simrig::HandScript::parse(&text, "t").unwrap().events[0].clear);
    let plain = toml::to_string(&simrig::HandScript { events: vec![event(simrig::ScriptPose::Touch, false)] }).unwrap();
    assert!(!plain.contains("clear"), "{plain}");
}
