//! Round trip: simulate white noise + bias instability + random walk with known
//! coefficients, identify them back with the Allan-deviation fit, and land within 3 %
//! (white) and 10 % (instability floor, random walk) — the tolerances are the project's
//! requirement, not tuned here; what is chosen is the record length that meets them.
//!
//! Set-up (stated so the claim can be checked): one axis, 1 Hz, N = 2²⁵ = 33 554 432
//! samples (388 days), ν = 100 µg/√Hz one-sided (white ADEV 70.7 µg at 1 s), floor F = 5 µg flat over
//! 1 s … 10⁶ s, K = 0.06 µg·√Hz. White crosses the floor at τ = (70.7/5)² = 200 s, the floor
//! meets the random walk at τ = 3·(5/0.06)² ≈ 2·10⁴ s; octave τ up to N/2.
//!
//! Confidence: each seed's estimates carry the fit's standard errors; the tolerances are
//! 3 % and 10 % and the test also requires them to be at least 2 standard errors of that
//! seed's fit (so a pass is not luck at the 2σ level). Four seeds are checked; observed
//! (2026-12-15, with the instability terms averaged over the sample interval): ν +0.00 …
//! +0.02 %, F −1.10 … −0.56 %, K −0.76 … +0.85 % (bootstrap s.e. with 10 replicates 0.01 %,
//! 0.27 %, 2.87 %; the EDF-weighted s.e. this test uses are about half for F and K). The
//! former +0.4 % bias of ν (the fastest instability terms, white at 1 Hz point sampling)
//! is gone.

use accelsim::analysis::allan::{analyse_with, FitOptions};
use accelsim::signal::sim::Chain;

mod common;
use common::G0;
const RATE_HZ: f64 = 1.0;
const N: usize = 1 << 25;
const NU: f64 = 100e-6 * G0; // (m/s²)/√Hz
const FLOOR: f64 = 5e-6 * G0; // m/s²
const K: f64 = 0.06e-6 * G0; // m/s²·√Hz

fn simulate(seed: u64) -> Vec<f64> {
    let chain = Chain {
        slow_noise: true,
        ..Chain::default()
    };
    // Level, but only the x axis is analysed (its true input is 0).
    common::still_axis(
        common::adxl335_with_noise(NU, FLOOR, K),
        chain,
        RATE_HZ,
        N,
        seed,
        0,
    )
}

#[test]
fn white_instability_and_random_walk_come_back() {
    let mut report = Vec::new();
    for seed in [1, 2, 3, 4] {
        let x = simulate(seed);
        // No bootstrap here (10 replicates of 2²⁵ samples × 4 seeds took 750 s): the
        // standard errors are the EDF-weighted ones; their coverage is tested in
        // allan_fidelity.rs.
        let opts = FitOptions {
            replicates: 0,
            ..FitOptions::default()
        };
        let a = analyse_with(&x, RATE_HZ, None, 0.683, &opts).unwrap();
        let fit = a.fit.expect("a noisy record has a fit");
        let mut check =
            |name: &str, got: &accelsim::analysis::allan::Component, want: f64, tol: f64| {
                let rel = got.value / want - 1.0;
                let line = format!(
                    "seed {seed} {name}: {:.4} ({:+.2} %, fit s.e. {:.2} %)",
                    got.value / want,
                    100.0 * rel,
                    100.0 * got.std_error / want
                );
                eprintln!("{line}");
                report.push(line);
                assert!(got.resolved, "seed {seed}: {name} not resolved");
                assert!(
                    rel.abs() < tol,
                    "seed {seed}: {name} = {} vs {want} ({:+.2} %, tolerance {} %)",
                    got.value,
                    100.0 * rel,
                    100.0 * tol
                );
                assert!(
                    2.0 * got.std_error / want < tol,
                    "seed {seed}: {name} s.e. {} too large for a {tol} claim",
                    got.std_error / want
                );
            };
        check("white ν", &fit.white, NU, 0.03);
        check("floor F", &fit.floor, FLOOR, 0.10);
        check("random walk K", &fit.random_walk, K, 0.10);
    }
    println!("{}", report.join("\n"));
}
