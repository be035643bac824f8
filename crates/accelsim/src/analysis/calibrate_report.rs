//! A calibration run as one value: still windows, the fit, its model equivalents and the
//! gravity-norm error before and after — what `accelsim calibrate` prints, as data.
//!
//! [`calibrate_recording`] runs the steps of [`crate::analysis::calibrate`] in order
//! (still detection → six-position closed form or Tedaldi–Pretto–Menegatti multi-position
//! fit, a_true = T·K·(a_meas − b) → |ā_w| − g per window before and after → leave-one-out)
//! and returns a [`CalibrationReport`]: `serde`-serialisable (JSON: `serde_json`), rendered
//! as text by [`CalibrationReport::to_text`], its window table as Markdown or CSV by
//! [`CalibrationReport::windows_table`]. Units in the report are display units (g, mg,
//! mrad, %) named in each field.

use serde::Serialize;

use crate::analysis::calibrate::{
    detect_still, detect_still_reread, leave_one_out, multi_position, norm_errors, six_position,
    spread, CalibError, Calibration, Detection, Matrix9, ParamsFile, Reread, RereadError, Samples,
    Spread, StillOptions, StillWindow, EQUIVALENT_NAMES, PARAMETERS, PARAMETER_NAMES,
};
use crate::report::Table;
use crate::spec::units::STANDARD_GRAVITY_MPS2;

/// mg per m/s².
const MG: f64 = 1e3 / STANDARD_GRAVITY_MPS2;

/// Which calibration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Six-position closed form (bias, scale).
    Six,
    /// Nine-parameter multi-position fit.
    Multi,
}

impl Method {
    /// `six` or `multi` (as in the parameters file).
    pub fn name(self) -> &'static str {
        match self {
            Method::Six => "six",
            Method::Multi => "multi",
        }
    }
}

/// Where the samples came from (for the report's first line).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Source {
    /// File name as given.
    pub path: String,
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Where the rate came from.
    pub rate_source: String,
    /// The x, y, z column names.
    pub columns: Vec<String>,
    /// How counts or units were read.
    pub unit_note: String,
}

/// The still detection, in display units.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DetectionSummary {
    /// Moving-variance window, samples.
    pub window_samples: usize,
    /// The same in seconds.
    pub window_s: f64,
    /// √(quietest moving variance / 3), mg per axis.
    pub quietest_sigma_mg: f64,
    /// Still if ≤ this × quietest.
    pub threshold_factor: f64,
    /// √(threshold / 3), mg per axis.
    pub threshold_sigma_mg: f64,
    /// Shortest window kept, samples.
    pub min_samples: usize,
}

/// One still window.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WindowRow {
    /// 1-based, in time order.
    pub number: usize,
    /// Start and end, s (sample index / f_s).
    pub start_s: f64,
    /// End, s.
    pub end_s: f64,
    /// Samples.
    pub samples: usize,
    /// Mean per axis, g.
    pub mean_g: [f64; 3],
    /// Noise σ per axis, mg.
    pub sigma_mg: [f64; 3],
    /// |ā| − g before calibration, mg.
    pub before_mg: f64,
    /// |ā| − g after, mg.
    pub after_mg: f64,
    /// |ā| − g predicted by a fit to the other windows, mg (multi-position; `None` where
    /// such a fit is not observable).
    pub leave_one_out_mg: Option<f64>,
}

/// A parameter (or model equivalent) with its 1σ uncertainty, in a display unit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Estimate {
    /// Symbol (e.g. `b_x`, `ΔK/K_y`, `δ_xy = C_xy + C_yx`).
    pub name: String,
    /// Value in `unit`.
    pub value: f64,
    /// 1σ in `unit`; `None` when not estimated or unobservable (see `status`).
    pub sigma: Option<f64>,
    /// Display unit (`mg`, `mrad`, `%` or empty).
    pub unit: String,
    /// `estimated`, `not estimated` or `unobservable`.
    pub status: &'static str,
    /// Decimals shown in text.
    #[serde(skip)]
    pub digits: usize,
}

/// Mean, std and largest |error| of |ā_w| − g, mg.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SpreadMg {
    /// Mean, mg.
    pub mean_mg: f64,
    /// Standard deviation, mg.
    pub std_mg: f64,
    /// Largest |error|, mg.
    pub max_abs_mg: f64,
}

impl From<Spread> for SpreadMg {
    fn from(s: Spread) -> SpreadMg {
        SpreadMg {
            mean_mg: s.mean_mps2 * MG,
            std_mg: s.std_mps2 * MG,
            max_abs_mg: s.max_abs_mps2 * MG,
        }
    }
}

/// The whole result of a calibration run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CalibrationReport {
    /// The recording.
    pub source: Source,
    /// Samples in the recording.
    pub samples: usize,
    /// Local gravity used, m/s².
    pub gravity_mps2: f64,
    /// Where it came from.
    pub gravity_source: String,
    /// The still detection.
    pub detection: DetectionSummary,
    /// The still windows.
    pub windows: Vec<WindowRow>,
    /// Six or multi.
    pub method: Method,
    /// What the method did (formula, poses or fit diagnostics).
    pub method_note: String,
    /// b (mg), K (scale, bare), T (mrad), ± 1σ.
    pub parameters: Vec<Estimate>,
    /// accelsim's B (mg), ΔK/K (%), δ_ij (mrad), ± 1σ.
    pub equivalents: Vec<Estimate>,
    /// Parameters the poses cannot determine.
    pub unobservable: Vec<String>,
    /// |ā_w| − g over the windows before calibration.
    pub before: SpreadMg,
    /// The same after.
    pub after: SpreadMg,
    /// Leave-one-out spread and the number of windows it covers (multi-position, ≥ 2 windows).
    pub leave_one_out: Option<(usize, SpreadMg)>,
    /// The fitted calibration (for the parameters file and `--apply`).
    #[serde(skip)]
    pub calibration: Calibration,
    /// 1σ of the 9 parameters, SI (NaN: not estimated, ∞: unobservable).
    #[serde(skip)]
    pub sigma: [f64; PARAMETERS],
}

/// The fit step's outcome, before reporting.
struct Fitted {
    calibration: Calibration,
    sigma: [f64; PARAMETERS],
    note: String,
    unobservable: Vec<String>,
}

/// A failed step of [`calibrate_recording`]: which step, and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{step}")]
pub struct StepError {
    /// `still detection`, `six-position calibration` or `multi-position calibration`.
    pub step: &'static str,
    /// The cause.
    #[source]
    pub source: CalibError,
}

fn step<T>(step: &'static str, r: Result<T, CalibError>) -> Result<T, StepError> {
    r.map_err(|source| StepError { step, source })
}

/// How to calibrate a record, and where it came from: what [`calibrate_recording`] (samples
/// in memory) and [`calibrate_reread`] (a record read again for each pass) are given
/// beside the samples.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// The record's origin.
    pub source: Source,
    /// Local gravity, m/s².
    pub gravity_mps2: f64,
    /// How `gravity_mps2` was obtained (e.g. "standard gravity g₀").
    pub gravity_source: String,
    /// Still detection settings.
    pub still: StillOptions,
    /// Six-position or multi-position.
    pub method: Method,
    /// Six-position: largest tilt of a pose from its axis, degrees.
    pub max_tilt_deg: f64,
}

/// Runs still detection, the chosen calibration and the before/after/leave-one-out checks
/// on `samples` (x, y, z, m/s²): rows `[[f64; 3]]` or three columns
/// ([`crate::analysis::calibrate::Columns`]), the same report either way.
pub fn calibrate_recording<S: Samples + ?Sized>(
    samples: &S,
    settings: &Settings,
) -> Result<CalibrationReport, StepError> {
    let det = step(
        "still detection",
        detect_still(samples, settings.source.rate_hz, &settings.still),
    )?;
    report(settings, samples.len(), det)
}

/// [`calibrate_recording`] of a record read again from storage for each pass
/// ([`Reread`], with [`detect_still_reread`]): the same report, bit for bit. A read error
/// (`RereadError::Read`) comes before any step's.
pub fn calibrate_reread<R: Reread + ?Sized>(
    samples: &mut R,
    settings: &Settings,
) -> Result<CalibrationReport, RereadError<R::Error, StepError>> {
    let det = detect_still_reread(samples, settings.source.rate_hz, &settings.still).map_err(
        |e| match e {
            RereadError::Read(e) => RereadError::Read(e),
            RereadError::Calib(source) => RereadError::Calib(StepError {
                step: "still detection",
                source,
            }),
        },
    )?;
    report(settings, samples.len(), det).map_err(RereadError::Calib)
}

/// The calibration and its checks on the windows found.
fn report(req: &Settings, samples: usize, det: Detection) -> Result<CalibrationReport, StepError> {
    let rate = req.source.rate_hz;
    let windows = &det.windows;
    let g = req.gravity_mps2;
    let fitted = match req.method {
        Method::Six => step(
            "six-position calibration",
            fit_six(windows, g, req.max_tilt_deg),
        )?,
        Method::Multi => step("multi-position calibration", fit_multi(windows, g))?,
    };
    let before = norm_errors(windows, &Calibration::identity(), g);
    let after = norm_errors(windows, &fitted.calibration, g);
    let loo = match req.method {
        Method::Multi => leave_one_out(windows, g),
        Method::Six => vec![None; windows.len()],
    };
    let rows = window_rows(windows, rate, &before, &after, &loo);
    let loo_values: Vec<f64> = loo.iter().flatten().copied().collect();
    Ok(CalibrationReport {
        source: req.source.clone(),
        samples,
        gravity_mps2: g,
        gravity_source: req.gravity_source.clone(),
        detection: DetectionSummary {
            window_samples: det.window_samples,
            window_s: det.window_samples as f64 / rate,
            quietest_sigma_mg: det.quietest_sigma_mps2() * MG,
            threshold_factor: req.still.threshold_factor,
            threshold_sigma_mg: det.threshold_sigma_mps2() * MG,
            min_samples: ((req.still.min_length_s * rate).round() as usize).max(5),
        },
        windows: rows,
        method: req.method,
        method_note: fitted.note,
        parameters: parameter_estimates(&fitted.calibration, &fitted.sigma),
        equivalents: equivalent_estimates(&fitted.calibration, &fitted.sigma),
        unobservable: fitted.unobservable,
        before: spread(&before).into(),
        after: spread(&after).into(),
        leave_one_out: (loo_values.len() >= 2)
            .then(|| (loo_values.len(), spread(&loo_values).into())),
        calibration: fitted.calibration,
        sigma: fitted.sigma,
    })
}

fn fit_six(windows: &[StillWindow], g: f64, max_tilt_deg: f64) -> Result<Fitted, CalibError> {
    let six = six_position(windows, g, max_tilt_deg)?;
    let dirs = ["+x", "−x", "+y", "−y", "+z", "−z"];
    let used: Vec<String> = dirs
        .iter()
        .zip(six.poses.iter().zip(six.tilt_deg))
        .map(|(d, (w, t))| format!("{d}: window {} (tilt {t:.1}°)", w + 1))
        .collect();
    let note = format!(
        "six-position closed form (IEEE Std 1293 / Titterton & Weston): b_i = (a_i⁺ + a_i⁻)/2, K_i = 2g/(a_i⁺ − a_i⁻); poses {}; a tilt θ biases K by ≈ θ²/2; T not estimated; σ from the windows' noise only",
        used.join(", ")
    );
    Ok(Fitted {
        calibration: six.calibration,
        sigma: six.sigma,
        note,
        unobservable: Vec::new(),
    })
}

fn fit_multi(windows: &[StillWindow], g: f64) -> Result<Fitted, CalibError> {
    let fit = multi_position(windows, g)?.require_observable()?;
    let note = format!(
        "multi-position fit (Tedaldi, Pretto & Menegatti 2014): {} windows, {} iterations, rank {}/9, condition {:.1}; residual scatter / white-noise prediction = {:.2} ({}); σ = the larger of the scatter and noise estimates",
        windows.len(),
        fit.iterations,
        fit.rank,
        fit.condition,
        fit.scatter_over_noise,
        if fit.scatter_over_noise < 2.0 {
            "noise explains the residuals"
        } else {
            "> 1: errors beyond white noise — pose drift, nonlinearity, temperature, correlated noise"
        }
    );
    Ok(Fitted {
        calibration: fit.calibration,
        sigma: fit.sigma,
        note,
        unobservable: fit.unobservable,
    })
}

fn window_rows(
    windows: &[StillWindow],
    rate_hz: f64,
    before: &[f64],
    after: &[f64],
    loo: &[Option<f64>],
) -> Vec<WindowRow> {
    windows
        .iter()
        .enumerate()
        .map(|(k, w)| WindowRow {
            number: k + 1,
            start_s: w.start as f64 / rate_hz,
            end_s: w.end as f64 / rate_hz,
            samples: w.count(),
            mean_g: w.mean_mps2.map(|m| m / STANDARD_GRAVITY_MPS2),
            sigma_mg: w.sigma_mps2.map(|s| s * MG),
            before_mg: before[k] * MG,
            after_mg: after[k] * MG,
            leave_one_out_mg: loo[k].map(|e| e * MG),
        })
        .collect()
}

fn estimate(name: &str, value: f64, s: f64, scale: f64, unit: &str, digits: usize) -> Estimate {
    let (sigma, status) = if s.is_nan() {
        (None, "not estimated")
    } else if s.is_infinite() {
        (None, "unobservable")
    } else {
        (Some(s * scale), "estimated")
    };
    Estimate {
        name: name.to_string(),
        value: value * scale,
        sigma,
        unit: unit.to_string(),
        status,
        digits,
    }
}

fn parameter_estimates(cal: &Calibration, sigma: &[f64; PARAMETERS]) -> Vec<Estimate> {
    let p = cal.to_vector();
    (0..PARAMETERS)
        .map(|i| {
            let (scale, unit, digits) = match i {
                0..=2 => (MG, "mg", 3),
                3..=5 => (1.0, "", 6),
                _ => (1e3, "mrad", 3),
            };
            estimate(PARAMETER_NAMES[i], p[i], sigma[i], scale, unit, digits)
        })
        .collect()
}

/// accelsim equivalents with σ propagated from the parameters' σ (correlations ignored).
fn equivalent_estimates(cal: &Calibration, sigma: &[f64; PARAMETERS]) -> Vec<Estimate> {
    let eq = cal.model_equivalent().to_vector();
    let cov = Matrix9::from_fn(|r, c| {
        if r == c && sigma[r].is_finite() {
            sigma[r] * sigma[r]
        } else {
            0.0
        }
    });
    let eq_sigma = cal.equivalent_covariance(&cov);
    (0..PARAMETERS)
        .map(|i| {
            let (scale, unit, digits) = match i {
                0..=2 => (MG, "mg", 3),
                3..=5 => (100.0, "%", 4),
                _ => (1e3, "mrad", 3),
            };
            let s = if sigma[i].is_nan() {
                f64::NAN
            } else if sigma[i].is_finite() || i < 3 {
                eq_sigma[(i, i)].max(0.0).sqrt()
            } else {
                f64::INFINITY
            };
            let name = match i {
                6 => "δ_xy = C_xy + C_yx",
                7 => "δ_xz = C_xz + C_zx",
                8 => "δ_yz = C_yz + C_zy",
                _ => EQUIVALENT_NAMES[i],
            };
            estimate(name, eq[i], s, scale, unit, digits)
        })
        .collect()
}

/// "-0.000" / "+0.000" → "0.000".
pub fn no_neg_zero(s: String) -> String {
    let digits = s.trim_start_matches(['-', '+']);
    if digits.chars().all(|c| c == '0' || c == '.') {
        digits.to_string()
    } else {
        s
    }
}

fn spread_text(s: &SpreadMg) -> String {
    format!(
        "mean {}, std {:.3}, max |error| {:.3}",
        no_neg_zero(format!("{:+.3}", s.mean_mg)),
        s.std_mg,
        s.max_abs_mg
    )
}

impl Estimate {
    /// `± σ unit`, or why there is none.
    fn pm(&self) -> String {
        match (self.sigma, self.status) {
            (Some(s), _) => format!("± {:.*} {}", self.digits, s, self.unit),
            (None, "not estimated") => format!("{}  (not estimated)", self.unit),
            (None, _) => format!("{}  (unobservable with these poses)", self.unit),
        }
    }
}

impl CalibrationReport {
    /// The parameters file of this calibration (TOML via [`ParamsFile::to_toml`]).
    pub fn params_file(&self) -> ParamsFile {
        ParamsFile::new(
            &self.calibration,
            self.method.name(),
            self.gravity_mps2,
            self.windows.len(),
            Some(&self.sigma),
            self.unobservable.clone(),
        )
    }

    /// |ā_w| − g per window before, after and leave-one-out, m/s² (for plots).
    pub fn norm_errors_mps2(&self) -> (Vec<f64>, Vec<f64>, Vec<Option<f64>>) {
        let before = self.windows.iter().map(|w| w.before_mg / MG).collect();
        let after = self.windows.iter().map(|w| w.after_mg / MG).collect();
        let loo = self
            .windows
            .iter()
            .map(|w| w.leave_one_out_mg.map(|e| e / MG))
            .collect();
        (before, after, loo)
    }

    /// The still windows as a table (Markdown or CSV through [`Table`]).
    pub fn windows_table(&self) -> Table {
        let columns = [
            "#",
            "start_s",
            "end_s",
            "n",
            "mean_x_g",
            "mean_y_g",
            "mean_z_g",
            "sigma_x_mg",
            "sigma_y_mg",
            "sigma_z_mg",
            "before_mg",
            "after_mg",
            "loo_mg",
        ];
        let rows = self
            .windows
            .iter()
            .map(|w| {
                vec![
                    w.number.to_string(),
                    format!("{:.2}", w.start_s),
                    format!("{:.2}", w.end_s),
                    w.samples.to_string(),
                    format!("{:.5}", w.mean_g[0]),
                    format!("{:.5}", w.mean_g[1]),
                    format!("{:.5}", w.mean_g[2]),
                    format!("{:.2}", w.sigma_mg[0]),
                    format!("{:.2}", w.sigma_mg[1]),
                    format!("{:.2}", w.sigma_mg[2]),
                    format!("{:.3}", w.before_mg),
                    format!("{:.3}", w.after_mg),
                    w.leave_one_out_mg
                        .map_or(String::new(), |e| format!("{e:.3}")),
                ]
            })
            .collect();
        Table::new(&columns, rows)
    }

    /// The report as the CLI prints it.
    pub fn to_text(&self) -> String {
        let mut out = String::new();
        self.text_header(&mut out);
        self.text_windows(&mut out);
        out.push_str(&self.method_note);
        out.push('\n');
        self.text_parameters(&mut out);
        self.text_spread(&mut out);
        out
    }

    fn text_header(&self, out: &mut String) {
        let s = &self.source;
        let d = &self.detection;
        out.push_str(&format!(
            "{}: {} samples at {} Hz ({}); columns {} ({})\n",
            s.path,
            self.samples,
            s.rate_hz,
            s.rate_source,
            s.columns.join(","),
            s.unit_note
        ));
        out.push_str(&format!(
            "gravity g = {:.6} m/s² ({})\n",
            self.gravity_mps2, self.gravity_source
        ));
        out.push_str(&format!(
            "still windows: moving variance over {} samples ({} s), summed over x, y, z; quietest ≈ ({:.3} mg)² per axis; still if ≤ {} × quietest (≈ ({:.3} mg)² per axis); ends trimmed by a quarter window; at least {} samples: {} found\n",
            d.window_samples,
            d.window_s,
            d.quietest_sigma_mg,
            d.threshold_factor,
            d.threshold_sigma_mg,
            d.min_samples,
            self.windows.len()
        ));
    }

    fn text_windows(&self, out: &mut String) {
        out.push_str(&format!(
            "  {:>3} {:>9} {:>9} {:>6} {:>9} {:>9} {:>9} {:>17} {:>10} {:>10}\n",
            "#",
            "start_s",
            "end_s",
            "n",
            "mean_x_g",
            "mean_y_g",
            "mean_z_g",
            "σ x,y,z (mg)",
            "before_mg",
            "after_mg"
        ));
        for w in &self.windows {
            out.push_str(&format!(
                "  {:>3} {:>9.2} {:>9.2} {:>6} {:>9.5} {:>9.5} {:>9.5} {:>17} {:>10.3} {:>10.3}\n",
                w.number,
                w.start_s,
                w.end_s,
                w.samples,
                w.mean_g[0],
                w.mean_g[1],
                w.mean_g[2],
                format!(
                    "{:.2},{:.2},{:.2}",
                    w.sigma_mg[0], w.sigma_mg[1], w.sigma_mg[2]
                ),
                w.before_mg,
                w.after_mg
            ));
        }
    }

    fn text_parameters(&self, out: &mut String) {
        out.push_str(
            "parameters, a_true = T·K·(a_meas − b), T = [[1,0,0],[T_yx,1,0],[T_zx,T_zy,1]] (± 1σ):\n",
        );
        for p in &self.parameters {
            out.push_str(&format!(
                "  {:<5} = {:>12} {}\n",
                p.name,
                format!("{:.*}", p.digits, p.value),
                p.pm()
            ));
        }
        out.push_str(
            "accelsim model equivalents, y = (1 + ΔK/K)∘(f + C·f + B) (σ from the parameters' σ, correlations ignored):\n",
        );
        for p in &self.equivalents {
            out.push_str(&format!(
                "  {:<18} = {:>10} {}\n",
                p.name,
                format!("{:.*}", p.digits, p.value),
                p.pm()
            ));
        }
        out.push_str("  not identifiable from gravity: the rotation of the whole triad, (C_ij − C_ji)/2 (3 terms), and the split of each axis's sensitivity between ΔK/K and its row's length √(1 + Σ_j C_ij²)\n");
        if self.method == Method::Six {
            out.push_str(
                "  six-position: misalignment and non-orthogonality not estimated (T = I)\n",
            );
        }
        out.push_str(&format!(
            "unobservable with these poses: {}\n",
            if self.unobservable.is_empty() {
                "none".to_string()
            } else {
                self.unobservable.join("; ")
            }
        ));
    }

    fn text_spread(&self, out: &mut String) {
        let n = self.windows.len();
        let (sb, sa) = (&self.before, &self.after);
        out.push_str(&format!(
            "gravity-norm error |ā| − g over the {n} still windows (mg):\n"
        ));
        out.push_str(&format!("  before: {}\n", spread_text(sb)));
        out.push_str(&format!("  after:  {}\n", spread_text(sa)));
        if sa.std_mg > 0.0 {
            out.push_str(&format!(
                "  spread (std) reduced {:.1}×, largest error {:.1}×\n",
                sb.std_mg / sa.std_mg,
                sb.max_abs_mg / sa.max_abs_mg.max(f64::MIN_POSITIVE)
            ));
        }
        if self.method != Method::Multi {
            return;
        }
        match &self.leave_one_out {
            Some((count, s)) => out.push_str(&format!(
                "  leave-one-out (each window predicted by a fit to the others; {count} of {n} windows): {}\n",
                spread_text(s)
            )),
            None => out.push_str("  leave-one-out: not available (a fit without one window leaves parameters unobservable)\n"),
        }
        if n <= PARAMETERS + 3 {
            out.push_str(&format!(
                "  note: {n} windows for 9 parameters — the fitted residuals are nearly zero by construction; the leave-one-out figures are the honest check\n"
            ));
        }
    }
}
