//! A results folder written as a whole: everything goes into a hidden sibling folder, which
//! replaces the destination only once every file is there ([`StagedDir::commit`]). A run that
//! fails half-way leaves the previous results as they were and no partial folder behind (the
//! sibling is removed when the [`StagedDir`] is dropped uncommitted).
//!
//! Because the destination is replaced, not merged into, a folder that already holds files is
//! only replaced when a shadowless run wrote it: every committed folder carries a marker file,
//! [`MARKER`]. `--out ~/Documents` by mistake is refused before any work
//! ([`BaseError::ForeignFolder`]); an empty folder, or one from an earlier run, is fine.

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

/// The file that marks a folder as written by a shadowless run (and so replaceable by the next).
pub const MARKER: &str = ".shadowless-results";

impl StagedDir {
    /// Start writing `target` (a folder). Fails at once, before any work, when `target` is a
    /// file, a folder holding files no shadowless run wrote, or its parent cannot be written.
    pub fn new(target: &Path) -> Result<StagedDir> {
        let io_err = |source| BaseError::Io { path: target.to_owned(), action: "preparing the output folder", source };
        if target.exists() && !target.is_dir() {
            return Err(io_err(std::io::Error::other(
                "it is a file, not a folder; give a folder to write the results in",
            )));
        }
        // `.` or `..` has no name of its own to put a sibling beside: resolve it.
        let target = if target.is_dir() { target.canonicalize().map_err(io_err)? } else { target.to_owned() };
        if target.is_dir() && !target.join(MARKER).is_file() {
            let first = std::fs::read_dir(&target)
                .map_err(io_err)?
                .filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .min();
            if let Some(first) = first {
                return Err(BaseError::ForeignFolder { path: target, first });
            }
        }
        let target = target.as_path();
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
        std::fs::write(
            self.staging.path().join(MARKER),
            "written by shadowless: the next run that writes here replaces this folder as a whole\n",
        )
        .map_err(io_err)?;
        // Temporary folders are created private; the results are an ordinary user folder.
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(self.staging.path(), std::fs::Permissions::from_mode(0o755)).map_err(io_err)?;
        }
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
        // An earlier run's results.
        let s = StagedDir::new(&out).unwrap();
        std::fs::write(s.path().join("old.txt"), "old").unwrap();
        s.commit().unwrap();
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

    #[test]
    fn a_folder_no_run_wrote_is_never_replaced_but_an_empty_one_is_used() {
        let dir = tempfile::tempdir().unwrap();
        let mine = dir.path().join("documents");
        std::fs::create_dir(&mine).unwrap();
        std::fs::write(mine.join("thesis.tex"), "years of work").unwrap();
        let e = StagedDir::new(&mine).unwrap_err();
        assert!(matches!(&e, BaseError::ForeignFolder { first, .. } if first == "thesis.tex"), "{e}");
        assert!(e.to_string().contains("give a new or empty folder"), "{e}");
        assert_eq!(std::fs::read_to_string(mine.join("thesis.tex")).unwrap(), "years of work");
        // `documents/.` (or `.` inside it) is the same folder.
        let dot = StagedDir::new(&mine.join("."));
        assert!(matches!(dot, Err(BaseError::ForeignFolder { .. })), "{dot:?}");
        // An empty folder is used, and once written it may be written again.
        let empty = dir.path().join("empty");
        std::fs::create_dir(&empty).unwrap();
        let s = StagedDir::new(&empty).unwrap();
        std::fs::write(s.path().join("a.json"), "1").unwrap();
        s.commit().unwrap();
        assert!(empty.join(MARKER).is_file());
        let s = StagedDir::new(&empty).unwrap();
        std::fs::write(s.path().join("b.json"), "2").unwrap();
        s.commit().unwrap();
        assert!(empty.join("b.json").is_file() && !empty.join("a.json").exists());
    }
}
