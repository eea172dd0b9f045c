//! The touch pipeline on a 720 x 540 IR frame of the simulated paper rig with three fingers
//! touching, on one core (OpenCV limited to one thread).

#![allow(clippy::unwrap_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use glam::DVec3;
use optics::{FluxConfig, GatherConfig, PlateOptics, Scene};
use simrig::{Hand, HandPose, IrRig, surface_under};
use touch::{Detector, DetectorConfig, Frame, Tracker, TrackerConfig};

fn frames() -> (usize, usize, Vec<u8>, Vec<u8>) {
    let rig = rig::Rig::builtin("paper-plane").unwrap();
    let placed = rig.place().unwrap();
    let flux = FluxConfig { element_mm: 8.0, ..FluxConfig::default() };
    let scene = Scene::new(rig.plate, PlateOptics::paper(&rig.plate), placed.target, &flux).unwrap();
    let mut ir = IrRig::new(&scene, GatherConfig { plate_samples: 12, ..Default::default() }).unwrap();
    let bg = ir.radiance(None, &()).unwrap();
    ir.auto_exposure(&bg, 200.0);
    let c = scene.target.aabb().unwrap().center();
    let touch: Vec<(DVec3, DVec3)> =
        [-22.0, 0.0, 22.0].iter().map(|dx| surface_under(&scene, c.x + dx, c.y).unwrap()).collect();
    let hand = Hand::with_fingers(&touch, -DVec3::Y, HandPose::Touching);
    let (frame, _) = ir.frame(Some(&hand), 3, &()).unwrap();
    (frame.width, frame.height, ir.expose(&bg, 1), frame.pixels)
}

fn pipeline(c: &mut Criterion) {
    touch::set_threads(1).unwrap();
    let (w, h, bg, frame) = frames();
    let mut det =
        Detector::new(DetectorConfig::default(), w, h, Some(Frame { width: w, height: h, pixels: &bg })).unwrap();
    let found = det.detect(Frame { width: w, height: h, pixels: &frame }, "bench").unwrap();
    let (_, _, rw, rh) = det.region();
    eprintln!("touch bench: {} blobs in the three-finger frame, region {rw} x {rh} px", found.len());
    let mut tracker = Tracker::new(TrackerConfig::default());
    let mut t = 0.0;
    c.bench_function("touch/frame_720x540_three_fingers_one_core", |b| {
        b.iter(|| {
            let blobs = det.detect(Frame { width: w, height: h, pixels: &frame }, "bench").unwrap();
            t += 1.0 / 525.0;
            let centroids: Vec<_> = blobs.iter().map(|b| b.centroid).collect();
            std::hint::black_box(tracker.update(t, &centroids));
        })
    });
}

criterion_group!(benches, pipeline);
criterion_main!(benches);
