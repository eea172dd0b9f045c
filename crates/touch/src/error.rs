//! The touch crate's one error type.

use std::path::PathBuf;

/// Everything that can go wrong in touch sensing.
#[derive(Debug, thiserror::Error)]
pub enum TouchError {
    /// A frame cannot be processed.
    #[error("frame {frame}: {reason}; {fix}")]
    BadFrame {
        /// Which frame (index or file name).
        frame: String,
        /// What is wrong with it.
        reason: String,
        /// What the pipeline needs.
        fix: String,
    },
    /// A parameter is out of range.
    #[error("{field} = {value}: {fix}")]
    InvalidValue {
        /// The parameter (with its file where it came from one).
        field: String,
        /// The value given.
        value: String,
        /// What a valid value looks like.
        fix: String,
    },
    /// The pixel-to-surface mapping cannot be built.
    #[error("mapping: {reason}; {fix}")]
    Mapping {
        /// What is wrong.
        reason: String,
        /// How to fix it.
        fix: String,
    },
    /// TUIO output failed.
    #[error("TUIO to {address}: {reason}")]
    Tuio {
        /// The destination.
        address: String,
        /// What failed.
        reason: String,
    },
    /// Writing a file failed (atomically: nothing at its path changed).
    #[error(transparent)]
    Write(#[from] base::BaseError),
    /// Reading a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// OpenCV reported an error.
    #[error("OpenCV, {context}: {message}")]
    OpenCv {
        /// What the pipeline was doing.
        context: String,
        /// OpenCV's message.
        message: String,
    },
}

/// Shorthand for results of this crate.
pub type Result<T, E = TouchError> = std::result::Result<T, E>;

/// Attach a context to an OpenCV error.
pub(crate) trait CvContext<T> {
    fn cv(self, context: &str) -> Result<T>;
}

impl<T> CvContext<T> for opencv::Result<T> {
    fn cv(self, context: &str) -> Result<T> {
        self.map_err(|e| TouchError::OpenCv { context: context.into(), message: e.message })
    }
}
