//! A derivation as one value: every step of [`crate::model::params::derive`] (symbol,
//! value, unit, the formula with the numbers put in, the datasheet figures used), and the
//! coefficients of one part instance of eq. (3) / the general form,
//!
//! ```text
//! a_i = (f_i + Σ_j N_ij·f_j + B_i + Σ_j k_ij·f_j + n_i·f_i² + ν) · (1 + ΔK_i/K)
//! ```
//!
//! — what `accelsim derive` prints. `serde`-serialisable (JSON: `serde_json`);
//! [`DerivationReport::to_text`] is the CLI's text, [`DerivationReport::steps_table`] the
//! steps as a Markdown or CSV table.

use serde::Serialize;

use crate::model::params::{trim, Convention, Params, Step};
use crate::model::part::Part;
use crate::report::Table;
use crate::spec::units::STANDARD_GRAVITY_MPS2;
use crate::spec::Spec;

/// One axis of a part instance, in display units.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AxisCoefficients {
    /// `x`, `y` or `z`.
    pub axis: char,
    /// Zero bias B, mg.
    pub bias_mg: f64,
    /// Relative scale-factor error ΔK/K.
    pub scale_error: f64,
    /// Quadratic nonlinearity, 1/g.
    pub quadratic_per_g: f64,
    /// Misalignment N to each other sensed axis, mrad: (input axis, value).
    pub misalignment_mrad: Vec<(char, f64)>,
    /// Cross-axis k to each other sensed axis: (input axis, value).
    pub cross_axis: Vec<(char, f64)>,
    /// Drawn zero-g drift at the output (the datasheet's figure), mg/°C.
    pub output_drift_mg_per_c: f64,
    /// The bias tempco b_T solved from it, mg/°C.
    pub bias_tempco_mg_per_c: f64,
    /// Drawn sensitivity tempco s_T, %/°C.
    pub scale_tempco_pct_per_c: f64,
}

/// The whole result of a derivation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DerivationReport {
    /// Part name.
    pub part: String,
    /// `paper` or `datasheet`.
    pub convention: &'static str,
    /// The datasheet the spec was read from.
    pub datasheet: String,
    /// Test conditions of its figures.
    pub conditions: String,
    /// Figures the file gives ([`Spec::figures`]) and how many of them are confirmed from
    /// a copy of the datasheet ([`Spec::confirmed_count`]).
    pub figures_confirmed: (usize, usize),
    /// The figures whose citations are not all confirmed (dotted field paths).
    pub unconfirmed: Vec<String>,
    /// Every step, in order.
    pub steps: Vec<Step>,
    /// The instance asked for (`typical`, `worst`, `seed:N`, …).
    pub instance: String,
    /// Its coefficients, per sensed axis.
    pub coefficients: Vec<AxisCoefficients>,
    /// The figures the spec lacks (or gives as typical only) and what they became, as
    /// the caller words it (`None`: none missing).
    pub missing_note: Option<String>,
}

impl DerivationReport {
    /// The report of `params` (derived from `spec` under `convention`) and one `part`
    /// instance of it, named `instance`.
    pub fn new(
        spec: &Spec,
        convention: Convention,
        params: &Params,
        part: &Part,
        instance: &str,
    ) -> DerivationReport {
        let c = &part.coefficients;
        let drift = part.output_drift_at_zero_g();
        let coefficients = spec
            .axes
            .iter()
            .map(|ax| {
                let i = ax as usize;
                let others: Vec<_> = spec.axes.iter().filter(|o| *o != ax).collect();
                AxisCoefficients {
                    axis: ax.letter(),
                    bias_mg: c.b[i] / STANDARD_GRAVITY_MPS2 * 1e3,
                    scale_error: c.dk_over_k[i],
                    quadratic_per_g: c.quadratic[i] * STANDARD_GRAVITY_MPS2,
                    misalignment_mrad: others
                        .iter()
                        .map(|o| (o.letter(), c.n[(i, *o as usize)] * 1e3))
                        .collect(),
                    cross_axis: others
                        .iter()
                        .map(|o| (o.letter(), c.k[(i, *o as usize)]))
                        .collect(),
                    output_drift_mg_per_c: drift[i] / STANDARD_GRAVITY_MPS2 * 1e3,
                    bias_tempco_mg_per_c: part.bias_tempco_mps2_per_k[i] / STANDARD_GRAVITY_MPS2
                        * 1e3,
                    scale_tempco_pct_per_c: part.scale_tempco_per_k[i] * 100.0,
                }
            })
            .collect();
        DerivationReport {
            part: spec.name.clone(),
            convention: convention.name(),
            datasheet: spec.datasheet.clone(),
            conditions: spec.conditions.clone(),
            figures_confirmed: spec.confirmed_count(),
            unconfirmed: spec
                .figures
                .iter()
                .filter(|f| !spec.is_confirmed(f))
                .cloned()
                .collect(),
            steps: params.steps.clone(),
            instance: instance.to_string(),
            coefficients,
            missing_note: None,
        }
    }

    /// The steps: symbol, value, unit, formula, from.
    pub fn steps_table(&self) -> Table {
        let rows = self
            .steps
            .iter()
            .map(|s| {
                vec![
                    s.symbol.clone(),
                    trim(s.value),
                    display_unit(&s.unit).to_string(),
                    s.formula.clone(),
                    s.from.clone(),
                ]
            })
            .collect();
        Table::new(&["symbol", "value", "unit", "formula", "from"], rows)
    }

    /// The report as the CLI prints it.
    pub fn to_text(&self) -> String {
        let mut out = format!("{} — {} convention\n", self.part, self.convention);
        out.push_str(&format!("datasheet: {}\n", self.datasheet));
        if !self.conditions.is_empty() {
            out.push_str(&format!("conditions: {}\n", self.conditions));
        }
        let (confirmed, total) = self.figures_confirmed;
        out.push_str(&format!(
            "figures confirmed from a copy of the datasheet: {confirmed} of {total}\n"
        ));
        if !self.unconfirmed.is_empty() {
            out.push_str(&format!("not confirmed: {}\n", self.unconfirmed.join(", ")));
        }
        out.push('\n');
        out.push_str(&format!(
            "{:<8} {:>14} {:<8}  {:<60}  from\n",
            "symbol", "value", "unit", "formula"
        ));
        for s in &self.steps {
            out.push_str(&format!(
                "{:<8} {:>14} {:<8}  {:<60}  {}\n",
                s.symbol,
                trim(s.value),
                display_unit(&s.unit),
                s.formula,
                s.from
            ));
        }
        if let Some(note) = &self.missing_note {
            out.push_str(&format!("\n{note}\n"));
        }
        out.push_str(&format!(
            "\ninstance `{}` (model coefficients, SI → display):\n",
            self.instance
        ));
        for a in &self.coefficients {
            out.push_str(&axis_line(a));
        }
        out
    }
}

fn display_unit(unit: &str) -> &str {
    match unit {
        "ug/rtHz" => "µg/√Hz",
        "" => "-",
        u => u,
    }
}

fn axis_line(a: &AxisCoefficients) -> String {
    let others: Vec<String> = a
        .misalignment_mrad
        .iter()
        .zip(&a.cross_axis)
        .map(|((o, n), (_, k))| {
            format!(
                "N_{0}{1} = {2} mrad, k_{0}{1} = {3}",
                a.axis,
                o,
                trim(*n),
                trim(*k)
            )
        })
        .collect();
    format!(
        "  {}: B = {} mg, ΔK/K = {}, quadratic = {} /g{}{}\n     drawn tempcos: zero-g drift at the output {} mg/°C (this instance's, drawn within the datasheet's figure), so b_T = {} mg/°C; s_T = {} %/°C\n",
        a.axis,
        trim(a.bias_mg),
        trim(a.scale_error),
        trim(a.quadratic_per_g),
        if others.is_empty() { "" } else { ", " },
        others.join(", "),
        trim(a.output_drift_mg_per_c),
        trim(a.bias_tempco_mg_per_c),
        trim(a.scale_tempco_pct_per_c)
    )
}
