//! `cargo bench -p dynamixel --bench packets`: encoding the 18-servo goal SYNC_WRITE.

#![allow(clippy::expect_used)] // benchmark harness

use criterion::{criterion_group, criterion_main, Criterion};
use dynamixel::bus::encode_goals;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let goals: Vec<(u8, u16, u16)> = (1..=18)
        .map(|k| (k, 400 + u16::from(k) * 10, 50 + u16::from(k)))
        .collect();
    let mut out = Vec::with_capacity(128);
    c.bench_function("sync_write_18_goals_encode", |b| {
        b.iter(|| {
            encode_goals(&mut out, black_box(&goals)).expect("encode");
            black_box(&out);
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
