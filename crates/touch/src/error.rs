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
    /// A settings file is not the TOML its type reads (a syntax error, an unknown key, a value
    /// of the wrong type): `toml`'s error, which names the key.
    #[error("{origin}: {}; {fix}", .source.message())]
    Toml {
        /// The file (or other origin) of the text.
        origin: String,
        /// What a valid file looks like.
        fix: String,
        /// The parser's error (boxed: it is large, and errors are passed by value).
        #[source]
        source: Box<toml::de::Error>,
    },
    /// The pixel-to-surface mapping cannot be built.
    #[error("mapping: {reason}; {fix}")]
    Mapping {
        /// What is wrong.
        reason: String,
        /// How to fix it.
        fix: String,
    },
    /// TUIO output failed: the socket could not be opened, could not reach the address, or
    /// did not send.
    #[error("TUIO to {address}: {reason}: {source}")]
    Tuio {
        /// The destination.
        address: String,
        /// What failed.
        reason: String,
        /// The socket's error.
        #[source]
        source: std::io::Error,
    },
    /// A TUIO bundle could not be encoded as OSC.
    #[error("TUIO to {address}: encoding: {source}")]
    TuioEncoding {
        /// The destination.
        address: String,
        /// The encoder's error.
        #[source]
        source: rosc::OscError,
    },
    /// Writing a file failed (atomically: nothing at its path changed).
    #[error(transparent)]
    Write(#[from] base::BaseError),
    /// A PNG file cannot be decoded.
    #[error("{path}: {source}; frames are 8-bit grayscale PNGs (the IR camera's format)")]
    Png {
        /// The file.
        path: PathBuf,
        /// The decoder's error.
        #[source]
        source: png::DecodingError,
    },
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
    #[error("OpenCV, {context}: {}", .source.message)]
    OpenCv {
        /// What the pipeline was doing.
        context: String,
        /// OpenCV's error (its message and code).
        #[source]
        source: opencv::Error,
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
        self.map_err(|e| TouchError::OpenCv { context: context.into(), source: e })
    }
}
