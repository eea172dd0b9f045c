//! Opening devices from the rig file's backend strings ([`rig::DevicesSpec`]).

use rig::{CameraBackend, LedBackend, ProjectorBackend};

use crate::{Camera, DeviceError, IrLeds, Projector, Result};

/// The simulated world the `sim` backends share (one per rig), when the build has them.
#[cfg(feature = "sim")]
pub type SimWorld = crate::sim::World;
/// Stands in for the simulated world in builds without the `sim` feature.
#[cfg(not(feature = "sim"))]
pub enum SimWorld {}

fn camera_name(backend: &CameraBackend) -> String {
    match backend {
        CameraBackend::Sim => "sim".into(),
        CameraBackend::OpenCvIndex(i) => format!("opencv:{i}"),
        CameraBackend::OpenCvPath(p) => format!("opencv:{}", p.display()),
        CameraBackend::File(p) => format!("file:{}", p.display()),
        CameraBackend::Gst(p) => format!("gst:{p}"),
    }
}

/// Open a camera. `ir` picks, for `sim`, the IR camera twin (else the visible one); `world` is
/// the simulated rig the twins share (required for `sim`).
pub fn open_camera(backend: &CameraBackend, ir: bool, world: Option<&SimWorld>) -> Result<Box<dyn Camera>> {
    let device = camera_name(backend);
    match backend {
        CameraBackend::Sim => {
            #[cfg(feature = "sim")]
            {
                let world = world.ok_or_else(|| no_world(&device))?;
                return Ok(if ir { Box::new(world.ir_camera()?) } else { Box::new(world.viewer_camera()?) });
            }
            #[cfg(not(feature = "sim"))]
            {
                let _ = (ir, world);
                Err(DeviceError::NotBuilt { device, feature: "sim" })
            }
        }
        CameraBackend::File(path) if path.is_dir() => Ok(Box::new(crate::replay::ReplayCamera::open(path)?)),
        CameraBackend::File(_) | CameraBackend::OpenCvIndex(_) | CameraBackend::OpenCvPath(_) | CameraBackend::Gst(_) => {
            #[cfg(feature = "opencv")]
            {
                return Ok(Box::new(crate::opencv_camera::OpenCvCamera::open(backend)?));
            }
            #[cfg(not(feature = "opencv"))]
            Err(DeviceError::NotBuilt { device, feature: "opencv" })
        }
    }
}

/// Open a projector.
pub fn open_projector(backend: &ProjectorBackend, world: Option<&SimWorld>) -> Result<Box<dyn Projector>> {
    match backend {
        ProjectorBackend::Sim => {
            #[cfg(feature = "sim")]
            {
                let world = world.ok_or_else(|| no_world("sim"))?;
                return Ok(Box::new(world.projector()));
            }
            #[cfg(not(feature = "sim"))]
            {
                let _ = world;
                Err(DeviceError::NotBuilt { device: "sim".into(), feature: "sim" })
            }
        }
        ProjectorBackend::Images(dir) => {
            let (w, h) = DEFAULT_PROJECTOR_SIZE;
            Ok(Box::new(crate::images::ImageProjector::new(dir, w, h)?))
        }
        ProjectorBackend::Window(monitor) => {
            #[cfg(feature = "window")]
            {
                #[allow(clippy::needless_return, reason = "without the feature, the arm below follows")]
                return Ok(Box::new(crate::window::WindowProjector::open(*monitor)?));
            }
            #[cfg(not(feature = "window"))]
            Err(DeviceError::NotBuilt { device: format!("window:{monitor}"), feature: "window" })
        }
    }
}

/// Open the IR LEDs.
pub fn open_leds(backend: &LedBackend, world: Option<&SimWorld>) -> Result<Box<dyn IrLeds>> {
    match backend {
        LedBackend::Sim => {
            #[cfg(feature = "sim")]
            {
                let world = world.ok_or_else(|| no_world("sim"))?;
                return Ok(Box::new(world.leds()));
            }
            #[cfg(not(feature = "sim"))]
            {
                let _ = world;
                Err(DeviceError::NotBuilt { device: "sim".into(), feature: "sim" })
            }
        }
        LedBackend::Serial { path, baud } => {
            #[cfg(feature = "serial")]
            {
                return Ok(Box::new(crate::serial::SerialLeds::open(path, *baud)?));
            }
            #[cfg(not(feature = "serial"))]
            {
                let _ = baud;
                Err(DeviceError::NotBuilt { device: format!("serial:{}", path.display()), feature: "serial" })
            }
        }
    }
}

/// The size of the image-sink projector: the paper's projector (a 1366 x 768 panel).
pub const DEFAULT_PROJECTOR_SIZE: (usize, usize) = (1366, 768);

#[cfg(feature = "sim")]
fn no_world(device: &str) -> DeviceError {
    DeviceError::Open {
        device: device.into(),
        reason: "a simulated device needs the simulated rig".into(),
        fix: "open it through devices::Devices::open(rig), which builds the simulated rig once".into(),
    }
}
