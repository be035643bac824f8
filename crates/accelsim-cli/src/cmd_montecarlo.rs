//! `accelsim montecarlo` and `accelsim compare`: part-to-part Monte Carlo and selection.

use std::path::PathBuf;

use accelsim::analysis::montecarlo::{run_members, McConfig, Metrics, Requirement};
use accelsim::analysis::montecarlo_report::{members_table, McStatistics, Ranking};
use accelsim::analysis::shard::{Shard, ShardFile, ShardPart};
use accelsim::model::params::{derive, Convention, MissingPolicy, Params};
use accelsim::model::part::Tolerance;
use accelsim::signal::sim::Chain;
use accelsim::spec::units::{Dimension, STANDARD_GRAVITY_MPS2 as G0};
use accelsim::world::gravity::{gravity_mps2, GravityModel};
use accelsim::world::motion::Motion;
use accelsim::world::scenario::Still;
use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};

use crate::args::{load_spec, orientation, quantity, site};
use crate::plot;

/// Settings shared by `montecarlo` and `compare`.
#[derive(clap::Args)]
pub struct RunArgs {
    /// Number of part instances (Monte Carlo members) per part.
    #[arg(short = 'n', long, default_value_t = 1000, allow_hyphen_values = true)]
    pub(crate) members: usize,
    /// Master seed (instances and noise).
    #[arg(long, default_value_t = 1, allow_hyphen_values = true)]
    pub(crate) seed: u64,
    /// How datasheet bounds are read: normal (bound = 3σ) or uniform.
    #[arg(long, default_value = "normal", value_parser = crate::args::tolerance)]
    pub(crate) tolerance: Tolerance,
    /// Motion scenario file (default: still at --orientation).
    #[arg(long, allow_hyphen_values = true)]
    pub(crate) scenario: Option<PathBuf>,
    /// Orientation ROLL,PITCH,YAW in degrees when no scenario is given.
    #[arg(long, default_value = "0,0,0", allow_hyphen_values = true)]
    pub(crate) orientation: String,
    /// Site: kyiv or LAT,LON[,HEIGHT].
    #[arg(long, default_value = "kyiv", allow_hyphen_values = true)]
    pub(crate) site: String,
    /// Duration of each run [default: the scenario's, or 60s].
    #[arg(long, allow_hyphen_values = true)]
    pub(crate) duration: Option<String>,
    /// Sample rate [default: 100Hz]. A digital part with an output-data-rate table runs at
    /// one of its ODRs: in `montecarlo` an explicit --rate must be one (refused with the
    /// list), the default takes the lowest ODR ≥ 100 Hz; in `compare` each such part runs
    /// at its lowest ODR ≥ --rate.
    #[arg(long, allow_hyphen_values = true)]
    pub(crate) rate: Option<String>,
    /// Output data rate of a digital part (one of its ODRs); in `compare`, applied to every
    /// digital part with an ODR table (each must have it).
    #[arg(long, allow_hyphen_values = true)]
    pub(crate) odr: Option<String>,
    /// An anti-alias filter ORDER,CORNER (e.g. 4,200Hz) after an analog part's output, in
    /// front of the ADC; in `compare`, applied to the analog parts only.
    #[arg(long, allow_hyphen_values = true)]
    pub(crate) anti_alias: Option<String>,
    /// The paper's ideal sensor (no filter, temperature, slow noise, turn-on bias, saturation).
    #[arg(long)]
    pub(crate) ideal: bool,
    /// Worker threads (default: all cores; at most 4 × the cores); results are identical
    /// for any number.
    #[arg(long, allow_hyphen_values = true)]
    pub(crate) threads: Option<usize>,
    /// Figures a spec lacks (or gives as typical only): zero (perfect there, said per
    /// part) or conservative (the class figure, docs/MODEL.md).
    #[arg(long, default_value = "zero", value_parser = crate::args::missing)]
    pub(crate) missing: MissingPolicy,
    /// Run even when the estimated time or memory passes the limits (docs/RELIABILITY.md).
    #[arg(long)]
    pub(crate) force: bool,
    /// Check every argument and output path, print the planned work (parts, members,
    /// samples, estimated time against the limits) and exit without simulating.
    #[arg(long)]
    pub(crate) dry_run: bool,
    /// Run only shard I of N (1 ≤ I ≤ N) of the members: members ⌊n·(I−1)/N⌋ … ⌊n·I/N⌋ − 1,
    /// each the same bits as in the whole run, written with -o FILE as a shard file;
    /// `accelsim merge` of all N gives the run's members and statistics (docs/SCALING.md).
    #[arg(long, allow_hyphen_values = true)]
    pub(crate) shard: Option<String>,
}

/// Cost of one sample of a navigation member (calibration tumble, alignment and strapdown
/// mission) relative to a sample of the plain Monte Carlo: about twice (≈ 70 against
/// ≈ 35 ns per sample on one thread: 334 s of CPU for 12 × 1000 × 3.8·10⁵ samples, and
/// docs/BENCHMARKS.md's 6·10⁷ Monte Carlo samples in ≈ 2 s).
pub(crate) const NAV_SAMPLE_COST: f64 = 2.0;

/// The work of a run: checked against the limits before it starts (crate::limits), and
/// printed by `--dry-run`.
pub(crate) struct Work {
    /// The parts that would be simulated.
    pub(crate) parts: Vec<String>,
    /// Member runs per part (with --budget, the members times the one-at-a-time runs).
    pub(crate) member_runs: usize,
    /// Samples per member run (calibration, alignment, mission), one figure per part:
    /// each part runs at its own rate.
    pub(crate) samples_per_run: Vec<f64>,
    /// Cost of a sample relative to the plain Monte Carlo's (1, or [`NAV_SAMPLE_COST`]).
    pub(crate) cost: f64,
    /// Bytes of results held per member run.
    pub(crate) held_per_run: f64,
}

impl Work {
    /// The plain Monte Carlo of `parts`, each with its own run settings (its own rate).
    pub(crate) fn monte_carlo(parts: &[(String, McConfig)]) -> Work {
        Work {
            parts: parts.iter().map(|p| p.0.clone()).collect(),
            member_runs: parts.first().map_or(0, |p| p.1.members),
            samples_per_run: parts
                .iter()
                .map(|p| (p.1.duration_s * p.1.rate_hz).ceil())
                .collect(),
            cost: 1.0,
            held_per_run: std::mem::size_of::<Metrics>() as f64,
        }
    }

    fn samples(&self) -> f64 {
        self.member_runs as f64 * self.samples_per_run.iter().sum::<f64>()
    }

    /// [limits] Refuses the run past the time or memory limit unless --force.
    pub(crate) fn check(&self, r: &RunArgs, command: &str) -> Result<()> {
        crate::limits::check_work(
            command,
            self.samples() * self.cost,
            crate::limits::effective_threads(r.threads),
            self.parts.len() as f64 * self.member_runs as f64 * self.held_per_run,
            r.force,
            "-n, --duration or --rate",
        )
    }

    /// `--dry-run`: prints the plan and the limits' estimate, then refuses (status 2) as the
    /// run itself would when it passes the limits.
    pub(crate) fn dry_run(&self, r: &RunArgs, command: &str) -> Result<()> {
        let threads = crate::limits::effective_threads(r.threads);
        let samples = self.samples();
        outln!("dry run: nothing simulated");
        outln!("parts ({}): {}", self.parts.len(), self.parts.join(", "));
        // One figure when every part runs at the same rate, else one per part in order.
        let per_run = match self.samples_per_run.first() {
            Some(&x) if self.samples_per_run.iter().all(|&y| y == x) => format!("{x:.0}"),
            _ => self
                .samples_per_run
                .iter()
                .map(|x| format!("{x:.0}"))
                .collect::<Vec<_>>()
                .join(", "),
        };
        outln!(
            "member runs per part: {}; samples per run: {per_run}; samples in all: {samples:.3e}",
            self.member_runs
        );
        outln!(
            "estimated time: at most about {} on {threads} thread{} (the limits' estimate: {:.0} M samples/s per thread{}; it errs long)",
            crate::limits::human_time(crate::limits::estimate_seconds(
                samples * self.cost,
                threads
            )),
            if threads == 1 { "" } else { "s" },
            crate::limits::SAMPLES_PER_SECOND_PER_THREAD / 1e6,
            if self.cost != 1.0 {
                format!(", a navigation sample counted {} times", self.cost)
            } else {
                String::new()
            }
        );
        crate::outputs::stdout_flush();
        self.check(r, command)
    }
}

#[derive(Clone)]
pub(crate) enum Drive {
    Still(Still),
    Motion(Motion),
}

pub(crate) struct Setup {
    pub(crate) drive: Drive,
    pub(crate) cfg: McConfig,
}

pub(crate) fn setup(r: &RunArgs) -> Result<Setup> {
    if r.members == 0 {
        bail!("-n/--members must be at least 1");
    }
    let s = site(&r.site)?;
    let g = gravity_mps2(GravityModel::Paper, s.lat_deg, s.height_m)?;
    let motion = match &r.scenario {
        Some(p) => Some(crate::args::load_scenario(p, g)?),
        None => None,
    };
    let duration = match (&r.duration, &motion) {
        (Some(d), _) => quantity(d, Dimension::Time, "s", "--duration")?,
        (None, Some(m)) => m.duration_s(),
        (None, None) => 60.0,
    };
    let rate = match &r.rate {
        Some(t) => quantity(t, Dimension::Frequency, "Hz", "--rate")?,
        None => 100.0,
    };
    crate::args::check_samples(duration, rate, r.duration.as_deref())?;
    if r.ideal && r.anti_alias.is_some() {
        bail!("--anti-alias has no effect with --ideal: drop --ideal (or the option)");
    }
    let chain = if r.ideal {
        Chain::default()
    } else {
        Chain::full()
    };
    let cfg = McConfig {
        members: r.members,
        seed: r.seed,
        tolerance: r.tolerance,
        rate_hz: rate,
        duration_s: duration,
        white_noise: true,
        chain,
    };
    let drive = match motion {
        Some(m) => Drive::Motion(m),
        None => Drive::Still(Still::new(orientation(&r.orientation)?, g)),
    };
    if let Some(t) = r.threads {
        if t == 0 {
            bail!("--threads must be at least 1");
        }
    }
    Ok(Setup { drive, cfg })
}

fn simulate(
    params: &Params,
    s: &Setup,
    threads: Option<usize>,
    label: &str,
    range: std::ops::Range<usize>,
) -> Result<Vec<Metrics>> {
    let pb = ProgressBar::new(range.len() as u64);
    pb.set_style(
        ProgressStyle::with_template("{prefix:>12} {bar:40} {pos}/{len} parts, eta {eta}")
            .expect("template"),
    );
    pb.set_prefix(label.to_string());
    let progress = |d: usize| pb.set_position(d as u64);
    let go = || match &s.drive {
        Drive::Still(st) => run_members(params, st, &s.cfg, range.clone(), &progress),
        Drive::Motion(m) => run_members(params, m, &s.cfg, range.clone(), &progress),
    };
    let out = match threads {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .context("thread pool")?
            .install(go),
        None => go(),
    }?;
    pb.finish_and_clear();
    Ok(out)
}

/// Run N instances of a part through a scenario: statistics per error term and per output.
///
/// Each instance draws every error within its datasheet tolerance (bounds as ±3σ, or
/// uniform) on its own stream; results are bit-identical at any thread count. Prints
/// mean, σ, 5th/95th percentiles of the biases, scale errors, tilt (levelling) error,
/// velocity and position drift after the run, and output noise; writes one CSV row per
/// part (-o) and histograms (--plot, .png or .svg).
#[derive(clap::Args)]
pub struct Args {
    /// Built-in part name or spec file.
    part: String,
    #[command(flatten)]
    run: RunArgs,
    /// CSV of every member's metrics.
    #[arg(short, long, allow_hyphen_values = true)]
    output: Option<PathBuf>,
    /// Histograms (.png or .svg).
    #[arg(long, allow_hyphen_values = true)]
    plot: Option<PathBuf>,
    /// Print the statistics as JSON (the library's `McStatistics`) instead of text.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    nav: crate::cmd_navigation::NavArgs,
}

/// `--shard I/N` checked: the shard, and that its file is given (-o) and no plot asked
/// for (plots and statistics come from `accelsim merge`). `None`: the whole run.
fn shard_of(
    r: &RunArgs,
    output: Option<&PathBuf>,
    plot: Option<&PathBuf>,
) -> Result<Option<Shard>> {
    let Some(text) = &r.shard else {
        return Ok(None);
    };
    let shard = Shard::parse(text).map_err(|e| anyhow::anyhow!("--shard: {e}"))?;
    if output.is_none() {
        bail!("--shard {text} writes a shard file: give -o FILE.csv (then `accelsim merge` the N shards)");
    }
    if plot.is_some() {
        bail!("--plot is not made per shard: merge the shards (`accelsim merge`) and plot the whole run");
    }
    Ok(Some(shard))
}

/// The settings of a run that its shard file records beyond [`McConfig`] (see
/// `accelsim::analysis::shard::run_options`): orientation, site, scenario digest, the
/// missing-figure policy and each part's derived parameters.
fn shard_options(r: &RunArgs, parts: &[(&str, &Params)]) -> Result<Vec<(String, String)>> {
    let s = site(&r.site)?;
    let scenario = match &r.scenario {
        Some(p) => Some(
            accelsim::files::read_to_string_capped(p, accelsim::files::SCENARIO_LIMIT)
                .with_context(|| format!("cannot read scenario file {}", p.display()))?,
        ),
        None => None,
    };
    let still = match &r.scenario {
        Some(_) => None,
        None => {
            let o = orientation(&r.orientation)?;
            Some([o.roll_deg, o.pitch_deg, o.yaw_deg])
        }
    };
    let missing = match r.missing {
        MissingPolicy::Zero => "zero",
        MissingPolicy::Conservative => "conservative",
    };
    Ok(accelsim::analysis::shard::run_options(
        still,
        [s.lat_deg, s.lon_deg, s.height_m],
        scenario.as_deref(),
        missing,
        parts,
    ))
}

/// Writes a shard file (through [`crate::outputs::Outputs`]: whole or not at all).
fn write_shard(path: &std::path::Path, file: &ShardFile) -> Result<()> {
    let mut outs = crate::outputs::Outputs::new();
    let range = file.shard.members(file.cfg.members);
    // An empty shard (more shards than members) holds no member: say so, not "0…0".
    let held = if range.is_empty() {
        format!(
            "no members: {} shards of {} members leave it empty",
            file.shard.count, file.cfg.members
        )
    } else {
        format!(
            "members {}…{} of {}",
            range.start,
            range.end - 1,
            file.cfg.members
        )
    };
    outs.put(
        path,
        file.to_text().as_bytes(),
        format!(
            "wrote shard {} ({held}) to {}; `accelsim merge` all {} shards for the run's report",
            file.shard,
            path.display(),
            file.shard.count
        ),
    )?;
    outs.commit()
}

/// The part's parameters at its output data rate (and with the anti-alias filter) and the
/// run settings at that rate. `rate_is_minimum`: `compare`'s rule (each part at its lowest
/// ODR ≥ --rate) rather than `montecarlo`'s (an explicit --rate must be an ODR).
pub(crate) fn part_at_rate(
    spec: &accelsim::spec::Spec,
    r: &RunArgs,
    s: &Setup,
    rate_is_minimum: bool,
) -> Result<(Params, McConfig)> {
    let params = derive(spec, Convention::Datasheet);
    let explicit = r.rate.is_some() && !rate_is_minimum;
    let odr = if params.odr.is_empty() && rate_is_minimum {
        None
    } else {
        r.odr.as_deref()
    };
    let (mut params, rate, note) = crate::args::at_odr(&params, s.cfg.rate_hz, explicit, odr)?;
    if let Some(n) = note {
        eprintln!("{}: {n}", spec.name);
    }
    if let Some(aa) = &r.anti_alias {
        if !(rate_is_minimum && spec.output == accelsim::spec::OutputKind::Digital) {
            params.anti_alias = Some(crate::args::anti_alias(aa, spec)?);
        }
    }
    let mut cfg = s.cfg;
    cfg.rate_hz = rate;
    Ok((params, cfg))
}

pub fn run(a: Args) -> Result<()> {
    // [outputs] Every output checked (and against the inputs) before any work.
    let mut plan = crate::outputs::Plan::new();
    plan.input("PART", std::path::Path::new(&a.part));
    if let Some(p) = &a.run.scenario {
        plan.input("--scenario", p);
    }
    if a.nav.wanted(false) {
        if a.output.is_some() || a.plot.is_some() {
            bail!("-o and --plot are for the uncalibrated statistics; with navigation requirements or --calibrate use --json");
        }
        if a.run.shard.is_some() {
            bail!("--shard splits the plain Monte Carlo; with navigation requirements or --calibrate run the whole campaign in one go");
        }
        return crate::cmd_navigation::montecarlo(&a.part, &a.run, &a.nav, a.json);
    }
    if let Some(p) = &a.output {
        plan.output("-o", p, &["csv"])?;
    }
    if let Some(p) = &a.plot {
        plan.output("--plot", p, &["png", "svg"])?;
    }
    let shard = shard_of(&a.run, a.output.as_ref(), a.plot.as_ref())?;
    let spec = load_spec(&a.part)?;
    let mut s = setup(&a.run)?;
    let (mut params, cfg) = part_at_rate(&spec, &a.run, &s, false)?;
    s.cfg = cfg;
    let missing = params.apply_missing(a.run.missing);
    let range = shard.unwrap_or(Shard::WHOLE).members(s.cfg.members);
    let mut planned = s.cfg;
    planned.members = range.len();
    let work = Work::monte_carlo(&[(spec.name.clone(), planned)]);
    if a.run.dry_run {
        return work.dry_run(&a.run, "montecarlo");
    }
    work.check(&a.run, "montecarlo")?;
    let t0 = std::time::Instant::now();
    let m = simulate(
        &params,
        &s,
        crate::limits::threads(a.run.threads),
        &spec.name,
        range,
    )?;
    let secs = t0.elapsed().as_secs_f64();
    let note = crate::args::missing_note(&spec.name, a.run.missing, &missing);
    if let (Some(shard), Some(path)) = (shard, &a.output) {
        let file = ShardFile {
            command: "montecarlo".into(),
            shard,
            cfg: s.cfg,
            drive: drive_name(&a.run).into(),
            options: shard_options(&a.run, &[(&spec.name, &params)])?,
            requirements: Vec::new(),
            notes: note.into_iter().collect(),
            elapsed_s: secs,
            parts: vec![ShardPart {
                name: spec.name.clone(),
                axes: spec.axes,
                rate_hz: s.cfg.rate_hz,
                members: m,
            }],
        };
        return write_shard(path, &file);
    }
    let mut stats = McStatistics::new(&spec.name, spec.axes, &m, &s.cfg, secs);
    stats.missing_note = note;
    let out = if a.json {
        serde_json::to_string_pretty(&stats)? + "\n"
    } else {
        stats.to_text()
    };
    // [outputs] Staged, the report printed, then put in place together.
    let mut outs = crate::outputs::Outputs::new();
    if let Some(path) = &a.output {
        outs.put(
            path,
            members_table(&m).to_csv().as_bytes(),
            format!("wrote {} rows to {}", m.len(), path.display()),
        )?;
    }
    if let Some(path) = &a.plot {
        let bytes = histograms(path, &spec, &s, &m)?;
        outs.put(path, &bytes, format!("plotted to {}", path.display()))?;
    }
    out!("{out}");
    crate::outputs::stdout_flush();
    outs.commit()
}

/// The histograms of a Monte Carlo run: first-axis bias, tilt error (when levelling),
/// velocity drift and output noise; PNG or SVG bytes by `path`'s extension.
fn histograms(
    path: &std::path::Path,
    spec: &accelsim::Spec,
    s: &Setup,
    m: &[Metrics],
) -> Result<Vec<u8>> {
    let tilt: Vec<f64> = m.iter().filter_map(|x| x.tilt_error_deg).collect();
    let vel: Vec<f64> = m.iter().map(|x| x.velocity_drift_mps).collect();
    let bx: Vec<f64> = m
        .iter()
        .map(|x| x.bias_mps2[spec.axes.iter().next().expect("axis") as usize] / G0 * 1e3)
        .collect();
    let noise: Vec<f64> = m.iter().map(|x| x.noise_mps2 / G0 * 1e3).collect();
    let mut panels = vec![
        plot::Histogram {
            title: "bias, first axis".into(),
            x_label: "bias (mg)".into(),
            values: &bx,
        },
        plot::Histogram {
            title: format!("velocity drift after {} s", s.cfg.duration_s),
            x_label: "velocity drift (m/s)".into(),
            values: &vel,
        },
        plot::Histogram {
            title: "output noise, noisiest axis".into(),
            x_label: "σ of output − truth (mg)".into(),
            values: &noise,
        },
    ];
    if !tilt.is_empty() {
        panels.insert(
            1,
            plot::Histogram {
                title: "levelling (tilt) error".into(),
                x_label: "tilt error (deg)".into(),
                values: &tilt,
            },
        );
    }
    plot::draw_histograms(
        path,
        &format!(
            "{}: {} parts (Monte Carlo over datasheet tolerances)",
            spec.name,
            m.len()
        ),
        &panels,
    )
}

/// Rank candidate parts by the probability that a part meets every requirement.
///
/// Each candidate's Monte Carlo (-n parts) runs through the scenario; a requirement is met
/// by a part when its metric is within the limit. Prints a ranked table (terminal,
/// Markdown, CSV or JSON) with P(all) and, per requirement, P(met) and the percentile that
/// matters for its limit (the 95th for "≤", the 5th for the saturation margin's "≥").
/// With navigation requirements (--position-error, --velocity-error, --tilt with
/// --heading-independent) or --calibrate, each part runs a strapdown mission instead
/// (docs/SELECTION.md) and the table is a decision table: P(meets all), the percentile
/// per requirement, and with --budget the dominant error terms.
/// Example: which parts level to 0.1° at Kyiv, and their velocity drift after 60 s:
/// `accelsim compare --all --tilt 0.1deg --velocity-drift 1m/s --duration 60s`.
#[derive(clap::Args)]
pub struct CompareArgs {
    /// Candidate parts (names or spec files); see --all.
    parts: Vec<String>,
    /// Every built-in part.
    #[arg(long)]
    all: bool,
    /// Levelling (tilt) error limit, e.g. 0.1deg.
    #[arg(long, allow_hyphen_values = true)]
    tilt: Option<String>,
    /// Velocity drift limit after the run, e.g. 1m/s.
    #[arg(long, allow_hyphen_values = true)]
    velocity_drift: Option<String>,
    /// Position drift limit after the run, e.g. 10m.
    #[arg(long, allow_hyphen_values = true)]
    position_drift: Option<String>,
    /// Output noise limit (σ over 0 … f_s/2), e.g. 2mg.
    #[arg(long, allow_hyphen_values = true)]
    noise: Option<String>,
    /// Required saturation margin as a fraction of the range, e.g. 0.2 (20 % headroom).
    #[arg(long, allow_hyphen_values = true)]
    saturation_margin: Option<f64>,
    #[command(flatten)]
    run: RunArgs,
    /// Output format: table, markdown, csv or json (the library's `Ranking`).
    #[arg(long, default_value = "table", value_parser = ["table", "markdown", "csv", "json"])]
    format: String,
    /// Ranking plot (.png or .svg): with navigation requirements, each requirement's
    /// percentile against its limit per part; otherwise a bar chart of P(meets all) per part.
    #[arg(long, allow_hyphen_values = true)]
    plot: Option<PathBuf>,
    /// With --shard I/N: the shard file (then `accelsim merge` the N shards).
    #[arg(short, long, allow_hyphen_values = true)]
    output: Option<PathBuf>,
    #[command(flatten)]
    nav: crate::cmd_navigation::NavArgs,
}

pub fn compare(a: CompareArgs) -> Result<()> {
    let mut names = a.parts.clone();
    if a.all {
        names.extend(accelsim::spec::catalog::names().map(String::from));
    }
    if names.is_empty() {
        bail!("give candidate parts (e.g. ADXL335 ADXL355) or --all");
    }
    if a.nav.wanted(a.tilt.is_some()) {
        if a.velocity_drift.is_some()
            || a.position_drift.is_some()
            || a.noise.is_some()
            || a.saturation_margin.is_some()
            || (a.tilt.is_some() && !a.nav.heading_independent)
        {
            bail!("navigation requirements and --calibrate (strapdown errors) cannot be mixed with --velocity-drift, --position-drift, --noise, --saturation-margin or a levelling --tilt in one run; run them as two comparisons");
        }
        if a.run.shard.is_some() || a.output.is_some() {
            bail!("--shard splits the plain comparison; with navigation requirements or --calibrate run the whole campaign in one go");
        }
        return crate::cmd_navigation::compare(
            &names,
            &a.run,
            &a.nav,
            a.tilt.as_deref(),
            &a.format,
            a.plot.as_ref(),
        );
    }
    let reqs = requirements(&a)?;
    // [outputs] The plot checked before any work.
    let mut plan = crate::outputs::Plan::new();
    for n in &names {
        plan.input("PART", std::path::Path::new(n));
    }
    if let Some(p) = &a.run.scenario {
        plan.input("--scenario", p);
    }
    if let Some(p) = &a.plot {
        plan.output("--plot", p, &["png", "svg"])?;
    }
    if let Some(p) = &a.output {
        if a.run.shard.is_none() {
            bail!("-o is the shard file of --shard I/N; without --shard the ranking goes to standard output (--format)");
        }
        plan.output("-o", p, &["csv"])?;
    }
    let shard = shard_of(&a.run, a.output.as_ref(), a.plot.as_ref())?;
    let s = setup(&a.run)?;
    let (parts, notes) = candidates(&names, &a.run, &s)?;
    let range = shard.unwrap_or(Shard::WHOLE).members(s.cfg.members);
    // The work: each part at its own rate, this shard's members.
    let work = Work::monte_carlo(
        &parts
            .iter()
            .map(|p| {
                (
                    p.0.clone(),
                    McConfig {
                        members: range.len(),
                        ..p.2
                    },
                )
            })
            .collect::<Vec<_>>(),
    );
    if a.run.dry_run {
        return work.dry_run(&a.run, "compare");
    }
    work.check(&a.run, "compare")?;
    let t0 = std::time::Instant::now();
    let mut candidates = Vec::new();
    for (name, params, cfg) in &parts {
        let own = Setup {
            drive: s.drive.clone(),
            cfg: *cfg,
        };
        let threads = crate::limits::threads(a.run.threads);
        let m = simulate(params, &own, threads, name, range.clone())?;
        candidates.push((name.clone(), cfg.rate_hz, m));
    }
    if let (Some(shard), Some(path)) = (shard, &a.output) {
        let digests: Vec<(&str, &Params)> = parts.iter().map(|p| (p.0.as_str(), &p.1)).collect();
        let file = ShardFile {
            command: "compare".into(),
            shard,
            cfg: s.cfg,
            drive: drive_name(&a.run).into(),
            options: shard_options(&a.run, &digests)?,
            requirements: reqs,
            notes,
            elapsed_s: t0.elapsed().as_secs_f64(),
            parts: parts
                .iter()
                .zip(candidates)
                .map(|(p, c)| ShardPart {
                    name: c.0,
                    axes: p.1.axes,
                    rate_hz: c.1,
                    members: c.2,
                })
                .collect(),
        };
        return write_shard(path, &file);
    }
    let mut ranking = Ranking::new(&candidates, &reqs, &s.cfg, drive_name(&a.run));
    ranking.notes = notes;
    report_ranking(&ranking, &a.format, a.plot.as_ref())
}

/// Prints the ranking in `format` and writes its bar chart (`--plot`).
fn report_ranking(ranking: &Ranking, format: &str, plot_path: Option<&PathBuf>) -> Result<()> {
    let out = crate::cmd_merge::render_ranking(ranking, format)?;
    // [outputs] The bar chart staged, the report printed, then the chart put in place.
    let mut outs = crate::outputs::Outputs::new();
    if let Some(path) = plot_path {
        let bars: Vec<(String, f64)> = ranking
            .rows
            .iter()
            .map(|r| (r.part.clone(), r.p_all.unwrap_or(0.0)))
            .collect();
        let bytes = plot::draw_bars(
            path,
            "Probability that a part meets every requirement",
            "parts meeting all requirements",
            &bars,
        )?;
        outs.put(path, &bytes, format!("plotted to {}", path.display()))?;
    }
    out!("{out}");
    crate::outputs::stdout_flush();
    outs.commit()
}

/// `still` or `scenario`: what drives the members.
fn drive_name(r: &RunArgs) -> &'static str {
    if r.scenario.is_some() {
        "scenario"
    } else {
        "still"
    }
}

/// The candidates (name with † where figures were taken as perfect, parameters at their
/// rate, run settings) and the notes naming the figures each lacks.
#[allow(clippy::type_complexity)]
fn candidates(
    names: &[String],
    r: &RunArgs,
    s: &Setup,
) -> Result<(Vec<(String, Params, McConfig)>, Vec<String>)> {
    let mut parts = Vec::new();
    let mut notes = Vec::new();
    for n in names {
        let spec = load_spec(n)?;
        let (mut params, cfg) = part_at_rate(&spec, r, s, true)?;
        let missing = params.apply_missing(r.missing);
        if let Some(note) = crate::args::missing_note(&spec.name, r.missing, &missing) {
            notes.push(note);
        }
        let dagger = !missing.is_empty() && r.missing == MissingPolicy::Zero;
        let name = format!("{}{}", spec.name, if dagger { " †" } else { "" });
        parts.push((name, params, cfg));
    }
    Ok((parts, notes))
}

/// The plain comparison's requirements from --tilt, --velocity-drift, --position-drift,
/// --noise and --saturation-margin (at least one).
fn requirements(a: &CompareArgs) -> Result<Vec<Requirement>> {
    let mut reqs = Vec::new();
    // A limit must be positive and finite: a part never meets a negative one.
    let positive = |text: &str, dim: Dimension, unit: &str, flag: &str| -> Result<f64> {
        let x = quantity(text, dim, unit, flag)?;
        if !(x.is_finite() && x > 0.0) {
            bail!("{flag} {text}: a limit must be positive and finite (e.g. {flag} 1{unit})");
        }
        Ok(x)
    };
    if let Some(t) = &a.tilt {
        reqs.push(Requirement::TiltDeg(
            positive(t, Dimension::Angle, "deg", "--tilt")?.to_degrees(),
        ));
    }
    if let Some(v) = &a.velocity_drift {
        reqs.push(Requirement::VelocityMps(velocity(v)?));
    }
    if let Some(p) = &a.position_drift {
        reqs.push(Requirement::PositionM(positive(
            p,
            Dimension::Length,
            "m",
            "--position-drift",
        )?));
    }
    if let Some(n) = &a.noise {
        reqs.push(Requirement::NoiseMps2(positive(
            n,
            Dimension::Acceleration,
            "mg",
            "--noise",
        )?));
    }
    if let Some(m) = a.saturation_margin {
        if !(0.0..1.0).contains(&m) {
            bail!("--saturation-margin {m}: give a fraction of the range in 0 … 1, e.g. 0.2");
        }
        reqs.push(Requirement::SaturationMargin(m));
    }
    if reqs.is_empty() {
        bail!("give at least one requirement: --tilt, --velocity-drift, --position-drift, --noise or --saturation-margin");
    }
    Ok(reqs)
}

/// A velocity such as `1m/s` or `0.5 km/h`.
fn velocity(text: &str) -> Result<f64> {
    let t = text.trim();
    for (unit, f) in [("km/h", 1.0 / 3.6), ("m/s", 1.0), ("mm/s", 1e-3)] {
        if let Some(n) = t.strip_suffix(unit) {
            let v: f64 = n
                .trim()
                .parse()
                .map_err(|_| anyhow::anyhow!("--velocity-drift `{text}`: not a number"))?;
            if !(v.is_finite() && v > 0.0) {
                bail!("--velocity-drift `{text}`: must be positive");
            }
            return Ok(v * f);
        }
    }
    bail!("--velocity-drift `{text}`: give a velocity with its unit: m/s, mm/s or km/h (e.g. 1m/s)")
}
