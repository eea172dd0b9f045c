//! The render crate's one error type.

use std::path::PathBuf;

/// Everything that can go wrong in rendering. Each variant names the value, file or size that is
/// wrong and says what to do about it.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// A projector model's value is impossible (not finite, a focal length that is not
    /// positive, a size beyond `base::limits`, a rotation that is no rotation, ...).
    #[error("projector model: {field} = {value}: {fix}")]
    InvalidModel {
        /// The field.
        field: String,
        /// The value given.
        value: String,
        /// What a valid value looks like.
        fix: String,
    },
    /// Something (a calibration, a lookup, a frame) was made for a projector of another
    /// resolution than the one it is used with.
    #[error(
        "{what} is for a {expected_width} x {expected_height} projector, but {got_width} x {got_height} was given: {fix}"
    )]
    Resolution {
        /// What carries the size it was made for.
        what: String,
        /// The width it was made for.
        expected_width: usize,
        /// The height it was made for.
        expected_height: usize,
        /// The width it met.
        got_width: usize,
        /// The height it met.
        got_height: usize,
        /// What to do.
        fix: String,
    },
    /// A content image file could not be read or decoded.
    #[error("content image {path}: {reason}; {fix}")]
    TextureFile {
        /// The file.
        path: PathBuf,
        /// Why it could not be read.
        reason: String,
        /// What to do.
        fix: String,
    },
    /// An in-memory texture's size does not fit its data or the limits.
    #[error("texture {width} x {height} with {bytes} bytes: {fix}")]
    TextureSize {
        /// Width given.
        width: usize,
        /// Height given.
        height: usize,
        /// Bytes given.
        bytes: usize,
        /// What a valid texture looks like.
        fix: String,
    },
    /// The meshes handed to the lookup are not a target and its proxy.
    #[error("{what}: {fix}")]
    Meshes {
        /// What is wrong.
        what: String,
        /// What to do.
        fix: String,
    },
    /// A segment map does not label this target, or per-segment content does not fit it.
    #[error("segments: {what}; {fix}")]
    Segments {
        /// What is wrong.
        what: String,
        /// What to do.
        fix: String,
    },
    /// The plate's throughput cannot be used as asked (missing, or computed for another target).
    #[error("throughput: {what}; {fix}")]
    Throughput {
        /// What is wrong.
        what: String,
        /// What to do.
        fix: String,
    },
    /// The projector sees no part of the proxy that the plate sees: nothing could be lit.
    #[error(
        "the projector ({width} x {height}) lights no proxy point that the plate sees ({hits} pixels hit the proxy): {fix}"
    )]
    NothingLit {
        /// Projector width.
        width: usize,
        /// Projector height.
        height: usize,
        /// Pixels that hit the proxy at all.
        hits: usize,
        /// What to check.
        fix: String,
    },
    /// A mesh or a plate value is impossible (the geometry crate says which).
    #[error(transparent)]
    Geometry(#[from] geometry::GeometryError),
    /// The optics failed (computing the plate's throughput).
    #[error(transparent)]
    Optics(#[from] optics::OpticsError),
}

/// Shorthand for results of this crate.
pub type Result<T, E = RenderError> = std::result::Result<T, E>;
