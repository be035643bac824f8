//! What the engine benchmarks share (`engine`, criterion; `fastest`, the fastest of many
//! calls): the runs they time and the baselines they compare with.
#![allow(dead_code)]

use accelsim::model::decode::Adc;
use accelsim::model::equations::ModelForm;
use accelsim::model::params::{derive, Convention, Params};
use accelsim::model::part::{Instance, Part, Tolerance};
use accelsim::signal::chain::{OutputStage, Stage, Temperature};
use accelsim::signal::noise::SlowAxis;
use accelsim::signal::normals::NormalStream;
use accelsim::signal::sim::{Chain, Sample, SimConfig, Simulator};
use accelsim::spec::catalog;
use accelsim::stream::{Process, StreamRng};
use accelsim::world::scenario::{Orientation, Still};
use rand_distr::{Distribution, StandardNormal};

/// Samples per `fill` call (the CLI's chunk size).
pub const CHUNK: usize = 8192;
/// Output rate, Hz.
pub const RATE_HZ: f64 = 1000.0;
/// Local gravity of the still scenario, m/s².
pub const GRAVITY_MPS2: f64 = 9.8106;
/// Long enough (10^12 s at 1 kHz = 10^15 samples < 2^53) that `fill` never runs out.
pub const DURATION_S: f64 = 1.0e12;

/// Every benchmark's run: seed 0, part 0, at `RATE_HZ`, long enough never to run out.
pub fn sim_config(model: ModelForm, noise: bool, chain: Chain) -> SimConfig {
    SimConfig {
        rate_hz: RATE_HZ,
        duration_s: DURATION_S,
        seed: 0,
        part_index: 0,
        model,
        noise,
        chain,
    }
}

/// The ADXL335 from its datasheet (a seeded instance), lying still: the default chain.
pub fn simulator(model: ModelForm, noise: bool) -> Simulator<Still> {
    let spec = catalog::get("ADXL335")
        .expect("catalog entry parses")
        .expect("ADXL335 is in the catalog");
    let params = derive(&spec, Convention::Datasheet);
    let part = Part::new(
        &params,
        Instance::Seeded {
            seed: 7,
            index: 0,
            tolerance: Tolerance::default(),
        },
    );
    let still = Still::new(Orientation::default(), GRAVITY_MPS2);
    Simulator::new(part, still, sim_config(model, noise, Chain::default())).expect("valid run")
}

/// The full ADXL335 chain: white noise, bias instability (40 µg floor over 1–1000 s),
/// random walk (3 µg·√Hz), the 32 kΩ · 0.1 µF output filter, a temperature ramp with the
/// worst-case tempcos, saturation, and 12-bit ADC quantisation at Vs = 3 V: a maker of
/// fresh simulators and the output stage.
pub fn full_chain() -> (impl Fn() -> Simulator<Still>, OutputStage) {
    full_chain_with(Chain::full())
}

/// [`full_chain`] with only the terms of `chain` on (the temperature ramp is set either
/// way; it acts only with `chain.temperature`).
pub fn full_chain_with(chain: Chain) -> (impl Fn() -> Simulator<Still>, OutputStage) {
    let params = full_chain_params();
    let part = Part::new(&params, Instance::Worst);
    let still = Still::new(Orientation::default(), GRAVITY_MPS2);
    let cfg = sim_config(ModelForm::General, true, chain);
    let full = move || {
        let mut sim = Simulator::new(part.clone(), still, cfg).expect("valid run");
        sim.set_temperature(Temperature::Ramp {
            start_c: 25.0,
            end_c: 85.0,
            duration_s: 3600.0,
        });
        sim
    };
    let stage = OutputStage::new(
        &params,
        Stage::Counts {
            supply_v: 3.0,
            adc: Adc {
                bits: 12,
                vref_v: 3.0,
            },
        },
    )
    .expect("analog part");
    (full, stage)
}

/// The slow terms' normal draws per `CHUNK` samples of one axis of the full chain
/// (`SlowAxis::draws_per_sample`: 0.357 at 1 kHz).
pub fn full_chain_slow_draws() -> usize {
    let n = full_chain_params().slow_noise[0];
    let axis = SlowAxis::new(&n, 0, 0, 0, 1.0 / RATE_HZ, 2.0e-2 * 2.0e-2);
    (axis.draws_per_sample() * CHUNK as f64).round() as usize
}

/// The ADXL335 of the full-chain benchmark: its datasheet figures with bias instability
/// (40 µg floor over 1–1000 s) and random walk (3 µg·√Hz) on every axis.
pub fn full_chain_params() -> Params {
    let spec = catalog::get("ADXL335")
        .expect("parses")
        .expect("in catalog");
    let mut params = derive(&spec, Convention::Datasheet);
    for n in params.slow_noise.iter_mut() {
        n.instability_floor_mps2 = 40e-6 * 9.80665;
        n.instability_band_s = (1.0, 1000.0);
        n.random_walk_mps2_rthz = 3e-6 * 9.80665;
    }
    params
}

/// The white noise's draws as the engine makes them: one [`NormalStream`] per axis.
pub struct WhiteDraws {
    streams: [NormalStream; 3],
    scratch: [Vec<f64>; 3],
}

impl WhiteDraws {
    /// The white-noise streams of seed 0, part 0.
    pub fn new() -> WhiteDraws {
        WhiteDraws {
            streams: [0, 1, 2].map(|axis| NormalStream::new(0, 0, axis, Process::WhiteNoise)),
            scratch: [vec![], vec![], vec![]],
        }
    }

    /// Each axis's `n` standard normals drawn into a buffer of its own, neither scaled nor
    /// interleaved: the white draws as the engine makes them (it scales them in the sensor
    /// equation).
    #[inline(always)]
    pub fn bare(&mut self, n: usize) -> &[Vec<f64>; 3] {
        for (stream, scratch) in self.streams.iter_mut().zip(&mut self.scratch) {
            scratch.resize(n, 0.0);
            stream.fill(scratch);
        }
        &self.scratch
    }

    /// Three scaled standard normals per sample: each axis's stream drawn into a buffer of
    /// its own, then scaled into `buf`.
    #[inline(always)]
    pub fn three_normals(&mut self, buf: &mut [Sample], sigma: [f64; 3]) {
        for (axis, (stream, scratch)) in self.streams.iter_mut().zip(&mut self.scratch).enumerate()
        {
            scratch.resize(buf.len(), 0.0);
            stream.fill(scratch);
            for (slot, e) in buf.iter_mut().zip(scratch.iter()) {
                slot[axis] = sigma[axis] * e;
            }
        }
    }
}

#[inline(always)]
pub fn normal(rng: &mut StreamRng) -> f64 {
    StandardNormal.sample(rng)
}
