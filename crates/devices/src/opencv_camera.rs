//! Cameras through OpenCV's `VideoCapture`: a device by index or path (`opencv:0`,
//! `opencv:/dev/video2`), a video file (`file:PATH`) or a GStreamer pipeline ending in
//! `appsink` (`gst:PIPELINE`, where OpenCV was built with GStreamer, as Debian's is).
//!
//! A worker thread reads frames as the source delivers them. From a live source (device,
//! pipeline) it keeps only the newest two, counting the ones it had to drop, so a slow reader
//! never blocks the camera and always gets a recent frame; from a video file it waits for the
//! reader, dropping none. [`Camera::grab`] waits at most [`CameraSettings::timeout`]. Colour
//! frames are converted to gray (Rec. 601 weights, OpenCV's); 16-bit frames keep their samples
//! in [`GrayFrame::pixels16`].

use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, TrySendError, sync_channel};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use opencv::core::{CV_8U, CV_16U, Mat};
use opencv::prelude::*;
use opencv::{imgproc, videoio};
use rig::CameraBackend;

use crate::{Camera, CameraSettings, DeviceError, GrayFrame, Result};

enum Msg {
    Frame(GrayFrame),
    End(String),
}

/// A camera read through OpenCV.
pub struct OpenCvCamera {
    device: String,
    size: (usize, usize),
    frames: Receiver<Msg>,
    capture: Arc<Mutex<videoio::VideoCapture>>,
    settings: CameraSettings,
    dropped: Arc<Mutex<u64>>,
    stop: Arc<std::sync::atomic::AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
    ended: Option<String>,
}

fn cv(device: &str, what: &str) -> impl Fn(opencv::Error) -> DeviceError {
    let (device, what) = (device.to_owned(), what.to_owned());
    move |e| DeviceError::Protocol { device: device.clone(), reason: format!("{what}: {e}") }
}

/// A frame as gray, with its 16-bit samples where it has them.
fn to_gray(m: &Mat, seq: u64, device: &str) -> Result<GrayFrame> {
    let err = cv(device, "converting a frame");
    let mut gray = Mat::default();
    if m.channels() == 1 {
        gray = m.clone();
    } else {
        imgproc::cvt_color_def(m, &mut gray, imgproc::COLOR_BGR2GRAY).map_err(&err)?;
    }
    let (w, h) = (gray.cols() as usize, gray.rows() as usize);
    let (pixels, pixels16) = if gray.depth() == CV_16U {
        let wide: Vec<u16> = gray.data_typed::<u16>().map_err(&err)?.to_vec();
        let mut eight = Mat::default();
        gray.convert_to(&mut eight, CV_8U, 1.0 / 256.0, 0.0).map_err(&err)?;
        (eight.data_bytes().map_err(&err)?.to_vec(), Some(wide))
    } else {
        let mut eight = Mat::default();
        gray.convert_to(&mut eight, CV_8U, 1.0, 0.0).map_err(&err)?;
        let bytes = if eight.is_continuous() {
            eight.data_bytes().map_err(&err)?.to_vec()
        } else {
            eight.clone().data_bytes().map_err(&err)?.to_vec()
        };
        (bytes, None)
    };
    Ok(GrayFrame { seq, timestamp: Instant::now(), width: w, height: h, pixels, pixels16 })
}

impl OpenCvCamera {
    /// Open `backend` (not `sim`; a folder under `file:` is the replay camera's).
    pub fn open(backend: &CameraBackend) -> Result<OpenCvCamera> {
        let (device, capture, live) = match backend {
            CameraBackend::OpenCvIndex(i) => {
                (format!("opencv:{i}"), videoio::VideoCapture::new(*i as i32, videoio::CAP_ANY), true)
            }
            CameraBackend::OpenCvPath(p) => (
                format!("opencv:{}", p.display()),
                videoio::VideoCapture::from_file(&p.to_string_lossy(), videoio::CAP_V4L2),
                true,
            ),
            CameraBackend::File(p) => (
                format!("file:{}", p.display()),
                videoio::VideoCapture::from_file(&p.to_string_lossy(), videoio::CAP_ANY),
                false,
            ),
            CameraBackend::Gst(pipe) => {
                (format!("gst:{pipe}"), videoio::VideoCapture::from_file(pipe, videoio::CAP_GSTREAMER), true)
            }
            CameraBackend::Sim => {
                return Err(DeviceError::Open {
                    device: "sim".into(),
                    reason: "the simulated camera is not an OpenCV device".into(),
                    fix: "open it with devices::open_camera".into(),
                });
            }
        };
        let fix = match backend {
            CameraBackend::File(_) => "give a video file OpenCV can read (or a folder of PNG frames)",
            CameraBackend::Gst(_) => {
                "check the pipeline with gst-launch-1.0 and end it in appsink; OpenCV must be built with GStreamer"
            }
            _ => "check that the camera is plugged in and free (`shadowless devices` lists the cameras found)",
        };
        let open_err = |reason: String| DeviceError::Open { device: device.clone(), reason, fix: fix.into() };
        let mut capture = capture.map_err(|e| open_err(e.to_string()))?;
        if !capture.is_opened().map_err(|e| open_err(e.to_string()))? {
            return Err(open_err("OpenCV cannot open it".into()));
        }
        // The first frame fixes the size.
        let mut first = Mat::default();
        let ok = capture.read(&mut first).map_err(|e| open_err(e.to_string()))?;
        if !ok || first.empty() {
            return Err(open_err("it opened but delivered no frame".into()));
        }
        let first = to_gray(&first, 0, &device)?;
        let size = (first.width, first.height);
        let capture = Arc::new(Mutex::new(capture));
        let (tx, rx) = sync_channel::<Msg>(2);
        let dropped = Arc::new(Mutex::new(0u64));
        let stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
        let thread = {
            let (capture, dropped, stop, device) = (capture.clone(), dropped.clone(), stop.clone(), device.clone());
            std::thread::Builder::new()
                .name(format!("{device} reader"))
                .spawn(move || reader(capture, first, tx, live, dropped, stop, device))
                .map_err(|e| open_err(e.to_string()))?
        };
        Ok(OpenCvCamera {
            device,
            size,
            frames: rx,
            capture,
            settings: CameraSettings::default(),
            dropped,
            stop,
            thread: Some(thread),
            ended: None,
        })
    }
}

/// The reader thread: frames into `tx` until the source ends or `stop`.
fn reader(
    capture: Arc<Mutex<videoio::VideoCapture>>,
    first: GrayFrame,
    tx: SyncSender<Msg>,
    live: bool,
    dropped: Arc<Mutex<u64>>,
    stop: Arc<std::sync::atomic::AtomicBool>,
    device: String,
) {
    use std::sync::atomic::Ordering;
    let mut pending = Some(first);
    let mut seq = 1u64;
    while !stop.load(Ordering::Relaxed) {
        let frame = match pending.take() {
            Some(f) => f,
            None => {
                let mut m = Mat::default();
                let read = capture
                    .lock()
                    .map_err(|_| "poisoned".to_string())
                    .and_then(|mut c| c.read(&mut m).map_err(|e| e.to_string()));
                match read {
                    Ok(true) if !m.empty() => {}
                    Ok(_) => {
                        let _ = tx.send(Msg::End(format!("the source ended after {seq} frames")));
                        return;
                    }
                    Err(e) => {
                        let _ = tx.send(Msg::End(e));
                        return;
                    }
                }
                match to_gray(&m, seq, &device) {
                    Ok(f) => {
                        seq += 1;
                        f
                    }
                    Err(e) => {
                        let _ = tx.send(Msg::End(e.to_string()));
                        return;
                    }
                }
            }
        };
        if live {
            // Never block the camera: a full queue loses this frame, counted.
            match tx.try_send(Msg::Frame(frame)) {
                Ok(()) => {}
                Err(TrySendError::Full(_)) => *dropped.lock().unwrap_or_else(|e| e.into_inner()) += 1,
                Err(TrySendError::Disconnected(_)) => return,
            }
        } else if tx.send(Msg::Frame(frame)).is_err() {
            return;
        }
    }
}

impl Camera for OpenCvCamera {
    fn describe(&self) -> String {
        let backend = self.capture.lock().ok().and_then(|c| c.get_backend_name().ok()).unwrap_or_default();
        format!("{} (OpenCV {backend}, {} x {})", self.device, self.size.0, self.size.1)
    }

    fn size(&self) -> (usize, usize) {
        self.size
    }

    fn configure(&mut self, s: &CameraSettings) -> Result<CameraSettings> {
        let mut c = self.capture.lock().map_err(|_| DeviceError::Gone {
            device: self.device.clone(),
            reason: "its reader thread failed".into(),
            fix: "reopen the camera".into(),
        })?;
        let err = cv(&self.device, "setting a property");
        // OpenCV: exposure in the driver's units (V4L2: 100 us steps), gain in its units too.
        let mut apply = |prop: i32, v: Option<f64>| -> Result<Option<f64>> {
            let Some(v) = v else { return Ok(c.get(prop).ok().filter(|x| *x != 0.0)) };
            if !v.is_finite() {
                return Err(DeviceError::InvalidValue {
                    device: self.device.clone(),
                    field: "camera setting".into(),
                    value: v.to_string(),
                    fix: "a finite value".into(),
                });
            }
            let taken = c.set(prop, v).map_err(&err)?;
            Ok(taken.then(|| c.get(prop).unwrap_or(v)))
        };
        let exposure_us = apply(videoio::CAP_PROP_EXPOSURE, s.exposure_us.map(|us| us / 100.0))?.map(|v| v * 100.0);
        let gain_db = apply(videoio::CAP_PROP_GAIN, s.gain_db)?;
        let fps = apply(videoio::CAP_PROP_FPS, s.fps)?;
        self.settings = CameraSettings { exposure_us, gain_db, fps, timeout: s.timeout };
        Ok(self.settings)
    }

    fn grab(&mut self) -> Result<GrayFrame> {
        if let Some(reason) = &self.ended {
            return Err(DeviceError::Gone {
                device: self.device.clone(),
                reason: reason.clone(),
                fix: "reopen it".into(),
            });
        }
        match self.frames.recv_timeout(self.settings.timeout) {
            Ok(Msg::Frame(f)) => Ok(f),
            Ok(Msg::End(reason)) => {
                self.ended = Some(reason.clone());
                Err(DeviceError::Gone {
                    device: self.device.clone(),
                    reason,
                    fix: "reopen it, or check the cable".into(),
                })
            }
            Err(RecvTimeoutError::Timeout) => Err(DeviceError::Timeout {
                device: self.device.clone(),
                action: "waiting for a frame".into(),
                waited_ms: self.settings.timeout.as_millis() as u64,
                fix: "check the trigger and the frame rate, or raise the timeout".into(),
            }),
            Err(RecvTimeoutError::Disconnected) => Err(DeviceError::Gone {
                device: self.device.clone(),
                reason: "its reader thread stopped".into(),
                fix: "reopen it".into(),
            }),
        }
    }

    fn dropped(&self) -> u64 {
        *self.dropped.lock().unwrap_or_else(|e| e.into_inner())
    }
}

impl Drop for OpenCvCamera {
    fn drop(&mut self) {
        self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
        // Unblock a reader waiting on a full queue (video files), then join it.
        while self.frames.try_recv().is_ok() {}
        if let Some(t) = self.thread.take() {
            while !t.is_finished() {
                while self.frames.try_recv().is_ok() {}
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
            let _ = t.join();
        }
    }
}

/// The video devices this machine has (`/dev/video*`), for `shadowless devices`.
pub fn list_cameras() -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir("/dev")
        .map(|d| {
            d.filter_map(|e| e.ok())
                .map(|e| e.path().display().to_string())
                .filter(|p| p.starts_with("/dev/video"))
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}
