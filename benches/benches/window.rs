//! The window projector's `show` of a 1366 x 768 frame (convert to the server's pixels,
//! `PutImage`, round trip) into a fullscreen window on its own Xvfb. Target: at most 4 ms.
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
    drop(server);
}

criterion_group!(benches, bench);
criterion_main!(benches);
