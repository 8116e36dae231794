//! The telemetry log: one JSON object per line.
//!
//! | `type` | fields |
//! |---|---|
//! | `start` | `t`, `loop_hz`, `baud`, `ids` (18, joint order `3·leg + joint`), `signs`, `offsets_rad` (18 each, the config's servo map), `geometry` (the config's geometry, TOML text) |
//! | `cycle` | `t` \[s], `i` (cycle), `phase` (`pose`, `walk`, `settle`), `command` {`gait` (a name `Gait::by_name` reads), `step_size` (6) \[m], `step_height` (6) \[m], `direction` \[rad], `turn`, `frequency` \[Hz], `body_height` \[m], `body_shift` (x, y) \[m], `foot_radial` (6) \[m], `foot_tangential` (6) \[m]}, `posture` (15, the posture in force in `hexapod_core::controller::posture::POSTURE_NAMES` order, walk cycles), `cpg_phase` (6, the CPG phase θ of each leg \[rad]), `estimate` {`contact` (6, 1 or 0), `odometry` (v_x, v_y [m/s], yaw rate [rad/s])}: the observation's state estimate from the latest readings after the cycle's reads (`hexapod_core::estimate`), `task` (v_x, v_y [m/s], yaw rate [rad/s]: the task command of a policy, `hexapod replay` only, walk cycles), `goals` (18 × [position ticks, moving speed units], joint order), `clamped` (joints clamped this cycle), `held` (only when some are: joints whose goal was not sent, a reset servo until its re-initialisation or for good, or an id more than one servo answers; their `goals` entry is the controller's), `reads` (list of {`id`, `position`, `speed`, `load`, `error`} or {`id`, `voltage`, `temperature`, `error`} or {`id`, `torque` (Torque Enable, 0 or 1), `error`} or {`id`, `missed`: true}) |
//! | `sysid` | `signs`, `offsets_rad` (18 each, the config's servo map), `legs`, `base_deg` (3), `amplitude_deg`, `max_speed_rad_s`, `chirp_s`, `chirp_hz` (2), `steps`, `step_hold_s` (`hexapod sysid`) |
//! | `cycle` of `phase` `sysid` | as `cycle` (no `command`), `t` the time the goals were sent, and each read with its time `t` |
//! | `event` | `t`, `what` (`start`, `stop`, `watchdog`, `fault`, `reset` (a servo found reset), `recovered`, `recovery failed`, `clamp`, `torque`, `rejected`, `derate` and `restore` (the thermal guard), `bus stall`), `detail` |
//! | `summary` | `cycles`, `rate_hz`, `jitter_mean_us`, `jitter_max_us`, `overruns`, `work_max_us`, `missed_replies` |
//!
//! Every `t` is seconds since the port was opened: one time axis for events and cycles.
//!
//! `hexapod_env.log_replay` feeds the `goals` of the `cycle` lines to the simulated servos, so the
//! simulation and the robot can be compared on the same command stream; `hexapod_env.view`
//! turns a log into a Rerun recording (the servo map and the geometry of the `start` line give
//! the pose through the forward kinematics).

use crate::config::RobotConfig;
use crate::cycle::{CycleStats, Phase, ReadResult};
use crate::excitation::SysidParams;
use hexapod_core::controller::Controller;
use hexapod_core::estimate::Estimate;
use hexapod_core::servo::ServoMap;
use serde::Serialize;
use serde_json::{json, Value};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

/// A telemetry log file.
pub struct TelemetryLog {
    out: BufWriter<File>,
}

impl TelemetryLog {
    /// Creates (truncates) the file.
    pub fn create(path: &Path) -> std::io::Result<Self> {
        Ok(TelemetryLog {
            out: BufWriter::new(File::create(path)?),
        })
    }

    fn line(&mut self, v: &Value) {
        // A full disk must not stop the robot mid-step: the log is best effort.
        let _ = writeln!(self.out, "{v}");
    }

    /// The `start` line.
    pub fn start(&mut self, cfg: &RobotConfig, ids: &[u8]) {
        let map = cfg.servo_map();
        let signs: Vec<f64> = map.joints.iter().map(|j| j.sign).collect();
        let offsets: Vec<f64> = map.joints.iter().map(|j| j.offset_rad).collect();
        // The geometry always serialises (finite numbers); a failure only leaves it out.
        let geometry = cfg.geometry.to_toml_string().ok();
        self.line(&json!({
            "type": "start", "t": 0.0, "loop_hz": cfg.loop_hz, "baud": cfg.baud, "ids": ids,
            "signs": signs, "offsets_rad": offsets, "geometry": geometry,
        }));
    }

    /// A `cycle` line: the command and the CPG phases of `ctl`, the state estimate
    /// `estimate`, the task command `task` of a policy. Written straight to the file, in the
    /// key order of the other lines (sorted), without building a JSON value: nothing is
    /// allocated per cycle.
    #[allow(clippy::too_many_arguments)]
    pub fn cycle(
        &mut self,
        t: f64,
        i: u64,
        phase: Phase,
        ctl: &Controller,
        estimate: &Estimate,
        task: Option<[f64; 3]>,
        goals: &[(u8, u16, u16)],
        clamped: &[usize],
        held: &[usize],
        reads: &[ReadResult],
    ) {
        // A full disk must not stop the robot mid-step: the log is best effort.
        let walk = CycleKind::Walk {
            ctl,
            estimate,
            task,
        };
        let joints = Joints { clamped, held };
        let _ = write_cycle(&mut self.out, t, i, phase, walk, goals, joints, reads);
    }

    /// The `sysid` line: the servo map and the excitation.
    pub fn sysid(&mut self, map: &ServoMap, p: &SysidParams) {
        let signs: Vec<f64> = map.joints.iter().map(|j| j.sign).collect();
        let offsets: Vec<f64> = map.joints.iter().map(|j| j.offset_rad).collect();
        self.line(&json!({
            "type": "sysid", "signs": signs, "offsets_rad": offsets, "legs": p.legs,
            "base_deg": p.base_deg, "amplitude_deg": p.amplitude_deg,
            "max_speed_rad_s": p.max_speed_rad_s, "chirp_s": p.chirp_s, "chirp_hz": p.chirp_hz,
            "steps": p.steps, "step_hold_s": p.step_hold_s,
        }));
    }

    /// A `cycle` line of the excitation: no command, the reads with their times `times` \[s]
    /// (reads beyond `times` are left out).
    #[allow(clippy::too_many_arguments)]
    pub fn sysid_cycle(
        &mut self,
        t: f64,
        i: u64,
        phase: Phase,
        goals: &[(u8, u16, u16)],
        clamped: &[usize],
        reads: &[ReadResult],
        times: &[f64],
    ) {
        // As the walk's cycle line: streamed, nothing allocated per cycle.
        let sysid = CycleKind::Sysid { times };
        let joints = Joints { clamped, held: &[] };
        let _ = write_cycle(&mut self.out, t, i, phase, sysid, goals, joints, reads);
    }

    /// An `event` line (flushed: events matter after a crash).
    pub fn event(&mut self, t: f64, what: &str, detail: &str) {
        self.line(&json!({"type": "event", "t": t, "what": what, "detail": detail}));
        let _ = self.out.flush();
    }

    /// The `summary` line.
    pub fn summary(&mut self, s: &CycleStats, missed: u64) {
        self.line(&json!({
            "type": "summary", "cycles": s.cycles, "rate_hz": s.rate_hz(),
            "jitter_mean_us": s.jitter_mean_us(), "jitter_max_us": s.jitter_max_us,
            "overruns": s.overruns, "work_max_us": s.work_max_us, "missed_replies": missed,
        }));
        let _ = self.out.flush();
    }
}

/// One JSON value, written with serde_json's number and string formatting.
fn put<T: Serialize + ?Sized>(out: &mut impl Write, v: &T) -> std::io::Result<()> {
    serde_json::to_writer(out, v).map_err(std::io::Error::from)
}

/// What a `cycle` line carries besides its time, phase, goals, clamps and reads.
#[derive(Clone, Copy)]
enum CycleKind<'a> {
    /// A cycle of the controller: its command and CPG phases, the state estimate, and a
    /// policy's task command.
    Walk {
        ctl: &'a Controller,
        estimate: &'a Estimate,
        task: Option<[f64; 3]>,
    },
    /// A cycle of the excitation: the time of each read [s].
    Sysid { times: &'a [f64] },
}

/// The joints a `cycle` line names: clamped this cycle, and held out of the goals.
#[derive(Clone, Copy)]
struct Joints<'a> {
    clamped: &'a [usize],
    held: &'a [usize],
}

/// The `cycle` line of [`TelemetryLog::cycle`] and [`TelemetryLog::sysid_cycle`], its keys in
/// sorted order (as serde_json writes the other lines).
#[allow(clippy::too_many_arguments)]
fn write_cycle(
    o: &mut impl Write,
    t: f64,
    i: u64,
    phase: Phase,
    kind: CycleKind<'_>,
    goals: &[(u8, u16, u16)],
    joints: Joints<'_>,
    reads: &[ReadResult],
) -> std::io::Result<()> {
    o.write_all(b"{\"clamped\":")?;
    put(o, joints.clamped)?;
    if let CycleKind::Walk { ctl, estimate, .. } = kind {
        let cmd = ctl.command();
        let p = &cmd.posture;
        o.write_all(b",\"command\":{\"body_height\":")?;
        put(o, &p.body_height_m)?;
        o.write_all(b",\"body_shift\":")?;
        put(o, &p.body_shift_m)?;
        o.write_all(b",\"direction\":")?;
        put(o, &cmd.direction_rad)?;
        o.write_all(b",\"foot_radial\":")?;
        put(o, &p.foot_radial_m)?;
        o.write_all(b",\"foot_tangential\":")?;
        put(o, &p.foot_tangential_m)?;
        o.write_all(b",\"frequency\":")?;
        put(o, &cmd.frequency_hz)?;
        o.write_all(b",\"gait\":")?;
        put(o, cmd.gait.label().as_str())?;
        o.write_all(b",\"step_height\":")?;
        put(o, &cmd.step_height_m)?;
        o.write_all(b",\"step_size\":")?;
        put(o, &cmd.step_size_m)?;
        o.write_all(b",\"turn\":")?;
        put(o, &cmd.turn)?;
        o.write_all(b"},\"cpg_phase\":")?;
        put(o, ctl.cpg().phase())?;
        o.write_all(b",\"estimate\":{\"contact\":[")?;
        for (k, c) in estimate.contact.iter().enumerate() {
            o.write_all(if k > 0 { b"," } else { b"" })?;
            o.write_all(if *c { b"1" } else { b"0" })?;
        }
        o.write_all(b"],\"odometry\":")?;
        put(o, &estimate.velocity)?;
        o.write_all(b"}")?;
    }
    o.write_all(b",\"goals\":[")?;
    for (k, g) in goals.iter().enumerate() {
        if k > 0 {
            o.write_all(b",")?;
        }
        write!(o, "[{},{}]", g.1, g.2)?;
    }
    o.write_all(b"]")?;
    if !joints.held.is_empty() {
        o.write_all(b",\"held\":")?;
        put(o, joints.held)?;
    }
    o.write_all(b",\"i\":")?;
    put(o, &i)?;
    o.write_all(b",\"phase\":")?;
    put(o, phase.name())?;
    if let CycleKind::Walk { ctl, .. } = kind {
        o.write_all(b",\"posture\":")?;
        put(o, &ctl.posture().to_array())?;
    }
    o.write_all(b",\"reads\":[")?;
    let timed = match kind {
        CycleKind::Walk { .. } => reads.len(),
        CycleKind::Sysid { times } => reads.len().min(times.len()),
    };
    for (k, r) in reads[..timed].iter().enumerate() {
        if k > 0 {
            o.write_all(b",")?;
        }
        let read_t = match kind {
            CycleKind::Walk { .. } => None,
            CycleKind::Sysid { times } => Some(times[k]),
        };
        write_read(o, r, read_t)?;
    }
    o.write_all(b"],\"t\":")?;
    put(o, &t)?;
    if let CycleKind::Walk {
        task: Some(task), ..
    } = kind
    {
        o.write_all(b",\"task\":")?;
        put(o, &task)?;
    }
    o.write_all(b",\"type\":\"cycle\"}\n")
}

/// One read of a `cycle` line, with its time `t` [s] if given, keys sorted.
fn write_read(o: &mut impl Write, r: &ReadResult, t: Option<f64>) -> std::io::Result<()> {
    let put_t = |o: &mut dyn Write| match t {
        Some(t) => {
            o.write_all(b",\"t\":")?;
            serde_json::to_writer(o, &t).map_err(std::io::Error::from)
        }
        None => Ok(()),
    };
    match *r {
        ReadResult::Motion {
            id,
            position,
            speed,
            load,
            error,
        } => {
            write!(
                o,
                "{{\"error\":{error},\"id\":{id},\"load\":{load},\"position\":{position},\"speed\":{speed}"
            )?;
            put_t(o)?;
        }
        ReadResult::Health {
            id,
            voltage_v,
            temperature_c,
            error,
        } => {
            write!(o, "{{\"error\":{error},\"id\":{id}")?;
            put_t(o)?;
            o.write_all(b",\"temperature\":")?;
            put(o, &temperature_c)?;
            o.write_all(b",\"voltage\":")?;
            put(o, &voltage_v)?;
        }
        ReadResult::Torque { id, enabled, error } => {
            write!(o, "{{\"error\":{error},\"id\":{id}")?;
            put_t(o)?;
            write!(o, ",\"torque\":{enabled}")?;
        }
        ReadResult::Missed { id } => {
            write!(o, "{{\"id\":{id},\"missed\":true")?;
            put_t(o)?;
        }
    }
    o.write_all(b"}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use hexapod_core::controller::{Command, TickOutput};
    use hexapod_core::gait::Gait;

    /// The streamed line is the JSON value the log's other lines are built as: the same
    /// keys in the same order, the same numbers.
    #[test]
    fn a_streamed_cycle_line_equals_its_json_value() {
        let mut ctl = Controller::paper().unwrap();
        ctl.set_command(&Command {
            gait: Gait::tripod(),
            step_size_m: [0.03; 6],
            step_height_m: [0.02; 6],
            direction_rad: 0.25,
            turn: -0.1,
            frequency_hz: 1.5,
            ..Command::default()
        })
        .unwrap();
        let mut out = TickOutput::default();
        ctl.tick(0.02, &mut out).unwrap();
        let goals: Vec<(u8, u16, u16)> = (0..18)
            .map(|k| {
                (
                    k as u8 + 1,
                    out.servo_goals[k].position,
                    out.servo_goals[k].speed,
                )
            })
            .collect();
        let reads = [
            ReadResult::Motion {
                id: 1,
                position: 500,
                speed: 1030,
                load: 12,
                error: 0,
            },
            ReadResult::Health {
                id: 2,
                voltage_v: 11.1,
                temperature_c: 41.0,
                error: 32,
            },
            ReadResult::Missed { id: 3 },
            ReadResult::Torque {
                id: 4,
                enabled: 0,
                error: 1,
            },
        ];
        let estimate = Estimate {
            contact: [true, false, true, false, true, true],
            velocity: [0.1, -0.02, 0.3],
        };
        // Held joints are written only when there are some.
        for (task, held) in [(None, &[][..]), (Some([0.1, -0.05, 0.3]), &[7, 8][..])] {
            let mut buf = Vec::new();
            let walk = CycleKind::Walk {
                ctl: &ctl,
                estimate: &estimate,
                task,
            };
            write_cycle(
                &mut buf,
                1.234,
                7,
                Phase::Walk,
                walk,
                &goals,
                Joints {
                    clamped: &[4, 9],
                    held,
                },
                &reads,
            )
            .unwrap();
            let text = String::from_utf8(buf).unwrap();
            let cmd = ctl.command();
            let mut want = json!({
                "type": "cycle", "t": 1.234, "i": 7, "phase": "walk",
                "command": {
                    "gait": "tripod", "step_size": cmd.step_size_m,
                    "step_height": cmd.step_height_m, "direction": 0.25,
                    "turn": -0.1, "frequency": 1.5,
                    "body_height": 0.0, "body_shift": [0.0, 0.0],
                    "foot_radial": [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                    "foot_tangential": [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                },
                "posture": ctl.posture().to_array(),
                "cpg_phase": ctl.cpg().phase(),
                "estimate": {"contact": [1, 0, 1, 0, 1, 1], "odometry": [0.1, -0.02, 0.3]},
                "goals": goals.iter().map(|g| [g.1, g.2]).collect::<Vec<_>>(),
                "clamped": [4, 9],
                "reads": [
                    {"id": 1, "position": 500, "speed": 1030, "load": 12, "error": 0},
                    {"id": 2, "voltage": 11.1, "temperature": 41.0, "error": 32},
                    {"id": 3, "missed": true},
                    {"id": 4, "torque": 0, "error": 1},
                ],
            });
            if let Some(task) = task {
                want["task"] = json!(task);
            }
            if !held.is_empty() {
                want["held"] = json!(held);
            }
            assert_eq!(text, format!("{want}\n"));
        }
    }

    /// The excitation's cycle line streams as the JSON value it was built as: no command,
    /// each read with its time, reads beyond the times left out.
    #[test]
    fn a_streamed_sysid_line_equals_its_json_value() {
        let goals = [(1u8, 500u16, 30u16), (2, 512, 1)];
        let reads = [
            ReadResult::Motion {
                id: 1,
                position: 500,
                speed: 1030,
                load: 12,
                error: 0,
            },
            ReadResult::Health {
                id: 2,
                voltage_v: 11.1,
                temperature_c: 41.0,
                error: 32,
            },
            ReadResult::Missed { id: 3 },
            ReadResult::Missed { id: 4 },
        ];
        let times = [0.5, 0.501, 0.502];
        let mut buf = Vec::new();
        let sysid = CycleKind::Sysid { times: &times };
        let joints = Joints {
            clamped: &[],
            held: &[],
        };
        write_cycle(
            &mut buf,
            0.49,
            3,
            Phase::Sysid,
            sysid,
            &goals,
            joints,
            &reads,
        )
        .unwrap();
        let want = json!({
            "type": "cycle", "t": 0.49, "i": 3, "phase": "sysid",
            "goals": [[500, 30], [512, 1]], "clamped": [],
            "reads": [
                {"id": 1, "t": 0.5, "position": 500, "speed": 1030, "load": 12, "error": 0},
                {"id": 2, "t": 0.501, "voltage": 11.1, "temperature": 41.0, "error": 32},
                {"id": 3, "t": 0.502, "missed": true},
            ],
        });
        assert_eq!(String::from_utf8(buf).unwrap(), format!("{want}\n"));
    }
}
