//! Overlapping Allan deviation of a 10⁸-sample record at every octave τ.
//!
//! Run: `cargo bench -p accelsim --bench allan` (a filter such as `-- bootstrap` runs one
//! case). The whole `overlapping_adev` (mean removal, compensated cumulative sum, all 26
//! octave τ); the octave sums alone (`oavar_many`) on a precomputed cumulative sum; the
//! cumulative sum alone; and the noise fit over τ ≥ 64 samples with its default parametric bootstrap (40
//! replicates of 2.5·10⁷ samples: the fit's cost on a filtered 10⁸-sample column, such as
//! `accelsim allan` fits on the ADXL335's z axis). The record (800 MB, plus 800 MB of
//! cumulative sum) is white noise of 1 g offset, 150 µg/√Hz at 1 kHz.

use std::hint::black_box;
use std::time::Duration;

use accelsim::analysis::allan::{
    cumulative_sum, fit_noise_with, oavar_many, octave_factors, overlapping_adev, FitOptions,
};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;

const SAMPLES: usize = 100_000_000;
const RATE_HZ: f64 = 1000.0;

fn record() -> Vec<f64> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    let sigma = 150e-6 * 9.80665 * (RATE_HZ / 2.0).sqrt();
    (0..SAMPLES)
        .map(|_| {
            let z: f64 = StandardNormal.sample(&mut rng);
            9.80665 + sigma * z
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let y = record();
    let factors = octave_factors(y.len());
    let mut g = c.benchmark_group("allan_1e8");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(15))
        .warm_up_time(Duration::from_secs(3))
        .throughput(Throughput::Elements(SAMPLES as u64));
    g.bench_function("overlapping_adev_all_octaves", |b| {
        b.iter(|| overlapping_adev(black_box(&y), RATE_HZ, &factors).unwrap())
    });
    let s = cumulative_sum(&y);
    g.bench_function("octave_sums_on_cumsum", |b| {
        b.iter(|| oavar_many(black_box(&s), &factors))
    });
    g.bench_function("cumulative_sum", |b| {
        b.iter(|| cumulative_sum(black_box(&y)))
    });
    // The fit from τ = 64 samples on: its bootstrap simulates 40 records of 10⁸/4 samples,
    // each sample an average of 4 (the shortest τ fitted is then 16 of their samples).
    let est: Vec<_> = overlapping_adev(&y, RATE_HZ, &factors)
        .unwrap()
        .into_iter()
        .filter(|e| e.0 >= 64)
        .collect();
    g.bench_function("noise_fit_bootstrap_from_64", |b| {
        b.iter(|| fit_noise_with(black_box(&y), RATE_HZ, &est, &FitOptions::default()).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
