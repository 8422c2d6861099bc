//! Reading the files a scenario names — the scenario, its models, their meshes — bounded: only
//! regular files (a FIFO would block forever, `/dev/zero` would grow without end), at most a
//! size, and UTF-8.

use std::io::Read;
use std::path::Path;

/// Largest scenario or model file shoal reads, bytes (16 MiB: a 10 000-vehicle scenario is
/// about 1 MiB).
pub const MAX_TEXT_BYTES: u64 = 16 << 20;

/// Largest mesh (Wavefront OBJ) shoal reads, bytes (64 MiB; a convex hull needs far less).
pub const MAX_MESH_BYTES: u64 = 64 << 20;

/// Why a file was not read.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The operating system's reason.
    #[error("{0}")]
    Io(#[from] std::io::Error),
    /// A directory where a file was expected.
    #[error("it is a directory, not a file")]
    Directory,
    /// A FIFO, socket or device.
    #[error("it is not a regular file (a FIFO, socket or device); shoal reads only files")]
    NotRegular,
    /// Larger than shoal reads.
    #[error("it is {size} bytes, more than the {limit} bytes shoal reads")]
    TooLarge {
        /// Its size (or what was read before stopping), bytes.
        size: u64,
        /// The limit, bytes.
        limit: u64,
    },
    /// Not text.
    #[error("it is not UTF-8 text")]
    NotUtf8,
}

/// The text of the regular file at `path`, if it is at most `limit` bytes (a file that grows
/// while it is read is stopped at `limit` + 1).
pub fn read_text(path: &Path, limit: u64) -> Result<String, ReadError> {
    let meta = std::fs::metadata(path)?;
    if meta.is_dir() {
        return Err(ReadError::Directory);
    }
    if !meta.is_file() {
        return Err(ReadError::NotRegular);
    }
    if meta.len() > limit {
        return Err(ReadError::TooLarge { size: meta.len(), limit });
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    std::fs::File::open(path)?.take(limit + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(ReadError::TooLarge { size: bytes.len() as u64, limit });
    }
    String::from_utf8(bytes).map_err(|_| ReadError::NotUtf8)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_regular_files_within_the_limit_are_read() {
        let dir = std::env::temp_dir().join(format!("shoal-read-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let f = dir.join("a.toml");
        std::fs::write(&f, "name = \"x\"\n").expect("write");
        assert_eq!(read_text(&f, 100).expect("read"), "name = \"x\"\n");
        assert!(matches!(read_text(&f, 5), Err(ReadError::TooLarge { size: 11, limit: 5 })));
        assert!(matches!(read_text(&dir, 100), Err(ReadError::Directory)));
        assert!(matches!(read_text(Path::new("/dev/zero"), 100), Err(ReadError::NotRegular)));
        assert!(matches!(read_text(&dir.join("none"), 100), Err(ReadError::Io(_))));
        std::fs::write(&f, [0xff, 0xfe]).expect("write");
        assert!(matches!(read_text(&f, 100), Err(ReadError::NotUtf8)));
        std::fs::remove_dir_all(&dir).ok();
    }
}
