//! Safe bindings to the firmware's protocol core (`firmware/ir-leds/core/ir_leds_core.c`),
//! compiled for the host by `build.rs`.
//!
//! The C struct is held as opaque, 8-byte aligned storage of `irl_sizeof()` bytes and reached
//! only through the core's functions, so no Rust mirror of its layout can drift from the C one.

use std::ffi::{c_int, c_void};

/// The longest frame the protocol has: start, length, 32 payload bytes, CRC.
pub const MAX_FRAME: usize = 35;
/// The protocol version the core reports in HELLO.
pub const PROTOCOL_VERSION: u8 = 1;
/// The most bars a board may drive.
pub const MAX_BARS: u8 = 16;

mod ffi {
    use std::ffi::{c_int, c_void};

    unsafe extern "C" {
        pub fn irl_crc8(data: *const u8, n: usize) -> u8;
        pub fn irl_init(s: *mut c_void, bars: u8, watchdog_ms: u16, now_ms: u32);
        pub fn irl_rx(s: *mut c_void, byte: u8, now_ms: u32, reply: *mut u8, cap: usize) -> usize;
        pub fn irl_tick(s: *mut c_void, now_ms: u32) -> c_int;
        pub fn irl_level(s: *const c_void, bar: u8) -> u8;
        pub fn irl_sizeof() -> usize;
        pub fn irl_set_version(s: *mut c_void, version: u8);
    }
}

/// CRC-8 (polynomial 0x07, init 0x00) as the firmware computes it.
pub fn crc8(data: &[u8]) -> u8 {
    // SAFETY: the core reads exactly `data.len()` bytes from a valid slice.
    unsafe { ffi::irl_crc8(data.as_ptr(), data.len()) }
}

/// One board's protocol state: the firmware's `struct irl`.
pub struct Core {
    mem: Box<[u64]>,
    bars: u8,
}

impl Core {
    /// A board with `bars` bars (clamped to 1..=[`MAX_BARS`]) and a watchdog of `watchdog_ms`
    /// (0: the firmware's default, 1000 ms), started at time `now_ms`.
    pub fn new(bars: u8, watchdog_ms: u16, now_ms: u32) -> Core {
        // SAFETY: a pure function of the C build.
        let size = unsafe { ffi::irl_sizeof() };
        let mut core = Core { mem: vec![0u64; size.div_ceil(8)].into_boxed_slice(), bars: bars.clamp(1, MAX_BARS) };
        // SAFETY: `mem` holds at least sizeof(struct irl) bytes, aligned to 8 (the struct's
        // alignment is at most 4), and is exclusively borrowed.
        unsafe { ffi::irl_init(core.ptr(), bars, watchdog_ms, now_ms) };
        core
    }

    fn ptr(&mut self) -> *mut c_void {
        self.mem.as_mut_ptr().cast()
    }

    /// Feed one received byte at time `now_ms`; the reply frame when it completed a request.
    pub fn rx(&mut self, byte: u8, now_ms: u32) -> Option<Vec<u8>> {
        let mut reply = [0u8; MAX_FRAME];
        // SAFETY: the state is valid (see `new`) and the core writes at most `cap` bytes.
        let n = unsafe { ffi::irl_rx(self.ptr(), byte, now_ms, reply.as_mut_ptr(), reply.len()) };
        (n > 0).then(|| reply[..n.min(MAX_FRAME)].to_vec())
    }

    /// Run the watchdog at time `now_ms`; true when it has just turned the bars off.
    pub fn tick(&mut self, now_ms: u32) -> bool {
        // SAFETY: the state is valid (see `new`).
        let tripped: c_int = unsafe { ffi::irl_tick(self.ptr(), now_ms) };
        tripped != 0
    }

    /// How many bars it drives.
    pub fn bars(&self) -> u8 {
        self.bars
    }

    /// The PWM levels now, one per bar.
    pub fn levels(&self) -> Vec<u8> {
        let ptr: *const c_void = self.mem.as_ptr().cast();
        // SAFETY: the state is valid (see `new`); the core only reads it.
        (0..self.bars).map(|bar| unsafe { ffi::irl_level(ptr, bar) }).collect()
    }

    /// Make HELLO report `version` instead of [`PROTOCOL_VERSION`].
    pub fn set_version(&mut self, version: u8) {
        // SAFETY: the state is valid (see `new`).
        unsafe { ffi::irl_set_version(self.ptr(), version) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn request(seq: u8, cmd: u8, args: &[u8]) -> Vec<u8> {
        let mut f = vec![0xA5, (2 + args.len()) as u8, seq, cmd];
        f.extend_from_slice(args);
        f.push(crc8(&f[1..]));
        f
    }

    fn feed(core: &mut Core, bytes: &[u8], now: u32) -> Vec<Vec<u8>> {
        bytes.iter().filter_map(|&b| core.rx(b, now)).collect()
    }

    #[test]
    fn crc_of_the_check_string() {
        // CRC-8/SMBUS (poly 0x07, init 0): check value of "123456789".
        assert_eq!(crc8(b"123456789"), 0xF4);
    }

    #[test]
    fn hello_set_get_and_nak() {
        let mut core = Core::new(4, 0, 0);
        let hello = feed(&mut core, &request(7, 0x01, &[]), 1);
        assert_eq!(hello, vec![request(7, 0x81, &[1, 1, 0, 4, 0xE8, 0x03])]);
        assert_eq!(feed(&mut core, &request(8, 0x02, &[2, 200]), 2), vec![request(8, 0x82, &[2, 200])]);
        assert_eq!(core.levels(), vec![0, 0, 200, 0]);
        assert_eq!(feed(&mut core, &request(9, 0x04, &[]), 3), vec![request(9, 0x84, &[0, 0, 200, 0])]);
        assert_eq!(feed(&mut core, &request(10, 0x02, &[4, 1]), 4), vec![request(10, 0x7F, &[2, 0x02])]);
        assert_eq!(feed(&mut core, &request(11, 0x42, &[]), 5), vec![request(11, 0x7F, &[1, 0x42])]);
        assert_eq!(feed(&mut core, &request(12, 0x03, &[1, 2]), 6), vec![request(12, 0x7F, &[3, 0x03])]);
    }

    #[test]
    fn garbage_and_a_fake_start_are_skipped() {
        let mut core = Core::new(4, 0, 0);
        let mut bytes = vec![0x00, 0xFF, 0xA5, 0x20, 0x13];
        bytes.extend(request(1, 0x03, &[9]));
        // The fake start (length 32) swallows the request until its CRC fails; the parser then
        // hunts again from the byte after it and finds the real frame.
        bytes.extend(std::iter::repeat_n(0u8, 40));
        let replies = feed(&mut core, &bytes, 1);
        assert_eq!(replies, vec![request(1, 0x83, &[9])]);
        assert_eq!(core.levels(), vec![9; 4]);
    }

    #[test]
    fn watchdog_turns_the_bars_off() {
        let mut core = Core::new(2, 100, 0);
        feed(&mut core, &request(1, 0x03, &[50]), 10);
        assert!(!core.tick(109));
        assert_eq!(core.levels(), vec![50, 50]);
        assert!(core.tick(110));
        assert_eq!(core.levels(), vec![0, 0]);
        assert!(!core.tick(500));
    }
}
