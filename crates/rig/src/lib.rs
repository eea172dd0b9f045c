//! The rig description: one human-readable TOML file that says which plate, which target and
//! where it sits (and, as the project grows, the projector, cameras and LEDs).
//!
//! This crate parses and validates; it depends on `geometry` only, so every app can read a rig
//! without pulling optics or hardware in. Unknown keys and bad values are errors that name the
//! key. Angles are degrees in the file and radians once parsed.
//!
//! ```toml
//! name = "paper-plane"
//! [plate]            # all optional; defaults are the paper's ASUKA3D488
//! size_mm = [488.0, 488.0]
//! thickness_mm = 5.3
//! pitch_mm = 0.5
//! mirror_height_mm = 1.5
//! [target]
//! builtin = "plane-200"   # or: mesh = "my-target.stl" (relative to this file)
//! distance_mm = 300.0     # reference point (bounding-box centre) under the plate
//! rotation_deg = [45.0, 0.0, 0.0]   # about fixed x, then y, then z
//! offset_mm = [0.0, 0.0]
//! [checks]           # optional, see geometry::CheckConfig
//! clearance_mm = 5.0
//! [optics]           # optional: the plate model
//! preset = "paper"   # or "physical" (glass index 1.52, mirror reflectance 0.87)
//! # refractive_index = 1.52   # overrides the preset
//! # reflectance = 0.87
//! [ir_camera]        # optional: where the touch sensor's IR camera stands (plate frame, mm,
//!                    # on the proxy's side, z > 0); otherwise `default_ir_camera` places one.
//!                    # These are the bunny-ears rig's, aimed at the bunny's ears. Several
//!                    # cameras (up to 4) as [[ir_camera]] tables: touch-eval and the
//!                    # interactive app fuse their views; the live touch app uses the first.
//! position_mm = [147.0, -284.0, 60.0]
//! look_at_mm = [-27.0, 16.0, 260.0]
//! hfov_deg = 16.0
//! resolution = [720, 540]   # optional, the paper's Basler acA720-520um
//! [[ir_leds.bar]]    # optional: the IR LEDs, bars and rings (see `leds`); otherwise four
//!                    # bars beside the plate. This is the paper rig's first bar.
//! from_mm = [-244.0, -264.0, -12.65]
//! to_mm = [244.0, -264.0, -12.65]
//! count = 30
//! channel = 0
//! [devices]          # optional: what drives each device, see `devices`; missing means "sim"
//! ir_camera = "sim"  # or "opencv:0", "file:frames/", "gst:PIPELINE"
//! projector = "sim"  # or "window:1", "images:out/"
//! ir_leds = "sim"    # or "serial:/dev/ttyACM0"
//! ```

mod cameras;
pub mod devices;
pub mod leds;

pub use cameras::{default_camera, default_ir_camera, default_viewpoint};
pub use devices::{CameraBackend, DevicesSpec, LedBackend, ProjectorBackend};
pub use leds::{IrLedsSpec, LedBar, LedRing, PlacedLed};

use std::path::{Path, PathBuf};

use geometry::{
    CheckConfig, GLASS_REFRACTIVE_INDEX, GeometryError, MEASURED_MIRROR_REFLECTANCE, Mesh, Placement, Plate,
};
use glam::DVec2;
use serde::Deserialize;

/// What can go wrong reading a rig.
#[derive(Debug, thiserror::Error)]
pub enum RigError {
    /// The rig file could not be read.
    #[error("{path}: cannot read the rig file: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file is not valid TOML or has unknown keys or wrong types.
    #[error("{origin}: {message}")]
    Syntax {
        /// The file (or `<built-in NAME>`).
        origin: String,
        /// The parser's message, with line, column and key.
        message: String,
    },
    /// A value is out of range.
    #[error("{origin}: {source}")]
    Value {
        /// The file.
        origin: String,
        /// What is wrong, naming the key.
        source: GeometryError,
    },
    /// The target section names neither or both of `builtin` and `mesh`.
    #[error("{origin}: [target] needs exactly one of `builtin = \"NAME\"` ({known}) or `mesh = \"FILE.obj|.stl\"`")]
    TargetSource {
        /// The file.
        origin: String,
        /// The built-in names.
        known: String,
    },
    /// The target mesh could not be loaded or placed.
    #[error("{origin}: target: {source}")]
    Target {
        /// The rig file.
        origin: String,
        /// What went wrong.
        source: GeometryError,
    },
    /// No built-in rig has this name.
    #[error("unknown built-in rig {name:?}; choose one of {known}, or give a path to a .toml file")]
    UnknownRig {
        /// The name.
        name: String,
        /// The known names.
        known: String,
    },
}

/// Where the target's mesh comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum TargetSource {
    /// A built-in target (see `geometry::targets`).
    Builtin(String),
    /// A mesh file (absolute, or resolved against the rig file's folder).
    Mesh(PathBuf),
}

/// A parsed, validated rig.
#[derive(Debug, Clone, PartialEq)]
pub struct Rig {
    /// Its name.
    pub name: String,
    /// Where it came from (a path or `<built-in NAME>`).
    pub origin: String,
    /// The plate.
    pub plate: Plate,
    /// The target's mesh.
    pub target: TargetSource,
    /// Where the target sits.
    pub placement: Placement,
    /// The placement checks' limits.
    pub checks: CheckConfig,
    /// The plate's optical model.
    pub optics: OpticsSpec,
    /// The IR camera's pose and lens, when the rig gives them (the first of `[[ir_camera]]`).
    pub ir_camera: Option<IrCameraSpec>,
    /// The rig's other IR cameras (`[[ir_camera]]` after the first), for touch studies that
    /// fuse several views. The live touch sensor and the device twins use the first.
    pub extra_ir_cameras: Vec<IrCameraSpec>,
    /// The IR LEDs (`[ir_leds]`, [`leds`]), when the rig gives them.
    pub ir_leds: Option<IrLedsSpec>,
    /// Which backend drives each device (`[devices]`; all simulated when absent).
    pub devices: DevicesSpec,
}

/// Where a rig's IR camera stands and what it sees: a pinhole at `position_mm` looking at
/// `look_at_mm` (plate frame, mm: the proxy lies at z > 0), `hfov_deg` across its
/// `resolution` (width, height). As a researcher measures it on a built rig, or as they would
/// aim a camera at the part of the proxy they want to sense. [`IrCameraSpec::pinhole`] turns it
/// into a camera model.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct IrCameraSpec {
    /// The camera's centre of projection (mm).
    #[serde(deserialize_with = "geometry::exact::array")]
    pub position_mm: [f64; 3],
    /// The point at the image's centre (mm).
    #[serde(deserialize_with = "geometry::exact::array")]
    pub look_at_mm: [f64; 3],
    /// Horizontal field of view (degrees).
    pub hfov_deg: f64,
    /// Width and height in pixels.
    #[serde(default = "IrCameraSpec::default_resolution", deserialize_with = "geometry::exact::array")]
    pub resolution: [usize; 2],
}

impl IrCameraSpec {
    fn default_resolution() -> [usize; 2] {
        [720, 540]
    }

    /// Check the values (the camera's side of a plate of `thickness_mm` is checked by
    /// [`Rig::parse`]): errors name `ir_camera.*`.
    pub fn validate(&self) -> Result<(), GeometryError> {
        let bad = |field: &str, value: String, fix: &str| GeometryError::InvalidValue {
            field: format!("ir_camera.{field}"),
            value,
            fix: fix.into(),
        };
        let p = glam::DVec3::from_array(self.position_mm);
        let t = glam::DVec3::from_array(self.look_at_mm);
        if !p.is_finite() {
            return Err(bad("position_mm", format!("{:?}", self.position_mm), "three finite numbers (mm)"));
        }
        if p.z <= 0.0 {
            return Err(bad(
                "position_mm",
                format!("{:?}", self.position_mm),
                "the camera looks at the proxy, so it stands on the proxy's side of the plate (z > 0)",
            ));
        }
        if !t.is_finite() || (t - p).length() < 1.0 {
            return Err(bad(
                "look_at_mm",
                format!("{:?}", self.look_at_mm),
                "three finite numbers (mm), at least 1 mm from position_mm",
            ));
        }
        if !(self.hfov_deg > 0.6 && self.hfov_deg < 170.0) {
            return Err(bad("hfov_deg", self.hfov_deg.to_string(), "between 0.6 and 170 degrees"));
        }
        let [w, h] = self.resolution;
        let side = base::limits::MAX_IMAGE_SIDE_PX;
        if w == 0 || h == 0 || w > side || h > side || w.saturating_mul(h) > base::limits::MAX_CAMERA_PIXELS {
            return Err(bad(
                "resolution",
                format!("{:?}", self.resolution),
                "[width, height], at most 16384 a side and 16 megapixels",
            ));
        }
        Ok(())
    }
}

/// The plate model a rig asks for: a preset and optional overrides. The optics crate turns it
/// into numbers; this crate only checks them.
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct OpticsSpec {
    /// `paper` (no refraction, perfect mirrors: the paper's model) or `physical`.
    pub preset: OpticsPreset,
    /// Glass refractive index, overriding the preset.
    pub refractive_index: Option<f64>,
    /// Mirror reflectance per reflection, overriding the preset.
    pub reflectance: Option<f64>,
}

/// The plate model presets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum OpticsPreset {
    /// Index 1, reflectance 1: the paper's model.
    #[default]
    Paper,
    /// Index 1.52, reflectance 0.87: a published MMAP model ([`geometry::GLASS_REFRACTIVE_INDEX`],
    /// [`geometry::MEASURED_MIRROR_REFLECTANCE`]).
    Physical,
}

/// The plate material a rig's [`OpticsSpec`] resolves to: its preset's values after the
/// overrides ([`OpticsSpec::values`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlateMaterial {
    /// Refractive index of the glass between the mirrors (1 = the paper's model).
    pub refractive_index: f64,
    /// Fraction of the energy each reflection keeps (1 = the paper's model).
    pub reflectance: f64,
}

impl OpticsSpec {
    /// The refractive index and reflectance after the overrides.
    pub fn values(&self) -> PlateMaterial {
        let (n, r) = match self.preset {
            OpticsPreset::Paper => (1.0, 1.0),
            OpticsPreset::Physical => (GLASS_REFRACTIVE_INDEX, MEASURED_MIRROR_REFLECTANCE),
        };
        PlateMaterial {
            refractive_index: self.refractive_index.unwrap_or(n),
            reflectance: self.reflectance.unwrap_or(r),
        }
    }

    fn validate(&self) -> Result<(), GeometryError> {
        let PlateMaterial { refractive_index: n, reflectance: r } = self.values();
        if !(n.is_finite() && n >= 1.0) {
            return Err(GeometryError::InvalidValue {
                field: "optics.refractive_index".into(),
                value: n.to_string(),
                fix: format!("must be >= 1 ({GLASS_REFRACTIVE_INDEX} for glass)"),
            });
        }
        if !(r.is_finite() && r > 0.0 && r <= 1.0) {
            return Err(GeometryError::InvalidValue {
                field: "optics.reflectance".into(),
                value: r.to_string(),
                fix: format!("must lie in (0, 1] ({MEASURED_MIRROR_REFLECTANCE} for a measured MMAP)"),
            });
        }
        Ok(())
    }
}

/// A rig's target and proxy, placed in the plate frame.
#[derive(Debug, Clone)]
pub struct PlacedRig {
    /// The target as placed.
    pub target: Mesh,
    /// Its plane-symmetric proxy.
    pub proxy: Mesh,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RigFile {
    name: Option<String>,
    #[serde(default)]
    plate: Plate,
    target: TargetFile,
    #[serde(default)]
    checks: CheckConfig,
    #[serde(default)]
    optics: OpticsSpec,
    /// `[ir_camera]` (one table) or `[[ir_camera]]` (an array of them): read by
    /// [`ir_cameras_of`], so that errors name the camera.
    ir_camera: Option<toml::Value>,
    ir_leds: Option<IrLedsSpec>,
    #[serde(default)]
    devices: devices::DevicesFile,
}

/// The most IR cameras a rig may give.
pub const MAX_IR_CAMERAS: usize = 4;

/// The cameras of a rig file's `ir_camera`: one table (`[ir_camera]`) or an array of tables
/// (`[[ir_camera]]`, at most [`MAX_IR_CAMERAS`]), each checked, errors naming `ir_camera.KEY`
/// or `ir_camera[K].KEY`.
fn ir_cameras_of(value: Option<toml::Value>, origin: &str, plate: &Plate) -> Result<Vec<IrCameraSpec>, RigError> {
    let syntax = |message: String| RigError::Syntax { origin: origin.into(), message };
    let (tables, array) = match value {
        None => return Ok(Vec::new()),
        Some(toml::Value::Array(a)) => (a, true),
        Some(v @ toml::Value::Table(_)) => (vec![v], false),
        Some(other) => {
            return Err(syntax(format!(
                "ir_camera: expected a table ([ir_camera]) or an array of tables ([[ir_camera]]), found {}",
                other.type_str()
            )));
        }
    };
    if array && (tables.is_empty() || tables.len() > MAX_IR_CAMERAS) {
        return Err(RigError::Value {
            origin: origin.into(),
            source: GeometryError::InvalidValue {
                field: "ir_camera".into(),
                value: format!("{} cameras", tables.len()),
                fix: format!("give 1 to {MAX_IR_CAMERAS} [[ir_camera]] tables"),
            },
        });
    }
    let face = 0.5 * plate.thickness_mm;
    tables
        .into_iter()
        .enumerate()
        .map(|(k, v)| {
            let name = if array { format!("ir_camera[{k}]") } else { "ir_camera".to_owned() };
            let c: IrCameraSpec =
                v.try_into().map_err(|e: toml::de::Error| syntax(format!("{name}: {}", e.message())))?;
            let rename = |e: GeometryError| match e {
                GeometryError::InvalidValue { field, value, fix } => {
                    GeometryError::InvalidValue { field: field.replacen("ir_camera", &name, 1), value, fix }
                }
                other => other,
            };
            c.validate().map_err(|e| RigError::Value { origin: origin.into(), source: rename(e) })?;
            // Not inside the plate, nor touching it.
            if c.position_mm[2] <= face + 1.0 {
                return Err(RigError::Value {
                    origin: origin.into(),
                    source: GeometryError::InvalidValue {
                        field: format!("{name}.position_mm"),
                        value: format!("{:?}", c.position_mm),
                        fix: format!(
                            "z must clear the plate's proxy-side face (z = {face} mm) by more than 1 mm; \
                             a camera stands beside the proxy, outside the plate's footprint"
                        ),
                    },
                });
            }
            Ok(c)
        })
        .collect()
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TargetFile {
    builtin: Option<String>,
    mesh: Option<PathBuf>,
    distance_mm: f64,
    #[serde(default, deserialize_with = "geometry::exact::array")]
    rotation_deg: [f64; 3],
    #[serde(default, deserialize_with = "geometry::exact::array")]
    offset_mm: [f64; 2],
}

impl Rig {
    /// Names of the built-in rigs.
    pub fn builtin_names() -> Vec<&'static str> {
        fixtures::RIGS.iter().map(|(n, _)| *n).collect()
    }

    /// A built-in rig by name (`paper-plane`, `paper-bunny`, `hemisphere`, `square-50`).
    pub fn builtin(name: &str) -> Result<Rig, RigError> {
        let text = fixtures::rig_text(name)
            .ok_or_else(|| RigError::UnknownRig { name: name.into(), known: Self::builtin_names().join(", ") })?;
        Self::parse(text, &format!("<built-in {name}>"), None)
    }

    /// A rig from a file path, or a built-in rig when `spec` names one and is not a file (a
    /// folder of that name in the working directory does not hide the built-in rig). A name
    /// that is neither a file nor a built-in rig, and does not look like a path, is reported
    /// with the built-in names ([`RigError::UnknownRig`]), so that `paper-plain` says what
    /// was meant.
    pub fn load_or_builtin(spec: &str) -> Result<Rig, RigError> {
        let path = Path::new(spec);
        if !path.is_file() && fixtures::rig_text(spec).is_some() {
            return Self::builtin(spec);
        }
        let looks_like_a_path = spec.contains(['/', '\\']) || path.extension().is_some();
        if !path.exists() && !looks_like_a_path {
            return Err(RigError::UnknownRig { name: spec.into(), known: Self::builtin_names().join(", ") });
        }
        Self::load(path)
    }

    /// Read a rig file. A relative `target.mesh` is resolved against the file's folder.
    pub fn load(path: &Path) -> Result<Rig, RigError> {
        let text = std::fs::read_to_string(path).map_err(|source| RigError::Io { path: path.to_owned(), source })?;
        Self::parse(&text, &path.display().to_string(), path.parent())
    }

    /// Parse rig text. `origin` names it in errors; `base` resolves relative mesh paths.
    pub fn parse(text: &str, origin: &str, base: Option<&Path>) -> Result<Rig, RigError> {
        let file: RigFile = toml::from_str(text)
            .map_err(|e| RigError::Syntax { origin: origin.into(), message: e.to_string().trim_end().to_owned() })?;
        let value_err = |source| RigError::Value { origin: origin.into(), source };
        file.plate.validate().map_err(value_err)?;
        file.checks.validate().map_err(value_err)?;
        file.optics.validate().map_err(value_err)?;
        let mut ir_cameras = ir_cameras_of(file.ir_camera, origin, &file.plate)?.into_iter();
        if let Some(l) = &file.ir_leds {
            l.validate(&file.plate).map_err(value_err)?;
        }
        let t = file.target;
        let target = match (t.builtin, t.mesh) {
            (Some(name), None) => {
                if !geometry::targets::BUILTIN_NAMES.contains(&name.as_str()) {
                    return Err(value_err(GeometryError::UnknownBuiltin {
                        name,
                        known: geometry::targets::BUILTIN_NAMES.join(", "),
                    }));
                }
                TargetSource::Builtin(name)
            }
            (None, Some(mesh)) => TargetSource::Mesh(match base {
                Some(b) if mesh.is_relative() => b.join(mesh),
                _ => mesh,
            }),
            _ => {
                return Err(RigError::TargetSource {
                    origin: origin.into(),
                    known: geometry::targets::BUILTIN_NAMES.join(", "),
                });
            }
        };
        let mut placement = Placement::new(t.distance_mm, t.rotation_deg);
        placement.offset_mm = DVec2::from_array(t.offset_mm);
        placement.validate().map_err(value_err)?;
        Ok(Rig {
            name: file.name.unwrap_or_else(|| origin.to_owned()),
            origin: origin.into(),
            plate: file.plate,
            target,
            placement,
            checks: file.checks,
            optics: file.optics,
            ir_camera: ir_cameras.next(),
            devices: file.devices.parse(base, ir_cameras.len()).map_err(value_err)?,
            extra_ir_cameras: ir_cameras.collect(),
            ir_leds: file.ir_leds,
        })
    }

    /// The target mesh in its own frame.
    pub fn target_mesh(&self) -> Result<Mesh, RigError> {
        let target_err = |source| RigError::Target { origin: self.origin.clone(), source };
        match &self.target {
            TargetSource::Builtin(name) => geometry::targets::builtin(name).map_err(target_err),
            TargetSource::Mesh(path) => geometry::io::load_mesh(path).map_err(target_err),
        }
    }

    /// The target placed under the plate, and its proxy.
    pub fn place(&self) -> Result<PlacedRig, RigError> {
        let mesh = self.target_mesh()?;
        let target =
            self.placement.place(&mesh).map_err(|source| RigError::Target { origin: self.origin.clone(), source })?;
        let proxy = geometry::proxy_of(&target);
        Ok(PlacedRig { target, proxy })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_builtin_rig_parses_and_passes_its_checks() {
        for name in Rig::builtin_names() {
            let rig = Rig::builtin(name).expect(name);
            let placed = rig.place().expect(name);
            let report =
                geometry::check_placement(&placed.target, &placed.proxy, &rig.plate, &rig.placement, &rig.checks);
            for c in &report.checks {
                assert!(c.passed, "{name}: check {} failed: {} {} ({})", c.name, c.figure, c.unit, c.detail);
            }
            assert!(report.passed);
        }
    }

    #[test]
    fn a_rig_without_an_ir_camera_leaves_it_to_the_simulation_and_one_with_keeps_its_pose() {
        assert_eq!(Rig::builtin("paper-bunny").unwrap().ir_camera, None);
        let c = Rig::builtin("bunny-ears").unwrap().ir_camera.expect("bunny-ears gives its IR camera");
        assert_eq!(c.resolution, [720, 540]);
        assert!(c.position_mm[2] > 0.0 && c.hfov_deg > 0.6);
        // The same plate, bunny and placement as paper-bunny: only the camera differs.
        let (ears, bunny) = (Rig::builtin("bunny-ears").unwrap(), Rig::builtin("paper-bunny").unwrap());
        assert_eq!(
            (ears.plate, &ears.target, ears.placement, ears.checks, ears.optics),
            (bunny.plate, &bunny.target, bunny.placement, bunny.checks, bunny.optics)
        );
    }

    #[test]
    fn paper_plane_is_the_paper_setup() {
        let rig = Rig::builtin("paper-plane").unwrap();
        assert_eq!(rig.plate, Plate::default());
        assert_eq!(rig.placement.distance_mm, 300.0);
        assert!((rig.placement.rotation_rad.x - 45f64.to_radians()).abs() < 1e-15);
        let placed = rig.place().unwrap();
        let bb = placed.target.aabb().unwrap();
        assert!((bb.center().z + 300.0).abs() < 1e-9);
    }

    fn parse(text: &str) -> Result<Rig, RigError> {
        Rig::parse(text, "test.toml", None)
    }

    #[test]
    fn several_ir_cameras_are_read_in_order_and_each_is_checked_by_name() {
        let cam = |x: f64, fov: f64| {
            format!("[[ir_camera]]\nposition_mm = [{x}, -300, 60]\nlook_at_mm = [0, 0, 300]\nhfov_deg = {fov}\n")
        };
        let target = "[target]\nbuiltin = \"bunny\"\ndistance_mm = 300\n";
        let rig = parse(&format!("{}{}{target}", cam(100.0, 20.0), cam(-100.0, 25.0))).unwrap();
        assert_eq!(rig.ir_camera.unwrap().position_mm, [100.0, -300.0, 60.0]);
        assert_eq!(rig.extra_ir_cameras.len(), 1);
        assert_eq!(rig.extra_ir_cameras[0].hfov_deg, 25.0);
        // The second camera's bad lens is named as the second's.
        let e = parse(&format!("{}{}{target}", cam(100.0, 20.0), cam(-100.0, 190.0))).unwrap_err().to_string();
        assert!(e.contains("ir_camera[1].hfov_deg"), "{e}");
        // Its unknown key too.
        let e = parse(&format!("{}{}hfv = 3\n{target}", cam(100.0, 20.0), cam(-100.0, 20.0))).unwrap_err().to_string();
        assert!(e.contains("ir_camera[1]") && e.contains("hfv"), "{e}");
        // At most four.
        let five: String = (0..5).map(|k| cam(100.0 + k as f64, 20.0)).collect();
        let e = parse(&format!("{five}{target}")).unwrap_err().to_string();
        assert!(e.contains("ir_camera") && e.contains("5 cameras"), "{e}");
        // Neither a table nor an array of tables.
        let e = parse(&format!("ir_camera = 3\n{target}")).unwrap_err().to_string();
        assert!(e.contains("ir_camera") && e.contains("integer"), "{e}");
        // The further cameras' backends: simulated unless given, one per further camera.
        let two = format!("{}{}{target}", cam(100.0, 20.0), cam(-100.0, 25.0));
        assert_eq!(rig.devices.extra_ir_cameras, vec![CameraBackend::Sim]);
        let given = parse(&format!("{two}[devices]\nextra_ir_cameras = [\"opencv:1\"]\n")).unwrap();
        assert_eq!(given.devices.extra_ir_cameras, vec![CameraBackend::OpenCvIndex(1)]);
        let e = parse(&format!("{two}[devices]\nextra_ir_cameras = [\"sim\", \"sim\"]\n")).unwrap_err().to_string();
        assert!(e.contains("devices.extra_ir_cameras") && e.contains("1 in this rig"), "{e}");
        let e = parse(&format!("{two}[devices]\nextra_ir_cameras = [\"usb\"]\n")).unwrap_err().to_string();
        assert!(e.contains("devices.extra_ir_cameras[0]"), "{e}");
        // A device first camera and no key: no further camera is opened (none simulated).
        let device = parse(&format!("{two}[devices]\nir_camera = \"opencv:0\"\n")).unwrap();
        assert!(device.devices.extra_ir_cameras.is_empty());
        assert_eq!(device.extra_ir_cameras.len(), 1, "the table stays for the touch studies");
    }

    #[test]
    fn unknown_key_is_named() {
        let e = parse("[target]\nbuiltin = \"bunny\"\ndistance_mm = 300\ncolour = 3\n").unwrap_err().to_string();
        assert!(e.contains("colour"), "{e}");
        let e =
            parse("[plate]\npitch = 0.5\n[target]\nbuiltin = \"bunny\"\ndistance_mm = 300\n").unwrap_err().to_string();
        assert!(e.contains("pitch"), "{e}");
    }

    #[test]
    fn bad_values_name_the_key() {
        let cases = [
            ("[plate]\npitch_mm = -0.5\n[target]\nbuiltin = \"bunny\"\ndistance_mm = 300\n", "plate.pitch_mm"),
            (
                "[plate]\nmirror_height_mm = nan\n[target]\nbuiltin = \"bunny\"\ndistance_mm = 300\n",
                "plate.mirror_height_mm",
            ),
            ("[target]\nbuiltin = \"bunny\"\ndistance_mm = 0\n", "target.distance_mm"),
            ("[target]\nbuiltin = \"bunny\"\ndistance_mm = inf\n", "target.distance_mm"),
            ("[target]\nbuiltin = \"teapot\"\ndistance_mm = 300\n", "teapot"),
            ("[target]\ndistance_mm = 300\n", "exactly one of"),
            ("[target]\nbuiltin = \"bunny\"\nmesh = \"a.obj\"\ndistance_mm = 300\n", "exactly one of"),
            ("[target]\nbuiltin = \"bunny\"\ndistance_mm = \"far\"\n", "distance_mm"),
            ("[checks]\nclearance_mm = -1\n[target]\nbuiltin = \"bunny\"\ndistance_mm = 300\n", "checks.clearance_mm"),
            ("this is not toml", "test.toml"),
            ("[plate]\npitch_mm = 0.001\n[target]\nbuiltin = \"bunny\"\ndistance_mm = 300\n", "plate.pitch_mm"),
            ("[plate]\nsize_mm = [1e9, 488]\n[target]\nbuiltin = \"bunny\"\ndistance_mm = 300\n", "plate.size_mm"),
            // Arrays of the wrong length are refused, not cut to length.
            ("[plate]\nsize_mm = [488, 488, 5]\n[target]\nbuiltin = \"bunny\"\ndistance_mm = 300\n", "size_mm"),
            ("[target]\nbuiltin = \"bunny\"\ndistance_mm = 300\nrotation_deg = [45, 0, 0, 9]\n", "rotation_deg"),
            (
                "[checks]\nplate_samples = 100000\n[target]\nbuiltin = \"bunny\"\ndistance_mm = 300\n",
                "checks.plate_samples",
            ),
            ("[optics]\npreset = \"glass\"\n[target]\nbuiltin = \"bunny\"\ndistance_mm = 300\n", "preset"),
            ("[optics]\nreflectance = 1.2\n[target]\nbuiltin = \"bunny\"\ndistance_mm = 300\n", "optics.reflectance"),
            (
                "[optics]\nrefractive_index = 0.5\n[target]\nbuiltin = \"bunny\"\ndistance_mm = 300\n",
                "optics.refractive_index",
            ),
            (
                "[ir_camera]\nposition_mm = [0, 0, -10]\nlook_at_mm = [0, 0, 300]\nhfov_deg = 20\n[target]\nbuiltin = \"bunny\"\ndistance_mm = 300\n",
                "ir_camera.position_mm",
            ),
            (
                "[ir_camera]\nposition_mm = [0, 0, 10]\nlook_at_mm = [0, 0, 10]\nhfov_deg = 20\n[target]\nbuiltin = \"bunny\"\ndistance_mm = 300\n",
                "ir_camera.look_at_mm",
            ),
            (
                "[ir_camera]\nposition_mm = [0, 0, 10]\nlook_at_mm = [0, 0, 300]\nhfov_deg = 180\n[target]\nbuiltin = \"bunny\"\ndistance_mm = 300\n",
                "ir_camera.hfov_deg",
            ),
            (
                "[ir_camera]\nposition_mm = [0, 0, 10]\nlook_at_mm = [0, 0, 300]\nhfov_deg = 20\nresolution = [0, 540]\n[target]\nbuiltin = \"bunny\"\ndistance_mm = 300\n",
                "ir_camera.resolution",
            ),
            (
                "[ir_camera]\nposition_mm = [0, 0, 10]\nhfov_deg = 20\n[target]\nbuiltin = \"bunny\"\ndistance_mm = 300\n",
                "look_at_mm",
            ),
            (
                "[ir_camera]\nposition_mm = [0, 0, 2]\nlook_at_mm = [0, 0, 300]\nhfov_deg = 20\n[target]\nbuiltin = \"bunny\"\ndistance_mm = 300\n",
                "plate's proxy-side face",
            ),
            (
                "[ir_camera]\nposition_mm = [0, 0, 10]\nlook_at_mm = [0, 0, 300]\nhfov_deg = 20\nresolution = [20000, 100]\n[target]\nbuiltin = \"bunny\"\ndistance_mm = 300\n",
                "ir_camera.resolution",
            ),
        ];
        for (text, needle) in cases {
            let e = parse(text).unwrap_err().to_string();
            assert!(e.contains(needle), "expected {needle:?} in {e:?}");
        }
    }

    #[test]
    fn a_mistyped_builtin_name_lists_the_builtin_rigs() {
        let e = Rig::load_or_builtin("paper-plain").unwrap_err();
        assert!(matches!(&e, RigError::UnknownRig { name, .. } if name == "paper-plain"), "{e}");
        for name in Rig::builtin_names() {
            assert!(e.to_string().contains(name), "{e}");
        }
        // A path is read as a file, and its absence said as such.
        let e = Rig::load_or_builtin("rigs/mine.toml").unwrap_err();
        assert!(matches!(e, RigError::Io { .. }), "{e}");
    }

    #[test]
    fn mesh_path_is_relative_to_the_rig_file() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::copy(fixtures::path("bunny.obj"), dir.path().join("b.obj")).unwrap();
        let rig_path = dir.path().join("r.toml");
        std::fs::write(&rig_path, "[target]\nmesh = \"b.obj\"\ndistance_mm = 300\nrotation_deg = [90, 0, 0]\n")
            .unwrap();
        let rig = Rig::load(&rig_path).unwrap();
        assert_eq!(rig.target, TargetSource::Mesh(dir.path().join("b.obj")));
        assert_eq!(rig.place().unwrap().target.triangles.len(), 3674);
        let missing = dir.path().join("m.toml");
        std::fs::write(&missing, "[target]\nmesh = \"nope.stl\"\ndistance_mm = 300\n").unwrap();
        let e = Rig::load(&missing).unwrap().place().unwrap_err().to_string();
        assert!(e.contains("nope.stl") && e.contains("reading"), "{e}");
    }
}
