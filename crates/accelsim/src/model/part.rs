//! Part instances: one physical sensor drawn from a part type's [`Params`].
//!
//! * [`Instance::Typical`] — every error at its nominal value (zero).
//! * [`Instance::Worst`] — every error at its bound, all with positive sign. For a still
//!   sensor with positive inputs this maximises every axis's output error (bias, scale,
//!   misalignment and cross-axis terms all add).
//! * [`Instance::Seeded`] — each error drawn independently on its own stream
//!   ([`crate::stream`]): a datasheet bound read as ±3σ of a normal law **truncated at the
//!   bound** (default; datasheet min/max are production test limits, so no shipped part
//!   lies outside them: z ~ N(0, 1) is redrawn until |z| ≤ 3, and the draw is z·bound/3 —
//!   σ of the truncated law 0.98658·bound/3) or as the edges of a uniform law. A figure with
//!   a typical value only has no bound: it is drawn as 0 and reported missing
//!   ([`crate::model::params::MissingPolicy`]).
//!
//! **Temperature coefficients.** The drawn zero-g tempco is the drift of the *output* at
//! 0 g (where the datasheet specifies it); the model's b_T is solved from it
//! (b_T = (D − s_T·B)/(1 + ΔK/K)), so the worst instance drifts by exactly its bound, not
//! by bound·(1 + ΔK/K) + s_T·B (1.151 mg/°C against ±1 mg/°C for the ADXL335 before).
//! [`Part::output_drift_at_zero_g`] gives it back.
//!
//! **Package alignment** θ_pkg is a rotation of the whole triad: per instance a small
//! rotation vector θ = (θx, θy, θz), each component drawn from the law of the bound
//! (Worst: all at +bound, WorstLow: all at −bound), then scaled down to |θ| = θ_pkg if it
//! is longer (the datasheet figure is the angle between package and sensing axes). The
//! sensing axes are R·e_i with R ≈ I + \[θ\]×, so the part reads Rᵀf ≈ (I − \[θ\]×)f: −\[θ\]× is
//! added to the misalignment matrix N (first order in θ; second-order error ≤ θ²/2 =
//! 1.5·10⁻⁴ at 1°).

use nalgebra::{Matrix3, Vector3};
use rand_distr::{Distribution, StandardNormal, Uniform};

use crate::model::equations::Coefficients;
use crate::model::params::Params;
use crate::spec::AxisSet;
use crate::stream::{stream, Process};

/// How a bound is read when drawing an instance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Tolerance {
    /// Bound = 3σ of a zero-mean normal law.
    #[default]
    Normal3Sigma,
    /// Uniform between −bound and +bound.
    Uniform,
}

impl std::str::FromStr for Tolerance {
    type Err = String;
    /// The name used by the CLI and the Python package; the error lists the valid names.
    fn from_str(text: &str) -> Result<Self, String> {
        match text {
            "normal" => Ok(Tolerance::Normal3Sigma),
            "uniform" => Ok(Tolerance::Uniform),
            _ => Err("valid are normal, uniform".into()),
        }
    }
}

/// Which physical sensor to make from a part type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Instance {
    /// All errors nominal (zero).
    Typical,
    /// All errors at their bounds, positive.
    Worst,
    /// All errors at their bounds, negative (the other edge of the envelope).
    WorstLow,
    /// Drawn from `seed` for part number `index`.
    Seeded {
        /// Master seed.
        seed: u64,
        /// Index of the part (Monte Carlo member).
        index: u64,
        /// How bounds are read.
        tolerance: Tolerance,
    },
}

impl Instance {
    /// `typical`, `worst`, `worst-low` or `seed:N` (member 0 of seed N, drawn with
    /// `tolerance`), as the CLI's `--instance` and the Python package read it.
    pub fn parse(text: &str, tolerance: Tolerance) -> Result<Instance, String> {
        match text {
            "typical" => Ok(Instance::Typical),
            "worst" => Ok(Instance::Worst),
            "worst-low" => Ok(Instance::WorstLow),
            _ => {
                let seed = text
                    .strip_prefix("seed:")
                    .and_then(|s| s.parse::<u64>().ok())
                    .ok_or_else(|| format!("instance `{text}`: valid are typical, worst, worst-low, seed:N (N a whole number)"))?;
                Ok(Instance::Seeded {
                    seed,
                    index: 0,
                    tolerance,
                })
            }
        }
    }
}

/// One physical sensor: its own bias, scale error, misalignment, cross-axis coupling.
#[derive(Debug, Clone, PartialEq)]
pub struct Part {
    /// Part name.
    pub name: String,
    /// Sensitive axes (outputs of absent axes are zero).
    pub axes: AxisSet,
    /// Model coefficients in SI (B in m/s², quadratic in 1/(m/s²)).
    pub coefficients: Coefficients,
    /// White-noise density ν per axis, (m/s²)/√Hz (one-sided).
    pub noise_density_mps2_per_rthz: [f64; 3],
    /// Full-scale range per axis, m/s².
    pub range_mps2: [f64; 3],
    /// Bias temperature coefficient b_T per axis, (m/s²)/K.
    pub bias_tempco_mps2_per_k: [f64; 3],
    /// Scale temperature coefficient s_T per axis, 1/K.
    pub scale_tempco_per_k: [f64; 3],
    /// Temperature the coefficients refer to, °C.
    pub reference_temperature_c: f64,
    /// Output filter time constant per axis, s (None: no filter modelled); the corner
    /// f_c = 1/(2π·τ).
    pub filter_tau_s: [Option<f64>; 3],
    /// Poles of the output filter: 1, the exact first-order filter; more, a Butterworth
    /// of that order at the same corner ([`crate::signal::lowpass`]).
    pub filter_order: u32,
    /// An anti-alias filter after the output (a user's, in front of their ADC): a
    /// Butterworth of this order and corner, Hz (from [`Params::anti_alias`]).
    pub anti_alias: Option<(u32, f64)>,
    /// Slow noise per axis.
    pub slow_noise: [crate::model::params::SlowNoise; 3],
    /// Turn-on bias, 1σ per run, m/s².
    pub turn_on_bias_mps2: [f64; 3],
}

/// The error of instance `which` within ±`bound`: 0 (typical), ±bound (worst), or element
/// `k` of the seeded stream of (`axis`, `process`) — a normal draw truncated at the bound
/// (bound = 3σ) or a uniform draw over ±bound.
fn draw_error(which: Instance, bound: f64, axis: usize, process: Process, k: u64) -> f64 {
    match which {
        Instance::Typical => 0.0,
        Instance::Worst => bound,
        Instance::WorstLow => -bound,
        Instance::Seeded {
            seed,
            index,
            tolerance,
        } => {
            let mut rng = stream(seed, index, axis, process);
            // Element k of the stream (e.g. the column of a coupling row).
            let mut x = 0.0;
            for _ in 0..=k {
                x = match tolerance {
                    Tolerance::Normal3Sigma => {
                        // Truncated at the bound: redraw beyond 3σ.
                        let mut z: f64 = StandardNormal.sample(&mut rng);
                        while z.abs() > 3.0 {
                            z = StandardNormal.sample(&mut rng);
                        }
                        z * bound / 3.0
                    }
                    Tolerance::Uniform => {
                        if bound > 0.0 {
                            Uniform::new_inclusive(-bound, bound)
                                .expect("finite bound")
                                .sample(&mut rng)
                        } else {
                            0.0
                        }
                    }
                };
            }
            x
        }
    }
}

impl Part {
    /// Makes the instance `which` of `params`.
    pub fn new(params: &Params, which: Instance) -> Part {
        let axes = params.axes;
        let mut c = Coefficients::default();
        // Quadratic term sized so that the minimax straight-line fit over ±R deviates by
        // the nonlinearity figure: c·f² on [−R, R] is best approximated by the constant
        // c·R²/2, leaving a maximum deviation c·R²/2 = NL·R ⇒ c = 2·NL/R.
        let quad_bound = |i: usize| {
            let r = params.range_mps2[i];
            if r > 0.0 {
                2.0 * params.nonlinearity_fs_bound[i] / r
            } else {
                0.0
            }
        };
        let draw = |bound: f64, axis: usize, process: Process, k: u64| -> f64 {
            draw_error(which, bound, axis, process, k)
        };
        let mut bias_tempco = [0.0; 3];
        let mut scale_tempco = [0.0; 3];
        let mut filter_tau_s = [None; 3];
        // The analog filter: the part's resistor (its tolerance drawn like every other
        // error) with the user's capacitor: τ = R·C.
        let filter = params
            .analog
            .as_ref()
            .and_then(|a| Some((a.filter_resistor_ohm?, a.filter_capacitor_f?)));
        for a in axes.iter() {
            let i = a as usize;
            bias_tempco[i] = draw(
                params.bias_tempco_bound_mps2_per_k[i],
                i,
                Process::BiasTempco,
                0,
            );
            scale_tempco[i] = draw(
                params.scale_tempco_bound_per_k[i],
                i,
                Process::ScaleTempco,
                0,
            );
            if let Some((r, cap)) = filter {
                let r_typ = r.nominal().unwrap_or(0.0);
                let r_dev = r
                    .max
                    .map_or(0.0, |m| m - r_typ)
                    .max(r.min.map_or(0.0, |m| r_typ - m));
                let r_i = r_typ + draw(r_dev, i, Process::Filter, 0);
                filter_tau_s[i] = Some(r_i * cap);
            } else if let Some(bw) = params.bandwidth_hz[i] {
                // No RC: the datasheet's output bandwidth as a first-order pole
                // (e.g. a digital part's low-pass, or ADXL100x's 11 kHz).
                filter_tau_s[i] = Some(1.0 / (2.0 * std::f64::consts::PI * bw));
            }
            c.b[i] = draw(params.bias_bound_mps2[i], i, Process::Bias, 0);
            c.dk_over_k[i] = draw(params.scale_error_bound[i], i, Process::ScaleError, 0);
            // The zero-g tempco bound is met at the output it was specified at: the drawn
            // figure D is the output's drift at 0 g, d(y)/dT = b_T·(1 + ΔK/K) + s_T·B (the
            // model is y = (f + … + B + b_T·ΔT)·(1 + ΔK/K + s_T·ΔT)), so
            // b_T = (D − s_T·B)/(1 + ΔK/K).
            bias_tempco[i] = (bias_tempco[i] - scale_tempco[i] * c.b[i]) / (1.0 + c.dk_over_k[i]);
            c.quadratic[i] = draw(quad_bound(i), i, Process::Nonlinearity, 0);
            for j in 0..3 {
                if j != i && axes.0[j] {
                    c.n[(i, j)] = draw(
                        params.misalignment_bound_rad,
                        i,
                        Process::Misalignment,
                        j as u64,
                    );
                    c.k[(i, j)] = draw(params.cross_axis_bound, i, Process::CrossAxis, j as u64);
                }
            }
        }
        // Package alignment: a rotation of the whole triad (module docs).
        let pkg = params.package_alignment_rad;
        if pkg > 0.0 {
            let mut th = Vector3::from_fn(|j, _| draw(pkg, j, Process::PackageAlignment, 0));
            if th.norm() > pkg {
                th *= pkg / th.norm();
            }
            let skew = Matrix3::new(0.0, -th.z, th.y, th.z, 0.0, -th.x, -th.y, th.x, 0.0);
            c.n -= skew;
        }
        // Inputs on axes the part lacks cannot couple in through a sensing row that is absent.
        let mask = Matrix3::from_fn(
            |i, j| if axes.0[i] { 1.0 } else { 0.0 } * if i == j { 0.0 } else { 1.0 },
        );
        c.n = c.n.component_mul(&mask);
        c.k = c.k.component_mul(&mask);
        Part {
            name: params.name.clone(),
            axes,
            coefficients: c,
            noise_density_mps2_per_rthz: params.noise_density_mps2_per_rthz,
            range_mps2: params.range_mps2,
            bias_tempco_mps2_per_k: bias_tempco,
            scale_tempco_per_k: scale_tempco,
            reference_temperature_c: params.reference_temperature_c,
            filter_tau_s,
            filter_order: params.filter_order,
            anti_alias: params.anti_alias,
            slow_noise: params.slow_noise,
            turn_on_bias_mps2: params.turn_on_bias_mps2,
        }
    }

    /// Zero-g bias per axis, m/s².
    pub fn bias_mps2(&self) -> Vector3<f64> {
        self.coefficients.b
    }

    /// Drift of the output at 0 g per kelvin, first order in ΔT, per axis, (m/s²)/K:
    /// b_T·(1 + ΔK/K) + s_T·B — what a datasheet's zero-g tempco bounds.
    pub fn output_drift_at_zero_g(&self) -> [f64; 3] {
        let c = &self.coefficients;
        [0, 1, 2].map(|i| {
            self.bias_tempco_mps2_per_k[i] * (1.0 + c.dk_over_k[i])
                + self.scale_tempco_per_k[i] * c.b[i]
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::params::{derive, Convention};

    fn params() -> Params {
        derive(
            &crate::spec::catalog::get("adxl335").unwrap().unwrap(),
            Convention::Datasheet,
        )
    }

    #[test]
    fn typical_has_no_errors_and_worst_sits_on_bounds() {
        let p = params();
        let t = Part::new(&p, Instance::Typical);
        assert_eq!(t.coefficients, Coefficients::default());
        let w = Part::new(&p, Instance::Worst);
        for i in 0..3 {
            assert_eq!(w.coefficients.b[i], p.bias_bound_mps2[i]);
            assert_eq!(w.coefficients.dk_over_k[i], p.scale_error_bound[i]);
            assert_eq!(w.coefficients.n[(i, i)], 0.0);
        }
        assert_eq!(w.coefficients.k[(0, 2)], p.cross_axis_bound);
    }

    #[test]
    fn seeded_is_reproducible_and_seed_dependent() {
        let p = params();
        let s = |seed, index| {
            Part::new(
                &p,
                Instance::Seeded {
                    seed,
                    index,
                    tolerance: Tolerance::Normal3Sigma,
                },
            )
        };
        assert_eq!(s(7, 3), s(7, 3));
        assert_ne!(s(7, 3).coefficients.b, s(7, 4).coefficients.b);
        assert_ne!(s(7, 3).coefficients.b, s(8, 3).coefficients.b);
    }

    #[test]
    fn normal_draws_are_truncated_at_the_bound_and_package_rotation_is_bounded() {
        // 10 000 draws: untruncated, P(|z| > 3) = 0.27 % would give ≈ 27 beyond the bound
        // on each axis (the old behaviour); truncated, none. The rotation's skew part
        // (N − Nᵀ)/2 has |θ| ≤ θ_pkg + the inter-axis part.
        let p = params();
        let mut beyond = 0;
        let mut max_theta = 0.0f64;
        for index in 0..10_000 {
            let part = Part::new(
                &p,
                Instance::Seeded {
                    seed: 3,
                    index,
                    tolerance: Tolerance::Normal3Sigma,
                },
            );
            for i in 0..3 {
                if part.coefficients.b[i].abs() > p.bias_bound_mps2[i] {
                    beyond += 1;
                }
            }
            let n = part.coefficients.n;
            let skew = (n - n.transpose()) / 2.0;
            let th = Vector3::new(skew[(2, 1)], skew[(0, 2)], skew[(1, 0)]);
            max_theta = max_theta.max(th.norm());
        }
        assert_eq!(beyond, 0);
        assert!(max_theta <= p.package_alignment_rad + p.misalignment_bound_rad);
        assert!(max_theta > 0.5 * p.package_alignment_rad, "{max_theta}");
    }

    #[test]
    fn zero_g_tempco_bound_is_met_at_the_output() {
        // Worst instance: all errors at +bound; before, 1.151 mg/°C against ±1 mg/°C.
        let p = params();
        let w = Part::new(&p, Instance::Worst);
        for i in 0..3 {
            let d = w.output_drift_at_zero_g()[i];
            let bound = p.bias_tempco_bound_mps2_per_k[i];
            assert!(
                (d - bound).abs() <= 1e-12 * bound,
                "axis {i}: {d} vs {bound}"
            );
        }
        // Every seeded instance (truncated draws): |drift| ≤ bound.
        for index in 0..2000 {
            let part = Part::new(
                &p,
                Instance::Seeded {
                    seed: 5,
                    index,
                    tolerance: Tolerance::Normal3Sigma,
                },
            );
            for i in 0..3 {
                let d = part.output_drift_at_zero_g()[i];
                assert!(d.abs() <= p.bias_tempco_bound_mps2_per_k[i] * (1.0 + 1e-12));
            }
        }
    }

    #[test]
    fn uniform_draws_stay_within_bounds() {
        let p = params();
        for index in 0..200 {
            let part = Part::new(
                &p,
                Instance::Seeded {
                    seed: 1,
                    index,
                    tolerance: Tolerance::Uniform,
                },
            );
            for i in 0..3 {
                assert!(part.coefficients.b[i].abs() <= p.bias_bound_mps2[i]);
                assert!(part.coefficients.dk_over_k[i].abs() <= p.scale_error_bound[i]);
            }
        }
    }
}
