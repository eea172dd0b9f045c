//! The scene file: per segment of the target, the looks a touch steps through.
//!
//! ```toml
//! [[segment]]
//! name = "body"                                  # a segment of the segment map
//! looks = ["#c8c8c8", "#ff8030", "brick.png"]    # colours, or images beside the scene file
//! ```
//!
//! Each segment starts on its first look; a touch that comes down on it steps it to the next
//! (after the last, the first again). Segments the scene does not name stay black. Images are
//! mapped by the target's content coordinates (its UVs, else a planar projection), as
//! `shadowless render` maps them.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail, ensure};
use render::{SegmentContent, Texture};
use serde::Deserialize;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneFile {
    #[serde(rename = "segment")]
    segments: Vec<SegmentFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SegmentFile {
    name: String,
    looks: Vec<String>,
}

/// The most looks a segment may have.
pub const MAX_LOOKS: usize = 64;

/// A scene: the looks of each segment of a segment map, loaded and checked.
pub struct Scene {
    /// Per segment label, its looks (empty: the segment stays black).
    looks: Vec<Vec<Texture>>,
    names: Vec<String>,
}

impl Scene {
    /// Read `path` against the segment names `segments` (the segment map's, in label order).
    pub fn load(path: &Path, segments: &[String]) -> Result<Scene> {
        let text = std::fs::read_to_string(path).with_context(|| format!("--scene: reading {}", path.display()))?;
        let dir = path.parent().map_or_else(|| PathBuf::from("."), Path::to_path_buf);
        Scene::parse(&text, &path.display().to_string(), &dir, segments)
    }

    /// Parse a scene's text; `origin` names it in errors, images are read relative to `dir`.
    pub fn parse(text: &str, origin: &str, dir: &Path, segments: &[String]) -> Result<Scene> {
        let file: SceneFile = toml::from_str(text)
            .map_err(|e| anyhow::anyhow!("{origin}: not a scene file: {}", e.to_string().trim_end()))?;
        let mut looks: Vec<Vec<Texture>> = vec![Vec::new(); segments.len()];
        for (k, seg) in file.segments.iter().enumerate() {
            let field = format!("{origin}: segment[{k}]");
            let Some(label) = segments.iter().position(|s| *s == seg.name) else {
                bail!("{field}.name: no segment `{}` in the segment map (it has: {})", seg.name, segments.join(", "));
            };
            ensure!(looks[label].is_empty(), "{field}.name: segment `{}` is given twice", seg.name);
            ensure!(
                (1..=MAX_LOOKS).contains(&seg.looks.len()),
                "{field}.looks: {} looks; give from 1 to {MAX_LOOKS}",
                seg.looks.len()
            );
            for (j, look) in seg.looks.iter().enumerate() {
                let texture = parse_look(look, dir).with_context(|| format!("{field}.looks[{j}]"))?;
                looks[label].push(texture);
            }
        }
        ensure!(looks.iter().any(|l| !l.is_empty()), "{origin}: names no segment; give at least one [[segment]]");
        Ok(Scene { looks, names: segments.to_vec() })
    }

    /// A scene that steps every segment through `colours` (the default without `--scene`).
    pub fn colours(segments: &[String], colours: &[[u8; 3]]) -> Scene {
        let looks = (0..segments.len())
            .map(|k| (0..colours.len()).map(|j| Texture::solid(colours[(j + k) % colours.len()])).collect::<Vec<_>>())
            .collect();
        Scene { looks, names: segments.to_vec() }
    }

    /// Segment names, in label order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// How many looks segment `label` has.
    pub fn looks_of(&self, label: usize) -> usize {
        self.looks.get(label).map_or(0, Vec::len)
    }

    /// The next look of segment `label` after `look`.
    pub fn next(&self, label: usize, look: usize) -> usize {
        match self.looks_of(label) {
            0 => 0,
            n => (look + 1) % n,
        }
    }

    /// What each segment shows in state `state` (a look index per segment).
    pub fn contents(&self, state: &[usize]) -> Vec<SegmentContent<'_>> {
        self.looks
            .iter()
            .zip(state)
            .map(|(looks, &k)| looks.get(k).map_or(SegmentContent::Off, SegmentContent::Texture))
            .collect()
    }
}

/// `#RRGGBB` or an image file (relative to `dir`).
fn parse_look(look: &str, dir: &Path) -> Result<Texture> {
    let look = look.trim();
    if let Some(hex) = look.strip_prefix('#') {
        ensure!(hex.len() == 6 && hex.chars().all(|c| c.is_ascii_hexdigit()), "`{look}` is not a colour #RRGGBB");
        let v = u32::from_str_radix(hex, 16).with_context(|| format!("`{look}` is not #RRGGBB"))?;
        return Ok(Texture::solid([(v >> 16) as u8, (v >> 8) as u8, v as u8]));
    }
    ensure!(!look.is_empty(), "an empty look; give #RRGGBB or an image file");
    Ok(Texture::load(&dir.join(look))?)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names() -> Vec<String> {
        ["body", "head", "ears"].map(String::from).to_vec()
    }

    #[test]
    fn scenes_step_through_their_looks_and_bad_ones_name_the_field() {
        let dir = tempfile::tempdir().unwrap();
        let s = Scene::parse(
            "[[segment]]\nname = \"head\"\nlooks = [\"#ff0000\", \"#00ff00\"]\n",
            "s.toml",
            dir.path(),
            &names(),
        )
        .unwrap();
        assert_eq!(s.looks_of(1), 2);
        assert_eq!(s.looks_of(0), 0);
        assert_eq!(s.next(1, 0), 1);
        assert_eq!(s.next(1, 1), 0);
        assert!(matches!(s.contents(&[0, 0, 0])[0], SegmentContent::Off));
        let bad = |text: &str| match Scene::parse(text, "s.toml", dir.path(), &names()) {
            Ok(_) => panic!("{text} was taken"),
            Err(e) => format!("{e:#}"),
        };
        let e = bad("[[segment]]\nname = \"tail\"\nlooks = [\"#ff0000\"]\n");
        assert!(e.contains("segment[0].name") && e.contains("body, head, ears"), "{e}");
        let e = bad("[[segment]]\nname = \"body\"\nlooks = []\n");
        assert!(e.contains("segment[0].looks"), "{e}");
        let e = bad("[[segment]]\nname = \"body\"\nlooks = [\"#ff00\"]\n");
        assert!(e.contains("looks[0]") && e.contains("#RRGGBB"), "{e}");
        let e = bad("[[segment]]\nname = \"body\"\nlooks = [\"nope.png\"]\n");
        assert!(e.contains("looks[0]") && e.contains("nope.png"), "{e}");
        let e = bad("[[segment]]\nname = \"body\"\nlooks = [\"#ffffff\"]\ncolour = 3\n");
        assert!(e.contains("s.toml") && e.contains("colour"), "{e}");
        let e = bad(
            "[[segment]]\nname = \"body\"\nlooks = [\"#ffffff\"]\n[[segment]]\nname = \"body\"\nlooks = [\"#ffffff\"]\n",
        );
        assert!(e.contains("twice"), "{e}");
    }
}
