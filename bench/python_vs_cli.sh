#!/usr/bin/env bash
# Simulating into NumPy from Python against the CLI writing NPY, side by side.
#
#   bash bench/python_vs_cli.sh                        # from the repository root
#   REPS=9 PYTHON=/path/to/venv/bin/python bash bench/python_vs_cli.sh
#
# Needs the Python package installed in $PYTHON's environment (pip install ./python;
# default PYTHON: python/.venv/bin/python) and builds the release CLI. Each repetition runs,
# interleaved so both see the same load:
#   cli   `accelsim simulate ADXL335 --duration 1h --rate 1kHz --instance seed:7 --units mps2
#         -o x.npy` (3.6 M samples, 4 float64 columns, 115 MB): whole-process wall time;
#   py    `accelsim.simulate(Part("ADXL335", "seed:7"), duration=3600, rate=1000)` into a
#         NumPy array (the same bits plus the t column): the call's time in a warm
#         interpreter (perf_counter), and the whole process (start, import, call) wall time.
# Prints each run and the median and best M samples/s of each, and `uptime`.
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."
REPS=${REPS:-7}
PY=${PYTHON:-python/.venv/bin/python}
WORK=$(mktemp -d "${TMPDIR:-/tmp}/accelsim-pybench.XXXXXX")
trap 'rm -rf "$WORK"' EXIT
cargo build --release --quiet -p accelsim-cli
BIN=target/release/accelsim
N=3600000
"$PY" -c "import accelsim" || { echo "error: $PY has no accelsim: pip install ./python" >&2; exit 2; }

cat > "$WORK/run.py" <<'PYEOF'
import sys, time
import accelsim
part = accelsim.Part("ADXL335", instance="seed:7")
t0 = time.perf_counter()
x = accelsim.simulate(part, duration=3600, rate=1000)
dt = time.perf_counter() - t0
assert x.shape == (3600000, 3)
print(f"{dt:.4f}")
PYEOF

now() { date +%s.%N; }
cli=() ; pycall=() ; pyproc=()
for r in $(seq "$REPS"); do
    t0=$(now); "$BIN" simulate ADXL335 --duration 1h --rate 1kHz --instance seed:7 --units mps2 -o "$WORK/x.npy" 2>/dev/null; t1=$(now)
    c=$(echo "$t1 - $t0" | bc -l); rm -f "$WORK/x.npy"
    t0=$(now); p=$("$PY" "$WORK/run.py"); t1=$(now)
    w=$(echo "$t1 - $t0" | bc -l)
    cli+=("$c"); pycall+=("$p"); pyproc+=("$w")
    printf 'rep %d: cli %.3f s   python call %.3f s   python process %.3f s\n' "$r" "$c" "$p" "$w"
done

stats() { # name values... : median and best as M samples/s
    local name=$1; shift
    printf '%s\n' "$@" | sort -g | awk -v n="$N" -v name="$name" '
        { v[NR] = $1 } END {
            med = (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2
            printf "%-34s median %.3f s = %5.1f M samples/s   best %.3f s = %5.1f M samples/s\n",
                name, med, n / med / 1e6, v[1], n / v[1] / 1e6 }'
}
echo "--- $REPS interleaved repetitions, 3.6 M samples each"
stats "CLI -> NPY file (process)" "${cli[@]}"
stats "Python -> numpy (simulate call)" "${pycall[@]}"
stats "Python -> numpy (whole process)" "${pyproc[@]}"
uptime
