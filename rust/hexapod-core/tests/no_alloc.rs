//! The control tick and the observation (with its state estimate) allocate nothing: a
//! counting global allocator sees zero allocations across thousands of ticks and command
//! changes (including gait changes) and observations. It counts only
//! on the test's own thread: the test harness's main thread may allocate meanwhile (a run
//! once saw one such allocation).

#![allow(clippy::unwrap_used, clippy::expect_used)] // test code

// A global allocator is the one place this project needs `unsafe`: it only counts.
#![allow(unsafe_code)]

use hexapod_core::controller::{Command, Controller, Posture, TickOutput};
use hexapod_core::gait::Gait;
use hexapod_core::observation::{build, ObservationLayout};
use hexapod_core::servo::ServoReadings;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Set on the thread whose allocations count (const-initialised: no allocation itself).
    static COUNT_HERE: Cell<bool> = const { Cell::new(false) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNT_HERE.try_with(Cell::get).unwrap_or(false) {
            ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn tick_and_set_command_do_not_allocate() {
    let mut c = Controller::paper().unwrap();
    let mut out = TickOutput::default();
    let gaits = [Gait::tripod(), Gait::wave(), Gait::rice(), Gait::tetrapod()];
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    COUNT_HERE.with(|c| c.set(true));
    for k in 0..5000 {
        if k % 500 == 0 {
            let cmd = Command {
                gait: gaits[(k / 500) % 4],
                step_size_m: [0.04; 6],
                step_height_m: [0.02; 6],
                direction_rad: k as f64 * 0.001,
                turn: 0.2,
                frequency_hz: 1.5,
                // A posture change every other command: converging allocates nothing either.
                posture: Posture {
                    body_height_m: 0.01 * ((k / 500) % 2) as f64,
                    body_shift_m: [0.0, -0.02 * ((k / 500) % 2) as f64],
                    ..Posture::default()
                },
            };
            c.set_command(&cmd).unwrap();
        }
        c.tick(0.02, &mut out).unwrap();
    }
    COUNT_HERE.with(|c| c.set(false));
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert_eq!(after - before, 0);
    assert!(out.time_s > 99.0);
}

#[test]
fn the_observation_and_its_state_estimate_do_not_allocate() {
    let mut c = Controller::paper().unwrap();
    let mut out = TickOutput::default();
    c.set_command(&Command {
        gait: Gait::tripod(),
        step_size_m: [0.04; 6],
        step_height_m: [0.02; 6],
        direction_rad: 0.3,
        turn: 0.1,
        frequency_hz: 1.0,
        ..Command::default()
    })
    .unwrap();
    let servos = c.servos().clone();
    let mut r = ServoReadings::default();
    let mut obs = [0.0; 256];
    let n = ObservationLayout { imu: false }.len();
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    COUNT_HERE.with(|c| c.set(true));
    let mut contacts = 0.0;
    for k in 0..2000 {
        c.tick(0.02, &mut out).unwrap();
        for j in 0..18 {
            r.position[j] = out.servo_goals[j].position;
            r.speed[j] = (k * 7 + j as u16) % 2047;
            r.load[j] = (k * 13 + 3 * j as u16) % 2047;
        }
        assert_eq!(build(&c, &servos, &r, None, &mut obs), Some(n));
        contacts += obs[54..60].iter().sum::<f64>();
    }
    COUNT_HERE.with(|c| c.set(false));
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert_eq!(after - before, 0);
    assert!(contacts > 0.0, "the estimate ran");
}
