//! Slow noise processes: bias instability, Gauss–Markov bias, acceleration random walk,
//! turn-on bias — each exactly discretised, each on its own stream.
//!
//! White noise (velocity random walk) lives in the engine ([`crate::signal::sim`]): one draw per
//! sample, σ = ν·√(f_s/2) for a one-sided density ν, or, behind an output filter, the
//! filter's exact Ornstein–Uhlenbeck update ([`crate::signal::chain`]).
//!
//! # Gauss–Markov (Ornstein–Uhlenbeck) term
//!
//! A first-order Gauss–Markov process of standard deviation σ and correlation time T,
//! sampled every h seconds, is exactly the AR(1) recursion
//!
//! ```text
//! x_{k+1} = φ·x_k + σ·√(1 − φ²)·ε_k,      φ = exp(−h/T),  ε_k ~ N(0, 1),  x_0 ~ N(0, σ²)
//! ```
//!
//! and its Allan variance is (e.g. IEEE Std 952-1997, annex C; El-Sheimy et al., IEEE
//! TIM 57(1), 2008, eq. 14)
//!
//! ```text
//! AVAR_GM(τ) = (2σ²T/τ)·[1 − (T/2τ)·(3 − 4e^{−τ/T} + e^{−2τ/T})]
//! ```
//!
//! # Bias instability
//!
//! A flat Allan floor (flicker noise, PSD ∝ 1/f) is made as a sum of Gauss–Markov terms
//! with correlation times spaced geometrically (ratio [`INSTABILITY_POLE_RATIO`]) from
//! below to above the requested band [τ_lo, τ_hi], all of equal variance — the classic
//! "sum of Lorentzians" approximation of 1/f noise. The common variance is chosen so that
//! the geometric mean of the analytic ADEV over the band equals the requested floor;
//! [`InstabilityDesign::ripple`] reports how flat it is (≤ ±3 % over 3 decades).
//! Terms updated every sample (T < 32 sample intervals) are **averaged over the sample
//! interval** ([`averaged_gm`]), as an integrating output filter does: point-sampled, a
//! term with T ≲ 1/f_s would act as white noise at its full variance (at 1 Hz the
//! ADEV(1 s) overshot the floor 1.67×); averaged, each term has exactly the continuous
//! Allan variance at τ = m/f_s, so the floor is flat from τ = max(1/f_s, τ_lo) at any rate.
//! Convention: the figure is the **ADEV floor** (what datasheets' Allan plots show),
//! floor = 0.664·B with B the flicker coefficient of IEEE Std 952
//! (√(2·ln2/π) = 0.6643).
//!
//! # Random walk
//!
//! Acceleration (bias) random walk of coefficient K (m/s²·√Hz = m/s^2.5):
//! b(t + h) = b(t) + K·√h·ε, AVAR = K²τ/3.
//!
//! # Multirate evaluation
//!
//! A slow term is updated exactly every m samples (h = m·Δt) and linearly interpolated
//! between updates; its value is exact at the update instants. m is the largest power of
//! two with m·Δt ≤ T/64 (Gauss–Markov: the interpolation lowers the term's variance by
//! at most (1 − e^{−1/64})/2 < 0.8 %) or, for the random walk, with the omitted Brownian
//! bridge variance K²·h/4 ≤ 1 % of the white-noise variance (so every ADEV point moves by
//! < 0.5 %). This keeps the per-sample cost of all slow terms at one addition per axis.

use rand_distr::{Distribution, StandardNormal};

use crate::signal::normals::{ClassicNormals, NormalStream};
use crate::stream::{key, stream, Process};

/// Ratio of successive correlation times of the bias-instability terms.
pub const INSTABILITY_POLE_RATIO: f64 = 3.0;

pub use crate::model::params::{SlowNoise, FLICKER_FLOOR_PER_B};

/// The Gauss–Markov terms that make a bias-instability floor.
#[derive(Debug, Clone, PartialEq)]
pub struct InstabilityDesign {
    /// (σ m/s², T s) of each term.
    pub terms: Vec<(f64, f64)>,
    /// The band, s.
    pub band_s: (f64, f64),
}

/// Allan variance of a Gauss–Markov process (σ, T) at τ.
pub fn gm_avar(sigma: f64, t_c: f64, tau: f64) -> f64 {
    let x = tau / t_c;
    if x < 0.1 {
        // Series 2σ²·(x/3 − x²/4 + 7x³/60 − x⁴/24 + 31x⁵/2520), x = τ/T: the closed form
        // cancels catastrophically for small x; truncation error < 1e-7 relative here.
        let p = x
            * (1.0 / 3.0 + x * (-0.25 + x * (7.0 / 60.0 + x * (-1.0 / 24.0 + x * 31.0 / 2520.0))));
        return 2.0 * sigma * sigma * p;
    }
    2.0 * sigma * sigma / x * (1.0 - (3.0 - 4.0 * (-x).exp() + (-2.0 * x).exp()) / (2.0 * x))
}

impl InstabilityDesign {
    /// Designs the terms for an ADEV floor `floor` over `band_s` (τ_lo < τ_hi).
    ///
    /// Correlation times run from τ_lo/10 to 3·τ_hi in steps of
    /// [`INSTABILITY_POLE_RATIO`]. Starting from equal variances (1/f), each term's
    /// variance is corrected by (floor / ADEV(τ_k))², with τ_k = 1.89·T_k (where a
    /// Gauss–Markov ADEV peaks) clamped into the band, until the ADEV is flat; 60
    /// iterations leave a ripple below 0.2 % over the band.
    pub fn new(floor: f64, band_s: (f64, f64)) -> InstabilityDesign {
        let (lo, hi) = band_s;
        let t0 = lo / 10.0;
        let n = ((3.0 * hi / t0).ln() / INSTABILITY_POLE_RATIO.ln()).ceil() as usize + 1;
        let times: Vec<f64> = (0..n)
            .map(|k| t0 * INSTABILITY_POLE_RATIO.powi(k as i32))
            .collect();
        let mut var = vec![floor * floor; n];
        for _ in 0..60 {
            for k in 0..n {
                let tau = (1.89 * times[k]).clamp(lo, hi);
                let avar: f64 = times
                    .iter()
                    .zip(&var)
                    .map(|(&t, &v)| gm_avar(v.sqrt(), t, tau))
                    .sum();
                var[k] *= (floor * floor / avar).sqrt();
            }
        }
        InstabilityDesign {
            terms: times
                .iter()
                .zip(&var)
                .map(|(&t, &v)| (v.sqrt(), t))
                .collect(),
            band_s,
        }
    }

    /// Analytic ADEV of the sum at τ.
    pub fn adev(&self, tau: f64) -> f64 {
        self.terms
            .iter()
            .map(|&(s, t)| gm_avar(s, t, tau))
            .sum::<f64>()
            .sqrt()
    }

    fn band_taus(&self) -> impl Iterator<Item = f64> + '_ {
        let (lo, hi) = self.band_s;
        let n = 200;
        (0..=n).map(move |i| lo * (hi / lo).powf(i as f64 / n as f64))
    }

    /// Largest relative deviation of the analytic ADEV from `floor` over the band.
    pub fn ripple(&self, floor: f64) -> f64 {
        self.band_taus()
            .map(|t| (self.adev(t) / floor - 1.0).abs())
            .fold(0.0, f64::max)
    }
}

/// Exact one-step law of a Gauss–Markov process (σ, T) and its **average over the step**
/// h: with a = h/T, φ = e^{−a}, given the state x at the start,
///
/// ```text
/// x' = φ·x + n₁,           Var n₁ = σ²(1 − φ²)
/// ȳ  = x·(1 − φ)/a + n₂,   Var n₂ = (2σ²/a²)·(a − 2(1 − φ) + (1 − φ²)/2)
///                          Cov(n₁, n₂) = σ²(1 − φ)²/a
/// ```
///
/// (the integral of the Ornstein–Uhlenbeck SDE dx = −x/T dt + √(2σ²/T) dW over the step).
/// A sample that is the interval's average (what an integrating output filter delivers)
/// has at τ = m·h exactly the continuous Allan variance [`gm_avar`] — so a floor designed
/// with it is flat from τ = h, where a point sample of a term with T ≲ h would add white
/// noise at its full variance. Returns (φ, k = (1 − φ)/a, and the Cholesky factors l₁₁,
/// l₂₁, l₂₂ of the (n₁, n₂) covariance).
pub fn averaged_gm(sigma: f64, t_c: f64, h: f64) -> (f64, f64, f64, f64, f64) {
    let a = h / t_c;
    let one_m_phi = -(-a).exp_m1();
    let phi = 1.0 - one_m_phi;
    let one_m_phi2 = -(-2.0 * a).exp_m1();
    let s2 = sigma * sigma;
    let var_x = s2 * one_m_phi2;
    let var_y = 2.0 * s2 / (a * a) * (a - 2.0 * one_m_phi + 0.5 * one_m_phi2);
    let cov = s2 * one_m_phi * one_m_phi / a;
    let l11 = var_x.sqrt();
    let l21 = if l11 > 0.0 { cov / l11 } else { 0.0 };
    let l22 = (var_y - l21 * l21).max(0.0).sqrt();
    (phi, one_m_phi / a, l11, l21, l22)
}

/// One slow term, exactly updated every `m` samples and linearly interpolated between.
#[derive(Debug, Clone)]
struct Term {
    kind: Kind,
    /// Update interval, samples (a power of two).
    m: u64,
    /// 1/m.
    inv_m: f64,
    /// Value at the last update instant.
    at: f64,
    /// Value at the next update instant.
    next: f64,
    /// The term's stream: `rand_distr`'s standard normals on its own Xoshiro256++
    /// ([`ClassicNormals`]: the same draws, bit for bit).
    rng: ClassicNormals,
}

#[derive(Debug, Clone, Copy)]
enum Kind {
    /// AR(1): x' = φx + q·ε.
    GaussMarkov { phi: f64, q: f64 },
    /// Gauss–Markov term averaged over each sample interval (updated every sample): the
    /// state x' = φx + l₁₁ε₁ and the output y = k·x + l₂₁ε₁ + l₂₂ε₂ (see
    /// [`averaged_gm`]); `x` is the state.
    AveragedGm {
        phi: f64,
        k: f64,
        l11: f64,
        l21: f64,
        l22: f64,
        x: f64,
    },
    /// b' = b + q·ε.
    RandomWalk { q: f64 },
}

impl Term {
    fn advance(&mut self) {
        let e: f64 = self.rng.next_normal();
        self.at = self.next;
        self.next = match self.kind {
            Kind::GaussMarkov { phi, q } => phi * self.at + q * e,
            Kind::RandomWalk { q } => self.at + q * e,
            Kind::AveragedGm {
                phi,
                k,
                l11,
                l21,
                l22,
                ref mut x,
            } => {
                let e2: f64 = self.rng.next_normal();
                let y = k * *x + l21 * e + l22 * e2;
                *x = phi * *x + l11 * e;
                y
            }
        };
    }
    /// `deltas.len()` updates in a row, each one's change of [`Term::slope`] written to
    /// `deltas`: the same operations as that many calls of [`Term::advance`], with the kind
    /// matched once.
    #[inline]
    fn advance_recording(&mut self, deltas: &mut [f64]) {
        let inv_m = self.inv_m;
        let mut next = self.next;
        // The generator and the slope as locals, not behind `&mut self`: in registers, not
        // stored and reloaded every update (the same generator, the same bits).
        let mut rng = self.rng.clone();
        // The slope before each update is the one after the previous: carried, not
        // recomputed (the same value, the same bits).
        let mut slope = (next - self.at) * inv_m;
        let mut at = self.at;
        match &mut self.kind {
            Kind::GaussMarkov { phi, q } => {
                let (phi, q) = (*phi, *q);
                for d in deltas.iter_mut() {
                    let e: f64 = rng.next_normal();
                    let new_next = phi * next + q * e;
                    let new = (new_next - next) * inv_m;
                    *d = new - slope;
                    slope = new;
                    (at, next) = (next, new_next);
                }
            }
            Kind::RandomWalk { q } => {
                let q = *q;
                for d in deltas.iter_mut() {
                    let e: f64 = rng.next_normal();
                    let new_next = next + q * e;
                    let new = (new_next - next) * inv_m;
                    *d = new - slope;
                    slope = new;
                    (at, next) = (next, new_next);
                }
            }
            Kind::AveragedGm {
                phi,
                k,
                l11,
                l21,
                l22,
                x,
            } => {
                let (phi, k, l11, l21, l22) = (*phi, *k, *l11, *l21, *l22);
                let mut xs = *x;
                for d in deltas.iter_mut() {
                    let e: f64 = rng.next_normal();
                    let e2: f64 = rng.next_normal();
                    let y = k * xs + l21 * e + l22 * e2;
                    xs = phi * xs + l11 * e;
                    let new = (y - next) * inv_m;
                    *d = new - slope;
                    slope = new;
                    (at, next) = (next, y);
                }
                *x = xs;
            }
        }
        self.rng = rng;
        (self.at, self.next) = (at, next);
    }

    fn slope(&self) -> f64 {
        // m is a power of two, so multiplying by 1/m is exact (same bits as dividing).
        (self.next - self.at) * self.inv_m
    }
}

/// The sum of an axis's slow terms, sample by sample.
#[derive(Debug, Clone)]
pub struct SlowAxis {
    terms: Vec<Term>,
    /// Sample index of the current position.
    index: u64,
    /// The total at the last update instant (a multiple of [`SlowAxis::step`]) at or before
    /// `index`, every change due there applied, and the
    /// per-sample slope from there on: sample i's value is base + slope·(i − instant).
    base: f64,
    slope: f64,
    /// Work space of [`SlowAxis::fill`]: per term, the slope changes of its updates in the
    /// piece being filled, in time order.
    deltas: Vec<Vec<f64>>,
    /// Work space: per [`RESYNC`] instant of the piece, each term's (value, slope) there.
    snaps: Vec<(f64, f64)>,
}

/// Gauss–Markov terms averaged over each sample interval, simulated together: per term
/// the exact step of [`averaged_gm`], x' = φx + l₁₁ε₁ and the interval's average
/// ȳ = k·x + l₂₁ε₁ + l₂₂ε₂, each term started from its stationary law (x₀ = σ·ε). Four
/// terms side by side (padded with silent ones), their ε drawn four lanes at a time.
/// Made by [`SlowAxis::with_bank`].
#[derive(Debug, Clone)]
pub(crate) struct AveragedBank {
    /// Per group of four terms: φ, k, l₁₁, l₂₁, l₂₂ and the state x, lane by lane.
    groups: Vec<[[f64; 4]; 6]>,
    normals: NormalStream,
    /// Work space: a piece's draws, eight per sample per group.
    draws: Vec<f64>,
}

/// Which bias-instability terms [`SlowAxis::with_bank`] makes, by their index k in the
/// floor's design ([`InstabilityDesign::terms`]).
type TermFilter<'a> = dyn Fn(usize) -> bool + 'a;

/// Samples an [`AveragedBank`] makes per batch of draws.
const BANK_PIECE: usize = 512;

impl AveragedBank {
    fn new(terms: &[(f64, f64)], dt_s: f64, mut normals: NormalStream) -> AveragedBank {
        let groups = terms
            .chunks(4)
            .map(|quad| {
                let mut g = [[0.0; 4]; 6];
                for (l, &(sigma, t_c)) in quad.iter().enumerate() {
                    let (phi, k, l11, l21, l22) = averaged_gm(sigma, t_c, dt_s);
                    let x0 = sigma * normals.next_normal();
                    for (row, v) in g.iter_mut().zip([phi, k, l11, l21, l22, x0]) {
                        row[l] = v;
                    }
                }
                g
            })
            .collect();
        AveragedBank {
            groups,
            normals,
            draws: Vec::new(),
        }
    }

    /// Adds the terms' next `out.len()` interval averages (m/s²) to `out`.
    // Indexed loops on purpose: the four lanes of parallel arrays.
    #[allow(clippy::needless_range_loop)]
    pub(crate) fn add_to(&mut self, out: &mut [f64]) {
        for piece in out.chunks_mut(BANK_PIECE) {
            for g in &mut self.groups {
                self.draws.resize(8 * piece.len(), 0.0);
                self.normals.fill(&mut self.draws);
                let [phi, k, l11, l21, l22, x] = g;
                let mut xs = *x;
                for (o, e) in piece.iter_mut().zip(self.draws.chunks_exact(8)) {
                    let mut y = [0.0; 4];
                    for l in 0..4 {
                        let (e1, e2) = (e[l], e[4 + l]);
                        y[l] = k[l] * xs[l] + l21[l] * e1 + l22[l] * e2;
                        xs[l] = phi[l] * xs[l] + l11[l] * e1;
                    }
                    *o += (y[0] + y[1]) + (y[2] + y[3]);
                }
                *x = xs;
            }
        }
    }
}

/// Samples between exact recomputations of a slow axis's total (a power of two).
const RESYNC: u64 = 4096;

/// Samples [`SlowAxis::fill`] handles at a time (bounds its work space).
pub(crate) const FILL_PIECE: usize = 4096;

/// Largest power of two not above `x` (≥ 1).
fn pow2_floor(x: f64) -> u64 {
    if x < 2.0 {
        1
    } else {
        1u64 << (x.log2().floor() as u32).min(40)
    }
}

/// The next samples of `A` axes in lockstep, from position `p` to `q` of each of `outs`,
/// `off` samples after the last update instant: each axis's total there plus its slope
/// times the samples since, v = base + slope·(off + j). Each value is computed from the
/// instant's total, not from the sample before it, so the samples carry no chain of
/// additions; each axis's values are those it would get alone.
// Indexed loops on purpose: parallel per-axis arrays, indexed by axis.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn write_run<const A: usize>(
    outs: &mut [&mut [f64]; A],
    (p, q): (usize, usize),
    off: u64,
    (base, slope): (&[f64; A], &[f64; A]),
) {
    // Signed counts: a signed 64-bit integer converts to f64 in one instruction (an
    // unsigned one does not without AVX-512); off + j < 2⁶³.
    let off = off as i64;
    for a in 0..A {
        for (j, v) in (off..).zip(outs[a][p..q].iter_mut()) {
            *v = base[a] + slope[a] * j as f64;
        }
    }
}

/// The instant step of [`SlowAxis::fill`] on `A` axes in lockstep: at the instant, each
/// axis's total moves on by `step` times the slope in force (a power of two: one
/// rounding) and the slope by the instant's change.
// Indexed loops on purpose: parallel per-axis arrays, indexed by axis.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn instant<const A: usize>(base: &mut [f64; A], slope: &mut [f64; A], change: [f64; A], step: f64) {
    for a in 0..A {
        base[a] += slope[a] * step;
        slope[a] += change[a];
    }
}

/// `count` instants `N` samples apart on `A` axes in lockstep, each followed by its `N`
/// samples, all within `outs` from `p` on: at each, [`instant`] with the next of each axis's
/// `changes`, then base + slope·j, j = 0 … N − 1 (the j as constants: one vector
/// multiplication and addition per axis and instant for N = 4).
// Indexed loops on purpose: parallel per-axis arrays, indexed by axis.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn instants_run<const N: usize, const A: usize>(
    outs: &mut [&mut [f64]; A],
    p: usize,
    changes: [&[f64]; A],
    (base, slope): (&mut [f64; A], &mut [f64; A]),
) {
    let count = changes[0].len();
    let js: [f64; N] = std::array::from_fn(|j| j as f64);
    // Each axis's samples of the run, their bounds checked once here.
    let w = outs.each_mut().map(|o| &mut o[p..p + count * N]);
    for k in 0..count {
        instant(
            base,
            slope,
            std::array::from_fn(|a| changes[a][k]),
            N as f64,
        );
        for a in 0..A {
            let o: &mut [f64; N] = (&mut w[a][k * N..k * N + N]).try_into().expect("N values");
            for j in 0..N {
                o[j] = base[a] + slope[a] * js[j];
            }
        }
    }
}

/// Instants [`instants_run_avx2_4`] takes at a time: its work space, 16 KB, stays in the L1
/// cache.
#[cfg(target_arch = "x86_64")]
const RUN_BATCH: usize = 256;

/// [`instants_run`] for N = 4 and A ≤ 4 written out in AVX2, in two passes over a batch of
/// instants: the axes' totals and slopes side by side in one vector each (the chain from
/// one instant to the next is then one vector addition for each), stored per instant;
/// then each sample quad from the stored total and slope, broadcast from memory (loads,
/// not shuffles), by one vector multiplication and addition. The same operations on the
/// same operands, so the same bits.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
// Indexed loops on purpose: parallel per-axis arrays, indexed by axis.
#[allow(clippy::needless_range_loop)]
unsafe fn instants_run_avx2_4<const A: usize>(
    outs: &mut [&mut [f64]; A],
    p: usize,
    changes: [&[f64]; A],
    (base, slope): (&mut [f64; A], &mut [f64; A]),
) {
    use std::arch::x86_64::*;
    const { assert!(A <= 4, "four axes to a vector") };
    let count = changes[0].len();
    assert!(changes.iter().all(|c| c.len() == count));
    let w = outs.each_mut().map(|o| &mut o[p..p + count * 4]);
    let lanes =
        |v: &[f64; A]| -> [f64; 4] { std::array::from_fn(|a| if a < A { v[a] } else { 0.0 }) };
    // SAFETY (the loads and stores of this function): each within its array or slice, as
    // the comments say.
    let mut b = unsafe { _mm256_loadu_pd(lanes(base).as_ptr()) };
    let mut s = unsafe { _mm256_loadu_pd(lanes(slope).as_ptr()) };
    let (four, js) = (_mm256_set1_pd(4.0), _mm256_set_pd(3.0, 2.0, 1.0, 0.0));
    // Per instant of the batch: the totals (lanes 0 … 3), then the slopes (4 … 7); each
    // slot written before it is read (not zeroed first: 16 KB per call).
    let mut stored = [const { std::mem::MaybeUninit::<[f64; 8]>::uninit() }; RUN_BATCH];
    for k0 in (0..count).step_by(RUN_BATCH) {
        let n = RUN_BATCH.min(count - k0);
        for (k, slot) in stored[..n].iter_mut().enumerate() {
            let c: [f64; 4] = std::array::from_fn(|a| if a < A { changes[a][k0 + k] } else { 0.0 });
            b = _mm256_add_pd(b, _mm256_mul_pd(s, four));
            s = _mm256_add_pd(s, unsafe { _mm256_loadu_pd(c.as_ptr()) });
            let slot = slot.as_mut_ptr().cast::<f64>();
            unsafe {
                _mm256_storeu_pd(slot, b);
                _mm256_storeu_pd(slot.add(4), s);
            }
        }
        for (k, slot) in stored[..n].iter().enumerate() {
            let slot = slot.as_ptr().cast::<f64>();
            for a in 0..A {
                // slot[a], slot[4 + a]: a < A ≤ 4, written above; w[a][4(k0 + k) .. + 4]
                // within count·4.
                unsafe {
                    let v = _mm256_add_pd(
                        _mm256_broadcast_sd(&*slot.add(a)),
                        _mm256_mul_pd(_mm256_broadcast_sd(&*slot.add(4 + a)), js),
                    );
                    _mm256_storeu_pd(w[a].as_mut_ptr().add(4 * (k0 + k)), v);
                }
            }
        }
    }
    let (mut bo, mut so) = ([0.0; 4], [0.0; 4]);
    unsafe {
        _mm256_storeu_pd(bo.as_mut_ptr(), b);
        _mm256_storeu_pd(so.as_mut_ptr(), s);
    }
    *base = std::array::from_fn(|a| bo[a]);
    *slope = std::array::from_fn(|a| so[a]);
}

/// The first multiple of `m` (a power of two) after `i`.
#[inline]
fn next_multiple(i: u64, m: u64) -> u64 {
    (i | (m - 1)) + 1
}

impl SlowAxis {
    /// Builds the terms of `noise` for `axis` of part `part` under `seed`, at sample interval
    /// `dt_s`; `white_var` is the white-noise variance per sample (for the random-walk
    /// update interval).
    pub fn new(
        noise: &SlowNoise,
        seed: u64,
        part: u64,
        axis: usize,
        dt_s: f64,
        white_var: f64,
    ) -> SlowAxis {
        Self::build(noise, seed, part, axis, dt_s, white_var, None)
    }

    /// The same model as [`SlowAxis::new`], with the terms it would average over the sample
    /// interval (those updated every sample) left out of the axis and made an
    /// [`AveragedBank`] instead, whose draws come four lanes at a time from a
    /// [`NormalStream`] of the process [`Process::AveragedInstability`]: the same law
    /// (each term's exact step and average, [`averaged_gm`]), other random numbers, and a
    /// few times cheaper where those terms dominate the cost. The sum of the two is what a
    /// simulation that need not match [`SlowAxis::new`]'s values (the Allan fit's
    /// bootstrap) uses. Only the bias-instability terms k for which `keep(k)` holds are made
    /// (those left out draw nothing; those kept draw what they would with all).
    pub(crate) fn with_bank(
        noise: &SlowNoise,
        seed: u64,
        part: u64,
        axis: usize,
        dt_s: f64,
        white_var: f64,
        keep: &TermFilter<'_>,
    ) -> (SlowAxis, AveragedBank) {
        let mut averaged = Vec::new();
        let ax = Self::build(
            noise,
            seed,
            part,
            axis,
            dt_s,
            white_var,
            Some((&mut averaged, keep)),
        );
        let normals = NormalStream::new(seed, part, axis, Process::AveragedInstability);
        (ax, AveragedBank::new(&averaged, dt_s, normals))
    }

    /// [`SlowAxis::new`]; where `bank` is given, the averaged terms' (σ, T) put in its list
    /// instead, and only the instability terms its filter keeps made.
    fn build(
        noise: &SlowNoise,
        seed: u64,
        part: u64,
        axis: usize,
        dt_s: f64,
        white_var: f64,
        mut bank: Option<(&mut Vec<(f64, f64)>, &TermFilter<'_>)>,
    ) -> SlowAxis {
        let mut terms = Vec::new();
        let mut gm = |sigma: f64, t_c: f64, process: Process| {
            let m = pow2_floor(t_c / (16.0 * dt_s));
            let phi = (-(m as f64) * dt_s / t_c).exp();
            let mut rng = ClassicNormals::from_key(key(seed, part, axis, process));
            let x0 = sigma * rng.next_normal();
            let mut t = Term {
                kind: Kind::GaussMarkov {
                    phi,
                    q: sigma * (1.0 - phi * phi).sqrt(),
                },
                m,
                inv_m: 1.0 / m as f64,
                at: 0.0,
                next: x0,
                rng,
            };
            t.advance();
            terms.push(t);
        };
        let mut averaged = Vec::new();
        if noise.instability_floor_mps2 > 0.0 {
            let d = InstabilityDesign::new(noise.instability_floor_mps2, noise.instability_band_s);
            for (k, &(s, t)) in d.terms.iter().enumerate() {
                let process = Process::Instability(k as u8);
                if bank.as_ref().is_some_and(|(_, keep)| !keep(k)) {
                    continue;
                }
                if pow2_floor(t / (16.0 * dt_s)) == 1 {
                    // Updated every sample: average it over the sample interval.
                    match bank.as_mut() {
                        Some((b, _)) => b.push((s, t)),
                        None => averaged.push((s, t, process)),
                    }
                } else {
                    gm(s, t, process);
                }
            }
        }
        if noise.gauss_markov.0 > 0.0 {
            gm(
                noise.gauss_markov.0,
                noise.gauss_markov.1,
                Process::GaussMarkov,
            );
        }
        for (sigma, t_c, process) in averaged {
            let (phi, k, l11, l21, l22) = averaged_gm(sigma, t_c, dt_s);
            let mut rng = ClassicNormals::from_key(key(seed, part, axis, process));
            let x0 = sigma * rng.next_normal();
            let mut t = Term {
                kind: Kind::AveragedGm {
                    phi,
                    k,
                    l11,
                    l21,
                    l22,
                    x: x0,
                },
                m: 1,
                inv_m: 1.0,
                at: 0.0,
                next: 0.0,
                rng,
            };
            t.advance();
            t.advance();
            terms.push(t);
        }
        if noise.random_walk_mps2_rthz > 0.0 {
            let k = noise.random_walk_mps2_rthz;
            // Interpolating over h omits the Brownian bridge, at most K²h/4 of variance;
            // kept ≤ 1 % of the white noise's Allan variance ν²/(2h) at τ = h:
            // h ≤ √0.02·ν/K, with ν² = 2·σ_w²·Δt.
            let nu = (2.0 * white_var * dt_s).sqrt();
            let m = if nu > 0.0 {
                pow2_floor(0.02f64.sqrt() * nu / k / dt_s).min(1 << 16)
            } else {
                1
            };
            let q = k * (m as f64 * dt_s).sqrt();
            let mut t = Term {
                kind: Kind::RandomWalk { q },
                m,
                inv_m: 1.0 / m as f64,
                at: 0.0,
                next: 0.0,
                rng: ClassicNormals::from_key(key(seed, part, axis, Process::RandomWalk)),
            };
            t.advance();
            terms.push(t);
        }
        terms.sort_by_key(|t| t.m);
        let deltas = vec![Vec::new(); terms.len()];
        let mut s = SlowAxis {
            terms,
            index: 0,
            base: 0.0,
            slope: 0.0,
            deltas,
            snaps: Vec::new(),
        };
        if s.is_active() {
            s.resync();
        }
        s
    }

    /// The exact total and slope at sample 0 (every term at its own update instant: the
    /// values are the terms' `at`, the slope the sum of theirs).
    fn resync(&mut self) {
        self.base = self
            .terms
            .iter()
            .map(|t| t.at + t.slope() * (self.index & (t.m - 1)) as f64)
            .sum();
        self.slope = self.terms.iter().map(Term::slope).sum();
    }

    /// Standard normal draws per sample, on average: Σ over the terms of (draws per update)
    /// / (samples per update) — one draw per update, two for a term averaged over the
    /// sample interval. What the slow noise costs in random numbers.
    pub fn draws_per_sample(&self) -> f64 {
        self.terms
            .iter()
            .map(|t| match t.kind {
                Kind::AveragedGm { .. } => 2.0 * t.inv_m,
                _ => t.inv_m,
            })
            .sum()
    }

    /// Whether the axis has any slow term.
    pub fn is_active(&self) -> bool {
        !self.terms.is_empty()
    }

    /// Moves an axis without slow noise on by `n` samples, as a fill of `n` zeros would.
    pub(crate) fn skip(&mut self, n: usize) {
        debug_assert!(!self.is_active(), "only an axis whose values are all zero");
        self.index += n as u64;
    }

    /// The step between the instants [`write_piece`] visits: the shortest update interval,
    /// at most [`RESYNC`]. Axes with the same step have their instants in common.
    fn step(&self) -> u64 {
        self.terms[0].m.min(RESYNC)
    }

    /// Each instant's slope change in (start, end] (`step` apart), in time order, in the
    /// first term's list ([`SlowAxis::changes`]): the sum of the recorded changes of the
    /// terms due there, in term order, the others' added into the first's. Only where the
    /// first term is due at every instant (its m is the step); otherwise its m is beyond
    /// [`RESYNC`], every instant is an exact recomputation, which sets the slope, and no
    /// change is read.
    fn gather(&mut self, start: u64, step: u64) {
        if self.terms[0].m != step {
            return;
        }
        let log_step = step.trailing_zeros();
        let first = start >> log_step;
        let (head, others) = self.deltas.split_at_mut(1);
        let sum = &mut head[0];
        for (t, deltas) in self.terms[1..].iter().zip(others.iter()) {
            if deltas.is_empty() {
                continue;
            }
            // The term's updates are at the multiples of its m in (start, end]: every
            // (m / step)-th instant from that of the first.
            let k0 = ((next_multiple(start, t.m) >> log_step) - first - 1) as usize;
            let stride = (t.m >> log_step) as usize;
            for (j, d) in deltas.iter().enumerate() {
                sum[k0 + j * stride] += d;
            }
        }
    }

    /// The slope changes of the piece's instants that are not exact recomputations, after
    /// [`SlowAxis::gather`]: the first term's list.
    fn changes(&self) -> &[f64] {
        &self.deltas[0]
    }

    /// Writes the next `out.len()` values (m/s²).
    ///
    /// The instants are the multiples of the step s of the shortest update interval (at
    /// most 4096 samples). At an instant i the total moves on by s times the slope in force
    /// (one rounding: s is a power of two), then the terms due (those whose interval m
    /// divides i: with m a power of two and the terms sorted by m, a prefix of the list)
    /// advance, and the slope changes by each one's change, in term order (a due term's
    /// value is unchanged at its own instant: the interpolation reaches `next`). Sample
    /// i + j, j < s, is then total + slope·j: from the instant's total, not from the sample
    /// before, so the samples carry no chain of additions. Every 4096 samples the total
    /// and slope are recomputed exactly from the terms, so rounding cannot accumulate. The
    /// work is done a piece of 4096 samples at a time, in two passes: each term's updates
    /// in the piece (its draws in one loop, its own stream), then the samples, applying the
    /// recorded changes at each instant — the same operations in the same order as one
    /// sample at a time, so the same bits at any chunk size.
    #[inline]
    pub fn fill(&mut self, out: &mut [f64]) {
        if self.terms.is_empty() {
            out.fill(0.0);
            self.index += out.len() as u64;
            return;
        }
        for piece in out.chunks_mut(FILL_PIECE) {
            self.record(piece.len());
            write_piece([self], [piece]);
        }
    }

    /// [`SlowAxis::fill`] of three axes, `outs[i]` from `axes[i]`: the same values, bit for
    /// bit. Where the axes' instants coincide (the same shortest update interval: the usual
    /// case, one noise design on every axis, whatever each axis's random-walk interval) and
    /// they stand at the same sample, the samples of the three are written side by side,
    /// so that the three axes' chains of instants overlap; otherwise each axis is filled in
    /// turn.
    pub fn fill_three(axes: &mut [SlowAxis; 3], outs: [&mut [f64]; 3]) {
        let [a0, a1, a2] = axes;
        let same = |a: &SlowAxis, b: &SlowAxis| {
            a.is_active() && b.is_active() && a.index == b.index && a.step() == b.step()
        };
        let n = outs[0].len();
        let lockstep = same(a0, a1) && same(a0, a2) && outs.iter().all(|o| o.len() == n);
        if !lockstep {
            for (axis, out) in axes.iter_mut().zip(outs) {
                axis.fill(out);
            }
            return;
        }
        let [o0, o1, o2] = outs;
        for ((p0, p1), p2) in o0
            .chunks_mut(FILL_PIECE)
            .zip(o1.chunks_mut(FILL_PIECE))
            .zip(o2.chunks_mut(FILL_PIECE))
        {
            for a in [&mut *a0, &mut *a1, &mut *a2] {
                a.record(p0.len());
            }
            write_piece([&mut *a0, &mut *a1, &mut *a2], [p0, p1, p2]);
        }
    }

    /// Pass 1 of a piece of `len` samples from the current position: every term's updates
    /// at its instants in (start, end], their slope changes in `deltas`, and its state at
    /// each [`RESYNC`] instant there in `snaps`.
    fn record(&mut self, len: usize) {
        let start = self.index;
        let end = start + len as u64;
        let n_terms = self.terms.len();
        self.snaps.clear();
        let first_resync = next_multiple(start, RESYNC);
        let resyncs = if first_resync > end {
            0
        } else {
            ((end - first_resync) / RESYNC + 1) as usize
        };
        self.snaps.resize(resyncs * n_terms, (0.0, 0.0));
        for (ti, (t, deltas)) in self.terms.iter_mut().zip(&mut self.deltas).enumerate() {
            // Updates of this term in (start, end]: the multiples of m there.
            // m is a power of two: shifts, not divisions (a 64-bit division costs tens of
            // cycles, and this runs for every term of every piece).
            debug_assert!(t.m.is_power_of_two(), "intervals are powers of two");
            let log_m = t.m.trailing_zeros();
            let updates = ((end >> log_m) - (start >> log_m)) as usize;
            deltas.resize(updates, 0.0);
            if updates == 0 && resyncs == 0 {
                continue;
            }
            let mut filled = 0;
            let mut at = next_multiple(start, t.m);
            for r in 0..resyncs {
                let instant = first_resync + r as u64 * RESYNC;
                if at <= instant {
                    let count = (((instant - at) >> log_m) + 1) as usize;
                    t.advance_recording(&mut deltas[filled..filled + count]);
                    filled += count;
                    at += count as u64 * t.m;
                }
                self.snaps[r * n_terms + ti] = (t.at, t.slope());
            }
            t.advance_recording(&mut deltas[filled..]);
        }
    }
}

/// [`write_piece_as_built`], compiled for AVX2 where the CPU has it (the same operations,
/// the same bits: four samples of an axis per vector instruction).
fn write_piece<const A: usize>(axes: [&mut SlowAxis; A], outs: [&mut [f64]; A]) {
    #[cfg(target_arch = "x86_64")]
    if crate::signal::wide::avx2() {
        // SAFETY: the CPU has AVX2 (`wide::avx2`).
        return unsafe { write_piece_avx2(axes, outs) };
    }
    write_piece_as_built(axes, outs)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn write_piece_avx2<const A: usize>(axes: [&mut SlowAxis; A], outs: [&mut [f64]; A]) {
    write_piece_as_built(axes, outs)
}

/// Pass 2 of a piece, on `A` axes in lockstep, each after its [`SlowAxis::record`] of the
/// piece (`outs[a]` its samples; every axis at the same sample, with the same
/// [`SlowAxis::step`]): each axis's slope changes gathered per instant
/// ([`SlowAxis::gather`]), then the samples, the instants between two exact
/// recomputations in one tight loop ([`instants_run`]).
// Indexed loops on purpose: parallel per-axis arrays, indexed by axis.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn write_piece_as_built<const A: usize>(mut axes: [&mut SlowAxis; A], mut outs: [&mut [f64]; A]) {
    let start = axes[0].index;
    let len = outs[0].len();
    let end = start + len as u64;
    let step = axes[0].step();
    debug_assert!(axes.iter().all(|a| a.step() == step && a.index == start));
    for a in axes.iter_mut() {
        a.gather(start, step);
    }
    let mut base: [f64; A] = std::array::from_fn(|a| axes[a].base);
    let mut slope: [f64; A] = std::array::from_fn(|a| axes[a].slope);
    let log_step = step.trailing_zeros();
    // The samples before the first instant, `start & (step − 1)` after the last.
    let mut i = next_multiple(start, step);
    let mut p = (i.min(end) - start) as usize;
    write_run(&mut outs, (0, p), start & (step - 1), (&base, &slope));
    // Instant index k: the instant start − start mod step + (k + 1)·step.
    let mut k = 0usize;
    let mut resync = 0usize;
    while i <= end {
        // The instants before the next multiple of RESYNC, whose samples all lie within
        // the piece: a tight loop.
        let next_rs = (i + RESYNC - 1) & !(RESYNC - 1);
        let stop = next_rs.min((end + 1).saturating_sub(step));
        if stop > i {
            let count = ((stop - i + step - 1) >> log_step) as usize;
            let changes: [&[f64]; A] = std::array::from_fn(|a| &axes[a].changes()[k..k + count]);
            let state = (&mut base, &mut slope);
            match step {
                1 => instants_run::<1, A>(&mut outs, p, changes, state),
                2 => instants_run::<2, A>(&mut outs, p, changes, state),
                #[cfg(target_arch = "x86_64")]
                // SAFETY: the CPU has AVX2 (`wide::avx2`).
                4 if A <= 4 && crate::signal::wide::avx2() => unsafe {
                    instants_run_avx2_4(&mut outs, p, changes, state)
                },
                4 => instants_run::<4, A>(&mut outs, p, changes, state),
                8 => instants_run::<8, A>(&mut outs, p, changes, state),
                _ => {
                    for c in 0..count {
                        let change = std::array::from_fn(|a| changes[a][c]);
                        instant(&mut base, &mut slope, change, step as f64);
                        let q = p + c * step as usize;
                        write_run(&mut outs, (q, q + step as usize), 0, (&base, &slope));
                    }
                }
            }
            k += count;
            p += count * step as usize;
            i += count as u64 * step;
            continue;
        }
        // One instant: a multiple of RESYNC (the total and slope recomputed exactly), or one
        // whose samples reach the piece's end.
        if i & (RESYNC - 1) != 0 {
            let change = std::array::from_fn(|a| axes[a].changes()[k]);
            instant(&mut base, &mut slope, change, step as f64);
        } else {
            for a in 0..A {
                let ax = &*axes[a];
                let n_terms = ax.terms.len();
                let snaps = &ax.snaps[resync * n_terms..(resync + 1) * n_terms];
                base[a] = snaps
                    .iter()
                    .zip(&ax.terms)
                    .map(|(&(at, sl), t)| at + sl * (i & (t.m - 1)) as f64)
                    .sum();
                slope[a] = snaps.iter().map(|s| s.1).sum();
            }
            resync += 1;
        }
        let q = (p + step as usize).min(len);
        write_run(&mut outs, (p, q), 0, (&base, &slope));
        p = q;
        k += 1;
        i += step;
    }
    for a in 0..A {
        axes[a].base = base[a];
        axes[a].slope = slope[a];
        axes[a].index = end;
    }
}

/// Draws a per-run turn-on bias of 1σ `sigma` (m/s²) for `axis` (its own stream).
pub fn turn_on_bias(sigma: f64, seed: u64, part: u64, axis: usize) -> f64 {
    if sigma <= 0.0 {
        return 0.0;
    }
    let mut rng = stream(seed, part, axis, Process::TurnOnBias);
    sigma * <StandardNormal as Distribution<f64>>::sample(&StandardNormal, &mut rng)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gm_avar_limits() {
        // τ ≪ T: random-walk-like 2σ²τ/(3T); τ ≫ T: white-like 2σ²T/τ.
        let (s, t) = (2.0, 10.0);
        assert!((gm_avar(s, t, 1e-3) / (2.0 * s * s * 1e-3 / (3.0 * t)) - 1.0).abs() < 1e-3);
        assert!((gm_avar(s, t, 1e5) / (2.0 * s * s * t / 1e5) - 1.0).abs() < 1e-3);
        // continuity where the series hands over to the closed form
        let a = gm_avar(s, t, 0.0999999 * t);
        let b = gm_avar(s, t, 0.1000001 * t);
        assert!((a / b - 1.0).abs() < 1e-5);
    }

    #[test]
    fn instability_floor_is_flat_over_the_band() {
        for band in [(1.0, 100.0), (0.1, 1000.0), (1.0, 1000.0)] {
            let d = InstabilityDesign::new(1e-4, band);
            assert!(
                d.ripple(1e-4) < 0.005,
                "{band:?}: ripple {}",
                d.ripple(1e-4)
            );
        }
    }

    /// Overlapping ADEV of `y` at averaging factor m (plain definition).
    fn adev(y: &[f64], m: usize) -> f64 {
        let mut c = vec![0.0];
        for v in y {
            c.push(c.last().unwrap() + v);
        }
        let n = y.len() + 1 - 2 * m;
        let s: f64 = (0..n)
            .map(|k| (c[k + 2 * m] - 2.0 * c[k + m] + c[k]).powi(2))
            .sum();
        (s / (2.0 * (m * m) as f64 * n as f64)).sqrt()
    }

    #[test]
    fn averaged_term_has_the_continuous_allan_variance_at_every_sample_multiple() {
        // T = dt/2, dt, 4·dt: point samples would give AVAR(dt) = σ²(1 − e^{−dt/T}), the
        // average gives the continuous formula. 2¹⁸ samples: the relative standard
        // error of ADEV at m ≤ 4 is below 1/√(2·n/(3m)) ≈ 0.5 %; tolerance 4 of them.
        let n = 1usize << 18;
        for (i, &t_c) in [0.5, 1.0, 4.0].iter().enumerate() {
            let (phi, k, l11, l21, l22) = averaged_gm(1.0, t_c, 1.0);
            let mut t = Term {
                kind: Kind::AveragedGm {
                    phi,
                    k,
                    l11,
                    l21,
                    l22,
                    x: 0.7,
                },
                m: 1,
                inv_m: 1.0,
                at: 0.0,
                next: 0.0,
                rng: ClassicNormals::from_key(key(9, i as u64, 0, Process::Instability(0))),
            };
            let y: Vec<f64> = (0..n)
                .map(|_| {
                    t.advance();
                    t.at
                })
                .collect();
            for m in [1usize, 2, 4] {
                let want = gm_avar(1.0, t_c, m as f64).sqrt();
                let got = adev(&y, m);
                let se = (3.0 * m as f64 / (2.0 * n as f64)).sqrt();
                assert!(
                    (got / want - 1.0).abs() < 4.0 * se,
                    "T {t_c} m {m}: {got} vs {want}"
                );
            }
        }
    }

    #[test]
    fn a_bank_of_averaged_terms_has_their_summed_allan_variance() {
        // Five terms (two groups of four lanes, the second padded): the mean over 16
        // independent records of σ̂²(m) against Σ gm_avar, within 4 standard errors of
        // that mean taken from the records' own spread (t with 15 degrees of freedom:
        // a false alarm about once in a thousand runs per point).
        let terms = [(1.0, 0.5), (0.5, 1.0), (2.0, 4.0), (1.0, 0.25), (0.3, 2.0)];
        let (records, n) = (16usize, 1usize << 16);
        for m in [1usize, 2, 4] {
            let want: f64 = terms.iter().map(|&(s, t)| gm_avar(s, t, m as f64)).sum();
            let vars: Vec<f64> = (0..records)
                .map(|r| {
                    let normals = NormalStream::new(5, r as u64, 0, Process::AveragedInstability);
                    let mut bank = AveragedBank::new(&terms, 1.0, normals);
                    let mut y = vec![0.0; n];
                    bank.add_to(&mut y);
                    adev(&y, m).powi(2)
                })
                .collect();
            let k = records as f64;
            let mean = vars.iter().sum::<f64>() / k;
            let sd = (vars.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (k - 1.0)).sqrt();
            println!(
                "bank m {m}: mean σ̂² / Σ gm_avar = {:.4} ± {:.4} (1 s.e.)",
                mean / want,
                sd / k.sqrt() / want
            );
            assert!(
                (mean - want).abs() < 4.0 * sd / k.sqrt(),
                "m {m}: {mean} vs {want} (s.d. {sd})"
            );
        }
    }

    #[test]
    fn the_floor_with_its_fast_terms_banked_is_flat_from_the_first_sample() {
        // As the test below, the terms updated every sample drawn by an AveragedBank: the
        // axis and the bank together keep the floor (1e-4 over 1 … 1000 s at 1 Hz), and the
        // bank holds the terms the axis left out.
        let noise = one_hertz_floor();
        let whole = SlowAxis::new(&noise, 3, 0, 0, 1.0, 0.0);
        let (mut ax, mut bank) = SlowAxis::with_bank(&noise, 3, 0, 0, 1.0, 0.0, &|_| true);
        let averaged = |a: &SlowAxis| {
            a.terms
                .iter()
                .filter(|t| matches!(t.kind, Kind::AveragedGm { .. }))
                .count()
        };
        assert!(averaged(&whole) > 0);
        assert_eq!(averaged(&ax), 0);
        assert_eq!(ax.terms.len() + averaged(&whole), whole.terms.len());
        assert_eq!(bank.groups.len(), averaged(&whole).div_ceil(4));
        let mut y = vec![0.0; 1 << 20];
        ax.fill(&mut y);
        bank.add_to(&mut y);
        assert_floor_flat("banked floor", &y);
    }

    /// A floor of 1e-4 m/s² over 1 … 1000 s, nothing else.
    fn one_hertz_floor() -> SlowNoise {
        SlowNoise {
            instability_floor_mps2: 1e-4,
            instability_band_s: (1.0, 1000.0),
            gauss_markov: (0.0, 0.0),
            random_walk_mps2_rthz: 0.0,
        }
    }

    /// ADEV of the 1 Hz record `y` of [`one_hertz_floor`] at τ = 1, 2, 4 s within 2 % plus
    /// 3 standard errors of it (flicker EDF ≈ 5N/(4m)).
    fn assert_floor_flat(label: &str, y: &[f64]) {
        let n = y.len();
        for m in [1usize, 2, 4] {
            let got = adev(y, m) / 1e-4;
            let se = 1.0 / (2.0 * 5.0 * n as f64 / (4.0 * m as f64)).sqrt();
            println!(
                "{label} m {m}: ADEV / floor = {got:.4} (allowed 1 ± {:.4})",
                0.02 + 3.0 * se
            );
            assert!((got - 1.0).abs() < 0.02 + 3.0 * se, "m {m}: {got}");
        }
    }

    #[test]
    fn floor_is_flat_from_the_first_sample_at_one_hertz() {
        // Floor 1e-4 over 1 … 1000 s at 1 Hz (where point-sampled terms overshot ADEV(1 s)
        // by 1.67×): measured ADEV at τ = 1, 2, 4 s within 2 % plus 3 standard errors
        // (flicker EDF ≈ 5N/(4m) at N = 2²⁰).
        let mut ax = SlowAxis::new(&one_hertz_floor(), 3, 0, 0, 1.0, 0.0);
        let mut y = vec![0.0; 1 << 20];
        ax.fill(&mut y);
        assert_floor_flat("floor", &y);
    }

    /// The fill's definition, one sample at a time (at each instant the total moved on by
    /// the step times the slope, each due term advanced by a call, the slope changed by the
    /// sum of their changes; sample i is the last instant's total plus the slope times the
    /// samples since): the reference the batched [`SlowAxis::fill`] must match bit for
    /// bit.
    fn fill_reference(ax: &mut SlowAxis, out: &mut [f64]) {
        let step = ax.terms[0].m.min(RESYNC);
        for v in out {
            *v = ax.base + ax.slope * (ax.index & (step - 1)) as f64;
            ax.index += 1;
            let i = ax.index;
            if !i.is_multiple_of(step) {
                continue;
            }
            ax.base += ax.slope * step as f64;
            let mut due = Vec::new();
            for t in &mut ax.terms {
                if i & (t.m - 1) != 0 {
                    break;
                }
                let old = t.slope();
                t.advance();
                due.push(t.slope() - old);
            }
            if let Some((&first, rest)) = due.split_first() {
                ax.slope += rest.iter().fold(first, |c, d| c + d);
            }
            if i & (RESYNC - 1) == 0 {
                ax.base = ax
                    .terms
                    .iter()
                    .map(|t| t.at + t.slope() * (i & (t.m - 1)) as f64)
                    .sum();
                ax.slope = ax.terms.iter().map(Term::slope).sum();
            }
        }
    }

    /// Three designs the fill tests share, with their sample intervals: the fastest term
    /// updated every 4 samples (1 kHz) beside a random walk; averaged terms, a Gauss–Markov
    /// term and a walk (1 Hz); a lone slow Gauss–Markov term, updated beyond RESYNC.
    fn designs() -> [(SlowNoise, f64); 3] {
        [
            (
                SlowNoise {
                    instability_floor_mps2: 4e-4,
                    instability_band_s: (1.0, 1000.0),
                    gauss_markov: (0.0, 0.0),
                    random_walk_mps2_rthz: 3e-5,
                },
                1e-3,
            ),
            (
                SlowNoise {
                    instability_floor_mps2: 1e-3,
                    instability_band_s: (0.1, 100.0),
                    gauss_markov: (1e-3, 5.0),
                    random_walk_mps2_rthz: 1e-4,
                },
                1.0,
            ),
            (
                SlowNoise {
                    instability_floor_mps2: 0.0,
                    instability_band_s: (1.0, 1000.0),
                    gauss_markov: (1e-3, 2000.0),
                    random_walk_mps2_rthz: 0.0,
                },
                1e-3,
            ),
        ]
    }

    /// Samples the fill tests write: several pieces and RESYNC instants, and a ragged end.
    const TEST_LEN: usize = 3 * FILL_PIECE + 2 * RESYNC as usize + 77;

    /// The ways the fill tests cut [`TEST_LEN`] samples: whole, pieces of 1, and odd pieces
    /// shorter and longer than FILL_PIECE (cycled).
    fn piece_plans() -> [Vec<usize>; 3] {
        [vec![TEST_LEN], vec![1; 5000], vec![3, 4093, 1, 4097, 13000]]
    }

    /// Calls `fill(len)` for consecutive pieces of `n` samples cut as `plan` says (cycled).
    fn in_pieces(n: usize, plan: &[usize], mut fill: impl FnMut(usize)) {
        let mut left = n;
        for len in plan.iter().cycle() {
            if left == 0 {
                break;
            }
            let len = (*len).min(left);
            fill(len);
            left -= len;
        }
    }

    fn same_bits(a: &[f64], b: &[f64]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
    }

    #[test]
    fn batched_fill_is_the_one_instant_at_a_time_fill_bit_for_bit() {
        // Rates where the fastest term updates every 4 samples (1 kHz), every sample with
        // averaged terms (1 Hz), and only every 2¹⁶ samples, beyond RESYNC (a lone slow
        // Gauss–Markov term at 1 kHz), and a random walk updated every few samples, alone
        // or beside another term; pieces of 1, odd and longer than FILL_PIECE.
        let cases = designs().into_iter().chain([(
            SlowNoise {
                instability_floor_mps2: 0.0,
                instability_band_s: (1.0, 1000.0),
                gauss_markov: (0.0, 0.0),
                random_walk_mps2_rthz: 1e-2,
            },
            1e-3,
        )]);
        // A random walk updated every 1, 2 and 8 samples beside a slow Gauss–Markov term
        // (m = ⌊0.063 / K⌋ rounded down to a power of two here).
        let walks = [0.05, 0.025, 0.007].map(|k| {
            (
                SlowNoise {
                    instability_floor_mps2: 0.0,
                    instability_band_s: (1.0, 1000.0),
                    gauss_markov: (1e-3, 50.0),
                    random_walk_mps2_rthz: k,
                },
                1e-3,
            )
        });
        let cases: Vec<_> = cases.into_iter().chain(walks).collect();
        for (c, (noise, dt)) in cases.iter().enumerate() {
            let fresh = SlowAxis::new(noise, 5, 1, c % 3, *dt, 1e-4);
            if c >= 4 {
                assert_eq!(fresh.terms[0].m, [1, 2, 8][c - 4], "case {c}");
            }
            let mut reference = fresh.clone();
            let mut want = vec![0.0; TEST_LEN];
            fill_reference(&mut reference, &mut want);
            // Both paths: AVX2 where the CPU has it (the AVX2 kernel of four-sample steps),
            // and the baseline build.
            for (plan, baseline) in piece_plans()
                .into_iter()
                .flat_map(|p| [(p.clone(), false), (p, true)])
            {
                let mut ax = fresh.clone();
                let mut got = Vec::new();
                let mut run = || {
                    in_pieces(TEST_LEN, &plan, |len| {
                        let mut buf = vec![0.0; len];
                        ax.fill(&mut buf);
                        got.extend(buf);
                    })
                };
                if baseline {
                    crate::signal::wide::baseline(run);
                } else {
                    run();
                }
                assert!(
                    same_bits(&want, &got),
                    "case {c}, pieces {:?}, baseline {baseline}",
                    &plan[..plan.len().min(5)]
                );
            }
        }
    }

    #[test]
    fn three_axes_in_lockstep_are_each_axis_alone_bit_for_bit() {
        // One design on all three axes (lockstep: 1 kHz with fast terms, 1 Hz with averaged
        // terms, a lone slow term beyond RESYNC), and designs that differ between axes
        // (their instants differ: each axis in turn); pieces of 1, odd and longer than
        // FILL_PIECE, and starting from different positions.
        let [(a, _), (b, _), (c, _)] = designs();
        let none = SlowNoise {
            instability_floor_mps2: 0.0,
            gauss_markov: (0.0, 0.0),
            ..c
        };
        // The random walk's interval follows each axis's white noise: with a noisier z
        // (as on the ADXL335) its walk updates half as often, and the axes still go in
        // lockstep (their two shortest intervals agree).
        let (w, wz) = ([1e-4; 3], [1e-4, 1e-4, 4e-4]);
        let cases = [
            ([a, a, a], 1e-3, w, true),
            ([a, a, a], 1e-3, wz, true),
            ([b, b, b], 1.0, w, true),
            ([c, c, c], 1e-3, w, true),
            ([a, b, a], 1e-3, w, false),
            ([a, a, none], 1e-3, w, false),
            ([none, none, none], 1e-3, w, false),
        ];
        for (k, (noise, dt, white, lockstep)) in cases.iter().enumerate() {
            let fresh: [SlowAxis; 3] =
                std::array::from_fn(|i| SlowAxis::new(&noise[i], 7, 2, i, *dt, white[i]));
            let together = fresh
                .iter()
                .all(|x| x.is_active() && fresh[0].is_active() && x.step() == fresh[0].step());
            assert_eq!(together, *lockstep, "case {k}");
            if k == 1 {
                let walk = |x: &SlowAxis| {
                    let walk = x
                        .terms
                        .iter()
                        .find(|t| matches!(t.kind, Kind::RandomWalk { .. }));
                    walk.map(|t| t.m)
                };
                assert!(
                    walk(&fresh[2]) > walk(&fresh[0]),
                    "z's walk updates less often"
                );
            }
            let want: Vec<Vec<f64>> = fresh
                .iter()
                .map(|ax| {
                    let mut ax = ax.clone();
                    let mut v = vec![0.0; TEST_LEN];
                    ax.fill(&mut v);
                    v
                })
                .collect();
            for plan in piece_plans() {
                let mut axes = fresh.clone();
                let mut got = [Vec::new(), Vec::new(), Vec::new()];
                in_pieces(TEST_LEN, &plan, |len| {
                    let mut bufs = [vec![0.0; len], vec![0.0; len], vec![0.0; len]];
                    let [b0, b1, b2] = &mut bufs;
                    SlowAxis::fill_three(&mut axes, [b0, b1, b2]);
                    for (g, b) in got.iter_mut().zip(bufs) {
                        g.extend(b);
                    }
                });
                for i in 0..3 {
                    assert!(
                        same_bits(&want[i], &got[i]),
                        "case {k}, axis {i}, pieces {:?}",
                        &plan[..3]
                    );
                }
            }
        }
        // Axes at different positions are filled in turn, each from where it stands.
        let mut axes: [SlowAxis; 3] =
            std::array::from_fn(|i| SlowAxis::new(&a, 7, 2, i, 1e-3, 1e-4));
        let mut lone = axes.clone();
        let mut skip = vec![0.0; 5];
        axes[1].fill(&mut skip);
        lone[1].fill(&mut skip);
        let mut bufs = [vec![0.0; 999], vec![0.0; 999], vec![0.0; 999]];
        let [b0, b1, b2] = &mut bufs;
        SlowAxis::fill_three(&mut axes, [b0, b1, b2]);
        for (ax, b) in lone.iter_mut().zip(&bufs) {
            let mut v = vec![0.0; 999];
            ax.fill(&mut v);
            assert_eq!(v, *b);
        }
    }

    #[test]
    fn slow_axis_is_chunk_invariant() {
        let n = SlowNoise {
            instability_floor_mps2: 1e-3,
            instability_band_s: (0.1, 100.0),
            gauss_markov: (1e-3, 5.0),
            random_walk_mps2_rthz: 1e-4,
        };
        let mut a = SlowAxis::new(&n, 1, 0, 2, 0.01, 1e-6);
        let mut b = a.clone();
        let mut va = vec![0.0; 5000];
        a.fill(&mut va);
        let mut vb = Vec::new();
        for len in [1, 7, 300, 1000, 3692] {
            let mut c = vec![0.0; len];
            b.fill(&mut c);
            vb.extend(c);
        }
        assert_eq!(va, vb);
    }
}
