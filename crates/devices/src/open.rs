//! Opening devices from the rig file's backend strings ([`rig::DevicesSpec`]).

use rig::{CameraBackend, LedBackend, ProjectorBackend};

use crate::{Camera, DeviceError, IrLeds, Projector, Result};

/// The simulated world the `sim` backends share (one per rig), when the build has them.
#[cfg(feature = "sim")]
pub type SimWorld = crate::sim::World;
/// Stands in for the simulated world in builds without the `sim` feature.
#[cfg(not(feature = "sim"))]
pub enum SimWorld {}

/// Open a camera. `ir` picks, for `sim`, the IR camera twin (else the visible one); `world` is
/// the simulated rig the twins share (required for `sim`).
pub fn open_camera(backend: &CameraBackend, ir: bool, world: Option<&SimWorld>) -> Result<Box<dyn Camera>> {
    match backend {
        CameraBackend::Sim => backends::sim_camera(ir, world),
        CameraBackend::File(path) if path.is_dir() => Ok(Box::new(crate::replay::ReplayCamera::open(path)?)),
        _ => backends::opencv_camera(backend, backend.to_string()),
    }
}

/// Open a projector.
pub fn open_projector(backend: &ProjectorBackend, world: Option<&SimWorld>) -> Result<Box<dyn Projector>> {
    match backend {
        ProjectorBackend::Sim => backends::sim_projector(world),
        ProjectorBackend::Images(dir) => {
            let (w, h) = DEFAULT_PROJECTOR_SIZE;
            Ok(Box::new(crate::images::ImageProjector::new(dir, w, h)?))
        }
        ProjectorBackend::Window(monitor) => backends::window(*monitor),
    }
}

/// Open the IR LEDs.
pub fn open_leds(backend: &LedBackend, world: Option<&SimWorld>) -> Result<Box<dyn IrLeds>> {
    match backend {
        LedBackend::Sim => backends::sim_leds(world),
        LedBackend::Serial { path, baud } => backends::serial(path, *baud),
    }
}

/// Each backend behind its feature, or the error that says which feature brings it.
mod backends {
    #[allow(unused_imports, reason = "which are used depends on the features")]
    use super::{Camera, CameraBackend, DeviceError, IrLeds, Projector, Result, SimWorld};

    #[cfg(feature = "sim")]
    fn world_of(world: Option<&SimWorld>) -> Result<&SimWorld> {
        world.ok_or_else(|| DeviceError::Open {
            device: "sim".into(),
            reason: "a simulated device needs the simulated rig".into(),
            fix: "open it through devices::Devices::open(rig), which builds the simulated rig once".into(),
        })
    }

    #[cfg(feature = "sim")]
    pub fn sim_camera(ir: bool, world: Option<&SimWorld>) -> Result<Box<dyn Camera>> {
        let world = world_of(world)?;
        Ok(if ir { Box::new(world.ir_camera()?) } else { Box::new(world.viewer_camera()?) })
    }
    #[cfg(not(feature = "sim"))]
    pub fn sim_camera(_ir: bool, _world: Option<&SimWorld>) -> Result<Box<dyn Camera>> {
        Err(DeviceError::NotBuilt { device: "sim".into(), feature: "sim" })
    }

    #[cfg(feature = "sim")]
    pub fn sim_projector(world: Option<&SimWorld>) -> Result<Box<dyn Projector>> {
        Ok(Box::new(world_of(world)?.projector()))
    }
    #[cfg(not(feature = "sim"))]
    pub fn sim_projector(_world: Option<&SimWorld>) -> Result<Box<dyn Projector>> {
        Err(DeviceError::NotBuilt { device: "sim".into(), feature: "sim" })
    }

    #[cfg(feature = "sim")]
    pub fn sim_leds(world: Option<&SimWorld>) -> Result<Box<dyn IrLeds>> {
        Ok(Box::new(world_of(world)?.leds()))
    }
    #[cfg(not(feature = "sim"))]
    pub fn sim_leds(_world: Option<&SimWorld>) -> Result<Box<dyn IrLeds>> {
        Err(DeviceError::NotBuilt { device: "sim".into(), feature: "sim" })
    }

    #[cfg(feature = "opencv")]
    pub fn opencv_camera(backend: &CameraBackend, _device: String) -> Result<Box<dyn Camera>> {
        Ok(Box::new(crate::opencv_camera::OpenCvCamera::open(backend)?))
    }
    #[cfg(not(feature = "opencv"))]
    pub fn opencv_camera(_backend: &CameraBackend, device: String) -> Result<Box<dyn Camera>> {
        Err(DeviceError::NotBuilt { device, feature: "opencv" })
    }

    #[cfg(feature = "window")]
    pub fn window(monitor: usize) -> Result<Box<dyn Projector>> {
        Ok(Box::new(crate::window::WindowProjector::open(monitor)?))
    }
    #[cfg(not(feature = "window"))]
    pub fn window(monitor: usize) -> Result<Box<dyn Projector>> {
        Err(DeviceError::NotBuilt { device: format!("window:{monitor}"), feature: "window" })
    }

    #[cfg(feature = "serial")]
    pub fn serial(path: &std::path::Path, baud: u32) -> Result<Box<dyn IrLeds>> {
        Ok(Box::new(crate::serial::SerialLeds::open(path, baud)?))
    }
    #[cfg(not(feature = "serial"))]
    pub fn serial(path: &std::path::Path, _baud: u32) -> Result<Box<dyn IrLeds>> {
        Err(DeviceError::NotBuilt { device: format!("serial:{}", path.display()), feature: "serial" })
    }
}

/// The size of the image-sink projector: the paper's projector (a 1366 x 768 panel).
pub const DEFAULT_PROJECTOR_SIZE: (usize, usize) = (1366, 768);

/// Every device a rig's `[devices]` names, opened; the `sim` ones share one simulated world
/// (built only when one of them is `sim`).
pub struct Devices {
    /// The IR camera (touch).
    pub ir_camera: Box<dyn Camera>,
    /// The visible camera.
    pub camera: Box<dyn Camera>,
    /// The projector.
    pub projector: Box<dyn Projector>,
    /// The IR LEDs.
    pub ir_leds: Box<dyn IrLeds>,
    /// The rig's further IR cameras (its `[[ir_camera]]` tables after the first), in order.
    pub extra_ir_cameras: Vec<Box<dyn Camera>>,
    /// The simulated world's clock for its visible camera twin (which moment of the hand script
    /// it sees); `None` where nothing is simulated.
    #[cfg(feature = "sim")]
    pub viewer_clock: Option<crate::sim::ViewerClock>,
}

impl Devices {
    /// Open all of `rig`'s devices. `sim` configures the simulated world, when one is needed.
    #[cfg(feature = "sim")]
    pub fn open(rig: &rig::Rig, sim: crate::sim::SimConfig) -> Result<Devices> {
        let d = &rig.devices;
        let any_sim = d.ir_camera == CameraBackend::Sim
            || d.extra_ir_cameras.contains(&CameraBackend::Sim)
            || d.camera == CameraBackend::Sim
            || d.projector == ProjectorBackend::Sim
            || d.ir_leds == LedBackend::Sim;
        let world = if any_sim { Some(crate::sim::World::new(rig, sim)?) } else { None };
        Ok(Devices {
            ir_leds: open_leds(&d.ir_leds, world.as_ref())?,
            projector: open_projector(&d.projector, world.as_ref())?,
            ir_camera: open_camera(&d.ir_camera, true, world.as_ref())?,
            camera: open_camera(&d.camera, false, world.as_ref())?,
            extra_ir_cameras: d
                .extra_ir_cameras
                .iter()
                .enumerate()
                .map(|(k, b)| match (b, world.as_ref()) {
                    (CameraBackend::Sim, Some(w)) => Ok(Box::new(w.extra_ir_camera(k)?) as Box<dyn Camera>),
                    _ => open_camera(b, true, None),
                })
                .collect::<Result<_>>()?,
            viewer_clock: world.as_ref().map(crate::sim::World::viewer_clock),
        })
    }

    /// Open all of `rig`'s devices (a build without the simulated twins: none may be `sim`).
    #[cfg(not(feature = "sim"))]
    pub fn open(rig: &rig::Rig) -> Result<Devices> {
        let d = &rig.devices;
        Ok(Devices {
            ir_leds: open_leds(&d.ir_leds, None)?,
            projector: open_projector(&d.projector, None)?,
            ir_camera: open_camera(&d.ir_camera, true, None)?,
            camera: open_camera(&d.camera, false, None)?,
            extra_ir_cameras: d.extra_ir_cameras.iter().map(|b| open_camera(b, true, None)).collect::<Result<_>>()?,
        })
    }
}
