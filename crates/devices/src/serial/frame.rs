//! The IR LED board's framing (`docs/ir-leds-protocol.md`): `0xA5 LEN SEQ CMD args… CRC`, with
//! CRC-8 (polynomial 0x07, init 0x00) over LEN and the payload.
//!
//! [`Decoder`] takes bytes as they come from the port (frames split across reads, noise,
//! false start bytes) and yields the valid frames in order; everything else is skipped and
//! counted. It never panics on any input.

/// The start byte of every frame.
pub const START: u8 = 0xA5;
/// The shortest payload (SEQ and CMD).
pub const MIN_LEN: usize = 2;
/// The longest payload.
pub const MAX_LEN: usize = 32;
/// The most argument bytes a frame carries.
pub const MAX_ARGS: usize = MAX_LEN - 2;

/// CRC-8, polynomial 0x07, init 0x00, no reflection, no final xor (CRC-8/SMBUS).
pub fn crc8(data: &[u8]) -> u8 {
    data.iter()
        .fold(0u8, |crc, &byte| (0..8).fold(crc ^ byte, |c, _| if c & 0x80 != 0 { (c << 1) ^ 0x07 } else { c << 1 }))
}

/// One frame's payload.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Frame {
    /// The sequence number: a reply carries its request's.
    pub seq: u8,
    /// The command (a reply: the request's with bit 7 set, or NAK).
    pub cmd: u8,
    /// The arguments (at most [`MAX_ARGS`]).
    pub args: Vec<u8>,
}

impl Frame {
    /// The frame on the wire; `None` when it has more than [`MAX_ARGS`] arguments.
    pub fn encode(&self) -> Option<Vec<u8>> {
        if self.args.len() > MAX_ARGS {
            return None;
        }
        let mut out = Vec::with_capacity(self.args.len() + 5);
        out.extend_from_slice(&[START, (self.args.len() + 2) as u8, self.seq, self.cmd]);
        out.extend_from_slice(&self.args);
        out.push(crc8(&out[1..]));
        Some(out)
    }
}

/// What a candidate frame at the front of the buffer is.
enum Candidate {
    /// A valid frame of this many bytes.
    Valid(usize),
    /// It may become valid when more bytes arrive.
    Incomplete,
    /// Not a frame (bad length or CRC).
    Invalid,
}

fn candidate(buf: &[u8]) -> Candidate {
    match buf {
        [] | [_] => Candidate::Incomplete,
        [start, len, ..] => {
            let len = usize::from(*len);
            if *start != START || !(MIN_LEN..=MAX_LEN).contains(&len) {
                Candidate::Invalid
            } else if buf.len() < len + 3 {
                Candidate::Incomplete
            } else if crc8(&buf[1..len + 2]) == buf[len + 2] {
                Candidate::Valid(len + 3)
            } else {
                Candidate::Invalid
            }
        }
    }
}

/// A stream decoder: push bytes, take frames.
#[derive(Debug, Default)]
pub struct Decoder {
    buf: Vec<u8>,
    skipped: u64,
}

impl Decoder {
    /// An empty decoder.
    pub fn new() -> Decoder {
        Decoder::default()
    }

    /// Append bytes read from the port.
    pub fn push(&mut self, bytes: &[u8]) {
        self.buf.extend_from_slice(bytes);
    }

    /// Forget what is buffered (after reopening the port).
    pub fn clear(&mut self) {
        self.buf.clear();
    }

    /// Bytes skipped so far as noise or parts of invalid frames.
    pub fn skipped(&self) -> u64 {
        self.skipped
    }

    fn skip(&mut self, n: usize) {
        let n = n.min(self.buf.len());
        self.buf.drain(..n);
        self.skipped += n as u64;
    }

    /// The next valid frame, if the buffer holds one.
    ///
    /// Hunting: bytes before a start byte are skipped; a start byte whose length or CRC is bad
    /// is skipped alone and the hunt resumes at the next byte, so a real frame that a false
    /// start swallowed is still found. A frame still incomplete is waited for, unless a
    /// complete valid frame starts at a later start byte: then the incomplete one was noise.
    pub fn next_frame(&mut self) -> Option<Frame> {
        loop {
            match self.buf.iter().position(|&b| b == START) {
                Some(i) => self.skip(i),
                None => {
                    self.skip(self.buf.len());
                    return None;
                }
            }
            match candidate(&self.buf) {
                Candidate::Valid(n) => {
                    let frame = Frame { seq: self.buf[2], cmd: self.buf[3], args: self.buf[4..n - 1].to_vec() };
                    self.buf.drain(..n);
                    return Some(frame);
                }
                Candidate::Invalid => self.skip(1),
                Candidate::Incomplete => {
                    let later = (1..self.buf.len())
                        .find(|&j| self.buf[j] == START && matches!(candidate(&self.buf[j..]), Candidate::Valid(_)));
                    match later {
                        Some(j) => self.skip(j),
                        None => return None,
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(seq: u8, cmd: u8, args: &[u8]) -> Frame {
        Frame { seq, cmd, args: args.to_vec() }
    }

    #[test]
    fn crc_of_known_vectors() {
        assert_eq!(crc8(b"123456789"), 0xF4); // CRC-8/SMBUS check value
        assert_eq!(crc8(&[]), 0x00);
        // A PING with SEQ 0: A5 02 00 05 CRC.
        assert_eq!(frame(0, 0x05, &[]).encode(), Some(vec![0xA5, 0x02, 0x00, 0x05, crc8(&[0x02, 0x00, 0x05])]));
        assert_eq!(crc8(&[0x02, 0x00, 0x05]), 0xCD);
    }

    #[test]
    fn too_many_arguments_do_not_encode() {
        assert!(frame(0, 1, &[0; MAX_ARGS]).encode().is_some());
        assert!(frame(0, 1, &[0; MAX_ARGS + 1]).encode().is_none());
    }

    #[test]
    fn a_frame_split_across_reads() {
        let bytes = frame(3, 0x84, &[1, 2, 3, 4]).encode().unwrap();
        let mut d = Decoder::new();
        for (i, &b) in bytes.iter().enumerate() {
            assert_eq!(d.next_frame(), None, "complete after {i} bytes?");
            d.push(&[b]);
        }
        assert_eq!(d.next_frame(), Some(frame(3, 0x84, &[1, 2, 3, 4])));
        assert_eq!(d.next_frame(), None);
        assert_eq!(d.skipped(), 0);
    }

    #[test]
    fn resync_after_garbage_and_false_starts() {
        let good = frame(9, 0x82, &[1, 200]).encode().unwrap();
        let mut corrupt = frame(8, 0x82, &[1, 100]).encode().unwrap();
        corrupt[4] ^= 0xFF; // bad CRC
        let mut d = Decoder::new();
        d.push(&[0x00, 0x13, START, 0xFF, START, 0x20, 0x55]); // noise, a bad length, a fake long start
        d.push(&corrupt);
        d.push(&good);
        assert_eq!(d.next_frame(), Some(frame(9, 0x82, &[1, 200])));
        assert_eq!(d.next_frame(), None);
        assert_eq!(d.skipped(), 7 + corrupt.len() as u64);
    }

    #[test]
    fn two_frames_in_one_read() {
        let mut bytes = frame(1, 0x85, &[]).encode().unwrap();
        bytes.extend(frame(2, 0x85, &[]).encode().unwrap());
        let mut d = Decoder::new();
        d.push(&bytes);
        assert_eq!(d.next_frame().map(|f| f.seq), Some(1));
        assert_eq!(d.next_frame().map(|f| f.seq), Some(2));
        assert_eq!(d.next_frame(), None);
    }

    #[test]
    fn any_bytes_never_panic() {
        let mut d = Decoder::new();
        let mut x: u32 = 12345;
        for _ in 0..20_000 {
            x = x.wrapping_mul(1_103_515_245).wrapping_add(12345);
            let b = (x >> 16) as u8;
            d.push(&[if b.is_multiple_of(7) { START } else { b }]);
            while d.next_frame().is_some() {}
        }
    }
}
