#!/usr/bin/env python3
"""Vectorised numpy implementation of accelsim's full ADXL335 chain (for bench/numpy_vs_rust.sh).

It computes what `accelsim simulate ADXL335 --instance worst --stage counts --supply 3V
--vref 3V --adc-bits 12 --bias-instability 40ug --instability-band 1s..1000s
--random-walk 3ug*rtHz --temperature ramp:25degC..85degC/3600s` computes (docs/MODEL.md,
crates/accelsim/src/signal/{sim,noise,chain}.rs, model/{params,part}.rs). With noise off
(--no-noise; accelsim --no-noise --no-slow-noise) it gives accelsim's counts sample for
sample: the coefficients, ΔT, the model, the filter recursion and the ADC rounding are
computed with the library's values and order of operations. With noise on the outputs
agree statistically, not bit for bit (numpy's PCG64 streams are not accelsim's
Xoshiro256++ streams):

    ΔT_k = T_start + (ΔT/Δt_ramp)·(k·Δt) − 25 °C
    u = f + C·f + n∘f∘f + B + (b_slow(t) + b_T·ΔT)
    x = (1 + ΔK/K + s_T·ΔT) ∘ u
    z_n = a·z_{n−1} + (1 − a)·x_n + √(1 − a²)·σ_z·ε_n,  z_0 = x_0 + σ_z·ε_0
          (a = exp(−Δt/RC), σ_z = ν·(1 + ΔK/K)/√(4·RC): the white noise through the RC,
           exactly, as an AR(1) run by scipy.signal.lfilter)
    y = clip(z, ±3.6 g);  V = clip(1.5 V + 0.3 V/g·y, 0.1 V, 2.8 V)
    counts = clip(round(V/3 V·4095), 0, 4095)   (round half away from zero, as chain.rs)

b_slow = bias instability (11 Gauss–Markov terms, T_k = 0.1 s·3^k, k = 0…10, variances
fitted to a flat 40 µg ADEV floor over 1…1000 s exactly as noise::InstabilityDesign does)
+ acceleration random walk K = 3 µg·√Hz. Two ways of evaluating it (--slow):

  exact      every term updated every sample: x_k ← φ·x_k + σ√(1−φ²)·ε (lfilter along
             time, all three axes in one call per term), random walk as a cumsum.
             33 AR(1) processes + 3 walks at 1 kHz: what "simulate each Gauss–Markov term"
             means without accelsim's multirate trick. The default.
  multirate  accelsim's own algorithm: each term updated exactly every m = 2^j samples
             (m·Δt ≤ T/16; the walk every ≤ 65536 samples), linearly interpolated between.
             The interpolants are summed on the finest update grid and interpolated once
             per axis to the output rate (np.interp), which gives the same values.

Worst instance as accelsim's `Part::new(Instance::Worst)` builds it (worst_adxl335):
B = 0.5/0.5/1.0 g, ΔK/K = 0.1, n = 2·0.3 %/3.6 g, s_T = 0.01 %/°C; off-diagonal C = N + k
with N = 0.1° and k = 1 % minus [θ]× of the package rotation θ = 1°·(1, 1, 1)/√3 (so
N_xy = N_yz = N_zx = 11.82 mrad, N_xz = N_yx = N_zy = −8.33 mrad); b_T solved so that the
zero-g output drifts by exactly 1 mg/°C (b_T = (1 mg/°C − s_T·B)/(1 + ΔK/K) = 0.864/0.864/
0.818 mg/°C); the filter resistor at its +bound (36.8 kΩ, not the 32 kΩ typical), C = 0.1 µF.
Gravity: the paper's Kyiv value 9.810616844245171 m/s² (accelsim --site kyiv
--gravity-model paper). Turn-on bias: the ADXL335 spec gives none, so 0 (as accelsim).

Output: an (N, 4) float64 array (t_s, ax_counts, ay_counts, az_counts), the same layout as
accelsim's NPY. Processing in chunks of --chunk samples bounds the temporaries; the
output array itself is held in memory (N·32 bytes). Default chunk 2^18 = 262144: on the
2-core bench machine 10^6-sample chunks were ~1.4–2× slower (each temporary is a fresh
24 MB mmap whose pages fault in every time), 2^16…2^18 were best.

Prints one JSON line on stdout: timings (s) and per-axis statistics of the counts
(mean, std, std of first differences, min, max; --no-stats leaves them out).
"""

import argparse
import json
import math
import sys
import time

T_IMPORT0 = time.perf_counter()
import numpy as np  # noqa: E402

try:
    from scipy.signal import lfilter  # noqa: E402

    HAVE_SCIPY = True
except ImportError:  # pragma: no cover - the bench script installs scipy
    HAVE_SCIPY = False
T_IMPORT = time.perf_counter() - T_IMPORT0

G0 = 9.80665  # standard gravity, m/s² (datasheet g)
G_KYIV = 9.810616844245171  # accelsim's paper gravity formula at Kyiv, m/s²


# --------------------------------------------------------------------------- the part
# Unit factors as accelsim's spec parser applies them (value · factor, crates/accelsim/src/
# spec/units.rs), so that every coefficient below has the library's bits.
MV_PER_G = 1e-3 / G0  # "mV/g" → V/(m/s²)
MG = 1e-3 * G0  # "mg" → m/s²
UG = 1e-6 * G0  # "ug" → m/s²
DEG = math.pi / 180.0  # "deg" → rad
PCT = 1e-2  # "%", "%FS", "%/degC"


def worst_adxl335():
    """Coefficients of accelsim's ADXL335 worst instance, SI (model/params.rs, model/part.rs).

    From the catalog figures (crates/accelsim/catalog/adxl335.toml), datasheet convention,
    every error at +bound, in the library's order of operations:
      K = 300 mV/g;  ΔK/K = max(330 − 300, 300 − 270)/300;  B = max(|V0 − V0_typ|)/K
      N = 0.1° and k = 1 % on every off-diagonal, minus [θ]× of the package rotation
          θ = 1°·(1, 1, 1)/√3 (all components at +1°, scaled to |θ| = 1°)
      n = 2·0.3 %/3.6 g;  s_T = 0.01 %/°C
      b_T = (D − s_T·B)/(1 + ΔK/K), D = 1 mg/°C: the zero-g tempco met at the output
      τ_f = R·C with R at its +bound (32 kΩ + 4.8 kΩ = 36.8 kΩ), C = 0.1 µF
    """
    k_typ = 300 * MV_PER_G
    dk = max(330 * MV_PER_G - k_typ, k_typ - 270 * MV_PER_G) / k_typ
    v0_band = [(1.35, 1.5, 1.65), (1.35, 1.5, 1.65), (1.2, 1.5, 1.8)]
    bias = np.array([max(hi - typ, typ - lo) / k_typ for lo, typ, hi in v0_band])
    rng_mps2 = 3.6 * G0
    scale_tc = 0.01 * PCT
    drift = 1 * MG  # zero-g tempco bound, at the output
    bias_tc = (drift - scale_tc * bias) / (1.0 + dk)
    n = np.full((3, 3), 0.1 * DEG)
    np.fill_diagonal(n, 0.0)
    pkg = 1 * DEG
    th = np.full(3, pkg)
    norm = math.sqrt(th[0] * th[0] + th[1] * th[1] + th[2] * th[2])
    if norm > pkg:
        th *= pkg / norm
    skew = np.array([[0.0, -th[2], th[1]], [th[2], 0.0, -th[0]], [-th[1], th[0], 0.0]])
    n -= skew
    k = np.full((3, 3), 1 * PCT)
    np.fill_diagonal(k, 0.0)
    r_typ, r_lo, r_hi = 32 * 1e3, 27.2 * 1e3, 36.8 * 1e3
    r_worst = r_typ + max(r_hi - r_typ, r_typ - r_lo)
    nl = 0.3 * PCT
    return dict(
        coupling=n + k,  # C = N + k
        quadratic=np.full(3, 2.0 * nl / rng_mps2),  # n = 2·NL/R
        bias=bias,
        scale=np.full(3, 1.0 + dk),  # 1 + ΔK/K
        bias_tempco=bias_tc,  # m/s² per K
        scale_tempco=np.full(3, scale_tc),  # per K
        density=np.array([150 * UG, 150 * UG, 300 * UG]),  # one-sided, m/s²/√Hz
        range=np.full(3, rng_mps2),
        tau_f=np.full(3, r_worst * (0.1 * 1e-6)),
        zero_v=np.full(3, 1.5 * 1.0),  # at Vs = 3 V (ratiometric, reference supply 3 V)
        sens_v=np.full(3, k_typ * 1.0),  # V per m/s²
        swing=(0.1 * 1.0, 2.8 * 1.0),
        t0_c=25.0,
    )


# ------------------------------------------------------------- bias-instability design
def gm_avar(sigma, t_c, tau):
    """Allan variance of a Gauss–Markov term (σ, T) at τ (vectorised over T)."""
    x = tau / t_c
    small = 2.0 * sigma**2 * x * (
        1 / 3 + x * (-0.25 + x * (7 / 60 + x * (-1 / 24 + x * 31 / 2520)))
    )
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        big = 2.0 * sigma**2 / x * (1.0 - (3.0 - 4.0 * np.exp(-x) + np.exp(-2 * x)) / (2 * x))
    return np.where(x < 0.1, small, big)


def instability_design(floor, band, ratio=3.0):
    """(σ_k, T_k) of the Gauss–Markov sum with a flat ADEV floor (noise::InstabilityDesign)."""
    lo, hi = band
    t0 = lo / 10.0
    n = math.ceil(math.log(3.0 * hi / t0) / math.log(ratio)) + 1
    times = t0 * ratio ** np.arange(n)
    var = np.full(n, floor * floor)
    for _ in range(60):
        for k in range(n):
            tau = min(max(1.89 * times[k], lo), hi)
            avar = gm_avar(np.sqrt(var), times, tau).sum()
            var[k] *= math.sqrt(floor * floor / avar)
    return np.sqrt(var), times


def pow2_floor(x):
    return 1 if x < 2.0 else 1 << min(int(math.floor(math.log2(x))), 40)


# ------------------------------------------------------------------------- slow noise
class SlowExact:
    """Every Gauss–Markov term and the walk updated every sample (AR(1) via lfilter)."""

    def __init__(self, rng, sig, times, k_rw, dt, axes=3):
        self.rng = rng
        self.phi = np.exp(-dt / times)
        self.q = sig * np.sqrt(1.0 - self.phi**2)
        # stationary start x_0 ~ N(0, σ²): carried in lfilter's state as zi = φ·x_{−1}
        # with x_{−1} chosen so that x_0 = φ·x_{−1} + q·ε_0 is N(0, σ²) — simplest: start
        # from x_{−1} ~ N(0, σ²), which is stationary one step earlier.
        self.state = sig[:, None] * rng.standard_normal((len(times), axes))
        self.k_step = k_rw * math.sqrt(dt)
        self.walk = np.zeros(axes)
        self.axes = axes

    def chunk(self, m):
        out = np.zeros((m, self.axes))
        for k in range(len(self.phi)):
            e = self.rng.standard_normal((m, self.axes))
            e *= self.q[k]
            zi = (self.phi[k] * self.state[k])[None, :]
            x, zf = lfilter([1.0], [1.0, -self.phi[k]], e, axis=0, zi=zi)
            self.state[k] = x[-1]
            out += x
        # random walk b_0 = 0, b_{i+1} = b_i + K√Δt·ε
        e = self.rng.standard_normal((m, self.axes))
        e *= self.k_step
        w = np.cumsum(e, axis=0)
        w -= e  # value at sample i excludes the step taken after it
        w += self.walk
        self.walk = w[-1] + e[-1]
        out += w
        return out


class SlowMultirate:
    """accelsim's scheme: term k exact every m_k = 2^j samples, linear in between.

    All m_k are powers of two ≥ m_min, so every interpolant is linear on each m_min
    interval: the sum is evaluated on the m_min grid (small) and interpolated once.
    Generated for the whole run up front on the coarse grid (a few 10^5 points), then
    interpolated chunk by chunk.
    """

    def __init__(self, rng, sig, times, k_rw, dt, n_total, white_var, axes=3):
        ms = [pow2_floor(t / (16.0 * dt)) for t in times]
        m_rw = min(pow2_floor(0.04 * white_var / (k_rw * k_rw * dt)), 1 << 16)
        m_min = min(ms + [m_rw])
        n_coarse = n_total // m_min + 2
        grid = np.arange(n_coarse) * m_min  # sample index of each coarse node
        total = np.zeros((n_coarse, axes))
        for s, t, m in zip(sig, times, ms):
            nk = n_total // m + 2
            phi = math.exp(-m * dt / t)
            e = rng.standard_normal((nk, axes))
            e[1:] *= s * math.sqrt(1 - phi * phi)
            e[0] *= s  # x_0 ~ N(0, σ²)
            x = lfilter([1.0], [1.0, -phi], e, axis=0)
            node = np.arange(nk) * m
            for a in range(axes):
                total[:, a] += np.interp(grid, node, x[:, a])
        nk = n_total // m_rw + 2
        e = rng.standard_normal((nk, axes)) * (k_rw * math.sqrt(m_rw * dt))
        e[0] = 0.0
        w = np.cumsum(e, axis=0)
        node = np.arange(nk) * m_rw
        for a in range(axes):
            total[:, a] += np.interp(grid, node, w[:, a])
        self.grid, self.total, self.pos, self.axes = grid, total, 0, axes

    def chunk(self, m):
        i = np.arange(self.pos, self.pos + m, dtype=np.float64)
        self.pos += m
        out = np.empty((m, self.axes))
        for a in range(self.axes):
            out[:, a] = np.interp(i, self.grid, self.total[:, a])
        return out


# ------------------------------------------------------------------------------ model
def simulate(n_total, rate_hz=1000.0, seed=0, chunk=1 << 18, slow="exact", noise=True,
             temperature=True, floor_g=40e-6, band=(1.0, 1000.0), rw_g=3e-6,
             ramp=(25.0, 85.0, 3600.0), adc_bits=12, vref=3.0, gravity=G_KYIV):
    p = worst_adxl335()
    dt = 1.0 / rate_hz
    rng = np.random.default_rng(seed)
    f = np.array([0.0, 0.0, gravity])  # still, level: specific force (0, 0, g)
    # Constant part of u for a still sensor (f does not change), per axis in the library's
    # order of operations (signal/sim.rs general_axis): ((f_i + Σ_j C_ij f_j) + n_i f_i²) + B_i
    c = p["coupling"]
    cf = c[:, 0] * f[0] + c[:, 1] * f[1] + c[:, 2] * f[2]
    u0 = f + cf + p["quadratic"] * (f * f) + p["bias"]
    # filter
    a = np.exp(-dt / p["tau_f"])
    one_minus_a = 1.0 - a
    nu = p["density"] * p["scale"] if noise else np.zeros(3)
    sigma_z = nu / np.sqrt(4.0 * p["tau_f"])
    q = np.sqrt(1.0 - a * a) * sigma_z
    # slow noise
    slow_gen = None
    if noise and slow != "none":
        sig, times = instability_design(floor_g * G0, band)
        if slow == "exact":
            slow_gen = SlowExact(rng, sig, times, rw_g * G0, dt)
        else:
            white_var = (p["density"] * math.sqrt(rate_hz / 2)) ** 2
            slow_gen = [SlowMultirate(rng, sig, times, rw_g * G0, dt, n_total, white_var[i], axes=1)
                        for i in range(3)]
    t_start, t_end, t_len = ramp
    ramp_rate = (t_end - t_start) / t_len
    max_count = float(2**adc_bits - 1)
    cpv = max_count / vref
    lo_v, hi_v = p["swing"]

    out = np.empty((n_total, 4))
    z_prev = None
    for start in range(0, n_total, chunk):
        m = min(chunk, n_total - start)
        t = np.arange(start, start + m, dtype=np.float64) / rate_hz
        out[start:start + m, 0] = t
        if temperature:
            # ΔT as Temperature::fill_delta: T₀ + rate·(k·Δt) − T_ref, held after the ramp
            tk = np.arange(start, start + m, dtype=np.float64) * dt
            d_t = np.where(tk >= t_len, t_end - p["t0_c"],
                           t_start + ramp_rate * tk - p["t0_c"])[:, None]
            w = p["bias_tempco"] * d_t
            gain = p["scale"] + p["scale_tempco"] * d_t
        else:
            w = np.zeros((m, 3))
            gain = p["scale"]
        # w = slow + b_T·ΔT (the white noise enters in the filter), then u = u0 + w
        if slow_gen is not None:
            if isinstance(slow_gen, list):
                for i, g in enumerate(slow_gen):
                    w[:, i] += g.chunk(m)[:, 0]
            else:
                w += slow_gen.chunk(m)
        u = w
        u += u0
        x = u * gain
        # RC filter with its white noise, exactly: v_n = (1 − a)·x_n + q·ε_n, z = AR(1)(v)
        eps = rng.standard_normal((m, 3))
        v = x * one_minus_a + eps * q
        if z_prev is None:
            v[0] = x[0] + sigma_z * eps[0]  # stationary start z_0 = x_0 + σ_z·ε_0
            zi = np.zeros(3)
        else:
            zi = a * z_prev
        z = np.empty_like(v)
        for i in range(3):  # a per axis (same here, but the code does not assume so)
            z[:, i], _ = lfilter([1.0], [1.0, -a[i]], v[:, i], zi=zi[i:i + 1])
        z_prev = z[-1].copy()
        # saturation, volts, ADC counts
        np.clip(z, -p["range"], p["range"], out=z)
        volts = p["zero_v"] + p["sens_v"] * z
        np.clip(volts, lo_v, hi_v, out=volts)
        volts *= cpv
        # round half away from zero (positive here), as chain.rs: rint rounds half to even
        r = np.rint(volts)
        volts -= r
        r += volts == 0.5
        np.clip(r, 0.0, max_count, out=out[start:start + m, 1:])
    return out


def stats(arr):
    c = arr[:, 1:]
    d = np.diff(c, axis=0)
    return dict(mean=c.mean(axis=0).tolist(), std=c.std(axis=0).tolist(),
                diff_std=d.std(axis=0).tolist(), min=c.min(axis=0).tolist(),
                max=c.max(axis=0).tolist(), n=int(len(c)))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--samples", type=int, default=3_600_000)
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--chunk", type=int, default=1 << 18)
    ap.add_argument("--slow", choices=["exact", "multirate", "none"], default="exact")
    ap.add_argument("--no-noise", action="store_true", help="deterministic part only")
    ap.add_argument("-o", "--output", help="also np.save the array here (timed separately)")
    ap.add_argument("--no-stats", action="store_true",
                    help="skip the statistics (for timing: they are not part of the model)")
    ap.add_argument("--stats", help="compute statistics of this .npy file instead of simulating")
    args = ap.parse_args(argv)
    if not HAVE_SCIPY:
        sys.exit("numpy_model.py needs scipy (scipy.signal.lfilter)")
    if args.stats:
        print(json.dumps(dict(stats=stats(np.load(args.stats)))))
        return
    t0 = time.perf_counter()
    arr = simulate(args.samples, args.rate, args.seed, args.chunk, args.slow, not args.no_noise)
    t_gen = time.perf_counter() - t0
    t_save = 0.0
    if args.output:
        t1 = time.perf_counter()
        np.save(args.output, arr)
        t_save = time.perf_counter() - t1
    print(json.dumps(dict(import_s=T_IMPORT, gen_s=t_gen, save_s=t_save, slow=args.slow,
                          numpy=np.__version__,
                          stats=None if args.no_stats else stats(arr))))


if __name__ == "__main__":
    main()
