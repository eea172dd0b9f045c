//! The simulated rig: a projector that lights the proxy (or, for the baseline, the target
//! directly), a posed hand in the way, a viewer camera, the paper's measures of a projection
//! (peak luminance and ANSI contrast of a checker, how much light a hand's shadow keeps), and
//! the IR path of touch sensing: LEDs lighting the target side, the plate carrying its image
//! back onto the proxy, and the IR camera's 8-bit frames with their ground truth. The optics
//! crate computes where the light goes; this crate sets up what is projected, lit, seen and
//! measured.
//!
//! Invariants: no device, window or file IO (the apps write images); devices come later as
//! traits, and [`Projector`], [`IrCamera`] and [`IrLeds`] are the small types the device twins
//! will wrap. Luminance is relative: projector white on a white target in normal projection is
//! 1. Noise is seeded.

mod error;
pub mod experiments;
mod hand;
mod ir;
mod metrics;
mod predict;
pub mod procam;
mod projector;
mod scene;
pub mod script;
mod viewer;

pub use error::{Result, SimError};
pub use experiments::appearance::{appearance_experiment, psf_experiment};
pub use experiments::compensate::{CompensateSettings, compensate_experiment};
pub use experiments::figures::{
    Fig9Masks, RatioMap, fig6_experiment, fig8_experiment, fig9_experiment, hand_experiment, table1_experiment,
};
pub use experiments::ir::{
    ARM_TURNS_DEG, BACKGROUND_FRAMES, IrExperiment, SegmentStudy, background_exposures, background_frame, clear_pose,
    ir_experiment,
};
pub use experiments::sink::{Image, Sink};
pub use experiments::touchable::{DetectorReach, Touchable, mean_5x5, spread, touchable_points};
pub use experiments::{Conditions, Measure, SimRig};
pub use geometry::Pinhole;
pub use hand::{
    CONTACT_CLEARANCE_MM, CONTACT_PATCH_RADIUS_MM, FINGER_RISE_DEG, Hand, HandPose, surface_under, two_fingers,
    two_fingers_from,
};
pub use ir::{
    IrCamera, IrFrame, IrLed, IrLeds, IrMaterials, IrRig, LED_BARS, LEDS_PER_ARRAY, LitBase, SHADING_CREASE_DEG,
    TouchTruth, edge_sharpness,
};
pub use metrics::{Checker, ShadowRetention, ansi_contrast, checker_radiance, shadow_region};
pub use predict::{predict_appearance, predict_target};
pub use procam::{PROXY_ALBEDO, ProcamSurface, ProcamView, board_poses};
pub use projector::{Projector, ProjectorImage};
pub use rig::default_viewpoint;
pub use scene::{TOUCH_FLUX, prepare_scene, scene_of};
pub use script::{HandEvent, HandScript, ScriptPose};
pub use viewer::Viewer;
