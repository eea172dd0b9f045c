//! The mask's files: what a printer needs (`mask-600dpi.png`, `mask-print.pdf`), what a cutter
//! needs (`mask-cut.svg`), and what people look at (`rho.png`, `energy.svg`).
//!
//! The print raster is one global grid of square pixels of `25.4 / dpi` mm over the plate, row 0
//! at the plate's `+y` edge, column 0 at its `-x` edge; a pixel is black when the hole under its
//! centre is covered. The 488 mm plate is 11528 px at 600 dpi. The PDF's sheets are windows of
//! that same grid, so they agree with the PNG pixel for pixel.
//!
//! Where things are: [`PrintConfig`] here; the raster (`raster`), the 1-bit PNG and the pictures
//! (`png`), the tiled PDF (`pdf`), the SVGs (`svg`: cut paper, `E(lambda)`, bar chart) and the
//! whole output folder with `mask.json` (`mask_dir`), all re-exported here.

mod mask_dir;
mod pdf;
mod png;
mod raster;
mod svg;

use serde::{Deserialize, Serialize};

pub use self::mask_dir::{MaskFiles, write_mask_dir};
pub use self::pdf::{PdfInfo, SheetInfo, write_pdf};
pub use self::png::{PngInfo, colormap, write_mask_preview_png, write_png, write_ratio_png};
pub use self::svg::{write_cut_svg, write_energy_svg, write_pair_bars_svg};
use crate::{MaskError, Result};

/// Paper sizes for the tiled PDF.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Sheet {
    /// 297 x 420 mm (the paper's OKI MC843 prints A3).
    #[default]
    A3,
    /// 210 x 297 mm.
    A4,
}

impl Sheet {
    /// Portrait width and height in mm.
    pub fn size_mm(self) -> (f64, f64) {
        match self {
            Sheet::A3 => (297.0, 420.0),
            Sheet::A4 => (210.0, 297.0),
        }
    }
}

/// Print settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PrintConfig {
    /// Printer resolution (dots per inch).
    pub dpi: f64,
    /// Sheet size for the PDF.
    pub sheet: Sheet,
    /// Blank margin on every sheet edge (mm).
    pub margin_mm: f64,
    /// How far neighbouring sheets overlap (mm); registration crosses sit in the overlaps.
    pub overlap_mm: f64,
    /// Cell size of the cut-paper SVG (mm).
    pub cut_cell_mm: f64,
}

impl Default for PrintConfig {
    /// 600 dpi on A3 with 10 mm margins, 10 mm overlaps and a 10 mm cut-paper grid.
    fn default() -> Self {
        Self { dpi: 600.0, sheet: Sheet::A3, margin_mm: 10.0, overlap_mm: 10.0, cut_cell_mm: 10.0 }
    }
}

impl PrintConfig {
    /// Edge of one print pixel (mm).
    fn pixel_mm(&self) -> f64 {
        25.4 / self.dpi
    }

    /// Every setting in its range, or [`MaskError::InvalidValue`] naming the first one that is not.
    fn validate(&self) -> Result<()> {
        let bad = |field: &str, v: f64, fix: &str| {
            Err(MaskError::InvalidValue { field: field.into(), value: v.to_string(), fix: fix.into() })
        };
        if !(self.dpi.is_finite() && (72.0..=4800.0).contains(&self.dpi)) {
            return bad("print.dpi", self.dpi, "must lie in 72..=4800 (600 for the paper's printer)");
        }
        if !(self.margin_mm.is_finite() && (3.0..=40.0).contains(&self.margin_mm)) {
            return bad("print.margin_mm", self.margin_mm, "must lie in 3..=40 mm");
        }
        if !(self.overlap_mm.is_finite() && (2.0..=40.0).contains(&self.overlap_mm)) {
            return bad("print.overlap_mm", self.overlap_mm, "must lie in 2..=40 mm");
        }
        if !(self.cut_cell_mm.is_finite() && self.cut_cell_mm >= 1.0) {
            return bad("print.cut_cell_mm", self.cut_cell_mm, "must be at least 1 mm");
        }
        Ok(())
    }
}
