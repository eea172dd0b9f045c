//! The SVGs: the cut-paper mask at true size (`mask-cut.svg`), `E(lambda)` with `lambda*`
//! marked (`energy.svg`, the paper's Fig. 8) and a grouped bar chart (the paper's Fig. 9).

use std::path::Path;

use base::write_atomic;
use optics::HoleGrid;

use super::PrintConfig;
use crate::{Mask, MaskError, Result};

/// A coarse mask to cut from black paper: the plate divided into square cells of `cell_mm`, a cell
/// black when most of its holes are covered, written as SVG rectangles at true size (mm).
/// Returns the number of black cells.
pub fn write_cut_svg(path: &Path, holes: &HoleGrid, mask: &Mask, cfg: &PrintConfig) -> Result<usize> {
    cfg.validate()?;
    let cell = cfg.cut_cell_mm;
    let (pw, ph) = (2.0 * holes.half()[0], 2.0 * holes.half()[1]);
    let (nx, ny) = ((pw / cell).ceil() as usize, (ph / cell).ceil() as usize);
    let mut count = vec![(0u32, 0u32); nx * ny];
    for id in 0..holes.len() {
        let p = holes.position(id);
        let cx = (((p.x + holes.half()[0]) / cell) as usize).min(nx - 1);
        let cy = (((holes.half()[1] - p.y) / cell) as usize).min(ny - 1);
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

/// `E(lambda)` as an SVG line plot with `lambda*` marked (the paper's Fig. 8).
pub fn write_energy_svg(path: &Path, curve: &[(f64, f64)], lambda_star: f64, title: &str) -> Result<()> {
    use plotters::prelude::*;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (720, 480)).into_drawing_area();
        let e_max = curve.iter().map(|c| c.1).fold(0.0, f64::max).max(1.0) * 1.05;
        let e_min = curve.iter().map(|c| c.1).fold(f64::INFINITY, f64::min).min(e_max);
        let e_star = curve.iter().find(|c| c.0 == lambda_star).map(|c| c.1).unwrap_or(e_min);
        let plot = || -> std::result::Result<(), DrawingAreaErrorKind<std::io::Error>> {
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
        plot().map_err(|source| MaskError::Plot { path: path.to_owned(), source })?;
    }
    write_atomic(path, |w| w.write_all(svg.as_bytes()))?;
    Ok(())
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
        let plot = || -> std::result::Result<(), DrawingAreaErrorKind<std::io::Error>> {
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
        plot().map_err(|source| MaskError::Plot { path: path.to_owned(), source })?;
    }
    write_atomic(path, |w| w.write_all(svg.as_bytes()))?;
    Ok(())
}
