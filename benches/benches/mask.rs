//! Optics and mask hot paths: the flux at the paper's resolution on a reduced node grid, the
//! lambda search over all holes, and writing the 600 dpi print files.

use criterion::{Criterion, criterion_group, criterion_main};
use geometry::Plate;
use mask::files::{PrintConfig, write_pdf, write_png};
use optics::{Content, FluxConfig, PlateOptics, Scene, compute_fluxes, element_radiance};

fn bench(c: &mut Criterion) {
    let rig = rig::Rig::builtin("paper-plane").expect("built-in rig");
    let placed = rig.place().expect("placement");
    // The paper's elements (2 mm), exact every 16th hole: a sixteenth of the full run's nodes.
    let config = FluxConfig { node_stride: 16, ..FluxConfig::default() };
    let scene = Scene::new(rig.plate, PlateOptics::paper(&rig.plate), placed.target, &config).expect("scene");
    let l = element_radiance(scene.target(), scene.target_elements(), Content::Uniform(0.5));
    let mut g = c.benchmark_group("optics");
    g.sample_size(10);
    g.bench_function("paper_plane_flux_stride16", |b| {
        b.iter(|| compute_fluxes(&scene, std::slice::from_ref(&l), &config, &()).expect("flux"))
    });
    g.finish();

    let flux = compute_fluxes(&scene, std::slice::from_ref(&l), &config, &()).expect("flux").remove(0);
    let mut g = c.benchmark_group("mask");
    g.sample_size(10);
    g.bench_function("lambda_search_953k_holes", |b| {
        b.iter(|| mask::solve(&flux, mask::Normalisation::Max, 0.01, None).expect("solve"))
    });
    let sol = mask::solve(&flux, mask::Normalisation::Max, 0.01, None).expect("solve");
    let dir = tempfile::tempdir().expect("tempdir");
    let holes = optics::HoleGrid::new(&Plate::default());
    g.bench_function("png_600dpi_488mm", |b| {
        b.iter(|| write_png(&dir.path().join("m.png"), &holes, &sol.mask, &PrintConfig::default()).expect("png"))
    });
    g.bench_function("pdf_a3_600dpi_488mm", |b| {
        b.iter(|| {
            write_pdf(&dir.path().join("m.pdf"), &holes, &sol.mask, &PrintConfig::default(), "bench").expect("pdf")
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
