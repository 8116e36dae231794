//! Runs 200 000 ticks at 5 ms for profiling (`valgrind --tool=callgrind`).
use hexapod_core::controller::{Command, Controller, TickOutput};
use hexapod_core::gait::Gait;

fn main() -> hexapod_core::Result<()> {
    let mut c = Controller::paper()?;
    c.set_command(&Command {
        gait: Gait::tripod(),
        step_size_m: [0.05; 6],
        step_height_m: [0.03; 6],
        direction_rad: 0.2,
        turn: 0.1,
        frequency_hz: 1.5,
        ..Command::default()
    })?;
    let mut out = TickOutput::default();
    for _ in 0..200_000 {
        c.tick(0.005, &mut out)?;
    }
    println!("{}", out.time_s);
    Ok(())
}
