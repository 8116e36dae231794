//! The emulator on a pseudo-terminal: clients open the slave side like a serial adapter.

use crate::emulator::Emulator;
use crate::error::{Error, Result};
use serialport::{SerialPort, TTYPort};
use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// `EIO`: what a pseudo-terminal's master reports when the client side closed mid-write.
const EIO: i32 = 5;

/// A pseudo-terminal pair: the emulator keeps the master; clients open `path`.
pub struct Pty {
    /// The master side (the emulator reads and writes here).
    pub master: TTYPort,
    /// The slave side, kept open so the master never sees a hang-up between clients.
    pub slave: TTYPort,
    /// Device path of the slave side (e.g. `/dev/pts/3`).
    pub path: String,
}

impl Pty {
    /// Opens a pair.
    pub fn open() -> Result<Self> {
        let (mut master, slave) = TTYPort::pair()?;
        let path = slave
            .name()
            .ok_or_else(|| Error::Port("pseudo-terminal has no name".into()))?;
        master.set_timeout(Duration::from_millis(1))?;
        Ok(Pty {
            master,
            slave,
            path,
        })
    }
}

fn hex(bytes: &[u8]) -> String {
    bytes
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// One JSON line of the record: `{"t": s, "dir": "rx"|"tx", "bytes": "ff ff …", …}`.
pub fn record_line(t: f64, dir: &str, bytes: &[u8], id: u8, what: &str) -> String {
    serde_json::json!({ "t": (t * 1e6).round() / 1e6, "dir": dir, "id": id, "what": what, "bytes": hex(bytes) }).to_string()
}

/// Serves `emu` on `port` until `stop` is set: reads packets, answers after each servo's
/// return delay, moves the servos in real time, and writes every packet received and every
/// reply sent to `record` as JSON lines.
pub fn serve(
    emu: &mut Emulator,
    port: &mut dyn SerialPort,
    stop: &AtomicBool,
    mut record: Option<&mut dyn Write>,
) -> Result<()> {
    let start = Instant::now();
    let mut last = start;
    let mut buf = [0u8; 512];
    while !stop.load(Ordering::Relaxed) {
        let n = match port.read(&mut buf) {
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => 0,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => 0,
            Err(e) => return Err(e.into()),
        };
        let now = Instant::now();
        emu.advance((now - last).as_secs_f64());
        last = now;
        if n == 0 {
            continue;
        }
        for ev in emu.receive(&buf[..n]) {
            let what = crate::protocol::Instruction::from_code(ev.received.code)
                .map_or("UNKNOWN", |i| i.name());
            if let Some(r) = record.as_deref_mut() {
                writeln!(
                    r,
                    "{}",
                    record_line(
                        start.elapsed().as_secs_f64(),
                        "rx",
                        &ev.received.raw,
                        ev.received.id,
                        what
                    )
                )?;
            }
            if let Some(reply) = ev.reply {
                if reply.delay_us > 0 {
                    std::thread::sleep(Duration::from_micros(reply.delay_us));
                }
                // A client that went away mid-reply, or that does not read its replies (the
                // pseudo-terminal's buffer is full and the write times out), is not the
                // emulator's failure: real servos answer whether or not anyone listens, and
                // a reply nobody reads is lost.
                if let Err(e) = port.write_all(&reply.bytes).and_then(|()| port.flush()) {
                    let gone =
                        e.kind() == std::io::ErrorKind::BrokenPipe || e.raw_os_error() == Some(EIO);
                    let unread = matches!(
                        e.kind(),
                        std::io::ErrorKind::TimedOut | std::io::ErrorKind::WouldBlock
                    );
                    if !gone && !unread {
                        return Err(e.into());
                    }
                }
                if let Some(r) = record.as_deref_mut() {
                    writeln!(
                        r,
                        "{}",
                        record_line(
                            start.elapsed().as_secs_f64(),
                            "tx",
                            &reply.bytes,
                            reply.bytes[2],
                            "STATUS"
                        )
                    )?;
                    r.flush()?;
                }
            } else if let Some(r) = record.as_deref_mut() {
                r.flush()?;
            }
        }
    }
    Ok(())
}
