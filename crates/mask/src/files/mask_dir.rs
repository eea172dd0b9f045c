//! The whole output folder of `shadowless mask`: every file, and `mask.json` with the figures.

use std::path::Path;

use base::write_atomic;
use optics::HoleGrid;
use serde::Serialize;

use super::PrintConfig;
use super::pdf::{PdfInfo, layout, write_pdf};
use super::png::{PngInfo, write_png, write_ratio_png};
use super::svg::{write_cut_svg, write_energy_svg};
use crate::{MaskError, MaskSolution, Result};

/// What [`write_mask_dir`] wrote.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MaskFiles {
    /// `mask-600dpi.png`.
    pub png: PngInfo,
    /// `mask-print.pdf`.
    pub pdf: PdfInfo,
    /// Black cells of `mask-cut.svg`.
    pub cut_cells: usize,
}

/// Write the mask's output folder: `mask.json` (`lambda`, the threshold the mask was made with,
/// and its `energy`, covered fraction and flux sums before and after; the search's `lambda_star`,
/// `energy_at_lambda_star`, `exact_optimum_energy` and `curve`; the print files' figures; and
/// `meta`, which the caller fills with the plate and rig parameters), `rho.png`, `energy.svg`,
/// `mask-600dpi.png`, `mask-print.pdf`, `mask-cut.svg`.
pub fn write_mask_dir(
    dir: &Path,
    holes: &HoleGrid,
    flux: &optics::HoleFlux,
    sol: &MaskSolution,
    meta: reports::MaskMeta,
    cfg: &PrintConfig,
    title: &str,
) -> Result<MaskFiles> {
    cfg.validate()?;
    // Fail on an impossible sheet layout before anything is written.
    layout(holes, cfg)?;
    let lit: Vec<bool> = flux.stray.iter().zip(&flux.converging).map(|(s, c)| *s > 0.0 || *c > 0.0).collect();
    write_ratio_png(&dir.join("rho.png"), holes, &sol.ratio, &lit, 2.0)?;
    let search = &sol.search;
    if !search.curve.is_empty() {
        write_energy_svg(&dir.join("energy.svg"), &search.curve, search.lambda_star, &format!("E(lambda): {title}"))?;
    }
    let png = write_png(&dir.join("mask-600dpi.png"), holes, &sol.mask, cfg)?;
    let pdf = write_pdf(&dir.join("mask-print.pdf"), holes, &sol.mask, cfg, title)?;
    let cut_cells = write_cut_svg(&dir.join("mask-cut.svg"), holes, &sol.mask, cfg)?;
    let covered = sol.mask.count();
    let json = reports::MaskReport {
        lambda: sol.lambda,
        lambda_star: search.lambda_star,
        energy: sol.energy,
        energy_at_lambda_star: search.energy_at_lambda_star(),
        exact_optimum_energy: search.exact_optimum_energy,
        covered_fraction: sol.covered_fraction,
        holes: holes.len(),
        covered_holes: covered,
        stray_sum_before: sol.stray_before,
        stray_sum_after: sol.stray_after,
        converging_sum_before: sol.converging_before,
        converging_sum_after: sol.converging_after,
        curve: search.curve.iter().map(|(l, e)| [*l, *e]).collect(),
        print: reports::MaskPrintReport {
            dpi: cfg.dpi,
            png: reports::MaskPngReport {
                width: png.width,
                height: png.height,
                pixels_per_metre: png.pixels_per_metre,
                black_pixels: png.black_pixels,
            },
            pdf: reports::MaskPdfReport {
                sheet_mm: [pdf.sheet_mm.0, pdf.sheet_mm.1],
                grid: [pdf.grid.0, pdf.grid.1],
                sheets: pdf
                    .sheets
                    .iter()
                    .map(|s| reports::MaskSheetReport {
                        label: s.label.clone(),
                        columns: [s.columns.0, s.columns.1],
                        rows: [s.rows.0, s.rows.1],
                        cut_x_mm: [s.cut_x_mm.0, s.cut_x_mm.1],
                        cut_y_mm: [s.cut_y_mm.0, s.cut_y_mm.1],
                    })
                    .collect(),
            },
            cut_cell_mm: cfg.cut_cell_mm,
            cut_black_cells: cut_cells,
        },
        meta,
    };
    let json_path = dir.join("mask.json");
    let text =
        serde_json::to_vec_pretty(&json).map_err(|source| MaskError::Json { path: json_path.clone(), source })?;
    write_atomic(&json_path, |w| w.write_all(&text))?;
    Ok(MaskFiles { png, pdf, cut_cells })
}
