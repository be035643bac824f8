//! `accelsim simulate`: stream a part's output to CSV or NPY.

use std::io::{self, Write};
use std::path::PathBuf;

use accelsim::io::output::{AccelUnit, Format, SampleWriter, WRITE_BUFFER};
use accelsim::model::decode::Adc;
use accelsim::model::equations::ModelForm;
use accelsim::model::params::{derive, trim, Convention};
use accelsim::model::part::{Part, Tolerance};
use accelsim::signal::chain::{
    OutputStage, Stage, Temperature, MAX_TEMPERATURE_C, MIN_TEMPERATURE_C,
};
use accelsim::signal::draws::recv_polling;
use accelsim::signal::sim::{AheadWork, Chain, SimConfig, Simulator};
use accelsim::spec::units::Dimension;
use accelsim::world::gravity::{gravity_mps2, GravityModel};
use accelsim::world::scenario::{Scenario, Still};
use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};

use crate::args::{instance, load_spec, orientation, quantity, site};
use crate::outputs::Outputs;
use crate::plot::{self, TraceFigure, TraceRecorder};

/// Simulate a part's output (specific force along its axes) and write it as CSV or NPY.
///
/// The sensor lies still at --site in --orientation; output is specific force, so a
/// level sensor (0,0,0) reads +1 local g on z. CSV has a header with units
/// (t_s,ax_g,ay_g,az_g); NPY is a float64 array of the same columns.
#[derive(clap::Args)]
pub struct Args {
    /// Built-in part name (see `accelsim parts`) or a spec file (.toml).
    part: String,
    /// Duration (e.g. 60s, 10min, 1h; a bare number is seconds) [default: the scenario's, or 10s].
    #[arg(long, allow_hyphen_values = true)]
    duration: Option<String>,
    /// Output sample rate (e.g. 100Hz, 1kHz; a bare number is Hz) [default: 100Hz; a digital
    /// part with an output-data-rate table: its lowest ODR ≥ 100 Hz]. For such a part it
    /// must be one of its ODRs (`accelsim parts show NAME --sources` lists them).
    #[arg(long, allow_hyphen_values = true)]
    rate: Option<String>,
    /// Output data rate of a digital part (one of its ODRs): its decimation filter and
    /// noise density apply; the samples come at this rate.
    #[arg(long)]
    odr: Option<String>,
    /// An anti-alias filter ORDER,CORNER (e.g. 4,200Hz: a 4-pole Butterworth at 200 Hz)
    /// after an analog part's output, in front of the ADC. Aliasing of an analog output
    /// sampled at --rate is the ADC's anti-alias filter's business: without this option
    /// only the part's own output filter limits the band.
    #[arg(long)]
    anti_alias: Option<String>,
    /// Motion scenario file (TOML segments: still, rotate, sine, random, six_position,
    /// tumble, trajectory; see docs/SCENARIOS.md). Without it the sensor lies still.
    #[arg(long, allow_hyphen_values = true)]
    scenario: Option<PathBuf>,
    /// Also write the true specific force as extra columns (fx_true_g, …).
    #[arg(long)]
    truth: bool,
    /// Orientation ROLL,PITCH,YAW in degrees (z-y-x sequence).
    #[arg(long, default_value = "0,0,0", allow_hyphen_values = true)]
    orientation: String,
    /// Site: `kyiv` (the paper's) or `LAT,LON[,HEIGHT]` in degrees and metres.
    #[arg(long, default_value = "kyiv", allow_hyphen_values = true)]
    site: String,
    /// Gravity formula: paper, grs80 or wgs84.
    #[arg(long, default_value = "paper", value_parser = crate::args::gravity_model)]
    gravity_model: GravityModel,
    /// Part instance: typical, worst, worst-low or seed:N.
    #[arg(long, default_value = "typical", allow_hyphen_values = true)]
    instance: String,
    /// How a seeded instance reads a bound: normal (bound = 3σ) or uniform.
    #[arg(long, default_value = "normal", value_parser = crate::args::tolerance)]
    tolerance: Tolerance,
    /// Figures the spec lacks (or gives as typical only): zero (perfect there) or
    /// conservative (the class figure, docs/MODEL.md), as montecarlo and compare.
    #[arg(long, default_value = "zero", value_parser = crate::args::missing)]
    missing: accelsim::model::params::MissingPolicy,
    /// Coefficient convention: datasheet or paper.
    #[arg(long, default_value = "datasheet", value_parser = crate::args::convention)]
    convention: Convention,
    /// Equation: general, eq3, eq2 or eq1.
    #[arg(long, default_value = "general", value_parser = crate::args::model_form)]
    model: ModelForm,
    /// Seed of the noise streams.
    #[arg(long, default_value_t = 0, allow_hyphen_values = true)]
    seed: u64,
    /// Leave out the white noise.
    #[arg(long)]
    no_noise: bool,
    /// The paper's ideal sensor: sensor equation and white noise only (no filter,
    /// temperature, slow noise, turn-on bias or saturation).
    #[arg(long)]
    ideal: bool,
    /// Leave out the output filter (ADXL335: 32 kΩ with --capacitor).
    #[arg(long)]
    no_filter: bool,
    /// Leave out temperature effects.
    #[arg(long)]
    no_temperature: bool,
    /// Leave out bias instability, Gauss–Markov bias and random walk.
    #[arg(long)]
    no_slow_noise: bool,
    /// Leave out the per-run turn-on bias.
    #[arg(long)]
    no_turn_on_bias: bool,
    /// Do not saturate at the measurement range.
    #[arg(long)]
    no_saturation: bool,
    /// Output filter capacitor of an analog part (e.g. 0.1uF; ADXL335: f₋₃dB = 1/(2π·32 kΩ·C)).
    #[arg(long, allow_hyphen_values = true)]
    capacitor: Option<String>,
    /// Temperature: a constant (25degC), a ramp (ramp:25degC..85degC/600s) or a CSV file of t_s,temp_c.
    #[arg(long, allow_hyphen_values = true)]
    temperature: Option<String>,
    /// White-noise density for all axes, overriding the spec (e.g. 150ug/rtHz, 0.05m/s/rth;
    /// a bare number is µg/√Hz).
    #[arg(long, allow_hyphen_values = true)]
    white: Option<String>,
    /// The white-noise density (of --white or the spec) is two-sided (ADEV at 1 s): × √2.
    #[arg(long)]
    two_sided: bool,
    /// Bias-instability ADEV floor for all axes (e.g. 40ug); floor = 0.664·B (IEEE Std 952).
    #[arg(long, allow_hyphen_values = true)]
    bias_instability: Option<String>,
    /// τ band over which the instability floor is flat (e.g. 1s..1000s).
    #[arg(long, allow_hyphen_values = true)]
    instability_band: Option<String>,
    /// Acceleration random walk K for all axes (e.g. 3ug*rtHz, 0.01m/s/h/rth): σ(τ) = K·√(τ/3).
    #[arg(long, allow_hyphen_values = true)]
    random_walk: Option<String>,
    /// A single Gauss–Markov bias term SIGMA,TAU (e.g. 50ug,100s).
    #[arg(long, allow_hyphen_values = true)]
    gauss_markov: Option<String>,
    /// Turn-on bias, 1σ per run (e.g. 2mg).
    #[arg(long, allow_hyphen_values = true)]
    turn_on_bias: Option<String>,
    /// Output stage: accel (specific force), volts, counts (ADC) or codes (digital register).
    #[arg(long, default_value = "accel", value_parser = ["accel", "volts", "counts", "codes"])]
    stage: String,
    /// Supply voltage of an analog part for --stage volts|counts (default: its reference supply).
    #[arg(long, allow_hyphen_values = true)]
    supply: Option<String>,
    /// ADC resolution for --stage counts, bits (1 … 32) [default: 12].
    #[arg(long, allow_hyphen_values = true)]
    adc_bits: Option<u32>,
    /// ADC reference for --stage counts (default: the supply, as a ratiometric setup has it).
    #[arg(long, allow_hyphen_values = true)]
    vref: Option<String>,
    /// Acceleration unit of the output columns: g or mps2.
    #[arg(long, default_value = "g", value_parser = ["g", "mps2"])]
    units: String,
    /// Output file (.csv or .npy), or - for standard output.
    #[arg(short, long, default_value = "-", allow_hyphen_values = true)]
    output: String,
    /// Output format; by default from the file extension (CSV for -).
    #[arg(long, value_parser = ["csv", "npy"])]
    format: Option<String>,
    /// CSV only: write the value columns with exactly N decimals (0 … 15; e.g. 6 for µg
    /// in g) instead of the default shortest round-trip form, which is lossless. Faster
    /// and shorter files; each value is rounded to N decimals. The time column stays
    /// exact.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(0..=15))]
    digits: Option<u32>,
    /// Also plot the whole trace (.png or .svg; a long run as a min/max envelope; with
    /// --scenario the truth and the error, with a temperature profile the temperature).
    #[arg(long, allow_hyphen_values = true)]
    plot: Option<PathBuf>,
    /// Run even when the estimated time or file size passes the limits (docs/RELIABILITY.md).
    #[arg(long)]
    force: bool,
    /// Threads (default: all cores). To a file, 2: the simulation on one while the other
    /// writes (the kernel's copy into the page cache costs about as much as the
    /// simulation); 3 or more: the random numbers and the sensor equation computed ahead on
    /// one, the rest of the simulation on another, the writing on a third. Otherwise (a
    /// pipe, /dev/null), 2 or more: the random numbers computed ahead on a second thread
    /// (the slow noise, and as much of the white noise as evens the threads' work, found
    /// as the run goes).
    /// The output is the same bytes at any count.
    #[arg(long)]
    threads: Option<usize>,
    /// Benchmarks only (bench/threads.sh): how the work is split with --threads ≥ 2, in
    /// place of the choice by output (a file: writer at 2 threads, model+writer at more;
    /// otherwise noise): the drawing thread's share `noise` or `model`, `+writer` for a
    /// thread that writes besides, `writer` for a writing thread and no drawing thread.
    #[arg(long, hide = true, value_parser = ["noise", "model", "writer", "noise+writer", "model+writer"])]
    split: Option<String>,
}

const CHUNK: usize = 32768;
/// Largest output file `simulate` writes in one run, bytes (1 TB).
const MAX_FILE_BYTES: f64 = 1e12;

/// A term's settings with that term switched off would be silently ignored: refused, the
/// option and the switch named.
fn refuse_switched_off(a: &Args) -> Result<()> {
    let off = |flag_on: bool, switch: &str, given: &[(&str, bool)]| -> Result<()> {
        if let Some((name, _)) = given.iter().find(|g| g.1).filter(|_| flag_on) {
            bail!("{name} has no effect with {switch}: drop {switch} (or the option)");
        }
        Ok(())
    };
    let slow = [
        ("--bias-instability", a.bias_instability.is_some()),
        ("--instability-band", a.instability_band.is_some()),
        ("--random-walk", a.random_walk.is_some()),
        ("--gauss-markov", a.gauss_markov.is_some()),
    ];
    off(a.ideal, "--ideal", &slow)?;
    off(a.no_slow_noise, "--no-slow-noise", &slow)?;
    let turn_on = [("--turn-on-bias", a.turn_on_bias.is_some())];
    off(a.ideal, "--ideal", &turn_on)?;
    off(a.no_turn_on_bias, "--no-turn-on-bias", &turn_on)?;
    let filter = [
        ("--capacitor", a.capacitor.is_some()),
        ("--anti-alias", a.anti_alias.is_some()),
    ];
    off(a.ideal, "--ideal", &filter)?;
    off(a.no_filter, "--no-filter", &filter)?;
    let temp = [("--temperature", a.temperature.is_some())];
    off(a.ideal, "--ideal", &temp)?;
    off(a.no_temperature, "--no-temperature", &temp)?;
    Ok(())
}

pub fn run(a: Args) -> Result<()> {
    // [outputs] Every output checked (and against the inputs) before any work.
    let mut plan = crate::outputs::Plan::new();
    plan.input("PART", std::path::Path::new(&a.part));
    if let Some(p) = &a.scenario {
        plan.input("--scenario", p);
    }
    if let Some(t) = &a.temperature {
        plan.input("--temperature", std::path::Path::new(t));
    }
    if a.output != "-" {
        // With --format any name goes; without, the name says the format.
        let names: &[&str] = if a.format.is_some() {
            &[]
        } else {
            &["csv", "npy"]
        };
        plan.output("-o", std::path::Path::new(&a.output), names)?;
    }
    if let Some(p) = &a.plot {
        plan.output("--plot", p, &["png", "svg"])?;
    }
    let spec = load_spec(&a.part)?;
    let site_ = site(&a.site)?;
    let g = gravity_mps2(a.gravity_model, site_.lat_deg, site_.height_m)?;
    let motion = match &a.scenario {
        Some(p) => Some(crate::args::load_scenario(p, g)?),
        None => None,
    };
    let duration = match (&a.duration, &motion) {
        (Some(d), _) => quantity(d, Dimension::Time, "s", "--duration")?,
        (None, Some(m)) => m.duration_s(),
        (None, None) => 10.0,
    };
    let rate = match &a.rate {
        Some(r) => quantity(r, Dimension::Frequency, "Hz", "--rate")?,
        None => 100.0,
    };
    if duration <= 0.0 {
        bail!(
            "--duration {}: must be longer than 0 s",
            a.duration.as_deref().unwrap_or("")
        );
    }
    crate::args::check_samples(duration, rate, a.duration.as_deref())?;
    // Options of a stage that is not chosen would be silently ignored: refuse.
    let stage_only = |given: bool, flag: &str, stages: &[&str]| -> Result<()> {
        if given && !stages.contains(&a.stage.as_str()) {
            bail!(
                "{flag} has no effect with --stage {}: it sets --stage {}",
                a.stage,
                stages.join(" or ")
            );
        }
        Ok(())
    };
    stage_only(a.adc_bits.is_some(), "--adc-bits", &["counts"])?;
    stage_only(a.vref.is_some(), "--vref", &["counts"])?;
    stage_only(a.supply.is_some(), "--supply", &["volts", "counts"])?;
    let which = instance(&a.instance, a.tolerance)?;
    refuse_switched_off(&a)?;
    if a.threads == Some(0) {
        bail!("--threads 0: give at least 1 (the default is all cores)");
    }
    let (mut params, rate, odr_note) = crate::args::at_odr(
        &derive(&spec, a.convention),
        rate,
        a.rate.is_some(),
        a.odr.as_deref(),
    )?;
    if let Some(n) = odr_note {
        eprintln!("{}: {n}", spec.name);
    }
    if let Some(aa) = &a.anti_alias {
        params.anti_alias = Some(crate::args::anti_alias(aa, &spec)?);
    }
    let lacks = params.apply_missing(a.missing);
    if let Some(note) = crate::args::missing_note(&spec.name, a.missing, &lacks) {
        eprintln!("{note}");
    }
    apply_overrides(&a, &mut params)?;
    let part = Part::new(&params, which);
    let chain = chain_of(&a);
    if let (Some(m), true) = (&motion, chain.filter) {
        if let Some(n) = held_motion_note(m.highest_frequency_hz(), rate, &part, &params) {
            eprintln!("note: {n}");
        }
    }
    let config = SimConfig {
        rate_hz: rate,
        duration_s: duration,
        seed: a.seed,
        part_index: 0,
        model: a.model,
        noise: !a.no_noise,
        chain,
    };
    let temperature = match &a.temperature {
        Some(t) => Some(temperature(t)?),
        None => None,
    };
    if let (Some(t), Some(op)) = (&temperature, spec.operating_temperature_c) {
        // The datasheet's tempcos hold over its operating range; past it they are
        // extrapolated (and the real part may not work at all): say so.
        let (lo, hi) = t.extremes_c();
        let (min, max) = (
            op.min.unwrap_or(f64::NEG_INFINITY),
            op.max.unwrap_or(f64::INFINITY),
        );
        if lo < min || hi > max {
            let span = if lo == hi {
                format!("is {} °C", trim(lo))
            } else {
                format!("spans {} … {} °C", trim(lo), trim(hi))
            };
            eprintln!(
                "note: the temperature {span}, outside the {}'s operating range {} … {} °C: its tempcos are extrapolated there",
                spec.name,
                trim(min),
                trim(max)
            );
        }
    }
    let stage = stage(&a, &params)?;
    match motion {
        None => {
            let still = Still::new(orientation(&a.orientation)?, g);
            go(
                &a,
                &spec,
                &stage,
                rate,
                g,
                Simulator::new(part, still, config)?,
                temperature,
            )
        }
        Some(m) => go(
            &a,
            &spec,
            &stage,
            rate,
            g,
            Simulator::new(part, m, config)?,
            temperature,
        ),
    }
}

/// What the output filter makes of motion near the sample rate: it is driven by the force
/// held over each sample interval (docs/MODEL.md, "Filter"), so a motion at `f_hz` with fewer
/// than 10 samples per period comes out with a misstated amplitude and phase. For a
/// one-pole filter, the error ([`accelsim::signal::chain::held_response_error`]) and the
/// rate that brings the amplitude within 1 % are named; for other filters, the rule of
/// thumb.
fn held_motion_note(
    f_hz: f64,
    rate_hz: f64,
    part: &Part,
    p: &accelsim::model::params::Params,
) -> Option<String> {
    if !(f_hz > 0.0 && rate_hz < 10.0 * f_hz) {
        return None;
    }
    let one_pole = p.filter_order == 1 && p.anti_alias.is_none();
    let tau = part
        .filter_tau_s
        .iter()
        .flatten()
        .copied()
        .fold(f64::INFINITY, f64::min);
    let head = format!(
        "the motion reaches {} Hz, {:.1} samples per period at {} Hz; the output filter is driven by it held over each sample interval",
        trim(f_hz),
        rate_hz / f_hz,
        trim(rate_hz)
    );
    if !(one_pole && tau.is_finite() && tau > 0.0) {
        return Some(format!(
            "{head}, so its response to it is off; use --rate ≥ {} Hz (10 samples per period) or more",
            trim(10.0 * f_hz)
        ));
    }
    let off = |r: f64| accelsim::signal::chain::held_response_error(tau, r, f_hz);
    let (amp, phase) = off(rate_hz);
    let mut r = rate_hz;
    while off(r).0.abs() > 0.01 && r < 1e4 * rate_hz {
        r *= 2.0;
    }
    Some(format!(
        "{head}: at {} Hz its response is {:+.1} % in amplitude and {:+.1}° in phase off the analog output's (time constant {:.3} ms); at --rate {} Hz the amplitude is within 1 %",
        trim(f_hz),
        100.0 * amp,
        phase,
        tau * 1e3,
        trim(r)
    ))
}

/// The chain switches of --ideal and the --no-… options.
fn chain_of(a: &Args) -> Chain {
    if a.ideal {
        Chain::default()
    } else {
        Chain {
            slow_noise: !a.no_slow_noise,
            turn_on_bias: !a.no_turn_on_bias,
            filter: !a.no_filter,
            temperature: !a.no_temperature,
            saturation: !a.no_saturation,
        }
    }
}

/// A progress bar for long runs to a file (hidden otherwise).
fn progress_bar(total: u64, output: &str) -> ProgressBar {
    if total > 2_000_000 && output != "-" {
        let pb = ProgressBar::new(total);
        pb.set_style(
            ProgressStyle::with_template("{bar:40} {percent:>3}% {pos}/{len} samples, eta {eta}")
                .expect("template"),
        );
        pb
    } else {
        ProgressBar::hidden()
    }
}

/// Runs the simulation of any scenario and writes its output and plot.
fn go<S: Scenario + Clone + Send + 'static>(
    a: &Args,
    spec: &accelsim::spec::Spec,
    stage: &OutputStage,
    rate: f64,
    g: f64,
    mut sim: Simulator<S>,
    temperature: Option<Temperature>,
) -> Result<()> {
    // A varying temperature is drawn in its own panel of the plot.
    let temp_profile = temperature
        .as_ref()
        .filter(|t| t.constant_value().is_none())
        .cloned();
    if let Some(t) = temperature {
        sim.set_temperature(t);
    }
    let unit = if a.units == "g" {
        AccelUnit::G
    } else {
        AccelUnit::Mps2
    };
    let total = sim.len();
    let format = output_format(a, spec, total)?;
    let progress = progress_bar(total, &a.output);
    let (plot_scale, y_unit) = plot_unit(stage.stage(), unit);
    let show_truth = stage.stage() == Stage::Acceleration && a.scenario.is_some();
    let mut recorder = a.plot.as_ref().map(|_| TraceRecorder::new(total, rate));
    let want_truth = a.truth || (show_truth && recorder.is_some());
    let threads = crate::limits::effective_threads(crate::limits::threads(a.threads));
    // Writing a file costs much time per sample in the kernel (the copy into the page
    // cache): then the writing gets a thread of its own. On two cores the whole
    // simulation runs on the other (a drawing thread beside it would make three threads
    // on two cores, and its draws would cross between them); with more, the noise and
    // the sensor equation also go ahead on a third (docs/BENCHMARKS.md has each split
    // measured).
    let to_file = a.output != "-" && std::fs::metadata(&a.output).map_or(true, |m| m.is_file());
    let split = match a.split.as_deref() {
        Some(s) => s,
        None if to_file && threads == 2 => "writer",
        None if to_file => "model+writer",
        None => "noise",
    };
    let work = if split.starts_with("model") {
        Some(AheadWork::Model)
    } else if split.starts_with("noise") {
        Some(AheadWork::Noise)
    } else {
        None
    };
    let writer_thread = split.ends_with("writer");
    let axes = spec.axes;
    let mut pump = |w: &mut dyn Write| -> Result<()> {
        let (suffix, scale) = match stage.stage() {
            Stage::Acceleration => (unit.suffix(), unit.from_mps2()),
            st => (st.suffix(), 1.0),
        };
        let writer = if a.truth {
            SampleWriter::with_truth(w, format, axes, suffix, scale, unit, rate, total)?
        } else {
            SampleWriter::with_unit(w, format, axes, suffix, scale, rate, total)?
        };
        let mut writer = writer.digits(a.digits)?;
        let consume = |b: &Batch| -> Result<()> {
            // `truth` is kept only when wanted (empty otherwise, and then never read).
            let y = &b.y[..b.n];
            let truth: &[[f64; 3]] = if want_truth { &b.truth[..b.n] } else { &[] };
            if let Some(rec) = recorder.as_mut() {
                for (k, v) in y.iter().enumerate() {
                    let t = (b.first + k as u64) as f64 / rate;
                    let tr = show_truth.then(|| truth[k].map(|v| v * plot_scale));
                    let temp = temp_profile.as_ref().map(|p| p.at(t));
                    rec.push(v.map(|v| v * plot_scale), tr, temp);
                }
            }
            if a.truth {
                writer.write_with_truth(y, truth)?;
            } else {
                writer.write(y)?;
            }
            progress.inc(b.n as u64);
            Ok(())
        };
        let produce = |sim: &mut Simulator<S>, b: &mut Batch| produce(sim, stage, want_truth, b);
        pipeline(
            &mut sim,
            threads,
            produce,
            consume,
            want_truth,
            (work, writer_thread),
        )?;
        writer.finish()?;
        Ok(())
    };
    let mut outs = Outputs::new();
    if a.output == "-" {
        let stdout = io::stdout();
        let mut lock = io::BufWriter::with_capacity(WRITE_BUFFER, stdout.lock());
        // [outputs] A closed pipe ends quietly, another write error with status 1.
        crate::outputs::stdout_result(pump(&mut lock).and_then(|_| Ok(lock.flush()?)))?;
    } else {
        // [outputs] Staged, put in place with the plot at the end.
        let path = PathBuf::from(&a.output);
        let mut file = Outputs::open(&path)?;
        pump(&mut file).map_err(|e| crate::outputs::write_failed(&path, e))?;
        progress.finish_and_clear();
        outs.add(
            file,
            format!(
                "wrote {total} sample{} of {} to {} (site {}, {} gravity: g = {g:.6} m/s²)",
                if total == 1 { "" } else { "s" },
                spec.name,
                path.display(),
                a.site,
                a.gravity_model.name()
            ),
        );
    }

    if let (Some(path), Some(rec)) = (&a.plot, recorder) {
        let what = PlotWhat {
            show_truth,
            y_unit,
            unit,
            temperature: temp_profile.is_some(),
        };
        let bytes = plot_run(a, spec, path, rec, rate, g, total, &what)?;
        outs.put(path, &bytes, format!("plotted to {}", path.display()))?;
    }
    outs.commit()
}

/// One chunk of the run on its way from the simulation to the writer: samples
/// `first … first + n − 1` at the output stage, and their true specific force (m/s²) when
/// the output or the plot shows it.
struct Batch {
    first: u64,
    n: usize,
    y: Vec<[f64; 3]>,
    truth: Vec<[f64; 3]>,
}

impl Batch {
    fn new(want_truth: bool) -> Batch {
        Batch {
            first: 0,
            n: 0,
            y: vec![[0.0; 3]; CHUNK],
            truth: vec![[0.0; 3]; if want_truth { CHUNK } else { 0 }],
        }
    }
}

/// Fills `b` with the next chunk of the run (false at its end): the samples, their truth
/// when wanted, then the output stage's conversion.
fn produce<S: Scenario>(
    sim: &mut Simulator<S>,
    stage: &OutputStage,
    want_truth: bool,
    b: &mut Batch,
) -> bool {
    b.first = sim.position();
    b.n = sim.fill(&mut b.y);
    if b.n == 0 {
        return false;
    }
    if want_truth {
        for (k, t) in b.truth[..b.n].iter_mut().enumerate() {
            let f = sim
                .scenario()
                .specific_force_mps2(sim.time_s(b.first + k as u64));
            *t = [f[0], f[1], f[2]];
        }
    }
    stage.convert_block(&mut b.y[..b.n]);
    true
}

/// Runs `produce` until the run ends and hands each chunk, in order, to `consume`.
///
/// With one thread, everything in turn on this one. With more, the random numbers (and, per
/// `work`, the sensor equation) are computed ahead on a second thread
/// ([`Simulator::draw_ahead`]); with `writer_thread` also the rest of the simulation runs
/// on a thread of its own while this one writes: the chunks pass through a queue of
/// [`PIPELINE_DEPTH`] buffers, in order. The output is
/// the same bytes at any thread count (each chunk is computed by the same code from the
/// same state; only where it runs changes). A failed `consume` (a full disk, a closed
/// pipe) stops the simulation at its next chunk.
fn pipeline<S: Scenario + Clone + Send + 'static>(
    sim: &mut Simulator<S>,
    threads: usize,
    mut produce: impl FnMut(&mut Simulator<S>, &mut Batch) -> bool + Send,
    mut consume: impl FnMut(&Batch) -> Result<()>,
    want_truth: bool,
    (work, writer_thread): (Option<AheadWork>, bool),
) -> Result<()> {
    if let Some(work) = work {
        sim.draw_ahead(threads, work);
    }
    if threads <= 1 || !writer_thread {
        let mut b = Batch::new(want_truth);
        while produce(sim, &mut b) {
            consume(&b)?;
        }
        return Ok(());
    }
    std::thread::scope(|s| {
        let (full_tx, full_rx) = std::sync::mpsc::sync_channel::<Batch>(PIPELINE_DEPTH);
        let (empty_tx, empty_rx) = std::sync::mpsc::channel::<Batch>();
        for _ in 0..PIPELINE_DEPTH + 1 {
            empty_tx
                .send(Batch::new(want_truth))
                .expect("receiver alive");
        }
        s.spawn(move || {
            // Ends when the run ends (dropping `full_tx` ends the loop below) or when the
            // writer has stopped (its channels are gone).
            while let Ok(mut b) = recv_polling(&empty_rx) {
                if !produce(sim, &mut b) || full_tx.send(b).is_err() {
                    break;
                }
            }
        });
        while let Ok(b) = recv_polling(&full_rx) {
            consume(&b)?;
            // The simulation may have finished and gone: nothing to give back to.
            let _ = empty_tx.send(b);
        }
        Ok(())
    })
}

/// Chunks in flight between the simulation thread and the writer.
const PIPELINE_DEPTH: usize = 2;

/// The output format (from --format or the file name), after refusing NPY to a terminal,
/// runs past the time limit and files no disk could hold, unless --force (before writing
/// a byte; split them instead).
fn output_format(a: &Args, spec: &accelsim::spec::Spec, total: u64) -> Result<Format> {
    let format = match a.format.as_deref() {
        Some("npy") => Format::Npy,
        Some(_) => Format::Csv,
        None if a.output == "-" => Format::Csv,
        None => Format::from_path(std::path::Path::new(&a.output)),
    };
    // A name that says the other format would mislead whoever opens the file.
    let ext = std::path::Path::new(&a.output)
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let named = match ext.as_deref() {
        Some("csv") => Some(Format::Csv),
        Some("npy") => Some(Format::Npy),
        _ => None,
    };
    if let (Some(f), Some(named)) = (a.format.as_deref(), named) {
        if named != format {
            bail!(
                "-o {} --format {f}: the name says {}; name the file .{f} or drop --format",
                a.output,
                if named == Format::Npy { "NPY" } else { "CSV" }
            );
        }
    }
    if format == Format::Npy && a.digits.is_some() {
        bail!(
            "--digits has no effect on NPY output (float64 is exact): drop --digits or write CSV"
        );
    }
    if a.output == "-" && format == Format::Npy && is_terminal_stdout() {
        bail!("refusing to write binary NPY to a terminal: give -o FILE.npy or pipe the output");
    }

    let bytes_per_row = match format {
        Format::Npy => 8.0 * (1 + spec.axes.count()) as f64,
        Format::Csv => 22.0 * (1 + spec.axes.count()) as f64,
    };
    let estimate = total as f64 * bytes_per_row;
    // [limits] Estimated time first, then the file size.
    crate::limits::check_work(
        "simulate",
        total as f64,
        1,
        0.0,
        a.force,
        "--rate or --duration",
    )?;
    if a.output != "-" && estimate > MAX_FILE_BYTES && !a.force {
        bail!(
            "{} samples would make a file of about {:.1} TB: more than the {:.0} TB this tool writes in one go without --force; lower --rate or --duration, or split the run",
            total,
            estimate / 1e12,
            MAX_FILE_BYTES / 1e12
        );
    }
    Ok(format)
}

/// What the plot of a run shows.
struct PlotWhat {
    show_truth: bool,
    y_unit: &'static str,
    unit: AccelUnit,
    temperature: bool,
}

/// Draws the recorded run: PNG or SVG bytes by `path`'s extension (nothing is written).
#[allow(clippy::too_many_arguments)]
fn plot_run(
    a: &Args,
    spec: &accelsim::spec::Spec,
    path: &std::path::Path,
    mut rec: TraceRecorder,
    rate: f64,
    g: f64,
    total: u64,
    w: &PlotWhat,
) -> Result<Vec<u8>> {
    rec.finish();
    let what = match &a.scenario {
        Some(p) => format!(
            "scenario {}",
            p.file_name()
                .map_or(String::new(), |n| n.to_string_lossy().into_owned())
        ),
        None => format!("still at roll,pitch,yaw = {}°", a.orientation),
    };
    let fig = TraceFigure {
        title: format!(
            "{} ({} instance), {what}, {} Hz, g = {:.4} m/s², {} s",
            spec.name,
            a.instance,
            rate,
            g,
            total as f64 / rate
        ),
        part: &spec.name,
        axes: spec
            .axes
            .iter()
            .map(|ax| (ax as usize, ax.letter()))
            .collect(),
        y_unit: w.y_unit,
        truth: w.show_truth,
        error_unit: if w.unit == AccelUnit::G {
            (1e3, "mg")
        } else {
            (1.0, "m/s²")
        },
        temperature: w.temperature,
    };
    plot::draw_trace(path, &fig, &rec)
}

/// Factor from the simulator's samples to the plotted unit, and the y-axis label.
fn plot_unit(stage: Stage, unit: AccelUnit) -> (f64, &'static str) {
    match stage {
        Stage::Acceleration => (
            unit.from_mps2(),
            if unit == AccelUnit::G {
                "specific force (g)"
            } else {
                "specific force (m/s²)"
            },
        ),
        Stage::Volts { .. } => (1.0, "output (V)"),
        Stage::Counts { .. } => (1.0, "ADC counts"),
        Stage::Codes => (1.0, "register code (LSB)"),
    }
}

fn is_terminal_stdout() -> bool {
    use std::io::IsTerminal;
    io::stdout().is_terminal()
}

/// Applies the command-line overrides of noise terms and the filter capacitor.
fn apply_overrides(a: &Args, p: &mut accelsim::model::params::Params) -> Result<()> {
    let axes: Vec<usize> = p.axes.iter().map(|x| x as usize).collect();
    if let Some(w) = &a.white {
        let nu = quantity(w, Dimension::NoiseDensity, "ug/rtHz", "--white")?;
        if nu < 0.0 {
            bail!("--white {w}: a noise density must not be negative");
        }
        for &i in &axes {
            p.noise_density_mps2_per_rthz[i] = nu;
        }
    }
    if a.two_sided {
        for &i in &axes {
            p.noise_density_mps2_per_rthz[i] *= std::f64::consts::SQRT_2;
        }
    }
    let nonneg = |text: &str, dim: Dimension, unit: &str, flag: &str| -> Result<f64> {
        let x = quantity(text, dim, unit, flag)?;
        if x < 0.0 {
            bail!("{flag} {text}: must not be negative");
        }
        Ok(x)
    };
    if let Some(b) = &a.bias_instability {
        let x = nonneg(b, Dimension::Acceleration, "ug", "--bias-instability")?;
        for &i in &axes {
            p.slow_noise[i].instability_floor_mps2 = x;
        }
    }
    if let Some(band) = &a.instability_band {
        let (lo, hi) = band.split_once("..").ok_or_else(|| {
            anyhow::anyhow!("--instability-band {band}: write MIN..MAX, e.g. 1s..1000s")
        })?;
        let lo = quantity(lo, Dimension::Time, "s", "--instability-band")?;
        let hi = quantity(hi, Dimension::Time, "s", "--instability-band")?;
        if !(lo > 0.0 && hi >= 10.0 * lo) {
            bail!("--instability-band {band}: need MAX ≥ 10·MIN > 0");
        }
        for &i in &axes {
            p.slow_noise[i].instability_band_s = (lo, hi);
        }
    }
    if let Some(k) = &a.random_walk {
        let x = nonneg(k, Dimension::RandomWalk, "ug*rtHz", "--random-walk")?;
        for &i in &axes {
            p.slow_noise[i].random_walk_mps2_rthz = x;
        }
    }
    if let Some(gm) = &a.gauss_markov {
        let (s, t) = gm.split_once(',').ok_or_else(|| {
            anyhow::anyhow!("--gauss-markov {gm}: write SIGMA,TAU, e.g. 50ug,100s")
        })?;
        let s = nonneg(s, Dimension::Acceleration, "ug", "--gauss-markov")?;
        let t = quantity(t, Dimension::Time, "s", "--gauss-markov")?;
        if t <= 0.0 {
            bail!("--gauss-markov {gm}: the correlation time must be positive");
        }
        for &i in &axes {
            p.slow_noise[i].gauss_markov = (s, t);
        }
    }
    if let Some(b) = &a.turn_on_bias {
        let x = nonneg(b, Dimension::Acceleration, "mg", "--turn-on-bias")?;
        for &i in &axes {
            p.turn_on_bias_mps2[i] = x;
        }
    }
    if let Some(c) = &a.capacitor {
        let cap = quantity(c, Dimension::Capacitance, "uF", "--capacitor")?;
        if cap <= 0.0 {
            bail!("--capacitor {c}: must be positive");
        }
        match p.analog.as_mut() {
            Some(an) if an.filter_resistor_ohm.is_some() => an.filter_capacitor_f = Some(cap),
            _ => bail!(
                "--capacitor: {} has no internal filter resistor to form an RC filter",
                p.name
            ),
        }
    }
    Ok(())
}

/// `25degC`, `ramp:25degC..85degC/600s` or a CSV file.
fn temperature(text: &str) -> Result<Temperature> {
    if let Some(r) = text.strip_prefix("ramp:") {
        let (range, dur) = r
            .split_once('/')
            .ok_or_else(|| anyhow::anyhow!("--temperature {text}: write ramp:START..END/DURATION, e.g. ramp:25degC..85degC/600s"))?;
        let (a, b) = range.split_once("..").ok_or_else(|| {
            anyhow::anyhow!("--temperature {text}: write ramp:START..END/DURATION")
        })?;
        let start_c = quantity(a, Dimension::Temperature, "degC", "--temperature")?;
        let end_c = quantity(b, Dimension::Temperature, "degC", "--temperature")?;
        let duration_s = quantity(dur, Dimension::Time, "s", "--temperature")?;
        if !(duration_s.is_finite() && duration_s > 0.0) {
            bail!("--temperature {text}: the ramp duration must be positive and finite");
        }
        for c in [start_c, end_c] {
            if !(MIN_TEMPERATURE_C..=MAX_TEMPERATURE_C).contains(&c) {
                bail!("--temperature {text}: {c} °C is outside {MIN_TEMPERATURE_C} … {MAX_TEMPERATURE_C} °C");
            }
        }
        return Ok(Temperature::Ramp {
            start_c,
            end_c,
            duration_s,
        });
    }
    let path = std::path::Path::new(text);
    if path.exists() || text.ends_with(".csv") {
        let body = accelsim::files::read_to_string_capped(path, accelsim::files::TEMPERATURE_LIMIT)
            .with_context(|| format!("cannot read temperature file {text}"))?;
        return Ok(Temperature::from_csv(&body, text)?);
    }
    let c = quantity(text, Dimension::Temperature, "degC", "--temperature")?;
    if !(MIN_TEMPERATURE_C..=MAX_TEMPERATURE_C).contains(&c) {
        bail!("--temperature {text}: outside {MIN_TEMPERATURE_C} … {MAX_TEMPERATURE_C} °C");
    }
    Ok(Temperature::Constant(c))
}

/// The output stage from --stage, --supply, --adc-bits, --vref.
fn stage(a: &Args, p: &accelsim::model::params::Params) -> Result<OutputStage> {
    let supply = || -> Result<f64> {
        match &a.supply {
            Some(s) => quantity(s, Dimension::Voltage, "V", "--supply"),
            None => p
                .analog
                .as_ref()
                .map(|an| an.reference_supply_v)
                .ok_or_else(|| {
                    anyhow::anyhow!("--stage {}: {} has no analog output", a.stage, p.name)
                }),
        }
    };
    let st = match a.stage.as_str() {
        "accel" => Stage::Acceleration,
        "volts" => Stage::Volts {
            supply_v: supply()?,
        },
        "counts" => {
            let supply_v = supply()?;
            let vref_v = match &a.vref {
                Some(v) => quantity(v, Dimension::Voltage, "V", "--vref")?,
                None => supply_v,
            };
            Stage::Counts {
                supply_v,
                adc: Adc {
                    bits: a.adc_bits.unwrap_or(12),
                    vref_v,
                },
            }
        }
        _ => Stage::Codes,
    };
    OutputStage::new(p, st).map_err(|e| {
        use accelsim::model::decode::DecodeError;
        use accelsim::signal::chain::StageError;
        let flag = match &e {
            StageError::Supply { .. } => "--supply",
            StageError::Adc(DecodeError::Bits(_)) => "--adc-bits",
            StageError::Adc(DecodeError::Reference(_)) => "--vref",
            _ => "--stage",
        };
        anyhow::anyhow!("{flag}: {e}")
    })
}
