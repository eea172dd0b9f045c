//! The crate's one error type.

/// What can go wrong building a transport or compensating a frame.
#[derive(Debug, thiserror::Error)]
pub enum CompensationError {
    /// A setting or input value is out of range.
    #[error("{field} = {value}: {fix}")]
    InvalidValue {
        /// The setting or input.
        field: String,
        /// Its value.
        value: String,
        /// What to give instead.
        fix: String,
    },
    /// An image of the wrong size.
    #[error("{what} is {got_width} x {got_height}, the transport is for {expected_width} x {expected_height}: {fix}")]
    Size {
        /// Which image.
        what: String,
        /// Its width.
        got_width: usize,
        /// Its height.
        got_height: usize,
        /// The transport's width.
        expected_width: usize,
        /// The transport's height.
        expected_height: usize,
        /// What to do.
        fix: String,
    },
    /// The rig cannot be compensated as asked.
    #[error("{what}: {fix}")]
    Unsuitable {
        /// What failed.
        what: String,
        /// What to do.
        fix: String,
    },
    /// The plate's model failed.
    #[error(transparent)]
    Optics(#[from] optics::OpticsError),
}

/// Shorthand for results of this crate.
pub type Result<T, E = CompensationError> = std::result::Result<T, E>;
