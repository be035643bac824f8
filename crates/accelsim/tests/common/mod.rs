//! Shared helpers of the statistical tests: normal quantiles for stated confidences, and
//! the known-noise ADXL335 and the still record the round trips simulate.

#![allow(dead_code)] // each test binary uses its own subset

/// Complementary error function, Numerical Recipes' `erfcc` (Chebyshev fit, fractional
/// error < 1.2e-7 everywhere): plenty for choosing a z to two or three digits.
fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let ans = t
        * (-z * z - 1.265_512_23
            + t * (1.000_023_68
                + t * (0.374_091_96
                    + t * (0.096_784_18
                        + t * (-0.186_288_06
                            + t * (0.278_868_07
                                + t * (-1.135_203_98
                                    + t * (1.488_515_87
                                        + t * (-0.822_152_23 + t * 0.170_872_77)))))))))
            .exp();
    if x >= 0.0 {
        ans
    } else {
        2.0 - ans
    }
}

/// Two-sided tail probability of a standard normal beyond ±z: P(|Z| > z) = erfc(z/√2).
pub fn two_sided_tail(z: f64) -> f64 {
    erfc(z / std::f64::consts::SQRT_2)
}

/// The z with P(|Z| > z) = alpha (bisection; the tail is monotone in z).
pub fn z_two_sided(alpha: f64) -> f64 {
    assert!(alpha > 0.0 && alpha < 1.0);
    let (mut lo, mut hi) = (0.0_f64, 40.0_f64);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if two_sided_tail(mid) > alpha {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// z for `m` two-sided comparisons that together hold at `confidence` (Bonferroni: each
/// comparison at level α/m, so the chance that any of them fails by chance is ≤ α).
pub fn z_bonferroni(confidence: f64, m: usize) -> f64 {
    z_two_sided((1.0 - confidence) / m as f64)
}

/// Standard gravity g₀, m/s² (CGPM 1901).
pub const G0: f64 = 9.80665;

/// The ADXL335 (datasheet convention) with its noise replaced by white density `nu`
/// ((m/s²)/√Hz), a flat instability floor `floor` (m/s², over 1 … 10⁶ s) and random walk
/// `k` ((m/s²)·√Hz), on every axis — the known coefficients a round trip identifies back.
pub fn adxl335_with_noise(nu: f64, floor: f64, k: f64) -> accelsim::model::part::Part {
    use accelsim::model::params::{derive, Convention};
    use accelsim::signal::noise::SlowNoise;
    let spec = accelsim::spec::catalog::get("ADXL335").unwrap().unwrap();
    let mut params = derive(&spec, Convention::Datasheet);
    params.noise_density_mps2_per_rthz = [nu; 3];
    params.slow_noise = [SlowNoise {
        instability_floor_mps2: floor,
        instability_band_s: (1.0, 1e6),
        gauss_markov: (0.0, 0.0),
        random_walk_mps2_rthz: k,
    }; 3];
    accelsim::model::part::Part::new(&params, accelsim::model::part::Instance::Typical)
}

/// One axis (`axis` 0, 1, 2) of `part` held level (z up, f = (0, 0, g₀)) for `n` samples at
/// `rate_hz` through the chain `chain`, seed `seed`.
pub fn still_axis(
    part: accelsim::model::part::Part,
    chain: accelsim::signal::sim::Chain,
    rate_hz: f64,
    n: usize,
    seed: u64,
    axis: usize,
) -> Vec<f64> {
    use accelsim::signal::sim::{SimConfig, Simulator};
    let cfg = SimConfig {
        rate_hz,
        duration_s: n as f64 / rate_hz,
        seed,
        chain,
        ..SimConfig::default()
    };
    let still = accelsim::world::scenario::Still {
        specific_force_mps2: nalgebra::Vector3::new(0.0, 0.0, G0),
    };
    let mut sim = Simulator::new(part, still, cfg).unwrap();
    let mut buf = vec![[0.0; 3]; 1 << 16];
    let mut x = Vec::with_capacity(n);
    loop {
        let got = sim.fill(&mut buf);
        if got == 0 {
            return x;
        }
        x.extend(buf[..got].iter().map(|s| s[axis]));
    }
}
