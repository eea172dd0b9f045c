//! The mask crate's one error type.

use std::path::PathBuf;

/// Everything that can go wrong in the mask crate.
#[derive(Debug, thiserror::Error)]
pub enum MaskError {
    /// Lambda outside `[0, 1]` or not a number.
    #[error("lambda = {value}: must lie in [0, 1] (1 covers no hole, 0 covers every hole with stray light)")]
    Lambda {
        /// The value given.
        value: f64,
    },
    /// The search step is unusable.
    #[error("lambda step = {value}: must lie in (0, 0.01] (the paper's linear search)")]
    Step {
        /// The value given.
        value: f64,
    },
    /// The fluxes are empty or hold no light.
    #[error(
        "no light reaches the plate's holes (stray sum {stray}, converging sum {converging}); check the rig: does the target face the plate?"
    )]
    NoLight {
        /// Sum of stray flux.
        stray: f64,
        /// Sum of converging flux.
        converging: f64,
    },
    /// A content image could not be opened or decoded.
    #[error("{path}: cannot read the content image: {source}; give a PNG or JPEG file")]
    Image {
        /// The file.
        path: PathBuf,
        /// What went wrong (opening the file is `ImageError::IoError`).
        #[source]
        source: image::ImageError,
    },
    /// A content image larger than [`base::limits::MAX_CONTENT_PIXELS`] (read from its header).
    #[error(
        "{path}: the content image is {width} x {height}, more than the {most_megapixels} megapixels a content image may have; scale it down first (the mask needs a few hundred pixels a side)"
    )]
    ImageTooLarge {
        /// The file.
        path: PathBuf,
        /// Its width (pixels).
        width: u32,
        /// Its height (pixels).
        height: u32,
        /// The limit (megapixels).
        most_megapixels: usize,
    },
    /// A content image with no light in it: a mask for it is meaningless (every flux is zero).
    #[error(
        "{path}: the content image is black everywhere, so it sends no light through the plate and no mask can be made for it; give an image with light in it (or leave --content out for the universal mask)"
    )]
    BlackContent {
        /// The file.
        path: PathBuf,
    },
    /// A content image decoded to no pixels.
    #[error("{path}: cannot read the content image: the image has no pixels; give a PNG or JPEG file")]
    EmptyImage {
        /// The file.
        path: PathBuf,
    },
    /// A content image's pixels do not make a linear image (the optics refused them).
    #[error("{path}: cannot read the content image: {source}; give a PNG or JPEG file")]
    ImagePixels {
        /// The file.
        path: PathBuf,
        /// What the optics said.
        #[source]
        source: optics::OpticsError,
    },
    /// A print setting is impossible.
    #[error("{field} = {value}: {fix}")]
    InvalidValue {
        /// The setting.
        field: String,
        /// The value.
        value: String,
        /// What to do.
        fix: String,
    },
    /// Drawing a figure (`energy.svg`, a bar chart) failed; nothing was written.
    #[error("{path}: plotting failed: {source}")]
    Plot {
        /// The figure's file.
        path: PathBuf,
        /// What plotters said.
        #[source]
        source: plotters::drawing::DrawingAreaErrorKind<std::io::Error>,
    },
    /// `mask.json` could not be serialised; nothing was written.
    #[error("{path}: cannot serialise the mask's figures: {source}")]
    Json {
        /// The file.
        path: PathBuf,
        /// What serde_json said.
        #[source]
        source: serde_json::Error,
    },
    /// Writing a file failed (nothing at its path changed).
    #[error(transparent)]
    Write(#[from] base::BaseError),
    /// The optics failed.
    #[error(transparent)]
    Optics(#[from] optics::OpticsError),
}

/// Shorthand for results of this crate.
pub type Result<T, E = MaskError> = std::result::Result<T, E>;
