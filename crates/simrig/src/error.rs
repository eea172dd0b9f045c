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
    /// An experiment's output could not be kept (the sink's reason).
    #[error("{name}: {reason}")]
    Output {
        /// The image or file.
        name: String,
        /// Why.
        reason: String,
    },
    /// The experiment cannot run on this rig (what is missing, and what to change).
    #[error("{what}: {fix}")]
    Unsuitable {
        /// What the rig lacks.
        what: String,
        /// What to change.
        fix: String,
    },
    /// The mask.
    #[error(transparent)]
    Mask(#[from] mask::MaskError),
    /// The rig file.
    #[error(transparent)]
    Rig(#[from] rig::RigError),
    /// The rig's placement fails its checks.
    #[error("rig {rig}: the placement fails its checks (run `shadowless proxy --rig {rig}` for the report): {cause}")]
    Placement {
        /// The rig's origin.
        rig: String,
        /// The first failed check (in the message, so not chained again).
        cause: Box<geometry::GeometryError>,
    },
    /// The rig's optics scene cannot be prepared.
    #[error("rig {rig}: {cause}")]
    Scene {
        /// The rig's origin.
        rig: String,
        /// Why (in the message, so not chained again).
        cause: Box<optics::OpticsError>,
    },
    /// A camera, placement or mesh value is impossible (the geometry crate says which).
    #[error(transparent)]
    Geometry(#[from] geometry::GeometryError),
    /// The optics failed.
    #[error(transparent)]
    Optics(#[from] optics::OpticsError),
    /// The renderer (lookup, throughput) failed.
    #[error(transparent)]
    Render(#[from] render::RenderError),
    /// The compensation failed.
    #[error(transparent)]
    Compensation(#[from] compensation::CompensationError),
}

/// Shorthand for results of this crate.
pub type Result<T, E = SimError> = std::result::Result<T, E>;
