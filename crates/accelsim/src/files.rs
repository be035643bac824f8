//! Reading input files with a size limit, so no input can take unbounded memory.
//!
//! Every reader of a user's file (spec, scenario, trajectory, temperature CSV, recording)
//! goes through [`read_capped`] or [`open_capped`]: a file larger than its limit fails with
//! a clear error instead of being read to the end, and a character or block device
//! (`/dev/zero`, `/dev/urandom`, a disk) is refused before a byte is read — it is not a
//! file and may never end. FIFOs and pipes (`<(…)`, `/dev/stdin` in a pipeline) are read,
//! up to the limit.

use std::fs::File;
use std::io::{self, Read};
use std::path::Path;

/// Largest spec file, bytes (a datasheet's TOML is a few kB).
pub const SPEC_LIMIT: u64 = 1 << 20;
/// Largest scenario file, bytes.
pub const SCENARIO_LIMIT: u64 = 16 << 20;
/// Largest trajectory CSV a scenario refers to, bytes.
pub const TRAJECTORY_LIMIT: u64 = 1 << 30;
/// Largest temperature CSV, bytes.
pub const TEMPERATURE_LIMIT: u64 = 256 << 20;
/// Largest recording (CSV or NPY), bytes: about 16 M rows of four CSV columns, or 33 M
/// rows of four float64 NPY columns.
pub const RECORDING_LIMIT: u64 = 1 << 30;
/// Largest NPY recording, bytes. An NPY file is read as a stream and only the columns
/// analysed are kept, each at most [`RECORDING_LIMIT`] bytes (≈ 134 M samples), so the
/// file itself may be larger: 16 GiB holds 134 M rows of 16 float64 columns.
pub const NPY_RECORDING_LIMIT: u64 = 16 << 30;

/// Largest Monte Carlo shard file (`accelsim merge`), bytes: about 3 M members.
pub const SHARD_LIMIT: u64 = 1 << 30;

/// "1 GiB", "16 MiB".
fn size(bytes: u64) -> String {
    match bytes {
        b if b >= 1 << 30 && b % (1 << 30) == 0 => format!("{} GiB", b >> 30),
        b if b >= 1 << 20 && b % (1 << 20) == 0 => format!("{} MiB", b >> 20),
        b => format!("{b} bytes"),
    }
}

fn too_large(path: &Path, limit: u64) -> io::Error {
    io::Error::new(
        io::ErrorKind::InvalidData,
        format!(
            "{} is larger than the {} this input may have (split or shorten it)",
            path.display(),
            size(limit)
        ),
    )
}

/// A reader of at most `limit` bytes that fails (rather than stopping) past it.
pub struct Capped {
    inner: io::Take<File>,
    path: std::path::PathBuf,
    limit: u64,
}

impl Capped {
    /// The file (for reads at an offset, which the cap does not count).
    pub(crate) fn file(&self) -> &File {
        self.inner.get_ref()
    }
}

impl Read for Capped {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let n = self.inner.read(buf)?;
        if n == 0 && !buf.is_empty() && self.inner.limit() == 0 {
            // The limit was reached: is there more?
            let mut one = [0u8; 1];
            if self.inner.get_mut().read(&mut one)? > 0 {
                return Err(too_large(&self.path, self.limit));
            }
        }
        Ok(n)
    }
}

/// Opens `path` for reading at most `limit` bytes; refuses devices and files already
/// known (from their size) to be larger.
pub fn open_capped(path: &Path, limit: u64) -> io::Result<Capped> {
    let f = File::open(path)?;
    let m = f.metadata()?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        let t = m.file_type();
        if t.is_char_device() || t.is_block_device() {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "{} is a device, not a file (give a file, a pipe or a FIFO)",
                    path.display()
                ),
            ));
        }
    }
    if m.is_dir() {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("{} is a directory, not a file", path.display()),
        ));
    }
    if m.is_file() && m.len() > limit {
        return Err(too_large(path, limit));
    }
    Ok(Capped {
        inner: f.take(limit),
        path: path.to_path_buf(),
        limit,
    })
}

/// Reads all of `path`, at most `limit` bytes (see [`open_capped`]).
pub fn read_capped(path: &Path, limit: u64) -> io::Result<Vec<u8>> {
    let mut r = open_capped(path, limit)?;
    let mut v = Vec::new();
    r.read_to_end(&mut v)?;
    Ok(v)
}

/// Reads `path` as UTF-8 text, at most `limit` bytes (see [`open_capped`]).
pub fn read_to_string_capped(path: &Path, limit: u64) -> io::Result<String> {
    String::from_utf8(read_capped(path, limit)?).map_err(|e| {
        io::Error::new(
            io::ErrorKind::InvalidData,
            format!("{} is not UTF-8 text: {}", path.display(), e.utf8_error()),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_up_to_the_limit_and_fails_past_it() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("f.txt");
        std::fs::write(&p, b"0123456789").unwrap();
        assert_eq!(read_capped(&p, 10).unwrap(), b"0123456789");
        let e = read_capped(&p, 9).unwrap_err();
        assert!(e.to_string().contains("larger than the 9 bytes"), "{e}");
        assert!(read_to_string_capped(&p, 1 << 20).unwrap() == "0123456789");
    }

    #[cfg(unix)]
    #[test]
    fn an_endless_fifo_stops_at_the_limit() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("endless");
        assert!(std::process::Command::new("mkfifo")
            .arg(&p)
            .status()
            .unwrap()
            .success());
        let writer = {
            let p = p.clone();
            std::thread::spawn(move || {
                use std::io::Write;
                let mut f = std::fs::OpenOptions::new().write(true).open(&p).unwrap();
                let chunk = [0u8; 4096];
                // Until the reader gives up (EPIPE).
                while f.write_all(&chunk).is_ok() {}
            })
        };
        let e = read_capped(&p, 1 << 20).unwrap_err();
        assert!(e.to_string().contains("larger than the 1 MiB"), "{e}");
        drop(e);
        writer.join().unwrap();
    }

    #[test]
    fn a_directory_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        assert!(read_capped(dir.path(), 10).is_err());
    }
}
