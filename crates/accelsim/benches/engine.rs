//! Engine throughput: ns per 3-axis sample of `Simulator::fill`, against a raw-RNG baseline.
//!
//! Run: `cargo bench -p accelsim --bench engine`. Every benchmark fills a buffer of
//! `CHUNK` samples per iteration and reports elements (= 3-axis samples) per second, so
//! criterion's time per iteration divided by `CHUNK` is ns per sample. The benchmarks sit
//! in one group and run back to back, so their ratios are meaningful even on a noisy
//! machine. See docs/BENCHMARKS.md.

use std::hint::black_box;
use std::time::Duration;

use accelsim::model::equations::ModelForm;
use accelsim::spec::catalog;
use accelsim::world::motion::{Motion, Segment};

use accelsim::model::params::{derive, Convention};
use accelsim::model::part::{Instance, Part};
use accelsim::signal::sim::{AheadWork, Chain, Sample, Simulator};
use accelsim::stream::{stream, Process, StreamRng};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

mod common;
use common::*;

fn engine(c: &mut Criterion) {
    let mut g = c.benchmark_group("engine");
    g.throughput(Throughput::Elements(CHUNK as u64));
    let mut buf: Vec<Sample> = vec![[0.0; 3]; CHUNK];

    let cases = [
        ("adxl335_still_1khz", ModelForm::General, true),
        ("adxl335_still_1khz_eq3", ModelForm::Eq3, true),
        ("adxl335_still_1khz_nonoise", ModelForm::General, false),
    ];
    for (name, model, noise) in cases {
        let mut sim = simulator(model, noise);
        g.bench_function(name, |b| {
            b.iter(|| {
                let n = sim.fill(black_box(&mut buf[..]));
                assert_eq!(n, CHUNK);
                black_box(&buf);
            })
        });
    }

    // The full ADXL335 chain: white noise, bias instability (40 µg floor over 1–1000 s),
    // random walk (3 µg·√Hz), the 32 kΩ · 0.1 µF output filter, a temperature ramp with the
    // worst-case tempcos, saturation, and 12-bit ADC quantisation at Vs = 3 V.
    {
        let (full, stage) = full_chain();
        let mut sim = full();
        g.bench_function("adxl335_full_chain_1khz", |b| {
            b.iter(|| {
                let n = sim.fill(black_box(&mut buf[..]));
                assert_eq!(n, CHUNK);
                stage.convert_block(&mut buf);
                black_box(&buf);
            })
        });
        // The same with part of the chain on a second thread (two cores): the random
        // numbers, or also the sensor equation.
        for (name, work) in [
            ("adxl335_full_chain_1khz_ahead_noise", AheadWork::Noise),
            ("adxl335_full_chain_1khz_ahead_model", AheadWork::Model),
        ] {
            let mut sim = full();
            assert!(sim.draw_ahead(2, work));
            g.bench_function(name, |b| {
                b.iter(|| {
                    let n = sim.fill(black_box(&mut buf[..]));
                    assert_eq!(n, CHUNK);
                    stage.convert_block(&mut buf);
                    black_box(&buf);
                })
            });
        }
    }

    // Scenario cost: the same ideal part (white noise only) still, tumbling, and under
    // random vibration (256 tones), so the difference is the scenario's own physics.
    {
        let spec = catalog::get("ADXL335")
            .expect("parses")
            .expect("in catalog");
        let params = derive(&spec, Convention::Datasheet);
        let cfg = sim_config(ModelForm::General, true, Chain::default());
        // One 12-pose tumble (3 s holds, 2 s moves: 58 s = 58 000 samples) per iteration,
        // from a fresh simulator built outside the timing.
        let tumble =
            accelsim::world::motion::tumble(12, 3.0, 2.0, 1, GRAVITY_MPS2).expect("valid tumble");
        let tones = accelsim::world::motion::random_tones(
            &[(20.0, 0.01 * 96.17), (2000.0, 0.01 * 96.17)],
            256,
            1,
        )
        .expect("valid PSD");
        let random = Motion::new(
            vec![Segment::Random {
                axis: nalgebra::Vector3::z_axis(),
                tones,
                duration_s: DURATION_S,
            }],
            GRAVITY_MPS2,
        )
        .expect("valid vibration");
        let part = Part::new(&params, Instance::Typical);
        let mut long = vec![[0.0; 3]; 58_000];
        g.throughput(Throughput::Elements(58_000));
        g.bench_function("scenario_tumble_1khz", |b| {
            b.iter_batched(
                || Simulator::new(part.clone(), tumble.clone(), cfg).expect("valid run"),
                |mut sim| {
                    assert_eq!(sim.fill(black_box(&mut long[..])), 58_000);
                    black_box(&long);
                },
                criterion::BatchSize::LargeInput,
            )
        });
        g.throughput(Throughput::Elements(CHUNK as u64));
        let mut sim_r =
            Simulator::new(Part::new(&params, Instance::Typical), random, cfg).expect("valid run");
        g.bench_function("scenario_random_vibration_256_tones_1khz", |b| {
            b.iter(|| {
                sim_r.fill(black_box(&mut buf[..]));
                black_box(&buf);
            })
        });
    }

    // Baseline: only the random numbers the engine needs, 3 standard normals per sample,
    // one `NormalStream` per axis as in the engine, scaled by σ and stored; the ratio
    // engine / baseline is the model's own overhead.
    let sigma = black_box([2.0e-2, 2.0e-2, 2.5e-2]);
    let mut white = WhiteDraws::new();
    // Baseline of the full chain: every random number it draws, 3 white-noise normals per
    // sample and the slow terms' (bias instability and random walk of the full chain above,
    // `SlowAxis::draws_per_sample` per axis: 0.357 at 1 kHz), the slow ones from a stream
    // of their own per axis, as the chain draws them.
    let slow_draws = full_chain_slow_draws();
    let mut slow: [StreamRng; 3] = [0, 1, 2].map(|axis| stream(0, 0, axis, Process::RandomWalk));
    let mut slow_buf = vec![0.0f64; slow_draws];
    g.bench_function("baseline_rng_full_chain_draws", |b| {
        b.iter(|| {
            white.three_normals(black_box(&mut buf[..]), sigma);
            for rng in slow.iter_mut() {
                for v in black_box(&mut slow_buf[..]).iter_mut() {
                    *v = normal(rng);
                }
            }
            black_box(&buf);
            black_box(&slow_buf);
        })
    });
    g.bench_function("baseline_rng_3normals", |b| {
        b.iter(|| {
            white.three_normals(black_box(&mut buf[..]), sigma);
            black_box(&buf);
        })
    });
    g.finish();
}

fn config() -> Criterion {
    Criterion::default()
        .sample_size(30)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
}

criterion_group! {
    name = benches;
    config = config();
    targets = engine
}
criterion_main!(benches);
