//! The content images a command works on: files the user names, or the nine natural images
//! built into the binary (`fixtures::NATURAL`), which `simulate` and `universal` use when no
//! `--content` or `--images` is given, so that an installed binary needs no source tree.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

/// One content image: a file, or a built-in natural image by name.
#[derive(Debug, Clone)]
pub enum ContentImage {
    /// A PNG or JPEG file.
    File(PathBuf),
    /// A built-in natural image (`astronaut.png`) and its bytes.
    Builtin(&'static str, &'static [u8]),
}

impl ContentImage {
    /// The built-in image `name` (one of `fixtures::NATURAL_IMAGES`).
    pub fn builtin(name: &'static str) -> Result<ContentImage> {
        let bytes = fixtures::natural(name).with_context(|| format!("no built-in image {name}"))?;
        Ok(ContentImage::Builtin(name, bytes))
    }

    /// `path` when given, the built-in `name` otherwise; a given file must exist.
    pub fn file_or_builtin(path: Option<&Path>, name: &'static str, flag: &str) -> Result<ContentImage> {
        match path {
            Some(p) => {
                anyhow::ensure!(p.is_file(), "{flag} {}: no such file", p.display());
                Ok(ContentImage::File(p.to_owned()))
            }
            None => ContentImage::builtin(name),
        }
    }

    /// The file name (`astronaut.png`), for tables and reports.
    pub fn file_name(&self) -> String {
        match self {
            ContentImage::File(p) => p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
            ContentImage::Builtin(name, _) => (*name).to_owned(),
        }
    }

    /// What it is, for messages and reports: the path, or `astronaut.png (built in)`.
    pub fn describe(&self) -> String {
        match self {
            ContentImage::File(p) => p.display().to_string(),
            ContentImage::Builtin(name, _) => format!("{name} (built in)"),
        }
    }

    /// Its linear (or display) luminance, at most `max_side` pixels a side; a black image is
    /// refused ([`mask::MaskError::BlackContent`]).
    pub fn load(&self, max_side: u32, encoding: mask::Encoding) -> Result<optics::LinearImage> {
        let (img, path) = match self {
            ContentImage::File(p) => (mask::load_content_image_as(p, max_side, encoding)?, p.clone()),
            ContentImage::Builtin(_, bytes) => {
                let path = PathBuf::from(self.describe());
                (mask::decode_content_image(bytes, &path, max_side, encoding)?, path)
            }
        };
        mask::require_light(&path, &img)?;
        Ok(img)
    }
}

/// The content images (PNG, JPEG) of a folder, sorted by name; the nine built-in natural
/// images without one.
pub fn images_in(dir: Option<&Path>) -> Result<Vec<ContentImage>> {
    let Some(dir) = dir else {
        return fixtures::NATURAL.iter().map(|(name, _)| ContentImage::builtin(name)).collect();
    };
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("{}: cannot list the image folder", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| matches!(e.to_ascii_lowercase().as_str(), "png" | "jpg" | "jpeg"))
        })
        .collect();
    paths.sort();
    anyhow::ensure!(!paths.is_empty(), "{}: no PNG or JPEG images in the folder", dir.display());
    Ok(paths.into_iter().map(ContentImage::File).collect())
}
