#!/usr/bin/env bash
# Whole-process write throughput of `accelsim simulate` against `dd` writing the same bytes,
# for a new and for a replaced file, and CSV with and without --digits.
#
#   bash bench/write_speed.sh                         # 1 h at 1 kHz, REPS=5
#   DUR=24h REPS=3 bash bench/write_speed.sh          # the 24 h run (2.76 GB per NPY file)
#   BEFORE=/path/to/old/accelsim bash bench/write_speed.sh   # also time another binary: each
#                                     # npy*/csv* case again as before-CASE, interleaved
#   CASES="npy-new npy-replace dd-new dd-replace" bash bench/write_speed.sh   # a subset
#
# Every case runs REPS times, interleaved (case order rotated each repetition), so all see
# the same machine load; the summary gives medians and the ratios of medians.
#   npy-new       accelsim simulate ADXL335 --duration $DUR --rate 1kHz -o F.npy (F absent)
#   npy-replace   the same with F.npy already there (the previous run's file)
#   npy1-new, npy1-replace   the same with --threads 1 (the default is all cores)
#   dd-new        dd if=/dev/zero of=F.bin bs=1M, the NPY file's byte count (F absent)
#   dd-replace    the same over an existing F.bin (dd truncates it, as a replace frees it)
#   dd64k-new, dd64k-replace   the same with bs=64k: on the fourth development machine
#                 (Linux 6.18, a virtual machine) writes of 1 MB into a new file cost the
#                 kernel 2-8 times as much as writes of 64 KB in some series (not in
#                 others), so NPY is compared with the faster of the two (docs/BENCHMARKS.md)
#   csv           ... -o F.csv (replacing; shortest round-trip numbers)
#   csv-digits6   ... --digits 6 -o F.csv (replacing)
#   csv1, csv1-digits6   the same with --threads 1
# Wall time and CPU (user + sys) from GNU time (%e, %U + %S; %M peak RSS); files under $TMPDIR (default /tmp), deleted.
set -euo pipefail
trap 'rc=$?; echo "write_speed.sh: FAILED (exit $rc) at line $LINENO: $BASH_COMMAND" >&2; exit $rc' ERR
set -E

cd "$(dirname "${BASH_SOURCE[0]}")/.."
REPS=${REPS:-5}
DUR=${DUR:-1h}
# shellcheck source=bench/lib.sh
. bench/lib.sh
bench_workdir write
need_gnu_time
build_release
print_machine

SIM=(simulate ADXL335 --duration "$DUR" --rate 1kHz)
"$BIN" "${SIM[@]}" -o "$WORK/probe.npy" 2>/dev/null
BYTES=$(stat -c %s "$WORK/probe.npy")
N=$(((BYTES - 128) / 32))
rm -f "$WORK/probe.npy"
echo "run:     $BIN ${SIM[*]}: $N samples, NPY $BYTES bytes"

RES=$WORK/res.tsv
: >"$RES"
timed() { # CASE CMD... : run under GNU time, record wall and peak RSS
    local case=$1
    shift
    /usr/bin/time -f '%e %M %U %S' -o "$WORK/t" "$@" 2>/dev/null >/dev/null
    read -r wall rss user sys <"$WORK/t"
    printf '%s\t%s\t%s\t%s\n' "$case" "$wall" "$rss" "$(echo "$user + $sys" | bc -l)" >>"$RES"
    printf '  %-20s %8.2f s %8s M samples/s  CPU %6.2f s  peak RSS %7d KB\n' "$case" "$wall" \
        "$(msps "$N" "$wall")" "$(echo "$user + $sys" | bc -l)" "$rss"
}
dd_bs() { # CASE: dd's block size for a dd case
    case $1 in dd64k-*) echo 64k ;; *) echo 1M ;; esac
}
one() { # CASE: a case of the list above, or before-CASE for the same with $BEFORE
    local BIN=$BIN c=$1
    if [[ $c == before-* ]]; then BIN=$BEFORE; c=${c#before-}; fi
    case $c in
    npy-new) rm -f "$WORK/a.npy"; sync; timed "$1" "$BIN" "${SIM[@]}" -o "$WORK/a.npy" ;;
    npy-replace) [ -f "$WORK/a.npy" ] || "$BIN" "${SIM[@]}" -o "$WORK/a.npy" 2>/dev/null; sync
        timed "$1" "$BIN" "${SIM[@]}" -o "$WORK/a.npy" ;;
    npy1-new) rm -f "$WORK/b.npy"; sync; timed "$1" "$BIN" "${SIM[@]}" --threads 1 -o "$WORK/b.npy" ;;
    npy1-replace) [ -f "$WORK/b.npy" ] || "$BIN" "${SIM[@]}" -o "$WORK/b.npy" 2>/dev/null; sync
        timed "$1" "$BIN" "${SIM[@]}" --threads 1 -o "$WORK/b.npy" ;;
    dd-new | dd64k-new) rm -f "$WORK/d.bin"; sync
        timed "$1" dd if=/dev/zero of="$WORK/d.bin" bs="$(dd_bs "$c")" count="$BYTES" iflag=count_bytes ;;
    dd-replace | dd64k-replace) [ -f "$WORK/d.bin" ] || dd if=/dev/zero of="$WORK/d.bin" bs=1M count="$BYTES" iflag=count_bytes 2>/dev/null; sync
        timed "$1" dd if=/dev/zero of="$WORK/d.bin" bs="$(dd_bs "$c")" count="$BYTES" iflag=count_bytes ;;
    csv) sync; timed "$1" "$BIN" "${SIM[@]}" -o "$WORK/a.csv" ;;
    csv-digits6) sync; timed "$1" "$BIN" "${SIM[@]}" --digits 6 -o "$WORK/a.csv" ;;
    csv1) sync; timed "$1" "$BIN" "${SIM[@]}" --threads 1 -o "$WORK/a.csv" ;;
    csv1-digits6) sync; timed "$1" "$BIN" "${SIM[@]}" --threads 1 --digits 6 -o "$WORK/a.csv" ;;
    *) echo "write_speed.sh: unknown case $1" >&2; exit 2 ;;
    esac
}
read -r -a CASES <<<"${CASES:-npy-new npy-replace dd-new dd-replace dd64k-new dd64k-replace csv csv-digits6}"
if [ -n "${BEFORE:-}" ]; then
    for c in "${CASES[@]}"; do [[ $c == dd* ]] || CASES+=("before-$c"); done
fi
for r in $(seq 1 "$REPS"); do
    echo "rep $r"
    k=${#CASES[@]}
    for j in $(seq 0 $((k - 1))); do one "${CASES[$(((j + r) % k))]}"; done
done
echo
echo "load after: $(uptime | sed 's/.*load average: //')"
python3 - "$RES" "$N" <<'EOF'
import statistics, sys
rows = {}
for line in open(sys.argv[1]):
    c, w, r, cpu = line.split("\t")
    rows.setdefault(c, []).append((float(w), int(r), float(cpu)))
n = int(sys.argv[2])
med = {c: statistics.median(w for w, _, _ in v) for c, v in rows.items()}
cpu = {c: statistics.median(x for _, _, x in v) for c, v in rows.items()}
print(f"{'case':20} {'median s':>9} {'M samples/s':>12} {'median CPU s':>13} {'max RSS KB':>11}")
# GNU time counts in hundredths: a wall time of 0 (a run under 5 ms) has no rate or ratio.
for c, v in rows.items():
    rate = f"{n / med[c] / 1e6:12.1f}" if med[c] > 0 else f"{'n/a':>12}"
    print(f"{c:20} {med[c]:9.2f} {rate} {cpu[c]:13.2f} {max(r for _, r, _ in v):11d}")
print()
def ratio(a, b, what):
    if a in med and b in med and med[a] > 0:
        print(f"  {what}: {med[b] / med[a]:.2f}")
ratio("npy-new", "dd-new", "NPY new / dd new (throughput ratio)")
ratio("npy-replace", "dd-replace", "NPY replace / dd replace")
ratio("npy-new", "dd64k-new", "NPY new / dd bs=64k new")
ratio("npy-replace", "dd64k-replace", "NPY replace / dd bs=64k replace")
for kind in ("new", "replace"):
    dds = [d for d in (f"dd-{kind}", f"dd64k-{kind}") if d in med]
    if f"npy-{kind}" in med and dds:
        best = min(dds, key=lambda d: med[d])
        ratio(f"npy-{kind}", best, f"NPY {kind} / the faster dd ({best})")
ratio("npy-new", "npy1-new", "NPY new, all cores / --threads 1 (speed-up)")
ratio("npy-replace", "npy1-replace", "NPY replace, all cores / --threads 1 (speed-up)")
ratio("csv", "npy-replace", "CSV / NPY (throughput ratio)")
ratio("csv-digits6", "npy-replace", "CSV --digits 6 / NPY")
for c in list(rows):
    ratio(c, "before-" + c, f"speed-up {c}, this / BEFORE")
EOF
