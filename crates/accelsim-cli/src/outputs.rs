//! What a command writes: its output files, checked before any work and put in place
//! together at the end, and its report on standard output.
//!
//! * [`Plan`]: every output path of a command is checked before the command reads or
//!   computes anything — a known extension, not a directory, not a link to another file, a
//!   folder that exists and can be written, and not the same file as one of the command's
//!   inputs or another of its outputs (device + inode, so through links and hard links).
//! * [`Outputs`]: the files of one run, staged as temporaries ([`AtomicFile`]) and put in
//!   place by [`Outputs::commit`] only after every one of them was written and flushed; an
//!   error before that leaves none of them (the temporaries are removed when dropped).
//!   Devices, FIFOs and `/dev/stdout` are written directly, as produced.
//! * [`outln!`]/[`out!`]: the report on standard output, through one writer. A closed pipe
//!   (`| head`) drops the rest of the report quietly and the command finishes (status 0);
//!   any other write error is reported and ends the program with status 1, after removing
//!   the unfinished temporaries.
//! * [`install_signal_handlers`]: SIGINT, SIGTERM and SIGHUP remove the temporaries of
//!   unfinished outputs and exit with 128 + the signal number (130 for Ctrl-C).

use std::fmt;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use accelsim::io::output::{output_kind, AtomicFile, OutputKind};
use anyhow::{bail, Result};

/// The words of [`Plan::output`]'s error for a name without one of the extensions (a
/// command may add its own hint to that error alone).
pub const EXTENSION_REFUSED: &str = "the file name must end in";

/// Exit status of a run that failed while writing an output (disk full, closed FIFO…).
pub const EXIT_WRITE_FAILED: i32 = 1;
/// Exit status of a run refused for its arguments or inputs, before any output.
pub const EXIT_USAGE: i32 = 2;

/// A failure while writing or putting in place an output file: exit status 1.
#[derive(Debug)]
pub struct WriteFailed {
    path: PathBuf,
    source: anyhow::Error,
}

impl fmt::Display for WriteFailed {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "cannot write {}: {:#}", self.path.display(), self.source)
    }
}

impl std::error::Error for WriteFailed {}

/// Marks `e` as a failure to write `path`.
pub fn write_failed(path: &Path, e: impl Into<anyhow::Error>) -> anyhow::Error {
    anyhow::Error::new(WriteFailed {
        path: path.to_path_buf(),
        source: e.into(),
    })
}

/// A path compared by identity: an existing file by device + inode (so through links and
/// hard links; read from its metadata, never by opening it, which would block on a FIFO),
/// a file still to be made by its canonical folder and name.
#[derive(PartialEq, Eq)]
enum Key {
    Existing(u64, u64),
    New(PathBuf),
}

impl Key {
    fn of(path: &Path) -> Option<Key> {
        use std::os::unix::fs::MetadataExt;
        if let Ok(m) = std::fs::metadata(path) {
            return Some(Key::Existing(m.dev(), m.ino()));
        }
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        let dir = std::fs::canonicalize(dir).ok()?;
        Some(Key::New(dir.join(path.file_name()?)))
    }
}

/// The inputs and outputs of one command, checked before any work.
#[derive(Default)]
pub struct Plan {
    inputs: Vec<(String, PathBuf, Key)>,
    outputs: Vec<(String, PathBuf, Key)>,
}

impl Plan {
    /// An empty plan.
    pub fn new() -> Plan {
        Plan::default()
    }

    /// Names an input file (given as `what`); a missing one is left to its reader to report.
    pub fn input(&mut self, what: &str, path: &Path) -> &mut Plan {
        if let Some(k @ Key::Existing(..)) = Key::of(path) {
            self.inputs.push((what.to_string(), path.to_path_buf(), k));
        }
        self
    }

    /// Checks an output file given with `flag`, whose name must end in one of `extensions`
    /// (any name when empty): see the module documentation for what is checked.
    pub fn output(&mut self, flag: &str, path: &Path, extensions: &[&str]) -> Result<()> {
        let shown = path.display();
        let kind = output_kind(path).map_err(|e| anyhow::anyhow!("{flag} {e}"))?;
        // A missing folder has no key; it is reported below.
        let key = Key::of(path);
        for (what, p, k) in &self.inputs {
            if key.as_ref() == Some(k) {
                bail!(
                    "{flag} {shown} is the same file as the input {what} {}: writing it would destroy the input; choose another output name",
                    p.display()
                );
            }
        }
        for (other, p, k) in &self.outputs {
            if key.as_ref() == Some(k) {
                bail!(
                    "{flag} {shown} is the same file as {other} {}: give each output its own name",
                    p.display()
                );
            }
        }
        if !extensions.is_empty() && kind != OutputKind::Direct {
            let ext = path
                .extension()
                .and_then(|e| e.to_str())
                .unwrap_or("")
                .to_ascii_lowercase();
            if !extensions.contains(&ext.as_str()) {
                let list: Vec<String> = extensions.iter().map(|e| format!(".{e}")).collect();
                bail!("{flag} {shown}: {EXTENSION_REFUSED} {}", list.join(" or "));
            }
        }
        if kind != OutputKind::Direct {
            let dir = match path.parent() {
                Some(d) if !d.as_os_str().is_empty() => d,
                _ => Path::new("."),
            };
            if !dir.is_dir() {
                bail!(
                    "{flag} {shown}: the folder {} does not exist (create it first)",
                    dir.display()
                );
            }
            // The real test of "writable": make (and at once remove) a temporary there.
            if let Err(e) = tempfile::Builder::new()
                .prefix(".accelsim-probe.")
                .tempfile_in(dir)
            {
                bail!(
                    "{flag} {shown}: cannot write in the folder {}: {e}",
                    dir.display()
                );
            }
        }
        if let Some(key) = key {
            self.outputs
                .push((flag.to_string(), path.to_path_buf(), key));
        }
        Ok(())
    }
}

/// The output files of one run, put in place together by [`Outputs::commit`].
#[derive(Default)]
pub struct Outputs {
    files: Vec<AtomicFile>,
    notes: Vec<String>,
}

impl Outputs {
    /// No outputs yet.
    pub fn new() -> Outputs {
        Outputs::default()
    }

    /// Opens an output (a temporary, or a device in place) to be written by the caller and
    /// then handed back with [`Outputs::add`].
    pub fn open(path: &Path) -> Result<AtomicFile> {
        AtomicFile::create(path).map_err(|e| write_failed(path, e))
    }

    /// Adds an output written by the caller; `note` is printed (stderr) once it is in place.
    pub fn add(&mut self, file: AtomicFile, note: String) {
        self.files.push(file);
        self.notes.push(note);
    }

    /// Adds an output whose whole content is `bytes`.
    pub fn put(&mut self, path: &Path, bytes: &[u8], note: String) -> Result<()> {
        let mut f = Outputs::open(path)?;
        f.write_all(bytes).map_err(|e| write_failed(path, e))?;
        self.add(f, note);
        Ok(())
    }

    /// Flushes every output, then puts each in place. A write error of any output leaves
    /// none of the staged files in place.
    pub fn commit(mut self) -> Result<()> {
        for f in &mut self.files {
            f.flush().map_err(|e| write_failed(f.target(), e))?;
        }
        let mut files = std::mem::take(&mut self.files).into_iter();
        let notes = std::mem::take(&mut self.notes);
        for note in notes {
            let f = files.next().expect("one note per file");
            let path = f.target().to_path_buf();
            f.commit().map_err(|e| write_failed(&path, e))?;
            if !note.is_empty() {
                eprintln!("{note}");
            }
        }
        Ok(())
    }
}

/// Set once a reader closed standard output: the rest of the report is dropped.
static STDOUT_CLOSED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Writes report text to standard output (see [`outln!`]).
///
/// A closed pipe (`| head`): the reader has what it wanted, so the rest of the report is
/// dropped and the command still finishes (its files are written) with status 0. Any other
/// write error ends the program with the error and status 1, leaving no output file.
pub fn stdout_write(args: fmt::Arguments<'_>) {
    use std::sync::atomic::Ordering;
    if STDOUT_CLOSED.load(Ordering::Relaxed) {
        return;
    }
    let mut s = io::stdout().lock();
    if let Err(e) = s.write_fmt(args) {
        stdout_error(e);
    }
}

/// Flushes standard output at the end of a run.
pub fn stdout_flush() {
    if STDOUT_CLOSED.load(std::sync::atomic::Ordering::Relaxed) {
        return;
    }
    if let Err(e) = io::stdout().lock().flush() {
        stdout_error(e);
    }
}

/// The result of streaming to standard output: a closed pipe is success (the reader took
/// what it wanted), another write error ends the program as in [`stdout_write`]; other
/// errors are returned.
pub fn stdout_result(r: Result<()>) -> Result<()> {
    if let Err(e) = &r {
        if let Some(io) = e.chain().find_map(|c| c.downcast_ref::<io::Error>()) {
            stdout_error(io::Error::new(io.kind(), io.to_string()));
            return Ok(());
        }
    }
    r
}

/// A closed pipe: note it and go on. Anything else: remove unfinished temporaries, report,
/// exit with status 1.
fn stdout_error(e: io::Error) {
    if e.kind() == io::ErrorKind::BrokenPipe {
        STDOUT_CLOSED.store(true, std::sync::atomic::Ordering::Relaxed);
        return;
    }
    accelsim::io::output::remove_unfinished();
    let _ = writeln!(io::stderr(), "error: cannot write to standard output: {e}");
    std::process::exit(EXIT_WRITE_FAILED);
}

/// `println!` for reports: through [`stdout_write`], never a panic.
#[macro_export]
macro_rules! outln {
    () => { $crate::outputs::stdout_write(format_args!("\n")) };
    ($($arg:tt)*) => {{
        $crate::outputs::stdout_write(format_args!($($arg)*));
        $crate::outputs::stdout_write(format_args!("\n"));
    }};
}

/// `print!` for reports: through [`stdout_write`], never a panic.
#[macro_export]
macro_rules! out {
    ($($arg:tt)*) => { $crate::outputs::stdout_write(format_args!($($arg)*)) };
}

/// On SIGINT, SIGTERM or SIGHUP: remove the temporaries of unfinished outputs, say so, and
/// exit with 128 + the signal number.
pub fn install_signal_handlers() {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) else {
        return;
    };
    std::thread::spawn(move || {
        if let Some(sig) = signals.forever().next() {
            let n = accelsim::io::output::remove_unfinished();
            let name = match sig {
                SIGINT => "SIGINT",
                SIGTERM => "SIGTERM",
                _ => "SIGHUP",
            };
            let _ = writeln!(
                io::stderr(),
                "\ninterrupted ({name}): {n} unfinished output{} removed",
                if n == 1 { "" } else { "s" }
            );
            std::process::exit(128 + sig);
        }
    });
}
