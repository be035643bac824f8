//! Deriving model coefficients from a spec: the datasheet → model mapping, step by step.
//!
//! The paper's central complaint about earlier work is that it never showed how datasheet
//! figures become model coefficients. [`derive()`] does exactly that and records every step
//! ([`Step`]: symbol, value, unit, formula, the datasheet figures used) so that
//! `accelsim derive` can print it.
//!
//! Two conventions:
//!
//! * [`Convention::Paper`] — the paper's own rules (Gurynenko, section "Synthesis…",
//!   parameter list for ADXL335), to reproduce it:
//!
//! ```text
//! span = R_max − R_min                                   (7.2 g for ±3.6 g)
//! K    = S_typ                                           (300 mV/g)
//! ΔK   = S_max − S_min,        ΔK/K                      (60 mV/g, 0.2)
//! B_i  = (V0_max,i − V0_min,i) / V_s · span              (0.3 V / 3 V · 7.2 g = 0.72 g)
//! N    = interaxis alignment [deg] · π/180               (0.1° → 1.745 mrad)
//! k    = cross-axis [%] · span[g] / 100                  (1 · 7.2 / 100 = 0.072)
//! ν_i  = noise density                                   (150, 150, 300 µg/√Hz)
//! ```
//!
//! * [`Convention::Datasheet`] (default) — physically consistent bounds:
//!
//! ```text
//! ΔK/K bound = max(S_max − S_typ, S_typ − S_min) / S_typ          (0.1)
//! B_i bound  = max(|V0_max,i − V0_typ,i|, |V0_typ,i − V0_min,i|) / S_typ   (0.5 g, 0.5 g, 1.0 g)
//! N bound    = interaxis alignment [rad]                           (1.745 mrad)
//! k bound    = cross-axis as a fraction                            (0.01)
//! nonlinearity bound = %FS as a fraction of the full-scale range   (0.003)
//! ```
//!
//! A [`Params`] holds nominal values and bounds; a physical sensor drawn from it is a
//! [`crate::model::part::Part`].

use crate::spec::units::{to_unit, STANDARD_GRAVITY_MPS2};
use crate::spec::{AxisFigures, AxisSet, Figure, OutputKind, Spec};

/// Which rules turn datasheet figures into coefficients.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Convention {
    /// The source paper's rules (to reproduce it).
    Paper,
    /// Physically consistent bounds (default).
    #[default]
    Datasheet,
}

impl std::str::FromStr for Convention {
    type Err = String;
    /// The name used by the CLI and the Python package; the error lists the valid names.
    fn from_str(text: &str) -> Result<Self, String> {
        match text {
            "paper" => Ok(Convention::Paper),
            "datasheet" => Ok(Convention::Datasheet),
            _ => Err("valid are paper, datasheet".into()),
        }
    }
}

impl Convention {
    /// Lower-case name, as on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Convention::Paper => "paper",
            Convention::Datasheet => "datasheet",
        }
    }
}

/// One step of a derivation, for display.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Step {
    /// Symbol, e.g. `B_x`.
    pub symbol: String,
    /// What it is, e.g. `zero-g bias bound`.
    pub meaning: String,
    /// Value in `unit`.
    pub value: f64,
    /// Display unit (a unit [`crate::spec::units`] knows, or empty for a pure number).
    pub unit: String,
    /// Value in SI units.
    pub value_si: f64,
    /// The formula, with the numbers put in.
    pub formula: String,
    /// The datasheet figures used.
    pub from: String,
}

/// Ratiometric analog output stage, at the reference supply.
#[derive(Debug, Clone, PartialEq)]
pub struct AnalogParams {
    /// Sensitivity and zero-g scale with the supply.
    pub ratiometric: bool,
    /// Supply at which the figures are given, V.
    pub reference_supply_v: f64,
    /// Operating supply range, V.
    pub supply_v: Figure,
    /// Typical zero-g output voltage per axis at the reference supply, V.
    pub zero_g_v: [f64; 3],
    /// Typical sensitivity per axis at the reference supply, V/(m/s²).
    pub sensitivity_v_per_mps2: [f64; 3],
    /// Output swing at the reference supply (lowest, highest), V.
    pub output_swing_v: Option<(f64, f64)>,
    /// Internal filter resistor, Ω (typical) and its bounds.
    pub filter_resistor_ohm: Option<Figure>,
    /// Default external filter capacitor, F.
    pub filter_capacitor_f: Option<f64>,
}

impl AnalogParams {
    /// Zero-g voltage and sensitivity at supply `vs_v`:
    ///
    /// ```text
    /// V0(Vs) = V0_ref · Vs / Vs_ref,   S(Vs) = S_ref · Vs / Vs_ref     (ratiometric)
    /// ```
    ///
    /// Source: ADXL335 data sheet Rev. B, "Use with operating voltages other than 3 V"
    /// (360 mV/g at 3.6 V, zero-g at Vs/2). A non-ratiometric part returns the reference
    /// figures unchanged.
    pub fn at_supply(&self, vs_v: f64) -> ([f64; 3], [f64; 3]) {
        let r = if self.ratiometric {
            vs_v / self.reference_supply_v
        } else {
            1.0
        };
        (
            self.zero_g_v.map(|v| v * r),
            self.sensitivity_v_per_mps2.map(|s| s * r),
        )
    }
}

/// A digital part's output register.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DigitalParams {
    /// Typical sensitivity per axis, LSB/(m/s²).
    pub lsb_per_mps2: [f64; 3],
    /// Register width, bits (two's complement).
    pub bits: u32,
}

/// Model coefficients of one part type: nominal values and tolerance bounds, SI, per axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Params {
    /// Part name.
    pub name: String,
    /// Convention used.
    pub convention: Convention,
    /// Sensitive axes.
    pub axes: AxisSet,
    /// Full-scale range (±), m/s².
    pub range_mps2: [f64; 3],
    /// Span = max − min measurable, m/s².
    pub span_mps2: [f64; 3],
    /// Bound on the scale-factor error ΔK/K (dimensionless).
    pub scale_error_bound: [f64; 3],
    /// Bound on the zero-g bias, m/s².
    pub bias_bound_mps2: [f64; 3],
    /// Bound on each misalignment coefficient N_ij, rad.
    pub misalignment_bound_rad: f64,
    /// Bound on each cross-axis coefficient k_ij (dimensionless).
    pub cross_axis_bound: f64,
    /// Bound on the nonlinearity, fraction of full scale (datasheet convention only).
    pub nonlinearity_fs_bound: [f64; 3],
    /// Package alignment error bound, rad (a rigid rotation of the sensor in its package).
    pub package_alignment_rad: f64,
    /// One-sided white-noise density ν, (m/s²)/√Hz.
    pub noise_density_mps2_per_rthz: [f64; 3],
    /// Output bandwidth, Hz, where the datasheet gives one.
    pub bandwidth_hz: [Option<f64>; 3],
    /// Bias temperature coefficient bound, (m/s²)/K.
    pub bias_tempco_bound_mps2_per_k: [f64; 3],
    /// Sensitivity temperature coefficient bound, 1/K.
    pub scale_tempco_bound_per_k: [f64; 3],
    /// Analog output stage.
    pub analog: Option<AnalogParams>,
    /// Slow noise per axis (bias instability, Gauss–Markov, random walk).
    pub slow_noise: [SlowNoise; 3],
    /// Turn-on bias, 1σ per run, m/s².
    pub turn_on_bias_mps2: [f64; 3],
    /// Temperature the figures refer to, °C.
    pub reference_temperature_c: f64,
    /// Digital output register, for digital parts.
    pub digital: Option<DigitalParams>,
    /// Output-data-rate settings of a digital part, by rate (noise densities one-sided).
    pub odr: Vec<crate::spec::OdrSetting>,
    /// The output data rate the parameters are at ([`crate::model::odr::at_odr`]); `None`:
    /// the spec's default configuration.
    pub odr_hz: Option<f64>,
    /// Poles of the output low-pass at `bandwidth_hz` (1: first order, the default when
    /// the datasheet states no order; more: a Butterworth of that order).
    pub filter_order: u32,
    /// A user's anti-alias low-pass after an analog output, in front of their ADC: a
    /// Butterworth of this order (1 … 8) and corner, Hz. `None` unless asked for.
    pub anti_alias: Option<(u32, f64)>,
    /// The derivation, step by step.
    pub steps: Vec<Step>,
}

fn per_axis<T: Copy + Default>(axes: AxisSet, mut f: impl FnMut(usize) -> T) -> [T; 3] {
    let mut out = [T::default(); 3];
    for a in axes.iter() {
        out[a as usize] = f(a as usize);
    }
    out
}

fn bound_of(figs: &Option<AxisFigures>, i: usize) -> f64 {
    figs.as_ref().map_or(0.0, |f| f[i].bound())
}

struct Recorder<'a> {
    spec: &'a Spec,
    steps: Vec<Step>,
}

impl Recorder<'_> {
    fn step(
        &mut self,
        symbol: String,
        meaning: &str,
        value_si: f64,
        unit: &str,
        formula: String,
        from: String,
    ) -> f64 {
        let value = if unit.is_empty() {
            value_si
        } else {
            to_unit(value_si, unit)
        };
        self.steps.push(Step {
            symbol,
            meaning: meaning.to_string(),
            value,
            unit: unit.to_string(),
            value_si,
            formula,
            from,
        });
        value_si
    }
    fn axis_sym(&self, base: &str, i: usize) -> String {
        if self.spec.axes.count() > 1 {
            format!("{base}_{}", ['x', 'y', 'z'][i])
        } else {
            base.to_string()
        }
    }
}

fn fmt_g(x_mps2: f64) -> String {
    format!("{} g", trim(x_mps2 / STANDARD_GRAVITY_MPS2))
}

/// Formats a number with up to 6 significant digits and no trailing zeros.
pub fn trim(x: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    let digits = (6 - 1 - x.abs().log10().floor() as i32).clamp(0, 12) as usize;
    let s = format!("{x:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// Derives the model coefficients of `spec` under `convention`, recording every step.
///
/// The steps, in order (each a method of the recorder, each recording what it derives):
/// span → scale factor K → scale-factor error ΔK/K → zero-g bias B → misalignment N →
/// cross-axis k → white-noise density ν → slow noise (instability, random walk, turn-on)
/// → nonlinearity; the remaining figures (bandwidth, temperature coefficients, package
/// alignment, output stage) are taken over as they are.
pub fn derive(spec: &Spec, convention: Convention) -> Params {
    let axes = spec.axes;
    let mut r = Recorder {
        spec,
        steps: Vec::new(),
    };
    let first = axes.iter().next().expect("a part has an axis") as usize;
    let range = per_axis(axes, |i| {
        let f = spec.range_mps2[i];
        f.typ.unwrap_or_else(|| f.bound())
    });
    let span = r.span(&range);
    let s_typ = r.scale_factor();
    let scale_error_bound = r.scale_error_bound(convention, &s_typ);
    let bias_bound = r.bias_bound(convention, &span, &s_typ);
    let misalignment = r.misalignment(first);
    let cross_axis = r.cross_axis(convention, &span, first);
    let noise = r.white_noise();
    let slow = r.slow_noise();
    let nonlinearity = r.nonlinearity(convention, first);
    let ns = &spec.noise;
    let fig = figure_or_bound;
    let package = r.package_alignment(convention, first);
    Params {
        odr: one_sided_odr(spec),
        odr_hz: None,
        filter_order: 1,
        anti_alias: None,
        slow_noise: slow,
        turn_on_bias_mps2: per_axis(axes, |i| fig(&ns.turn_on_bias_mps2, i)),
        reference_temperature_c: spec.reference_temperature_c,
        digital: match spec.output {
            OutputKind::Digital => Some(DigitalParams {
                lsb_per_mps2: s_typ,
                bits: spec.digital.map_or(16, |d| d.bits),
            }),
            OutputKind::Analog => None,
        },
        name: spec.name.clone(),
        convention,
        axes,
        range_mps2: range,
        span_mps2: span,
        scale_error_bound,
        bias_bound_mps2: bias_bound,
        misalignment_bound_rad: misalignment,
        cross_axis_bound: cross_axis,
        nonlinearity_fs_bound: nonlinearity,
        package_alignment_rad: package,
        noise_density_mps2_per_rthz: noise,
        bandwidth_hz: per_axis(axes, |i| {
            spec.bandwidth_hz.as_ref().and_then(|b| b[i].nominal())
        }),
        bias_tempco_bound_mps2_per_k: per_axis(axes, |i| {
            bound_of(&spec.zero_g_tempco_mps2_per_k, i)
        }),
        scale_tempco_bound_per_k: per_axis(axes, |i| bound_of(&spec.sensitivity_tempco_per_k, i)),
        analog: analog_params(spec, &s_typ),
        steps: r.steps,
    }
}

/// What a figure the spec does not give (or gives as typical only, without a tolerance)
/// becomes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MissingPolicy {
    /// Zero: the part is perfect in that respect (what the spec literally says). Every
    /// command that uses the part reports the figures so treated.
    #[default]
    Zero,
    /// The class's figure: the largest value of that bound among the catalog parts of the
    /// same output class (analog or digital) that state it ([`class_figures`];
    /// docs/MODEL.md has the table).
    Conservative,
}

impl std::str::FromStr for MissingPolicy {
    type Err = String;
    /// The name used by the CLI and the Python package; the error lists the valid names.
    fn from_str(text: &str) -> Result<Self, String> {
        match text {
            "zero" => Ok(MissingPolicy::Zero),
            "conservative" => Ok(MissingPolicy::Conservative),
            _ => Err("valid are zero (the part is perfect there), conservative (the class figure, docs/MODEL.md)".into()),
        }
    }
}

/// The bounds checked for absence, as (name, unit for display).
pub const MISSING_CHECKED: [(&str, &str); 8] = [
    ("sensitivity tolerance ΔK/K", ""),
    ("zero-g bias bound B", "mg"),
    ("inter-axis alignment N", "mrad"),
    ("cross-axis sensitivity k", ""),
    ("package alignment θ_pkg", "mrad"),
    ("zero-g tempco b_T", "mg/degC"),
    ("sensitivity tempco s_T", "%/degC"),
    ("nonlinearity NL", ""),
];

/// One figure a part lacks, and what it became.
#[derive(Debug, Clone, PartialEq)]
pub struct MissingFigure {
    /// Index into [`MISSING_CHECKED`].
    pub which: usize,
    /// The value used, SI.
    pub used_si: f64,
}

impl MissingFigure {
    /// Name of the figure.
    pub fn name(&self) -> &'static str {
        MISSING_CHECKED[self.which].0
    }
}

/// One line naming the figures `part` lacks and what they became under `policy` (in the
/// datasheet units of [`MISSING_CHECKED`]), e.g. `ADXL355: not in the spec (or typical
/// only): package alignment θ_pkg → 17.4533 mrad (the class figure, docs/MODEL.md)`; None
/// if it lacks none. The CLI, the Python package and the shard files carry this text.
pub fn missing_note(part: &str, policy: MissingPolicy, list: &[MissingFigure]) -> Option<String> {
    if list.is_empty() {
        return None;
    }
    let items: Vec<String> = list
        .iter()
        .map(|m| {
            let unit = MISSING_CHECKED[m.which].1;
            let v = if m.used_si == 0.0 && policy == MissingPolicy::Conservative {
                "0 (no part of its class gives it)".to_string()
            } else if unit.is_empty() {
                trim(m.used_si)
            } else {
                format!(
                    "{} {unit}",
                    trim(crate::spec::units::to_unit(m.used_si, unit))
                )
            };
            format!("{} → {v}", m.name())
        })
        .collect();
    Some(format!(
        "{part}: not in the spec (or typical only): {} ({})",
        items.join(", "),
        match policy {
            MissingPolicy::Zero => "taken as perfect; --missing conservative uses the class figure",
            MissingPolicy::Conservative => "the class figure, docs/MODEL.md",
        }
    ))
}

/// The checked bounds of `p` (first present axis for per-axis figures), SI.
fn checked_bounds(p: &Params) -> [f64; 8] {
    let i = p.axes.iter().next().map_or(0, |a| a as usize);
    [
        p.scale_error_bound[i],
        p.bias_bound_mps2[i],
        p.misalignment_bound_rad,
        p.cross_axis_bound,
        p.package_alignment_rad,
        p.bias_tempco_bound_mps2_per_k[i],
        p.scale_tempco_bound_per_k[i],
        p.nonlinearity_fs_bound[i],
    ]
}

fn set_bound(p: &mut Params, which: usize, v: f64) {
    let axes: Vec<usize> = p.axes.iter().map(|a| a as usize).collect();
    for &i in &axes {
        match which {
            0 => p.scale_error_bound[i] = v,
            1 => p.bias_bound_mps2[i] = v,
            5 => p.bias_tempco_bound_mps2_per_k[i] = v,
            6 => p.scale_tempco_bound_per_k[i] = v,
            7 => p.nonlinearity_fs_bound[i] = v,
            _ => {}
        }
    }
    match which {
        2 => p.misalignment_bound_rad = v,
        3 => p.cross_axis_bound = v,
        4 => p.package_alignment_rad = v,
        _ => {}
    }
}

/// Class figures for [`MissingPolicy::Conservative`]: for analog (`true`) or digital parts,
/// the largest value of each [`MISSING_CHECKED`] bound among the built-in catalog parts of
/// that class that give it (datasheet convention), with the part it comes from; 0 and
/// `None` where no part of the class gives it.
pub fn class_figures(analog: bool) -> [(f64, Option<String>); 8] {
    let mut out: [(f64, Option<String>); 8] = Default::default();
    for name in crate::spec::catalog::names() {
        let Some(Ok(spec)) = crate::spec::catalog::get(name) else {
            continue;
        };
        if (spec.output == OutputKind::Analog) != analog {
            continue;
        }
        let p = derive(&spec, Convention::Datasheet);
        for (k, v) in checked_bounds(&p).into_iter().enumerate() {
            if v > out[k].0 {
                out[k] = (v, Some(spec.name.clone()));
            }
        }
    }
    out
}

/// The class-figure table of docs/MODEL.md, as Markdown rows
/// `| figure | analog | digital |` (value and the part it comes from).
pub fn class_figures_markdown() -> String {
    let a = class_figures(true);
    let d = class_figures(false);
    let cell = |(v, from): &(f64, Option<String>), unit: &str| match from {
        None => "none (stays 0)".to_string(),
        Some(p) => {
            let shown = if unit.is_empty() {
                *v
            } else {
                to_unit(*v, unit)
            };
            let u = if unit.is_empty() {
                String::new()
            } else {
                format!(" {unit}")
            };
            format!("{}{u} ({p})", trim(shown))
        }
    };
    let mut out = String::from("| figure | analog parts | digital parts |\n|---|---|---|\n");
    for (k, (name, unit)) in MISSING_CHECKED.iter().enumerate() {
        out.push_str(&format!(
            "| {name} | {} | {} |\n",
            cell(&a[k], unit),
            cell(&d[k], unit)
        ));
    }
    out
}

impl Params {
    /// The checked figures this part lacks (bound 0: not given, or typical only).
    pub fn missing_figures(&self) -> Vec<usize> {
        checked_bounds(self)
            .iter()
            .enumerate()
            .filter(|&(k, &v)| {
                v == 0.0 && !((k == 4 || k == 7) && self.convention == Convention::Paper)
            })
            .map(|(k, _)| k)
            .collect()
    }

    /// Applies `policy` to the figures the part lacks and returns them with the value used.
    pub fn apply_missing(&mut self, policy: MissingPolicy) -> Vec<MissingFigure> {
        let missing = self.missing_figures();
        let class = match policy {
            MissingPolicy::Zero => None,
            MissingPolicy::Conservative => Some(class_figures(self.analog.is_some())),
        };
        missing
            .into_iter()
            .map(|which| {
                let used_si = class.as_ref().map_or(0.0, |c| c[which].0);
                set_bound(self, which, used_si);
                MissingFigure { which, used_si }
            })
            .collect()
    }
}

/// A figure's nominal value, else its bound, else 0.
/// The spec's ODR settings with their noise densities made one-sided (× √2 when the
/// datasheet writes two-sided densities, as for the default configuration's ν).
fn one_sided_odr(spec: &Spec) -> Vec<crate::spec::OdrSetting> {
    let two_sided = spec.noise.white_two_sided;
    spec.odr
        .iter()
        .map(|o| {
            let mut o = o.clone();
            if two_sided {
                if let Some(n) = o.noise_density_mps2_per_rthz.as_mut() {
                    for f in n.iter_mut() {
                        for v in [&mut f.min, &mut f.typ, &mut f.max].into_iter().flatten() {
                            *v *= std::f64::consts::SQRT_2;
                        }
                    }
                }
            }
            o
        })
        .collect()
}

fn figure_or_bound(f: &Option<AxisFigures>, i: usize) -> f64 {
    f.as_ref()
        .and_then(|f| f[i].nominal().or(Some(f[i].bound())))
        .unwrap_or(0.0)
}

/// The analog output stage at the reference supply, for an analog part.
fn analog_params(spec: &Spec, s_typ: &[f64; 3]) -> Option<AnalogParams> {
    let axes = spec.axes;
    spec.analog.as_ref().map(|a| AnalogParams {
        ratiometric: a.ratiometric,
        reference_supply_v: a.reference_supply_v,
        supply_v: a.supply_v,
        zero_g_v: per_axis(axes, |i| {
            spec.zero_g_v
                .as_ref()
                .and_then(|z| z[i].nominal())
                .unwrap_or(0.5 * a.reference_supply_v)
        }),
        sensitivity_v_per_mps2: *s_typ,
        output_swing_v: a.output_swing_v.and_then(|f| Some((f.min?, f.max?))),
        filter_resistor_ohm: a.filter_resistor_ohm,
        filter_capacitor_f: a.filter_capacitor_f.and_then(|f| f.nominal()),
    })
}

/// The derivation steps, one method per coefficient.
impl Recorder<'_> {
    fn sens_unit(&self) -> &'static str {
        if self.spec.output == OutputKind::Analog {
            "mV/g"
        } else {
            "LSB/g"
        }
    }

    /// span = max − min measurable = 2 · range.
    fn span(&mut self, range: &[f64; 3]) -> [f64; 3] {
        per_axis(self.spec.axes, |i| {
            let s = 2.0 * range[i];
            self.step(
                self.axis_sym("span", i),
                "span = max − min measurable acceleration",
                s,
                "g",
                format!(
                    "{} − (−{}) = {}",
                    fmt_g(range[i]),
                    fmt_g(range[i]),
                    fmt_g(s)
                ),
                format!("measurement range ±{} (typ)", fmt_g(range[i])),
            )
        })
    }

    /// K = S_typ, per axis.
    fn scale_factor(&mut self) -> [f64; 3] {
        let spec = self.spec;
        let sens_unit = self.sens_unit();
        let s_typ = per_axis(spec.axes, |i| {
            spec.sensitivity[i].nominal().expect("validated")
        });
        for i in spec.axes.iter().map(|a| a as usize) {
            self.step(
                self.axis_sym("K", i),
                "scale factor (typical sensitivity)",
                s_typ[i],
                sens_unit,
                format!(
                    "K = S_typ = {} {sens_unit}",
                    trim(to_unit(s_typ[i], sens_unit))
                ),
                "sensitivity, typ".into(),
            );
        }
        s_typ
    }

    /// ΔK/K: paper (S_max − S_min)/K, datasheet max(S_max − K, K − S_min)/K.
    fn scale_error_bound(&mut self, convention: Convention, s_typ: &[f64; 3]) -> [f64; 3] {
        let spec = self.spec;
        per_axis(spec.axes, |i| {
            let f = spec.sensitivity[i];
            match (convention, f.min, f.max) {
                (Convention::Paper, Some(lo), Some(hi)) => {
                    self.scale_error_paper(i, lo, hi, s_typ[i])
                }
                (Convention::Datasheet, lo, hi) if lo.is_some() || hi.is_some() => {
                    self.scale_error_datasheet(i, lo, hi, s_typ[i])
                }
                _ => self.step(
                    self.axis_sym("ΔK/K", i),
                    "scale-factor error bound",
                    0.0,
                    "",
                    "datasheet gives no sensitivity tolerance → 0".into(),
                    "sensitivity".into(),
                ),
            }
        })
    }

    fn scale_error_paper(&mut self, i: usize, lo: f64, hi: f64, s_typ: f64) -> f64 {
        let sens_unit = self.sens_unit();
        let su = |x: f64| trim(to_unit(x, sens_unit));
        let dk = hi - lo;
        self.step(
            self.axis_sym("ΔK", i),
            "scale-factor error (paper: S_max − S_min)",
            dk,
            sens_unit,
            format!("ΔK = {} − {} = {} {sens_unit}", su(hi), su(lo), su(dk)),
            "sensitivity, min and max".into(),
        );
        self.step(
            self.axis_sym("ΔK/K", i),
            "relative scale-factor error",
            dk / s_typ,
            "",
            format!("{} / {} = {}", su(dk), su(s_typ), trim(dk / s_typ)),
            "".into(),
        )
    }

    fn scale_error_datasheet(
        &mut self,
        i: usize,
        lo: Option<f64>,
        hi: Option<f64>,
        s_typ: f64,
    ) -> f64 {
        let sens_unit = self.sens_unit();
        let su = |x: f64| trim(to_unit(x, sens_unit));
        let up = hi.map_or(0.0, |h| h - s_typ);
        let down = lo.map_or(0.0, |l| s_typ - l);
        let b = up.max(down) / s_typ;
        self.step(
            self.axis_sym("ΔK/K", i),
            "scale-factor error bound",
            b,
            "",
            format!(
                "max({} − {}, {} − {}) / {} = {}",
                hi.map_or("–".into(), su),
                su(s_typ),
                su(s_typ),
                lo.map_or("–".into(), su),
                su(s_typ),
                trim(b)
            ),
            "sensitivity, min/typ/max".into(),
        )
    }

    /// B: a zero-g offset figure as given, else from the zero-g voltage band (paper:
    /// band / supply · span; datasheet: largest deviation from typical / K).
    fn bias_bound(
        &mut self,
        convention: Convention,
        span: &[f64; 3],
        s_typ: &[f64; 3],
    ) -> [f64; 3] {
        per_axis(self.spec.axes, |i| {
            self.bias_bound_axis(convention, i, span[i], s_typ[i])
        })
    }

    fn bias_bound_axis(&mut self, convention: Convention, i: usize, span: f64, s_typ: f64) -> f64 {
        let spec = self.spec;
        if let Some(z) = spec.zero_g_offset_mps2.as_ref() {
            let b = z[i].bound();
            return self.step(
                self.axis_sym("B", i),
                "zero-g bias bound",
                b,
                "g",
                format!("B = {}", fmt_g(b)),
                "zero-g offset".into(),
            );
        }
        let (Some(z), Some(a)) = (spec.zero_g_v.as_ref(), spec.analog.as_ref()) else {
            return self.step(
                self.axis_sym("B", i),
                "zero-g bias bound",
                0.0,
                "g",
                "no zero-g figure → 0".into(),
                "".into(),
            );
        };
        let f = z[i];
        let typ = f.nominal().unwrap_or(0.5 * a.reference_supply_v);
        let vs = a.reference_supply_v;
        match (convention, f.min, f.max) {
            (Convention::Paper, Some(lo), Some(hi)) => self.bias_paper(i, lo, hi, vs, span),
            (_, lo, hi) if lo.is_some() || hi.is_some() => {
                let dev = hi.map_or(0.0, |h| h - typ).max(lo.map_or(0.0, |l| typ - l));
                let b = dev / s_typ;
                self.step(
                    self.axis_sym("B", i),
                    "zero-g bias bound",
                    b,
                    "g",
                    format!(
                        "max(|V0_max − V0_typ|, |V0_typ − V0_min|) / K = {} V / {} mV/g = {}",
                        trim(dev),
                        trim(to_unit(s_typ, "mV/g")),
                        fmt_g(b)
                    ),
                    "0 g voltage min/typ/max, sensitivity typ".into(),
                )
            }
            _ => self.step(
                self.axis_sym("B", i),
                "zero-g bias bound",
                0.0,
                "g",
                "datasheet gives no zero-g tolerance → 0".into(),
                "0 g voltage (typ only)".into(),
            ),
        }
    }

    /// The paper's B = (V0_max − V0_min)/Vs · span.
    fn bias_paper(&mut self, i: usize, lo: f64, hi: f64, vs: f64, span: f64) -> f64 {
        let frac = (hi - lo) / vs;
        let b = frac * span;
        self.step(
            self.axis_sym("B", i),
            "zero-g bias (paper: band as % of output range × span)",
            b,
            "g",
            format!(
                "({} V − {} V) / {} V = {} % of the output range; {} · {} = {}",
                trim(hi),
                trim(lo),
                trim(vs),
                trim(100.0 * frac),
                trim(frac),
                fmt_g(span),
                fmt_g(b)
            ),
            format!("0 g voltage min/max at Vs = {} V", trim(vs)),
        )
    }

    /// N = inter-axis alignment error, rad.
    fn misalignment(&mut self, first: usize) -> f64 {
        let n_deg = bound_of(&self.spec.interaxis_alignment_rad, first);
        self.step(
            "N".into(),
            "misalignment (inter-axis alignment error)",
            n_deg,
            "rad",
            format!(
                "N = {}° · π/180 = {} rad",
                trim(n_deg.to_degrees()),
                trim(n_deg)
            ),
            "inter-axis alignment error".into(),
        )
    }

    /// k: paper % · span(g) / 100, datasheet the fraction itself.
    fn cross_axis(&mut self, convention: Convention, span: &[f64; 3], first: usize) -> f64 {
        let k_frac = bound_of(&self.spec.cross_axis, first);
        match convention {
            Convention::Paper => {
                let span_g = span[first] / STANDARD_GRAVITY_MPS2;
                let k = 100.0 * k_frac * span_g / 100.0;
                self.step(
                    "k".into(),
                    "cross-axis coefficient (paper: % · span / 100)",
                    k,
                    "",
                    format!(
                        "k = {} · {} / 100 = {}",
                        trim(100.0 * k_frac),
                        trim(span_g),
                        trim(k)
                    ),
                    "cross-axis sensitivity, span in g".into(),
                )
            }
            Convention::Datasheet => self.step(
                "k".into(),
                "cross-axis coefficient bound",
                k_frac,
                "",
                format!("k = {} % = {}", trim(100.0 * k_frac), trim(k_frac)),
                "cross-axis sensitivity".into(),
            ),
        }
    }

    /// ν one-sided (√2 × a two-sided figure).
    fn white_noise(&mut self) -> [f64; 3] {
        let spec = self.spec;
        let two_sided = spec.noise.white_two_sided;
        per_axis(spec.axes, |i| {
            let written = spec.noise_density_mps2_per_rthz[i]
                .nominal()
                .expect("validated");
            let n = if two_sided {
                written * std::f64::consts::SQRT_2
            } else {
                written
            };
            let ug = |x: f64| trim(to_unit(x, "ug/rtHz"));
            self.step(
                self.axis_sym("ν", i),
                "white-noise density (one-sided)",
                n,
                "ug/rtHz",
                if two_sided {
                    format!(
                        "ν = √2 · {} µg/√Hz (two-sided, as written) = {} µg/√Hz",
                        ug(written),
                        ug(n)
                    )
                } else {
                    format!("ν = {} µg/√Hz", ug(n))
                },
                "noise density".into(),
            )
        })
    }

    /// Bias instability floor, Gauss–Markov and random walk, per axis, as given.
    fn slow_noise(&mut self) -> [SlowNoise; 3] {
        let spec = self.spec;
        let ns = &spec.noise;
        let band = ns.instability_band_s.unwrap_or((1.0, 1000.0));
        let fig = figure_or_bound;
        let slow = per_axis(spec.axes, |i| SlowNoise {
            instability_floor_mps2: fig(&ns.bias_instability_mps2, i),
            instability_band_s: band,
            gauss_markov: (
                fig(&ns.gauss_markov_sigma_mps2, i),
                ns.gauss_markov_tau_s.unwrap_or(0.0),
            ),
            random_walk_mps2_rthz: fig(&ns.random_walk_mps2_rthz, i),
        });
        for i in spec.axes.iter().map(|a| a as usize) {
            if slow[i].instability_floor_mps2 > 0.0 {
                self.instability_step(i, slow[i].instability_floor_mps2, band);
            }
            if slow[i].random_walk_mps2_rthz > 0.0 {
                let k = slow[i].random_walk_mps2_rthz;
                self.step(
                    self.axis_sym("K", i) + "rw",
                    "acceleration random walk",
                    k,
                    "ug*rtHz",
                    format!(
                        "σ(τ) = K·√(τ/3), K = {} µg·√Hz",
                        trim(to_unit(k, "ug*rtHz"))
                    ),
                    "noise.random_walk".into(),
                );
            }
        }
        slow
    }

    fn instability_step(&mut self, i: usize, f: f64, band: (f64, f64)) {
        self.step(
            self.axis_sym("BI", i),
            "bias-instability ADEV floor",
            f,
            "ug",
            format!(
                "floor = {} µg over τ = {} … {} s (B = floor/0.664 = {} µg)",
                trim(to_unit(f, "ug")),
                trim(band.0),
                trim(band.1),
                trim(to_unit(f / FLICKER_FLOOR_PER_B, "ug"))
            ),
            "noise.bias_instability".into(),
        );
    }

    /// Nonlinearity bound, fraction of full scale (datasheet convention only).
    fn nonlinearity(&mut self, convention: Convention, first: usize) -> [f64; 3] {
        let spec = self.spec;
        let nonlinearity = per_axis(spec.axes, |i| match convention {
            Convention::Paper => 0.0,
            Convention::Datasheet => bound_of(&spec.nonlinearity_fs, i),
        });
        if convention == Convention::Datasheet && spec.nonlinearity_fs.is_some() {
            self.step(
                "NL".into(),
                "nonlinearity bound, fraction of full scale",
                nonlinearity[first],
                "",
                format!(
                    "{} %FS = {}",
                    trim(100.0 * nonlinearity[first]),
                    trim(nonlinearity[first])
                ),
                "nonlinearity".into(),
            );
        }
        nonlinearity
    }

    /// Package alignment bound: each instance's whole triad is rotated by a small
    /// rotation θ, |θ| ≤ bound (datasheet convention only: the paper's rules have none,
    /// its parameter list ends at k and ν).
    fn package_alignment(&mut self, convention: Convention, first: usize) -> f64 {
        let package = match convention {
            Convention::Paper => 0.0,
            Convention::Datasheet => bound_of(&self.spec.package_alignment_rad, first),
        };
        if package > 0.0 {
            self.step(
                "θ_pkg".into(),
                "package alignment bound: each instance's whole triad is rotated by a small rotation θ, |θ| ≤ bound",
                package,
                "mrad",
                format!(
                    "{} mrad = {}°; per instance θ = (θx, θy, θz) drawn like every bound, |θ| clipped to it; adds −[θ]× to N",
                    trim(package * 1e3),
                    trim(package.to_degrees())
                ),
                "sensor.package_alignment".into(),
            );
        }
        package
    }
}

/// √(2·ln 2/π): ADEV floor of flicker noise per unit of its coefficient B (IEEE Std 952).
pub const FLICKER_FLOOR_PER_B: f64 = 0.664_282_307_697_749_6;

/// Slow-noise settings of one axis, SI.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SlowNoise {
    /// Bias-instability ADEV floor, m/s² (0: off).
    pub instability_floor_mps2: f64,
    /// τ band over which the floor is flat, s.
    pub instability_band_s: (f64, f64),
    /// Single Gauss–Markov term: (σ m/s², correlation time s); σ = 0: off.
    pub gauss_markov: (f64, f64),
    /// Random-walk coefficient K, m/s²·√Hz (0: off).
    pub random_walk_mps2_rthz: f64,
}

impl SlowNoise {
    /// Whether any slow term is on.
    pub fn is_active(&self) -> bool {
        self.instability_floor_mps2 > 0.0
            || self.gauss_markov.0 > 0.0
            || self.random_walk_mps2_rthz > 0.0
    }
}
