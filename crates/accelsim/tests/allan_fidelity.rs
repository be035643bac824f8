//! The Allan fit on what users actually analyse: band-limited simulator outputs (the
//! default ADXL335 chain with its RC output filter, a digital part's first-order
//! bandwidth) and the honesty of the fit's stated 1σ over many seeds.
//!
//! The white level a point-sampled first-order low-pass (time constant T_f) leaves in the
//! record: the samples are AR(1) with φ = e^{−h}, h = Δt/T_f, variance ν²/(4T_f), so the
//! one-sided density at low frequency is ν_rec² = ν²·(h/2)·(1 + φ)/(1 − φ) (→ ν² for
//! h → 0; the excess is aliasing, which the real part read without an anti-alias filter
//! shows too). The fit must return ν_rec within 3 % (in at least 14 of 16 seeded records
//! per rate and length: the claim that a record falls outside with a chance ≤ 5 %; the
//! 600 s records at 1 kHz are those where a dip of the long τ once passed for a low-pass
//! reaching to them), with a stated 1σ
//! of the right size (the 16 errors in stated standard errors, squared and summed, between
//! the 0.1 % and 99.9 % points of χ² with 16 degrees of freedom), and no floor or walk
//! (there is none) in any.

use accelsim::analysis::allan::{analyse, analyse_with, chi2_quantile, FitOptions, TermStatus};
use accelsim::model::params::{derive, Convention};
use accelsim::model::part::{Instance, Part};
use accelsim::signal::sim::Chain;
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;

mod common;
use common::G0;

/// The default ADXL335 chain (output filter on, 32 kΩ · 0.1 µF from the catalog), z axis.
fn adxl335_z(rate_hz: f64, duration_s: f64, seed: u64) -> Vec<f64> {
    let spec = accelsim::spec::catalog::get("ADXL335").unwrap().unwrap();
    let part = Part::new(&derive(&spec, Convention::Datasheet), Instance::Typical);
    let chain = Chain {
        filter: true,
        ..Chain::default()
    };
    let n = (duration_s * rate_hz).round() as usize;
    common::still_axis(part, chain, rate_hz, n, seed, 2)
}

fn recorded_density(nu: f64, t_f: f64, rate_hz: f64) -> f64 {
    let h = 1.0 / (rate_hz * t_f);
    let phi = (-h).exp();
    nu * (h / 2.0 * (1.0 + phi) / (1.0 - phi)).sqrt()
}

/// Seeds per rate of [`default_adxl335_output_gives_its_white_noise_and_no_phantom_terms`].
const SEEDS: u64 = 16;
/// Records of the [`SEEDS`] allowed outside 3 %: if a record's chance of that is ≤ 5 %, at
/// most 2 of 16 fall outside with probability 0.957 (binomial), so more rejects the claim
/// at that confidence.
const OUTSIDE_ALLOWED: usize = 2;

#[test]
fn default_adxl335_output_gives_its_white_noise_and_no_phantom_terms() {
    let nu = 300e-6 * G0; // z, datasheet
    let t_f = 32e3 * 0.1e-6; // RC, s
    for (rate, duration) in [(1000.0, 600.0), (1000.0, 900.0), (100.0, 3600.0)] {
        let want = recorded_density(nu, t_f, rate);
        let mut outside = Vec::new();
        let mut z2 = 0.0;
        for seed in 1..=SEEDS {
            let z = adxl335_z(rate, duration, seed);
            let a = analyse(&z, rate, None, 0.683).unwrap();
            let f = a.fit.unwrap();
            let rel = f.white.value / want - 1.0;
            eprintln!(
                "{rate} Hz, seed {seed}: ν {:.1} µg/√Hz vs record {:.1} ({:+.2} %, 1σ {:.2} %), excluded {} short τ, floor {:?}, walk {:?}",
                f.white.value / G0 * 1e6,
                want / G0 * 1e6,
                100.0 * rel,
                100.0 * f.white.std_error / want,
                f.excluded_short,
                f.floor.status,
                f.random_walk.status
            );
            assert!(f.white.resolved, "{rate} Hz, seed {seed}: {:?}", f.white);
            if rel.abs() >= 0.03 {
                outside.push((seed, rel));
            }
            z2 += ((f.white.value - want) / f.white.std_error).powi(2);
            assert!(
                !f.floor.resolved,
                "{rate} Hz, seed {seed}: phantom floor {:?}",
                f.floor
            );
            assert!(
                !f.random_walk.resolved,
                "{rate} Hz, seed {seed}: phantom walk {:?}",
                f.random_walk
            );
            if rate == 1000.0 {
                assert!(f.excluded_short > 0, "the 3.2 ms filter shapes τ ≲ 0.2 s");
            }
        }
        eprintln!("{rate} Hz: outside 3 %: {outside:?}");
        assert!(
            outside.len() <= OUTSIDE_ALLOWED,
            "{rate} Hz: {} of {SEEDS} records outside 3 %: {outside:?}",
            outside.len()
        );
        // The stated 1σ is of the right size: were the errors independent, unbiased and of
        // exactly the stated 1σ, Σ z² over the seeds would be χ²(16), outside its 0.1 % …
        // 99.9 % points with a chance of 0.002. The stated 1σ are themselves estimates (a
        // bootstrap of 40 replicates, one seed for all records), which makes a false failure
        // somewhat more likely than that. A bias (the filter's deficit read as less
        // white noise: Σ z² ≈ 98 at 1 kHz before the tail was fitted) or understated errors
        // push Σ z² above; overstated errors, below.
        let (low, high) = (
            chi2_quantile(0.001, SEEDS as f64),
            chi2_quantile(0.999, SEEDS as f64),
        );
        eprintln!("{rate} Hz: Σ z² = {z2:.1} over {SEEDS} seeds (χ² 0.1 … 99.9 % points {low:.2} … {high:.2})");
        assert!(
            z2 > low && z2 < high,
            "{rate} Hz: Σ z² = {z2:.1} outside {low:.2} … {high:.2}: the stated 1σ is biased, understated or overstated"
        );
    }
}

#[test]
fn unfiltered_white_noise_keeps_its_shortest_tau() {
    // No low-pass: the range must start at τ₀ (the χ² test may reject by chance at its
    // p = 0.001 only; one seed).
    let fs = 100.0;
    let nu = 100e-6 * G0;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
    let s = nu * (fs / 2.0f64).sqrt();
    let y: Vec<f64> = (0..200_000)
        .map(|_| {
            let e: f64 = StandardNormal.sample(&mut rng);
            s * e
        })
        .collect();
    let f = analyse(&y, fs, None, 0.683).unwrap().fit.unwrap();
    assert_eq!(f.excluded_short, 0);
    assert!(!f.floor.resolved && !f.random_walk.resolved);
    assert!(f.white.resolved && f.white.status == TermStatus::Identified);
}

/// Coverage of the stated 1σ over independent seeds: white noise ν = 100 µg/√Hz plus an
/// acceleration random walk K crossing it at τ = 100 s, 2¹⁵ samples at 10 Hz (55 min).
/// For each seed, is |ν̂ − ν| ≤ σ̂_ν (and the same for K)? With S seeds and a true
/// coverage of 68.27 % the count is binomial(S, 0.6827); the test accepts the central
/// 3-standard-deviation range of that law (99.7 %), for ν and K separately.
#[test]
fn stated_one_sigma_covers_68_percent_of_true_values() {
    let seeds = 40u64;
    let fs: f64 = 10.0;
    let n = 1usize << 15;
    let nu = 100e-6 * G0;
    let k = 1.5f64.sqrt() * nu / 100.0;
    let (mut cover_nu, mut cover_k, mut resolved_k) = (0u64, 0u64, 0u64);
    for seed in 0..seeds {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1000 + seed);
        let sw = nu * (fs / 2.0f64).sqrt();
        let step = k / f64::sqrt(fs);
        let mut b = 0.0;
        let y: Vec<f64> = (0..n)
            .map(|_| {
                let e: f64 = StandardNormal.sample(&mut rng);
                let r: f64 = StandardNormal.sample(&mut rng);
                b += step * r;
                sw * e + b
            })
            .collect();
        let f = analyse_with(&y, fs, None, 0.683, &FitOptions::default())
            .unwrap()
            .fit
            .unwrap();
        if (f.white.value - nu).abs() <= f.white.std_error {
            cover_nu += 1;
        }
        if f.random_walk.resolved {
            resolved_k += 1;
        }
        if (f.random_walk.value - k).abs() <= f.random_walk.std_error {
            cover_k += 1;
        }
    }
    let p = 0.682_689_5;
    let mean = seeds as f64 * p;
    let sd = (seeds as f64 * p * (1.0 - p)).sqrt();
    let (lo, hi) = (mean - 3.0 * sd, mean + 3.0 * sd);
    eprintln!(
        "coverage over {seeds} seeds: ν {cover_nu}, K {cover_k} (K identified in {resolved_k}); accepted {lo:.1} … {hi:.1}"
    );
    assert!(
        (lo..=hi).contains(&(cover_nu as f64)),
        "ν: {cover_nu}/{seeds}"
    );
    assert!(
        (lo..=hi).contains(&(cover_k as f64)),
        "K: {cover_k}/{seeds}"
    );
}
