//! Captures saved on disk in the layout the common projector-camera tools share (for example
//! kamino410/procam-calibration): one folder a board pose, `capture_*/graycode_*.png`, holding
//! the Gray code of [`GrayCode`] in its order followed by a white and a black frame. Captures
//! taken earlier, on another computer or by another tool calibrate here
//! ([`calibrate_captures`]), again with other thresholds.
//!
//! Folders are taken in natural order (`capture_2` before `capture_10`), frames by the number
//! after `graycode_`; PNG and JPEG are read (colour is converted to luma). Every
//! folder's frame count is checked against the projector size and gray step before any is
//! decoded, so a wrong `--projector-size` fails at once and names the folder.

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::{
    Board, CalibrationError, Decoded, GrayCode, Intrinsics, LensModel, PoseFrames, PoseResult, Result, Stereo,
    Thresholds, process_pose,
};

/// One `capture_*` folder.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CaptureFolder {
    /// The folder's name (`capture_3`).
    pub name: String,
    /// Its path.
    pub path: PathBuf,
    /// Its `graycode_*` frames, in sequence order.
    pub frames: Vec<PathBuf>,
}

const IMAGE_EXTENSIONS: [&str; 3] = ["png", "jpg", "jpeg"];

/// The number that follows `prefix` in `name` (`capture_12` -> 12).
fn index_after(name: &str, prefix: &str) -> Option<u64> {
    let rest = name.strip_prefix(prefix)?;
    let digits: String = rest.chars().take_while(|c| c.is_ascii_digit()).collect();
    digits.parse().ok()
}

fn list(dir: &Path) -> Result<Vec<(String, PathBuf)>> {
    let bad = |e: std::io::Error| CalibrationError::File {
        path: dir.to_owned(),
        action: "listing captures",
        message: format!("{e}; give the folder that holds the capture_* folders"),
    };
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(bad)? {
        let entry = entry.map_err(bad)?;
        out.push((entry.file_name().to_string_lossy().into_owned(), entry.path()));
    }
    Ok(out)
}

/// Every `capture_*` folder under `dir` with its `graycode_*` frames. An error when there is
/// none, or when a folder holds two frames of one number.
pub fn find_captures(dir: &Path) -> Result<Vec<CaptureFolder>> {
    if !dir.is_dir() {
        return Err(CalibrationError::File {
            path: dir.to_owned(),
            action: "listing captures",
            message: "no such folder; give the folder that holds the capture_* folders".into(),
        });
    }
    let mut folders: Vec<(Option<u64>, CaptureFolder)> = Vec::new();
    for (name, path) in list(dir)? {
        if !name.starts_with("capture_") || !path.is_dir() {
            continue;
        }
        let mut frames: Vec<(Option<u64>, String, PathBuf)> = list(&path)?
            .into_iter()
            .filter(|(n, p)| {
                n.starts_with("graycode_")
                    && p.is_file()
                    && p.extension()
                        .is_some_and(|e| IMAGE_EXTENSIONS.contains(&e.to_string_lossy().to_ascii_lowercase().as_str()))
            })
            .map(|(n, p)| (index_after(&n, "graycode_"), n, p))
            .collect();
        frames.sort();
        if let Some(w) = frames.windows(2).find(|w| w[0].0.is_some() && w[0].0 == w[1].0) {
            return Err(CalibrationError::Capture {
                pose: path.display().to_string(),
                reason: format!("{} and {} are both frame {}", w[0].1, w[1].1, w[0].0.unwrap_or_default()),
                fix: "keep one file per frame number".into(),
            });
        }
        folders.push((
            index_after(&name, "capture_"),
            CaptureFolder { name, path, frames: frames.into_iter().map(|f| f.2).collect() },
        ));
    }
    if folders.is_empty() {
        return Err(CalibrationError::Capture {
            pose: dir.display().to_string(),
            reason: "no capture_* folders".into(),
            fix: "give the folder that holds capture_0, capture_1, ... each with graycode_00.png, graycode_01.png, ..."
                .into(),
        });
    }
    folders.sort_by(|a, b| (a.0, &a.1.name).cmp(&(b.0, &b.1.name)));
    Ok(folders.into_iter().map(|f| f.1).collect())
}

/// Check that `folder` holds the frames `gray` implies; the error names the folder, the count,
/// and what the count would mean.
pub fn check_count(folder: &CaptureFolder, gray: &GrayCode) -> Result<()> {
    let n = gray.frame_count();
    if folder.frames.len() == n {
        return Ok(());
    }
    let (cb, rb) = gray.bits();
    Err(CalibrationError::Capture {
        pose: folder.path.display().to_string(),
        reason: format!(
            "{} graycode_* frames where a {}x{} projector with gray step {} gives {n} (2 x {cb} column bits + 2 x {rb} row bits + white + black)",
            folder.frames.len(),
            gray.width,
            gray.height,
            gray.step
        ),
        fix:
            "give the --projector-size and --gray-step the patterns were made with, or capture the whole sequence again"
                .into(),
    })
}

fn read_gray(path: &Path) -> Result<(usize, usize, Vec<u8>)> {
    let bad = |message: String| CalibrationError::File { path: path.to_owned(), action: "reading a capture", message };
    let mut reader = image::ImageReader::open(path)
        .and_then(|r| r.with_guessed_format())
        .map_err(|e| bad(format!("{e}; check that the file exists and can be read")))?;
    let side = base::limits::MAX_IMAGE_SIDE_PX as u32;
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(side);
    limits.max_image_height = Some(side);
    limits.max_alloc = Some(512 << 20);
    reader.limits(limits);
    let fix = format!("give 8-bit PNG or JPEG frames of at most {side} pixels a side");
    let decoder = reader.into_decoder().map_err(|e| bad(format!("{e}; {fix}")))?;
    // The size from the header, before anything is allocated for the pixels.
    let (w, h) = image::ImageDecoder::dimensions(&decoder);
    if (w as usize).saturating_mul(h as usize) > base::limits::MAX_CAMERA_PIXELS {
        return Err(bad(format!(
            "{w}x{h} is more than the {} megapixels a camera frame may have",
            base::limits::MAX_CAMERA_PIXELS / 1_000_000
        )));
    }
    let g = image::DynamicImage::from_decoder(decoder).map_err(|e| bad(format!("{e}; {fix}")))?.into_luma8();
    Ok((g.width() as usize, g.height() as usize, g.into_raw()))
}

/// Read the frames of one folder (in parallel), all of one size.
pub fn load_pose(folder: &CaptureFolder, gray: &GrayCode) -> Result<PoseFrames> {
    check_count(folder, gray)?;
    let frames: Vec<(usize, usize, Vec<u8>)> = folder.frames.par_iter().map(|p| read_gray(p)).collect::<Result<_>>()?;
    let (w, h) = (frames[0].0, frames[0].1);
    if let Some((k, f)) = frames.iter().enumerate().find(|(_, f)| (f.0, f.1) != (w, h)) {
        return Err(CalibrationError::Capture {
            pose: folder.path.display().to_string(),
            reason: format!(
                "{} is {}x{} where {} is {w}x{h}",
                folder.frames[k].display(),
                f.0,
                f.1,
                folder.frames[0].display()
            ),
            fix: "every frame must come from the same camera at the same resolution".into(),
        });
    }
    Ok(PoseFrames { name: folder.name.clone(), width: w, height: h, frames: frames.into_iter().map(|f| f.2).collect() })
}

/// How to calibrate a set of captures.
#[derive(Debug, Clone, PartialEq)]
pub struct ProcamSettings {
    /// The projector's resolution the patterns were made for (pixels).
    pub projector_size: [usize; 2],
    /// The board (its corners and square side; lengths come out in its unit).
    pub board: Board,
    /// The Gray code's cell size (projector pixels).
    pub gray_step: usize,
    /// Decoding thresholds.
    pub thresholds: Thresholds,
    /// Which distortion coefficients to fit.
    pub lens: LensModel,
    /// Hold the camera's intrinsics at these (from [`read_intrinsics`]).
    pub fixed_camera: Option<Intrinsics>,
    /// Local homography window half-size (pixels); `None` for the camera width / 90.
    pub window_half: Option<usize>,
}

/// What one capture folder gave.
#[derive(Debug, Clone)]
pub struct CapturedPose {
    /// The folder.
    pub folder: CaptureFolder,
    /// Whether the board was found in the white frame.
    pub board_found: bool,
    /// Corners found in the camera.
    pub camera_corners: usize,
    /// Corners carried into the projector.
    pub projector_corners: usize,
    /// Share of the camera's pixels decoded.
    pub coverage: f64,
    /// Why the pose was left out, when it was.
    pub skipped: Option<String>,
    /// The pose's camera and projector RMS reprojection error in the stereo fit (px), when used.
    pub rms_px: Option<[f64; 2]>,
}

/// A calibration from captures.
#[derive(Debug, Clone)]
pub struct ProcamCalibration {
    /// The camera, the projector and their pose.
    pub stereo: Stereo,
    /// Every folder, in order, used or not.
    pub poses: Vec<CapturedPose>,
    /// The camera's resolution.
    pub camera_size: [usize; 2],
    /// Seconds spent reading and decoding, and solving.
    pub seconds: [f64; 2],
}

/// Poses with fewer projector corners than this are left out (the stereo fit needs a board's
/// worth of points a view; six is OpenCV's floor for a homography with margin).
pub const MIN_CORNERS: usize = 6;

/// Calibrate the captures under `dir`: every folder's frame count is checked first; then
/// each pose is read, decoded and its corners carried into the projector, one at a time
/// (`each` sees it, with its frames and decoding, for pictures and progress); poses where the
/// board is not found, or too few corners decode, are reported and skipped; then the camera,
/// the projector and their pose are solved.
pub fn calibrate_captures(
    dir: &Path,
    settings: &ProcamSettings,
    mut each: impl FnMut(&CapturedPose, &PoseFrames, &PoseResult) -> Result<()>,
) -> Result<ProcamCalibration> {
    let started = std::time::Instant::now();
    let [pw, ph] = settings.projector_size;
    let gray = GrayCode::new(pw, ph, settings.gray_step)?;
    settings.board.validate_for_stereo().map_err(|e| CalibrationError::InvalidValue {
        field: "board".into(),
        value: format!("{}x{} corners, {} mm", settings.board.cols, settings.board.rows, settings.board.square_mm),
        fix: e.to_string(),
    })?;
    let folders = find_captures(dir)?;
    for f in &folders {
        check_count(f, &gray)?;
    }
    let mut camera_size: Option<([usize; 2], PathBuf)> = None;
    let mut poses = Vec::new();
    let mut corners = Vec::new();
    for folder in folders {
        let frames = load_pose(&folder, &gray)?;
        let size = [frames.width, frames.height];
        match &camera_size {
            None => camera_size = Some((size, folder.path.clone())),
            Some((s, first)) if *s != size => {
                return Err(CalibrationError::Capture {
                    pose: folder.path.display().to_string(),
                    reason: format!(
                        "frames of {}x{} where {} has {}x{}",
                        size[0],
                        size[1],
                        first.display(),
                        s[0],
                        s[1]
                    ),
                    fix: "every capture must come from the same camera at the same resolution".into(),
                });
            }
            Some(_) => {}
        }
        let r = process_pose(&frames, &settings.board, &gray, settings.thresholds, settings.window_half)?;
        let skipped = if !r.board_found {
            Some("the board was not found in the white frame".to_owned())
        } else if r.corners.both.len() < MIN_CORNERS {
            Some(format!(
                "only {} of {} corners had enough decoded pixels around them to carry into the projector: the finest stripes may be narrower than the camera resolves (capture with a larger gray step), the board too dim (lower --black-threshold) or partly outside the projector's light",
                r.corners.both.len(),
                r.corners.camera.len()
            ))
        } else {
            None
        };
        let pose = CapturedPose {
            board_found: r.board_found,
            camera_corners: r.corners.camera.len(),
            projector_corners: r.projector_corners.len(),
            coverage: r.coverage,
            skipped,
            rms_px: None,
            folder,
        };
        each(&pose, &frames, &r)?;
        if pose.skipped.is_none() {
            corners.push(r.corners);
        }
        poses.push(pose);
    }
    let decoding = started.elapsed().as_secs_f64();
    let Some((camera_size, _)) = camera_size else {
        return Err(CalibrationError::Capture {
            pose: dir.display().to_string(),
            reason: "no frames".into(),
            fix: String::new(),
        });
    };
    if let Some(k) = &settings.fixed_camera
        && k.size != camera_size
    {
        return Err(CalibrationError::InvalidValue {
            field: "camera intrinsics".into(),
            value: format!("{}x{}", k.size[0], k.size[1]),
            fix: format!(
                "the captures are {}x{}: give the intrinsics of the camera, at the resolution, that took them",
                camera_size[0], camera_size[1]
            ),
        });
    }
    if corners.len() < crate::MIN_POSES {
        return Err(CalibrationError::TooFewPoses {
            found: corners.len(),
            needed: crate::MIN_POSES,
            fix: format!(
                "capture {} more pose(s) with the whole board in view of the camera and lit by the projector, tilted differently each time ({} of {} folders were usable)",
                crate::MIN_POSES - corners.len(),
                corners.len(),
                poses.len()
            ),
        });
    }
    let solving = std::time::Instant::now();
    let stereo = crate::calibrate(
        &corners,
        &[],
        camera_size,
        settings.projector_size,
        settings.fixed_camera.as_ref(),
        settings.lens,
    )?;
    let mut used = stereo.per_pose_rms.iter();
    for p in poses.iter_mut().filter(|p| p.skipped.is_none()) {
        p.rms_px = used.next().copied();
    }
    Ok(ProcamCalibration { stereo, poses, camera_size, seconds: [decoding, solving.elapsed().as_secs_f64()] })
}

/// Camera intrinsics from a file: OpenCV FileStorage (`.yaml`, `.yml`, `.xml`: a
/// `calibration.yaml` of shadowless, the common procam tools' `cam_int`/`cam_dist`/`img_shape`,
/// or OpenCV's own calibration sample's `camera_matrix`/`distortion_coefficients`/
/// `image_width`/`image_height`), or the JSON of the common procam tools
/// (`{"camera": {"P": [9 values], "distortion": [...], "width": W, "height": H}}`).
pub fn read_intrinsics(path: &Path) -> Result<Intrinsics> {
    let bad = |message: String| CalibrationError::File {
        path: path.to_owned(),
        action: "reading camera intrinsics",
        message,
    };
    if !path.is_file() {
        return Err(bad("no such file".into()));
    }
    let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    let k = if ext == "json" {
        let text = std::fs::read_to_string(path).map_err(|e| bad(e.to_string()))?;
        let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| bad(format!("not JSON: {e}")))?;
        let cam = v.get("camera").unwrap_or(&v);
        let nums = |key: &str| -> Result<Vec<f64>> {
            let a = cam
                .get(key)
                .and_then(|a| a.as_array())
                .ok_or_else(|| bad(format!("`camera.{key}`: missing, or not an array of numbers")))?;
            a.iter().map(|x| x.as_f64().ok_or_else(|| bad(format!("`camera.{key}`: {x} is not a number")))).collect()
        };
        let p = nums("P")?;
        if p.len() != 9 {
            return Err(bad(format!(
                "`camera.P` has {} values; give the 3x3 camera matrix row by row (9 values)",
                p.len()
            )));
        }
        let d = nums("distortion")?;
        let dim = |key: &str| -> Result<usize> {
            cam.get(key)
                .and_then(|x| x.as_u64())
                .map(|x| x as usize)
                .ok_or_else(|| bad(format!("`camera.{key}`: missing, or not a whole number of pixels")))
        };
        Intrinsics {
            size: [dim("width")?, dim("height")?],
            matrix: [[p[0], p[1], p[2]], [p[3], p[4], p[5]], [p[6], p[7], p[8]]],
            distortion: distortion(&d).map_err(|m| bad(format!("`camera.distortion`: {m}")))?,
        }
    } else {
        read_storage(path).map_err(bad)?
    };
    let m = k.matrix;
    let finite = m.iter().flatten().chain(&k.distortion).all(|x| x.is_finite());
    if !finite || m[0][0] <= 0.0 || m[1][1] <= 0.0 || m[2] != [0.0, 0.0, 1.0] || k.size[0] < 2 || k.size[1] < 2 {
        return Err(bad(format!(
            "not a camera matrix of a {}x{} image: {:?} (fx, fy > 0, last row 0 0 1, every value finite)",
            k.size[0], k.size[1], m
        )));
    }
    Ok(k)
}

fn distortion(d: &[f64]) -> std::result::Result<[f64; 5], String> {
    match d.len() {
        0 | 4 | 5 => Ok(std::array::from_fn(|i| d.get(i).copied().unwrap_or(0.0))),
        8 | 12 | 14 if d[5..].iter().all(|x| *x == 0.0) => Ok(std::array::from_fn(|i| d[i])),
        n => Err(format!("{n} coefficients; shadowless takes OpenCV's k1, k2, p1, p2[, k3]")),
    }
}

fn read_storage(path: &Path) -> std::result::Result<Intrinsics, String> {
    use opencv::core::{FileStorage, FileStorage_Mode, Mat};
    use opencv::prelude::*;
    let fs = FileStorage::new(&path.to_string_lossy(), FileStorage_Mode::READ as i32, "")
        .map_err(|e| format!("not OpenCV FileStorage: {}", e.message))?;
    let node = |names: &[&str]| -> Option<(String, Vec<f64>, i32)> {
        names.iter().find_map(|name| {
            let n = fs.get(name).ok()?;
            if n.empty().unwrap_or(true) {
                return None;
            }
            if n.is_real().unwrap_or(false) || n.is_int().unwrap_or(false) {
                return Some((name.to_string(), vec![n.real().ok()?], 1));
            }
            let m = n.mat().ok()?;
            let mut f = Mat::default();
            m.convert_to(&mut f, opencv::core::CV_64F, 1.0, 0.0).ok()?;
            let cols = f.cols();
            let flat = f.reshape(1, 1).ok()?;
            let v = (0..flat.cols()).map(|i| flat.at_2d::<f64>(0, i).copied()).collect::<Result<Vec<f64>, _>>().ok()?;
            Some((name.to_string(), v, cols))
        })
    };
    let (kname, k, _) = node(&["camera_matrix", "cam_int", "K"])
        .ok_or("no camera matrix (a node `camera_matrix`, `cam_int` or `K`)")?;
    if k.len() != 9 {
        return Err(format!("node `{kname}` has {} values, not 3x3", k.len()));
    }
    let d = match node(&["camera_distortion", "distortion_coefficients", "cam_dist", "dist_coeffs", "D"]) {
        Some((name, d, _)) => distortion(&d).map_err(|m| format!("node `{name}`: {m}"))?,
        None => {
            return Err("no distortion (a node `camera_distortion`, `distortion_coefficients` or `cam_dist`)".into());
        }
    };
    let size = if let Some((_, v, _)) = node(&["image_size"]).filter(|n| n.1.len() == 2) {
        [v[0] as usize, v[1] as usize]
    } else if let Some((_, v, _)) = node(&["img_shape"]).filter(|n| n.1.len() == 2) {
        // The common procam tools write numpy's shape: rows (height) first.
        [v[1] as usize, v[0] as usize]
    } else if let (Some((_, w, _)), Some((_, h, _))) = (node(&["image_width"]), node(&["image_height"])) {
        [w[0] as usize, h[0] as usize]
    } else {
        return Err(
            "no image size (`image_size` [w, h], `img_shape` [h, w], or `image_width` and `image_height`)".into()
        );
    };
    Ok(Intrinsics { size, matrix: [[k[0], k[1], k[2]], [k[3], k[4], k[5]], [k[6], k[7], k[8]]], distortion: d })
}

/// A picture of one pose: on the left the white frame, its decoded pixels tinted by their
/// projector coordinates (red across, blue down), the corners the camera found (green where
/// carried into the projector, red where not) joined row by row; on the right the projector's
/// image at the same height, the pixels the camera decoded in gray and the corners at their
/// decoded projector coordinates, joined the same way, so each corner can be followed across.
/// Returns width, height and RGB pixels.
pub fn pose_picture(
    frames: &PoseFrames,
    result: &PoseResult,
    board: &Board,
    projector_size: [usize; 2],
) -> (usize, usize, Vec<u8>) {
    let (cw, ch) = (frames.width, frames.height);
    let [pw, ph] = projector_size;
    let scale = ch as f64 / ph as f64;
    let rw = ((pw as f64 * scale).round() as usize).max(1);
    let (w, h) = (cw + 8 + rw, ch);
    let mut rgb = vec![0u8; w * h * 3];
    let white = &frames.frames[frames.frames.len() - 2];
    let d: &Decoded = &result.decoded;
    for y in 0..ch {
        for x in 0..cw {
            let g = white[y * cw + x] as f64;
            let px = match d.at(x, y) {
                Some(p) => [
                    (0.35 * g + 165.0 * (p[0] as f64 / pw as f64).clamp(0.0, 1.0)) as u8,
                    (0.55 * g) as u8,
                    (0.35 * g + 165.0 * (p[1] as f64 / ph as f64).clamp(0.0, 1.0)) as u8,
                ],
                None => [(0.45 * g) as u8; 3],
            };
            rgb[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&px);
        }
    }
    // The projector panel: where the camera's decoded pixels land.
    let x0 = cw + 8;
    for y in 0..ch {
        for x in 0..cw {
            if let Some(p) = d.at(x, y) {
                let u = x0 + ((p[0] as f64 + 0.5) * scale) as usize;
                let v = ((p[1] as f64 + 0.5) * scale) as usize;
                if u < w && v < h {
                    rgb[(v * w + u) * 3..(v * w + u) * 3 + 3].copy_from_slice(&[70, 70, 70]);
                }
            }
        }
    }
    let mut line = |a: [f64; 2], b: [f64; 2], c: [u8; 3]| {
        let n = ((b[0] - a[0]).abs().max((b[1] - a[1]).abs()).ceil() as usize).max(1);
        for i in 0..=n {
            let t = i as f64 / n as f64;
            let (x, y) = ((a[0] + t * (b[0] - a[0])).round(), (a[1] + t * (b[1] - a[1])).round());
            if x >= 0.0 && y >= 0.0 && (x as usize) < w && (y as usize) < h {
                let k = (y as usize * w + x as usize) * 3;
                rgb[k..k + 3].copy_from_slice(&c);
            }
        }
    };
    let camera: Vec<[f64; 2]> = result.corners.camera.iter().map(|c| c.1).collect();
    let carried: std::collections::HashMap<usize, [f64; 2]> =
        result.projector_corners.iter().map(|p| (p.index, p.projector)).collect();
    let to_panel = |p: [f64; 2]| [x0 as f64 + (p[0] + 0.5) * scale, (p[1] + 0.5) * scale];
    let cols = board.cols;
    for (i, c) in camera.iter().enumerate() {
        if i % cols + 1 < cols && i + 1 < camera.len() {
            line(*c, camera[i + 1], [230, 230, 60]);
            if let (Some(a), Some(b)) = (carried.get(&i), carried.get(&(i + 1))) {
                line(to_panel(*a), to_panel(*b), [230, 230, 60]);
            }
        }
    }
    for (i, c) in camera.iter().enumerate() {
        let colour = if carried.contains_key(&i) { [40, 230, 40] } else { [240, 40, 40] };
        let r = (cw as f64 / 320.0).max(3.0);
        line([c[0] - r, c[1]], [c[0] + r, c[1]], colour);
        line([c[0], c[1] - r], [c[0], c[1] + r], colour);
        if let Some(p) = carried.get(&i) {
            let q = to_panel(*p);
            line([q[0] - r, q[1]], [q[0] + r, q[1]], colour);
            line([q[0], q[1] - r], [q[0], q[1] + r], colour);
        }
    }
    // The panel's frame.
    let (xa, xb) = (x0 as f64, (x0 + rw - 1) as f64);
    let yb = (h - 1) as f64;
    for (a, b) in [([xa, 0.0], [xb, 0.0]), ([xa, yb], [xb, yb]), ([xa, 0.0], [xa, yb]), ([xb, 0.0], [xb, yb])] {
        line(a, b, [120, 120, 200]);
    }
    (w, h, rgb)
}
