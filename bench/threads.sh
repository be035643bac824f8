#!/usr/bin/env bash
# `accelsim simulate --threads`: whole-process wall time at 1, 2 and 3 threads, and the
# two splits of the second thread's work, to a new file, over an existing file, and to
# /dev/null (no write cost), interleaved so every case sees the same machine load.
#
#   bash bench/threads.sh                    # 24 h at 1 kHz (86.4 M samples, 2.76 GB NPY), REPS=3
#   (prints each case's median and fastest wall time, and the speed-ups of both)
#   DUR=6h REPS=5 bash bench/threads.sh
#   CASES="t1-new t2-new" bash bench/threads.sh   # a subset
#
# Cases (F under $TMPDIR, default /tmp):
#   tN-new       accelsim simulate ADXL335 --duration $DUR --rate 1kHz --threads N -o F.npy (F absent; N = 1, 2)
#   tN-replace   the same over the previous run's F.npy
#   tN-null      the same to /dev/null (--format npy)
#   t2X-KIND     --threads 2 with the work split X in place of the default for that
#                output (the hidden --split): m model, n noise (the second thread's share),
#                mw / nw the same plus a writing thread, w the writing thread alone (the
#                whole simulation on the other). A file defaults to writer (= t2w) at two
#                threads (model+writer at three or more), /dev/null to noise (= t2n).
# Every output is compared with the single-thread one (cmp): a difference stops the script.
set -euo pipefail
trap 'rc=$?; echo "threads.sh: FAILED (exit $rc) at line $LINENO: $BASH_COMMAND" >&2; exit $rc' ERR
set -E

cd "$(dirname "${BASH_SOURCE[0]}")/.."
REPS=${REPS:-3}
DUR=${DUR:-24h}
# shellcheck source=bench/lib.sh
. bench/lib.sh
bench_workdir threads
need_gnu_time
build_release
print_machine
SIM=(simulate ADXL335 --duration "$DUR" --rate 1kHz)
"$BIN" "${SIM[@]}" --threads 1 -o "$WORK/ref.npy" 2>/dev/null
N=$((($(stat -c %s "$WORK/ref.npy") - 128) / 32))
echo "run:     $BIN ${SIM[*]}: $N samples"

RES=$WORK/res.tsv
: >"$RES"
timed() { # CASE CMD...
    local case=$1
    shift
    /usr/bin/time -f '%e %U %S' -o "$WORK/t" "$@" 2>/dev/null >/dev/null
    read -r wall user sys <"$WORK/t"
    printf '%s\t%s\t%s\n' "$case" "$wall" "$(echo "$user + $sys" | bc -l)" >>"$RES"
    printf '  %-12s %7.2f s  %6s M samples/s  CPU %6.2f s\n' "$case" "$wall" \
        "$(msps "$N" "$wall")" "$(echo "$user + $sys" | bc -l)"
}
one() { # CASE
    local c=$1 t=${1:1:1} extra=() f
    case $c in
    t2m-*) extra=(--split model) ;; t2n-*) extra=(--split noise) ;;
    t2mw-*) extra=(--split model+writer) ;; t2nw-*) extra=(--split noise+writer) ;;
    t2w-*) extra=(--split writer) ;;
    esac
    f="$WORK/$c.npy"
    case $c in
    *-new) rm -f "$f"; sync; timed "$c" "$BIN" "${SIM[@]}" --threads "$t" "${extra[@]}" -o "$f" ;;
    *-replace) [ -f "$f" ] || cp "$WORK/ref.npy" "$f"; sync
        timed "$c" "$BIN" "${SIM[@]}" --threads "$t" "${extra[@]}" -o "$f" ;;
    *-null) timed "$c" "$BIN" "${SIM[@]}" --threads "$t" "${extra[@]}" --format npy -o /dev/null ;;
    esac
    case $c in *-null) ;; *) cmp -s "$f" "$WORK/ref.npy" || { echo "$c: output differs from --threads 1" >&2; exit 1; } ;; esac
}
read -r -a CASES <<<"${CASES:-t1-new t2-new t2mw-new t2nw-new t1-replace t2-replace t2mw-replace t2nw-replace t1-null t2-null t2w-null}"
for r in $(seq 1 "$REPS"); do
    echo "rep $r (load $(uptime | sed 's/.*load average: //'))"
    k=${#CASES[@]}
    for j in $(seq 0 $((k - 1))); do one "${CASES[$(((j + r) % k))]}"; done
done
echo
echo "load after: $(uptime | sed 's/.*load average: //')"
python3 - "$RES" "$N" <<'PY'
import statistics, sys
rows = {}
for line in open(sys.argv[1]):
    c, w, cpu = line.split("\t")
    rows.setdefault(c, []).append((float(w), float(cpu)))
n = int(sys.argv[2])
med = {c: statistics.median(w for w, _ in v) for c, v in rows.items()}
low = {c: min(w for w, _ in v) for c, v in rows.items()}
# The median is what a run meets on this machine as it is; the fastest of the runs is the
# nearest to an unloaded machine (a second thread needs a second free core, so other
# users' work cuts the two-thread runs more than the one-thread ones).
print(f"{'case':12} {'median s':>9} {'M samples/s':>12} {'median CPU s':>13} {'fastest s':>10}"
      "  speed-up over t1: of medians, of fastest")
for c, v in rows.items():
    base = "t1-" + c.split("-")[1]
    # GNU time counts in hundredths: a wall time of 0 (a run under 5 ms) has no rate.
    up = (f"{med[base] / med[c]:.2f}, {low[base] / low[c]:.2f}"
          if base in med and med[c] > 0 and low[c] > 0 else "")
    rate = f"{n / med[c] / 1e6:12.1f}" if med[c] > 0 else f"{'n/a':>12}"
    print(f"{c:12} {med[c]:9.2f} {rate} "
          f"{statistics.median(x for _, x in v):13.2f} {low[c]:10.2f}  {up}")
PY
