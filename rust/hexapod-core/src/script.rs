//! Command scripts: a timed list of commands as CSV text, one command per line,
//!
//! ```text
//! # t_s, gait, step_size_m, step_height_m, direction_rad, turn, frequency_hz
//! 0.0, tripod, 0.04, 0.02, 0.0, 0.0, 1.0
//! 4.0, wave,   0.04, 0.02, 0.0, 0.0, 1.0
//! ```
//!
//! A line may add the posture (`crate::controller::posture`) in five more fields, each
//! shared by all legs: `body_height_m, body_shift_x_m, body_shift_y_m, foot_radial_m,
//! foot_tangential_m`; a gait name may be a four-leg one (`four_leg:LF+LM`).
//!
//! Blank lines and lines starting with `#` are ignored; times must not decrease. The same
//! script drives the golden test here, the Python parity tests and the robot runtime, so all
//! of them can be compared on one command stream.

use crate::controller::{Command, Controller, Posture, TickOutput};
use crate::error::{Error, Result};
use crate::gait::Gait;
use crate::NUM_LEGS;

/// One timed command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScriptEntry {
    /// When the command takes effect \[s].
    pub t_s: f64,
    /// The command.
    pub command: Command,
}

/// Parses a script; errors name the line and the field.
pub fn parse(text: &str) -> Result<Vec<ScriptEntry>> {
    let mut out: Vec<ScriptEntry> = Vec::new();
    for (n, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let bad = |reason: String| Error::InvalidConfig {
            field: format!("script line {}", n + 1),
            reason,
        };
        if fields.len() != 7 && fields.len() != 12 {
            return Err(bad(format!(
                "expected 7 comma-separated fields (12 with the posture), found {}",
                fields.len()
            )));
        }
        let num = |k: usize, name: &str| -> Result<f64> {
            fields[k]
                .parse::<f64>()
                .map_err(|_| bad(format!("{name} = {:?} is not a number", fields[k])))
        };
        let t_s = num(0, "t_s")?;
        if !t_s.is_finite() || t_s < 0.0 || out.last().is_some_and(|e| t_s < e.t_s) {
            return Err(bad(format!(
                "t_s = {t_s} must be finite, >= 0 and not decrease"
            )));
        }
        let gait = Gait::by_name(fields[1]).map_err(|e| bad(e.to_string()))?;
        let command = Command {
            gait,
            step_size_m: [num(2, "step_size_m")?; NUM_LEGS],
            step_height_m: [num(3, "step_height_m")?; NUM_LEGS],
            direction_rad: num(4, "direction_rad")?,
            turn: num(5, "turn")?,
            frequency_hz: num(6, "frequency_hz")?,
            posture: if fields.len() == 12 {
                Posture {
                    body_height_m: num(7, "body_height_m")?,
                    body_shift_m: [num(8, "body_shift_x_m")?, num(9, "body_shift_y_m")?],
                    foot_radial_m: [num(10, "foot_radial_m")?; NUM_LEGS],
                    foot_tangential_m: [num(11, "foot_tangential_m")?; NUM_LEGS],
                }
            } else {
                Posture::default()
            },
        };
        out.push(ScriptEntry { t_s, command });
    }
    Ok(out)
}

/// Runs `script` on `controller` for `duration_s` in ticks of `dt`, calling `each` after
/// every tick. A command takes effect at the first tick that starts at or after its time.
/// The commands are checked before the first tick, so a bad script runs nothing.
pub fn run(
    controller: &mut Controller,
    script: &[ScriptEntry],
    duration_s: f64,
    dt: f64,
    mut each: impl FnMut(&TickOutput),
) -> Result<()> {
    for (k, e) in script.iter().enumerate() {
        controller
            .check_command(&e.command)
            .map_err(|err| Error::InvalidConfig {
                field: format!("script entry {k}"),
                reason: err.to_string(),
            })?;
    }
    let ticks = (duration_s / dt).round() as usize;
    let mut next = 0;
    let mut out = TickOutput::default();
    for k in 0..ticks {
        let t = k as f64 * dt;
        while next < script.len() && script[next].t_s <= t + 1e-9 {
            controller.set_command(&script[next].command)?;
            next += 1;
        }
        controller.tick(dt, &mut out)?;
        each(&out);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_may_carry_the_posture_and_a_four_leg_gait() {
        let s = parse(
            "# t, gait, ...\n0, tripod, 0.04, 0.02, 0, 0, 1\n\
             2, four_leg:LF+LM, 0.03, 0.02, 0, 0, 0.8, -0.01, -0.02, 0.03, 0.01, -0.005\n",
        )
        .unwrap();
        assert_eq!(s.len(), 2);
        assert_eq!(s[0].command.posture, Posture::default());
        let c = s[1].command;
        assert_eq!(c.gait, Gait::four_leg([0, 1]).unwrap());
        assert_eq!(c.posture.body_height_m, -0.01);
        assert_eq!(c.posture.body_shift_m, [-0.02, 0.03]);
        assert_eq!(c.posture.foot_radial_m, [0.01; NUM_LEGS]);
        assert_eq!(c.posture.foot_tangential_m, [-0.005; NUM_LEGS]);
        let e = parse("0, tripod, 0.04, 0.02, 0, 0, 1, 0.01\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("12 with the posture"), "{e}");
        let e = parse("0, tripod, 0.04, 0.02, 0, 0, 1, 0, 0, x, 0, 0\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("body_shift_y_m"), "{e}");
    }
}
