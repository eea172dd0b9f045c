//! The simulated rig: a projector that lights the proxy (or, for the baseline, the target
//! directly), a posed hand in the way, and the paper's measures of a projection: peak luminance
//! and ANSI contrast of a checker, and how much light a hand's shadow keeps. The optics crate
//! computes where the light goes; this crate sets up what is projected and what is measured.
//!
//! Invariants: no device, window or file IO (the apps write images); devices come later as
//! traits, and [`Projector`] is the small type the simulated projector twin will wrap. Luminance
//! is relative: projector white on a white target in normal projection is 1.

mod error;
mod experiments;
mod hand;
mod ir;
mod metrics;
mod pinhole;
mod projector;
mod viewer;

pub use error::{Result, SimError};
pub use experiments::{Conditions, Measure, SimRig};
pub use hand::{Hand, HandPose, surface_under, two_fingers};
pub use ir::{IrCamera, IrFrame, IrLed, IrLeds, IrMaterials, IrRig, TouchTruth, edge_sharpness};
pub use metrics::{Checker, ShadowRetention, ansi_contrast, checker_radiance, shadow_region};
pub use pinhole::Pinhole;
pub use projector::{Projector, ProjectorImage, default_viewpoint};
pub use viewer::Viewer;
