//! Navigation requirements, calibration and error budgets for `compare` (and
//! `montecarlo`): the CLI side of `accelsim::analysis::selection`.

use std::path::{Path, PathBuf};

use accelsim::analysis::selection::{
    assess, budget, calibration_motion, check_times, run as nav_run, Budget, CalibrationKind,
    CalibrationPlan, NavMember, NavMetric, NavRequirement, SelectionConfig, Terms,
};
use accelsim::analysis::selection_report::{
    budget_text, human_time, requirement_label, DecisionRow, DecisionTable,
};
use accelsim::analysis::strapdown::{NavConfig, Vertical};
use accelsim::model::params::{MissingPolicy, Params};
use accelsim::spec::units::{Dimension, STANDARD_GRAVITY_MPS2};
use accelsim::spec::Spec;
use accelsim::world::gravity::GravityModel;
use anyhow::{anyhow, bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::Rotation3;

use crate::args::{load_spec, orientation, quantity, site};
use crate::cmd_montecarlo::{part_at_rate, setup, Drive, RunArgs, Setup, Work, NAV_SAMPLE_COST};
use crate::plot;

/// Navigation requirements and the calibrated design (strapdown, ideal gyros).
#[derive(clap::Args, Clone)]
pub struct NavArgs {
    /// Horizontal position error limit at a mission time, e.g. 100m@1h (the largest error
    /// up to that time, after the alignment).
    #[arg(long, allow_hyphen_values = true)]
    pub position_error: Option<String>,
    /// Horizontal velocity error limit at a mission time, e.g. 1m/s@10min.
    #[arg(long, allow_hyphen_values = true)]
    pub velocity_error: Option<String>,
    /// With --tilt: judge the strapdown tilt (angle between computed and true vertical,
    /// independent of heading) over the mission instead of the still levelling error.
    #[arg(long)]
    pub heading_independent: bool,
    /// Calibrate every member first: six (six-position, bias and scale) or multi
    /// (18-pose tumble, bias, scale and misalignment).
    #[arg(long, value_parser = ["six", "multi"])]
    pub calibrate: Option<String>,
    /// Temperature of the calibration.
    #[arg(long, default_value = "25degC", allow_hyphen_values = true)]
    pub calibration_temperature: String,
    /// Operating temperature range of the mission, e.g. -20degC..60degC (each member at
    /// its own temperature, spread evenly over the range).
    #[arg(long, allow_hyphen_values = true)]
    pub operating_temperature: Option<String>,
    /// Initial still window for coarse levelling.
    #[arg(long, default_value = "60s", allow_hyphen_values = true)]
    pub alignment: String,
    /// Aid the vertical channel with an ideal barometer (100 s loop); without it the
    /// vertical channel is unaided and diverges.
    #[arg(long)]
    pub baro: bool,
    /// Percentile of the members that must meet each navigation requirement.
    #[arg(long, default_value_t = 95.0, allow_hyphen_values = true)]
    pub percentile: f64,
    /// Error budget of the first navigation requirement (six extra one-at-a-time runs).
    #[arg(long)]
    pub budget: bool,
    /// Navigation update rate (samples are summed into velocity increments).
    #[arg(long, default_value = "10Hz", allow_hyphen_values = true)]
    pub nav_rate: String,
}

impl NavArgs {
    /// Whether any navigation option asks for the navigation path.
    pub fn wanted(&self, tilt_given: bool) -> bool {
        self.position_error.is_some()
            || self.velocity_error.is_some()
            || (self.heading_independent && tilt_given)
            || self.calibrate.is_some()
    }
}

/// "LIMIT@TIME"; `what` names the option.
fn limit_at(text: &str, what: &str, limit: impl Fn(&str) -> Result<f64>) -> Result<(f64, f64)> {
    let (l, t) = text
        .split_once('@')
        .ok_or_else(|| anyhow!("{what} `{text}`: give LIMIT@TIME, e.g. 100m@1h or 1m/s@10min"))?;
    let v = limit(l.trim())?;
    let at = quantity(t.trim(), Dimension::Time, "s", what)?;
    if !(v.is_finite() && v > 0.0 && at.is_finite() && at > 0.0) {
        bail!("{what} `{text}`: the limit and the time must be positive");
    }
    Ok((v, at))
}

fn velocity(text: &str, what: &str) -> Result<f64> {
    for (unit, f) in [("km/h", 1.0 / 3.6), ("mm/s", 1e-3), ("m/s", 1.0)] {
        if let Some(n) = text.strip_suffix(unit) {
            return n
                .trim()
                .parse::<f64>()
                .map(|v| v * f)
                .map_err(|_| anyhow!("{what} `{text}`: not a number before {unit}"));
        }
    }
    bail!("{what} `{text}`: give a velocity with its unit: m/s, mm/s or km/h (e.g. 1m/s@10min)")
}

/// Temperature range "A..B".
fn temperature_range(text: &str) -> Result<(f64, f64)> {
    let (a, b) = text.split_once("..").ok_or_else(|| {
        anyhow!("--operating-temperature `{text}`: give LOW..HIGH, e.g. -20degC..60degC")
    })?;
    let t = |x: &str| {
        quantity(
            x.trim(),
            Dimension::Temperature,
            "degC",
            "--operating-temperature",
        )
    };
    let (a, b) = (t(a)?, t(b)?);
    if a > b {
        bail!("--operating-temperature `{text}`: the low end {a} °C is above the high end {b} °C");
    }
    Ok((a, b))
}

/// The navigation requirements of `nav` (and `tilt` when heading-independent), and the
/// mission duration (the latest requirement time, or --duration).
pub fn requirements(
    nav: &NavArgs,
    tilt: Option<&str>,
    duration: Option<f64>,
) -> Result<(Vec<NavRequirement>, f64)> {
    let p = nav.percentile;
    if !(p > 0.0 && p < 100.0) {
        bail!("--percentile {p}: give a percentile between 0 and 100 (exclusive), e.g. 95");
    }
    let p = p / 100.0;
    let mut reqs = Vec::new();
    if let Some(t) = &nav.position_error {
        let (l, at) = limit_at(t, "--position-error", |x| {
            quantity(x, Dimension::Length, "m", "--position-error")
        })?;
        reqs.push(NavRequirement {
            metric: NavMetric::HorizontalPosition,
            limit: l,
            at_s: at,
            percentile: p,
        });
    }
    if let Some(t) = &nav.velocity_error {
        let (l, at) = limit_at(t, "--velocity-error", |x| velocity(x, "--velocity-error"))?;
        reqs.push(NavRequirement {
            metric: NavMetric::HorizontalVelocity,
            limit: l,
            at_s: at,
            percentile: p,
        });
    }
    let latest = reqs.iter().map(|r| r.at_s).fold(0.0, f64::max);
    let mission = match duration {
        Some(d) => {
            if latest > d {
                bail!("a requirement is at {latest} s but --duration is {d} s: give a longer --duration or leave it out (the mission then lasts until the latest requirement)");
            }
            d
        }
        None if latest > 0.0 => latest,
        None => 600.0,
    };
    if let (Some(t), true) = (tilt, nav.heading_independent) {
        let l = quantity(t, Dimension::Angle, "deg", "--tilt")?.to_degrees();
        reqs.push(NavRequirement {
            metric: NavMetric::Tilt,
            limit: l,
            at_s: mission,
            percentile: p,
        });
    }
    if check_times(&reqs).len() > 4 {
        bail!("navigation requirements at more than 4 different times");
    }
    Ok((reqs, mission))
}

/// The selection settings for `run` + `nav`.
pub fn config(
    run: &RunArgs,
    s: &Setup,
    nav: &NavArgs,
    reqs: &[NavRequirement],
    mission_s: f64,
) -> Result<SelectionConfig> {
    let st = site(&run.site)?;
    let mut nc = NavConfig::at(st);
    nc.gravity = GravityModel::Paper;
    nc.alignment_s = quantity(&nav.alignment, Dimension::Time, "s", "--alignment")?;
    nc.nav_rate_hz = quantity(&nav.nav_rate, Dimension::Frequency, "Hz", "--nav-rate")?;
    if nav.baro {
        nc.vertical = Vertical::Baro {
            time_constant_s: 100.0,
        };
    }
    let times = check_times(reqs);
    for (k, t) in times.iter().enumerate() {
        nc.checks_s[k] = Some(*t);
    }
    let calibration = match nav.calibrate.as_deref() {
        None => None,
        Some(kind) => {
            let t = quantity(
                &nav.calibration_temperature,
                Dimension::Temperature,
                "degC",
                "--calibration-temperature",
            )?;
            Some(CalibrationPlan::new(
                if kind == "six" {
                    CalibrationKind::SixPosition
                } else {
                    CalibrationKind::Multi { poses: 18 }
                },
                t,
            ))
        }
    };
    let operating_c = nav
        .operating_temperature
        .as_deref()
        .map(temperature_range)
        .transpose()?;
    let mut mc = s.cfg;
    mc.duration_s = mission_s;
    Ok(SelectionConfig {
        mc,
        nav: nc,
        calibration,
        operating_c,
        terms: Terms::ALL,
    })
}

fn attitude_of(run: &RunArgs, s: &Setup) -> Result<Box<dyn Fn(f64) -> Rotation3<f64> + Sync>> {
    Ok(match &s.drive {
        Drive::Still(_) => {
            let r = orientation(&run.orientation)?.rotation();
            Box::new(move |_| r)
        }
        Drive::Motion(m) => {
            let m = m.clone();
            Box::new(move |t| m.attitude(t))
        }
    })
}

fn simulate(
    params: &Params,
    s: &Setup,
    att: &(dyn Fn(f64) -> Rotation3<f64> + Sync),
    cfg: &SelectionConfig,
    label: &str,
) -> Result<Vec<NavMember>> {
    let pb = ProgressBar::new(cfg.mc.members as u64);
    pb.set_style(
        ProgressStyle::with_template("{prefix:>12} {bar:40} {pos}/{len} parts, eta {eta}")
            .expect("template"),
    );
    pb.set_prefix(label.to_string());
    let progress = |d: usize| pb.set_position(d as u64);
    let out = match &s.drive {
        Drive::Still(st) => nav_run(params, st, att, cfg, &progress),
        Drive::Motion(m) => nav_run(params, m, att, cfg, &progress),
    };
    pb.finish_and_clear();
    Ok(out?)
}

fn with_threads<T: Send>(threads: Option<usize>, f: impl FnOnce() -> T + Send) -> Result<T> {
    Ok(match threads {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .context("thread pool")?
            .install(f),
        None => f(),
    })
}

fn budget_of(
    params: &Params,
    s: &Setup,
    att: &(dyn Fn(f64) -> Rotation3<f64> + Sync),
    cfg: &SelectionConfig,
    req: &NavRequirement,
    all: &[NavMember],
) -> Result<Budget> {
    let progress = |_d: usize| {};
    Ok(match &s.drive {
        Drive::Still(st) => budget(params, st, att, cfg, req, all, &progress),
        Drive::Motion(m) => budget(params, m, att, cfg, req, all, &progress),
    }?)
}

fn describe(cfg: &SelectionConfig) -> String {
    let cal = match &cfg.calibration {
        None => "uncalibrated".to_string(),
        Some(p) => format!(
            "{} calibration at {} °C",
            match p.kind {
                CalibrationKind::SixPosition => "six-position".to_string(),
                CalibrationKind::Multi { poses } => format!("{poses}-pose"),
            },
            p.temperature_c
        ),
    };
    let op = cfg
        .operating_c
        .map_or(String::new(), |(a, b)| format!(", operating {a}…{b} °C"));
    format!(
        "{cal}{op}; {} s alignment, {} s mission at {} Hz (navigation {} Hz), vertical {}",
        cfg.nav.alignment_s,
        cfg.mc.duration_s,
        cfg.mc.rate_hz,
        cfg.nav.nav_rate_hz,
        match cfg.nav.vertical {
            Vertical::Unaided => "unaided (diverges)".to_string(),
            Vertical::Baro { time_constant_s } => format!("baro-aided ({time_constant_s} s loop)"),
        }
    )
}

/// The work of a navigation run: per member the calibration tumble (if any), the
/// alignment and the mission; with --budget six more one-at-a-time runs per member. Each
/// part (name, sample rate in Hz) at its own rate.
fn plan(parts: Vec<(String, f64)>, cfg: &SelectionConfig, budget: bool) -> Result<Work> {
    let tumble_s = match &cfg.calibration {
        Some(p) => calibration_motion(p, STANDARD_GRAVITY_MPS2, 1)
            .map_err(|e| anyhow!("calibration tumble: {e}"))?
            .duration_s(),
        None => 0.0,
    };
    let seconds = tumble_s + cfg.nav.alignment_s + cfg.mc.duration_s;
    Ok(Work {
        samples_per_run: parts.iter().map(|p| seconds * p.1).collect(),
        parts: parts.into_iter().map(|p| p.0).collect(),
        member_runs: cfg.mc.members * if budget { 7 } else { 1 },
        cost: NAV_SAMPLE_COST,
        held_per_run: std::mem::size_of::<NavMember>() as f64,
    })
}

/// A navigation comparison ready to run: the requirements, the settings, each candidate
/// at its own rate (None: it cannot navigate) and the work, checked before any simulation.
pub(crate) struct NavComparison {
    pub(crate) reqs: Vec<NavRequirement>,
    pub(crate) base: SelectionConfig,
    pub(crate) work: Work,
    parts: Vec<(Spec, Option<(Params, SelectionConfig)>)>,
    /// Per part lacking figures: its name and the note naming them (`--missing`).
    missing: Vec<(String, String)>,
    s: Setup,
    att: Box<dyn Fn(f64) -> Rotation3<f64> + Sync>,
}

/// One candidate's run: its spec, and when it can navigate its parameters, settings and
/// members.
pub(crate) struct PartRun {
    pub(crate) spec: Spec,
    pub(crate) run: Option<(Params, SelectionConfig, Vec<NavMember>)>,
}

/// Reads the candidates and the requirements of `compare` with navigation requirements.
pub(crate) fn prepare(
    names: &[String],
    run: &RunArgs,
    nav: &NavArgs,
    tilt: Option<&str>,
) -> Result<NavComparison> {
    let s = setup(run)?;
    let duration = run
        .duration
        .as_deref()
        .map(|d| quantity(d, Dimension::Time, "s", "--duration"))
        .transpose()?;
    let (reqs, mission) = requirements(nav, tilt, duration)?;
    if reqs.is_empty() {
        bail!("--calibrate needs a navigation requirement: --position-error, --velocity-error or --tilt with --heading-independent");
    }
    let base = config(run, &s, nav, &reqs, mission)?;
    let att = attitude_of(run, &s)?;
    // Each digital part at its lowest ODR ≥ --rate (as in the plain `compare`).
    let mut parts = Vec::new();
    let mut missing = Vec::new();
    for n in names {
        let spec = load_spec(n)?;
        let at_rate = if spec.axes.count() >= 3 {
            let (mut params, mc) = part_at_rate(&spec, run, &s, true)?;
            let lacks = params.apply_missing(run.missing);
            if let Some(note) = crate::args::missing_note(&spec.name, run.missing, &lacks) {
                missing.push((spec.name.clone(), note));
            }
            let own = Setup {
                drive: s.drive.clone(),
                cfg: mc,
            };
            Some((params, config(run, &own, nav, &reqs, mission)?))
        } else {
            None
        };
        parts.push((spec, at_rate));
    }
    // The work: each part at its own rate.
    let work = plan(
        parts
            .iter()
            .filter_map(|p| p.1.as_ref().map(|c| (p.0.name.clone(), c.1.mc.rate_hz)))
            .collect(),
        &base,
        nav.budget,
    )?;
    Ok(NavComparison {
        reqs,
        base,
        work,
        parts,
        missing,
        s,
        att,
    })
}

impl NavComparison {
    /// Runs every candidate (with a trace point every `trace_every_s` of mission when
    /// given): the decision table and the runs, in the order of the candidates.
    pub(crate) fn execute(
        self,
        run: &RunArgs,
        nav: &NavArgs,
        trace_every_s: Option<f64>,
    ) -> Result<(DecisionTable, Vec<PartRun>)> {
        let threads = crate::limits::threads(run.threads);
        let (s, att) = (&self.s, &*self.att);
        let mut rows = Vec::new();
        let mut runs = Vec::new();
        let mut rates = Vec::new();
        for (spec, at_rate) in self.parts {
            let Some((params, mut cfg)) = at_rate else {
                eprintln!(
                    "{}: fewer than three axes, cannot navigate (n/a)",
                    spec.name
                );
                rows.push(DecisionRow {
                    part: spec.name.clone(),
                    p_all: None,
                    per: Vec::new(),
                    budget: None,
                    lacks_figures: false,
                });
                runs.push(PartRun { spec, run: None });
                continue;
            };
            cfg.nav.trace_every_s = trace_every_s;
            rates.push(cfg.mc.rate_hz);
            let t0 = std::time::Instant::now();
            let members = with_threads(threads, || simulate(&params, s, att, &cfg, &spec.name))??;
            let (p_all, per) = assess(&members, &self.reqs);
            let budget = if nav.budget {
                Some(with_threads(threads, || {
                    budget_of(&params, s, att, &cfg, &self.reqs[0], &members)
                })??)
            } else {
                None
            };
            eprintln!(
                "{}: {} members at {} Hz in {:.1} s",
                spec.name,
                members.len(),
                cfg.mc.rate_hz,
                t0.elapsed().as_secs_f64()
            );
            rows.push(DecisionRow {
                part: spec.name.clone(),
                p_all: Some(p_all),
                per,
                budget,
                lacks_figures: run.missing == MissingPolicy::Zero
                    && self.missing.iter().any(|m| m.0 == spec.name),
            });
            runs.push(PartRun {
                spec,
                run: Some((params, cfg, members)),
            });
        }
        let mut settings = describe(&self.base);
        if rates.iter().any(|&x| x != self.base.mc.rate_hz) {
            settings = settings.replacen(
                &format!(" at {} Hz", self.base.mc.rate_hz),
                &format!(
                    " at each part's rate (a digital part at its lowest ODR ≥ {} Hz)",
                    self.base.mc.rate_hz
                ),
                1,
            );
        }
        let mut table =
            DecisionTable::new(rows, self.reqs, settings, self.base.mc.members, nav.budget);
        table.notes = self.missing.into_iter().map(|m| m.1).collect();
        Ok((table, runs))
    }
}

/// `compare` with navigation requirements: the decision table.
pub fn compare(
    names: &[String],
    run: &RunArgs,
    nav: &NavArgs,
    tilt: Option<&str>,
    format: &str,
    plot_path: Option<&PathBuf>,
) -> Result<()> {
    // [outputs] The plot checked (and against the inputs) before any work.
    let mut outputs_plan = crate::outputs::Plan::new();
    for n in names {
        outputs_plan.input("PART", Path::new(n));
    }
    if let Some(p) = &run.scenario {
        outputs_plan.input("--scenario", p);
    }
    if let Some(p) = plot_path {
        outputs_plan.output("--plot", p, &["png", "svg"])?;
    }
    let comparison = prepare(names, run, nav, tilt)?;
    if run.dry_run {
        return comparison.work.dry_run(run, "compare");
    }
    comparison.work.check(run, "compare")?;
    let (table, _) = comparison.execute(run, nav, None)?;
    let out = match format {
        "json" => serde_json::to_string_pretty(&table)? + "\n",
        "csv" => format!("{}\n{}", table.heading(), table.table().to_csv()),
        "markdown" => {
            let notes: String = table.notes.iter().map(|n| format!("\n† {n}\n")).collect();
            format!(
                "{}\n{}{notes}",
                table.heading(),
                table.table().to_markdown()
            )
        }
        _ => table.to_text(),
    };
    // [outputs] The ranking plot staged, the table printed, then the plot put in place.
    let mut outs = crate::outputs::Outputs::new();
    if let Some(path) = plot_path {
        let bytes = ranking_plot(path, &table)?;
        outs.put(path, &bytes, format!("plotted to {}", path.display()))?;
    }
    out!("{out}");
    crate::outputs::stdout_flush();
    outs.commit()
}

/// The ranking plot: each requirement's percentile per part against its limit.
pub(crate) fn ranking_plot(path: &Path, table: &DecisionTable) -> Result<Vec<u8>> {
    let (reqs, rows, members) = (&table.requirements, &table.rows, table.members);
    {
        let reqs_plot: Vec<plot::ranking::RankRequirement> = reqs
            .iter()
            .enumerate()
            .map(|(i, r)| plot::ranking::RankRequirement {
                title: requirement_label(r),
                limit: r.limit,
                values: rows
                    .iter()
                    .map(|row| {
                        let v = row.per.get(i).map_or(f64::NAN, |a| a.value_at_percentile);
                        (row.part.clone(), (v.is_finite() && v > 0.0).then_some(v))
                    })
                    .collect(),
            })
            .collect();
        plot::ranking::draw_ranking(
            path,
            &format!(
                "Each requirement's percentile over {} members vs its limit (red line)",
                members
            ),
            &reqs_plot,
        )
    }
}

/// `montecarlo` with navigation requirements or --calibrate: statistics of the strapdown
/// errors per requirement (and the whole mission), and the error budget with --budget.
///
/// With `json`, prints the members, settings and budget as JSON instead of text.
pub fn montecarlo(part: &str, run: &RunArgs, nav: &NavArgs, json: bool) -> Result<()> {
    let s = setup(run)?;
    let duration = run
        .duration
        .as_deref()
        .map(|d| quantity(d, Dimension::Time, "s", "--duration"))
        .transpose()?;
    let (mut reqs, mission) = requirements(nav, None, duration)?;
    if reqs.is_empty() {
        // No requirement: report the horizontal position error over the whole mission.
        reqs.push(NavRequirement {
            metric: NavMetric::HorizontalPosition,
            limit: f64::INFINITY,
            at_s: mission,
            percentile: nav.percentile / 100.0,
        });
    }
    let spec = load_spec(part)?;
    // A digital part at its output data rate (an explicit --rate must be one of its ODRs).
    let (mut params, mc) = part_at_rate(&spec, run, &s, false)?;
    let lacks = params.apply_missing(run.missing);
    if let Some(note) = crate::args::missing_note(&spec.name, run.missing, &lacks) {
        eprintln!("{note}");
    }
    let s = Setup {
        drive: s.drive.clone(),
        cfg: mc,
    };
    let cfg = config(run, &s, nav, &reqs, mission)?;
    let att = attitude_of(run, &s)?;
    let work = plan(vec![(spec.name.clone(), cfg.mc.rate_hz)], &cfg, nav.budget)?;
    if run.dry_run {
        return work.dry_run(run, "montecarlo");
    }
    work.check(run, "montecarlo")?;
    let threads = crate::limits::threads(run.threads);
    let t0 = std::time::Instant::now();
    let members = with_threads(threads, || simulate(&params, &s, &*att, &cfg, &spec.name))??;
    let secs = t0.elapsed().as_secs_f64();
    let budget = if nav.budget {
        Some(with_threads(threads, || {
            budget_of(&params, &s, &*att, &cfg, &reqs[0], &members)
        })??)
    } else {
        None
    };
    if json {
        let text = serde_json::to_string_pretty(&serde_json::json!({
            "part": spec.name,
            "settings": describe(&cfg),
            "members": members,
            "budget": budget,
        }))?;
        outln!("{text}");
        crate::outputs::stdout_flush();
        return Ok(());
    }
    outln!(
        "{}: {} members in {:.2} s; {}",
        spec.name,
        members.len(),
        secs,
        describe(&cfg)
    );
    print_statistics(&members, &reqs);
    if let Some(b) = &budget {
        out!("{}", budget_text(b, &reqs[0]));
    }
    crate::outputs::stdout_flush();
    Ok(())
}

/// Mean, σ and percentiles of every metric at every check time, the vertical error, and
/// the verdict per finite requirement.
fn print_statistics(members: &[NavMember], reqs: &[NavRequirement]) {
    outln!(
        "{:<42} {:>12} {:>12} {:>12} {:>12} {:>12}",
        "largest error up to",
        "mean",
        "σ",
        "p5",
        "p50",
        "p95"
    );
    let checks = check_times(reqs);
    let mut metrics: Vec<NavRequirement> = Vec::new();
    for t in &checks {
        for m in [
            NavMetric::HorizontalPosition,
            NavMetric::HorizontalVelocity,
            NavMetric::Tilt,
            NavMetric::Levelling,
        ] {
            metrics.push(NavRequirement {
                metric: m,
                limit: f64::INFINITY,
                at_s: *t,
                percentile: 0.95,
            });
        }
    }
    for r in &metrics {
        let mut v: Vec<f64> = members.iter().map(|m| r.value(m, &checks)).collect();
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt();
        v.sort_by(|a, b| a.total_cmp(b));
        let p = |q| accelsim::analysis::montecarlo::percentile(&v, q);
        outln!(
            "{:<42} {mean:>12.5} {sd:>12.5} {:>12.5} {:>12.5} {:>12.5}",
            format!("{} @ {}", r.metric.name(), human_time(r.at_s)),
            p(0.05),
            p(0.5),
            p(0.95)
        );
    }
    let mut vert: Vec<f64> = members
        .iter()
        .map(|m| m.nav.whole.vertical_m.abs())
        .collect();
    vert.sort_by(|a, b| a.total_cmp(b));
    outln!(
        "{:<42} {:>12} {:>12} {:>12.5} {:>12.5} {:>12.5}",
        format!("|vertical error| at the end (m)"),
        "",
        "",
        accelsim::analysis::montecarlo::percentile(&vert, 0.05),
        accelsim::analysis::montecarlo::percentile(&vert, 0.5),
        accelsim::analysis::montecarlo::percentile(&vert, 0.95)
    );
    let finite: Vec<&NavRequirement> = reqs.iter().filter(|r| r.limit.is_finite()).collect();
    if !finite.is_empty() {
        let owned: Vec<NavRequirement> = finite.iter().map(|r| **r).collect();
        let (all, per) = assess(members, &owned);
        for a in &per {
            outln!(
                "{}: {:.1} % of members within the limit; p{:.0} = {:.5} {}",
                requirement_label(&a.requirement),
                100.0 * a.fraction_met,
                100.0 * a.requirement.percentile,
                a.value_at_percentile,
                if a.met {
                    "meets it"
                } else {
                    "does not meet it"
                }
            );
        }
        outln!("meets every requirement: {:.1} % of members", 100.0 * all);
    }
}
