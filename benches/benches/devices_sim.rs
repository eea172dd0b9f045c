//! The simulated IR camera twin at preview quality: a 720 x 540 frame of the paper's plane
//! rendered anew (the LED levels change every frame, so nothing is reused), and one re-exposed
//! from the last render (the scene unchanged: noise only).

#![allow(clippy::unwrap_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use devices::{Camera, IrLeds};

fn ir_twin(c: &mut Criterion) {
    let rig = rig::Rig::builtin("paper-plane").unwrap();
    let world = devices::sim::World::new(&rig, devices::sim::SimConfig::default()).unwrap();
    let mut leds = world.leds();
    let mut cam = world.ir_camera().unwrap();
    assert_eq!(cam.size(), (720, 540));
    let mut g = c.benchmark_group("devices");
    g.sample_size(10);
    let mut level = 255u8;
    g.bench_function("sim_ir_camera_720x540_preview_render", |b| {
        b.iter(|| {
            level = if level == 255 { 254 } else { 255 };
            leds.all(level).unwrap();
            std::hint::black_box(cam.grab().unwrap());
        })
    });
    g.bench_function("sim_ir_camera_720x540_reexposed", |b| b.iter(|| std::hint::black_box(cam.grab().unwrap())));
    g.finish();
}

criterion_group!(benches, ir_twin);
criterion_main!(benches);
