//! The simrig crate's one error type.

/// Everything that can go wrong in the simulated rig.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A parameter is out of range.
    #[error("{field} = {value}: {fix}")]
    InvalidValue {
        /// The parameter.
        field: String,
        /// The value given.
        value: String,
        /// What a valid value looks like.
        fix: String,
    },
    /// The optics failed.
    #[error(transparent)]
    Optics(#[from] optics::OpticsError),
}

/// Shorthand for results of this crate.
pub type Result<T, E = SimError> = std::result::Result<T, E>;
