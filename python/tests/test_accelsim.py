"""Tests of the accelsim Python package: parity with the CLI (same bits), errors, GIL
release, dtype and shape, Monte Carlo shards and Dask.

The CLI binary is ACCELSIM_BIN, else target/release/accelsim, else target/debug/accelsim
of the repository; without one the parity tests fail (they are not skipped)."""

import json
import os
import pathlib
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import accelsim

ROOT = pathlib.Path(__file__).resolve().parents[2]
TUMBLE = ROOT / "examples" / "scenarios" / "tumble.toml"


def cli() -> str:
    for c in (os.environ.get("ACCELSIM_BIN"), ROOT / "target/release/accelsim", ROOT / "target/debug/accelsim"):
        if c and pathlib.Path(c).is_file():
            return str(c)
    pytest.fail("no accelsim binary: build it (cargo build --release -p accelsim-cli) or set ACCELSIM_BIN")


def run(*args, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([cli(), *map(str, args)], capture_output=True, text=True, cwd=cwd, check=True)


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    a, b = np.ascontiguousarray(a, dtype=np.float64), np.ascontiguousarray(b, dtype=np.float64)
    return a.shape == b.shape and np.array_equal(a.view(np.uint64), b.view(np.uint64))


# --- parts, specs, derivation -------------------------------------------------------------


def test_parts_and_spec():
    names = accelsim.parts()
    assert "ADXL335" in names and len(names) == len(set(names))
    s = accelsim.spec("adxl335")
    assert (s.name, s.axes, s.output) == ("ADXL335", "xyz", "analog")
    again = accelsim.Spec.from_toml(s.toml, "copy.toml")
    assert again.name == "ADXL335"
    d = s.derive(convention="paper")
    assert d.convention == "paper" and d.steps and "ADXL335" in d.text
    assert {c["axis"] for c in d.coefficients} == {"x", "y", "z"}


def test_errors_name_file_line_field():
    with pytest.raises(ValueError, match="did you mean"):
        accelsim.spec("ADXL33")
    text = accelsim.spec("ADXL335").toml.replace('"300 mV/g"', '"300 parsecs"', 1)
    assert text != accelsim.spec("ADXL335").toml
    with pytest.raises(ValueError, match=r"mine\.toml:\d+"):
        accelsim.Spec.from_toml(text, "mine.toml")
    with pytest.raises(ValueError, match="instance `seed:x`"):
        accelsim.Part("ADXL335", instance="seed:x")
    with pytest.raises(ValueError, match="rate"):
        accelsim.simulate("ADXL335", duration=1, rate=-5)
    with pytest.raises(ValueError, match="duration must be a time"):
        accelsim.simulate("ADXL335", duration="3 Hz")


def test_spec_file_error_matches_cli(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(accelsim.spec("ADXL335").toml.replace('"300 mV/g"', '"300 parsecs"', 1))
    with pytest.raises(ValueError) as e:
        accelsim.spec(str(bad))
    r = subprocess.run([cli(), "derive", str(bad)], capture_output=True, text=True)
    assert r.returncode == 2
    assert str(e.value).splitlines()[0] in r.stderr


# --- simulation ---------------------------------------------------------------------------


def test_dtype_shape_and_time():
    x = accelsim.simulate(accelsim.Part("ADXL335", instance="seed:7"), duration=2, rate=500)
    assert isinstance(x, np.ndarray) and isinstance(x, accelsim.Samples)
    assert x.shape == (1000, 3) and x.dtype == np.float64 and x.flags["C_CONTIGUOUS"]
    assert x.t.shape == (1000,) and x.t[0] == 0.0 and x.t[1] == 1 / 500
    assert x.columns == ["ax_mps2", "ay_mps2", "az_mps2"] and x.truth is None
    # Still and level: +1 local g on z (m/s²), within the part's ±3σ offset bound of a few hundred mg.
    assert abs(np.mean(x[200:, 2]) - x.gravity) < 3.0
    single = accelsim.simulate("ADXL1002", duration=1, rate=1000)
    assert single.ndim == 2 and single.shape[1] == len(accelsim.spec("ADXL1002").axes)


@pytest.mark.parametrize("extra", [[], ["--stage", "counts"], ["--ideal"]])
def test_same_bits_as_cli_npy(tmp_path, extra):
    out = tmp_path / "run.npy"
    run("simulate", "ADXL335", "--duration", "20s", "--rate", "1kHz", "--instance", "seed:7",
        "--seed", "3", "--units", "mps2", *extra, "-o", out)
    kw = {"stage": "counts"} if "counts" in extra else {}
    if "--ideal" in extra:
        kw["ideal"] = True
    x = accelsim.simulate(accelsim.Part("ADXL335", instance="seed:7"), duration="20s", rate="1kHz", seed=3, **kw)
    assert same_bits(np.load(out), x.to_numpy())


def test_same_bits_as_cli_with_scenario_and_truth(tmp_path):
    out = tmp_path / "tumble.npy"
    run("simulate", "ADXL355", "--scenario", TUMBLE, "--duration", "40s", "--truth", "--seed", "5",
        "--units", "mps2", "-o", out)
    x = accelsim.simulate("ADXL355", duration=40, scenario=TUMBLE, truth=True, seed=5)
    assert same_bits(np.load(out), np.column_stack([x.t, x, x.truth]))


def test_chunks_are_the_whole_run():
    part = accelsim.Part("ADXL345", instance="seed:2")
    whole = accelsim.simulate(part, duration=30, seed=9)
    pieces = list(accelsim.chunks(part, duration=30, seed=9, chunk=777))
    assert [len(p) for p in pieces[:-1]] == [777] * (len(pieces) - 1)
    assert same_bits(np.concatenate(pieces), whole)
    assert same_bits(np.concatenate([p.t for p in pieces]), whole.t)


def test_threads_never_change_the_bits():
    # 120 s at 1 kHz: several of the drawing thread's chunks, whole and in pieces.
    kw = dict(duration=120, rate=1000, seed=4)
    one = accelsim.simulate("ADXL335", **kw)
    two = accelsim.simulate("ADXL335", threads=2, **kw)
    assert len(one) == 120_000
    assert same_bits(two, one)
    pieces = list(accelsim.chunks("ADXL335", chunk=40_001, threads=3, **kw))
    assert same_bits(np.concatenate(pieces), one)
    with pytest.raises(ValueError, match="threads 0"):
        accelsim.simulate("ADXL335", threads=0, **kw)


def _main_thread_share_during(work) -> float:
    """The fraction of time inside calls of ``work`` (made by another thread) in which the
    main thread ran: the calls' insides, 20 ms cut off at each end, in 5 ms bins; a bin
    counts when the main thread's loop stamped a time in it. A call that holds the GIL
    leaves the main thread no bin inside it (it can run only between calls and, on a busy
    machine, for a switch interval or two at either end — the cut-off ends)."""
    calls, failed, done = [], [], threading.Event()

    def target():
        try:
            end = time.perf_counter() + 0.4  # repeated for at least 0.4 s
            while time.perf_counter() < end:
                t0 = time.perf_counter()
                work()
                calls.append((t0, time.perf_counter()))
        except BaseException as e:  # re-raised below, in the test's thread
            failed.append(e)
        finally:
            done.set()

    stamps = []
    t = threading.Thread(target=target)
    t.start()
    while not done.is_set():
        stamps.append(time.perf_counter())
    t.join()
    if failed:
        raise failed[0]
    stamps = np.asarray(stamps)
    hit, bins = 0, 0
    for a, b in calls:
        edges = np.arange(a + 0.020, b - 0.020, 0.005)
        if len(edges) < 2:
            continue
        counts, _ = np.histogram(stamps, bins=edges)
        hit += int(np.count_nonzero(counts))
        bins += len(counts)
    assert bins >= 20, "the calls were too short to tell"
    return hit / bins


def test_the_gil_test_tells_a_held_gil():
    text = "ab" * 20_000_000  # str.replace holds the GIL throughout (≈ 0.1–0.3 s here)
    assert _main_thread_share_during(lambda: text.replace("a", "xy")) < 0.05


def test_gil_released_during_simulation_and_analysis():
    # Held, the main thread runs in (almost) no bin inside a call (str.replace above: < 5 %).
    # Released, it runs in most of them (0.6–1.0 on 2 busy shared cores); a quarter is a
    # bound a held GIL cannot reach.
    part = accelsim.Part("ADXL335", instance="seed:1")
    assert _main_thread_share_during(lambda: accelsim.simulate(part, duration=3600, rate=1000)) > 0.25
    x = accelsim.simulate(part, duration=3600, rate=1000)
    assert _main_thread_share_during(lambda: accelsim.allan(x[:, 0], 1000, replicates=0)) > 0.25
    assert _main_thread_share_during(lambda: accelsim.montecarlo("ADXL335", n=100, duration=600, threads=1)) > 0.25


# --- analysis ------------------------------------------------------------------------------


def test_allan_of_white_noise():
    rng = np.random.default_rng(1)
    sigma, rate, n = 0.01, 100.0, 200_000
    r = accelsim.allan(rng.normal(0, sigma, n), rate, replicates=0)
    assert r.adev.shape == (len(r.tau), 1) and r.ci.shape == (len(r.tau), 1, 2)
    assert np.all(r.ci[:, 0, 0] <= r.adev[:, 0]) and np.all(r.adev[:, 0] <= r.ci[:, 0, 1])
    # White noise sampled at f_s: ν = σ·√(2/f_s) (one-sided); the fit's relative error is
    # about 1/√N ≈ 0.2 %, so 5 % is a loose bound that a wrong unit or factor √2 would fail.
    nu = r.fit[0]["white"]["value"]
    assert abs(nu / (sigma * np.sqrt(2 / rate)) - 1) < 0.05
    assert abs(r.fit_adev(r.tau[:1])[0] / r.adev[0, 0] - 1) < 0.05


def test_calibrate_a_tumble():
    x = accelsim.simulate(accelsim.Part("ADXL355", instance="seed:4"), scenario=TUMBLE, seed=1)
    c = accelsim.calibrate(x, x.rate)
    assert len(c.windows) >= 12
    assert c.after_mg["max_abs_mg"] < c.before_mg["max_abs_mg"]
    assert "[calibration]" in c.params_toml or "method" in c.params_toml
    with pytest.raises(ValueError, match="columns"):
        accelsim.calibrate(x[:, :2], x.rate)


# --- Monte Carlo, shards, merge -------------------------------------------------------------


def drop_elapsed(d):
    return {k: v for k, v in d.items() if k != "elapsed_s"}


def n_rows(table):
    """Members in a montecarlo/compare table: a pandas.DataFrame or, without pandas, a
    MembersDict of columns (whose len() is its column count)."""
    return len(table["index"])


def same_table(a, b):
    """The same columns with the same values (NaN equal to NaN), whichever form the tables
    take (pandas.DataFrame.equals, or MembersDict without pandas)."""
    if list(a.keys()) != list(b.keys()):
        return False
    for k in a.keys():
        x, y = np.asarray(a[k]), np.asarray(b[k])
        if x.shape != y.shape:
            return False
        if x.dtype.kind == "f" and y.dtype.kind == "f":
            if not np.array_equal(x, y, equal_nan=True):
                return False
        elif not np.array_equal(x, y):
            return False
    return True


def test_montecarlo_matches_cli(tmp_path):
    df = accelsim.montecarlo("ADXL335", n=12, duration=2, seed=4)
    assert n_rows(df) == 12 and list(df["index"]) == list(range(12))
    r = run("montecarlo", "ADXL335", "-n", "12", "--duration", "2s", "--seed", "4", "--json",
            "-o", tmp_path / "m.csv")
    assert drop_elapsed(json.loads(r.stdout)) == drop_elapsed(df.attrs["statistics"])
    run("montecarlo", "ADXL335", "-n", "12", "--duration", "2s", "--seed", "4", "--shard", "1/1",
        "-o", tmp_path / "s.csv")
    mine = [l for l in df.attrs["shard"].splitlines() if not l.startswith("# elapsed_s")]
    cli_shard = [l for l in (tmp_path / "s.csv").read_text().splitlines() if not l.startswith("# elapsed_s")]
    assert mine == cli_shard


def test_without_pandas_montecarlo_returns_a_dict_of_columns(tmp_path):
    # A Python where `import pandas` fails (a module of that name that raises): the
    # documented fallback, a MembersDict of NumPy columns with the same attrs and values.
    (tmp_path / "pandas.py").write_text('raise ImportError("no pandas here")\n')
    code = (
        "import json, numpy as np, accelsim\n"
        "t = accelsim.montecarlo('ADXL335', n=6, duration=1, seed=8)\n"
        "print(json.dumps({'type': type(t).__name__, 'rows': len(t['index']),"
        " 'columns': list(t.keys()), 'stats': t.attrs['statistics'],"
        " 'second': np.asarray(t[list(t.keys())[1]]).tolist()}))\n"
    )
    env = dict(os.environ, PYTHONPATH=str(tmp_path))
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True)
    got = json.loads(out.stdout)
    want = accelsim.montecarlo("ADXL335", n=6, duration=1, seed=8)
    assert got["type"] == "MembersDict" and got["rows"] == 6
    assert got["columns"] == list(want.keys())
    assert drop_elapsed(got["stats"]) == drop_elapsed(want.attrs["statistics"])
    first = list(want.keys())[1]
    assert np.array_equal(np.asarray(got["second"]), np.asarray(want[first]), equal_nan=True)


@pytest.mark.parametrize("n", [1, 3, 7])
def test_shards_merge_to_the_whole_run(n):
    whole = accelsim.montecarlo("LSM6DSO", n=10, duration=1, seed=2)
    shards = [accelsim.montecarlo_shard("LSM6DSO", (i, n), n=10, duration=1, seed=2) for i in range(n, 0, -1)]
    merged = accelsim.merge(shards)
    assert same_table(merged, whole)
    assert drop_elapsed(merged.attrs["statistics"]) == drop_elapsed(whole.attrs["statistics"])


def test_merge_refuses_inconsistent_shards():
    a = accelsim.montecarlo_shard("ADXL335", (1, 2), n=4, duration=1)
    b = accelsim.montecarlo_shard("ADXL335", (2, 2), n=4, duration=1, seed=99)
    with pytest.raises(ValueError, match="shards missing: 2/2"):
        accelsim.merge([("a.csv", a)])
    with pytest.raises(ValueError, match="a.csv and b.csv are not shards of one run: the seed differs"):
        accelsim.merge([("a.csv", a), ("b.csv", b)])
    with pytest.raises(ValueError, match=r"x\.csv:1: format"):
        accelsim.merge([("x.csv", "index,a\n1,2\n")])


def test_compare_ranks_like_cli():
    ranking = accelsim.compare(["ADXL355", "ADXL345"], tilt="0.5deg", velocity_drift=1.0, n=10, duration=2)
    assert list(ranking["rank"]) == [1, 2]
    r = run("compare", "ADXL355", "ADXL345", "--tilt", "0.5deg", "--velocity-drift", "1m/s", "-n", "10",
            "--duration", "2s", "--format", "json")
    assert json.loads(r.stdout) == ranking.attrs["statistics"]


def test_dask_local_cluster_gives_the_same_members():
    import distributed
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        fanned = accelsim.montecarlo("ADXL335", n=16, duration=2, seed=3, client=client, shards=5)
        ranked = accelsim.compare(["ADXL355", "BMI088"], tilt=0.5, n=8, duration=1, client=client, shards=3)
    assert same_table(fanned, accelsim.montecarlo("ADXL335", n=16, duration=2, seed=3))
    local = accelsim.compare(["ADXL355", "BMI088"], tilt=0.5, n=8, duration=1)
    assert ranked.attrs["statistics"] == local.attrs["statistics"]
