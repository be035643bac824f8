//! The one-pole output filter's recursion, eight samples at a time.
//!
//! Each axis's filter is z_j = a·z_{j−1} + u_j with u_j = (1 − a)·x_j + q·ε_j (the exact
//! discretisation of the RC stage with its own noise; docs/MODEL.md). Stepped one sample at
//! a time, that is a chain of dependent operations per sample that no vector unit can
//! shorten. Here the samples after the first (which starts the filter stationary) are taken
//! in groups of eight: samples 1 … 7 make the first group, then 8 … 15 and so on, counted
//! from the run's start. Within a group of inputs u₀ … u₇, with z the output before it:
//!
//! 1. s_k = u_k + c_k·u_{k−1} on each half of four (k = 0 … 3 and 4 … 7), where c_k is a and
//!    0 at the half's first lane (whose "previous" is itself);
//! 2. Q_k = s_k + d_k·s_{k−2} on each half, d_k = a² on its last two lanes and 0 on its
//!    first two (whose term is the half's first s);
//! 3. P_k = Q_k for k < 4 and P_k = Q_k + a^{k−3}·Q₃ for k ≥ 4;
//! 4. z_k = a^{k+1}·z + P_k (a² = a·a, a³ = a²·a, a⁴ = a²·a², a^{4+i} = a⁴·a^i).
//!
//! This is the recursion unrolled (P_k = Σ_{i ≤ k} a^{k−i}·u_i), rounded differently: the
//! values differ from one-at-a-time stepping by rounding only, typically a few units in the
//! last place (a test bounds the difference by 16·ε·M/(1 − a), M the largest |z| or |u|).
//! The chain of dependent operations between groups is one multiplication, one addition
//! and one lane broadcast per eight samples. The terms with a zero coefficient are added
//! on every path (x + 0·y = x for finite x and y, up to the sign of a zero x), and every
//! path — AVX-512, AVX2, the scalar code — does the same operations on the same operands in
//! the same order, so the bits depend neither on the path nor on how a run is cut into
//! calls (a group cut by the end of a call is finished by the next, from the state kept
//! here).

use crate::signal::chain::clamp_fast;

/// One 3-axis sample, m/s².
type Sample = [f64; 3];

/// Per-axis constants of the recursion and of what follows it (saturation, axis mask).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Constants {
    /// a = e^{−Δt/τ} (0 on an unfiltered axis).
    pub a: [f64; 3],
    /// 1 − a (1 on an unfiltered axis).
    pub b: [f64; 3],
    /// q, the filter noise per standard normal draw (0 on an unfiltered axis).
    pub q: [f64; 3],
    /// a^{k+1}, k = 0 … 7 (a, a², …, a⁸).
    pub pow: [[f64; 8]; 3],
    /// Saturation bounds (±∞ with saturation off).
    pub lo: [f64; 3],
    pub hi: [f64; 3],
    /// 1 on an axis the part has, 0 on one it lacks.
    pub mask: [f64; 3],
}

impl Constants {
    /// The constants for filter coefficients `a`, `b` = 1 − a, `q` per axis.
    pub fn new(
        a: [f64; 3],
        b: [f64; 3],
        q: [f64; 3],
        lo: [f64; 3],
        hi: [f64; 3],
        mask: [f64; 3],
    ) -> Constants {
        let pow = a.map(|a| {
            let a2 = a * a;
            let (a3, a4) = (a2 * a, a2 * a2);
            [a, a2, a3, a4, a4 * a, a4 * a2, a4 * a3, a4 * a4]
        });
        Constants {
            a,
            b,
            q,
            pow,
            lo,
            hi,
            mask,
        }
    }

    /// Saturation and mask of axis `i`'s filter output.
    #[inline(always)]
    fn finish(&self, z: f64, i: usize) -> f64 {
        clamp_fast(z, self.lo[i], self.hi[i]) * self.mask[i]
    }
}

/// Samples per group.
const G: usize = 8;

/// Where the recursion stands between calls.
#[derive(Debug, Clone, Copy)]
pub(crate) struct State {
    /// z before the current group, per axis.
    z0: [f64; 3],
    /// The current group's inputs so far, u[axis][k].
    u: [[f64; G]; 3],
    /// How many of the current group's samples are done.
    r: usize,
    /// The current group's length: G − 1 for the first (samples 1 … 7), then G.
    len: usize,
}

impl State {
    /// The state after the first sample, whose output (before saturation) is `z`.
    pub fn started(z: [f64; 3]) -> State {
        State {
            z0: z,
            u: [[0.0; G]; 3],
            r: 0,
            len: G - 1,
        }
    }
}

impl Default for State {
    fn default() -> State {
        State::started([0.0; 3])
    }
}

/// A group's outputs (before saturation) from z before it and its inputs `u`, by the
/// operations of the module's documentation (inputs not yet known may be anything finite:
/// output k depends only on u₀ … u_k).
#[inline(always)]
fn group(a: f64, pow: &[f64; G], z: f64, u: &[f64; G]) -> [f64; G] {
    // Step 1's and step 2's lanes and coefficients, as the vector code has them.
    const T1: [usize; G] = [0, 0, 1, 2, 4, 4, 5, 6];
    const T2: [usize; G] = [0, 0, 0, 1, 4, 4, 4, 5];
    let c1 = |k: usize| if k.is_multiple_of(4) { 0.0 } else { a };
    let c2 = |k: usize| if k % 4 < 2 { 0.0 } else { pow[1] };
    let s: [f64; G] = std::array::from_fn(|k| u[k] + c1(k) * u[T1[k]]);
    let mut p: [f64; G] = std::array::from_fn(|k| s[k] + c2(k) * s[T2[k]]);
    for k in 4..G {
        p[k] += pow[k - 4] * p[3];
    }
    std::array::from_fn(|k| pow[k] * z + p[k])
}

/// Steps the filters over `out.len()` samples with model outputs `x` and filter draws `e`
/// (each at least that long), writing the saturated, masked outputs to `out`.
pub(crate) fn run(
    c: &Constants,
    st: &mut State,
    x: [&[f64]; 3],
    e: [&[f64]; 3],
    out: &mut [Sample],
) {
    let m = out.len();
    let mut j = 0;
    // A group begun by an earlier call (or the first), sample by sample.
    while (st.r != 0 || st.len != G) && j < m {
        one(c, st, x, e, j, &mut out[j]);
        j += 1;
    }
    let whole = (m - j) / G * G;
    let (xs, es) = (x.map(|v| &v[j..j + whole]), e.map(|v| &v[j..j + whole]));
    groups(c, &mut st.z0, xs, es, &mut out[j..j + whole]);
    j += whole;
    while j < m {
        one(c, st, x, e, j, &mut out[j]);
        j += 1;
    }
}

/// Sample `j` as the next of the current group.
#[inline(always)]
fn one(c: &Constants, st: &mut State, x: [&[f64]; 3], e: [&[f64]; 3], j: usize, slot: &mut Sample) {
    let r = st.r;
    let done = r + 1 == st.len;
    for i in 0..3 {
        st.u[i][r] = c.b[i] * x[i][j] + c.q[i] * e[i][j];
        let z = group(c.a[i], &c.pow[i], st.z0[i], &st.u[i])[r];
        if done {
            st.z0[i] = z;
        }
        slot[i] = c.finish(z, i);
    }
    if done {
        (st.r, st.len, st.u) = (0, G, [[0.0; G]; 3]);
    } else {
        st.r += 1;
    }
}

/// Whole groups (`out.len()` a multiple of eight), starting from z = `z0`, which is left at
/// the last output.
fn groups(c: &Constants, z0: &mut [f64; 3], x: [&[f64]; 3], e: [&[f64]; 3], out: &mut [Sample]) {
    #[cfg(target_arch = "x86_64")]
    {
        if crate::signal::wide::avx512() {
            // SAFETY: the CPU has AVX-512F and VL (`wide::avx512`).
            return unsafe { groups_avx512(c, z0, x, e, out) };
        }
        if crate::signal::wide::avx2() {
            // SAFETY: the CPU has AVX2 (`wide::avx2`).
            return unsafe { groups_avx2(c, z0, x, e, out) };
        }
    }
    groups_scalar(c, z0, x, e, out)
}

/// Three axes' values, one slice per axis.
type Axes<'a> = [&'a [f64]; 3];

/// The number of samples of `out`, checked to be whole groups with every axis's `x` and
/// `e` at least as long (what the vector paths' loads and stores rely on).
fn whole_groups(out: &[Sample], x: Axes, e: Axes) -> usize {
    let n = out.len();
    assert!(n.is_multiple_of(G) && (0..3).all(|i| x[i].len() >= n && e[i].len() >= n));
    n
}

/// [`groups`] one value at a time.
fn groups_scalar(
    c: &Constants,
    z0: &mut [f64; 3],
    x: [&[f64]; 3],
    e: [&[f64]; 3],
    out: &mut [Sample],
) {
    for (g, block) in out.chunks_exact_mut(G).enumerate() {
        for i in 0..3 {
            let j = G * g;
            let u: [f64; G] = std::array::from_fn(|k| c.b[i] * x[i][j + k] + c.q[i] * e[i][j + k]);
            let z = group(c.a[i], &c.pow[i], z0[i], &u);
            for (slot, zk) in block.iter_mut().zip(z) {
                slot[i] = c.finish(zk, i);
            }
            z0[i] = z[G - 1];
        }
    }
}

/// `[f(v[0]), f(v[1]), f(v[2])]` written out: the vector kernels' per-axis constants built
/// in the kernel itself (`array::map` is a function of its own, compiled without the
/// kernel's features: an out-of-line call per constant and call of the kernel).
macro_rules! per_axis {
    ($v:expr, $f:expr) => {{
        let (v, f) = (&$v, $f);
        [f(v[0]), f(v[1]), f(v[2])]
    }};
}

/// [`groups`] with AVX2: per axis and group two vectors of four inputs, steps 1 and 2 with
/// a lane permutation each, step 3 with the first half's last value broadcast, z carried as
/// a vector of four equal values; then the three axes' outputs rearranged into the samples'
/// values. The same operations on the same operands as [`groups_scalar`];
/// `clamp_fast(x, lo, hi)` is `min(hi, max(lo, x))` with `x` second, which is what both
/// instructions return on a tie or a NaN.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn groups_avx2(c: &Constants, z0: &mut [f64; 3], x: Axes, e: Axes, out: &mut [Sample]) {
    use std::arch::x86_64::*;
    let n = whole_groups(out, x, e);
    // SAFETY (every load and store below): j + 8 ≤ n, and every slice is at least n long;
    // `out`'s n samples are 3n contiguous values.
    let ld = |p: &[f64; 4]| unsafe { _mm256_loadu_pd(p.as_ptr()) };
    let quarter =
        |p: &[f64; G], k: usize| -> [f64; 4] { p[k..k + 4].try_into().expect("4 values") };
    let set = |v: f64| _mm256_set1_pd(v);
    let c1 = per_axis!(c.a, |a| _mm256_setr_pd(0.0, a, a, a));
    let c2 = per_axis!(c.pow, |p: [f64; G]| _mm256_setr_pd(0.0, 0.0, p[1], p[1]));
    let (b, q) = (per_axis!(c.b, set), per_axis!(c.q, set));
    let pow_lo = per_axis!(c.pow, |p: [f64; G]| ld(&quarter(&p, 0)));
    let pow_hi = per_axis!(c.pow, |p: [f64; G]| ld(&quarter(&p, 4)));
    let (lo, hi, mask) = (
        per_axis!(c.lo, set),
        per_axis!(c.hi, set),
        per_axis!(c.mask, set),
    );
    let mut z = per_axis!(z0, set);
    let flat = out.as_flattened_mut().as_mut_ptr();
    // Steps 1 and 2 on a half of four inputs.
    let half = |u: __m256d, i: usize| {
        let s = _mm256_add_pd(
            u,
            _mm256_mul_pd(c1[i], _mm256_permute4x64_pd::<0b10_01_00_00>(u)),
        );
        _mm256_add_pd(
            s,
            _mm256_mul_pd(c2[i], _mm256_permute4x64_pd::<0b01_00_00_00>(s)),
        )
    };
    for j in (0..n).step_by(G) {
        let mut o = [[_mm256_setzero_pd(); 3]; 2];
        for i in 0..3 {
            // k is 0 or 4: j + k + 4 ≤ n.
            let input = |k: usize| unsafe {
                let xv = _mm256_loadu_pd(x[i].as_ptr().add(j + k));
                let ev = _mm256_loadu_pd(e[i].as_ptr().add(j + k));
                _mm256_add_pd(_mm256_mul_pd(b[i], xv), _mm256_mul_pd(q[i], ev))
            };
            let p_lo = half(input(0), i);
            let q_hi = half(input(4), i);
            let p3 = _mm256_permute4x64_pd::<0b11_11_11_11>(p_lo);
            let p_hi = _mm256_add_pd(q_hi, _mm256_mul_pd(pow_lo[i], p3));
            let z_lo = _mm256_add_pd(_mm256_mul_pd(pow_lo[i], z[i]), p_lo);
            let z_hi = _mm256_add_pd(_mm256_mul_pd(pow_hi[i], z[i]), p_hi);
            z[i] = _mm256_permute4x64_pd::<0b11_11_11_11>(z_hi);
            let fin = |v| _mm256_mul_pd(_mm256_min_pd(hi[i], _mm256_max_pd(lo[i], v)), mask[i]);
            o[0][i] = fin(z_lo);
            o[1][i] = fin(z_hi);
        }
        for (h, [ox, oy, oz]) in o.into_iter().enumerate() {
            // Axes X, Y, Z of four samples into x0 y0 z0 x1 | y1 z1 x2 y2 | z2 x3 y3 z3.
            let xy_lo = _mm256_unpacklo_pd(ox, oy); // x0 y0 x2 y2
            let xy_hi = _mm256_unpackhi_pd(ox, oy); // x1 y1 x3 y3
            let zx = _mm256_unpacklo_pd(oz, xy_hi); // z0 x1 z2 x3
            let yz = _mm256_unpackhi_pd(xy_hi, oz); // y1 z1 y3 z3
            unsafe {
                let p = flat.add(3 * (j + 4 * h));
                _mm256_storeu_pd(p, _mm256_permute2f128_pd::<0x20>(xy_lo, zx));
                _mm256_storeu_pd(p.add(4), _mm256_blend_pd::<0b1100>(yz, xy_lo));
                _mm256_storeu_pd(p.add(8), _mm256_permute2f128_pd::<0x31>(zx, yz));
            }
        }
    }
    for i in 0..3 {
        z0[i] = _mm256_cvtsd_f64(z[i]);
    }
}

/// [`groups`] with AVX-512: per axis and group one vector of the eight inputs, each step a
/// lane permutation (step 3's addition masked to the second half), z carried as a vector of
/// eight equal values; then the three axes' outputs rearranged into the eight samples'
/// twenty-four values by two-source permutations. The same operations on the same operands
/// as [`groups_scalar`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,avx512f,avx512vl")]
unsafe fn groups_avx512(c: &Constants, z0: &mut [f64; 3], x: Axes, e: Axes, out: &mut [Sample]) {
    use std::arch::x86_64::*;
    let n = whole_groups(out, x, e);
    // SAFETY (every load and store below): as in `groups_avx2`.
    let set = |v: f64| _mm512_set1_pd(v);
    let idx = |k: [i64; 8]| _mm512_setr_epi64(k[0], k[1], k[2], k[3], k[4], k[5], k[6], k[7]);
    let c1 = per_axis!(c.a, |a| _mm512_setr_pd(0.0, a, a, a, 0.0, a, a, a));
    let c2 = per_axis!(c.pow, |p: [f64; G]| {
        _mm512_setr_pd(0.0, 0.0, p[1], p[1], 0.0, 0.0, p[1], p[1])
    });
    let c3 = per_axis!(c.pow, |p: [f64; G]| {
        _mm512_setr_pd(0.0, 0.0, 0.0, 0.0, p[0], p[1], p[2], p[3])
    });
    let (b, q) = (per_axis!(c.b, set), per_axis!(c.q, set));
    let pow = per_axis!(c.pow, |p: [f64; G]| unsafe { _mm512_loadu_pd(p.as_ptr()) });
    let (lo, hi, mask) = (
        per_axis!(c.lo, set),
        per_axis!(c.hi, set),
        per_axis!(c.mask, set),
    );
    let (t1, t2) = (idx([0, 0, 1, 2, 4, 4, 5, 6]), idx([0, 0, 0, 1, 4, 4, 4, 5]));
    let (t3, t7) = (idx([3; 8]), idx([7; 8]));
    // The samples' values from the axes' vectors X, Y, Z (sources 0 … 7 and 8 … 15 of the
    // two-source permutations are X's and Y's lanes; Z's are put in under a mask).
    let (xy0, z0i) = (
        idx([0, 8, 0, 1, 9, 0, 2, 10]),
        idx([0, 0, 0, 0, 0, 1, 0, 0]),
    );
    let (xy1, z1i) = (
        idx([0, 3, 11, 0, 4, 12, 0, 5]),
        idx([2, 0, 0, 3, 0, 0, 4, 0]),
    );
    let (xy2, z2i) = (
        idx([13, 0, 6, 14, 0, 7, 15, 0]),
        idx([0, 5, 0, 0, 6, 0, 0, 7]),
    );
    let mut z = per_axis!(z0, set);
    let flat = out.as_flattened_mut().as_mut_ptr();
    for j in (0..n).step_by(G) {
        let mut o = [_mm512_setzero_pd(); 3];
        for i in 0..3 {
            let (xv, ev) = unsafe {
                (
                    _mm512_loadu_pd(x[i].as_ptr().add(j)),
                    _mm512_loadu_pd(e[i].as_ptr().add(j)),
                )
            };
            let u = _mm512_add_pd(_mm512_mul_pd(b[i], xv), _mm512_mul_pd(q[i], ev));
            let s = _mm512_add_pd(u, _mm512_mul_pd(c1[i], _mm512_permutexvar_pd(t1, u)));
            let p = _mm512_add_pd(s, _mm512_mul_pd(c2[i], _mm512_permutexvar_pd(t2, s)));
            let p = _mm512_mask_add_pd(
                p,
                0xF0,
                p,
                _mm512_mul_pd(c3[i], _mm512_permutexvar_pd(t3, p)),
            );
            let zk = _mm512_add_pd(_mm512_mul_pd(pow[i], z[i]), p);
            z[i] = _mm512_permutexvar_pd(t7, zk);
            o[i] = _mm512_mul_pd(_mm512_min_pd(hi[i], _mm512_max_pd(lo[i], zk)), mask[i]);
        }
        let [ox, oy, oz] = o;
        let v0 =
            _mm512_mask_permutexvar_pd(_mm512_permutex2var_pd(ox, xy0, oy), 0b0010_0100, z0i, oz);
        let v1 =
            _mm512_mask_permutexvar_pd(_mm512_permutex2var_pd(ox, xy1, oy), 0b0100_1001, z1i, oz);
        let v2 =
            _mm512_mask_permutexvar_pd(_mm512_permutex2var_pd(ox, xy2, oy), 0b1001_0010, z2i, oz);
        unsafe {
            let p = flat.add(3 * j);
            _mm512_storeu_pd(p, v0);
            _mm512_storeu_pd(p.add(8), v1);
            _mm512_storeu_pd(p.add(16), v2);
        }
    }
    for i in 0..3 {
        z0[i] = _mm512_cvtsd_f64(z[i]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::signal::wide;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    use rand_xoshiro::Xoshiro256PlusPlus;

    /// Three axes as the engine has them: a filtered one, a filtered one with saturation
    /// that the signal reaches, and an unfiltered one.
    fn constants() -> Constants {
        let a = [(-1.0f64 / 3.2).exp(), (-1.0f64 / 9.7).exp(), 0.0];
        Constants::new(
            a,
            a.map(|a| 1.0 - a),
            [0.013, 0.4, 0.0],
            [f64::NEG_INFINITY, -1.5, f64::NEG_INFINITY],
            [f64::INFINITY, 1.5, f64::INFINITY],
            [1.0, 1.0, 1.0],
        )
    }

    fn inputs(n: usize, seed: u64) -> ([Vec<f64>; 3], [Vec<f64>; 3]) {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut v = || -> Vec<f64> { (0..n).map(|_| StandardNormal.sample(&mut rng)).collect() };
        let x = [v(), v(), v()];
        let e = [v(), v(), v()];
        (x, e)
    }

    /// The filter run over `x`, `e` in calls of the given lengths (cycled), from z₀ = 0.25.
    fn filtered(
        c: &Constants,
        x: &[Vec<f64>; 3],
        e: &[Vec<f64>; 3],
        calls: &[usize],
    ) -> Vec<Sample> {
        let n = x[0].len();
        let mut out = vec![[0.0; 3]; n];
        let mut st = State::started([0.25, -0.5, 0.0]);
        let (mut j, mut k) = (0, 0);
        while j < n {
            let m = calls[k % calls.len()].min(n - j);
            let xs = [0, 1, 2].map(|i| &x[i][j..]);
            let es = [0, 1, 2].map(|i| &e[i][j..]);
            run(c, &mut st, xs, es, &mut out[j..j + m]);
            (j, k) = (j + m, k + 1);
        }
        out
    }

    fn bits(v: &[Sample]) -> Vec<[u64; 3]> {
        v.iter().map(|s| s.map(f64::to_bits)).collect()
    }

    #[test]
    fn the_bits_do_not_depend_on_how_a_run_is_cut_into_calls() {
        let c = constants();
        let (x, e) = inputs(3001, 1);
        let whole = bits(&filtered(&c, &x, &e, &[3001]));
        for calls in [
            &[1][..],
            &[3],
            &[7],
            &[8],
            &[9],
            &[5, 16, 2],
            &[256],
            &[13, 1, 64],
        ] {
            assert_eq!(bits(&filtered(&c, &x, &e, calls)), whole, "calls {calls:?}");
        }
        // The scalar code alone, in odd calls, too.
        let scalar = wide::baseline(|| bits(&filtered(&c, &x, &e, &[5, 16, 2])));
        assert_eq!(scalar, whole);
    }

    #[test]
    fn every_path_gives_the_same_bits() {
        let mut masked = constants();
        masked.mask = [1.0, 0.0, 1.0];
        for c in [constants(), masked] {
            same_bits_on_every_path(&c);
        }
    }

    fn same_bits_on_every_path(c: &Constants) {
        let (x, e) = inputs(4096, 2);
        let xs = [0, 1, 2].map(|i| &x[i][..]);
        let es = [0, 1, 2].map(|i| &e[i][..]);
        let path = |f: &dyn Fn(&mut [f64; 3], &mut [Sample])| {
            let mut z = [0.25, -0.5, 0.0];
            let mut out = vec![[0.0; 3]; 4096];
            f(&mut z, &mut out);
            (z.map(f64::to_bits), bits(&out))
        };
        let scalar = path(&|z, out| groups_scalar(c, z, xs, es, out));
        if wide::has_avx2() {
            // SAFETY: the CPU has AVX2.
            let avx2 = path(&|z, out| unsafe { groups_avx2(c, z, xs, es, out) });
            assert!(avx2 == scalar, "AVX2 against the scalar code");
        }
        if wide::has_avx512() {
            // SAFETY: the CPU has AVX-512F and VL.
            let avx512 = path(&|z, out| unsafe { groups_avx512(c, z, xs, es, out) });
            assert!(avx512 == scalar, "AVX-512 against the scalar code");
        }
    }

    /// Against z ← a·z + u one sample at a time: the two differ only by rounding. A group's
    /// output is a sum of terms a^i·u_j and a^k·z, and no path from an input or from a^k to
    /// the output goes through more than ten roundings (a⁸ takes three, then u, the three
    /// prefix steps and the last multiplication and addition); the terms' magnitudes sum to
    /// at most M/(1 − a), M the largest |z| or |u|. One-at-a-time stepping adds at most three
    /// roundings a step, decaying by a per step, so again at most 3·ε·M/(1 − a). To first
    /// order the difference is within 13·ε·M/(1 − a); 16 leaves room for the second order.
    /// A mistake in the regrouping would be of the size of the terms themselves. Run at
    /// τ/Δt = 3.2 and 9.7 (the constants) and at τ/Δt = 1000 (a close to 1).
    #[test]
    fn the_groups_agree_with_stepping_one_sample_at_a_time() {
        let slow = {
            let a = [(-1.0f64 / 1000.0).exp(), 0.0, 0.0];
            Constants::new(
                a,
                a.map(|a| 1.0 - a),
                [0.05, 0.0, 0.0],
                [0.0; 3],
                [0.0; 3],
                [1.0; 3],
            )
        };
        for mut c in [constants(), slow] {
            agree(&mut c);
        }
    }

    fn agree(c: &mut Constants) {
        (c.lo, c.hi) = ([f64::NEG_INFINITY; 3], [f64::INFINITY; 3]);
        let (x, e) = inputs(20_000, 3);
        let out = filtered(c, &x, &e, &[20_000]);
        for i in 0..3 {
            let mut z = [0.25, -0.5, 0.0][i];
            let (mut worst, mut scale) = (0.0f64, 0.0f64);
            for j in 0..x[0].len() {
                let u = c.b[i] * x[i][j] + c.q[i] * e[i][j];
                z = c.a[i] * z + u;
                worst = worst.max((out[j][i] - z).abs());
                scale = scale.max(z.abs()).max(u.abs());
            }
            let bound = 16.0 * f64::EPSILON * scale / (1.0 - c.a[i]);
            println!(
                "a = {:.6}: largest difference {worst:.3e}, bound {bound:.3e}",
                c.a[i]
            );
            assert!(worst <= bound, "axis {i}: {worst:e} > {bound:e}");
            if c.a[i] == 0.0 {
                // Unfiltered: z = u exactly.
                assert_eq!(worst, 0.0);
            } else {
                // The regrouping does change the rounding.
                assert!(worst > 0.0);
            }
        }
    }

    #[test]
    fn a_masked_axis_is_zero_and_saturation_holds() {
        let mut c = constants();
        c.mask = [1.0, 1.0, 0.0];
        let (x, e) = inputs(1000, 4);
        let out = filtered(&c, &x, &e, &[1000]);
        assert!(out.iter().all(|s| s[2] == 0.0 && s[1].abs() <= 1.5));
        assert!(
            out.iter().any(|s| s[1].abs() == 1.5),
            "the bound is reached"
        );
    }
}
