//! The serial IR LED driver against the emulated board: the firmware's real C core on a real
//! pseudo-terminal (`ir_leds_emulator`), with the faults of a USB serial link.
//!
//! Every faulty call is also timed against the functional bound: a fault is recovered
//! or a typed error within 1 s.

use std::io::{Read, Write};
use std::time::{Duration, Instant};

use devices::serial::frame::{Decoder, Frame};
use devices::serial::{PROTOCOL_VERSION, SerialLeds};
use devices::{DeviceError, IrLeds};
use ir_leds_emulator::Emulator;

const BOUND: Duration = Duration::from_secs(1);

fn board() -> (Emulator, SerialLeds) {
    let emulator = Emulator::new(4).expect("emulator");
    let leds = SerialLeds::open(emulator.path(), 115_200).expect("open the emulated board");
    (emulator, leds)
}

/// Runs `f`, asserting it returns within the 1 s bound.
fn within_bound<T>(what: &str, f: impl FnOnce() -> T) -> T {
    let start = Instant::now();
    let out = f();
    let elapsed = start.elapsed();
    assert!(elapsed < BOUND, "{what} took {elapsed:?}");
    out
}

/// Waits (up to `limit`) for the emulator's levels to become `want`; returns how long it took.
fn wait_for_levels(emulator: &Emulator, want: &[u8], limit: Duration) -> Option<Duration> {
    let start = Instant::now();
    while start.elapsed() < limit {
        if emulator.levels() == want {
            return Some(start.elapsed());
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    None
}

#[test]
fn hello_and_describe() {
    let (_emulator, leds) = board();
    assert_eq!(leds.bars(), 4);
    let info = leds.info();
    assert_eq!((info.protocol, info.firmware, info.bars), (PROTOCOL_VERSION, (1, 0), 4));
    assert_eq!(info.watchdog, Duration::from_millis(1000));
    let text = leds.describe();
    for part in ["serial:", "firmware 1.0", "protocol 1", "4 bars", "watchdog 1000 ms"] {
        assert!(text.contains(part), "{text:?} lacks {part:?}");
    }
}

#[test]
fn set_all_and_state_match_the_pwm() {
    let (emulator, mut leds) = board();
    leds.all(30).unwrap();
    assert_eq!(emulator.levels(), vec![30; 4]);
    leds.set(1, 200).unwrap();
    leds.set(3, 0).unwrap();
    assert_eq!(emulator.levels(), vec![30, 200, 30, 0]);
    assert_eq!(leds.state().unwrap(), emulator.levels());
}

#[test]
fn garbage_before_a_reply_is_skipped() {
    let (emulator, mut leds) = board();
    // Noise, a start byte with a bad length, a fake start announcing 32 bytes, a bad CRC frame.
    emulator.inject_garbage(&[0x00, 0x13, 0xA5, 0xFF, 0xA5, 0x20, 0x55, 0xA5, 0x02, 0x01, 0x85, 0x00]);
    within_bound("set after garbage", || leds.set(0, 77)).unwrap();
    assert_eq!(emulator.levels()[0], 77);
    assert!(leds.stats().skipped_bytes >= 12, "{:?}", leds.stats());
    assert_eq!(within_bound("state", || leds.state()).unwrap(), emulator.levels());
}

#[test]
fn a_lost_ack_is_recovered_by_a_retry() {
    let (emulator, mut leds) = board();
    emulator.drop_next_reply();
    within_bound("set with a lost ack", || leds.set(2, 9)).unwrap();
    assert_eq!(emulator.levels(), vec![0, 0, 9, 0]);
    assert!(leds.stats().retries >= 1, "{:?}", leds.stats());
}

#[test]
fn a_late_ack_is_discarded_and_the_right_reply_taken() {
    let (emulator, mut leds) = board();
    leds.all(5).unwrap();
    // Longer than one try: the driver resends; the board then answers the first and the resent
    // request, and the second ack is still on the wire when the next call starts.
    emulator.delay_next_reply(Duration::from_millis(150));
    within_bound("set with a late ack", || leds.set(1, 50)).unwrap();
    std::thread::sleep(Duration::from_millis(30));
    let state = within_bound("state after a late ack", || leds.state()).unwrap();
    assert_eq!(state, vec![5, 50, 5, 5]);
    assert_eq!(state, emulator.levels());
    let stats = leds.stats();
    assert!(stats.retries >= 1 && stats.stale_replies >= 1, "{stats:?}");
}

#[test]
fn a_board_gone_is_a_typed_error_and_comes_back_with_its_levels() {
    let (emulator, mut leds) = board();
    leds.all(40).unwrap();
    leds.set(3, 200).unwrap();
    emulator.unplug().unwrap();
    let err = within_bound("set on an unplugged board", || leds.set(0, 1)).unwrap_err();
    assert!(matches!(err, DeviceError::Gone { .. }), "{err}");
    let text = err.to_string();
    assert!(text.contains("serial:") && text.contains("reopens"), "{text}");
    // Still unplugged: the reopen fails, again a Gone, again quickly.
    let err = within_bound("state on an unplugged board", || leds.state()).unwrap_err();
    assert!(matches!(err, DeviceError::Gone { .. }), "{err}");

    emulator.replug().unwrap();
    assert_eq!(emulator.levels(), vec![0; 4], "a replugged board starts dark");
    within_bound("set after replug", || leds.set(0, 10)).unwrap();
    assert_eq!(emulator.levels(), vec![10, 40, 40, 200], "levels restored");
    assert_eq!(leds.state().unwrap(), emulator.levels());
    assert_eq!(leds.stats().reconnects, 1);
}

#[test]
fn a_wrong_protocol_version_is_refused() {
    let emulator = Emulator::new(4).unwrap();
    emulator.set_version(PROTOCOL_VERSION + 1);
    let err = within_bound("open with a wrong version", || SerialLeds::open(emulator.path(), 115_200)).err().unwrap();
    match err {
        DeviceError::Version { found, expected, .. } => assert_eq!((found, expected), (PROTOCOL_VERSION + 1, 1)),
        other => panic!("not a Version error: {other}"),
    }
}

#[test]
fn a_missing_port_is_an_open_error() {
    let dir = tempfile::tempdir().unwrap();
    let err = SerialLeds::open(&dir.path().join("ttyNONE"), 115_200).err().unwrap();
    assert!(matches!(err, DeviceError::Open { .. }), "{err}");
}

/// A raw port on the emulator, bypassing the driver (no keepalive).
struct Raw {
    port: Box<dyn serialport::SerialPort>,
    decoder: Decoder,
}

impl Raw {
    fn open(emulator: &Emulator) -> Raw {
        let port = serialport::new(emulator.path().to_string_lossy(), 115_200)
            .timeout(Duration::from_millis(100))
            .open()
            .expect("open the emulator's port raw");
        Raw { port, decoder: Decoder::new() }
    }

    fn request(&mut self, seq: u8, cmd: u8, args: &[u8]) -> Frame {
        let bytes = Frame { seq, cmd, args: args.to_vec() }.encode().expect("a short frame");
        self.port.write_all(&bytes).expect("write a raw request");
        let start = Instant::now();
        let mut buf = [0u8; 64];
        while start.elapsed() < BOUND {
            if let Some(frame) = self.decoder.next_frame() {
                return frame;
            }
            if let Ok(n) = self.port.read(&mut buf) {
                self.decoder.push(&buf[..n]);
            }
        }
        panic!("no reply to 0x{cmd:02X}");
    }
}

#[test]
fn a_bar_out_of_range_is_an_invalid_value() {
    let (emulator, mut leds) = board();
    let err = within_bound("set bar 4", || leds.set(4, 1)).unwrap_err();
    assert!(matches!(&err, DeviceError::InvalidValue { field, .. } if field == "bar"), "{err}");
    assert_eq!(emulator.levels(), vec![0; 4]);
    drop(leds);
    // The board checks too: its NAK (code 2, bad bar) for a request the driver would not send.
    let mut raw = Raw::open(&emulator);
    let reply = raw.request(7, 0x02, &[9, 1]);
    assert_eq!(reply, Frame { seq: 7, cmd: 0x7F, args: vec![2, 0x02] });
}

#[test]
fn the_watchdog_turns_the_bars_off_when_the_host_goes_silent() {
    let emulator = Emulator::new(4).unwrap();
    let mut raw = Raw::open(&emulator);
    assert_eq!(raw.request(1, 0x03, &[200]).cmd, 0x83);
    assert_eq!(emulator.levels(), vec![200; 4]);
    // No keepalive: the board must go dark after its 1000 ms watchdog.
    let start = Instant::now();
    let dark = wait_for_levels(&emulator, &[0; 4], Duration::from_secs(2)).expect("the watchdog never tripped");
    let after = start.elapsed();
    assert!(after >= Duration::from_millis(900), "dark after {after:?} ({dark:?}), before the watchdog period");
}

#[test]
fn the_keepalive_keeps_an_idle_board_lit() {
    let (emulator, mut leds) = board();
    leds.all(100).unwrap();
    std::thread::sleep(Duration::from_millis(1600));
    assert_eq!(emulator.levels(), vec![100; 4], "the watchdog tripped despite the keepalive");
}

#[test]
fn dropping_the_driver_turns_the_bars_off() {
    let (emulator, mut leds) = board();
    leds.all(60).unwrap();
    within_bound("drop", || drop(leds));
    assert_eq!(emulator.levels(), vec![0; 4]);
}

#[test]
fn a_round_trip_is_timed() {
    let (_emulator, mut leds) = board();
    let rtt = leds.round_trip().unwrap();
    assert!(rtt < BOUND, "{rtt:?}");
}

#[test]
fn listing_ports_does_not_fail() {
    let _ = devices::serial::list_ports();
}
