//! The selection's results as values: the decision table of candidate parts against
//! navigation requirements (P(meets all), each requirement's percentile, the dominant
//! error terms) and the text of an error budget, with text, Markdown and CSV renderers.
//!
//! Ranking rule: P(meets all) descending, then the first requirement's percentile
//! ascending; a part that cannot navigate (fewer than three axes) ranks last as n/a.

use serde::Serialize;

use crate::analysis::selection::{Assessment, Budget, NavMetric, NavRequirement};
use crate::report::Table;

/// One candidate's results.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DecisionRow {
    /// Part name.
    pub part: String,
    /// Fraction of members meeting every requirement (None: the part cannot navigate,
    /// e.g. fewer than three axes).
    pub p_all: Option<f64>,
    /// Per requirement (empty when `p_all` is None).
    pub per: Vec<Assessment>,
    /// Error budget of the first requirement (when asked for).
    pub budget: Option<Budget>,
    /// The spec lacks figures that were taken as zero (`--missing zero`): the row reads
    /// optimistic and is marked † (the table's notes name the figures).
    pub lacks_figures: bool,
}

/// Candidates against navigation requirements, best first.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DecisionTable {
    /// Members per candidate.
    pub members: usize,
    /// The design in words (calibration, temperatures, alignment, mission, vertical).
    pub settings: String,
    /// The requirements.
    pub requirements: Vec<NavRequirement>,
    /// Whether the table has a dominant-terms column.
    pub with_budget: bool,
    /// The candidates, best first.
    pub rows: Vec<DecisionRow>,
    /// One line per part that lacks figures: which, and what they became.
    pub notes: Vec<String>,
}

impl DecisionTable {
    /// Sorts `rows` by the ranking rule (module docs).
    pub fn new(
        mut rows: Vec<DecisionRow>,
        requirements: Vec<NavRequirement>,
        settings: String,
        members: usize,
        with_budget: bool,
    ) -> DecisionTable {
        let first = |r: &DecisionRow| {
            r.per
                .first()
                .map_or(f64::INFINITY, |a| a.value_at_percentile)
        };
        rows.sort_by(|a, b| {
            b.p_all
                .unwrap_or(-1.0)
                .total_cmp(&a.p_all.unwrap_or(-1.0))
                .then_with(|| first(a).total_cmp(&first(b)))
        });
        DecisionTable {
            members,
            settings,
            requirements,
            with_budget,
            rows,
            notes: Vec::new(),
        }
    }

    /// The line above the table.
    pub fn heading(&self) -> String {
        format!("{} members per candidate; {}", self.members, self.settings)
    }

    /// rank, part, P(meets all), the percentile per requirement (✓ met, ✗ not), and with
    /// a budget the three dominant terms.
    pub fn table(&self) -> Table {
        let mut columns = vec!["rank".to_string(), "part".into(), "P(meets all)".into()];
        columns.extend(self.requirements.iter().map(requirement_label));
        if self.with_budget {
            columns.push(format!(
                "dominant terms ({})",
                self.requirements[0].metric.name()
            ));
        }
        let rows = self
            .rows
            .iter()
            .enumerate()
            .map(|(k, r)| {
                let mut l = vec![
                    (k + 1).to_string(),
                    if r.lacks_figures {
                        format!("{} †", r.part)
                    } else {
                        r.part.clone()
                    },
                    r.p_all
                        .map_or("n/a".to_string(), |p| format!("{:.1} %", 100.0 * p)),
                ];
                if r.p_all.is_none() {
                    l.extend(self.requirements.iter().map(|_| "n/a".to_string()));
                }
                for a in &r.per {
                    let mark = if a.met { "✓" } else { "✗" };
                    l.push(format!("{:.4} {mark}", a.value_at_percentile));
                }
                if self.with_budget {
                    l.push(
                        r.budget
                            .as_ref()
                            .map_or("n/a".to_string(), |b| b.dominant(3)),
                    );
                }
                l
            })
            .collect();
        Table { columns, rows }
    }

    /// The heading and the table with right-aligned columns.
    pub fn to_text(&self) -> String {
        let mut out = format!("{}\n{}", self.heading(), self.table().to_aligned_text());
        for n in &self.notes {
            out.push_str(&format!("† {n}\n"));
        }
        out
    }
}

/// The error budget of `req` as text: one line per term, largest share first, and the
/// additivity check.
pub fn budget_text(b: &Budget, req: &NavRequirement) -> String {
    let mut out = format!(
        "error budget of {} @ {} (one-at-a-time runs, shares of the mean square):\n",
        req.metric.name(),
        human_time(req.at_s)
    );
    for l in b.ranked() {
        out.push_str(&format!(
            "  {:<48} {:>6.1} %   rms alone {:.5}\n",
            l.term,
            100.0 * l.share,
            l.mean_square.sqrt()
        ));
    }
    out.push_str(&format!(
        "  additivity Σ s / mean square with every term on = {:.3} (1: the terms add in quadrature)\n",
        b.additivity
    ));
    out
}

/// Short label of a requirement for table headers, e.g. `p95 pos@1h ≤ 5000 m`.
pub fn requirement_label(r: &NavRequirement) -> String {
    let (what, unit) = match r.metric {
        NavMetric::HorizontalPosition => ("pos", "m"),
        NavMetric::HorizontalVelocity => ("vel", "m/s"),
        NavMetric::Tilt => ("tilt", "°"),
        NavMetric::Levelling => ("level", "°"),
    };
    format!(
        "p{:.0} {what}@{} ≤ {} {unit}",
        100.0 * r.percentile,
        human_time(r.at_s),
        r.limit
    )
}

/// A mission time as `1h`, `10min` or `30s`.
pub fn human_time(s: f64) -> String {
    if s >= 3600.0 && (s / 3600.0).fract() == 0.0 {
        format!("{}h", s / 3600.0)
    } else if s >= 60.0 && (s / 60.0).fract() == 0.0 {
        format!("{}min", s / 60.0)
    } else {
        format!("{s}s")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_and_times() {
        let r = NavRequirement {
            metric: NavMetric::HorizontalPosition,
            limit: 5000.0,
            at_s: 3600.0,
            percentile: 0.95,
        };
        assert_eq!(requirement_label(&r), "p95 pos@1h ≤ 5000 m");
        assert_eq!(human_time(600.0), "10min");
        assert_eq!(human_time(90.0), "90s");
    }

    #[test]
    fn ranks_by_p_all_and_puts_na_last() {
        let row = |part: &str, p: Option<f64>| DecisionRow {
            lacks_figures: false,
            part: part.into(),
            p_all: p,
            per: Vec::new(),
            budget: None,
        };
        let t = DecisionTable::new(
            vec![row("a", None), row("b", Some(0.5)), row("c", Some(0.9))],
            Vec::new(),
            "s".into(),
            10,
            false,
        );
        let order: Vec<&str> = t.rows.iter().map(|r| r.part.as_str()).collect();
        assert_eq!(order, ["c", "b", "a"]);
        assert_eq!(t.table().rows[2][2], "n/a");
    }
}
