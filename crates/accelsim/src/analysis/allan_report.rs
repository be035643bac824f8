//! An Allan-deviation run of a recording as one value: per column the overlapping ADEV
//! σ̂(τ) with χ² confidence intervals and the fit σ²(τ) = ν²/(2τ) + F² + K²·τ/3 (NIST
//! SP 1065; IEEE Std 952; with a low-pass's tail c₃/τ² where one shapes the record), as
//! [`crate::analysis::allan::analyse`] computes it.
//!
//! [`AllanReport`] is `serde`-serialisable (JSON: `serde_json`); [`AllanReport::to_text`]
//! is the report `accelsim allan` prints, [`AllanReport::table`] the τ table (CSV in SI
//! units through [`Table::to_csv`], or Markdown).

use std::fmt::Write as _;

use serde::Serialize;

use crate::analysis::allan::{Analysis, Component, NoiseFit, TermStatus, FLICKER_FLOOR_PER_B};
use crate::report::Table;
use crate::spec::units::STANDARD_GRAVITY_MPS2;

/// µg per m/s².
const UG: f64 = 1e6 / STANDARD_GRAVITY_MPS2;

/// One analysed column.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AllanColumn {
    /// Column name in the recording.
    pub name: String,
    /// ADEV points and noise fit, in m/s² (ν in m/s²/√Hz, K in m/s^2.5).
    pub analysis: Analysis,
    /// The τ range the fit used and why (`None` without a fit).
    pub tau_range_note: Option<String>,
    /// Terms not identified over that range, each with the reason.
    pub not_identified: Vec<String>,
    /// Warnings about the record (e.g. sampled faster than its bandwidth).
    pub warnings: Vec<String>,
}

/// The ADEV at τ₀ below this fraction of the white line ν/√(2τ₀) is reported as
/// "sampled faster than the bandwidth".
pub const TAU0_WHITE_WARNING: f64 = 0.7;

impl AllanColumn {
    /// One analysed column, with the notes its report carries derived from the fit.
    pub fn new(name: String, analysis: Analysis) -> AllanColumn {
        let (tau_range_note, not_identified, warnings) = match &analysis.fit {
            None => (None, Vec::new(), Vec::new()),
            Some(f) => (Some(range_note(f)), not_identified(f), warnings(f)),
        };
        AllanColumn {
            name,
            analysis,
            tau_range_note,
            not_identified,
            warnings,
        }
    }
}

fn range_note(f: &NoiseFit) -> String {
    // The fitted c₃ itself is poorly determined (its τ are where the deficit is small), so
    // only its presence is reported: it is there to keep the deficit out of ν.
    let tail = if f.low_pass_term != 0.0 {
        "; the low-pass's tail c₃/τ² fitted beside the noise over the rest, so that its deficit is not read as less white noise"
    } else {
        ""
    };
    if f.excluded_short > 0 {
        format!(
            "the {} shortest τ left out — a low-pass shapes them (each σ̂² over 2 standard errors of the difference off the fit of the longer τ){tail}",
            f.excluded_short
        )
    } else if f.low_pass_term != 0.0 {
        format!("every τ with σ̂ > 0{tail}")
    } else {
        "every τ with σ̂ > 0 (no low-pass shaping detected)".to_string()
    }
}

fn warnings(f: &NoiseFit) -> Vec<String> {
    let mut w = Vec::new();
    if f.tau0_white_ratio.is_finite() && f.tau0_white_ratio < TAU0_WHITE_WARNING {
        w.push(format!(
            "sampled faster than the bandwidth — the ADEV at τ₀ = 1/f_s is {} of the white line ν/√(2τ₀); the short τ show the output filter, not the noise model",
            sig(f.tau0_white_ratio, 2)
        ));
    }
    // The weighted residuals of a model that fits sum to about one per point, less where
    // neighbouring τ share data (0.2 … 0.9 per point in simulated and real records); far
    // above χ²'s 99.9 % point for as many degrees of freedom as points, it does not fit.
    let k = f.points as f64;
    if f.points > 0 && f.chi2 > crate::analysis::allan::chi2_quantile(POOR_FIT_QUANTILE, k) {
        w.push(format!(
            "the model does not fit these τ: χ² = {} over {} points, above {}, the {} % point of χ² with {} degrees of freedom; the terms it reports are not to be trusted (fit more τ — the octaves, by default — or a longer record)",
            sig(f.chi2, 3),
            f.points,
            sig(crate::analysis::allan::chi2_quantile(POOR_FIT_QUANTILE, k), 3),
            100.0 * POOR_FIT_QUANTILE,
            f.points
        ));
    }
    w
}

/// Quantile of χ² (with as many degrees of freedom as fitted points) above which the fit's
/// weighted residuals say the model does not fit.
pub const POOR_FIT_QUANTILE: f64 = 0.999;

fn not_identified(f: &NoiseFit) -> Vec<String> {
    [
        (&f.white, "white noise"),
        (&f.floor, "bias instability"),
        (&f.random_walk, "random walk"),
    ]
    .iter()
    .filter(|(c, _)| !c.resolved)
    .map(|(c, n)| format!("{n} ({})", why(c)))
    .collect()
}

/// Why a term is not identified.
fn why(c: &Component) -> String {
    match c.status {
        TermStatus::Identified => "identified".into(),
        TermStatus::Zero => "fitted 0".into(),
        TermStatus::Unresolved => "value < 2 standard errors".into(),
        TermStatus::NeverDominant => "dominates at no τ".into(),
        TermStatus::SlopeMismatch { data, model } => {
            format!("where it dominates the data slope is {data:+.3}, the model's {model:+.3}")
        }
    }
}

/// The whole result of an Allan run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AllanReport {
    /// File name as given.
    pub path: String,
    /// Samples per column.
    pub samples: usize,
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Where the rate came from.
    pub rate_source: String,
    /// How counts or units were read.
    pub unit_note: String,
    /// Confidence of the intervals.
    pub confidence: f64,
    /// One entry per analysed column.
    pub columns: Vec<AllanColumn>,
}

impl AllanReport {
    /// The report as the CLI prints it.
    pub fn to_text(&self) -> String {
        let mut out = String::new();
        let n = self.samples;
        let _ = writeln!(
            out,
            "{}: {n} samples at {} Hz ({}), T = {} s; unit: {}",
            self.path,
            self.rate_hz,
            self.rate_source,
            sig(n as f64 / self.rate_hz, 6),
            self.unit_note
        );
        let _ = writeln!(
            out,
            "overlapping Allan deviation (NIST SP 1065); {:.1} % confidence intervals from χ² with the SP 1065 equivalent degrees of freedom of the noise type that dominates the fit at each τ",
            100.0 * self.confidence
        );
        for c in &self.columns {
            let _ = writeln!(out);
            let _ = column_text(&mut out, c);
        }
        out
    }

    /// Every τ of every column, SI units: column, tau_s, m, adev_mps2, ci_low_mps2,
    /// ci_high_mps2, terms, edf, noise, confidence.
    pub fn table(&self) -> Table {
        let columns = [
            "column",
            "tau_s",
            "m",
            "adev_mps2",
            "ci_low_mps2",
            "ci_high_mps2",
            "terms",
            "edf",
            "noise",
            "confidence",
        ];
        let mut rows = Vec::new();
        for c in &self.columns {
            for p in &c.analysis.points {
                rows.push(vec![
                    c.name.clone(),
                    p.tau_s.to_string(),
                    p.m.to_string(),
                    p.adev.to_string(),
                    p.ci_low.to_string(),
                    p.ci_high.to_string(),
                    p.terms.to_string(),
                    p.edf.to_string(),
                    p.noise.short().to_string(),
                    c.analysis.confidence.to_string(),
                ]);
            }
        }
        Table::new(&columns, rows)
    }
}

/// `v` to `digits` significant digits, without exponent for ordinary magnitudes.
pub fn sig(v: f64, digits: usize) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let mag = v.abs().log10().floor() as i32;
    if !(-4..6).contains(&mag) {
        return format!("{:.*e}", digits.saturating_sub(1), v);
    }
    let dec = (digits as i32 - 1 - mag).max(0) as usize;
    format!("{v:.dec$}")
}

fn column_text(out: &mut String, col: &AllanColumn) -> std::fmt::Result {
    let (name, a) = (&col.name, &col.analysis);
    writeln!(out, "column {name}:")?;
    writeln!(
        out,
        "  {:>12} {:>12} {:>12} {:>12} {:>10} {:>10}  noise",
        "tau_s", "adev_ug", "ci_low_ug", "ci_high_ug", "n", "edf"
    )?;
    for p in &a.points {
        writeln!(
            out,
            "  {:>12} {:>12} {:>12} {:>12} {:>10} {:>10}  {}",
            sig(p.tau_s, 6),
            sig(p.adev * UG, 5),
            sig(p.ci_low * UG, 5),
            sig(p.ci_high * UG, 5),
            p.terms,
            sig(p.edf, 4),
            p.noise.short()
        )?;
    }
    let Some(f) = &a.fit else {
        writeln!(
            out,
            "  fit: none (the ADEV is zero at every τ: a constant record)"
        )?;
        return Ok(());
    };
    let (tau_lo, tau_hi) = f.tau_range_s;
    writeln!(
        out,
        "  fit σ²(τ) = ν²/(2τ) + F² + K²·τ/3{} over τ = {} … {} s ({} points, EDF-weighted non-negative least squares; 1σ from {}):",
        if f.low_pass_term != 0.0 {
            " + c₃/τ²"
        } else {
            ""
        },
        sig(tau_lo, 4),
        sig(tau_hi, 4),
        f.points,
        if f.replicates > 0 {
            format!("a parametric bootstrap of {} records", f.replicates)
        } else {
            "the EDF-weighted covariance, indicative".to_string()
        }
    )?;
    if let Some(note) = &col.tau_range_note {
        writeln!(out, "    τ range: {note}")?;
    }
    for w in &col.warnings {
        writeln!(out, "    warning: {w}")?;
    }
    let sqrt_h = 60.0; // √(3600 s/h)
    writeln!(
        out,
        "    white noise density ν (one-sided, datasheet convention): {}",
        comp(&f.white, UG, "µg/√Hz")
    )?;
    writeln!(
        out,
        "      ADEV of the white term at τ = 1 s, N = ν/√2 (two-sided, Kalibr/IEEE-952 habit; not a datasheet density): {} µg",
        sig(f.adev_at_1s_two_sided() * UG, 4)
    )?;
    writeln!(
        out,
        "      velocity random walk VRW = N·60 = {} m/s/√h   (N in m/s/√s × √(3600 s/h))",
        sig(f.adev_at_1s_two_sided() * sqrt_h, 4)
    )?;
    writeln!(
        out,
        "    bias-instability floor F (flat ADEV): {}",
        comp(&f.floor, UG, "µg")
    )?;
    let (fv, fword) = shown(&f.floor);
    // Three terms need at least three τ points; fewer cannot bound F or K at all.
    if fv.is_finite() && f.points >= 3 {
        writeln!(
            out,
            "      IEEE-952 flicker coefficient B = F/{:.4} {fword} {} µg;  F {fword} {} m/s/h   (m/s² × 3600 s/h)",
            FLICKER_FLOOR_PER_B,
            sig(fv / FLICKER_FLOOR_PER_B * UG, 4),
            sig(fv * 3600.0, 4)
        )?;
    } else {
        writeln!(
            out,
            "      IEEE-952 flicker coefficient B: cannot be estimated from {} τ point(s): the record is too short to bound it",
            f.points
        )?;
    }
    writeln!(
        out,
        "    acceleration random walk K (σ = K·√(τ/3)): {}",
        comp(&f.random_walk, UG, "µg·√Hz")
    )?;
    let (kv, kword) = shown(&f.random_walk);
    if kv.is_finite() && f.points >= 3 {
        writeln!(
            out,
            "      K {kword} {} m/s/h^1.5   (m/s^2.5 × 3600^1.5 = 216000)",
            sig(kv * 216_000.0, 4)
        )?;
    } else {
        writeln!(
            out,
            "      K: cannot be estimated from {} τ point(s): the record is too short to bound it",
            f.points
        )?;
    }
    if !col.not_identified.is_empty() {
        writeln!(
            out,
            "    not identified over this τ range (see the bound): {}",
            col.not_identified.join(", ")
        )?;
    }
    Ok(())
}

/// The value to convert: the fit if resolved, else its upper bound ("≤").
fn shown(c: &Component) -> (f64, &'static str) {
    if c.resolved {
        (c.value, "=")
    } else {
        (c.upper_bound, "≤")
    }
}

fn comp(c: &Component, scale: f64, unit: &str) -> String {
    if c.resolved {
        format!(
            "{} ± {} {unit} (1σ of the fit)",
            sig(c.value * scale, 4),
            sig(c.std_error * scale, 2)
        )
    } else if c.upper_bound.is_finite() {
        format!(
            "not identified: fitted {} {unit}, upper bound {} {unit}",
            sig(c.value * scale, 3),
            sig(c.upper_bound * scale, 3)
        )
    } else {
        format!(
            "unobservable over this τ range (fitted {} {unit})",
            sig(c.value * scale, 3)
        )
    }
}
