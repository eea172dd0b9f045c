//! The procedure of kamino410/procam-calibration's `calibrate.py`, step for step, on corners
//! found here: each device calibrated alone with OpenCV's full lens model, the image sizes
//! passed as numpy shapes (rows first, so OpenCV reads width and height swapped), then
//! `stereoCalibrate` with the intrinsics fixed (the Python binding's default flags). It shows
//! whether a difference from that tool's published `calibration_result.xml` comes from the
//! corners or from the solve. See docs/calibration.md.
//!
//! `cargo run --release -p shadowless-calibration --example procam_reference -- DIR W H STEP COLS ROWS SQUARE`

use calibration::{Board, GrayCode, Thresholds, find_captures, load_pose, process_pose};
use opencv::core::{Mat, Point2f, Point3f, Size, TermCriteria, Vector};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().collect();
    if a.len() != 8 {
        return Err("usage: procam_reference DIR PROJ_W PROJ_H GRAY_STEP COLS ROWS SQUARE".into());
    }
    let (pw, ph, step): (usize, usize, usize) = (a[2].parse()?, a[3].parse()?, a[4].parse()?);
    let board = Board { cols: a[5].parse()?, rows: a[6].parse()?, square_mm: a[7].parse()?, margin_mm: 0.0 };
    let gray = GrayCode::new(pw, ph, step)?;
    // The tool takes a cell's first pixel (step * code), shadowless its centre.
    let shift = (step as f32 - 1.0) * 0.5;
    let (mut o, mut ic, mut ip, mut oc) = (
        Vector::<Vector<Point3f>>::new(),
        Vector::<Vector<Point2f>>::new(),
        Vector::<Vector<Point2f>>::new(),
        Vector::<Vector<Point3f>>::new(),
    );
    let mut icam = Vector::<Vector<Point2f>>::new();
    let mut size = (0, 0);
    for f in find_captures(std::path::Path::new(&a[1]))? {
        let frames = load_pose(&f, &gray)?;
        size = (frames.width, frames.height);
        // The tool's window: ceil(width / 180) pixels each side.
        let half = frames.width.div_ceil(180);
        let r = process_pose(&frames, &board, &gray, Thresholds::default(), Some(half))?;
        println!("{}: {} camera corners, {} in the projector", f.name, r.corners.camera.len(), r.corners.both.len());
        let p3 = |v: &[f64; 3]| Point3f::new(v[0] as f32, v[1] as f32, v[2] as f32);
        let p2 = |v: &[f64; 2]| Point2f::new(v[0] as f32, v[1] as f32);
        oc.push(r.corners.camera.iter().map(|c| p3(&c.0)).collect());
        icam.push(r.corners.camera.iter().map(|c| p2(&c.1)).collect());
        o.push(r.corners.both.iter().map(|c| p3(&c.0)).collect());
        ic.push(r.corners.both.iter().map(|c| p2(&c.1)).collect());
        ip.push(
            r.corners
                .both
                .iter()
                .map(|c| {
                    let q = p2(&c.2);
                    Point2f::new(q.x - shift, q.y - shift)
                })
                .collect(),
        );
    }
    let crit = TermCriteria::new(opencv::core::TermCriteria_COUNT + opencv::core::TermCriteria_EPS, 30, f64::EPSILON)?;
    for (label, swap) in [("sizes swapped, as calibrate.py passes them", true), ("sizes as width x height", false)] {
        let csize =
            if swap { Size::new(size.1 as i32, size.0 as i32) } else { Size::new(size.0 as i32, size.1 as i32) };
        let psize = if swap { Size::new(ph as i32, pw as i32) } else { Size::new(pw as i32, ph as i32) };
        let (mut ck, mut cd, mut pk, mut pd) = (Mat::default(), Mat::default(), Mat::default(), Mat::default());
        let (mut r, mut t) = (Vector::<Mat>::new(), Vector::<Mat>::new());
        let crms = opencv::calib3d::calibrate_camera(&oc, &icam, csize, &mut ck, &mut cd, &mut r, &mut t, 0, crit)?;
        let prms = opencv::calib3d::calibrate_camera(&o, &ip, psize, &mut pk, &mut pd, &mut r, &mut t, 0, crit)?;
        let (mut rot, mut tr, mut e, mut f) = (Mat::default(), Mat::default(), Mat::default(), Mat::default());
        let crit2 = TermCriteria::new(opencv::core::TermCriteria_COUNT + opencv::core::TermCriteria_EPS, 30, 1e-6)?;
        let rms = opencv::calib3d::stereo_calibrate(
            &o,
            &ic,
            &ip,
            &mut ck,
            &mut cd,
            &mut pk,
            &mut pd,
            csize,
            &mut rot,
            &mut tr,
            &mut e,
            &mut f,
            opencv::calib3d::CALIB_FIX_INTRINSIC,
            crit2,
        )?;
        let at = |m: &Mat, r: i32, c: i32| -> f64 {
            *opencv::prelude::MatTraitConst::at_2d::<f64>(m, r, c).unwrap_or(&f64::NAN)
        };
        println!("\n{label}:");
        println!("  camera alone RMS {crms:.4}, projector alone RMS {prms:.4}, stereo RMS {rms:.4}");
        println!(
            "  camera fx {:.1} fy {:.1} cx {:.1} cy {:.1}",
            at(&ck, 0, 0),
            at(&ck, 1, 1),
            at(&ck, 0, 2),
            at(&ck, 1, 2)
        );
        println!(
            "  projector fx {:.1} fy {:.1} cx {:.1} cy {:.1}",
            at(&pk, 0, 0),
            at(&pk, 1, 1),
            at(&pk, 0, 2),
            at(&pk, 1, 2)
        );
        println!("  translation ({:.2}, {:.2}, {:.2})", at(&tr, 0, 0), at(&tr, 1, 0), at(&tr, 2, 0));
    }
    Ok(())
}
