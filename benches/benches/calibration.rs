//! Calibration's hot paths on frames of the simulated rig: decoding a whole Gray code sequence
//! (44 frames of 1280 x 1024 for the 1366 x 768 projector, gray step 2) on one core and on all,
//! and one board pose end to end (decode, board corners, local homographies), from memory and
//! read from PNG files in the common capture layout (`shadowless calibrate procam`).

#![allow(clippy::unwrap_used)]

use calibration::{Board, GrayCode, PoseFrames, Thresholds};
use criterion::{Criterion, criterion_group, criterion_main};
use simrig::{IrCamera, ProcamSurface, ProcamView, Projector, ProjectorImage};

fn pose_frames() -> (GrayCode, Board, PoseFrames) {
    let rig = rig::Rig::builtin("paper-bunny").unwrap();
    let placed = rig.place().unwrap();
    let projector = Projector::for_proxy(&placed.proxy).unwrap();
    let cam = rig::default_camera(&placed.proxy).unwrap();
    let board = Board::default();
    let aim = placed.proxy.aabb().unwrap().center();
    let pose = simrig::board_poses(&cam, &projector.pinhole, &board, aim, 1, 3)[0];
    let mut view =
        ProcamView::new(&IrCamera::with_pinhole(cam), &projector, ProcamSurface::Board(&board, pose), 2, 0.02).unwrap();
    view.auto_expose(230.0);
    let gray = GrayCode::new(1366, 768, 2).unwrap();
    let frames = (0..gray.frame_count())
        .map(|k| {
            let values = gray.frame(k).iter().map(|&v| v as f32 / 255.0).collect();
            view.frame(&ProjectorImage { width: 1366, height: 768, values }, k as u64)
        })
        .collect();
    (gray, board, PoseFrames { name: "bench".into(), width: 1280, height: 1024, frames })
}

fn decode(c: &mut Criterion) {
    let (gray, board, pose) = pose_frames();
    let refs: Vec<&[u8]> = pose.frames.iter().map(|f| f.as_slice()).collect();
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    c.bench_function("calibration/decode_44x1280x1024_one_core", |b| {
        b.iter(|| one.install(|| gray.decode(&refs, 1280, 1024, Thresholds::default()).unwrap()))
    });
    c.bench_function("calibration/decode_44x1280x1024", |b| {
        b.iter(|| gray.decode(&refs, 1280, 1024, Thresholds::default()).unwrap())
    });
    let mut g = c.benchmark_group("calibration");
    g.sample_size(10);
    g.bench_function("pose_decode_corners_homographies", |b| {
        b.iter(|| calibration::process_pose(&pose, &board, &gray, Thresholds::default(), None).unwrap())
    });
    let dir = tempfile::tempdir().unwrap();
    let folder = dir.path().join("capture_0");
    for (k, f) in pose.frames.iter().enumerate() {
        base::png::write_gray8(&folder.join(format!("graycode_{k:02}.png")), 1280, 1024, f).unwrap();
    }
    g.bench_function("pose_from_disk", |b| {
        b.iter(|| {
            let folders = calibration::find_captures(dir.path()).unwrap();
            let frames = calibration::load_pose(&folders[0], &gray).unwrap();
            calibration::process_pose(&frames, &board, &gray, Thresholds::default(), None).unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, decode);
criterion_main!(benches);
