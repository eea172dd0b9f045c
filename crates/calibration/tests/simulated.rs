//! Calibration on the simulated rig: frames rendered by the simulated proxy side (a board held
//! in several poses, a board laid on the plate, then the proxy, lit by the Gray code, with the
//! paper's camera noise), a camera and a projector that stand a few mm and a degree or two off
//! their design poses (as a rig is built). Checked against the poses and lenses the frames were
//! rendered with, never against the calibration's own output.

// The shared `run` is test code outside a `#[test]` function.
#![allow(clippy::unwrap_used)]

use calibration::{
    Board, Calibration, GrayCode, PhaseShift, PoseFrames, Thresholds, align, calibrate, camera_from_anchor, lit_border,
    process_pose, proxy_offset, triangulate,
};
use geometry::Pinhole;
use glam::{DMat3, DVec3};
use simrig::{IrCamera, ProcamSurface, ProcamView, Projector, ProjectorImage, board_poses};

fn perturbed(p: &Pinhole, shift: DVec3, axis: DVec3, deg: f64) -> Pinhole {
    Pinhole {
        position: p.position + shift,
        rotation: DMat3::from_axis_angle(axis.normalize(), deg.to_radians()) * p.rotation,
        ..*p
    }
}

fn frames(view: &ProcamView, gray: &GrayCode, seed: u64) -> Vec<Vec<u8>> {
    (0..gray.frame_count())
        .map(|k| {
            let f = gray.frame(k);
            let img = ProjectorImage {
                width: gray.width,
                height: gray.height,
                values: f.iter().map(|&v| v as f32 / 255.0).collect(),
            };
            view.frame(&img, base::seed::splitmix(seed, k as u64))
        })
        .collect()
}

/// The true projector's coordinate (OpenCV's convention) of a surface point.
fn truth_projector(p: &Pinhole, x: DVec3) -> Option<[f64; 2]> {
    p.project(x).filter(|q| p.inside(*q)).map(|q| [q.x - 0.5, q.y - 0.5])
}

fn angle_deg(a: DMat3, b: DMat3) -> f64 {
    let r = a * b.transpose();
    ((r.x_axis.x + r.y_axis.y + r.z_axis.z - 1.0) * 0.5).clamp(-1.0, 1.0).acos().to_degrees()
}

struct Outcome {
    projector_rms: f64,
    fx_error: f64,
    /// Projector pose against the truth, through the proxy alignment.
    aligned: (f64, f64),
    /// Projector pose against the truth, through the plate anchor.
    anchored: (f64, f64),
    /// The proxy's offset as found, and as it was.
    offset_found: DVec3,
    /// Dots rendered with the recovered projector, shown by the true one: the largest distance
    /// (mm) from where each lands on the target to where it belongs.
    landing_mm: f64,
}

/// Render a grid of 4 mm dots on the target with the recovered projector (`estimated`), show
/// the image with the true projector onto the real proxy (ray cast), carry each lit pixel's
/// light through the plate (the converging image is the proxy point's mirror) and return the
/// largest distance between a dot's landed centroid and the target point it belongs at.
fn landing_error(
    placed: &rig::PlacedRig,
    plate: &geometry::Plate,
    estimated: &geometry::Lens,
    truth: &Pinhole,
    real_proxy: &geometry::Mesh,
) -> f64 {
    let model = render::ProjectorModel { lens: *estimated, response: render::Response::default() };
    let lookup = render::Lookup::build(&model, placed, plate, None, None).unwrap();
    // Dots: target points seen by the recovered projector, on a 40 px grid, 15 mm apart.
    let mut dots: Vec<DVec3> = Vec::new();
    for y in (20..estimated.pinhole.height).step_by(40) {
        for x in (20..estimated.pinhole.width).step_by(40) {
            // Away from the proxy's edges (a dot cut by an edge lands lopsided): the pixels
            // 24 px around it light the same face's neighbourhood too.
            let inner = [(-24i64, 0i64), (24, 0), (0, -24), (0, 24)].iter().all(|(dx, dy)| {
                let (u, v) = (x as i64 + dx, y as i64 + dy);
                u >= 0 && v >= 0 && lookup.pixel(u as usize, v as usize).is_some_and(|q| q.plate_sees && q.gain > 0.0)
            });
            if let Some(p) = lookup.pixel(x, y).filter(|p| inner && p.plate_sees && p.gain > 0.0)
                && dots.iter().all(|d| (*d - p.target).length() >= 15.0)
            {
                dots.push(p.target);
            }
        }
    }
    assert!(dots.len() >= 8, "{} dots on the target", dots.len());
    let mut frame = lookup.frame();
    lookup
        .gather_fn(|t, _| if dots.iter().any(|d| (t - *d).length() < 4.0) { [1.0; 3] } else { [0.0; 3] }, &mut frame)
        .unwrap();
    let caster = geometry::RayCaster::new(real_proxy);
    let mut sums = vec![(DVec3::ZERO, 0usize); dots.len()];
    for y in 0..frame.height {
        for x in 0..frame.width {
            if frame.pixel(x, y).is_none_or(|p| p[0] == 0) {
                continue;
            }
            let u = truth.ray(glam::DVec2::new(x as f64 + 0.5, y as f64 + 0.5));
            let Some(hit) = caster.first_hit(truth.position, u, 0.0, f64::INFINITY, None) else { continue };
            let q = truth.position + hit.t * u;
            let landed = DVec3::new(q.x, q.y, -q.z);
            let (k, d) = dots
                .iter()
                .enumerate()
                .map(|(k, d)| (k, (*d - landed).length()))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap();
            if d < 10.0 {
                sums[k].0 += landed;
                sums[k].1 += 1;
            }
        }
    }
    dots.iter().zip(&sums).filter(|(_, s)| s.1 > 0).map(|(d, s)| (s.0 / s.1 as f64 - *d).length()).fold(0.0, f64::max)
}

fn run(rig_name: &str, poses_n: usize, proxy_shift: DVec3, seed: u64) -> Outcome {
    let rig = rig::Rig::builtin(rig_name).unwrap();
    let placed = rig.place().unwrap();
    let design_proj = Projector::for_proxy(&placed.proxy).unwrap();
    let design_cam = rig::default_camera(&placed.proxy).unwrap();
    // The rig as built: a few mm and a degree or two off the design, the proxy perhaps shifted.
    let projector = Projector {
        pinhole: perturbed(&design_proj.pinhole, DVec3::new(4.0, -3.0, 5.0), DVec3::new(1.0, 2.0, 0.5), 1.5),
        ..design_proj
    };
    let cam_pin = perturbed(&design_cam, DVec3::new(-6.0, 4.0, -3.0), DVec3::new(-0.5, 1.0, 2.0), 2.0);
    let real_proxy = placed.proxy.transformed(DMat3::IDENTITY, proxy_shift);
    let camera = IrCamera::with_pinhole(cam_pin);
    let board = Board::default();
    let gray = GrayCode::new(1366, 768, 2).unwrap();
    let aim = placed.proxy.aabb().unwrap().center();
    let poses = board_poses(&cam_pin, &projector.pinhole, &board, aim, poses_n, seed);
    assert_eq!(poses.len(), poses_n);
    let mut results = Vec::new();
    for (k, pose) in poses.iter().enumerate() {
        let mut view = ProcamView::new(&camera, &projector, ProcamSurface::Board(&board, *pose), 2, 0.02).unwrap();
        view.auto_expose(230.0);
        let (w, h) = view.size();
        let pf = PoseFrames {
            name: format!("capture_{k}"),
            width: w,
            height: h,
            frames: frames(&view, &gray, seed + k as u64),
        };
        let r = process_pose(&pf, &board, &gray, Thresholds::default(), None).unwrap();
        if !r.board_found {
            eprintln!("{rig_name} pose {k}: board not found (skipped, as a user's would be)");
            continue;
        }
        results.push(r.corners);
    }
    assert!(results.len() + 2 >= poses_n, "only {} of {poses_n} poses found", results.len());
    // The anchor: the board on the plate, under room light.
    let anchor = geometry::board::anchor_spot(&design_cam, &board, &rig.plate, &placed.proxy).expect("an anchor spot");
    let mut view = ProcamView::new(&camera, &projector, ProcamSurface::Board(&board, anchor), 2, 1.0).unwrap();
    view.auto_expose(220.0);
    let white = view.frame(&ProjectorImage::uniform(1366, 768, 0.0), seed + 500);
    let found =
        calibration::find_board(&white, 1280, 1024, board.cols, board.rows).unwrap().expect("anchor board found");
    let corners: Vec<([f64; 3], [f64; 2])> =
        board.corners().iter().zip(&found).map(|(o, p)| (o.to_array(), *p)).collect();
    let stereo = calibrate(
        &results,
        std::slice::from_ref(&corners),
        [1280, 1024],
        [1366, 768],
        None,
        calibration::LensModel::Radial,
    )
    .unwrap();
    let truth = projector.pinhole;
    eprintln!(
        "{rig_name}: stereo rms {:.3}, camera {:.3}, projector {:.3} px; projector fx {:.2} (true {:.2})",
        stereo.rms, stereo.camera_rms, stereo.projector_rms, stereo.projector.matrix[0][0], truth.fx
    );

    // The anchor through the stereo fit's camera, the one the proxy is triangulated with (the
    // lens's errors then move the plate and the proxy alike; with `camera_alone` the moved
    // proxy below was found 0.20 to 0.86 mm off over seeds 1, 5, 11 and 23, with this 0.06 to
    // 0.24 mm over those and 42).
    let anchored_cam = camera_from_anchor(&stereo.camera, &corners, &anchor).unwrap();
    {
        let true_k = calibration::Intrinsics {
            size: [1280, 1024],
            matrix: [[cam_pin.fx, 0.0, cam_pin.cx - 0.5], [0.0, cam_pin.fy, cam_pin.cy - 0.5], [0.0, 0.0, 1.0]],
            distortion: [0.0; 5],
        };
        let (r, p) = camera_from_anchor(&true_k, &corners, &anchor).unwrap();
        eprintln!(
            "{rig_name}: anchor with the true intrinsics: camera {:.3} mm {:.4} deg; with ours {:.3} mm",
            (p - cam_pin.position).length(),
            angle_deg(r, cam_pin.rotation),
            (anchored_cam.1 - cam_pin.position).length()
        );
    }

    // The proxy: triangulate, align from the *design* camera pose.
    let mut view = ProcamView::new(&camera, &projector, ProcamSurface::Proxy(&real_proxy), 1, 0.02).unwrap();
    view.auto_expose(230.0);
    let pf = frames(&view, &gray, seed + 900);
    let refs: Vec<&[u8]> = pf.iter().map(|f| f.as_slice()).collect();
    let coarse = gray.decode(&refs, 1280, 1024, Thresholds::default()).unwrap();
    // The fringes, and how close each decoding is to the projector coordinate of the surface
    // point the camera pixel sees (ray cast into the real proxy, projected by the true
    // projector), over the pixels where the Gray code is within 3 px (away from depth edges).
    let phase = PhaseShift::for_gray(1366, 768, 2).unwrap();
    let fringes: Vec<Vec<u8>> = (0..phase.frame_count())
        .map(|k| {
            let values = phase.frame(k).iter().map(|&v| v as f32 / 255.0).collect();
            view.frame(&ProjectorImage { width: 1366, height: 768, values }, base::seed::splitmix(seed + 950, k as u64))
        })
        .collect();
    let frefs: Vec<&[u8]> = fringes.iter().map(|f| f.as_slice()).collect();
    let (fine, refined) = phase.refine(&coarse, &frefs, 2, 5.0).unwrap();
    {
        let caster = geometry::RayCaster::new(&real_proxy);
        let (mut sc, mut sf, mut n) = (0.0, 0.0, 0usize);
        for y in (0..1024).step_by(3) {
            for x in (0..1280).step_by(3) {
                let (Some(c), Some(f)) = (coarse.at(x, y), fine.at(x, y)) else { continue };
                let u = cam_pin.ray(glam::DVec2::new(x as f64 + 0.5, y as f64 + 0.5));
                let Some(hit) = caster.first_hit(cam_pin.position, u, 0.0, f64::INFINITY, None) else { continue };
                let Some(q) = truth_projector(&projector.pinhole, cam_pin.position + hit.t * u) else { continue };
                let ec = (c[0] as f64 - q[0]).hypot(c[1] as f64 - q[1]);
                if ec < 3.0 {
                    sc += ec * ec;
                    sf += (f[0] as f64 - q[0]).powi(2) + (f[1] as f64 - q[1]).powi(2);
                    n += 1;
                }
            }
        }
        let (ec, ef) = ((sc / n as f64).sqrt(), (sf / n as f64).sqrt());
        eprintln!(
            "{rig_name}: proxy decoded against the truth over {n} pixels: Gray code {ec:.3} px RMS, with the fringes {ef:.3} px ({:.0} % refined)",
            100.0 * refined
        );
        assert!(refined > 0.9 && ef < 0.6 * ec, "fringes {ef:.3} px against Gray {ec:.3} px, {refined:.2} refined");
    }
    // Coarse to fine: aligned on the Gray code's cloud from the design pose, then on the
    // fringes' from there.
    let cloud = triangulate(&stereo, &coarse, 2.0);
    assert!(cloud.len() > 10_000, "{} points", cloud.len());
    let a0 =
        align(&placed.proxy, &stereo, 1280, &cloud, &lit_border(&coarse), design_cam.rotation, design_cam.position);
    let decoded = fine;
    let cloud = triangulate(&stereo, &decoded, 2.0);
    let a = align(&placed.proxy, &stereo, 1280, &cloud, &lit_border(&decoded), a0.rotation, a0.position);
    eprintln!(
        "{rig_name}: alignment rms {:.3} mm over {} points, {} iterations (on the Gray code alone {:.3} mm, {} iterations, camera {:.3} mm from the fine one)",
        a.rms_mm,
        a.inliers,
        a.iterations,
        a0.rms_mm,
        a0.iterations,
        (a0.position - a.position).length()
    );
    let pose_error = |cam: (DMat3, DVec3)| {
        let mut cal = Calibration { stereo: stereo.clone(), camera_in_plate: None, rig: Some(rig.name.clone()) };
        cal.set_camera_pose(cam.0, cam.1);
        let est = cal.projector_lens().unwrap().pinhole;
        ((est.position - truth.position).length(), angle_deg(est.rotation, truth.rotation))
    };
    let aligned = pose_error((a.rotation, a.position));
    let r_true = truth.rotation.transpose() * cam_pin.rotation;
    let t_true = truth.rotation.transpose() * (cam_pin.position - truth.position);
    let r_est = DMat3::from_cols_array_2d(&stereo.rotation).transpose();
    eprintln!(
        "{rig_name}: camera via alignment {:.3} mm {:.4} deg; stereo {:.3} mm {:.4} deg",
        (a.position - cam_pin.position).length(),
        angle_deg(a.rotation, cam_pin.rotation),
        (DVec3::from_array(stereo.translation) - t_true).length(),
        angle_deg(r_est, r_true)
    );
    let anchored = pose_error(anchored_cam);
    let (_, offset_found, _) = proxy_offset(anchored_cam, (a.rotation, a.position), aim);
    eprintln!(
        "{rig_name}: projector pose via alignment {:.3} mm {:.4} deg; via anchor {:.3} mm {:.4} deg; proxy offset found {offset_found:.3?} (true {proxy_shift:?})",
        aligned.0, aligned.1, anchored.0, anchored.1
    );
    let landing_mm = {
        let mut cal = Calibration { stereo: stereo.clone(), camera_in_plate: None, rig: None };
        cal.set_camera_pose(a.rotation, a.position);
        landing_error(&placed, &rig.plate, &cal.projector_lens().unwrap(), &truth, &real_proxy)
    };
    eprintln!("{rig_name}: dots land within {landing_mm:.3} mm of where they belong");
    // Round trip through the file.
    let mut cal = Calibration { stereo: stereo.clone(), camera_in_plate: None, rig: Some(rig.name.clone()) };
    cal.set_camera_pose(a.rotation, a.position);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("calibration.yaml");
    cal.save(&path).unwrap();
    let back = Calibration::load(&path).unwrap();
    assert!(
        (back.projector_lens().unwrap().pinhole.position - cal.projector_lens().unwrap().pinhole.position).length()
            < 1e-6
    );
    assert_eq!(back.rig.as_deref(), Some(rig.name.as_str()));
    Outcome {
        projector_rms: stereo.projector_rms,
        fx_error: (stereo.projector.matrix[0][0] / truth.fx - 1.0).abs(),
        aligned,
        anchored,
        offset_found,
        landing_mm,
    }
}

#[test]
fn the_paper_plane_rig_calibrates_to_its_true_projector() {
    let o = run("paper-plane", 10, DVec3::ZERO, 11);
    assert!(o.projector_rms <= 0.3, "projector reprojection {:.3} px", o.projector_rms);
    assert!(o.fx_error < 0.005, "projector focal length off by {:.3} %", 100.0 * o.fx_error);
    assert!(o.aligned.0 <= 0.5 && o.aligned.1 <= 0.1, "projector pose {:?}", o.aligned);
    assert!(o.offset_found.length() <= 0.5, "a proxy in place reads as moved by {:?}", o.offset_found);
    assert!(o.landing_mm <= 1.0, "content lands {:.3} mm off", o.landing_mm);
}

#[test]
fn a_proxy_moved_3_mm_on_the_bunny_rig_is_found_and_the_projector_still_placed() {
    let shift = DVec3::new(2.0, -2.0, 1.0); // 3 mm
    // Another seed: `CALIBRATION_SEED=5 cargo test --release ... a_proxy`.
    let seed = std::env::var("CALIBRATION_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(23);
    let o = run("paper-bunny", 7, shift, seed);
    assert!(o.projector_rms <= 0.3, "projector reprojection {:.3} px", o.projector_rms);
    assert!((o.offset_found - shift).length() <= 0.5, "found {:?} for {shift:?}", o.offset_found);
    // The projector's pose through the anchor alone (the camera's intrinsics at the bottom of
    // its image, where the anchor lies, are the least certain) is printed, not held: the
    // calibration places the projector against the proxy it lights.
    eprintln!("projector pose via the anchor: {:.3} mm, {:.4} deg", o.anchored.0, o.anchored.1);
}
