//! Calibration on the simulated rig: frames rendered by the simulated proxy side (a board held
//! in several poses, then the proxy, lit by the Gray code, with the paper's camera noise), a
//! camera and a projector that stand a few mm and a degree or two off their design poses (as a
//! rig is built). Checked against the poses and lenses the frames were rendered with.

use calibration::{Board, Calibration, GrayCode, PoseFrames, Thresholds, align, calibrate, process_pose, triangulate};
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

fn angle_deg(a: DMat3, b: DMat3) -> f64 {
    let r = a * b.transpose();
    ((r.x_axis.x + r.y_axis.y + r.z_axis.z - 1.0) * 0.5).clamp(-1.0, 1.0).acos().to_degrees()
}

#[test]
fn the_simulated_rig_calibrates_to_its_true_lenses_and_poses() {
    let rig = rig::Rig::builtin("paper-plane").unwrap();
    let placed = rig.place().unwrap();
    let design_proj = Projector::for_proxy(&placed.proxy).unwrap();
    let design_cam = rig::default_camera(&placed.proxy).unwrap();
    // The rig as built: a few mm and a degree or two off the design.
    let projector = Projector {
        pinhole: perturbed(&design_proj.pinhole, DVec3::new(4.0, -3.0, 5.0), DVec3::new(1.0, 2.0, 0.5), 1.5),
        ..design_proj
    };
    let cam_pin = perturbed(&design_cam, DVec3::new(-6.0, 4.0, -3.0), DVec3::new(-0.5, 1.0, 2.0), 2.0);
    let camera = IrCamera::with_pinhole(cam_pin);
    let board = Board::default();
    let gray = GrayCode::new(1366, 768, 2).unwrap();
    let aim = placed.proxy.aabb().unwrap().center();
    let poses = board_poses(&cam_pin, &projector.pinhole, &board, aim, 8, 11);
    assert_eq!(poses.len(), 8);
    let mut results = Vec::new();
    for (k, pose) in poses.iter().enumerate() {
        let mut view = ProcamView::new(&camera, &projector, ProcamSurface::Board(&board, *pose), 2, 0.02).unwrap();
        view.auto_expose(230.0);
        let (w, h) = view.size();
        let pf =
            PoseFrames { name: format!("capture_{k}"), width: w, height: h, frames: frames(&view, &gray, k as u64) };
        let r = process_pose(&pf, &board, &gray, Thresholds::default(), None).unwrap();
        if !r.board_found {
            eprintln!("pose {k}: board not found (skipped, as a user's would be)");
            continue;
        }
        let lit = pf.frames[gray.frame_count() - 2]
            .iter()
            .zip(&pf.frames[gray.frame_count() - 1])
            .filter(|(a, b)| **a as i32 - **b as i32 > 40)
            .count();
        eprintln!(
            "pose {k}: coverage {:.3}, lit {lit}, corners {}, support {:?}",
            r.coverage,
            r.projector_corners.len(),
            r.projector_corners.iter().map(|c| c.support).collect::<Vec<_>>()
        );
        assert!(r.projector_corners.len() >= 50, "pose {k}: {} corners", r.projector_corners.len());
        results.push(r.corners);
    }
    assert!(results.len() >= 6, "only {} of 8 poses found", results.len());
    let stereo = calibrate(&results, [1280, 1024], [1366, 768], None).unwrap();
    eprintln!("stereo: rms {:.3} camera {:.3} projector {:.3}", stereo.rms, stereo.camera_rms, stereo.projector_rms);
    eprintln!("projector K {:?}\ncamera K {:?}", stereo.projector.matrix, stereo.camera.matrix);
    let pk = stereo.projector.matrix;
    let truth = projector.pinhole;
    assert!((pk[0][0] / truth.fx - 1.0).abs() < 0.005, "projector fx {} vs {}", pk[0][0], truth.fx);
    assert!((pk[0][2] + 0.5 - truth.cx).abs() < 2.0 && (pk[1][2] + 0.5 - truth.cy).abs() < 2.0);
    assert!(stereo.projector_rms <= 0.3, "projector reprojection {:.3} px", stereo.projector_rms);
    // The stereo pose against the truth (camera to projector).
    let r_true = truth.rotation.transpose() * cam_pin.rotation;
    let t_true = truth.rotation.transpose() * (cam_pin.position - truth.position);
    let r_est = DMat3::from_cols_array_2d(&stereo.rotation).transpose();
    let t_est = DVec3::from_array(stereo.translation);
    eprintln!("stereo pose error: {:.3} mm, {:.4} deg", (t_est - t_true).length(), angle_deg(r_est, r_true));
    assert!((t_est - t_true).length() < 0.005 * t_true.length() + 0.3);

    // The proxy: triangulate, align from the *design* camera pose.
    let view = ProcamView::new(&camera, &projector, ProcamSurface::Proxy(&placed.proxy), 1, 0.02).unwrap();
    let mut view = view;
    view.auto_expose(230.0);
    let pf = PoseFrames { name: "proxy".into(), width: 1280, height: 1024, frames: frames(&view, &gray, 99) };
    let refs: Vec<&[u8]> = pf.frames.iter().map(|f| f.as_slice()).collect();
    let decoded = gray.decode(&refs, 1280, 1024, Thresholds::default()).unwrap();
    let cloud = triangulate(&stereo, &decoded, 2.0);
    assert!(cloud.len() > 20_000, "{} points", cloud.len());
    let border = calibration::lit_border(&decoded);
    let a = align(&placed.proxy, &stereo, 1280, &cloud, &border, design_cam.rotation, design_cam.position);
    eprintln!("alignment: rms {:.3} mm over {} points, {} iterations", a.rms_mm, a.inliers, a.iterations);
    let mut cal = Calibration { stereo, camera_in_plate: None, rig: Some(rig.name.clone()) };
    cal.set_camera_pose(a.rotation, a.position);
    let est = cal.projector_lens().unwrap().pinhole;
    let pos_err = (est.position - truth.position).length();
    let rot_err = angle_deg(est.rotation, truth.rotation);
    eprintln!("projector pose error: {pos_err:.3} mm, {rot_err:.4} deg");
    assert!(pos_err <= 0.5, "{pos_err} mm");
    assert!(rot_err <= 0.1, "{rot_err} deg");
    // Round trip through the file.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("calibration.yaml");
    cal.save(&path).unwrap();
    let back = Calibration::load(&path).unwrap();
    let b = back.projector_lens().unwrap().pinhole;
    assert!((b.position - est.position).length() < 1e-6);
    assert_eq!(back.rig.as_deref(), Some(rig.name.as_str()));
}
