//! The runtime's types: outcomes, command sources, statistics, phases and read results.

use crate::fault::Fault;
use hexapod_core::controller::{Command, Controller};
use hexapod_core::servo::{ServoMap, ServoReadings};

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// The source ended or a stop was requested; the robot settled in the stop mode.
    Stopped,
    /// A servo fault stopped the gait; the robot settled (as far as it could).
    Fault(Fault),
}

/// What a command source says in one cycle.
// A command (with its posture, about 300 bytes) travels by value: boxing it would allocate
// in the control loop, which stays allocation-free.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SourceEvent {
    /// Nothing new (the watchdog keeps counting).
    Idle,
    /// Nothing new, but the source is alive (resets the watchdog).
    Alive,
    /// A new command (resets the watchdog).
    Command(Command),
    /// The source has ended: stop.
    End,
}

/// What a source sees of the robot in a cycle.
pub struct CycleView<'a> {
    /// Time since the loop started \[s].
    pub t_s: f64,
    /// Cycle index.
    pub cycle: u64,
    /// The controller (CPG state, command in force).
    pub controller: &'a Controller,
    /// The servo map.
    pub map: &'a ServoMap,
    /// The latest readings of every servo.
    pub readings: &'a ServoReadings,
}

/// A command source: flags, stdin lines, a script, a policy.
pub trait CommandSource {
    /// Called once per cycle before the tick.
    fn poll(&mut self, view: &CycleView<'_>) -> SourceEvent;
    /// Whether the watchdog applies (a constant command from flags does not stall).
    fn watched(&self) -> bool {
        true
    }
    /// The task command (v_x, v_y [m/s], yaw rate [rad/s]) a policy tracks, for the log;
    /// a source without one (a gait command) has none.
    fn task(&self) -> Option<[f64; 3]> {
        None
    }
}

/// Cycle timing statistics.
#[derive(Debug, Clone, Copy, Default)]
pub struct CycleStats {
    /// Cycles run.
    pub cycles: u64,
    /// Sum of the measured periods \[µs].
    pub period_sum_us: f64,
    /// Largest |period − nominal| \[µs].
    pub jitter_max_us: f64,
    /// Sum of |period − nominal| \[µs].
    pub jitter_sum_us: f64,
    /// Cycles whose work overran the period.
    pub overruns: u64,
    /// Longest work (tick, write, reads) of a cycle \[µs].
    pub work_max_us: f64,
}

impl CycleStats {
    /// Mean loop rate \[Hz].
    pub fn rate_hz(&self) -> f64 {
        if self.cycles > 1 {
            (self.cycles - 1) as f64 / (self.period_sum_us * 1e-6)
        } else {
            0.0
        }
    }
    /// Mean jitter \[µs].
    pub fn jitter_mean_us(&self) -> f64 {
        if self.cycles > 1 {
            self.jitter_sum_us / (self.cycles - 1) as f64
        } else {
            0.0
        }
    }
}

/// Phase of the loop, for the log.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Moving to a pose.
    Pose,
    /// Walking on the source's commands.
    Walk,
    /// Settling into the stance after a stop, a stall or a fault.
    Settle,
    /// System-identification excitation (`hexapod sysid`).
    Sysid,
}

impl Phase {
    /// Name in the log.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Pose => "pose",
            Phase::Walk => "walk",
            Phase::Settle => "settle",
            Phase::Sysid => "sysid",
        }
    }
}

/// One telemetry read's result, for the log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ReadResult {
    /// Present position, speed, load.
    Motion {
        /// Servo id.
        id: u8,
        /// Raw registers.
        position: u16,
        /// Present speed register.
        speed: u16,
        /// Present load register.
        load: u16,
        /// Status error bits.
        error: u8,
    },
    /// Voltage and temperature.
    Health {
        /// Servo id.
        id: u8,
        /// Present voltage \[V].
        voltage_v: f64,
        /// Present temperature [°C].
        temperature_c: f64,
        /// Status error bits.
        error: u8,
    },
    /// Torque Enable (0 after a reset).
    Torque {
        /// Servo id.
        id: u8,
        /// The register: 1 on, 0 off.
        enabled: u8,
        /// Status error bits.
        error: u8,
    },
    /// No valid reply.
    Missed {
        /// Servo id.
        id: u8,
    },
}
