//! `accelsim allan`: overlapping Allan deviation of a recording, confidence intervals, the
//! white / bias-instability / random-walk fit, a log-log plot.

use std::path::PathBuf;

use accelsim::analysis::allan::{analyse_owned, factors_for_taus, FitOptions, DEFAULT_CONFIDENCE};
use accelsim::analysis::allan_report::{AllanColumn, AllanReport};
use accelsim::spec::units::Dimension;
use anyhow::{anyhow, Result};

use crate::args::quantity;

/// Allan deviation of a recorded (or simulated) acceleration file, with a noise fit.
///
/// Reads our CSV (t_s,ax_g,… or _mps2), our NPY (four columns: time, x, y, z; NPY stores
/// no unit, so give --units as simulate wrote it), other NPY (columns 0,1,…), or a plain CSV with
/// optional `key,value` metadata lines (e.g. `Fs,100`) before a header such as
/// ax,ay,az,gx,gy,gz. Prints the overlapping ADEV at each τ (octaves τ = m/f_s,
/// m = 1, 2, 4, … up to T/2 by default) with χ² confidence intervals, and fits
/// σ²(τ) = ν²/(2τ) + F² + K²τ/3: white noise ν (one-sided density, as datasheets give
/// it), bias-instability floor F = 0.6643·B, acceleration random walk K (with a low-pass's
/// tail c₃/τ² beside them where the short τ show one).
///
/// Example: accelsim allan examples/recordings/mpu6050-still-100hz-60s.csv --column az --counts-per-g 16384
/// --plot adev.png
#[derive(clap::Args)]
pub struct Args {
    /// Recording: CSV or NPY.
    file: PathBuf,
    /// Column(s) to analyse, comma-separated (default: every ax, ay, az column, with or
    /// without _g/_mps2), each once, and not the time column the rate is read from. NPY
    /// columns are named 0, 1, 2, …; accelsim's own four-column NPY also t_s, ax, ay, az.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    column: Vec<String>,
    #[command(flatten)]
    input: crate::args::RecordingInput,
    /// Averaging times, comma-separated (e.g. 0.01,0.1,1,10s; bare numbers are s). Each
    /// must be a whole number of sample intervals and at most T/2 (T the record length).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    taus: Vec<String>,
    /// Confidence of the intervals, 0 < p < 1 (default ±1σ, 0.6827).
    #[arg(long, default_value_t = DEFAULT_CONFIDENCE, allow_hyphen_values = true)]
    confidence: f64,
    /// Log-log plot of ADEV, confidence band and fit (.png or .svg).
    #[arg(long, allow_hyphen_values = true)]
    plot: Option<PathBuf>,
    /// Parametric-bootstrap replicates behind the fit's 1σ (0: the EDF-weighted
    /// covariance, which treats the overlapping τ as independent and understates it).
    #[arg(long, default_value_t = accelsim::analysis::allan::DEFAULT_REPLICATES)]
    replicates: usize,
    /// Write the table as CSV (SI units: tau_s, adev_mps2, …).
    #[arg(short, long, allow_hyphen_values = true)]
    output: Option<PathBuf>,
    /// Print the report as JSON (the library's `AllanReport`) instead of text.
    #[arg(long)]
    json: bool,
    /// Most bytes of analysed NPY columns held at once (hidden: for tests of the
    /// one-column-at-a-time path; [`COLUMNS_TOGETHER_BYTES`] by default).
    #[arg(long, hide = true, default_value_t = COLUMNS_TOGETHER_BYTES)]
    hold_bytes: u64,
}

/// Most bytes of analysed columns `allan` holds at once: an NPY recording whose selected
/// columns together pass it is analysed one column at a time, the file read again for
/// each (1 GiB: a column of 10⁸ samples is 800 MB).
const COLUMNS_TOGETHER_BYTES: u64 = 1 << 30;

pub fn run(a: Args) -> Result<()> {
    // Check every option before reading or writing anything.
    // [outputs] Every output checked (and against the input) before any work.
    let mut plan = crate::outputs::Plan::new();
    plan.input("recording", &a.file);
    if let Some(p) = &a.output {
        plan.output("-o", p, &[])?;
    }
    if let Some(p) = &a.plot {
        plan.output("--plot", p, &["png", "svg"])?;
    }
    if a.replicates == 1 {
        anyhow::bail!(
            "--replicates 1: a spread needs at least 2 replicates; give 0 (no bootstrap: the EDF-weighted covariance) or 2 and more (default {})",
            accelsim::analysis::allan::DEFAULT_REPLICATES
        );
    }
    let options = a.input.options(&a.column)?;
    let taus: Vec<f64> = a
        .taus
        .iter()
        .map(|t| quantity(t, Dimension::Time, "s", "--taus"))
        .collect::<Result<_>>()?;
    const HINT: &str = "choose with --column NAME[,NAME…]";
    // A long NPY recording whose analysed columns would not fit in memory together is read
    // one column at a time, the file read again for each (a column's cumulative sum is
    // computed in its own buffer, so one column is what the analysis holds).
    let in_turn = accelsim::io::recording::npy_selection(&a.file, &options)
        .map_err(|e| crate::args::recording_error(e, HINT))?
        .filter(|(rows, names)| {
            names.len() > 1 && (*rows as u64 * 8 * names.len() as u64) > a.hold_bytes
        })
        .map(|(_, names)| names);
    let first_options = match &in_turn {
        Some(names) => accelsim::io::recording::ReadOptions {
            columns: vec![names[0].clone()],
            ..options.clone()
        },
        None => options.clone(),
    };
    // Read more than once, the file must stay as it was between the reads.
    let stamp = || {
        std::fs::metadata(&a.file)
            .ok()
            .map(|m| (m.len(), m.modified().ok()))
    };
    let opened = stamp();
    let mut rec = crate::args::read_recording(&a.file, &first_options, HINT)?;
    let unchanged = |rec_path: &str| -> Result<()> {
        match stamp() {
            now if now == opened => Ok(()),
            _ => Err(anyhow!(
                "{rec_path}: changed while it was being read (its size or modification time moved between the reads of its columns); read it again once it is complete"
            )),
        }
    };
    let factors = if taus.is_empty() {
        None
    } else {
        Some(
            factors_for_taus(&taus, rec.rate_hz, rec.len())
                .map_err(|e| anyhow!("{}: --taus: {e}", rec.path))?,
        )
    };
    let samples = rec.len();
    // The fit's bootstrap is the long part of a large --replicates: say so before it starts.
    let analysed = in_turn.as_ref().map_or(rec.channels.len(), Vec::len);
    let boot = accelsim::analysis::allan::bootstrap_samples(samples, a.replicates) as f64
        * analysed as f64;
    let boot_s = boot
        / (crate::limits::BOOTSTRAP_SAMPLES_PER_SECOND_PER_THREAD * crate::limits::cores() as f64);
    if boot_s > 10.0 {
        eprintln!(
            "note: the fit's bootstrap simulates up to about {boot:.1e} samples, up to about {} here; lower --replicates (now {}) to shorten it",
            crate::limits::human_time(boot_s),
            a.replicates
        );
    }
    let mut columns = Vec::new();
    let mut channels = std::mem::take(&mut rec.channels);
    for k in 0..analysed {
        // Each column is handed over, so its cumulative sum is computed in its own buffer.
        let ch = match &in_turn {
            Some(names) if k > 0 => {
                unchanged(&rec.path)?;
                let one = accelsim::io::recording::ReadOptions {
                    columns: vec![names[k].clone()],
                    ..options.clone()
                };
                let mut again = accelsim::io::recording::read(&a.file, &one)
                    .map_err(|e| crate::args::recording_error(e, HINT))?;
                if again.len() != samples || again.rate_hz != rec.rate_hz {
                    return Err(anyhow!(
                        "{}: changed while it was being read (column {} has {} samples at {} Hz, the first {samples} at {} Hz); read it again once it is complete",
                        rec.path, names[k], again.len(), again.rate_hz, rec.rate_hz
                    ));
                }
                again.channels.remove(0)
            }
            _ => channels.remove(0),
        };
        let analysis = analyse_owned(
            ch.samples_mps2,
            rec.rate_hz,
            factors.as_deref(),
            a.confidence,
            &FitOptions {
                replicates: a.replicates,
                ..FitOptions::default()
            },
        )
        .map_err(|e| anyhow!("{}: column {}: {e}", rec.path, ch.name))?;
        columns.push(AllanColumn::new(ch.name.clone(), analysis));
    }
    if in_turn.is_some() {
        // The last column's read, too, was of the file as first read.
        unchanged(&rec.path)?;
    }
    let report = AllanReport {
        path: rec.path.clone(),
        samples,
        rate_hz: rec.rate_hz,
        rate_source: rec.rate_source.clone(),
        unit_note: rec.unit_note.clone(),
        confidence: a.confidence,
        columns,
    };
    let out = if a.json {
        serde_json::to_string_pretty(&report)? + "\n"
    } else {
        report.to_text()
    };
    let results = &report.columns;

    // [outputs] Stage the table and the plot, print the report, then put both in place.
    let mut outs = crate::outputs::Outputs::new();
    if let Some(path) = &a.output {
        outs.put(
            path,
            report.table().to_csv().as_bytes(),
            format!("wrote the table to {}", path.display()),
        )?;
    }
    if let Some(p) = &a.plot {
        let bytes = crate::plot::allan::render_plot(p, &rec.path, results)?;
        outs.put(p, &bytes, format!("plotted to {}", p.display()))?;
    }
    out!("{out}");
    crate::outputs::stdout_flush();
    outs.commit()
}
