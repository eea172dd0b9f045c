//! The rig file's `[devices]` table: which backend drives each device.
//!
//! ```toml
//! [devices]
//! ir_camera = "sim"            # | "opencv:0" | "opencv:/dev/video2" | "file:PATH" | "gst:PIPELINE"
//! camera = "sim"               # the visible camera, same forms
//! projector = "sim"            # | "window:1" (monitor index) | "images:DIR"
//! ir_leds = "sim"              # | "serial:/dev/ttyACM0"
//! baud = 115200                # the LED board's serial rate
//! extra_ir_cameras = ["opencv:1"]  # one per [[ir_camera]] after the first; missing: all "sim"
//!                              # where ir_camera is "sim", else none opened
//! ```
//! A missing key means `sim`: the simulated twin of that device. `file:PATH` is a folder of PNG
//! frames (replayed in name order) or a video file. The strings are parsed here, so that a typo
//! is an error naming `devices.KEY` when the rig loads, not when a device opens.

use std::path::PathBuf;

use geometry::GeometryError;
use serde::Deserialize;

/// Where a camera's frames come from.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub enum CameraBackend {
    /// The simulated twin.
    Sim,
    /// An OpenCV `VideoCapture` device by index (`opencv:0`).
    OpenCvIndex(u32),
    /// An OpenCV `VideoCapture` device by path (`opencv:/dev/video2`).
    OpenCvPath(PathBuf),
    /// A folder of PNG frames or a video file (`file:PATH`).
    File(PathBuf),
    /// A GStreamer pipeline ending in `appsink` (`gst:PIPELINE`).
    Gst(String),
}

/// Where a projector's frames go.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub enum ProjectorBackend {
    /// The simulated twin (its frames light the simulated proxy).
    Sim,
    /// A borderless fullscreen window on monitor `n` (`window:1`).
    Window(usize),
    /// Every frame written as a PNG into a folder (`images:DIR`).
    Images(PathBuf),
}

/// What drives the IR LEDs.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub enum LedBackend {
    /// The simulated twin (its levels set the simulated LEDs).
    Sim,
    /// The LED board on a serial port (`serial:/dev/ttyACM0`), at `baud`.
    Serial {
        /// The port.
        path: PathBuf,
        /// Its rate.
        baud: u32,
    },
}

/// The parsed `[devices]` table.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct DevicesSpec {
    /// The IR camera that sees the proxy (touch).
    pub ir_camera: CameraBackend,
    /// The visible camera (calibration, closed-loop compensation).
    pub camera: CameraBackend,
    /// The projector that lights the proxy.
    pub projector: ProjectorBackend,
    /// The IR LED bars.
    pub ir_leds: LedBackend,
    /// The rig's further IR cameras (its `[[ir_camera]]` tables after the first), in order: one
    /// backend each (`extra_ir_cameras`). When the key is absent: all simulated where the first
    /// camera is, else none (a device rig opens only the cameras it names).
    pub extra_ir_cameras: Vec<CameraBackend>,
}

impl Default for DevicesSpec {
    fn default() -> Self {
        DevicesSpec {
            ir_camera: CameraBackend::Sim,
            camera: CameraBackend::Sim,
            projector: ProjectorBackend::Sim,
            ir_leds: LedBackend::Sim,
            extra_ir_cameras: Vec::new(),
        }
    }
}

/// The LED board's default serial rate (the firmware's).
pub const DEFAULT_BAUD: u32 = 115_200;

/// The table as written in the file.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct DevicesFile {
    ir_camera: Option<String>,
    camera: Option<String>,
    projector: Option<String>,
    ir_leds: Option<String>,
    baud: Option<u32>,
    extra_ir_cameras: Option<Vec<String>>,
}

fn bad(key: &str, value: &str, fix: &str) -> GeometryError {
    GeometryError::InvalidValue { field: format!("devices.{key}"), value: format!("{value:?}"), fix: fix.into() }
}

/// `(scheme, rest)` of `scheme:rest`, or `(text, "")`.
fn split(text: &str) -> (&str, &str) {
    text.split_once(':').unwrap_or((text, ""))
}

const CAMERA_FORMS: &str =
    "use \"sim\", \"opencv:INDEX\", \"opencv:/dev/videoN\", \"file:FOLDER_OR_VIDEO\" or \"gst:PIPELINE ! appsink\"";

/// Parse a camera backend string (`key` names it in errors).
pub fn parse_camera(key: &str, text: &str) -> Result<CameraBackend, GeometryError> {
    let (scheme, rest) = split(text.trim());
    let need_rest = |what: &str| {
        if rest.trim().is_empty() {
            Err(bad(key, text, &format!("{scheme}: needs {what} after the colon")))
        } else {
            Ok(())
        }
    };
    match scheme {
        "sim" if rest.is_empty() => Ok(CameraBackend::Sim),
        "opencv" => {
            need_rest("a device index or path")?;
            match rest.parse::<u32>() {
                Ok(i) => Ok(CameraBackend::OpenCvIndex(i)),
                Err(_) => Ok(CameraBackend::OpenCvPath(PathBuf::from(rest))),
            }
        }
        "file" => {
            need_rest("a folder of PNG frames or a video file")?;
            Ok(CameraBackend::File(PathBuf::from(rest)))
        }
        "gst" => {
            need_rest("a GStreamer pipeline")?;
            Ok(CameraBackend::Gst(rest.trim().to_owned()))
        }
        _ => Err(bad(key, text, CAMERA_FORMS)),
    }
}

/// Parse a projector backend string.
pub fn parse_projector(text: &str) -> Result<ProjectorBackend, GeometryError> {
    let (scheme, rest) = split(text.trim());
    let forms = "use \"sim\", \"window:MONITOR\" (0 is the first monitor) or \"images:FOLDER\"";
    match scheme {
        "sim" if rest.is_empty() => Ok(ProjectorBackend::Sim),
        "window" => rest
            .parse::<usize>()
            .map(ProjectorBackend::Window)
            .map_err(|_| bad("projector", text, "window: needs a monitor index, as in \"window:1\"")),
        "images" if !rest.trim().is_empty() => Ok(ProjectorBackend::Images(PathBuf::from(rest))),
        _ => Err(bad("projector", text, forms)),
    }
}

/// Parse an LED backend string at `baud`.
pub fn parse_leds(text: &str, baud: u32) -> Result<LedBackend, GeometryError> {
    let (scheme, rest) = split(text.trim());
    match scheme {
        "sim" if rest.is_empty() => Ok(LedBackend::Sim),
        "serial" if !rest.trim().is_empty() => Ok(LedBackend::Serial { path: PathBuf::from(rest), baud }),
        _ => Err(bad("ir_leds", text, "use \"sim\" or \"serial:PORT\" (as in \"serial:/dev/ttyACM0\")")),
    }
}

impl DevicesFile {
    /// Validate and parse; relative paths are resolved against `base` (the rig file's folder).
    /// `extra_cameras` is how many IR cameras the rig has after the first.
    pub(crate) fn parse(
        self,
        base: Option<&std::path::Path>,
        extra_cameras: usize,
    ) -> Result<DevicesSpec, GeometryError> {
        let baud = self.baud.unwrap_or(DEFAULT_BAUD);
        if !(300..=4_000_000).contains(&baud) {
            return Err(bad(
                "baud",
                &baud.to_string(),
                "a serial rate between 300 and 4000000 (the firmware uses 115200)",
            ));
        }
        let resolve = |p: PathBuf| match base {
            Some(b) if p.is_relative() => b.join(p),
            _ => p,
        };
        let camera = |key: &str, v: Option<String>| -> Result<CameraBackend, GeometryError> {
            Ok(match v.map(|v| parse_camera(key, &v)).transpose()?.unwrap_or(CameraBackend::Sim) {
                CameraBackend::File(p) => CameraBackend::File(resolve(p)),
                other => other,
            })
        };
        let ir_camera = camera("ir_camera", self.ir_camera)?;
        let extra_ir_cameras = match self.extra_ir_cameras {
            // Simulated where the first camera is; a rig with a device camera opens no further
            // camera that the key does not name (its tables still serve the touch studies).
            None if ir_camera == CameraBackend::Sim => vec![CameraBackend::Sim; extra_cameras],
            None => Vec::new(),
            Some(list) if list.len() != extra_cameras => {
                return Err(bad(
                    "extra_ir_cameras",
                    &format!("{list:?}"),
                    &format!(
                        "give one backend for each [[ir_camera]] after the first ({extra_cameras} in this rig), or leave the key out to simulate them"
                    ),
                ));
            }
            Some(list) => list
                .into_iter()
                .enumerate()
                .map(|(k, v)| camera(&format!("extra_ir_cameras[{k}]"), Some(v)))
                .collect::<Result<_, _>>()?,
        };
        Ok(DevicesSpec {
            extra_ir_cameras,
            ir_camera,
            camera: camera("camera", self.camera)?,
            projector: match self.projector.map(|v| parse_projector(&v)).transpose()? {
                Some(ProjectorBackend::Images(p)) => ProjectorBackend::Images(resolve(p)),
                Some(other) => other,
                None => ProjectorBackend::Sim,
            },
            ir_leds: self.ir_leds.map(|v| parse_leds(&v, baud)).transpose()?.unwrap_or(LedBackend::Sim),
        })
    }
}

/// As written in a rig file.
impl std::fmt::Display for CameraBackend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CameraBackend::Sim => write!(f, "sim"),
            CameraBackend::OpenCvIndex(i) => write!(f, "opencv:{i}"),
            CameraBackend::OpenCvPath(p) => write!(f, "opencv:{}", p.display()),
            CameraBackend::File(p) => write!(f, "file:{}", p.display()),
            CameraBackend::Gst(p) => write!(f, "gst:{p}"),
        }
    }
}

/// As written in a rig file.
impl std::fmt::Display for ProjectorBackend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ProjectorBackend::Sim => write!(f, "sim"),
            ProjectorBackend::Window(n) => write!(f, "window:{n}"),
            ProjectorBackend::Images(p) => write!(f, "images:{}", p.display()),
        }
    }
}

/// As written in a rig file (the rate apart).
impl std::fmt::Display for LedBackend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LedBackend::Sim => write!(f, "sim"),
            LedBackend::Serial { path, baud } => write!(f, "serial:{} at {baud} baud", path.display()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_documented_form_parses_and_typos_name_the_key() {
        assert_eq!(parse_camera("ir_camera", "sim").unwrap(), CameraBackend::Sim);
        assert_eq!(parse_camera("ir_camera", "opencv:0").unwrap(), CameraBackend::OpenCvIndex(0));
        assert_eq!(
            parse_camera("ir_camera", "opencv:/dev/video2").unwrap(),
            CameraBackend::OpenCvPath("/dev/video2".into())
        );
        assert_eq!(
            parse_camera("camera", "gst:videotestsrc ! appsink").unwrap(),
            CameraBackend::Gst("videotestsrc ! appsink".into())
        );
        assert_eq!(parse_projector("window:1").unwrap(), ProjectorBackend::Window(1));
        // Written back as in the file.
        for text in ["sim", "opencv:0", "opencv:/dev/video2", "file:frames", "gst:videotestsrc ! appsink"] {
            assert_eq!(parse_camera("camera", text).unwrap().to_string(), text);
        }
        assert_eq!(parse_projector("images:out").unwrap().to_string(), "images:out");
        assert_eq!(
            parse_leds("serial:/dev/ttyACM0", 9600).unwrap(),
            LedBackend::Serial { path: "/dev/ttyACM0".into(), baud: 9600 }
        );
        for (got, key) in [
            (parse_camera("ir_camera", "webcam").unwrap_err(), "devices.ir_camera"),
            (parse_camera("camera", "opencv:").unwrap_err(), "devices.camera"),
            (parse_projector("window:left").unwrap_err(), "devices.projector"),
            (parse_leds("usb:1", 9600).unwrap_err(), "devices.ir_leds"),
        ] {
            assert!(got.to_string().contains(key), "{got}");
        }
    }

    #[test]
    fn relative_paths_resolve_against_the_rig_files_folder() {
        let file = DevicesFile { ir_camera: Some("file:frames".into()), ..Default::default() };
        let spec = file.parse(Some(std::path::Path::new("/lab/rig")), 0).unwrap();
        assert_eq!(spec.ir_camera, CameraBackend::File("/lab/rig/frames".into()));
        assert_eq!(spec.projector, ProjectorBackend::Sim);
        let slow = DevicesFile { baud: Some(7), ..Default::default() };
        assert!(slow.parse(None, 0).unwrap_err().to_string().contains("devices.baud"));
    }
}
