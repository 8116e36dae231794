//! How many control cycles per second the emulated bus sustains: each cycle one SYNC_WRITE
//! of goal position and moving speed for 18 servos, then `--reads` telemetry READs
//! (round-robin), over a real pseudo-terminal, with the servos' default return delay (500 µs).
//!
//! `cargo run --release -p hexapod-emulator --example emulator_rate -- [reads] [seconds]`

use dynamixel::bus::{Bus, BusConfig};
use dynamixel::telemetry::Scheduler;
use hexapod_emulator::emulator::{Emulator, Faults};
use hexapod_emulator::pty::{serve, Pty};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

fn main() -> dynamixel::Result<()> {
    let mut args = std::env::args().skip(1);
    let reads: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(2);
    let seconds: f64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(3.0);
    let ids: Vec<u8> = (1..=18).collect();
    let mut pty = Pty::open()?;
    let path = pty.path.clone();
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    let emu_ids = ids.clone();
    let server = std::thread::spawn(move || {
        let pty = &mut pty;
        let mut emu = Emulator::new(&emu_ids, Faults::default());
        serve(&mut emu, &mut pty.master, &s, None)
    });
    let config = BusConfig {
        latency_us: 20_000,
        ..BusConfig::default()
    };
    let mut bus = Bus::open(&path, config)?;
    let mut sched = Scheduler::new(&ids, 5);
    let mut plan = Vec::new();
    let start = Instant::now();
    let (mut cycles, mut ok_reads, mut failed) = (0u64, 0u64, 0u64);
    while start.elapsed().as_secs_f64() < seconds {
        let goals: Vec<(u8, u16, u16)> = ids
            .iter()
            .map(|id| (*id, 400 + (cycles % 200) as u16, 200))
            .collect();
        bus.sync_write_goals(&goals)?;
        // Plan exactly `reads` reads: a budget of `reads` times the costliest read.
        let budget =
            reads as u64 * Scheduler::cost_us(&config, dynamixel::telemetry::Block::Motion);
        sched.plan(&config, budget, &mut plan);
        for r in &plan {
            let (addr, len) = r.block.span();
            match bus.read(r.id, addr, len) {
                Ok(_) => ok_reads += 1,
                Err(_) => failed += 1,
            }
        }
        cycles += 1;
    }
    let dt = start.elapsed().as_secs_f64();
    stop.store(true, Ordering::Relaxed);
    let _ = server.join();
    println!(
        "{:.0} cycles/s (SYNC_WRITE of 18 goals + {reads} reads each), {:.0} reads/s, {failed} failed reads, over {dt:.1} s",
        cycles as f64 / dt,
        ok_reads as f64 / dt
    );
    Ok(())
}
