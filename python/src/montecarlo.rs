//! Monte Carlo campaigns in shards: `montecarlo_shard` runs shard I/N of a `montecarlo`
//! or `compare` campaign as the CLI's `--shard I/N -o FILE` does and returns the same shard
//! file text; `merge_shards` merges shards (from here or from the CLI) as `accelsim merge`.

use accelsim::analysis::montecarlo::{run_members, McConfig, Requirement};
use accelsim::analysis::montecarlo_report::{McStatistics, Ranking};
use accelsim::analysis::shard::{merge, run_options, Shard, ShardFile, ShardPart};
use accelsim::model::params::{derive, Convention, MissingPolicy, Params};
use accelsim::signal::sim::Chain;
use accelsim::world::gravity::{gravity_mps2, GravityModel};
use accelsim::world::motion::Motion;
use accelsim::world::scenario::{Orientation, Still};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::common::{SiteArg, SpecArg};
use crate::value_error;

/// The shard I/N of a campaign: `command` `montecarlo` (one part) or `compare` (parts
/// ranked against `requirements`, pairs (kind, limit SI): `tilt_deg`, `velocity_mps`,
/// `position_m`, `noise_mps2`, `saturation_margin`). Settings as `accelsim montecarlo`'s
/// (defaults: 60 s or the scenario's, 100 Hz, seed 1, still at Kyiv). Runs with the GIL
/// released on `threads` threads (None: all cores); returns the shard file's text.
#[pyfunction]
#[pyo3(signature = (command, parts, shard=(1, 1), members=1000, seed=1, duration=None, rate=None,
    scenario=None, orientation=(0.0, 0.0, 0.0), site=SiteArg::Name("kyiv".into()), tolerance="normal",
    ideal=false, missing="zero", odr=None, requirements=Vec::new(), threads=None))]
#[allow(clippy::too_many_arguments)]
pub fn montecarlo_shard(
    py: Python<'_>,
    command: &str,
    parts: Vec<SpecArg>,
    shard: (usize, usize),
    members: usize,
    seed: u64,
    duration: Option<f64>,
    rate: Option<f64>,
    scenario: Option<String>,
    orientation: (f64, f64, f64),
    site: SiteArg,
    tolerance: &str,
    ideal: bool,
    missing: &str,
    odr: Option<f64>,
    requirements: Vec<(String, f64)>,
    threads: Option<usize>,
) -> PyResult<String> {
    let compare = match command {
        "montecarlo" => false,
        "compare" => true,
        _ => {
            return Err(value_error(format!(
                "command `{command}`: valid are montecarlo, compare"
            )))
        }
    };
    let shard = Shard::new(shard.0, shard.1).ok_or_else(|| {
        value_error(format!(
            "shard ({}, {}): give (i, n) with 1 ≤ i ≤ n",
            shard.0, shard.1
        ))
    })?;
    if members == 0 {
        return Err(value_error("n (members) must be at least 1"));
    }
    if parts.is_empty() || (!compare && parts.len() != 1) {
        return Err(value_error(
            "give one part (montecarlo) or at least one candidate (compare)",
        ));
    }
    let reqs = requirements
        .iter()
        .map(|(k, x)| requirement(k, *x))
        .collect::<PyResult<Vec<_>>>()?;
    if compare && reqs.is_empty() {
        return Err(value_error("give at least one requirement: tilt, velocity_drift, position_drift, noise or saturation_margin"));
    }
    let policy = crate::common::missing(missing)?;
    let st = site.site()?;
    let (motion, scenario_text, cfg) = run_setup(
        &st,
        scenario.as_deref(),
        duration,
        rate,
        members,
        seed,
        tolerance,
        ideal,
    )?;
    let (candidates, notes) = candidates(parts, cfg.rate_hz, rate.is_some(), odr, compare, policy)?;
    let digests: Vec<(&str, &Params)> = candidates.iter().map(|c| (c.0.as_str(), &c.2)).collect();
    let still = motion
        .is_none()
        .then_some([orientation.0, orientation.1, orientation.2]);
    let options = run_options(
        still,
        [st.lat_deg, st.lon_deg, st.height_m],
        scenario_text.as_deref(),
        missing,
        &digests,
    );
    let g = gravity_mps2(GravityModel::Paper, st.lat_deg, st.height_m).map_err(value_error)?;
    let drive = Drive::new(motion, orientation, g);
    let range = shard.members(members);
    let t0 = std::time::Instant::now();
    let parts = py.detach(|| -> PyResult<Vec<ShardPart>> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.unwrap_or(0))
            .build()
            .map_err(value_error)?;
        pool.install(|| {
            candidates
                .iter()
                .map(|(name, axes, params, rate_hz)| {
                    let own = McConfig {
                        rate_hz: *rate_hz,
                        ..cfg
                    };
                    let m = drive
                        .run(params, &own, range.clone())
                        .map_err(value_error)?;
                    Ok(ShardPart {
                        name: name.clone(),
                        axes: *axes,
                        rate_hz: *rate_hz,
                        members: m,
                    })
                })
                .collect()
        })
    })?;
    let file = ShardFile {
        command: command.into(),
        shard,
        // montecarlo records the part's own rate (its ODR), compare the asked one.
        cfg: if compare {
            cfg
        } else {
            McConfig {
                rate_hz: parts[0].rate_hz,
                ..cfg
            }
        },
        drive: drive.name().into(),
        options,
        requirements: reqs,
        notes,
        elapsed_s: t0.elapsed().as_secs_f64(),
        parts,
    };
    Ok(file.to_text())
}

/// The run's scenario (and its text), and its settings, as `accelsim montecarlo` sets
/// them up (default 60 s or the scenario's, 100 Hz, the full chain unless `ideal`).
#[allow(clippy::too_many_arguments)]
fn run_setup(
    st: &accelsim::world::gravity::Site,
    scenario: Option<&str>,
    duration: Option<f64>,
    rate: Option<f64>,
    members: usize,
    seed: u64,
    tolerance: &str,
    ideal: bool,
) -> PyResult<(Option<Motion>, Option<String>, McConfig)> {
    let g = gravity_mps2(GravityModel::Paper, st.lat_deg, st.height_m).map_err(value_error)?;
    let (motion, scenario_text) = match scenario {
        Some(p) => {
            let text = accelsim::files::read_to_string_capped(
                std::path::Path::new(p),
                accelsim::files::SCENARIO_LIMIT,
            )
            .map_err(|e| value_error(format!("cannot read scenario file {p}: {e}")))?;
            let m =
                accelsim::world::scenario_file::parse_scenario(&text, p, g).map_err(value_error)?;
            (Some(m), Some(text))
        }
        None => (None, None),
    };
    let duration = duration.unwrap_or_else(|| motion.as_ref().map_or(60.0, |m| m.duration_s()));
    let base_rate = rate.unwrap_or(100.0);
    if !(base_rate.is_finite()
        && base_rate > 0.0
        && duration.is_finite()
        && duration * base_rate >= 1.0)
    {
        return Err(value_error(format!(
            "duration {duration} s at rate {base_rate} Hz: give a positive rate and at least one sample (duration ≥ 1/rate)"
        )));
    }
    let cfg = McConfig {
        members,
        seed,
        tolerance: crate::common::tolerance(tolerance)?,
        rate_hz: base_rate,
        duration_s: duration,
        white_noise: true,
        chain: if ideal {
            Chain::default()
        } else {
            Chain::full()
        },
    };
    Ok((motion, scenario_text, cfg))
}

/// Each candidate at its rate (name with † in `compare` where figures were taken as
/// perfect, axes, parameters, rate), and the notes on the figures each lacks.
#[allow(clippy::type_complexity)]
fn candidates(
    parts: Vec<SpecArg>,
    rate: f64,
    explicit_rate: bool,
    odr: Option<f64>,
    compare: bool,
    policy: MissingPolicy,
) -> PyResult<(
    Vec<(String, accelsim::spec::AxisSet, Params, f64)>,
    Vec<String>,
)> {
    let mut candidates = Vec::new();
    let mut notes = Vec::new();
    for p in parts {
        let spec = p.spec()?.spec;
        let (mut params, rate_hz) = at_rate(&spec, rate, explicit_rate && !compare, odr, compare)?;
        let lacking = params.apply_missing(policy);
        notes.extend(accelsim::model::params::missing_note(
            &spec.name, policy, &lacking,
        ));
        let dagger = compare && !lacking.is_empty() && policy == MissingPolicy::Zero;
        let name = format!("{}{}", spec.name, if dagger { " †" } else { "" });
        candidates.push((name, spec.axes, params, rate_hz));
    }
    Ok((candidates, notes))
}

/// Still at an orientation, or a scenario.
enum Drive {
    Still(Still),
    Motion(Motion),
}

impl Drive {
    fn new(motion: Option<Motion>, o: (f64, f64, f64), g: f64) -> Drive {
        match motion {
            Some(m) => Drive::Motion(m),
            None => Drive::Still(Still::new(
                Orientation {
                    roll_deg: o.0,
                    pitch_deg: o.1,
                    yaw_deg: o.2,
                },
                g,
            )),
        }
    }
    fn name(&self) -> &'static str {
        match self {
            Drive::Still(_) => "still",
            Drive::Motion(_) => "scenario",
        }
    }
    fn run(
        &self,
        params: &Params,
        cfg: &McConfig,
        range: std::ops::Range<usize>,
    ) -> Result<Vec<accelsim::analysis::montecarlo::Metrics>, accelsim::signal::sim::SimError> {
        match self {
            Drive::Still(s) => run_members(params, s, cfg, range, &|_| {}),
            Drive::Motion(m) => run_members(params, m, cfg, range, &|_| {}),
        }
    }
}

/// The parameters at the part's output data rate, as the CLI's `part_at_rate`
/// (`minimum`: compare's rule, each part at its lowest ODR ≥ rate).
fn at_rate(
    spec: &accelsim::Spec,
    rate: f64,
    explicit: bool,
    odr: Option<f64>,
    minimum: bool,
) -> PyResult<(Params, f64)> {
    let params = derive(spec, Convention::Datasheet);
    let odr = if params.odr.is_empty() && minimum {
        None
    } else {
        odr
    };
    match accelsim::model::odr::choose(&params, rate, explicit, odr).map_err(value_error)? {
        Some(pick) => Ok((pick.params, pick.rate_hz)),
        None => Ok((params, rate)),
    }
}

fn requirement(kind: &str, x: f64) -> PyResult<Requirement> {
    let positive = |x: f64| -> PyResult<f64> {
        if x.is_finite() && x > 0.0 {
            Ok(x)
        } else {
            Err(value_error(format!(
                "{kind} {x}: a limit must be positive and finite"
            )))
        }
    };
    Ok(match kind {
        "tilt_deg" => Requirement::TiltDeg(positive(x)?),
        "velocity_mps" => Requirement::VelocityMps(positive(x)?),
        "position_m" => Requirement::PositionM(positive(x)?),
        "noise_mps2" => Requirement::NoiseMps2(positive(x)?),
        "saturation_margin" if (0.0..1.0).contains(&x) => Requirement::SaturationMargin(x),
        "saturation_margin" => return Err(value_error(format!("saturation_margin {x}: give a fraction of the range in 0 … 1, e.g. 0.2"))),
        _ => return Err(value_error(format!("requirement `{kind}`: valid are tilt_deg, velocity_mps, position_m, noise_mps2, saturation_margin"))),
    })
}

/// Merges shard texts `(name, text)` as `accelsim merge`: a dict with `command`, `json`
/// (the `McStatistics` or `Ranking`), `text` (as the CLI prints it), `shard` (the merged
/// run as one shard file's text) and `members`: per part, a dict of NumPy arrays (SI, the
/// shard file's columns).
#[pyfunction]
pub fn merge_shards<'py>(
    py: Python<'py>,
    shards: Vec<(String, String)>,
) -> PyResult<Bound<'py, PyDict>> {
    let (names, texts): (Vec<String>, Vec<String>) = shards.into_iter().unzip();
    let whole = py
        .detach(|| -> Result<ShardFile, String> {
            let files = names
                .iter()
                .zip(&texts)
                .map(|(n, t)| ShardFile::parse(t, n).map_err(|e| e.to_string()))
                .collect::<Result<Vec<_>, _>>()?;
            merge(&files, &names).map_err(|e| e.to_string())
        })
        .map_err(value_error)?;
    let out = PyDict::new(py);
    out.set_item("command", &whole.command)?;
    if whole.command == "montecarlo" {
        let p = &whole.parts[0];
        let mut cfg = whole.cfg;
        cfg.rate_hz = p.rate_hz;
        let mut stats = McStatistics::new(&p.name, p.axes, &p.members, &cfg, whole.elapsed_s);
        stats.missing_note = whole.notes.first().cloned();
        out.set_item("json", serde_json::to_string(&stats).map_err(value_error)?)?;
        out.set_item("text", stats.to_text())?;
    } else {
        let candidates: Vec<_> = whole
            .parts
            .iter()
            .map(|p| (p.name.clone(), p.rate_hz, p.members.clone()))
            .collect();
        let drive = if whole.drive == "scenario" {
            "scenario"
        } else {
            "still"
        };
        let mut r = Ranking::new(&candidates, &whole.requirements, &whole.cfg, drive);
        r.notes = whole.notes.clone();
        out.set_item("json", serde_json::to_string(&r).map_err(value_error)?)?;
        out.set_item("text", r.to_text())?;
    }
    out.set_item("shard", whole.to_text())?;
    let members = PyDict::new(py);
    for p in &whole.parts {
        members.set_item(&p.name, member_columns(py, &p.members)?)?;
    }
    out.set_item("members", members)?;
    Ok(out)
}

/// Members as columns of NumPy arrays (SI; tilt NaN for parts with fewer than 3 axes).
fn member_columns<'py>(
    py: Python<'py>,
    m: &[accelsim::analysis::montecarlo::Metrics],
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let col = |f: &dyn Fn(&accelsim::analysis::montecarlo::Metrics) -> f64| -> Vec<f64> {
        m.iter().map(f).collect()
    };
    d.set_item(
        "index",
        PyArray1::from_vec(py, m.iter().map(|x| x.index as u64).collect()),
    )?;
    for (i, a) in ["x", "y", "z"].iter().enumerate() {
        d.set_item(
            format!("bias_{a}_mps2"),
            PyArray1::from_vec(py, col(&|x| x.bias_mps2[i])),
        )?;
    }
    for (i, a) in ["x", "y", "z"].iter().enumerate() {
        d.set_item(
            format!("scale_{a}"),
            PyArray1::from_vec(py, col(&|x| x.scale_error[i])),
        )?;
    }
    for (i, a) in ["x", "y", "z"].iter().enumerate() {
        d.set_item(
            format!("mean_{a}_mps2"),
            PyArray1::from_vec(py, col(&|x| x.mean_mps2[i])),
        )?;
    }
    d.set_item(
        "tilt_deg",
        PyArray1::from_vec(py, col(&|x| x.tilt_error_deg.unwrap_or(f64::NAN))),
    )?;
    d.set_item(
        "velocity_drift_mps",
        PyArray1::from_vec(py, col(&|x| x.velocity_drift_mps)),
    )?;
    d.set_item(
        "position_drift_m",
        PyArray1::from_vec(py, col(&|x| x.position_drift_m)),
    )?;
    d.set_item("noise_mps2", PyArray1::from_vec(py, col(&|x| x.noise_mps2)))?;
    d.set_item(
        "saturation_margin",
        PyArray1::from_vec(py, col(&|x| x.saturation_margin)),
    )?;
    Ok(d)
}

/// The member indices ``(start, stop)`` of shard ``i`` of ``n`` in a run of ``members``
/// (⌊N·(i−1)/n⌋ … ⌊N·i/n⌋, `accelsim::analysis::shard::Shard::members`).
#[pyfunction]
pub fn shard_range(members: usize, i: usize, n: usize) -> PyResult<(usize, usize)> {
    let s =
        Shard::new(i, n).ok_or_else(|| value_error(format!("shard ({i}, {n}): give 1 ≤ i ≤ n")))?;
    let r = s.members(members);
    Ok((r.start, r.end))
}
