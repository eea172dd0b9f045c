//! The mask against independent evidence: the analytic optimum of Eq. 6, brute-force fluxes,
//! symmetry, the paper's universal-mask experiment, and the print files parsed back.

#![allow(clippy::unwrap_used)]

use geometry::{Placement, Plate, targets};
use mask::files::{PrintConfig, Sheet, write_pdf, write_png};
use mask::{Mask, MaskError, Normalisation, energy_of, load_content_image, normalised_ratio, solve, solve_at};
use optics::{
    Content, FluxConfig, HoleFlux, LinearImage, PlateOptics, Scene, compute_fluxes, compute_fluxes_brute_force,
    element_radiance,
};

fn reduced() -> (Scene, FluxConfig) {
    let plate = Plate { size_mm: [120.0, 120.0], ..Plate::default() };
    let board = Placement::new(75.0, [45.0, 0.0, 0.0]).place(&targets::board(50.0, 50.0, 3.0)).unwrap();
    let config = FluxConfig { element_mm: 4.0, ..FluxConfig::default() };
    (Scene::new(plate, PlateOptics::paper(&plate), board, &config).unwrap(), config)
}

fn uniform_flux(scene: &Scene, config: &FluxConfig) -> HoleFlux {
    let l = element_radiance(scene.target(), scene.target_elements(), Content::Uniform(1.0));
    compute_fluxes(scene, &[l], config, &()).unwrap().remove(0)
}

#[test]
fn lambda_one_covers_nothing_and_the_search_finds_the_analytic_optimum() {
    let (scene, config) = reduced();
    let flux = uniform_flux(&scene, &config);
    let at_one = solve(&flux, Normalisation::Max, 0.01, Some(1.0)).unwrap();
    assert_eq!(at_one.mask.count(), 0);
    assert!((at_one.energy - 1.0).abs() < 1e-12);
    let sol = solve(&flux, Normalisation::Max, 0.01, None).unwrap();
    let search = &sol.search;
    assert_eq!(search.curve.len(), 101);
    assert!((search.curve[100].1 - 1.0).abs() < 1e-9, "E(1) = 1");
    let min = search.curve.iter().map(|c| c.1).fold(f64::INFINITY, f64::min);
    assert_eq!(sol.energy, min, "E(lambda*) is the curve's minimum");
    assert_eq!(sol.lambda, search.lambda_star, "no lambda asked for: the mask is thresholded at lambda*");
    assert_eq!(search.energy_at_lambda_star(), Some(sol.energy));
    // Eq. 6 is separable: the best of all masks covers exactly the holes with
    // Phi_s / Phi_c > sum Phi_s / sum Phi_c. No threshold can beat it; a fine grid comes close.
    let exact = search.exact_optimum_energy;
    assert!(exact <= sol.energy + 1e-12);
    assert!(sol.energy - exact < 0.01, "{} vs {exact}", sol.energy);
    // An independent count of E for the chosen mask.
    assert!((energy_of(&flux, &sol.mask) - sol.energy).abs() < 1e-9);
    assert!(sol.energy < 1.0 && sol.covered_fraction > 0.0);
    // The rank normalisation reaches the same optimum on its own grid, about as well.
    let rank = solve(&flux, Normalisation::Rank, 0.01, None).unwrap();
    assert!(rank.energy - exact < 0.01);
}

/// A lambda asked for sets the mask's threshold and leaves the search alone: `lambda` is the
/// threshold, `search.lambda_star` the grid's optimum, and thresholding the same ratio with
/// `solve_at` gives the same mask and figures.
#[test]
fn a_given_lambda_sets_the_threshold_not_the_search() {
    let (scene, config) = reduced();
    let flux = uniform_flux(&scene, &config);
    let best = solve(&flux, Normalisation::Max, 0.01, None).unwrap();
    let l = 0.5 * (best.lambda + 1.0);
    let at = solve(&flux, Normalisation::Max, 0.01, Some(l)).unwrap();
    assert_eq!(at.lambda, l);
    assert_eq!(at.search, best.search, "the search does not depend on the lambda asked for");
    assert_ne!(at.lambda, at.search.lambda_star);
    assert!(at.energy >= best.energy && at.mask.count() <= best.mask.count());
    let thr = solve_at(&flux, &at.ratio, l).unwrap();
    assert_eq!((thr.lambda, thr.energy, thr.covered_fraction), (at.lambda, at.energy, at.covered_fraction));
    assert_eq!(thr.mask, at.mask);
    assert_eq!((thr.stray_after, thr.converging_after), (at.stray_after, at.converging_after));
    assert_eq!(solve_at(&flux, &best.ratio, best.search.lambda_star).unwrap().mask, best.mask);
}

/// The accelerated evaluation (nodes every 4th hole, direction rasters, f32) against ray casting
/// at every sampled hole, on the paper's rig at the paper's resolution. The reference is too slow
/// for all 953,580 holes, so the plate is reduced to a sample of 3,000 holes spread over it: at
/// each, the mask bit (cover iff rho > lambda* max rho, with the fast solution's threshold) and
/// the sample's E must agree.
#[test]
fn accelerated_mask_agrees_with_brute_force() {
    let rig = rig::Rig::builtin("paper-plane").unwrap();
    let placed = rig.place().unwrap();
    let config = FluxConfig::default();
    let scene = Scene::new(rig.plate, PlateOptics::paper(&rig.plate), placed.target, &config).unwrap();
    let l = element_radiance(scene.target(), scene.target_elements(), Content::Uniform(1.0));
    let fast = compute_fluxes(&scene, std::slice::from_ref(&l), &config, &()).unwrap().remove(0);
    let sol = solve(&fast, Normalisation::Max, 0.01, None).unwrap();
    let max_rho = fast
        .stray
        .iter()
        .zip(&fast.converging)
        .filter(|(_, c)| **c > 0.0)
        .map(|(s, c)| *s as f64 / *c as f64)
        .fold(0.0, f64::max);
    let cut = sol.lambda * max_rho;
    let ids: Vec<usize> = (0..scene.holes().len()).step_by(scene.holes().len() / 3000).collect();
    let brute = compute_fluxes_brute_force(&scene, &[l], &ids).unwrap().remove(0);
    let bit = |s: f32, c: f32| s as f64 > cut * c as f64;
    let mut same = 0;
    let (mut e_fast, mut e_brute) = ([0.0; 4], [0.0; 4]);
    for (k, &id) in ids.iter().enumerate() {
        let (fs, fc) = (fast.stray[id], fast.converging[id]);
        let (bs, bc) = (brute.stray[k], brute.converging[k]);
        let (mf, mb) = (bit(fs, fc), bit(bs, bc));
        same += usize::from(mf == mb);
        // [open stray, all stray, covered converging, all converging]
        for (acc, s, c, m) in [(&mut e_fast, fs, fc, mf), (&mut e_brute, bs, bc, mb)] {
            if !m {
                acc[0] += s as f64;
            } else {
                acc[2] += c as f64;
            }
            acc[1] += s as f64;
            acc[3] += c as f64;
        }
    }
    let agree = same as f64 / ids.len() as f64;
    let e = |a: [f64; 4]| a[0] / a[1] + a[2] / a[3];
    println!(
        "fast vs brute force: same bit on {:.2} % of {} holes; sample E {:.4} vs {:.4}",
        100.0 * agree,
        ids.len(),
        e(e_fast),
        e(e_brute)
    );
    assert!(agree >= 0.995, "same mask bit on {:.2} % of {} holes", 100.0 * agree, ids.len());
    assert!((e(e_fast) / e(e_brute) - 1.0).abs() < 0.005, "E {} vs {}", e(e_fast), e(e_brute));
}

#[test]
fn a_mirror_symmetric_rig_gives_a_mirror_symmetric_ratio() {
    let (scene, config) = reduced();
    let sol = solve(&uniform_flux(&scene, &config), Normalisation::Max, 0.01, None).unwrap();
    let (mut diff, mut n) = (0.0, 0);
    for id in 0..scene.holes().len() {
        let p = scene.holes().position(id);
        let m = scene.holes().id_at(glam::DVec2::new(-p.x, p.y)).unwrap();
        diff += (sol.ratio[id] - sol.ratio[m]).abs() as f64;
        n += 1;
    }
    assert!(diff / (n as f64) < 0.005, "mean |rho(x) - rho(-x)| = {}", diff / n as f64);
}

#[test]
fn content_is_mapped_onto_the_target() {
    // An image black on its left half: the left half of the board (x < 0) sends nothing, so
    // the fluxes are those of the right half alone; the board is symmetric, so half the total.
    let (scene, config) = reduced();
    let img = LinearImage::new(2, 1, vec![0.0, 1.0]).unwrap();
    // Nearest sampling of the two pixels: build it 200 px wide so bilinear blur is negligible.
    let wide = LinearImage::new(200, 1, (0..200).map(|i| if i < 100 { 0.0 } else { 1.0 }).collect()).unwrap();
    let _ = img;
    let l = element_radiance(scene.target(), scene.target_elements(), Content::Image(&wide));
    let lit: f64 =
        scene.target_elements().iter().zip(&l).filter(|(e, _)| e.center.x < -1.0).map(|(_, v)| *v as f64).sum();
    assert_eq!(lit, 0.0, "the black half is black");
    let half = compute_fluxes(&scene, &[l], &config, &()).unwrap().remove(0);
    let full = uniform_flux(&scene, &config);
    let r = half.converging_sum() / full.converging_sum();
    assert!((r - 0.5).abs() < 0.02, "{r}");
}

/// The paper's Sec. 4.2.2 on the paper's own rig: the universal mask (uniform gray) against the
/// mask optimal for each of nine natural images, with the pixel values taken as radiance (the
/// paper's convention) and with sRGB-decoded linear radiance.
///
/// What the model says: for textures (brick, grass, gravel, chelsea) the universal mask is within
/// 0.1 % of the optimum; for images with large bright and dark regions (camera, coffee, rocket)
/// it is 2-8 % worse, beyond the 2 % (the paper, on nine DIV2K photos, found 0.8 % on
/// average). The bound asserted is the share of the optimal mask's improvement that the
/// universal mask keeps: at least 90 % for every image in both conventions.
#[test]
fn universal_mask_keeps_most_of_each_images_optimal_improvement() {
    let rig = rig::Rig::builtin("paper-plane").unwrap();
    let placed = rig.place().unwrap();
    // Coarser than the paper's 2 mm / every-4th-hole so the test suite stays quick; `cargo xtask
    // bench` runs the experiment at full resolution.
    let config = FluxConfig { element_mm: 4.0, node_stride: 8, ..FluxConfig::default() };
    let scene = Scene::new(rig.plate, PlateOptics::paper(&rig.plate), placed.target, &config).unwrap();
    let mut sets = vec![element_radiance(scene.target(), scene.target_elements(), Content::Uniform(0.5))];
    for encoding in [mask::Encoding::Display, mask::Encoding::Linear] {
        for name in fixtures::NATURAL_IMAGES {
            let img = mask::load_content_image_as(&fixtures::path(&format!("natural/{name}")), 256, encoding).unwrap();
            sets.push(element_radiance(scene.target(), scene.target_elements(), Content::Image(&img)));
        }
    }
    let fluxes = compute_fluxes(&scene, &sets, &config, &()).unwrap();
    let universal = solve(&fluxes[0], Normalisation::Max, 0.01, None).unwrap();
    let n = fixtures::NATURAL_IMAGES.len();
    for (e, encoding) in ["display", "linear"].iter().enumerate() {
        let (mut sum_u, mut sum_o) = (0.0, 0.0);
        let mut rows = Vec::new();
        for (name, flux) in fixtures::NATURAL_IMAGES.iter().zip(&fluxes[1 + e * n..1 + (e + 1) * n]) {
            let optimal = solve(flux, Normalisation::Max, 0.01, None).unwrap();
            let e_universal = energy_of(flux, &universal.mask);
            println!(
                "{encoding} {name}: universal {e_universal:.4}, optimal {:.4} (lambda* {:.2})",
                optimal.energy, optimal.search.lambda_star
            );
            rows.push((name, e_universal, optimal.energy));
            sum_u += e_universal;
            sum_o += optimal.energy;
        }
        println!(
            "{encoding}: universal mask mean E = {:.4}; optimal masks mean E = {:.4} (paper: 0.661 vs 0.656)",
            sum_u / n as f64,
            sum_o / n as f64
        );
        for (name, e_universal, e_optimal) in rows {
            assert!(e_optimal <= e_universal + 1e-9, "{name}: the optimum cannot be beaten");
            let kept = (1.0 - e_universal) / (1.0 - e_optimal);
            assert!(
                kept >= 0.9,
                "{encoding} {name}: universal E {e_universal:.4} vs optimal {e_optimal:.4} keeps {kept:.3}"
            );
        }
    }
}

fn small_mask() -> (optics::HoleGrid, Mask) {
    // A 100 mm plate with a deterministic pattern: holes covered in a disc and a stripe.
    let plate = Plate { size_mm: [100.0, 100.0], ..Plate::default() };
    let holes = optics::HoleGrid::new(&plate);
    let mut m = Mask::open(holes.len());
    for id in 0..holes.len() {
        let p = holes.position(id);
        m.set(id, p.length() < 30.0 || (p.y > 35.0 && p.y < 40.0));
    }
    (holes, m)
}

#[test]
fn png_is_one_bit_at_600_dpi_and_its_black_area_matches_the_covered_holes() {
    let dir = tempfile::tempdir().unwrap();
    let (holes, m) = small_mask();
    let path = dir.path().join("mask.png");
    let info = write_png(&path, &holes, &m, &PrintConfig::default()).unwrap();
    assert_eq!(info.width, (100.0f64 / 25.4 * 600.0).round() as usize);
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&path).unwrap()));
    let mut reader = dec.read_info().unwrap();
    let pinfo = reader.info().clone();
    assert_eq!(pinfo.bit_depth, png::BitDepth::One);
    assert_eq!(pinfo.color_type, png::ColorType::Indexed);
    let dims = pinfo.pixel_dims.unwrap();
    assert_eq!((dims.xppu, dims.yppu, dims.unit), (23622, 23622, png::Unit::Meter));
    assert_eq!(pinfo.trns.as_deref(), Some(&[255u8, 0][..]), "index 0 opaque black, index 1 transparent");
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let frame = reader.next_frame(&mut buf).unwrap();
    let mut black = 0u64;
    for row in 0..frame.height as usize {
        for col in 0..frame.width as usize {
            let byte = buf[row * frame.line_size + col / 8];
            black += u64::from(byte >> (7 - col % 8) & 1 == 0);
        }
    }
    assert_eq!(black, info.black_pixels);
    let px_area = (25.4f64 / 600.0).powi(2);
    let black_mm2 = black as f64 * px_area;
    let covered_mm2 = m.count() as f64 * holes.hole_area();
    assert!((black_mm2 / covered_mm2 - 1.0).abs() < 0.01, "{black_mm2} vs {covered_mm2}");
}

#[test]
fn the_full_plate_png_is_11528_pixels() {
    let dir = tempfile::tempdir().unwrap();
    let holes = optics::HoleGrid::new(&Plate::default());
    let m = Mask::open(holes.len());
    let info = write_png(&dir.path().join("m.png"), &holes, &m, &PrintConfig::default()).unwrap();
    assert_eq!((info.width, info.height, info.black_pixels), (11528, 11528, 0));
}

#[test]
fn pdf_prints_at_exactly_600_dpi_at_one_to_one() {
    let dir = tempfile::tempdir().unwrap();
    let holes = optics::HoleGrid::new(&Plate::default());
    let mut m = Mask::open(holes.len());
    for id in (0..holes.len()).step_by(3) {
        m.set(id, true);
    }
    for (sheet, (w, h)) in [(Sheet::A3, (297.0, 420.0)), (Sheet::A4, (210.0, 297.0))] {
        let path = dir.path().join(format!("{sheet:?}.pdf"));
        let cfg = PrintConfig { sheet, ..PrintConfig::default() };
        let info = write_pdf(&path, &holes, &m, &cfg, "test").unwrap();
        let doc = lopdf::Document::load(&path).unwrap();
        let pages = doc.get_pages();
        assert_eq!(pages.len(), info.sheets.len());
        assert!(pages.len() >= 4);
        // Viewer preference: no print scaling.
        let catalog = doc.catalog().unwrap();
        let prefs = catalog.get(b"ViewerPreferences").unwrap().as_dict().unwrap();
        assert_eq!(prefs.get(b"PrintScaling").unwrap().as_name().unwrap(), b"None");
        let mut covered_width_mm = 0.0;
        for (_, page_id) in pages {
            let page = doc.get_dictionary(page_id).unwrap();
            let mb: Vec<f32> =
                page.get(b"MediaBox").unwrap().as_array().unwrap().iter().map(|o| o.as_float().unwrap()).collect();
            let (pw, ph) = ((mb[2] - mb[0]) as f64 / 72.0 * 25.4, (mb[3] - mb[1]) as f64 / 72.0 * 25.4);
            let dims = [pw.min(ph), pw.max(ph)];
            assert!((dims[0] - w).abs() < 0.1 && (dims[1] - h).abs() < 0.1, "{dims:?}");
            // The image and the matrix that places it.
            let content = doc.get_and_decode_page_content(page_id).unwrap();
            let cm = content.operations.iter().find(|op| op.operator == "cm").unwrap();
            let a: Vec<f64> = cm.operands.iter().map(|o| o.as_float().unwrap() as f64).collect();
            let (_, xobjects) = doc.get_page_resources(page_id).unwrap();
            let _ = xobjects;
            let res = page.get(b"Resources").unwrap().as_dict().unwrap();
            let xo = res.get(b"XObject").unwrap().as_dict().unwrap();
            let img_ref = xo.get(b"Im1").unwrap().as_reference().unwrap();
            let img = doc.get_object(img_ref).unwrap().as_stream().unwrap();
            let width = img.dict.get(b"Width").unwrap().as_i64().unwrap() as f64;
            let height = img.dict.get(b"Height").unwrap().as_i64().unwrap() as f64;
            assert!(img.dict.get(b"ImageMask").unwrap().as_bool().unwrap());
            let dpi_x = width / (a[0] / 72.0);
            let dpi_y = height / (a[3] / 72.0);
            assert!((dpi_x - 600.0).abs() < 0.01 && (dpi_y - 600.0).abs() < 0.01, "{dpi_x} x {dpi_y} dpi");
            assert!(a[1] == 0.0 && a[2] == 0.0, "no rotation or skew");
            // On the sheet, inside the margins.
            let (x0, y0) = (a[4] / 72.0 * 25.4, a[5] / 72.0 * 25.4);
            assert!(
                x0 >= 9.9
                    && y0 >= 9.9
                    && x0 + width / 600.0 * 25.4 <= pw - 9.9
                    && y0 + height / 600.0 * 25.4 <= ph - 9.9
            );
            covered_width_mm += width / 600.0 * 25.4;
        }
        // The sheets' windows cover the plate with overlaps.
        let nx = info.grid.0 as f64;
        assert!(
            covered_width_mm / info.grid.1 as f64 >= 488.0
                && covered_width_mm / info.grid.1 as f64 <= 488.0 + nx * 10.0 + 1.0
        );
    }
}

#[test]
fn bad_values_are_errors_not_panics() {
    let (scene, config) = reduced();
    let flux = uniform_flux(&scene, &config);
    for bad in [-0.1, 1.5, f64::NAN] {
        let e = solve(&flux, Normalisation::Max, 0.01, Some(bad)).unwrap_err();
        assert!(matches!(e, MaskError::Lambda { value } if value.to_bits() == bad.to_bits()), "{e}");
        let ratio = normalised_ratio(&flux, Normalisation::Max);
        assert!(matches!(solve_at(&flux, &ratio, bad), Err(MaskError::Lambda { .. })));
    }
    let e = solve(&flux, Normalisation::Max, 0.05, None).unwrap_err();
    assert!(matches!(e, MaskError::Step { value } if value == 0.05), "{e}");
    let dark = HoleFlux { stray: vec![0.0; 10], converging: vec![0.0; 10] };
    let e = solve(&dark, Normalisation::Max, 0.01, None).unwrap_err();
    assert!(matches!(e, MaskError::NoLight { stray: 0.0, converging: 0.0 }), "{e}");
    let dir = tempfile::tempdir().unwrap();
    // Not an image: the decoder's error is kept as the source.
    let not_image = dir.path().join("x.png");
    std::fs::write(&not_image, b"not a png").unwrap();
    let e = load_content_image(&not_image, 256).unwrap_err();
    assert!(matches!(&e, MaskError::Image { path, .. } if *path == not_image), "{e}");
    assert!(e.to_string().contains("x.png"), "{e}");
    assert!(std::error::Error::source(&e).is_some_and(|s| s.is::<image::ImageError>()));
    // A small file of a huge image (8000 x 8000 gray, 64 megapixels): refused from its header,
    // with the limit named (it used to be decoded whole, then reduced).
    let huge = dir.path().join("huge.png");
    image::GrayImage::new(8000, 8000).save(&huge).unwrap();
    assert!(std::fs::metadata(&huge).unwrap().len() < 1 << 20);
    let e = load_content_image(&huge, 256).unwrap_err();
    assert!(matches!(&e, MaskError::ImageTooLarge { width: 8000, height: 8000, most_megapixels: 50, .. }), "{e}");
    assert!(e.to_string().contains("huge.png") && e.to_string().contains("scale it down"), "{e}");
    // A missing file: the io error inside the image error.
    let missing = dir.path().join("missing.jpg");
    let e = load_content_image(&missing, 256).unwrap_err();
    assert!(
        matches!(&e, MaskError::Image { path, source: image::ImageError::IoError(io) }
            if *path == missing && io.kind() == std::io::ErrorKind::NotFound),
        "{e}"
    );
    let (holes, m) = small_mask();
    let bad_cfg = PrintConfig { dpi: f64::NAN, ..PrintConfig::default() };
    let out = dir.path().join("never.png");
    let e = write_png(&out, &holes, &m, &bad_cfg).unwrap_err();
    assert!(matches!(&e, MaskError::InvalidValue { field, .. } if field == "print.dpi"), "{e}");
    assert!(!out.exists(), "no partial file");
    // A4 with 40 mm margins leaves less than four 40 mm overlaps either way round.
    let cramped = PrintConfig { sheet: Sheet::A4, margin_mm: 40.0, overlap_mm: 40.0, ..PrintConfig::default() };
    let e = write_pdf(&dir.path().join("never.pdf"), &holes, &m, &cramped, "t").unwrap_err();
    assert!(matches!(&e, MaskError::InvalidValue { field, .. } if field.starts_with("print.margin_mm")), "{e}");
    // A file that cannot be written (its folder would be a file): base's error, with io's inside.
    let e = write_png(&not_image.join("m.png"), &holes, &m, &PrintConfig::default()).unwrap_err();
    assert!(matches!(&e, MaskError::Write(base::BaseError::Io { .. })), "{e}");
}
