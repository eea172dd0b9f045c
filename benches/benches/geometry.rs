//! Geometry hot paths: mirroring, checks and surface sampling of the bunny.

use criterion::{Criterion, criterion_group, criterion_main};
use geometry::{CheckConfig, Placement, Plate, check_placement, proxy_of, sample_surface, targets};

fn bench(c: &mut Criterion) {
    let bunny = targets::builtin("bunny").expect("built-in bunny");
    let target = Placement::new(300.0, [90.0, 0.0, 0.0]).place(&bunny).expect("placement");
    let proxy = proxy_of(&target);
    c.bench_function("geometry/bunny_proxy", |b| b.iter(|| proxy_of(std::hint::black_box(&target))));
    c.bench_function("geometry/bunny_sample_2mm", |b| b.iter(|| sample_surface(&target, 2.0).len()));
    let mut g = c.benchmark_group("geometry");
    g.sample_size(10);
    g.bench_function("bunny_placement_checks", |b| {
        b.iter(|| {
            check_placement(
                &target,
                &proxy,
                &Plate::default(),
                &Placement::new(300.0, [90.0, 0.0, 0.0]),
                &CheckConfig::default(),
            )
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
