//! The window projector on a real X server: its own Xvfb (1366 x 768, 24-bit), the screen read
//! back through the server (x11rb `GetImage` on the root window) and compared pixel for pixel.
//! One test function, so the checks run in order on one server; the display is handed to the
//! projector by name (`open_on`), never through the process-wide `DISPLAY`.
//!
//! Without Xvfb it prints "skipped: Xvfb not installed" and passes, unless
//! `SHADOWLESS_REQUIRE_XVFB=1` (as in CI), where it fails.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use devices::window::{WindowProjector, list_monitors_on};
use devices::{DeviceError, Projector, RgbFrame};
use x11rb::connection::Connection;
use x11rb::protocol::xproto::{ConnectionExt as _, ImageFormat};
use x11rb::wrapper::ConnectionExt as _;

const W: usize = 1366;
const H: usize = 768;

/// An Xvfb on a free display, killed when dropped (also when the test fails).
struct Xvfb {
    child: Child,
    display: String,
}

impl Xvfb {
    /// Starts one, or `None` when Xvfb is not installed.
    fn start() -> Option<Xvfb> {
        for n in 57..200 {
            if Path::new(&format!("/tmp/.X11-unix/X{n}")).exists() || Path::new(&format!("/tmp/.X{n}-lock")).exists() {
                continue;
            }
            let child = Command::new("Xvfb")
                .args([&format!(":{n}"), "-screen", "0", &format!("{W}x{H}x24"), "-nolisten", "tcp", "-noreset"])
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn();
            let child = match child {
                Ok(c) => c,
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => return None,
                Err(e) => panic!("cannot start Xvfb: {e}"),
            };
            let mut server = Xvfb { child, display: format!(":{n}") };
            let socket = format!("/tmp/.X11-unix/X{n}");
            let deadline = Instant::now() + Duration::from_secs(15);
            while Instant::now() < deadline {
                if server.child.try_wait().ok().flatten().is_some() {
                    break; // lost a race for this display number: try the next
                }
                if Path::new(&socket).exists() && x11rb::connect(Some(&server.display)).is_ok() {
                    return Some(server);
                }
                std::thread::sleep(Duration::from_millis(20));
            }
            server.stop();
        }
        panic!("no free X display number in :57..:200");
    }

    fn stop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        self.stop();
    }
}

/// The root window's pixels as RGB, read through the X server.
fn screen_rgb(display: &str) -> Vec<u8> {
    let (conn, screen) = x11rb::connect(Some(display)).expect("connect to read back");
    let root = conn.setup().roots[screen].root;
    let lsb = conn.setup().image_byte_order == x11rb::protocol::xproto::ImageOrder::LSB_FIRST;
    let image = conn
        .get_image(ImageFormat::Z_PIXMAP, root, 0, 0, W as u16, H as u16, !0)
        .expect("send GetImage")
        .reply()
        .expect("GetImage reply");
    assert_eq!(image.data.len(), 4 * W * H, "32-bit pixels expected");
    image.data.chunks_exact(4).flat_map(|p| if lsb { [p[2], p[1], p[0]] } else { [p[1], p[2], p[3]] }).collect()
}

/// Compares the screen with `want`, pixel for pixel, over the whole screen.
fn assert_screen(display: &str, want: &RgbFrame, what: &str) {
    let got = screen_rgb(display);
    let bad: Vec<usize> = (0..W * H).filter(|&i| got[3 * i..3 * i + 3] != want.rgb[3 * i..3 * i + 3]).collect();
    if let Some(&i) = bad.first() {
        panic!(
            "{what}: {} of {} pixels differ; first at ({}, {}): got {:?}, want {:?}",
            bad.len(),
            W * H,
            i % W,
            i / W,
            &got[3 * i..3 * i + 3],
            &want.rgb[3 * i..3 * i + 3]
        );
    }
}

/// A gradient in red (across) and green (down), a 16-pixel checker in blue.
fn pattern() -> RgbFrame {
    RgbFrame::from_fn(W, H, |x, y| {
        let checker = if (x / 16 + y / 16) % 2 == 0 { 255 } else { 0 };
        [(x * 255 / (W - 1)) as u8, (y * 255 / (H - 1)) as u8, checker ^ (x % 7) as u8]
    })
}

#[test]
fn window_projector_under_xvfb() {
    let Some(mut xvfb) = Xvfb::start() else {
        if std::env::var("SHADOWLESS_REQUIRE_XVFB").is_ok_and(|v| v == "1") {
            panic!("Xvfb not installed, and SHADOWLESS_REQUIRE_XVFB=1");
        }
        eprintln!("skipped: Xvfb not installed");
        return;
    };
    let display = xvfb.display.clone();

    // The monitors: Xvfb's one screen.
    let monitors = list_monitors_on(Some(&display)).expect("list monitors");
    assert_eq!(monitors.len(), 1, "{monitors:?}");
    assert_eq!((monitors[0].index, monitors[0].x, monitors[0].y), (0, 0, 0));
    assert_eq!((monitors[0].width, monitors[0].height), (W, H));
    serde_json::to_string(&monitors).expect("serialisable");

    // A pattern, then black, read back exactly.
    let mut projector = WindowProjector::open_on(Some(&display), 0).expect("open monitor 0");
    assert_eq!(projector.size(), (W, H));
    assert!(projector.describe().contains("window:0"), "{}", projector.describe());
    let frame = pattern();
    let before = Instant::now();
    let at = projector.show(&frame).expect("show the pattern");
    assert!(at >= before && at <= Instant::now());
    assert_screen(&display, &frame, "pattern");
    projector.black().expect("black");
    assert_screen(&display, &RgbFrame::uniform(W, H, [0, 0, 0]), "black");
    // A second pattern after black (the buffers are recycled).
    let frame2 = RgbFrame::from_fn(W, H, |x, y| [(y % 256) as u8, 200, (x % 256) as u8]);
    projector.show(&frame2).expect("show again");
    assert_screen(&display, &frame2, "second pattern");

    // A frame of the wrong size is refused, and the window still works.
    let err = projector.show(&RgbFrame::uniform(W - 1, H, [1, 2, 3])).expect_err("wrong size");
    assert!(matches!(err, DeviceError::InvalidValue { .. }), "{err}");
    projector.show(&frame).expect("show after the refusal");
    assert_screen(&display, &frame, "pattern after a refusal");

    // Drop: black, then the window is destroyed. (Xvfb's root is black too, so the read-back
    // cannot tell the two apart; the window tree shows the window is gone.)
    drop(projector);
    assert_screen(&display, &RgbFrame::uniform(W, H, [0, 0, 0]), "after drop");
    let (conn, screen) = x11rb::connect(Some(&display)).expect("connect");
    let root = conn.setup().roots[screen].root;
    assert!(
        conn.query_tree(root).expect("QueryTree").reply().expect("QueryTree reply").children.is_empty(),
        "the window was not destroyed"
    );

    // Reopening in the same process works (one connection per window, no global event loop).
    let mut again = WindowProjector::open_on(Some(&display), 0).expect("reopen");
    again.show(&frame2).expect("show after reopen");
    assert_screen(&display, &frame2, "after reopen");

    // A window someone else destroys is Gone, not a hang.
    let children = conn.query_tree(root).expect("QueryTree").reply().expect("QueryTree reply").children;
    assert_eq!(children.len(), 1);
    conn.destroy_window(children[0]).expect("DestroyWindow");
    conn.sync().expect("sync");
    let started = Instant::now();
    let err = loop {
        match again.show(&frame) {
            Err(e) => break e,
            Ok(_) if started.elapsed() < Duration::from_secs(2) => std::thread::sleep(Duration::from_millis(10)),
            Ok(_) => panic!("showing into a destroyed window still succeeds"),
        }
    };
    assert!(matches!(err, DeviceError::Gone { .. }), "{err}");
    drop(again);

    // A monitor that does not exist: an error listing the monitors found.
    let err = WindowProjector::open_on(Some(&display), 5).err().expect("monitor 5 does not exist");
    let text = err.to_string();
    assert!(matches!(err, DeviceError::InvalidValue { .. }), "{text}");
    assert!(text.contains("0: ") && text.contains("1366 x 768"), "{text}");

    // A display that does not exist, and none at all: typed errors, quickly.
    let started = Instant::now();
    let err = WindowProjector::open_on(Some(":4242"), 0).err().expect("no such display");
    assert!(matches!(err, DeviceError::Open { .. }), "{err}");
    assert!(err.to_string().contains(":4242"), "{err}");
    let err = WindowProjector::open_on(Some(""), 0).err().expect("no display");
    assert!(matches!(err, DeviceError::Open { .. }) && err.to_string().contains("DISPLAY"), "{err}");
    assert!(list_monitors_on(Some(":4242")).is_err());
    assert!(started.elapsed() < Duration::from_secs(5), "the failed opens took {:?}", started.elapsed());

    // The server going away under an open projector: Gone, not a hang; the drop returns.
    let mut orphan = WindowProjector::open_on(Some(&display), 0).expect("open before the server dies");
    orphan.show(&frame).expect("show");
    xvfb.stop();
    let started = Instant::now();
    let err = orphan.show(&frame).expect_err("the server is gone");
    assert!(matches!(err, DeviceError::Gone { .. }), "{err}");
    drop(orphan);
    assert!(started.elapsed() < Duration::from_secs(5), "{:?}", started.elapsed());
}
