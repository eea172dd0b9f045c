//! Compensation's per-frame solve on the built-in `paper-plane` rig with the default 1366 x 768
//! projector through all holes: one warm-started frame (sampling the content, the FISTA
//! iterations on the cell grid, the full-resolution image), the interactive loop's frame (a
//! rendered projector image solved per colour channel, or once by its luminance, as light or
//! as the app's 8-bit values), and `A x`
//! and `A^T r` alone. The
//! transport is built once with `FluxConfig::preview` (its size and kernels do not depend on
//! the flux settings; its build time is reported by `shadowless compensate`).

#![allow(clippy::unwrap_used)]

use compensation::{Compensator, Scratch, SolverConfig, Transport, TransportConfig};
use criterion::{Criterion, criterion_group, criterion_main};
use optics::{FluxConfig, LinearImage, PlateOptics, Scene};
use render::{Lookup, ProjectorModel, Throughput};

fn bench(c: &mut Criterion) {
    let rig = rig::Rig::builtin("paper-plane").unwrap();
    let placed = rig.place().unwrap();
    let flux = FluxConfig::preview();
    let scene = Scene::new(rig.plate, PlateOptics::paper(&rig.plate), placed.target.clone(), &flux).unwrap();
    let throughput = Throughput::compute(&scene, &flux, None).unwrap();
    let model = ProjectorModel::for_proxy(&placed.proxy).unwrap();
    let lookup = Lookup::build(&model, &placed, &rig.plate, None, Some(&throughput)).unwrap();
    let t = std::time::Instant::now();
    let transport = Transport::build(&lookup, &scene, &flux, None, 0.002, &TransportConfig::default()).unwrap();
    let (cw, ch) = transport.cells();
    eprintln!(
        "compensation/paper-plane: {cw} x {ch} cells, {} lit, kernels up to {} cells, built in {:.1} s",
        transport.lit_cells(),
        transport.max_radius(),
        t.elapsed().as_secs_f64()
    );
    let img = image::open(fixtures::path("natural/astronaut.png")).unwrap().to_luma8();
    let content = LinearImage::new(
        img.width() as usize,
        img.height() as usize,
        img.as_raw().iter().map(|v| render::srgb_to_linear(*v) as f32).collect(),
    )
    .unwrap();
    let mut g = c.benchmark_group("compensation");
    for iterations in [4usize, 12] {
        let mut comp = Compensator::new(&transport, SolverConfig { iterations, ..SolverConfig::default() }).unwrap();
        comp.frame(&content).unwrap();
        g.bench_function(format!("frame/{iterations}-iterations"), |b| b.iter(|| comp.frame(&content).unwrap()));
    }
    // The interactive loop's frame (`shadowless-interactive --compensate`): a rendered
    // projector image, as light, solved once per colour channel at its default 2 iterations.
    let mut comp = Compensator::new(&transport, SolverConfig { iterations: 2, ..SolverConfig::default() }).unwrap();
    let rendered = comp.photometric_image(&content).unwrap().light;
    let mut channels = [comp.clone(), comp.clone(), comp];
    g.bench_function("frame_light/3-channels-2-iterations", |b| {
        b.iter(|| {
            for c in &mut channels {
                c.frame_light(&rendered).unwrap();
            }
        })
    });
    // The same frame in colour, solved once by its luminance (the app's default).
    let rgb: Vec<f32> = rendered.iter().flat_map(|l| [*l, *l * 0.9, *l * 0.8]).collect();
    let mut out = Vec::new();
    let mut lum = channels[0].clone();
    g.bench_function("frame_rgb_by_luminance/2-iterations", |b| {
        b.iter(|| lum.frame_rgb_by_luminance(&rgb, &mut out).unwrap())
    });
    // The same frame as the app hands it over: 8-bit values, converted at the lit pixels only
    // (gamma 2.2 over the default black level; light to value through a table of 2^16 steps,
    // as the app's).
    let black = transport.black();
    let light_of: [f32; 256] = std::array::from_fn(|v| black + (1.0 - black) * (v as f32 / 255.0).powf(2.2));
    let steps = 1usize << 16;
    let inverse: Vec<u8> =
        (0..=steps).map(|k| ((k as f32 / steps as f32).powf(1.0 / 2.2) * 255.0 + 0.5) as u8).collect();
    let k = steps as f32 / (1.0 - black);
    let value_of = |l: f32| inverse[((((l - black) * k).max(0.0) + 0.5) as usize).min(steps)];
    let rgb8: Vec<u8> = rgb.iter().map(|l| value_of(*l)).collect();
    let mut out8 = Vec::new();
    g.bench_function("frame_rgb8_by_luminance/2-iterations", |b| {
        b.iter(|| lum.frame_rgb8_by_luminance(&rgb8, &light_of, value_of, &mut out8).unwrap())
    });
    let n = cw * ch;
    let x = vec![0.5f32; n];
    let mut y = vec![0f32; n];
    let mut s = Scratch::default();
    g.bench_function("apply", |b| b.iter(|| transport.apply(&x, &mut y, &mut s)));
    g.bench_function("adjoint", |b| b.iter(|| transport.adjoint(&x, &mut y, &mut s)));
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench
}
criterion_main!(benches);
