//! Part-to-part Monte Carlo and sensor selection against requirements.
//!
//! Member k of a Monte Carlo run is the part instance `Instance::Seeded { seed, index: k }`
//! (every error drawn within its datasheet tolerance on its own stream) simulated through
//! the scenario with noise streams of part index k. Members are independent and collected
//! in index order, so the result is **bit-identical at any thread count** (rayon).
//!
//! Per member, from the output y(t) and the true specific force f(t), with e = y − f:
//!
//! ```text
//! tilt error   = max(|φ̂ − φ|, |θ̂ − θ|),  φ = atan2(f̄_y, f̄_z), θ = atan2(−f̄_x, √(f̄_y² + f̄_z²))
//!                (means over the run; φ̂, θ̂ from ȳ: the levelling error of a still sensor)
//! velocity drift  = |Σ e·Δt|            after the run's duration T (3-D, m/s)
//! position drift  = |Σ (Σ e·Δt)·Δt|     (m)
//! noise           = max over axes of the standard deviation of e (m/s², band 0 … f_s/2)
//! saturation margin = min over axes of (range − max|(1 + s_i)·(f_i + B_i)|)/range
//!                     (the member's own bias B and scale error s; < 0: it cannot measure it)
//! ```

use rayon::prelude::*;

use crate::model::equations::ModelForm;
use crate::model::params::Params;
use crate::model::part::{Instance, Part, Tolerance};
use crate::signal::sim::{Chain, SimConfig, SimError, Simulator};
use crate::world::scenario::Scenario;

/// Settings of a Monte Carlo run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct McConfig {
    /// Number of parts.
    pub members: usize,
    /// Master seed (instances and noise).
    pub seed: u64,
    /// How bounds are read.
    pub tolerance: Tolerance,
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Duration, s.
    pub duration_s: f64,
    /// White noise on.
    pub white_noise: bool,
    /// Signal chain.
    pub chain: Chain,
}

/// What one member did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Metrics {
    /// Part index.
    pub index: usize,
    /// Bias per axis (the instance's), m/s².
    pub bias_mps2: [f64; 3],
    /// Scale error per axis.
    pub scale_error: [f64; 3],
    /// Mean output per axis, m/s².
    pub mean_mps2: [f64; 3],
    /// Levelling (tilt) error, degrees (None for a part with fewer than 3 axes).
    pub tilt_error_deg: Option<f64>,
    /// Velocity drift after the run, m/s.
    pub velocity_drift_mps: f64,
    /// Position drift after the run, m.
    pub position_drift_m: f64,
    /// Output noise (largest axis's σ of y − f), m/s².
    pub noise_mps2: f64,
    /// Saturation margin (fraction of the range; < 0: beyond the range), with the member's
    /// own bias and scale error.
    pub saturation_margin: f64,
}

/// Runs `cfg.members` instances of `params` through `scenario`. `progress` is called with
/// the number of members finished (from any thread).
pub fn run<S: Scenario + Clone + Sync>(
    params: &Params,
    scenario: &S,
    cfg: &McConfig,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Vec<Metrics>, SimError> {
    run_members(params, scenario, cfg, 0..cfg.members, progress)
}

/// [`run`] of the members `range` only (a shard of the run: see
/// [`crate::analysis::shard`]); member k is the same bits in any range that holds it.
/// `progress` is called with the number of this range's members finished.
pub fn run_members<S: Scenario + Clone + Sync>(
    params: &Params,
    scenario: &S,
    cfg: &McConfig,
    range: std::ops::Range<usize>,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Vec<Metrics>, SimError> {
    let count = range.len();
    // Validate once (rate, duration) before spawning.
    Simulator::new(
        Part::new(params, Instance::Typical),
        scenario.clone(),
        sim_config(cfg, 0),
    )?;
    let done = std::sync::atomic::AtomicUsize::new(0);
    let out: Result<Vec<Metrics>, SimError> = range
        .into_par_iter()
        .map(|k| {
            let m = member(params, scenario, cfg, k);
            let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            if d.is_multiple_of(64) || d == count {
                progress(d);
            }
            m
        })
        .collect();
    out
}

fn sim_config(cfg: &McConfig, k: usize) -> SimConfig {
    SimConfig {
        rate_hz: cfg.rate_hz,
        duration_s: cfg.duration_s,
        seed: cfg.seed,
        part_index: k as u64,
        model: ModelForm::General,
        noise: cfg.white_noise,
        chain: cfg.chain,
    }
}

/// Simulates member `k` and computes its metrics.
pub fn member<S: Scenario + Clone>(
    params: &Params,
    scenario: &S,
    cfg: &McConfig,
    k: usize,
) -> Result<Metrics, SimError> {
    let part = Part::new(
        params,
        Instance::Seeded {
            seed: cfg.seed,
            index: k as u64,
            tolerance: cfg.tolerance,
        },
    );
    let c = part.coefficients;
    let axes = part.axes;
    let range = part.range_mps2;
    let mut sim = Simulator::new(part, scenario.clone(), sim_config(cfg, k))?;
    let dt = 1.0 / cfg.rate_hz;
    let n = sim.len().max(1) as f64;
    let (mut sum_y, mut sum_f) = ([0.0; 3], [0.0; 3]);
    let (mut sum_e, mut sum_e2) = ([0.0; 3], [0.0; 3]);
    let (mut vel, mut pos) = ([0.0; 3], [0.0; 3]);
    let mut max_f = [0.0f64; 3];
    super::for_each_with_truth(&mut sim, |y, f| {
        for i in 0..3 {
            if !axes.0[i] {
                continue;
            }
            let e = y[i] - f[i];
            sum_y[i] += y[i];
            sum_f[i] += f[i];
            sum_e[i] += e;
            sum_e2[i] += e * e;
            vel[i] += e * dt;
            pos[i] += vel[i] * dt;
            max_f[i] = max_f[i].max(((1.0 + c.dk_over_k[i]) * (f[i] + c.b[i])).abs());
        }
    });
    let mean = |s: [f64; 3]| s.map(|x| x / n);
    let (my, mf, me) = (mean(sum_y), mean(sum_f), mean(sum_e));
    let tilt = |v: [f64; 3]| {
        (
            v[1].atan2(v[2]),
            (-v[0]).atan2((v[1] * v[1] + v[2] * v[2]).sqrt()),
        )
    };
    let tilt_error_deg = (axes.count() == 3).then(|| {
        let (r1, p1) = tilt(my);
        let (r0, p0) = tilt(mf);
        let wrap = |d: f64| {
            (d + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
        };
        wrap(r1 - r0).abs().max(wrap(p1 - p0).abs()).to_degrees()
    });
    let norm = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let noise = (0..3)
        .filter(|i| axes.0[*i])
        .map(|i| ((sum_e2[i] / n - me[i] * me[i]).max(0.0) * n / (n - 1.0).max(1.0)).sqrt())
        .fold(0.0, f64::max);
    let margin = (0..3)
        .filter(|i| axes.0[*i])
        .map(|i| (range[i] - max_f[i]) / range[i])
        .fold(f64::INFINITY, f64::min);
    Ok(Metrics {
        index: k,
        bias_mps2: [c.b[0], c.b[1], c.b[2]],
        scale_error: [c.dk_over_k[0], c.dk_over_k[1], c.dk_over_k[2]],
        mean_mps2: my,
        tilt_error_deg,
        velocity_drift_mps: norm(vel),
        position_drift_m: norm(pos),
        noise_mps2: noise,
        saturation_margin: margin,
    })
}

/// A requirement on a metric: the metric must not exceed `limit` (in the metric's SI unit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Requirement {
    /// Tilt (levelling) error ≤ limit, degrees.
    TiltDeg(f64),
    /// Velocity drift ≤ limit, m/s.
    VelocityMps(f64),
    /// Position drift ≤ limit, m.
    PositionM(f64),
    /// Output noise ≤ limit, m/s².
    NoiseMps2(f64),
    /// Saturation margin ≥ limit (fraction of range).
    SaturationMargin(f64),
}

impl Requirement {
    /// Whether `m` meets it (`None`: the part cannot be judged on it, e.g. tilt of a
    /// single-axis part).
    pub fn met(&self, m: &Metrics) -> Option<bool> {
        match *self {
            Requirement::TiltDeg(l) => m.tilt_error_deg.map(|t| t <= l),
            Requirement::VelocityMps(l) => Some(m.velocity_drift_mps <= l),
            Requirement::PositionM(l) => Some(m.position_drift_m <= l),
            Requirement::NoiseMps2(l) => Some(m.noise_mps2 <= l),
            Requirement::SaturationMargin(l) => Some(m.saturation_margin >= l),
        }
    }
    /// The metric's value for `m`.
    pub fn value(&self, m: &Metrics) -> Option<f64> {
        match self {
            Requirement::TiltDeg(_) => m.tilt_error_deg,
            Requirement::VelocityMps(_) => Some(m.velocity_drift_mps),
            Requirement::PositionM(_) => Some(m.position_drift_m),
            Requirement::NoiseMps2(_) => Some(m.noise_mps2),
            Requirement::SaturationMargin(_) => Some(m.saturation_margin),
        }
    }
    /// The percentile that matters for the limit: 0.95 for a "≤" limit (the worst 5 %
    /// are above it), 0.05 for the saturation margin's "≥" limit (the worst 5 % below).
    pub fn tail(&self) -> f64 {
        match self {
            Requirement::SaturationMargin(_) => 0.05,
            _ => 0.95,
        }
    }
    /// The limit as text with its comparison, e.g. "≤ 0.1°" or "≥ 0.2".
    pub fn bound(&self) -> String {
        match *self {
            Requirement::TiltDeg(x) => format!("≤ {x}°"),
            Requirement::VelocityMps(x) => format!("≤ {x} m/s"),
            Requirement::PositionM(x) => format!("≤ {x} m"),
            Requirement::NoiseMps2(x) => format!(
                "≤ {:.4} mg",
                x / crate::spec::units::STANDARD_GRAVITY_MPS2 * 1e3
            ),
            Requirement::SaturationMargin(x) => format!("≥ {x}"),
        }
    }
    /// Short name with unit, for tables.
    pub fn name(&self) -> &'static str {
        match self {
            Requirement::TiltDeg(_) => "tilt (deg)",
            Requirement::VelocityMps(_) => "velocity drift (m/s)",
            Requirement::PositionM(_) => "position drift (m)",
            Requirement::NoiseMps2(_) => "noise (mg)",
            Requirement::SaturationMargin(_) => "saturation margin",
        }
    }
}

/// Per requirement: (fraction of members meeting it, the requirement's
/// [`Requirement::tail`] percentile of its metric); `None` where the part cannot be judged.
pub type PerRequirement = Vec<(Option<f64>, Option<f64>)>;

/// The fraction of members meeting every requirement (None if some requirement cannot be
/// judged for this part), and per requirement (fraction, the [`Requirement::tail`]
/// percentile of the metric: the 95th for a "≤" limit, the 5th for a "≥" limit).
pub fn assess(members: &[Metrics], reqs: &[Requirement]) -> (Option<f64>, PerRequirement) {
    let n = members.len().max(1) as f64;
    let per: PerRequirement = reqs
        .iter()
        .map(|r| {
            let met: Option<Vec<bool>> = members.iter().map(|m| r.met(m)).collect();
            let frac = met.map(|v| v.iter().filter(|b| **b).count() as f64 / n);
            let mut vals: Vec<f64> = members.iter().filter_map(|m| r.value(m)).collect();
            vals.sort_by(|a, b| a.total_cmp(b));
            let tail = (!vals.is_empty()).then(|| percentile(&vals, r.tail()));
            (frac, tail)
        })
        .collect();
    let all = members
        .iter()
        .map(|m| {
            reqs.iter()
                .map(|r| r.met(m))
                .collect::<Option<Vec<bool>>>()
                .map(|v| v.iter().all(|b| *b))
        })
        .collect::<Option<Vec<bool>>>()
        .map(|v| v.iter().filter(|b| **b).count() as f64 / n);
    (all, per)
}

/// Percentile `p` (0 … 1) of sorted values, linear interpolation.
pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    let x = p * (sorted.len() - 1) as f64;
    let i = x.floor() as usize;
    let j = (i + 1).min(sorted.len() - 1);
    sorted[i] + (sorted[j] - sorted[i]) * (x - i as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::params::{derive, Convention};
    use crate::world::scenario::{Orientation, Still};

    fn cfg(members: usize) -> McConfig {
        McConfig {
            members,
            seed: 5,
            tolerance: Tolerance::Normal3Sigma,
            rate_hz: 50.0,
            duration_s: 4.0,
            white_noise: true,
            chain: Chain::default(),
        }
    }

    #[test]
    fn identical_at_any_thread_count() {
        let p = derive(
            &crate::spec::catalog::get("ADXL335").unwrap().unwrap(),
            Convention::Datasheet,
        );
        let still = Still::new(Orientation::default(), 9.81);
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| run(&p, &still, &cfg(40), &|_| {}).unwrap());
        let two = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap()
            .install(|| run(&p, &still, &cfg(40), &|_| {}).unwrap());
        assert_eq!(one, two);
        assert!(one.iter().enumerate().all(|(k, m)| m.index == k));
    }

    #[test]
    fn tilt_error_of_a_biased_part_is_its_bias_angle() {
        // Only biases drawn (scale, coupling, nonlinearity bounds zeroed), no noise:
        // ȳ = f + B, so φ̂ = atan2(b_y, g + b_z), θ̂ = atan2(−b_x, √(b_y² + (g + b_z)²)).
        let mut p = derive(
            &crate::spec::catalog::get("ADXL335").unwrap().unwrap(),
            Convention::Datasheet,
        );
        p.scale_error_bound = [0.0; 3];
        p.misalignment_bound_rad = 0.0;
        p.package_alignment_rad = 0.0;
        p.cross_axis_bound = 0.0;
        p.nonlinearity_fs_bound = [0.0; 3];
        let g = 9.81;
        let still = Still::new(Orientation::default(), g);
        let mut c = cfg(20);
        c.white_noise = false;
        for m in run(&p, &still, &c, &|_| {}).unwrap() {
            let [bx, by, bz] = m.bias_mps2;
            let want = by
                .atan2(g + bz)
                .abs()
                .max((-bx).atan2((by * by + (g + bz) * (g + bz)).sqrt()).abs())
                .to_degrees();
            assert!(
                (m.tilt_error_deg.unwrap() - want).abs() < 1e-9,
                "{m:?} vs {want}"
            );
        }
    }

    #[test]
    fn saturation_margin_uses_each_members_bias_and_the_low_tail() {
        // Still on z: the margin of member k is (R − |(1 + s_z)(g + B_z)|)/R on z, less on
        // x, y only if their bias is that large; members differ, and the table reads the
        // 5th percentile.
        let p = derive(
            &crate::spec::catalog::get("ADXL335").unwrap().unwrap(),
            Convention::Datasheet,
        );
        let g = 9.81;
        let still = Still::new(Orientation::default(), g);
        let mut c = cfg(50);
        c.white_noise = false;
        let m = run(&p, &still, &c, &|_| {}).unwrap();
        for x in &m {
            let r = p.range_mps2;
            let want = (0..3)
                .map(|i| {
                    let f = [0.0, 0.0, g][i];
                    (r[i] - ((1.0 + x.scale_error[i]) * (f + x.bias_mps2[i])).abs()) / r[i]
                })
                .fold(f64::INFINITY, f64::min);
            assert!((x.saturation_margin - want).abs() < 1e-12);
        }
        assert!(m[0].saturation_margin != m[1].saturation_margin);
        let req = Requirement::SaturationMargin(0.2);
        let (_, per) = assess(&m, &[req]);
        let mut v: Vec<f64> = m.iter().map(|x| x.saturation_margin).collect();
        v.sort_by(|a, b| a.total_cmp(b));
        assert_eq!(per[0].1, Some(percentile(&v, 0.05)));
    }

    #[test]
    fn package_rotation_enters_the_tilt_statistics() {
        // Only the ±1° package alignment drawn: a level part's tilt error is the
        // rotation's tilt, never beyond the bound and not zero.
        let mut p = derive(
            &crate::spec::catalog::get("ADXL335").unwrap().unwrap(),
            Convention::Datasheet,
        );
        p.scale_error_bound = [0.0; 3];
        p.bias_bound_mps2 = [0.0; 3];
        p.misalignment_bound_rad = 0.0;
        p.cross_axis_bound = 0.0;
        p.nonlinearity_fs_bound = [0.0; 3];
        let still = Still::new(Orientation::default(), 9.81);
        let mut c = cfg(20);
        c.white_noise = false;
        let tilts: Vec<f64> = run(&p, &still, &c, &|_| {})
            .unwrap()
            .iter()
            .map(|m| m.tilt_error_deg.unwrap())
            .collect();
        let bound = p.package_alignment_rad.to_degrees();
        assert!(
            tilts.iter().all(|&t| t <= bound * (1.0 + 1e-6)),
            "{tilts:?}"
        );
        assert!(tilts.iter().all(|&t| t > 0.0), "{tilts:?}");
    }

    #[test]
    fn drift_of_a_pure_bias_is_bt_and_bt2_over_2() {
        let p = derive(
            &crate::spec::catalog::get("ADXL335").unwrap().unwrap(),
            Convention::Datasheet,
        );
        let still = Still::new(Orientation::default(), 9.81);
        let mut c = cfg(3);
        c.white_noise = false;
        let t = c.duration_s;
        for m in run(&p, &still, &c, &|_| {}).unwrap() {
            let e: Vec<f64> = (0..3)
                .map(|i| m.mean_mps2[i] - [0.0, 0.0, 9.81][i])
                .collect();
            let en = (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt();
            assert!((m.velocity_drift_mps / (en * t) - 1.0).abs() < 1e-9);
            // Σ over n samples of (k·e·Δt)·Δt = e·Δt²·n(n+1)/2 ≈ e·T²/2·(1 + 1/n)
            let n = c.rate_hz * t;
            assert!((m.position_drift_m / (en * t * t / 2.0 * (1.0 + 1.0 / n)) - 1.0).abs() < 1e-9);
        }
    }
}
