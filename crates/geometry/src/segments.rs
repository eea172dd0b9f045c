//! Named segments of the target mesh (the paper's Fig. 1c: the bunny's body, head and ears).
//!
//! File format (JSON): `{"faces": N, "segments": ["body", "head", "ears"], "labels": [...]}`,
//! one label (an index into `segments`) per face of the target mesh, in the mesh's face order.

use std::path::{Path, PathBuf};

use crate::{GeometryError, Result};

/// A label per mesh face. Built only through [`SegmentMap::load`] or [`SegmentMap::new`], which
/// check it, so every label indexes a segment and there is one per face.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SegmentMap {
    /// Number of faces of the mesh it labels.
    faces: usize,
    /// Segment names.
    segments: Vec<String>,
    /// Per face, an index into `segments`.
    labels: Vec<u32>,
}

impl SegmentMap {
    /// Read and check a segment file against a mesh of `mesh_faces` faces.
    pub fn load(path: &Path, mesh_faces: usize) -> Result<SegmentMap> {
        let text = std::fs::read_to_string(path).map_err(|e| GeometryError::Io {
            path: path.to_path_buf(),
            action: "reading",
            source: e,
        })?;
        SegmentMap::parse(&text, path, mesh_faces)
    }

    /// Parse and check a segment file's text (`path` names it in errors) against a mesh of
    /// `mesh_faces` faces.
    pub fn parse(text: &str, path: &Path, mesh_faces: usize) -> Result<SegmentMap> {
        let bad = |reason: String, fix: &str| GeometryError::SegmentMap {
            path: PathBuf::from(path),
            reason,
            fix: fix.into(),
        };
        let m: SegmentMap = serde_json::from_str(text).map_err(|e| {
            bad(e.to_string(), "expected {\"faces\": N, \"segments\": [names], \"labels\": [one per face]}")
        })?;
        m.check(mesh_faces).map_err(|(reason, fix)| bad(reason, &fix))?;
        Ok(m)
    }

    fn check(&self, mesh_faces: usize) -> std::result::Result<(), (String, String)> {
        if self.faces != mesh_faces || self.labels.len() != mesh_faces {
            return Err((
                format!("labels {} faces ({} labels) but the mesh has {mesh_faces}", self.faces, self.labels.len()),
                "the segment map must come from this target mesh, one label per face in its order".into(),
            ));
        }
        if self.segments.is_empty() {
            return Err(("no segment names".into(), "list the segments' names".into()));
        }
        if let Some((face, l)) = self.labels.iter().enumerate().find(|(_, l)| **l as usize >= self.segments.len()) {
            return Err((
                format!("face {face} has label {l}, but there are {} segments", self.segments.len()),
                "each label indexes the `segments` list".into(),
            ));
        }
        Ok(())
    }

    /// A map built in code (checked like a file).
    pub fn new(segments: Vec<String>, labels: Vec<u32>) -> Result<SegmentMap> {
        let m = SegmentMap { faces: labels.len(), segments, labels };
        m.check(m.faces).map_err(|(reason, fix)| GeometryError::SegmentMap {
            path: PathBuf::from("<in memory>"),
            reason,
            fix,
        })?;
        Ok(m)
    }

    /// The number of faces of the mesh it labels.
    pub fn faces(&self) -> usize {
        self.faces
    }

    /// The segments' names, in label order.
    pub fn segments(&self) -> &[String] {
        &self.segments
    }

    /// The label (an index into [`SegmentMap::segments`]) of face `face`.
    pub fn label_of(&self, face: u32) -> Option<u32> {
        self.labels.get(face as usize).copied()
    }

    /// The label of the segment named `name`.
    pub fn label_named(&self, name: &str) -> Option<u32> {
        self.segments.iter().position(|s| s == name).map(|i| i as u32)
    }

    /// The name of the segment face `face` belongs to.
    pub fn name_of(&self, face: u32) -> Option<&str> {
        self.labels.get(face as usize).map(|l| self.segments[*l as usize].as_str())
    }

    /// Write it as JSON (atomically).
    pub fn save(&self, path: &Path) -> Result<()> {
        let bytes = serde_json::to_vec(self).map_err(|e| GeometryError::SegmentMap {
            path: path.to_path_buf(),
            reason: e.to_string(),
            fix: String::new(),
        })?;
        Ok(base::write_atomic(path, |w| w.write_all(&bytes))?)
    }
}
