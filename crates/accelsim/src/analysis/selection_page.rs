//! The selection report of `accelsim report` as one value: the decision table
//! ([`crate::analysis::selection_report::DecisionTable`], the same as `compare` gives), per
//! finalist the error budget, the navigation error envelope over time and the Allan
//! deviation of a simulated still output, each part's spec sources, and the command lines
//! that reproduce every number; with a Markdown renderer ([`Report::to_markdown`]).
//!
//! **Envelope** ([`Envelope::horizontal_position`]): at each trace time t the members'
//! horizontal position errors e_k(t) = |(δE, δN)| are sorted and read at the median and at
//! the 2.5th and 97.5th percentiles (linear interpolation between order statistics,
//! [`crate::analysis::montecarlo::percentile`]): the band holds the central 95 % of the
//! members at each time. With n members the outer percentiles are order statistics of a
//! small sample (n = 20: between the smallest two and the largest two), so the band is
//! itself uncertain by about one member's spacing.

use std::fmt::Write as _;

use serde::Serialize;

use crate::analysis::allan_report::{sig, AllanReport};
use crate::analysis::montecarlo::percentile;
use crate::analysis::selection::{Budget, NavMember, NavRequirement};
use crate::analysis::selection_report::{
    budget_text, human_time, requirement_label, DecisionTable,
};
use crate::report::Table;
use crate::spec::units::STANDARD_GRAVITY_MPS2;
use crate::spec::Spec;

/// Lower and upper percentile of the envelope's band (the central 95 %).
pub const BAND: (f64, f64) = (0.025, 0.975);

/// A navigation error over mission time: median and the central-95 % band over members.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Envelope {
    /// Which error, with its unit.
    pub metric: String,
    /// Mission times (after the alignment), s.
    pub t_s: Vec<f64>,
    /// Median over the members at each time.
    pub median: Vec<f64>,
    /// [`BAND`].0 percentile at each time.
    pub low: Vec<f64>,
    /// [`BAND`].1 percentile at each time.
    pub high: Vec<f64>,
    /// Members behind each point.
    pub members: usize,
}

impl Envelope {
    /// The horizontal position error |(δE, δN)| of the members' traces (module docs). Every
    /// member must carry a trace at the same times; the shortest trace sets the length.
    pub fn horizontal_position(members: &[NavMember]) -> Envelope {
        let len = members.iter().map(|m| m.nav.trace.len()).min().unwrap_or(0);
        let mut env = Envelope {
            metric: "horizontal position error (m)".into(),
            t_s: Vec::with_capacity(len),
            median: Vec::with_capacity(len),
            low: Vec::with_capacity(len),
            high: Vec::with_capacity(len),
            members: members.len(),
        };
        for j in 0..len {
            let mut v: Vec<f64> = members
                .iter()
                .map(|m| {
                    let p = m.nav.trace[j].position_en_m;
                    p[0].hypot(p[1])
                })
                .collect();
            v.sort_by(|a, b| a.total_cmp(b));
            env.t_s.push(members[0].nav.trace[j].t_s);
            env.median.push(percentile(&v, 0.5));
            env.low.push(percentile(&v, BAND.0));
            env.high.push(percentile(&v, BAND.1));
        }
        env
    }
}

/// One figure a spec file gives and where it was read.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SourceLine {
    /// Dotted field path (e.g. `sensor.zero_g_offset`).
    pub field: String,
    /// Its citations (`[sources]` entries of the field, its bounds or axes).
    pub sources: Vec<String>,
    /// Every citation confirmed from a copy of the datasheet.
    pub confirmed: bool,
}

/// Where a part's figures come from (the spec file's `[sources]`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PartSources {
    /// Part name.
    pub part: String,
    /// The datasheet (document and revision).
    pub datasheet: String,
    /// Figures confirmed from a copy of the datasheet, and figures given.
    pub confirmed: (usize, usize),
    /// One line per figure.
    pub figures: Vec<SourceLine>,
    /// Figures the datasheet does not give (`part.not_given`).
    pub not_given: Vec<String>,
}

impl PartSources {
    /// The sources of `spec`.
    pub fn of(spec: &Spec) -> PartSources {
        PartSources {
            part: spec.name.clone(),
            datasheet: spec.datasheet.clone(),
            confirmed: spec.confirmed_count(),
            figures: spec
                .figures
                .iter()
                .map(|f| SourceLine {
                    field: f.clone(),
                    sources: spec
                        .citations(f)
                        .map(|(k, c)| {
                            let sub = k[f.len()..].trim_start_matches('.');
                            let mark = if c.confirmed { "" } else { " (not confirmed)" };
                            if sub.is_empty() {
                                format!("{}{mark}", c.source)
                            } else {
                                format!("{sub}: {}{mark}", c.source)
                            }
                        })
                        .collect(),
                    confirmed: spec.is_confirmed(f),
                })
                .collect(),
            not_given: spec
                .not_given
                .iter()
                .map(|n| format!("{} {}", n.field, n.note).trim().to_string())
                .collect(),
        }
    }
}

/// A finalist's figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Finalist {
    /// Rank in the decision table (1 = best).
    pub rank: usize,
    /// Part name.
    pub part: String,
    /// Sample rate of its runs, Hz.
    pub rate_hz: f64,
    /// Error budget of the first requirement.
    pub budget: Option<Budget>,
    /// Horizontal position error over the mission.
    pub envelope: Envelope,
    /// Allan deviation of member 0's simulated still output, per axis.
    pub allan: AllanReport,
    /// What the Allan record is (instance, temperature, duration).
    pub allan_record: String,
    /// File names of its figures: envelope, Allan.
    pub figures: [String; 2],
}

/// A command line behind some of the numbers.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReportCommand {
    /// What it reproduces.
    pub what: String,
    /// The shell command, as run from the folder the report was made in.
    pub command: String,
}

/// The whole report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    /// Heading.
    pub title: String,
    /// The requirements file.
    pub request_file: String,
    /// The command that made the report.
    pub made_by: String,
    /// Candidates ranked against the requirements (with the budget column).
    pub table: DecisionTable,
    /// The best candidates that can navigate, best first.
    pub finalists: Vec<Finalist>,
    /// Spec sources of every candidate.
    pub sources: Vec<PartSources>,
    /// Commands reproducing the numbers.
    pub commands: Vec<ReportCommand>,
    /// File names of the ranking and budget figures.
    pub figures: [String; 2],
    /// Notes (parts that cannot navigate, …).
    pub notes: Vec<String>,
}

/// µg per m/s².
const UG: f64 = 1e6 / STANDARD_GRAVITY_MPS2;

impl Report {
    /// The report in Markdown; figures referenced by file name (beside the Markdown file).
    pub fn to_markdown(&self) -> String {
        let mut o = String::new();
        let _ = writeln!(o, "# {}\n", self.title);
        let _ = writeln!(
            o,
            "Made by `{}` from `{}`. Every number below comes from the commands listed under \
             *Commands*; the part figures from the spec sources listed under *Sources*.\n",
            self.made_by, self.request_file
        );
        let _ = writeln!(o, "## Ranking\n\n{}\n", self.table.heading());
        o.push_str(&self.table.table().to_markdown());
        for n in &self.notes {
            let _ = writeln!(o, "\n{n}");
        }
        let _ = writeln!(
            o,
            "\nRanked by P(meets all), the fraction of members meeting every requirement, then by \
             the first requirement's percentile. ✓: the percentile is within the limit.\n"
        );
        let _ = writeln!(
            o,
            "![Ranking: each requirement's percentile per part against its limit]({})\n",
            self.figures[0]
        );
        self.budget_markdown(&mut o);
        for f in &self.finalists {
            finalist_markdown(&mut o, f, &self.table.requirements);
        }
        self.sources_markdown(&mut o);
        o
    }

    fn budget_markdown(&self, o: &mut String) {
        let Some(req) = self.table.requirements.first() else {
            return;
        };
        let _ = writeln!(
            o,
            "## Error budget of {} @ {}\n\nShares of the mean square from one-at-a-time runs \
             (docs/SELECTION.md, *Error budget*).\n\n![Error budget: shares of the mean square per term, one bar per finalist]({})\n",
            req.metric.name(),
            human_time(req.at_s),
            self.figures[1]
        );
        for f in &self.finalists {
            if let Some(b) = &f.budget {
                let _ = writeln!(o, "{}:\n\n```text\n{}```\n", f.part, budget_text(b, req));
            }
        }
    }

    fn sources_markdown(&self, o: &mut String) {
        let _ = writeln!(o, "## Commands\n");
        for c in &self.commands {
            let _ = writeln!(o, "{}:\n\n```sh\n{}\n```\n", c.what, c.command);
        }
        let _ = writeln!(o, "## Sources\n");
        for s in &self.sources {
            let _ = writeln!(
                o,
                "### {}\n\n{} — {} of {} figures confirmed from a copy of the datasheet.\n",
                s.part, s.datasheet, s.confirmed.0, s.confirmed.1
            );
            o.push_str(&sources_table(s).to_markdown());
            if !s.not_given.is_empty() {
                let _ = writeln!(
                    o,
                    "\nNot given by the datasheet: {}.",
                    s.not_given.join("; ")
                );
            }
            o.push('\n');
        }
    }
}

/// A part's sources as a table: figure, source(s), confirmed.
pub fn sources_table(s: &PartSources) -> Table {
    Table::new(
        &["figure", "source", "confirmed"],
        s.figures
            .iter()
            .map(|f| {
                vec![
                    f.field.clone(),
                    if f.sources.is_empty() {
                        "(no source)".into()
                    } else {
                        f.sources.join("; ")
                    },
                    if f.confirmed { "yes" } else { "no" }.into(),
                ]
            })
            .collect(),
    )
}

/// The noise fit of an Allan report per axis: white noise ν (µg/√Hz), bias instability B
/// (µg, F/0.6643), random walk K (µg·√Hz), "—" where the term is not identified.
pub fn allan_table(a: &AllanReport) -> Table {
    let cell = |c: &crate::analysis::allan::Component, scale: f64| {
        if c.resolved && c.value > 0.0 {
            format!(
                "{} ± {}",
                sig(c.value * scale, 3),
                sig(c.std_error * scale, 2)
            )
        } else {
            "—".into()
        }
    };
    let rows = a
        .columns
        .iter()
        .map(|c| match &c.analysis.fit {
            Some(f) => vec![
                c.name.clone(),
                cell(&f.white, UG),
                cell(&f.floor, UG / crate::analysis::allan::FLICKER_FLOOR_PER_B),
                cell(&f.random_walk, UG),
            ],
            None => vec![c.name.clone(), "—".into(), "—".into(), "—".into()],
        })
        .collect();
    Table::new(
        &[
            "axis",
            "white noise ν (µg/√Hz)",
            "bias instability B (µg)",
            "random walk K (µg·√Hz)",
        ],
        rows,
    )
}

/// The finalist's section: the requirement lines, the envelope and the Allan curve.
fn finalist_markdown(o: &mut String, f: &Finalist, reqs: &[NavRequirement]) {
    let _ = writeln!(o, "## {}. {} ({} Hz)\n", f.rank, f.part, f.rate_hz);
    let e = &f.envelope;
    if let (Some(t), Some(m), Some(h)) = (e.t_s.last(), e.median.last(), e.high.last()) {
        let _ = writeln!(
            o,
            "Horizontal position error at {:.2} min: median {} m, 97.5th percentile {} m \
             ({} members).",
            t / 60.0,
            sig(*m, 3),
            sig(*h, 3),
            e.members
        );
    }
    for r in reqs {
        let _ = writeln!(o, "Requirement: {}.", requirement_label(r));
    }
    let _ = writeln!(
        o,
        "\n![{}: horizontal position error over the mission, median and central 95 % of the members]({})\n\nAllan deviation of {}:\n\n![{}: Allan deviation of the simulated still output, fit and confidence band]({})\n",
        f.part, f.figures[0], f.allan_record, f.part, f.figures[1]
    );
    o.push_str(&allan_table(&f.allan).to_markdown());
    o.push('\n');
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::strapdown::{NavPoint, NavSummary};

    fn member(k: usize, scale: f64) -> NavMember {
        NavMember {
            index: k,
            operating_c: 25.0,
            calibration: None,
            nav: NavSummary {
                trace: (0..3)
                    .map(|j| NavPoint {
                        t_s: j as f64 * 10.0,
                        position_en_m: [3.0 * scale * j as f64, 4.0 * scale * j as f64],
                        ..NavPoint::default()
                    })
                    .collect(),
                ..NavSummary::default()
            },
        }
    }

    #[test]
    fn envelope_reads_the_median_and_band_of_the_horizontal_error() {
        // Members 1…5 at each time: |e| = 5·k·j; median 15·j, band by interpolation.
        let m: Vec<NavMember> = (1..=5).map(|k| member(k, k as f64)).collect();
        let e = Envelope::horizontal_position(&m);
        assert_eq!(e.t_s, [0.0, 10.0, 20.0]);
        assert_eq!(e.median, [0.0, 15.0, 30.0]);
        // 2.5th percentile of 5, 10, …, 25: x = 0.1 → 5 + 0.1·5.
        assert!((e.low[1] - 5.5).abs() < 1e-12 && (e.high[1] - 24.5).abs() < 1e-12);
    }

    #[test]
    fn sources_of_a_catalog_part_name_each_figure() {
        let spec = crate::spec::catalog::get("ADXL355").unwrap().unwrap();
        let s = PartSources::of(&spec);
        assert_eq!(s.figures.len(), spec.figures.len());
        assert!(s.figures.iter().all(|f| !f.sources.is_empty()), "{s:?}");
        assert_eq!(sources_table(&s).rows.len(), s.figures.len());
    }
}
