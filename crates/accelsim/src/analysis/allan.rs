//! Allan deviation of acceleration records: estimate, confidence intervals, noise fit.
//!
//! ## The estimator
//!
//! Samples y₀ … y_{M−1} (acceleration, any unit) taken at f_s, so τ₀ = 1/f_s; the
//! averaging time τ = m·τ₀. Acceleration plays the role of the "fractional frequency" of
//! NIST SP 1065 (Riley, *Handbook of Frequency Stability Analysis*, 2008), its integral
//! (velocity) the role of "phase". With the cumulative sum S₀ = 0, S_k = Σ_{i<k} y_i
//! (k = 0 … M), the **overlapping** Allan variance (SP 1065 eq. 11, written with the
//! phase x_k = τ₀·S_k) is
//!
//! ```text
//!              1              M−2m
//! σ²(mτ₀) = ────────────────   Σ   (S_{k+2m} − 2·S_{k+m} + S_k)²,   n = M − 2m + 1 terms
//!           2·m²·(M − 2m + 1)  k=0
//! ```
//!
//! Each term is m·(mean of the next m samples − mean of these m samples), so one τ costs
//! O(M) whatever m. It needs at least one term: **m ≤ M/2, i.e. τ ≤ T/2** with
//! T = M/f_s the record length. The default τ are the octaves m = 1, 2, 4, … ≤ M/2.
//!
//! Precision: the mean is removed before summing (the ADEV does not change) and the
//! running sum is blocked and compensated ([`cumulative_sum`]), so each S_k is within a few
//! ulps of |S_k| of its exact value: the m = 1 terms of a 10⁸-sample white record keep
//! ~11 digits. Speed: all τ are summed in one tiled pass, on every core, with results
//! independent of the thread count (10⁸ samples, 26 octaves: see benches/allan.rs).
//!
//! ## Confidence intervals
//!
//! σ̂²·d/σ² is taken as χ² with d equivalent degrees of freedom (EDF). d is from the simple
//! approximations of SP 1065 §5.3 Table 5 (Howe, Allan & Barnes 1981), with N = M + 1
//! phase points, for the three noise types an accelerometer shows:
//!
//! ```text
//! white FM   (white acceleration, σ ∝ τ^−½):  d = (3(N−1)/(2m) − 2(N−2)/N) · 4m²/(4m²+5)
//! flicker FM (bias instability,   σ flat):    d = 2(N−2)²/(2.3N − 4.9)       (m = 1)
//!                                             d = 5N²/(4m(N + 3m))           (m ≥ 2)
//! RW FM      (acceleration RW,    σ ∝ τ^+½):  d = (N−2)/m · ((N−1)² − 3m(N−1) + 4m²)/(N−3)²
//! ```
//!
//! clamped to 1 ≤ d ≤ n (a sum of n squared normal terms has at most n degrees of
//! freedom; one term has exactly one). The noise type at each τ is the term of the fitted
//! model (below) that dominates there. The interval at confidence p is
//!
//! ```text
//! σ̂·√(d / χ²_{(1+p)/2}(d))  ≤  σ  ≤  σ̂·√(d / χ²_{(1−p)/2}(d))
//! ```
//!
//! with the χ² quantile from [`chi2_quantile`] (exact inversion of the regularised
//! incomplete gamma function, not an approximation).
//!
//! ## Noise model and fit
//!
//! ```text
//! σ²(τ) = ν²/(2τ) + F² + K²·τ/3,      F = 0.6643·B
//! ```
//!
//! * ν — white noise **one-sided** density (datasheet convention), m/s²/√Hz. The
//!   two-sided value N = σ(1 s) = ν/√2 (Kalibr / IEEE Std 952 habit) is reported only
//!   labelled as such ([`NoiseFit::adev_at_1s_two_sided`]).
//! * F — bias-instability floor of the ADEV (flat part), m/s². B is the IEEE Std 952
//!   flicker coefficient (one-sided flicker PSD B²/(2π f)); a flicker process has the flat
//!   ADEV √(2 ln 2/π)·B = 0.6643·B ([`FLICKER_FLOOR_PER_B`]). Real flicker is only flat
//!   over the range where it dominates; the floor term is the usual simplification.
//! * K — acceleration random walk, m/s²·√Hz = m/s^2.5: σ(τ) = K·√(τ/3).
//!
//! The model is linear in (ν², F², K²), so it is fitted by weighted **non-negative** least
//! squares of σ̂²: weights w = d/(2·σ²_model²) (Var σ̂² = 2σ⁴/d), iterated three times
//! (first with σ̂² for σ²_model, the EDF noise types re-chosen each time). The 3-parameter
//! NNLS (4 with a low-pass's tail, below, whose coefficient is not sign-constrained) is
//! solved exactly, by trying every support and keeping the best feasible one.
//! Neighbouring τ share data, so the points are not independent: the weights' covariance
//! understates the errors, so [`fit_noise_with`] takes them from a parametric bootstrap,
//! first leaves out the short τ a low-pass shapes, and checks each term's slope.
//!
//! **A low-pass's tail.** A filter of time constant T_f leaves the ADEV below the white
//! line by a variance ν²/(2τ)·3T_f/(2τ) for τ ≫ T_f (a first-order filter's output is a
//! Gauss–Markov process, whose Allan variance [`crate::signal::noise::gm_avar`] is, at
//! τ ≫ T_f, ν²/(2τ) − 3T_f·ν²/(4τ²); the coefficient holds for a record sampled at
//! Δt ≪ T_f, and is smaller when Δt is not, but the 1/τ² form stays): a 1 % deficit still
//! at τ = 150·T_f, where the
//! record's short τ weigh most. Read as white noise, it biased ν low by several stated
//! standard errors. Where [`fit_noise_with`] finds short τ shaped by a low-pass, it fits
//! σ²(τ) + c₃/τ² instead, c₃ of either sign ([`NoiseFit::low_pass_term`]), on the τ where
//! that form holds.
//!
//! **What it can separate.** Each term is seen only where it dominates. White noise is
//! seen at short τ; the floor only if the ADEV flattens inside the τ range; random walk
//! only if the ADEV turns up before τ_max = T/2. A term whose fitted coefficient (ν², F²
//! or K²) is not at least twice its standard error is reported as **unresolved**, with an
//! upper bound √(coefficient + 2 standard errors), ≈ 97.7 % one-sided under a normal
//! approximation; for a coefficient the fit put at 0 the standard error is that of the
//! unconstrained fit of every term. A record
//! shorter than a few times the τ where K²τ/3 would reach F² cannot show K: record longer.
//! Not modelled (bias the fit if present): quantisation noise (σ ∝ 1/τ, white PM; where the
//! low-pass's tail is fitted, a positive c₃ takes some of it),
//! sinusoids (vibration, mains), exponentially correlated (Gauss–Markov) noise, the
//! output filter's correlation at τ near 1/bandwidth, and drift (σ ∝ τ).

use nalgebra::{DMatrix, DVector};

use crate::signal::normals::NormalStream;

pub use crate::model::params::FLICKER_FLOOR_PER_B;

/// Default confidence of the intervals: ±1σ of a normal law, 68.27 %.
pub const DEFAULT_CONFIDENCE: f64 = 0.682_689_492_137_085_9;

/// A refused analysis.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum AllanError {
    /// Sample rate not a positive finite number.
    #[error("sample rate {0:e} Hz: valid 1e-6 … 1e9 Hz")]
    Rate(f64),
    /// Too few samples.
    #[error("{0} samples: an Allan deviation needs at least 2 (τ = 1/f_s needs one pair)")]
    TooFew(usize),
    /// A sample is NaN or infinite.
    #[error("sample {index} is {value}: every sample must be a finite number")]
    NotFinite {
        /// Index of the sample (0-based).
        index: usize,
        /// Its value.
        value: f64,
    },
    /// A requested τ is not a whole number of sample intervals.
    #[error("τ = {tau_s} s is not a whole number of sample intervals τ₀ = 1/f_s = {tau0_s} s (nearest: {below_s} s, {above_s} s)")]
    TauNotMultiple {
        /// Requested τ, s.
        tau_s: f64,
        /// Sample interval, s.
        tau0_s: f64,
        /// Nearest valid τ below, s.
        below_s: f64,
        /// Nearest valid τ above, s.
        above_s: f64,
    },
    /// A requested τ is shorter than one sample interval or not finite.
    #[error("τ = {tau_s} s: must be at least one sample interval, τ₀ = 1/f_s = {tau0_s} s")]
    TauTooShort {
        /// Requested τ, s.
        tau_s: f64,
        /// Sample interval, s.
        tau0_s: f64,
    },
    /// A requested τ is longer than the record allows.
    #[error("τ = {tau_s} s is longer than half the record (T/2 = {max_s} s for {samples} samples at {rate_hz} Hz): the overlapping ADEV at τ = m/f_s needs m ≤ N/2, i.e. at least one term S[k+2m] − 2·S[k+m] + S[k]")]
    TauTooLong {
        /// Requested τ, s.
        tau_s: f64,
        /// Longest valid τ, s.
        max_s: f64,
        /// Samples in the record.
        samples: usize,
        /// Sample rate, Hz.
        rate_hz: f64,
    },
    /// No τ to compute.
    #[error("no τ given: give at least one averaging time")]
    NoTaus,
    /// Confidence outside (0, 1).
    #[error("confidence {0}: must lie strictly between 0 and 1 (e.g. 0.6827 for ±1σ, 0.95)")]
    Confidence(f64),
}

/// Power-law noise type of the ADEV at one τ (SP 1065 names; our meaning in brackets).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum NoiseType {
    /// White FM, α = 0 (white acceleration noise, σ ∝ τ^−½).
    WhiteFm,
    /// Flicker FM, α = −1 (bias instability, flat σ).
    FlickerFm,
    /// Random-walk FM, α = −2 (acceleration random walk, σ ∝ τ^+½).
    RandomWalkFm,
}

impl NoiseType {
    /// Short name for tables: `white`, `flicker`, `rw`.
    pub fn short(self) -> &'static str {
        match self {
            NoiseType::WhiteFm => "white",
            NoiseType::FlickerFm => "flicker",
            NoiseType::RandomWalkFm => "rw",
        }
    }
}

/// Equivalent degrees of freedom of the overlapping Allan variance, SP 1065 Table 5
/// (formulas in the module docs), for `samples` = M frequency-like samples (N = M + 1
/// phase points) and averaging factor `m`, clamped to 1 ≤ d ≤ M − 2m + 1.
pub fn edf(noise: NoiseType, samples: usize, m: usize) -> f64 {
    let n = (samples + 1) as f64;
    let mf = m as f64;
    let d = match noise {
        NoiseType::WhiteFm => {
            (3.0 * (n - 1.0) / (2.0 * mf) - 2.0 * (n - 2.0) / n) * 4.0 * mf * mf
                / (4.0 * mf * mf + 5.0)
        }
        NoiseType::FlickerFm if m == 1 => 2.0 * (n - 2.0).powi(2) / (2.3 * n - 4.9),
        NoiseType::FlickerFm => 5.0 * n * n / (4.0 * mf * (n + 3.0 * mf)),
        NoiseType::RandomWalkFm => {
            (n - 2.0) / mf * ((n - 1.0).powi(2) - 3.0 * mf * (n - 1.0) + 4.0 * mf * mf)
                / (n - 3.0).powi(2)
        }
    };
    let terms = (samples + 1).saturating_sub(2 * m).max(1) as f64;
    if d.is_finite() {
        d.clamp(1.0, terms)
    } else {
        terms
    }
}

/// Runs `f(i, &mut out[i])` for every i, on up to `available_parallelism` threads
/// (serially when `work` is small), each taking the next i not yet taken: items of unequal
/// cost (the Allan sums' blocks, fewer terms towards the record's end) keep every thread
/// busy to the end. Results never depend on the split.
fn par_for_each<T: Send>(out: &mut [T], work: usize, f: impl Fn(usize, &mut T) + Sync) {
    let threads = std::thread::available_parallelism()
        .map_or(1, |t| t.get())
        .min(out.len())
        .min(16);
    if threads <= 1 || work < 1 << 20 {
        for (i, o) in out.iter_mut().enumerate() {
            f(i, o);
        }
        return;
    }
    let items = std::sync::Mutex::new(out.iter_mut().enumerate());
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| loop {
                // The lock is held only to take the next item.
                let next = items.lock().expect("no thread panics").next();
                let Some((i, o)) = next else { break };
                f(i, o);
            });
        }
    });
}

/// Σ (v − c) over `v`, eight lanes.
fn lane_sum(v: &[f64], c: f64) -> f64 {
    let mut acc = [0.0f64; 8];
    let (body, tail) = v.split_at(v.len() - v.len() % 8);
    for x in body.chunks_exact(8) {
        for l in 0..8 {
            acc[l] += x[l] - c;
        }
    }
    let t: f64 = tail.iter().map(|x| x - c).sum();
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7])) + t
}

/// Compensated (Kahan) sum of `v`, as (sum, low-order correction).
fn kahan(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut s, mut c) = (0.0f64, 0.0f64);
    for x in v {
        let t = x - c;
        let u = s + t;
        c = (u - s) - t;
        s = u;
    }
    (s, -c)
}

/// Samples per block of the cumulative sum.
const CS_BLOCK: usize = 4096;

/// Mean-removed cumulative sum S₀ = 0, S_k = Σ_{i<k} (y_i − ȳ), k = 0 … M.
///
/// Blocked: block sums of (y − ȳ) are prefix-summed with compensation into (hi, lo)
/// bases, and inside a block S_k = hi + (lo + p_k) with p_k the block's own running sum,
/// which stays small. So S_k is within ≈ ε·(|S_k| + Σ_block |y − ȳ|) of exact, as good as
/// a compensated serial sum, and the blocks run in parallel with results that do not
/// depend on the thread count.
pub fn cumulative_sum(y: &[f64]) -> Vec<f64> {
    cumulative_sum_checked(y, false).expect("not checked, never refused")
}

/// [`cumulative_sum`], refusing samples not all finite where `check` (the first one named,
/// as [`AllanError::NotFinite`]), the check made in the sum's own first pass.
fn cumulative_sum_checked(y: &[f64], check: bool) -> Result<Vec<f64>, AllanError> {
    let n = y.len();
    let blocks: Vec<&[f64]> = y.chunks(CS_BLOCK).collect();
    let (mean, bases) = cs_bases(&blocks, n, check)?;
    let mut out = vec![0.0; n + 1];
    let mut pieces: Vec<&mut [f64]> = out[1..].chunks_mut(CS_BLOCK).collect();
    par_for_each(&mut pieces, n, |i, piece| {
        let (hi, lo) = bases[i];
        let mut p = 0.0;
        for (o, &v) in piece.iter_mut().zip(blocks[i]) {
            p += v - mean;
            *o = hi + (lo + p);
        }
    });
    Ok(out)
}

/// The mean ȳ and each block's compensated base (hi, lo) of [`cumulative_sum`]. Where
/// `check`, samples not all finite are refused: a block whose sum is finite holds none
/// that is not, so only a block whose sum is not is searched (a sum of finite values
/// that overflows is not refused).
fn cs_bases(
    blocks: &[&[f64]],
    n: usize,
    check: bool,
) -> Result<(f64, Vec<(f64, f64)>), AllanError> {
    let mut raw = vec![0.0; blocks.len()];
    par_for_each(&mut raw, n, |i, o| *o = lane_sum(blocks[i], 0.0));
    if check {
        for (b, _) in raw.iter().enumerate().filter(|(_, r)| !r.is_finite()) {
            if let Some(k) = blocks[b].iter().position(|v| !v.is_finite()) {
                return Err(AllanError::NotFinite {
                    index: b * CS_BLOCK + k,
                    value: blocks[b][k],
                });
            }
        }
    }
    let mean = {
        let (hi, lo) = kahan(raw.iter().copied());
        (hi + lo) / n.max(1) as f64
    };
    let mut centred = vec![0.0; blocks.len()];
    par_for_each(&mut centred, n, |i, o| *o = lane_sum(blocks[i], mean));
    let mut bases = Vec::with_capacity(blocks.len());
    let (mut s, mut c) = (0.0f64, 0.0f64);
    for &b in &centred {
        bases.push((s, -c));
        let t = b - c;
        let u = s + t;
        c = (u - s) - t;
        s = u;
    }
    Ok((mean, bases))
}

/// [`cumulative_sum`] computed over the samples' own buffer: on return `y` holds
/// S₀ … S_M (length M + 1) and no longer the samples. Bit-identical to
/// [`cumulative_sum`] (the same operations in the same order), without a second
/// M-sample buffer.
pub fn cumulative_sum_in_place(y: &mut Vec<f64>) {
    cumulative_sum_in_place_checked(y, false).expect("not checked, never refused");
}

/// [`cumulative_sum_in_place`], refusing samples not all finite where `check` (as
/// [`cumulative_sum_checked`]; `y` is left as it was then).
fn cumulative_sum_in_place_checked(y: &mut Vec<f64>, check: bool) -> Result<(), AllanError> {
    let n = y.len();
    let (mean, bases) = {
        let blocks: Vec<&[f64]> = y.chunks(CS_BLOCK).collect();
        cs_bases(&blocks, n, check)?
    };
    // Block i reads y[iB .. iB+B) and writes S at [iB+1 ..= iB+B]: each value is read
    // before its slot is written, and the one slot shared with the next block (its first
    // sample) is saved beforehand.
    let firsts: Vec<f64> = y.iter().step_by(CS_BLOCK).copied().collect();
    y.reserve_exact(1);
    y.push(0.0);
    y[0] = 0.0;
    let mut pieces: Vec<&mut [f64]> = y[1..].chunks_mut(CS_BLOCK).collect();
    par_for_each(&mut pieces, n, |i, piece| {
        let (hi, lo) = bases[i];
        let mut p = 0.0;
        let mut v = firsts[i];
        let last = piece.len() - 1;
        for (j, o) in piece.iter_mut().enumerate() {
            // *o holds sample iB + j + 1 (the next one) until written, except the last slot
            // of the record's final piece, which is the pushed placeholder.
            let next = if j < last { *o } else { 0.0 };
            p += v - mean;
            *o = hi + (lo + p);
            v = next;
        }
    });
    Ok(())
}

/// Terms per summation block; blocks are summed in order, so results do not depend on
/// the number of threads.
const BLOCK: usize = 1 << 16;
/// Terms per tile: every τ is summed over one tile before the next, so the tile of S
/// (and its shifted copies, shared between octaves: S[k+2m] for m is S[k+m'] for m' = 2m)
/// stays in cache.
const TILE: usize = 2048;

/// Σ (S\[k+2m\] − 2S\[k+m\] + S\[k\])² over k = start … start+len−1, in eight lanes (the lanes
/// fix the order of every operation, so the result does not depend on the CPU).
fn block_sum(s: &[f64], m: usize, start: usize, len: usize) -> f64 {
    let a = &s[start..start + len];
    let b = &s[start + m..start + m + len];
    let c = &s[start + 2 * m..start + 2 * m + len];
    second_differences_squared(a, b, c)
}

/// [`second_differences_squared`] in AVX2 registers, lanes 0–3 and 4–7 each in one: the
/// same operations on the same operands, the same bits.
///
/// # Safety
/// The CPU must have AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn second_differences_squared_avx2(a: &[f64], b: &[f64], c: &[f64]) -> f64 {
    use std::arch::x86_64::*;
    let len = a.len();
    let (b, c) = (&b[..len], &c[..len]);
    let body = len - len % 8;
    let mut lo = _mm256_setzero_pd();
    let mut hi = _mm256_setzero_pd();
    let term = |at: usize| {
        // SAFETY: at + 4 ≤ body ≤ len, the length of each slice (read unaligned).
        let (x, y, z) = unsafe {
            (
                _mm256_loadu_pd(a.as_ptr().add(at)),
                _mm256_loadu_pd(b.as_ptr().add(at)),
                _mm256_loadu_pd(c.as_ptr().add(at)),
            )
        };
        let d = _mm256_add_pd(_mm256_sub_pd(z, _mm256_add_pd(y, y)), x);
        _mm256_mul_pd(d, d)
    };
    let mut i = 0;
    while i < body {
        lo = _mm256_add_pd(lo, term(i));
        hi = _mm256_add_pd(hi, term(i + 4));
        i += 8;
    }
    let mut l = [0.0f64; 4];
    // SAFETY: `l` holds four f64 (written unaligned).
    unsafe { _mm256_storeu_pd(l.as_mut_ptr(), _mm256_add_pd(lo, hi)) };
    let mut tail = 0.0;
    for k in body..len {
        let d = (c[k] - (b[k] + b[k])) + a[k];
        tail += d * d;
    }
    ((l[0] + l[2]) + (l[1] + l[3])) + tail
}

/// Σ ((c_k − 2b_k) + a_k)² over k (the slices of one length), in eight lanes whose order of
/// operations is fixed: [`block_sum`]'s terms, and [`StridedReplicate`]'s.
#[inline(always)]
fn second_differences_squared(a: &[f64], b: &[f64], c: &[f64]) -> f64 {
    let len = a.len();
    let (b, c) = (&b[..len], &c[..len]);
    let mut lo = [0.0f64; 4];
    let mut hi = [0.0f64; 4];
    let body = len - len % 8;
    for ((x, y), z) in a[..body]
        .chunks_exact(8)
        .zip(b[..body].chunks_exact(8))
        .zip(c[..body].chunks_exact(8))
    {
        let x: &[f64; 8] = x.try_into().expect("8");
        let y: &[f64; 8] = y.try_into().expect("8");
        let z: &[f64; 8] = z.try_into().expect("8");
        for l in 0..4 {
            let d = (z[l] - (y[l] + y[l])) + x[l];
            lo[l] += d * d;
        }
        for l in 0..4 {
            let d = (z[l + 4] - (y[l + 4] + y[l + 4])) + x[l + 4];
            hi[l] += d * d;
        }
    }
    let mut tail = 0.0;
    for ((x, y), z) in a[body..].iter().zip(&b[body..]).zip(&c[body..]) {
        let d = (z - (y + y)) + x;
        tail += d * d;
    }
    let l = [lo[0] + hi[0], lo[1] + hi[1], lo[2] + hi[2], lo[3] + hi[3]];
    ((l[0] + l[2]) + (l[1] + l[3])) + tail
}

/// Factors that are multiples of this many samples are summed by residue windows
/// ([`far_sums`]).
const RESIDUE_COLUMN: usize = 1 << 17;
/// Residues per window of [`far_sums`] (at most [`TILE`]).
const RESIDUE_WINDOW: usize = 512;
const _: () = assert!(RESIDUE_WINDOW <= TILE && RESIDUE_COLUMN.is_multiple_of(RESIDUE_WINDOW));

/// Σ_k (S\[k+2m\] − 2S\[k+m\] + S\[k\])² for each factor m of `far` (sorted, each a
/// multiple of C = [`RESIDUE_COLUMN`]), k = 0 … len − 2m − 1.
///
/// Written k = h·C + o, the three values of a term share the residue o (m is a multiple of
/// C), and differ in h by m/C. So the sums are taken one window of residues [o₀, o₀ + W)
/// at a time, over every h and every far factor: the window's pieces of S, H = len/C of
/// W values each (H·W·8 bytes, 3 MB for 10⁸ samples), are read from memory once and
/// stay in cache for all the factors. Summed τ by τ over k instead, each such factor
/// streamed its two far copies of S from memory (they are too far apart to stay in
/// cache): two passes over S per factor. Windows are independent (split over threads)
/// and added in order, so results do not depend on the thread count.
fn far_sums(s: &[f64], far: &[(usize, usize)]) -> Vec<f64> {
    let len = s.len();
    let windows = RESIDUE_COLUMN / RESIDUE_WINDOW;
    let mut partial = vec![vec![0.0; far.len()]; windows];
    let Some(&(_, m_min)) = far.first() else {
        return Vec::new();
    };
    let work = far.iter().map(|&(_, m)| len - 2 * m).sum();
    par_for_each(&mut partial, work, |w, row| {
        // The window's piece at each h: one tile (W ≤ TILE) of every far factor's terms.
        let mut k0 = w * RESIDUE_WINDOW;
        while k0 < len - 2 * m_min {
            tile_block(s, far, k0, k0 + RESIDUE_WINDOW, row);
            k0 += RESIDUE_COLUMN;
        }
    });
    (0..far.len())
        .map(|fi| partial.iter().map(|row| row[fi]).sum())
        .collect()
}

/// Overlapping Allan variances at several averaging factors from one cumulative sum `s`
/// (length M + 1, from [`cumulative_sum`]): (σ̂², n = M − 2m + 1) per factor, `None`
/// where m = 0 or m > M/2. One pass over `s` in cache-sized tiles serves every m below
/// C = 2¹⁷ samples; the multiples of C, whose copies of S lie too far apart for the
/// cache, are summed by residue windows: k = h·C + o, a term's three values share the
/// residue o, so one window of residues serves every such factor from cache.
pub fn oavar_many(s: &[f64], factors: &[usize]) -> Vec<Option<(f64, usize)>> {
    let len = s.len();
    let mut valid: Vec<(usize, usize)> = factors
        .iter()
        .enumerate()
        .filter(|&(_, &m)| m > 0 && len > 2 * m)
        .map(|(i, &m)| (i, m))
        .collect();
    valid.sort_by_key(|&(_, m)| m);
    let mut result = vec![None; factors.len()];
    let (far, near): (Vec<_>, Vec<_>) = valid
        .into_iter()
        .partition(|&(_, m)| m % RESIDUE_COLUMN == 0);
    for (list, sums) in [(&far, far_sums(s, &far)), (&near, tile_sums(s, &near))] {
        for (&(i, m), sum) in list.iter().zip(sums) {
            let n = len - 2 * m;
            let mf = m as f64;
            result[i] = Some((sum / (2.0 * mf * mf * n as f64), n));
        }
    }
    result
}

/// Terms `b0 .. b1` of every factor of `valid` (sorted) that has them, tile by tile, added
/// into `row`: a block of [`tile_sums`], or a window's piece of [`far_sums`].
#[inline(always)]
fn tile_block(s: &[f64], valid: &[(usize, usize)], b0: usize, b1: usize, row: &mut [f64]) {
    let len = s.len();
    let mut t0 = b0;
    while t0 < b1 {
        let t1 = (t0 + TILE).min(b1);
        for (vi, &(_, m)) in valid.iter().enumerate() {
            let n = len - 2 * m;
            if t0 >= n {
                break; // larger m have fewer terms still
            }
            row[vi] += block_sum(s, m, t0, t1.min(n) - t0);
        }
        t0 = t1;
    }
}

/// Σ_k (S\[k+2m\] − 2S\[k+m\] + S\[k\])² for each factor m of `valid` (sorted), k = 0 …
/// len − 2m − 1: in blocks of [`BLOCK`] terms (split over threads, added in order), each
/// tile of [`TILE`] terms summed at every m before the next, so that the tile of S and
/// its shifted copies (shared between octaves: S\[k+2m\] for m is S\[k+m′\] for m′ = 2m)
/// stay in cache.
fn tile_sums(s: &[f64], valid: &[(usize, usize)]) -> Vec<f64> {
    let len = s.len();
    let Some(&(_, m_min)) = valid.first() else {
        return Vec::new();
    };
    let max_terms = len - 2 * m_min;
    let blocks = max_terms.div_ceil(BLOCK);
    let mut partial: Vec<Vec<f64>> = vec![vec![0.0; valid.len()]; blocks];
    let work = max_terms.saturating_mul(valid.len());
    par_for_each(&mut partial, work, |bi, row| {
        let b0 = bi * BLOCK;
        let b1 = (b0 + BLOCK).min(max_terms);
        tile_block(s, valid, b0, b1, row)
    });
    (0..valid.len())
        .map(|vi| partial.iter().map(|row| row[vi]).sum())
        .collect()
}

/// Overlapping Allan variance at one averaging factor `m` (see [`oavar_many`]).
pub fn oavar_from_cumsum(s: &[f64], m: usize) -> Option<(f64, usize)> {
    oavar_many(s, &[m])[0]
}

/// Octave averaging factors m = 1, 2, 4, … ≤ M/2 for `samples` = M.
pub fn octave_factors(samples: usize) -> Vec<usize> {
    std::iter::successors(Some(1usize), |m| m.checked_mul(2))
        .take_while(|&m| 2 * m <= samples)
        .collect()
}

/// Averaging factors m = τ·f_s for requested τ (s); each τ must be a whole number of
/// sample intervals (to 1 part in 10⁶) and at most T/2.
pub fn factors_for_taus(
    taus_s: &[f64],
    rate_hz: f64,
    samples: usize,
) -> Result<Vec<usize>, AllanError> {
    check_rate(rate_hz)?;
    if taus_s.is_empty() {
        return Err(AllanError::NoTaus);
    }
    let tau0 = 1.0 / rate_hz;
    taus_s
        .iter()
        .map(|&tau| {
            let x = tau * rate_hz;
            if !x.is_finite() || x < 1.0 - 1e-6 {
                return Err(AllanError::TauTooShort {
                    tau_s: tau,
                    tau0_s: tau0,
                });
            }
            let m = x.round();
            if (x - m).abs() > 1e-6 * x {
                return Err(AllanError::TauNotMultiple {
                    tau_s: tau,
                    tau0_s: tau0,
                    below_s: x.floor() / rate_hz,
                    above_s: x.ceil() / rate_hz,
                });
            }
            if 2.0 * m > samples as f64 {
                return Err(AllanError::TauTooLong {
                    tau_s: tau,
                    max_s: (samples / 2) as f64 / rate_hz,
                    samples,
                    rate_hz,
                });
            }
            Ok(m as usize)
        })
        .collect()
}

fn check_rate(rate_hz: f64) -> Result<(), AllanError> {
    let (lo, hi) = crate::io::recording::RATE_RANGE_HZ;
    if (lo..=hi).contains(&rate_hz) {
        Ok(())
    } else {
        Err(AllanError::Rate(rate_hz))
    }
}

/// Overlapping ADEV at averaging factors `factors`: (m, τ s, σ̂ in the unit of `y`, n).
pub fn overlapping_adev(
    y: &[f64],
    rate_hz: f64,
    factors: &[usize],
) -> Result<Vec<(usize, f64, f64, usize)>, AllanError> {
    check_rate(rate_hz)?;
    check_samples(y)?;
    let s = cumulative_sum_checked(y, true)?;
    adev_from_cumsum(&s, rate_hz, factors)
}

/// [`overlapping_adev`] of samples given by value: the cumulative sum replaces them in
/// their own buffer ([`cumulative_sum_in_place`]), so the record is held once.
/// Bit-identical to [`overlapping_adev`].
pub fn overlapping_adev_owned(
    y: Vec<f64>,
    rate_hz: f64,
    factors: &[usize],
) -> Result<Vec<(usize, f64, f64, usize)>, AllanError> {
    check_rate(rate_hz)?;
    check_samples(&y)?;
    adev_owned_checked(y, rate_hz, factors)
}

/// [`overlapping_adev_owned`] of samples whose rate and number are checked (their
/// values are checked by the cumulative sum).
fn adev_owned_checked(
    mut y: Vec<f64>,
    rate_hz: f64,
    factors: &[usize],
) -> Result<Vec<(usize, f64, f64, usize)>, AllanError> {
    cumulative_sum_in_place_checked(&mut y, true)?;
    adev_from_cumsum(&y, rate_hz, factors)
}

/// ADEV points from a cumulative sum `s` of M + 1 values (see [`overlapping_adev`]).
fn adev_from_cumsum(
    s: &[f64],
    rate_hz: f64,
    factors: &[usize],
) -> Result<Vec<(usize, f64, f64, usize)>, AllanError> {
    let samples = s.len() - 1;
    let vars = oavar_many(s, factors);
    factors
        .iter()
        .zip(vars)
        .map(|(&m, v)| {
            let (var, n) = v.ok_or_else(|| {
                if m == 0 {
                    AllanError::TauTooShort {
                        tau_s: 0.0,
                        tau0_s: 1.0 / rate_hz,
                    }
                } else {
                    AllanError::TauTooLong {
                        tau_s: m as f64 / rate_hz,
                        max_s: (samples / 2) as f64 / rate_hz,
                        samples,
                        rate_hz,
                    }
                }
            })?;
            Ok((m, m as f64 / rate_hz, var.sqrt(), n))
        })
        .collect()
}

/// Refuses fewer than two samples. That every sample is finite is checked by the
/// cumulative sum's first pass ([`cs_bases`]).
fn check_samples(y: &[f64]) -> Result<(), AllanError> {
    if y.len() < 2 {
        return Err(AllanError::TooFew(y.len()));
    }
    Ok(())
}

/// One point of an Allan deviation plot.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct AdevPoint {
    /// Averaging factor m (τ = m/f_s).
    pub m: usize,
    /// Averaging time τ, s.
    pub tau_s: f64,
    /// Overlapping ADEV σ̂(τ), unit of the samples.
    pub adev: f64,
    /// Lower end of the confidence interval, unit of the samples.
    pub ci_low: f64,
    /// Upper end of the confidence interval, unit of the samples.
    pub ci_high: f64,
    /// Number of terms n = M − 2m + 1.
    pub terms: usize,
    /// Equivalent degrees of freedom used for the interval.
    pub edf: f64,
    /// Noise type the EDF assumed.
    pub noise: NoiseType,
}

/// One term of the fitted noise model.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Component {
    /// Fitted value (ν in m/s²/√Hz, F in m/s², K in m/s^2.5 for samples in m/s²); 0 if the
    /// non-negative fit set it to zero.
    pub value: f64,
    /// Standard error from the fit's covariance (NaN where not defined, e.g. value 0).
    pub std_error: f64,
    /// Fitted value ≥ 2 standard errors of its square (the coefficient fitted).
    pub resolved: bool,
    /// Upper bound, value + 2 standard errors of the fitted square (∞ if the τ range
    /// cannot constrain it at all).
    pub upper_bound: f64,
    /// Identified, or why not ([`fit_noise_with`]); `resolved` is `status == Identified`.
    pub status: TermStatus,
}

/// The fit σ²(τ) = ν²/(2τ) + F² + K²τ/3, with a low-pass's tail c₃/τ² beside it where one
/// shapes the record (see the module docs).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct NoiseFit {
    /// White noise, one-sided density ν.
    pub white: Component,
    /// Bias-instability floor F = 0.6643·B (the flat ADEV).
    pub floor: Component,
    /// Acceleration random walk K.
    pub random_walk: Component,
    /// Weighted sum of squared residuals Σ w·(σ̂² − σ²_model)².
    pub chi2: f64,
    /// Points used (τ with σ̂ > 0 in the fit range).
    pub points: usize,
    /// The τ range fitted, s (shortest, longest).
    pub tau_range_s: (f64, f64),
    /// Short-τ points left out because a low-pass shapes them beyond its tail's c₃/τ² form
    /// (see [`NoiseFit::low_pass_term`]): 0 for a record sampled no faster than its
    /// bandwidth, and possibly 0 also where the tail is fitted over every τ.
    pub excluded_short: usize,
    /// σ̂(τ₀) over the fitted white line ν/√(2τ₀) at the shortest τ = 1/f_s: ≈ 1 for
    /// white noise sampled without a filter, well below 1 when a low-pass shapes the
    /// record (it is sampled faster than its bandwidth). NaN if τ₀ is not among the points
    /// or ν = 0.
    pub tau0_white_ratio: f64,
    /// The low-pass term c₃ of σ²(τ) = ν²/(2τ) + F² + K²τ/3 + c₃/τ², in (the samples'
    /// unit)²·s², fitted where a low-pass shapes the short τ (0 otherwise; not part of
    /// [`NoiseFit::adev`], which is the noise alone). Beyond a few time constants a
    /// low-pass's ADEV lies below the white line by a variance ν²/(2τ)·(3T_f/(2τ)) for a
    /// first-order filter of time constant T_f (the Gauss–Markov form of
    /// [`crate::signal::noise::gm_avar`] at τ ≫ T_f), so c₃ ≈ −3T_f·ν²/4 < 0 for a record
    /// sampled at Δt ≪ T_f (smaller in magnitude when it is not): fitted as
    /// white noise instead, it would read ν low. Poorly determined itself (its τ are where
    /// the deficit is small); it is there to keep the deficit out of ν.
    pub low_pass_term: f64,
    /// Bootstrap replicates behind the standard errors (0: EDF-weighted covariance).
    pub replicates: usize,
}

impl NoiseFit {
    /// Model ADEV at τ (s): √(ν²/(2τ) + F² + K²τ/3).
    pub fn adev(&self, tau_s: f64) -> f64 {
        self.parts(tau_s).iter().sum::<f64>().sqrt()
    }
    /// The three variance terms at τ: (ν²/(2τ), F², K²τ/3).
    pub fn parts(&self, tau_s: f64) -> [f64; 3] {
        [
            self.white.value.powi(2) / (2.0 * tau_s),
            self.floor.value.powi(2),
            self.random_walk.value.powi(2) * tau_s / 3.0,
        ]
    }
    /// The dominant noise type at τ.
    pub fn dominant(&self, tau_s: f64) -> NoiseType {
        let p = self.parts(tau_s);
        if p[2] > p[0] && p[2] > p[1] {
            NoiseType::RandomWalkFm
        } else if p[1] > p[0] {
            NoiseType::FlickerFm
        } else {
            NoiseType::WhiteFm
        }
    }
    /// Two-sided white-noise value N = σ(τ = 1 s) of the white term alone = ν/√2
    /// (Kalibr / IEEE habit; **not** the datasheet density).
    pub fn adev_at_1s_two_sided(&self) -> f64 {
        self.white.value / std::f64::consts::SQRT_2
    }
    /// IEEE Std 952 flicker coefficient B = F / 0.6643.
    pub fn flicker_b(&self) -> f64 {
        self.floor.value / FLICKER_FLOOR_PER_B
    }
}

/// The result of [`analyse`].
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Analysis {
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Samples analysed.
    pub samples: usize,
    /// Confidence of the intervals.
    pub confidence: f64,
    /// One point per τ, in the order asked.
    pub points: Vec<AdevPoint>,
    /// The noise fit; `None` if no τ had σ̂ > 0 (a constant record).
    pub fit: Option<NoiseFit>,
}

/// Overlapping ADEV at `factors` (None → [`octave_factors`]), intervals at `confidence`,
/// and the noise fit ([`fit_noise_with`], default [`FitOptions`]).
pub fn analyse(
    y: &[f64],
    rate_hz: f64,
    factors: Option<&[usize]>,
    confidence: f64,
) -> Result<Analysis, AllanError> {
    analyse_with(y, rate_hz, factors, confidence, &FitOptions::default())
}

/// [`analyse`] with the fit's options.
pub fn analyse_with(
    y: &[f64],
    rate_hz: f64,
    factors: Option<&[usize]>,
    confidence: f64,
    options: &FitOptions,
) -> Result<Analysis, AllanError> {
    check_confidence(confidence)?;
    check_samples(y)?;
    // The values' check (in the cumulative sum's first pass) before the factors' and the
    // rate's, the order of the errors since the first release.
    let s = cumulative_sum_checked(y, true)?;
    let factors = analysis_factors(factors, y.len())?;
    check_rate(rate_hz)?;
    let est = adev_from_cumsum(&s, rate_hz, &factors)?;
    finish_analysis(y.len(), rate_hz, &est, confidence, options)
}

/// [`analyse_with`] of samples given by value: the cumulative sum is computed in their
/// buffer ([`overlapping_adev_owned`]), so a record of M samples needs 8·M bytes, not
/// twice that. Bit-identical to [`analyse_with`].
pub fn analyse_owned(
    mut y: Vec<f64>,
    rate_hz: f64,
    factors: Option<&[usize]>,
    confidence: f64,
    options: &FitOptions,
) -> Result<Analysis, AllanError> {
    check_confidence(confidence)?;
    check_samples(&y)?;
    let samples = y.len();
    // As [`analyse_with`]: the values' check first.
    cumulative_sum_in_place_checked(&mut y, true)?;
    let factors = analysis_factors(factors, samples)?;
    check_rate(rate_hz)?;
    let est = adev_from_cumsum(&y, rate_hz, &factors)?;
    finish_analysis(samples, rate_hz, &est, confidence, options)
}

fn check_confidence(confidence: f64) -> Result<(), AllanError> {
    if confidence > 0.0 && confidence < 1.0 {
        Ok(())
    } else {
        Err(AllanError::Confidence(confidence))
    }
}

/// The factors to analyse (None → octaves).
fn analysis_factors(factors: Option<&[usize]>, samples: usize) -> Result<Vec<usize>, AllanError> {
    match factors {
        Some([]) => Err(AllanError::NoTaus),
        Some(f) => Ok(f.to_vec()),
        None => Ok(octave_factors(samples)),
    }
}

/// Fit, EDF and confidence intervals of the ADEV points `est` of a `samples`-long record.
fn finish_analysis(
    samples: usize,
    rate_hz: f64,
    est: &[(usize, f64, f64, usize)],
    confidence: f64,
    options: &FitOptions,
) -> Result<Analysis, AllanError> {
    let fit = fit_noise_samples(samples, rate_hz, est, options);
    let lo_q = (1.0 - confidence) / 2.0;
    let hi_q = (1.0 + confidence) / 2.0;
    let points = est
        .iter()
        .map(|&(m, tau_s, adev, terms)| {
            let noise = fit
                .as_ref()
                .map_or(NoiseType::WhiteFm, |f| f.dominant(tau_s));
            let d = edf(noise, samples, m);
            AdevPoint {
                m,
                tau_s,
                adev,
                ci_low: adev * (d / chi2_quantile(hi_q, d)).sqrt(),
                ci_high: adev * (d / chi2_quantile(lo_q, d)).sqrt(),
                terms,
                edf: d,
                noise,
            }
        })
        .collect();
    Ok(Analysis {
        rate_hz,
        samples,
        confidence,
        points,
        fit,
    })
}

/// Slope difference (data − model, in d ln σ/d ln τ) tolerated beyond 3 standard errors
/// where a term dominates: a fifth of the ½ that separates the claimed slopes −½, 0, +½,
/// so a small unmodelled shape (a filter's 1/τ² tail) passes and a term of the wrong
/// slope does not.
pub const SLOPE_MARGIN: f64 = 0.1;

/// How far (in standard errors of the difference: the point's and the longer τ's fit's
/// prediction there, from that fit's covariance) a short-τ σ̂² must lie below that fit to be
/// dropped as low-pass-shaped ([`fit_noise_with`]): 2, one-sided — an unfiltered record
/// loses its shortest τ by chance at most 2.3 % of the time (a little precision), while a
/// filter's deficit left in the range would bias ν.
pub const LOW_PASS_Z: f64 = 2.0;

/// Default number of parametric-bootstrap replicates behind the fit's standard errors.
pub const DEFAULT_REPLICATES: usize = 40;

/// Largest number of samples simulated by the bootstrap over all its replicates; a longer
/// record gets fewer replicates (never fewer than [`MIN_REPLICATES`]).
const BOOTSTRAP_BUDGET: usize = 1 << 30;
/// Fewest replicates when the budget would allow fewer.
const MIN_REPLICATES: usize = 10;

/// The most samples [`fit_noise_with`]'s bootstrap simulates for a column of `samples`
/// samples with `replicates` asked for: replicates × samples, capped near 2³⁰ (never
/// fewer than 10 replicates). What a caller can quote before a long fit.
pub fn bootstrap_samples(samples: usize, replicates: usize) -> usize {
    if replicates == 0 || samples == 0 {
        return 0;
    }
    replicates
        .min((BOOTSTRAP_BUDGET / samples).max(MIN_REPLICATES))
        .saturating_mul(samples)
}

/// Options of [`fit_noise_with`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitOptions {
    /// Parametric-bootstrap replicates for the standard errors (0: the EDF-weighted
    /// least-squares covariance, which treats the overlapping points as independent and
    /// understates the errors).
    pub replicates: usize,
    /// Seed of the bootstrap's own streams (the analysis is reproducible).
    pub seed: u64,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            replicates: DEFAULT_REPLICATES,
            seed: 0x000A_11A4_B007,
        }
    }
}

/// Why a fitted term is or is not reported as identified.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[non_exhaustive]
pub enum TermStatus {
    /// Resolved (coefficient ≥ 2 standard errors), dominant somewhere in the range and
    /// the data's local slope there agrees with the model's.
    Identified,
    /// The fit put the coefficient at 0.
    Zero,
    /// Coefficient below 2 standard errors.
    Unresolved,
    /// The term dominates the model at no τ of the fit range: its slope is never seen.
    NeverDominant,
    /// Where the term dominates, the data's log-log slope differs from the model's by
    /// more than 3 standard errors.
    SlopeMismatch {
        /// Data slope d ln σ̂ / d ln τ over the τ where the term dominates.
        data: f64,
        /// Model slope over the same τ.
        model: f64,
    },
}

/// The weighted NNLS fit on a fixed set of points: coefficients (ν², F², K²), model
/// variances, weights.
struct RawFit {
    c: [f64; 3],
    /// The low-pass term's coefficient (0 when not fitted), (the samples' unit)²·s².
    deficit: f64,
    model: Vec<f64>,
    weights: Vec<f64>,
}

fn basis(tau: f64) -> [f64; 3] {
    [1.0 / (2.0 * tau), 1.0, tau / 3.0]
}

/// [`basis`] and the low-pass term's 1/τ² (see [`NoiseFit::low_pass_term`]).
fn basis4(tau: f64) -> [f64; 4] {
    let [a, b, c] = basis(tau);
    [a, b, c, 1.0 / (tau * tau)]
}

/// EDF-weighted NNLS of σ̂² on (m, τ, σ̂²), iterated three times (module docs).
fn raw_fit(pts: &[(usize, f64, f64)], samples: usize) -> RawFit {
    raw_fit_with(pts, samples, false)
}

/// [`raw_fit`], with the low-pass term c₃/τ² (of either sign) fitted beside the noise
/// terms when `deficit` is set.
fn raw_fit_with(pts: &[(usize, f64, f64)], samples: usize, deficit: bool) -> RawFit {
    let rows: Vec<[f64; 4]> = pts.iter().map(|p| basis4(p.1)).collect();
    let var: Vec<f64> = pts.iter().map(|p| p.2).collect();
    let mut model = var.clone();
    let mut noise = vec![NoiseType::WhiteFm; pts.len()];
    let mut c = [0.0; 3];
    let mut d = 0.0;
    let mut weights = vec![0.0; pts.len()];
    for _ in 0..3 {
        for i in 0..pts.len() {
            let e = edf(noise[i], samples, pts[i].0);
            let mv = if model[i] > 0.0 { model[i] } else { var[i] };
            weights[i] = e / (2.0 * mv * mv);
        }
        (c, d) = nnls3(&rows, &var, &weights, deficit);
        for i in 0..pts.len() {
            let r = rows[i];
            let terms = [c[0] * r[0], c[1] * r[1], c[2] * r[2]];
            model[i] = model_of(&[c[0], c[1], c[2], d], &r);
            noise[i] = dominant_of(terms);
        }
    }
    RawFit {
        c,
        deficit: d,
        model,
        weights,
    }
}

fn dominant_of(terms: [f64; 3]) -> NoiseType {
    if terms[2] > terms[0] && terms[2] > terms[1] {
        NoiseType::RandomWalkFm
    } else if terms[1] > terms[0] {
        NoiseType::FlickerFm
    } else {
        NoiseType::WhiteFm
    }
}

/// First point of the fit range: the short-τ points shaped by a low-pass are dropped one
/// by one, from the shortest, while the fit of the longer τ predicts the point's σ̂²
/// more than [`LOW_PASS_Z`] standard errors of their difference above the estimate: a
/// low-pass leaves the ADEV below the τ^−½ line by a variance fraction that halves each
/// octave, so the dropped points are those whose deficit the record resolves. The
/// difference's variance is the point's, (σ²_model)²·2/d with d its EDF, plus the
/// prediction's, rᵀ·C·r from the fit's covariance C ([`prediction_variance`]): a fit of a
/// few long, noisy τ extrapolated to a short one is uncertain there, and a dip of those τ
/// must not pass for a low-pass. At least four points stay.
fn low_pass_start(pts: &[(usize, f64, f64)], samples: usize) -> usize {
    let n = pts.len();
    let mut i0 = 0;
    while n - i0 > 4 {
        let rest = &pts[i0 + 1..];
        let g = raw_fit(rest, samples);
        let r = basis4(pts[i0].1);
        let terms = [g.c[0] * r[0], g.c[1] * r[1], g.c[2] * r[2]];
        let pred: f64 = terms.iter().sum();
        let d = edf(dominant_of(terms), samples, pts[i0].0);
        if pred.is_nan() || pred <= 0.0 {
            break;
        }
        let sd = (pred * pred * 2.0 / d + prediction_variance(rest, &g, &r, false)).sqrt();
        if pts[i0].2 >= pred - LOW_PASS_Z * sd {
            break;
        }
        i0 += 1;
    }
    i0
}

/// The variance of a fit's prediction of σ² at a τ of basis row `r` ([`basis4`]): rᵀ·C·r,
/// C the EDF-weighted covariance of the fitted coefficients (those above 0, and the
/// low-pass term's with `deficit`) over the points `pts` it was fitted to; infinite where
/// the covariance is singular (too few points for the coefficients), so that such a
/// prediction decides nothing. Approximate both ways: it treats the overlapping τ as
/// independent (understating the spread), and the test that adds it to the point's own
/// variance leaves out their covariance with the point's neighbour, which the prediction
/// leans on (overstating the difference's spread). It also takes the NNLS support as
/// given, so a fit that set the floor and walk to 0 predicts with less spread than one
/// that kept them.
fn prediction_variance(pts: &[(usize, f64, f64)], f: &RawFit, r: &[f64; 4], deficit: bool) -> f64 {
    let mut cols: Vec<usize> = (0..3).filter(|&j| f.c[j] > 0.0).collect();
    if deficit {
        cols.push(3);
    }
    let rows: Vec<[f64; 4]> = pts.iter().map(|p| basis4(p.1)).collect();
    match covariance(&rows, &f.weights, &cols) {
        Some(c) => {
            let v: f64 = (0..cols.len())
                .flat_map(|a| (0..cols.len()).map(move |b| (a, b)))
                .map(|(a, b)| r[cols[a]] * c[(a, b)] * r[cols[b]])
                .sum();
            if v.is_finite() {
                v.max(0.0)
            } else {
                f64::INFINITY
            }
        }
        None if cols.is_empty() => 0.0,
        None => f64::INFINITY,
    }
}

/// First point of the fit range once a low-pass is known to shape the record
/// ([`low_pass_start`] excluded some τ): from the shortest, each point is dropped while the
/// fit of the longer τ *with* the low-pass term c₃/τ² ([`NoiseFit::low_pass_term`]) misses
/// its σ̂² by more than [`LOW_PASS_Z`] standard errors of their difference (the point's
/// and the prediction's, as in [`low_pass_start`]), either way, or predicts no positive
/// variance there. The kept points are those where the record cannot tell the low-pass's
/// deficit from its leading 1/τ² form (at a few time constants the exact deficit is
/// smaller). At least five points stay (four coefficients).
fn low_pass_start_modelled(pts: &[(usize, f64, f64)], samples: usize) -> usize {
    let n = pts.len();
    let mut i0 = 0;
    while n - i0 > 5 {
        let rest = &pts[i0 + 1..];
        let g = raw_fit_with(rest, samples, true);
        let r = basis4(pts[i0].1);
        let terms = [g.c[0] * r[0], g.c[1] * r[1], g.c[2] * r[2]];
        let pred = model_of(&[g.c[0], g.c[1], g.c[2], g.deficit], &r);
        let d = edf(dominant_of(terms), samples, pts[i0].0);
        if pred > 0.0 {
            let sd = (pred * pred * 2.0 / d + prediction_variance(rest, &g, &r, true)).sqrt();
            if (pts[i0].2 - pred).abs() <= LOW_PASS_Z * sd {
                break;
            }
        }
        i0 += 1;
    }
    i0
}

/// Weighted NNLS fit of σ² = c₀/(2τ) + c₁ + c₂τ/3 to estimates (m, τ, σ̂, n) of a record
/// of `samples` samples, with EDF weights (module docs), on every point given and with
/// the EDF-weighted covariance as standard errors. `None` if no estimate is positive.
/// [`fit_noise_with`] adds the low-pass range, the slope checks and honest errors.
pub fn fit_noise(est: &[(usize, f64, f64, usize)], samples: usize) -> Option<NoiseFit> {
    let pts = positive(est);
    if pts.is_empty() {
        return None;
    }
    let f = raw_fit(&pts, samples);
    Some(assemble(&pts, samples, &f, None, 0, 0.0))
}

fn positive(est: &[(usize, f64, f64, usize)]) -> Vec<(usize, f64, f64)> {
    let mut pts: Vec<(usize, f64, f64)> = est
        .iter()
        .filter(|p| p.2 > 0.0 && p.2.is_finite())
        .map(|p| (p.0, p.1, p.2 * p.2))
        .collect();
    pts.sort_by_key(|p| p.0);
    pts
}

/// The noise fit of a record `y` sampled at `rate_hz` from its ADEV estimates `est`
/// (m, τ, σ̂, n):
///
/// 1. **Range.** Short-τ points shaped by a low-pass are found (see
///    [`NoiseFit::excluded_short`]): an output filter of time constant T_f leaves the ADEV
///    below the white line by a variance fraction ≈ 3T_f/(2τ), which biases ν low and
///    invents a floor if fitted as white noise. Where there are some, the fit takes the
///    low-pass's 1/τ² term beside the noise, and the range starts where that form holds
///    (`low_pass_start_modelled`).
/// 2. **Fit.** EDF-weighted NNLS on the remaining points (the low-pass term of either
///    sign).
/// 3. **Errors.** A parametric bootstrap: `replicates` records of the fitted model
///    (white ν, the floor F made as in [`crate::signal::noise::InstabilityDesign`], the
///    walk K) with the record's length, analysed on the same τ, give the spread of each
///    coefficient. This carries the correlation of the overlapping, neighbouring τ that
///    the weights ignore. Replicates are simulated block-averaged by r (a power of two
///    with r ≤ m_min/8 that divides every m), which changes the EDF of the shortest τ by
///    < 2 %; their number shrinks above 2³⁰ simulated samples (never below 10).
/// 4. **Identification.** A term is identified if its square is ≥ 2 standard errors,
///    it dominates the model at one τ of the range at least, and there (with one
///    neighbour each side) the data's local log-log slope agrees with the model's within
///    3 standard errors (σ(ln σ̂) = 1/√(2d) per point, d the EDF) plus [`SLOPE_MARGIN`];
///    else [`TermStatus`] says why.
pub fn fit_noise_with(
    y: &[f64],
    rate_hz: f64,
    est: &[(usize, f64, f64, usize)],
    options: &FitOptions,
) -> Option<NoiseFit> {
    fit_noise_samples(y.len(), rate_hz, est, options)
}

/// [`fit_noise_with`] given the record's length (the fit needs no sample values).
fn fit_noise_samples(
    samples: usize,
    rate_hz: f64,
    est: &[(usize, f64, f64, usize)],
    options: &FitOptions,
) -> Option<NoiseFit> {
    let all = positive(est);
    if all.is_empty() {
        return None;
    }
    let i0 = low_pass_start(&all, samples);
    // The modelled range needs more points than its four coefficients; with fewer, the
    // exclusion alone decides, as before the tail was modelled.
    let (i0, deficit) = if i0 > 0 && all.len() > 5 {
        (low_pass_start_modelled(&all, samples), true)
    } else {
        (i0, false)
    };
    let pts = &all[i0..];
    // Where a low-pass shaped the shortest τ, its deficit reaches into the kept ones too
    // (≈ 3T_f/(2τ) of the white variance: 1 % still at τ = 150·T_f); it is fitted there as
    // a term of its own rather than read as less white noise.
    let f = raw_fit_with(pts, samples, deficit);
    // σ̂(τ₀) against the white line ν/√(2τ₀).
    let bandwidth = match all.first() {
        Some(&(1, tau0, v)) if f.c[0] > 0.0 => (v / (f.c[0] / (2.0 * tau0))).sqrt(),
        _ => f64::NAN,
    };
    let boot = if options.replicates > 0 {
        bootstrap(pts, samples, rate_hz, &f.c, deficit, options, NEGLIGIBLE)
    } else {
        None
    };
    let mut fit = assemble(pts, samples, &f, boot.as_ref(), i0, bandwidth);
    fit.excluded_short = i0;
    Some(fit)
}

/// A bootstrap replicate's Allan variances computed as its samples are made, in a few
/// hundred kilobytes, for averaging factors that are powers of two (the octaves): for each
/// factor m, the terms (S_{k+2m} − 2·S_{k+m} + S_k)² of the overlapping estimator taken at
/// every d-th k only, d = max(1, m/16).
///
/// S is kept as a pyramid: level ℓ holds S at the multiples of 2^ℓ, the last
/// [`PYRAMID_HISTORY`] of them and those of the block being made. A factor m ≥ 16 reads
/// level log₂(m/16) at lags 16 and 32, a factor below 16 level 0 at lags m and 2m, so
/// every term is three reads from one short buffer.
///
/// Why the stride costs nothing that matters: the overlapping estimator's terms at k and
/// k + j share all but j of their m samples, so the terms between two on a grid of step
/// m/16 add almost no information. For white noise the strided estimator's variance is
/// the full one's within 2 % (the test `strided_avar_loses_under_two_percent_of_precision`
/// measures it), and the bootstrap's spread, a ±11 % estimate from 40 replicates, cannot
/// see that. It replaced a replicate written out in full (8 bytes a sample, 800 MB per
/// thread for a 10⁸-sample record) and summed over all k at every τ: 19 passes over it.
struct StridedReplicate {
    /// Per level: the last [`PYRAMID_HISTORY`] values, then the current block's.
    levels: Vec<Vec<f64>>,
    /// Per level: values it has taken so far (the history is valid once ≥ its length).
    taken: Vec<usize>,
    taus: Vec<StridedTau>,
}

struct StridedTau {
    m: usize,
    level: usize,
    lag: usize,
    sum: f64,
    terms: usize,
}

/// `out[i]` = `base` + a·y₀ + … + a·y_i, in four quarters whose running sums proceed side
/// by side (each quarter's sum then offset by the total before it), so that the additions
/// do not wait on each other one by one. Returns the last value (`base` if `y` is empty).
/// Each a·y_j is the product rounded once, as if `y` had been scaled first (a = 1 adds y
/// as it is).
#[inline(always)]
fn running_sum(base: f64, a: f64, y: &[f64], out: &mut [f64]) -> f64 {
    // Four quarters of q values each; the rest (all of `y` when q = 0) one by one after.
    let q = y.len() / 4;
    let mut acc = [0.0f64; 4];
    {
        // The quarters as slices of their own, so that no index is checked in the loop.
        let (y0, y1, y2, y3) = (&y[..q], &y[q..2 * q], &y[2 * q..3 * q], &y[3 * q..4 * q]);
        let (o0, rest) = out[..4 * q].split_at_mut(q);
        let (o1, rest) = rest.split_at_mut(q);
        let (o2, o3) = rest.split_at_mut(q);
        for i in 0..q {
            acc[0] += a * y0[i];
            o0[i] = acc[0];
            acc[1] += a * y1[i];
            o1[i] = acc[1];
            acc[2] += a * y2[i];
            o2[i] = acc[2];
            acc[3] += a * y3[i];
            o3[i] = acc[3];
        }
    }
    let mut t = base;
    let mut offsets = [0.0; 4];
    for l in 0..4 {
        offsets[l] = t;
        t += acc[l];
    }
    for l in 0..4 {
        for o in &mut out[l * q..(l + 1) * q] {
            *o += offsets[l];
        }
    }
    for (o, v) in out[4 * q..].iter_mut().zip(&y[4 * q..]) {
        t += a * v;
        *o = t;
    }
    t
}

/// A replicate's slow noise: the fitted floor and walk's axis and its bank of averaged
/// terms ([`crate::signal::noise::SlowAxis::with_bank`]), if the fit has either.
type ReplicateSlow = Option<(
    crate::signal::noise::SlowAxis,
    crate::signal::noise::AveragedBank,
)>;

/// A pyramid level's room for `len` new values, after its history (the last
/// [`PYRAMID_HISTORY`] values it holds, moved to its front). The room holds stale values
/// for the caller to overwrite: a level keeps its length from block to block, so it is
/// zeroed only when it grows (filled with zeros at every block, it cost 0.12 s of CPU time
/// in `memset` in the fit of a 10⁸-sample column: docs/BENCHMARKS.md, 2026-12-24, sixth
/// part).
#[inline(always)]
fn room(buf: &mut Vec<f64>, len: usize) -> &mut [f64] {
    let from = buf.len() - PYRAMID_HISTORY;
    buf.copy_within(from.., 0);
    buf.resize(PYRAMID_HISTORY + len, 0.0);
    &mut buf[PYRAMID_HISTORY..]
}

/// Values of S each level of [`StridedReplicate`] keeps from one block to the next: twice
/// the longest lag, 16.
const PYRAMID_HISTORY: usize = 32;

/// Samples of a replicate made at a time (a power of two).
const REPLICATE_CHUNK: usize = 4096;

impl StridedReplicate {
    /// The stride d of factor m (a power of two): max(1, m/16).
    fn stride(m: usize) -> usize {
        (m / 16).max(1)
    }

    /// Whether every factor is a power of two (what the pyramid takes).
    fn fits(factors: &[usize]) -> bool {
        factors.iter().all(|&m| m.is_power_of_two())
    }

    fn new(factors: &[usize]) -> StridedReplicate {
        let taus: Vec<StridedTau> = factors
            .iter()
            .map(|&m| {
                let d = Self::stride(m);
                StridedTau {
                    m,
                    level: d.trailing_zeros() as usize,
                    lag: m / d,
                    sum: 0.0,
                    terms: 0,
                }
            })
            .collect();
        let top = taus.iter().map(|t| t.level).max().unwrap_or(0);
        StridedReplicate {
            levels: vec![vec![0.0; PYRAMID_HISTORY]; top + 1],
            taken: vec![0; top + 1],
            taus,
        }
    }

    /// The Allan variance at each factor (`None` where the record holds no term) of `n`
    /// samples σ_w·ε + slow, ε the draws of `white` and slow the values of `slow` (none: 0).
    fn run(
        self,
        n: usize,
        sigma_w: f64,
        white: NormalStream,
        slow: ReplicateSlow,
    ) -> Vec<Option<f64>> {
        #[cfg(target_arch = "x86_64")]
        if crate::signal::wide::avx2() {
            // SAFETY: the CPU has AVX2 (`wide::avx2`).
            return unsafe { self.run_avx2(n, sigma_w, white, slow) };
        }
        self.run_body::<false>(n, sigma_w, white, slow)
    }

    /// [`StridedReplicate::run`] compiled for AVX2 (`signal::wide`: the same operations,
    /// the same bits).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn run_avx2(
        self,
        n: usize,
        sigma_w: f64,
        white: NormalStream,
        slow: ReplicateSlow,
    ) -> Vec<Option<f64>> {
        self.run_body::<true>(n, sigma_w, white, slow)
    }

    /// The replicate, its sums taken by [`second_differences_squared_avx2`] where `WIDE`
    /// (called only from AVX2 code), else by [`second_differences_squared`].
    #[inline(always)]
    fn run_body<const WIDE: bool>(
        mut self,
        n: usize,
        sigma_w: f64,
        mut white: NormalStream,
        mut slow: ReplicateSlow,
    ) -> Vec<Option<f64>> {
        let mut y = vec![0.0; REPLICATE_CHUNK];
        let mut extra = vec![0.0; REPLICATE_CHUNK];
        let mut total = 0.0f64;
        // Blocks of S on the global grid [bC, (b + 1)C): the first holds S_0 = 0.
        let mut k0 = 0;
        while k0 <= n {
            let first = usize::from(k0 == 0);
            let len = REPLICATE_CHUNK.min(n + 1 - k0);
            let new = len - first;
            white.fill(&mut y[..new]);
            let scale = if let Some((axis, bank)) = slow.as_mut() {
                axis.fill(&mut extra[..new]);
                bank.add_to(&mut extra[..new]);
                for (v, e) in y[..new].iter_mut().zip(&extra[..new]) {
                    *v = sigma_w * *v + e;
                }
                1.0
            } else {
                sigma_w
            };
            // S of the block, written straight into level 0.
            let level0 = self.level_room(0, len);
            level0[0] = 0.0;
            total = running_sum(total, scale, &y[..new], &mut level0[first..]);
            self.push_block::<WIDE>(k0);
            k0 += len;
        }
        self.taus
            .iter()
            .map(|t| {
                (t.terms > 0).then(|| {
                    let mf = t.m as f64;
                    t.sum / (2.0 * mf * mf * t.terms as f64)
                })
            })
            .collect()
    }

    /// Level `l`'s [`room`] for `len` new values.
    #[inline(always)]
    fn level_room(&mut self, l: usize, len: usize) -> &mut [f64] {
        room(&mut self.levels[l], len)
    }

    /// Tests: S_{k0}, S_{k0+1}, … = `s` given ([`Self::push_block`] on them).
    #[cfg(test)]
    fn push_values(&mut self, k0: usize, s: &[f64]) {
        self.level_room(0, s.len()).copy_from_slice(s);
        self.push_block::<false>(k0);
    }

    /// Level 0's new values S_{k0}, S_{k0+1}, … made (in its [`Self::level_room`]), `k0` a
    /// multiple of their number (a power of two) unless they are the record's last block:
    /// each level above takes those on its grid, then each factor a term for each of its
    /// level's new values that has both lags behind it.
    #[inline(always)]
    fn push_block<const WIDE: bool>(&mut self, k0: usize) {
        // Level ℓ ≥ 1 takes every other value of level ℓ − 1's new ones: those at the
        // multiples of 2^ℓ. Each is copied into room made first: pushing value by value,
        // `extend` kept the length in memory and cost more than the sums.
        for l in 1..self.levels.len() {
            let (lower, upper) = self.levels.split_at_mut(l);
            let src = &lower[l - 1][PYRAMID_HISTORY..];
            // src[0] is S at the first multiple g·2^(ℓ−1) ≥ k0; the level's values are
            // those of even g.
            let src = &src[(k0.div_ceil(1 << (l - 1)) & 1).min(src.len())..];
            let new = room(&mut upper[0], src.len().div_ceil(2));
            let pairs = src.chunks_exact(2);
            if let Some(&v) = pairs.remainder().first() {
                new[src.len() / 2] = v;
            }
            for (o, p) in new.iter_mut().zip(pairs) {
                *o = p[0];
            }
        }
        for t in &mut self.taus {
            let buf = &self.levels[t.level];
            let fresh = buf.len() - PYRAMID_HISTORY;
            let before = self.taken[t.level];
            // New value j (0-based among all the level has taken: before + i) makes a term
            // once j ≥ 2·lag.
            let skip = (2 * t.lag).saturating_sub(before).min(fresh);
            let (lag, from) = (t.lag, PYRAMID_HISTORY + skip);
            let now = &buf[from..];
            let mid = &buf[from - lag..buf.len() - lag];
            let old = &buf[from - 2 * lag..buf.len() - 2 * lag];
            // Eight running sums, so that the additions do not wait on each other.
            t.sum += if WIDE {
                #[cfg(target_arch = "x86_64")]
                // SAFETY: `WIDE` only in code run where the CPU has AVX2.
                unsafe {
                    second_differences_squared_avx2(old, mid, now)
                }
                #[cfg(not(target_arch = "x86_64"))]
                second_differences_squared(old, mid, now)
            } else {
                second_differences_squared(old, mid, now)
            };
            t.terms += fresh - skip;
        }
        for (l, buf) in self.levels.iter().enumerate() {
            self.taken[l] += buf.len() - PYRAMID_HISTORY;
        }
    }
}

/// Spread of the bootstrap replicates: (standard deviation of each square c_j, of each
/// value √c_j, replicates).
struct Boot {
    sd_c: [f64; 3],
    sd_v: [f64; 3],
    replicates: usize,
}

/// The share of the fitted model's Allan variance, at every fitted τ, that the
/// bias-instability terms the bootstrap leaves out may carry together ([`negligible_terms`]).
const NEGLIGIBLE: f64 = 1e-3;

/// Which of the bias-instability terms `terms` (σ, T) the bootstrap may leave out: those
/// each of whose Allan variance is below `share`/(number of terms) of the fitted model's
/// c₀/(2τ) + c₁ + c₂τ/3 at every τ of `taus`, so that together they carry under `share`
/// of it anywhere. A floor far below the white noise over the short τ (an accelerometer
/// whose floor shows only at hours) has its short-T terms there only to keep the floor
/// flat where nothing can see it; leaving them out changes each replicate's expected
/// σ̂²(τ) by under `share`, far within the bootstrap's own ±11 % (40 replicates), and
/// spares their draws: four terms of two draws a sample each cost most of such a
/// bootstrap.
fn negligible_terms(terms: &[(f64, f64)], taus: &[f64], c: &[f64; 3], share: f64) -> Vec<bool> {
    let each = share / terms.len().max(1) as f64;
    terms
        .iter()
        .map(|&(sigma, t_c)| {
            taus.iter().all(|&tau| {
                let model = c[0] / (2.0 * tau) + c[1] + c[2] * tau / 3.0;
                crate::signal::noise::gm_avar(sigma, t_c, tau) < each * model
            })
        })
        .collect()
}

fn bootstrap(
    pts: &[(usize, f64, f64)],
    samples: usize,
    rate_hz: f64,
    c: &[f64; 3],
    deficit: bool,
    options: &FitOptions,
    negligible: f64,
) -> Option<Boot> {
    use crate::model::params::SlowNoise;
    use crate::signal::noise::SlowAxis;
    use crate::stream::Process;
    use rayon::prelude::*;
    let m_min = pts.iter().map(|p| p.0).min()?;
    let mut r = 1usize;
    while 8 * (2 * r) <= m_min && pts.iter().all(|p| p.0 % (2 * r) == 0) {
        r *= 2;
    }
    let n = samples / r;
    let factors: Vec<usize> = pts.iter().map(|p| p.0 / r).collect();
    if n < 2 || factors.iter().any(|&m| m == 0 || 2 * m > n) {
        return None;
    }
    let reps = options
        .replicates
        .min((BOOTSTRAP_BUDGET / n).max(MIN_REPLICATES));
    let rate = rate_hz / r as f64;
    let dt = 1.0 / rate;
    let nu = c[0].sqrt();
    let sigma_w = nu * (rate / 2.0).sqrt();
    let tau_lo = pts.first()?.1;
    let tau_hi = pts.last()?.1.max(tau_lo * 2.0);
    let slow = SlowNoise {
        instability_floor_mps2: c[1].sqrt(),
        instability_band_s: (tau_lo, tau_hi),
        gauss_markov: (0.0, 0.0),
        random_walk_mps2_rthz: c[2].sqrt(),
    };
    // The instability terms too small to matter at any fitted τ are left out (by their
    // index in the floor's design, which the replicates' axes make again).
    let small: Vec<bool> = if slow.instability_floor_mps2 > 0.0 {
        let design = crate::signal::noise::InstabilityDesign::new(
            slow.instability_floor_mps2,
            slow.instability_band_s,
        );
        let taus: Vec<f64> = pts.iter().map(|p| p.1).collect();
        negligible_terms(&design.terms, &taus, c, negligible)
    } else {
        Vec::new()
    };
    let keep = |k: usize| !small.get(k).copied().unwrap_or(false);
    // Octave factors: each replicate analysed as it is made; other lists: written out and
    // summed at every start. The same model and draws either way.
    let streamed = StridedReplicate::fits(&factors);
    let results: Vec<[f64; 3]> = (0..reps as u64)
        .into_par_iter()
        .map(|b| {
            let mut white = NormalStream::new(options.seed, b, 0, Process::WhiteNoise);
            // The slow terms updated every sample drawn together (`with_bank`): the
            // model's law, a few times faster than the engine's term-by-term draws.
            let mut slow = slow.is_active().then(|| {
                SlowAxis::with_bank(&slow, options.seed, b, 0, dt, sigma_w * sigma_w, &keep)
            });
            let vars: Vec<Option<f64>> = if streamed {
                StridedReplicate::new(&factors).run(n, sigma_w, white, slow)
            } else {
                let mut y = vec![0.0; n];
                white.fill(&mut y);
                y.iter_mut().for_each(|v| *v *= sigma_w);
                if let Some((ax, bank)) = slow.as_mut() {
                    let mut s = vec![0.0; n];
                    ax.fill(&mut s);
                    bank.add_to(&mut s);
                    for (v, w) in y.iter_mut().zip(&s) {
                        *v += w;
                    }
                }
                cumulative_sum_in_place(&mut y);
                oavar_many(&y, &factors)
                    .into_iter()
                    .map(|v| v.map(|(var, _)| var))
                    .collect()
            };
            let rp: Vec<(usize, f64, f64)> = pts
                .iter()
                .zip(vars)
                .filter_map(|(p, v)| v.map(|var| (p.0, p.1, var)))
                .filter(|p| p.2 > 0.0)
                .collect();
            if rp.is_empty() {
                return [0.0; 3];
            }
            raw_fit_with(&rp, samples, deficit).c
        })
        .collect();
    let sd = |f: &dyn Fn(&[f64; 3]) -> f64| {
        let k = results.len() as f64;
        let mean = results.iter().map(f).sum::<f64>() / k;
        (results.iter().map(|x| (f(x) - mean).powi(2)).sum::<f64>() / (k - 1.0)).sqrt()
    };
    let mut sd_c = [0.0; 3];
    let mut sd_v = [0.0; 3];
    for j in 0..3 {
        sd_c[j] = sd(&|x: &[f64; 3]| x[j]);
        sd_v[j] = sd(&|x: &[f64; 3]| x[j].sqrt());
    }
    Some(Boot {
        sd_c,
        sd_v,
        replicates: results.len(),
    })
}

/// Data and model log-log slope over points `lo..=hi` (least squares in ln τ, weights
/// from the EDF), with the standard error of the data slope.
fn slopes(
    pts: &[(usize, f64, f64)],
    samples: usize,
    model: &[f64],
    noise: &[NoiseType],
    lo: usize,
    hi: usize,
) -> (f64, f64, f64) {
    let idx: Vec<usize> = (lo..=hi).collect();
    let x: Vec<f64> = idx.iter().map(|&i| pts[i].1.ln()).collect();
    let w: Vec<f64> = idx
        .iter()
        .map(|&i| 2.0 * edf(noise[i], samples, pts[i].0))
        .collect();
    let sw: f64 = w.iter().sum();
    let xm = x.iter().zip(&w).map(|(a, b)| a * b).sum::<f64>() / sw;
    let sxx: f64 = x.iter().zip(&w).map(|(a, b)| b * (a - xm).powi(2)).sum();
    let fit = |v: &dyn Fn(usize) -> f64| {
        let ym = idx.iter().zip(&w).map(|(&i, b)| v(i) * b).sum::<f64>() / sw;
        idx.iter()
            .zip(&x)
            .zip(&w)
            .map(|((&i, a), b)| b * (a - xm) * (v(i) - ym))
            .sum::<f64>()
            / sxx
    };
    let data = fit(&|i| 0.5 * pts[i].2.ln());
    let mdl = fit(&|i| 0.5 * model[i].ln());
    (data, mdl, (1.0 / sxx).sqrt())
}

fn assemble(
    pts: &[(usize, f64, f64)],
    samples: usize,
    f: &RawFit,
    boot: Option<&Boot>,
    excluded: usize,
    bandwidth: f64,
) -> NoiseFit {
    let c = f.c;
    let rows: Vec<[f64; 4]> = pts.iter().map(|p| basis4(p.1)).collect();
    let var: Vec<f64> = pts.iter().map(|p| p.2).collect();
    let chi2 = (0..pts.len())
        .map(|i| f.weights[i] * (var[i] - f.model[i]).powi(2))
        .sum();
    // Fallback standard errors: covariance of the coefficients on the fitted support; for
    // a coefficient at 0, of the full 3-term fit (its bound).
    // With the low-pass term fitted, its column is part of both.
    let with_deficit = |mut cols: Vec<usize>| {
        if f.deficit != 0.0 {
            cols.push(3);
        }
        cols
    };
    let support: Vec<usize> = (0..3).filter(|&j| c[j] > 0.0).collect();
    let cov_support = covariance(&rows, &f.weights, &with_deficit(support.clone()));
    let cov_full = covariance(&rows, &f.weights, &with_deficit(vec![0, 1, 2]));
    let noise: Vec<NoiseType> = rows
        .iter()
        .map(|r| dominant_of([c[0] * r[0], c[1] * r[1], c[2] * r[2]]))
        .collect();
    let claimed = [
        NoiseType::WhiteFm,
        NoiseType::FlickerFm,
        NoiseType::RandomWalkFm,
    ];
    let comp = |j: usize| {
        let (se_c, se_v) = match boot {
            Some(b) => (Some(b.sd_c[j]), Some(b.sd_v[j])),
            None => {
                let var_c = if c[j] > 0.0 {
                    let k = support.iter().position(|&s| s == j).expect("in support");
                    cov_support.as_ref().map(|m| m[(k, k)])
                } else {
                    cov_full.as_ref().map(|m| m[(j, j)])
                };
                let se = var_c.filter(|v| v.is_finite() && *v >= 0.0).map(f64::sqrt);
                (
                    se,
                    se.map(|s| {
                        if c[j] > 0.0 {
                            s / (2.0 * c[j].sqrt())
                        } else {
                            f64::NAN
                        }
                    }),
                )
            }
        };
        let value = c[j].sqrt();
        let dominated: Vec<usize> = (0..pts.len()).filter(|&i| noise[i] == claimed[j]).collect();
        let slope_status = if c[j] <= 0.0 {
            TermStatus::Zero
        } else if dominated.is_empty() {
            TermStatus::NeverDominant
        } else {
            let lo = dominated[0].saturating_sub(1);
            let hi = (dominated[dominated.len() - 1] + 1).min(pts.len() - 1);
            if hi > lo {
                let (d, m, se) = slopes(pts, samples, &f.model, &noise, lo, hi);
                if (d - m).abs() > 3.0 * se + SLOPE_MARGIN {
                    TermStatus::SlopeMismatch { data: d, model: m }
                } else {
                    TermStatus::Identified
                }
            } else {
                TermStatus::Identified
            }
        };
        match se_c.filter(|s| s.is_finite()) {
            Some(se) => {
                let status = if c[j] <= 0.0 {
                    TermStatus::Zero
                } else if c[j] < 2.0 * se {
                    TermStatus::Unresolved
                } else {
                    slope_status
                };
                Component {
                    value,
                    std_error: se_v.unwrap_or(f64::NAN),
                    resolved: status == TermStatus::Identified,
                    upper_bound: (c[j] + 2.0 * se).sqrt(),
                    status,
                }
            }
            None => Component {
                value,
                std_error: f64::NAN,
                resolved: false,
                upper_bound: f64::INFINITY,
                status: if c[j] <= 0.0 {
                    TermStatus::Zero
                } else {
                    TermStatus::Unresolved
                },
            },
        }
    };
    NoiseFit {
        white: comp(0),
        floor: comp(1),
        random_walk: comp(2),
        chi2,
        points: pts.len(),
        tau_range_s: (pts[0].1, pts[pts.len() - 1].1),
        excluded_short: excluded,
        tau0_white_ratio: bandwidth,
        low_pass_term: f.deficit,
        replicates: boot.map_or(0, |b| b.replicates),
    }
}

/// Column scales for conditioning: the weighted norm of each basis column.
fn col_scales<const N: usize>(rows: &[[f64; N]], w: &[f64]) -> [f64; N] {
    let mut s = [0.0; N];
    for (r, &wi) in rows.iter().zip(w) {
        for j in 0..N {
            s[j] += wi * r[j] * r[j];
        }
    }
    s.map(|v| if v > 0.0 { v.sqrt() } else { 1.0 })
}

/// Weighted LS on the columns `cols`; coefficients in original units, or None if singular.
fn wls<const N: usize>(
    rows: &[[f64; N]],
    y: &[f64],
    w: &[f64],
    cols: &[usize],
) -> Option<Vec<f64>> {
    if cols.len() > rows.len() {
        return None;
    }
    let sc = col_scales(rows, w);
    let k = cols.len();
    let a = DMatrix::from_fn(rows.len(), k, |i, j| {
        w[i].sqrt() * rows[i][cols[j]] / sc[cols[j]]
    });
    let b = DVector::from_fn(rows.len(), |i, _| w[i].sqrt() * y[i]);
    let svd = a.svd(true, true);
    let smax = svd.singular_values.max();
    if svd.singular_values.min() <= 1e-10 * smax {
        return None;
    }
    let x = svd.solve(&b, 0.0).ok()?;
    Some((0..k).map(|j| x[j] / sc[cols[j]]).collect())
}

/// (AᵀWA)⁻¹ on the columns `cols`, in original units.
fn covariance<const N: usize>(
    rows: &[[f64; N]],
    w: &[f64],
    cols: &[usize],
) -> Option<DMatrix<f64>> {
    if cols.is_empty() || cols.len() > rows.len() {
        return None;
    }
    let sc = col_scales(rows, w);
    let k = cols.len();
    let mut ata = DMatrix::<f64>::zeros(k, k);
    for (r, &wi) in rows.iter().zip(w) {
        for a in 0..k {
            for b in 0..k {
                ata[(a, b)] += wi * r[cols[a]] * r[cols[b]] / (sc[cols[a]] * sc[cols[b]]);
            }
        }
    }
    let svd = ata.clone().svd(false, false);
    if svd.singular_values.min() <= 1e-12 * svd.singular_values.max() {
        return None;
    }
    let inv = ata.try_inverse()?;
    Some(DMatrix::from_fn(k, k, |a, b| {
        inv[(a, b)] / (sc[cols[a]] * sc[cols[b]])
    }))
}

/// Exact non-negative least squares in three unknowns: the best of the weighted LS
/// solutions on every support whose coefficients are all ≥ 0. With `deficit`, every
/// support also takes the fourth column of [`basis4`], whose coefficient (the low-pass
/// term) may take either sign. Returns the three and the fourth (0 without `deficit`).
fn nnls3(rows: &[[f64; 4]], y: &[f64], w: &[f64], deficit: bool) -> ([f64; 3], f64) {
    let mut best = (([0.0; 3], 0.0), f64::INFINITY);
    for mask in 1u8..8 {
        let mut cols: Vec<usize> = (0..3).filter(|j| mask & (1 << j) != 0).collect();
        if deficit {
            cols.push(3);
        }
        let Some(x) = wls(rows, y, w, &cols) else {
            continue;
        };
        // The noise terms are variances (≥ 0); the low-pass term takes either sign.
        if x.iter().zip(&cols).any(|(&v, &j)| j < 3 && v < 0.0) {
            continue;
        }
        let mut c = [0.0; 4];
        for (j, &col) in cols.iter().enumerate() {
            c[col] = x[j];
        }
        let ss: f64 = rows
            .iter()
            .zip(y)
            .zip(w)
            .map(|((r, yi), wi)| wi * (yi - model_of(&c, r)).powi(2))
            .sum();
        if ss < best.1 {
            best = (([c[0], c[1], c[2]], c[3]), ss);
        }
    }
    best.0
}

/// Σ c_j·r_j over the four columns of [`basis4`].
fn model_of(c: &[f64; 4], r: &[f64; 4]) -> f64 {
    c[0] * r[0] + c[1] * r[1] + c[2] * r[2] + c[3] * r[3]
}

// ---------------------------------------------------------------------------------------
// χ² distribution

/// ln Γ(x) for x > 0: Lanczos approximation (g = 7, 9 coefficients; relative error
/// below 10⁻¹⁴ for x ≥ ½), with the reflection formula below ½.
pub fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + G + 0.5;
    for (i, &c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Regularised lower incomplete gamma P(a, x) = γ(a, x)/Γ(a): the power series for
/// x < a + 1, Lentz's continued fraction for Q = 1 − P otherwise (Numerical Recipes
/// §6.2). Both converge in O(√a) steps. Accuracy: the prefactor e^{−x}·x^a/Γ(a) is formed
/// from logarithms of size ≈ a·ln a, so the relative error is ≈ ε·a·ln a (ε = 2.2·10⁻¹⁶):
/// 10⁻¹⁴ for a ≲ 10, 4·10⁻¹⁰ at a = 5·10⁴, 10⁻⁷ at a = 3·10⁷ (the EDF of a 10⁸-sample
/// record) — far below any statistical meaning of a confidence interval.
pub fn gamma_p(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let max_iter = 1000 + (50.0 * a.sqrt()) as usize;
    let ln_pre = -x + a * x.ln() - ln_gamma(a);
    if x < a + 1.0 {
        let (mut sum, mut term, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..max_iter {
            ap += 1.0;
            term *= x / ap;
            sum += term;
            if term.abs() < sum.abs() * 1e-16 {
                break;
            }
        }
        (sum * ln_pre.exp()).min(1.0)
    } else {
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..max_iter {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-16 {
                break;
            }
        }
        (1.0 - ln_pre.exp() * h).max(0.0)
    }
}

/// χ² cumulative distribution with `df` degrees of freedom: P(df/2, x/2).
pub fn chi2_cdf(x: f64, df: f64) -> f64 {
    gamma_p(df / 2.0, x / 2.0)
}

/// Standard normal quantile, Acklam's rational approximation (relative error
/// < 1.2·10⁻⁹): only the starting point of [`chi2_quantile`].
fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    let pl = 0.024_25;
    if p < pl {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else if p <= 1.0 - pl {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        -normal_quantile(1.0 - p)
    }
}

/// Quantile of the χ² distribution: the x with `chi2_cdf(x, df) = p`, 0 < p < 1, df > 0.
///
/// Starts from the Wilson–Hilferty approximation
/// `x ≈ df·(1 − 2/(9df) + z_p·√(2/(9df)))³` (good to ~1 % for df ≥ 3, poor for small df
/// and extreme p) and then solves P(df/2, x/2) = p by safeguarded Newton steps inside a
/// bisection bracket, to a relative 10⁻¹². Returns NaN for p or df outside the domain.
pub fn chi2_quantile(p: f64, df: f64) -> f64 {
    if !(p > 0.0 && p < 1.0 && df > 0.0 && df.is_finite()) {
        return f64::NAN;
    }
    let a = df / 2.0;
    let z = normal_quantile(p);
    let h = 2.0 / (9.0 * df);
    let wh = df * (1.0 - h + z * h.sqrt()).powi(3);
    // Bracket [lo, hi] in the gamma variable g = x/2.
    let mut lo = 0.0f64;
    let mut hi = (a + 10.0 * a.sqrt() + 50.0).max(2.0 * wh);
    while gamma_p(a, hi) < p {
        hi *= 2.0;
    }
    let mut g = if wh > 0.0 && wh / 2.0 < hi {
        wh / 2.0
    } else {
        0.5 * hi
    };
    let ln_ga = ln_gamma(a);
    for _ in 0..200 {
        let f = gamma_p(a, g) - p;
        if f < 0.0 {
            lo = g;
        } else {
            hi = g;
        }
        let dens = ((a - 1.0) * g.ln() - g - ln_ga).exp();
        let mut next = g - f / dens;
        if !(next > lo && next < hi && next.is_finite()) {
            next = 0.5 * (lo + hi);
        }
        if (next - g).abs() <= 1e-13 * g || hi - lo <= 1e-15 * hi {
            g = next;
            break;
        }
        g = next;
    }
    2.0 * g
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bootstrap_work_quoted_is_capped_as_the_fit_caps_it() {
        // As asked for below the budget; at the budget past it; never below 10 replicates.
        assert_eq!(bootstrap_samples(60_000, 40), 40 * 60_000);
        assert_eq!(
            bootstrap_samples(60_000, 100_000_000),
            (BOOTSTRAP_BUDGET / 60_000) * 60_000
        );
        assert_eq!(bootstrap_samples(1 << 31, 40), 10 << 31);
        assert_eq!(bootstrap_samples(60_000, 0), 0);
    }

    #[test]
    fn the_low_pass_tail_is_fitted_beside_the_noise() {
        // Exact variances of white noise through a first-order low-pass at τ ≫ T_f plus a
        // floor, ν²/(2τ) + F² − 3T_f·ν²/(4τ²), at octave τ from 40·T_f: the fit with the
        // tail term returns ν², F² and c₃ (noise-free data: to rounding); without it, the
        // deficit is read as less white noise.
        let (nu2, f2, t_f) = (4e-6, 1e-10, 3.2e-3);
        let c3 = -0.75 * t_f * nu2;
        let samples = 1 << 24;
        let pts: Vec<(usize, f64, f64)> = (7..20)
            .map(|k| {
                let m = 1usize << k;
                let tau = m as f64 * 1e-3;
                (m, tau, nu2 / (2.0 * tau) + f2 + c3 / (tau * tau))
            })
            .collect();
        let with = raw_fit_with(&pts, samples, true);
        assert!((with.c[0] / nu2 - 1.0).abs() < 1e-9, "ν²: {:?}", with.c);
        assert!((with.c[1] / f2 - 1.0).abs() < 1e-6, "F²: {:?}", with.c);
        assert!(with.c[2].abs() < 1e-15, "K²: {:?}", with.c);
        assert!(
            (with.deficit / c3 - 1.0).abs() < 1e-6,
            "c₃: {}",
            with.deficit
        );
        let without = raw_fit(&pts, samples);
        assert!(
            without.c[0] < 0.99 * nu2,
            "ν² read low without the tail: {:?}",
            without.c
        );
        assert_eq!(without.deficit, 0.0);
        // The modelled range keeps every point of an exact tail (each within 2 s.e.).
        assert_eq!(low_pass_start_modelled(&pts, samples), 0);
    }

    /// The Allan variance of averages of m samples of an AR(1) record, R(k) = σ²·φ^|k| (a
    /// point-sampled first-order low-pass of white noise, as the filtered simulator
    /// makes it): ½·E[(ȳ₂ − ȳ₁)²] = Var ȳ − Cov(ȳ₁, ȳ₂) over adjacent blocks, with
    /// Var ȳ = σ²/m²·(m + 2·Σ_{k<m} (m − k)·φ^k) and Cov = σ²/m²·Σ_{k<2m} min(k, 2m − k)·φ^k.
    fn ar1_avar(var: f64, phi: f64, m: usize) -> f64 {
        let mf = m as f64;
        let (mut within, mut across, mut p) = (mf, 0.0, 1.0);
        for k in 1..2 * m {
            p *= phi;
            if k < m {
                within += 2.0 * (mf - k as f64) * p;
            }
            across += k.min(2 * m - k) as f64 * p;
        }
        var / (mf * mf) * (within - across)
    }

    /// The default ADXL335 z output at 1 kHz, white noise of 300 µg/√Hz through its 3.2 ms
    /// RC filter, over `samples` samples: its exact Allan deviations at m = 2⁰ … 2^{octaves−1}
    /// (as `fit_noise_samples` takes them, with each τ's count of terms), and the white
    /// noise density the record's own level gives (ν of its sampled output).
    fn adxl335_exact(samples: usize, octaves: u32) -> (Vec<(usize, f64, f64, usize)>, f64) {
        let g = 9.80665;
        let (nu, t_f, fs): (f64, f64, f64) = (300e-6 * g, 3.2e-3, 1000.0);
        let phi = (-1.0 / (fs * t_f)).exp();
        // The stationary variance of the filter's output, σ_z² = ν²/(4T_f) (chain module).
        let var = nu * nu / (4.0 * t_f);
        let h = 1.0 / (fs * t_f);
        let recorded = nu * (h / 2.0 * (1.0 + phi) / (1.0 - phi)).sqrt();
        let exact = (0..octaves)
            .map(|k| {
                let m = 1usize << k;
                let a = ar1_avar(var, phi, m);
                (m, m as f64 / fs, a.sqrt(), samples - 2 * m + 1)
            })
            .collect();
        (exact, recorded)
    }

    #[test]
    fn at_1e8_samples_the_range_leaves_out_what_the_filter_shapes() {
        // The ADXL335 z output of the dip test below, 10⁸ samples at 1 kHz, on its exact
        // Allan variances (octaves to 2²⁵ samples). Against the fit of the longer τ with the
        // tail term, τ = 8 ms is hundreds of its standard errors off, τ = 16 ms about 8 and
        // τ = 32 ms a few hundredths. The range test, whose spread adds the prediction's to
        // the point's, must leave out τ ≤ 8 ms; it keeps 16 ms (docs/BENCHMARKS.md, seventh
        // part, prints ν's bias from that: about one stated 1σ at this length).
        let (fs, samples) = (1000.0, 100_000_000);
        let (exact, recorded) = adxl335_exact(samples, 26);
        let options = FitOptions {
            replicates: 0,
            ..FitOptions::default()
        };
        // Each point's misfit against the fit of the longer τ with the tail term, in the
        // point's own standard errors σ²·√(2/d).
        let pts = positive(&exact);
        let misfit = |i: usize| {
            let g = raw_fit_with(&pts[i + 1..], samples, true);
            let pred = model_of(&[g.c[0], g.c[1], g.c[2], g.deficit], &basis4(pts[i].1));
            let d = edf(NoiseType::WhiteFm, samples, pts[i].0);
            (pts[i].2 - pred) / (pred * (2.0 / d).sqrt())
        };
        let (m8, m16, m32) = (misfit(3), misfit(4), misfit(5));
        eprintln!("misfit in s.e.: 8 ms {m8:.1}, 16 ms {m16:.2}, 32 ms {m32:.3}");
        assert!(m8.abs() > 100.0 && m32.abs() < 1.0, "{m8} {m32}");
        let f = fit_noise_samples(samples, fs, &exact, &options).unwrap();
        eprintln!(
            "10⁸ samples: {} left out, ν/ν_rec {:.6}",
            f.excluded_short,
            f.white.value / recorded
        );
        assert!(f.excluded_short >= 4, "{}", f.excluded_short);
    }

    #[test]
    fn a_dip_of_the_long_taus_does_not_pass_for_a_low_pass() {
        // 600 s at 1 kHz of the default ADXL335 z output: white noise of 300 µg/√Hz through
        // its 3.2 ms RC filter. On the exact Allan variances the range starts where the
        // low-pass's tail form holds. Then the octaves τ ≥ 2 s (EDF 440 … 1.4) are lowered
        // by about 1.5 of their standard errors each (σ² √(2/d)): a dip such records show
        // (of 16 seeds, one had its τ ≥ 2 s between 1 and 1.8 standard errors low),
        // which the longer τ's fit, extrapolated, must not read as a low-pass reaching to
        // long τ. The cut must stay where it was and ν within 1 % (its stated 1σ is 0.6 %).
        // Before the prediction's own variance entered the cut's test, the cut left out all
        // but the five longest τ and ν came out 36 % low.
        let (fs, samples) = (1000.0, 600_000);
        let (exact, recorded) = adxl335_exact(samples, 19);
        let options = FitOptions {
            replicates: 0,
            ..FitOptions::default()
        };
        let base = fit_noise_samples(samples, fs, &exact, &options).unwrap();
        assert!(
            base.excluded_short > 0 && base.excluded_short < 8,
            "{}",
            base.excluded_short
        );
        assert!(
            (base.white.value / recorded - 1.0).abs() < 0.01,
            "{}",
            base.white.value / recorded
        );
        let dipped: Vec<(usize, f64, f64, usize)> = exact
            .iter()
            .enumerate()
            .map(|(k, &(m, tau, sd, n))| {
                if k < 11 {
                    return (m, tau, sd, n);
                }
                // σ̂² × e^{−1.5·√(2/d)}: 1.5 standard errors low where they are small, and
                // never below 0 where they are not.
                let d = edf(NoiseType::WhiteFm, samples, m);
                (m, tau, sd * (-0.75 * (2.0 / d).sqrt()).exp(), n)
            })
            .collect();
        let f = fit_noise_samples(samples, fs, &dipped, &options).unwrap();
        eprintln!(
            "exact: {} left out, ν/ν_rec {:.4}; dipped: {} left out, ν/ν_rec {:.4}",
            base.excluded_short,
            base.white.value / recorded,
            f.excluded_short,
            f.white.value / recorded
        );
        assert_eq!(f.excluded_short, base.excluded_short);
        assert!(
            (f.white.value / recorded - 1.0).abs() < 0.01,
            "{}",
            f.white.value / recorded
        );
    }

    #[test]
    fn the_instability_terms_the_bootstrap_leaves_out_carry_under_its_share() {
        // A floor of 0.65 µg under 150 µg/√Hz of white noise, fitted over 0.032 … 33554 s
        // (the y axis of a 10⁸-sample ADXL335 record): the terms left out carry, summed,
        // under 10⁻³ of the model's σ² at every fitted τ, the fast ones among them; a term
        // that carries more anywhere is kept. With no white noise to hide it, nothing goes.
        let g = 9.80665;
        let (nu, floor) = (150e-6 * g, 0.65e-6 * g);
        let taus: Vec<f64> = (0..21).map(|k| 0.032 * 2f64.powi(k)).collect();
        let band = (taus[0], taus[20]);
        let design = crate::signal::noise::InstabilityDesign::new(floor, band);
        let c = [nu * nu, floor * floor, 0.0];
        let small = negligible_terms(&design.terms, &taus, &c, NEGLIGIBLE);
        let model = |tau: f64| c[0] / (2.0 * tau) + c[1] + c[2] * tau / 3.0;
        let share = |tau: f64, pick: bool| {
            design
                .terms
                .iter()
                .zip(&small)
                .filter(|(_, &s)| s == pick)
                .map(|(&(sg, t), _)| crate::signal::noise::gm_avar(sg, t, tau))
                .sum::<f64>()
                / model(tau)
        };
        let worst = taus.iter().map(|&t| share(t, true)).fold(0.0, f64::max);
        let dropped = small.iter().filter(|&&s| s).count();
        println!(
            "left out {dropped} of {} terms (the shortest T: {:?}); their largest share {worst:.2e}",
            design.terms.len(),
            design.terms.iter().zip(&small).filter(|(_, &s)| s).map(|(t, _)| t.1).collect::<Vec<_>>()
        );
        assert!(worst < NEGLIGIBLE, "{worst}");
        assert!(small[..4].iter().all(|&s| s), "{small:?}");
        for (k, (&(sg, t), &s)) in design.terms.iter().zip(&small).enumerate() {
            if !s {
                let most = taus
                    .iter()
                    .map(|&tau| crate::signal::noise::gm_avar(sg, t, tau) / model(tau))
                    .fold(0.0, f64::max);
                assert!(
                    most >= NEGLIGIBLE / design.terms.len() as f64,
                    "term {k}: {most}"
                );
            }
        }
        assert!(!small.iter().all(|&s| s), "the floor at long τ is kept");
        let bare = negligible_terms(&design.terms, &taus, &[0.0, floor * floor, 0.0], NEGLIGIBLE);
        assert!(bare.iter().all(|&s| !s), "{bare:?}");
    }

    #[test]
    fn the_first_value_not_finite_is_the_one_named() {
        // Across the cumulative sum's blocks of 4096, as its first pass checks them.
        for at in [0usize, 1023, 4095, 4096, 9000] {
            let mut y = vec![0.5; 10_000];
            y[at] = f64::NAN;
            y[9999] = f64::INFINITY;
            for r in [
                cumulative_sum_checked(&y, true).map(|_| ()),
                cumulative_sum_in_place_checked(&mut y.clone(), true),
                overlapping_adev(&y, 1.0, &[1]).map(|_| ()),
                overlapping_adev_owned(y.clone(), 1.0, &[1]).map(|_| ()),
            ] {
                match r {
                    Err(AllanError::NotFinite { index, value }) => {
                        assert_eq!(index, at);
                        assert!(value.is_nan());
                    }
                    other => panic!("{other:?}"),
                }
            }
        }
        assert!(cumulative_sum_checked(&[0.5; 10_000], true).is_ok());
        // Finite values whose sum overflows are not refused (each one is finite).
        assert!(cumulative_sum_checked(&[f64::MAX; 10], true).is_ok());
        assert!(matches!(check_samples(&[0.5]), Err(AllanError::TooFew(1))));
        // A value not finite is named before an empty factor list or a bad rate, as it was
        // when the values had a pass of their own.
        let mut y = vec![0.5; 100];
        y[3] = f64::NAN;
        let o = FitOptions::default();
        for (rate, factors) in [(100.0, Some(&[][..])), (-1.0, None)] {
            for r in [
                analyse_with(&y, rate, factors, 0.68, &o),
                analyse_owned(y.clone(), rate, factors, 0.68, &o),
            ] {
                assert!(
                    matches!(r, Err(AllanError::NotFinite { index: 3, .. })),
                    "{r:?}"
                );
            }
        }
    }

    #[test]
    fn gamma_matches_factorials() {
        // Γ(n) = (n−1)! exactly; Γ(½) = √π.
        let mut f = 1.0f64;
        for n in 1..20 {
            let rel = (ln_gamma(n as f64) - f.ln()).abs() / f.ln().abs().max(1.0);
            assert!(rel < 1e-13, "lnΓ({n})");
            f *= n as f64;
        }
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-14);
    }

    #[test]
    fn chi2_cdf_even_df_closed_form() {
        // For df = 2k: P = 1 − e^{−x/2} Σ_{j<k} (x/2)^j / j!.
        for k in 1..=20 {
            for &x in &[0.1, 1.0, 3.0, 10.0, 40.0, 80.0] {
                let h: f64 = x / 2.0;
                let (mut t, mut s) = (1.0, 0.0);
                for j in 0..k {
                    if j > 0 {
                        t *= h / j as f64;
                    }
                    s += t;
                }
                let exact = 1.0 - (-h).exp() * s;
                let got = chi2_cdf(x, 2.0 * k as f64);
                assert!(
                    (got - exact).abs() < 1e-13,
                    "df {} x {x}: {got} vs {exact}",
                    2 * k
                );
            }
        }
    }

    #[test]
    fn chi2_quantile_inverts_cdf() {
        for &df in &[1.0, 1.5, 2.0, 3.7, 10.0, 55.5, 1000.0, 1e5] {
            for &p in &[1e-6, 0.01, 0.158_655, 0.5, 0.841_345, 0.99, 1.0 - 1e-9] {
                let x = chi2_quantile(p, df);
                let back = chi2_cdf(x, df);
                // The CDF's own accuracy, ε·a·ln a (see `gamma_p`), plus the 1e-12 solve.
                let a = df / 2.0;
                let tol = 1e-12 + 8.0 * f64::EPSILON * a * a.ln().max(1.0);
                assert!((back - p).abs() <= tol * p, "df {df} p {p}: {back}");
            }
        }
        // df = 2: x = −2 ln(1 − p) exactly.
        for &p in &[0.001, 0.1, 0.5, 0.9, 0.999] {
            let exact = -2.0 * (1.0f64 - p).ln();
            assert!((chi2_quantile(p, 2.0) - exact).abs() < 1e-12 * exact);
        }
    }

    #[test]
    fn edf_white_fm_m1_is_about_two_thirds_of_n() {
        // (3(N−1)/2 − 2(N−2)/N)·4/9 with N = M + 1.
        let m = 1_000_000usize;
        let n = (m + 1) as f64;
        let want = (1.5 * (n - 1.0) - 2.0 * (n - 2.0) / n) * 4.0 / 9.0;
        assert_eq!(edf(NoiseType::WhiteFm, m, 1), want);
        assert_eq!(edf(NoiseType::RandomWalkFm, 2, 1), 1.0);
    }

    /// S_0 = 0, S_k = Σ_{i<k} y_i, not mean-removed (as a replicate makes it).
    fn plain_cumsum(y: &[f64]) -> Vec<f64> {
        std::iter::once(0.0)
            .chain(y.iter().scan(0.0, |t, v| {
                *t += v;
                Some(*t)
            }))
            .collect()
    }

    #[test]
    fn strided_replicate_is_the_overlapping_estimator_on_its_grid() {
        use crate::signal::normals::NormalStream;
        let n = 50_000;
        let mut y = vec![0.0; n];
        NormalStream::from_key(5).fill(&mut y);
        // A mean and a slope of the mean: the second differences do not see the first.
        for (i, v) in y.iter_mut().enumerate() {
            *v = 2.0 + 0.3 * *v + 1e-6 * i as f64;
        }
        let factors = [1usize, 2, 8, 16, 32, 64, 128, 1024, 4096, 16_384];
        let s = plain_cumsum(&y);
        // Fed in uneven pieces: the grid is global, not per piece.
        let mut rep = StridedReplicate::new(&factors);
        let mut k = 0;
        for piece in s.chunks(1024) {
            rep.push_values(k, piece);
            k += piece.len();
        }
        let full = oavar_many(&cumulative_sum(&y), &factors);
        for (t, (&m, f)) in rep.taus.iter().zip(factors.iter().zip(&full)) {
            let d = StridedReplicate::stride(m);
            assert_eq!(t.lag * d, m);
            assert!(d == 1 || d == m / 16, "m {m}: stride {d}");
            // The strided sum written out.
            let grid: Vec<usize> = (0..=n - 2 * m).step_by(d).collect();
            let direct: f64 = grid
                .iter()
                .map(|&k| (s[k + 2 * m] - 2.0 * s[k + m] + s[k]).powi(2))
                .sum::<f64>()
                / (2.0 * (m * m) as f64 * grid.len() as f64);
            assert_eq!(t.terms, grid.len(), "m {m}");
            let got = t.sum / (2.0 * (m * m) as f64 * t.terms as f64);
            assert!(
                (got / direct - 1.0).abs() < 1e-9,
                "m {m}: {got} vs {direct}"
            );
            if d == 1 {
                // On every k it is the overlapping estimator itself.
                let (v, terms) = f.unwrap();
                assert_eq!(terms, t.terms);
                assert!((got / v - 1.0).abs() < 1e-9, "m {m}: {got} vs {v}");
            }
        }
    }

    #[test]
    fn a_streamed_replicate_is_its_samples_pushed_at_once() {
        use crate::signal::normals::NormalStream;
        // Lengths around the block: a partial last block, an exact one, a tiny record.
        for n in [
            3 * REPLICATE_CHUNK + 917,
            2 * REPLICATE_CHUNK - 1,
            2 * REPLICATE_CHUNK,
            70,
        ] {
            let factors = [1usize, 4, 16, 64, 1024];
            let sigma = 0.7;
            let got =
                StridedReplicate::new(&factors).run(n, sigma, NormalStream::from_key(9), None);
            let mut y = vec![0.0; n];
            NormalStream::from_key(9).fill(&mut y);
            y.iter_mut().for_each(|v| *v *= sigma);
            let mut rep = StridedReplicate::new(&factors);
            rep.push_values(0, &plain_cumsum(&y));
            for (t, g) in rep.taus.iter().zip(&got) {
                let want =
                    (t.terms > 0).then(|| t.sum / (2.0 * (t.m * t.m) as f64 * t.terms as f64));
                match (g, want) {
                    (Some(a), Some(b)) => {
                        assert!((a / b - 1.0).abs() < 1e-9, "n {n}, m {}: {a} vs {b}", t.m)
                    }
                    (a, b) => assert_eq!(a.is_some(), b.is_some(), "n {n}, m {}", t.m),
                }
            }
        }
        // The quarters' running sums against one running sum.
        for len in [0usize, 3, 4, 4096, 4099] {
            let y: Vec<f64> = (0..len).map(|i| ((i * 7919) % 101) as f64 - 50.3).collect();
            let mut out = vec![0.0; len];
            let last = running_sum(2.5, 1.0, &y, &mut out);
            let mut t = 2.5;
            for (o, v) in out.iter().zip(&y) {
                t += v;
                assert!((o - t).abs() <= 1e-9 * t.abs().max(1.0), "len {len}");
            }
            assert!((last - t).abs() <= 1e-9 * t.abs().max(1.0));
        }
    }

    /// The residue windows' sums against the sums written out, beside factors of the tile
    /// path, on a record that holds two multiples of the column and a partial window.
    #[test]
    fn the_far_factors_summed_by_residue_windows_are_the_sums_written_out() {
        use crate::signal::normals::NormalStream;
        let n = 2 * RESIDUE_COLUMN + RESIDUE_COLUMN / 3 + 17;
        let mut y = vec![0.0; n];
        NormalStream::from_key(11).fill(&mut y);
        for (i, v) in y.iter_mut().enumerate() {
            *v = 1.0 + *v + 1e-6 * i as f64;
        }
        let s = cumulative_sum(&y);
        let factors = [RESIDUE_COLUMN, 3, RESIDUE_COLUMN + 5, 1];
        let got = oavar_many(&s, &factors);
        for (&m, g) in factors.iter().zip(&got) {
            let terms = s.len() - 2 * m;
            let mut direct = 0.0;
            for k in 0..terms {
                direct += (s[k + 2 * m] - 2.0 * s[k + m] + s[k]).powi(2);
            }
            let want = direct / (2.0 * (m * m) as f64 * terms as f64);
            let (v, t) = g.expect("a valid factor");
            assert_eq!(t, terms, "m {m}");
            assert!((v / want - 1.0).abs() < 1e-12, "m {m}: {v} vs {want}");
        }
        // A multiple of the column beyond half the record: no term.
        assert_eq!(
            oavar_many(&s, &[2 * RESIDUE_COLUMN + RESIDUE_COLUMN / 2])[0],
            None
        );
    }

    #[test]
    fn a_replicate_has_the_same_bits_on_either_path() {
        use crate::model::params::SlowNoise;
        use crate::signal::noise::SlowAxis;
        use crate::signal::normals::NormalStream;
        if !crate::signal::wide::has_avx2() {
            eprintln!("no AVX2 here: one path only");
            return;
        }
        let (n, sigma_w) = (5 * REPLICATE_CHUNK + 77, 0.3);
        let factors = [16usize, 32, 64, 256, 4096];
        let slow = SlowNoise {
            instability_floor_mps2: 0.02,
            instability_band_s: (0.05, 50.0),
            gauss_markov: (0.0, 0.0),
            random_walk_mps2_rthz: 0.01,
        };
        let run = |with_slow: bool| {
            let axis = with_slow
                .then(|| SlowAxis::with_bank(&slow, 1, 2, 0, 1e-3, sigma_w * sigma_w, &|_| true));
            StridedReplicate::new(&factors).run(n, sigma_w, NormalStream::from_key(4), axis)
        };
        for with_slow in [false, true] {
            let wide = run(with_slow);
            let base = crate::signal::wide::baseline(|| run(with_slow));
            let bits =
                |v: &[Option<f64>]| v.iter().map(|x| x.map(f64::to_bits)).collect::<Vec<_>>();
            assert_eq!(bits(&wide), bits(&base), "slow noise {with_slow}");
            assert!(wide.iter().all(|v| v.is_some_and(|x| x > 0.0)));
        }
    }

    /// The strided estimator's variance against the overlapping one's, over R = 400 white
    /// records of 2¹⁴ samples at m = 64 and 256 (strides 4 and 16): at most 2 % larger,
    /// checked at 3 jackknife standard errors of the ratio (which the test also requires
    /// to be below 1 %, so that the check can fail).
    #[test]
    fn strided_avar_loses_under_two_percent_of_precision() {
        use crate::signal::normals::NormalStream;
        let (records, n) = (400, 1 << 14);
        for m in [64usize, 256] {
            let mut pairs = Vec::with_capacity(records);
            let mut y = vec![0.0; n];
            for r in 0..records {
                NormalStream::from_key(1000 + r as u64).fill(&mut y);
                let full = oavar_many(&cumulative_sum(&y), &[m])[0].unwrap().0;
                let mut rep = StridedReplicate::new(&[m]);
                rep.push_values(0, &plain_cumsum(&y));
                let t = &rep.taus[0];
                pairs.push((t.sum / (2.0 * (m * m) as f64 * t.terms as f64), full));
            }
            let ratio = |p: &[(f64, f64)]| {
                let var = |f: &dyn Fn(&(f64, f64)) -> f64| {
                    let k = p.len() as f64;
                    let mean = p.iter().map(f).sum::<f64>() / k;
                    p.iter().map(|x| (f(x) - mean).powi(2)).sum::<f64>() / (k - 1.0)
                };
                var(&|x| x.0) / var(&|x| x.1)
            };
            let all = ratio(&pairs);
            let loo: Vec<f64> = (0..records)
                .map(|i| {
                    let mut p = pairs.clone();
                    p.remove(i);
                    ratio(&p)
                })
                .collect();
            let mean = loo.iter().sum::<f64>() / records as f64;
            let se = ((records - 1) as f64 / records as f64
                * loo.iter().map(|r| (r - mean).powi(2)).sum::<f64>())
            .sqrt();
            eprintln!(
                "m {m}, stride {}: variance ratio {all:.4} ± {se:.4}",
                StridedReplicate::stride(m)
            );
            assert!(se < 0.01, "m {m}: ratio's standard error {se}");
            assert!(all < 1.02 + 3.0 * se, "m {m}: ratio {all} ± {se}");
        }
    }

    #[test]
    fn cumulative_sum_in_place_is_bit_identical() {
        // Lengths around the block size, and one long enough for the parallel path.
        for &n in &[
            2usize,
            7,
            CS_BLOCK - 1,
            CS_BLOCK,
            CS_BLOCK + 1,
            3 * CS_BLOCK + 5,
            (1 << 20) + 3,
        ] {
            let y: Vec<f64> = (0..n)
                .map(|i| ((i as f64) * 0.618_033_988_75).fract() * 3.0 - 1.2 + 1e-3 * i as f64)
                .collect();
            let copy = cumulative_sum(&y);
            let mut own = y.clone();
            cumulative_sum_in_place(&mut own);
            assert_eq!(own.len(), n + 1);
            assert!(
                copy.iter()
                    .zip(&own)
                    .all(|(a, b)| a.to_bits() == b.to_bits()),
                "n = {n}"
            );
        }
    }

    #[test]
    fn octaves_stop_at_half_the_record() {
        assert_eq!(octave_factors(8), vec![1, 2, 4]);
        assert_eq!(octave_factors(7), vec![1, 2]);
        assert_eq!(octave_factors(2), vec![1]);
        assert!(octave_factors(1).is_empty());
    }
}
