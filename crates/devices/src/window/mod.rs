//! The projector as a borderless fullscreen window on one monitor of an X11 display.
//!
//! What: [`WindowProjector::open`] connects to the X server named by `DISPLAY`, finds the
//! monitors through RandR ([`list_monitors`]), and covers monitor `monitor` with a borderless
//! window (`_NET_WM_STATE_FULLSCREEN`, no decorations, no cursor, `_NET_WM_BYPASS_COMPOSITOR`)
//! placed at the monitor's position and size. [`Projector::show`] converts the RGB frame to the
//! server's 32-bit pixels in bands of 64 rows, the window thread sends each band as a core
//! `PutImage` request while the next is converted (this pipelining makes a 1366 x 768 `show`
//! faster under Xvfb than one whole-frame `PutImage`), then waits for a round trip, so the time
//! it returns is after the X server has the whole frame in the window. (MIT-SHM would save the
//! copy through the socket, but mapping shared memory needs unsafe code.)
//!
//! Why X11 through [`x11rb`] and not winit + softbuffer: winit 0.30 allows one event loop per
//! process, ever (a second `EventLoop::build`, even after the first was dropped or failed, is
//! `EventLoopError::RecreationAttempt`), so a projector could not be opened twice in one process
//! (calibration then the live loop, a failed open then a retry, [`list_monitors`] then open).
//! x11rb is pure Rust (no unsafe in our code), its connections are ordinary values that any
//! thread may own, and one connection is one window.
//!
//! Threading: the connection lives on a dedicated thread ("shadowless-window") that owns the
//! window, redraws it on `Expose`, and notices when it is closed; [`WindowProjector`] talks to it
//! through channels and waits for each answer at most [`SHOW_TIMEOUT`] ([`OPEN_TIMEOUT`] for the
//! open), so a frozen X server is a [`DeviceError::Timeout`] and a window the user or window
//! manager closed, a dead thread or a broken connection is a [`DeviceError::Gone`]; never a hang.
//! On drop it shows black, destroys the window and joins the thread.
//!
//! Vsync: none. Core `PutImage` writes into the window as the server processes it, with no
//! synchronisation to the display's refresh, so a frame can tear (softbuffer, the usual
//! alternative, does the same on X11: `PutImage` or MIT-SHM, no vsync). Under a compositor the
//! frame appears at the compositor's next repaint; `_NET_WM_BYPASS_COMPOSITOR` asks it to
//! unredirect the fullscreen window. The returned [`Instant`] is "the X server has it", not
//! "light left the lens"; measure the rest with the camera.
//!
//! Assumptions: an X server or XWayland (on a Wayland desktop `DISPLAY` is normally set for
//! XWayland; there is no native Wayland path); a TrueColor visual of depth 24 or 32 with 32 bits
//! a pixel (every current server); monitors at a scale of 1 (the window is in device pixels); a
//! window manager, where there is one, that honours `_NET_WM_STATE_FULLSCREEN` on map (without
//! one, as under Xvfb, the window's position and size already cover the monitor). The open's
//! setup requests run on the window thread, under [`OPEN_TIMEOUT`]; [`list_monitors`] runs on
//! the caller's thread without a timeout (a server that accepts the connection and never
//! answers blocks it, as it would any X client). [`WindowProjector::open_on`] and
//! [`list_monitors_on`] take the display by name, so that tests and tools need not change the
//! process-wide `DISPLAY` (whose `set_var` is unsafe in edition 2024).

use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::{DeviceError, Projector, Result, RgbFrame, check_frame};

mod x11;
use x11::*;

/// How long [`Projector::show`] waits for the window thread to confirm a frame.
pub const SHOW_TIMEOUT: Duration = Duration::from_secs(2);
/// How long [`WindowProjector::open`] waits for the window to be created and mapped.
pub const OPEN_TIMEOUT: Duration = Duration::from_secs(5);
/// How often the idle window thread looks at the window's events (redraws, close).
const EVENT_POLL: Duration = Duration::from_millis(20);
/// Rows per band: [`Projector::show`] converts a frame band by band and the window thread sends
/// each band to the server while the next is converted.
const BAND_ROWS: usize = 64;

/// One monitor of the display, as [`list_monitors`] reports it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MonitorInfo {
    /// Its index, as [`WindowProjector::open`] and the rig file's `window:N` take it.
    pub index: usize,
    /// Its name (the RandR monitor name, e.g. `HDMI-1`; `screen` without RandR).
    pub name: String,
    /// Whether it is the primary monitor.
    pub primary: bool,
    /// Its left edge on the X screen (pixels).
    pub x: i32,
    /// Its top edge on the X screen (pixels).
    pub y: i32,
    /// Pixels across.
    pub width: usize,
    /// Pixels down.
    pub height: usize,
    /// Its refresh rate (Hz), where RandR gives the mode.
    pub refresh_hz: Option<f64>,
}

impl std::fmt::Display for MonitorInfo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {} {} x {} at +{}+{}", self.index, self.name, self.width, self.height, self.x, self.y)?;
        if let Some(hz) = self.refresh_hz {
            write!(f, " {hz:.2} Hz")?;
        }
        if self.primary {
            write!(f, " (primary)")?;
        }
        Ok(())
    }
}

/// The monitors of the X display named by `DISPLAY`, in the order RandR lists them (the
/// primary first); the whole screen as one monitor where the server has no RandR 1.5.
pub fn list_monitors() -> Result<Vec<MonitorInfo>> {
    list_monitors_on(None)
}

/// The monitors of X display `display` (`None`: the one `DISPLAY` names), as [`list_monitors`].
pub fn list_monitors_on(display: Option<&str>) -> Result<Vec<MonitorInfo>> {
    let device = "window";
    let (conn, screen_num, _) = connect(device, display)?;
    let screen = screen_of(&conn, screen_num, device)?;
    monitors(&conn, &screen).map_err(|e| broken(device, &e.to_string()))
}

/// A projector that is a borderless fullscreen window on one monitor.
pub struct WindowProjector {
    name: String,
    describe: String,
    monitor: MonitorInfo,
    lsb_first: bool,
    to_window: Sender<Command>,
    from_window: Receiver<Reply>,
    /// Band buffers to fill (the window thread hands them back once sent).
    spare: Vec<Vec<u8>>,
    /// Rows per band.
    band_rows: usize,
    /// The number of the last frame sent.
    seq: u64,
    /// Why the window is gone, once it is.
    gone: Option<String>,
    thread: Option<JoinHandle<()>>,
}

impl WindowProjector {
    /// Open a borderless fullscreen window on monitor `monitor` (0 = the first of
    /// [`list_monitors`]). Errors: no display or no connection ([`DeviceError::Open`], saying what
    /// to try), an index that does not exist ([`DeviceError::InvalidValue`], listing the monitors
    /// found), a window that does not appear within [`OPEN_TIMEOUT`] ([`DeviceError::Timeout`]).
    pub fn open(monitor: usize) -> Result<WindowProjector> {
        WindowProjector::open_on(None, monitor)
    }

    /// [`WindowProjector::open`] on X display `display` (e.g. `":0"`; `None`: the one `DISPLAY`
    /// names), for callers that pick the display themselves (tests under their own Xvfb, a rig
    /// whose projector is another X screen).
    pub fn open_on(display: Option<&str>, monitor: usize) -> Result<WindowProjector> {
        let display = display.map(str::to_owned);
        let name = format!("window:{monitor}");
        let (to_window, commands) = mpsc::channel();
        let (replies, from_window) = mpsc::channel();
        let (opened_tx, opened) = mpsc::channel();
        let thread_name = name.clone();
        let thread = std::thread::Builder::new()
            .name("shadowless-window".into())
            .spawn(move || match Window::create(&thread_name, display.as_deref(), monitor) {
                Ok(window) => {
                    let info = (window.monitor.clone(), window.lsb_first, window.display.clone(), window.band_rows);
                    if opened_tx.send(Ok(info)).is_ok() {
                        window.run(&commands, &replies);
                    }
                }
                Err(e) => {
                    let _ = opened_tx.send(Err(e));
                }
            })
            .map_err(|e| DeviceError::Open {
                device: name.clone(),
                reason: format!("cannot start the window thread: {e}"),
                fix: "the system is out of threads or memory; close other programs".into(),
            })?;
        let (monitor_info, lsb_first, display, band_rows) = match opened.recv_timeout(OPEN_TIMEOUT) {
            Ok(Ok(info)) => info,
            Ok(Err(e)) => {
                let _ = thread.join();
                return Err(e);
            }
            Err(RecvTimeoutError::Timeout) => {
                // The thread is left to finish on its own: joining it could hang.
                return Err(DeviceError::Timeout {
                    device: name,
                    action: "creating and mapping the window".into(),
                    waited_ms: millis(OPEN_TIMEOUT),
                    fix: "the X server or window manager does not answer; check the display session".into(),
                });
            }
            Err(RecvTimeoutError::Disconnected) => {
                let _ = thread.join();
                return Err(DeviceError::Open {
                    device: name,
                    reason: "the window thread ended while opening".into(),
                    fix: "run again; report it if it repeats".into(),
                });
            }
        };
        let describe =
            format!("{name} (borderless fullscreen X11 window on {monitor_info}, display {display}, no vsync)");
        Ok(WindowProjector {
            name,
            describe,
            monitor: monitor_info,
            lsb_first,
            to_window,
            from_window,
            spare: Vec::new(),
            band_rows: band_rows.min(BAND_ROWS),
            seq: 0,
            gone: None,
            thread: Some(thread),
        })
    }

    /// The monitor it covers.
    pub fn monitor(&self) -> &MonitorInfo {
        &self.monitor
    }

    fn gone_error(&self, reason: &str) -> DeviceError {
        DeviceError::Gone {
            device: self.name.clone(),
            reason: reason.into(),
            fix: "open the projector again (the window was closed or the display went away)".into(),
        }
    }

    /// Sends `frame` to the window thread band by band, in the server's pixel layout.
    fn send_bands(&mut self, seq: u64, frame: &RgbFrame) -> std::result::Result<(), ()> {
        let (w, h) = self.size();
        let mut row = 0;
        while row < h {
            let rows = self.band_rows.min(h - row);
            let mut pixels = self.spare.pop().unwrap_or_default();
            pixels.resize(4 * w * rows, 0);
            let rgb = &frame.rgb[3 * w * row..3 * w * (row + rows)];
            let lsb_first = self.lsb_first;
            for (out, rgb) in pixels.chunks_exact_mut(4).zip(rgb.chunks_exact(3)) {
                // A 0x00RRGGBB pixel in the server's byte order.
                if lsb_first {
                    out.copy_from_slice(&[rgb[2], rgb[1], rgb[0], 0]);
                } else {
                    out.copy_from_slice(&[0, rgb[0], rgb[1], rgb[2]]);
                }
            }
            self.to_window.send(Command::Band { row, rows, pixels }).map_err(|_| ())?;
            row += rows;
        }
        self.to_window.send(Command::Present { seq }).map_err(|_| ())
    }
}

impl Projector for WindowProjector {
    fn describe(&self) -> String {
        self.describe.clone()
    }

    fn size(&self) -> (usize, usize) {
        (self.monitor.width, self.monitor.height)
    }

    fn show(&mut self, frame: &RgbFrame) -> Result<Instant> {
        check_frame(&self.name, self.size(), frame)?;
        if let Some(reason) = &self.gone {
            return Err(self.gone_error(reason));
        }
        self.seq += 1;
        let seq = self.seq;
        if self.send_bands(seq, frame).is_err() {
            self.gone = Some("the window thread has ended".into());
            return Err(self.gone_error("the window thread has ended"));
        }
        let deadline = Instant::now() + SHOW_TIMEOUT;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.from_window.recv_timeout(left) {
                // A late answer to a frame that timed out: keep its buffer, wait on.
                Ok(Reply::Shown { seq: s, spare, .. }) if s != seq => self.spare.extend(spare),
                Ok(Reply::Shown { at, spare, .. }) => {
                    self.spare.extend(spare);
                    return Ok(at);
                }
                Ok(Reply::Gone { reason, spare }) => {
                    self.spare.extend(spare);
                    let error = self.gone_error(&reason);
                    self.gone = Some(reason);
                    return Err(error);
                }
                Err(RecvTimeoutError::Timeout) => {
                    return Err(DeviceError::Timeout {
                        device: self.name.clone(),
                        action: "showing a frame".into(),
                        waited_ms: millis(SHOW_TIMEOUT),
                        fix: "the X server did not confirm the frame; is it stopped or overloaded?".into(),
                    });
                }
                Ok(Reply::Closed) | Err(RecvTimeoutError::Disconnected) => {
                    self.gone = Some("the window thread has ended".into());
                    return Err(self.gone_error("the window thread has ended"));
                }
            }
        }
    }
}

impl Drop for WindowProjector {
    fn drop(&mut self) {
        // Black on drop, as every projector; a failure here has nowhere to go.
        let _ = self.black();
        if self.to_window.send(Command::Close).is_err() {
            if let Some(thread) = self.thread.take() {
                let _ = thread.join();
            }
            return;
        }
        let deadline = Instant::now() + SHOW_TIMEOUT;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.from_window.recv_timeout(left) {
                Ok(Reply::Closed) | Err(RecvTimeoutError::Disconnected) => {
                    if let Some(thread) = self.thread.take() {
                        let _ = thread.join();
                    }
                    return;
                }
                Ok(_) => {}
                // A stuck thread is left behind rather than joined: joining could hang.
                Err(RecvTimeoutError::Timeout) => return,
            }
        }
    }
}
