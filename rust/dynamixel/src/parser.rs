//! A streaming packet parser: bytes in, whole packets out. It resynchronises after garbage
//! (looks for the next `FF FF`), drops packets whose checksum fails (as the firmware ignores
//! them), never allocates per byte and never panics, whatever the input.

use crate::protocol::{checksum, MAX_LEN};

/// A framed packet: instruction packets and status packets share the framing.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Frame {
    /// Id byte.
    pub id: u8,
    /// Instruction code (instruction packet) or error bits (status packet).
    pub code: u8,
    /// Parameters.
    pub params: Vec<u8>,
    /// The whole packet as received, header and checksum included.
    pub raw: Vec<u8>,
}

/// What the parser did with the bytes it was fed, for logs and tests.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ParserStats {
    /// Bytes skipped while looking for a header.
    pub skipped: u64,
    /// Packets dropped for a wrong checksum or an impossible length.
    pub bad_checksum: u64,
    /// Packets delivered.
    pub frames: u64,
}

/// The parser's buffer. Feed bytes with [`Parser::push`], take packets with [`Parser::next_frame`].
#[derive(Debug, Default, Clone)]
pub struct Parser {
    buf: Vec<u8>,
    start: usize,
    stats: ParserStats,
}

/// Largest packet: header 2 + id + len + MAX_LEN bytes.
const MAX_PACKET: usize = 4 + MAX_LEN;

impl Parser {
    /// An empty parser.
    pub fn new() -> Self {
        Parser {
            buf: Vec::with_capacity(2 * MAX_PACKET),
            start: 0,
            stats: ParserStats::default(),
        }
    }

    /// Appends received bytes.
    pub fn push(&mut self, bytes: &[u8]) {
        if self.start > 0 && self.start >= self.buf.len() / 2 {
            self.buf.drain(..self.start);
            self.start = 0;
        }
        self.buf.extend_from_slice(bytes);
    }

    /// Counters.
    pub fn stats(&self) -> ParserStats {
        self.stats
    }

    /// Bytes waiting (a partial packet or garbage).
    pub fn pending(&self) -> usize {
        self.buf.len() - self.start
    }

    /// Drops everything buffered.
    pub fn clear(&mut self) {
        self.buf.clear();
        self.start = 0;
    }

    /// The next complete, valid packet, if any.
    pub fn next_frame(&mut self) -> Option<Frame> {
        loop {
            let data = self.buf.get(self.start..)?;
            // Find a header: FF FF followed by an id that is not FF.
            let Some(h) = find_header(data) else {
                // Keep a trailing FF: it may start the next header.
                let keep = usize::from(data.last() == Some(&0xFF));
                let skip = data.len() - keep;
                self.stats.skipped += skip as u64;
                self.start += skip;
                return None;
            };
            if h > 0 {
                self.stats.skipped += h as u64;
                self.start += h;
                continue;
            }
            if data.len() < 4 {
                return None;
            }
            let len = usize::from(data[3]);
            if !(2..=MAX_LEN).contains(&len) {
                // Impossible length: this FF FF was not a header.
                self.stats.bad_checksum += 1;
                self.start += 1;
                continue;
            }
            let total = 4 + len;
            if data.len() < total {
                return None;
            }
            let body = &data[2..total - 1];
            if checksum(body) != data[total - 1] {
                self.stats.bad_checksum += 1;
                self.start += 1; // resynchronise inside the bad packet
                continue;
            }
            let frame = Frame {
                id: data[2],
                code: data[4],
                params: data[5..total - 1].to_vec(),
                raw: data[..total].to_vec(),
            };
            self.start += total;
            self.stats.frames += 1;
            return Some(frame);
        }
    }
}

/// Offset of the first `FF FF x` with `x != FF` (or of a trailing `FF FF`), if any.
fn find_header(data: &[u8]) -> Option<usize> {
    let mut i = 0;
    while i + 1 < data.len() {
        if data[i] == 0xFF && data[i + 1] == 0xFF {
            match data.get(i + 2) {
                Some(0xFF) => i += 1, // FF FF FF: the header may start one later
                _ => return Some(i),
            }
        } else {
            i += 1;
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocol;
    use proptest::prelude::*;

    fn frames(p: &mut Parser) -> Vec<Frame> {
        std::iter::from_fn(|| p.next_frame()).collect()
    }

    #[test]
    fn split_packets_and_garbage() {
        let a = protocol::write(1, 30, &[0, 2]).unwrap();
        let b = protocol::read(7, 36, 2).unwrap();
        let mut stream = vec![0x00, 0xFF, 0x13, 0xFF, 0xFF, 0xFF];
        stream.extend(&a);
        stream.extend([0xFF, 0xFF, 0x05, 0x02, 0x01, 0x00]); // bad checksum
        stream.extend(&b);
        let mut p = Parser::new();
        let mut got = Vec::new();
        for chunk in stream.chunks(3) {
            p.push(chunk);
            got.extend(frames(&mut p));
        }
        assert_eq!(got.len(), 2);
        assert_eq!(got[0].raw, a);
        assert_eq!(
            (got[1].id, got[1].code, got[1].params.clone()),
            (7, 2, vec![36, 2])
        );
        assert_eq!(p.stats().bad_checksum, 1);
        assert_eq!(p.pending(), 0);
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

        /// Any byte stream, in any chunking: no panic, and the buffer stays bounded.
        #[test]
        fn any_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..2000), chunk in 1usize..64) {
            let mut p = Parser::new();
            for c in bytes.chunks(chunk) {
                p.push(c);
                while let Some(f) = p.next_frame() {
                    prop_assert_eq!(f.raw.len(), f.params.len() + 6);
                }
                prop_assert!(p.pending() <= MAX_PACKET + 64);
            }
        }

        /// Valid packets embedded in garbage are all found, in order. Garbage is drawn
        /// without 0xFF so it cannot swallow a following header.
        #[test]
        fn packets_in_garbage_are_found(
            packets in prop::collection::vec((0u8..=253, prop::collection::vec(any::<u8>(), 0..20)), 1..10),
            garbage in prop::collection::vec(prop::collection::vec(0u8..0xFF, 0..30), 10),
            chunk in 1usize..40,
        ) {
            let mut stream = Vec::new();
            let mut want = Vec::new();
            for (k, (id, params)) in packets.iter().enumerate() {
                stream.extend(&garbage[k % garbage.len()]);
                let pk = protocol::write(*id, 30, params).unwrap();
                want.push(pk.clone());
                stream.extend(pk);
            }
            let mut p = Parser::new();
            let mut got = Vec::new();
            for c in stream.chunks(chunk) {
                p.push(c);
                while let Some(f) = p.next_frame() {
                    got.push(f.raw);
                }
            }
            prop_assert_eq!(got, want);
        }
    }
}
