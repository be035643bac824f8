//! Shared argument parsing: quantities with units, parts, instances, sites.

use std::path::Path;

use accelsim::model::equations::ModelForm;
use accelsim::model::params::Convention;
use accelsim::model::part::{Instance, Tolerance};
use accelsim::spec::catalog;
use accelsim::spec::units::{parse_quantity, Dimension};
use accelsim::spec::{parse_spec, Spec};
use accelsim::world::gravity::{GravityModel, Site, KYIV};
use accelsim::world::scenario::Orientation;
use anyhow::{anyhow, bail, Context, Result};

/// Parses a quantity of `dim` such as "100Hz"; a bare number is taken in `default_unit`.
pub fn quantity(text: &str, dim: Dimension, default_unit: &str, what: &str) -> Result<f64> {
    let q = parse_quantity(text).map_err(|e| anyhow!("{what} `{text}`: {e}"))?;
    if q.dimension == Dimension::Ratio && !text.trim().ends_with('%') && !text.contains("ppm") {
        let (d, _) = accelsim::spec::units::lookup_unit(default_unit).expect("known default unit");
        debug_assert_eq!(d, dim);
        return parse_quantity(&format!("{} {default_unit}", text.trim()))
            .map(|q| q.value)
            .map_err(|e| anyhow!("{what} `{text}`: {e}"));
    }
    if q.dimension != dim {
        bail!(
            "{what} `{text}` is {}, but {what} must be {}; valid units: {}",
            q.dimension.describe(),
            dim.describe(),
            dim.units().join(", ")
        );
    }
    Ok(q.value)
}

/// Refuses a run shorter than one sample period: `duration_text` is the --duration text, or
/// `None` when the duration is the scenario's.
pub fn check_samples(duration_s: f64, rate_hz: f64, duration_text: Option<&str>) -> Result<()> {
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        bail!("--rate: {rate_hz} Hz must be a positive finite number of Hz");
    }
    if !(duration_s.is_finite() && duration_s * rate_hz >= 1.0) {
        let what = match duration_text {
            Some(t) => format!("--duration {t}: {duration_s} s"),
            None => format!("the scenario's duration {duration_s} s"),
        };
        bail!(
            "{what} is shorter than one sample at {rate_hz} Hz: give at least 1/f_s = {} s (or raise --rate)",
            1.0 / rate_hz
        );
    }
    Ok(())
}

/// Loads a spec: a `.toml` path, or a built-in part name.
pub fn load_spec(name_or_path: &str) -> Result<Spec> {
    let path = Path::new(name_or_path);
    if path.exists() || name_or_path.ends_with(".toml") {
        let text = accelsim::files::read_to_string_capped(path, accelsim::files::SPEC_LIMIT)
            .with_context(|| format!("cannot read spec file {}", path.display()))?;
        return Ok(parse_spec(&text, &path.display().to_string())?);
    }
    match catalog::get(name_or_path) {
        Some(spec) => Ok(spec?),
        None => {
            let near = catalog::suggest(name_or_path);
            let hint = if near.is_empty() {
                String::new()
            } else {
                format!("; did you mean {}?", near.join(" or "))
            };
            bail!("unknown part `{name_or_path}`{hint} (`accelsim parts` lists the built-in parts; a spec file must end in .toml)")
        }
    }
}

/// `typical`, `worst`, `worst-low` or `seed:N`.
pub fn instance(text: &str, tolerance: Tolerance) -> Result<Instance> {
    Instance::parse(text, tolerance).map_err(|e| anyhow!(e))
}

/// `kyiv` or `LAT,LON,HEIGHT` (degrees, degrees, metres).
pub fn site(text: &str) -> Result<Site> {
    if text.eq_ignore_ascii_case("kyiv") {
        return Ok(KYIV);
    }
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let nums: Option<Vec<f64>> = parts
        .iter()
        .map(|p| p.parse::<f64>().ok().filter(|x| x.is_finite()))
        .collect();
    let s = match nums.as_deref() {
        Some([lat, lon, h]) => Site { lat_deg: *lat, lon_deg: *lon, height_m: *h },
        Some([lat, lon]) => Site { lat_deg: *lat, lon_deg: *lon, height_m: 0.0 },
        _ => bail!("--site `{text}`: valid are `kyiv` or LAT,LON[,HEIGHT] in degrees and metres, e.g. 50.45,30.52,180"),
    };
    if !(-90.0..=90.0).contains(&s.lat_deg) {
        bail!(
            "--site `{text}`: latitude {} ° is outside −90 … 90 °",
            s.lat_deg
        );
    }
    if !(-180.0..=360.0).contains(&s.lon_deg) {
        bail!(
            "--site `{text}`: longitude {} ° is outside −180 … 360 °",
            s.lon_deg
        );
    }
    Ok(s)
}

/// `ROLL,PITCH,YAW` in degrees.
pub fn orientation(text: &str) -> Result<Orientation> {
    let nums: Option<Vec<f64>> = text
        .split(',')
        .map(|p| p.trim().parse::<f64>().ok().filter(|x| x.is_finite()))
        .collect();
    match nums.as_deref() {
        Some([r, p, y]) => Ok(Orientation {
            roll_deg: *r,
            pitch_deg: *p,
            yaw_deg: *y,
        }),
        _ => bail!(
            "orientation `{text}`: give ROLL,PITCH,YAW in degrees, e.g. 0,0,0 (z up) or 90,0,0"
        ),
    }
}

/// clap value parsers for the library's enums.
pub fn convention(text: &str) -> Result<Convention, String> {
    text.parse()
}

/// `paper`, `grs80`, `wgs84`.
pub fn gravity_model(text: &str) -> Result<GravityModel, String> {
    text.parse()
}

/// `eq1`, `eq2`, `eq3`, `general`.
pub fn model_form(text: &str) -> Result<ModelForm, String> {
    text.parse()
}

/// `normal` (bound = 3σ) or `uniform`.
pub fn tolerance(text: &str) -> Result<Tolerance, String> {
    text.parse()
}

/// `--missing`: zero or conservative.
pub fn missing(text: &str) -> Result<accelsim::model::params::MissingPolicy, String> {
    text.parse()
}

pub use accelsim::model::params::missing_note;

/// Reads a scenario file under local gravity `g` (m/s²).
pub fn load_scenario(path: &Path, g: f64) -> Result<accelsim::world::motion::Motion> {
    let text = accelsim::files::read_to_string_capped(path, accelsim::files::SCENARIO_LIMIT)
        .with_context(|| format!("cannot read scenario file {}", path.display()))?;
    Ok(accelsim::world::scenario_file::parse_scenario(
        &text,
        &path.display().to_string(),
        g,
    )?)
}

/// How to read a recording's rate and units (shared by `allan` and `calibrate`).
#[derive(clap::Args)]
pub struct RecordingInput {
    /// Sample rate (e.g. 100Hz; a bare number is Hz). Default: the file's `Fs,…`
    /// metadata line, else its t_s column. Given, it overrules the t_s column (of a CSV,
    /// or column 0 of our NPY), and a note says so where their rates disagree.
    #[arg(long, conflicts_with = "time_column", allow_hyphen_values = true)]
    rate: Option<String>,
    /// Take the rate from this time column (seconds; names ending _ms or _us are ms, µs).
    /// Time must increase strictly and uniformly.
    #[arg(long, allow_hyphen_values = true)]
    time_column: Option<String>,
    /// The columns are raw counts, this many per g (e.g. 16384, "16384 LSB/g",
    /// "0.061 mg/LSB").
    #[arg(long, conflicts_with = "units", allow_hyphen_values = true)]
    counts_per_g: Option<String>,
    /// Unit of columns whose names carry none (NPY, plain CSV in physical units).
    #[arg(long, value_parser = ["g", "mps2"])]
    units: Option<String>,
}

impl RecordingInput {
    /// Checks the options (before anything is read or written) and returns the reader's
    /// settings for `columns`.
    pub fn options(&self, columns: &[String]) -> Result<accelsim::io::recording::ReadOptions> {
        use accelsim::io::recording::{ColumnUnit, RateSpec, ReadOptions};
        let rate = match (&self.rate, &self.time_column) {
            (Some(r), _) => {
                let hz = quantity(r, Dimension::Frequency, "Hz", "--rate")?;
                if !(hz.is_finite() && hz > 0.0) {
                    bail!("--rate {r}: must be a positive finite number of Hz (e.g. 100Hz)");
                }
                RateSpec::Hz(hz)
            }
            (None, Some(t)) => RateSpec::TimeColumn(t.clone()),
            (None, None) => RateSpec::Auto,
        };
        let unit = match (&self.counts_per_g, self.units.as_deref()) {
            (Some(c), _) => {
                // LSB per m/s² → per g.
                let per_mps2 =
                    quantity(c, Dimension::DigitalSensitivity, "LSB/g", "--counts-per-g")?;
                let per_g = per_mps2 * accelsim::spec::units::STANDARD_GRAVITY_MPS2;
                if !(per_g.is_finite() && per_g > 0.0) {
                    bail!("--counts-per-g {c}: must be a positive number of counts per g (e.g. 16384)");
                }
                ColumnUnit::Counts { per_g }
            }
            (None, Some("g")) => ColumnUnit::G,
            (None, Some(_)) => ColumnUnit::Mps2,
            (None, None) => ColumnUnit::FromName,
        };
        Ok(ReadOptions {
            columns: columns.to_vec(),
            rate,
            unit,
        })
    }
}

/// Reads a recording, adding to a reader's error the flag that fixes it; `column_hint`
/// says how to choose columns for this command.
pub fn read_recording(
    file: &Path,
    options: &accelsim::io::recording::ReadOptions,
    column_hint: &str,
) -> Result<accelsim::io::recording::Recording> {
    let rec = accelsim::io::recording::read(file, options)
        .map_err(|e| recording_error(e, column_hint))?;
    note_overruled_rate(&rec.path, rec.rate_hz, &rec.rate_source);
    Ok(rec)
}

/// A note on standard error where a given rate overrules the recording's time column
/// (`rate_source` as the reader gives it).
pub fn note_overruled_rate(path: &str, rate_hz: f64, rate_source: &str) {
    if rate_source.starts_with(accelsim::io::recording::RATE_OVERRULES_TIME) {
        eprintln!("note: {path}: --rate {rate_hz} Hz ({rate_source})");
    }
}

/// A reader's error, with the flag that fixes it; `column_hint` says how to choose columns
/// for this command.
pub fn recording_error(
    e: accelsim::io::recording::RecordingError,
    column_hint: &str,
) -> anyhow::Error {
    use accelsim::io::recording::RecordingError;
    {
        let hint = match &e {
            RecordingError::Unit { .. } => {
                "\n  (raw counts: --counts-per-g N; physical values: --units g|mps2)".to_string()
            }
            RecordingError::NoRate { .. } => {
                "\n  (give --rate, e.g. --rate 100Hz, or --time-column NAME)".to_string()
            }
            RecordingError::MissingColumn { .. } | RecordingError::NoDefaultColumn { .. } => {
                format!("\n  ({column_hint})")
            }
            _ => String::new(),
        };
        anyhow!("{e}{hint}")
    }
}

/// The output data rate of a run (see `accelsim::model::odr`): `params` at the chosen ODR
/// and the run's sample rate. A part without an ODR table keeps its parameters and `rate`.
/// `rate_explicit`: the user gave `--rate` (then it must be an ODR of the part).
pub fn at_odr(
    params: &accelsim::model::params::Params,
    rate: f64,
    rate_explicit: bool,
    odr: Option<&str>,
) -> Result<(accelsim::model::params::Params, f64, Option<String>)> {
    let odr = odr
        .map(|o| quantity(o, Dimension::Frequency, "Hz", "--odr"))
        .transpose()?;
    match accelsim::model::odr::choose(params, rate, rate_explicit, odr)
        .map_err(|e| anyhow!("{e}"))?
    {
        Some(pick) => {
            let note = pick.note();
            Ok((pick.params, pick.rate_hz, Some(note)))
        }
        None => Ok((params.clone(), rate, None)),
    }
}

/// `--anti-alias ORDER,CORNER`, e.g. `4,200Hz`: a Butterworth of ORDER poles (1 … 8) at
/// CORNER, for an analog part's output in front of an ADC.
pub fn anti_alias(text: &str, spec: &Spec) -> Result<(u32, f64)> {
    if spec.output != accelsim::spec::OutputKind::Analog {
        bail!(
            "--anti-alias: {} is a digital part: its output filter is its ODR's (see --odr); an anti-alias filter belongs in front of an ADC sampling an analog part",
            spec.name
        );
    }
    let (o, c) = text
        .split_once(',')
        .ok_or_else(|| anyhow!("--anti-alias {text}: give ORDER,CORNER, e.g. 4,200Hz"))?;
    let order: u32 = o
        .trim()
        .parse()
        .ok()
        .filter(|n| (1..=accelsim::signal::lowpass::MAX_ORDER).contains(n))
        .ok_or_else(|| {
            anyhow!("--anti-alias {text}: the order `{o}` must be a whole number 1 … 8")
        })?;
    let corner = quantity(c.trim(), Dimension::Frequency, "Hz", "--anti-alias")?;
    if !(corner > 0.0 && corner.is_finite()) {
        bail!("--anti-alias {text}: the corner must be a positive frequency, e.g. 200Hz");
    }
    Ok((order, corner))
}
