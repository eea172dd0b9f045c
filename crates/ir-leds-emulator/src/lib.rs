//! The IR LED board emulated on a pseudo-terminal, for tests and benches of the host driver
//! (`devices::serial`) without the board.
//!
//! What: [`Emulator`] runs the firmware's real protocol core ([`irl`], the C file the board
//! runs, compiled by `build.rs`) on the master side of a pty in a thread, and publishes a stable
//! symlink ([`Emulator::path`], in a temporary folder, like `/dev/serial/by-id/...`) to the
//! slave side, which the driver opens as it would the board's USB serial port.
//!
//! Why: the driver's retries, resync, reconnection and the board's watchdog are only worth
//! something if tested against the real parser and real port semantics (timeouts, hangup on
//! unplug), so the emulator adds faults on the wire, not a second implementation: garbage
//! before a reply ([`Emulator::inject_garbage`]), a lost ack ([`Emulator::drop_next_reply`]), a
//! late ack ([`Emulator::delay_next_reply`]), unplug and replug ([`Emulator::unplug`],
//! [`Emulator::replug`]) and a wrong protocol version ([`Emulator::set_version`]). The PWM
//! levels the firmware would apply are read with [`Emulator::levels`].
//!
//! ```
//! let emulator = ir_leds_emulator::Emulator::new(4).unwrap();
//! assert!(emulator.path().exists());
//! assert_eq!(emulator.levels(), vec![0; 4]);
//! ```

pub mod irl;

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, Receiver, Sender};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use serialport::{SerialPort, TTYPort};

pub use crate::irl::Core;

/// What can go wrong setting the emulator up.
#[derive(Debug, thiserror::Error)]
pub enum EmulatorError {
    /// No pseudo-terminal could be made.
    #[error("cannot create a pseudo-terminal: {0}")]
    Pty(#[from] serialport::Error),
    /// A file operation (the temporary folder, the symlink) failed.
    #[error("{action}: {source}")]
    Io {
        /// What was being done.
        action: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The emulator's thread has stopped.
    #[error("the emulator's thread has stopped")]
    Stopped,
}

/// Shorthand for results of this crate.
pub type Result<T, E = EmulatorError> = std::result::Result<T, E>;

/// The faults to apply to the next replies.
#[derive(Default)]
struct Faults {
    garbage: Vec<u8>,
    drop_next: bool,
    delay_next: Option<Duration>,
    version: Option<u8>,
}

struct State {
    core: Core,
    faults: Faults,
    replies: u64,
}

/// One pty: the master the emulator talks on, and its own handle on the slave, kept open so the
/// master never sees a hangup while the host has the port closed.
struct Pty {
    master: TTYPort,
    _slave: TTYPort,
}

enum Command {
    Unplug(Sender<()>),
    Replug(Box<Pty>, Sender<()>),
}

/// The emulated board; see the [crate docs](crate). Dropping it stops the thread, closes the pty
/// and removes the symlink.
pub struct Emulator {
    state: Arc<Mutex<State>>,
    commands: Option<Sender<Command>>,
    thread: Option<JoinHandle<()>>,
    link: PathBuf,
    bars: u8,
    watchdog_ms: u16,
    start: Instant,
    _dir: tempfile::TempDir,
}

impl Emulator {
    /// A board with `bars` bars and the firmware's default watchdog (1000 ms).
    pub fn new(bars: u8) -> Result<Emulator> {
        Emulator::with_watchdog(bars, 0)
    }

    /// A board with `bars` bars and a watchdog of `watchdog_ms` (0: the default).
    pub fn with_watchdog(bars: u8, watchdog_ms: u16) -> Result<Emulator> {
        let dir = tempfile::Builder::new()
            .prefix("ir-leds-emulator")
            .tempdir()
            .map_err(|source| EmulatorError::Io { action: "create the symlink's folder".into(), source })?;
        let link = dir.path().join("usb-shadowless_ir-leds_emulator-if00");
        let start = Instant::now();
        let state = Arc::new(Mutex::new(State {
            core: Core::new(bars, watchdog_ms, 0),
            faults: Faults::default(),
            replies: 0,
        }));
        let pty = new_pty(&link)?;
        let (tx, rx) = mpsc::channel();
        let thread_state = Arc::clone(&state);
        let thread = std::thread::Builder::new()
            .name("ir-leds-emulator".into())
            .spawn(move || run(thread_state, Some(pty), rx, start))
            .map_err(|source| EmulatorError::Io { action: "start the emulator's thread".into(), source })?;
        Ok(Emulator {
            state,
            commands: Some(tx),
            thread: Some(thread),
            link,
            bars: bars.clamp(1, irl::MAX_BARS),
            watchdog_ms,
            start,
            _dir: dir,
        })
    }

    /// The stable path to open (a symlink to the pty's slave, re-pointed on replug).
    pub fn path(&self) -> &Path {
        &self.link
    }

    /// The PWM levels the firmware applies now, one per bar.
    pub fn levels(&self) -> Vec<u8> {
        lock(&self.state).core.levels()
    }

    /// How many replies the board has put on the wire (dropped ones not counted).
    pub fn replies(&self) -> u64 {
        lock(&self.state).replies
    }

    /// Send `bytes` (noise, fake start bytes) just before the next reply.
    pub fn inject_garbage(&self, bytes: &[u8]) {
        lock(&self.state).faults.garbage.extend_from_slice(bytes);
    }

    /// Lose the next reply (the request is executed, its ack never sent).
    pub fn drop_next_reply(&self) {
        lock(&self.state).faults.drop_next = true;
    }

    /// Stall for `delay` before sending the next reply (reading nothing meanwhile), as a busy
    /// board would: a host that retried meanwhile gets the late ack and then the retry's.
    pub fn delay_next_reply(&self, delay: Duration) {
        lock(&self.state).faults.delay_next = Some(delay);
    }

    /// Report protocol version `version` in HELLO (the real one is [`irl::PROTOCOL_VERSION`]).
    pub fn set_version(&self, version: u8) {
        let mut state = lock(&self.state);
        state.faults.version = Some(version);
        state.core.set_version(version);
    }

    /// Unplug the board: close the pty (the host's port hangs up) and remove the symlink.
    /// Returns once done.
    pub fn unplug(&self) -> Result<()> {
        let (tx, rx) = mpsc::channel();
        self.command(Command::Unplug(tx))?;
        rx.recv().map_err(|_| EmulatorError::Stopped)
    }

    /// Plug the board back in: a fresh board (all bars off, as after power-up) on a new pty,
    /// the symlink pointed at it. Returns once the symlink is there.
    pub fn replug(&self) -> Result<()> {
        {
            let mut state = lock(&self.state);
            let now = millis(self.start);
            state.core = Core::new(self.bars, self.watchdog_ms, now);
            if let Some(version) = state.faults.version {
                state.core.set_version(version);
            }
        }
        let pty = new_pty(&self.link)?;
        let (tx, rx) = mpsc::channel();
        self.command(Command::Replug(Box::new(pty), tx))?;
        rx.recv().map_err(|_| EmulatorError::Stopped)
    }

    fn command(&self, command: Command) -> Result<()> {
        self.commands.as_ref().ok_or(EmulatorError::Stopped)?.send(command).map_err(|_| EmulatorError::Stopped)
    }
}

impl Drop for Emulator {
    fn drop(&mut self) {
        self.commands = None; // the thread sees the channel closed and stops
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
        let _ = std::fs::remove_file(&self.link);
    }
}

fn lock(state: &Mutex<State>) -> MutexGuard<'_, State> {
    state.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

fn millis(start: Instant) -> u32 {
    // The core's clock wraps like the board's millis().
    (start.elapsed().as_millis() & u128::from(u32::MAX)) as u32
}

/// A new pty, its slave raw, and the symlink `link` pointed at it (atomically replaced).
fn new_pty(link: &Path) -> Result<Pty> {
    let (mut master, slave) = TTYPort::pair()?;
    master.set_timeout(Duration::from_millis(2))?;
    let target = slave.name().ok_or_else(|| EmulatorError::Io {
        action: "name the pty's slave".into(),
        source: std::io::Error::other("no name"),
    })?;
    let tmp = link.with_extension("new");
    let _ = std::fs::remove_file(&tmp);
    std::os::unix::fs::symlink(&target, &tmp)
        .and_then(|()| std::fs::rename(&tmp, link))
        .map_err(|source| EmulatorError::Io { action: format!("link {} to {target}", link.display()), source })?;
    Ok(Pty { master, _slave: slave })
}

/// The emulator's thread: bytes from the master into the core, its replies (with the faults)
/// back, the watchdog ticked, commands applied; until the command channel closes.
fn run(state: Arc<Mutex<State>>, mut pty: Option<Pty>, commands: Receiver<Command>, start: Instant) {
    let mut buf = [0u8; 256];
    loop {
        match commands.try_recv() {
            Ok(Command::Unplug(done)) => {
                pty = None;
                let _ = done.send(());
            }
            Ok(Command::Replug(new, done)) => {
                pty = Some(*new);
                let _ = done.send(());
            }
            Err(mpsc::TryRecvError::Empty) => {}
            Err(mpsc::TryRecvError::Disconnected) => return,
        }
        lock(&state).core.tick(millis(start));
        let Some(port) = pty.as_mut() else {
            std::thread::sleep(Duration::from_millis(2));
            continue;
        };
        let n = match port.master.read(&mut buf) {
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => continue,
            Err(_) => {
                std::thread::sleep(Duration::from_millis(2));
                continue;
            }
        };
        for &byte in &buf[..n] {
            let (out, delay) = {
                let mut state = lock(&state);
                let Some(reply) = state.core.rx(byte, millis(start)) else { continue };
                let faults = &mut state.faults;
                let delay = faults.delay_next.take();
                let out = if std::mem::take(&mut faults.drop_next) {
                    None
                } else {
                    let mut out = std::mem::take(&mut faults.garbage);
                    out.extend_from_slice(&reply);
                    Some(out)
                };
                if out.is_some() {
                    state.replies += 1;
                }
                (out, delay)
            };
            if let Some(delay) = delay {
                std::thread::sleep(delay);
            }
            if let Some(out) = out {
                let _ = port.master.write_all(&out);
                let _ = port.master.flush();
            }
        }
    }
}
