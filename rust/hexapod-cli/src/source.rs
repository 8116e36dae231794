//! Command sources of `hexapod walk`: the flags, stdin lines and command scripts.
//!
//! # The line format (stdin)
//! One command per line, `key=value` pairs separated by spaces; keys not given keep their
//! value, so a joystick bridge can send only what changed:
//!
//! ```text
//! gait=tripod step=0.04 height=0.03 dir=0 turn=0 freq=1.0
//! step=0.02,0.02,0.02,0.04,0.04,0.04      # six values: per leg (LF LM LR RR RM RF)
//! dir_deg=90                               # direction of travel in degrees (0 forward, 90 left)
//! vx=0.05 vy=0 yaw=0.2                     # the task command a replayed policy tracks
//! stop                                     # stop walking, settle, end
//! ```
//!
//! An empty line is a keep-alive (it resets the watchdog). `#` starts a comment. A line with
//! an error is refused as a whole, with the field, the value and the allowed range, and the
//! command in force does not change.

use crate::runtime::{CommandSource, CycleView, SourceEvent};
use hexapod_core::controller::{Command, Controller};
use hexapod_core::gait::Gait;
use hexapod_core::script::ScriptEntry;
use std::io::BufRead;
use std::sync::mpsc::{Receiver, TryRecvError};

/// What a line asks for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Line {
    /// A (possibly unchanged) command and task command.
    Update,
    /// Keep-alive.
    Alive,
    /// Stop.
    Stop,
}

fn number(key: &str, v: &str) -> Result<f64, String> {
    match v.parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        _ => Err(format!("{key} = {v:?} is not a finite number")),
    }
}

fn six(key: &str, v: &str) -> Result<[f64; 6], String> {
    let parts: Vec<&str> = v.split(',').collect();
    match parts.len() {
        1 => Ok([number(key, v)?; 6]),
        6 => {
            let mut out = [0.0; 6];
            for (o, p) in out.iter_mut().zip(parts) {
                *o = number(key, p)?;
            }
            Ok(out)
        }
        n => Err(format!("{key} has {n} values: give one or six")),
    }
}

/// Applies one line to a copy of `cmd` and `task`; checked against `controller`'s limits
/// before anything changes.
pub fn apply_line(
    line: &str,
    controller: &Controller,
    cmd: &mut Command,
    task: &mut [f64; 3],
) -> Result<Line, String> {
    let text = line.split('#').next().unwrap_or("").trim();
    if text.is_empty() {
        return Ok(Line::Alive);
    }
    if text == "stop" {
        return Ok(Line::Stop);
    }
    let mut c = *cmd;
    let mut t = *task;
    for tok in text.split_whitespace() {
        let (key, v) = tok
            .split_once('=')
            .ok_or_else(|| format!("{tok:?}: expected key=value (or `stop`)"))?;
        match key {
            "gait" => c.gait = Gait::by_name(v).map_err(|e| e.to_string())?,
            "step" => c.step_size_m = six(key, v)?,
            "height" => c.step_height_m = six(key, v)?,
            "dir" => c.direction_rad = number(key, v)?,
            "dir_deg" => c.direction_rad = number(key, v)?.to_radians(),
            "turn" => c.turn = number(key, v)?,
            "freq" => c.frequency_hz = number(key, v)?,
            "vx" => t[0] = number(key, v)?,
            "vy" => t[1] = number(key, v)?,
            "yaw" => t[2] = number(key, v)?,
            _ => {
                return Err(format!(
                    "unknown key {key:?}: expected gait, step, height, dir, dir_deg, turn, freq, vx, vy, yaw"
                ))
            }
        }
    }
    controller.check_command(&c).map_err(|e| e.to_string())?;
    *cmd = c;
    *task = t;
    Ok(Line::Update)
}

/// Reads stdin on a thread; lines arrive through a channel, EOF closes it.
pub fn stdin_lines() -> Receiver<String> {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in std::io::stdin().lock().lines() {
            let Ok(line) = line else { break };
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    rx
}

/// The command from the flags, optionally changed live by stdin lines.
pub struct FlagSource {
    /// The command in force.
    pub command: Command,
    /// The task command (for a policy).
    pub task: [f64; 3],
    lines: Option<Receiver<String>>,
    sent: bool,
    duration_s: Option<f64>,
}

impl FlagSource {
    /// From the flags; `lines`: stdin (then the watchdog applies and EOF ends the walk).
    pub fn new(command: Command, lines: Option<Receiver<String>>, duration_s: Option<f64>) -> Self {
        FlagSource {
            command,
            task: [0.0; 3],
            lines,
            sent: false,
            duration_s,
        }
    }

    /// Drains the lines that arrived; the event of the last one.
    pub fn drain(&mut self, controller: &Controller) -> SourceEvent {
        let mut event = SourceEvent::Idle;
        let Some(rx) = self.lines.as_ref() else {
            return event;
        };
        loop {
            match rx.try_recv() {
                Ok(line) => {
                    match apply_line(&line, controller, &mut self.command, &mut self.task) {
                        Ok(Line::Update) => event = SourceEvent::Command(self.command),
                        Ok(Line::Alive) => {
                            if event == SourceEvent::Idle {
                                event = SourceEvent::Alive;
                            }
                        }
                        Ok(Line::Stop) => return SourceEvent::End,
                        Err(e) => {
                            eprintln!("rejected: {e}");
                            if event == SourceEvent::Idle {
                                event = SourceEvent::Alive;
                            }
                        }
                    }
                }
                Err(TryRecvError::Empty) => return event,
                Err(TryRecvError::Disconnected) => return SourceEvent::End,
            }
        }
    }
}

impl CommandSource for FlagSource {
    fn poll(&mut self, view: &CycleView<'_>) -> SourceEvent {
        if self.duration_s.is_some_and(|d| view.t_s >= d) {
            return SourceEvent::End;
        }
        if !self.sent {
            self.sent = true;
            let _ = self.drain(view.controller);
            return SourceEvent::Command(self.command);
        }
        self.drain(view.controller)
    }

    fn watched(&self) -> bool {
        self.lines.is_some()
    }
}

/// A command script (`hexapod_core::script`), timed by cycles: entry `t_s` takes effect at
/// the first cycle starting at or after it, exactly as `script::run` in the simulation.
pub struct ScriptSource {
    entries: Vec<ScriptEntry>,
    next: usize,
    period_s: f64,
    duration_s: f64,
}

impl ScriptSource {
    /// A script run for `duration_s` at the loop period.
    pub fn new(entries: Vec<ScriptEntry>, period_s: f64, duration_s: f64) -> Self {
        ScriptSource {
            entries,
            next: 0,
            period_s,
            duration_s,
        }
    }
}

impl CommandSource for ScriptSource {
    fn poll(&mut self, view: &CycleView<'_>) -> SourceEvent {
        let t = view.cycle as f64 * self.period_s;
        let ticks = (self.duration_s / self.period_s).round() as u64;
        if view.cycle >= ticks {
            return SourceEvent::End;
        }
        let mut event = SourceEvent::Alive;
        while self.next < self.entries.len() && self.entries[self.next].t_s <= t + 1e-9 {
            event = SourceEvent::Command(self.entries[self.next].command);
            self.next += 1;
        }
        event
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_update_only_what_they_name_and_errors_change_nothing() {
        let ctl = Controller::paper().unwrap();
        let mut cmd = Command::default();
        let mut task = [0.0; 3];
        let r = apply_line(
            "gait=wave step=0.04 freq=1.5 vx=0.1",
            &ctl,
            &mut cmd,
            &mut task,
        );
        assert_eq!(r, Ok(Line::Update));
        assert_eq!(cmd.gait, Gait::wave());
        assert_eq!(cmd.step_size_m, [0.04; 6]);
        assert_eq!(cmd.frequency_hz, 1.5);
        assert_eq!(task, [0.1, 0.0, 0.0]);
        let before = cmd;
        let e = apply_line("step=0.5 height=0.01", &ctl, &mut cmd, &mut task).unwrap_err();
        assert!(
            e.contains("command.step_size_m[0] = 0.5 is out of range"),
            "{e}"
        );
        assert_eq!(cmd, before);
        assert!(apply_line("step=0.01,0.02", &ctl, &mut cmd, &mut task).is_err());
        assert!(apply_line("speed=3", &ctl, &mut cmd, &mut task)
            .unwrap_err()
            .contains("unknown key"));
        assert!(apply_line("gait=gallop", &ctl, &mut cmd, &mut task).is_err());
        assert_eq!(
            apply_line("  # comment", &ctl, &mut cmd, &mut task),
            Ok(Line::Alive)
        );
        assert_eq!(
            apply_line("stop", &ctl, &mut cmd, &mut task),
            Ok(Line::Stop)
        );
        apply_line(
            "dir_deg=90 step=0,0,0,0.01,0.01,0.01",
            &ctl,
            &mut cmd,
            &mut task,
        )
        .unwrap();
        assert!((cmd.direction_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert_eq!(cmd.step_size_m[3], 0.01);
    }
}
