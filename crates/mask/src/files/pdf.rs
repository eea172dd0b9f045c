//! The tiled PDF (`mask-print.pdf`): the plate at exact scale on A3 or A4 sheets. Each sheet
//! holds a window of the global print raster as a 1-bit image mask (black where covered, nothing
//! where open), crop marks at the edges of its cell, registration crosses in the overlaps with
//! its neighbours, a label and a 100 mm ruler.
//!
//! [`write_pdf`] runs the steps in order: `layout` chooses the sheet's orientation and the grid
//! of sheets; per sheet, `Tile` says which part of the plate it prints, `write_image` writes
//! that window of the raster, `sheet_content` draws it with `crop_marks`,
//! `registration_crosses`, `label` and `ruler`, and `write_page` ties them together.

use std::ops::Range;
use std::path::Path;

use base::write_atomic;
use optics::HoleGrid;
use pdf_writer::{Buf, Content, Finish, Name, Pdf, Rect, Ref, Str};
use serde::Serialize;

use super::PrintConfig;
use super::raster::{Coverage, Raster};
use crate::{Mask, MaskError, Result};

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

/// PDF points per millimetre.
const MM: f64 = 72.0 / 25.4;
/// Room above the window for the label (mm).
const HEADER_MM: f64 = 9.0;
/// Room below the window for the ruler (mm).
const FOOTER_MM: f64 = 16.0;
/// The font's resource name on every page.
const FONT: Name<'static> = Name(b"F1");
/// The image's resource name on every page.
const IMAGE: Name<'static> = Name(b"Im1");
/// The document catalog.
const CATALOG: Ref = Ref::new(1);
/// The page tree.
const TREE: Ref = Ref::new(2);
/// The one font (Helvetica).
const FONT_REF: Ref = Ref::new(3);

/// The objects of one sheet: the `k`-th sheet (row by row) holds ids `4 + 3k` to `6 + 3k`.
#[derive(Debug, Clone, Copy)]
struct SheetRefs {
    page: Ref,
    content: Ref,
    image: Ref,
}

impl SheetRefs {
    fn of(k: usize) -> Self {
        let first = 4 + 3 * k as i32;
        Self { page: Ref::new(first), content: Ref::new(first + 1), image: Ref::new(first + 2) }
    }
}

/// How the plate is tiled.
#[derive(Debug, Clone, Copy)]
pub(super) struct Tiling {
    /// Sheet width and height (mm), as laid out (portrait or landscape).
    sheet_mm: (f64, f64),
    /// Sheets across and down.
    grid: (usize, usize),
    /// Width and height of the cell each sheet stands for (mm).
    cell_mm: (f64, f64),
}

/// Cells along one axis: the fewest `n` with `len / n (+ overlap if n > 1) <= avail`.
fn cells(len: f64, avail: f64, overlap: f64) -> Option<usize> {
    (1..=64).find(|&n| len / n as f64 + if n > 1 { overlap } else { 0.0 } <= avail)
}

/// The tiling with the fewest sheets (landscape first where both need as many), or
/// [`MaskError::InvalidValue`] when margins and overlaps leave no room on the sheet.
pub(super) fn layout(holes: &HoleGrid, cfg: &PrintConfig) -> Result<Tiling> {
    let (w, h) = cfg.sheet.size_mm();
    let plate = (2.0 * holes.half()[0], 2.0 * holes.half()[1]);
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
    let (sheet_mm, (nx, ny)) = best.ok_or_else(|| MaskError::InvalidValue {
        field: "print.margin_mm / print.overlap_mm".into(),
        value: format!("{} / {}", cfg.margin_mm, cfg.overlap_mm),
        fix: "leave room on the sheet for the mask: use smaller margins or overlaps".into(),
    })?;
    Ok(Tiling { sheet_mm, grid: (nx, ny), cell_mm: (plate.0 / nx as f64, plate.1 / ny as f64) })
}

/// The part of the plate one sheet prints.
#[derive(Debug, Clone)]
struct Tile {
    /// Row of the sheet grid, from the plate's `+y` edge.
    row: usize,
    /// Column of the sheet grid, from the plate's `-x` edge.
    col: usize,
    /// The cell to cut out (plate mm): x range.
    cut_x: (f64, f64),
    /// The cell to cut out: y range.
    cut_y: (f64, f64),
    /// The printed window: the cell plus half an overlap toward each neighbour (plate mm), x.
    win_x: (f64, f64),
    /// The printed window, y.
    win_y: (f64, f64),
    /// The window in whole pixels of the global raster: columns.
    cols: Range<usize>,
    /// The window's rows of the global raster.
    rows: Range<usize>,
}

impl Tile {
    /// The tile at `(row, col)` of `tiling`.
    fn new(holes: &HoleGrid, raster: &Raster, tiling: &Tiling, cfg: &PrintConfig, row: usize, col: usize) -> Self {
        let ((nx, ny), (cw, ch), px) = (tiling.grid, tiling.cell_mm, raster.px_mm);
        let cut_x = (-holes.half()[0] + col as f64 * cw, -holes.half()[0] + (col + 1) as f64 * cw);
        let cut_y = (holes.half()[1] - (row + 1) as f64 * ch, holes.half()[1] - row as f64 * ch);
        let ov = 0.5 * cfg.overlap_mm;
        let win_x = (cut_x.0 - if col > 0 { ov } else { 0.0 }, cut_x.1 + if col + 1 < nx { ov } else { 0.0 });
        let win_y = (cut_y.0 - if row + 1 < ny { ov } else { 0.0 }, cut_y.1 + if row > 0 { ov } else { 0.0 });
        let c0 = ((win_x.0 + holes.half()[0]) / px).floor().max(0.0) as usize;
        let c1 = (((win_x.1 + holes.half()[0]) / px).ceil() as usize).min(raster.width);
        let r0 = ((holes.half()[1] - win_y.1) / px).floor().max(0.0) as usize;
        let r1 = (((holes.half()[1] - win_y.0) / px).ceil() as usize).min(raster.height);
        Self { row, col, cut_x, cut_y, win_x, win_y, cols: c0..c1, rows: r0..r1 }
    }

    /// The sheet's name: row letter, column number (`B2`).
    fn name(&self) -> String {
        format!("{}{}", (b'A' + self.row as u8) as char, self.col + 1)
    }

    /// What [`write_pdf`] reports of it.
    fn info(&self) -> SheetInfo {
        SheetInfo {
            label: self.name(),
            columns: (self.cols.start, self.cols.end),
            rows: (self.rows.start, self.rows.end),
            cut_x_mm: self.cut_x,
            cut_y_mm: self.cut_y,
        }
    }
}

/// Where a tile lies on its sheet: the window's top-left pixel corner at `(left, top)` mm from
/// the sheet's bottom-left, at plate point `(x0, y0)`.
struct Frame {
    left: f64,
    top: f64,
    x0: f64,
    y0: f64,
}

impl Frame {
    fn new(holes: &HoleGrid, raster: &Raster, tile: &Tile, cfg: &PrintConfig, sheet_height: f64) -> Self {
        Self {
            left: cfg.margin_mm,
            top: sheet_height - cfg.margin_mm - HEADER_MM,
            x0: -holes.half()[0] + tile.cols.start as f64 * raster.px_mm,
            y0: holes.half()[1] - tile.rows.start as f64 * raster.px_mm,
        }
    }

    /// A plate point (mm) on the sheet (points from its bottom-left).
    fn to_sheet(&self, x: f64, y: f64) -> (f64, f64) {
        ((self.left + (x - self.x0)) * MM, (self.top - (self.y0 - y)) * MM)
    }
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
    let tiling = layout(holes, cfg)?;
    let (nx, ny) = tiling.grid;

    let mut pdf = Pdf::new();
    let mut cat = pdf.catalog(CATALOG);
    cat.pages(TREE);
    cat.viewer_preferences().pair(Name(b"PrintScaling"), Name(b"None"));
    cat.finish();
    pdf.type1_font(FONT_REF).base_font(Name(b"Helvetica"));

    let mut pages = Vec::new();
    let mut sheets = Vec::new();
    for row in 0..ny {
        for col in 0..nx {
            let refs = SheetRefs::of(pages.len());
            pages.push(refs.page);
            let tile = Tile::new(holes, &raster, &tiling, cfg, row, col);
            write_image(&mut pdf, refs.image, &raster, &cov, &tile);
            pdf.stream(refs.content, &sheet_content(holes, &raster, &tiling, &tile, cfg, title));
            write_page(&mut pdf, refs, tiling.sheet_mm);
            sheets.push(tile.info());
        }
    }
    pdf.pages(TREE).kids(pages.iter().copied()).count(pages.len() as i32);
    let bytes = pdf.finish();
    write_atomic(path, |w| w.write_all(&bytes))?;
    Ok(PdfInfo { sheet_mm: tiling.sheet_mm, grid: tiling.grid, sheets })
}

/// The tile's window of the raster as a 1-bit image mask, deflated: sample 0 paints (covered),
/// 1 leaves the sheet clear.
fn write_image(pdf: &mut Pdf, id: Ref, raster: &Raster, cov: &Coverage, tile: &Tile) {
    let (bits, _) = raster.pack(cov, tile.rows.clone(), tile.cols.clone(), true);
    let data = miniz_oxide::deflate::compress_to_vec_zlib(&bits, 6);
    drop(bits);
    let mut img = pdf.image_xobject(id, &data);
    img.filter(pdf_writer::Filter::FlateDecode);
    img.width(tile.cols.len() as i32);
    img.height(tile.rows.len() as i32);
    img.image_mask(true);
    img.bits_per_component(1);
    img.finish();
}

/// Everything drawn on one sheet, in this order: the image at exact scale, crop marks,
/// registration crosses, the label, the ruler.
fn sheet_content(
    holes: &HoleGrid,
    raster: &Raster,
    tiling: &Tiling,
    tile: &Tile,
    cfg: &PrintConfig,
    title: &str,
) -> Buf {
    let frame = Frame::new(holes, raster, tile, cfg, tiling.sheet_mm.1);
    let px = raster.px_mm;
    let (img_w, img_h) = (tile.cols.len() as f64 * px, tile.rows.len() as f64 * px);
    let mut c = Content::new();
    c.save_state();
    c.set_fill_gray(0.0);
    c.transform([
        (img_w * MM) as f32,
        0.0,
        0.0,
        (img_h * MM) as f32,
        (frame.left * MM) as f32,
        ((frame.top - img_h) * MM) as f32,
    ]);
    c.x_object(IMAGE);
    c.restore_state();

    c.set_stroke_gray(0.0);
    crop_marks(&mut c, tile, &frame);
    registration_crosses(&mut c, tile, tiling, cfg, &frame);
    label(&mut c, tile, tiling, cfg, title);
    ruler(&mut c, cfg);
    c.finish()
}

/// Crop marks: ticks outside the window, on the lines of the cell's edges.
fn crop_marks(c: &mut Content, tile: &Tile, frame: &Frame) {
    let tick = 6.0;
    c.set_line_width(0.3);
    for &x in &[tile.cut_x.0, tile.cut_x.1] {
        let (sx, _) = frame.to_sheet(x, 0.0);
        let (_, y_top) = frame.to_sheet(0.0, tile.win_y.1);
        let (_, y_bot) = frame.to_sheet(0.0, tile.win_y.0);
        c.move_to(sx as f32, (y_top + 1.5 * MM) as f32).line_to(sx as f32, (y_top + (1.5 + tick) * MM) as f32);
        c.move_to(sx as f32, (y_bot - 1.5 * MM) as f32).line_to(sx as f32, (y_bot - (1.5 + tick) * MM).max(0.0) as f32);
    }
    for &y in &[tile.cut_y.0, tile.cut_y.1] {
        let (_, sy) = frame.to_sheet(0.0, y);
        let (x_l, _) = frame.to_sheet(tile.win_x.0, 0.0);
        let (x_r, _) = frame.to_sheet(tile.win_x.1, 0.0);
        c.move_to((x_l - 1.5 * MM) as f32, sy as f32).line_to((x_l - (1.5 + tick) * MM).max(0.0) as f32, sy as f32);
        c.move_to((x_r + 1.5 * MM) as f32, sy as f32).line_to((x_r + (1.5 + tick) * MM) as f32, sy as f32);
    }
    c.stroke();
}

/// Registration crosses in the middle of each overlap strip, at a third and two thirds along
/// it: the neighbouring sheet prints them at the same plate points.
fn registration_crosses(c: &mut Content, tile: &Tile, tiling: &Tiling, cfg: &PrintConfig, frame: &Frame) {
    let ((nx, ny), (cw, ch)) = (tiling.grid, tiling.cell_mm);
    let (cut_x, cut_y) = (tile.cut_x, tile.cut_y);
    let thirds = [1.0 / 3.0, 2.0 / 3.0];
    let mut crosses = Vec::new();
    if tile.col + 1 < nx {
        crosses.extend(thirds.map(|f| (cut_x.1, cut_y.0 + f * ch)));
    }
    if tile.col > 0 {
        crosses.extend(thirds.map(|f| (cut_x.0, cut_y.0 + f * ch)));
    }
    if tile.row + 1 < ny {
        crosses.extend(thirds.map(|f| (cut_x.0 + f * cw, cut_y.0)));
    }
    if tile.row > 0 {
        crosses.extend(thirds.map(|f| (cut_x.0 + f * cw, cut_y.1)));
    }
    c.set_line_width(0.25);
    for (x, y) in crosses {
        let (sx, sy) = frame.to_sheet(x, y);
        let arm = 0.45 * cfg.overlap_mm * MM;
        c.move_to((sx - arm) as f32, sy as f32).line_to((sx + arm) as f32, sy as f32);
        c.move_to(sx as f32, (sy - arm) as f32).line_to(sx as f32, (sy + arm) as f32);
    }
    c.stroke();
}

/// The label in the header: the title, the sheet's name and place in the grid, its cell in plate
/// mm, and the reminder to print at 100 %.
fn label(c: &mut Content, tile: &Tile, tiling: &Tiling, cfg: &PrintConfig, title: &str) {
    let (nx, ny) = tiling.grid;
    let text = format!(
        "{title} - sheet {} (row {} of {ny}, column {} of {nx}) - cut x {:.1}..{:.1} mm, y {:.1}..{:.1} mm - print at 100 %, no scaling",
        tile.name(),
        tile.row + 1,
        tile.col + 1,
        tile.cut_x.0,
        tile.cut_x.1,
        tile.cut_y.0,
        tile.cut_y.1
    );
    c.begin_text();
    c.set_font(FONT, 8.0);
    c.next_line((cfg.margin_mm * MM) as f32, ((tiling.sheet_mm.1 - cfg.margin_mm - 5.0) * MM) as f32);
    c.show(Str(text.as_bytes()));
    c.end_text();
}

/// A 100 mm ruler in the footer, ticks every millimetre (longer every 5 and 10), to check that
/// the printer did not scale.
fn ruler(c: &mut Content, cfg: &PrintConfig) {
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
    c.set_font(FONT, 7.0);
    c.next_line((rx * MM) as f32, ((ry - 4.0) * MM) as f32);
    c.show(Str(b"0"));
    c.next_line((50.0 * MM) as f32 - 2.0, 0.0);
    c.show(Str(b"50"));
    c.next_line((50.0 * MM) as f32, 0.0);
    c.show(Str(b"100 mm: measure this ruler; if it is not 100 mm the printer scaled the sheet"));
    c.end_text();
}

/// The page object: the sheet's media box, its content and its resources (the image, the font).
fn write_page(pdf: &mut Pdf, refs: SheetRefs, (sw, sh): (f64, f64)) {
    let mut p = pdf.page(refs.page);
    p.media_box(Rect::new(0.0, 0.0, (sw * MM) as f32, (sh * MM) as f32));
    p.parent(TREE);
    p.contents(refs.content);
    let mut res = p.resources();
    res.x_objects().pair(IMAGE, refs.image);
    res.fonts().pair(FONT, FONT_REF);
    res.finish();
    p.finish();
}
