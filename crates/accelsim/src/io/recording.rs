//! Reading recorded (or simulated) acceleration: CSV and NPY files into samples in m/s².
//!
//! Three layouts are read:
//!
//! * **our CSV** ([`crate::io::output`]): header `t_s,ax_g,ay_g,az_g` (or `_mps2`), one row
//!   per sample. The unit comes from the column name; the rate from `t_s`.
//! * **our NPY**: a float64 2-D array (format 1.0–3.0, C order, `<f8`), columns
//!   time then axes. NPY stores no names or units: columns are selected by number `0`,
//!   `1`, …; give the unit and either the rate or the time column `0`. A four-column file
//!   is taken as accelsim's own (time, x, y, z): by default its channels are columns 1, 2,
//!   3, labelled `ax`, `ay`, `az`, and its rate comes from column 0 (the unit must still be
//!   given).
//! * **plain CSV** with optional `key,value` metadata lines before the header, e.g.
//!
//!   ```text
//!   Fs,100
//!   Logging Type,1
//!   ax,ay,az,gx,gy,gz
//!   2508,-604,14684,-429,140,-53
//!   ```
//!
//!   A metadata key `Fs` (or `rate`, `rate_hz`, `sample rate`, any case) gives the rate in
//!   Hz; when the file also has a `t_s` column, the two must agree to 1 part in 10⁶ (else
//!   [`RecordingError::RateMismatch`]: give the rate or the time column to choose). A rate
//!   given ([`RateSpec::Hz`]) overrules a CSV's `t_s` column, which is then not read but
//!   for its ends: where the rate they imply differs (by more than 1 part in 10⁶),
//!   [`Recording::rate_source`] says so.
//!   Integer counts need a scale ([`ColumnUnit::Counts`], e.g. 16384 counts per g).
//!
//! The header is the first line whose every field is a name (not a number) and which is
//! followed by a line with as many fields that is not all names; lines before it must be
//! `key,value` pairs. Lines starting with `#` are comments; fields are trimmed.
//!
//! **Time.** A time column (`t_s`, or any name: seconds, unless it ends in `_ms` or `_us`)
//! must increase strictly; the rate is (n − 1)/(t_last − t_first), rounded to a whole
//! number of Hz when within 1 part in 10⁹ of one (decimal time stamps). Allan analysis
//! needs uniform sampling, so an interval outside 0.5 … 1.5 × the median interval (a gap,
//! a repeated block) is refused; smaller jitter is accepted and averaged.
//!
//! **Values.** Every sample used must be finite and, in m/s², within ±[`MAX_ABS_ACCEL_MPS2`]
//! (10⁹ m/s²: beyond any accelerometer, and inside f64 with room for the analyses' sums);
//! time steps and 1/Δt must be finite. A UTF-8 byte-order mark is accepted.
//!
//! Every error names the file, the line (CSV) or row (NPY) and the column, and what is
//! valid; names and cells quoted in a message are cut to 60 characters (binary garbage
//! does not flood the terminal). Only the columns used are parsed; every row must have the
//! header's field count.

use std::io::{self, Read};
use std::path::Path;

use crate::spec::units::{MAX_ABS_ACCEL_MPS2, STANDARD_GRAVITY_MPS2};

/// What [`Recording::rate_source`] holds when a rate given overrules a CSV's `t_s`
/// column whose times say otherwise (followed by the rate they say).
pub const RATE_OVERRULES_TIME: &str = "given, overruling the column t_s, whose times say";

/// Where the sample rate comes from.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum RateSpec {
    /// Metadata `Fs`/`rate` if present, else a `t_s` column, else an error.
    #[default]
    Auto,
    /// Given, Hz.
    Hz(f64),
    /// From this time column.
    TimeColumn(String),
}

/// Unit of the selected columns.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum ColumnUnit {
    /// From the column name's suffix: `_g` (standard gravity) or `_mps2`.
    #[default]
    FromName,
    /// Standard gravity g₀ = 9.80665 m/s² (for columns without a suffix).
    G,
    /// m/s² (for columns without a suffix).
    Mps2,
    /// Raw counts, `per_g` counts per g₀: a = counts / per_g · 9.80665 m/s².
    Counts {
        /// Counts per g₀ (e.g. 16384 for an MPU-6050 at ±2 g).
        per_g: f64,
    },
}

/// What to read.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ReadOptions {
    /// Columns to read; empty → every acceleration column (`ax`, `ay`, `az`, with or
    /// without `_g`/`_mps2`).
    pub columns: Vec<String>,
    /// Sample rate source.
    pub rate: RateSpec,
    /// Unit of the columns.
    pub unit: ColumnUnit,
}

/// One column of a recording, in m/s².
#[derive(Debug, Clone, PartialEq)]
pub struct Channel {
    /// Column name as in the file.
    pub name: String,
    /// Samples, m/s².
    pub samples_mps2: Vec<f64>,
}

/// A read recording.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// The file, as given.
    pub path: String,
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Where the rate came from, e.g. `metadata Fs (line 1)`, `column t_s`, `given`.
    pub rate_source: String,
    /// How the columns were scaled to m/s², e.g. `counts / 16384 per g`.
    pub unit_note: String,
    /// Every column name in the file.
    pub available: Vec<String>,
    /// `key,value` metadata lines before the header.
    pub metadata: Vec<(String, String)>,
    /// The selected columns.
    pub channels: Vec<Channel>,
}

impl Recording {
    /// Samples per channel.
    pub fn len(&self) -> usize {
        self.channels.first().map_or(0, |c| c.samples_mps2.len())
    }
    /// No samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Why a recording could not be read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RecordingError {
    /// The file could not be opened or read.
    #[error("{path}: cannot read: {source}")]
    Io {
        /// File.
        path: String,
        /// Cause.
        source: io::Error,
    },
    /// The CSV reader failed (e.g. invalid UTF-8, an unclosed quote).
    #[error("{path}: line {line}: {message}")]
    Csv {
        /// File.
        path: String,
        /// Line (1-based).
        line: u64,
        /// What went wrong.
        message: String,
    },
    /// No header line was found.
    #[error("{path}: no header naming the columns (e.g. `t_s,ax_g,ay_g,az_g` or `ax,ay,az`); metadata lines before it must be `key,value`")]
    NoHeader {
        /// File.
        path: String,
    },
    /// A line before the header is neither metadata nor the header.
    #[error("{path}: line {line}: `{text}` is neither `key,value` metadata nor the column header (data before a header?)")]
    BadPreamble {
        /// File.
        path: String,
        /// Line.
        line: u64,
        /// The line.
        text: String,
    },
    /// A row has a different number of fields from the header.
    #[error("{path}: line {line}: {found} fields, but the header has {expected} ({header})")]
    Ragged {
        /// File.
        path: String,
        /// Line.
        line: u64,
        /// Fields found.
        found: usize,
        /// Fields of the header.
        expected: usize,
        /// The header, joined.
        header: String,
    },
    /// A cell is not a number.
    #[error("{path}: {at}, column {column} (field {field}): `{text}` is not a number")]
    NotNumber {
        /// File.
        path: String,
        /// `line L` or `row R`.
        at: String,
        /// Column name.
        column: String,
        /// Field number, 1-based.
        field: usize,
        /// The cell.
        text: String,
    },
    /// A cell is NaN or infinite.
    #[error("{path}: {at}, column {column}: `{text}` is not finite (NaN or infinite); every sample must be a finite number")]
    NotFinite {
        /// File.
        path: String,
        /// `line L` or `row R`.
        at: String,
        /// Column name.
        column: String,
        /// The value as text.
        text: String,
    },
    /// A sample's magnitude is beyond any acceleration (see [`MAX_ABS_ACCEL_MPS2`]).
    #[error("{path}: {at}, column {column}: `{text}` is {value_mps2:e} m/s²: beyond ±{max:e} m/s² (about 10⁸ g), which no accelerometer reads; a wrong unit or a corrupted file?", max = MAX_ABS_ACCEL_MPS2)]
    TooLarge {
        /// File.
        path: String,
        /// `line L` or `row R`.
        at: String,
        /// Column name.
        column: String,
        /// The value as written.
        text: String,
        /// The value in m/s² (may be infinite after scaling).
        value_mps2: f64,
    },
    /// The metadata rate contradicts the time column.
    #[error("{path}: metadata {key} (line {line}) says {meta_hz} Hz, but column {column} says {time_hz} Hz: give the rate or the time column explicitly to choose one (or correct the file)")]
    RateMismatch {
        /// File.
        path: String,
        /// The metadata key.
        key: String,
        /// Its line.
        line: u64,
        /// The metadata rate, Hz.
        meta_hz: f64,
        /// The time column.
        column: String,
        /// The rate from the time column, Hz.
        time_hz: f64,
    },
    /// A time column whose steps are not finite.
    #[error("{path}: {at}, column {column}: time {this} s after {prev} s: the time step overflows (times and their differences must be finite)")]
    TimeOverflow {
        /// File.
        path: String,
        /// `line L` or `row R`.
        at: String,
        /// Time column.
        column: String,
        /// Previous time, s.
        prev: f64,
        /// This time, s.
        this: f64,
    },
    /// A requested column does not exist.
    #[error("{path}: no column `{wanted}`; available: {}", available.join(", "))]
    MissingColumn {
        /// File.
        path: String,
        /// The name asked for.
        wanted: String,
        /// Every column of the file.
        available: Vec<String>,
    },
    /// A column asked for twice (by the same name or, in accelsim's NPY, by its number
    /// and its name).
    #[error("{path}: column `{column}` is asked for twice; give each column once")]
    DuplicateColumn {
        /// File.
        path: String,
        /// The second request.
        column: String,
    },
    /// A column selected for analysis is the time column the sample rate is read from.
    #[error("{path}: column `{column}` is the time column the sample rate is read from, not an acceleration; choose the acceleration columns, or give the rate (--rate) to analyse it as data")]
    TimeColumnChosen {
        /// File.
        path: String,
        /// The column, as the file or its report names it.
        column: String,
    },
    /// No column was selected and none looks like acceleration.
    #[error("{path}: no acceleration column (ax, ay, az, optionally with _g or _mps2) to pick by default; choose one; available: {}", available.join(", "))]
    NoDefaultColumn {
        /// File.
        path: String,
        /// Every column of the file.
        available: Vec<String>,
    },
    /// The unit of a column is unknown or contradicts the given one.
    #[error("{path}: column {column}: {why}")]
    Unit {
        /// File.
        path: String,
        /// Column.
        column: String,
        /// Why.
        why: String,
    },
    /// Time does not increase.
    #[error("{path}: {at}, column {column}: time {this} s after {prev} s: time must increase strictly ({kind})")]
    TimeNotIncreasing {
        /// File.
        path: String,
        /// `line L` or `row R`.
        at: String,
        /// Time column.
        column: String,
        /// Previous time, s.
        prev: f64,
        /// This time, s.
        this: f64,
        /// `duplicate time` or `time goes backwards`.
        kind: &'static str,
    },
    /// Sampling is not uniform.
    #[error("{path}: {at}, column {column}: interval {dt} s, but the median interval is {median} s: Allan analysis needs uniform sampling (intervals within 0.5…1.5 × the median); a gap in the record?")]
    NonUniform {
        /// File.
        path: String,
        /// `line L` or `row R`.
        at: String,
        /// Time column.
        column: String,
        /// The interval, s.
        dt: f64,
        /// The median interval, s.
        median: f64,
    },
    /// The rate is outside [`RATE_RANGE_HZ`] (or not a number).
    #[error("{path}: sample rate {value} Hz ({from}): valid 1e-6 … 1e9 Hz")]
    Rate {
        /// File.
        path: String,
        /// The value.
        value: String,
        /// Where it came from.
        from: String,
    },
    /// No rate given and none found.
    #[error("{path}: no sample rate: no `Fs,…` metadata line and no `t_s` column; give the rate (Hz) or a time column")]
    NoRate {
        /// File.
        path: String,
    },
    /// Too few samples.
    #[error("{path}: {found} sample{}; at least {needed} are needed", if *found == 1 { "" } else { "s" })]
    TooFew {
        /// File.
        path: String,
        /// Samples found.
        found: usize,
        /// Needed.
        needed: usize,
    },
    /// The file changed between two reads of it ([`NpyStream`], which reads a file again
    /// for each pass).
    #[error("{path}: changed while it was being read ({why}); read it again once it is complete")]
    Changed {
        /// File.
        path: String,
        /// What changed.
        why: String,
    },
    /// The NPY file is malformed or of an unsupported kind.
    #[error("{path}: not a readable NPY file: {why}")]
    Npy {
        /// File.
        path: String,
        /// Why.
        why: String,
    },
}

/// Fewest samples [`read`] accepts (an Allan deviation needs two).
pub const MIN_SAMPLES: usize = 2;

/// Reads `path` (NPY if it starts with the NPY magic, else CSV).
pub fn read(path: &Path, opts: &ReadOptions) -> Result<Recording, RecordingError> {
    let name = path.display().to_string();
    let io_err = |source| RecordingError::Io {
        path: name.clone(),
        source,
    };
    // A pipe or FIFO can be read only once: whole, into memory (up to the CSV cap), then
    // parsed as a file would be.
    if !is_regular(path) {
        let bytes =
            crate::files::read_capped(path, crate::files::RECORDING_LIMIT).map_err(io_err)?;
        return read_bytes(&bytes, &name, opts);
    }
    // The first bytes: NPY's magic string, and enough more to quote in an error.
    let mut head = [0u8; 16];
    let got = first_bytes(path, &mut head).map_err(io_err)?;
    let is_npy = head[..got].starts_with(NPY_MAGIC);
    let named_npy = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("npy"));
    if named_npy && !is_npy {
        // Read as CSV, a binary file would fail as "not UTF-8 text", which names neither
        // the format expected nor what the file is.
        return Err(npy_error(&name, not_npy_why(&head[..got])));
    }
    if !is_npy {
        // The same for a file of another name: it is not a recording at all.
        not_csv_text(&head[..got], &name)?;
    }
    let table = if is_npy {
        read_npy(path, &name, opts)?
    } else {
        read_csv(path, &name, opts)?
    };
    assemble(table, &name, opts)
}

/// Parsed cells of the used columns.
struct Table {
    columns: Vec<String>,
    /// Display name of each column (the channel names): the column names, except for
    /// accelsim's four-column NPY layout (see [`npy_labels`]).
    labels: Vec<String>,
    metadata: Vec<(String, String, u64)>,
    /// Per column index used: values; and the location label of each row.
    values: Vec<Option<Vec<f64>>>,
    /// Line (CSV) or row (NPY) of each sample.
    lines: Lines,
    row_word: &'static str,
    /// A time column checked while streaming instead of kept (NPY): its column and summary.
    time_summary: Option<(usize, TimeSummary)>,
    /// With a rate given, a CSV's `t_s` column is not read, but its first and last values
    /// are kept where they parse (the rate they imply is said beside the given one when the
    /// two disagree; never an error: a given rate is how a user overrules the column).
    t_s_ends: Option<(f64, f64)>,
    /// Per column: scaled to m/s² as it was read (NPY), with the first value out of range
    /// (its row and the value as read) if any; `None`: to be scaled by [`channels`].
    scaled: Vec<Option<(f64, Option<OutOfRange>)>>,
}

/// A value out of range: its row and the value as read.
type OutOfRange = (usize, f64);

/// A time column seen once, in order, without keeping it: first and last value, and
/// whether every step is increasing, finite (after the unit scale) and within 1.5 × the
/// smallest step (then within 0.5 … 1.5 × the median whatever the median; see
/// [`rate_from_time`]). When not `ok`, the column is read again and checked in full.
#[derive(Debug, Clone, Copy)]
struct TimeSummary {
    scale: f64,
    first: f64,
    last: f64,
    rows: usize,
    lo: f64,
    hi: f64,
    increasing: bool,
}

impl TimeSummary {
    fn new(scale: f64) -> TimeSummary {
        TimeSummary {
            scale,
            first: 0.0,
            last: 0.0,
            rows: 0,
            lo: f64::INFINITY,
            hi: 0.0,
            increasing: true,
        }
    }

    fn push(&mut self, t: f64) {
        if self.rows == 0 {
            self.first = t;
        } else {
            let dt = (t - self.last) * self.scale;
            self.increasing &= t > self.last && dt.is_finite();
            self.lo = self.lo.min(dt);
            self.hi = self.hi.max(dt);
        }
        self.last = t;
        self.rows += 1;
    }

    /// [`TimeSummary::push`] of each of `ts` in turn, with the same result: the steps'
    /// smallest and largest taken in four lanes (comparisons, where `f64::min` and `max`
    /// would also handle a NaN, which a step of finite times cannot be), so that the loop
    /// does not wait on one running minimum.
    fn push_many(&mut self, ts: &[f64]) {
        let Some((&t0, rest)) = ts.split_first() else {
            return;
        };
        self.push(t0);
        let scale = self.scale;
        let (mut lo, mut hi) = ([self.lo; 4], [self.hi; 4]);
        let mut increasing = self.increasing;
        // The step from p to t, into one lane's smallest and largest.
        let step = |p: f64, t: f64, lo: &mut f64, hi: &mut f64, inc: &mut bool| {
            let dt = (t - p) * scale;
            *inc &= (t > p) & dt.is_finite();
            *lo = if dt < *lo { dt } else { *lo };
            *hi = if dt > *hi { dt } else { *hi };
        };
        let body = rest.len() / 4 * 4;
        for (a, b) in ts[..body].chunks_exact(4).zip(rest[..body].chunks_exact(4)) {
            for l in 0..4 {
                step(a[l], b[l], &mut lo[l], &mut hi[l], &mut increasing);
            }
        }
        for (&p, &t) in ts[body..].iter().zip(&rest[body..]) {
            step(p, t, &mut lo[0], &mut hi[0], &mut increasing);
        }
        self.lo = lo
            .into_iter()
            .fold(f64::INFINITY, |m, v| if v < m { v } else { m });
        self.hi = hi.into_iter().fold(0.0, |m, v| if v > m { v } else { m });
        self.increasing = increasing;
        self.last = ts[ts.len() - 1];
        self.rows += rest.len();
    }

    /// `other`, the summary of the times that follow this one's, joined on: as if they
    /// had been pushed here in turn.
    fn append(&mut self, other: &TimeSummary) {
        if other.rows == 0 {
            return;
        }
        self.push(other.first);
        self.lo = if other.lo < self.lo {
            other.lo
        } else {
            self.lo
        };
        self.hi = if other.hi > self.hi {
            other.hi
        } else {
            self.hi
        };
        self.increasing &= other.increasing;
        self.last = other.last;
        self.rows += other.rows - 1;
    }

    /// Every check of [`rate_from_time`] passes without the median.
    fn ok(&self) -> bool {
        self.increasing
            && ((self.last - self.first) * self.scale).is_finite()
            && self.hi <= 1.5 * self.lo
    }
}

/// Where each sample is in the file.
enum Lines {
    /// NPY: sample k is row k.
    Rows(usize),
    /// CSV: the line of each sample, as runs of consecutive lines (a new run after a
    /// comment or blank line): (first sample of the run, its line); and the sample count.
    Runs(Vec<(usize, u64)>, usize),
}

impl Lines {
    fn len(&self) -> usize {
        match self {
            Lines::Rows(n) => *n,
            Lines::Runs(_, n) => *n,
        }
    }
    fn get(&self, k: usize) -> u64 {
        match self {
            Lines::Rows(_) => k as u64,
            Lines::Runs(runs, _) => {
                let (first, line) = runs[runs.partition_point(|r| r.0 <= k) - 1];
                line + (k - first) as u64
            }
        }
    }
    /// CSV: sample `len()` is on `line`.
    fn push(&mut self, line: u64) {
        if let Lines::Runs(runs, n) = self {
            match runs.last() {
                Some(&(first, l)) if l + (*n - first) as u64 == line => {}
                _ => runs.push((*n, line)),
            }
            *n += 1;
        }
    }
}

/// `s` cut to at most 60 characters, control characters replaced (binary garbage must not
/// flood a message).
fn shorten(s: &str) -> String {
    const MAX: usize = 60;
    let clean: String = s
        .chars()
        .map(|c| if c.is_control() { '\u{fffd}' } else { c })
        .collect();
    if clean.chars().count() <= MAX {
        clean
    } else {
        let head: String = clean.chars().take(MAX).collect();
        format!("{head}… ({} characters)", s.chars().count())
    }
}

/// Column names for a message: each shortened, at most 20 of them.
fn list(columns: &[String]) -> Vec<String> {
    let mut out: Vec<String> = columns.iter().take(20).map(|c| shorten(c)).collect();
    if columns.len() > 20 {
        out.push(format!("… ({} columns)", columns.len()));
    }
    out
}

/// Display names of NPY columns: `t_s, ax, ay, az` for the four columns accelsim writes
/// for a three-axis part (time, then x, y, z), else the column numbers. Columns are still
/// selected by number (`--column 1`).
fn npy_labels(cols: usize) -> Vec<String> {
    if cols == 4 {
        ["t_s", "ax", "ay", "az"].map(String::from).to_vec()
    } else {
        (0..cols).map(|c| c.to_string()).collect()
    }
}

fn is_number(s: &str) -> bool {
    s.parse::<f64>().is_ok()
}

fn is_accel_name(s: &str) -> bool {
    let base = s
        .strip_suffix("_g")
        .or_else(|| s.strip_suffix("_mps2"))
        .unwrap_or(s);
    matches!(base, "ax" | "ay" | "az")
}

const RATE_KEYS: [&str; 5] = ["fs", "rate", "rate_hz", "sample rate", "sampling rate"];

/// Whether the columns are an NPY file's four, named by number: accelsim's own layout
/// (`simulate --format npy`: t_s, then x, y, z).
fn is_ours(columns: &[String]) -> bool {
    columns.len() == 4 && columns.iter().enumerate().all(|(i, c)| *c == i.to_string())
}

/// The columns `read` will parse: the selected ones, and the time column if any.
fn wanted(
    columns: &[String],
    opts: &ReadOptions,
    path: &str,
) -> Result<(Vec<usize>, Option<usize>), RecordingError> {
    // accelsim's own NPY layout also answers to the names its report gives (t_s, ax, ay,
    // az) beside its column numbers.
    let ours = is_ours(columns);
    let labels = if ours { npy_labels(4) } else { Vec::new() };
    let find = |w: &str| {
        columns
            .iter()
            .position(|c| c == w)
            .or_else(|| labels.iter().position(|l| l == w))
            .ok_or_else(|| RecordingError::MissingColumn {
                path: path.to_string(),
                wanted: shorten(w),
                available: list(columns),
            })
    };
    let mut idx = Vec::new();
    // Four NPY columns (named by number) are taken as accelsim's own layout, time then x,
    // y, z: by default the three axes, timed by column 0.
    if opts.columns.is_empty() && ours {
        idx.extend([1, 2, 3]);
    } else if opts.columns.is_empty() {
        idx.extend((0..columns.len()).filter(|&i| is_accel_name(&columns[i])));
        if idx.is_empty() {
            return Err(RecordingError::NoDefaultColumn {
                path: path.to_string(),
                available: list(columns),
            });
        }
    } else {
        for c in &opts.columns {
            let i = find(c)?;
            if idx.contains(&i) {
                return Err(RecordingError::DuplicateColumn {
                    path: path.to_string(),
                    column: shorten(c),
                });
            }
            idx.push(i);
        }
    }
    let time = match &opts.rate {
        RateSpec::TimeColumn(t) => Some(find(t)?),
        RateSpec::Auto if ours => Some(0),
        RateSpec::Auto => columns.iter().position(|c| c == "t_s"),
        RateSpec::Hz(_) => None,
    };
    // The time column read as acceleration would be a ramp of seconds taken for m/s².
    if let Some(t) = time.filter(|t| idx.contains(t)) {
        return Err(RecordingError::TimeColumnChosen {
            path: path.to_string(),
            column: shorten(labels.get(t).unwrap_or(&columns[t])),
        });
    }
    Ok((idx, time))
}

/// Reads a recording held in memory (NPY if it starts with the NPY magic, else CSV), as
/// [`read`] reads a file; `name` names it in errors.
pub fn read_bytes(
    bytes: &[u8],
    name: &str,
    opts: &ReadOptions,
) -> Result<Recording, RecordingError> {
    let table = if bytes.starts_with(NPY_MAGIC) {
        parse_npy(bytes, name, opts)?
    } else {
        not_csv_text(bytes, name)?;
        parse_csv(csv_builder().from_reader(bytes), name, opts)?
    };
    assemble(table, name, opts)
}

fn csv_builder() -> csv::ReaderBuilder {
    let mut b = csv::ReaderBuilder::new();
    // Fields are trimmed as `csv::Trim::All` would (`str::trim`, which covers its ASCII
    // trim too), but by [`parse_csv`]: the header lines as whole records, data rows only in
    // the fields used (`Trim::All` builds a new record for every row).
    b.has_headers(false).flexible(true).comment(Some(b'#'));
    b
}

fn read_csv(path: &Path, name: &str, opts: &ReadOptions) -> Result<Table, RecordingError> {
    let file =
        crate::files::open_capped(path, crate::files::RECORDING_LIMIT).map_err(|source| {
            RecordingError::Io {
                path: name.to_string(),
                source,
            }
        })?;
    parse_csv(csv_builder().from_reader(file), name, opts)
}

fn parse_csv<R: Read>(
    mut rdr: csv::Reader<R>,
    name: &str,
    opts: &ReadOptions,
) -> Result<Table, RecordingError> {
    let mut records = rdr.records();
    let mut next = || -> Result<Option<csv::StringRecord>, RecordingError> {
        let mut r = records.next().transpose().map_err(|e| csv_err(name, e))?;
        if let Some(r) = r.as_mut() {
            r.trim();
        }
        Ok(r)
    };
    let line_of = |r: &csv::StringRecord| r.position().map_or(0, |p| p.line());
    let mut metadata = Vec::new();
    let mut pending = next()?;
    let (header, first_data) = loop {
        let Some(r) = pending.take() else {
            return Err(RecordingError::NoHeader {
                path: name.to_string(),
            });
        };
        let all_names = r.iter().all(|f| !f.is_empty() && !is_number(f));
        let nx = next()?;
        if all_names {
            if let Some(n) = &nx {
                if n.len() == r.len() && !n.iter().all(|f| !f.is_empty() && !is_number(f)) {
                    break (r, nx);
                }
            } else if r.len() != 2 {
                // A header with no data: let the sample count say so.
                break (r, None);
            }
        }
        if r.len() == 2 && !r[0].is_empty() && !is_number(&r[0]) {
            metadata.push((r[0].to_string(), r[1].to_string(), line_of(&r)));
            pending = nx;
            continue;
        }
        return Err(RecordingError::BadPreamble {
            path: name.to_string(),
            line: line_of(&r),
            text: shorten(&r.iter().collect::<Vec<_>>().join(",")),
        });
    };
    let columns: Vec<String> = header.iter().map(str::to_string).collect();
    let (mut idx, time) = wanted(&columns, opts, name)?;
    idx.extend(time);
    idx.sort_unstable();
    idx.dedup();
    let mut values: Vec<Option<Vec<f64>>> = vec![None; columns.len()];
    for &i in &idx {
        values[i] = Some(Vec::new());
    }
    // A given rate leaves `t_s` unread: its ends only, to say where they disagree.
    let t_s_col = match opts.rate {
        RateSpec::Hz(_) => columns.iter().position(|c| c == "t_s"),
        _ => None,
    };
    // The first value parsed at once; the last row's text kept (copied into one buffer,
    // not parsed per row) and parsed at the end.
    let (mut t_first, mut t_last) = (None, String::new());
    drop(records);
    let mut lines = Lines::Runs(Vec::new(), 0);
    // One record reused for every data row (not a new one per row).
    let mut r = csv::StringRecord::new();
    let mut row = match first_data {
        Some(first) => {
            r = first;
            true
        }
        None => false,
    };
    while row {
        let line = line_of(&r);
        if r.len() != columns.len() {
            return Err(RecordingError::Ragged {
                path: name.to_string(),
                line,
                found: r.len(),
                expected: columns.len(),
                header: columns.join(","),
            });
        }
        for &i in &idx {
            let text = r[i].trim();
            let v: f64 = text.parse().map_err(|_| RecordingError::NotNumber {
                path: name.to_string(),
                at: format!("line {line}"),
                column: shorten(&columns[i]),
                field: i + 1,
                text: shorten(text),
            })?;
            if !v.is_finite() {
                return Err(RecordingError::NotFinite {
                    path: name.to_string(),
                    at: format!("line {line}"),
                    column: shorten(&columns[i]),
                    text: shorten(text),
                });
            }
            values[i].as_mut().expect("selected").push(v);
        }
        if let Some(c) = t_s_col {
            if t_first.is_none() {
                t_first = Some(r[c].trim().parse::<f64>().ok());
            }
            t_last.clear();
            t_last.push_str(r[c].trim());
        }
        lines.push(line);
        row = rdr.read_record(&mut r).map_err(|e| csv_err(name, e))?;
    }
    let t_s_ends = match (t_first, t_last.parse::<f64>()) {
        (Some(Some(a)), Ok(b)) => Some((a, b)),
        _ => None,
    };
    Ok(Table {
        labels: columns.clone(),
        columns,
        metadata,
        values,
        lines,
        row_word: "line",
        time_summary: None,
        t_s_ends,
        scaled: Vec::new(),
    })
}

/// What a recording may be, for the errors of a file that is neither.
const READABLE: &str =
    "a recording is CSV text in UTF-8, or an NPY file, whatever its name ends in";

fn csv_err(path: &str, e: csv::Error) -> RecordingError {
    let line = e.position().map_or(0, |p| p.line());
    match e.into_kind() {
        csv::ErrorKind::Io(source) => RecordingError::Io {
            path: path.to_string(),
            source,
        },
        kind => RecordingError::Csv {
            path: path.to_string(),
            line,
            message: match kind {
                csv::ErrorKind::Utf8 { err, .. } => {
                    format!("not UTF-8 text: {err}; {READABLE}")
                }
                other => format!("{other:?}"),
            },
        },
    }
}

/// Reads an NPY file as a stream, keeping only the columns `opts` selects (and the time
/// column): memory is rows × (columns read) × 8 bytes, not the whole file. The file may
/// be up to [`crate::files::NPY_RECORDING_LIMIT`]; the columns kept, at most
/// [`crate::files::RECORDING_LIMIT`] bytes of values each.
fn read_npy(path: &Path, name: &str, opts: &ReadOptions) -> Result<Table, RecordingError> {
    // A time column only used for the rate is checked while streaming; if that check is
    // not conclusive (or fails), the file is read again keeping the column, for the full
    // check and its exact message.
    let t = read_npy_pass(path, name, opts, true)?;
    match t.time_summary {
        Some((_, summary)) if !summary.ok() => read_npy_pass(path, name, opts, false),
        _ => Ok(t),
    }
}

/// One streaming pass over an NPY file; `stream_time`: summarise a time-only column
/// ([`TimeSummary`]) instead of keeping it.
fn read_npy_pass(
    path: &Path,
    name: &str,
    opts: &ReadOptions,
    stream_time: bool,
) -> Result<Table, RecordingError> {
    let (mut f, pending, rows, cols) = npy_open(path, name)?;
    let mut cols_read = NpyColumns::new(rows, cols, name, opts, stream_time, true)?;
    // A regular file of a million rows or more whose size is the shape's: read in two
    // halves side by side. Otherwise (a pipe, a short file, a size the shape does not
    // match, whose error the stream gives) in one stream.
    let data_start = data_start(&f, &pending).ok();
    let whole = f
        .file()
        .metadata()
        .ok()
        .filter(|m| m.is_file())
        .map(|m| m.len());
    let data_bytes = (rows as u64).saturating_mul(8 * cols as u64);
    match (data_start, whole) {
        (Some(start), Some(len))
            if rows >= 1 << 20 && start.checked_add(data_bytes) == Some(len) =>
        {
            cols_read.read_halves(f.file(), start)?
        }
        _ => npy_data(&mut f, pending, cols, name, &mut cols_read, |_| {})?,
    }
    let mut t = cols_read.finish()?;
    if overruled_time(opts, &t.columns, t.values[0].is_some()) {
        t.t_s_ends = data_start.and_then(|start| npy_column_ends(f.file(), start, (rows, cols), 0));
    }
    Ok(t)
}

/// Whether a given rate overrules accelsim's layout's time column (column 0 of its four,
/// not read as data, `data_has_0` false): then its first and last values are read, so
/// that the rate they imply is said beside the given one where the two disagree
/// ([`given_rate_source`]), as for a CSV's `t_s`.
fn overruled_time(opts: &ReadOptions, columns: &[String], data_has_0: bool) -> bool {
    matches!(opts.rate, RateSpec::Hz(_)) && is_ours(columns) && !data_has_0
}

/// The first and last values of column `c` of an NPY file's `rows` × `cols` data at
/// `data_start`, if both can be read.
fn npy_column_ends(
    file: &std::fs::File,
    data_start: u64,
    (rows, cols): (usize, usize),
    c: usize,
) -> Option<(f64, f64)> {
    let at = |row: usize| {
        let mut v = [0u8; 8];
        read_at(file, &mut v, data_start + 8 * (row * cols + c) as u64).ok()?;
        Some(f64::from_le_bytes(v))
    };
    at(0).zip(at(rows.checked_sub(1)?))
}

/// The rows of an NPY recording and the names of the columns [`read`] would select from it
/// under `opts` (the analysed ones, not the time column), from its header alone; `None`
/// for a file that is not NPY. Lets a caller that needs one column at a time (a long
/// recording whose selected columns would not fit in memory together) read them in turn.
pub fn npy_selection(
    path: &Path,
    opts: &ReadOptions,
) -> Result<Option<(usize, Vec<String>)>, RecordingError> {
    let name = path.display().to_string();
    if !is_regular(path) {
        // A pipe is read once, by [`read`]; a missing file is its error to give.
        return Ok(None);
    }
    let mut head = [0u8; NPY_MAGIC.len()];
    let got = first_bytes(path, &mut head).map_err(|source| RecordingError::Io {
        path: name.clone(),
        source,
    })?;
    if !head[..got].starts_with(NPY_MAGIC) {
        return Ok(None);
    }
    let (_, _, rows, cols) = npy_open(path, &name)?;
    let columns: Vec<String> = (0..cols).map(|c| c.to_string()).collect();
    let (idx, _) = wanted(&columns, opts, &name)?;
    Ok(Some((
        rows,
        idx.into_iter().map(|i| columns[i].clone()).collect(),
    )))
}

/// The magic string an NPY file starts with.
const NPY_MAGIC: &[u8] = b"\x93NUMPY";

/// Whether `path` is a regular file (one that can be read more than once, unlike a pipe).
fn is_regular(path: &Path) -> bool {
    std::fs::metadata(path).is_ok_and(|m| m.is_file())
}

/// Fills `buf` with the first bytes of the file at `path` (under the NPY cap: a CSV is then
/// opened under its own), as many as it has: their count.
fn first_bytes(path: &Path, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut f = crate::files::open_capped(path, crate::files::NPY_RECORDING_LIMIT)?;
    read_full(&mut f, buf)
}

/// Opens an NPY file and reads its header: the file positioned after what was read, the
/// data bytes read with the header, and the shape (rows, columns).
fn npy_open(
    path: &Path,
    name: &str,
) -> Result<(crate::files::Capped, Vec<u8>, usize, usize), RecordingError> {
    let io_err = |source| RecordingError::Io {
        path: name.to_string(),
        source,
    };
    let mut f =
        crate::files::open_capped(path, crate::files::NPY_RECORDING_LIMIT).map_err(io_err)?;
    let mut head = vec![0u8; 12];
    let got = read_full(&mut f, &mut head).map_err(io_err)?;
    head.truncate(got);
    let (hlen, start) = npy_header_len(&head, name)?;
    if head.len() < start + hlen {
        let mut rest = vec![0u8; start + hlen - head.len()];
        let got = read_full(&mut f, &mut rest).map_err(io_err)?;
        head.extend_from_slice(&rest[..got]);
    }
    let (rows, cols) = npy_shape(&head, hlen, start, name)?;
    let pending = head.split_off(start + hlen);
    Ok((f, pending, rows, cols))
}

/// Values per read of an NPY file's rows (1 MiB or so).
const READ_VALUES: usize = 1 << 17;
/// Values per piece parsed at a time (128 KiB or so, so that a piece stays in cache while
/// it is checked and its columns gathered).
const PARSE_VALUES: usize = 1 << 14;

/// Whole rows of `cols` values that hold at least `values` values (at least one row).
fn rows_for(values: usize, cols: usize) -> usize {
    1 + values / cols
}

/// Where an NPY file's data start: its position after the header was read, less the data
/// bytes read with the header (`pending`).
fn data_start(f: &crate::files::Capped, pending: &[u8]) -> std::io::Result<u64> {
    use std::io::Seek;
    let mut file = f.file();
    Ok(file.stream_position()? - pending.len() as u64)
}

/// The data of an NPY file from `f` on (after `pending`, data bytes already read), in
/// order, to `cols_read` (which checks it) and then, whole rows at a time, to `rows`.
fn npy_data(
    f: &mut crate::files::Capped,
    mut pending: Vec<u8>,
    cols: usize,
    name: &str,
    cols_read: &mut NpyColumns,
    mut rows: impl FnMut(&[u8]),
) -> Result<(), RecordingError> {
    let io_err = |source| RecordingError::Io {
        path: name.to_string(),
        source,
    };
    // Whole rows at a time, 1 MiB or so per read (parsed in pieces that stay in cache); a
    // second thread reads the next part of the file while this one parses (reads of the
    // same sizes as one thread would make: the rest of the first part after the header,
    // then whole parts).
    let size = 8 * cols * rows_for(READ_VALUES, cols);
    let first = size.saturating_sub(pending.len()).max(1);
    std::thread::scope(|scope| {
        let (tx, rx) = std::sync::mpsc::sync_channel::<std::io::Result<Vec<u8>>>(4);
        // Parts go back to the reader once parsed: a few buffers in turn, each zeroed
        // (and its pages faulted in) once, not a fresh megabyte every read.
        let (back, spare) = std::sync::mpsc::channel::<Vec<u8>>();
        scope.spawn(move || {
            let mut want = first;
            loop {
                let mut part = spare.try_recv().unwrap_or_default();
                part.resize(want, 0);
                let r = read_full(&mut *f, &mut part).map(|got| {
                    part.truncate(got);
                    part
                });
                let more = matches!(&r, Ok(p) if p.len() == want);
                if tx.send(r).is_err() || !more {
                    break;
                }
                want = size;
            }
        });
        for part in rx {
            let part = part.map_err(io_err)?;
            let got = part.len();
            let data = if pending.is_empty() {
                part
            } else {
                let mut d = std::mem::take(&mut pending);
                d.extend_from_slice(&part);
                let _ = back.send(part);
                d
            };
            let len = data.len();
            let whole = len - len % (8 * cols);
            cols_read.push(&data[..whole])?;
            rows(&data[..whole]);
            if whole < len {
                pending = data[whole..].to_vec();
            }
            let _ = back.send(data);
            if got == 0 || len < size {
                break;
            }
        }
        if !pending.is_empty() {
            cols_read.push_tail(pending.len())?;
        }
        Ok::<(), RecordingError>(())
    })
}

/// Reads until `buf` is full or the end; returns the bytes read.
fn read_full<R: Read>(r: &mut R, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut got = 0;
    while got < buf.len() {
        match r.read(&mut buf[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(got)
}

/// Why a file named `.npy` whose first bytes are `head` is not one: it lacks NPY's magic
/// string, and, where its first bytes are another common format's signature, which.
fn not_npy_why(head: &[u8]) -> String {
    let what = known_binary(head).map_or(String::new(), |what| {
        format!(" (its first bytes say {what})")
    });
    let shown: Vec<String> = head.iter().map(|b| format!("{b:02x}")).collect();
    let text = head
        .iter()
        .all(|b| b.is_ascii_graphic() || b.is_ascii_whitespace());
    if head.is_empty() {
        "the file is empty; an NPY file starts with the magic string \\x93NUMPY".into()
    } else if text {
        format!(
            "it starts with the text `{}`, not NPY's magic string \\x93NUMPY; a CSV \
             recording is read as CSV when its name does not end in .npy (rename it .csv)",
            String::from_utf8_lossy(head)
                .lines()
                .next()
                .unwrap_or("")
                .trim_end()
        )
    } else {
        format!(
            "it starts with the bytes {}, not NPY's magic string \\x93NUMPY{what}",
            shown.join(" ")
        )
    }
}

/// Refuses a file that is not NPY (`head`, its first bytes) as not CSV text either, where
/// they are a known binary format's signature or hold control characters.
fn not_csv_text(head: &[u8], name: &str) -> Result<(), RecordingError> {
    let head = &head[..head.len().min(16)];
    let control = head
        .iter()
        .any(|&b| b.is_ascii_control() && !b.is_ascii_whitespace());
    let why = match known_binary(head) {
        Some(what) => format!("its first bytes say {what}"),
        None if control => format!(
            "it starts with the bytes {}, control characters among them (a binary file)",
            head.iter()
                .map(|b| format!("{b:02x}"))
                .collect::<Vec<_>>()
                .join(" ")
        ),
        None => return Ok(()),
    };
    Err(RecordingError::Csv {
        path: name.to_string(),
        line: 1,
        message: format!("not CSV text: {why}; {READABLE}"),
    })
}

/// What a file is whose first bytes `head` are a known binary format's signature (PNG,
/// ZIP, gzip, PDF), if they are.
fn known_binary(head: &[u8]) -> Option<&'static str> {
    let known: [(&[u8], &str); 4] = [
        (b"\x89PNG", "a PNG image"),
        (
            b"PK\x03\x04",
            "a ZIP archive (an .npz of several arrays, or a zipped file)",
        ),
        (b"\x1f\x8b", "gzip-compressed"),
        (b"%PDF", "a PDF document"),
    ];
    known
        .iter()
        .find(|(sig, _)| head.starts_with(sig))
        .map(|&(_, what)| what)
}

fn npy_error(name: &str, why: String) -> RecordingError {
    RecordingError::Npy {
        path: name.to_string(),
        why,
    }
}

/// The header length field and where the header starts, from the first bytes.
fn npy_header_len(bytes: &[u8], name: &str) -> Result<(usize, usize), RecordingError> {
    if bytes.len() < 10 {
        return Err(npy_error(name, "shorter than an NPY header".into()));
    }
    match bytes[6] {
        1 => Ok((u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10)),
        2 | 3 if bytes.len() >= 12 => Ok((
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        )),
        v => Err(npy_error(
            name,
            format!("format version {v}.x (1, 2 and 3 are read)"),
        )),
    }
}

/// (rows, columns) from the header text; checks the data type, order and row count.
fn npy_shape(
    bytes: &[u8],
    hlen: usize,
    start: usize,
    name: &str,
) -> Result<(usize, usize), RecordingError> {
    let bad = |why: String| npy_error(name, why);
    let header = bytes
        .get(start..start + hlen)
        .and_then(|h| std::str::from_utf8(h).ok())
        .ok_or_else(|| bad("header truncated or not text".into()))?;
    let field = |key: &str| -> Option<&str> {
        let at = header.find(&format!("'{key}'"))?;
        let rest = header[at + key.len() + 2..]
            .trim_start()
            .strip_prefix(':')?;
        Some(rest.trim_start())
    };
    let descr = field("descr").ok_or_else(|| bad("no 'descr' in the header".into()))?;
    if !(descr.starts_with("'<f8'") || descr.starts_with("'float64'")) {
        return Err(bad(format!(
            "data type {}: only little-endian float64 ('<f8') is read",
            descr.split(',').next().unwrap_or(descr)
        )));
    }
    if field("fortran_order").is_some_and(|f| f.starts_with("True")) {
        return Err(bad("Fortran order: only C order is read".into()));
    }
    let shape = field("shape").ok_or_else(|| bad("no 'shape' in the header".into()))?;
    let inner = shape
        .strip_prefix('(')
        .and_then(|s| s.split(')').next())
        .ok_or_else(|| bad(format!("shape `{shape}`")))?;
    let dims: Vec<usize> = inner
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse::<usize>())
        .collect::<Result<_, _>>()
        .map_err(|_| bad(format!("shape ({inner})")))?;
    let (rows, cols) = match dims.as_slice() {
        [r] => (*r, 1),
        [r, c] => (*r, *c),
        _ => return Err(bad(format!("shape ({inner}): a 1-D or 2-D array is read"))),
    };
    if cols == 0 {
        return Err(bad(format!(
            "shape ({inner}) has no columns: give at least one (time, then axes)"
        )));
    }
    if rows < MIN_SAMPLES {
        return Err(RecordingError::TooFew {
            path: name.to_string(),
            found: rows,
            needed: MIN_SAMPLES,
        });
    }
    rows.checked_mul(cols)
        .and_then(|n| n.checked_mul(8))
        .ok_or_else(|| bad(format!("shape ({inner}) too large")))?;
    Ok((rows, cols))
}

/// The selected columns of an NPY array, collected from its data bytes in order.
struct NpyColumns {
    rows: usize,
    cols: usize,
    name: String,
    /// Rows seen so far.
    row: usize,
    values: Vec<Option<Vec<f64>>>,
    /// A time-only column summarised instead of kept.
    time: Option<(usize, TimeSummary)>,
    /// Work space: the time column of the rows being pushed.
    scratch: Vec<f64>,
    /// Per column, the scale to m/s² it is gathered with: its unit's, for a channel kept
    /// whose unit is known before the data; `None` (gathered as stored) for the others.
    scales: Vec<Option<f64>>,
    /// Per column scaled, its first value out of range.
    bad: Vec<Option<OutOfRange>>,
}

/// A value not finite: its row within the rows parsed, its column and the value.
struct BadValue(usize, usize, f64);

impl BadValue {
    /// The error, the rows parsed starting at row `row0` of the file `name`.
    fn error(&self, name: &str, row0: usize) -> RecordingError {
        RecordingError::NotFinite {
            path: name.to_string(),
            at: format!("row {}", row0 + self.0),
            column: self.1.to_string(),
            text: self.2.to_string(),
        }
    }
}

/// Why one half of [`NpyColumns::read_halves`] stopped.
enum HalfError {
    Io(std::io::Error),
    /// At a value not finite, in the rows read from the given row on.
    Bad(usize, BadValue),
}

/// Whether `y` m/s² is within ±[`MAX_ABS_ACCEL_MPS2`] (false for NaN and ±∞ too).
#[inline(always)]
fn in_range(y: f64) -> bool {
    y.abs() <= MAX_ABS_ACCEL_MPS2
}

/// The index of the first value of `v` out of range ([`in_range`]): one test of the whole
/// slice without an exit (which vectorises), then a search only where one is.
fn first_out_of_range(v: &[f64]) -> Option<usize> {
    let out = |y: &f64| !in_range(*y);
    if v.iter().fold(false, |b, y| b | out(y)) {
        v.iter().position(out)
    } else {
        None
    }
}

/// How [`parse_rows`] scales the columns it gathers, and where it notes the first value
/// out of range of each scaled one.
struct Gathered<'a> {
    /// Per column, its scale (`None`: gathered as stored, its range not checked).
    scales: &'a [Option<f64>],
    /// Per column, the first value out of range so far.
    bad: &'a mut [Option<OutOfRange>],
    /// The row in the file of the first row parsed.
    row0: usize,
}

/// Checks whole rows `data` (`cols` values each, little-endian f64) and gathers them:
/// column c into `outs[c]` where given (as long as the rows), times its scale in `g`, the
/// time column of `time` into its summary. Every value, gathered or not, must be finite:
/// the first that is not is returned, in row order then column order. Of a scaled column,
/// the first value whose product is beyond ±[`MAX_ABS_ACCEL_MPS2`] is noted in `g.bad`
/// unless one is already.
fn parse_rows(
    data: &[u8],
    cols: usize,
    outs: &mut [Option<&mut [f64]>],
    g: Gathered<'_>,
    time: Option<&mut (usize, TimeSummary)>,
    scratch: &mut Vec<f64>,
) -> Result<(), BadValue> {
    // Every value finite (exponent bits not all set) is checked first, in a loop that
    // vectorises; only where one is not, the rows are searched for the first.
    const EXP: u64 = 0x7ff0_0000_0000_0000;
    let bad = data.chunks_exact(8).fold(false, |bad, v| {
        bad | (u64::from_le_bytes(v.try_into().expect("8 bytes")) & EXP == EXP)
    });
    let row_bytes = 8 * cols;
    let value = |row: &[u8], c: usize| {
        f64::from_le_bytes(row[8 * c..8 * c + 8].try_into().expect("8 bytes"))
    };
    if bad {
        for (r, row) in data.chunks_exact(row_bytes).enumerate() {
            for c in 0..cols {
                let x = value(row, c);
                if !x.is_finite() {
                    return Err(BadValue(r, c, x));
                }
            }
        }
    }
    for (c, col) in outs.iter_mut().enumerate() {
        if let Some(col) = col.as_mut() {
            let scale = g.scales[c].unwrap_or(1.0);
            for (o, row) in col.iter_mut().zip(data.chunks_exact(row_bytes)) {
                *o = value(row, c) * scale;
            }
            // The first value out of range of a scaled column (as `channels`).
            if g.scales[c].is_some() && g.bad[c].is_none() {
                if let Some(j) = first_out_of_range(col) {
                    g.bad[c] = Some((g.row0 + j, value(&data[j * row_bytes..], c)));
                }
            }
        }
    }
    if let Some((tc, summary)) = time {
        let tc = *tc;
        scratch.clear();
        scratch.extend(data.chunks_exact(row_bytes).map(|row| value(row, tc)));
        summary.push_many(scratch);
    }
    Ok(())
}

impl NpyColumns {
    fn new(
        rows: usize,
        cols: usize,
        name: &str,
        opts: &ReadOptions,
        stream_time: bool,
        keep: bool,
    ) -> Result<NpyColumns, RecordingError> {
        let columns: Vec<String> = (0..cols).map(|c| c.to_string()).collect();
        let (mut idx, time) = wanted(&columns, opts, name)?;
        // The channels' units, known from the options before the data (an NPY's columns
        // are named by number): scaled as they are gathered, in cache. A unit refused is
        // left to `channels`, which says why after the data's own checks, as before.
        let mut scales = vec![None; cols];
        if keep {
            for &i in &idx {
                scales[i] = unit_of(&columns[i], opts.unit, name).ok().map(|u| u.0);
            }
        }
        let summarised = time
            .filter(|t| stream_time && !idx.contains(t))
            .map(|t| (t, TimeSummary::new(time_scale(&columns[t]))));
        if summarised.is_none() {
            idx.extend(time);
        }
        let per_column = (rows as u64).saturating_mul(8);
        if per_column > crate::files::RECORDING_LIMIT {
            return Err(npy_error(
                name,
                format!(
                    "{rows} rows: more than the {} rows of one column this input may have (split or shorten it)",
                    crate::files::RECORDING_LIMIT / 8
                ),
            ));
        }
        let mut values: Vec<Option<Vec<f64>>> = vec![None; cols];
        if keep {
            for &i in &idx {
                values[i] = Some(Vec::with_capacity(rows));
            }
        }
        Ok(NpyColumns {
            rows,
            cols,
            name: name.to_string(),
            row: 0,
            values,
            time: summarised,
            scratch: Vec::new(),
            scales,
            bad: vec![None; cols],
        })
    }

    /// Whole rows of data bytes. Every value (kept or not) must be finite.
    fn push(&mut self, data: &[u8]) -> Result<(), RecordingError> {
        // In pieces of about 128 KiB, each checked and gathered while it is in cache.
        let piece = 8 * self.cols * rows_for(PARSE_VALUES, self.cols);
        for p in data.chunks(piece) {
            self.push_piece(p)?;
        }
        Ok(())
    }

    /// [`NpyColumns::push`] of one piece.
    fn push_piece(&mut self, data: &[u8]) -> Result<(), RecordingError> {
        let n = data.len() / (8 * self.cols);
        if self.row + n > self.rows {
            return Err(self.size_error(8 * (self.row + n) * self.cols));
        }
        let mut outs: Vec<Option<&mut [f64]>> = self
            .values
            .iter_mut()
            .map(|v| {
                v.as_mut().map(|v| {
                    let at = v.len();
                    v.resize(at + n, 0.0);
                    &mut v[at..]
                })
            })
            .collect();
        let data = &data[..8 * self.cols * n];
        parse_rows(
            data,
            self.cols,
            &mut outs,
            Gathered {
                scales: &self.scales,
                bad: &mut self.bad,
                row0: self.row,
            },
            self.time.as_mut(),
            &mut self.scratch,
        )
        .map_err(|bad| bad.error(&self.name, self.row))?;
        self.row += n;
        Ok(())
    }

    /// Reads every row from `file`, whose data (exactly the shape's bytes) start at
    /// `data_start`, in two halves side by side: each thread reads its half a megabyte or
    /// so at a time and checks and gathers it into its part of the columns, allocated
    /// whole beforehand. The same values, summary and first error as [`NpyColumns::push`]
    /// of the rows in order: a time summary is the two halves' joined, and of two errors
    /// the first half's is the one given.
    fn read_halves(&mut self, file: &std::fs::File, data_start: u64) -> Result<(), RecordingError> {
        let (rows, cols) = (self.rows, self.cols);
        let half = rows / 2;
        let mut firsts: Vec<Option<&mut [f64]>> = Vec::new();
        let mut seconds: Vec<Option<&mut [f64]>> = Vec::new();
        for v in &mut self.values {
            match v {
                Some(v) => {
                    // Zeroed pages as the system hands them out, touched only when filled.
                    *v = vec![0.0; rows];
                    huge_pages(v);
                    let (a, b) = v.split_at_mut(half);
                    firsts.push(Some(a));
                    seconds.push(Some(b));
                }
                None => {
                    firsts.push(None);
                    seconds.push(None);
                }
            }
        }
        let second_time = self
            .time
            .as_ref()
            .map(|&(c, t)| (c, TimeSummary::new(t.scale)));
        let first_time = self.time.as_mut();
        let scales = &self.scales;
        let part = |outs: &mut [Option<&mut [f64]>],
                    mut time: Option<&mut (usize, TimeSummary)>,
                    bad: &mut [Option<OutOfRange>],
                    from: usize,
                    to: usize|
         -> Result<(), HalfError> {
            let row_bytes = 8 * cols;
            let step = rows_for(READ_VALUES, cols);
            let (mut buf, mut scratch) = (Vec::new(), Vec::new());
            let mut at = from;
            while at < to {
                let n = step.min(to - at);
                buf.resize(n * row_bytes, 0);
                read_at(file, &mut buf, data_start + (at * row_bytes) as u64)
                    .map_err(HalfError::Io)?;
                let piece = rows_for(PARSE_VALUES, cols);
                for (k, p) in buf.chunks(piece * row_bytes).enumerate() {
                    let r0 = at - from + k * piece;
                    let mut sub: Vec<Option<&mut [f64]>> = outs
                        .iter_mut()
                        .map(|o| o.as_mut().map(|o| &mut o[r0..r0 + p.len() / row_bytes]))
                        .collect();
                    let g = Gathered {
                        scales,
                        bad: &mut *bad,
                        row0: at + k * piece,
                    };
                    parse_rows(p, cols, &mut sub, g, time.as_deref_mut(), &mut scratch)
                        .map_err(|bad| HalfError::Bad(at + k * piece, bad))?;
                }
                at += n;
            }
            Ok(())
        };
        // Each half's first value out of range per column; the first half's comes first.
        let mut first_bad = vec![None; cols];
        let mut second_bad = vec![None; cols];
        let (a, b, second_time) = std::thread::scope(|scope| {
            let second_bad = &mut second_bad;
            let second = scope.spawn(move || {
                let mut time = second_time;
                let r = part(&mut seconds, time.as_mut(), second_bad, half, rows);
                (r, time)
            });
            let a = part(&mut firsts, first_time, &mut first_bad, 0, half);
            let (b, t) = second
                .join()
                .expect("the second half's reader does not panic");
            (a, b, t)
        });
        for r in [a, b] {
            r.map_err(|e| match e {
                HalfError::Io(source) => RecordingError::Io {
                    path: self.name.clone(),
                    source,
                },
                HalfError::Bad(row, bad) => bad.error(&self.name, row),
            })?;
        }
        if let (Some((_, t)), Some((_, u))) = (self.time.as_mut(), second_time) {
            t.append(&u);
        }
        for ((b, first), second) in self.bad.iter_mut().zip(first_bad).zip(second_bad) {
            *b = first.or(second);
        }
        self.row = rows;
        Ok(())
    }

    /// A trailing part row of `extra` bytes: the data length does not match the shape.
    fn push_tail(&mut self, extra: usize) -> Result<(), RecordingError> {
        Err(self.size_error(8 * self.row * self.cols + extra))
    }

    fn size_error(&self, have: usize) -> RecordingError {
        npy_error(
            &self.name,
            format!(
                "shape ({}, {}) needs {} bytes of data, the file has {}{have}",
                self.rows,
                self.cols,
                8 * self.rows * self.cols,
                if have > 8 * self.rows * self.cols {
                    "at least "
                } else {
                    ""
                }
            ),
        )
    }

    fn finish(self) -> Result<Table, RecordingError> {
        if self.row != self.rows {
            return Err(self.size_error(8 * self.row * self.cols));
        }
        Ok(Table {
            labels: npy_labels(self.cols),
            columns: (0..self.cols).map(|c| c.to_string()).collect(),
            metadata: Vec::new(),
            values: self.values,
            scaled: (0..self.cols)
                .map(|c| self.scales[c].map(|scale| (scale, self.bad[c])))
                .collect(),
            lines: Lines::Rows(self.rows),
            row_word: "row",
            time_summary: self.time,
            t_s_ends: None,
        })
    }
}

/// An NPY array held in memory (see [`read_bytes`]).
fn parse_npy(bytes: &[u8], name: &str, opts: &ReadOptions) -> Result<Table, RecordingError> {
    let (hlen, start) = npy_header_len(bytes, name)?;
    let (rows, cols) = npy_shape(bytes, hlen, start, name)?;
    let data = &bytes[start + hlen..];
    let mut c = NpyColumns::new(rows, cols, name, opts, false, true)?;
    if data.len() != 8 * rows * cols {
        return Err(c.size_error(data.len()));
    }
    c.push(data)?;
    let mut t = c.finish()?;
    if overruled_time(opts, &t.columns, t.values[0].is_some()) {
        let at = |row: usize| {
            let v = &data[8 * row * cols..8 * row * cols + 8];
            f64::from_le_bytes(v.try_into().expect("8 bytes"))
        };
        t.t_s_ends = rows.checked_sub(1).map(|last| (at(0), at(last)));
    }
    Ok(t)
}

fn unit_of(column: &str, unit: ColumnUnit, path: &str) -> Result<(f64, String), RecordingError> {
    let suffix = if column.ends_with("_g") {
        Some(ColumnUnit::G)
    } else if column.ends_with("_mps2") {
        Some(ColumnUnit::Mps2)
    } else {
        None
    };
    let err = |why: String| RecordingError::Unit {
        path: path.to_string(),
        column: column.to_string(),
        why,
    };
    let g = STANDARD_GRAVITY_MPS2;
    match (unit, suffix) {
        (ColumnUnit::FromName, Some(ColumnUnit::G)) | (ColumnUnit::G, Some(ColumnUnit::G) | None) => {
            Ok((g, "g (9.80665 m/s²)".into()))
        }
        (ColumnUnit::FromName, Some(_)) | (ColumnUnit::Mps2, Some(ColumnUnit::Mps2) | None) => {
            Ok((1.0, "m/s²".into()))
        }
        (ColumnUnit::FromName, None) => Err(err(
            "the name carries no unit (suffix _g or _mps2): give the unit (g, m/s², or counts per g for raw counts)".into(),
        )),
        (ColumnUnit::Counts { per_g }, None) => {
            if per_g.is_finite() && per_g > 0.0 {
                Ok((g / per_g, format!("counts / {per_g} per g")))
            } else {
                Err(err(format!(
                    "{per_g} counts per g: must be a positive finite number (e.g. 16384)"
                )))
            }
        }
        (given, Some(s)) => Err(err(format!(
            "the name says {}, which contradicts the given unit {}; drop the unit option for this column",
            if s == ColumnUnit::G { "g" } else { "m/s²" },
            match given {
                ColumnUnit::G => "g".to_string(),
                ColumnUnit::Mps2 => "m/s²".to_string(),
                ColumnUnit::Counts { per_g } => format!("counts ({per_g} per g)"),
                ColumnUnit::FromName => unreachable!("handled above"),
            }
        ))),
    }
}

fn time_scale(column: &str) -> f64 {
    if column.ends_with("_ms") {
        1e-3
    } else if column.ends_with("_us") {
        1e-6
    } else {
        1.0
    }
}

fn assemble(mut t: Table, path: &str, opts: &ReadOptions) -> Result<Recording, RecordingError> {
    let (idx, _) = wanted(&t.columns, opts, path)?;
    let n = t.lines.len();
    if n < MIN_SAMPLES {
        return Err(RecordingError::TooFew {
            path: path.to_string(),
            found: n,
            needed: MIN_SAMPLES,
        });
    }
    let (rate_hz, rate_source) = rate_of(&t, opts, path)?;
    let (channels, notes) = channels(&mut t, &idx, opts, path)?;
    Ok(Recording {
        path: path.to_string(),
        rate_hz,
        rate_source,
        unit_note: notes.join("; "),
        available: t.columns.clone(),
        metadata: t.metadata.into_iter().map(|(k, v, _)| (k, v)).collect(),
        channels,
    })
}

/// Sample rates a recording may have, Hz: from one sample in 11.6 days to 1 GHz. Beyond
/// them no accelerometer log lies, and the analyses' arithmetic (τ = m/f_s, the fit's
/// powers of τ) overflows: a rate of 10³⁰⁰ Hz had `allan` loop without end.
pub const RATE_RANGE_HZ: (f64, f64) = (1e-6, 1e9);

/// [`rate_of_any`] within [`RATE_RANGE_HZ`].
fn rate_of(t: &Table, opts: &ReadOptions, path: &str) -> Result<(f64, String), RecordingError> {
    let (rate, source) = rate_of_any(t, opts, path)?;
    check_rate(rate, &source, path)?;
    Ok((rate, source))
}

/// A rate outside [`RATE_RANGE_HZ`] refused, naming where it came from.
fn check_rate(rate: f64, source: &str, path: &str) -> Result<(), RecordingError> {
    let (lo, hi) = RATE_RANGE_HZ;
    if (lo..=hi).contains(&rate) {
        return Ok(());
    }
    Err(RecordingError::Rate {
        path: path.to_string(),
        value: short_number(rate),
        from: source.to_string(),
    })
}

/// `x` as `Display` writes it where that is short, else in exponent form (10³⁰⁰ is not
/// written out in 301 digits).
fn short_number(x: f64) -> String {
    let plain = x.to_string();
    if plain.len() <= 12 {
        plain
    } else {
        format!("{x:e}")
    }
}

/// Where a given rate `hz` came from: "given", or, where the rate a `t_s` column's first
/// and last values `ends` imply over `rows` rows, (n − 1)/(t_last − t_first), disagrees
/// with it (to 1 part in 10⁶), [`RATE_OVERRULES_TIME`] that rate (said, not an error).
fn given_rate_source(hz: f64, ends: Option<(f64, f64)>, rows: usize, path: &str) -> String {
    let implied = ends
        .and_then(|(a, b)| rate_from_span(rows, a, b, time_scale("t_s"), "t_s", path).ok())
        .map(|(time_hz, _)| time_hz)
        .filter(|time_hz| (time_hz - hz).abs() > 1e-6 * hz);
    match implied {
        Some(time_hz) => format!("{RATE_OVERRULES_TIME} {time_hz} Hz"),
        None => "given".to_string(),
    }
}

/// The sample rate and where it came from: given, metadata (checked against a `t_s`
/// column) or the time column.
fn rate_of_any(t: &Table, opts: &ReadOptions, path: &str) -> Result<(f64, String), RecordingError> {
    Ok(match &opts.rate {
        RateSpec::Hz(hz) => {
            if !(hz.is_finite() && *hz > 0.0) {
                return Err(RecordingError::Rate {
                    path: path.to_string(),
                    value: short_number(*hz),
                    from: "given".into(),
                });
            }
            (*hz, given_rate_source(*hz, t.t_s_ends, t.lines.len(), path))
        }
        RateSpec::TimeColumn(c) => rate_from_time(
            t,
            t.columns.iter().position(|x| x == c).expect("checked"),
            path,
        )?,
        RateSpec::Auto => {
            let meta = t
                .metadata
                .iter()
                .find(|(k, _, _)| RATE_KEYS.contains(&k.to_ascii_lowercase().as_str()));
            if let Some((k, v, line)) = meta {
                let from = format!("metadata {k} (line {line})");
                match v.parse::<f64>() {
                    Ok(hz) if hz.is_finite() && hz > 0.0 => {
                        // A time column too: the two must agree (to 1 part in 10⁶).
                        if let Some(c) = t.columns.iter().position(|x| x == "t_s") {
                            let (time_hz, _) = rate_from_time(t, c, path)?;
                            if (time_hz - hz).abs() > 1e-6 * hz {
                                return Err(RecordingError::RateMismatch {
                                    path: path.to_string(),
                                    key: k.clone(),
                                    line: *line,
                                    meta_hz: hz,
                                    column: t.columns[c].clone(),
                                    time_hz,
                                });
                            }
                        }
                        (hz, from)
                    }
                    _ => {
                        return Err(RecordingError::Rate {
                            path: path.to_string(),
                            value: v.clone(),
                            from,
                        })
                    }
                }
            } else if let Some(c) = t.columns.iter().position(|x| x == "t_s") {
                rate_from_time(t, c, path)?
            } else if is_ours(&t.columns) {
                rate_from_time(t, 0, path)?
            } else {
                return Err(RecordingError::NoRate {
                    path: path.to_string(),
                });
            }
        }
    })
}

/// The sample rate from time column `col`: strictly increasing, finite steps, every step
/// within 0.5 … 1.5 of the median; rate = (n − 1)/(t_last − t_first).
fn rate_from_time(t: &Table, col: usize, path: &str) -> Result<(f64, String), RecordingError> {
    let n = t.lines.len();
    let at = |k: usize| format!("{} {}", t.row_word, t.lines.get(k));
    let name = &t.columns[col];
    let s = time_scale(name);
    let ts = match (&t.values[col], &t.time_summary) {
        (Some(ts), _) => ts,
        (None, Some((c, summary))) if *c == col && summary.ok() => {
            return rate_from_span(n, summary.first, summary.last, s, name, path);
        }
        _ => unreachable!("a time column is kept or summarised"),
    };
    for k in 1..n {
        if ts[k] <= ts[k - 1] {
            return Err(RecordingError::TimeNotIncreasing {
                path: path.to_string(),
                at: at(k),
                column: name.clone(),
                prev: ts[k - 1] * s,
                this: ts[k] * s,
                kind: if ts[k] == ts[k - 1] {
                    "duplicate time"
                } else {
                    "time goes backwards"
                },
            });
        }
    }
    for k in 1..n {
        if !((ts[k] - ts[k - 1]) * s).is_finite() || !((ts[n - 1] - ts[0]) * s).is_finite() {
            return Err(RecordingError::TimeOverflow {
                path: path.to_string(),
                at: at(k),
                column: name.clone(),
                prev: ts[k - 1] * s,
                this: ts[k] * s,
            });
        }
    }
    // Every step within 0.5 … 1.5 × the median. When the largest step is at most 1.5 × the
    // smallest, that holds whatever the median (min ≤ median ≤ max), so one pass without a
    // copy of the steps decides; otherwise the median is found and each step checked.
    let (lo, hi) = ts.windows(2).fold((f64::INFINITY, 0.0f64), |(lo, hi), w| {
        let dt = (w[1] - w[0]) * s;
        (lo.min(dt), hi.max(dt))
    });
    if hi > 1.5 * lo {
        let mut dts: Vec<f64> = ts.windows(2).map(|w| (w[1] - w[0]) * s).collect();
        let mid = dts.len() / 2;
        let median = *dts.select_nth_unstable_by(mid, f64::total_cmp).1;
        drop(dts);
        for k in 1..n {
            let dt = (ts[k] - ts[k - 1]) * s;
            if !(dt >= 0.5 * median && dt <= 1.5 * median) {
                return Err(RecordingError::NonUniform {
                    path: path.to_string(),
                    at: at(k),
                    column: name.clone(),
                    dt,
                    median,
                });
            }
        }
    }
    rate_from_span(n, ts[0], ts[n - 1], s, name, path)
}

/// Rate (n − 1)/((t_last − t_first)·scale), rounded to whole Hz within 1 part in 10⁹.
fn rate_from_span(
    n: usize,
    first: f64,
    last: f64,
    s: f64,
    name: &str,
    path: &str,
) -> Result<(f64, String), RecordingError> {
    let mut rate = (n - 1) as f64 / ((last - first) * s);
    if (rate - rate.round()).abs() < 1e-9 * rate {
        rate = rate.round();
    }
    if !(rate.is_finite() && rate > 0.0) {
        // Time steps so small (e.g. subnormal) that 1/Δt overflows.
        return Err(RecordingError::Rate {
            path: path.to_string(),
            value: short_number(rate),
            from: format!("column {name}"),
        });
    }
    Ok((rate, format!("column {name}")))
}

/// The selected columns scaled to m/s² (each column's values moved, not copied, unless it
/// is selected twice), with the unit notes; checks every value's magnitude.
fn channels(
    t: &mut Table,
    idx: &[usize],
    opts: &ReadOptions,
    path: &str,
) -> Result<(Vec<Channel>, Vec<String>), RecordingError> {
    let mut channels = Vec::new();
    let mut notes = Vec::new();
    for (pos, &i) in idx.iter().enumerate() {
        let (scale, note) = unit_of(&t.columns[i], opts.unit, path)?;
        if !notes.contains(&note) {
            notes.push(note);
        }
        let mut samples = if idx[pos + 1..].contains(&i) {
            t.values[i].clone().expect("parsed")
        } else {
            t.values[i].take().expect("parsed")
        };
        // Scaled as read (NPY), with its first value out of range noted; else scaled in
        // place and checked in the same pass, the first value out of range stopping it
        // (unscaled, for the message).
        let bad = match t.scaled.get(i).copied().flatten() {
            Some((read_scale, bad)) => {
                debug_assert_eq!(read_scale, scale, "the unit known before the data");
                bad
            }
            None => scale_checked(&mut samples, scale).map(|k| (k, samples[k])),
        };
        if let Some((k, raw)) = bad {
            return Err(RecordingError::TooLarge {
                path: path.to_string(),
                at: format!("{} {}", t.row_word, t.lines.get(k)),
                column: shorten(&t.labels[i]),
                text: short_number(raw),
                value_mps2: raw * scale,
            });
        }
        channels.push(Channel {
            name: t.labels[i].clone(),
            samples_mps2: samples,
        });
    }
    Ok((channels, notes))
}

/// Multiplies every value by `scale` and returns the index of the first whose product is
/// not finite or beyond ±[`MAX_ABS_ACCEL_MPS2`] (none: `None`). That value is left
/// unscaled (for the caller's message), and so are those after it in its piece of
/// [`SCALE_PIECE`]; the pieces are scaled side by side on the threads of `rayon`.
fn scale_checked(values: &mut [f64], scale: f64) -> Option<usize> {
    use rayon::prelude::*;
    values
        .par_chunks_mut(SCALE_PIECE)
        .enumerate()
        .filter_map(|(p, piece)| scale_piece(piece, scale).map(|k| p * SCALE_PIECE + k))
        .min()
}

/// Values scaled by one task of [`scale_checked`].
const SCALE_PIECE: usize = 1 << 16;

/// [`scale_checked`] of one piece, in order: every value scaled up to the first that fails
/// (returned), which and those after it are left as they were.
fn scale_piece(values: &mut [f64], scale: f64) -> Option<usize> {
    let ok = in_range;
    // A chunk at a time: checked in a loop without an exit (which vectorises), then scaled;
    // only a chunk that fails is searched value by value.
    for (c, chunk) in values.chunks_mut(1024).enumerate() {
        if chunk.iter().fold(true, |all, &x| all & ok(x * scale)) {
            chunk.iter_mut().for_each(|x| *x *= scale);
        } else {
            let k = chunk
                .iter()
                .position(|&x| !ok(x * scale))
                .expect("a failing value");
            chunk[..k].iter_mut().for_each(|x| *x *= scale);
            return Some(c * 1024 + k);
        }
    }
    None
}

/// What an [`NpyStream`] says of its recording: a [`Recording`] without the samples.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamInfo {
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Where the rate came from (as [`Recording::rate_source`]).
    pub rate_source: String,
    /// How the columns were scaled to m/s² (as [`Recording::unit_note`]).
    pub unit_note: String,
    /// The selected columns' names (as [`Channel::name`]).
    pub channels: Vec<String>,
}

/// Rows per read of an [`NpyStream`] after its first pass.
const STREAM_ROWS: usize = 1 << 14;
/// Threads reading an [`NpyStream`]'s chunks after its first pass, each every such chunk
/// in turn.
const STREAM_READERS: usize = 2;

/// An NPY recording read again from the file for each pass instead of kept: memory is a
/// few chunks of 16 Ki rows, whatever the file's length (for an analysis that needs
/// several passes over a record too large to hold, e.g. `accelsim calibrate` of 10⁸
/// samples).
///
/// The first pass over the whole record ([`NpyStream::read`] of `0..len`; any other read
/// makes it first) reads the file exactly as [`read`] does and checks what it checks, so
/// it fails with the same error in the same order: the header, the data's size and
/// finiteness, the time column (kept in memory only if its steps need the median check),
/// the rate, each column's unit and range. Later passes read the rows asked for at their
/// offset; a file whose size or modification time differs from when it was opened, or
/// that ends early, is an error ([`RecordingError::Changed`]), never a wrong answer.
/// Values are scaled to m/s² with the same multiplication as [`read`]: the same bits.
pub struct NpyStream {
    name: String,
    opts: ReadOptions,
    file: crate::files::Capped,
    /// Data bytes read with the header, before the first pass.
    pending: Option<Vec<u8>>,
    data_start: u64,
    rows: usize,
    cols: usize,
    /// Column of each selected channel, and its scale to m/s² (1 if its unit is wrong: the
    /// first pass then fails).
    idx: Vec<usize>,
    scales: Vec<f64>,
    size: u64,
    modified: Option<std::time::SystemTime>,
    expected: Option<StreamInfo>,
    checked: Option<StreamInfo>,
}

impl NpyStream {
    /// Opens an NPY recording and checks its header and column selection (the errors
    /// [`read`] gives before any data). Not for CSV: [`RecordingError::Npy`] unless the
    /// file starts with the NPY magic.
    pub fn open(path: &Path, opts: &ReadOptions) -> Result<NpyStream, RecordingError> {
        let name = path.display().to_string();
        let (file, pending, rows, cols) = npy_open(path, &name)?;
        let io_err = |source| RecordingError::Io {
            path: name.clone(),
            source,
        };
        let meta = file.file().metadata().map_err(io_err)?;
        let data_start = data_start(&file, &pending).map_err(io_err)?;
        // The errors of the column selection, as the reader gives them before any data.
        NpyColumns::new(rows, cols, &name, opts, true, false)?;
        let columns: Vec<String> = (0..cols).map(|c| c.to_string()).collect();
        let (idx, time) = wanted(&columns, opts, &name)?;
        let units: Vec<_> = idx
            .iter()
            .map(|&i| unit_of(&columns[i], opts.unit, &name))
            .collect();
        let scales = units
            .iter()
            .map(|u| u.as_ref().map_or(1.0, |u| u.0))
            .collect();
        let mut s = NpyStream {
            name,
            opts: opts.clone(),
            file,
            pending: Some(pending),
            data_start,
            rows,
            cols,
            idx,
            scales,
            size: meta.len(),
            modified: meta.modified().ok(),
            expected: None,
            checked: None,
        };
        // What the first pass will find if it succeeds: the rate from the time column's
        // first and last values (as the reader computes it), the units' notes. The time
        // column is the one named, or, by default, column 0 of accelsim's own layout.
        let rate = match (&opts.rate, time) {
            (RateSpec::Hz(hz), _) if hz.is_finite() && *hz > 0.0 => {
                let ends = overruled_time(opts, &columns, s.idx.contains(&0))
                    .then(|| npy_column_ends(s.file.file(), s.data_start, (rows, cols), 0))
                    .flatten();
                Some((*hz, given_rate_source(*hz, ends, rows, &s.name)))
            }
            (RateSpec::TimeColumn(_) | RateSpec::Auto, Some(t)) => s.rate_from_ends(t, &columns[t]),
            _ => None,
        };
        // A rate out of range is left to the first pass, which refuses it.
        let rate = rate.filter(|(hz, source)| check_rate(*hz, source, &s.name).is_ok());
        if let (Some((rate_hz, rate_source)), Ok(units)) =
            (rate, units.into_iter().collect::<Result<Vec<_>, _>>())
        {
            let mut notes: Vec<String> = Vec::new();
            for (_, note) in units {
                if !notes.contains(&note) {
                    notes.push(note);
                }
            }
            let labels = npy_labels(cols);
            s.expected = Some(StreamInfo {
                rate_hz,
                rate_source,
                unit_note: notes.join("; "),
                channels: s.idx.iter().map(|&i| labels[i].clone()).collect(),
            });
        }
        Ok(s)
    }

    /// The file, as given (as [`Recording::path`]).
    pub fn path(&self) -> &str {
        &self.name
    }

    /// Samples per channel (the array's rows).
    pub fn len(&self) -> usize {
        self.rows
    }

    /// No samples (never: the reader needs [`MIN_SAMPLES`]).
    pub fn is_empty(&self) -> bool {
        self.rows == 0
    }

    /// Channels selected.
    pub fn channels(&self) -> usize {
        self.idx.len()
    }

    /// The rate, units and channel names: as checked by the first pass once it has run;
    /// before, what it will find if it succeeds (`None` if that cannot be known without
    /// it, e.g. no rate: the first pass then fails and says why).
    pub fn info(&self) -> Option<&StreamInfo> {
        self.checked.as_ref().or(self.expected.as_ref())
    }

    /// The rate from the time column's first and last values, if both can be read and
    /// give one.
    fn rate_from_ends(&self, t: usize, name: &str) -> Option<(f64, String)> {
        let shape = (self.rows, self.cols);
        let (first, last) = npy_column_ends(self.file.file(), self.data_start, shape, t)?;
        rate_from_span(self.rows, first, last, time_scale(name), name, &self.name).ok()
    }

    /// Reads rows `start..end` (`start < end ≤ len`), handing them to `visit` in chunks,
    /// each as one `Vec` per selected channel (m/s²). The first read checks the whole file
    /// (see [`NpyStream`]).
    pub fn read(
        &mut self,
        start: usize,
        end: usize,
        visit: &mut dyn FnMut(&[Vec<f64>]),
    ) -> Result<(), RecordingError> {
        assert!(start < end && end <= self.rows, "rows {start}..{end}");
        if self.checked.is_none() {
            if (start, end) == (0, self.rows) {
                return self.first_pass(visit);
            }
            self.first_pass(&mut |_| {})?;
        }
        self.reread(start, end, &mut |_, chunk| visit(chunk))
    }

    fn changed(&self, why: String) -> RecordingError {
        RecordingError::Changed {
            path: self.name.clone(),
            why,
        }
    }

    /// The file as it was opened?
    fn check_unchanged(&self) -> Result<(), RecordingError> {
        let meta = self
            .file
            .file()
            .metadata()
            .map_err(|source| RecordingError::Io {
                path: self.name.clone(),
                source,
            })?;
        if meta.len() != self.size {
            return Err(self.changed(format!("it had {} bytes, now {}", self.size, meta.len())));
        }
        if meta.modified().ok() != self.modified {
            return Err(self.changed("its modification time changed".into()));
        }
        Ok(())
    }

    /// The first pass: the reader's own loop and checks (same chunks, same errors), each
    /// chunk's channels also scaled and handed on; then the checks the reader makes after
    /// the data, in its order.
    fn first_pass(&mut self, visit: &mut dyn FnMut(&[Vec<f64>])) -> Result<(), RecordingError> {
        let (rows, cols) = (self.rows, self.cols);
        let mut cols_read = NpyColumns::new(rows, cols, &self.name, &self.opts, true, false)?;
        let k = self.idx.len();
        // Per channel, its first value out of range: (row, the value as read).
        let mut bad: Vec<Option<(usize, f64)>> = vec![None; k];
        let (idx, scales, name) = (&self.idx, &self.scales, &self.name);
        let pending = self.pending.take().unwrap_or_default();
        let file = &mut self.file;
        // The reader's loop (its own thread reading ahead) on a second thread, which also
        // gathers and scales the channels; this one hands them on.
        std::thread::scope(|scope| {
            let (tx, rx) = std::sync::mpsc::sync_channel::<Vec<Vec<f64>>>(2);
            let (back, spare) = std::sync::mpsc::channel::<Vec<Vec<f64>>>();
            let bad = &mut bad;
            let cols_read = &mut cols_read;
            let producer = scope.spawn(move || {
                let mut row = 0;
                npy_data(file, pending, cols, name, cols_read, |data| {
                    let n = data.len() / (8 * cols);
                    if n == 0 {
                        return;
                    }
                    let mut bufs = spare.try_recv().unwrap_or_else(|_| vec![Vec::new(); k]);
                    gather(data, cols, idx, scales, &mut bufs);
                    for (pos, buf) in bufs.iter().enumerate() {
                        if bad[pos].is_none() {
                            if let Some(j) = first_out_of_range(buf) {
                                bad[pos] = Some((row + j, value_at(data, cols, j, idx[pos])));
                            }
                        }
                    }
                    // The receiver stops only when this thread does.
                    let _ = tx.send(bufs);
                    row += n;
                })
            });
            for bufs in rx {
                visit(&bufs);
                let _ = back.send(bufs);
            }
            producer.join().expect("the reader does not panic")
        })?;
        let mut t = cols_read.finish()?;
        // The rate, as the reader finds it (a time column whose steps need the median
        // check, or is also a channel, read again and kept for it).
        let columns = t.columns.clone();
        if let RateSpec::TimeColumn(c) = &self.opts.rate {
            let tc = columns
                .iter()
                .position(|x| x == c)
                .expect("checked on open");
            if !matches!(&t.time_summary, Some((_, s)) if s.ok()) {
                let mut col = Vec::with_capacity(rows);
                self.reread_column(tc, &mut col)?;
                t.values[tc] = Some(col);
                t.time_summary = None;
            }
        }
        if overruled_time(&self.opts, &columns, self.idx.contains(&0)) {
            t.t_s_ends = npy_column_ends(self.file.file(), self.data_start, (rows, cols), 0);
        }
        let (rate_hz, rate_source) = rate_of(&t, &self.opts, &self.name)?;
        t.values = vec![None; cols];
        // Each channel's unit, then its range, in order.
        let mut notes: Vec<String> = Vec::new();
        for (pos, &i) in self.idx.iter().enumerate() {
            let (scale, note) = unit_of(&columns[i], self.opts.unit, &self.name)?;
            if !notes.contains(&note) {
                notes.push(note);
            }
            if let Some((k, raw)) = bad[pos] {
                return Err(RecordingError::TooLarge {
                    path: self.name.clone(),
                    at: format!("row {k}"),
                    column: shorten(&t.labels[i]),
                    text: short_number(raw),
                    value_mps2: raw * scale,
                });
            }
        }
        let checked = StreamInfo {
            rate_hz,
            rate_source,
            unit_note: notes.join("; "),
            channels: self.idx.iter().map(|&i| t.labels[i].clone()).collect(),
        };
        if self.expected.as_ref().is_some_and(|e| *e != checked) {
            return Err(self.changed(format!(
                "its time column gave {} Hz when opened, {} Hz when read",
                self.expected.as_ref().map_or(0.0, |e| e.rate_hz),
                checked.rate_hz
            )));
        }
        self.check_unchanged()?;
        self.checked = Some(checked);
        Ok(())
    }

    /// Column `c` of every row, unscaled.
    fn reread_column(&self, c: usize, out: &mut Vec<f64>) -> Result<(), RecordingError> {
        self.read_rows(0, self.rows, &[c], &[1.0], &mut |_, chunk| {
            out.extend_from_slice(&chunk[0])
        })
    }

    /// Rows `start..end` of the selected channels, after the first pass.
    fn reread(
        &self,
        start: usize,
        end: usize,
        visit: &mut dyn FnMut(usize, &[Vec<f64>]),
    ) -> Result<(), RecordingError> {
        self.read_rows(start, end, &self.idx, &self.scales, visit)
    }

    /// Rows `start..end` of columns `idx` scaled by `scales`, read at their offset in
    /// chunks of [`STREAM_ROWS`] (by [`STREAM_READERS`] threads, reading ahead), to
    /// `visit(first row, channels)` in order.
    fn read_rows(
        &self,
        start: usize,
        end: usize,
        idx: &[usize],
        scales: &[f64],
        visit: &mut dyn FnMut(usize, &[Vec<f64>]),
    ) -> Result<(), RecordingError> {
        self.check_unchanged()?;
        let cols = self.cols;
        let row_bytes = 8 * cols;
        let file = self.file.file();
        let io_err = |source| RecordingError::Io {
            path: self.name.clone(),
            source,
        };
        std::thread::scope(|scope| {
            type Part = (usize, std::io::Result<Vec<Vec<f64>>>);
            let chunks = (end - start).div_ceil(STREAM_ROWS);
            let data_start = self.data_start;
            // [`STREAM_READERS`] threads each read and gather every such chunk in turn (one
            // thread did both for every chunk, the pass's slowest part); this one takes
            // the chunks from them in order.
            let mut parts = Vec::new();
            for r in 0..STREAM_READERS.min(chunks) {
                let (tx, rx) = std::sync::mpsc::sync_channel::<Part>(2);
                let (back, spare) = std::sync::mpsc::channel::<Vec<Vec<f64>>>();
                parts.push((rx, back));
                scope.spawn(move || {
                    let mut data = Vec::new();
                    let mut c = r;
                    while c < chunks {
                        let at = start + c * STREAM_ROWS;
                        let n = STREAM_ROWS.min(end - at);
                        data.resize(n * row_bytes, 0);
                        let r = read_at(file, &mut data, data_start + (at * row_bytes) as u64).map(
                            |_| {
                                let mut bufs = spare
                                    .try_recv()
                                    .unwrap_or_else(|_| vec![Vec::new(); idx.len()]);
                                gather(&data, cols, idx, scales, &mut bufs);
                                bufs
                            },
                        );
                        let failed = r.is_err();
                        if tx.send((at, r)).is_err() || failed {
                            break;
                        }
                        c += STREAM_READERS;
                    }
                });
            }
            let mut next = start;
            for c in 0..chunks {
                let (rx, back) = &parts[c % STREAM_READERS];
                // A reader stops early only after sending its error.
                let Ok((at, bufs)) = rx.recv() else { break };
                let bufs = bufs.map_err(|e| {
                    if e.kind() == std::io::ErrorKind::UnexpectedEof {
                        self.changed(format!(
                            "it ends before row {}",
                            at + STREAM_ROWS.min(end - at)
                        ))
                    } else {
                        io_err(e)
                    }
                })?;
                visit(at, &bufs);
                next = at + bufs.first().map_or(0, |b| b.len());
                let _ = back.send(bufs);
            }
            if next != end {
                return Err(self.changed(format!("it could not be read to row {end}")));
            }
            Ok(())
        })?;
        self.check_unchanged()
    }
}

/// Columns `idx` of the whole rows in `data` (`cols` per row), each value × its scale,
/// into `bufs` (one per column, resized to the rows): three columns in one loop over the
/// rows (each row's bytes read once), others one column at a time.
fn gather(data: &[u8], cols: usize, idx: &[usize], scales: &[f64], bufs: &mut [Vec<f64>]) {
    let n = data.len() / (8 * cols);
    let row = 8 * cols;
    let value =
        |r: &[u8], c: usize| f64::from_le_bytes(r[8 * c..8 * c + 8].try_into().expect("8 bytes"));
    for b in bufs.iter_mut() {
        b.resize(n, 0.0);
    }
    if let ([c0, c1, c2], [s0, s1, s2], [b0, b1, b2]) = (idx, scales, &mut *bufs) {
        let (c0, c1, c2) = (*c0, *c1, *c2);
        assert!(c0 < cols && c1 < cols && c2 < cols);
        let rows = data.chunks_exact(row);
        for (((r, x), y), z) in rows
            .zip(b0.iter_mut())
            .zip(b1.iter_mut())
            .zip(b2.iter_mut())
        {
            *x = value(r, c0) * s0;
            *y = value(r, c1) * s1;
            *z = value(r, c2) * s2;
        }
        return;
    }
    for ((&c, &s), b) in idx.iter().zip(scales).zip(bufs.iter_mut()) {
        for (r, x) in data.chunks_exact(row).zip(b.iter_mut()) {
            *x = value(r, c) * s;
        }
    }
}

/// Column `c` of row `r` of `data`, as stored.
fn value_at(data: &[u8], cols: usize, r: usize, c: usize) -> f64 {
    let at = 8 * (r * cols + c);
    f64::from_le_bytes(data[at..at + 8].try_into().expect("8 bytes"))
}

/// Fills `buf` from `file` at `offset` (an error of kind `UnexpectedEof` if it ends
/// first).
fn read_at(file: &std::fs::File, buf: &mut [u8], offset: u64) -> std::io::Result<()> {
    #[cfg(unix)]
    {
        std::os::unix::fs::FileExt::read_exact_at(file, buf, offset)
    }
    #[cfg(windows)]
    {
        let mut got = 0;
        while got < buf.len() {
            match std::os::windows::fs::FileExt::seek_read(
                file,
                &mut buf[got..],
                offset + got as u64,
            ) {
                Ok(0) => return Err(std::io::ErrorKind::UnexpectedEof.into()),
                Ok(n) => got += n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
        Ok(())
    }
}

/// Asks the system to back `v`'s whole 2 MiB pages with huge pages, before they are first
/// touched: a column of 10⁸ samples (800 MB) then takes 400 page faults instead of 200 000
/// (Linux's transparent huge pages, where they are enabled for such requests; elsewhere,
/// or when refused, nothing changes). Advice only: the values are the same either way.
fn huge_pages(v: &mut [f64]) {
    #[cfg(target_os = "linux")]
    {
        const HUGE: usize = 2 << 20;
        let start = v.as_mut_ptr() as usize;
        let end = start + std::mem::size_of_val(v);
        let (a, b) = (start.next_multiple_of(HUGE), end / HUGE * HUGE);
        if b > a {
            // SAFETY: [a, b) lies within `v`'s allocation, which this function borrows
            // mutably; MADV_HUGEPAGE changes how its pages are backed, not their contents.
            let _ = unsafe {
                rustix::mm::madvise(
                    a as *mut std::ffi::c_void,
                    b - a,
                    rustix::mm::Advice::LinuxHugepage,
                )
            };
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = v;
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read_text(text: &str) -> Result<Recording, RecordingError> {
        read_bytes(text.as_bytes(), "r.csv", &ReadOptions::default())
    }

    #[test]
    fn a_time_column_summarised_in_lanes_is_summarised_as_one_by_one() {
        // Steps even and uneven, a repeated and a falling time, an overflowing step, and
        // lengths around the four lanes: push_many's summary is push's, field by field.
        let even: Vec<f64> = (0..37).map(|k| k as f64 * 0.01).collect();
        let uneven: Vec<f64> = (0..41)
            .map(|k| k as f64 * 0.01 + 0.003 * ((k * 7 % 5) as f64))
            .collect();
        let mut repeated = even.clone();
        repeated[20] = repeated[19];
        let mut falling = even.clone();
        falling[30] = 0.0;
        let overflow = vec![-1.5e308, 1.5e308, 1.6e308];
        for ts in [&even, &uneven, &repeated, &falling, &overflow] {
            for len in 0..ts.len().min(9) {
                let cut = &ts[..ts.len() - len];
                for split in [0, 1, 3, cut.len() / 2] {
                    let split = split.min(cut.len());
                    let mut one = TimeSummary::new(2.0);
                    cut.iter().for_each(|&t| one.push(t));
                    let mut many = TimeSummary::new(2.0);
                    many.push_many(&cut[..split]);
                    many.push_many(&cut[split..]);
                    let fields = |s: &TimeSummary| {
                        (s.first, s.last, s.rows, s.lo, s.hi, s.increasing, s.ok())
                    };
                    assert_eq!(fields(&one), fields(&many), "{cut:?} split at {split}");
                }
            }
        }
    }

    #[test]
    fn a_scale_check_stops_at_the_first_value_out_of_range() {
        // A value out of range in the second chunk of 1024: its index, the values before
        // it scaled and it and those after left as they were.
        for bad in [f64::NAN, f64::INFINITY, 1e300] {
            let mut v: Vec<f64> = (0..3000).map(|k| k as f64).collect();
            v[1500] = bad;
            assert_eq!(scale_checked(&mut v, 2.0), Some(1500));
            assert!(v[..1500]
                .iter()
                .enumerate()
                .all(|(k, &x)| x == 2.0 * k as f64));
            assert!(v[1501..]
                .iter()
                .enumerate()
                .all(|(k, &x)| x == (k + 1501) as f64));
            assert!(v[1500].is_nan() || v[1500] == bad);
        }
        let mut v = vec![1.0; 2049];
        assert_eq!(scale_checked(&mut v, 3.0), None);
        assert!(v.iter().all(|&x| x == 3.0));
        // Pieces scaled side by side: the first failure of all is the one given, whichever
        // piece finishes first, and every value before it is scaled.
        let n = 3 * SCALE_PIECE + 5;
        for (first, second) in [(SCALE_PIECE + 7, 2 * SCALE_PIECE + 1), (5, n - 1)] {
            let mut v = vec![1.0; n];
            v[first] = f64::NAN;
            v[second] = f64::INFINITY;
            assert_eq!(scale_checked(&mut v, 3.0), Some(first));
            assert!(v[..first].iter().all(|&x| x == 3.0));
            assert!(v[first].is_nan());
        }
        let mut v = vec![1.0; n];
        assert_eq!(scale_checked(&mut v, 3.0), None);
        assert!(v.iter().all(|&x| x == 3.0));
    }

    #[test]
    fn the_time_column_is_not_analysed_as_acceleration() {
        // Asked for by name, or made the time column while it is a default column: refused,
        // named; with the rate given, the same column is data like any other.
        let csv = "t_s,az_g\n0,1\n0.01,1\n0.02,1\n0.03,1\n";
        let with = |columns: &[&str], rate: RateSpec| ReadOptions {
            columns: columns.iter().map(|c| c.to_string()).collect(),
            rate,
            ..ReadOptions::default()
        };
        let cases = [
            (with(&["t_s"], RateSpec::Auto), "t_s"),
            (with(&["az_g", "t_s"], RateSpec::Auto), "t_s"),
            (with(&[], RateSpec::TimeColumn("az_g".into())), "az_g"),
        ];
        for (opts, name) in cases {
            match read_bytes(csv.as_bytes(), "r.csv", &opts).unwrap_err() {
                RecordingError::TimeColumnChosen { column, .. } => assert_eq!(column, name),
                e => panic!("{e}"),
            }
        }
        let opts = ReadOptions {
            unit: ColumnUnit::Mps2,
            ..with(&["t_s"], RateSpec::Hz(100.0))
        };
        let r = read_bytes(csv.as_bytes(), "r.csv", &opts).unwrap();
        assert_eq!(r.channels[0].samples_mps2, vec![0.0, 0.01, 0.02, 0.03]);
    }

    #[test]
    fn metadata_rate_must_agree_with_the_time_column() {
        let rows = "t_s,az_g\n0,1\n0.02,1\n0.04,1\n0.06,1\n";
        let r = read_text(&format!("Fs,50\n{rows}")).unwrap();
        assert_eq!(r.rate_hz, 50.0);
        match read_text(&format!("Fs,100\n{rows}")).unwrap_err() {
            RecordingError::RateMismatch {
                meta_hz, time_hz, ..
            } => assert_eq!((meta_hz, time_hz), (100.0, 50.0)),
            e => panic!("{e}"),
        }
    }

    #[test]
    fn a_given_rate_that_the_time_column_contradicts_is_said() {
        let rows = "t_s,az_g\n0,1\n0.02,1\n0.04,1\n0.06,1\n";
        let given = |text: &str, hz: f64| {
            let opts = ReadOptions {
                rate: RateSpec::Hz(hz),
                ..ReadOptions::default()
            };
            read_bytes(text.as_bytes(), "r.csv", &opts).unwrap()
        };
        // The given rate is used either way; where t_s says otherwise, the source says so.
        let r = given(rows, 100.0);
        assert_eq!(r.rate_hz, 100.0);
        assert_eq!(
            r.rate_source,
            "given, overruling the column t_s, whose times say 50 Hz"
        );
        assert_eq!(given(rows, 50.0).rate_source, "given");
        // A t_s column whose ends do not parse is not read: no error, nothing said.
        let broken = "t_s,az_g\nstart,1\n0.02,1\n0.04,1\nend,1\n";
        assert_eq!(given(broken, 100.0).rate_source, "given");
    }

    #[test]
    fn byte_order_mark_and_overflow() {
        let r = read_text("\u{feff}t_s,az_g\n0,1\n0.01,1\n").unwrap();
        assert_eq!(r.channels[0].name, "az_g");
        // ±1e308 m/s² would overflow every sum: refused, naming the line.
        let e = read_text("t_s,az_mps2\n0,1e308\n0.01,-1e308\n").unwrap_err();
        assert!(
            matches!(e, RecordingError::TooLarge { ref at, .. } if at == "line 2"),
            "{e}"
        );
        // An overflowing time step blames the time column.
        let e = read_text("t_s,az_g\n-1.7e308,1\n0,1\n1.7e308,1\n").unwrap_err();
        assert!(
            matches!(e, RecordingError::TimeOverflow { ref column, .. } if column == "t_s"),
            "{e}"
        );
    }

    #[test]
    fn an_npy_value_out_of_range_is_named_by_its_first_row_whole_or_in_halves() {
        // Scaled as it is gathered (in g), the first value beyond the range is named with its
        // row and the value as stored, in memory and from a file of 2²⁰ rows (read in two
        // halves side by side: a bad value in each, the first half's named; one in the
        // second half only, that one).
        let npy = |rows: usize, bad: &[usize]| {
            npy_rows(rows, |r| {
                let az = if bad.contains(&r) { 1e300 } else { 1.0 };
                [r as f64 / 100.0, 0.0, 0.0, az]
            })
        };
        let opts = ReadOptions {
            unit: ColumnUnit::G,
            ..ReadOptions::default()
        };
        let named = |e: RecordingError| match e {
            RecordingError::TooLarge {
                at, column, text, ..
            } => (at, column, text),
            e => panic!("{e}"),
        };
        let e = read_bytes(&npy(100, &[7, 50]), "x.npy", &opts).unwrap_err();
        assert_eq!(named(e), ("row 7".into(), "az".into(), "1e300".into()));
        let big = 1usize << 20;
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.npy");
        for (bad, row) in [(&[big / 2 + 3, 5][..], 5), (&[big - 1][..], big - 1)] {
            std::fs::write(&path, npy(big, bad)).unwrap();
            let e = read(&path, &opts).unwrap_err();
            assert_eq!(named(e).0, format!("row {row}"));
        }
        // And the values read are the scaled ones, as before.
        std::fs::write(&path, npy(big, &[])).unwrap();
        let r = read(&path, &opts).unwrap();
        assert!(r.channels[2]
            .samples_mps2
            .iter()
            .all(|&v| v == STANDARD_GRAVITY_MPS2));
    }

    #[test]
    fn csv_errors_name_the_line_after_comments_and_blank_lines() {
        // Data lines 3, 4, then a comment (5) and a blank line (6), data 7, 8, 9: each
        // error after the gap names its own line.
        let text = |t8: &str, a9: &str| {
            format!("Fs,100\nt_s,az_g\n0,1\n0.01,1\n# moved\n\n0.02,1\n{t8},1\n0.04,{a9}\n")
        };
        let r = read_text(&text("0.03", "1")).unwrap();
        assert_eq!(r.len(), 5);
        let e = read_text(&text("0.03", "2e8")).unwrap_err();
        assert!(
            matches!(e, RecordingError::TooLarge { ref at, .. } if at == "line 9"),
            "{e}"
        );
        let e = read_text(&text("0.01", "1")).unwrap_err();
        assert!(
            matches!(e, RecordingError::TimeNotIncreasing { ref at, .. } if at == "line 8"),
            "{e}"
        );
        let e = read_text(&text("0.03", "x")).unwrap_err();
        assert!(
            matches!(e, RecordingError::NotNumber { ref at, .. } if at == "line 9"),
            "{e}"
        );
        // Fields trimmed of ASCII and Unicode white space (as `str::trim`), in the
        // preamble, the header and the data; an error quotes the trimmed cell.
        let r = read_text(" Fs ,\t100\u{2003}\n t_s , az_g \n 0 ,\t1\u{a0}\n0.01, 2 \n").unwrap();
        assert_eq!((r.rate_hz, r.channels[0].name.as_str()), (100.0, "az_g"));
        assert_eq!(r.channels[0].samples_mps2, [9.80665, 2.0 * 9.80665]);
        let e = read_text("t_s,az_g\n0,1\n0.01, x \n").unwrap_err();
        assert!(
            matches!(e, RecordingError::NotNumber { ref text, .. } if text == "x"),
            "{e}"
        );
        // Samples on lines 3, 4 | 7, 8, 9 | 11: runs and lines of every sample.
        let mut lines = Lines::Runs(Vec::new(), 0);
        for line in [3, 4, 7, 8, 9, 11] {
            lines.push(line);
        }
        assert_eq!(lines.len(), 6);
        let got: Vec<u64> = (0..6).map(|k| lines.get(k)).collect();
        assert_eq!(got, [3, 4, 7, 8, 9, 11]);
        assert!(matches!(&lines, Lines::Runs(runs, 6) if runs.len() == 3));
    }

    #[test]
    fn garbage_names_make_a_short_message() {
        let junk = "\u{1}x\u{7f}y,".repeat(2000);
        let e = read_text(&format!("{junk}\n")).unwrap_err().to_string();
        assert!(e.len() < 1000, "{} bytes: {e}", e.len());
    }

    /// An NPY array of `rows` rows of four values, row r being `row(r)`.
    fn npy_rows(rows: usize, row: impl Fn(usize) -> [f64; 4]) -> Vec<u8> {
        let mut b = Vec::new();
        crate::io::output::write_npy_header(&mut b, rows as u64, 4).unwrap();
        for r in 0..rows {
            for v in row(r) {
                b.extend_from_slice(&v.to_le_bytes());
            }
        }
        b
    }

    #[test]
    fn our_four_column_npy_reads_its_three_axes_by_default() {
        // simulate's layout: t_s, x, y, z, at 50 Hz; only the unit has to be given.
        let rows = 100usize;
        let b = npy_rows(rows, |r| [r as f64 / 50.0, 1.0, 2.0, r as f64]);
        let opts = ReadOptions {
            unit: ColumnUnit::Mps2,
            ..ReadOptions::default()
        };
        let rec = read_bytes(&b, "x.npy", &opts).unwrap();
        assert_eq!((rec.rate_hz, rec.rate_source.as_str()), (50.0, "column 0"));
        let names: Vec<&str> = rec.channels.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["ax", "ay", "az"]);
        assert_eq!(rec.channels[2].samples_mps2[7], 7.0);
        // Without the unit, the error says what to give.
        let e = read_bytes(&b, "x.npy", &ReadOptions::default()).unwrap_err();
        assert!(matches!(e, RecordingError::Unit { .. }), "{e}");
        // Three columns are not taken as ours: no default column.
        let mut c = Vec::new();
        crate::io::output::write_npy_header(&mut c, rows as u64, 3).unwrap();
        c.extend(std::iter::repeat_n(0u8, rows * 3 * 8));
        let e = read_bytes(&c, "y.npy", &opts).unwrap_err();
        assert!(matches!(e, RecordingError::NoDefaultColumn { .. }), "{e}");
        // Its columns answer to the report's names too, each once.
        let named = ReadOptions {
            columns: vec!["az".into(), "ax".into()],
            ..opts.clone()
        };
        let r = read_bytes(&b, "x.npy", &named).unwrap();
        assert_eq!(r.channels[0].samples_mps2[7], 7.0);
        assert_eq!(r.channels[1].samples_mps2[7], 1.0);
        let twice = ReadOptions {
            columns: vec!["3".into(), "az".into()],
            ..opts.clone()
        };
        let e = read_bytes(&b, "x.npy", &twice).unwrap_err();
        assert!(matches!(e, RecordingError::DuplicateColumn { .. }), "{e}");
        // Streamed, the rate is known from column 0's ends before any pass (a caller that
        // needs it first would otherwise read the whole file once more), and is the reader's.
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.npy");
        std::fs::write(&path, &b).unwrap();
        let s = NpyStream::open(&path, &opts).unwrap();
        let info = s.info().expect("known before the first pass");
        assert_eq!(
            (info.rate_hz, info.rate_source.as_str()),
            (50.0, "column 0")
        );
        assert_eq!(info.channels, ["ax", "ay", "az"]);
    }

    #[test]
    fn a_file_that_is_not_text_is_refused_as_not_csv_whatever_its_name() {
        let png = b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR";
        let bin: Vec<u8> = (1u8..40).collect();
        let dir = tempfile::tempdir().unwrap();
        for (bytes, says) in [
            (&png[..], "its first bytes say a PNG image"),
            (&bin[..], "it starts with the bytes 01 02 03"),
        ] {
            let path = dir.path().join("r.csv");
            std::fs::write(&path, bytes).unwrap();
            for e in [
                read(&path, &ReadOptions::default()).unwrap_err(),
                read_bytes(bytes, "r.csv", &ReadOptions::default()).unwrap_err(),
            ] {
                let text = e.to_string();
                assert!(
                    text.contains("line 1: not CSV text: ") && text.contains(says),
                    "{text}"
                );
            }
        }
        // Text with tabs and line ends is CSV to try (and refused for what it lacks).
        let e = read_bytes(b"t_s\taz_g\r\n", "r.csv", &ReadOptions::default()).unwrap_err();
        assert!(!e.to_string().contains("not CSV text"), "{e}");
    }

    #[test]
    fn a_given_rate_that_our_npy_layouts_time_column_contradicts_is_said() {
        // accelsim's layout, t_s at 50 Hz in column 0, read from a file (whole and streamed)
        // with a rate given: used either way, and said to overrule the times where they
        // disagree; column 0 analysed as data has no times to say.
        let rows = 64usize;
        let b = npy_rows(rows, |r| [r as f64 / 50.0, 0.0, 0.0, 1.0]);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.npy");
        std::fs::write(&path, &b).unwrap();
        let given = |hz: f64, columns: &[&str]| ReadOptions {
            rate: RateSpec::Hz(hz),
            unit: ColumnUnit::G,
            columns: columns.iter().map(|c| c.to_string()).collect(),
        };
        let said = "given, overruling the column t_s, whose times say 50 Hz";
        for (hz, columns, source) in [
            (100.0, &[][..], said),
            (100.0, &["az"][..], said),
            (50.0, &[][..], "given"),
            (100.0, &["0"][..], "given"),
        ] {
            let opts = given(hz, columns);
            let r = read(&path, &opts).unwrap();
            assert_eq!(
                (r.rate_hz, r.rate_source.as_str()),
                (hz, source),
                "{columns:?}"
            );
            let piped = read_bytes(&b, "x.npy", &opts).unwrap();
            assert_eq!(piped.rate_source, source, "{columns:?}");
            let mut s = NpyStream::open(&path, &opts).unwrap();
            let before = s.info().expect("known before the first pass").clone();
            assert_eq!(before.rate_source, source, "{columns:?}");
            s.read(0, rows, &mut |_| {}).unwrap();
            assert_eq!(s.info().unwrap(), &before, "{columns:?}");
        }
    }

    #[test]
    fn npy_streamed_from_a_file_keeps_only_the_columns_read() {
        // 300 000 rows × 4 columns (9.6 MB: several reads of the streamed reader).
        let rows = 300_000usize;
        let mut b = Vec::new();
        crate::io::output::write_npy_header(&mut b, rows as u64, 4).unwrap();
        for r in 0..rows {
            for v in [r as f64 / 1000.0, r as f64, -(r as f64), 0.5] {
                b.extend_from_slice(&v.to_le_bytes());
            }
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.npy");
        std::fs::write(&path, &b).unwrap();
        let opts = ReadOptions {
            columns: vec!["2".into()],
            rate: RateSpec::TimeColumn("0".into()),
            unit: ColumnUnit::Mps2,
        };
        let rec = read(&path, &opts).unwrap();
        assert_eq!(rec.rate_hz, 1000.0);
        assert_eq!(rec.channels.len(), 1);
        assert_eq!(rec.channels[0].name, "ay");
        let want: Vec<f64> = (0..rows).map(|r| -(r as f64)).collect();
        assert_eq!(rec.channels[0].samples_mps2, want);
        // The same from memory.
        assert_eq!(
            read_bytes(&b, "x.npy", &opts).unwrap(),
            Recording {
                path: "x.npy".into(),
                ..rec
            }
        );
        // A value that is not finite in a column not read is still an error, with its row.
        let mut bad = b.clone();
        let at = b.len() - 8 * 4 * 10 + 8 * 3;
        bad[at..at + 8].copy_from_slice(&f64::NAN.to_le_bytes());
        std::fs::write(&path, &bad).unwrap();
        let e = read(&path, &opts).unwrap_err().to_string();
        assert!(e.contains(&format!("row {}", rows - 10)), "{e}");
        // Data shorter or longer than the shape, by a part row or whole rows.
        for cut in [b.len() - 8, b.len() - 32, b.len() + 8, b.len() + 32] {
            let mut v = b.clone();
            v.resize(cut, 0);
            std::fs::write(&path, &v).unwrap();
            let e = read(&path, &opts).unwrap_err().to_string();
            assert!(e.contains("needs 9600000 bytes of data"), "{cut}: {e}");
            let e = read_bytes(&v, "x.npy", &opts).unwrap_err().to_string();
            assert!(e.contains("needs 9600000 bytes of data"), "{cut}: {e}");
        }
    }

    #[test]
    fn a_long_npy_read_in_two_halves_reads_as_one_stream() {
        // 2²⁰ + 5 rows (the halves' threshold) × 4 columns, time first: `read` of the file
        // (two halves side by side) gives what the in-memory parse (one pass in order)
        // gives — values, rate and errors; a value not finite in each half names the
        // first, and a time step out of line at the halves' seam is seen.
        let rows = (1usize << 20) + 5;
        let mut b = Vec::new();
        crate::io::output::write_npy_header(&mut b, rows as u64, 4).unwrap();
        let data0 = b.len();
        for r in 0..rows {
            for v in [r as f64 / 1000.0, (r % 7) as f64, -(r as f64), 0.5] {
                b.extend_from_slice(&v.to_le_bytes());
            }
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("long.npy");
        let opts = ReadOptions {
            unit: ColumnUnit::Mps2,
            ..ReadOptions::default()
        };
        let both = |bytes: &[u8]| {
            std::fs::write(&path, bytes).unwrap();
            let file = read(&path, &opts).map(|r| Recording {
                path: "long.npy".into(),
                ..r
            });
            let memory = read_bytes(bytes, "long.npy", &opts);
            (file, memory)
        };
        let (file, memory) = both(&b);
        let rec = file.unwrap();
        assert_eq!(rec.rate_hz, 1000.0);
        assert_eq!(rec.channels.len(), 3);
        assert_eq!(rec.channels[1].samples_mps2[rows - 1], -((rows - 1) as f64));
        assert_eq!(rec, memory.unwrap());
        let at = |row: usize, col: usize| data0 + 8 * (4 * row + col);
        let set = |bytes: &mut Vec<u8>, row: usize, col: usize, v: f64| {
            bytes[at(row, col)..at(row, col) + 8].copy_from_slice(&v.to_le_bytes())
        };
        let half = rows / 2;
        let errors = |bytes: &[u8]| {
            let (file, memory) = both(bytes);
            (
                file.unwrap_err()
                    .to_string()
                    .replace(&path.display().to_string(), "long.npy"),
                memory.unwrap_err().to_string(),
            )
        };
        // In the second half only, then in both.
        let mut bad = b.clone();
        set(&mut bad, half + 10, 3, f64::NAN);
        let (f, m) = errors(&bad);
        assert!(f.contains(&format!("row {}", half + 10)), "{f}");
        assert_eq!(f, m);
        set(&mut bad, 3, 2, f64::INFINITY);
        let (f, m) = errors(&bad);
        assert!(f.contains("row 3"), "{f}");
        assert_eq!(f, m);
        // The first time of the second half equal to the last of the first.
        let mut seam = b.clone();
        set(&mut seam, half, 0, (half - 1) as f64 / 1000.0);
        let (f, m) = errors(&seam);
        assert_eq!(f, m);
    }

    #[test]
    fn npy_stream_reads_and_refuses_what_read_does() {
        // 200 000 rows × 5 columns (t, three axes in g, one unused): several chunks.
        let rows = 200_000usize;
        let mut b = Vec::new();
        crate::io::output::write_npy_header(&mut b, rows as u64, 5).unwrap();
        let mut x = 0.3f64;
        for r in 0..rows {
            x = (x * 9301.0 + 0.4913).fract();
            for v in [r as f64 / 500.0, x - 0.5, 1.0 - x, x * 0.37, 7.0] {
                b.extend_from_slice(&v.to_le_bytes());
            }
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.npy");
        let opts = |rate: RateSpec, unit: ColumnUnit| ReadOptions {
            columns: vec!["3".into(), "1".into(), "2".into()],
            rate,
            unit,
        };
        let good = [
            opts(RateSpec::TimeColumn("0".into()), ColumnUnit::G),
            opts(RateSpec::Hz(500.0), ColumnUnit::Counts { per_g: 1000.0 }),
        ];
        std::fs::write(&path, &b).unwrap();
        for o in &good {
            let rec = read(&path, o).unwrap();
            let mut s = NpyStream::open(&path, o).unwrap();
            let mut got: Vec<Vec<f64>> = vec![Vec::new(); 3];
            s.read(0, rows, &mut |c| {
                for (g, c) in got.iter_mut().zip(c) {
                    g.extend_from_slice(c);
                }
            })
            .unwrap();
            let info = s.info().unwrap().clone();
            assert_eq!(info.rate_hz, rec.rate_hz);
            assert_eq!(info.rate_source, rec.rate_source);
            assert_eq!(info.unit_note, rec.unit_note);
            let names: Vec<String> = rec.channels.iter().map(|c| c.name.clone()).collect();
            assert_eq!(info.channels, names);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            for (g, c) in got.iter().zip(&rec.channels) {
                assert_eq!(bits(g), bits(&c.samples_mps2));
            }
            // A later pass, part of the record (several chunks, not at their bounds).
            let (from, to) = (70_001, 199_999);
            let mut part: Vec<f64> = Vec::new();
            s.read(from, to, &mut |c| part.extend_from_slice(&c[1]))
                .unwrap();
            assert_eq!(bits(&part), bits(&rec.channels[1].samples_mps2[from..to]));
        }
        // Every error of the reader, the same from the stream's first pass (or its open).
        let set = |b: &mut Vec<u8>, row: usize, col: usize, v: f64| {
            let at = b.len() - 8 * 5 * rows + 8 * (5 * row + col);
            b[at..at + 8].copy_from_slice(&v.to_le_bytes());
        };
        let mut cases: Vec<(Vec<u8>, ReadOptions)> = Vec::new();
        let mut v = b.clone();
        set(&mut v, 150_000, 4, f64::NAN);
        cases.push((v, good[0].clone()));
        // Out of range in two channels: the first channel's is reported, though later.
        let mut v = b.clone();
        set(&mut v, 190_000, 3, 2e11);
        set(&mut v, 10_000, 1, -3e11);
        cases.push((v.clone(), good[0].clone()));
        cases.push((v, good[1].clone()));
        let mut v = b.clone();
        set(&mut v, 5, 0, 0.008);
        cases.push((v, good[0].clone()));
        let mut v = b.clone();
        set(&mut v, 100_000, 0, 200.0015);
        cases.push((v, good[0].clone()));
        for cut in [b.len() - 8, b.len() - 40, b.len() + 8, b.len() + 4_000_000] {
            let mut v = b.clone();
            v.resize(cut, 0);
            cases.push((v, good[0].clone()));
        }
        cases.push((b.clone(), opts(RateSpec::Auto, ColumnUnit::G)));
        cases.push((b.clone(), opts(RateSpec::Hz(500.0), ColumnUnit::FromName)));
        cases.push((
            b.clone(),
            opts(RateSpec::TimeColumn("9".into()), ColumnUnit::G),
        ));
        for (k, (bytes, o)) in cases.iter().enumerate() {
            std::fs::write(&path, bytes).unwrap();
            let want = read(&path, o)
                .err()
                .unwrap_or_else(|| panic!("case {k}: read"))
                .to_string();
            let got = NpyStream::open(&path, o)
                .and_then(|mut s| s.read(0, rows, &mut |_| {}))
                .err()
                .unwrap_or_else(|| panic!("case {k}: stream"))
                .to_string();
            assert_eq!(got, want, "case {k}");
        }
        // A file that changes between passes: an error, not a wrong answer.
        std::fs::write(&path, &b).unwrap();
        let mut s = NpyStream::open(&path, &good[1]).unwrap();
        s.read(0, rows, &mut |_| {}).unwrap();
        let f = std::fs::OpenOptions::new()
            .append(true)
            .open(&path)
            .unwrap();
        std::io::Write::write_all(&mut &f, &[0u8; 40]).unwrap();
        let e = s.read(0, 10, &mut |_| {}).unwrap_err();
        assert!(matches!(e, RecordingError::Changed { .. }), "{e}");
        assert!(
            e.to_string().contains("changed while it was being read"),
            "{e}"
        );
        // Same size, new content (and modification time).
        std::fs::write(&path, &b).unwrap();
        let mut s = NpyStream::open(&path, &good[1]).unwrap();
        s.read(0, rows, &mut |_| {}).unwrap();
        let f = std::fs::OpenOptions::new().write(true).open(&path).unwrap();
        f.set_modified(std::time::SystemTime::UNIX_EPOCH).unwrap();
        let e = s.read(5, 10, &mut |_| {}).unwrap_err();
        assert!(matches!(e, RecordingError::Changed { .. }), "{e}");
    }

    #[test]
    fn npy_time_column_checked_while_streaming_as_in_full() {
        // A file's time-only column is summarised while streaming (and read again when the
        // summary cannot decide); in memory it is kept and checked in full. Both must give
        // the same rate or the same error.
        let rows = 200_000usize;
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.npy");
        let opts = ReadOptions {
            columns: vec!["1".into()],
            rate: RateSpec::TimeColumn("0".into()),
            unit: ColumnUnit::Mps2,
        };
        // Step k (from row k − 1 to row k) of each case, s.
        type Step = fn(usize) -> f64;
        let cases: [(&str, Step); 5] = [
            ("uniform", |_| 1e-3),
            // Within 0.5 … 1.5 × the median but max > 1.5 × min: the full check decides.
            ("jitter", |k| {
                if k % 1000 == 7 {
                    0.7e-3
                } else if k % 1000 == 9 {
                    1.4e-3
                } else {
                    1e-3
                }
            }),
            ("gap", |k| if k == 150_001 { 2.5e-3 } else { 1e-3 }),
            ("backwards", |k| if k == 99_999 { -1e-3 } else { 1e-3 }),
            ("duplicate", |k| if k == 123_456 { 0.0 } else { 1e-3 }),
        ];
        for (what, step) in cases {
            let mut b = Vec::new();
            crate::io::output::write_npy_header(&mut b, rows as u64, 2).unwrap();
            let mut t = 5.0;
            for r in 0..rows {
                if r > 0 {
                    t += step(r);
                }
                for v in [t, (r % 17) as f64] {
                    b.extend_from_slice(&v.to_le_bytes());
                }
            }
            std::fs::write(&path, &b).unwrap();
            let streamed = read(&path, &opts)
                .map_err(|e| e.to_string().replace(path.to_str().unwrap(), "t.npy"));
            let full = read_bytes(&b, "t.npy", &opts).map_err(|e| e.to_string());
            match (&streamed, &full) {
                (Ok(a), Ok(f)) => {
                    assert_eq!(a.rate_hz.to_bits(), f.rate_hz.to_bits(), "{what}");
                    assert_eq!(a.channels, f.channels, "{what}");
                }
                _ => assert_eq!(streamed.clone().err(), full.clone().err(), "{what}"),
            }
            let ok = matches!(what, "uniform" | "jitter");
            assert_eq!(
                streamed.is_ok(),
                ok,
                "{what}: {:?}",
                streamed.as_ref().err()
            );
        }
    }

    #[test]
    fn a_file_named_npy_without_the_magic_is_refused_as_npy() {
        let dir = tempfile::tempdir().unwrap();
        let opts = ReadOptions::default();
        let cases: [(&[u8], &str); 3] = [
            (b"\x89PNG\r\n\x1a\n\0\0", "89 50 4e 47 0d 0a 1a 0a 00 00, not NPY's magic string \\x93NUMPY (its first bytes say a PNG image)"),
            (b"t_s,az_g\n0,1\n0.02,1\n0.04,1\n", "the text `t_s,az_g`, not NPY's magic string \\x93NUMPY; a CSV"),
            (b"", "the file is empty"),
        ];
        for (bytes, want) in cases {
            let p = dir.path().join("rec.NPY");
            std::fs::write(&p, bytes).unwrap();
            let e = read(&p, &opts).unwrap_err().to_string();
            assert!(e.contains("rec.NPY: not a readable NPY file"), "{e}");
            assert!(e.contains(want), "{e}");
            // Named .csv, the same text bytes read as CSV.
            if bytes.starts_with(b"t_s") {
                let q = dir.path().join("rec.csv");
                std::fs::write(&q, bytes).unwrap();
                assert!(read(&q, &opts).is_ok());
            }
        }
    }

    #[test]
    fn npy_without_columns_is_an_error_not_a_panic() {
        let h = "{'descr': '<f8', 'fortran_order': False, 'shape': (10, 0), }";
        let mut b = b"\x93NUMPY\x01\x00".to_vec();
        b.extend_from_slice(&(h.len() as u16).to_le_bytes());
        b.extend_from_slice(h.as_bytes());
        let e = read_bytes(&b, "z.npy", &ReadOptions::default()).unwrap_err();
        assert!(e.to_string().contains("no columns"), "{e}");
    }

    #[test]
    fn accel_names() {
        for n in ["ax", "ay_g", "az_mps2"] {
            assert!(is_accel_name(n), "{n}");
        }
        for n in ["t_s", "gx", "a", "axx_g"] {
            assert!(!is_accel_name(n), "{n}");
        }
    }

    #[test]
    fn units_from_names_and_options() {
        let g = STANDARD_GRAVITY_MPS2;
        assert_eq!(unit_of("az_g", ColumnUnit::FromName, "f").unwrap().0, g);
        assert_eq!(
            unit_of("az_mps2", ColumnUnit::FromName, "f").unwrap().0,
            1.0
        );
        assert_eq!(
            unit_of("az", ColumnUnit::Counts { per_g: 16384.0 }, "f")
                .unwrap()
                .0,
            g / 16384.0
        );
        assert!(unit_of("az", ColumnUnit::FromName, "f").is_err());
        assert!(unit_of("az_g", ColumnUnit::Counts { per_g: 1.0 }, "f").is_err());
        assert!(unit_of("az_g", ColumnUnit::Mps2, "f").is_err());
        assert!(unit_of("az", ColumnUnit::Counts { per_g: 0.0 }, "f").is_err());
    }
}
