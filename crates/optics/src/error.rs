//! The optics crate's one error type.

/// Everything that can go wrong in the optics crate.
#[derive(Debug, thiserror::Error)]
pub enum OpticsError {
    /// A parameter is out of range.
    #[error("{field} = {value}: {fix}")]
    InvalidValue {
        /// The parameter, as named in the rig file.
        field: String,
        /// The value given.
        value: String,
        /// What a valid value looks like.
        fix: String,
    },
    /// No proxy element sends light into any hole.
    #[error(
        "no part of the proxy sees the plate ({elements} surface elements checked); turn the target toward the plate or move it in front of it"
    )]
    NothingSeesThePlate {
        /// Elements checked.
        elements: usize,
    },
    /// The target reaches the plate's plane.
    #[error(
        "the target reaches z = {max_z_mm:.2} mm; it must lie wholly under the plate (z < 0): increase target.distance_mm"
    )]
    TargetCrossesPlate {
        /// The target's largest z.
        max_z_mm: f64,
    },
    /// An image has no pixels or the wrong number of them.
    #[error("content image is {width} x {height} with {pixels} values; it needs width x height > 0 values")]
    BadImage {
        /// Width.
        width: usize,
        /// Height.
        height: usize,
        /// Number of values given.
        pixels: usize,
    },
    /// The plate or the target is invalid.
    #[error(transparent)]
    Geometry(#[from] geometry::GeometryError),
    /// Radiance lists do not match the elements.
    #[error("radiance set {set} has {got} values for {expected} surface elements")]
    RadianceLength {
        /// Which set.
        set: usize,
        /// Values given.
        got: usize,
        /// Elements in the scene.
        expected: usize,
    },
}

/// Shorthand for results of this crate.
pub type Result<T, E = OpticsError> = std::result::Result<T, E>;
