//! The emulator on a pseudo-terminal: clients open the slave side like a serial adapter.

use crate::emulator::Emulator;
use crate::truth::Hand;
use dynamixel::{Error, Result};
use serialport::{SerialPort, TTYPort};
use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;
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

/// Options of [`serve_with`].
#[derive(Debug, Default, Clone, Copy)]
pub struct ServeOptions<'a> {
    /// Time the wire at this baud rate [bit/s]: every byte takes 10 bits (start, 8 data,
    /// stop), a packet takes effect when its last byte has arrived, a reply leaves after the
    /// servo's return delay and arrives when its last byte has, and the half-duplex bus
    /// carries one packet at a time. `None`: bytes take no time (the pseudo-terminal's own
    /// speed).
    pub baud: Option<u32>,
    /// What a person's hand does to the legs, read before every packet (the ground truth's
    /// [`Hand`]).
    pub hand: Option<&'a Mutex<Hand>>,
}

/// Time on the wire of `bytes` at `baud` (10 bits a byte).
pub fn wire_time(bytes: usize, baud: u32) -> Duration {
    Duration::from_secs_f64(10.0 * bytes as f64 / f64::from(baud.max(1)))
}

fn sleep_until(t: Instant) {
    let now = Instant::now();
    if t > now {
        std::thread::sleep(t - now);
    }
}

/// Serves `emu` on `port` until `stop` is set: reads packets, answers after each servo's
/// return delay, moves the servos in real time, and writes every packet received and every
/// reply sent to `record` as JSON lines. The wire is not timed ([`serve_with`] times it).
pub fn serve(
    emu: &mut Emulator,
    port: &mut dyn SerialPort,
    stop: &AtomicBool,
    record: Option<&mut dyn Write>,
) -> Result<()> {
    serve_with(emu, port, stop, record, &ServeOptions::default())
}

/// [`serve`] with options: a timed wire, a person's hand.
pub fn serve_with(
    emu: &mut Emulator,
    port: &mut dyn SerialPort,
    stop: &AtomicBool,
    mut record: Option<&mut dyn Write>,
    options: &ServeOptions<'_>,
) -> Result<()> {
    let start = Instant::now();
    let mut last = start;
    let mut wire_free = start;
    let mut buf = [0u8; 512];
    while !stop.load(Ordering::Relaxed) {
        let n = match port.read(&mut buf) {
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => 0,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => 0,
            Err(e) => return Err(e.into()),
        };
        if let Some(hand) = options.hand {
            if let Ok(h) = hand.lock() {
                emu.set_hand(*h);
            }
        }
        if n > 0 {
            if let Some(baud) = options.baud {
                // The request's bytes arrive one after another once the bus is free.
                let rx_end = Instant::now().max(wire_free) + wire_time(n, baud);
                sleep_until(rx_end);
                wire_free = rx_end;
            }
        }
        let now = Instant::now();
        emu.advance((now - last).as_secs_f64());
        last = now;
        if n == 0 {
            continue;
        }
        for ev in emu.receive(&buf[..n]) {
            let what = dynamixel::protocol::Instruction::from_code(ev.received.code)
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
                match options.baud {
                    Some(baud) => {
                        // Return delay, then the reply's bytes; the client has it at the end.
                        let tx_end = wire_free
                            + Duration::from_micros(reply.delay_us)
                            + wire_time(reply.bytes.len(), baud);
                        sleep_until(tx_end);
                        wire_free = tx_end;
                    }
                    None if reply.delay_us > 0 => {
                        std::thread::sleep(Duration::from_micros(reply.delay_us));
                    }
                    None => {}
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::emulator::Faults;
    use dynamixel::protocol;
    use std::io::Read;
    use std::sync::Arc;

    #[test]
    fn a_timed_wire_delivers_a_reply_no_sooner_than_its_bytes_and_the_return_delay() {
        // 57 600 baud: a PING (6 bytes) and its status (6 bytes) take 12 × 10 / 57 600 s =
        // 2.08 ms on the wire, plus the 500 µs return delay. Only the lower bound is tested:
        // a loaded machine may be later, never earlier.
        let mut pty = Pty::open().unwrap();
        let path = pty.path.clone();
        let stop = Arc::new(AtomicBool::new(false));
        let s = stop.clone();
        let server = std::thread::spawn(move || {
            let mut emu = Emulator::new(&[1], Faults::default());
            let Pty { master, slave, .. } = &mut pty;
            let _keep = slave;
            let options = ServeOptions {
                baud: Some(57_600),
                hand: None,
            };
            serve_with(&mut emu, master, &s, None, &options).unwrap();
        });
        let mut client = serialport::new(&path, 57_600)
            .timeout(Duration::from_millis(500))
            .open_native()
            .unwrap();
        let ping = protocol::ping(1).unwrap();
        let sent = Instant::now();
        client.write_all(&ping).unwrap();
        let mut reply = [0u8; 6];
        client.read_exact(&mut reply).unwrap();
        let elapsed = sent.elapsed();
        stop.store(true, Ordering::Relaxed);
        server.join().unwrap();
        assert_eq!(reply[2], 1);
        let least = wire_time(12, 57_600) + Duration::from_micros(500);
        assert!(elapsed >= least, "{elapsed:?} < {least:?}");
        assert_eq!(wire_time(98, 1_000_000), Duration::from_micros(980));
    }
}
