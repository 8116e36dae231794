//! The robot runtime: the core's controller driving the servos over the bus at a fixed rate,
//! with the safety rules of the robot.
//!
//! Every cycle: the command source is polled (flags, stdin lines, a script or a policy), the
//! controller ticks, one SYNC_WRITE sends all 18 goal positions and moving speeds (clamped
//! to the joint and speed limits by the core's servo encoding; a clamp is logged), and the
//! rest of the cycle's budget goes to round-robin telemetry reads. Cycle time and jitter are
//! measured and logged.
//!
//! Safety:
//! - start: every servo's present position is read (a silent servo refuses the start), and
//!   its health block (a fault refuses the start before any torque is on), the
//!   torque is enabled and the legs move to the stance at `pose_speed_rad_s`, never jumping;
//! - stop (Ctrl-C, SIGTERM, end of the source): the gait stops (step sizes and heights 0),
//!   the CPG settles into the stance, then the robot holds or switches the torque off;
//! - watchdog: a source that stalls longer than `watchdog_s` stops the gait (settling in
//!   stance); the next command resumes;
//! - faults (overload, overheating, voltage, a servo that stops answering): the gait stops
//!   and settles, the servo and the reason are reported, an overload shutdown is recovered by
//!   rewriting the torque limit (as the e-manual says), and the run ends as a fault,
//!   holding the stance;
//! - heat: the thermal guard ([`thermal`], `thermal_guard`) lowers the step height and
//!   frequency as a servo nears `max_temperature_c`, and restores them as it cools;
//! - servo resets (a supply dip: torque off, RAM registers at their defaults, replies as
//!   before): one Torque Enable read a cycle, servo after servo, finds a reset servo within
//!   as many cycles as there are servos ([`resets`]); from then on it gets no goal, and the
//!   config's `on_servo_reset` re-initialises it (`reinit`) or ends the walk as a fault
//!   (`stop`). A servo that stops answering while another id answers garbled is an ID
//!   collision (a servo reset to id 1), and so is an id that answers garbled at the start;
//! - a start refused after the torque went on (a servo that stops answering half-way)
//!   switches the torque off again on every servo;
//! - a port that fails (an unplugged adapter): a `fault` and a `stop` event and the summary
//!   are logged and the run ends with the bus error (exit code 4 of `hexapod`); nothing can
//!   reach the servos any more, and they hold their last goal;
//! - a bus stall (every servo silent at once, [`stall`]): the gait frozen and the goals
//!   held; the walk goes on if the bus answers within `bus_stall_grace_s`, else the run
//!   ends (exit code 4, as a lost bus);
//! - a failing bus (missed or corrupt replies): a read starts only when one whole attempt
//!   fits in the cycle and ends by the cycle's reserve, retries included, so the loop keeps
//!   its rate; reads that do not fit move to the next cycle.

use crate::config::{RobotConfig, StopMode};
use crate::error::Error;
use crate::log::TelemetryLog;
use dynamixel::bus::{Bus, BusConfig};
use dynamixel::control_table;
use dynamixel::telemetry::{Block, Read, Scheduler};
use dynamixel::Error as BusError;
use hexapod_core::controller::{Command, Controller, TickOutput};
use hexapod_core::observation::estimate_readings;
use hexapod_core::servo::{ServoMap, ServoReadings};
use hexapod_core::{NUM_JOINTS, NUM_LEGS};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

pub mod resets;
pub mod stall;
pub mod sysid;
mod telemetry;
pub mod thermal;
mod walk;
pub use crate::cycle::*;

/// Status return level written to every servo: a status packet for every instruction
/// (e-manual: 0 none, 1 reads only, 2 all).
const STATUS_RETURN_ALL: u8 = 2;

/// Settled: every CPG amplitude and offset below this [m] ...
const SETTLED_CPG_M: f64 = 1e-3;
/// ... and every goal within this many ticks of the stance.
const SETTLED_TICKS: u16 = 1;

/// A clamp is printed on the terminal once every this many cycles (every one is logged).
const CLAMP_REPORT_EVERY: u64 = 50;

/// Extra rounds of reads of a servo's position before the start is refused.
const START_READ_ATTEMPTS: usize = 4;

/// Share of the period kept free after the telemetry reads, for the log line and the
/// operating system's wake-up.
pub(crate) const CYCLE_RESERVE_FRACTION: f64 = 0.1;

/// Most telemetry reads in one cycle (the result buffer is sized for it once).
pub(crate) const MAX_READS_PER_CYCLE: usize = 64;

/// Bytes of the goal SYNC_WRITE besides its servos' entries: header (2), id, length,
/// instruction, address, data length, checksum.
pub(crate) const SYNC_WRITE_OVERHEAD_BYTES: usize = 8;
/// Bytes of one servo's entry in the goal SYNC_WRITE: id, goal position (2), speed (2).
pub(crate) const SYNC_WRITE_ENTRY_BYTES: usize = 5;

/// The runtime.
pub struct Runtime {
    bus: Bus,
    cfg: RobotConfig,
    map: ServoMap,
    ids: [u8; NUM_JOINTS],
    ctl: Controller,
    out: TickOutput,
    readings: ServoReadings,
    sched: Scheduler,
    results: Vec<ReadResult>,
    missed: [u32; NUM_JOINTS],
    log: Option<TelemetryLog>,
    t0: Instant,
    next_deadline: Instant,
    last_start: Option<Instant>,
    /// Timing.
    pub stats: CycleStats,
    goals: Vec<(u8, u16, u16)>,
    /// The joints clamped this cycle (a buffer of `NUM_JOINTS`).
    clamped: Vec<usize>,
    stance_goals: [u16; NUM_JOINTS],
    /// The task command of the source (a policy's), for the log.
    task: Option<[f64; 3]>,
    /// Each joint's servo as the runtime knows it: torque, alarms, reset.
    joints: [resets::JointState; NUM_JOINTS],
    /// The goals sent this cycle (the held joints' left out).
    sent: Vec<(u8, u16, u16)>,
    /// The joints held out of the goals this cycle (a buffer of `NUM_JOINTS`).
    held: Vec<usize>,
    /// The thermal guard's temperatures and derating.
    guard: thermal::Guard,
    /// When the bus stall going on began [s since the port opened] ([`stall`]).
    stall_since_s: Option<f64>,
    /// The bus's run of missed reads ([`stall`]).
    silence: stall::Silence,
}

/// A joint's stance angles for body height `h` (the neutral foot at that height).
pub fn pose_angles(cfg: &RobotConfig, height_m: f64) -> [f64; NUM_JOINTS] {
    let mut g = cfg.geometry.clone();
    g.body_height_m = height_m;
    let mut q = [0.0; NUM_JOINTS];
    for leg in 0..NUM_LEGS {
        let (angles, _) = g.inverse(leg, &g.neutral_foot(leg));
        q[3 * leg..3 * leg + 3].copy_from_slice(&angles);
    }
    q
}

impl Runtime {
    /// Checks the config ([`RobotConfig::validate`]), opens the port and builds the
    /// controller; nothing is sent yet.
    pub fn open(
        cfg: RobotConfig,
        port: Option<&str>,
        log: Option<TelemetryLog>,
    ) -> Result<Self, Error> {
        cfg.validate()?;
        let bus_cfg = BusConfig {
            baud: cfg.baud,
            retries: cfg.retries,
            latency_us: cfg.latency_us,
            return_delay_us: cfg.return_delay_us,
            status_return_level: STATUS_RETURN_ALL,
        };
        let path = port.unwrap_or(&cfg.port).to_string();
        let bus = Bus::open(&path, bus_cfg).map_err(|source| Error::Port {
            port: path.clone(),
            source,
        })?;
        Self::with_bus(cfg, bus, log)
    }

    /// A runtime on an open bus, once the config passes [`RobotConfig::validate`].
    pub fn with_bus(cfg: RobotConfig, bus: Bus, log: Option<TelemetryLog>) -> Result<Self, Error> {
        cfg.validate()?;
        let map = cfg.servo_map();
        let ctl = Controller::new(cfg.geometry.clone(), map.clone(), cfg.controller)?;
        let ids: [u8; NUM_JOINTS] = core::array::from_fn(|k| map.joints[k].id);
        let sched = Scheduler::new(&ids, cfg.health_every);
        let stance = pose_angles(&cfg, cfg.geometry.body_height_m);
        let stance_goals = core::array::from_fn(|k| map.encode(k, stance[k], 0.0).0.position);
        let now = Instant::now();
        Ok(Runtime {
            bus,
            map,
            ids,
            ctl,
            out: TickOutput::default(),
            readings: ServoReadings::default(),
            sched,
            results: Vec::with_capacity(MAX_READS_PER_CYCLE),
            missed: [0; NUM_JOINTS],
            log,
            t0: now,
            next_deadline: now,
            last_start: None,
            stats: CycleStats::default(),
            goals: Vec::with_capacity(NUM_JOINTS),
            clamped: Vec::with_capacity(NUM_JOINTS),
            stance_goals,
            task: None,
            joints: [resets::JointState::default(); NUM_JOINTS],
            sent: Vec::with_capacity(NUM_JOINTS),
            held: Vec::with_capacity(NUM_JOINTS),
            guard: thermal::Guard::default(),
            stall_since_s: None,
            silence: stall::Silence::default(),
            cfg,
        })
    }

    /// The config.
    pub fn config(&self) -> &RobotConfig {
        &self.cfg
    }

    /// The bus (for `scan`).
    pub fn bus(&mut self) -> &mut Bus {
        &mut self.bus
    }

    fn joint_of(&self, id: u8) -> Option<usize> {
        self.ids.iter().position(|i| *i == id)
    }

    pub(crate) fn event(&mut self, what: &str, detail: &str) {
        eprintln!("{what}: {detail}");
        let t = self.t0.elapsed().as_secs_f64();
        if let Some(log) = self.log.as_mut() {
            log.event(t, what, detail);
        }
    }

    /// One servo's present position [ticks], error bits ignored (the loop checks them).
    fn present_position(&mut self, id: u8) -> Result<u16, BusError> {
        let (addr, len) = (control_table::PRESENT_POSITION.addr, 2);
        let s = self.bus.read_status(id, addr, len)?;
        match s.params.as_slice() {
            [lo, hi] => Ok(u16::from_le_bytes([*lo, *hi])),
            other => Err(BusError::BadReply {
                id,
                reason: format!("asked for 2 bytes, got {}", other.len()),
            }),
        }
    }

    /// Reads every servo's present position (a few more attempts than in the loop: nothing
    /// is moving yet); a servo that does not answer refuses the start, as an ID collision
    /// if its id, or the factory id 1 behind a silent one, answers garbled.
    pub fn read_positions(&mut self) -> Result<[f64; NUM_JOINTS], Error> {
        let mut q = [0.0; NUM_JOINTS];
        for k in 0..NUM_JOINTS {
            let id = self.ids[k];
            let ticks = match self.patiently(|rt| rt.present_position(id)) {
                Ok(t) => t,
                Err(source) => {
                    if !source.is_port_failure() {
                        if let Some(id) = self.collision_behind(id)? {
                            return Err(Error::IdCollision { id, start: true });
                        }
                    }
                    return Err(Error::Unreadable {
                        id,
                        joint: k,
                        start: true,
                        source,
                    });
                }
            };
            self.readings.position[k] = ticks;
            q[k] = self.map.angle_from_ticks(k, ticks);
        }
        Ok(q)
    }

    /// Reads every servo's health block (voltage, temperature, alarm bits) and refuses the
    /// start, before any torque is on, when one reports a fault.
    fn check_health(&mut self) -> Result<(), Error> {
        let mut results = Vec::with_capacity(NUM_JOINTS);
        for k in 0..NUM_JOINTS {
            let id = self.ids[k];
            let health = Read {
                id,
                block: Block::Health,
            };
            let mut r = self.read(health, None)?;
            for _ in 0..START_READ_ATTEMPTS {
                if !matches!(r, ReadResult::Missed { .. }) {
                    break;
                }
                r = self.read(health, None)?;
            }
            // One that never answers is left to the loop's missed-reply count.
            if !matches!(r, ReadResult::Missed { .. }) {
                results.push(r);
            }
        }
        self.missed = [0; NUM_JOINTS];
        let saved = std::mem::replace(&mut self.results, results);
        let fault = self.check_faults();
        self.results = saved;
        match fault {
            Some(f) => Err(Error::StartFault(f)),
            None => Ok(()),
        }
    }

    /// A register write, retried a few times (start, stop and recovery are not timed).
    fn write_patiently(
        &mut self,
        id: u8,
        r: &control_table::Register,
        value: u16,
    ) -> Result<(), BusError> {
        self.patiently(|rt| rt.bus.write_register(id, r, value))
    }

    /// `op`, tried again up to [`START_READ_ATTEMPTS`] more times while it fails (for the
    /// untimed start, stop and recovery requests).
    fn patiently<T>(
        &mut self,
        mut op: impl FnMut(&mut Self) -> Result<T, BusError>,
    ) -> Result<T, BusError> {
        let mut result = op(self);
        for _ in 0..START_READ_ATTEMPTS {
            if result.is_ok() {
                break;
            }
            result = op(self);
        }
        result
    }

    /// Torque on or off on every servo.
    pub fn torque(&mut self, on: bool) -> Result<(), Error> {
        for k in 0..NUM_JOINTS {
            let id = self.ids[k];
            // Expected on from the first write: a servo that took it and then failed the
            // others' writes is switched off again by the refused start.
            self.joints[k].set_torque(on);
            self.write_patiently(id, &control_table::TORQUE_ENABLE, u16::from(on))?;
        }
        let what = if on { "torque on" } else { "torque off" };
        self.event("torque", what);
        Ok(())
    }

    /// Moves slowly from the present positions to `target` joint angles: each joint's moving
    /// speed is scaled so all arrive together at `pose_speed_rad_s` for the longest move.
    /// Waits (running telemetry cycles) until every servo is within 4 ticks of its goal or
    /// `settle_timeout_s` has passed.
    pub fn move_to(&mut self, target: &[f64; NUM_JOINTS], stop: &AtomicBool) -> Result<(), Error> {
        let present = self.read_positions()?;
        let longest = (0..NUM_JOINTS)
            .map(|k| (target[k] - present[k]).abs())
            .fold(0.0, f64::max)
            .max(1e-6);
        self.goals.clear();
        let mut clamped = Vec::new();
        for k in 0..NUM_JOINTS {
            let speed = self.cfg.pose_speed_rad_s * (target[k] - present[k]).abs() / longest;
            let (goal, clamp) = self.map.encode(k, target[k], speed);
            if clamp.position {
                clamped.push(k);
            }
            self.goals.push((self.ids[k], goal.position, goal.speed));
        }
        if !clamped.is_empty() {
            self.event(
                "clamp",
                &format!("pose joints {clamped:?} clamped to their limits"),
            );
        }
        self.held.clear();
        self.bus.sync_write_goals(&self.goals)?;
        self.log_cycle(Phase::Pose, None, &[]);
        let deadline = Instant::now()
            + Duration::from_secs_f64(longest / self.cfg.pose_speed_rad_s)
            + Duration::from_secs_f64(self.cfg.settle_timeout_s);
        let goal_ticks: Vec<u16> = self.goals.iter().map(|g| g.1).collect();
        loop {
            let mut done = true;
            for k in 0..NUM_JOINTS {
                match self.present_position(self.ids[k]) {
                    Ok(t) => {
                        self.readings.position[k] = t;
                        if t.abs_diff(goal_ticks[k]) > 4 {
                            done = false;
                        }
                    }
                    Err(_) => done = false,
                }
            }
            if done || Instant::now() >= deadline || stop.load(Ordering::Relaxed) {
                return Ok(());
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Start sequence: read the positions, torque on, move slowly to the stance.
    pub fn start(&mut self, stop: &AtomicBool) -> Result<(), Error> {
        self.read_positions()?;
        self.check_health()?;
        if let Some(log) = self.log.as_mut() {
            log.start(&self.cfg, &self.ids);
        }
        let stance = pose_angles(&self.cfg, self.cfg.geometry.body_height_m);
        self.torque_on_and_move_to(&stance, stop)?;
        self.event("start", "in stance");
        Ok(())
    }

    /// Torque on, then [`Runtime::move_to`] `target`. If either fails (a servo stops
    /// answering half-way), the torque is switched off again on every servo before the
    /// error is returned: a refused start never leaves some servos powered.
    pub fn torque_on_and_move_to(
        &mut self,
        target: &[f64; NUM_JOINTS],
        stop: &AtomicBool,
    ) -> Result<(), Error> {
        let result = self.torque(true).and_then(|()| self.move_to(target, stop));
        if let Err(e) = result {
            self.torque_off_after_refusal(&e);
            return Err(e);
        }
        Ok(())
    }

    /// Best effort: torque off on every servo, each write tried patiently, failures counted.
    fn torque_off_after_refusal(&mut self, cause: &Error) {
        let mut failed = 0;
        for j in self.joints.iter_mut() {
            j.set_torque(false);
        }
        for id in self.ids {
            if self
                .write_patiently(id, &control_table::TORQUE_ENABLE, 0)
                .is_err()
            {
                failed += 1;
            }
        }
        let detail = if failed == 0 {
            format!("torque off after a refused start ({cause})")
        } else {
            format!("torque off after a refused start ({cause}); {failed} servo(s) did not confirm")
        };
        self.event("torque", &detail);
    }

    pub(crate) fn stand_command(&self) -> Command {
        Command {
            step_size_m: [0.0; 6],
            step_height_m: [0.0; 6],
            turn: 0.0,
            ..*self.ctl.command()
        }
    }

    /// Settled: every goal within [`SETTLED_TICKS`] of the stance, the CPG's amplitudes
    /// and offsets below [`SETTLED_CPG_M`], and no re-initialised joint still ramping back.
    pub(crate) fn settled(&self) -> bool {
        if self.joints.iter().any(resets::JointState::rejoining) {
            return false;
        }
        let cpg = self.ctl.cpg();
        let small = cpg
            .amplitude()
            .iter()
            .chain(cpg.offset())
            .all(|x| x.abs() < SETTLED_CPG_M);
        small
            && (0..NUM_JOINTS).all(|k| {
                self.out.servo_goals[k]
                    .position
                    .abs_diff(self.stance_goals[k])
                    <= SETTLED_TICKS
            })
    }

    /// After settling: the configured stop mode, the `stop` event and the log's summary.
    pub(crate) fn end_in_stop_mode(&mut self) -> Result<(), Error> {
        if self.cfg.stop == StopMode::TorqueOff {
            self.torque(false)?;
        }
        self.event("stop", "settled in stance");
        self.finish();
        Ok(())
    }

    pub(crate) fn finish(&mut self) {
        let s = self.stats;
        let missed = self.bus.missed_replies;
        eprintln!(
            "cycles {}: {:.2} Hz, jitter mean {:.0} µs, max {:.0} µs, overruns {}, missed replies {}",
            s.cycles,
            s.rate_hz(),
            s.jitter_mean_us(),
            s.jitter_max_us,
            s.overruns,
            missed
        );
        if let Some(log) = self.log.as_mut() {
            log.summary(&s, missed);
        }
    }

    pub(crate) fn wait(&mut self, period: Duration) {
        self.next_deadline += period;
        let now = Instant::now();
        if self.next_deadline > now {
            std::thread::sleep(self.next_deadline - now);
        } else {
            // Behind: start the next cycle now, and do not try to catch up.
            self.stats.overruns += 1;
            self.next_deadline = now;
        }
    }

    /// One cycle: tick, SYNC_WRITE, telemetry reads in the remaining budget.
    pub(crate) fn cycle(&mut self, phase: Phase, period: Duration) -> Result<(), Error> {
        let start = Instant::now();
        if let Some(prev) = self.last_start {
            let p = (start - prev).as_secs_f64() * 1e6;
            let j = (p - period.as_secs_f64() * 1e6).abs();
            self.stats.period_sum_us += p;
            self.stats.jitter_sum_us += j;
            self.stats.jitter_max_us = self.stats.jitter_max_us.max(j);
        }
        self.last_start = Some(start);
        self.stats.cycles += 1;
        // In a bus stall the gait is frozen: the last goals again.
        if !self.stalled() {
            self.ctl.tick(self.cfg.period_s(), &mut self.out)?;
        }
        self.goals.clear();
        self.sent.clear();
        self.held.clear();
        for k in 0..NUM_JOINTS {
            let (position, speed) = self.goal_of(k);
            self.goals.push((self.ids[k], position, speed));
            if self.joints[k].held {
                self.held.push(k);
            } else {
                self.sent.push((self.ids[k], position, speed));
            }
        }
        // Every cycle has its SYNC_WRITE, one without a servo too (every joint held).
        match self.bus.sync_write_goals(&self.sent) {
            // A port that does not take the bytes (its other side not reading: a frozen
            // bus) is a bus stall's sign, not a lost port: the reads tell ([`stall`]).
            Err(e) if !stall::write_blocked(&e) => return Err(e.into()),
            _ => {}
        }
        self.telemetry(start, period)?;
        let work = start.elapsed().as_secs_f64() * 1e6;
        self.stats.work_max_us = self.stats.work_max_us.max(work);
        // The buffers are sized once (`with_bus`): nothing is allocated per cycle.
        let mut clamped = std::mem::take(&mut self.clamped);
        clamped.clear();
        clamped.extend((0..NUM_JOINTS).filter(|k| {
            let c = self.out.servo_clamped[*k];
            c.position || c.speed
        }));
        let results = std::mem::take(&mut self.results);
        self.log_cycle(phase, Some(&clamped), &results);
        self.results = results;
        self.clamped = clamped;
        Ok(())
    }

    fn log_cycle(&mut self, phase: Phase, clamped: Option<&[usize]>, reads: &[ReadResult]) {
        let t = self.t0.elapsed().as_secs_f64();
        if let Some(c) = clamped {
            if !c.is_empty() && self.stats.cycles % CLAMP_REPORT_EVERY == 1 {
                eprintln!(
                    "clamp: joints {c:?} clamped to their limits (cycle {})",
                    self.stats.cycles
                );
            }
        }
        if let Some(log) = self.log.as_mut() {
            let estimate = estimate_readings(&self.ctl, &self.map, &self.readings);
            log.cycle(
                t,
                self.stats.cycles,
                phase,
                &self.ctl,
                &estimate,
                // The task is tracked while walking only: the settle stands still.
                self.task.filter(|_| phase == Phase::Walk),
                &self.goals,
                clamped.unwrap_or(&[]),
                &self.held,
                reads,
            );
        }
    }

    /// The controller.
    pub fn controller(&self) -> &Controller {
        &self.ctl
    }

    /// The latest servo readings.
    pub fn readings(&self) -> &ServoReadings {
        &self.readings
    }

    /// The servo map.
    pub fn servo_map(&self) -> &ServoMap {
        &self.map
    }
}
