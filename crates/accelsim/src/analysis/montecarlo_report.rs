//! Monte Carlo results as values: the statistics of one part's run
//! ([`McStatistics`]: mean, σ, 5th and 95th percentile of each metric of
//! [`crate::analysis::montecarlo`]) and the ranking of candidates against requirements
//! ([`Ranking`]: P(all requirements met) and, per requirement, P(met) and the 95th
//! percentile) — what `accelsim montecarlo` and `accelsim compare` print.
//!
//! σ is the sample standard deviation (n − 1); percentiles interpolate linearly between
//! order statistics ([`percentile`]). Both types are `serde`-serialisable (JSON:
//! `serde_json`); `to_text` gives the CLI's text, `table` / `members_table` a [`Table`]
//! for Markdown or CSV.

use serde::Serialize;

use crate::analysis::montecarlo::{assess, percentile, McConfig, Metrics, Requirement};
use crate::report::Table;
use crate::spec::units::STANDARD_GRAVITY_MPS2 as G0;
use crate::spec::AxisSet;

/// Mean, σ and percentiles of one metric over the parts.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct QuantityStats {
    /// What (with its unit), e.g. `bias x (mg)`.
    pub quantity: String,
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation.
    pub sigma: f64,
    /// 5th percentile.
    pub p5: f64,
    /// 95th percentile.
    pub p95: f64,
}

impl QuantityStats {
    /// Statistics of `v`; `None` if empty.
    pub fn of(quantity: String, v: &[f64]) -> Option<QuantityStats> {
        if v.is_empty() {
            return None;
        }
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        let sigma = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt();
        let mut sv = v.to_vec();
        sv.sort_by(|a, b| a.total_cmp(b));
        Some(QuantityStats {
            quantity,
            mean,
            sigma,
            p5: percentile(&sv, 0.05),
            p95: percentile(&sv, 0.95),
        })
    }
}

/// One part's Monte Carlo run, summarised.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct McStatistics {
    /// Part name.
    pub part: String,
    /// Parts simulated.
    pub members: usize,
    /// Run length, s.
    pub duration_s: f64,
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Master seed.
    pub seed: u64,
    /// Wall-clock time of the run, s (the only figure that is not reproducible).
    pub elapsed_s: f64,
    /// One row per metric.
    pub rows: Vec<QuantityStats>,
    /// The saturation margin of part 0 when the scenario exceeds the range (< 0).
    pub saturation_margin: Option<f64>,
    /// The figures the spec lacks (or gives as typical only) and what they became, as
    /// the caller words it (`None`: none missing).
    pub missing_note: Option<String>,
}

impl McStatistics {
    /// The statistics of `members` (a run of `cfg` of part `name` with sensed `axes`).
    pub fn new(
        name: &str,
        axes: AxisSet,
        members: &[Metrics],
        cfg: &McConfig,
        elapsed_s: f64,
    ) -> McStatistics {
        let m = members;
        let d = cfg.duration_s;
        let mut rows = Vec::new();
        let mut add = |q: String, v: Vec<f64>| rows.extend(QuantityStats::of(q, &v));
        for ax in axes.iter() {
            let i = ax as usize;
            add(
                format!("bias {} (mg)", ax.letter()),
                m.iter().map(|x| x.bias_mps2[i] / G0 * 1e3).collect(),
            );
        }
        for ax in axes.iter() {
            let i = ax as usize;
            add(
                format!("scale error {} (%)", ax.letter()),
                m.iter().map(|x| x.scale_error[i] * 100.0).collect(),
            );
        }
        add(
            "tilt error (deg)".into(),
            m.iter().filter_map(|x| x.tilt_error_deg).collect(),
        );
        add(
            format!("velocity drift @ {d} s (m/s)"),
            m.iter().map(|x| x.velocity_drift_mps).collect(),
        );
        add(
            format!("position drift @ {d} s (m)"),
            m.iter().map(|x| x.position_drift_m).collect(),
        );
        add(
            "output noise, noisiest axis (mg)".into(),
            m.iter().map(|x| x.noise_mps2 / G0 * 1e3).collect(),
        );
        McStatistics {
            part: name.to_string(),
            members: m.len(),
            duration_s: d,
            rate_hz: cfg.rate_hz,
            seed: cfg.seed,
            elapsed_s,
            rows,
            saturation_margin: m
                .iter()
                .any(|x| x.saturation_margin < 0.0)
                .then(|| m[0].saturation_margin),
            missing_note: None,
        }
    }

    /// The report as the CLI prints it.
    pub fn to_text(&self) -> String {
        let mut out = self
            .missing_note
            .as_ref()
            .map_or(String::new(), |n| format!("{n}\n"));
        out += &format!(
            "{}: {} parts × {} s at {} Hz ({} samples each) in {:.2} s, seed {}\n",
            self.part,
            self.members,
            self.duration_s,
            self.rate_hz,
            (self.duration_s * self.rate_hz).round(),
            self.elapsed_s,
            self.seed
        );
        out.push_str(&format!(
            "{:<26} {:>12} {:>12} {:>12} {:>12}\n",
            "quantity", "mean", "σ", "p5", "p95"
        ));
        for r in &self.rows {
            out.push_str(&format!(
                "{:<26} {:>12.5} {:>12.5} {:>12.5} {:>12.5}\n",
                r.quantity, r.mean, r.sigma, r.p5, r.p95
            ));
        }
        if let Some(margin) = self.saturation_margin {
            out.push_str(&format!("warning: the scenario exceeds {}'s measurement range (margin {:.1} %): the output saturates\n", self.part, 100.0 * margin));
        }
        out
    }
}

/// Every member's metrics as a table, in the units of the statistics' rows: bias in mg,
/// scale error in %, tilt in degrees, drifts in m/s and m, noise in mg; the saturation
/// margin a fraction of the range, as a `saturation_margin=` requirement states it.
pub fn members_table(members: &[Metrics]) -> Table {
    let columns = [
        "index",
        "bias_x_mg",
        "bias_y_mg",
        "bias_z_mg",
        "scale_error_x_pct",
        "scale_error_y_pct",
        "scale_error_z_pct",
        "tilt_deg",
        "velocity_drift_mps",
        "position_drift_m",
        "noise_mg",
        "saturation_margin",
    ];
    let rows = members
        .iter()
        .map(|x| {
            vec![
                x.index.to_string(),
                (x.bias_mps2[0] / G0 * 1e3).to_string(),
                (x.bias_mps2[1] / G0 * 1e3).to_string(),
                (x.bias_mps2[2] / G0 * 1e3).to_string(),
                (x.scale_error[0] * 100.0).to_string(),
                (x.scale_error[1] * 100.0).to_string(),
                (x.scale_error[2] * 100.0).to_string(),
                x.tilt_error_deg.map_or(String::new(), |t| t.to_string()),
                x.velocity_drift_mps.to_string(),
                x.position_drift_m.to_string(),
                (x.noise_mps2 / G0 * 1e3).to_string(),
                x.saturation_margin.to_string(),
            ]
        })
        .collect();
    Table::new(&columns, rows)
}

/// A requirement as reported: its name, limit and the percentile that matters for it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Limit {
    /// e.g. `tilt (deg)`.
    pub name: String,
    /// e.g. `0.1°`.
    pub limit: String,
    /// The limit with its comparison ([`Requirement::bound`]), e.g. `≤ 0.1°`, `≥ 0.2`.
    pub bound: String,
    /// The percentile reported for it ([`Requirement::tail`]): 0.95 for a "≤" limit,
    /// 0.05 for the saturation margin's "≥".
    pub tail: f64,
}

/// One candidate in the ranking.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RankRow {
    /// 1 = best.
    pub rank: usize,
    /// Part name.
    pub part: String,
    /// Some member saturates in the scenario.
    pub saturates: bool,
    /// P(every requirement met); `None` if a requirement does not apply to the part.
    pub p_all: Option<f64>,
    /// Per requirement: P(met) and the [`Limit::tail`] percentile of its metric (noise
    /// in mg): the 95th for a "≤" limit, the 5th for the saturation margin.
    pub per_requirement: Vec<(Option<f64>, Option<f64>)>,
    /// The sample rate the part ran at, Hz (a digital part: its output data rate).
    pub rate_hz: f64,
}

/// Candidates ranked by P(all), then by the first requirement's reported percentile.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Ranking {
    /// Parts per candidate.
    pub members: usize,
    /// Run length, s.
    pub duration_s: f64,
    /// Requested sample rate, Hz (each digital part runs at its lowest ODR ≥ it: see the rows).
    pub rate_hz: f64,
    /// `still` or `scenario`.
    pub drive: &'static str,
    /// The requirements.
    pub requirements: Vec<Limit>,
    /// The candidates, best first.
    pub rows: Vec<RankRow>,
    /// Per candidate with missing figures, what they became (the caller's words; a
    /// candidate whose figures were taken as perfect carries † in its name).
    pub notes: Vec<String>,
}

impl Ranking {
    /// Ranks `candidates` (name, sample rate in Hz, members' metrics) against `reqs`.
    pub fn new(
        candidates: &[(String, f64, Vec<Metrics>)],
        reqs: &[Requirement],
        cfg: &McConfig,
        drive: &'static str,
    ) -> Ranking {
        let mut rows: Vec<RankRow> = candidates
            .iter()
            .map(|(name, rate_hz, m)| {
                let (all, per) = assess(m, reqs);
                let per = reqs
                    .iter()
                    .zip(per)
                    .map(|(r, (p, v))| (p, v.map(|x| display_value(r, x))))
                    .collect();
                RankRow {
                    rank: 0,
                    part: name.clone(),
                    saturates: m.iter().any(|x| x.saturation_margin < 0.0),
                    p_all: all,
                    per_requirement: per,
                    rate_hz: *rate_hz,
                }
            })
            .collect();
        rows.sort_by(|x, y| {
            y.p_all
                .unwrap_or(-1.0)
                .total_cmp(&x.p_all.unwrap_or(-1.0))
                .then_with(|| {
                    let p = |r: &RankRow| r.per_requirement[0].1.unwrap_or(f64::INFINITY);
                    p(x).total_cmp(&p(y))
                })
        });
        for (k, r) in rows.iter_mut().enumerate() {
            r.rank = k + 1;
        }
        Ranking {
            members: cfg.members,
            duration_s: cfg.duration_s,
            rate_hz: cfg.rate_hz,
            drive,
            requirements: reqs
                .iter()
                .map(|r| Limit {
                    name: r.name().to_string(),
                    limit: limit_text(r),
                    bound: r.bound(),
                    tail: r.tail(),
                })
                .collect(),
            rows,
            notes: Vec::new(),
        }
    }

    /// The line above the table.
    pub fn heading(&self) -> String {
        format!(
            "{} parts per candidate, {} s at {} Hz, {}; limits: {}",
            self.members,
            self.duration_s,
            self.rate_hz,
            self.drive,
            self.requirements
                .iter()
                .map(|r| format!("{} {}", r.name, r.bound))
                .collect::<Vec<_>>()
                .join(", ")
        )
    }

    /// rank, part, P(all), then P(…) and the reported percentile (p95, or p5 for the
    /// saturation margin) per requirement, then the part's rate.
    pub fn table(&self) -> Table {
        let fmt_p = |p: Option<f64>| p.map_or("n/a".to_string(), |v| format!("{:.1} %", 100.0 * v));
        let fmt_v = |v: Option<f64>| v.map_or("n/a".to_string(), |x| format!("{x:.4}"));
        let mut columns = vec!["rank".to_string(), "part".into(), "P(all)".into()];
        for r in &self.requirements {
            columns.push(format!("P({})", r.name));
            columns.push(format!("p{:.0} {}", 100.0 * r.tail, r.name));
        }
        columns.push("rate Hz".into());
        let rows = self
            .rows
            .iter()
            .map(|r| {
                let mut line = vec![
                    r.rank.to_string(),
                    format!(
                        "{}{}",
                        r.part,
                        if r.saturates { " (saturates!)" } else { "" }
                    ),
                    fmt_p(r.p_all),
                ];
                for (p, v) in &r.per_requirement {
                    line.push(fmt_p(*p));
                    line.push(fmt_v(*v));
                }
                line.push(format!("{}", r.rate_hz));
                line
            })
            .collect();
        Table { columns, rows }
    }

    /// Heading and a right-aligned text table.
    pub fn to_text(&self) -> String {
        let mut out = self.heading() + "\n";
        out.push_str(&self.table().to_aligned_text());
        for n in &self.notes {
            out.push_str(&format!("† {n}\n"));
        }
        out
    }
}

/// A metric in its display unit (noise in mg, the others as they are).
fn display_value(r: &Requirement, x: f64) -> f64 {
    match r {
        Requirement::NoiseMps2(_) => x / G0 * 1e3,
        _ => x,
    }
}

/// A requirement's limit as text, e.g. `0.1°`, `1 m/s`, `2.0000 mg`.
pub fn limit_text(r: &Requirement) -> String {
    match r {
        Requirement::TiltDeg(x) => format!("{x}°"),
        Requirement::VelocityMps(x) => format!("{x} m/s"),
        Requirement::PositionM(x) => format!("{x} m"),
        Requirement::NoiseMps2(x) => format!("{:.4} mg", x / G0 * 1e3),
        Requirement::SaturationMargin(x) => format!("margin ≥ {x}"),
    }
}
