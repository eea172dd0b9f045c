//! The OpenCV camera through the `Camera` trait, on real sources: a video that OpenCV's own
//! `VideoWriter` wrote, and a live GStreamer `videotestsrc` pipeline (when OpenCV has the
//! GStreamer backend; `cargo xtask ci` requires it with SHADOWLESS_REQUIRE_GST=1).

#![allow(clippy::unwrap_used)]

use devices::{DeviceError, open_camera};
use opencv::core::{CV_8UC3, Mat, Scalar, Size};
use opencv::prelude::*;
use opencv::videoio;
use rig::CameraBackend;

#[test]
fn a_video_written_by_opencv_comes_back_frame_by_frame_then_ends() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ramp.avi");
    let fourcc = videoio::VideoWriter::fourcc('M', 'J', 'P', 'G').unwrap();
    let mut w = videoio::VideoWriter::new(&path.to_string_lossy(), fourcc, 30.0, Size::new(160, 120), true).unwrap();
    assert!(w.is_opened().unwrap());
    let levels: Vec<f64> = (0..12).map(|k| 20.0 + 18.0 * k as f64).collect();
    for &v in &levels {
        let m = Mat::new_rows_cols_with_default(120, 160, CV_8UC3, Scalar::all(v)).unwrap();
        w.write(&m).unwrap();
    }
    w.release().unwrap();
    let mut cam = open_camera(&CameraBackend::File(path.clone()), true, None).unwrap();
    assert_eq!(cam.size(), (160, 120));
    for (k, &v) in levels.iter().enumerate() {
        let f = cam.grab().unwrap();
        assert_eq!(f.seq, k as u64);
        assert!((f.mean() - v).abs() < 3.0, "frame {k}: {} against {v} (MJPEG is lossy)", f.mean());
    }
    assert!(matches!(cam.grab(), Err(DeviceError::Gone { .. })), "the end of the file is the camera gone");
    assert_eq!(cam.dropped(), 0, "a file is read at the reader's pace");
}

#[test]
fn a_missing_video_is_an_open_error_naming_it() {
    let e = open_camera(&CameraBackend::File("/no/such/video.avi".into()), true, None).err().unwrap();
    assert!(matches!(e, DeviceError::Open { .. }) && e.to_string().contains("/no/such/video.avi"), "{e}");
}

#[test]
fn a_live_gstreamer_pipeline_streams_through_the_trait() {
    let has = videoio::has_backend(videoio::VideoCaptureAPIs::CAP_GSTREAMER).unwrap_or(false);
    if !has {
        assert!(std::env::var_os("SHADOWLESS_REQUIRE_GST").is_none(), "OpenCV has no GStreamer backend");
        eprintln!("skipped: OpenCV was built without GStreamer");
        return;
    }
    let pipe = "videotestsrc num-buffers=40 pattern=white is-live=true ! video/x-raw,width=320,height=240,framerate=60/1 ! videoconvert ! appsink";
    let mut cam = match open_camera(&CameraBackend::Gst(pipe.into()), true, None) {
        Ok(c) => c,
        Err(e) => {
            assert!(std::env::var_os("SHADOWLESS_REQUIRE_GST").is_none(), "{e}");
            eprintln!("skipped: {e} (install gstreamer1.0-plugins-base)");
            return;
        }
    };
    assert_eq!(cam.size(), (320, 240));
    let mut last = None;
    let mut got = 0;
    while let Ok(f) = cam.grab() {
        assert!(f.mean() > 250.0, "videotestsrc pattern=white");
        if let Some(l) = last {
            assert!(f.seq > l, "sequence numbers increase");
        }
        last = Some(f.seq);
        got += 1;
    }
    assert!(got >= 10, "{got} frames");
    assert_eq!(got as u64 + cam.dropped(), 40, "every frame delivered or counted as dropped");
}
