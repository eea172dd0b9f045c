//! The window projector's `show` of a 1366 x 768 frame (convert to the server's pixels,
//! `PutImage`, round trip) into a fullscreen window on its own Xvfb. Target: at most 4 ms.
//! Beside it, `window/raw_put_image_1366x768`: the bare `PutImage` and round trip, the floor.
//! Without Xvfb it prints "skipped: Xvfb not installed" and measures nothing.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use devices::{Projector, RgbFrame};

const W: usize = 1366;
const H: usize = 768;

/// An Xvfb on a free display, killed when dropped.
struct Xvfb(Child, String);

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn xvfb() -> Option<Xvfb> {
    for n in 157..300 {
        if Path::new(&format!("/tmp/.X11-unix/X{n}")).exists() || Path::new(&format!("/tmp/.X{n}-lock")).exists() {
            continue;
        }
        let child = Command::new("Xvfb")
            .args([&format!(":{n}"), "-screen", "0", &format!("{W}x{H}x24"), "-nolisten", "tcp", "-noreset"])
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .ok()?;
        let mut server = Xvfb(child, format!(":{n}"));
        let deadline = Instant::now() + Duration::from_secs(15);
        while Instant::now() < deadline {
            if server.0.try_wait().ok().flatten().is_some() {
                break;
            }
            if Path::new(&format!("/tmp/.X11-unix/X{n}")).exists()
                && devices::window::list_monitors_on(Some(&server.1)).is_ok()
            {
                return Some(server);
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = server.0.kill();
    }
    None
}

fn bench(c: &mut Criterion) {
    let Some(server) = xvfb() else {
        eprintln!("skipped: Xvfb not installed");
        return;
    };
    let mut projector = devices::window::WindowProjector::open_on(Some(&server.1), 0).expect("open the window");
    let frames = [
        RgbFrame::from_fn(W, H, |x, y| [(x % 256) as u8, (y % 256) as u8, 128]),
        RgbFrame::from_fn(W, H, |x, y| [(y % 256) as u8, 64, (x % 256) as u8]),
    ];
    let mut i = 0;
    c.bench_function("window/show_1366x768", |b| {
        b.iter(|| {
            i += 1;
            projector.show(&frames[i % 2]).expect("show")
        })
    });
    drop(projector);
    raw_put(c, &server.1);
    drop(server);
}

/// The floor under `show`: the same `PutImage` of a 1366 x 768 frame and round trip from a bare
/// window on the same server, without the conversion from RGB and without the window thread.
fn raw_put(c: &mut Criterion, display: &str) {
    use x11rb::connection::Connection;
    use x11rb::protocol::xproto::{ConnectionExt as _, CreateGCAux, CreateWindowAux, ImageFormat, WindowClass};
    let (conn, n) = x11rb::connect(Some(display)).expect("connect");
    let root = conn.setup().roots[n].root;
    let window = conn.generate_id().expect("id");
    let aux = CreateWindowAux::new().override_redirect(1);
    conn.create_window(0, window, root, 0, 0, W as u16, H as u16, 0, WindowClass::INPUT_OUTPUT, 0, &aux)
        .expect("CreateWindow");
    let gc = conn.generate_id().expect("id");
    conn.create_gc(gc, window, &CreateGCAux::new()).expect("CreateGC");
    conn.map_window(window).expect("MapWindow");
    conn.get_input_focus().expect("GetInputFocus").reply().expect("round trip");
    let pixels = vec![7u8; 4 * W * H];
    c.bench_function("window/raw_put_image_1366x768", |b| {
        b.iter(|| {
            conn.put_image(ImageFormat::Z_PIXMAP, window, gc, W as u16, H as u16, 0, 0, 0, 24, &pixels)
                .expect("PutImage");
            conn.get_input_focus().expect("GetInputFocus").reply().expect("round trip")
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
