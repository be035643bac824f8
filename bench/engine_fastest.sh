#!/usr/bin/env bash
# The engine benchmarks (criterion, `benches/engine.rs`) run ROUNDS times, interleaved
# when more than one binary is given, and each benchmark's fastest round: on a shared
# machine other work only ever slows a run down, so the fastest of several rounds is the
# nearest to the code's own cost, and ratios of fastest rounds are steadier than ratios
# of single runs.
#
#   bash bench/engine_fastest.sh                       # this tree's bench, ROUNDS=5
#   ROUNDS=7 FILTER='full_chain_1khz$|baseline' bash bench/engine_fastest.sh
#   bash bench/engine_fastest.sh OLD_BENCH_BINARY      # that binary against this tree's
#
# Prints ns per 3-axis sample (criterion's estimate per round ÷ 8192 samples per
# iteration): every round, then the fastest, per benchmark and binary.
set -euo pipefail
trap 'rc=$?; echo "engine_fastest.sh: FAILED (exit $rc) at line $LINENO: $BASH_COMMAND" >&2; exit $rc' ERR
set -E

# Older binaries as given, from the caller's folder (before the cd below).
OLDER=()
for b in "$@"; do
    [ -x "$b" ] || { echo "engine_fastest.sh: $b is not an executable" >&2; exit 2; }
    OLDER+=("$(realpath -- "$b")")
done
cd "$(dirname "${BASH_SOURCE[0]}")/.."
ROUNDS=${ROUNDS:-5}
FILTER=${FILTER:-'adxl335_still_1khz$|adxl335_full_chain_1khz$|baseline'}
# shellcheck source=bench/lib.sh
. bench/lib.sh
bench_workdir engine-fastest
print_machine
this=$(cargo bench -p accelsim --bench engine --no-run 2>&1 | sed -n 's/.*Executable benches\/engine.rs (\(.*\))/\1/p')
[ -x "$this" ] || { echo "could not build the engine bench" >&2; exit 1; }
BINS=("${OLDER[@]}" "$this")
RES=$WORK/res.tsv
: >"$RES"
for r in $(seq 1 "$ROUNDS"); do
    echo "round $r (load $(uptime | sed 's/.*load average: //'))"
    for b in "${BINS[@]}"; do
        "$b" --bench --output-format bencher "$FILTER" 2>/dev/null | tr -d , |
            awk -v bin="$b" '/^test / { printf "%s\t%s\t%.3f\n", bin, $2, $5 / 8192 }' >>"$RES"
    done
done
echo "load after: $(uptime | sed 's/.*load average: //')"
python3 - "$RES" <<'PY'
import sys
rows = {}
for line in open(sys.argv[1]):
    b, name, ns = line.rstrip("\n").split("\t")
    rows.setdefault((name, b), []).append(float(ns))
print(f"{'benchmark':52} {'fastest ns':>10}  every round (ns per sample)  binary")
for (name, b), v in rows.items():
    print(f"{name:52} {min(v):10.2f}  {' '.join(f'{x:.2f}' for x in v)}  {b}")
PY
