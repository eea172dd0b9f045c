//! The window thread's side: the X connection, the window it owns, and the requests that
//! create, fill and watch it; [`super::WindowProjector`] talks to it through channels.

use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender};
use std::time::{Duration, Instant};

use x11rb::connection::{Connection, RequestConnection};
use x11rb::errors::{ConnectionError, ReplyError, ReplyOrIdError};
use x11rb::properties::{WmSizeHints, WmSizeHintsSpecification};
use x11rb::protocol::Event;
use x11rb::protocol::randr::ConnectionExt as _;
use x11rb::protocol::xproto::{
    AtomEnum, ConnectionExt as _, CreateGCAux, CreateWindowAux, EventMask, ImageFormat, ImageOrder, PropMode, Screen,
    VisualClass, WindowClass,
};
use x11rb::rust_connection::RustConnection;
use x11rb::wrapper::ConnectionExt as _;

use super::{EVENT_POLL, MonitorInfo, OPEN_TIMEOUT};
use crate::{DeviceError, Result};

/// What the projector asks the window thread.
pub(super) enum Command {
    /// Put these pixels (the server's layout, `rows` full rows) into the window at row `row`.
    Band { row: usize, rows: usize, pixels: Vec<u8> },
    /// Frame `seq` is sent: confirm it once the server has it.
    Present { seq: u64 },
    /// Destroy the window and end.
    Close,
}

/// What the window thread answers.
pub(super) enum Reply {
    /// Frame `seq` is in the window; `spare` are its band buffers, to reuse.
    Shown { seq: u64, at: Instant, spare: Vec<Vec<u8>> },
    /// The window is gone; `spare` are the frame's band buffers.
    Gone { reason: String, spare: Vec<Vec<u8>> },
    /// The window is destroyed; the thread ends.
    Closed,
}

/// The window, owned by the window thread.
pub(super) struct Window {
    conn: RustConnection,
    window: u32,
    gc: u32,
    cursor: u32,
    depth: u8,
    pub(super) monitor: MonitorInfo,
    pub(super) display: String,
    pub(super) lsb_first: bool,
    wm_protocols: u32,
    wm_delete_window: u32,
    /// Rows a `PutImage` request may carry.
    pub(super) band_rows: usize,
    /// The frame in the window (for redraws), black at first.
    current: Vec<u8>,
    /// Band buffers sent since the last present, to hand back.
    sent: Vec<Vec<u8>>,
    gone: Option<String>,
}

impl Window {
    /// Connects, finds the monitor and maps a window over it.
    pub(super) fn create(device: &str, display: Option<&str>, monitor: usize) -> Result<Window> {
        let (conn, screen_num, display) = connect(device, display)?;
        let screen = screen_of(&conn, screen_num, device)?;
        let broken_ = |e: &dyn std::fmt::Display| broken(device, &e.to_string());
        let found = monitors(&conn, &screen).map_err(|e| broken_(&e))?;
        let Some(info) = found.get(monitor).cloned() else {
            let list = found.iter().map(ToString::to_string).collect::<Vec<_>>().join("; ");
            return Err(DeviceError::InvalidValue {
                device: device.into(),
                field: "monitor".into(),
                value: monitor.to_string(),
                fix: format!("display {display} has {} monitor(s): {list}", found.len()),
            });
        };
        let (depth, lsb_first) = pixel_format(&conn, &screen, device)?;
        let ids = create_window(&conn, &screen, &info).map_err(|e| broken_(&e))?;
        let mut window = Window {
            conn,
            window: ids.window,
            gc: ids.gc,
            cursor: ids.cursor,
            depth,
            monitor: info,
            display,
            lsb_first,
            wm_protocols: ids.wm_protocols,
            wm_delete_window: ids.wm_delete_window,
            band_rows: ids.band_rows,
            current: Vec::new(),
            sent: Vec::new(),
            gone: None,
        };
        window.current = vec![0; 4 * window.monitor.width * window.monitor.height];
        window.wait_mapped(device)?;
        Ok(window)
    }

    /// Waits (under [`OPEN_TIMEOUT`]) until the window is mapped, so that the first frame is not
    /// drawn into a window that is not on screen yet.
    pub(super) fn wait_mapped(&mut self, device: &str) -> Result<()> {
        let deadline = Instant::now() + OPEN_TIMEOUT;
        loop {
            let event = self.conn.poll_for_event().map_err(|e| broken(device, &e.to_string()))?;
            match event {
                Some(Event::MapNotify(e)) if e.window == self.window => return Ok(()),
                Some(_) => {}
                None if Instant::now() >= deadline => {
                    return Err(DeviceError::Timeout {
                        device: device.into(),
                        action: "waiting for the window to be mapped".into(),
                        waited_ms: millis(OPEN_TIMEOUT),
                        fix: "the window manager did not show the window; check the display session".into(),
                    });
                }
                None => std::thread::sleep(Duration::from_millis(2)),
            }
        }
    }

    /// Serves the projector until it closes, the channel ends or the window is closed for good.
    pub(super) fn run(mut self, commands: &Receiver<Command>, replies: &Sender<Reply>) {
        loop {
            match commands.recv_timeout(EVENT_POLL) {
                Ok(Command::Band { row, rows, pixels }) => self.band(row, rows, pixels),
                Ok(Command::Present { seq }) => {
                    let reply = self.present(seq);
                    if replies.send(reply).is_err() {
                        break;
                    }
                }
                Ok(Command::Close) => {
                    self.close();
                    let _ = replies.send(Reply::Closed);
                    return;
                }
                Err(RecvTimeoutError::Timeout) => self.events(),
                Err(RecvTimeoutError::Disconnected) => break,
            }
        }
        self.close();
    }

    /// Puts a band into the window (and into the frame kept for redraws).
    pub(super) fn band(&mut self, row: usize, rows: usize, pixels: Vec<u8>) {
        if row == 0 {
            self.events();
        }
        let start = 4 * self.monitor.width * row;
        let fits = pixels.len() == 4 * self.monitor.width * rows && start + pixels.len() <= self.current.len();
        if self.gone.is_none() && fits {
            if let Err(e) = self.put_rows(row, rows, &pixels) {
                self.gone = Some(format!("the X connection broke: {e}"));
            }
            self.current[start..start + pixels.len()].copy_from_slice(&pixels);
        }
        self.sent.push(pixels);
    }

    /// Confirms frame `seq`: waits until the server has processed its bands.
    pub(super) fn present(&mut self, seq: u64) -> Reply {
        self.events();
        let spare = std::mem::take(&mut self.sent);
        if let Some(reason) = &self.gone {
            return Reply::Gone { reason: reason.clone(), spare };
        }
        // A round trip: once its reply is here, the server has processed the frame.
        match self.conn.get_input_focus().map_err(ReplyError::from).and_then(|c| c.reply()) {
            Ok(_) => Reply::Shown { seq, at: Instant::now(), spare },
            Err(e) => {
                let reason = format!("the X connection broke: {e}");
                self.gone = Some(reason.clone());
                Reply::Gone { reason, spare }
            }
        }
    }

    /// Puts `rows` rows of pixels at row `row` with one `PutImage`.
    pub(super) fn put_rows(&self, row: usize, rows: usize, pixels: &[u8]) -> std::result::Result<(), ConnectionError> {
        self.conn.put_image(
            ImageFormat::Z_PIXMAP,
            self.window,
            self.gc,
            to_u16(self.monitor.width),
            to_u16(rows),
            0,
            to_i16(i32::try_from(row).unwrap_or(i32::MAX)),
            0,
            self.depth,
            pixels,
        )?;
        Ok(())
    }

    /// Sends the whole frame kept for redraws, in bands that fit the request limit.
    pub(super) fn redraw(&self) -> std::result::Result<(), ConnectionError> {
        let (w, h) = (self.monitor.width, self.monitor.height);
        let mut row = 0;
        while row < h {
            let rows = self.band_rows.min(h - row);
            self.put_rows(row, rows, &self.current[4 * w * row..4 * w * (row + rows)])?;
            row += rows;
        }
        Ok(())
    }

    /// Handles what happened to the window: redraws after an expose, notes a close.
    pub(super) fn events(&mut self) {
        if self.gone.is_some() {
            return;
        }
        loop {
            match self.conn.poll_for_event() {
                Ok(None) => break,
                Ok(Some(Event::Expose(e))) if e.count == 0 => {
                    if let Err(e) = self.redraw() {
                        self.gone = Some(format!("the X connection broke: {e}"));
                        return;
                    }
                }
                Ok(Some(Event::ClientMessage(m)))
                    if m.type_ == self.wm_protocols && m.data.as_data32()[0] == self.wm_delete_window =>
                {
                    self.gone = Some("the window was closed (by the user or the window manager)".into());
                    let _ = self.conn.destroy_window(self.window);
                    let _ = self.conn.flush();
                    return;
                }
                Ok(Some(Event::DestroyNotify(e))) if e.window == self.window => {
                    self.gone = Some("the window was destroyed".into());
                    return;
                }
                Ok(Some(Event::Error(e))) => {
                    self.gone = Some(format!("the X server refused a request: {e:?}"));
                    return;
                }
                Ok(Some(_)) => {}
                Err(e) => {
                    self.gone = Some(format!("the X connection broke: {e}"));
                    return;
                }
            }
        }
    }

    /// Destroys the window and frees what it used; errors have nowhere to go.
    pub(super) fn close(&mut self) {
        if self.gone.is_none() {
            let _ = self.conn.destroy_window(self.window);
        }
        let _ = self.conn.free_gc(self.gc);
        let _ = self.conn.free_cursor(self.cursor);
        if let Ok(cookie) = self.conn.get_input_focus() {
            let _ = cookie.reply();
        }
    }
}

/// The X ids and atoms of a new window.
pub(super) struct WindowIds {
    window: u32,
    gc: u32,
    cursor: u32,
    wm_protocols: u32,
    wm_delete_window: u32,
    band_rows: usize,
}

/// Creates and maps the borderless fullscreen window over `info`, with an invisible cursor.
pub(super) fn create_window(
    conn: &RustConnection,
    screen: &Screen,
    info: &MonitorInfo,
) -> std::result::Result<WindowIds, ReplyOrIdError> {
    let atom = |name: &str| -> std::result::Result<u32, ReplyError> {
        Ok(conn.intern_atom(false, name.as_bytes())?.reply()?.atom)
    };
    let wm_protocols = atom("WM_PROTOCOLS")?;
    let wm_delete_window = atom("WM_DELETE_WINDOW")?;
    let net_wm_state = atom("_NET_WM_STATE")?;
    let fullscreen = atom("_NET_WM_STATE_FULLSCREEN")?;
    let bypass = atom("_NET_WM_BYPASS_COMPOSITOR")?;
    let motif_hints = atom("_MOTIF_WM_HINTS")?;
    let net_wm_name = atom("_NET_WM_NAME")?;
    let utf8 = atom("UTF8_STRING")?;

    // An invisible cursor: a 1 x 1 cursor whose mask is empty.
    let pixmap = conn.generate_id()?;
    conn.create_pixmap(1, pixmap, screen.root, 1, 1)?;
    let cursor = conn.generate_id()?;
    conn.create_cursor(cursor, pixmap, pixmap, 0, 0, 0, 0, 0, 0, 0, 0)?;
    conn.free_pixmap(pixmap)?;

    let (w, h) = (to_u16(info.width), to_u16(info.height));
    let window = conn.generate_id()?;
    let aux = CreateWindowAux::new()
        .background_pixel(screen.black_pixel)
        .cursor(cursor)
        .event_mask(EventMask::STRUCTURE_NOTIFY | EventMask::EXPOSURE);
    conn.create_window(
        x11rb::COPY_DEPTH_FROM_PARENT,
        window,
        screen.root,
        to_i16(info.x),
        to_i16(info.y),
        w,
        h,
        0,
        WindowClass::INPUT_OUTPUT,
        x11rb::COPY_FROM_PARENT,
        &aux,
    )?;
    let title = b"shadowless projector";
    conn.change_property8(PropMode::REPLACE, window, AtomEnum::WM_NAME, AtomEnum::STRING, title)?;
    conn.change_property8(PropMode::REPLACE, window, net_wm_name, utf8, title)?;
    conn.change_property32(PropMode::REPLACE, window, wm_protocols, AtomEnum::ATOM, &[wm_delete_window])?;
    conn.change_property32(PropMode::REPLACE, window, net_wm_state, AtomEnum::ATOM, &[fullscreen])?;
    conn.change_property32(PropMode::REPLACE, window, bypass, AtomEnum::CARDINAL, &[1])?;
    // Motif hints: flags = "decorations given", decorations = none.
    conn.change_property32(PropMode::REPLACE, window, motif_hints, motif_hints, &[2, 0, 0, 0, 0])?;
    let hints = WmSizeHints {
        position: Some((WmSizeHintsSpecification::UserSpecified, info.x, info.y)),
        size: Some((WmSizeHintsSpecification::UserSpecified, i32::from(w), i32::from(h))),
        ..WmSizeHints::default()
    };
    hints.set_normal_hints(conn, window)?;
    let gc = conn.generate_id()?;
    conn.create_gc(gc, window, &CreateGCAux::new().graphics_exposures(0))?;
    conn.map_window(window)?;
    conn.flush()?;
    // Rows a request may carry: 24 bytes of header, then the pixels.
    let row_bytes = 4 * info.width.max(1);
    let band_rows = (conn.maximum_request_bytes().saturating_sub(24) / row_bytes).clamp(1, info.height.max(1));
    Ok(WindowIds { window, gc, cursor, wm_protocols, wm_delete_window, band_rows })
}

/// Connects to `display` (`None`: the one `DISPLAY` names); returns the connection, the screen
/// number and the display's name.
pub(super) fn connect(device: &str, display: Option<&str>) -> Result<(RustConnection, usize, String)> {
    let display = display.map_or_else(|| std::env::var("DISPLAY").unwrap_or_default(), str::to_owned);
    if display.is_empty() {
        let wayland = std::env::var_os("WAYLAND_DISPLAY").is_some_and(|w| !w.is_empty());
        return Err(DeviceError::Open {
            device: device.into(),
            reason: if wayland {
                "WAYLAND_DISPLAY is set but DISPLAY is not: this projector is an X11 window and needs XWayland".into()
            } else {
                "no display: neither DISPLAY nor WAYLAND_DISPLAY is set".into()
            },
            fix: "run it inside the projector's desktop session or set DISPLAY (e.g. DISPLAY=:0, the X server or \
                  XWayland there); without a screen start Xvfb (Xvfb :99 & then DISPLAY=:99) or use the `images:` \
                  projector"
                .into(),
        });
    }
    let (conn, screen) = x11rb::connect(Some(&display)).map_err(|e| DeviceError::Open {
        device: device.into(),
        reason: format!("cannot connect to the X display {display:?}: {e}"),
        fix: "check that the X server (or XWayland, or Xvfb) runs on that display and that this user may use it \
              (XAUTHORITY, xhost)"
            .into(),
    })?;
    Ok((conn, screen, display))
}

/// The connection's screen `n`.
pub(super) fn screen_of(conn: &RustConnection, n: usize, device: &str) -> Result<Screen> {
    conn.setup().roots.get(n).cloned().ok_or_else(|| DeviceError::Open {
        device: device.into(),
        reason: format!("the display has no screen {n}"),
        fix: "set DISPLAY to an existing screen (e.g. :0 or :0.0)".into(),
    })
}

/// The screen's monitors from RandR 1.5; the screen as one monitor without it.
pub(super) fn monitors(
    conn: &RustConnection,
    screen: &Screen,
) -> std::result::Result<Vec<MonitorInfo>, ConnectionError> {
    let whole = || {
        vec![MonitorInfo {
            index: 0,
            name: "screen".into(),
            primary: true,
            x: 0,
            y: 0,
            width: usize::from(screen.width_in_pixels),
            height: usize::from(screen.height_in_pixels),
            refresh_hz: None,
        }]
    };
    let version = match conn.randr_query_version(1, 6) {
        Ok(cookie) => cookie.reply().ok(),
        Err(ConnectionError::UnsupportedExtension) => None,
        Err(e) => return Err(e),
    };
    if version.is_none_or(|v| (v.major_version, v.minor_version) < (1, 5)) {
        return Ok(whole());
    }
    let Ok(reply) = conn.randr_get_monitors(screen.root, true)?.reply() else {
        return Ok(whole());
    };
    if reply.monitors.is_empty() {
        return Ok(whole());
    }
    let resources = conn.randr_get_screen_resources_current(screen.root)?.reply().ok();
    let mut found = Vec::with_capacity(reply.monitors.len());
    for (index, m) in reply.monitors.iter().enumerate() {
        let name = match conn.get_atom_name(m.name)?.reply() {
            Ok(n) => String::from_utf8_lossy(&n.name).into_owned(),
            Err(_) => format!("monitor-{index}"),
        };
        let refresh_hz = match (&resources, m.outputs.first()) {
            (Some(res), Some(&output)) => refresh_of(conn, res, output)?,
            _ => None,
        };
        found.push(MonitorInfo {
            index,
            name,
            primary: m.primary,
            x: i32::from(m.x),
            y: i32::from(m.y),
            width: usize::from(m.width),
            height: usize::from(m.height),
            refresh_hz,
        });
    }
    Ok(found)
}

/// The refresh rate of the mode that drives `output`, where there is one.
pub(super) fn refresh_of(
    conn: &RustConnection,
    resources: &x11rb::protocol::randr::GetScreenResourcesCurrentReply,
    output: u32,
) -> std::result::Result<Option<f64>, ConnectionError> {
    let ts = resources.config_timestamp;
    let Ok(out) = conn.randr_get_output_info(output, ts)?.reply() else { return Ok(None) };
    if out.crtc == x11rb::NONE {
        return Ok(None);
    }
    let Ok(crtc) = conn.randr_get_crtc_info(out.crtc, ts)?.reply() else { return Ok(None) };
    Ok(resources.modes.iter().find(|m| m.id == crtc.mode).and_then(|m| {
        let dots = f64::from(m.htotal) * f64::from(m.vtotal);
        (dots > 0.0).then(|| f64::from(m.dot_clock) / dots)
    }))
}

/// The root visual's depth and byte order, if it is 8-bit-a-channel TrueColor in 32-bit pixels.
pub(super) fn pixel_format(conn: &RustConnection, screen: &Screen, device: &str) -> Result<(u8, bool)> {
    let setup = conn.setup();
    let depth = screen.root_depth;
    let visual =
        screen.allowed_depths.iter().flat_map(|d| d.visuals.iter()).find(|v| v.visual_id == screen.root_visual);
    let bpp = setup.pixmap_formats.iter().find(|f| f.depth == depth).map(|f| f.bits_per_pixel);
    let ok = visual.is_some_and(|v| {
        v.class == VisualClass::TRUE_COLOR && (v.red_mask, v.green_mask, v.blue_mask) == (0xff_0000, 0xff00, 0xff)
    }) && bpp == Some(32);
    if !ok {
        return Err(DeviceError::Open {
            device: device.into(),
            reason: format!(
                "the screen's pixels are not 8-bit RGB TrueColor in 32 bits (depth {depth}, {} bits a pixel)",
                bpp.map_or_else(|| "?".into(), |b| b.to_string())
            ),
            fix: "run the X server at 24-bit colour (e.g. Xvfb -screen 0 1366x768x24)".into(),
        });
    }
    Ok((depth, setup.image_byte_order == ImageOrder::LSB_FIRST))
}

/// An X connection that failed while talking to the server.
pub(super) fn broken(device: &str, what: &str) -> DeviceError {
    DeviceError::Gone {
        device: device.into(),
        reason: format!("the X connection failed: {what}"),
        fix: "check the X server on DISPLAY".into(),
    }
}

pub(super) fn to_u16(n: usize) -> u16 {
    u16::try_from(n).unwrap_or(u16::MAX)
}

pub(super) fn to_i16(n: i32) -> i16 {
    i16::try_from(n).unwrap_or(i16::MAX)
}

pub(super) fn millis(d: Duration) -> u64 {
    u64::try_from(d.as_millis()).unwrap_or(u64::MAX)
}
