//! `shadowless calibrate`: the first step on a new rig. The projector shows the Gray code on a
//! board held in several poses and on the proxy, and the camera records it; under room light
//! the camera also takes the board laid on the plate (the anchor). The devices are the rig's
//! `[devices]`: the simulated twins by default, where a simulated person
//! moves the board), and on the proxy phase-shift fringes after the Gray code (sub-pixel
//! decoding for its point cloud); the calibration crate solves for the lenses, the stereo pose and the
//! proxy's pose. Writes `calibration.yaml` (OpenCV FileStorage), `report.json`
//! ([`reports::CalibrationReport`]), the captures in the common layout (`captures/capture_NN/
//! graycode_NN.png`, so they can be calibrated again, here or by other tools) and a picture of
//! where the proxy deviates from its design pose (`proxy_residuals.png`).

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use calibration::{Board, Calibration, GrayCode, PoseFrames, Thresholds};
use devices::{Camera, Operator, Projector, RgbFrame, Setup};
use glam::{DMat3, DVec3};

/// Arguments of `shadowless calibrate`.
#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct Args {
    #[command(subcommand)]
    command: Option<Sub>,
    /// A rig file or built-in name.
    #[arg(long, default_value = "paper-bunny")]
    rig: String,
    /// Output folder.
    #[arg(long, default_value = "calibration")]
    out: PathBuf,
    /// Board poses to capture.
    #[arg(long, default_value_t = 10)]
    poses: usize,
    /// The board's inner corners, COLSxROWS.
    #[arg(long, default_value = "9x6")]
    board_corners: String,
    /// The board's square side (mm).
    #[arg(long, default_value_t = 20.0, allow_hyphen_values = true)]
    square_mm: f64,
    /// Gray code cell size in projector pixels (raise it if the captures show moire).
    #[arg(long, default_value_t = 2)]
    gray_step: usize,
    /// White minus black below this marks a pixel unlit.
    #[arg(long, default_value_t = 40)]
    black_threshold: u8,
    /// A bit whose pattern and inverse differ less than this is undecided.
    #[arg(long, default_value_t = 5)]
    white_threshold: u8,
    /// Wait this long after the projector shows a pattern before taking the camera's frame (ms).
    #[arg(long, default_value_t = 150)]
    settle_ms: u64,
    /// Seed of the simulated rig's noise and board poses.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Simulated rigs only: shift the simulated proxy off its design place (mm, "x,y,z"; the
    /// rig file is unchanged), to see the calibration find it.
    #[arg(long, allow_hyphen_values = true)]
    sim_proxy_shift_mm: Option<String>,
}

/// Other ways to calibrate.
#[derive(clap::Subcommand)]
enum Sub {
    /// Calibrate captures saved on disk (`capture_*/graycode_*.png`, the common procam layout).
    Procam(crate::procam::Args),
}

fn parse_board(args: &Args) -> Result<Board> {
    let (c, r) = args.board_corners.split_once('x').context("--board-corners: COLSxROWS, e.g. 9x6")?;
    let board = Board {
        cols: c.trim().parse().context("--board-corners: COLS")?,
        rows: r.trim().parse().context("--board-corners: ROWS")?,
        square_mm: args.square_mm,
        margin_mm: args.square_mm,
    };
    board.validate()?;
    Ok(board)
}

struct Rigged {
    camera: Box<dyn Camera>,
    projector: Box<dyn Projector>,
    operator: Box<dyn Operator>,
    truth: Option<devices::sim::Truth>,
    design_camera: geometry::Pinhole,
    settle: Duration,
}

fn open(rig: &rig::Rig, args: &Args, proxy: &geometry::Mesh) -> Result<Rigged> {
    use rig::{CameraBackend, ProjectorBackend};
    let design_camera = rig::default_camera(proxy)?;
    match (&rig.devices.camera, &rig.devices.projector) {
        (CameraBackend::Sim, ProjectorBackend::Sim) => {
            let mut config = devices::sim::SimConfig { seed: args.seed, ..Default::default() };
            if let Some(s) = &args.sim_proxy_shift_mm {
                let v: Vec<f64> = s
                    .split(',')
                    .map(|x| x.trim().parse())
                    .collect::<Result<_, _>>()
                    .context("--sim-proxy-shift-mm: x,y,z in mm")?;
                if v.len() != 3 || v.iter().any(|x| !x.is_finite() || x.abs() > 50.0) {
                    bail!("--sim-proxy-shift-mm: three numbers x,y,z, each within 50 mm");
                }
                config.as_built.proxy_shift_mm = DVec3::new(v[0], v[1], v[2]);
            }
            let world = devices::sim::World::new(rig, config)?;
            Ok(Rigged {
                camera: Box::new(world.calibration_camera()?),
                projector: Box::new(world.projector()),
                operator: Box::new(world.operator()),
                truth: Some(world.truth()?),
                design_camera,
                settle: Duration::ZERO,
            })
        }
        (CameraBackend::Sim, _) | (_, ProjectorBackend::Sim) => bail!(
            "{}: devices.camera = {} and devices.projector = {}: a simulated camera cannot see a real projector's light (nor a real camera the simulated one's); make both `sim` or both real",
            rig.origin,
            rig.devices.camera,
            rig.devices.projector
        ),
        (c, p) => {
            if args.sim_proxy_shift_mm.is_some() {
                bail!("--sim-proxy-shift-mm is for simulated rigs only");
            }
            Ok(Rigged {
                camera: devices::open_camera(c, false, None)?,
                projector: devices::open_projector(p, None)?,
                operator: Box::new(devices::TerminalOperator),
                truth: None,
                design_camera,
                settle: Duration::from_millis(args.settle_ms),
            })
        }
    }
}

/// Show each frame of the Gray code and take the camera's first frame after it settled.
fn capture(r: &mut Rigged, gray: &GrayCode, dir: &Path, bar: &indicatif::ProgressBar) -> Result<PoseFrames> {
    let (pw, ph) = r.projector.size();
    if (pw, ph) != (gray.width, gray.height) {
        bail!("the projector is {pw}x{ph}, the pattern {}x{}", gray.width, gray.height);
    }
    capture_sequence(r, gray.frame_count(), |k| gray.frame(k), "graycode", dir, bar)
}

/// Show `count` patterns (`pattern(k)`, projector pixels) and record each as `{prefix}_NN.png`.
fn capture_sequence(
    r: &mut Rigged,
    count: usize,
    pattern: impl Fn(usize) -> Vec<u8>,
    prefix: &str,
    dir: &Path,
    bar: &indicatif::ProgressBar,
) -> Result<PoseFrames> {
    let (pw, ph) = r.projector.size();
    let (w, h) = r.camera.size();
    let mut frames = Vec::new();
    for k in 0..count {
        let pattern = pattern(k);
        let shown = r.projector.show(&RgbFrame::from_fn(pw, ph, |x, y| [pattern[y * pw + x]; 3]))?;
        let frame = loop {
            let f = r.camera.grab()?;
            if f.timestamp >= shown + r.settle {
                break f;
            }
        };
        if (frame.width, frame.height) != (w, h) {
            bail!("{}: a frame of {}x{} where the camera said {w}x{h}", r.camera.describe(), frame.width, frame.height);
        }
        base::png::write_gray8(&dir.join(format!("{prefix}_{k:02}.png")), w, h, &frame.pixels)?;
        frames.push(frame.pixels);
        bar.inc(1);
    }
    Ok(PoseFrames {
        name: dir.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
        width: w,
        height: h,
        frames,
    })
}

/// The camera's first frame after the projector went black and settled (room light only).
fn grab_unlit(r: &mut Rigged) -> Result<Vec<u8>> {
    let (pw, ph) = r.projector.size();
    let shown = r.projector.show(&RgbFrame::uniform(pw, ph, [0, 0, 0]))?;
    loop {
        let f = r.camera.grab()?;
        if f.timestamp >= shown + r.settle {
            return Ok(f.pixels);
        }
    }
}

fn angle_deg(a: DMat3, b: DMat3) -> f64 {
    let r = a * b.transpose();
    ((r.x_axis.x + r.y_axis.y + r.z_axis.z - 1.0) * 0.5).clamp(-1.0, 1.0).acos().to_degrees()
}

pub fn run(args: &Args) -> Result<ExitCode> {
    if let Some(Sub::Procam(a)) = &args.command {
        return crate::procam::run(a);
    }
    let started = Instant::now();
    let rig = rig::Rig::load_or_builtin(&args.rig)?;
    let placed = rig.place()?;
    let board = parse_board(args)?;
    if args.poses < calibration::MIN_POSES {
        bail!(
            "--poses {}: calibration needs at least {} board poses (8 to 12 is usual)",
            args.poses,
            calibration::MIN_POSES
        );
    }
    let mut r = open(&rig, args, &placed.proxy)?;
    let (pw, ph) = r.projector.size();
    let gray = GrayCode::new(pw, ph, args.gray_step)?;
    let t = Thresholds { black: args.black_threshold, white: args.white_threshold };
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    eprintln!(
        "camera: {}\nprojector: {}\noperator: {}",
        r.camera.describe(),
        r.projector.describe(),
        r.operator.describe()
    );
    let phase = calibration::PhaseShift::for_gray(pw, ph, args.gray_step)?;
    let bar = indicatif::ProgressBar::new(((args.poses + 1) * gray.frame_count() + phase.frame_count()) as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg:>12} [{bar:40}] {pos}/{len} frames, {eta} left")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );

    // Board poses.
    let mut poses = Vec::new();
    let mut results = Vec::new();
    for k in 0..args.poses {
        bar.set_message(format!("pose {}", k + 1));
        r.operator.prepare(&Setup::Board { index: k, total: args.poses, board })?;
        let dir = args.out.join("captures").join(format!("capture_{k:02}"));
        std::fs::create_dir_all(&dir)?;
        let frames = capture(&mut r, &gray, &dir, &bar)?;
        let p = calibration::process_pose(&frames, &board, &gray, t, None)?;
        if !p.board_found {
            bar.println(format!(
                "capture_{k:02}: board not found in the white frame; skipped (move it fully into view)"
            ));
        } else if p.corners.both.len() < calibration::MIN_CORNERS {
            let why = p.decoded.require_coverage(
                &format!("capture_{k:02}"),
                0.02,
                "hold the board wholly in the projector's light, or raise --gray-step if the stripes are finer than the camera resolves",
            );
            bar.println(format!(
                "capture_{k:02}: only {} of {} corners carried into the projector; skipped{}",
                p.corners.both.len(),
                p.corners.camera.len(),
                why.err().map_or_else(String::new, |e| format!(" ({e})"))
            ));
        }
        poses.push(reports::CalibrationPose {
            name: frames.name.clone(),
            board_found: p.board_found,
            camera_corners: p.corners.camera.len(),
            projector_corners: p.projector_corners.len(),
            decoded_coverage: p.coverage,
            rms_px: None,
        });
        results.push(p.corners);
    }
    let (cw, ch) = frames_size(&r);
    // The plate anchor: the board on the plate, seen by the camera alone.
    let anchor = match geometry::board::anchor_spot(&r.design_camera, &board, &rig.plate, &placed.proxy) {
        Some(pose) => {
            bar.set_message("plate anchor");
            r.operator.prepare(&Setup::PlateAnchor { board, pose })?;
            let frame = grab_unlit(&mut r)?;
            base::png::write_gray8(&args.out.join("captures").join("plate_anchor.png"), cw, ch, &frame)?;
            match calibration::find_board(&frame, cw, ch, board.cols, board.rows)? {
                Some(found) => {
                    let corners: Vec<([f64; 3], [f64; 2])> =
                        board.corners().iter().zip(&found).map(|(o, p)| (o.to_array(), *p)).collect();
                    Some((pose, corners))
                }
                None => {
                    bar.println("plate anchor: board not found; the proxy's offset is not measured");
                    None
                }
            }
        }
        None => None,
    };
    // The proxy.
    bar.set_message("proxy");
    r.operator.prepare(&Setup::Proxy)?;
    let dir = args.out.join("captures").join("proxy");
    std::fs::create_dir_all(&dir)?;
    let frames = capture(&mut r, &gray, &dir, &bar)?;
    // Then the fringes that make the proxy's decoding sub-pixel (`phase_NN.png` beside the
    // Gray code).
    let fringes = capture_sequence(&mut r, phase.frame_count(), |k| phase.frame(k), "phase", &dir, &bar)?;
    bar.finish_and_clear();
    let refs: Vec<&[u8]> = frames.frames.iter().map(|f| f.as_slice()).collect();
    let coarse = gray.decode(&refs, cw, ch, t)?;
    let refs: Vec<&[u8]> = fringes.frames.iter().map(|f| f.as_slice()).collect();
    let (decoded, phase_refined) = phase.refine(&coarse, &refs, args.gray_step, f64::from(args.white_threshold))?;
    decoded.require_coverage(
        "the proxy",
        0.01,
        "aim the camera and the projector at the proxy, take the board away, and lower --black-threshold if the proxy is dim",
    )?;
    let camera_only: Vec<Vec<([f64; 3], [f64; 2])>> = anchor.iter().map(|(_, c)| c.clone()).collect();
    let stereo =
        calibration::calibrate(&results, &camera_only, [cw, ch], [pw, ph], None, calibration::LensModel::Radial)?;
    let mut used = stereo.per_pose_rms.iter();
    for (pose, res) in poses.iter_mut().zip(&results) {
        if res.both.len() >= 6 {
            pose.rms_px = used.next().copied();
        }
    }
    let anchor = match &anchor {
        // With the stereo fit's camera, the one the proxy is triangulated with: the lens's
        // errors then move the plate and the proxy alike and cancel in the proxy's offset.
        Some((pose, corners)) => Some(calibration::camera_from_anchor(&stereo.camera, corners, pose)?),
        None => None,
    };

    // Coarse to fine: aligned on the Gray code's cloud from the design pose (robust to a proxy
    // centimetres off), then on the fringes' from there (the residuals halve).
    let coarse_cloud = calibration::triangulate(&stereo, &coarse, 2.0);
    let a0 = calibration::align(
        &placed.proxy,
        &stereo,
        cw,
        &coarse_cloud,
        &calibration::lit_border(&coarse),
        r.design_camera.rotation,
        r.design_camera.position,
    );
    let cloud = calibration::triangulate(&stereo, &decoded, 2.0);
    let a = calibration::align(
        &placed.proxy,
        &stereo,
        cw,
        &cloud,
        &calibration::lit_border(&decoded),
        a0.rotation,
        a0.position,
    );
    write_residuals(&args.out.join("proxy_residuals.png"), cw, ch, &cloud, &a.residuals_mm)?;
    let centre = placed.proxy.aabb().map_or(DVec3::ZERO, |b| b.center());
    let offset = anchor.map(|an| calibration::proxy_offset(an, (a.rotation, a.position), centre));

    let mut cal = Calibration { stereo: stereo.clone(), camera_in_plate: None, rig: Some(rig.name.clone()) };
    cal.set_camera_pose(a.rotation, a.position);
    cal.save(&args.out.join("calibration.yaml"))?;
    let projector = cal.projector_lens().context("the projector's pose")?.pinhole;
    let truth = r.truth.map(|t| reports::CalibrationTruth {
        pose_error_mm: (projector.position - t.projector.position).length(),
        pose_error_deg: angle_deg(projector.rotation, t.projector.rotation),
        proxy_shift_mm: t.proxy_shift_mm.to_array(),
        proxy_offset_error_mm: offset.map(|o| (o.1 - t.proxy_shift_mm).length()),
    });
    let report = reports::CalibrationReport {
        rig: rig.name.clone(),
        camera_reprojection_rms_px: stereo.camera_rms,
        projector_reprojection_rms_px: stereo.projector_rms,
        stereo_rms_px: stereo.rms,
        proxy_alignment_rms_mm: a.rms_mm,
        proxy_points: a.inliers,
        proxy_decoded_coverage: decoded.coverage(),
        proxy_phase_refined: phase_refined,
        proxy_offset_mm: offset.map(|o| o.1.to_array()),
        proxy_offset_deg: offset.map(|o| o.2.to_degrees()),
        projector_position_mm: projector.position.to_array(),
        poses,
        truth,
        seconds: started.elapsed().as_secs_f64(),
    };
    let json = serde_json::to_string_pretty(&report)?;
    base::write_atomic(&args.out.join("report.json"), |w| w.write_all(json.as_bytes()))?;
    println!(
        "{}: camera {:.3} px, projector {:.3} px RMS; proxy aligned to {:.3} mm RMS over {} points",
        rig.name, report.camera_reprojection_rms_px, report.projector_reprojection_rms_px, a.rms_mm, a.inliers
    );
    if let Some(o) = &report.proxy_offset_mm {
        println!(
            "proxy off its design place by ({:.2}, {:.2}, {:.2}) mm, {:.3} deg",
            o[0],
            o[1],
            o[2],
            report.proxy_offset_deg.unwrap_or(f64::NAN)
        );
    }
    if let Some(t) = &report.truth {
        println!("against the simulated truth: projector {:.3} mm, {:.4} deg", t.pose_error_mm, t.pose_error_deg);
    }
    println!("wrote {}", args.out.join("calibration.yaml").display());
    Ok(ExitCode::SUCCESS)
}

fn frames_size(r: &Rigged) -> (usize, usize) {
    r.camera.size()
}

/// Signed distance of each triangulated proxy point from the aligned mesh, as a picture: blue
/// where the proxy lies behind its design surface, red where in front, white on it (full colour
/// at 2 mm); black where nothing was measured.
fn write_residuals(path: &Path, w: usize, h: usize, cloud: &[calibration::CloudPoint], res: &[f64]) -> Result<()> {
    let mut rgb = vec![0u8; w * h * 3];
    for (c, r) in cloud.iter().zip(res) {
        if !r.is_finite() {
            continue;
        }
        let s = (r / 2.0).clamp(-1.0, 1.0);
        let (a, b) = ((255.0 * (1.0 - s.abs())) as u8, 255u8);
        let px = if s >= 0.0 { [b, a, a] } else { [a, a, b] };
        rgb[c.pixel * 3..c.pixel * 3 + 3].copy_from_slice(&px);
    }
    base::png::write_rgb8(path, w, h, &rgb)?;
    Ok(())
}
