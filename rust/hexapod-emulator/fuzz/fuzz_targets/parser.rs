//! Any byte stream, split at any point: the parser never panics, delivers only packets with
//! a valid checksum, and the emulator never panics on what it delivers.
#![no_main]

use dynamixel::parser::Parser;
use hexapod_emulator::emulator::{Emulator, Faults};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let split = data.first().map_or(0, |b| usize::from(*b)).min(data.len());
    let mut p = Parser::new();
    p.push(&data[..split]);
    p.push(&data[split..]);
    while let Some(f) = p.next_frame() {
        assert_eq!(f.raw.len(), f.params.len() + 6);
        assert_eq!(dynamixel::protocol::checksum(&f.raw[2..f.raw.len() - 1]), f.raw[f.raw.len() - 1]);
    }
    let mut e = Emulator::new(&[1, 2, 3], Faults::default());
    let _ = e.receive(data);
    e.advance(0.01);
});
