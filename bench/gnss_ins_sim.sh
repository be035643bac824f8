#!/usr/bin/env bash
# accelsim against gnss-ins-sim (Aceinna's Python IMU simulator): 1 h at 100 Hz, CSV output.
#
#   GNSS_INS_SIM=/path/to/gnss-ins-sim bash bench/gnss_ins_sim.sh    # from the repository root
#   REPS=5 GNSS_INS_SIM=… bash bench/gnss_ins_sim.sh                  # more repetitions (default 3)
#
# gnss-ins-sim is not on PyPI: GNSS_INS_SIM must name a checkout of its repository (the folder
# that holds the `gnss_ins_sim` package). This script neither fetches nor builds it. Its
# Python ($GIS_PY, default: a venv at $VENV, default /tmp/accelsim-gis-venv, made here with
# numpy and matplotlib) runs bench/gnss_ins_sim_1h.py: a still IMU, its 'low-accuracy' error
# model, accelerometer and gyro, 360 000 samples, saved by `Sim.results` as CSV.
#
# Timed, interleaved, REPS times each (wall time of the whole process, interpreter start and
# imports included for gnss-ins-sim):
#   gis          gnss-ins-sim: simulate and write its CSV files (accel, gyro, time and the
#                reference trajectory: it writes them all)
#   rs-default   accelsim simulate ADXL335 --duration 1h --rate 100Hz -o FILE.csv
#   rs-full      the same with bias instability and random walk (every slow term on)
# and reported: medians and best runs, the ratios gis / rs-*, and, as the most conservative
# figure, gnss-ins-sim's in-process `Sim.run` alone (no files, no start-up) against
# accelsim's whole process writing its CSV.
set -euo pipefail
trap 'rc=$?; echo "gnss_ins_sim.sh: FAILED (exit $rc) at line $LINENO: $BASH_COMMAND" >&2; exit $rc' ERR
set -E

if [ -z "${GNSS_INS_SIM:-}" ]; then
    echo "gnss_ins_sim.sh: set GNSS_INS_SIM to a gnss-ins-sim checkout (a folder holding gnss_ins_sim/)" >&2
    exit 2
fi
if [ ! -d "$GNSS_INS_SIM/gnss_ins_sim" ]; then
    echo "gnss_ins_sim.sh: GNSS_INS_SIM=$GNSS_INS_SIM holds no gnss_ins_sim/ package folder" >&2
    exit 2
fi
# A relative path is taken from where the script was started, before it moves to the root.
GNSS_INS_SIM=$(cd "$GNSS_INS_SIM" && pwd)
cd "$(dirname "${BASH_SOURCE[0]}")/.."
source bench/lib.sh
REPS=${REPS:-3}
VENV=${VENV:-/tmp/accelsim-gis-venv}
if [ -z "${GIS_PY:-}" ]; then
    [ -x "$VENV/bin/python" ] || python3 -m venv "$VENV"
    GIS_PY=$VENV/bin/python
    "$GIS_PY" -c "import numpy, matplotlib" 2>/dev/null \
        || "$GIS_PY" -m pip install -q --disable-pip-version-check numpy matplotlib
fi
bench_workdir gis
build_release
print_machine
"$GIS_PY" -c "import sys, numpy; print('python', sys.version.split()[0], '· numpy', numpy.__version__)"
echo "gnss-ins-sim: $GNSS_INS_SIM ($(git -C "$GNSS_INS_SIM" rev-parse --short HEAD 2>/dev/null || echo 'not a git checkout'))"

DEFAULT=(simulate ADXL335 --duration 1h --rate 100Hz)
FULL=("${DEFAULT[@]}" --bias-instability 40ug --instability-band 1s..1000s --random-walk '3ug*rtHz')
echo "rs-default: $BIN ${DEFAULT[*]} -o FILE.csv"
echo "rs-full:    $BIN ${FULL[*]} -o FILE.csv"
echo

now() { date +%s.%N; }
RES=$WORK/results.tsv
: >"$RES"
printf '%-4s %-11s %9s %9s %s\n' rep case wall_s run_s bytes
for r in $(seq 1 "$REPS"); do
    rm -rf "$WORK/gis"
    t0=$(now)
    j=$(PYTHONPATH="$GNSS_INS_SIM" "$GIS_PY" bench/gnss_ins_sim_1h.py "$WORK/gis" | tail -n 1)
    t1=$(now)
    w=$(echo "$t1 - $t0" | bc -l)
    run=$("$GIS_PY" -c "import json,sys; print(json.loads(sys.argv[1])['run_s'])" "$j")
    bytes=$(du -cb "$WORK"/gis/*.csv | tail -n 1 | cut -f1)
    echo -e "gis\t$w\t$run" >>"$RES"
    printf '%-4s %-11s %9.3f %9.3f %s\n' "$r" gis "$w" "$run" "$bytes B in $(ls "$WORK"/gis/*.csv | wc -l) CSV files"
    rm -rf "$WORK/gis"
    for c in default full; do
        if [ $c = default ]; then args=("${DEFAULT[@]}"); else args=("${FULL[@]}"); fi
        t0=$(now); "$BIN" "${args[@]}" -o "$WORK/rs.csv" 2>"$WORK/err" || { cat "$WORK/err" >&2; false; }; t1=$(now)
        w=$(echo "$t1 - $t0" | bc -l)
        echo -e "rs-$c\t$w\t" >>"$RES"
        printf '%-4s %-11s %9.3f %9s %s\n' "$r" "rs-$c" "$w" - "$(stat -c %s "$WORK/rs.csv") B"
        rm -f "$WORK/rs.csv"
    done
done
echo
"$GIS_PY" - "$RES" <<'PY'
import statistics, sys
rows = {}
for line in open(sys.argv[1]):
    case, wall, run = line.rstrip("\n").split("\t")
    rows.setdefault(case, []).append((float(wall), float(run) if run else None))
med = {c: statistics.median(w for w, _ in v) for c, v in rows.items()}
best = {c: min(w for w, _ in v) for c, v in rows.items()}
print("== summary: wall time of the whole process, 360 000 samples (1 h at 100 Hz)")
print(f"{'case':11} {'median_s':>9} {'best_s':>8} {'samples/s':>11}")
for c in rows:
    print(f"{c:11} {med[c]:9.3f} {best[c]:8.3f} {360000 / med[c]:11.3g}")
run = statistics.median(x for _, x in rows["gis"])
print()
for rs in ("rs-default", "rs-full"):
    print(f"gis / {rs}: {med['gis'] / med[rs]:6.0f}× of medians, {best['gis'] / best[rs]:.0f}× of the best runs; "
          f"gnss-ins-sim's Sim.run alone ({run:.2f} s) / {rs}: {run / med[rs]:.0f}×")
PY
