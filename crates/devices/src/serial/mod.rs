//! The IR LED board on a serial port (feature `serial`): the host side of
//! `docs/ir-leds-protocol.md`, talking to the firmware in `firmware/ir-leds`.
//!
//! What: [`SerialLeds`] opens the port, says HELLO (checking the protocol version) and then
//! implements [`IrLeds`] with one request/ack transaction per call; [`list_ports`] lists the
//! serial ports for a `devices` listing.
//!
//! Why it is built this way (the board is a USB serial microcontroller beside the plate, and the
//! touch loop must never hang on it):
//! - every transaction is tried [`TRIES`] times with a per-try timeout of [`TRY_TIMEOUT`]
//!   (resending the same SEQ; the board's commands are idempotent), and a whole call is bounded
//!   by [`CALL_BUDGET`], so a fault is either recovered or a typed error well within a second;
//! - replies are matched by SEQ, so a late ack of an earlier try or call is discarded;
//! - a port that errors or hangs up (unplugged) is a [`DeviceError::Gone`]; the next call
//!   reopens the same path, says HELLO again and restores the levels, so a replugged board
//!   comes back on its own;
//! - the board turns its bars off when it hears nothing for its watchdog period (a crashed
//!   host must not leave the IR on), so a keepalive thread sends PING when the link has been
//!   idle for a third of that period; dropping a [`SerialLeds`] stops it and turns the bars off.
//!
//! The driver does not rely on the board resetting when the port opens (DTR): it says HELLO
//! after opening, and retries it for up to [`OPEN_HELLO_FOR`] so a board that does reset (an
//! Uno's bootloader takes about 1.5 s) still answers.

pub mod frame;

use std::io::{ErrorKind, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, RecvTimeoutError, Sender};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use serialport::{ClearBuffer, SerialPort};

use self::frame::{Decoder, Frame};
use crate::{DeviceError, IrLeds, Result, check_bar};

/// The protocol version this driver speaks.
pub const PROTOCOL_VERSION: u8 = 1;
/// How long one try of a transaction waits for its reply.
pub const TRY_TIMEOUT: Duration = Duration::from_millis(100);
/// How often a transaction is tried before it is a [`DeviceError::Timeout`].
pub const TRIES: u32 = 3;
/// The most one call (reconnection and level restore included) spends on the wire.
pub const CALL_BUDGET: Duration = Duration::from_millis(600);
/// How long [`SerialLeds::open`] keeps saying HELLO (a board may be in its bootloader).
pub const OPEN_HELLO_FOR: Duration = Duration::from_secs(2);

/// Request commands (an ack carries `cmd | ACK`).
mod cmd {
    pub const HELLO: u8 = 0x01;
    pub const SET: u8 = 0x02;
    pub const ALL: u8 = 0x03;
    pub const GET: u8 = 0x04;
    pub const PING: u8 = 0x05;
    pub const ACK: u8 = 0x80;
    pub const NAK: u8 = 0x7F;
}

/// NAK codes.
mod nak {
    pub const UNKNOWN_CMD: u8 = 1;
    pub const BAD_BAR: u8 = 2;
    pub const BAD_LEN: u8 = 3;
}

/// What the board said in HELLO.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BoardInfo {
    /// Its protocol version.
    pub protocol: u8,
    /// Firmware version (major, minor).
    pub firmware: (u8, u8),
    /// How many bars it drives.
    pub bars: u8,
    /// Its watchdog: all bars off after this long without a valid frame.
    pub watchdog: Duration,
}

/// Counters of the link's faults, for diagnostics and tests.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LinkStats {
    /// Transactions done.
    pub transactions: u64,
    /// Tries that timed out and were resent.
    pub retries: u64,
    /// Valid replies discarded for another SEQ (late acks).
    pub stale_replies: u64,
    /// Bytes skipped as noise or broken frames.
    pub skipped_bytes: u64,
    /// Times the port was reopened after it went away.
    pub reconnects: u64,
}

/// The port and the protocol state, shared with the keepalive thread.
struct Link {
    device: String,
    path: PathBuf,
    baud: u32,
    port: Option<Box<dyn SerialPort>>,
    /// HELLO answered on this port (false after reopening until it is).
    verified: bool,
    decoder: Decoder,
    seq: u8,
    last_io: Instant,
    info: BoardInfo,
    /// The levels last set, restored after a reconnection.
    wanted: Vec<u8>,
    stats: LinkStats,
}

/// The IR LED board; see the [module docs](self).
pub struct SerialLeds {
    link: Arc<Mutex<Link>>,
    info: BoardInfo,
    device: String,
    keepalive: Option<(Sender<()>, JoinHandle<()>)>,
}

fn lock(link: &Mutex<Link>) -> MutexGuard<'_, Link> {
    link.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

fn open_port(path: &Path, baud: u32) -> std::result::Result<Box<dyn SerialPort>, serialport::Error> {
    let port = serialport::new(path.to_string_lossy(), baud).timeout(TRY_TIMEOUT).open()?;
    // Whatever was waiting (a bootloader's noise, a previous session's replies) is stale.
    let _ = port.clear(ClearBuffer::All);
    Ok(port)
}

impl SerialLeds {
    /// Open the board on `path` at `baud` (the firmware uses 115200), say HELLO (for up to
    /// [`OPEN_HELLO_FOR`]) and check its protocol version.
    pub fn open(path: &Path, baud: u32) -> Result<SerialLeds> {
        let device = format!("serial:{}", path.display());
        let port = open_port(path, baud).map_err(|e| DeviceError::Open {
            device: device.clone(),
            reason: e.to_string(),
            fix: format!(
                "check that the board is plugged in and {} exists (see `devices` for the ports; on Linux, \
                 membership of the dialout group)",
                path.display()
            ),
        })?;
        let mut link = Link {
            device: device.clone(),
            path: path.to_path_buf(),
            baud,
            port: Some(port),
            verified: false,
            decoder: Decoder::new(),
            seq: initial_seq(),
            last_io: Instant::now(),
            info: BoardInfo { protocol: 0, firmware: (0, 0), bars: 0, watchdog: Duration::ZERO },
            wanted: Vec::new(),
            stats: LinkStats::default(),
        };
        let start = Instant::now();
        let info = loop {
            match link.hello(Instant::now() + CALL_BUDGET) {
                Ok(info) => break info,
                Err(DeviceError::Timeout { .. }) if start.elapsed() < OPEN_HELLO_FOR => continue,
                Err(DeviceError::Timeout { .. }) => {
                    return Err(DeviceError::Open {
                        device,
                        reason: format!("no answer to HELLO within {} ms", OPEN_HELLO_FOR.as_millis()),
                        fix: "check that the board runs the firmware of firmware/ir-leds (make -C firmware/ir-leds \
                              flash) and that the baud rate is 115200"
                            .into(),
                    });
                }
                Err(DeviceError::Gone { reason, .. }) => {
                    return Err(DeviceError::Open {
                        device,
                        reason,
                        fix: "check the USB cable and open it again".into(),
                    });
                }
                Err(e) => return Err(e),
            }
        };
        link.info = info;
        link.wanted = vec![0; usize::from(info.bars)];
        link.verified = true;
        let link = Arc::new(Mutex::new(link));
        let keepalive = spawn_keepalive(Arc::clone(&link), info.watchdog / 3);
        Ok(SerialLeds { link, info, device, keepalive })
    }

    /// What the board said in HELLO when it was opened.
    pub fn info(&self) -> BoardInfo {
        self.info
    }

    /// The link's fault counters so far.
    pub fn stats(&self) -> LinkStats {
        let link = lock(&self.link);
        LinkStats { skipped_bytes: link.decoder.skipped(), ..link.stats }
    }

    /// One PING, timed: the round trip for the hardware-in-the-loop check.
    pub fn round_trip(&mut self) -> Result<Duration> {
        let mut link = lock(&self.link);
        let deadline = Instant::now() + CALL_BUDGET;
        link.ensure(deadline)?;
        let start = Instant::now();
        link.transact(cmd::PING, &[], deadline)?;
        Ok(start.elapsed())
    }

    fn call(&mut self, command: u8, args: &[u8]) -> Result<Frame> {
        let mut link = lock(&self.link);
        let deadline = Instant::now() + CALL_BUDGET;
        link.ensure(deadline)?;
        link.transact(command, args, deadline)
    }
}

/// A first SEQ that differs between runs, so a restarted host is unlikely to reuse the SEQ of
/// a reply still on the wire.
fn initial_seq() -> u8 {
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.subsec_nanos());
    (nanos ^ std::process::id()) as u8
}

impl Link {
    fn gone(&mut self, reason: String) -> DeviceError {
        self.port = None;
        self.verified = false;
        DeviceError::Gone {
            device: self.device.clone(),
            reason,
            fix: format!(
                "check the board's USB cable and power; the next call reopens {} and restores the levels",
                self.path.display()
            ),
        }
    }

    /// Reopen the port if it went away, and say HELLO and restore the levels if the board has
    /// not answered on this port yet.
    fn ensure(&mut self, deadline: Instant) -> Result<()> {
        if self.port.is_none() {
            match open_port(&self.path, self.baud) {
                Ok(port) => {
                    self.port = Some(port);
                    self.decoder.clear();
                    self.stats.reconnects += 1;
                }
                Err(e) => return Err(self.gone(format!("cannot reopen it: {e}"))),
            }
        }
        if !self.verified {
            // The port stays open if the board does not answer yet (it may be in its
            // bootloader after the reopen reset it): the next call asks again.
            let info = self.hello(deadline)?;
            if info.bars != self.info.bars {
                return Err(DeviceError::Protocol {
                    device: self.device.clone(),
                    reason: format!("the board now drives {} bars, it drove {} when opened", info.bars, self.info.bars),
                });
            }
            self.verified = true;
            let wanted = self.wanted.clone();
            match wanted.first() {
                Some(&level) if wanted.iter().all(|&l| l == level) => {
                    self.transact(cmd::ALL, &[level], deadline)?;
                }
                _ => {
                    for (bar, &level) in wanted.iter().enumerate() {
                        self.transact(cmd::SET, &[bar as u8, level], deadline)?;
                    }
                }
            }
        }
        Ok(())
    }

    fn hello(&mut self, deadline: Instant) -> Result<BoardInfo> {
        let reply = self.transact(cmd::HELLO, &[], deadline)?;
        let [protocol, major, minor, bars, wd_lo, wd_hi, ..] = reply.args[..] else {
            if let Some(&found) = reply.args.first().filter(|&&v| v != PROTOCOL_VERSION) {
                return Err(DeviceError::Version { device: self.device.clone(), found, expected: PROTOCOL_VERSION });
            }
            return Err(self.protocol(format!("HELLO ack has {} bytes of arguments, not 6", reply.args.len())));
        };
        if protocol != PROTOCOL_VERSION {
            return Err(DeviceError::Version {
                device: self.device.clone(),
                found: protocol,
                expected: PROTOCOL_VERSION,
            });
        }
        if bars == 0 || usize::from(bars) > frame::MAX_ARGS {
            return Err(self.protocol(format!("the board says it drives {bars} bars")));
        }
        let watchdog = Duration::from_millis(u64::from(u16::from_le_bytes([wd_lo, wd_hi])));
        Ok(BoardInfo { protocol, firmware: (major, minor), bars, watchdog })
    }

    fn protocol(&self, reason: String) -> DeviceError {
        DeviceError::Protocol { device: self.device.clone(), reason }
    }

    /// One request and its ack: up to [`TRIES`] tries of [`TRY_TIMEOUT`], all before
    /// `deadline`. A NAK is an error; replies for another SEQ are discarded.
    fn transact(&mut self, command: u8, args: &[u8], deadline: Instant) -> Result<Frame> {
        self.seq = self.seq.wrapping_add(1);
        let seq = self.seq;
        let request = Frame { seq, cmd: command, args: args.to_vec() }
            .encode()
            .ok_or_else(|| self.protocol(format!("a request with {} arguments does not fit a frame", args.len())))?;
        self.stats.transactions += 1;
        let mut buf = [0u8; 64];
        for attempt in 0..TRIES {
            if Instant::now() >= deadline {
                break;
            }
            if attempt > 0 {
                self.stats.retries += 1;
            }
            let Some(port) = self.port.as_mut() else {
                return Err(self.gone("the port is closed".into()));
            };
            if let Err(e) = port.write_all(&request).and_then(|()| port.flush()) {
                return Err(self.gone(format!("writing failed: {e}")));
            }
            let try_end = (Instant::now() + TRY_TIMEOUT).min(deadline);
            loop {
                while let Some(reply) = self.decoder.next_frame() {
                    if reply.seq != seq {
                        self.stats.stale_replies += 1;
                        continue;
                    }
                    self.last_io = Instant::now();
                    if reply.cmd == command | cmd::ACK {
                        return Ok(reply);
                    }
                    if reply.cmd == cmd::NAK {
                        return Err(self.nak(command, args, &reply.args));
                    }
                    return Err(
                        self.protocol(format!("reply 0x{:02X} to request 0x{command:02X} (SEQ {seq})", reply.cmd))
                    );
                }
                let now = Instant::now();
                if now >= try_end {
                    break;
                }
                let Some(port) = self.port.as_mut() else {
                    return Err(self.gone("the port is closed".into()));
                };
                if let Err(e) = port.set_timeout(try_end - now) {
                    return Err(self.gone(format!("cannot set its timeout: {e}")));
                }
                match port.read(&mut buf) {
                    Ok(0) => return Err(self.gone("end of file (hung up)".into())),
                    Ok(n) => self.decoder.push(&buf[..n]),
                    Err(e)
                        if matches!(e.kind(), ErrorKind::TimedOut | ErrorKind::Interrupted | ErrorKind::WouldBlock) => {
                    }
                    Err(e) => return Err(self.gone(format!("reading failed: {e}"))),
                }
            }
        }
        Err(DeviceError::Timeout {
            device: self.device.clone(),
            action: format!("waiting for the ack of request 0x{command:02X} (SEQ {seq}, {TRIES} tries)"),
            waited_ms: TRY_TIMEOUT.as_millis() as u64 * u64::from(TRIES),
            fix: "check the board's power and that it runs the firmware of firmware/ir-leds".into(),
        })
    }

    fn nak(&self, command: u8, args: &[u8], nak_args: &[u8]) -> DeviceError {
        match nak_args.first().copied() {
            Some(nak::BAD_BAR) => DeviceError::InvalidValue {
                device: self.device.clone(),
                field: "bar".into(),
                value: args.first().map_or_else(String::new, |b| b.to_string()),
                fix: format!("the board drives bars 0..{} (it answered NAK)", self.info.bars.saturating_sub(1)),
            },
            Some(nak::UNKNOWN_CMD) => self.protocol(format!(
                "the board does not know command 0x{command:02X}; flash the firmware from this release"
            )),
            Some(nak::BAD_LEN) => self.protocol(format!(
                "the board rejected the length of request 0x{command:02X} ({} arguments)",
                args.len()
            )),
            code => self.protocol(format!("NAK with code {code:?} to request 0x{command:02X}")),
        }
    }
}

/// The keepalive: PING when the link has been idle for `period`, until the sender is dropped.
fn spawn_keepalive(link: Arc<Mutex<Link>>, period: Duration) -> Option<(Sender<()>, JoinHandle<()>)> {
    if period.is_zero() {
        return None;
    }
    let (stop, stopped) = mpsc::channel::<()>();
    let thread = std::thread::Builder::new()
        .name("ir-leds-keepalive".into())
        .spawn(move || {
            let wake = (period / 4).max(Duration::from_millis(5));
            loop {
                match stopped.recv_timeout(wake) {
                    Err(RecvTimeoutError::Timeout) => {}
                    Ok(()) | Err(RecvTimeoutError::Disconnected) => return,
                }
                let mut link = lock(&link);
                if link.port.is_some() && link.verified && link.last_io.elapsed() >= period {
                    // Errors (a gone port) are the next call's to report.
                    let deadline = Instant::now() + TRY_TIMEOUT * TRIES;
                    let _ = link.transact(cmd::PING, &[], deadline);
                    link.last_io = Instant::now();
                }
            }
        })
        .ok()?;
    Some((stop, thread))
}

impl Drop for SerialLeds {
    fn drop(&mut self) {
        if let Some((stop, thread)) = self.keepalive.take() {
            drop(stop);
            let _ = thread.join();
        }
        // Best effort: the bars off (the board's watchdog does it anyway if this fails).
        let mut link = lock(&self.link);
        if link.port.is_some() && link.verified {
            let deadline = Instant::now() + TRY_TIMEOUT * TRIES;
            let _ = link.transact(cmd::ALL, &[0], deadline);
        }
    }
}

impl IrLeds for SerialLeds {
    fn describe(&self) -> String {
        let i = self.info;
        format!(
            "{}: IR LED board, firmware {}.{}, protocol {}, {} bars, watchdog {} ms",
            self.device,
            i.firmware.0,
            i.firmware.1,
            i.protocol,
            i.bars,
            i.watchdog.as_millis()
        )
    }

    fn bars(&self) -> usize {
        usize::from(self.info.bars)
    }

    fn set(&mut self, bar: usize, level: u8) -> Result<()> {
        check_bar(&self.device, bar, self.bars())?;
        let reply = self.call(cmd::SET, &[bar as u8, level])?;
        if reply.args != [bar as u8, level] {
            return Err(lock(&self.link).protocol(format!("SET ack {:?} for bar {bar} level {level}", reply.args)));
        }
        if let Some(wanted) = lock(&self.link).wanted.get_mut(bar) {
            *wanted = level;
        }
        Ok(())
    }

    fn all(&mut self, level: u8) -> Result<()> {
        let reply = self.call(cmd::ALL, &[level])?;
        if reply.args != [level] {
            return Err(lock(&self.link).protocol(format!("ALL ack {:?} for level {level}", reply.args)));
        }
        lock(&self.link).wanted.fill(level);
        Ok(())
    }

    fn state(&mut self) -> Result<Vec<u8>> {
        let reply = self.call(cmd::GET, &[])?;
        if reply.args.len() != self.bars() {
            return Err(lock(&self.link).protocol(format!(
                "GET ack has {} levels for {} bars",
                reply.args.len(),
                self.bars()
            )));
        }
        Ok(reply.args)
    }
}

/// The serial ports of this machine (names to put in the rig file's `serial:` backend); empty
/// when they cannot be listed.
pub fn list_ports() -> Vec<String> {
    serialport::available_ports().map(|ports| ports.into_iter().map(|p| p.port_name).collect()).unwrap_or_default()
}
