//! The signal chain after the sensor equation: temperature, output filter, saturation and
//! the output stage (volts, ADC counts, register codes).
//!
//! # Temperature
//!
//! A [`Temperature`] profile gives T(t) in °C; the model adds b_T·(T − T₀) to the bias and
//! s_T·(T − T₀) to the relative scale error (ADXL335: ±1 mg/°C, ±0.01 %/°C; T₀ = 25 °C
//! unless the spec says otherwise).
//!
//! # Output filter
//!
//! A first-order low-pass of time constant τ_f (ADXL335: the internal 32 kΩ with the
//! user's capacitor, f₋₃dB = 1/(2π·32 kΩ·C)) acting on the model output x(t) plus white
//! noise of one-sided density ν is, sampled every Δt, exactly
//!
//! ```text
//! z_{n+1} = a·z_n + (1 − a)·x_n + √(1 − a²)·σ_z·ε_n,   a = exp(−Δt/τ_f),
//! σ_z² = ν²/(4·τ_f)      (= ν²·ENBW, ENBW = π/2·f₋₃dB = 1/(4τ_f))
//! ```
//!
//! (exact for the noise at any Δt; exact for x held constant over each step). Sampling
//! below the filter's bandwidth keeps the full σ_z²: the noise aliases, as physics says.
//!
//! # Output stage
//!
//! Analog: V = V0(Vs) + S(Vs)·a, ratiometric where the part is, clipped to the output swing
//! (scaled with the supply); ADC: counts = round(V/V_ref·(2ⁿ − 1)) clipped to 0 … 2ⁿ − 1.
//! Digital: code = round(a·S_LSB) clipped to the two's-complement range of the register.

use std::fmt;

use crate::model::decode::Adc;
use crate::model::params::{AnalogParams, Params};
use crate::signal::wide::triplet;
use crate::spec::units::STANDARD_GRAVITY_MPS2;

/// Lowest temperature a profile may hold, °C (absolute zero).
pub const MIN_TEMPERATURE_C: f64 = -273.15;
/// Highest temperature a profile may hold, °C: a bound on input sanity, far above any
/// accelerometer's operating range, not a property of a part.
pub const MAX_TEMPERATURE_C: f64 = 1000.0;

/// A temperature profile T(t), °C.
#[derive(Debug, Clone, PartialEq)]
pub enum Temperature {
    /// Constant temperature.
    Constant(f64),
    /// Linear from `start_c` at t = 0 to `end_c` at `duration_s`, then held.
    Ramp {
        /// Temperature at t = 0, °C.
        start_c: f64,
        /// Temperature at `duration_s` and after, °C.
        end_c: f64,
        /// Length of the ramp, s.
        duration_s: f64,
    },
    /// Piecewise linear through (t s, T °C) points, held beyond the ends.
    Table(Vec<(f64, f64)>),
}

impl Default for Temperature {
    fn default() -> Self {
        Temperature::Constant(25.0)
    }
}

/// A bad temperature profile.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}:{line}: {message}")]
pub struct TemperatureError {
    /// File.
    pub file: String,
    /// 1-based line.
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

impl Temperature {
    /// T at `t_s`, °C.
    pub fn at(&self, t_s: f64) -> f64 {
        match self {
            Temperature::Constant(c) => *c,
            Temperature::Ramp {
                start_c,
                end_c,
                duration_s,
            } => {
                if *duration_s <= 0.0 || t_s >= *duration_s {
                    *end_c
                } else {
                    start_c + (end_c - start_c) * (t_s / duration_s).max(0.0)
                }
            }
            Temperature::Table(p) => {
                let i = p.partition_point(|(t, _)| *t <= t_s);
                if i == 0 {
                    p[0].1
                } else if i == p.len() {
                    p[p.len() - 1].1
                } else {
                    let (t0, c0) = p[i - 1];
                    let (t1, c1) = p[i];
                    c0 + (c1 - c0) * (t_s - t0) / (t1 - t0)
                }
            }
        }
    }

    triplet! {
        /// Writes T(t) − `t0_c` for t = (`first` + k)·`dt_s`, k = 0 … out.len() − 1: the
        /// values of [`Temperature::at`] (to rounding), with the profile's match taken once
        /// per call.
        pub fn fill_delta / fill_delta_avx2 / fill_delta_avx512 / fill_delta_as_built
            (&self, first: u64, dt_s: f64, t0_c: f64, out: &mut [f64])
    }

    #[inline(always)]
    fn fill_delta_as_built(&self, first: u64, dt_s: f64, t0_c: f64, out: &mut [f64]) {
        let time = |k: usize| (first + k as u64) as f64 * dt_s;
        match self {
            Temperature::Constant(c) => out.fill(c - t0_c),
            Temperature::Ramp {
                start_c,
                end_c,
                duration_s,
            } if *duration_s > 0.0 => {
                let rate = (end_c - start_c) / duration_s;
                for (k, v) in out.iter_mut().enumerate() {
                    let t = time(k);
                    *v = if t >= *duration_s {
                        end_c - t0_c
                    } else {
                        start_c + rate * t.max(0.0) - t0_c
                    };
                }
            }
            Temperature::Ramp { .. } | Temperature::Table(_) => {
                for (k, v) in out.iter_mut().enumerate() {
                    *v = self.at(time(k)) - t0_c;
                }
            }
        }
    }

    /// The lowest and highest T of the profile, °C.
    pub fn extremes_c(&self) -> (f64, f64) {
        match self {
            Temperature::Constant(c) => (*c, *c),
            Temperature::Ramp { start_c, end_c, .. } => (start_c.min(*end_c), start_c.max(*end_c)),
            Temperature::Table(p) => p
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
                    (l.min(x.1), h.max(x.1))
                }),
        }
    }

    /// Whether T never changes.
    pub fn constant_value(&self) -> Option<f64> {
        match self {
            Temperature::Constant(c) => Some(*c),
            Temperature::Ramp { start_c, end_c, .. } if start_c == end_c => Some(*start_c),
            Temperature::Table(p) if p.iter().all(|x| x.1 == p[0].1) => Some(p[0].1),
            _ => None,
        }
    }

    /// Reads a CSV of `t_s,temp_c`: an optional header line (every cell a name, none a
    /// number), then strictly increasing times. Blank lines and lines starting with `#` are
    /// skipped anywhere (also before the header); a UTF-8 byte-order mark is accepted. A
    /// first line with one number and one non-number is a data line with a typo, not a
    /// header.
    pub fn from_csv(text: &str, file: &str) -> Result<Temperature, TemperatureError> {
        let err = |line: usize, message: String| TemperatureError {
            file: file.to_string(),
            line,
            message,
        };
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let mut points: Vec<(f64, f64)> = Vec::new();
        let mut seen_first = false;
        for (k, raw) in text.lines().enumerate() {
            let line = k + 1;
            let l = raw.trim();
            if l.is_empty() || l.starts_with('#') {
                continue;
            }
            let first = !seen_first;
            seen_first = true;
            let shown: String = if l.chars().count() > 60 {
                format!("{}…", l.chars().take(60).collect::<String>())
            } else {
                l.to_string()
            };
            let cells: Vec<&str> = l.split(',').map(str::trim).collect();
            if cells.len() != 2 {
                return Err(err(
                    line,
                    format!("expected 2 columns (t_s, temp_c), found {}", cells.len()),
                ));
            }
            let (t, c) = match (cells[0].parse::<f64>(), cells[1].parse::<f64>()) {
                (Ok(t), Ok(c)) => (t, c),
                (Err(_), Err(_)) if first => continue, // the header
                _ => {
                    return Err(err(
                        line,
                        format!("`{shown}` is not two numbers (t_s, temp_c)"),
                    ))
                }
            };
            if !t.is_finite() || !c.is_finite() {
                return Err(err(
                    line,
                    "time and temperature must be finite numbers".into(),
                ));
            }
            if !(MIN_TEMPERATURE_C..=MAX_TEMPERATURE_C).contains(&c) {
                return Err(err(
                    line,
                    format!(
                        "temperature {c} °C is outside {MIN_TEMPERATURE_C} … {MAX_TEMPERATURE_C} °C"
                    ),
                ));
            }
            if let Some(&(tp, _)) = points.last() {
                if t <= tp {
                    return Err(err(line, format!("time {t} s is not after the previous {tp} s: times must increase strictly")));
                }
            }
            points.push((t, c));
        }
        if points.is_empty() {
            return Err(err(1, "no data rows (expected lines of t_s,temp_c)".into()));
        }
        Ok(Temperature::Table(points))
    }
}

/// Where the output is taken.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Stage {
    /// Specific force, m/s² (written in g or m/s²).
    Acceleration,
    /// Analog output voltage at a supply, V.
    Volts {
        /// Supply voltage, V.
        supply_v: f64,
    },
    /// ADC counts of the analog output.
    Counts {
        /// Supply voltage, V.
        supply_v: f64,
        /// The ADC.
        adc: Adc,
    },
    /// Register codes of a digital part.
    Codes,
}

impl Stage {
    /// Column suffix, e.g. `V` or `counts`.
    pub fn suffix(&self) -> &'static str {
        match self {
            Stage::Acceleration => "g",
            Stage::Volts { .. } => "V",
            Stage::Counts { .. } => "counts",
            Stage::Codes => "code",
        }
    }
}

impl fmt::Display for Stage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Stage::Acceleration => write!(f, "acceleration"),
            Stage::Volts { supply_v } => write!(f, "volts at Vs = {supply_v} V"),
            Stage::Counts { supply_v, adc } => write!(
                f,
                "{}-bit ADC counts (V_ref = {} V) at Vs = {supply_v} V",
                adc.bits, adc.vref_v
            ),
            Stage::Codes => write!(f, "register codes"),
        }
    }
}

/// A stage the part cannot produce.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum StageError {
    /// Volts or counts of a part without an analog output.
    #[error("{0} has no analog output: use the acceleration or codes stage")]
    NotAnalog(String),
    /// Codes of a part without a digital output.
    #[error("{0} has no digital output: use the acceleration, volts or counts stage")]
    NotDigital(String),
    /// A supply outside the part's operating range.
    #[error("supply {supply_v} V is outside {name}'s operating range {min} … {max} V")]
    Supply {
        /// Part.
        name: String,
        /// Requested supply.
        supply_v: f64,
        /// Range.
        min: f64,
        /// Range.
        max: f64,
    },
    /// ADC settings not valid.
    #[error(transparent)]
    Adc(#[from] crate::model::decode::DecodeError),
}

/// Converts acceleration samples to the chosen stage, per axis.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputStage {
    stage: Stage,
    zero_v: [f64; 3],
    sens_v: [f64; 3],
    swing: Option<(f64, f64)>,
    lsb_per_mps2: [f64; 3],
    code_range: (f64, f64),
    counts_per_volt: f64,
    max_count: f64,
}

impl OutputStage {
    /// Prepares `stage` for a part of type `params`.
    pub fn new(params: &Params, stage: Stage) -> Result<OutputStage, StageError> {
        let mut out = OutputStage {
            stage,
            zero_v: [0.0; 3],
            sens_v: [0.0; 3],
            swing: None,
            lsb_per_mps2: [0.0; 3],
            code_range: (0.0, 0.0),
            counts_per_volt: 0.0,
            max_count: 0.0,
        };
        match stage {
            Stage::Acceleration => {}
            Stage::Volts { supply_v } | Stage::Counts { supply_v, .. } => {
                let a: &AnalogParams = params
                    .analog
                    .as_ref()
                    .ok_or_else(|| StageError::NotAnalog(params.name.clone()))?;
                if let (Some(lo), Some(hi)) = (a.supply_v.min, a.supply_v.max) {
                    if !(lo..=hi).contains(&supply_v) {
                        return Err(StageError::Supply {
                            name: params.name.clone(),
                            supply_v,
                            min: lo,
                            max: hi,
                        });
                    }
                }
                if let Stage::Counts { adc, .. } = stage {
                    adc.volts(0.0)?;
                    out.max_count = adc.max_count();
                    out.counts_per_volt = out.max_count / adc.vref_v;
                }
                let (v0, s) = a.at_supply(supply_v);
                out.zero_v = v0;
                out.sens_v = s;
                let r = if a.ratiometric {
                    supply_v / a.reference_supply_v
                } else {
                    1.0
                };
                out.swing = a.output_swing_v.map(|(lo, hi)| (lo * r, hi * r));
            }
            Stage::Codes => {
                let d = params
                    .digital
                    .as_ref()
                    .ok_or_else(|| StageError::NotDigital(params.name.clone()))?;
                out.lsb_per_mps2 = d.lsb_per_mps2;
                let half = (2f64).powi(d.bits as i32 - 1);
                out.code_range = (-half, half - 1.0);
            }
        }
        Ok(out)
    }

    /// The stage.
    pub fn stage(&self) -> Stage {
        self.stage
    }

    /// Converts one axis's acceleration (m/s²) to the stage's unit.
    #[inline]
    pub fn convert(&self, axis: usize, a_mps2: f64) -> f64 {
        match self.stage {
            Stage::Acceleration => a_mps2,
            Stage::Volts { .. } => self.volts(axis, a_mps2),
            Stage::Counts { .. } => {
                let v = self.volts(axis, a_mps2);
                round_half_away(v * self.counts_per_volt).clamp(0.0, self.max_count)
            }
            Stage::Codes => (a_mps2 * self.lsb_per_mps2[axis])
                .round()
                .clamp(self.code_range.0, self.code_range.1),
        }
    }

    /// Converts every sample of `samples` in place, the same values as
    /// [`OutputStage::convert`] per value (bit for bit), with the stage's `match` taken once
    /// per call rather than once per value, four samples at a time; where the CPU has AVX2,
    /// ADC counts within the swing by an AVX2 kernel written out (eight samples at a time
    /// by an AVX-512 one where the CPU has AVX-512) and the rest by the same code as built
    /// compiled for AVX2 (the same operations, the same bits).
    pub fn convert_block(&self, samples: &mut [[f64; 3]]) {
        #[cfg(target_arch = "x86_64")]
        if crate::signal::wide::avx2() {
            // SAFETY (every call): the CPU has AVX2 (`wide::avx2`), and AVX-512F and VL
            // where `wide::avx512` says so.
            if let Some(c) = self.counts_in_range() {
                if crate::signal::wide::avx512() {
                    return unsafe { counts_avx512(&c, samples) };
                }
                return unsafe { counts_avx2(&c, samples) };
            }
            return unsafe { self.convert_block_avx2(samples) };
        }
        self.convert_block_as_built(samples)
    }

    /// [`OutputStage::convert_block_as_built`] compiled with AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn convert_block_avx2(&self, samples: &mut [[f64; 3]]) {
        self.convert_block_as_built(samples)
    }

    /// The constants of ADC counts with a swing whose ends give 0 < V·counts/V < 2⁵¹ (every
    /// product then in the range of `round_half_away_positive`); `None` for other stages.
    fn counts_in_range(&self) -> Option<CountsInRange> {
        let Stage::Counts { .. } = self.stage else {
            return None;
        };
        let (lo, hi) = self.swing?;
        let cpv = self.counts_per_volt;
        (lo * cpv > 0.0 && hi * cpv < 2_251_799_813_685_248.0).then(|| CountsInRange {
            zero: by_position(self.zero_v),
            sens: by_position(self.sens_v),
            lo,
            hi,
            cpv,
            max: self.max_count,
        })
    }

    #[inline(always)]
    fn convert_block_as_built(&self, samples: &mut [[f64; 3]]) {
        match self.stage {
            Stage::Acceleration => {}
            Stage::Volts { .. } => {
                let (lo, hi) = self.swing.unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
                let (zero, sens) = (by_position(self.zero_v), by_position(self.sens_v));
                if self.swing.is_some() {
                    by_fours(samples, |v, i| clamp_fast(zero[i] + sens[i] * v, lo, hi));
                } else {
                    by_fours(samples, |v, i| zero[i] + sens[i] * v);
                }
            }
            Stage::Counts { .. } => {
                let (lo, hi) = self.swing.unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
                let clip = self.swing.is_some();
                let (cpv, max) = (self.counts_per_volt, self.max_count);
                // With a swing whose ends give 0 < V·counts/V < 2⁵¹, every product is in
                // the range of `round_half_away_positive` (straight-line arithmetic).
                if let Some(c) = self.counts_in_range() {
                    by_fours(samples, |v, i| c.value(v, i));
                    return;
                }
                for s in samples.iter_mut() {
                    for (i, v) in s.iter_mut().enumerate() {
                        let u = self.zero_v[i] + self.sens_v[i] * *v;
                        let u = if clip { clamp_fast(u, lo, hi) } else { u };
                        *v = clamp_fast(round_half_away(u * cpv), 0.0, max);
                    }
                }
            }
            Stage::Codes => {
                let (lo, hi) = self.code_range;
                for s in samples.iter_mut() {
                    for (i, v) in s.iter_mut().enumerate() {
                        *v = clamp_fast((*v * self.lsb_per_mps2[i]).round(), lo, hi);
                    }
                }
            }
        }
    }

    #[inline]
    fn volts(&self, axis: usize, a: f64) -> f64 {
        let v = self.zero_v[axis] + self.sens_v[axis] * a;
        match self.swing {
            Some((lo, hi)) => v.clamp(lo, hi),
            None => v,
        }
    }
}

/// ADC counts within the swing ([`OutputStage::counts_in_range`]): per value at position
/// `p` of [`by_fours`]'s groups, u = clamp(zero_p + sens_p·v, lo, hi), then
/// clamp(round_half_away_positive(u·counts/V), 0, max).
#[derive(Debug, Clone, Copy)]
struct CountsInRange {
    zero: [f64; 12],
    sens: [f64; 12],
    lo: f64,
    hi: f64,
    cpv: f64,
    max: f64,
}

impl CountsInRange {
    #[inline(always)]
    fn value(&self, v: f64, p: usize) -> f64 {
        let u = clamp_fast(self.zero[p] + self.sens[p] * v, self.lo, self.hi);
        clamp_fast(round_half_away_positive(u * self.cpv), 0.0, self.max)
    }
}

/// [`CountsInRange::value`] on every value of `samples`, four samples (three vectors of four
/// values) at a time in AVX2 registers, written out, with the same bits:
/// - the volts and their clamp are the same IEEE 754 operations on the same operands in the
///   same order. `clamp_fast(x, lo, hi)` is `min(hi, max(lo, x))` with `x` as the second
///   operand, which is what both instructions return on a tie or a NaN (as `clamp_fast`
///   does);
/// - the rounding of x = u·counts/V is t = trunc(x) (one instruction), plus 1 where x − t ≥ ½.
///   For 0 < x < 2⁵¹ that is `round_half_away_positive(x)`: t and x − t are exact, and
///   x rounds half away to t + 1 exactly when its fraction x − t is at least ½;
/// - the lower clamp at 0 is left out: u ≥ lo and lo·counts/V > 0
///   ([`OutputStage::counts_in_range`]), so x > 0 and its rounding is ≥ 0, where the clamp
///   returns it unchanged (a NaN passes through both ways).
///
/// Tested against the definition on ties and the doubles beside them.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn counts_avx2(c: &CountsInRange, samples: &mut [[f64; 3]]) {
    use std::arch::x86_64::*;
    let ld = |a: &[f64]| unsafe { _mm256_loadu_pd(a.as_ptr()) };
    let zero = [ld(&c.zero[0..4]), ld(&c.zero[4..8]), ld(&c.zero[8..12])];
    let sens = [ld(&c.sens[0..4]), ld(&c.sens[4..8]), ld(&c.sens[8..12])];
    let (lo, hi) = (_mm256_set1_pd(c.lo), _mm256_set1_pd(c.hi));
    let (cpv, max) = (_mm256_set1_pd(c.cpv), _mm256_set1_pd(c.max));
    let (half, one) = (_mm256_set1_pd(0.5), _mm256_set1_pd(1.0));
    let mut groups = samples.chunks_exact_mut(4);
    for g in &mut groups {
        let flat: &mut [f64; 12] = g.as_flattened_mut().try_into().expect("4 × 3 values");
        for q in 0..3 {
            // SAFETY: flat[4q .. 4q + 4] are four values of the group.
            let v = unsafe { _mm256_loadu_pd(flat.as_ptr().add(4 * q)) };
            let u = _mm256_add_pd(zero[q], _mm256_mul_pd(sens[q], v));
            let u = _mm256_min_pd(hi, _mm256_max_pd(lo, u));
            let x = _mm256_mul_pd(u, cpv);
            // round_half_away_positive: t = trunc(x), plus 1 where x − t ≥ 0.5.
            let t = _mm256_round_pd::<{ _MM_FROUND_TO_ZERO | _MM_FROUND_NO_EXC }>(x);
            let up = _mm256_cmp_pd::<_CMP_GE_OQ>(_mm256_sub_pd(x, t), half);
            let r = _mm256_add_pd(t, _mm256_and_pd(up, one));
            let out = _mm256_min_pd(max, r);
            // SAFETY: as the load.
            unsafe { _mm256_storeu_pd(flat.as_mut_ptr().add(4 * q), out) };
        }
    }
    for s in groups.into_remainder() {
        for (i, v) in s.iter_mut().enumerate() {
            *v = c.value(*v, i);
        }
    }
}

/// [`counts_avx2`] eight samples (three vectors of eight values) at a time in AVX-512
/// registers, the rest of `samples` by [`counts_avx2`]: the same operations on the same
/// operands in the same order, so the same bits (the 1 is added under a mask where
/// x − t ≥ ½, where [`counts_avx2`] adds 1 or +0, which leaves t ≥ 0 unchanged).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,avx512f,avx512vl")]
unsafe fn counts_avx512(c: &CountsInRange, samples: &mut [[f64; 3]]) {
    use std::arch::x86_64::*;
    // Position j of eight samples' 24 values is axis j mod 3, as in `by_position`.
    let by24 = |v: &[f64; 12]| -> [__m512d; 3] {
        let w: [f64; 24] = std::array::from_fn(|j| v[j % 3]);
        // SAFETY: w[8q .. 8q + 8] are eight values. (Written out, not `array::map`: a
        // function of its own, compiled without this kernel's features.)
        let ld = |q: usize| unsafe { _mm512_loadu_pd(w.as_ptr().add(8 * q)) };
        [ld(0), ld(1), ld(2)]
    };
    let (zero, sens) = (by24(&c.zero), by24(&c.sens));
    let (lo, hi) = (_mm512_set1_pd(c.lo), _mm512_set1_pd(c.hi));
    let (cpv, max) = (_mm512_set1_pd(c.cpv), _mm512_set1_pd(c.max));
    let (half, one) = (_mm512_set1_pd(0.5), _mm512_set1_pd(1.0));
    let mut groups = samples.chunks_exact_mut(8);
    for g in &mut groups {
        let flat: &mut [f64; 24] = g.as_flattened_mut().try_into().expect("8 × 3 values");
        for q in 0..3 {
            // SAFETY: flat[8q .. 8q + 8] are eight values of the group.
            let v = unsafe { _mm512_loadu_pd(flat.as_ptr().add(8 * q)) };
            let u = _mm512_add_pd(zero[q], _mm512_mul_pd(sens[q], v));
            let u = _mm512_min_pd(hi, _mm512_max_pd(lo, u));
            let x = _mm512_mul_pd(u, cpv);
            let t = _mm512_roundscale_pd::<{ _MM_FROUND_TO_ZERO | _MM_FROUND_NO_EXC }>(x);
            let up = _mm512_cmp_pd_mask::<_CMP_GE_OQ>(_mm512_sub_pd(x, t), half);
            let r = _mm512_mask_add_pd(t, up, t, one);
            let out = _mm512_min_pd(max, r);
            // SAFETY: as the load.
            unsafe { _mm512_storeu_pd(flat.as_mut_ptr().add(8 * q), out) };
        }
    }
    // SAFETY: the CPU has AVX2 (this function's features).
    unsafe { counts_avx2(c, groups.into_remainder()) }
}

/// A per-axis constant laid out for [`by_fours`]: position j of four samples' twelve
/// values is axis j mod 3.
#[inline(always)]
fn by_position(c: [f64; 3]) -> [f64; 12] {
    std::array::from_fn(|j| c[j % 3])
}

/// Applies `f(value, position)` to every value of `samples`, four samples (twelve values)
/// at a time; the position j (0 … 11) indexes constants laid out by [`by_position`], so the
/// compiler can keep them in vector registers; the rest one by one (position = axis). The
/// same call on every value, so the same bits as a plain loop.
#[inline(always)]
fn by_fours(samples: &mut [[f64; 3]], f: impl Fn(f64, usize) -> f64) {
    let mut groups = samples.chunks_exact_mut(4);
    for g in &mut groups {
        let flat: &mut [f64; 12] = g.as_flattened_mut().try_into().expect("4 × 3 values");
        // Three runs of four positions: each a vector of four on AVX2.
        for q in 0..3 {
            let mut v: [f64; 4] = flat[4 * q..4 * q + 4].try_into().expect("4 values");
            for (k, x) in v.iter_mut().enumerate() {
                *x = f(*x, 4 * q + k);
            }
            flat[4 * q..4 * q + 4].copy_from_slice(&v);
        }
    }
    for s in groups.into_remainder() {
        for (i, v) in s.iter_mut().enumerate() {
            *v = f(*v, i);
        }
    }
}

/// `x` clamped to `lo … hi` (lo ≤ hi) by two compares, which compile to one `maxsd` and
/// one `minsd` (no branch). The same value as `x.clamp(lo, hi)` and as
/// `x.max(lo).min(hi)` for every non-NaN `x`; a NaN stays NaN (where `f64::max` would
/// return `lo`), which cannot arise from finite inputs.
#[inline(always)]
pub fn clamp_fast(x: f64, lo: f64, hi: f64) -> f64 {
    let x = if x < lo { lo } else { x };
    if x > hi {
        hi
    } else {
        x
    }
}

/// `x.round()` for 0 < x < 2⁵¹, bit for bit, in five arithmetic operations with no branch
/// and no conversion: r = (x + 2⁵²) − 2⁵² is x rounded to the nearest integer with ties to
/// even (exact: in [2⁵², 2⁵³) the spacing of doubles is 1), d = x − r is exact, and a tie
/// rounded down (d = ½) is moved up by one, which makes every tie round away from zero.
/// Outside 0 < x < 2⁵¹ the result is not `x.round()`: the caller checks the range.
#[inline(always)]
fn round_half_away_positive(x: f64) -> f64 {
    const TWO52: f64 = 4_503_599_627_370_496.0;
    let r = (x + TWO52) - TWO52;
    r + if x - r == 0.5 { 1.0 } else { 0.0 }
}

/// `x.round()` (half away from zero), bit for bit, without the libm call on the usual
/// path: for 0 < x < 2⁵², t = trunc(x) by a cast to i64 and back (exact), x − t is exact
/// (the fraction bits of x), and round(x) = t + 1 when x − t ≥ 0.5, else t. Zero, negative,
/// huge and NaN inputs take `f64::round` itself.
#[inline(always)]
fn round_half_away(x: f64) -> f64 {
    if x > 0.0 && x < 4_503_599_627_370_496.0 {
        // Branch-free in the fraction (a data-dependent branch would mispredict half the
        // time): the comparison is added as an integer 0 or 1.
        // i64 rather than u64: x < 2⁵² fits, and the signed conversions are single
        // instructions on x86-64 (the unsigned ones are not).
        let t = x as i64;
        (t + i64::from(x - t as f64 >= 0.5)) as f64
    } else {
        x.round()
    }
}

/// One axis's output filter state (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Filter {
    /// a = exp(−Δt/τ_f).
    pub a: f64,
    /// √(1 − a²)·σ_z: the noise gain per standard normal draw.
    pub q: f64,
    /// State z, m/s² (0 from [`Filter::new`]; the simulator keeps its running state
    /// itself, eight samples at a time).
    pub z: f64,
}

impl Filter {
    /// A filter of time constant `tau_s` sampled every `dt_s`, with white noise of
    /// one-sided density `nu` (m/s²/√Hz) at its input.
    pub fn new(tau_s: f64, dt_s: f64, nu: f64) -> Filter {
        let a = (-dt_s / tau_s).exp();
        let sigma_z = nu / (4.0 * tau_s).sqrt();
        Filter {
            a,
            q: (1.0 - a * a).sqrt() * sigma_z,
            z: 0.0,
        }
    }

    /// Stationary noise standard deviation σ_z, m/s².
    pub fn sigma(&self) -> f64 {
        self.q / (1.0 - self.a * self.a).sqrt()
    }
}

/// How far the one-pole filter's steady response to motion at `f_hz` is off the analog
/// output's when sampled at `rate_hz`: the engine drives the filter with the force held
/// over each sample interval, ending at the sample (z_j = a·z_{j−1} + (1 − a)·x_j), whose
/// response is b/(1 − a·e^(−iωh)) with h = 1/f_s, a = e^(−h/τ), b = 1 − a; the analog
/// output's is 1/(1 + iωτ). Returns (amplitude ratio − 1, phase difference in degrees):
/// for τ = 3.2 ms and 40 Hz, +18.4 % and +37.4° at 100 Hz, +0.26 % at 1 kHz
/// (docs/MODEL.md, "Filter").
pub fn held_response_error(tau_s: f64, rate_hz: f64, f_hz: f64) -> (f64, f64) {
    let (h, w) = (1.0 / rate_hz, std::f64::consts::TAU * f_hz);
    let a = (-h / tau_s).exp();
    // b / (1 − a·(cos ωh − i sin ωh)) = b / ((1 − a cos ωh) + i a sin ωh)
    let (re, im) = (1.0 - a * (w * h).cos(), a * (w * h).sin());
    let held = ((1.0 - a) / re.hypot(im), -im.atan2(re));
    let analog = (1.0 / (w * tau_s).hypot(1.0), -(w * tau_s).atan());
    (held.0 / analog.0 - 1.0, (held.1 - analog.1).to_degrees())
}

/// −3 dB frequency of an RC low-pass, Hz: 1/(2π·R·C).
pub fn rc_cutoff_hz(r_ohm: f64, c_f: f64) -> f64 {
    1.0 / (2.0 * std::f64::consts::PI * r_ohm * c_f)
}

/// `x` m/s² in g (for reports).
pub fn g(x_mps2: f64) -> f64 {
    x_mps2 / STANDARD_GRAVITY_MPS2
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_interpolates_and_holds() {
        let t = Temperature::Table(vec![(0.0, 20.0), (10.0, 30.0)]);
        assert_eq!(t.at(-1.0), 20.0);
        assert_eq!(t.at(5.0), 25.0);
        assert_eq!(t.at(99.0), 30.0);
        let r = Temperature::Ramp {
            start_c: 25.0,
            end_c: 85.0,
            duration_s: 60.0,
        };
        assert_eq!(r.at(30.0), 55.0);
        assert_eq!(r.at(120.0), 85.0);
    }

    #[test]
    fn csv_rejects_out_of_order_times_with_line() {
        let e = Temperature::from_csv("t_s,temp_c\n0,25\n10,30\n5,31\n", "T.csv").unwrap_err();
        assert_eq!(e.line, 4);
        assert!(e.message.contains("increase"));
        assert!(
            Temperature::from_csv("t_s,temp_c\n0,abc\n", "T.csv")
                .unwrap_err()
                .line
                == 2
        );
        assert!(Temperature::from_csv("t_s,temp_c\n", "T.csv").is_err());
    }

    #[test]
    fn temperature_csv_header_rules() {
        let want = Temperature::Table(vec![(0.0, 25.0), (10.0, 30.0)]);
        // Byte-order mark, comments and blank lines before the header.
        let t = Temperature::from_csv(
            "\u{feff}# chamber log\n\nt_s,temp_c\n0,25\n10,30\n",
            "T.csv",
        );
        assert_eq!(t.unwrap(), want);
        // No header at all.
        assert_eq!(
            Temperature::from_csv("0,25\n10,30\n", "T.csv").unwrap(),
            want
        );
        // A typo in the first data line is not a header.
        let e = Temperature::from_csv("0,2x5\n10,30\n", "T.csv").unwrap_err();
        assert_eq!(e.line, 1);
        assert!(e.message.contains("not two numbers"), "{}", e.message);
        let e = Temperature::from_csv("# log\nO,25\n10,30\n", "T.csv").unwrap_err();
        assert_eq!(e.line, 2);
    }

    #[test]
    fn round_half_away_is_round() {
        let mut cases = vec![
            0.0,
            -0.0,
            0.5,
            1.5,
            2.5,
            0.49999999999999994,
            4095.4999999999995,
            4095.5,
            -0.3,
            -2.5,
            4_503_599_627_370_495.5,
            4_503_599_627_370_496.0,
            1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        cases.extend((0..20_000).map(|k| k as f64 * 0.2345 - 100.0));
        for x in cases {
            assert_eq!(round_half_away(x).to_bits(), x.round().to_bits(), "{x}");
        }
        assert!(round_half_away(f64::NAN).is_nan());
    }

    #[test]
    fn round_half_away_positive_is_round_in_its_range() {
        let mut cases = vec![
            f64::MIN_POSITIVE,
            1e-300,
            0.5,
            1.5,
            2.5,
            4094.5,
            4095.5,
            0.49999999999999994,
            0.5000000000000001,
            4095.4999999999995,
            1_125_899_906_842_623.5,
            2_251_799_813_685_247.5,
            2_251_799_813_685_247.0,
        ];
        cases.extend((1..40_000).map(|k| k as f64 * 0.1234567 + 1e-9));
        cases.extend((1..10_000).map(|k| k as f64 * 0.5));
        for x in cases {
            assert_eq!(
                round_half_away_positive(x).to_bits(),
                x.round().to_bits(),
                "{x}"
            );
        }
    }

    #[test]
    fn the_counts_kernels_round_ties_and_near_ties_as_the_definition() {
        // Volts = acceleration (zero 0, sensitivity 1) and one count per volt, so each value
        // is its own product u·counts/V: ties (n + ½), the doubles either side of them,
        // the largest double below ½, and values clamped at both ends of the swing and at
        // the top count.
        let c = CountsInRange {
            zero: [0.0; 12],
            sens: [1.0; 12],
            lo: 1e-3,
            hi: 5000.0,
            cpv: 1.0,
            max: 4095.0,
        };
        let mut xs = vec![
            0.49999999999999994,
            0.5,
            -3.0,
            0.0,
            1e-300,
            4094.5,
            4095.5,
            7e3,
        ];
        for n in 0..4096 {
            let t = n as f64 + 0.5;
            xs.extend([
                t,
                t.next_down(),
                t.next_up(),
                n as f64,
                (n as f64).next_up(),
            ]);
        }
        while xs.len() % 24 != 0 {
            xs.push(2.5);
        }
        let samples: Vec<[f64; 3]> = xs.chunks(3).map(|v| [v[0], v[1], v[2]]).collect();
        let want: Vec<[u64; 3]> = samples
            .iter()
            .map(|s| [0, 1, 2].map(|i| c.value(s[i], i).to_bits()))
            .collect();
        let bits =
            |v: &[[f64; 3]]| -> Vec<[u64; 3]> { v.iter().map(|s| s.map(f64::to_bits)).collect() };
        assert_eq!(c.value(0.49999999999999994, 0), 0.0);
        assert_eq!(c.value(4094.5, 0), 4095.0);
        assert_eq!(c.value(2.5, 0), 3.0);
        #[cfg(target_arch = "x86_64")]
        {
            if crate::signal::wide::has_avx2() {
                let mut v = samples.clone();
                // SAFETY: the CPU has AVX2.
                unsafe { counts_avx2(&c, &mut v) };
                assert!(bits(&v) == want, "AVX2");
            }
            if crate::signal::wide::has_avx512() {
                let mut v = samples.clone();
                // SAFETY: the CPU has AVX-512F and VL.
                unsafe { counts_avx512(&c, &mut v) };
                assert!(bits(&v) == want, "AVX-512");
            }
        }
    }

    #[test]
    fn convert_block_is_convert_bit_for_bit() {
        use crate::model::params::{derive, Convention};
        let p = derive(
            &crate::spec::catalog::get("adxl335").unwrap().unwrap(),
            Convention::Datasheet,
        );
        // Past both ends of the swing and the ADC range, zero of both signs, fractions.
        let xs: Vec<f64> = (0..4001)
            .map(|k| (k as f64 - 2000.0) * 0.0237)
            .chain([-0.0, 0.0, 1e300, -1e300])
            .collect();
        let stages = [
            Stage::Acceleration,
            Stage::Volts { supply_v: 3.0 },
            Stage::Counts {
                supply_v: 3.0,
                adc: Adc {
                    bits: 12,
                    vref_v: 3.0,
                },
            },
            Stage::Counts {
                supply_v: 3.6,
                adc: Adc {
                    bits: 10,
                    vref_v: 2.0,
                },
            },
        ];
        // The block conversion gives the per-value conversion's bits.
        let check = |stage: &OutputStage, mut block: Vec<[f64; 3]>, what: &str| {
            let want: Vec<[f64; 3]> = block
                .iter()
                .map(|s| [0, 1, 2].map(|i| stage.convert(i, s[i])))
                .collect();
            // Both paths: AVX2 (or AVX-512) where this CPU has it, and the baseline build.
            let mut baseline = block.clone();
            crate::signal::wide::baseline(|| stage.convert_block(&mut baseline));
            // And the AVX2 counts kernel alone, where the AVX-512 one takes the counts.
            #[cfg(target_arch = "x86_64")]
            let avx2 = stage
                .counts_in_range()
                .filter(|_| crate::signal::wide::has_avx2())
                .map(|c| {
                    let mut b = block.clone();
                    // SAFETY: the CPU has AVX2.
                    unsafe { counts_avx2(&c, &mut b) };
                    b
                });
            #[cfg(not(target_arch = "x86_64"))]
            let avx2: Option<Vec<[f64; 3]>> = None;
            stage.convert_block(&mut block);
            for ((a, b), c) in block.iter().zip(&want).zip(&baseline) {
                assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits), "{what}");
                assert_eq!(c.map(f64::to_bits), b.map(f64::to_bits), "{what}, baseline");
            }
            for (a, b) in avx2.iter().flatten().zip(&want) {
                assert_eq!(
                    a.map(f64::to_bits),
                    b.map(f64::to_bits),
                    "{what}, AVX2 counts"
                );
            }
        };
        for st in stages {
            let stage = OutputStage::new(&p, st).unwrap();
            check(
                &stage,
                xs.iter().map(|&x| [x, -x, 0.5 * x]).collect(),
                &format!("{st:?}"),
            );
        }
        // Register codes of a digital part, past both ends of the register.
        let d = derive(
            &crate::spec::catalog::get("adxl345").unwrap().unwrap(),
            Convention::Datasheet,
        );
        let stage = OutputStage::new(&d, Stage::Codes).unwrap();
        check(
            &stage,
            xs.iter().map(|&x| [40.0 * x, -x, 0.5 * x]).collect(),
            "codes",
        );
    }

    #[test]
    fn clamp_fast_is_max_min() {
        let xs = [
            -5.0,
            -1.0,
            -0.0,
            0.0,
            0.5,
            1.0,
            7.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        for (lo, hi) in [
            (-1.0, 1.0),
            (0.0, 4095.0),
            (f64::NEG_INFINITY, f64::INFINITY),
        ] {
            for x in xs {
                let y = clamp_fast(x, lo, hi);
                assert_eq!(y.to_bits(), x.clamp(lo, hi).to_bits(), "{x} {lo} {hi}");
                assert_eq!(y, x.max(lo).min(hi), "{x} {lo} {hi}");
            }
        }
    }

    #[test]
    fn rc_cutoff_of_adxl335_with_0u1() {
        // 1/(2π·32 kΩ·0.1 µF) = 49.736 Hz (datasheet: "≈ 50 Hz" for 0.1 µF).
        assert!((rc_cutoff_hz(32e3, 0.1e-6) - 49.7359).abs() < 1e-3);
    }

    #[test]
    fn filter_noise_is_nu_sqrt_enbw() {
        // σ_z = ν·√(π/2·f_c) = ν/√(4τ).
        let tau = 1.0 / (2.0 * std::f64::consts::PI * 50.0);
        let f = Filter::new(tau, 1e-3, 1e-3);
        assert!((f.sigma() - 1e-3 * (std::f64::consts::PI / 2.0 * 50.0).sqrt()).abs() < 1e-12);
    }
}
