//! `shadowless calibrate procam`: calibrate captures saved on disk in the common layout
//! (`capture_*/graycode_*.png`, OpenCV's Gray code order, then white and black), taken by
//! `shadowless calibrate` or by another tool. Writes `calibration.yaml` (OpenCV FileStorage),
//! `report.json` ([`reports::ProcamReport`]) and `poses/<folder>.png` (the corners and their
//! decoded projector coordinates), as one folder: a failed run leaves an earlier one intact.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use calibration::{Board, Calibration, LensModel, ProcamSettings, Thresholds};

/// Arguments of `shadowless calibrate procam`.
#[derive(clap::Args)]
pub struct Args {
    /// The folder holding the `capture_*` folders.
    #[arg(long)]
    captures: PathBuf,
    /// The projector's resolution the patterns were made for, WxH.
    #[arg(long)]
    projector_size: String,
    /// The board's inner corners, COLSxROWS (across x down, as OpenCV's pattern size).
    #[arg(long)]
    board_corners: String,
    /// The board's square side; the translation comes out in its unit (mm by convention).
    #[arg(long, allow_hyphen_values = true)]
    square_mm: f64,
    /// Gray code cell size in projector pixels.
    #[arg(long, default_value_t = 1)]
    gray_step: usize,
    /// White minus black below this marks a pixel unlit.
    #[arg(long, default_value_t = 40)]
    black_threshold: u8,
    /// A bit whose pattern and inverse differ less than this is undecided.
    #[arg(long, default_value_t = 5)]
    white_threshold: u8,
    /// Distortion model: `radial` (k1, k2) or `full` (k1, k2, p1, p2, k3, as OpenCV's default).
    #[arg(long, default_value_t = LensModel::Radial)]
    lens_model: LensModel,
    /// Hold the camera's intrinsics at those in this file (OpenCV FileStorage .yaml/.xml, or the
    /// procam tools' camera JSON).
    #[arg(long)]
    camera_intrinsics: Option<PathBuf>,
    /// Output folder.
    #[arg(long, default_value = "procam")]
    out: PathBuf,
}

fn pair(s: &str, flag: &str, what: &str) -> Result<[usize; 2]> {
    let parse = || -> Option<[usize; 2]> {
        let (a, b) = s.split_once(['x', 'X'])?;
        Some([a.trim().parse().ok()?, b.trim().parse().ok()?])
    };
    parse().with_context(|| format!("{flag} `{s}`: {what}"))
}

pub fn run(args: &Args) -> Result<ExitCode> {
    let projector_size = pair(&args.projector_size, "--projector-size", "WxH in pixels, e.g. 1024x768")?;
    let [cols, rows] = pair(&args.board_corners, "--board-corners", "COLSxROWS of inner corners, e.g. 9x7")?;
    if !(args.square_mm.is_finite() && args.square_mm > 0.0) {
        anyhow::bail!("--square-mm {}: the board's square side, a positive length", args.square_mm);
    }
    let board = Board { cols, rows, square_mm: args.square_mm, margin_mm: args.square_mm };
    board.validate_for_stereo().context("--board-corners / --square-mm")?;
    calibration::GrayCode::new(projector_size[0], projector_size[1], args.gray_step)
        .context("--projector-size / --gray-step")?;
    let fixed_camera = match &args.camera_intrinsics {
        Some(p) => Some(calibration::read_intrinsics(p).context("--camera-intrinsics")?),
        None => None,
    };
    // Everything named is checked before any work: the captures and their counts, the output.
    let folders = calibration::find_captures(&args.captures).context("--captures")?;
    let staged = base::StagedDir::new(&args.out).context("--out")?;
    let settings = ProcamSettings {
        projector_size,
        board,
        gray_step: args.gray_step,
        thresholds: Thresholds { black: args.black_threshold, white: args.white_threshold },
        lens: args.lens_model,
        fixed_camera,
        window_half: None,
    };
    let pictures = staged.path().join("poses");
    std::fs::create_dir_all(&pictures).with_context(|| format!("creating {}", pictures.display()))?;
    let bar = indicatif::ProgressBar::new(folders.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg:>12} [{bar:40}] {pos}/{len} poses, {eta} left")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let result = calibration::calibrate_captures(&args.captures, &settings, |pose, frames, r| {
        bar.set_message(pose.folder.name.clone());
        let (w, h, rgb) = calibration::pose_picture(frames, r, &board, projector_size);
        base::png::write_rgb8(&pictures.join(format!("{}.png", pose.folder.name)), w, h, &rgb)?;
        let line = match &pose.skipped {
            Some(why) => format!("{}: skipped: {why}", pose.folder.name),
            None => format!(
                "{}: {} corners in the camera, {} carried into the projector, {:.0} % decoded",
                pose.folder.name,
                pose.camera_corners,
                pose.projector_corners,
                100.0 * pose.coverage
            ),
        };
        bar.println(line);
        bar.inc(1);
        Ok(())
    });
    bar.finish_and_clear();
    let cal = result?;
    let s = &cal.stereo;
    Calibration { stereo: s.clone(), camera_in_plate: None, rig: None }
        .save(&staged.path().join("calibration.yaml"))?;
    let lens = |i: &calibration::Intrinsics, std: [f64; 4]| reports::ProcamLens {
        size: i.size,
        focal_px: [i.matrix[0][0], i.matrix[1][1]],
        principal_px: [i.matrix[0][2], i.matrix[1][2]],
        distortion: i.distortion,
        std_px: std.iter().all(|x| x.is_finite()).then_some(std),
    };
    let report = reports::ProcamReport {
        captures: args.captures.display().to_string(),
        board: ([cols, rows], args.square_mm),
        gray_step: args.gray_step,
        thresholds: [args.black_threshold, args.white_threshold],
        lens_model: args.lens_model.to_string(),
        camera_fixed_from: args.camera_intrinsics.as_ref().map(|p| p.display().to_string()),
        stereo_rms_px: s.rms,
        camera_reprojection_rms_px: s.camera_rms,
        projector_reprojection_rms_px: s.projector_rms,
        camera: lens(&s.camera, s.camera_std),
        projector: lens(&s.projector, s.projector_std),
        rotation: s.rotation,
        translation: s.translation,
        poses: cal
            .poses
            .iter()
            .map(|p| reports::ProcamPose {
                name: p.folder.name.clone(),
                board_found: p.board_found,
                camera_corners: p.camera_corners,
                projector_corners: p.projector_corners,
                decoded_coverage: p.coverage,
                camera_rms_px: p.rms_px.map(|r| r[0]),
                projector_rms_px: p.rms_px.map(|r| r[1]),
                skipped: p.skipped.clone(),
                picture: format!("poses/{}.png", p.folder.name),
            })
            .collect(),
        seconds: cal.seconds,
    };
    let json = serde_json::to_string_pretty(&report)?;
    base::write_atomic(&staged.path().join("report.json"), |w| w.write_all(json.as_bytes()))?;
    staged.commit()?;
    let used = cal.poses.iter().filter(|p| p.skipped.is_none()).count();
    println!(
        "{used} of {} poses used; stereo RMS {:.3} px (camera {:.3}, projector {:.3})",
        cal.poses.len(),
        s.rms,
        s.camera_rms,
        s.projector_rms
    );
    for (name, k, sd) in [("camera", &s.camera, s.camera_std), ("projector", &s.projector, s.projector_std)] {
        let m = k.matrix;
        let pm = |i: usize| if sd[i].is_finite() { format!(" +- {:.1}", sd[i]) } else { String::new() };
        println!(
            "{name:>9}: fx {:.1}{}, fy {:.1}{}, cx {:.1}{}, cy {:.1}{} px",
            m[0][0],
            pm(0),
            m[1][1],
            pm(1),
            m[0][2],
            pm(2),
            m[1][2],
            pm(3)
        );
    }
    let t = s.translation;
    println!(
        "projector from camera: t = ({:.2}, {:.2}, {:.2}), |t| = {:.2} (board units); decoding {:.1} s, solving {:.1} s",
        t[0],
        t[1],
        t[2],
        (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt(),
        cal.seconds[0],
        cal.seconds[1]
    );
    println!("wrote {}", args.out.join("calibration.yaml").display());
    Ok(ExitCode::SUCCESS)
}
