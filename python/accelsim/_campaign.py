"""Monte Carlo campaigns: part-to-part statistics and the ranking of candidates, whole, in
shards, or fanned out over a Dask cluster.

A campaign of N members is split into shards i/n (members ⌊N·(i−1)/n⌋ … ⌊N·i/n⌋ − 1); each
member is seeded by (seed, index) alone, so the shards run anywhere, in any order, and
:func:`merge` gives the same members and statistics, bit for bit, as one run — the same
shard files as ``accelsim montecarlo … --shard i/n -o FILE`` (they merge together).
"""

from __future__ import annotations

import json
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from . import _accelsim

__all__ = ["MonteCarloResult", "montecarlo", "montecarlo_shard", "merge", "compare"]


class MembersDict(dict):
    """A dict of NumPy arrays (the members' metrics, SI) with ``attrs`` like a DataFrame's:
    what :func:`montecarlo` returns when pandas is not installed."""

    def __init__(self, columns: Dict[str, np.ndarray], attrs: Dict[str, Any]):
        super().__init__(columns)
        self.attrs = attrs


def _table(columns: Dict[str, np.ndarray], attrs: Dict[str, Any]):
    try:
        import pandas as pd
    except ImportError:
        return MembersDict(columns, attrs)
    df = pd.DataFrame(columns)
    df.attrs.update(attrs)
    return df


MonteCarloResult = Any
"""``pandas.DataFrame`` (or :class:`MembersDict`) of one row per member with ``attrs``
``statistics`` (the library's ``McStatistics`` or ``Ranking`` as a dict), ``text`` (as the
CLI prints it) and ``shard`` (the merged run as a shard file's text)."""


def _q(value, dim, unit, what):
    return None if value is None else _accelsim.quantity(value, dim, unit, what)


def _settings(n, seed, duration, rate, scenario, orientation, site, tolerance, ideal, missing,
              odr, threads) -> Dict[str, Any]:
    if not isinstance(site, str):
        site = [float(v) for v in site]
    return dict(
        members=int(n), seed=int(seed),
        duration=_q(duration, "time", "s", "duration"),
        rate=_q(rate, "frequency", "Hz", "rate"),
        scenario=None if scenario is None else str(scenario),
        orientation=tuple(float(v) for v in orientation), site=site,
        tolerance=tolerance, ideal=bool(ideal), missing=missing,
        odr=_q(odr, "frequency", "Hz", "odr"), threads=threads,
    )


def montecarlo_shard(part, shard: Tuple[int, int] = (1, 1), n: int = 1000, seed: int = 1,
                     duration=None, rate=None, scenario=None, orientation=(0.0, 0.0, 0.0),
                     site="kyiv", tolerance: str = "normal", ideal: bool = False,
                     missing: str = "zero", odr=None, threads: Optional[int] = None) -> str:
    """Shard ``(i, n_shards)`` of :func:`montecarlo`: the shard file's text (what
    ``accelsim montecarlo PART --shard i/n -o FILE`` writes). The GIL is released."""
    s = _settings(n, seed, duration, rate, scenario, orientation, site, tolerance, ideal,
                  missing, odr, threads)
    return _accelsim.montecarlo_shard("montecarlo", [_name(part)], tuple(shard), **s)


def _name(part):
    from . import Part, Spec
    if isinstance(part, Part):
        return part.spec
    return part if isinstance(part, (Spec, str)) else str(part)


def merge(shards: Sequence[Union[str, Tuple[str, str]]]):
    """Merge shard files' texts (or ``(name, text)`` pairs; names appear in errors) as
    ``accelsim merge`` does: the members and statistics of the whole run. Shards of
    different runs, a shard twice or a missing shard raise ``ValueError``."""
    pairs = [s if isinstance(s, tuple) else (f"shard #{k + 1}", s) for k, s in enumerate(shards)]
    r = _accelsim.merge_shards(pairs)
    stats = json.loads(r["json"])
    attrs = {"statistics": stats, "text": r["text"], "shard": r["shard"], "command": r["command"]}
    if r["command"] == "montecarlo":
        (cols,) = r["members"].values()
        return _table(dict(cols), attrs)
    return _ranking_table(stats, r["members"], attrs)


def _ranking_table(ranking: Dict[str, Any], members: Dict[str, Any], attrs: Dict[str, Any]):
    names = [q["name"] for q in ranking["requirements"]]
    cols: Dict[str, Any] = {"rank": [], "part": [], "p_all": [], "rate_hz": [], "saturates": []}
    for q in names:
        cols[f"P({q})"] = []
        cols[f"percentile {q}"] = []
    for row in ranking["rows"]:
        cols["rank"].append(row["rank"])
        cols["part"].append(row["part"])
        cols["p_all"].append(np.nan if row["p_all"] is None else row["p_all"])
        cols["rate_hz"].append(row["rate_hz"])
        cols["saturates"].append(row["saturates"])
        for q, (p, v) in zip(names, row["per_requirement"]):
            cols[f"P({q})"].append(np.nan if p is None else p)
            cols[f"percentile {q}"].append(np.nan if v is None else v)
    attrs = dict(attrs, members=members)
    return _table({k: np.asarray(v) for k, v in cols.items()}, attrs)


def _fan_out(client, command: str, parts: List[Any], shards: int, requirements, s):
    """Runs the ``shards`` shards on a Dask ``client`` (one task each) and gathers their texts."""
    if shards < 1:
        raise ValueError(f"shards {shards}: give at least 1")
    specs = [p.toml if hasattr(p, "toml") and p.toml is not None and not isinstance(p, str) else p
             for p in parts]
    futures = [client.submit(_shard_task, command, specs, (i, shards), requirements, s,
                             key=f"accelsim-{command}-{s['seed']}-{i}-of-{shards}", pure=False)
               for i in range(1, shards + 1)]
    return [(f"shard {i}/{shards}", t) for i, t in enumerate(client.gather(futures), start=1)]


def _shard_task(command, specs, shard, requirements, s):
    """One shard on a Dask worker (the package must be installed there)."""
    from . import _accelsim as native
    from . import Spec
    parts = [Spec.from_toml(p) if isinstance(p, str) and "\n" in p else p for p in specs]
    return native.montecarlo_shard(command, parts, shard, requirements=requirements, **s)


def montecarlo(part, n: int = 1000, duration=None, rate=None, scenario=None, seed: int = 1,
               orientation=(0.0, 0.0, 0.0), site="kyiv", tolerance: str = "normal",
               ideal: bool = False, missing: str = "zero", odr=None,
               threads: Optional[int] = None, client=None, shards: Optional[int] = None):
    """Part-to-part Monte Carlo (``accelsim montecarlo``): ``n`` instances of ``part``,
    each drawn within its datasheet tolerances (bounds as ±3σ, or ``tolerance="uniform"``)
    and simulated for ``duration`` s (default 60 s, or the scenario's) at ``rate`` Hz
    (default 100 Hz; a digital part at an ODR), still at ``orientation`` or through
    ``scenario``. Returns one row per member (bias m/s², scale error, mean m/s², tilt
    error °, velocity drift m/s, position drift m, noise m/s², saturation margin) as a
    ``pandas.DataFrame`` (a dict of arrays without pandas) whose ``attrs["statistics"]``
    is the run's ``McStatistics`` (mean, σ, p5, p95 of each metric, display units) and
    ``attrs["text"]`` the CLI's report.

    ``client``: a ``dask.distributed.Client``; the run is split into ``shards`` shards
    (default: twice the workers' threads) computed on the cluster and merged here — the
    same members, bit for bit, as without it. The GIL is released while members run.
    """
    s = _settings(n, seed, duration, rate, scenario, orientation, site, tolerance, ideal,
                  missing, odr, threads)
    parts = [_name(part)]
    if client is None:
        texts = [("run", _accelsim.montecarlo_shard("montecarlo", parts, (1, 1), **s))]
    else:
        texts = _fan_out(client, "montecarlo", parts, shards or _default_shards(client), [], s)
    return merge(texts)


def _default_shards(client) -> int:
    try:
        return max(1, 2 * sum(client.nthreads().values()))
    except Exception:  # a client without nthreads(): one shard per task slot is a guess
        return 2


_REQUIREMENTS = {
    "tilt": ("tilt_deg", "angle", "deg"),
    "velocity_drift": ("velocity_mps", None, "m/s"),
    "position_drift": ("position_m", "length", "m"),
    "noise": ("noise_mps2", "acceleration", "mg"),
}


def compare(parts: Sequence[Any], tilt=None, velocity_drift=None, position_drift=None,
            noise=None, saturation_margin: Optional[float] = None, n: int = 1000,
            duration=None, rate=None, scenario=None, seed: int = 1,
            orientation=(0.0, 0.0, 0.0), site="kyiv", tolerance: str = "normal",
            ideal: bool = False, missing: str = "zero", odr=None,
            threads: Optional[int] = None, client=None, shards: Optional[int] = None):
    """Rank candidate ``parts`` by the probability that a part meets every requirement
    (``accelsim compare``): ``tilt`` (levelling error limit; a number is degrees, or e.g.
    ``"0.1deg"``), ``velocity_drift`` m/s, ``position_drift`` m, ``noise`` (a number is
    m/s², or e.g. ``"2mg"``), ``saturation_margin`` (fraction of the range). Each candidate
    runs ``n`` members (digital parts at their lowest ODR ≥ ``rate``). Returns one row per
    part (rank, part, p_all, rate_hz, and per requirement P(met) and the percentile that
    matters) as a DataFrame (dict without pandas); ``attrs["statistics"]`` is the
    library's ``Ranking``. ``client``/``shards`` as in :func:`montecarlo`."""
    reqs: List[Tuple[str, float]] = []
    for arg, value in (("tilt", tilt), ("velocity_drift", velocity_drift),
                       ("position_drift", position_drift), ("noise", noise)):
        if value is None:
            continue
        kind, dim, unit = _REQUIREMENTS[arg]
        if isinstance(value, str):
            if dim is None:
                raise ValueError(f"{arg} `{value}`: give a number of m/s")
            x = _accelsim.quantity(value, dim, unit, arg)
            if arg == "tilt":
                x = float(np.degrees(x))
        else:
            x = float(value)
        reqs.append((kind, x))
    if saturation_margin is not None:
        reqs.append(("saturation_margin", float(saturation_margin)))
    s = _settings(n, seed, duration, rate, scenario, orientation, site, tolerance, ideal,
                  missing, odr, threads)
    names = [_name(p) for p in parts]
    if client is None:
        texts = [("run", _accelsim.montecarlo_shard("compare", names, (1, 1), requirements=reqs, **s))]
    else:
        texts = _fan_out(client, "compare", names, shards or _default_shards(client), reqs, s)
    return merge(texts)
