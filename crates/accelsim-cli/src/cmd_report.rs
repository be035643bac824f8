//! `accelsim report`: a part selection from one requirements file to a self-contained HTML
//! page and its Markdown, with the figures and the commands behind every number.

use std::path::{Path, PathBuf};

use accelsim::analysis::allan::{analyse_with, FitOptions, DEFAULT_CONFIDENCE};
use accelsim::analysis::allan_report::{AllanColumn, AllanReport};
use accelsim::analysis::report_request::{parse_request, ReportRequest};
use accelsim::analysis::selection::NavMetric;
use accelsim::analysis::selection_page::{
    Envelope, Finalist, PartSources, Report, ReportCommand, BAND,
};
use accelsim::analysis::selection_report::{human_time, requirement_label, DecisionTable};
use accelsim::analysis::strapdown::NavPoint;
use accelsim::model::equations::ModelForm;
use accelsim::model::params::Params;
use accelsim::model::part::{Instance, Part};
use accelsim::signal::chain::Temperature;
use accelsim::signal::sim::{Chain, SimConfig, Simulator};
use accelsim::world::gravity::{gravity_mps2, GravityModel};
use accelsim::world::scenario::Still;
use anyhow::{anyhow, bail, Context, Result};

use crate::cmd_montecarlo::RunArgs;
use crate::cmd_navigation::{prepare, ranking_plot, NavArgs, PartRun};
use crate::plot;

/// Make a selection report: rank candidate parts against navigation requirements and
/// write an HTML page (self-contained: figures embedded) and its Markdown.
///
/// The requirements file (TOML) holds the requirements (the vocabulary of `compare`),
/// the mission, the calibration and the candidates; see examples/report/. The page has
/// the ranking table, each finalist's error budget (stacked bars), its horizontal
/// position error over the mission (median and the central 95 % of the members), the
/// Allan deviation of its simulated still output, and the exact commands and spec sources
/// behind every number. Writes report.html, report.md, report.json and the PNG figures
/// into the output folder (made when missing; files of the same names in it are
/// replaced, each whole or not at all).
///
/// Example: accelsim report examples/report/free-inertial-10min.toml -o report/
#[derive(clap::Args)]
pub struct Args {
    /// Requirements file (TOML).
    file: PathBuf,
    /// Output folder (its parent must exist).
    #[arg(short, long, default_value = "report", allow_hyphen_values = true)]
    output: PathBuf,
    /// Worker threads (default: all cores); results are identical for any number.
    #[arg(long, allow_hyphen_values = true)]
    threads: Option<usize>,
    /// Run even when the estimated time or memory passes the limits (docs/RELIABILITY.md).
    #[arg(long)]
    force: bool,
    /// Check the file and the output folder, print the planned work and the commands, and
    /// exit without simulating.
    #[arg(long)]
    dry_run: bool,
}

/// Trace points over the mission for the envelope.
const TRACE_POINTS: f64 = 200.0;

/// The report's file names: fixed, then two per finalist (envelope, Allan).
fn file_names(finalists: usize) -> Vec<String> {
    let mut v: Vec<String> = [
        "report.html",
        "report.md",
        "report.json",
        "ranking.png",
        "budget.png",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for k in 1..=finalists {
        v.push(format!("finalist-{k}-envelope.png"));
        v.push(format!("finalist-{k}-allan.png"));
    }
    v
}

/// [outputs] The folder: an existing folder (each file checked as any output), or a name
/// in an existing folder (made at the end).
fn check_folder(dir: &Path, names: &[String], inputs: &[&Path]) -> Result<()> {
    if dir.exists() && !dir.is_dir() {
        bail!("-o {}: not a folder", dir.display());
    }
    if !dir.exists() {
        let parent = dir
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        if !parent.is_dir() {
            bail!(
                "-o {}: the folder {} does not exist (create it first)",
                dir.display(),
                parent.display()
            );
        }
        return Ok(());
    }
    let mut plan = crate::outputs::Plan::new();
    for p in inputs {
        plan.input("input", p);
    }
    for n in names {
        plan.output("-o", &dir.join(n), &[])?;
    }
    Ok(())
}

/// The `compare` and `montecarlo` settings of the request.
fn args_of(req: &ReportRequest, a: &Args) -> Result<(RunArgs, NavArgs)> {
    let run = RunArgs {
        members: req.members,
        seed: req.seed,
        tolerance: crate::args::tolerance(&req.tolerance).map_err(|e| anyhow!("{e}"))?,
        scenario: None,
        orientation: req.orientation.clone(),
        site: req.site.clone(),
        duration: req.duration.clone(),
        rate: Some(req.rate.clone()),
        odr: None,
        anti_alias: None,
        ideal: false,
        threads: a.threads,
        missing: crate::args::missing(&req.missing).map_err(|e| anyhow!("{e}"))?,
        force: a.force,
        dry_run: a.dry_run,
        shard: None,
    };
    let nav = NavArgs {
        position_error: req.position_error.clone(),
        velocity_error: req.velocity_error.clone(),
        heading_independent: req.tilt.is_some(),
        calibrate: req.calibrate.clone(),
        calibration_temperature: req.calibration_temperature.clone(),
        operating_temperature: req.operating_temperature.clone(),
        alignment: req.alignment.clone(),
        baro: req.baro,
        percentile: req.percentile,
        budget: true,
        nav_rate: req.nav_rate.clone(),
    };
    Ok((run, nav))
}

/// `s` quoted for a POSIX shell when it needs it.
fn sh(s: &str) -> String {
    let plain = |c: char| c.is_ascii_alphanumeric() || "_@%+=:,./-".contains(c);
    if !s.is_empty() && s.chars().all(plain) {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

/// The `accelsim compare` command giving the ranking table and the budgets.
fn compare_command(req: &ReportRequest) -> String {
    let mut c = vec!["accelsim compare".to_string()];
    c.extend(req.parts.iter().map(|p| sh(p)));
    let mut opt = |flag: &str, v: &str| c.push(format!("{flag} {}", sh(v)));
    if let Some(p) = &req.position_error {
        opt("--position-error", p);
    }
    if let Some(v) = &req.velocity_error {
        opt("--velocity-error", v);
    }
    if let Some(t) = &req.tilt {
        opt("--tilt", t);
    }
    opt("--percentile", &req.percentile.to_string());
    if let Some(d) = &req.duration {
        opt("--duration", d);
    }
    opt("--rate", &req.rate);
    opt("--site", &req.site);
    opt("--orientation", &req.orientation);
    opt("--alignment", &req.alignment);
    opt("--nav-rate", &req.nav_rate);
    if let Some(t) = &req.operating_temperature {
        opt("--operating-temperature", t);
    }
    if let Some(k) = &req.calibrate {
        opt("--calibrate", k);
        opt("--calibration-temperature", &req.calibration_temperature);
    }
    opt("-n", &req.members.to_string());
    opt("--seed", &req.seed.to_string());
    opt("--tolerance", &req.tolerance);
    if req.missing != "zero" {
        opt("--missing", &req.missing);
    }
    if req.tilt.is_some() {
        c.push("--heading-independent".into());
    }
    if req.baro {
        c.push("--baro".into());
    }
    c.push("--budget --format markdown --plot ranking.png".into());
    c.join(" ")
}

/// The commands simulating and analysing a finalist's still record, as `Finalist::allan`.
fn allan_command(
    req: &ReportRequest,
    part_arg: &str,
    name: &str,
    rate_hz: f64,
    temp_c: f64,
) -> String {
    let csv = format!(
        "{}-still.csv",
        name.replace(|c: char| !c.is_ascii_alphanumeric() && c != '-', "_")
    );
    format!(
        "accelsim simulate {} --instance seed:{seed} --seed {seed} --tolerance {} --missing {} --rate {rate_hz}Hz \
         --duration {} --site {} --orientation {} --temperature {temp_c}degC -o {csv}\naccelsim allan {csv}",
        sh(part_arg),
        sh(&req.tolerance),
        sh(&req.missing),
        sh(&req.allan_duration),
        sh(&req.site),
        sh(&req.orientation),
        seed = req.seed,
    )
}

/// Member 0's mission power-up, still at the mission's orientation and at its operating
/// temperature, for the Allan record: what `accelsim simulate --instance seed:S --seed S`
/// gives (the same part instance and noise streams as member 0 of the Monte Carlo).
fn still_record(
    params: &Params,
    run: &RunArgs,
    rate_hz: f64,
    duration_s: f64,
    temp_c: f64,
) -> Result<Vec<[f64; 3]>> {
    let st = crate::args::site(&run.site)?;
    let g = gravity_mps2(GravityModel::Paper, st.lat_deg, st.height_m)?;
    let still = Still::new(crate::args::orientation(&run.orientation)?, g);
    let part = Part::new(
        params,
        Instance::Seeded {
            seed: run.seed,
            index: 0,
            tolerance: run.tolerance,
        },
    );
    let cfg = SimConfig {
        rate_hz,
        duration_s,
        seed: run.seed,
        part_index: 0,
        model: ModelForm::General,
        noise: true,
        chain: Chain::full(),
    };
    let mut sim = Simulator::new(part, still, cfg)?;
    sim.set_temperature(Temperature::Constant(temp_c));
    Ok(sim.record())
}

/// The Allan analysis of the still record, per sensitive axis (as `accelsim allan`'s
/// defaults: octave τ, ±1σ intervals, the bootstrap fit).
fn allan_of(
    spec: &accelsim::Spec,
    rec: &[[f64; 3]],
    rate_hz: f64,
    file: &str,
) -> Result<AllanReport> {
    let mut columns = Vec::new();
    for axis in spec.axes.iter() {
        let i = axis as usize;
        let y: Vec<f64> = rec.iter().map(|s| s[i]).collect();
        let name = format!("a{}_g", ['x', 'y', 'z'][i]);
        let a = analyse_with(
            &y,
            rate_hz,
            None,
            DEFAULT_CONFIDENCE,
            &FitOptions::default(),
        )
        .map_err(|e| {
            anyhow!(
                "{}: Allan deviation of the simulated record, {name}: {e}",
                spec.name
            )
        })?;
        columns.push(AllanColumn::new(name, a));
    }
    Ok(AllanReport {
        path: file.to_string(),
        samples: rec.len(),
        rate_hz,
        rate_source: "the simulation".into(),
        unit_note: "m/s², simulated".into(),
        confidence: DEFAULT_CONFIDENCE,
        columns,
    })
}

/// A finalist's figures and commands.
fn finalist(
    req: &ReportRequest,
    run: &RunArgs,
    rank: usize,
    part_arg: &str,
    pr: &PartRun,
    budget: Option<accelsim::analysis::selection::Budget>,
) -> Result<(Finalist, ReportCommand)> {
    let (params, cfg, members) = pr.run.as_ref().expect("a finalist navigates");
    let spec = &pr.spec;
    let rate = cfg.mc.rate_hz;
    let temp_c = members[0].operating_c;
    let rec = still_record(params, run, rate, req.allan_duration_s, temp_c)?;
    let command = allan_command(req, part_arg, &spec.name, rate, temp_c);
    let csv = command.rsplit(' ').next().unwrap_or_default().to_string();
    let allan = allan_of(spec, &rec, rate, &csv)?;
    let f = Finalist {
        rank,
        part: spec.name.clone(),
        rate_hz: rate,
        budget,
        envelope: Envelope::horizontal_position(members),
        allan,
        allan_record: format!(
            "member 0 (instance seed:{}), still, {} at {rate} Hz and {temp_c:.2} °C (its operating temperature), full chain",
            req.seed, req.allan_duration
        ),
        figures: [format!("finalist-{rank}-envelope.png"), format!("finalist-{rank}-allan.png")],
    };
    let what = format!(
        "{}: the simulated still record and its Allan deviation",
        spec.name
    );
    Ok((f, ReportCommand { what, command }))
}

pub fn run(a: Args) -> Result<()> {
    let text = accelsim::files::read_to_string_capped(&a.file, accelsim::files::SPEC_LIMIT)
        .with_context(|| format!("cannot read requirements file {}", a.file.display()))?;
    let req = parse_request(&text, &a.file.display().to_string())?;
    let names = file_names(req.finalists);
    let mut inputs: Vec<&Path> = vec![a.file.as_path()];
    inputs.extend(req.parts.iter().map(Path::new));
    check_folder(&a.output, &names, &inputs)?;
    let (run, nav) = args_of(&req, &a)?;
    let mut comparison = prepare(&req.parts, &run, &nav, req.tilt.as_deref())?;
    let mission_s = comparison.base.mc.duration_s;
    let trace_every = mission_s / TRACE_POINTS;
    comparison.work.held_per_run += (TRACE_POINTS + 1.0) * std::mem::size_of::<NavPoint>() as f64;
    if a.dry_run {
        outln!(
            "report of {} into {}/: {}",
            a.file.display(),
            a.output.display(),
            names.join(", ")
        );
        outln!("the ranking and budgets as: {}", compare_command(&req));
        outln!(
            "and per finalist ({}) a still record of {} for its Allan curve",
            req.finalists,
            req.allan_duration
        );
        return comparison.work.dry_run(&run, "report");
    }
    comparison.work.check(&run, "report")?;
    let (table, runs) = comparison.execute(&run, &nav, Some(trace_every))?;
    let report = assemble(&req, &a, &run, table, &runs)?;
    write(&a.output, &report)
}

/// The report value from the comparison's table and runs.
fn assemble(
    req: &ReportRequest,
    a: &Args,
    run: &RunArgs,
    table: DecisionTable,
    runs: &[PartRun],
) -> Result<Report> {
    let mut commands = vec![ReportCommand {
        what: "This report".into(),
        command: format!(
            "accelsim report {} -o {}",
            sh(&a.file.display().to_string()),
            sh(&a.output.display().to_string())
        ),
    }];
    commands.push(ReportCommand {
        what: "The ranking table, the budgets and the ranking figure".into(),
        command: compare_command(req),
    });
    let mut finalists = Vec::new();
    for row in table
        .rows
        .iter()
        .filter(|r| r.p_all.is_some())
        .take(req.finalists)
    {
        let k = runs
            .iter()
            .position(|r| r.spec.name == row.part)
            .expect("every row is a candidate");
        if runs.iter().filter(|r| r.spec.name == row.part).count() > 1 {
            bail!("two candidates are named {}: give each part once", row.part);
        }
        let (f, c) = finalist(
            req,
            run,
            finalists.len() + 1,
            &req.parts[k],
            &runs[k],
            row.budget.clone(),
        )?;
        finalists.push(f);
        commands.push(c);
    }
    for (p, r) in req.parts.iter().zip(runs) {
        commands.push(ReportCommand {
            what: format!("{}: the spec file and its sources", r.spec.name),
            command: format!("accelsim parts show {} --sources", sh(p)),
        });
    }
    let mut notes: Vec<String> = runs
        .iter()
        .filter(|r| r.run.is_none())
        .map(|r| {
            format!(
                "{}: fewer than three sensitive axes, cannot navigate (n/a).",
                r.spec.name
            )
        })
        .collect();
    notes.extend(table.notes.iter().map(|n| format!("† {n}")));
    notes.push(if req.missing == "zero" {
        "A figure a spec file does not give is taken as perfect (zero) (`missing = \"zero\"`, as \
         `compare --missing zero`): a part marked † reads optimistic. `missing = \"conservative\"` \
         takes the worst figure of the part's class instead (docs/MODEL.md)."
            .into()
    } else {
        "A figure a spec file does not give is taken as the worst of the part's class \
         (`missing = \"conservative\"`, docs/MODEL.md); the notes above name each one."
            .into()
    });
    Ok(Report {
        title: req.title.clone(),
        request_file: req.file.clone(),
        made_by: commands[0].command.clone(),
        table,
        finalists,
        sources: runs.iter().map(|r| PartSources::of(&r.spec)).collect(),
        commands,
        figures: ["ranking.png".into(), "budget.png".into()],
        notes,
    })
}

/// The figures of the report, by file name.
fn figures(report: &Report) -> Result<Vec<(String, Vec<u8>)>> {
    let png = |name: &str| PathBuf::from(name);
    let mut out = vec![(
        report.figures[0].clone(),
        ranking_plot(&png("ranking.png"), &report.table)?,
    )];
    out.push((report.figures[1].clone(), budget_figure(report)?));
    let first_position = report
        .table
        .requirements
        .iter()
        .find(|r| r.metric == NavMetric::HorizontalPosition);
    for f in &report.finalists {
        let e = &f.envelope;
        let limit = first_position.map(|r| {
            (
                r.limit,
                r.at_s,
                format!(
                    "limit of {} (the largest error up to {})",
                    requirement_label(r),
                    human_time(r.at_s)
                ),
            )
        });
        let fig = plot::report::EnvelopeFigure {
            title: format!(
                "{}: horizontal position error over the mission, {} members",
                f.part, e.members
            ),
            y_label: "horizontal position error (m)".into(),
            t_s: &e.t_s,
            median: &e.median,
            low: &e.low,
            high: &e.high,
            band_label: format!(
                "{:.1}th … {:.1}th percentile (central 95 % of the members)",
                100.0 * BAND.0,
                100.0 * BAND.1
            ),
            limit,
        };
        out.push((
            f.figures[0].clone(),
            plot::report::draw_envelope(&png("e.png"), &fig)?,
        ));
        let label = format!("{} simulated still (member 0)", f.part);
        out.push((
            f.figures[1].clone(),
            plot::allan::render_plot(&png("a.png"), &label, &f.allan.columns)?,
        ));
    }
    Ok(out)
}

/// The stacked budget bars of the finalists.
fn budget_figure(report: &Report) -> Result<Vec<u8>> {
    let req = report
        .table
        .requirements
        .first()
        .ok_or_else(|| anyhow!("no requirement"))?;
    let unit = match req.metric {
        NavMetric::HorizontalPosition => "m",
        NavMetric::HorizontalVelocity => "m/s",
        NavMetric::Tilt | NavMetric::Levelling => "°",
    };
    let sig = accelsim::analysis::allan_report::sig;
    let bars: Vec<plot::report::BudgetBar> = report
        .finalists
        .iter()
        .filter_map(|f| {
            let b = f.budget.as_ref()?;
            let p = report
                .table
                .rows
                .iter()
                .find(|r| r.part == f.part)
                .and_then(|r| r.per.first())
                .map_or(f64::NAN, |a| a.value_at_percentile);
            Some(plot::report::BudgetBar {
                part: format!("{}. {}", f.rank, f.part),
                note: format!(
                    "rms with every term on {} {unit}, p{:.0} {} {unit}; additivity Σ s / mean square {:.2}",
                    sig(b.mean_square_all.sqrt(), 4),
                    100.0 * req.percentile,
                    sig(p, 4),
                    b.additivity
                ),
                shares: b.lines.iter().map(|l| (l.term.clone(), l.share)).collect(),
            })
        })
        .collect();
    plot::report::draw_budget(
        Path::new("budget.png"),
        &format!(
            "Error budget of {} @ {}: one-at-a-time runs",
            req.metric.name(),
            human_time(req.at_s)
        ),
        &bars,
    )
}

/// [outputs] Every file staged, the summary printed, then all put in place together.
fn write(dir: &Path, report: &Report) -> Result<()> {
    let figs = figures(report)?;
    let md = report.to_markdown();
    let html = crate::report_html::page(report, &md, &figs);
    let json = serde_json::to_string_pretty(report)? + "\n";
    if !dir.exists() {
        std::fs::create_dir(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    let mut outs = crate::outputs::Outputs::new();
    outs.put(
        &dir.join("report.html"),
        html.as_bytes(),
        format!("wrote {}", dir.join("report.html").display()),
    )?;
    outs.put(&dir.join("report.md"), md.as_bytes(), String::new())?;
    outs.put(&dir.join("report.json"), json.as_bytes(), String::new())?;
    for (name, bytes) in &figs {
        outs.put(&dir.join(name), bytes, String::new())?;
    }
    out!(
        "{}\n{}",
        report.table.heading(),
        report.table.table().to_markdown()
    );
    crate::outputs::stdout_flush();
    outs.commit()?;
    eprintln!(
        "and report.md, report.json and {} figures in {}",
        figs.len(),
        dir.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shell_words_are_quoted_only_when_needed() {
        assert_eq!(sh("-20degC..60degC"), "-20degC..60degC");
        assert_eq!(sh("my part.toml"), "'my part.toml'");
        assert_eq!(sh("it's"), "'it'\\''s'");
    }

    #[test]
    fn file_names_are_distinct() {
        let n = file_names(3);
        let mut d = n.clone();
        d.sort();
        d.dedup();
        assert_eq!(d.len(), n.len());
    }
}
