//! Files read whole, with a size limit: a path to a device that never ends (`/dev/zero`) or a
//! file far larger than any this project writes is refused before memory runs out.

use std::io::{Error, ErrorKind, Read, Result};
use std::path::Path;

/// Largest text file read (robot configs, geometry, pipeline specs, command scripts, the
/// emulator's ground truth) \[bytes]: 4 MiB, a thousand times the largest config.
pub const MAX_TEXT_BYTES: u64 = 4 << 20;
/// Largest policy file read \[bytes]: 256 MiB (SAC's default actor is 300 kB).
pub const MAX_POLICY_BYTES: u64 = 256 << 20;

/// The bytes of `path`, or an error if it holds more than `limit` bytes (read up to one
/// byte past the limit, never further).
pub fn read_limited(path: &Path, limit: u64) -> Result<Vec<u8>> {
    let mut bytes = Vec::new();
    std::fs::File::open(path)?
        .take(limit + 1)
        .read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(Error::new(
            ErrorKind::InvalidData,
            format!("larger than {limit} bytes: not a file of this project"),
        ));
    }
    Ok(bytes)
}

/// The UTF-8 text of `path`, at most [`MAX_TEXT_BYTES`].
pub fn read_text(path: &Path) -> Result<String> {
    String::from_utf8(read_limited(path, MAX_TEXT_BYTES)?)
        .map_err(|e| Error::new(ErrorKind::InvalidData, format!("not UTF-8 text: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_endless_file_is_refused_after_the_limit_and_a_small_one_is_read() {
        let e = read_limited(Path::new("/dev/zero"), 1000).unwrap_err();
        assert!(e.to_string().contains("larger than 1000 bytes"), "{e}");
        let dir = std::env::temp_dir().join(format!("hexapod-files-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("small.toml");
        std::fs::write(&p, "loop_hz = 50.0\n").unwrap();
        assert_eq!(read_text(&p).unwrap(), "loop_hz = 50.0\n");
        assert_eq!(read_limited(&p, 15).unwrap().len(), 15);
        assert!(read_limited(&p, 14).is_err());
        std::fs::write(&p, [0xff, 0xfe]).unwrap();
        assert!(read_text(&p).unwrap_err().to_string().contains("not UTF-8"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
