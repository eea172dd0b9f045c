//! The IR LED board's serial round trip: one PING and its ack through the driver
//! (`devices::serial`), on a pseudo-terminal, against the emulated board (the firmware's C core).
//! Target: at most 2 ms; measured (dev machine, 2 shared cores): median about 46 µs.

use criterion::{Criterion, criterion_group, criterion_main};
use devices::serial::SerialLeds;
use ir_leds_emulator::Emulator;

fn round_trip(c: &mut Criterion) {
    let emulator = Emulator::new(4).expect("emulator");
    let mut leds = SerialLeds::open(emulator.path(), 115_200).expect("open the emulated board");
    c.bench_function("serial/ping_round_trip_pty", |b| b.iter(|| leds.round_trip().expect("ping")));
}

criterion_group!(benches, round_trip);
criterion_main!(benches);
