//! `Simulation`: a part's output streamed into NumPy arrays, the same bits as
//! `accelsim simulate … --units mps2 -o run.npy` for the same settings.

use accelsim::model::decode::Adc;
use accelsim::model::equations::ModelForm;
use accelsim::model::params::{derive, Params};
use accelsim::signal::chain::{
    OutputStage, Stage, Temperature, MAX_TEMPERATURE_C, MIN_TEMPERATURE_C,
};
use accelsim::signal::sim::{AheadWork, Chain, Sample, SimConfig, Simulator};
use accelsim::world::gravity::gravity_mps2;
use accelsim::world::motion::Motion;
use accelsim::world::scenario::{Orientation, Scenario, Still};
use numpy::ndarray::{Array1, Array2};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

use crate::common::{gravity_model, Part, SiteArg};
use crate::value_error;

/// The run's simulator, still or through a scenario file.
enum AnySim {
    Still(Simulator<Still>),
    Motion(Simulator<Motion>),
}

impl AnySim {
    fn draw_ahead(&mut self, threads: usize) -> bool {
        match self {
            AnySim::Still(s) => s.draw_ahead(threads, AheadWork::Noise),
            AnySim::Motion(s) => s.draw_ahead(threads, AheadWork::Noise),
        }
    }
    fn fill(&mut self, out: &mut [Sample]) -> usize {
        match self {
            AnySim::Still(s) => s.fill(out),
            AnySim::Motion(s) => s.fill(out),
        }
    }
    fn len(&self) -> u64 {
        match self {
            AnySim::Still(s) => s.len(),
            AnySim::Motion(s) => s.len(),
        }
    }
    fn position(&self) -> u64 {
        match self {
            AnySim::Still(s) => s.position(),
            AnySim::Motion(s) => s.position(),
        }
    }
    fn truth(&self, i: u64) -> Sample {
        let f = match self {
            AnySim::Still(s) => s.scenario().specific_force_mps2(s.time_s(i)),
            AnySim::Motion(s) => s.scenario().specific_force_mps2(s.time_s(i)),
        };
        [f[0], f[1], f[2]]
    }
    fn set_temperature(&mut self, t: Temperature) {
        match self {
            AnySim::Still(s) => s.set_temperature(t),
            AnySim::Motion(s) => s.set_temperature(t),
        }
    }
}

/// A run of a part: read it whole (`read()`) or in chunks (`read(n)` until empty).
///
/// Samples are specific force along the sensed axes in m/s² (stage `accel`), or volts,
/// ADC counts or register codes (stages `volts`, `counts`, `codes`); time t = i / rate s.
#[pyclass(module = "accelsim")]
pub struct Simulation {
    sim: AnySim,
    stage: OutputStage,
    axes: Vec<usize>,
    truth: bool,
    rate_hz: f64,
    gravity_mps2: f64,
}

/// How the run is built: everything `accelsim simulate` takes that the Python API offers.
struct Settings<'a> {
    duration: Option<f64>,
    rate: Option<f64>,
    scenario: Option<&'a str>,
    seed: u64,
    orientation: (f64, f64, f64),
    site: SiteArg,
    gravity_model: &'a str,
    ideal: bool,
    noise: bool,
    odr: Option<f64>,
    model: ModelForm,
}

#[pymethods]
impl Simulation {
    #[new]
    #[pyo3(signature = (part, duration=None, rate=None, scenario=None, seed=0, stage="accel",
        truth=false, orientation=(0.0, 0.0, 0.0), site=SiteArg::Name("kyiv".into()), gravity_model="paper",
        ideal=false, noise=true, odr=None, supply=None, adc_bits=None, vref=None, temperature=None,
        model="general", threads=1))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        part: &Part,
        duration: Option<f64>,
        rate: Option<f64>,
        scenario: Option<String>,
        seed: u64,
        stage: &str,
        truth: bool,
        orientation: (f64, f64, f64),
        site: SiteArg,
        gravity_model: &str,
        ideal: bool,
        noise: bool,
        odr: Option<f64>,
        supply: Option<f64>,
        adc_bits: Option<u32>,
        vref: Option<f64>,
        temperature: Option<TemperatureArg>,
        model: &str,
        threads: usize,
    ) -> PyResult<Simulation> {
        if threads == 0 {
            return Err(value_error("threads 0: give at least 1"));
        }
        let settings = Settings {
            duration,
            rate,
            scenario: scenario.as_deref(),
            seed,
            orientation,
            site,
            gravity_model,
            ideal,
            noise,
            odr,
            model: model_form(model)?,
        };
        let (params, mut sim, rate_hz, g) = build(part, &settings)?;
        let stage = output_stage(&params, stage, supply, adc_bits, vref)?;
        if let Some(t) = temperature {
            if ideal {
                return Err(value_error(
                    "temperature has no effect with ideal=True: drop one of them",
                ));
            }
            sim.set_temperature(t.temperature()?);
        }
        sim.draw_ahead(threads);
        Ok(Simulation {
            sim,
            stage,
            axes: part.spec.spec.axes.iter().map(|a| a as usize).collect(),
            truth,
            rate_hz,
            gravity_mps2: g,
        })
    }

    /// Samples in the whole run.
    fn __len__(&self) -> usize {
        self.sim.len() as usize
    }

    /// Samples already read.
    #[getter]
    fn position(&self) -> u64 {
        self.sim.position()
    }

    /// Sample rate, Hz (a digital part's ODR where it has a table).
    #[getter]
    fn rate(&self) -> f64 {
        self.rate_hz
    }

    /// Local gravity of the run, m/s².
    #[getter]
    fn gravity(&self) -> f64 {
        self.gravity_mps2
    }

    /// Column names of the samples (e.g. `ax_mps2`, `ay_V`).
    #[getter]
    fn columns(&self) -> Vec<String> {
        let suffix = match self.stage.stage() {
            Stage::Acceleration => "mps2",
            st => st.suffix(),
        };
        self.axes
            .iter()
            .map(|&i| format!("a{}_{suffix}", ['x', 'y', 'z'][i]))
            .collect()
    }

    /// The next `n` samples (all that are left when `n` is None): `(t, x, truth)` with
    /// t (N,) s, x (N, axes) and truth (N, axes) m/s² or None. Empty arrays at the end.
    /// The GIL is released while the samples are computed.
    #[pyo3(signature = (n=None))]
    #[allow(clippy::type_complexity)]
    fn read<'py>(
        &mut self,
        py: Python<'py>,
        n: Option<u64>,
    ) -> PyResult<(
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray2<f64>>,
        Option<Bound<'py, PyArray2<f64>>>,
    )> {
        let left = self.sim.len() - self.sim.position();
        let n = n.map_or(left, |n| n.min(left)) as usize;
        let (t, x, truth) = py.detach(|| self.chunk(n));
        Ok((
            PyArray1::from_owned_array(py, t),
            PyArray2::from_owned_array(py, x),
            truth.map(|a| PyArray2::from_owned_array(py, a)),
        ))
    }
}

impl Simulation {
    /// Computes the next `n` samples (without the GIL).
    fn chunk(&mut self, n: usize) -> (Array1<f64>, Array2<f64>, Option<Array2<f64>>) {
        let first = self.sim.position();
        let mut buf: Vec<Sample> = vec![[0.0; 3]; n];
        let mut got = 0;
        while got < n {
            let k = self.sim.fill(&mut buf[got..]);
            if k == 0 {
                break;
            }
            got += k;
        }
        buf.truncate(got);
        // The NPY writer's time: row index / rate.
        let t: Array1<f64> = (0..got as u64)
            .map(|k| (first + k) as f64 / self.rate_hz)
            .collect();
        let truth = self.truth.then(|| {
            let rows: Vec<Sample> = (0..got as u64).map(|k| self.sim.truth(first + k)).collect();
            columns(rows, &self.axes)
        });
        if self.stage.stage() != Stage::Acceleration {
            for s in &mut buf {
                for (i, v) in s.iter_mut().enumerate() {
                    *v = self.stage.convert(i, *v);
                }
            }
        }
        (t, columns(buf, &self.axes), truth)
    }
}

/// The sensed axes' columns of `rows` as an (N, axes) array (no copy for three axes).
fn columns(rows: Vec<Sample>, axes: &[usize]) -> Array2<f64> {
    let n = rows.len();
    if axes == [0, 1, 2] {
        let flat: Vec<f64> = rows.into_flattened();
        return Array2::from_shape_vec((n, 3), flat).expect("n × 3");
    }
    let flat: Vec<f64> = rows
        .iter()
        .flat_map(|r| axes.iter().map(move |&i| r[i]))
        .collect();
    Array2::from_shape_vec((n, axes.len()), flat).expect("n × axes")
}

/// The parameters at the run's rate (ODR), the simulator, the rate and local gravity, as
/// `accelsim simulate` builds them.
fn build(part: &Part, s: &Settings<'_>) -> PyResult<(Params, AnySim, f64, f64)> {
    let site = s.site.site()?;
    let g = gravity_mps2(gravity_model(s.gravity_model)?, site.lat_deg, site.height_m)
        .map_err(value_error)?;
    let motion = match s.scenario {
        Some(p) => Some(load_scenario(p, g)?),
        None => None,
    };
    let duration = match (s.duration, &motion) {
        (Some(d), _) => d,
        (None, Some(m)) => m.duration_s(),
        (None, None) => 10.0,
    };
    let rate = s.rate.unwrap_or(100.0);
    if !(rate.is_finite() && rate > 0.0) {
        return Err(value_error(format!(
            "rate: {rate} Hz must be a positive finite number of Hz"
        )));
    }
    if !(duration.is_finite() && duration > 0.0 && duration * rate >= 1.0) {
        return Err(value_error(format!(
            "duration {duration} s is shorter than one sample at {rate} Hz: give at least 1/f_s = {} s (or raise rate)",
            1.0 / rate
        )));
    }
    let base = derive(&part.spec.spec, part.convention);
    let (params, rate) = match accelsim::model::odr::choose(&base, rate, s.rate.is_some(), s.odr)
        .map_err(value_error)?
    {
        Some(pick) => (pick.params, pick.rate_hz),
        None => (base, rate),
    };
    let chain = if s.ideal {
        Chain::default()
    } else {
        Chain::full()
    };
    let config = SimConfig {
        rate_hz: rate,
        duration_s: duration,
        seed: s.seed,
        part_index: 0,
        model: s.model,
        noise: s.noise,
        chain,
    };
    let p = accelsim::Part::new(&params, part.instance);
    let sim = match motion {
        None => {
            let (roll_deg, pitch_deg, yaw_deg) = s.orientation;
            let still = Still::new(
                Orientation {
                    roll_deg,
                    pitch_deg,
                    yaw_deg,
                },
                g,
            );
            AnySim::Still(Simulator::new(p, still, config).map_err(value_error)?)
        }
        Some(m) => AnySim::Motion(Simulator::new(p, m, config).map_err(value_error)?),
    };
    Ok((params, sim, rate, g))
}

/// `general`, `eq3`, `eq2` or `eq1` (the CLI's `--model`).
fn model_form(text: &str) -> PyResult<ModelForm> {
    match text {
        "general" => Ok(ModelForm::General),
        "eq3" => Ok(ModelForm::Eq3),
        "eq2" => Ok(ModelForm::Eq2),
        "eq1" => Ok(ModelForm::Eq1),
        _ => Err(value_error(format!(
            "model `{text}`: valid are general, eq3, eq2, eq1"
        ))),
    }
}

/// Reads a scenario file (size-capped) under local gravity `g`, m/s².
pub(crate) fn load_scenario(path: &str, g: f64) -> PyResult<Motion> {
    let p = std::path::Path::new(path);
    let text = accelsim::files::read_to_string_capped(p, accelsim::files::SCENARIO_LIMIT)
        .map_err(|e| value_error(format!("cannot read scenario file {path}: {e}")))?;
    accelsim::world::scenario_file::parse_scenario(&text, path, g).map_err(value_error)
}

/// The output stage, as `accelsim simulate --stage` builds it (ADC of 12 bits and a
/// reference at the supply by default).
fn output_stage(
    p: &Params,
    stage: &str,
    supply: Option<f64>,
    adc_bits: Option<u32>,
    vref: Option<f64>,
) -> PyResult<OutputStage> {
    let given = |on: bool, what: &str, stages: &[&str]| -> PyResult<()> {
        if on && !stages.contains(&stage) {
            return Err(value_error(format!(
                "{what} has no effect with stage={stage:?}: it sets stage {}",
                stages.join(" or ")
            )));
        }
        Ok(())
    };
    given(adc_bits.is_some(), "adc_bits", &["counts"])?;
    given(vref.is_some(), "vref", &["counts"])?;
    given(supply.is_some(), "supply", &["volts", "counts"])?;
    let supply_v = || -> PyResult<f64> {
        match supply {
            Some(s) => Ok(s),
            None => p
                .analog
                .as_ref()
                .map(|an| an.reference_supply_v)
                .ok_or_else(|| {
                    value_error(format!("stage {stage}: {} has no analog output", p.name))
                }),
        }
    };
    let st = match stage {
        "accel" => Stage::Acceleration,
        "volts" => Stage::Volts {
            supply_v: supply_v()?,
        },
        "counts" => {
            let supply_v = supply_v()?;
            Stage::Counts {
                supply_v,
                adc: Adc {
                    bits: adc_bits.unwrap_or(12),
                    vref_v: vref.unwrap_or(supply_v),
                },
            }
        }
        "codes" => Stage::Codes,
        _ => {
            return Err(value_error(format!(
                "stage `{stage}`: valid are accel, volts, counts, codes"
            )))
        }
    };
    OutputStage::new(p, st).map_err(value_error)
}

/// A constant temperature (°C) or a ramp (start °C, end °C, duration s).
#[derive(FromPyObject)]
pub enum TemperatureArg {
    /// Constant, °C.
    Constant(f64),
    /// Ramp.
    Ramp(f64, f64, f64),
}

impl TemperatureArg {
    fn temperature(self) -> PyResult<Temperature> {
        let check = |c: f64| -> PyResult<()> {
            if !(MIN_TEMPERATURE_C..=MAX_TEMPERATURE_C).contains(&c) {
                return Err(value_error(format!(
                    "temperature: {c} °C is outside {MIN_TEMPERATURE_C} … {MAX_TEMPERATURE_C} °C"
                )));
            }
            Ok(())
        };
        match self {
            TemperatureArg::Constant(c) => {
                check(c)?;
                Ok(Temperature::Constant(c))
            }
            TemperatureArg::Ramp(start_c, end_c, duration_s) => {
                check(start_c)?;
                check(end_c)?;
                if !(duration_s.is_finite() && duration_s > 0.0) {
                    return Err(value_error(
                        "temperature: the ramp duration must be positive and finite",
                    ));
                }
                Ok(Temperature::Ramp {
                    start_c,
                    end_c,
                    duration_s,
                })
            }
        }
    }
}
