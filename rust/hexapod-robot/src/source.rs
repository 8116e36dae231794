//! Command sources of `hexapod walk`: the flags, stdin lines and command scripts.
//!
//! # The line format (stdin)
//! One command per line, `key=value` pairs separated by spaces; keys not given keep their
//! value, so a joystick bridge can send only what changed:
//!
//! ```text
//! gait=tripod step_size=0.04 step_height=0.03 direction=0 turn=0 frequency=1.0
//! step_size=0.02,0.02,0.02,0.04,0.04,0.04 # six values: per leg (LF LM LR RR RM RF)
//! direction_deg=90                        # direction of travel in degrees (0 forward, 90 left)
//! vx=0.05 vy=0 yaw=0.2                    # the task command a replayed policy tracks
//! ```
//!
//! The keys are the command's names everywhere (the Python keywords, the log's `command`):
//! `step_size` \[m], `step_height` \[m], `direction` \[rad], `turn`, `frequency` \[Hz].
//!
//! ```text
//! stop                                     # stop walking, settle, end
//! ```
//!
//! An empty line is a keep-alive (it resets the watchdog). `#` starts a comment. A line with
//! an error is refused as a whole, with the field, the value and the allowed range, and the
//! command in force does not change; the walk goes on.
//!
//! Limits: a line is at most [`MAX_LINE_BYTES`] (4 KiB) long; a longer one is refused
//! without being buffered whole (its bytes are skipped up to the next newline), and so is a
//! line that is not UTF-8. A refusal echoes at most [`ECHO_CHARS`] characters of the line.
//! Lines are read on their own thread and queue up to [`LINE_QUEUE`] deep (then the reader
//! waits); the control thread takes at most [`MAX_LINES_PER_CYCLE`] per cycle.

use crate::error::Error;
use crate::runtime::{CommandSource, CycleView, SourceEvent};
use hexapod_core::controller::{Command, Controller};
use hexapod_core::gait::Gait;
use hexapod_core::script::ScriptEntry;
use std::io::BufRead;
use std::sync::mpsc::{Receiver, TryRecvError};

/// Longest stdin line taken \[bytes], newline excluded.
pub const MAX_LINE_BYTES: usize = 4096;
/// Most characters of a refused line echoed in its message.
pub const ECHO_CHARS: usize = 60;
/// Lines read ahead of the control thread; the reader waits when the queue is full.
pub const LINE_QUEUE: usize = 64;
/// Most lines the control thread takes in one cycle; the rest wait for the next cycle.
pub const MAX_LINES_PER_CYCLE: usize = 16;

/// Why a stdin line was refused before it was parsed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Refusal {
    /// The line is not UTF-8.
    NotUtf8 {
        /// Line number (from 1).
        line: u64,
        /// Its start, invalid bytes replaced.
        echo: String,
    },
    /// The line is longer than [`MAX_LINE_BYTES`].
    TooLong {
        /// Line number (from 1).
        line: u64,
        /// Its start.
        echo: String,
    },
}

impl std::fmt::Display for Refusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Refusal::NotUtf8 { line, echo } => {
                write!(f, "stdin line {line} is not UTF-8: {echo:?}")
            }
            Refusal::TooLong { line, echo } => write!(
                f,
                "stdin line {line} is longer than {MAX_LINE_BYTES} bytes: {echo:?}…"
            ),
        }
    }
}

/// A line from stdin: its text, or why it was refused.
pub type StdinLine = Result<String, Refusal>;

/// At most [`ECHO_CHARS`] characters of `text`, cut at a character boundary.
pub fn echo(text: &str) -> &str {
    match text.char_indices().nth(ECHO_CHARS) {
        Some((i, _)) => &text[..i],
        None => text,
    }
}

fn echo_bytes(bytes: &[u8]) -> String {
    let start = &bytes[..bytes.len().min(4 * ECHO_CHARS)];
    echo(&String::from_utf8_lossy(start)).to_string()
}

/// Reads the next line of `input` into `buf` (cleared first) without ever holding more than
/// [`MAX_LINE_BYTES`] of it: a longer line is skipped to its newline and refused, a line
/// that is not UTF-8 is refused. `line` numbers the lines. `None` at the end of the input.
pub fn next_line<R: BufRead>(
    input: &mut R,
    buf: &mut Vec<u8>,
    line: u64,
) -> std::io::Result<Option<StdinLine>> {
    buf.clear();
    let mut too_long = false;
    let mut any = false;
    loop {
        let chunk = match input.fill_buf() {
            Ok(c) => c,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(e),
        };
        if chunk.is_empty() {
            if !any {
                return Ok(None);
            }
            break;
        }
        any = true;
        let (part, done) = match chunk.iter().position(|b| *b == b'\n') {
            Some(i) => (&chunk[..i], Some(i + 1)),
            None => (chunk, None),
        };
        if !too_long {
            let room = MAX_LINE_BYTES - buf.len();
            if part.len() > room {
                buf.extend_from_slice(&part[..room]);
                too_long = true;
            } else {
                buf.extend_from_slice(part);
            }
        }
        let used = done.unwrap_or(chunk.len());
        input.consume(used);
        if done.is_some() {
            break;
        }
    }
    if buf.last() == Some(&b'\r') {
        buf.pop();
    }
    if too_long {
        return Ok(Some(Err(Refusal::TooLong {
            line,
            echo: echo_bytes(buf),
        })));
    }
    Ok(Some(match std::str::from_utf8(buf) {
        Ok(text) => Ok(text.to_string()),
        Err(_) => Err(Refusal::NotUtf8 {
            line,
            echo: echo_bytes(buf),
        }),
    }))
}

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

fn number(key: &str, v: &str) -> Result<f64, Error> {
    match v.parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        _ => Err(Error::LineNumber {
            key: key.into(),
            value: v.into(),
        }),
    }
}

fn two(key: &str, v: &str) -> Result<[f64; 2], Error> {
    let parts: Vec<&str> = v.split(',').collect();
    match parts.as_slice() {
        [x, y] => Ok([number(key, x)?, number(key, y)?]),
        _ => Err(Error::LineValues {
            key: key.into(),
            given: parts.len(),
            expected: "two (x,y)",
        }),
    }
}

fn six(key: &str, v: &str) -> Result<[f64; 6], Error> {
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
        n => Err(Error::LineValues {
            key: key.into(),
            given: n,
            expected: "one or six",
        }),
    }
}

/// Most characters of a rejection message printed (the message quotes the line's tokens).
const MESSAGE_CHARS: usize = 4 * ECHO_CHARS;

/// `message`, cut to [`MESSAGE_CHARS`] characters.
fn echo_message(message: &str) -> std::borrow::Cow<'_, str> {
    match message.char_indices().nth(MESSAGE_CHARS) {
        Some((i, _)) => format!("{}…", &message[..i]).into(),
        None => message.into(),
    }
}

/// Applies one line to a copy of `cmd` and `task`; checked against `controller`'s limits
/// before anything changes.
pub fn apply_line(
    line: &str,
    controller: &Controller,
    cmd: &mut Command,
    task: &mut [f64; 3],
) -> Result<Line, Error> {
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
            .ok_or_else(|| Error::LineToken { token: tok.into() })?;
        match key {
            "gait" => c.gait = Gait::by_name(v)?,
            "step_size" => c.step_size_m = six(key, v)?,
            "step_height" => c.step_height_m = six(key, v)?,
            "direction" => c.direction_rad = number(key, v)?,
            "direction_deg" => c.direction_rad = number(key, v)?.to_radians(),
            "turn" => c.turn = number(key, v)?,
            "frequency" => c.frequency_hz = number(key, v)?,
            "body_height" => c.posture.body_height_m = number(key, v)?,
            "body_shift" => c.posture.body_shift_m = two(key, v)?,
            "foot_radial" => c.posture.foot_radial_m = six(key, v)?,
            "foot_tangential" => c.posture.foot_tangential_m = six(key, v)?,
            "vx" => t[0] = number(key, v)?,
            "vy" => t[1] = number(key, v)?,
            "yaw" => t[2] = number(key, v)?,
            _ => return Err(Error::LineKey { key: key.into() }),
        }
    }
    controller.check_command(&c)?;
    *cmd = c;
    *task = t;
    Ok(Line::Update)
}

/// Reads stdin on a thread ([`next_line`]); lines arrive through a bounded channel, the
/// end of stdin (or a read error) closes it.
pub fn stdin_lines() -> Receiver<StdinLine> {
    lines_of(std::io::stdin())
}

/// [`stdin_lines`] of any input.
pub fn lines_of<R: std::io::Read + Send + 'static>(input: R) -> Receiver<StdinLine> {
    let (tx, rx) = std::sync::mpsc::sync_channel(LINE_QUEUE);
    std::thread::spawn(move || {
        let mut input = std::io::BufReader::new(input);
        let mut buf = Vec::with_capacity(MAX_LINE_BYTES);
        let mut n = 0;
        loop {
            n += 1;
            match next_line(&mut input, &mut buf, n) {
                Ok(Some(line)) => {
                    if tx.send(line).is_err() {
                        break;
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    eprintln!("stdin: {e}: no more commands");
                    break;
                }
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
    lines: Option<Receiver<StdinLine>>,
    sent: bool,
    duration_s: Option<f64>,
}

impl FlagSource {
    /// From the flags; `lines`: stdin (then the watchdog applies and EOF ends the walk).
    pub fn new(
        command: Command,
        lines: Option<Receiver<StdinLine>>,
        duration_s: Option<f64>,
    ) -> Self {
        FlagSource {
            command,
            task: [0.0; 3],
            lines,
            sent: false,
            duration_s,
        }
    }

    /// Takes the lines that arrived (at most [`MAX_LINES_PER_CYCLE`]); the event of the
    /// last one. A refused line is reported (its echo bounded) and changes nothing; the
    /// source stays alive.
    pub fn drain(&mut self, controller: &Controller) -> SourceEvent {
        let mut event = SourceEvent::Idle;
        let Some(rx) = self.lines.as_ref() else {
            return event;
        };
        for _ in 0..MAX_LINES_PER_CYCLE {
            let line = match rx.try_recv() {
                Ok(line) => line,
                Err(TryRecvError::Empty) => return event,
                Err(TryRecvError::Disconnected) => return SourceEvent::End,
            };
            // The reason of a refused line is only printed.
            let result = match &line {
                Ok(text) => apply_line(text, controller, &mut self.command, &mut self.task)
                    .map_err(|e| e.to_string()),
                Err(refusal) => Err(refusal.to_string()),
            };
            match result {
                Ok(Line::Update) => event = SourceEvent::Command(self.command),
                Ok(Line::Stop) => return SourceEvent::End,
                Ok(Line::Alive) | Err(_) => {
                    if let Err(e) = result {
                        eprintln!("rejected: {}", echo_message(&e));
                    }
                    if event == SourceEvent::Idle {
                        event = SourceEvent::Alive;
                    }
                }
            }
        }
        event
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
            "gait=wave step_size=0.04 frequency=1.5 vx=0.1",
            &ctl,
            &mut cmd,
            &mut task,
        );
        assert!(matches!(r, Ok(Line::Update)));
        assert_eq!(cmd.gait, Gait::wave());
        assert_eq!(cmd.step_size_m, [0.04; 6]);
        assert_eq!(cmd.frequency_hz, 1.5);
        assert_eq!(task, [0.1, 0.0, 0.0]);
        let before = cmd;
        let e =
            apply_line("step_size=0.5 step_height=0.01", &ctl, &mut cmd, &mut task).unwrap_err();
        assert!(
            e.to_string()
                .contains("command.step_size_m[0] = 0.5 is out of range"),
            "{e}"
        );
        assert_eq!(cmd, before);
        assert!(apply_line("step_size=0.01,0.02", &ctl, &mut cmd, &mut task).is_err());
        assert!(apply_line("speed=3", &ctl, &mut cmd, &mut task)
            .unwrap_err()
            .to_string()
            .contains("unknown key"));
        assert!(apply_line("gait=gallop", &ctl, &mut cmd, &mut task).is_err());
        assert!(matches!(
            apply_line("  # comment", &ctl, &mut cmd, &mut task),
            Ok(Line::Alive)
        ));
        assert!(matches!(
            apply_line("stop", &ctl, &mut cmd, &mut task),
            Ok(Line::Stop)
        ));
        apply_line(
            "direction_deg=90 step_size=0,0,0,0.01,0.01,0.01",
            &ctl,
            &mut cmd,
            &mut task,
        )
        .unwrap();
        assert!((cmd.direction_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert_eq!(cmd.step_size_m[3], 0.01);
    }

    #[test]
    fn posture_keys_set_the_posture_and_out_of_reach_changes_nothing() {
        let ctl = Controller::paper().unwrap();
        let mut cmd = Command::default();
        let mut task = [0.0; 3];
        apply_line(
            "gait=four_leg:LF+LM body_height=-0.01 body_shift=-0.02,-0.03 foot_radial=0,0,0.01,0.01,-0.02,0 foot_tangential=0.01",
            &ctl,
            &mut cmd,
            &mut task,
        )
        .unwrap();
        assert_eq!(cmd.gait.parked(), Some([0, 1]));
        assert_eq!(cmd.posture.body_height_m, -0.01);
        assert_eq!(cmd.posture.body_shift_m, [-0.02, -0.03]);
        assert_eq!(cmd.posture.foot_radial_m[4], -0.02);
        assert_eq!(cmd.posture.foot_tangential_m, [0.01; 6]);
        let before = cmd;
        let e = apply_line("body_shift=0.01", &ctl, &mut cmd, &mut task).unwrap_err();
        assert_eq!(e.to_string(), "body_shift has 1 values: give two (x,y)");
        let e = apply_line("body_shift=0.5,0", &ctl, &mut cmd, &mut task).unwrap_err();
        assert!(
            e.to_string()
                .contains("command.posture.body_shift_m[0] = 0.5"),
            "{e}"
        );
        let e = apply_line(
            "step_size=0.08 step_height=0.06 body_height=-0.03 foot_radial=0.05",
            &ctl,
            &mut cmd,
            &mut task,
        )
        .unwrap_err();
        assert!(e.to_string().contains("out of reach"), "{e}");
        assert_eq!(cmd, before);
    }

    /// An endless run of one byte: a client that sends no newline.
    struct Endless(u8, usize);

    impl std::io::Read for Endless {
        fn read(&mut self, out: &mut [u8]) -> std::io::Result<usize> {
            let n = out.len().min(self.1);
            out[..n].fill(self.0);
            self.1 -= n;
            Ok(n)
        }
    }

    fn lines(input: &[u8]) -> Vec<StdinLine> {
        let mut r = std::io::Cursor::new(input.to_vec());
        let mut buf = Vec::new();
        let mut out = Vec::new();
        let mut n = 0;
        while let Some(l) = next_line(&mut r, &mut buf, n + 1).unwrap() {
            n += 1;
            out.push(l);
        }
        out
    }

    #[test]
    fn invalid_utf8_and_overlong_lines_are_refused_and_the_next_ones_read() {
        let mut input = b"step_size=0.04\r\n\xff\xfe step_size=0.02\n".to_vec();
        input.extend(std::iter::repeat_n(b'x', MAX_LINE_BYTES + 1));
        input.extend(b"\n".iter());
        input.extend(std::iter::repeat_n(b'y', MAX_LINE_BYTES));
        input.extend(b"\nstop");
        let got = lines(&input);
        assert_eq!(got.len(), 5);
        assert_eq!(got[0], Ok("step_size=0.04".to_string()));
        assert_eq!(
            got[1],
            Err(Refusal::NotUtf8 {
                line: 2,
                echo: "\u{fffd}\u{fffd} step_size=0.02".into()
            })
        );
        match &got[2] {
            Err(r @ Refusal::TooLong { line: 3, echo }) => {
                assert_eq!(echo.chars().count(), ECHO_CHARS);
                assert!(r
                    .to_string()
                    .starts_with("stdin line 3 is longer than 4096 bytes"));
            }
            other => panic!("{other:?}"),
        }
        // Exactly the limit is taken.
        assert_eq!(got[3].as_ref().map(String::len), Ok(MAX_LINE_BYTES));
        assert_eq!(got[4], Ok("stop".to_string()));
    }

    #[test]
    fn a_line_without_end_is_never_held_whole() {
        let total = 64 << 20;
        let mut r = std::io::BufReader::new(Endless(b'a', total));
        let mut buf = Vec::with_capacity(MAX_LINE_BYTES);
        let line = next_line(&mut r, &mut buf, 1).unwrap().unwrap();
        assert!(matches!(line, Err(Refusal::TooLong { line: 1, .. })));
        assert_eq!(
            buf.capacity(),
            MAX_LINE_BYTES,
            "64 MiB read through a 4 KiB buffer"
        );
        assert!(next_line(&mut r, &mut buf, 2).unwrap().is_none());
    }

    #[test]
    fn a_flood_of_lines_is_taken_a_bounded_number_per_cycle() {
        let ctl = Controller::paper().unwrap();
        let (tx, rx) = std::sync::mpsc::sync_channel(LINE_QUEUE);
        for k in 0..LINE_QUEUE {
            tx.send(Ok(format!("frequency={}", 1.0 + k as f64 * 0.01)))
                .unwrap();
        }
        let mut src = FlagSource::new(Command::default(), Some(rx), None);
        assert!(matches!(src.drain(&ctl), SourceEvent::Command(_)));
        let f = 1.0 + (MAX_LINES_PER_CYCLE - 1) as f64 * 0.01;
        assert!((src.command.frequency_hz - f).abs() < 1e-12);
        // A refused line and a rejected one leave the command as it was.
        tx.send(Err(Refusal::NotUtf8 {
            line: 1,
            echo: String::new(),
        }))
        .unwrap();
        let long = format!(
            "step_size={}",
            "9".repeat(MAX_LINE_BYTES - "step_size=".len())
        );
        assert_eq!(echo_message(&long).chars().count(), MESSAGE_CHARS + 1);
        drop(tx);
        let before = src.command;
        for _ in 0..4 {
            src.drain(&ctl);
        }
        assert_eq!(src.drain(&ctl), SourceEvent::End);
        assert!((src.command.frequency_hz - (1.0 + (LINE_QUEUE - 1) as f64 * 0.01)).abs() < 1e-12);
        assert_eq!(src.command.step_size_m, before.step_size_m);
    }
}
