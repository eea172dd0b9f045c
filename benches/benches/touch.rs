//! The touch pipeline on a 720 x 540 IR frame of the simulated paper rig with three fingers
//! touching, on one core (OpenCV limited to one thread).

#![allow(clippy::unwrap_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use touch::{Detector, DetectorConfig, Frame, Tracker, TrackerConfig};

fn pipeline(c: &mut Criterion) {
    touch::set_threads(1).unwrap();
    let shadowless_benches::ThreeFingers { width: w, height: h, background: bg, frame, .. } =
        shadowless_benches::three_fingers();
    let mut det =
        Detector::new(DetectorConfig::default(), w, h, Some(Frame { width: w, height: h, pixels: &bg })).unwrap();
    let found = det.detect(Frame { width: w, height: h, pixels: &frame }, "bench").unwrap();
    let touch::Region { width: rw, height: rh, .. } = det.region();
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
