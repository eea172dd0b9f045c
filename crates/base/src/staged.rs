//! A results folder written as a whole: everything goes into a hidden sibling folder, which
//! replaces the destination only once every file is there ([`StagedDir::commit`]). A run that
//! fails half-way leaves the previous results as they were and no partial folder behind (the
//! sibling is removed when the [`StagedDir`] is dropped uncommitted).

use std::path::{Path, PathBuf};

use crate::{BaseError, Result};

/// A folder being written; see the module docs.
#[derive(Debug)]
pub struct StagedDir {
    target: PathBuf,
    staging: tempfile::TempDir,
}

fn split(target: &Path) -> (PathBuf, String) {
    let parent = match target.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_owned(),
        _ => PathBuf::from("."),
    };
    let name = target.file_name().map_or_else(|| "out".to_owned(), |n| n.to_string_lossy().into_owned());
    (parent, name)
}

impl StagedDir {
    /// Start writing `target` (a folder). Fails at once, before any work, when `target` is a
    /// file or its parent cannot be written.
    pub fn new(target: &Path) -> Result<StagedDir> {
        let io_err = |source| BaseError::Io { path: target.to_owned(), action: "preparing the output folder", source };
        if target.exists() && !target.is_dir() {
            return Err(io_err(std::io::Error::other(
                "it is a file, not a folder; give a folder to write the results in",
            )));
        }
        let (parent, name) = split(target);
        std::fs::create_dir_all(&parent).map_err(io_err)?;
        let staging =
            tempfile::Builder::new().prefix(&format!(".{name}.partial-")).tempdir_in(&parent).map_err(io_err)?;
        Ok(StagedDir { target: target.to_owned(), staging })
    }

    /// Where to write the files now.
    pub fn path(&self) -> &Path {
        self.staging.path()
    }

    /// The folder the results will be at.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Put the written folder in place of `target` (whose old contents are removed only after
    /// the new folder is in place).
    pub fn commit(self) -> Result<()> {
        let io_err =
            |source| BaseError::Io { path: self.target.clone(), action: "replacing the output folder", source };
        let (parent, name) = split(&self.target);
        let staged = self.staging.keep();
        let old = if self.target.exists() {
            let old =
                tempfile::Builder::new().prefix(&format!(".{name}.old-")).tempdir_in(&parent).map_err(io_err)?.keep();
            std::fs::remove_dir(&old).map_err(io_err)?;
            std::fs::rename(&self.target, &old).map_err(io_err)?;
            Some(old)
        } else {
            None
        };
        if let Err(e) = std::fs::rename(&staged, &self.target) {
            // Put the old results back.
            if let Some(old) = &old {
                let _ = std::fs::rename(old, &self.target);
            }
            let _ = std::fs::remove_dir_all(&staged);
            return Err(io_err(e));
        }
        if let Some(old) = old {
            std::fs::remove_dir_all(&old).map_err(io_err)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_uncommitted_folder_leaves_the_old_results_and_a_committed_one_replaces_them() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("results");
        std::fs::create_dir(&out).unwrap();
        std::fs::write(out.join("old.txt"), "old").unwrap();
        {
            let s = StagedDir::new(&out).unwrap();
            std::fs::write(s.path().join("new.txt"), "half").unwrap();
            // Dropped: the run failed.
        }
        assert_eq!(std::fs::read_to_string(out.join("old.txt")).unwrap(), "old");
        assert!(!out.join("new.txt").exists());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        let s = StagedDir::new(&out).unwrap();
        std::fs::write(s.path().join("new.txt"), "new").unwrap();
        s.commit().unwrap();
        assert!(!out.join("old.txt").exists());
        assert_eq!(std::fs::read_to_string(out.join("new.txt")).unwrap(), "new");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        // A file where the folder should go is refused up front.
        std::fs::write(dir.path().join("file"), "x").unwrap();
        assert!(StagedDir::new(&dir.path().join("file")).is_err());
    }
}
