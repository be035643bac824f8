#!/usr/bin/env bash
# Two accelsim binaries on the same command, interleaved (each round the other one first),
# the fastest and the median wall time of each and their ratios: how a change to the code
# shows in a whole process on a shared machine, where the fastest runs are the steadier
# measure.
#
#   bash bench/binaries.sh OLD_BIN [NEW_BIN]     # NEW_BIN defaults to this tree's release build
#   ROUNDS=40 DUR=2h bash bench/binaries.sh /tmp/old/target/release/accelsim
#
# The command: accelsim simulate ADXL335 --duration $DUR --rate 1kHz --threads 1 --format npy
# -o /dev/null (set ARGS to time another one, e.g. ARGS="simulate ADXL335 --duration 2h -o -";
# ARGS is split at spaces, without quoting). ROUNDS ≥ 1.
set -euo pipefail
trap 'rc=$?; echo "binaries.sh: FAILED (exit $rc) at line $LINENO: $BASH_COMMAND" >&2; exit $rc' ERR
set -E

[ $# -ge 1 ] || { echo "usage: bash bench/binaries.sh OLD_BIN [NEW_BIN]" >&2; exit 2; }
# Paths as given, from the caller's folder (before the cd below).
for b in "$@"; do [ -x "$b" ] || { echo "binaries.sh: $b is not an executable" >&2; exit 2; }; done
OLD=$(realpath -- "$1")
NEW=${2:+$(realpath -- "$2")}
cd "$(dirname "${BASH_SOURCE[0]}")/.."
# shellcheck source=bench/lib.sh
. bench/lib.sh
bench_workdir binaries
if [ -z "$NEW" ]; then build_release; NEW=$PWD/$BIN; fi
print_machine
ROUNDS=${ROUNDS:-40}
[ "$ROUNDS" -ge 1 ] || { echo "binaries.sh: ROUNDS must be ≥ 1" >&2; exit 2; }
DUR=${DUR:-2h}
read -r -a CMD <<<"${ARGS:-simulate ADXL335 --duration $DUR --rate 1kHz --threads 1 --format npy -o /dev/null}"
echo "command: accelsim ${CMD[*]}; $ROUNDS rounds"
python3 - "$OLD" "$NEW" "$ROUNDS" "${CMD[@]}" <<'PY'
import statistics, subprocess, sys, time
old, new, rounds, cmd = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4:]
times = {"old": [], "new": []}
for r in range(rounds):
    order = [("old", old), ("new", new)]
    for name, binary in order if r % 2 == 0 else order[::-1]:
        t = time.perf_counter()
        run = subprocess.run([binary, *cmd], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        if run.returncode != 0:
            sys.exit(f"{binary} {' '.join(cmd)}: exit {run.returncode}\n{run.stderr.decode(errors='replace')}")
        times[name].append(time.perf_counter() - t)
for name, binary in (("old", old), ("new", new)):
    v = times[name]
    print(f"{name}: fastest {min(v):.4f} s, median {statistics.median(v):.4f} s  ({binary})")
print("old / new: fastest %.3f, median %.3f" % (
    min(times["old"]) / min(times["new"]),
    statistics.median(times["old"]) / statistics.median(times["new"])))
PY
