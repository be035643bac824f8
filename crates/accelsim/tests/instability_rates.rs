//! Bias instability at any sample rate. The floor is a sum of Gauss–Markov terms; those
//! updated every sample are averaged over the sample interval
//! ([`accelsim::signal::noise::averaged_gm`]), so the ADEV stays on the floor from
//! τ = 1/f_s (or the band's lower end) at every rate, and a round trip of a consumer
//! budget (ν 150 µg/√Hz, floor F 40 µg over 1 … 10⁶ s, K 3 µg·√Hz) comes back at 1, 10,
//! 100 and 1000 Hz.
//!
//! Run `cargo test --release -p accelsim --test instability_rates -- --include-ignored
//! --nocapture` for the tables (docs/VALIDATION.md).

use accelsim::analysis::allan::{analyse_with, overlapping_adev, FitOptions};
use accelsim::signal::noise::{SlowAxis, SlowNoise};
use accelsim::signal::sim::Chain;

mod common;
use common::G0;

#[test]
fn floor_is_flat_from_the_first_sample_at_1_to_1000_hz() {
    // Floor 40 µg over 1 … 1000 s alone, 2²⁰ samples per rate. Flicker EDF at m:
    // ≈ 5N/(4m) (SP 1065), so the relative s.e. of the ADEV is 1/√(2·EDF); the claim is
    // 2 % and the test allows 2 % + 3 s.e.
    let floor = 40e-6 * G0;
    let noise = SlowNoise {
        instability_floor_mps2: floor,
        instability_band_s: (1.0, 1000.0),
        gauss_markov: (0.0, 0.0),
        random_walk_mps2_rthz: 0.0,
    };
    let n = 1usize << 20;
    println!("rate_hz  tau_s   adev/floor  (±1 s.e.)");
    for rate in [1.0, 2.0, 4.0, 10.0, 100.0, 1000.0] {
        let dt = 1.0 / rate;
        let mut ax = SlowAxis::new(&noise, 11, 0, 0, dt, 0.0);
        let mut y = vec![0.0; n];
        ax.fill(&mut y);
        let m0 = ((1.0f64 / dt).round() as usize).max(1); // τ = max(1/f_s, τ_lo) = 1 s
        let est = overlapping_adev(&y, rate, &[m0, 2 * m0, 4 * m0]).unwrap();
        for &(m, tau, adev, _) in &est {
            let se = 1.0 / (2.0 * 5.0 * n as f64 / (4.0 * m as f64)).sqrt();
            let r = adev / floor;
            println!("{rate:>7} {tau:>6} {r:>10.4}  ({se:.4})");
            assert!((r - 1.0).abs() < 0.02 + 3.0 * se, "{rate} Hz τ {tau}: {r}");
        }
    }
}

fn simulate(rate: f64, n: usize, seed: u64, nu: f64, floor: f64, k: f64) -> Vec<f64> {
    let chain = Chain {
        slow_noise: true,
        ..Chain::default()
    };
    common::still_axis(
        common::adxl335_with_noise(nu, floor, k),
        chain,
        rate,
        n,
        seed,
        0,
    )
}

/// Round trip at each rate. Claims: ν within 3 %, F and K within 10 %. Each estimate is
/// checked against its claim where the record is long enough to test it (3 stated 1σ
/// below the claim). Where it is not (K, seen only in the last octaves of the shorter
/// records at 10 … 1000 Hz, with a skewed spread), the table prints it unchecked: a
/// record of that length cannot show K to 10 %.
#[test]
#[ignore = "long (≈ 110 s in release on 2 cores): run with --include-ignored"]
fn consumer_budget_round_trip_at_1_to_1000_hz() {
    let (nu, floor, k) = (150e-6 * G0, 40e-6 * G0, 3e-6 * G0);
    println!("rate_hz  samples  term  got/true  1σ(stated)  tolerance");
    for (rate, log2n) in [(1.0, 21), (10.0, 22), (100.0, 23), (1000.0, 23)] {
        let n = 1usize << log2n;
        let x = simulate(rate, n, 7, nu, floor, k);
        let f = analyse_with(
            &x,
            rate,
            None,
            0.683,
            &FitOptions {
                replicates: 20,
                ..FitOptions::default()
            },
        )
        .unwrap()
        .fit
        .unwrap();
        for (name, c, want, claim) in [
            ("ν", &f.white, nu, 0.03),
            ("F", &f.floor, floor, 0.10),
            ("K", &f.random_walk, k, 0.10),
        ] {
            let rel = c.value / want - 1.0;
            let se = c.std_error / want;
            let testable = 3.0 * se < claim;
            println!(
                "{rate:>7} {n:>9} {name:>4} {:>9.4} {:>10.4} {:>10.3}{}",
                c.value / want,
                se,
                claim,
                if testable {
                    ""
                } else {
                    " (record too short to test the claim: unchecked)"
                }
            );
            if testable {
                assert!(rel.abs() < claim, "{rate} Hz {name}: {:+.2} %", 100.0 * rel);
            }
            if name != "K" {
                assert!(testable, "{rate} Hz {name}: the record must test the claim");
            }
        }
    }
}
