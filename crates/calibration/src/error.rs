//! The calibration crate's one error type.

use std::path::PathBuf;

/// Everything that can go wrong in a calibration. Each variant says what to capture or fix.
#[derive(Debug, thiserror::Error)]
pub enum CalibrationError {
    /// Too few usable board poses.
    #[error("{found} usable board pose(s) where calibration needs at least {needed}: {fix}")]
    TooFewPoses {
        /// Poses that could be used.
        found: usize,
        /// The minimum.
        needed: usize,
        /// What to do.
        fix: String,
    },
    /// A pose's frames do not fit the pattern sequence.
    #[error("{pose}: {reason}; {fix}")]
    Capture {
        /// The pose (a folder, or its index).
        pose: String,
        /// What is wrong.
        reason: String,
        /// What to do.
        fix: String,
    },
    /// Too little of the view decoded.
    #[error("{what}: only {coverage_percent:.1} % of the camera's pixels decoded (need {needed_percent:.1} %); {fix}")]
    Coverage {
        /// What was decoded.
        what: String,
        /// Decoded share.
        coverage_percent: f64,
        /// Required share.
        needed_percent: f64,
        /// What to do.
        fix: String,
    },
    /// A value is out of range.
    #[error("{field} = {value}: {fix}")]
    InvalidValue {
        /// The field or option.
        field: String,
        /// Its value.
        value: String,
        /// What it must be.
        fix: String,
    },
    /// A calibration file does not belong to this rig or these devices.
    #[error("{path}: {reason}; {fix}")]
    Mismatch {
        /// The calibration file.
        path: PathBuf,
        /// What differs.
        reason: String,
        /// What to do.
        fix: String,
    },
    /// A file could not be read or parsed.
    #[error("{path}: {action} failed: {message}")]
    File {
        /// The file.
        path: PathBuf,
        /// What was being done.
        action: &'static str,
        /// Why it failed.
        message: String,
    },
    /// A file could not be written atomically (nothing at its path changed).
    #[error(transparent)]
    Write(#[from] base::BaseError),
    /// OpenCV refused.
    #[error("OpenCV {step}: {message}")]
    OpenCv {
        /// The step.
        step: &'static str,
        /// OpenCV's message.
        message: String,
    },
}

/// The crate's result type.
pub type Result<T, E = CalibrationError> = std::result::Result<T, E>;

/// Wrap an OpenCV error with the step it happened in.
pub(crate) fn cv(step: &'static str) -> impl FnOnce(opencv::Error) -> CalibrationError {
    move |e| CalibrationError::OpenCv { step, message: e.message }
}
