//! Sinks: CSV and NPY writers for sample streams, and whole-or-nothing files.
//!
//! CSV: a header naming every column with its unit (`t_s,ax_g,ay_g,az_g`), then one row
//! per sample, numbers in shortest round-trip form. NPY: format version 1.0, a C-order
//! `<f8` array of shape (N, 1 + axes), the same columns, loadable with `numpy.load`
//! (NumPy Enhancement Proposal 1, "A simple file format for NumPy arrays").
//!
//! [`AtomicFile`] writes a regular file to a temporary beside the target (random name,
//! `O_EXCL`) and renames it into place only on [`AtomicFile::commit`], so an interrupted or
//! failed run never leaves a half-written output; devices, FIFOs and `/dev/stdout` are
//! written directly ([`output_kind`]).

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

use super::decimal::{self, TimeStep};
use crate::signal::sim::Sample;
use crate::spec::units::STANDARD_GRAVITY_MPS2;
use crate::spec::AxisSet;

/// Unit of the acceleration columns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AccelUnit {
    /// Standard gravity, 9.80665 m/s².
    #[default]
    G,
    /// m/s².
    Mps2,
}

impl AccelUnit {
    /// Column suffix: `g` or `mps2`.
    pub fn suffix(self) -> &'static str {
        match self {
            AccelUnit::G => "g",
            AccelUnit::Mps2 => "mps2",
        }
    }
    /// Multiplier from m/s² to this unit.
    pub fn from_mps2(self) -> f64 {
        match self {
            AccelUnit::G => 1.0 / STANDARD_GRAVITY_MPS2,
            AccelUnit::Mps2 => 1.0,
        }
    }
}

/// File format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Comma-separated text with a header.
    Csv,
    /// NumPy `.npy`, float64.
    Npy,
}

impl Format {
    /// Guesses the format from a file name (`.npy` → NPY, else CSV).
    pub fn from_path(path: &Path) -> Format {
        match path.extension().and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("npy") => Format::Npy,
            _ => Format::Csv,
        }
    }
}

/// Column names, e.g. `["t_s", "ax_g", "ay_g", "az_g"]`.
pub fn columns(axes: AxisSet, unit: AccelUnit) -> Vec<String> {
    std::iter::once("t_s".to_string())
        .chain(
            axes.iter()
                .map(|a| format!("a{}_{}", a.letter(), unit.suffix())),
        )
        .collect()
}

/// Writes samples of a run, chunk by chunk, as CSV or NPY.
pub struct SampleWriter<W: Write> {
    out: W,
    format: Format,
    axes: Vec<usize>,
    scale: f64,
    rate_hz: f64,
    row: u64,
    rows: u64,
    /// The chunk's bytes. CSV rows are written into it at an index (its length is only
    /// grown, never cleared, so bytes are not zeroed again for each chunk); NPY rows are
    /// appended.
    line: Vec<u8>,
    /// The exact decimal step of the time column, when the rate has one.
    time: Option<TimeStep>,
    /// Scale of the truth columns (m/s² → unit), when the file has them.
    truth: Option<f64>,
    /// CSV value columns with this many decimals instead of shortest round-trip form.
    digits: Option<u32>,
}

impl<W: Write> SampleWriter<W> {
    /// Starts a file of `rows` samples at `rate_hz` and writes its header.
    pub fn new(
        out: W,
        format: Format,
        axes: AxisSet,
        unit: AccelUnit,
        rate_hz: f64,
        rows: u64,
    ) -> io::Result<Self> {
        Self::with_unit(
            out,
            format,
            axes,
            unit.suffix(),
            unit.from_mps2(),
            rate_hz,
            rows,
        )
    }

    /// Like [`SampleWriter::new`] for any column unit: columns are named `a{axis}_{suffix}`
    /// and every value is multiplied by `scale` (e.g. `"V"` and 1 for volts already converted).
    pub fn with_unit(
        out: W,
        format: Format,
        axes: AxisSet,
        suffix: &str,
        scale: f64,
        rate_hz: f64,
        rows: u64,
    ) -> io::Result<Self> {
        Self::start(out, format, axes, suffix, scale, None, rate_hz, rows)
    }

    /// Like [`SampleWriter::with_unit`], with extra columns `f{axis}_true_{unit}`: the true
    /// specific force in `truth_unit`.
    #[allow(clippy::too_many_arguments)]
    pub fn with_truth(
        out: W,
        format: Format,
        axes: AxisSet,
        suffix: &str,
        scale: f64,
        truth_unit: AccelUnit,
        rate_hz: f64,
        rows: u64,
    ) -> io::Result<Self> {
        Self::start(
            out,
            format,
            axes,
            suffix,
            scale,
            Some(truth_unit),
            rate_hz,
            rows,
        )
    }

    #[allow(clippy::too_many_arguments)]
    fn start(
        mut out: W,
        format: Format,
        axes: AxisSet,
        suffix: &str,
        scale: f64,
        truth: Option<AccelUnit>,
        rate_hz: f64,
        rows: u64,
    ) -> io::Result<Self> {
        let mut cols: Vec<String> = std::iter::once("t_s".to_string())
            .chain(axes.iter().map(|a| format!("a{}_{suffix}", a.letter())))
            .collect();
        if let Some(u) = truth {
            cols.extend(
                axes.iter()
                    .map(|a| format!("f{}_true_{}", a.letter(), u.suffix())),
            );
        }
        match format {
            Format::Csv => writeln!(out, "{}", cols.join(","))?,
            Format::Npy => write_npy_header(&mut out, rows, cols.len())?,
        }
        Ok(SampleWriter {
            out,
            format,
            axes: axes.iter().map(|a| a as usize).collect(),
            scale,
            rate_hz,
            row: 0,
            rows,
            line: Vec::with_capacity(1 << 16),
            time: TimeStep::new(rate_hz),
            truth: truth.map(AccelUnit::from_mps2),
            digits: None,
        })
    }

    /// Writes the CSV value columns (not the time column) with exactly `digits` decimals
    /// (0 … [`MAX_DIGITS`]), see [`push_fixed`], rather than in shortest round-trip form:
    /// faster to write and shorter, at the cost of exactness (each value is within
    /// ½·10^−digits of the exact one, plus one rounding of x·10^digits). No effect on NPY.
    pub fn digits(mut self, digits: Option<u32>) -> io::Result<Self> {
        if digits.is_some_and(|d| d > MAX_DIGITS) {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("digits {}: at most {MAX_DIGITS}", digits.unwrap_or(0)),
            ));
        }
        self.digits = digits;
        Ok(self)
    }

    /// Appends samples (m/s²); time is row index / rate.
    pub fn write(&mut self, samples: &[Sample]) -> io::Result<()> {
        if self.truth.is_some() {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                "this file has truth columns: use write_with_truth",
            ));
        }
        self.write_rows(samples, None)
    }

    /// Appends samples with the true specific force of each (m/s²), for a writer made
    /// with [`SampleWriter::with_truth`].
    pub fn write_with_truth(&mut self, samples: &[Sample], truth: &[Sample]) -> io::Result<()> {
        if self.truth.is_none() || truth.len() != samples.len() {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                "truth columns missing or of another length",
            ));
        }
        self.write_rows(samples, Some(truth))
    }

    fn write_rows(&mut self, samples: &[Sample], truth: Option<&[Sample]>) -> io::Result<()> {
        if self.row + samples.len() as u64 > self.rows {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                "more samples than the header announced",
            ));
        }
        let end = match self.format {
            Format::Npy => {
                if self.axes.len() == 3 && truth.is_none() {
                    self.pack_npy3(samples);
                } else {
                    self.line.clear();
                    self.pack_npy(samples, truth);
                }
                self.line.len()
            }
            Format::Csv => self.pack_csv(samples, truth),
        };
        self.row += samples.len() as u64;
        self.out.write_all(&self.line[..end])
    }

    /// The common NPY layout (t and three axes, no truth): each row's four little-endian
    /// doubles written straight into their 32 bytes of the chunk buffer ([`NpyRows`]).
    fn pack_npy3(&mut self, samples: &[Sample]) {
        // Every byte is written: the buffer is only zeroed when it grows (chunks of one
        // size reuse it as it is).
        self.line.resize(32 * samples.len(), 0);
        let rows = NpyRows {
            scale: self.scale,
            rate_hz: self.rate_hz,
            first: self.row,
        };
        rows.pack(&mut self.line, samples);
    }

    /// Any other NPY layout (fewer axes, truth columns).
    fn pack_npy(&mut self, samples: &[Sample], truth: Option<&[Sample]>) {
        let truth_scale = self.truth.unwrap_or(1.0);
        for (k, s) in samples.iter().enumerate() {
            let t = (self.row + k as u64) as f64 / self.rate_hz;
            self.line.extend_from_slice(&t.to_le_bytes());
            for &i in &self.axes {
                self.line
                    .extend_from_slice(&(s[i] * self.scale).to_le_bytes());
            }
            if let Some(tr) = truth {
                for &i in &self.axes {
                    self.line
                        .extend_from_slice(&(tr[k][i] * truth_scale).to_le_bytes());
                }
            }
        }
    }

    /// CSV rows, written into `self.line` from its start; returns their length. Time in
    /// shortest round-trip form (its exact decimal by integer arithmetic where that is the
    /// same text, [`decimal`]), the other columns likewise or, with
    /// [`SampleWriter::digits`], with a fixed number of decimals ([`push_fixed`]), through
    /// a row loop made for each digit count.
    fn pack_csv(&mut self, samples: &[Sample], truth: Option<&[Sample]>) -> usize {
        let pow10 = self.digits.map_or(1.0, |d| 10f64.powi(d as i32));
        macro_rules! by_digits {
            ($($d:literal)*) => {
                match self.digits {
                    None => self.pack_csv_as(samples, truth, pow10, decimal::shortest),
                    $(Some($d) => self.pack_csv_as(samples, truth, pow10, decimal::fixed_d::<$d>),)*
                    Some(d) => self.pack_csv_as(samples, truth, pow10, |buf, at, x, p, fmt| {
                        decimal::fixed(buf, at, x, d, p, fmt)
                    }),
                }
            };
        }
        by_digits!(0 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15)
    }

    /// [`SampleWriter::pack_csv`] with `value(buf, at, x, pow10, ryu)` writing one value
    /// column (at most [`decimal::NUMBER_MAX`] bytes) and returning its end (a function
    /// item, inlined here).
    #[inline(always)]
    fn pack_csv_as(
        &mut self,
        samples: &[Sample],
        truth: Option<&[Sample]>,
        pow10: f64,
        value: impl Fn(&mut [u8], usize, f64, f64, &mut ryu::Buffer) -> usize,
    ) -> usize {
        let mut fmt = ryu::Buffer::new();
        let truth_scale = self.truth.unwrap_or(1.0);
        let columns = self.axes.len() * if truth.is_some() { 2 } else { 1 };
        let row_max = (1 + columns) * (1 + decimal::NUMBER_MAX);
        let mut clock = self
            .time
            .and_then(|step| step.clock(self.row, samples.len()));
        let buf = &mut self.line;
        let mut at = 0;
        for (k, s) in samples.iter().enumerate() {
            if buf.len() < at + row_max {
                buf.resize((at + row_max).max(2 * buf.len()), 0);
            }
            let i = self.row + k as u64;
            at = match &mut clock {
                Some(c) => c.put(buf, at, i, self.rate_hz, &mut fmt),
                None => {
                    let t = i as f64 / self.rate_hz;
                    decimal::put_bytes(buf, at, fmt.format(t).as_bytes())
                }
            };
            for &a in &self.axes {
                buf[at] = b',';
                at = value(buf, at + 1, s[a] * self.scale, pow10, &mut fmt);
            }
            if let Some(tr) = truth {
                for &a in &self.axes {
                    buf[at] = b',';
                    at = value(buf, at + 1, tr[k][a] * truth_scale, pow10, &mut fmt);
                }
            }
            buf[at] = b'\n';
            at += 1;
        }
        at
    }

    /// Checks every announced row was written, flushes, and returns the writer.
    pub fn finish(mut self) -> io::Result<W> {
        if self.row != self.rows {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                "fewer samples than the header announced",
            ));
        }
        self.out.flush()?;
        Ok(self.out)
    }
}

/// Most decimals [`SampleWriter::digits`] accepts: 10^15 · |x| stays below 2⁵³ (exact
/// integers) for |x| < 9.
pub const MAX_DIGITS: u32 = 15;

/// Appends `x` with exactly `digits` decimals (0 … 15), e.g. `-0.001234` for
/// `x = -0.00123449`, `digits = 6`: the integer r = round(x·10^digits) (half away from
/// zero, of the double product), printed with a decimal point `digits` places from the
/// right. Values whose product is ≥ 2⁵³ in magnitude, and non-finite values, are written
/// in shortest round-trip form instead (as without `digits`). `pow10` is 10^digits.
///
/// # Panics
/// If `digits` is above [`MAX_DIGITS`].
pub fn push_fixed(line: &mut Vec<u8>, x: f64, digits: u32, pow10: f64, ryu: &mut ryu::Buffer) {
    let mut buf = [0u8; decimal::NUMBER_MAX];
    let end = decimal::fixed(&mut buf, 0, x, digits, pow10, ryu);
    line.extend_from_slice(&buf[..end]);
}

/// NPY v1.0 header for a C-order float64 array of shape (rows, cols), padded so the data
/// start on a 64-byte boundary.
pub fn write_npy_header<W: Write>(out: &mut W, rows: u64, cols: usize) -> io::Result<()> {
    let dict = format!("{{'descr': '<f8', 'fortran_order': False, 'shape': ({rows}, {cols}), }}");
    let unpadded = 10 + dict.len() + 1;
    let pad = (64 - unpadded % 64) % 64;
    let header_len = dict.len() + pad + 1;
    out.write_all(b"\x93NUMPY\x01\x00")?;
    out.write_all(&(header_len as u16).to_le_bytes())?;
    out.write_all(dict.as_bytes())?;
    out.write_all(&vec![b' '; pad])?;
    out.write_all(b"\n")
}

/// Buffer of an [`AtomicFile`], bytes. Small writes are gathered into it; a write of at
/// least this size (a chunk of [`SampleWriter`] rows: 8192 NPY rows are 256 KiB) goes
/// straight to the file, so the rows are not copied a second time.
pub const WRITE_BUFFER: usize = 1 << 16;

/// How [`AtomicFile::create`] will write a path, decided from what is there now.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputKind {
    /// Nothing there yet: a new regular file, written to a temporary and renamed into place.
    New,
    /// An existing regular file, replaced whole by a temporary renamed over it (its
    /// permissions kept).
    Replace,
    /// Not a regular file (a character or block device such as `/dev/null`, a FIFO, a
    /// socket, or a stream alias such as `/dev/stdout`): written directly, as produced.
    /// No temporary is made and nothing is renamed, so the device stays a device.
    Direct,
}

/// Why a path cannot be an output: the message names the path.
fn refuse(path: &Path, why: &str) -> io::Error {
    io::Error::new(
        io::ErrorKind::InvalidInput,
        format!("{}: {why}", path.display()),
    )
}

/// Decides how `path` would be written, or refuses it.
///
/// * missing → [`OutputKind::New`]; a regular file → [`OutputKind::Replace`];
/// * a directory → refused;
/// * not a regular file (device, FIFO, socket) → [`OutputKind::Direct`];
/// * a symbolic link: to a non-regular file (e.g. `/dev/stdout` → a pipe) →
///   [`OutputKind::Direct`]; a link under `/dev/` or `/proc/` to a regular file (the shell's
///   `> file` seen as `/dev/stdout`) → [`OutputKind::Direct`]; any other link (to a regular
///   file, a directory, or nothing) is refused: a link planted where an output goes must not
///   redirect the write to another file, so give the path the link points to instead.
pub fn output_kind(path: &Path) -> io::Result<OutputKind> {
    let link = match std::fs::symlink_metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(OutputKind::New),
        Err(e) => return Err(e),
    };
    if link.is_dir() {
        return Err(refuse(path, "is a directory, not a file name"));
    }
    if link.is_file() {
        return Ok(OutputKind::Replace);
    }
    if !link.file_type().is_symlink() {
        return Ok(OutputKind::Direct);
    }
    let system = path.starts_with("/dev/") || path.starts_with("/proc/");
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => Err(refuse(path, "is a link to a directory, not a file name")),
        Ok(m) if !m.is_file() || system => Ok(OutputKind::Direct),
        Ok(_) => Err(refuse(
            path,
            &format!(
                "is a symbolic link; outputs are never written through links (a planted link would redirect them): give the file it points to{}",
                std::fs::canonicalize(path)
                    .map(|t| format!(", {}", t.display()))
                    .unwrap_or_default()
            ),
        )),
        Err(_) => Err(refuse(
            path,
            "is a symbolic link to nothing; outputs are never written through links: remove it or give another name",
        )),
    }
}

/// Temporaries of unfinished [`AtomicFile`]s, for [`remove_unfinished`].
static LIVE: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());
/// Set by [`remove_unfinished`]: no temporary may be made after it.
static CLOSING: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

fn live() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    LIVE.lock().unwrap_or_else(|p| p.into_inner())
}

/// Removes the temporary file of every unfinished [`AtomicFile`] of this process and
/// refuses to make new ones; returns how many were removed.
///
/// For a signal handler's thread (SIGINT, SIGTERM, SIGHUP) just before the process exits:
/// the temporaries of an interrupted run are not left behind. Ordinary error paths do not
/// need it — a dropped `AtomicFile` removes its own temporary.
pub fn remove_unfinished() -> usize {
    let mut l = live();
    CLOSING.store(true, std::sync::atomic::Ordering::SeqCst);
    let n = l
        .drain(..)
        .filter(|p| std::fs::remove_file(p).is_ok())
        .count();
    // A commit racing with us either renamed before we took the lock or now fails (its
    // temporary is gone and CLOSING is set).
    drop(l);
    n
}

enum Sink {
    /// A temporary beside the target; removed when dropped unless persisted.
    Staged {
        file: Option<BufWriter<tempfile::NamedTempFile>>,
        temp: PathBuf,
        /// Permissions and owner of the file being replaced.
        keep: Option<Box<std::fs::Metadata>>,
    },
    /// A device, FIFO or stream written in place.
    Direct(BufWriter<File>),
}

/// An output file written whole or not at all.
///
/// For a regular file (new or existing): a temporary file beside the target, created with
/// `O_EXCL` under a random name (`.NAME.XXXXXX.tmp`, the `tempfile` crate), so a planted
/// file or link at a guessed name is never opened; it is renamed over the target by
/// [`AtomicFile::commit`], taking the replaced file's permissions (and, where the process
/// may, its owner). A new file gets the usual permissions (0666 less the umask). The
/// temporary is removed when the `AtomicFile` is dropped uncommitted — on any error path,
/// including a failed flush or rename — and by [`remove_unfinished`] on a signal.
///
/// For anything else that [`output_kind`] accepts (`/dev/null`, a FIFO, `/dev/stdout`): the
/// file is opened and written directly; write errors are reported by the writes and by
/// `commit` (which flushes), never hidden, and nothing is ever renamed over a device.
pub struct AtomicFile {
    target: PathBuf,
    sink: Sink,
}

impl AtomicFile {
    /// Opens an output for `target` (see [`output_kind`] for what is refused).
    pub fn create(target: &Path) -> io::Result<AtomicFile> {
        let kind = output_kind(target)?;
        if kind == OutputKind::Direct {
            let f = std::fs::OpenOptions::new().append(true).open(target)?;
            return Ok(AtomicFile {
                target: target.to_path_buf(),
                sink: Sink::Direct(BufWriter::with_capacity(WRITE_BUFFER, f)),
            });
        }
        let keep = match kind {
            OutputKind::Replace => {
                drop_cached_pages(target);
                Some(Box::new(std::fs::metadata(target)?))
            }
            _ => None,
        };
        let dir = target
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        let name = target
            .file_name()
            .ok_or_else(|| refuse(target, "not a file name"))?;
        let mut builder = tempfile::Builder::new();
        let prefix = format!(".{}.", name.to_string_lossy());
        builder.prefix(&prefix).suffix(".tmp");
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            builder.permissions(std::fs::Permissions::from_mode(0o666));
        }
        let mut l = live();
        if CLOSING.load(std::sync::atomic::Ordering::SeqCst) {
            return Err(io::Error::new(
                io::ErrorKind::Interrupted,
                "interrupted: no new output is started",
            ));
        }
        let file = builder.tempfile_in(dir)?;
        let temp = file.path().to_path_buf();
        l.push(temp.clone());
        drop(l);
        Ok(AtomicFile {
            target: target.to_path_buf(),
            sink: Sink::Staged {
                file: Some(BufWriter::with_capacity(WRITE_BUFFER, file)),
                temp,
                keep,
            },
        })
    }

    /// The path this output goes to.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Whether the output is written in place (a device, FIFO or stream), not staged.
    pub fn is_direct(&self) -> bool {
        matches!(self.sink, Sink::Direct(_))
    }

    fn writer(&mut self) -> io::Result<&mut dyn Write> {
        match &mut self.sink {
            Sink::Staged { file: Some(f), .. } => Ok(f),
            Sink::Staged { file: None, .. } => Err(io::Error::other("output already committed")),
            Sink::Direct(f) => Ok(f),
        }
    }

    /// Flushes and puts the file in place.
    ///
    /// Staged: flush, then give the temporary the replaced file's permissions, then rename
    /// it over the target. The rename is atomic: a reader sees the old file or the whole new
    /// one, never a part, whatever happens to this process. The data are not `fsync`ed first
    /// (that would cost a third of a large run's time); durability across a power cut is
    /// left to the file system. On any failure the temporary is removed and the target is
    /// untouched. Direct: flush, reporting the write error of a full or closed device.
    pub fn commit(mut self) -> io::Result<()> {
        match &mut self.sink {
            Sink::Direct(f) => f.flush(),
            Sink::Staged { file, temp, keep } => {
                let w = file
                    .take()
                    .ok_or_else(|| io::Error::other("committed twice"))?;
                // On error the temporary inside the error is dropped, which removes it.
                let tmp = w.into_inner().map_err(|e| e.into_error())?;
                if let Some(m) = keep.as_ref() {
                    tmp.as_file().set_permissions(m.permissions())?;
                    #[cfg(unix)]
                    {
                        use std::os::unix::fs::MetadataExt;
                        // Only root may give a file away; elsewhere this fails harmlessly.
                        let _ =
                            std::os::unix::fs::fchown(tmp.as_file(), Some(m.uid()), Some(m.gid()));
                    }
                }
                let mut l = live();
                l.retain(|p| p != temp);
                if CLOSING.load(std::sync::atomic::Ordering::SeqCst) {
                    return Err(io::Error::new(
                        io::ErrorKind::Interrupted,
                        "interrupted before the output was put in place",
                    ));
                }
                let r = if keep.is_some() {
                    replace_by_exchange(tmp, &self.target)
                } else {
                    tmp.persist(&self.target).map(drop).map_err(|e| e.error)
                };
                drop(l);
                r
            }
        }
    }
}

/// Asks the kernel to drop the page-cache copy of the file about to be replaced (Linux,
/// `posix_fadvise(POSIX_FADV_DONTNEED)`; a hint: the file itself is untouched and stays
/// readable). Its cached pages would otherwise have to be reclaimed while the new file is
/// written, which made replacing a 2.8 GB output markedly slower than writing a new one.
///
/// It runs on a thread of its own, while the new file is written: when the old file's pages
/// are still dirty (it was written moments ago), the kernel writes them out first, which
/// took a fifth of a 6 h run's time when done in line.
fn drop_cached_pages(target: &Path) {
    #[cfg(target_os = "linux")]
    if let Ok(f) = File::open(target) {
        std::thread::spawn(move || {
            let _ = rustix::fs::fadvise(&f, 0, None, rustix::fs::Advice::DontNeed);
        });
    }
    #[cfg(not(target_os = "linux"))]
    let _ = target;
}

/// Puts the finished temporary `tmp` in place of the existing regular file `target`.
///
/// On Linux, by `renameat2(RENAME_EXCHANGE)`: the two names swap atomically (a reader sees
/// the old file or the new one, never neither), then the temporary's name, which now holds
/// the old file, is removed. A plain rename over an existing file makes ext4 (its default
/// `auto_da_alloc`) write the new file's data out before the rename returns, which cost a
/// 24 h NPY run (2.8 GB) several seconds; the exchange does not. Where the exchange is not
/// supported (another OS or file system), a plain atomic rename.
fn replace_by_exchange(tmp: tempfile::NamedTempFile, target: &Path) -> io::Result<()> {
    #[cfg(target_os = "linux")]
    {
        use rustix::fs::{renameat_with, RenameFlags, CWD};
        if renameat_with(CWD, tmp.path(), CWD, target, RenameFlags::EXCHANGE).is_ok() {
            // The temporary's name now holds the replaced file: dropping `tmp` removes it.
            return tmp.close();
        }
    }
    tmp.persist(target).map(drop).map_err(|e| e.error)
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.writer()?.write(buf)
    }
    fn write_all(&mut self, buf: &[u8]) -> io::Result<()> {
        self.writer()?.write_all(buf)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.writer()?.flush()
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if let Sink::Staged { file, temp, .. } = &mut self.sink {
            if let Some(w) = file.take() {
                // Forget the buffer unflushed; the NamedTempFile removes the temporary.
                let (tmp, _) = w.into_parts();
                drop(tmp);
                live().retain(|p| p != temp);
            }
        }
    }
}

/// One chunk of rows of the common NPY layout: row k is t = (`first` + k)/f_s, then the
/// three axes times `scale`, four little-endian doubles.
struct NpyRows {
    scale: f64,
    rate_hz: f64,
    first: u64,
}

/// 2⁵², as a double.
const TWO52: f64 = 4_503_599_627_370_496.0;

/// `k as f64` for k < 2⁵², bit for bit, in two vector-friendly operations: the bits of 2⁵²
/// with k in the low mantissa are the double 2⁵² + k exactly, and the subtraction is exact
/// (the conversion `k as f64` has no vector instruction before AVX-512).
#[inline(always)]
fn small_u64_to_f64(k: u64) -> f64 {
    f64::from_bits(TWO52.to_bits() | k) - TWO52
}

impl NpyRows {
    crate::signal::wide::twin! {
        /// Writes `samples` into `line` (32 bytes per sample), four rows at a time where the
        /// row numbers are below 2⁵² (the time column's division then runs four to an
        /// instruction on AVX2); the same bits as one row at a time.
        fn pack / pack_avx2 / pack_as_built (&self, line: &mut [u8], samples: &[Sample])
    }

    #[inline(always)]
    fn pack_as_built(&self, line: &mut [u8], samples: &[Sample]) {
        let (scale, rate, first) = (self.scale, self.rate_hz, self.first);
        let n = samples.len();
        debug_assert!(line.len() >= 32 * n, "32 bytes per row");
        let mut done = 0;
        // Every row number below `end` ≤ 2⁵² is below 2⁵²: the trick is exact for all.
        if first
            .checked_add(n as u64)
            .is_some_and(|end| end <= 1 << 52)
        {
            let mut dst = line.chunks_exact_mut(128);
            let mut src = samples.chunks_exact(4);
            for (k, (d, s)) in (&mut dst).zip(&mut src).enumerate() {
                let base = first + 4 * k as u64;
                let t: [f64; 4] = std::array::from_fn(|j| small_u64_to_f64(base + j as u64) / rate);
                for (j, row) in d.chunks_exact_mut(32).enumerate() {
                    put_row(row, t[j], &s[j], scale);
                }
            }
            done = n - n % 4;
        }
        for (k, (dst, s)) in line[32 * done..]
            .chunks_exact_mut(32)
            .zip(&samples[done..])
            .enumerate()
        {
            put_row(dst, (first + (done + k) as u64) as f64 / rate, s, scale);
        }
    }
}

/// One row of the common NPY layout into its 32 bytes: `t`, then the axes times `scale`.
#[inline(always)]
fn put_row(row: &mut [u8], t: f64, s: &Sample, scale: f64) {
    row[0..8].copy_from_slice(&t.to_le_bytes());
    row[8..16].copy_from_slice(&(s[0] * scale).to_le_bytes());
    row[16..24].copy_from_slice(&(s[1] * scale).to_le_bytes());
    row[24..32].copy_from_slice(&(s[2] * scale).to_le_bytes());
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn npy_rows_are_the_bytes_of_one_row_at_a_time() {
        // Row numbers from 0, and from just below 2⁵² (a chunk ending at or before 2⁵²
        // takes the four-row path, one that goes past it is done one row at a time),
        // chunk lengths around multiples of four, rates whose reciprocals are not exact.
        let samples: Vec<Sample> = (0..37)
            .map(|k| [k as f64 * 0.37 - 3.0, 1e-9 * k as f64, -(k as f64).sqrt()])
            .collect();
        for rate in [1000.0, 3.0, 1.0 / 7.0] {
            for first in [0u64, 5, (1 << 52) - 6, (1 << 52) + 3] {
                for n in [0usize, 1, 2, 3, 4, 5, 6, 7, 8, 37] {
                    let s = &samples[..n];
                    let mut want = Vec::new();
                    for (k, x) in s.iter().enumerate() {
                        let t = (first + k as u64) as f64 / rate;
                        for v in [t, x[0] * 0.5, x[1] * 0.5, x[2] * 0.5] {
                            want.extend_from_slice(&v.to_le_bytes());
                        }
                    }
                    let rows = NpyRows {
                        scale: 0.5,
                        rate_hz: rate,
                        first,
                    };
                    let mut got = vec![0u8; 32 * n];
                    rows.pack(&mut got, s);
                    assert_eq!(got, want, "rate {rate}, first {first}, {n} rows");
                    let mut base = vec![0u8; 32 * n];
                    crate::signal::wide::baseline(|| rows.pack(&mut base, s));
                    assert_eq!(base, want, "baseline: rate {rate}, first {first}, {n} rows");
                }
            }
        }
        for k in [0u64, 1, 12345, (1 << 52) - 1] {
            assert_eq!(small_u64_to_f64(k).to_bits(), (k as f64).to_bits());
        }
    }

    fn fixed(x: f64, d: u32) -> String {
        let mut v = Vec::new();
        push_fixed(&mut v, x, d, 10f64.powi(d as i32), &mut ryu::Buffer::new());
        String::from_utf8(v).unwrap()
    }

    #[test]
    fn fixed_decimals_match_printf_and_parse_back_within_half_a_unit() {
        assert_eq!(fixed(1.002314564756967, 6), "1.002315");
        assert_eq!(fixed(-0.00042322603663797755, 6), "-0.000423");
        assert_eq!(fixed(-1e-9, 3), "-0.000");
        assert_eq!(fixed(2047.0, 0), "2047");
        assert_eq!(fixed(-3.5, 0), "-4");
        assert_eq!(fixed(0.0, 2), "0.00");
        assert_eq!(fixed(f64::INFINITY, 4), "inf");
        assert_eq!(fixed(1e300, 4), "1e300");
        // Against Rust's own correctly rounded `{:.N}` over many values: the digits
        // may differ only where x·10^N lands within rounding of a tie.
        for k in 0..20_000 {
            let x = (k as f64 - 10_000.0) * 0.000_123_456_789_1;
            for d in [0, 3, 6, 9] {
                let got = fixed(x, d);
                let back: f64 = got.parse().unwrap();
                let unit = 10f64.powi(-(d as i32));
                // Half a unit of the last decimal, plus the rounding of x·10^d (and of
                // the parse back): a few ε·|x|.
                let bound = 0.5 * unit * (1.0 + 1e-12) + 4.0 * f64::EPSILON * x.abs();
                assert!((back - x).abs() <= bound, "{x} {d} {got}");
                let want = format!("{x:.*}", d as usize);
                if got != want {
                    let frac = (x.abs() * 10f64.powi(d as i32)).fract();
                    assert!((frac - 0.5).abs() < 1e-6, "{x} {d}: {got} vs {want}");
                }
            }
        }
    }

    /// The CSV rows from row `first` as the writer printed them before its integer
    /// formatting: time and values through `ryu`, or values in the previous fixed form.
    #[allow(clippy::too_many_arguments)]
    fn csv_rows_before(
        samples: &[Sample],
        truth: Option<&[Sample]>,
        axes: &[usize],
        scale: f64,
        truth_scale: f64,
        rate: f64,
        first: u64,
        digits: Option<u32>,
    ) -> String {
        let value = |x: f64| match digits {
            Some(d) => crate::io::decimal::tests::fixed_before(x, d),
            None => ryu::Buffer::new().format(x).to_string(),
        };
        let mut out = String::new();
        for (k, s) in samples.iter().enumerate() {
            let t = (first + k as u64) as f64 / rate;
            out += ryu::Buffer::new().format(t);
            for &i in axes {
                out += &format!(",{}", value(s[i] * scale));
            }
            if let Some(tr) = truth {
                for &i in axes {
                    out += &format!(",{}", value(tr[k][i] * truth_scale));
                }
            }
            out.push('\n');
        }
        out
    }

    #[test]
    fn csv_rows_are_the_bytes_of_the_previous_writer_in_every_mode() {
        // Values: a spread of accelerations, and special ones.
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let special = [
            0.0,
            -0.0,
            f64::NAN,
            f64::INFINITY,
            -1e300,
            5e-324,
            0.5,
            -2.5e-7,
        ];
        let values: Vec<Sample> = (0..700)
            .map(|k| {
                let mut s = [0.0; 3];
                for v in &mut s {
                    let r = next();
                    *v = if k % 50 == 7 {
                        special[(r % special.len() as u64) as usize]
                    } else {
                        ((r >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 40.0
                    };
                }
                s
            })
            .collect();
        let truth: Vec<Sample> = values.iter().map(|s| [s[2], s[0], -s[1]]).collect();
        let axis_sets = [
            AxisSet([true; 3]),
            AxisSet([false, false, true]),
            AxisSet([true, false, true]),
        ];
        let mut cases = 0;
        for rate in [1000.0, 100.0, 1600.0, 3200.0, 3.0, 1000.5, 1e6, 0.5] {
            let last = TimeStep::new(rate).map_or(1 << 40, |s| ((1u64 << 50) - 1) / s.m);
            for first in [0, 123_456_789, last - 300] {
                for digits in [None, Some(0), Some(3), Some(6), Some(15)] {
                    for (a, axes) in axis_sets.iter().enumerate() {
                        for with_truth in [false, true] {
                            let (suffix, scale) = if a == 1 {
                                ("V", 1.0)
                            } else {
                                ("g", 1.0 / 9.80665)
                            };
                            let mut out = Vec::new();
                            let w = if with_truth {
                                SampleWriter::with_truth(
                                    &mut out,
                                    Format::Csv,
                                    *axes,
                                    suffix,
                                    scale,
                                    AccelUnit::Mps2,
                                    rate,
                                    u64::MAX,
                                )
                            } else {
                                SampleWriter::with_unit(
                                    &mut out,
                                    Format::Csv,
                                    *axes,
                                    suffix,
                                    scale,
                                    rate,
                                    u64::MAX,
                                )
                            };
                            let mut w = w.unwrap().digits(digits).unwrap();
                            w.row = first;
                            // Chunks of uneven lengths, the last one crossing N = 2^50.
                            let mut at = 0;
                            for len in [1, 299, 400] {
                                let chunk = &values[at..at + len];
                                if with_truth {
                                    w.write_with_truth(chunk, &truth[at..at + len]).unwrap();
                                } else {
                                    w.write(chunk).unwrap();
                                }
                                at += len;
                            }
                            drop(w);
                            let text = String::from_utf8(out).unwrap();
                            let (_, rows) = text.split_once('\n').unwrap();
                            let axes: Vec<usize> = axes.iter().map(|a| a as usize).collect();
                            let want = csv_rows_before(
                                &values,
                                with_truth.then_some(&truth[..]),
                                &axes,
                                scale,
                                1.0,
                                rate,
                                first,
                                digits,
                            );
                            assert_eq!(rows, want, "rate {rate} first {first} digits {digits:?} axes {a} truth {with_truth}");
                            cases += 1;
                        }
                    }
                }
            }
        }
        assert_eq!(cases, 8 * 3 * 5 * 3 * 2);
    }

    #[test]
    fn csv_digits_rows_and_range() {
        let mut out = Vec::new();
        let mut w = SampleWriter::new(
            &mut out,
            Format::Csv,
            AxisSet([true; 3]),
            AccelUnit::Mps2,
            10.0,
            2,
        )
        .unwrap()
        .digits(Some(3))
        .unwrap();
        w.write(&[[1.0, -2.00049, 0.1235], [0.0, 0.0, 9.81]])
            .unwrap();
        w.finish().unwrap();
        assert_eq!(
            String::from_utf8(out).unwrap(),
            "t_s,ax_mps2,ay_mps2,az_mps2\n0.0,1.000,-2.000,0.124\n0.1,0.000,0.000,9.810\n"
        );
        let w = SampleWriter::new(
            Vec::new(),
            Format::Csv,
            AxisSet([true; 3]),
            AccelUnit::G,
            10.0,
            1,
        )
        .unwrap();
        assert!(w.digits(Some(MAX_DIGITS + 1)).is_err());
    }

    #[test]
    fn npy_header_is_aligned_and_well_formed() {
        let mut v = Vec::new();
        write_npy_header(&mut v, 1234, 4).unwrap();
        assert_eq!(v.len() % 64, 0);
        assert_eq!(&v[..8], b"\x93NUMPY\x01\x00");
        let hl = u16::from_le_bytes([v[8], v[9]]) as usize;
        assert_eq!(10 + hl, v.len());
        let text = std::str::from_utf8(&v[10..]).unwrap();
        assert!(text.contains("'shape': (1234, 4)") && text.ends_with('\n'));
    }

    #[test]
    fn csv_rows_have_header_and_units() {
        let axes = AxisSet([true, true, true]);
        let mut w =
            SampleWriter::new(Vec::new(), Format::Csv, axes, AccelUnit::G, 10.0, 2).unwrap();
        w.write(&[
            [0.0, 0.0, STANDARD_GRAVITY_MPS2],
            [STANDARD_GRAVITY_MPS2, 0.0, 0.0],
        ])
        .unwrap();
        let text = String::from_utf8(w.finish().unwrap()).unwrap();
        assert_eq!(
            text,
            "t_s,ax_g,ay_g,az_g\n0.0,0.0,0.0,1.0\n0.1,1.0,0.0,0.0\n"
        );
    }

    #[test]
    fn short_run_is_an_error() {
        let w = SampleWriter::new(
            Vec::new(),
            Format::Npy,
            AxisSet([true; 3]),
            AccelUnit::G,
            10.0,
            2,
        )
        .unwrap();
        assert!(w.finish().is_err());
    }

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn atomic_file_leaves_nothing_unless_committed() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out.csv");
        {
            let mut f = AtomicFile::create(&target).unwrap();
            f.write_all(b"partial").unwrap();
            // The temporary exists while writing, under a random hidden name.
            let n = names(dir.path());
            assert_eq!(n.len(), 1);
            assert!(
                n[0].starts_with(".out.csv.") && n[0].ends_with(".tmp"),
                "{n:?}"
            );
        }
        assert!(!target.exists());
        assert!(names(dir.path()).is_empty());
        let mut f = AtomicFile::create(&target).unwrap();
        f.write_all(b"whole").unwrap();
        f.commit().unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"whole");
        assert_eq!(names(dir.path()), ["out.csv"]);
    }

    #[test]
    fn two_outputs_at_once_get_different_temporaries() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out.csv");
        let a = AtomicFile::create(&target).unwrap();
        let b = AtomicFile::create(&target).unwrap();
        assert_eq!(names(dir.path()).len(), 2);
        drop((a, b));
        assert!(names(dir.path()).is_empty());
    }

    #[test]
    fn a_failed_rename_removes_the_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out.csv");
        let mut f = AtomicFile::create(&target).unwrap();
        f.write_all(b"data").unwrap();
        // The target became a non-empty directory meanwhile: the rename must fail.
        std::fs::create_dir(&target).unwrap();
        std::fs::write(target.join("keep"), b"x").unwrap();
        assert!(f.commit().is_err());
        assert_eq!(names(dir.path()), ["out.csv"]);
        assert_eq!(std::fs::read(target.join("keep")).unwrap(), b"x");
    }

    #[cfg(unix)]
    #[test]
    fn replacing_keeps_the_permissions_and_a_new_file_gets_the_usual_ones() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out.csv");
        std::fs::write(&target, b"old").unwrap();
        std::fs::set_permissions(&target, std::fs::Permissions::from_mode(0o640)).unwrap();
        let mut f = AtomicFile::create(&target).unwrap();
        f.write_all(b"new").unwrap();
        f.commit().unwrap();
        let mode = std::fs::metadata(&target).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o640);
        assert_eq!(std::fs::read(&target).unwrap(), b"new");
        // The replaced file is gone (no temporary holding it is left), and a reader that
        // opened the old file before the commit still reads the old content.
        let names = |d: &Path| {
            let mut v: Vec<String> = std::fs::read_dir(d)
                .unwrap()
                .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect();
            v.sort();
            v
        };
        assert_eq!(names(dir.path()), ["out.csv"]);
        let mut reader = std::fs::File::open(&target).unwrap();
        let mut f = AtomicFile::create(&target).unwrap();
        f.write_all(b"newer").unwrap();
        f.commit().unwrap();
        let mut old = String::new();
        std::io::Read::read_to_string(&mut reader, &mut old).unwrap();
        assert_eq!(old, "new");
        assert_eq!(std::fs::read(&target).unwrap(), b"newer");
        assert_eq!(names(dir.path()), ["out.csv"]);
        // A new file: the mode File::create gives (0666 less the umask), not the 0600 of a
        // temporary.
        let plain = dir.path().join("plain");
        std::fs::File::create(&plain).unwrap();
        let fresh = dir.path().join("fresh.csv");
        AtomicFile::create(&fresh).unwrap().commit().unwrap();
        let m = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(m(&fresh), m(&plain));
    }

    #[cfg(unix)]
    #[test]
    fn a_symlinked_output_is_refused_and_its_target_untouched() {
        let dir = tempfile::tempdir().unwrap();
        let victim = dir.path().join("victim.txt");
        std::fs::write(&victim, b"precious").unwrap();
        let link = dir.path().join("out.csv");
        std::os::unix::fs::symlink(&victim, &link).unwrap();
        let e = AtomicFile::create(&link).err().expect("refused");
        assert!(e.to_string().contains("symbolic link"), "{e}");
        // A dangling link too (it would create the file it points to).
        let dangling = dir.path().join("d.csv");
        std::os::unix::fs::symlink(dir.path().join("nowhere"), &dangling).unwrap();
        assert!(AtomicFile::create(&dangling).is_err());
        assert!(!dir.path().join("nowhere").exists());
        assert_eq!(std::fs::read(&victim).unwrap(), b"precious");
        assert_eq!(names(dir.path()), ["d.csv", "out.csv", "victim.txt"]);
        // A directory is refused.
        assert!(AtomicFile::create(dir.path()).is_err());
    }

    #[cfg(unix)]
    fn mkfifo(path: &Path) {
        let ok = std::process::Command::new("mkfifo")
            .arg(path)
            .status()
            .unwrap()
            .success();
        assert!(ok, "mkfifo failed");
    }

    #[cfg(unix)]
    #[test]
    fn a_fifo_is_written_directly_and_stays_a_fifo() {
        use std::os::unix::fs::FileTypeExt;
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("pipe.csv");
        mkfifo(&fifo);
        assert_eq!(output_kind(&fifo).unwrap(), OutputKind::Direct);
        let reader = {
            let fifo = fifo.clone();
            std::thread::spawn(move || std::fs::read(&fifo).unwrap())
        };
        let mut f = AtomicFile::create(&fifo).unwrap();
        assert!(f.is_direct());
        f.write_all(b"through the pipe").unwrap();
        f.commit().unwrap();
        assert_eq!(reader.join().unwrap(), b"through the pipe");
        assert!(std::fs::symlink_metadata(&fifo)
            .unwrap()
            .file_type()
            .is_fifo());
        assert_eq!(names(dir.path()), ["pipe.csv"]);
    }

    #[cfg(unix)]
    #[test]
    fn a_fifo_whose_reader_left_gives_a_write_error_not_success() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("pipe.csv");
        mkfifo(&fifo);
        let reader = {
            let fifo = fifo.clone();
            std::thread::spawn(move || {
                use std::io::Read;
                let mut f = File::open(&fifo).unwrap();
                let mut b = [0u8; 16];
                let _ = f.read(&mut b);
            })
        };
        let mut f = AtomicFile::create(&fifo).unwrap();
        f.write_all(b"first bytes").unwrap();
        f.flush().unwrap();
        reader.join().unwrap();
        // The reader has closed: writing more than the buffer must fail, and be reported.
        let chunk = vec![b'x'; 1 << 16];
        let r = (0..64)
            .try_for_each(|_| f.write_all(&chunk))
            .and_then(|_| f.commit());
        assert_eq!(r.unwrap_err().kind(), io::ErrorKind::BrokenPipe);
    }
}
