"""accelsim — from an accelerometer's datasheet to its output signal, in Python.

The Rust library (``crates/accelsim``) through pyo3 and NumPy: the same seed gives the
same bits as the ``accelsim`` command line, every simulation and analysis runs with the GIL
released, and every quantity is SI (s, Hz, m/s², V, °C). Bad input raises ``ValueError``
with the library's message (file, line, field and the valid range, as the CLI prints it).

    >>> import accelsim
    >>> part = accelsim.Part("ADXL335", instance="seed:7")
    >>> x = accelsim.simulate(part, duration=60, rate=100)
    >>> x.shape, x.t[-1]
    ((6000, 3), 59.99)

See docs/PYTHON.md for the whole API.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any, Dict, Iterator, List, Optional, Sequence, Tuple, Union

import numpy as np

from . import _accelsim
from ._accelsim import Part, Spec, Simulation

__version__ = _accelsim.__version__

__all__ = [
    "Part",
    "Spec",
    "Simulation",
    "Samples",
    "Derivation",
    "AllanResult",
    "CalibrationResult",
    "MonteCarloResult",
    "parts",
    "spec",
    "gravity",
    "simulate",
    "chunks",
    "allan",
    "calibrate",
    "montecarlo",
    "montecarlo_shard",
    "merge",
    "compare",
]


def parts() -> List[str]:
    """Names of the built-in parts (``accelsim parts``), in catalog order."""
    return _accelsim.parts()


def spec(name_or_path: str) -> Spec:
    """A built-in part by name (case-insensitive) or a spec file path (``.toml``).

    Raises ``ValueError`` for an unknown name (with the nearest names) or a bad file
    (``file:line:column: field: …``, the CLI's message).
    """
    return Spec.load(name_or_path)


def gravity(site: Union[str, Sequence[float]] = "kyiv", model: str = "paper") -> float:
    """Local gravity, m/s², at ``site`` (``"kyiv"`` or ``(lat_deg, lon_deg[, height_m])``)
    by ``model`` (``paper``, ``grs80`` or ``wgs84``)."""
    if not isinstance(site, str):
        site = [float(v) for v in site]
    return _accelsim.gravity(site, model)


# --- derivation -------------------------------------------------------------------------


@dataclass(frozen=True)
class Derivation:
    """A spec's coefficient derivation (``accelsim derive``): every step and the
    instance's coefficients. ``steps`` are dicts with ``symbol``, ``value`` (SI),
    ``unit``, ``formula`` and ``source``; ``coefficients`` one dict per sensed axis
    (bias in mg, scale error bare, misalignment in mrad, tempcos per °C)."""

    part: str
    convention: str
    steps: List[Dict[str, Any]]
    coefficients: List[Dict[str, Any]]
    report: Dict[str, Any]
    text: str

    def __str__(self) -> str:
        return self.text


def _derivation(js: str, text: str) -> Derivation:
    r = json.loads(js)
    return Derivation(r["part"], r["convention"], r["steps"], r["coefficients"], r, text)


def _as_part(part: Union[Part, Spec, str]) -> Part:
    return part if isinstance(part, Part) else Part(part)


# --- simulation -------------------------------------------------------------------------


class Samples(np.ndarray):
    """The output of :func:`simulate`: a ``float64`` array (N, axes) — specific force in
    m/s² along the sensed axes (or volts, counts, codes for other stages) — with the time
    column ``t`` (N,) s, ``truth`` (N, axes) m/s² or ``None``, ``rate`` Hz, ``columns``
    and local ``gravity`` m/s² as attributes."""

    t: np.ndarray
    truth: Optional[np.ndarray]
    rate: float
    columns: List[str]
    gravity: float

    def __new__(cls, x, t, truth, rate, columns, gravity):
        obj = np.asarray(x).view(cls)
        obj.t, obj.truth, obj.rate, obj.columns, obj.gravity = t, truth, rate, columns, gravity
        return obj

    def __array_finalize__(self, obj):
        if obj is None:
            return
        for name in ("t", "truth", "rate", "columns", "gravity"):
            setattr(self, name, getattr(obj, name, None))

    def to_numpy(self) -> np.ndarray:
        """The samples as a plain ``numpy.ndarray``, the time in the first column
        (what ``accelsim simulate --units mps2 -o run.npy`` writes)."""
        return np.column_stack([self.t, np.asarray(self)])


def _sim(part, duration, rate, scenario, seed, stage, truth, **kw) -> Simulation:
    q = _accelsim.quantity
    duration = None if duration is None else q(duration, "time", "s", "duration")
    rate = None if rate is None else q(rate, "frequency", "Hz", "rate")
    odr = kw.pop("odr", None)
    if odr is not None:
        odr = q(odr, "frequency", "Hz", "odr")
    site = kw.pop("site", "kyiv")
    if not isinstance(site, str):
        site = [float(v) for v in site]
    orientation = tuple(float(v) for v in kw.pop("orientation", (0.0, 0.0, 0.0)))
    return Simulation(_as_part(part), duration, rate, None if scenario is None else str(scenario),
                      int(seed), stage, bool(truth), orientation, site, odr=odr, **kw)


def simulate(part: Union[Part, Spec, str], duration: Union[float, str, None] = None,
             rate: Union[float, str, None] = None, scenario: Optional[str] = None, seed: int = 0,
             stage: str = "accel", truth: bool = False, **options) -> Samples:
    """Simulate a part's output, whole, into NumPy.

    ``duration`` s (default: the scenario's, else 10 s) and ``rate`` Hz (default 100 Hz; a
    digital part with an ODR table runs at its lowest ODR ≥ 100 Hz, an explicit rate must be
    one of its ODRs) as numbers or strings with units (``"1h"``, ``"1kHz"``);
    ``scenario``: a scenario TOML file (docs/SCENARIOS.md), else still at ``orientation``
    (roll, pitch, yaw degrees); ``seed``: the noise streams' seed; ``stage``: ``accel``
    (m/s²), ``volts``, ``counts`` or ``codes``; ``truth``: also the true specific force.

    Other options, as ``accelsim simulate``'s: ``orientation=(0, 0, 0)``, ``site="kyiv"``
    or ``(lat, lon[, height])``, ``gravity_model="paper"``, ``ideal=False`` (the paper's
    sensor: equation and white noise only), ``noise=True``, ``odr=None`` Hz,
    ``supply=None`` V, ``adc_bits=None``, ``vref=None`` V, ``temperature=None`` (°C, or
    ``(start_c, end_c, ramp_s)``), ``model="general"`` (or the paper's ``eq3``, ``eq2``,
    ``eq1``), ``threads=1`` (2 or more: the random numbers are drawn ahead on a second
    thread (1.6× faster for the full chain in the engine bench on two free cores,
    docs/BENCHMARKS.md); the same bits at any count).

    Same settings, same bits as ``accelsim simulate PART --instance … --seed … --units mps2
    -o run.npy``: ``np.load("run.npy")`` equals ``simulate(...).to_numpy()``.
    """
    sim = _sim(part, duration, rate, scenario, seed, stage, truth, **options)
    t, x, tr = sim.read()
    return Samples(x, t, tr, sim.rate, sim.columns, sim.gravity)


def chunks(part: Union[Part, Spec, str], duration=None, rate=None, scenario=None, seed: int = 0,
           stage: str = "accel", truth: bool = False, chunk: int = 1_000_000,
           **options) -> Iterator[Samples]:
    """:func:`simulate` in pieces of ``chunk`` samples, for runs that do not fit in memory:
    the pieces, concatenated, are the same bits as one :func:`simulate` call (``t``
    continues across them)."""
    if int(chunk) < 1:
        raise ValueError(f"chunk {chunk}: give at least 1 sample")
    sim = _sim(part, duration, rate, scenario, seed, stage, truth, **options)
    while True:
        t, x, tr = sim.read(int(chunk))
        if len(t) == 0:
            return
        yield Samples(x, t, tr, sim.rate, sim.columns, sim.gravity)


# --- Allan deviation --------------------------------------------------------------------


@dataclass(frozen=True)
class AllanResult:
    """Overlapping Allan deviation (``accelsim allan``), one entry per column.

    ``tau`` (M,) s; ``adev`` (M, k) in the unit of the samples; ``ci`` (M, k, 2) the lower
    and upper ends of the χ² interval at ``confidence``; ``fit`` one dict per column with
    ``white`` (ν, unit/√Hz, one-sided), ``floor`` (F = 0.6643·B, unit) and ``random_walk``
    (K, unit·√Hz), each with ``value``, ``std_error``, ``upper_bound`` and ``status``.
    ``report`` is the library's ``AllanReport`` as a dict, ``text`` the CLI's text."""

    tau: np.ndarray
    adev: np.ndarray
    ci: np.ndarray
    fit: List[Optional[Dict[str, Any]]]
    columns: List[str]
    confidence: float
    report: Dict[str, Any] = field(repr=False)
    text: str = field(repr=False)

    def fit_adev(self, tau: np.ndarray, column: int = 0) -> np.ndarray:
        """The fitted noise model σ(τ) = √(ν²/(2τ) + F² + K²τ/3) of ``column`` at ``tau`` s.

        The noise alone: where a low-pass shapes the record, the fit's tail term
        ``fit[column]["low_pass_term"]`` (c₃ of c₃/τ²) is not included."""
        f = self.fit[column]
        tau = np.asarray(tau, dtype=float)
        if f is None:
            return np.full_like(tau, np.nan)
        nu, fl, k = (f[n]["value"] for n in ("white", "floor", "random_walk"))
        return np.sqrt(nu**2 / (2 * tau) + fl**2 + k**2 * tau / 3)


def allan(x, rate: Union[float, str], taus: Optional[Sequence[float]] = None,
          confidence: Optional[float] = None, replicates: Optional[int] = None,
          columns: Optional[Sequence[str]] = None) -> AllanResult:
    """Overlapping Allan deviation of ``x`` ((N,) or (N, k), e.g. m/s²) sampled at
    ``rate`` Hz: ADEV at ``taus`` s (default octave-spaced), χ² confidence intervals
    (``confidence``, default 68.27 %) and the white / bias-instability / random-walk fit
    (``replicates`` bootstrap replicates for its errors, default 40). The GIL is released."""
    a = np.asarray(x, dtype=np.float64)
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2:
        raise ValueError(f"allan: x has shape {a.shape}: give (N,) or (N, k)")
    own = list(x.columns) if isinstance(x, Samples) and x.columns else []
    if columns is not None:
        names = list(columns)
    elif len(own) == a.shape[1]:
        names = own
    else:
        names = [f"col{j}" for j in range(a.shape[1])]
    rate = _accelsim.quantity(rate, "frequency", "Hz", "rate")
    kw: Dict[str, Any] = {}
    if confidence is not None:
        kw["confidence"] = float(confidence)
    if replicates is not None:
        kw["replicates"] = int(replicates)
    js, text = _accelsim.allan_json(np.ascontiguousarray(a), float(rate), names,
                                    None if taus is None else [float(t) for t in taus], **kw)
    r = json.loads(js)
    cols = r["columns"]
    pts = [c["analysis"]["points"] for c in cols]
    tau = np.array([p["tau_s"] for p in pts[0]])
    adev = np.array([[p["adev"] for p in c] for c in pts]).T
    ci = np.stack([np.array([[p["ci_low"], p["ci_high"]] for p in c]) for c in pts], axis=1)
    fits = [c["analysis"]["fit"] for c in cols]
    return AllanResult(tau, adev, ci, fits, names, r["confidence"], r, text)


# --- calibration ------------------------------------------------------------------------


@dataclass(frozen=True)
class CalibrationResult:
    """A calibration (``accelsim calibrate``): ``parameters`` and ``equivalents`` (lists of
    dicts with ``name``, ``value``, ``sigma``, ``unit``), the still ``windows``, the
    before/after spread of |ā| − g (mg), the library's report as a dict, the CLI's text
    and the parameters file (TOML, for ``accelsim calibrate --apply``)."""

    parameters: List[Dict[str, Any]]
    equivalents: List[Dict[str, Any]]
    windows: List[Dict[str, Any]]
    before_mg: Dict[str, float]
    after_mg: Dict[str, float]
    report: Dict[str, Any] = field(repr=False)
    text: str = field(repr=False)
    params_toml: str = field(repr=False)


def calibrate(x, rate: Union[float, str], gravity: Optional[float] = None, method: str = "multi",
              window: Union[float, str] = 1.0, threshold: float = 3.0,
              min_still: Union[float, str] = 0.0, max_tilt: float = 15.0) -> CalibrationResult:
    """Still detection and calibration of ``x`` (N, 3) m/s² sampled at ``rate`` Hz:
    ``method`` ``multi`` (nine-parameter multi-position fit) or ``six`` (six-position
    closed form); ``gravity`` m/s² (default: the paper's formula at Kyiv, as the CLI's
    default site); ``window`` s the moving-variance window, still where the variance is
    at most ``threshold`` × the quietest; ``min_still`` s; ``max_tilt`` degrees (six)."""
    a = np.ascontiguousarray(np.asarray(x, dtype=np.float64))
    if a.ndim != 2:
        raise ValueError(f"calibrate: x has shape {a.shape}: give (N, 3)")
    if gravity is None:
        gravity = x.gravity if isinstance(x, Samples) and x.gravity else _accelsim.gravity("kyiv", "paper")
    q = _accelsim.quantity
    js, text, toml = _accelsim.calibrate_json(
        a, float(q(rate, "frequency", "Hz", "rate")), float(gravity), method,
        float(q(window, "time", "s", "window")), float(threshold),
        float(q(min_still, "time", "s", "min_still")), float(max_tilt))
    r = json.loads(js)
    return CalibrationResult(r["parameters"], r["equivalents"], r["windows"], r["before"], r["after"],
                             r, text, toml)


from ._campaign import MonteCarloResult, compare, merge, montecarlo, montecarlo_shard  # noqa: E402
