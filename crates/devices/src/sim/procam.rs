//! The calibration twins: a visible camera on the proxy's side (the rig's default calibration
//! camera, [`rig::default_camera`], as built: [`super::AsBuilt`]) that sees whatever the
//! operator twin has set up (a board in a pose, the board on the plate, or the proxy) lit by
//! what the projector twin shows; and the operator twin, which moves the simulated board where
//! a person would ([`simrig::board_poses`], seeded) or lays it where the calibration asks.
//!
//! Assumptions, named: the projector that lights the calibration scene is the rig's default
//! projector as built (the IR and visible twins keep its design pose); the camera's exposure is
//! set per scene so that projector white (room light for the board on the plate) reaches
//! 230 DN at its brightest 0.5 %, as a person sets it before capturing.

use std::sync::{Arc, Mutex};

use geometry::{Board, Pinhole};
use glam::{DMat3, DVec3};
use simrig::{IrCamera, ProcamSurface, ProcamView, Projector as SimProjectorModel, ProjectorImage};

use super::{Kind, Shared, SimCamera, Worker, World, lock};
use crate::{DeviceError, Operator, Result, Setup};

/// The simulated rig's truth for calibration: where its projector and camera really stand,
/// and how far its proxy is off.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Truth {
    /// The projector as built.
    pub projector: Pinhole,
    /// The calibration camera as built.
    pub camera: Pinhole,
    /// The calibration camera as designed (where the rig file, or its default, puts it).
    pub design_camera: Pinhole,
    /// The proxy's shift off its designed place (mm).
    pub proxy_shift_mm: DVec3,
}

fn turned(p: &Pinhole, shift: DVec3, (axis, deg): (DVec3, f64)) -> Pinhole {
    let axis = axis.normalize_or_zero();
    let r = if axis == DVec3::ZERO { DMat3::IDENTITY } else { DMat3::from_axis_angle(axis, deg.to_radians()) };
    Pinhole { position: p.position + shift, rotation: r * p.rotation, ..*p }
}

impl World {
    /// The truth the calibration twin renders with.
    pub fn truth(&self) -> Result<Truth> {
        let proxy = geometry::proxy_of(self.scene.target());
        let design_camera = rig::default_camera(&proxy).map_err(|e| DeviceError::Open {
            device: "sim calibration camera".into(),
            reason: e.to_string(),
            fix: "the proxy must be a mesh with triangles".into(),
        })?;
        let projector = SimProjectorModel::for_proxy(&proxy)?.pinhole;
        let b = &self.config.as_built;
        Ok(Truth {
            projector: turned(&projector, b.projector_shift_mm, b.projector_turn),
            camera: turned(&design_camera, b.camera_shift_mm, b.camera_turn),
            design_camera,
            proxy_shift_mm: b.proxy_shift_mm,
        })
    }

    /// The calibration camera twin (1280 x 1024, on the proxy's side).
    pub fn calibration_camera(&self) -> Result<SimCamera> {
        let truth = self.truth()?;
        let proxy = geometry::proxy_of(self.scene.target()).transformed(DMat3::IDENTITY, truth.proxy_shift_mm);
        let seed = self.config.seed;
        let worker = Worker::spawn("sim calibration camera", move |init, requests, replies| {
            let projector = match SimProjectorModel::for_proxy(&proxy) {
                Ok(p) => SimProjectorModel { pinhole: truth.projector, ..p },
                Err(e) => return init(Err(e.to_string())),
            };
            let camera = IrCamera::with_pinhole(truth.camera);
            let aim = proxy.aabb().map_or(DVec3::ZERO, |b| b.center());
            init(Ok((truth.camera.width, truth.camera.height)));
            let mut poses: Option<((Board, usize), Vec<geometry::BoardPose>)> = None;
            let mut view: Option<(Setup, ProcamView)> = None;
            while let Ok(req) = requests.recv() {
                let setup = req.setup.clone().unwrap_or(Setup::Proxy);
                let reply = (|| -> std::result::Result<Vec<u8>, String> {
                    if view.as_ref().is_none_or(|(s, _)| *s != setup) {
                        let (surface_board, pose, ambient) = match &setup {
                            Setup::Board { index, total, board } => {
                                if poses.as_ref().is_none_or(|(k, _)| *k != (*board, *total)) {
                                    let list = simrig::board_poses(
                                        &camera.pinhole,
                                        &projector.pinhole,
                                        board,
                                        aim,
                                        *total,
                                        seed,
                                    );
                                    poses = Some(((*board, *total), list));
                                }
                                let list = &poses.as_ref().map(|p| p.1.clone()).unwrap_or_default();
                                let pose = *list.get(*index).ok_or_else(|| {
                                    format!("the simulated person found no pose {index} for this board in view of both")
                                })?;
                                (Some(*board), Some(pose), 0.02)
                            }
                            Setup::PlateAnchor { board, pose } => (Some(*board), Some(*pose), 1.0),
                            Setup::Proxy => (None, None, 0.02),
                        };
                        let surface = match (&surface_board, pose) {
                            (Some(b), Some(p)) => ProcamSurface::Board(b, p),
                            _ => ProcamSurface::Proxy(&proxy),
                        };
                        let samples = if surface_board.is_some() { 2 } else { 1 };
                        let mut v = ProcamView::new(&camera, &projector, surface, samples, ambient)
                            .map_err(|e| e.to_string())?;
                        v.auto_expose(230.0);
                        view = Some((setup.clone(), v));
                    }
                    let (_, v) = view.as_ref().ok_or("no view")?;
                    let image = match &req.shown {
                        Some((_, f)) => ProjectorImage { width: f.width, height: f.height, values: f.luma() },
                        None => ProjectorImage::uniform(projector.pinhole.width, projector.pinhole.height, 0.0),
                    };
                    Ok(v.frame(&image, base::seed::splitmix(seed ^ 0xca11, req.seq)))
                })();
                if replies.send((req.seq, reply)).is_err() {
                    break;
                }
            }
        })?;
        Ok(SimCamera {
            worker,
            shared: self.shared.clone(),
            kind: Kind::Calibration,
            describe: format!("sim (calibration camera twin of rig {}, 1280 x 1024, as built)", self.rig.name),
        })
    }

    /// The operator twin: sets up what the calibration camera twin sees.
    pub fn operator(&self) -> SimOperator {
        SimOperator { shared: self.shared.clone() }
    }
}

/// The simulated person at the rig.
pub struct SimOperator {
    shared: Arc<Mutex<Shared>>,
}

impl Operator for SimOperator {
    fn describe(&self) -> String {
        "sim (the simulated person moves the simulated board)".into()
    }
    fn prepare(&mut self, setup: &Setup) -> Result<()> {
        lock(&self.shared).setup = Some(setup.clone());
        Ok(())
    }
}
