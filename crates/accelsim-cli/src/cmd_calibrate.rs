//! `accelsim calibrate`: still windows, six-position or multi-position (Tedaldi–Pretto–
//! Menegatti) calibration of a recording, parameters as TOML, corrected CSV, plot.

use std::path::PathBuf;

use accelsim::analysis::calibrate::{
    CalibError, Columns, Reread, RereadError, Samples, StillOptions, DEFAULT_MAX_TILT_DEG,
    DEFAULT_THRESHOLD_FACTOR,
};
use accelsim::analysis::calibrate_report::{
    calibrate_recording, calibrate_reread, CalibrationReport, Method, Settings, Source,
};
use accelsim::io::output::{AccelUnit, Format, SampleWriter};
use accelsim::io::recording::{NpyStream, RecordingError};
use accelsim::spec::units::Dimension;
use accelsim::spec::AxisSet;
use accelsim::world::gravity::{gravity_mps2, GravityModel};
use anyhow::{bail, Context, Result};

use crate::args::{quantity, site};

/// Calibrate an accelerometer from a recording of still poses under gravity.
///
/// Finds the still windows (moving variance over --window, summed over the axes; still if at
/// most --threshold × the record's quietest), then fits either the six-position closed form
/// (±x, ±y, ±z up: bias and scale) or the 9-parameter multi-position model of Tedaldi,
/// Pretto & Menegatti (ICRA 2014), a_true = T·K·(a_meas − b), to make every window's mean
/// have the length of local gravity. Prints the windows, the parameters ± 1σ, their accelsim
/// equivalents (B, ΔK/K, non-orthogonality C_ij + C_ji), the parameters the poses cannot
/// determine, and the spread of |a| − g over the windows before and after.
///
/// Example: accelsim calibrate mpu6050-tumble-100hz.csv --counts-per-g 16384 -o params.toml
/// --apply corrected.csv --plot before_after.png
#[derive(clap::Args)]
pub struct Args {
    /// Recording: CSV or NPY (as for `accelsim allan`).
    file: PathBuf,
    /// The three acceleration columns x,y,z (default: the file's ax, ay, az columns, with or
    /// without _g/_mps2), each once, and not the time column the rate is read from. NPY
    /// columns are named 0, 1, 2, …; accelsim's own four-column NPY also t_s, ax, ay, az.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    column: Vec<String>,
    #[command(flatten)]
    input: crate::args::RecordingInput,
    /// Local gravity (e.g. 9.80665, "9.81 m/s^2"; a bare number is m/s²). Default: the
    /// recording's `gravity_mps2` metadata if it has one, else the gravity of --site, else
    /// of the default site of every command (Kyiv, the paper's formula, 9.8106 m/s²: what
    /// `simulate` uses).
    #[arg(long, conflicts_with = "site", allow_hyphen_values = true)]
    gravity: Option<String>,
    /// Site for normal gravity: `kyiv` or LAT,LON[,HEIGHT] (degrees, metres).
    #[arg(long, allow_hyphen_values = true)]
    site: Option<String>,
    /// Gravity formula for --site: paper, grs80 or wgs84.
    #[arg(long, default_value = "paper", value_parser = crate::args::gravity_model)]
    gravity_model: GravityModel,
    /// Moving-variance window of the still detection (e.g. 1s, 500ms; a bare number is s).
    #[arg(long, default_value = "1s", allow_hyphen_values = true)]
    window: String,
    /// Still if the moving variance is at most this factor × the record's quietest (> 1).
    #[arg(long, default_value_t = DEFAULT_THRESHOLD_FACTOR, allow_hyphen_values = true)]
    threshold: f64,
    /// Drop still windows shorter than this after trimming a quarter --window from each end
    /// (e.g. 2s; default: keep all).
    #[arg(long, allow_hyphen_values = true)]
    min_still: Option<String>,
    /// six: closed form from ±x, ±y, ±z up (bias, scale); multi: 9-parameter TPM fit.
    #[arg(long, default_value = "multi", value_parser = ["six", "multi"])]
    method: String,
    /// Six-position: largest tilt of a pose from its axis, degrees.
    #[arg(long, default_value_t = DEFAULT_MAX_TILT_DEG, allow_hyphen_values = true)]
    max_tilt: f64,
    /// Write the parameters as TOML.
    #[arg(short, long, allow_hyphen_values = true)]
    output: Option<PathBuf>,
    /// Write the corrected recording as CSV in g (t_s,ax_g,ay_g,az_g; t = i/f_s).
    #[arg(long, allow_hyphen_values = true)]
    apply: Option<PathBuf>,
    /// Per-window plot of |a| − g before and after (.png or .svg).
    #[arg(long, allow_hyphen_values = true)]
    plot: Option<PathBuf>,
    /// Print the report as JSON (the library's `CalibrationReport`) instead of text.
    #[arg(long)]
    json: bool,
    /// NPY input: read the file again for each pass instead of keeping its columns (auto, always:
    /// a regular NPY file with three columns chosen; never: keep them). The same outputs
    /// either way (for tests and benchmarks).
    #[arg(long, hide = true, default_value = "auto", value_parser = ["auto", "always", "never"])]
    stream: String,
}

/// How to choose the columns, for the reader's errors.
const COLUMN_HINT: &str = "choose the x,y,z columns with --column X,Y,Z";

/// An NPY recording read again for each pass of the calibration; whether the note of a
/// given rate that overrules its time column has been given (after the first pass, as
/// when the recording is read whole).
struct NpyFile(NpyStream, bool);

impl Reread for NpyFile {
    type Error = RecordingError;
    fn len(&self) -> usize {
        self.0.len()
    }
    fn read(
        &mut self,
        start: usize,
        end: usize,
        visit: &mut dyn FnMut(Columns<'_>),
    ) -> Result<(), RecordingError> {
        self.0.read(start, end, &mut |c| {
            visit(Columns::new(&c[0], &c[1], &c[2]).expect("channels of one length"))
        })?;
        if !self.1 {
            self.1 = true;
            let info = self.0.info().expect("checked by the first pass");
            crate::args::note_overruled_rate(self.0.path(), info.rate_hz, &info.rate_source);
        }
        Ok(())
    }
}

/// The samples, as the outputs read them: in memory, or read again from the file.
enum Record<'a> {
    Memory(&'a Columns<'a>),
    File(&'a mut NpyFile),
}

/// Whether `path` is a regular file (which can be read again; not a pipe) starting with
/// the NPY magic (false if it cannot be read: the reader then says why).
fn is_npy(path: &std::path::Path) -> bool {
    use std::io::Read;
    let mut magic = [0u8; 6];
    std::fs::metadata(path).is_ok_and(|m| m.is_file())
        && std::fs::File::open(path)
            .and_then(|mut f| f.read_exact(&mut magic))
            .is_ok()
        && &magic == b"\x93NUMPY"
}

pub fn run(a: Args) -> Result<()> {
    // Check every option before reading or writing anything.
    // [outputs] Every output checked (and against the input) before any work.
    let mut plan = crate::outputs::Plan::new();
    plan.input("recording", &a.file);
    if let Some(p) = &a.output {
        plan.output("-o", p, &["toml"])?;
    }
    if let Some(p) = &a.apply {
        // The corrected recording is CSV: said where the name is the error, not before
        // every other one (the same file as the input, a missing folder…).
        plan.output("--apply", p, &["csv"]).map_err(|e| {
            if e.to_string().contains(crate::outputs::EXTENSION_REFUSED) {
                e.context("(the corrected recording is written as CSV: name it .csv)")
            } else {
                e
            }
        })?;
    }
    if let Some(p) = &a.plot {
        plan.output("--plot", p, &["png", "svg"])?;
    }
    if !(a.threshold.is_finite() && a.threshold > 1.0) {
        bail!(
            "--threshold {}: must be a finite number > 1 (the default is {DEFAULT_THRESHOLD_FACTOR}: still if the moving variance is at most {DEFAULT_THRESHOLD_FACTOR} × the record's quietest)",
            a.threshold
        );
    }
    let options = a.input.options(&a.column)?;
    let (g, g_source) = gravity(&a)?;
    let still = still_options(&a)?;
    let from_metadata = a.gravity.is_none() && a.site.is_none();
    if !(a.max_tilt.is_finite() && a.max_tilt > 0.0 && a.max_tilt < 90.0) {
        bail!(
            "--max-tilt {}: must be an angle in degrees between 0 and 90 (default 15)",
            a.max_tilt
        );
    }

    let method = if a.method == "six" {
        Method::Six
    } else {
        Method::Multi
    };
    if a.stream != "never" && is_npy(&a.file) {
        let npy = NpyStream::open(&a.file, &options)
            .map_err(|e| crate::args::recording_error(e, COLUMN_HINT))?;
        // Read again for each pass, whatever its length: from the page cache that costs
        // less than keeping the columns (their page faults), from 10⁶ samples up (BENCHMARKS).
        if npy.channels() == 3 {
            return run_reread(&a, NpyFile(npy, false), g, g_source, still, method);
        }
    }
    let rec = crate::args::read_recording(&a.file, &options, COLUMN_HINT)?;
    // The recording's own site, when it says (a `gravity_mps2,…` metadata line).
    let (g, g_source) = match rec
        .metadata
        .iter()
        .find(|(k, _)| k.trim().eq_ignore_ascii_case("gravity_mps2"))
    {
        Some((k, v)) if from_metadata => match v.trim().parse::<f64>() {
            Ok(x) if x.is_finite() && (9.7..=9.9).contains(&x) => {
                (x, format!("the recording's metadata {k}"))
            }
            _ => bail!(
                "{}: metadata {k} = `{v}`: not a local gravity (valid 9.7 … 9.9 m/s²)",
                rec.path
            ),
        },
        _ => (g, g_source),
    };
    if rec.channels.len() != 3 {
        return Err(CalibError::Columns {
            path: rec.path.clone(),
            columns: rec.channels.iter().map(|c| c.name.clone()).collect(),
        })
        .context("(choose the x,y,z columns with --column X,Y,Z)");
    }
    // The three columns as read: no copy of the record into rows.
    let samples = Columns::new(
        &rec.channels[0].samples_mps2,
        &rec.channels[1].samples_mps2,
        &rec.channels[2].samples_mps2,
    )
    .expect("a recording's channels have one length");
    let settings = Settings {
        source: Source {
            path: rec.path.clone(),
            rate_hz: rec.rate_hz,
            rate_source: rec.rate_source.clone(),
            columns: rec.channels.iter().map(|c| c.name.clone()).collect(),
            unit_note: rec.unit_note.clone(),
        },
        gravity_mps2: g,
        gravity_source: g_source,
        still,
        method,
        max_tilt_deg: a.max_tilt,
    };
    let report = calibrate_recording(&samples, &settings)
        .map_err(|e| anyhow::Error::new(e.source).context(format!("{}: {}", rec.path, e.step)))?;
    let out = if a.json {
        serde_json::to_string_pretty(&report)? + "\n"
    } else {
        report.to_text()
    };
    write_outputs(&a, &report, Record::Memory(&samples), &out)
}

/// The calibration of an NPY recording read again for each pass (no metadata: gravity as
/// given or the default).
fn run_reread(
    a: &Args,
    mut src: NpyFile,
    g: f64,
    g_source: String,
    still: StillOptions,
    method: Method,
) -> Result<()> {
    let n = src.len();
    let info = match src.0.info() {
        Some(info) => info.clone(),
        None => {
            // No rate or unit without the first pass: it fails and says why.
            src.0
                .read(0, n, &mut |_| {})
                .map_err(|e| crate::args::recording_error(e, COLUMN_HINT))?;
            src.0.info().expect("checked by the first pass").clone()
        }
    };
    let path = src.0.path().to_string();
    let settings = Settings {
        source: Source {
            path: path.clone(),
            rate_hz: info.rate_hz,
            rate_source: info.rate_source,
            columns: info.channels,
            unit_note: info.unit_note,
        },
        gravity_mps2: g,
        gravity_source: g_source,
        still,
        method,
        max_tilt_deg: a.max_tilt,
    };
    let report = calibrate_reread(&mut src, &settings).map_err(|e| match e {
        RereadError::Read(e) => crate::args::recording_error(e, COLUMN_HINT),
        RereadError::Calib(e) => {
            anyhow::Error::new(e.source).context(format!("{path}: {}", e.step))
        }
    })?;
    let out = if a.json {
        serde_json::to_string_pretty(&report)? + "\n"
    } else {
        report.to_text()
    };
    write_outputs(a, &report, Record::File(&mut src), &out)
}

/// Local gravity and where it came from: --gravity, --site, or standard gravity.
fn gravity(a: &Args) -> Result<(f64, String)> {
    Ok(match (&a.gravity, &a.site) {
        (Some(t), _) => {
            let g = quantity(t, Dimension::Acceleration, "m/s^2", "--gravity")?;
            if !(g.is_finite() && (9.7..=9.9).contains(&g)) {
                bail!("--gravity {t}: {g} m/s² is not a local gravity on the Earth's surface (valid 9.7 … 9.9 m/s²; 1 g = 9.80665)");
            }
            (g, "given".to_string())
        }
        (None, Some(s)) => {
            let site = site(s)?;
            let g = gravity_mps2(a.gravity_model, site.lat_deg, site.height_m)?;
            (
                g,
                format!(
                    "{} model at latitude {}°, height {} m",
                    a.gravity_model.name(),
                    site.lat_deg,
                    site.height_m
                ),
            )
        }
        (None, None) => {
            let site = accelsim::world::gravity::DEFAULT_SITE;
            let g = gravity_mps2(
                accelsim::world::gravity::DEFAULT_GRAVITY_MODEL,
                site.lat_deg,
                site.height_m,
            )?;
            (
                g,
                format!(
                    "default site {}; --gravity or --site to change",
                    accelsim::world::gravity::DEFAULT_SITE_NAME
                ),
            )
        }
    })
}

/// --window, --threshold, --min-still as still-detection settings.
fn still_options(a: &Args) -> Result<StillOptions> {
    let window_s = quantity(&a.window, Dimension::Time, "s", "--window")?;
    if !(window_s.is_finite() && window_s > 0.0) {
        bail!(
            "--window {}: must be a positive finite time (e.g. 1s)",
            a.window
        );
    }
    let min_length_s = match &a.min_still {
        Some(t) => quantity(t, Dimension::Time, "s", "--min-still")?,
        None => 0.0,
    };
    if !(min_length_s.is_finite() && min_length_s >= 0.0) {
        bail!(
            "--min-still {}: must be 0 s or a positive finite time (e.g. 2s)",
            a.min_still.as_deref().unwrap_or("")
        );
    }
    Ok(StillOptions {
        window_s,
        threshold_factor: a.threshold,
        min_length_s,
        trim_s: None,
    })
}

/// Rows corrected per block for --apply.
const APPLY_BLOCK: usize = 1 << 16;

/// Stages every output (parameters, corrected recording, plot), then prints the report
/// and commits the files: all or none.
fn write_outputs(
    a: &Args,
    report: &CalibrationReport,
    samples: Record<'_>,
    out: &str,
) -> Result<()> {
    let rate_hz = report.source.rate_hz;
    let mut outs = crate::outputs::Outputs::new();
    if let Some(path) = &a.output {
        outs.put(
            path,
            report.params_file().to_toml().as_bytes(),
            format!("wrote {}", path.display()),
        )?;
    }
    if let Some(path) = &a.apply {
        let f = crate::outputs::Outputs::open(path)?;
        // Corrected and written a block of rows at a time (not a corrected copy of the
        // whole record): the same rows, so the same bytes.
        let n = match &samples {
            Record::Memory(s) => s.len(),
            Record::File(f) => f.len(),
        };
        let mut w = SampleWriter::new(
            f,
            Format::Csv,
            AxisSet([true; 3]),
            AccelUnit::G,
            rate_hz,
            n as u64,
        )
        .map_err(|e| crate::outputs::write_failed(path, e))?;
        let cal = &report.calibration;
        let mut block = Vec::with_capacity(APPLY_BLOCK);
        let mut failed: Option<std::io::Error> = None;
        let mut flush = |block: &mut Vec<[f64; 3]>| {
            if failed.is_none() && !block.is_empty() {
                failed = w.write(&cal.apply_record(block)).err();
            }
            block.clear();
        };
        match samples {
            Record::Memory(samples) => {
                for start in (0..n).step_by(APPLY_BLOCK) {
                    let end = (start + APPLY_BLOCK).min(n);
                    block.extend(samples.rows(start, end));
                    flush(&mut block);
                }
            }
            Record::File(src) => {
                src.read(0, n, &mut |c| {
                    for r in c.rows(0, c.len()) {
                        block.push(r);
                        if block.len() == APPLY_BLOCK {
                            flush(&mut block);
                        }
                    }
                })
                .map_err(|e| crate::args::recording_error(e, COLUMN_HINT))?;
                flush(&mut block);
            }
        }
        if let Some(e) = failed {
            return Err(crate::outputs::write_failed(path, e));
        }
        let written = w
            .finish()
            .map_err(|e| crate::outputs::write_failed(path, e))?;
        outs.add(written, format!("wrote {}", path.display()));
    }
    if let Some(p) = &a.plot {
        let bytes = crate::plot::calibrate::render_plot(p, report)?;
        outs.put(p, &bytes, format!("plotted to {}", p.display()))?;
    }
    out!("{out}");
    crate::outputs::stdout_flush();
    outs.commit()
}
