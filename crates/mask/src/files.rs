//! The mask's files: what a printer needs (`mask-600dpi.png`, `mask-print.pdf`), what a cutter
//! needs (`mask-cut.svg`), and what people look at (`rho.png`, `energy.svg`).
//!
//! The print raster is one global grid of square pixels of `25.4 / dpi` mm over the plate, row 0
//! at the plate's `+y` edge, column 0 at its `-x` edge; a pixel is black when the hole under its
//! centre is covered. The 488 mm plate is 11528 px at 600 dpi. The PDF's sheets are windows of
//! that same grid, so they agree with the PNG pixel for pixel.

use std::f64::consts::FRAC_1_SQRT_2;
use std::io::Write;
use std::path::Path;

use base::write_atomic;
use optics::HoleGrid;
use pdf_writer::{Content, Finish, Name, Pdf, Rect, Ref, Str};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::{Mask, MaskError, Result};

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
    fn pixel_mm(&self) -> f64 {
        25.4 / self.dpi
    }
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

/// Which holes are covered, indexed by lattice cell, for fast lookups by plate position.
struct Coverage {
    a_min: i32,
    b_min: i32,
    na: i32,
    nb: i32,
    inv_pitch: f64,
    covered: Vec<bool>,
}

impl Coverage {
    fn new(holes: &HoleGrid, mask: &Mask) -> Self {
        let a_min = holes.a_min;
        let b_min = (holes.a_min..=holes.a_max()).map(|a| holes.row_range(a).start).min().unwrap_or(0);
        let b_max = (holes.a_min..=holes.a_max()).map(|a| holes.row_range(a).end).max().unwrap_or(0);
        let (na, nb) = (holes.rows() as i32, (b_max - b_min).max(0));
        let mut covered = vec![false; (na * nb) as usize];
        let mut id = 0;
        for a in holes.a_min..=holes.a_max() {
            for b in holes.row_range(a) {
                covered[((a - a_min) * nb + (b - b_min)) as usize] = mask.covered(id);
                id += 1;
            }
        }
        Self { a_min, b_min, na, nb, inv_pitch: 1.0 / holes.pitch, covered }
    }

    #[inline]
    fn at(&self, x: f64, y: f64) -> bool {
        let s = (x + y) * FRAC_1_SQRT_2 * self.inv_pitch;
        let r = (x - y) * FRAC_1_SQRT_2 * self.inv_pitch;
        let (a, b) = (s.floor() as i32 - self.a_min, r.floor() as i32 - self.b_min);
        a >= 0 && b >= 0 && a < self.na && b < self.nb && self.covered[(a * self.nb + b) as usize]
    }
}

/// The global print raster: pixel size and count over the plate.
#[derive(Debug, Clone, Copy)]
struct Raster {
    px_mm: f64,
    width: usize,
    height: usize,
    half: [f64; 2],
}

impl Raster {
    fn new(holes: &HoleGrid, cfg: &PrintConfig) -> Self {
        let px_mm = cfg.pixel_mm();
        let width = (2.0 * holes.half[0] / px_mm).round() as usize;
        let height = (2.0 * holes.half[1] / px_mm).round() as usize;
        Self { px_mm, width, height, half: holes.half }
    }

    /// Pack pixel rows `rows` of columns `cols` at 1 bit per pixel, MSB first, rows padded to a
    /// byte; bit 1 = `open_bit` for open holes. Returns the bytes and the number of black pixels.
    fn pack(
        &self,
        cov: &Coverage,
        rows: std::ops::Range<usize>,
        cols: std::ops::Range<usize>,
        open_bit: bool,
    ) -> (Vec<u8>, u64) {
        let row_bytes = cols.len().div_ceil(8);
        let chunks: Vec<(Vec<u8>, u64)> = rows
            .collect::<Vec<_>>()
            .par_chunks(256)
            .map(|chunk| {
                let mut out = vec![0u8; chunk.len() * row_bytes];
                let mut black = 0u64;
                for (r, &py) in chunk.iter().enumerate() {
                    let y = self.half[1] - (py as f64 + 0.5) * self.px_mm;
                    let row = &mut out[r * row_bytes..(r + 1) * row_bytes];
                    for (c, px) in cols.clone().enumerate() {
                        let x = -self.half[0] + (px as f64 + 0.5) * self.px_mm;
                        let inside = x.abs() <= self.half[0] && y.abs() <= self.half[1];
                        let covered = inside && cov.at(x, y);
                        black += u64::from(covered);
                        // Ink (covered) is bit 0 when open_bit is set, bit 1 otherwise.
                        if covered != open_bit {
                            row[c / 8] |= 0x80 >> (c % 8);
                        }
                    }
                }
                (out, black)
            })
            .collect();
        let black = chunks.iter().map(|c| c.1).sum();
        (chunks.into_iter().flat_map(|c| c.0).collect(), black)
    }
}

/// What [`write_png`] wrote.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PngInfo {
    /// Pixels across.
    pub width: usize,
    /// Pixels down.
    pub height: usize,
    /// Pixels per metre (pHYs).
    pub pixels_per_metre: u32,
    /// Black (covered) pixels.
    pub black_pixels: u64,
}

/// The whole plate as a 1-bit PNG at exact scale: palette index 0 black (covered holes),
/// index 1 fully transparent (open holes), pHYs in pixels per metre.
pub fn write_png(path: &Path, holes: &HoleGrid, mask: &Mask, cfg: &PrintConfig) -> Result<PngInfo> {
    cfg.validate()?;
    let cov = Coverage::new(holes, mask);
    let raster = Raster::new(holes, cfg);
    let ppm = (cfg.dpi / 0.0254).round() as u32;
    let mut black = 0;
    write_atomic(path, |w| {
        let mut enc = png::Encoder::new(w, raster.width as u32, raster.height as u32);
        enc.set_color(png::ColorType::Indexed);
        enc.set_depth(png::BitDepth::One);
        enc.set_palette(vec![0, 0, 0, 255, 255, 255]);
        enc.set_trns(vec![255u8, 0]);
        enc.set_pixel_dims(Some(png::PixelDimensions { xppu: ppm, yppu: ppm, unit: png::Unit::Meter }));
        enc.set_compression(png::Compression::Fast);
        let mut writer = enc.write_header().map_err(std::io::Error::other)?;
        let mut stream = writer.stream_writer().map_err(std::io::Error::other)?;
        // Bands of rows, so that only a band's raster is held at a time.
        let band = 1024;
        for start in (0..raster.height).step_by(band) {
            let rows = start..(start + band).min(raster.height);
            let (bytes, b) = raster.pack(&cov, rows, 0..raster.width, true);
            black += b;
            stream.write_all(&bytes)?;
        }
        stream.finish().map_err(std::io::Error::other)?;
        Ok(())
    })?;
    Ok(PngInfo { width: raster.width, height: raster.height, pixels_per_metre: ppm, black_pixels: black })
}

/// One sheet of the tiled PDF.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SheetInfo {
    /// Label printed on it, e.g. `B2` (row letter, column number).
    pub label: String,
    /// The plate region it prints, in pixels of the global raster: columns and rows.
    pub columns: (usize, usize),
    /// Rows of the global raster.
    pub rows: (usize, usize),
    /// The cell to cut out (plate mm): x range.
    pub cut_x_mm: (f64, f64),
    /// The cell to cut out (plate mm): y range.
    pub cut_y_mm: (f64, f64),
}

/// What [`write_pdf`] wrote.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PdfInfo {
    /// Sheet width and height (mm), as laid out (portrait or landscape).
    pub sheet_mm: (f64, f64),
    /// Sheets across and down.
    pub grid: (usize, usize),
    /// Every sheet.
    pub sheets: Vec<SheetInfo>,
}

const MM: f64 = 72.0 / 25.4;
const HEADER_MM: f64 = 9.0;
const FOOTER_MM: f64 = 16.0;

/// Cells along one axis: the fewest `n` with `len / n (+ overlap if n > 1) <= avail`.
fn cells(len: f64, avail: f64, overlap: f64) -> Option<usize> {
    (1..=64).find(|&n| len / n as f64 + if n > 1 { overlap } else { 0.0 } <= avail)
}

fn layout(holes: &HoleGrid, cfg: &PrintConfig) -> Result<((f64, f64), (usize, usize))> {
    let (w, h) = cfg.sheet.size_mm();
    let plate = (2.0 * holes.half[0], 2.0 * holes.half[1]);
    let mut best: Option<((f64, f64), (usize, usize))> = None;
    for (sw, sh) in [(h, w), (w, h)] {
        let avail = (sw - 2.0 * cfg.margin_mm, sh - 2.0 * cfg.margin_mm - HEADER_MM - FOOTER_MM);
        if avail.0 < 4.0 * cfg.overlap_mm || avail.1 < 4.0 * cfg.overlap_mm {
            continue;
        }
        if let (Some(nx), Some(ny)) = (cells(plate.0, avail.0, cfg.overlap_mm), cells(plate.1, avail.1, cfg.overlap_mm))
            && best.is_none_or(|(_, (bx, by))| nx * ny < bx * by)
        {
            best = Some(((sw, sh), (nx, ny)));
        }
    }
    best.ok_or_else(|| MaskError::InvalidValue {
        field: "print.margin_mm / print.overlap_mm".into(),
        value: format!("{} / {}", cfg.margin_mm, cfg.overlap_mm),
        fix: "leave room on the sheet for the mask: use smaller margins or overlaps".into(),
    })
}

/// The plate tiled on sheets at exact scale: each sheet holds a window of the global 600 dpi
/// raster as a 1-bit image mask (black where covered, nothing where open), crop marks at the
/// edges of its cell, registration crosses in the overlaps with its neighbours, a label, and a
/// 100 mm ruler to check that the printer did not scale. The viewer preference says: print at
/// 100 % (`/PrintScaling /None`).
pub fn write_pdf(path: &Path, holes: &HoleGrid, mask: &Mask, cfg: &PrintConfig, title: &str) -> Result<PdfInfo> {
    cfg.validate()?;
    let cov = Coverage::new(holes, mask);
    let raster = Raster::new(holes, cfg);
    let ((sw, sh), (nx, ny)) = layout(holes, cfg)?;
    let plate = (2.0 * holes.half[0], 2.0 * holes.half[1]);
    let (cw, ch) = (plate.0 / nx as f64, plate.1 / ny as f64);
    let px = raster.px_mm;

    let mut pdf = Pdf::new();
    let catalog = Ref::new(1);
    let tree = Ref::new(2);
    let font = Ref::new(3);
    let mut next = 4;
    let mut alloc = || {
        let r = Ref::new(next);
        next += 1;
        r
    };
    let mut pages = Vec::new();
    let mut sheets = Vec::new();
    let mut cat = pdf.catalog(catalog);
    cat.pages(tree);
    cat.viewer_preferences().pair(Name(b"PrintScaling"), Name(b"None"));
    cat.finish();
    pdf.type1_font(font).base_font(Name(b"Helvetica"));

    for row in 0..ny {
        for col in 0..nx {
            let (page, content_id, image_id) = (alloc(), alloc(), alloc());
            pages.push(page);
            // The cell (to cut) and the printed window (cell plus half an overlap toward each neighbour), plate mm.
            let cut_x = (-holes.half[0] + col as f64 * cw, -holes.half[0] + (col + 1) as f64 * cw);
            let cut_y = (holes.half[1] - (row + 1) as f64 * ch, holes.half[1] - row as f64 * ch);
            let ov = 0.5 * cfg.overlap_mm;
            let win_x = (cut_x.0 - if col > 0 { ov } else { 0.0 }, cut_x.1 + if col + 1 < nx { ov } else { 0.0 });
            let win_y = (cut_y.0 - if row + 1 < ny { ov } else { 0.0 }, cut_y.1 + if row > 0 { ov } else { 0.0 });
            // Whole pixels of the global raster.
            let c0 = ((win_x.0 + holes.half[0]) / px).floor().max(0.0) as usize;
            let c1 = (((win_x.1 + holes.half[0]) / px).ceil() as usize).min(raster.width);
            let r0 = ((holes.half[1] - win_y.1) / px).floor().max(0.0) as usize;
            let r1 = (((holes.half[1] - win_y.0) / px).ceil() as usize).min(raster.height);
            let (wpx, hpx) = (c1 - c0, r1 - r0);
            // Image mask: sample 0 paints (covered), 1 leaves the sheet clear.
            let (bits, _) = raster.pack(&cov, r0..r1, c0..c1, true);
            let data = miniz_oxide::deflate::compress_to_vec_zlib(&bits, 6);
            drop(bits);
            let mut img = pdf.image_xobject(image_id, &data);
            img.filter(pdf_writer::Filter::FlateDecode);
            img.width(wpx as i32);
            img.height(hpx as i32);
            img.image_mask(true);
            img.bits_per_component(1);
            img.finish();

            // Where the window's top-left pixel corner sits on the sheet (mm from the sheet's
            // bottom-left), and the plate-to-sheet mapping.
            let left = cfg.margin_mm;
            let top = sh - cfg.margin_mm - HEADER_MM;
            let x0_plate = -holes.half[0] + c0 as f64 * px;
            let y0_plate = holes.half[1] - r0 as f64 * px;
            let to_sheet = |x: f64, y: f64| ((left + (x - x0_plate)) * MM, (top - (y0_plate - y)) * MM);
            let (img_w, img_h) = (wpx as f64 * px, hpx as f64 * px);

            let mut c = Content::new();
            c.save_state();
            c.set_fill_gray(0.0);
            c.transform([
                (img_w * MM) as f32,
                0.0,
                0.0,
                (img_h * MM) as f32,
                (left * MM) as f32,
                ((top - img_h) * MM) as f32,
            ]);
            c.x_object(Name(b"Im1"));
            c.restore_state();

            c.set_stroke_gray(0.0);
            c.set_line_width(0.3);
            // Crop marks: ticks outside the window, on the lines of the cell's edges.
            let tick = 6.0;
            for &x in &[cut_x.0, cut_x.1] {
                let (sx, _) = to_sheet(x, 0.0);
                let (_, y_top) = to_sheet(0.0, win_y.1);
                let (_, y_bot) = to_sheet(0.0, win_y.0);
                c.move_to(sx as f32, (y_top + 1.5 * MM) as f32).line_to(sx as f32, (y_top + (1.5 + tick) * MM) as f32);
                c.move_to(sx as f32, (y_bot - 1.5 * MM) as f32)
                    .line_to(sx as f32, (y_bot - (1.5 + tick) * MM).max(0.0) as f32);
            }
            for &y in &[cut_y.0, cut_y.1] {
                let (_, sy) = to_sheet(0.0, y);
                let (x_l, _) = to_sheet(win_x.0, 0.0);
                let (x_r, _) = to_sheet(win_x.1, 0.0);
                c.move_to((x_l - 1.5 * MM) as f32, sy as f32)
                    .line_to((x_l - (1.5 + tick) * MM).max(0.0) as f32, sy as f32);
                c.move_to((x_r + 1.5 * MM) as f32, sy as f32).line_to((x_r + (1.5 + tick) * MM) as f32, sy as f32);
            }
            c.stroke();
            // Registration crosses in the middle of each overlap strip, at a third and two thirds
            // along it: the neighbouring sheet prints them at the same plate points.
            let mut crosses = Vec::new();
            if col + 1 < nx {
                for f in [1.0 / 3.0, 2.0 / 3.0] {
                    crosses.push((cut_x.1, cut_y.0 + f * ch));
                }
            }
            if col > 0 {
                for f in [1.0 / 3.0, 2.0 / 3.0] {
                    crosses.push((cut_x.0, cut_y.0 + f * ch));
                }
            }
            if row + 1 < ny {
                for f in [1.0 / 3.0, 2.0 / 3.0] {
                    crosses.push((cut_x.0 + f * cw, cut_y.0));
                }
            }
            if row > 0 {
                for f in [1.0 / 3.0, 2.0 / 3.0] {
                    crosses.push((cut_x.0 + f * cw, cut_y.1));
                }
            }
            c.set_line_width(0.25);
            for (x, y) in crosses {
                let (sx, sy) = to_sheet(x, y);
                let arm = 0.45 * cfg.overlap_mm * MM;
                c.move_to((sx - arm) as f32, sy as f32).line_to((sx + arm) as f32, sy as f32);
                c.move_to(sx as f32, (sy - arm) as f32).line_to(sx as f32, (sy + arm) as f32);
            }
            c.stroke();
            // Label.
            let label = format!("{}{}", (b'A' + row as u8) as char, col + 1);
            let text = format!(
                "{title} - sheet {label} (row {} of {ny}, column {} of {nx}) - cut x {:.1}..{:.1} mm, y {:.1}..{:.1} mm - print at 100 %, no scaling",
                row + 1,
                col + 1,
                cut_x.0,
                cut_x.1,
                cut_y.0,
                cut_y.1
            );
            c.begin_text();
            c.set_font(Name(b"F1"), 8.0);
            c.next_line((cfg.margin_mm * MM) as f32, ((sh - cfg.margin_mm - 5.0) * MM) as f32);
            c.show(Str(text.as_bytes()));
            c.end_text();
            // 100 mm ruler in the footer.
            let (rx, ry) = (cfg.margin_mm, cfg.margin_mm + 6.0);
            c.set_line_width(0.3);
            c.move_to((rx * MM) as f32, (ry * MM) as f32).line_to(((rx + 100.0) * MM) as f32, (ry * MM) as f32);
            for mm in 0..=100 {
                let len = if mm % 10 == 0 {
                    3.0
                } else if mm % 5 == 0 {
                    2.0
                } else {
                    1.0
                };
                let x = ((rx + mm as f64) * MM) as f32;
                c.move_to(x, (ry * MM) as f32).line_to(x, ((ry + len) * MM) as f32);
            }
            c.stroke();
            c.begin_text();
            c.set_font(Name(b"F1"), 7.0);
            c.next_line((rx * MM) as f32, ((ry - 4.0) * MM) as f32);
            c.show(Str(b"0"));
            c.next_line((50.0 * MM) as f32 - 2.0, 0.0);
            c.show(Str(b"50"));
            c.next_line((50.0 * MM) as f32, 0.0);
            c.show(Str(b"100 mm: measure this ruler; if it is not 100 mm the printer scaled the sheet"));
            c.end_text();

            let stream = c.finish();
            pdf.stream(content_id, &stream);
            let mut p = pdf.page(page);
            p.media_box(Rect::new(0.0, 0.0, (sw * MM) as f32, (sh * MM) as f32));
            p.parent(tree);
            p.contents(content_id);
            let mut res = p.resources();
            res.x_objects().pair(Name(b"Im1"), image_id);
            res.fonts().pair(Name(b"F1"), font);
            res.finish();
            p.finish();
            sheets.push(SheetInfo { label, columns: (c0, c1), rows: (r0, r1), cut_x_mm: cut_x, cut_y_mm: cut_y });
        }
    }
    pdf.pages(tree).kids(pages.iter().copied()).count(pages.len() as i32);
    let bytes = pdf.finish();
    write_atomic(path, |w| w.write_all(&bytes))?;
    Ok(PdfInfo { sheet_mm: (sw, sh), grid: (nx, ny), sheets })
}

/// A false-colour map of the normalised ratio (blue small, red large), `px_per_mm` pixels per
/// millimetre; holes with no light are dark gray, outside the plate white.
pub fn write_ratio_png(path: &Path, holes: &HoleGrid, ratio: &[f32], lit: &[bool], px_per_mm: f64) -> Result<()> {
    write_plate_png(path, holes, px_per_mm, 255, |id| if lit[id] { colormap(ratio[id]) } else { [60, 60, 60] })
}

/// A small picture of a mask for figures (not for printing): covered holes black, open white,
/// outside the plate light gray, `px_per_mm` pixels a millimetre.
pub fn write_mask_preview_png(path: &Path, holes: &HoleGrid, mask: &Mask, px_per_mm: f64) -> Result<()> {
    write_plate_png(path, holes, px_per_mm, 200, |id| if mask.covered(id) { [0; 3] } else { [255; 3] })
}

/// The plate as an RGB picture: each pixel the colour `colour(hole)` of the hole under it,
/// `outside` (gray level) off the plate.
fn write_plate_png(
    path: &Path,
    holes: &HoleGrid,
    px_per_mm: f64,
    outside: u8,
    colour: impl Fn(usize) -> [u8; 3] + Sync,
) -> Result<()> {
    let w = (2.0 * holes.half[0] * px_per_mm).round().max(1.0) as usize;
    let h = (2.0 * holes.half[1] * px_per_mm).round().max(1.0) as usize;
    let mut rgb = vec![outside; w * h * 3];
    rgb.par_chunks_mut(w * 3).enumerate().for_each(|(py, row)| {
        let y = holes.half[1] - (py as f64 + 0.5) / px_per_mm;
        for px in 0..w {
            let x = -holes.half[0] + (px as f64 + 0.5) / px_per_mm;
            if let Some(id) = holes.id_at(glam::DVec2::new(x, y)) {
                row[px * 3..px * 3 + 3].copy_from_slice(&colour(id));
            }
        }
    });
    Ok(base::png::write_rgb8(path, w, h, &rgb)?)
}

/// A grouped bar chart (SVG) of two values per named item: the paper's Fig. 9 comparison of E for
/// the universal and the optimal mask per image.
pub fn write_pair_bars_svg(path: &Path, title: &str, names: &[String], series: [(&str, &[f64]); 2]) -> Result<()> {
    use plotters::prelude::*;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 480)).into_drawing_area();
        let top = series.iter().flat_map(|s| s.1.iter().copied()).fold(0.0, f64::max).max(1e-9) * 1.15;
        let n = names.len().max(1);
        let plot = || -> std::result::Result<(), Box<dyn std::error::Error>> {
            root.fill(&WHITE)?;
            let mut chart = ChartBuilder::on(&root)
                .caption(title, ("sans-serif", 20))
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(50)
                .build_cartesian_2d(0.0..n as f64, 0.0..top)?;
            chart.configure_mesh().disable_x_mesh().x_labels(0).y_desc("E").draw()?;
            // Each item's name above its pair of bars.
            chart.draw_series(names.iter().enumerate().map(|(i, name)| {
                let v = series.iter().filter_map(|s| s.1.get(i)).copied().fold(0.0, f64::max);
                Text::new(name.clone(), (i as f64 + 0.1, v + 0.03 * top), ("sans-serif", 13))
            }))?;
            for (k, (label, values)) in series.iter().enumerate() {
                let color = if k == 0 { BLUE.mix(0.8) } else { RED.mix(0.8) };
                chart
                    .draw_series(values.iter().enumerate().map(|(i, v)| {
                        let x0 = i as f64 + 0.1 + 0.4 * k as f64;
                        Rectangle::new([(x0, 0.0), (x0 + 0.38, *v)], color.filled())
                    }))?
                    .label(*label)
                    .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 10, y + 5)], color.filled()));
            }
            chart.configure_series_labels().background_style(WHITE).border_style(BLACK).draw()?;
            root.present()?;
            Ok(())
        };
        plot().map_err(|e| MaskError::InvalidValue {
            field: path.display().to_string(),
            value: String::new(),
            fix: format!("plotting failed: {e}"),
        })?;
    }
    write_atomic(path, |w| w.write_all(svg.as_bytes()))?;
    Ok(())
}

/// A jet-like colour map over `[0, 1]`: blue, cyan, green, yellow, red.
pub fn colormap(v: f32) -> [u8; 3] {
    let v = v.clamp(0.0, 1.0);
    let ch = |c: f32| ((1.5 - (4.0 * v - c).abs()).clamp(0.0, 1.0) * 255.0) as u8;
    [ch(3.0), ch(2.0), ch(1.0)]
}

/// `E(lambda)` as an SVG line plot with `lambda*` marked (the paper's Fig. 8).
pub fn write_energy_svg(path: &Path, curve: &[(f64, f64)], lambda_star: f64, title: &str) -> Result<()> {
    use plotters::prelude::*;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (720, 480)).into_drawing_area();
        let e_max = curve.iter().map(|c| c.1).fold(0.0, f64::max).max(1.0) * 1.05;
        let e_min = curve.iter().map(|c| c.1).fold(f64::INFINITY, f64::min).min(e_max);
        let e_star = curve.iter().find(|c| c.0 == lambda_star).map(|c| c.1).unwrap_or(e_min);
        let plot = || -> std::result::Result<(), Box<dyn std::error::Error + '_>> {
            root.fill(&WHITE)?;
            let mut chart = ChartBuilder::on(&root)
                .caption(title, ("sans-serif", 18))
                .margin(15)
                .x_label_area_size(40)
                .y_label_area_size(55)
                .build_cartesian_2d(0f64..1f64, (e_min * 0.95).min(0.5)..e_max)?;
            chart.configure_mesh().x_desc("lambda").y_desc("E(lambda)").draw()?;
            chart.draw_series(LineSeries::new(curve.iter().copied(), BLUE.stroke_width(2)))?;
            chart
                .draw_series(std::iter::once(Circle::new((lambda_star, e_star), 5, RED.filled())))?
                .label(format!("lambda* = {lambda_star:.2}, E = {e_star:.3}"));
            chart.configure_series_labels().background_style(WHITE).border_style(BLACK).draw()?;
            root.present()?;
            Ok(())
        };
        plot().map_err(|e| MaskError::InvalidValue {
            field: "energy.svg".into(),
            value: String::new(),
            fix: format!("plotting failed: {e}"),
        })?;
    }
    write_atomic(path, |w| w.write_all(svg.as_bytes()))?;
    Ok(())
}

/// A coarse mask to cut from black paper: the plate divided into square cells of `cell_mm`, a cell
/// black when most of its holes are covered, written as SVG rectangles at true size (mm).
/// Returns the number of black cells.
pub fn write_cut_svg(path: &Path, holes: &HoleGrid, mask: &Mask, cfg: &PrintConfig) -> Result<usize> {
    cfg.validate()?;
    let cell = cfg.cut_cell_mm;
    let (pw, ph) = (2.0 * holes.half[0], 2.0 * holes.half[1]);
    let (nx, ny) = ((pw / cell).ceil() as usize, (ph / cell).ceil() as usize);
    let mut count = vec![(0u32, 0u32); nx * ny];
    for id in 0..holes.len() {
        let p = holes.position(id);
        let cx = (((p.x + holes.half[0]) / cell) as usize).min(nx - 1);
        let cy = (((holes.half[1] - p.y) / cell) as usize).min(ny - 1);
        let c = &mut count[cy * nx + cx];
        c.0 += u32::from(mask.covered(id));
        c.1 += 1;
    }
    let mut body = String::new();
    let mut black = 0;
    for cy in 0..ny {
        // Merge runs of black cells in a row into one rectangle.
        let mut cx = 0;
        while cx < nx {
            let is_black = |i: usize| {
                let (c, t) = count[cy * nx + i];
                t > 0 && 2 * c > t
            };
            if !is_black(cx) {
                cx += 1;
                continue;
            }
            let start = cx;
            while cx < nx && is_black(cx) {
                cx += 1;
                black += 1;
            }
            let x = start as f64 * cell;
            let w = ((cx as f64 * cell).min(pw) - x).max(0.0);
            let h = (((cy + 1) as f64 * cell).min(ph) - cy as f64 * cell).max(0.0);
            body.push_str(&format!(
                "<rect x=\"{x:.3}\" y=\"{:.3}\" width=\"{w:.3}\" height=\"{h:.3}\"/>\n",
                cy as f64 * cell
            ));
        }
    }
    let svg = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{pw}mm\" height=\"{ph}mm\" viewBox=\"0 0 {pw} {ph}\">\n\
         <title>shadowless cut-paper mask, {cell} mm cells: cut out the black areas from black paper</title>\n\
         <rect x=\"0\" y=\"0\" width=\"{pw}\" height=\"{ph}\" fill=\"none\" stroke=\"red\" stroke-width=\"0.3\"/>\n\
         <g fill=\"black\">\n{body}</g>\n</svg>\n"
    );
    write_atomic(path, |w| w.write_all(svg.as_bytes()))?;
    Ok(black)
}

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

/// Write the mask's output folder: `mask.json` (lambda, E, covered fraction, flux sums before
/// and after, the E(lambda) curve and `meta`, which the caller fills with the plate and rig
/// parameters), `rho.png`, `energy.svg`, `mask-600dpi.png`, `mask-print.pdf`, `mask-cut.svg`.
pub fn write_mask_dir(
    dir: &Path,
    holes: &HoleGrid,
    flux: &optics::HoleFlux,
    sol: &crate::MaskSolution,
    meta: serde_json::Value,
    cfg: &PrintConfig,
    title: &str,
) -> Result<MaskFiles> {
    cfg.validate()?;
    // Fail on an impossible sheet layout before anything is written.
    layout(holes, cfg)?;
    let lit: Vec<bool> = flux.stray.iter().zip(&flux.converging).map(|(s, c)| *s > 0.0 || *c > 0.0).collect();
    write_ratio_png(&dir.join("rho.png"), holes, &sol.ratio, &lit, 2.0)?;
    if !sol.curve.is_empty() {
        write_energy_svg(&dir.join("energy.svg"), &sol.curve, sol.lambda_star, &format!("E(lambda): {title}"))?;
    }
    let png = write_png(&dir.join("mask-600dpi.png"), holes, &sol.mask, cfg)?;
    let pdf = write_pdf(&dir.join("mask-print.pdf"), holes, &sol.mask, cfg, title)?;
    let cut_cells = write_cut_svg(&dir.join("mask-cut.svg"), holes, &sol.mask, cfg)?;
    let covered = sol.mask.count();
    let json = serde_json::json!({
        "lambda": sol.lambda,
        "lambda_star": sol.lambda_star,
        "energy": sol.energy,
        "energy_at_lambda_star": sol.curve.iter().find(|c| c.0 == sol.lambda_star).map(|c| c.1),
        "exact_optimum_energy": sol.exact_optimum_energy,
        "covered_fraction": sol.covered_fraction,
        "holes": holes.len(),
        "covered_holes": covered,
        "stray_sum_before": sol.stray_before,
        "stray_sum_after": sol.stray_after,
        "converging_sum_before": sol.converging_before,
        "converging_sum_after": sol.converging_after,
        "curve": sol.curve.iter().map(|(l, e)| [*l, *e]).collect::<Vec<_>>(),
        "print": {
            "dpi": cfg.dpi,
            "png": png,
            "pdf": pdf,
            "cut_cell_mm": cfg.cut_cell_mm,
            "cut_black_cells": cut_cells,
        },
        "meta": meta,
    });
    let text = serde_json::to_vec_pretty(&json).map_err(|e| MaskError::InvalidValue {
        field: "mask.json".into(),
        value: String::new(),
        fix: e.to_string(),
    })?;
    write_atomic(&dir.join("mask.json"), |w| w.write_all(&text))?;
    Ok(MaskFiles { png, pdf, cut_cells })
}
