//! The thermal guard (config `thermal_guard`): as the hottest servo nears
//! `max_temperature_c`, the walk's step height and stepping frequency are lowered, one step
//! a degree from `derate_from_c` on, down to `min_derate` of the command's at the last degree
//! before the limit; as it cools they are restored step by step, each step 1 °C below the
//! temperature that set it (a hysteresis, so that a reading that flickers between two
//! degrees does not flicker the gait). The stop above `max_temperature_c` stays.
//!
//! The temperatures are the servos' Present Temperature from the telemetry's health reads
//! (every `health_every` rounds). A derated command goes through the controller's
//! `set_command`, like any command, so it is checked against the command limits; the
//! frequency is not lowered below the limits' lowest. Each step is a `derate` or `restore`
//! event naming the servo and its temperature.

use super::Runtime;
use crate::cycle::ReadResult;
use hexapod_core::controller::Command;
use hexapod_core::NUM_JOINTS;

/// A restore waits until the servo is this much cooler than the step's threshold [°C].
pub const RESTORE_HYSTERESIS_C: f64 = 1.0;

/// The guard's state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Guard {
    /// Each joint's latest Present Temperature [°C].
    temperature_c: [Option<f64>; NUM_JOINTS],
    /// Derating steps taken (0: the full command).
    level: u32,
    /// The command the source asked for, before derating.
    requested: Option<Command>,
}

impl Runtime {
    /// Steps between `derate_from_c` and `max_temperature_c` (one a degree, at least one).
    fn derate_steps(&self) -> u32 {
        (self.cfg.max_temperature_c - self.cfg.derate_from_c)
            .ceil()
            .max(1.0) as u32
    }

    /// The step of a servo at `celsius`: 0 below `derate_from_c`, then one more a degree.
    fn derate_level(&self, celsius: f64) -> u32 {
        let over = celsius - self.cfg.derate_from_c;
        if !self.cfg.thermal_guard || over.is_nan() || over < 0.0 {
            0
        } else {
            (over.floor() as u32)
                .saturating_add(1)
                .min(self.derate_steps())
        }
    }

    /// The fraction of the step height and frequency kept at `level`.
    fn derate_factor(&self, level: u32) -> f64 {
        let n = f64::from(self.derate_steps());
        1.0 - (1.0 - self.cfg.min_derate) * f64::from(level.min(self.derate_steps())) / n
    }

    /// The fraction of the commanded step height and frequency the walk has now (1: none
    /// taken off).
    pub fn derate(&self) -> f64 {
        self.derate_factor(self.guard.level)
    }

    /// `c` with its step heights and frequency at `factor` (the frequency not below the
    /// limits' lowest, nor raised to it).
    fn derated(&self, c: &Command, factor: f64) -> Command {
        if factor >= 1.0 {
            return *c;
        }
        let lowest = self.ctl.params().limits.frequency_range_hz.0;
        let mut d = *c;
        for h in d.step_height_m.iter_mut() {
            *h *= factor;
        }
        d.frequency_hz = (c.frequency_hz * factor).max(lowest.min(c.frequency_hz));
        d
    }

    /// A walking command from the source, derated as the guard says, through the
    /// controller's checks; a refused command changes nothing.
    pub(crate) fn set_walk_command(&mut self, c: &Command) -> hexapod_core::Result<()> {
        let d = self.derated(c, self.derate());
        self.ctl.set_command(&d)?;
        self.guard.requested = Some(*c);
        Ok(())
    }

    /// Notes this cycle's temperature reads; then, if the hottest servo's step has changed,
    /// logs it and, while the controller walks the source's command (`walking`, not
    /// stopped by the watchdog), sets that command derated anew.
    pub(crate) fn guard_temperatures(&mut self, walking: bool) {
        for r in &self.results {
            if let ReadResult::Health {
                id, temperature_c, ..
            } = *r
            {
                if let Some(k) = self.joint_of(id) {
                    self.guard.temperature_c[k] = Some(temperature_c);
                }
            }
        }
        let Some((k, celsius)) = self
            .guard
            .temperature_c
            .iter()
            .enumerate()
            .filter_map(|(k, t)| t.map(|t| (k, t)))
            .max_by(|a, b| a.1.total_cmp(&b.1))
        else {
            return;
        };
        let old = self.guard.level;
        let new = if self.derate_level(celsius) > old {
            self.derate_level(celsius)
        } else {
            self.derate_level(celsius + RESTORE_HYSTERESIS_C).min(old)
        };
        if new == old {
            return;
        }
        let (before, after) = (self.derate_factor(old), self.derate_factor(new));
        self.guard.level = new;
        let id = self.ids[k];
        let n = self.derate_steps();
        let pct = 100.0 * after;
        if new > old {
            self.event(
                "derate",
                &format!(
                    "servo {id} at {celsius:.0} °C (derating from {} °C, stop above {} °C): step height and frequency at {pct:.0} % (step {new}/{n})",
                    self.cfg.derate_from_c, self.cfg.max_temperature_c
                ),
            );
        } else if new == 0 {
            self.event(
                "restore",
                &format!(
                    "servo {id} at {celsius:.0} °C, the hottest, cooled below {} °C: step height and frequency back to 100 %",
                    self.cfg.derate_from_c
                ),
            );
        } else {
            self.event(
                "restore",
                &format!(
                    "servo {id} at {celsius:.0} °C: step height and frequency back to {pct:.0} % (step {new}/{n})"
                ),
            );
        }
        let Some(req) = self.guard.requested else {
            return;
        };
        if walking && *self.ctl.command() == self.derated(&req, before) {
            let d = self.derated(&req, after);
            if let Err(e) = self.ctl.set_command(&d) {
                self.event("rejected", &format!("derated command: {e}"));
            }
        }
    }
}
