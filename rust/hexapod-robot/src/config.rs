//! The robot config (TOML): port, bus, servo id/sign/offset/limits per joint, geometry,
//! loop rate and safety settings. Every field has a default for the paper's robot, so an
//! empty file (or no `--config`) is the paper's robot on `/dev/ttyUSB0` at 1 Mbps.
//!
//! ```toml
//! port = "/dev/ttyUSB0"     # a U2D2 / USB2AX adapter, or the HC-05 Bluetooth link
//! baud = 1000000
//! loop_hz = 50.0            # SYNC_WRITE rate
//! stop = "hold"             # after stopping: "hold" the stance or "torque_off"
//! on_servo_reset = "stop"   # a servo found reset (torque off, no alarm): "stop" the walk
//!                           # or "reinit" the servo and walk on
//! watchdog_s = 1.0          # no command (or policy action) for this long: stop and settle
//! max_temperature_c = 65.0  # a servo above it is a fault (the walk ends)
//! thermal_guard = true      # from derate_from_c on, lower the step height and frequency,
//! derate_from_c = 55.0      # one step a degree, down to min_derate of the command at
//! min_derate = 0.4          # max_temperature_c; restored as the servo cools
//! bus_stall_grace_s = 5.0   # every servo silent at once: hold, resume if the bus answers
//!                           # within this, else end (exit code 4)
//! sim_servo_params = "servo_params.toml"  # the simulation's servo fitted to this robot
//!
//! [geometry]                # hexapod_core::kinematics::RobotGeometry; default: the paper's
//! [servos]                  # hexapod_core::servo::ServoMap: joints = 18 × {id, sign,
//!                           # offset_rad, limits_rad, max_speed_rad_s}; default ids 1–18
//! [controller.cpg]          # the pipeline spec's controller (hexapod_core::spec): CPG,
//! [controller.trajectory]   # trajectory and command limits; default: the core's
//! [controller.limits]
//! [controller.estimator]    # the contact and odometry estimate of the observation
//! [action]                  # the action table a replayed policy must use (mode,
//!                           # step_size_range_m, ...); default: the policy's own
//! ```
//!
//! `hexapod replay` compares the pipeline spec in the policy file with this config's
//! controller, servo encoding and action table, and refuses a policy trained with another,
//! naming the first field where they differ.

use crate::error::{Error, Result};
use crate::runtime::{CYCLE_RESERVE_FRACTION, SYNC_WRITE_ENTRY_BYTES, SYNC_WRITE_OVERHEAD_BYTES};
use dynamixel::bus::BusConfig;
use dynamixel::telemetry::Block;
use hexapod_core::action::ActionSpec;
use hexapod_core::controller::{Controller, ControllerParams};
use hexapod_core::kinematics::RobotGeometry;
use hexapod_core::servo::ServoMap;
use hexapod_core::spec::PipelineSpec;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The time a cycle spends before its first telemetry read, allowed for by
/// [`RobotConfig::max_latency_us`] \[µs]: the policy step, the controller tick, and the
/// SYNC_WRITE call's return (the write is then on the wire, counted apart), so that a
/// latency the config accepts leaves room for a read on a slower host too.
pub const PRE_READ_ALLOWANCE_US: f64 = 500.0;

/// Baud rates the AX-12A supports (Baud Rate register 1, 3, 4, 7, 9, 16, 34, 103, 207).
pub const AX12_BAUDS: [u32; 9] = [
    1_000_000, 500_000, 400_000, 250_000, 200_000, 117_647, 57_142, 19_230, 9_615,
];

/// What the robot does once it has stopped and settled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopMode {
    /// Keep the torque on and hold the stance.
    Hold,
    /// Switch the torque off (the robot sinks).
    TorqueOff,
}

/// What the runtime does with a servo it finds reset: its torque off without an alarm
/// while the runtime had it on (a supply dip resets an AX-12A's RAM registers).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ResetAction {
    /// A fault: the gait stops and settles and the run ends (exit code 3); the reset servo
    /// gets no goal any more and stays limp.
    #[default]
    Stop,
    /// Re-initialise the servo at once, as the start does (goal at its present position,
    /// the pose speed, torque on), let its goal ramp back to the gait's at
    /// `pose_speed_rad_s`, and walk on; a `recovered` event says so.
    Reinit,
}

/// The robot config. Field docs give units; `validate` gives the allowed ranges.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotConfig {
    /// Serial device.
    pub port: String,
    /// Baud rate [bit/s]; one of [`AX12_BAUDS`].
    pub baud: u32,
    /// Control loop rate \[Hz]: one SYNC_WRITE per cycle.
    pub loop_hz: f64,
    /// Adapter latency added to every reply timeout \[µs] (an FTDI adapter with its latency
    /// timer at 1 ms: 1000).
    pub latency_us: u64,
    /// Servo return delay \[µs] (register 5 × 2 µs).
    pub return_delay_us: u64,
    /// Retries of a missing reply.
    pub retries: u32,
    /// Health (voltage, temperature) is read once every this many telemetry rounds.
    pub health_every: usize,
    /// A servo missing this many replies in a row is a fault.
    pub max_missed_replies: u32,
    /// Speed of pose moves and of the move to the stance at start [rad/s].
    pub pose_speed_rad_s: f64,
    /// Longest wait for a pose move or for the gait to settle \[s].
    pub settle_timeout_s: f64,
    /// Watchdog: longest time without a command or policy action while walking \[s].
    pub watchdog_s: f64,
    /// After the stop.
    pub stop: StopMode,
    /// A servo found reset: `stop` (default) or `reinit`.
    pub on_servo_reset: ResetAction,
    /// Temperature above which a servo is a fault [°C] (the AX-12A's limit is 70 by default).
    pub max_temperature_c: f64,
    /// Thermal guard: a servo nearing `max_temperature_c` lowers the step height and the
    /// stepping frequency, restored as it cools (`runtime::thermal`).
    pub thermal_guard: bool,
    /// The guard derates from this temperature on [°C], one step a degree up to
    /// `max_temperature_c`.
    pub derate_from_c: f64,
    /// The guard's strongest derating: the fraction of the step height and the frequency
    /// kept at `max_temperature_c`.
    pub min_derate: f64,
    /// A bus stall (every servo silent at once) may last this long before the run ends
    /// \[s]; the walk resumes if the bus answers within it (`runtime::stall`).
    pub bus_stall_grace_s: f64,
    /// Voltage range outside which a servo is a fault \[V].
    pub voltage_range_v: [f64; 2],
    /// Body height of the sit pose \[m] (the stance is the geometry's `body_height_m`, the
    /// height the gait walks at, so the start never jumps).
    pub sit_height_m: f64,
    /// Geometry.
    pub geometry: RobotGeometry,
    /// Servos (`None`: ids 1–18 leg-major, sign +1, offset 0, the geometry's limits).
    pub servos: Option<ServoMap>,
    /// The controller: `[controller.cpg]`, `[controller.trajectory]`, `[controller.limits]`,
    /// `[controller.estimator]`, the controller part of the pipeline spec (`hexapod_core::spec`); every field defaults
    /// to the core's. A replayed policy whose spec differs is refused, naming the field.
    pub controller: ControllerParams,
    /// The action table (`[action]`, `hexapod_core::action::ActionSpec`) a replayed policy
    /// must have been trained with; `None`: the policy's own.
    pub action: Option<ActionSpec>,
    /// The simulation's servo parameters fitted to this robot's servos (a TOML file written
    /// by `python -m hexapod_env.sysid`, relative to this config's folder or absolute);
    /// `hexapod_env.log_replay` and `RealHexapodEnv` users load it into the simulated env with
    /// `servo_params=`. The robot itself does not read it.
    pub sim_servo_params: Option<String>,
}

impl Default for RobotConfig {
    fn default() -> Self {
        RobotConfig {
            port: "/dev/ttyUSB0".into(),
            baud: 1_000_000,
            loop_hz: 50.0,
            latency_us: 2_000,
            return_delay_us: 500,
            retries: 1,
            health_every: 10,
            max_missed_replies: 5,
            pose_speed_rad_s: 0.8,
            settle_timeout_s: 4.0,
            watchdog_s: 1.0,
            stop: StopMode::Hold,
            on_servo_reset: ResetAction::Stop,
            max_temperature_c: 65.0,
            thermal_guard: true,
            derate_from_c: 55.0,
            min_derate: 0.4,
            bus_stall_grace_s: 5.0,
            voltage_range_v: [9.0, 13.5],
            sit_height_m: 0.03,
            geometry: RobotGeometry::paper(),
            servos: None,
            controller: ControllerParams::default(),
            action: None,
            sim_servo_params: None,
        }
    }
}

fn range(field: &str, value: f64, lo: f64, hi: f64) -> Result<()> {
    if value >= lo && value <= hi {
        Ok(())
    } else {
        Err(Error::OutOfRange {
            context: "config",
            field: field.into(),
            value,
            min: lo,
            max: hi,
        })
    }
}

/// Checks that every array of `input` (the TOML as written) has the length of the same
/// array in `parsed` (the typed config written back): a fixed-size field takes its first
/// values and would silently drop the rest. `path` names the field in the message.
fn exact_lengths(input: &toml::Value, parsed: &toml::Value, path: &str) -> Result<()> {
    match (input, parsed) {
        (toml::Value::Table(a), toml::Value::Table(b)) => {
            for (key, v) in a {
                if let Some(w) = b.get(key) {
                    let sub = if path.is_empty() {
                        key.clone()
                    } else {
                        format!("{path}.{key}")
                    };
                    exact_lengths(v, w, &sub)?;
                }
            }
            Ok(())
        }
        (toml::Value::Array(a), toml::Value::Array(b)) => {
            if a.len() != b.len() {
                return Err(Error::ConfigLength {
                    field: path.into(),
                    given: a.len(),
                    expected: b.len(),
                });
            }
            for (i, (v, w)) in a.iter().zip(b).enumerate() {
                exact_lengths(v, w, &format!("{path}[{i}]"))?;
            }
            Ok(())
        }
        _ => Ok(()),
    }
}

impl RobotConfig {
    /// Reads and validates a config file; `None` gives the default.
    pub fn load(path: Option<&Path>) -> Result<Self> {
        let cfg: RobotConfig = match path {
            None => RobotConfig::default(),
            Some(p) => {
                let text =
                    hexapod_core::files::read_text(p).map_err(|source| Error::ConfigRead {
                        path: p.to_path_buf(),
                        source,
                    })?;
                Self::parse(&text).map_err(|e| Error::ConfigFile {
                    path: p.to_path_buf(),
                    source: Box::new(e),
                })?
            }
        };
        cfg.validate()?;
        Ok(cfg)
    }

    /// Parses TOML text (not yet validated): unknown fields are refused, and so is an
    /// array with more values than its field holds.
    pub fn parse(text: &str) -> Result<Self> {
        let syntax = |e: &dyn std::fmt::Display| Error::ConfigSyntax(e.to_string());
        let cfg: RobotConfig = toml::from_str(text).map_err(|e| syntax(&e))?;
        let input: toml::Table = toml::from_str(text).map_err(|e| syntax(&e))?;
        let parsed = toml::Value::try_from(&cfg).map_err(|e| syntax(&e))?;
        exact_lengths(&toml::Value::Table(input), &parsed, "")?;
        Ok(cfg)
    }

    /// Checks every field; the message names the field, its value and the allowed range.
    pub fn validate(&self) -> Result<()> {
        if !AX12_BAUDS.contains(&self.baud) {
            return Err(Error::ConfigBaud {
                baud: self.baud,
                allowed: &AX12_BAUDS,
            });
        }
        range("loop_hz", self.loop_hz, 1.0, 200.0)?;
        range("return_delay_us", self.return_delay_us as f64, 0.0, 508.0)?;
        // A telemetry read that cannot fit the cycle is never made: the runtime would walk
        // blind to faults and resets.
        range(
            &format!(
                "latency_us (a telemetry read must fit one cycle at loop_hz = {} and baud = {})",
                self.loop_hz, self.baud
            ),
            self.latency_us as f64,
            0.0,
            self.max_latency_us().min(100_000) as f64,
        )?;
        range("retries", f64::from(self.retries), 0.0, 10.0)?;
        range("health_every", self.health_every as f64, 1.0, 1000.0)?;
        range(
            "max_missed_replies",
            f64::from(self.max_missed_replies),
            1.0,
            1000.0,
        )?;
        range("pose_speed_rad_s", self.pose_speed_rad_s, 0.05, 3.0)?;
        range("settle_timeout_s", self.settle_timeout_s, 0.1, 60.0)?;
        range("watchdog_s", self.watchdog_s, 0.05, 60.0)?;
        range("max_temperature_c", self.max_temperature_c, 20.0, 85.0)?;
        range(
            "derate_from_c",
            self.derate_from_c,
            0.0,
            self.max_temperature_c - 1.0,
        )?;
        range("min_derate", self.min_derate, 0.1, 1.0)?;
        range("bus_stall_grace_s", self.bus_stall_grace_s, 0.0, 60.0)?;
        range("voltage_range_v[0]", self.voltage_range_v[0], 5.0, 16.0)?;
        range(
            "voltage_range_v[1]",
            self.voltage_range_v[1],
            self.voltage_range_v[0],
            16.0,
        )?;
        range(
            "sit_height_m",
            self.sit_height_m,
            0.0,
            self.geometry.body_height_m,
        )?;
        let core = |source| Error::ConfigCore { part: "", source };
        self.geometry.validate().map_err(core)?;
        self.servo_map().validate().map_err(core)?;
        let spec = self.pipeline_spec(&PipelineSpec::default());
        Controller::new(
            self.geometry.clone(),
            self.servo_map(),
            spec.controller_params(),
        )
        .map_err(|source| Error::ConfigCore {
            part: "controller: ",
            source,
        })?;
        spec.validate().map_err(core)?;
        Ok(())
    }

    /// The largest `latency_us` at which one telemetry read still fits a cycle at this
    /// `loop_hz`, `baud` and `return_delay_us` \[µs]: the runtime starts a read only if,
    /// after the cycle's own work ([`PRE_READ_ALLOWANCE_US`]) and its SYNC_WRITE, the whole
    /// first attempt (its reply timeout and the wait for a late reply, twice the timeout)
    /// ends before the cycle's reserve (`runtime::telemetry`). At the defaults (50 Hz,
    /// 1 Mbaud, 500 µs) it is 7560 µs; below
    /// about half of it, the Torque Enable watch and a round-robin read both fit every cycle
    /// even when every reply is missed.
    pub fn max_latency_us(&self) -> u64 {
        let bus = BusConfig {
            baud: self.baud,
            latency_us: 0,
            return_delay_us: self.return_delay_us,
            ..BusConfig::default()
        };
        let write_us = bus.wire_time_us(
            SYNC_WRITE_OVERHEAD_BYTES + SYNC_WRITE_ENTRY_BYTES * hexapod_core::NUM_JOINTS,
        );
        let budget_us =
            1e6 / self.loop_hz * (1.0 - CYCLE_RESERVE_FRACTION) - write_us - PRE_READ_ALLOWANCE_US;
        // The largest of the reads the cycle makes (the motion block).
        let (tx, rx) = Block::Motion.request_reply_bytes();
        let fixed_us = bus.reply_timeout_us(tx, rx) as f64;
        (budget_us / 2.0 - fixed_us).floor().max(0.0) as u64
    }

    /// The robot's pipeline spec for a policy trained with `trained`: the policy's, with
    /// this config's controller (its estimator included), servo encoding and (if it has one) action table laid over
    /// it. A policy runs here only if the two agree ([`PipelineSpec::first_difference`]).
    pub fn pipeline_spec(&self, trained: &PipelineSpec) -> PipelineSpec {
        PipelineSpec {
            cpg: self.controller.cpg,
            trajectory: self.controller.trajectory,
            limits: self.controller.limits,
            estimator: self.controller.estimator,
            servo: self.servo_map().params,
            action: self.action.unwrap_or(trained.action),
            ..*trained
        }
    }

    /// The servo map.
    pub fn servo_map(&self) -> ServoMap {
        self.servos
            .clone()
            .unwrap_or_else(|| ServoMap::for_geometry(&self.geometry))
    }

    /// Control period \[s].
    pub fn period_s(&self) -> f64 {
        1.0 / self.loop_hz
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid_and_errors_name_the_field() {
        RobotConfig::default().validate().unwrap();
        let bad: RobotConfig = toml::from_str("loop_hz = 500.0").unwrap();
        let e = bad.validate().unwrap_err();
        assert_eq!(
            e.to_string(),
            "config: loop_hz = 500 is out of range: allowed 1 ..= 200"
        );
        let bad: RobotConfig = toml::from_str("baud = 115200").unwrap();
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .contains("baud = 115200"));
        assert!(toml::from_str::<RobotConfig>("lop_hz = 5.0").is_err());
        let e = toml::from_str::<RobotConfig>("stop = \"drop\"").unwrap_err();
        assert!(e.to_string().contains("hold"), "{e}");
    }

    #[test]
    fn a_latency_whose_telemetry_read_cannot_fit_the_cycle_is_refused_with_its_bound() {
        // 50 Hz: 18 ms before the reserve, 0.5 ms of the cycle's own work, 0.98 ms of
        // SYNC_WRITE, then twice the reply timeout of a motion read (0.2 ms on the wire,
        // 0.5 ms return delay, the latency).
        let cfg = RobotConfig::default();
        assert_eq!(cfg.max_latency_us(), 7560);
        for ok in [0, 2_000, 5_000, 7_560] {
            RobotConfig::parse(&format!("latency_us = {ok}"))
                .unwrap()
                .validate()
                .unwrap();
        }
        let e = RobotConfig::parse("latency_us = 7561")
            .unwrap()
            .validate()
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "config: latency_us (a telemetry read must fit one cycle at loop_hz = 50 and \
             baud = 1000000) = 7561 is out of range: allowed 0 ..= 7560"
        );
        // A slower loop leaves room for a slow adapter (an FTDI latency timer at 16 ms).
        let slow = RobotConfig::parse("loop_hz = 20.0\nlatency_us = 16000").unwrap();
        assert_eq!(slow.max_latency_us(), 21_060);
        slow.validate().unwrap();
        // A faster loop, a longer return delay and a slower baud each lower the bound.
        for (text, bound) in [
            ("loop_hz = 100.0", 3060),
            ("return_delay_us = 0", 8060),
            ("baud = 200000", 4800),
            // At 57 600 baud the goals' SYNC_WRITE alone takes 17 of the 18 ms.
            ("baud = 57600", 0),
        ] {
            let cfg = RobotConfig::parse(text).unwrap();
            assert_eq!(cfg.max_latency_us(), bound, "{text}");
        }
        // At 200 Hz the cycle holds no read at the default latency.
        let e = RobotConfig::parse("loop_hz = 200.0").unwrap().validate();
        assert!(e.unwrap_err().to_string().contains("latency_us"));
    }

    #[test]
    fn a_policy_whose_estimator_differs_from_the_configs_is_refused_naming_the_field() {
        use hexapod_core::spec::PipelineSpec;
        let cfg = RobotConfig::default();
        let trained = PipelineSpec::default();
        assert_eq!(trained.first_difference(&cfg.pipeline_spec(&trained)), None);
        // The runtime estimates contact with the config's estimator: a policy trained with
        // another sees other observations, so the two specs must differ there.
        let mut other = trained;
        other.estimator.contact_height_m = 0.02;
        let d = other
            .first_difference(&cfg.pipeline_spec(&other))
            .expect("a difference");
        assert!(d.contains("estimator.contact_height_m"), "{d}");
        let cfg = RobotConfig::parse("[controller.estimator]\ncontact_height_m = 0.02\n").unwrap();
        assert_eq!(other.first_difference(&cfg.pipeline_spec(&other)), None);
    }

    #[test]
    fn on_servo_reset_defaults_to_stop_takes_reinit_and_refuses_others_naming_the_choices() {
        assert_eq!(RobotConfig::default().on_servo_reset, ResetAction::Stop);
        let cfg = RobotConfig::parse("on_servo_reset = \"reinit\"").unwrap();
        assert_eq!(cfg.on_servo_reset, ResetAction::Reinit);
        cfg.validate().unwrap();
        assert_eq!(
            RobotConfig::parse("on_servo_reset = \"stop\"")
                .unwrap()
                .on_servo_reset,
            ResetAction::Stop
        );
        // Written back as it is read (a calibrated config keeps it).
        let text = toml::to_string(&cfg).unwrap();
        assert!(text.contains("on_servo_reset = \"reinit\""), "{text}");
        for bad in ["\"restart\"", "\"Reinit\"", "1"] {
            let e = RobotConfig::parse(&format!("on_servo_reset = {bad}"))
                .unwrap_err()
                .to_string();
            // The field (the quoted line), the value and the allowed values.
            assert!(e.contains(&format!("on_servo_reset = {bad}")), "{e}");
            if bad.starts_with('"') {
                assert!(e.contains("expected `stop` or `reinit`"), "{e}");
            }
        }
    }

    #[test]
    fn the_thermal_guard_and_bus_stall_fields_are_checked_against_their_ranges() {
        let cfg = RobotConfig::default();
        assert!(cfg.thermal_guard);
        for (text, message) in [
            (
                "derate_from_c = 65.0",
                "config: derate_from_c = 65 is out of range: allowed 0 ..= 64",
            ),
            (
                "max_temperature_c = 50.0",
                "config: derate_from_c = 55 is out of range: allowed 0 ..= 49",
            ),
            (
                "min_derate = 0.05",
                "config: min_derate = 0.05 is out of range: allowed 0.1 ..= 1",
            ),
            (
                "bus_stall_grace_s = 61.0",
                "config: bus_stall_grace_s = 61 is out of range: allowed 0 ..= 60",
            ),
            (
                "min_derate = nan",
                "config: min_derate = NaN is out of range: allowed 0.1 ..= 1",
            ),
        ] {
            let e = RobotConfig::parse(text).unwrap().validate().unwrap_err();
            assert_eq!(e.to_string(), message, "{text}");
        }
        let cfg = RobotConfig::parse("thermal_guard = false\nderate_from_c = 60.0").unwrap();
        cfg.validate().unwrap();
        assert!(!cfg.thermal_guard);
        assert!(RobotConfig::parse("thermal_guard = 1").is_err());
    }

    #[test]
    fn arrays_longer_than_their_field_are_refused_with_the_field() {
        let e = RobotConfig::parse("voltage_range_v = [9.0, 13.5, 14.0]").unwrap_err();
        assert_eq!(
            e.to_string(),
            "config: voltage_range_v has 3 values, expected 2"
        );
        let e =
            RobotConfig::parse("[geometry]\nmount_angles_rad = [0, 1, 2, 3, 4, 5, 6]").unwrap_err();
        assert_eq!(
            e.to_string(),
            "config: geometry.mount_angles_rad has 7 values, expected 6"
        );
        // 18 joints parse; a 19th or a third limit does not.
        let cfg = RobotConfig {
            servos: Some(ServoMap::for_geometry(&RobotGeometry::paper())),
            ..RobotConfig::default()
        };
        let text = toml::to_string(&cfg).unwrap();
        RobotConfig::parse(&text).unwrap();
        let last = text.rfind("[[servos.joints]]").unwrap();
        let len = text[last + 1..]
            .find("\n[")
            .map_or(text.len() - last, |n| n + 2);
        let block = &text[last..last + len];
        let nineteen = format!("{}{block}{}", &text[..last + len], &text[last + len..]);
        let e = RobotConfig::parse(&nineteen).unwrap_err();
        assert_eq!(
            e.to_string(),
            "config: servos.joints has 19 values, expected 18"
        );
        let three = text.replacen("\nlimits_rad = [", "\nlimits_rad = [0.0, ", 1);
        let e = RobotConfig::parse(&three).unwrap_err();
        assert_eq!(
            e.to_string(),
            "config: servos.joints[0].limits_rad has 3 values, expected 2"
        );
        // Shorter arrays were refused already, by the parser.
        assert!(RobotConfig::parse("voltage_range_v = [9.0]").is_err());
    }
}
