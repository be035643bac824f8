#!/usr/bin/env bash
# accelsim against a vectorised numpy implementation of the same full ADXL335 chain.
#
#   bash bench/numpy_vs_rust.sh            # from the repository root
#   REPS=5 bash bench/numpy_vs_rust.sh     # more repetitions (default 3)
#
# 1. Makes a Python venv with numpy and scipy (bench/numpy_model.py uses
#    scipy.signal.lfilter) under $VENV (default /tmp/accelsim-numpy-venv), pip-installing
#    only what is missing.
# 2. Builds the release binary.
# 3. Checks the deterministic part: accelsim and numpy with every noise term off must give
#    the same ADC counts sample for sample.
# 4. Times, interleaved, REPS times each, 3.6·10^6 samples (1 h at 1 kHz) of the worst-case
#    ADXL335 full chain to 12-bit counts:
#      rs-file   accelsim ... -o $SHM/rs.npy
#      rs-null   accelsim ... --format npy -o - > /dev/null
#      np-exact  numpy, every Gauss–Markov term updated every sample, array in memory
#      np-save   the same, then np.save to $SHM/np.npy
#      np-multi  numpy with accelsim's multirate slow-noise scheme, array in memory
#    Wall time is of the whole process (numpy: interpreter start and the numpy/scipy
#    imports included, ~0.5–1 s here); numpy's in-process generation time (what a
#    notebook user with the imports done would see) is reported as well. Statistics are
#    computed in separate, untimed runs.
#    A mismatch stops the script (exit 1); ALLOW_MODEL_MISMATCH=1 times it anyway, warned.
# 5. Reports median and best wall time, samples/s, the ratios numpy/accelsim, and the
#    per-axis mean, std and std of first differences of both outputs' counts.
set -euo pipefail
# Any failing step stops the script with its line and command, never a silent exit code.
trap 'rc=$?; echo "numpy_vs_rust.sh: FAILED (exit $rc) at line $LINENO: $BASH_COMMAND" >&2; exit $rc' ERR
set -E

cd "$(dirname "${BASH_SOURCE[0]}")/.."
REPS=${REPS:-3}
N=3600000
VENV=${VENV:-/tmp/accelsim-numpy-venv}
SHM=/dev/shm
[ -d "$SHM" ] && [ -w "$SHM" ] || SHM=${TMPDIR:-/tmp}
WORK=$(mktemp -d "$SHM/accelsim-np.XXXXXX")
trap 'rm -rf "$WORK"' EXIT

# --- python with numpy + scipy -----------------------------------------------------------
echo "== python"
if [ ! -x "$VENV/bin/python" ]; then
    python3 -m venv "$VENV"
fi
PY=$VENV/bin/python
if ! "$PY" -c "import numpy, scipy.signal" 2>/dev/null; then
    echo "installing numpy scipy into $VENV"
    "$PY" -m pip install -q --disable-pip-version-check numpy scipy
fi
"$PY" -c "import sys, numpy, scipy; print('python', sys.version.split()[0], '· numpy', numpy.__version__, '· scipy', scipy.__version__)"

# --- build -------------------------------------------------------------------------------
echo "== build"
cargo build --release -p accelsim-cli 2>&1 | tail -n 1
BIN=target/release/accelsim
echo "machine: $(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p'), $(rustc --version)"
echo "date:    $(date -u +%Y-%m-%dT%H:%M:%SZ)"
[ -z "${OPENBLAS_CORETYPE:-}" ] || echo "note: OPENBLAS_CORETYPE=$OPENBLAS_CORETYPE is set (no BLAS-heavy code here)"

# The deterministic check uses BASE (no slow-noise options: simulate refuses them with
# --no-slow-noise); the timed runs add the slow-noise terms.
BASE=(simulate ADXL335 --duration 1h --rate 1kHz --instance worst
    --temperature ramp:25degC..85degC/3600s --stage counts --supply 3V --vref 3V --adc-bits 12)
ARGS=("${BASE[@]}" --bias-instability 40ug --instability-band 1s..1000s --random-walk '3ug*rtHz')
echo "accelsim: $BIN ${ARGS[*]}"
echo "numpy:    $PY bench/numpy_model.py --samples $N [--slow exact|multirate] [-o FILE]"
echo

# --- deterministic check -----------------------------------------------------------------
echo "== deterministic part (no white, slow or filter noise): accelsim vs numpy, sample by sample"
"$BIN" "${BASE[@]}" --no-noise --no-slow-noise -o "$WORK/det_rs.npy"
"$PY" bench/numpy_model.py --samples $N --no-noise -o "$WORK/det_np.npy" >/dev/null
if "$PY" - "$WORK/det_rs.npy" "$WORK/det_np.npy" <<'EOF'
import sys, numpy as np
a, b = np.load(sys.argv[1]), np.load(sys.argv[2])
assert a.shape == b.shape, (a.shape, b.shape)
mis = (a[:, 1:] != b[:, 1:]).sum(axis=0)
print(f"shape {a.shape}; samples whose counts differ per axis: {mis.tolist()}; "
      f"max |Δt| = {abs(a[:, 0] - b[:, 0]).max():.3g} s")
if mis.sum() != 0:
    print("DETERMINISTIC PART DIFFERS: bench/numpy_model.py no longer computes accelsim's chain",
          file=sys.stderr)
    sys.exit(1)
EOF
then :; elif [ "${ALLOW_MODEL_MISMATCH:-0}" = 1 ]; then
    echo "WARNING: continuing with ALLOW_MODEL_MISMATCH=1: the timings compare a numpy model" >&2
    echo "         that no longer gives accelsim's deterministic output (same work per sample)" >&2
else
    echo "numpy_vs_rust.sh: FAILED: the numpy model and accelsim disagree (ALLOW_MODEL_MISMATCH=1 to time anyway)" >&2
    exit 1
fi
rm -f "$WORK"/det_*.npy
echo

# --- timing ------------------------------------------------------------------------------
now() { date +%s.%N; }
RES=$WORK/results.tsv
: >"$RES"
echo "== timing, $REPS interleaved repetitions of $N samples"
printf '%-4s %-9s %9s %10s %s\n' rep case wall_s gen_s note
for r in $(seq 1 "$REPS"); do
    t0=$(now); "$BIN" "${ARGS[@]}" -o "$WORK/rs.npy" 2>"$WORK/err" || { cat "$WORK/err" >&2; false; }; t1=$(now)
    w=$(echo "$t1 - $t0" | bc -l); echo -e "rs-file\t$w\t" >>"$RES"
    printf '%-4s %-9s %9.3f %10s %s\n' "$r" rs-file "$w" - "$(stat -c %s "$WORK/rs.npy") B"

    t0=$(now); "$BIN" "${ARGS[@]}" --format npy -o - >/dev/null 2>"$WORK/err" || { cat "$WORK/err" >&2; false; }; t1=$(now)
    w=$(echo "$t1 - $t0" | bc -l); echo -e "rs-null\t$w\t" >>"$RES"
    printf '%-4s %-9s %9.3f %10s\n' "$r" rs-null "$w" -

    t0=$(now); j=$("$PY" bench/numpy_model.py --samples $N --slow exact --no-stats); t1=$(now)
    w=$(echo "$t1 - $t0" | bc -l); g=$("$PY" -c "import json,sys; print(json.loads(sys.argv[1])['gen_s'])" "$j")
    echo -e "np-exact\t$w\t$g" >>"$RES"
    printf '%-4s %-9s %9.3f %10.3f\n' "$r" np-exact "$w" "$g"

    t0=$(now); j=$("$PY" bench/numpy_model.py --samples $N --slow exact --no-stats -o "$WORK/np.npy"); t1=$(now)
    w=$(echo "$t1 - $t0" | bc -l); g=$("$PY" -c "import json,sys; d=json.loads(sys.argv[1]); print(d['gen_s'] + d['save_s'])" "$j")
    echo -e "np-save\t$w\t$g" >>"$RES"
    printf '%-4s %-9s %9.3f %10.3f %s\n' "$r" np-save "$w" "$g" "gen+save; $(stat -c %s "$WORK/np.npy") B"

    t0=$(now); j=$("$PY" bench/numpy_model.py --samples $N --slow multirate --no-stats); t1=$(now)
    w=$(echo "$t1 - $t0" | bc -l); g=$("$PY" -c "import json,sys; print(json.loads(sys.argv[1])['gen_s'])" "$j")
    echo -e "np-multi\t$w\t$g" >>"$RES"
    printf '%-4s %-9s %9.3f %10.3f\n' "$r" np-multi "$w" "$g"
done
echo

# --- summary -----------------------------------------------------------------------------
# Statistics from untimed runs (same seeds, so the same samples as the timed runs).
"$PY" bench/numpy_model.py --samples $N --slow exact >"$WORK/np_exact.json"
"$PY" bench/numpy_model.py --samples $N --slow multirate >"$WORK/np_multi.json"
"$BIN" "${ARGS[@]}" --format npy -o "$WORK/rs.npy"
"$PY" bench/numpy_model.py --stats "$WORK/rs.npy" >"$WORK/rs_stats.json"
"$PY" - "$RES" "$N" "$WORK/rs_stats.json" "$WORK/np_exact.json" "$WORK/np_multi.json" <<'EOF'
import json, statistics, sys
res, n = sys.argv[1], int(sys.argv[2])
rows = {}
for line in open(res):
    case, wall, gen = line.rstrip("\n").split("\t")
    rows.setdefault(case, []).append((float(wall), float(gen) if gen else None))
med = {c: statistics.median(w for w, _ in v) for c, v in rows.items()}
best = {c: min(w for w, _ in v) for c, v in rows.items()}
print("== summary: wall time of the whole process (median / best), samples per second (median)")
print(f"{'case':9} {'median_s':>9} {'best_s':>8} {'Msamples/s':>11} {'in-process median_s':>20}")
for c, v in rows.items():
    g = [x for _, x in v if x is not None]
    gs = f"{statistics.median(g):.3f}" if g else "-"
    print(f"{c:9} {med[c]:9.3f} {best[c]:8.3f} {n / med[c] / 1e6:11.2f} {gs:>20}")
print()
print("ratio numpy / accelsim (median wall; best wall in brackets):")
for np_case, rs_case, what in [
    ("np-exact", "rs-null", "numpy exact, in memory   vs accelsim NPY to /dev/null"),
    ("np-save", "rs-file", "numpy exact + np.save    vs accelsim NPY to file"),
    ("np-multi", "rs-null", "numpy multirate, memory  vs accelsim NPY to /dev/null"),
]:
    print(f"  {what}: {med[np_case] / med[rs_case]:6.1f}×  [{best[np_case] / best[rs_case]:.1f}×]")
gen = {c: statistics.median(x for _, x in rows[c]) for c in ("np-exact", "np-multi")}
print(f"  numpy exact in-process generation only vs accelsim to /dev/null: "
      f"{gen['np-exact'] / med['rs-null']:.1f}×; multirate: {gen['np-multi'] / med['rs-null']:.1f}×")
print()
rs = json.load(open(sys.argv[3]))["stats"]
ok = True
print("== statistics of the counts (accelsim seed 0 vs numpy seed 0; different generators)")
for label, path in [("np-exact", sys.argv[4]), ("np-multi", sys.argv[5])]:
    st = json.load(open(path))["stats"]
    for key in ("mean", "std", "diff_std"):
        a, b = rs[key], st[key]
        rel = [abs(y / x - 1) for x, y in zip(a, b)]
        tol = 0.05
        flag = "ok" if max(rel) <= tol else "DIFFERS"
        ok &= flag == "ok"
        fmt = lambda v: "/".join(f"{x:.4f}" for x in v)
        print(f"  {label:8} {key:8} accelsim {fmt(a):>28}  numpy {fmt(b):>28}  "
              f"max rel diff {100 * max(rel):5.2f} %  {flag}")
print("  (min/max counts: accelsim", rs["min"], rs["max"], ")")
print("statistics agree within 5 %" if ok else "WARNING: some statistic differs by more than 5 %")
EOF
