//! Studies that need the real touch detector (OpenCV, through `touch`) on frames of the
//! simulated rig (`simrig`), so that they live in neither: the paper's touch accuracy study
//! (Sec. 4.4, [`touch_eval`]). The experiments that need no detector are in `simrig`.
//!
//! The study uses 9 target points on a planar target (a 3 x 3 grid at 25, 50 and 75 % of its
//! surface coordinates) and 8 on a curved one (spread over the surface the camera and the
//! projector see well, `simrig::touchable_points`). Each point gets `touches` touches, with the
//! finger placed off the point by a seeded Gaussian scatter, and one 10 mm hover. The camera adds
//! its noise. Errors are measured against the real contact point, which the simulation knows,
//! and against the indicated point, as a user study must, where the user's scatter adds in.
//! Planar targets use a homography fitted to 25 points, curved ones the lookup map from the rig's
//! geometry. Four calibration touches on other known points measure the shift from the edge blob
//! to the contact ([`touch::Locator`]). The detector's noise model is measured from the
//! background's frames ([`touch::NoiseModel::fit`]), as a user would with
//! `shadowless-touch --fit-noise`, not taken from the simulated camera.
//!
//! With a segment map ([`TouchEval::segments`], `touch-eval --segments`) the test points are
//! spread over each segment instead (12 a segment by default, every point the plate sees, seen
//! by the camera or not), each touched with a hand posed clear of the rest of the target
//! (`simrig::clear_pose`), and the report gives recall, error, hovers taken and false touches
//! per segment. A rig with several IR cameras (`[[ir_camera]]`) is studied through each, their
//! located touches fused ([`fuse`]). A calibration whose shift is longer than a finger's is not
//! used, and the report says why (`calibration_rejected`).
//!
//! ```
//! use glam::DVec2;
//! // The study on the paper's tilted plane, 1 touch a point, a coarse gather (minutes):
//! // studies::touch_eval("paper-plane", &settings, &touch::DetectorConfig::default(),
//! //                     &studies::Files::none(), &())
//! let settings = studies::TouchEval { touches: 1, plate_samples: 8, ..Default::default() };
//! settings.validate().unwrap();
//! // How a frame's blobs are matched to the touch: the calibrated shift from edge blob to
//! // contact moves the second blob onto the contact, so it is the touch.
//! let blobs = [DVec2::new(100.0, 100.0), DVec2::new(100.0, 120.0)];
//! let touch = studies::match_blob(&blobs, DVec2::new(100.0, 100.0), DVec2::new(0.0, -20.0));
//! assert_eq!(touch, Some(1));
//! ```

mod touch_eval;
mod touchability;

pub use touch_eval::{
    FUSE_MM, Files, MATCH_REACH_MM, MATCH_REACH_PX, TouchEval, fuse, match_blob, mean_sd, touch_eval,
};
pub use touchability::{
    FAR_LOOK_MM, FAR_SHADOW_MM, FOOTPRINT_MARGIN_MM, LOOK_MM, NOISY_FRAMES, PROJECTOR_CLEAR_DEG, Placed, SEAM_MM,
    SHADOW_MM, TouchMap, Touchability, agreement_of, best_touch, optimise, touchability,
};

/// Everything that can go wrong in a study.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// A setting is out of range.
    #[error("{field} = {value}: {fix}")]
    InvalidValue {
        /// The setting.
        field: String,
        /// The value.
        value: String,
        /// What a valid value looks like.
        fix: String,
    },
    /// The rig does not suit the study.
    #[error("rig {rig}: {reason}")]
    Unsuitable {
        /// The rig.
        rig: String,
        /// What is missing.
        reason: String,
    },
    /// The rig file.
    #[error(transparent)]
    Rig(#[from] rig::RigError),
    /// The geometry.
    #[error(transparent)]
    Geometry(#[from] geometry::GeometryError),
    /// The optics.
    #[error(transparent)]
    Optics(#[from] optics::OpticsError),
    /// The simulated rig.
    #[error(transparent)]
    Sim(#[from] simrig::SimError),
    /// The touch detector.
    #[error(transparent)]
    Touch(#[from] touch::TouchError),
    /// Writing a file.
    #[error(transparent)]
    Write(#[from] base::BaseError),
}

/// Shorthand for results of this crate.
pub type Result<T, E = StudyError> = std::result::Result<T, E>;
