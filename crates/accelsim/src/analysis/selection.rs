//! Sensor selection in navigation units: per Monte Carlo member, an optional simulated
//! calibration, then a strapdown mission ([`crate::analysis::strapdown`]); requirements as
//! percentiles over the members; an error budget by one-at-a-time runs.
//!
//! ## One member
//!
//! Member k is the part instance `Instance::Seeded { seed, index: k }` (as in
//! [`crate::analysis::montecarlo`]). With a [`CalibrationPlan`]:
//!
//! 1. **Calibration power-up.** The member is simulated through its full chain on the
//!    tumble — six-position ([`crate::world::motion::six_position`]) or an N-pose tumble
//!    ([`crate::world::motion::tumble`]) — at the calibration temperature, with noise
//!    streams of a different master seed (seed ⊕ [`CALIBRATION_SEED_SALT`]): a new power-up,
//!    so a new turn-on bias where the spec gives one, and independent noise.
//! 2. **The library's calibration** on that record: the tumble's still segments (trimmed by
//!    [`CalibrationPlan::trim_s`]; the fixture knows when it holds a pose, and
//!    [`crate::analysis::calibrate::detect_still`]'s noise-floor rule would not apply to the
//!    noise-free records of the budget runs) averaged into windows, then
//!    [`crate::analysis::calibrate::six_position`] (bias and scale) or
//!    [`crate::analysis::calibrate::multi_position`] (bias, scale, misalignment).
//! 3. **Mission power-up.** The same part instance, the mission's own streams (seed, k), at
//!    the operating temperature, corrected sample by sample: a_true = T·K·(y − b).
//!
//! **Operating temperature.** Member k runs at a constant temperature
//! T_k = A + (B − A)·frac((k + ½)·φ⁻¹), φ⁻¹ = (√5 − 1)/2 — a Weyl (golden-ratio) sequence,
//! deterministic and evenly spread over A … B, independent of the member's draws. Without
//! an operating range the mission runs at the calibration temperature (calibrated) or at
//! the part's reference temperature (uncalibrated).
//!
//! What is left after calibration, per member, is then the part's own: the calibration
//! fit's error from noise (white and slow noise during the tumble), turn-on-to-turn-on
//! repeatability, the change from the calibration temperature to T_k through the tempcos,
//! in-run instability and random walk, white noise, and whatever the linear calibration
//! model cannot remove (nonlinearity; misalignment after a six-position fit). The spec
//! format has no hysteresis or aging fields, so neither is modelled.
//!
//! ## Requirements ([`NavRequirement`])
//!
//! Each is a limit on the **largest** error over the mission up to a time t (the running
//! maximum, so a Schuler oscillation caught near its zero does not pass): horizontal
//! position, horizontal velocity, tilt (heading-independent: the angle between computed and
//! true vertical; or the levelling error max(|Δroll|, |Δpitch|)). A part type meets it if
//! the requirement's percentile (default 95th) over the members is within the limit;
//! [`assess`] also gives the fraction of members meeting each and all.
//!
//! ## Error budget ([`budget`])
//!
//! One-at-a-time runs over the same members: a baseline run with every term off (the part's
//! static errors and the calibration's model residual), and one run per term with only that
//! term on. With m_j the mean square of the metric over the members,
//!
//! ```text
//! s_0 = m_0,   s_j = max(m_j − m_0, 0),   share_j = s_j / Σ s
//! ```
//!
//! This is a variance decomposition when the metric is linear in independent zero-mean
//! sources (mean squares then add); the metric here is a running maximum of a norm, so it
//! is approximate, and [`Budget::additivity`] = Σ s / m_all (m_all with every term on)
//! shows how far: 1 when the terms add in quadrature.

use nalgebra::{Rotation3, Vector3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::analysis::calibrate::{
    multi_position, six_position as six_fit, CalibError, Calibration, StillWindow,
};
use crate::analysis::montecarlo::{percentile, McConfig};
use crate::analysis::strapdown::{NavConfig, NavError, NavSummary, Navigator};
use crate::model::equations::ModelForm;
use crate::model::params::Params;
use crate::model::part::{Instance, Part};
use crate::signal::chain::Temperature;
use crate::signal::sim::{Chain, SimConfig, SimError, Simulator};
use crate::world::motion::{six_position, tumble, Motion, MotionError};
use crate::world::scenario::Scenario;

/// XOR-ed into the master seed for the calibration power-up's streams.
pub const CALIBRATION_SEED_SALT: u64 = 0xCA11_B8A7_E000_0001;

/// Maximum tilt of a six-position pose accepted by the fit, degrees (the CLI default).
pub const SIX_POSITION_MAX_TILT_DEG: f64 = 15.0;

/// Which calibration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum CalibrationKind {
    /// Six-position closed form: bias and scale.
    SixPosition,
    /// Multi-position fit over an N-pose tumble: bias, scale and misalignment.
    Multi {
        /// Number of poses.
        poses: usize,
    },
}

/// How each member is calibrated.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CalibrationPlan {
    /// Method and poses.
    pub kind: CalibrationKind,
    /// Temperature of the calibration, °C.
    pub temperature_c: f64,
    /// Hold per pose, s.
    pub hold_s: f64,
    /// Move between poses, s.
    pub move_s: f64,
    /// Trimmed from each end of a hold before averaging, s (filter settling).
    pub trim_s: f64,
}

impl CalibrationPlan {
    /// `kind` at `temperature_c`, 10 s holds, 2 s moves, 1 s trims.
    pub fn new(kind: CalibrationKind, temperature_c: f64) -> CalibrationPlan {
        CalibrationPlan {
            kind,
            temperature_c,
            hold_s: 10.0,
            move_s: 2.0,
            trim_s: 1.0,
        }
    }
}

/// The error sources that can be switched one at a time (the part's static errors are
/// always present).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Terms {
    /// White and slow noise during the calibration tumble (the calibration-fit error).
    pub calibration_noise: bool,
    /// Turn-on bias (a new one per power-up).
    pub turn_on: bool,
    /// Temperature effects (calibration vs operating temperature).
    pub temperature: bool,
    /// Bias instability, Gauss–Markov and random walk during the mission.
    pub in_run: bool,
    /// White noise during the mission.
    pub white_noise: bool,
}

impl Terms {
    /// Every term on.
    pub const ALL: Terms = Terms {
        calibration_noise: true,
        turn_on: true,
        temperature: true,
        in_run: true,
        white_noise: true,
    };
    /// Every term off.
    pub const NONE: Terms = Terms {
        calibration_noise: false,
        turn_on: false,
        temperature: false,
        in_run: false,
        white_noise: false,
    };
    /// Names of the switchable terms, in [`Terms::only`] order.
    pub const NAMES: [&'static str; 5] = [
        "calibration fit (noise)",
        "turn-on repeatability",
        "temperature",
        "in-run instability and random walk",
        "white noise",
    ];
    /// Only term `j` (order of [`Terms::NAMES`]) on.
    pub fn only(j: usize) -> Terms {
        let mut t = Terms::NONE;
        match j {
            0 => t.calibration_noise = true,
            1 => t.turn_on = true,
            2 => t.temperature = true,
            3 => t.in_run = true,
            _ => t.white_noise = true,
        }
        t
    }
}

/// Settings of a navigation Monte Carlo.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SelectionConfig {
    /// Members, seed, tolerance, rate, chain; `duration_s` is the mission after alignment.
    pub mc: McConfig,
    /// The navigator (site, alignment, vertical channel, checks).
    pub nav: NavConfig,
    /// Calibration of every member (None: uncalibrated).
    pub calibration: Option<CalibrationPlan>,
    /// Operating temperature range A … B, °C (None: see the module docs).
    pub operating_c: Option<(f64, f64)>,
    /// Which error sources are on.
    pub terms: Terms,
}

/// A refused selection run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SelectionError {
    /// Simulation settings.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// Navigator settings.
    #[error(transparent)]
    Nav(#[from] NavError),
    /// The calibration scenario.
    #[error("calibration tumble: {0}")]
    Motion(#[from] MotionError),
    /// A member's calibration failed.
    #[error("{part}, member {member}: the simulated calibration failed: {error}")]
    Calibration {
        /// Part name.
        part: String,
        /// Member index.
        member: usize,
        /// Why.
        error: CalibError,
    },
    /// Bad temperatures.
    #[error("temperature {0}: give finite temperatures, the operating range as low..high")]
    Temperature(String),
    /// A part with fewer than three axes cannot navigate in three dimensions.
    #[error("{0} has fewer than three sensitive axes: a strapdown system needs a triad")]
    Axes(String),
}

/// What one member did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NavMember {
    /// Member index.
    pub index: usize,
    /// Operating temperature of the mission, °C.
    pub operating_c: f64,
    /// The calibration applied (b m/s², K, T rad), in the order of
    /// [`crate::analysis::calibrate::PARAMETER_NAMES`].
    pub calibration: Option<[f64; 9]>,
    /// The navigation errors.
    pub nav: NavSummary,
}

/// Operating temperature of member `k` (module docs).
pub fn operating_temperature_c(range: (f64, f64), k: usize) -> f64 {
    let phi_inv = (5f64.sqrt() - 1.0) / 2.0;
    range.0 + (range.1 - range.0) * ((k as f64 + 0.5) * phi_inv).fract()
}

fn chain_for(base: Chain, terms: &Terms, calibration_run: bool) -> (bool, Chain) {
    let noisy = if calibration_run {
        terms.calibration_noise
    } else {
        terms.in_run
    };
    let white = if calibration_run {
        terms.calibration_noise
    } else {
        terms.white_noise
    };
    (
        white,
        Chain {
            slow_noise: base.slow_noise && noisy,
            turn_on_bias: base.turn_on_bias && terms.turn_on,
            filter: base.filter,
            temperature: base.temperature && terms.temperature,
            saturation: base.saturation,
        },
    )
}

/// The calibration tumble of `plan` under gravity `g`.
pub fn calibration_motion(
    plan: &CalibrationPlan,
    g: f64,
    seed: u64,
) -> Result<Motion, MotionError> {
    match plan.kind {
        CalibrationKind::SixPosition => six_position(plan.hold_s, plan.move_s, g),
        CalibrationKind::Multi { poses } => tumble(poses, plan.hold_s, plan.move_s, seed, g),
    }
}

/// Simulates member `k`'s calibration power-up and fits the calibration.
pub fn calibrate_member(
    params: &Params,
    cfg: &SelectionConfig,
    plan: &CalibrationPlan,
    motion: &Motion,
    k: usize,
) -> Result<Calibration, SelectionError> {
    let part = member_part(params, &cfg.mc, k);
    let (white, chain) = chain_for(cfg.mc.chain, &cfg.terms, true);
    let mut sim = Simulator::new(
        part,
        motion.clone(),
        SimConfig {
            rate_hz: cfg.mc.rate_hz,
            duration_s: motion.duration_s(),
            seed: cfg.mc.seed ^ CALIBRATION_SEED_SALT,
            part_index: k as u64,
            model: ModelForm::General,
            noise: white,
            chain,
        },
    )?;
    sim.set_temperature(Temperature::Constant(plan.temperature_c));
    let rec = sim.record();
    let err = |error| SelectionError::Calibration {
        part: params.name.clone(),
        member: k,
        error,
    };
    let g = motion.gravity_mps2();
    let windows = still_windows(&rec, motion, cfg.mc.rate_hz, plan.trim_s);
    match plan.kind {
        CalibrationKind::SixPosition => Ok(six_fit(&windows, g, SIX_POSITION_MAX_TILT_DEG)
            .map_err(err)?
            .calibration),
        CalibrationKind::Multi { .. } => Ok(multi_position(&windows, g).map_err(err)?.calibration),
    }
}

/// The tumble's still segments as calibration windows, each trimmed by `trim_s` at both
/// ends (the fixture knows when it holds a pose; the same windows whatever the noise, so
/// the one-at-a-time budget runs compare like with like).
pub fn still_windows(
    rec: &[[f64; 3]],
    motion: &Motion,
    rate_hz: f64,
    trim_s: f64,
) -> Vec<StillWindow> {
    motion
        .spans()
        .iter()
        .filter(|s| s.2)
        .filter_map(|&(a, b, _)| {
            let start = ((a + trim_s) * rate_hz).ceil() as usize;
            let end = (((b - trim_s) * rate_hz).floor() as usize).min(rec.len());
            (end >= start + 5).then(|| StillWindow::from_samples(rec, start, end))
        })
        .collect()
}

fn member_part(params: &Params, mc: &McConfig, k: usize) -> Part {
    Part::new(
        params,
        Instance::Seeded {
            seed: mc.seed,
            index: k as u64,
            tolerance: mc.tolerance,
        },
    )
}

/// Runs member `k`: calibration (if planned), then the mission through `scenario` with
/// true attitude `attitude(t)`; `g` is the site gravity the scenario was built with.
pub fn member<S: Scenario + Clone>(
    params: &Params,
    scenario: &S,
    attitude: &(dyn Fn(f64) -> Rotation3<f64> + Sync),
    cfg: &SelectionConfig,
    cal_motion: Option<&Motion>,
    k: usize,
) -> Result<NavMember, SelectionError> {
    let calibration = match (&cfg.calibration, cal_motion) {
        (Some(plan), Some(m)) => Some(calibrate_member(params, cfg, plan, m, k)?),
        _ => None,
    };
    let part = member_part(params, &cfg.mc, k);
    let t_ref = part.reference_temperature_c;
    let operating_c = match (cfg.operating_c, &cfg.calibration) {
        (Some(r), _) => operating_temperature_c(r, k),
        (None, Some(p)) => p.temperature_c,
        (None, None) => t_ref,
    };
    let (white, chain) = chain_for(cfg.mc.chain, &cfg.terms, false);
    let mut sim = Simulator::new(
        part,
        scenario.clone(),
        SimConfig {
            rate_hz: cfg.mc.rate_hz,
            duration_s: cfg.nav.alignment_s + cfg.mc.duration_s,
            seed: cfg.mc.seed,
            part_index: k as u64,
            model: ModelForm::General,
            noise: white,
            chain,
        },
    )?;
    sim.set_temperature(Temperature::Constant(operating_c));
    let mut nav = Navigator::new(cfg.nav, cfg.mc.rate_hz, attitude)?;
    // The correction T·K·(y − b) with T·K formed once (identity for an uncalibrated run).
    let (m, b) = calibration
        .as_ref()
        .map_or((nalgebra::Matrix3::identity(), Vector3::zeros()), |c| {
            (c.matrix(), c.bias_mps2)
        });
    super::for_each_with_truth(&mut sim, |y, f| {
        let a = m * (Vector3::new(y[0], y[1], y[2]) - b);
        nav.push(&[a.x, a.y, a.z], &f);
    });
    Ok(NavMember {
        index: k,
        operating_c,
        calibration: calibration.map(|c| c.to_vector()),
        nav: nav.finish(),
    })
}

/// Runs every member (in parallel; results in index order, identical at any thread
/// count). `progress` gets the number of members finished.
pub fn run<S: Scenario + Clone + Sync>(
    params: &Params,
    scenario: &S,
    attitude: &(dyn Fn(f64) -> Rotation3<f64> + Sync),
    cfg: &SelectionConfig,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Vec<NavMember>, SelectionError> {
    if params.axes.count() < 3 {
        return Err(SelectionError::Axes(params.name.clone()));
    }
    if let Some((a, b)) = cfg.operating_c {
        if !(a.is_finite() && b.is_finite() && a <= b) {
            return Err(SelectionError::Temperature(format!("{a}..{b}")));
        }
    }
    let g = Navigator::new(cfg.nav, cfg.mc.rate_hz, attitude)?.site_gravity_mps2();
    let cal_motion = match &cfg.calibration {
        Some(p) => {
            if !p.temperature_c.is_finite() {
                return Err(SelectionError::Temperature(p.temperature_c.to_string()));
            }
            Some(calibration_motion(p, g, cfg.mc.seed)?)
        }
        None => None,
    };
    let done = std::sync::atomic::AtomicUsize::new(0);
    (0..cfg.mc.members)
        .into_par_iter()
        .map(|k| {
            let m = member(params, scenario, attitude, cfg, cal_motion.as_ref(), k);
            let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            if d.is_multiple_of(16) || d == cfg.mc.members {
                progress(d);
            }
            m
        })
        .collect()
}

/// A navigation requirement: a limit on the running maximum of an error up to a mission
/// time, met by a part type if the percentile `percentile` over the members is within it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NavRequirement {
    /// Which error.
    pub metric: NavMetric,
    /// Limit, in the metric's unit (m, m/s, degrees).
    pub limit: f64,
    /// Mission time (after alignment), s.
    pub at_s: f64,
    /// Percentile (0 … 1) over the members that must be within the limit.
    pub percentile: f64,
}

/// A navigation error metric.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum NavMetric {
    /// Horizontal position error, m.
    HorizontalPosition,
    /// Horizontal velocity error, m/s.
    HorizontalVelocity,
    /// Heading-independent tilt (computed vs true vertical), degrees.
    Tilt,
    /// Levelling tilt max(|Δroll|, |Δpitch|), degrees.
    Levelling,
}

impl NavMetric {
    /// Name with unit, for tables.
    pub fn name(self) -> &'static str {
        match self {
            NavMetric::HorizontalPosition => "horizontal position error (m)",
            NavMetric::HorizontalVelocity => "horizontal velocity error (m/s)",
            NavMetric::Tilt => "tilt, heading-independent (deg)",
            NavMetric::Levelling => "levelling tilt (deg)",
        }
    }
}

impl NavRequirement {
    /// The metric's value for `m` (the check at `at_s` must be in `checks_s`).
    pub fn value(&self, m: &NavMember, checks_s: &[f64]) -> f64 {
        let c = checks_s
            .iter()
            .position(|t| *t == self.at_s)
            .and_then(|i| m.nav.checks.get(i))
            .unwrap_or(&m.nav.whole);
        match self.metric {
            NavMetric::HorizontalPosition => c.horizontal_position_m,
            NavMetric::HorizontalVelocity => c.horizontal_velocity_mps,
            NavMetric::Tilt => c.tilt_deg,
            NavMetric::Levelling => c.levelling_deg,
        }
    }
}

/// Check times (distinct, in order of first use) for `reqs`, for [`NavConfig::checks_s`].
pub fn check_times(reqs: &[NavRequirement]) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::new();
    for r in reqs {
        if !out.contains(&r.at_s) {
            out.push(r.at_s);
        }
    }
    out
}

/// How a part type fares against one requirement.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Assessment {
    /// The requirement.
    pub requirement: NavRequirement,
    /// Fraction of members within the limit.
    pub fraction_met: f64,
    /// The requirement's percentile of the metric over the members.
    pub value_at_percentile: f64,
    /// Whether the percentile is within the limit.
    pub met: bool,
}

/// Per requirement: the fraction of members within the limit and the percentile; and the
/// fraction of members meeting every requirement.
pub fn assess(members: &[NavMember], reqs: &[NavRequirement]) -> (f64, Vec<Assessment>) {
    let checks = check_times(reqs);
    let n = members.len().max(1) as f64;
    let per = reqs
        .iter()
        .map(|r| {
            let mut v: Vec<f64> = members.iter().map(|m| r.value(m, &checks)).collect();
            let fraction_met = v.iter().filter(|x| **x <= r.limit).count() as f64 / n;
            v.sort_by(|a, b| a.total_cmp(b));
            let value_at_percentile = if v.is_empty() {
                f64::NAN
            } else {
                percentile(&v, r.percentile)
            };
            Assessment {
                requirement: *r,
                fraction_met,
                value_at_percentile,
                met: value_at_percentile <= r.limit,
            }
        })
        .collect();
    let all = members
        .iter()
        .filter(|m| reqs.iter().all(|r| r.value(m, &checks) <= r.limit))
        .count() as f64
        / n;
    (all, per)
}

/// One line of an error budget.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BudgetLine {
    /// Term name.
    pub term: String,
    /// Mean square of the metric with this term alone (over the baseline), unit².
    pub mean_square: f64,
    /// s_j (module docs), unit².
    pub contribution: f64,
    /// Share of Σ s, 0 … 1.
    pub share: f64,
}

/// An error budget (module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Budget {
    /// The metric decomposed.
    pub requirement: NavRequirement,
    /// Baseline first ("static errors after calibration"), then the terms of [`Terms::NAMES`].
    pub lines: Vec<BudgetLine>,
    /// Mean square with every term on, unit².
    pub mean_square_all: f64,
    /// Σ s / m_all (1 when the terms add in quadrature).
    pub additivity: f64,
}

impl Budget {
    /// The lines sorted by share, largest first.
    pub fn ranked(&self) -> Vec<&BudgetLine> {
        let mut v: Vec<&BudgetLine> = self.lines.iter().collect();
        v.sort_by(|a, b| b.share.total_cmp(&a.share));
        v
    }
    /// "term 61 %, term 22 %" for the largest `n` shares.
    pub fn dominant(&self, n: usize) -> String {
        self.ranked()
            .iter()
            .take(n)
            .map(|l| format!("{} {:.0} %", l.term, 100.0 * l.share))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// The error budget of `req`'s metric by one-at-a-time runs (module docs); `all` are the
/// members of the run with every term on (`cfg.terms` = [`Terms::ALL`]).
pub fn budget<S: Scenario + Clone + Sync>(
    params: &Params,
    scenario: &S,
    attitude: &(dyn Fn(f64) -> Rotation3<f64> + Sync),
    cfg: &SelectionConfig,
    req: &NavRequirement,
    all: &[NavMember],
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Budget, SelectionError> {
    let checks = check_times(std::slice::from_ref(req));
    let mut c = *cfg;
    c.nav.checks_s = [Some(req.at_s), None, None, None];
    let ms = |members: &[NavMember]| {
        members
            .iter()
            .map(|m| req.value(m, &checks).powi(2))
            .sum::<f64>()
            / members.len().max(1) as f64
    };
    let all_checks: Vec<f64> = cfg.nav.checks_s.iter().flatten().copied().collect();
    let m_all = all
        .iter()
        .map(|m| req.value(m, &all_checks).powi(2))
        .sum::<f64>()
        / all.len().max(1) as f64;
    c.terms = Terms::NONE;
    let m0 = ms(&run(params, scenario, attitude, &c, progress)?);
    let mut lines = vec![BudgetLine {
        term: if cfg.calibration.is_some() {
            "static errors after calibration".into()
        } else {
            "static part errors (bias, scale, misalignment)".into()
        },
        mean_square: m0,
        contribution: m0,
        share: 0.0,
    }];
    for (j, name) in Terms::NAMES.iter().enumerate() {
        c.terms = Terms::only(j);
        if j == 0 && cfg.calibration.is_none() {
            lines.push(BudgetLine {
                term: (*name).into(),
                mean_square: m0,
                contribution: 0.0,
                share: 0.0,
            });
            continue;
        }
        let mj = ms(&run(params, scenario, attitude, &c, progress)?);
        lines.push(BudgetLine {
            term: (*name).into(),
            mean_square: mj,
            contribution: (mj - m0).max(0.0),
            share: 0.0,
        });
    }
    let total: f64 = lines.iter().map(|l| l.contribution).sum();
    for l in &mut lines {
        l.share = if total > 0.0 {
            l.contribution / total
        } else {
            0.0
        };
    }
    Ok(Budget {
        requirement: *req,
        lines,
        mean_square_all: m_all,
        additivity: if m_all > 0.0 { total / m_all } else { f64::NAN },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::params::{derive, Convention};
    use crate::model::part::Tolerance;
    use crate::world::gravity::{gravity_mps2, GravityModel, KYIV};
    use crate::world::scenario::{Orientation, Still};

    fn setup(members: usize, duration_s: f64) -> (Params, Still, SelectionConfig) {
        let p = derive(
            &crate::spec::catalog::get("ADXL355").unwrap().unwrap(),
            Convention::Datasheet,
        );
        let g = gravity_mps2(GravityModel::Paper, KYIV.lat_deg, 0.0).unwrap();
        let still = Still::new(Orientation::default(), g);
        let mut nav = NavConfig::at(KYIV);
        nav.alignment_s = 10.0;
        nav.nav_rate_hz = 5.0;
        nav.checks_s = [Some(duration_s), None, None, None];
        let cfg = SelectionConfig {
            mc: McConfig {
                members,
                seed: 3,
                tolerance: Tolerance::Normal3Sigma,
                rate_hz: 50.0,
                duration_s,
                white_noise: true,
                chain: Chain::full(),
            },
            nav,
            calibration: None,
            operating_c: None,
            terms: Terms::ALL,
        };
        (p, still, cfg)
    }

    #[test]
    fn operating_temperatures_are_spread_over_the_range() {
        let t: Vec<f64> = (0..1000)
            .map(|k| operating_temperature_c((-20.0, 60.0), k))
            .collect();
        assert!(t.iter().all(|x| (-20.0..=60.0).contains(x)));
        // A Weyl sequence's discrepancy is O(log n / n): every 8 °C bin holds 100 ± 5.
        for b in 0..10 {
            let lo = -20.0 + 8.0 * b as f64;
            let n = t.iter().filter(|x| **x >= lo && **x < lo + 8.0).count();
            assert!((95..=105).contains(&n), "bin {b}: {n}");
        }
    }

    #[test]
    fn six_position_calibration_of_a_noise_free_part_restores_the_truth() {
        // Only bias and scale drawn (coupling and nonlinearity zeroed), every term off:
        // y = (1 + s)∘(f + B), which the six-position closed form inverts exactly, so the
        // corrected output equals the true specific force to rounding.
        let (mut p, _, mut cfg) = setup(5, 60.0);
        p.misalignment_bound_rad = 0.0;
        p.cross_axis_bound = 0.0;
        p.nonlinearity_fs_bound = [0.0; 3];
        cfg.terms = Terms::NONE;
        let plan = CalibrationPlan::new(CalibrationKind::SixPosition, 25.0);
        let g = 9.8106;
        let motion = calibration_motion(&plan, g, 1).unwrap();
        let f = Vector3::new(0.3, -0.4, 9.8);
        for k in 0..cfg.mc.members {
            let cal = calibrate_member(&p, &cfg, &plan, &motion, k).unwrap();
            let c = member_part(&p, &cfg.mc, k).coefficients;
            assert!(c.b.norm() > 1e-4, "the part has a bias to remove");
            let y = Vector3::from_fn(|i, _| (1.0 + c.dk_over_k[i]) * (f[i] + c.b[i]));
            let back = cal.apply(&y);
            assert!((back - f).norm() < 1e-9 * g, "member {k}: {back} vs {f}");
        }
    }

    #[test]
    fn identical_at_any_thread_count_and_budget_shares_sum_to_one() {
        let (p, still, mut cfg) = setup(8, 60.0);
        cfg.calibration = Some(CalibrationPlan::new(CalibrationKind::SixPosition, 25.0));
        cfg.operating_c = Some((-20.0, 60.0));
        let att = |_t: f64| Rotation3::identity();
        let go = |n| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .unwrap()
                .install(|| run(&p, &still, &att, &cfg, &|_| {}).unwrap())
        };
        let one = go(1);
        assert_eq!(one, go(2));
        let req = NavRequirement {
            metric: NavMetric::HorizontalPosition,
            limit: 1.0,
            at_s: 60.0,
            percentile: 0.95,
        };
        let b = budget(&p, &still, &att, &cfg, &req, &one, &|_| {}).unwrap();
        let s: f64 = b.lines.iter().map(|l| l.share).sum();
        assert!((s - 1.0).abs() < 1e-12, "{b:?}");
        assert_eq!(b.lines.len(), 6);
        let (all, per) = assess(&one, &[req]);
        assert!((0.0..=1.0).contains(&all));
        assert_eq!(all, per[0].fraction_met);
    }
}
