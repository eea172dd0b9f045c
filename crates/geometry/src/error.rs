//! The geometry crate's one error type.

use std::path::PathBuf;

/// Everything that can go wrong in the geometry crate. Each variant names the file, the field or
/// the element concerned, and says what to do about it.
#[derive(Debug, thiserror::Error)]
pub enum GeometryError {
    /// A file could not be read.
    #[error("{path}: {action} failed: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What was being done ("reading", "writing", ...).
        action: &'static str,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A file could not be written atomically (nothing at its path changed).
    #[error(transparent)]
    Write(#[from] base::BaseError),
    /// A segment map does not fit the mesh or cannot be read.
    #[error("{path}: {reason}; {fix}")]
    SegmentMap {
        /// The segment file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
        /// How to fix it.
        fix: String,
    },
    /// A mesh file is not valid OBJ or STL.
    #[error("{path}{}: not a valid {format} mesh: {message}", line.map(|l| format!(":{l}")).unwrap_or_default())]
    Parse {
        /// The file.
        path: PathBuf,
        /// The format that was expected.
        format: &'static str,
        /// The line, where known.
        line: Option<usize>,
        /// What is wrong.
        message: String,
    },
    /// The file's extension names no format we read.
    #[error("{path}: unknown mesh format; use a .obj or .stl file")]
    UnknownFormat {
        /// The file.
        path: PathBuf,
    },
    /// A mesh has no triangles.
    #[error("{source_name}: the mesh has no triangles; export the object with its faces")]
    Empty {
        /// Where the mesh came from.
        source_name: String,
    },
    /// A vertex has a NaN or infinite coordinate.
    #[error("{source_name}: vertex {vertex} has a non-finite coordinate {value:?}; repair or re-export the mesh")]
    NonFinite {
        /// Where the mesh came from.
        source_name: String,
        /// Index of the vertex (0-based).
        vertex: usize,
        /// Its coordinates.
        value: [f64; 3],
    },
    /// A triangle refers to a vertex that does not exist.
    #[error("{source_name}: triangle {triangle} refers to vertex {index}, but there are only {count}")]
    BadIndex {
        /// Where the mesh came from.
        source_name: String,
        /// Index of the triangle (0-based).
        triangle: usize,
        /// The bad vertex index.
        index: usize,
        /// Number of vertices.
        count: usize,
    },
    /// A triangle has (near) zero area.
    #[error(
        "{source_name}: triangle {triangle} is degenerate (area {area_mm2:.3e} mm^2); remove it or repair the mesh (e.g. merge by distance)"
    )]
    Degenerate {
        /// Where the mesh came from.
        source_name: String,
        /// Index of the triangle (0-based).
        triangle: usize,
        /// Its area.
        area_mm2: f64,
    },
    /// A placement or plate value is impossible.
    #[error("{field} = {value}: {fix}")]
    InvalidValue {
        /// The field (as named in the rig file).
        field: String,
        /// The value given.
        value: String,
        /// What a valid value looks like.
        fix: String,
    },
    /// The mesh crosses the plate (or comes closer than the clearance).
    #[error(
        "the target comes within {gap_mm:.2} mm of the plate's mid-plane (needs at least {needed_mm:.2} mm: half the plate's thickness plus the clearance); increase target.distance_mm"
    )]
    CrossesPlate {
        /// The smallest distance of a target vertex from the plate's mid-plane (negative: on the wrong side).
        gap_mm: f64,
        /// What is needed.
        needed_mm: f64,
    },
    /// No part of the target sees the plate.
    #[error(
        "the target is out of the plate's reach: {why}; move it in front of the plate (target.offset_mm) or turn it toward the plate (target.rotation_deg)"
    )]
    OutOfReach {
        /// Why.
        why: String,
    },
    /// A built-in target name is unknown.
    #[error("unknown built-in target {name:?}; choose one of {known}")]
    UnknownBuiltin {
        /// The name given.
        name: String,
        /// The known names.
        known: String,
    },
}

/// Shorthand for results of this crate.
pub type Result<T, E = GeometryError> = std::result::Result<T, E>;
