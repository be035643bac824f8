#!/usr/bin/env bash
# The costs behind docs/SCALING.md: Monte Carlo members per second per core, what a shard
# costs beyond its members, and what `accelsim merge` costs per member.
#
#   bash bench/shards.sh                 # from the repository root
#   MEMBERS=8 bash bench/shards.sh       # members of the 1 h runs (default 40)
#
# 1. Per-member cost of a 1 h run at 100 Hz (360 000 samples), one thread, for an analog
#    (ADXL335) and a digital part (LSM6DSO at its 104 Hz ODR): the run's own elapsed_s
#    (montecarlo --json) over its members.
# 2. Shard overhead: 640 members × 60 s run once whole (--threads 1), then as 8 shards run one
#    after another (8 processes, --threads 1, each writing its shard file) plus the merge:
#    the difference is what splitting costs; and the fixed cost of one shard process with
#    1 member of 1 s.
# 3. Merge: 100 shards of 100 members (10 000 members, 10 s each) merged; bytes per member.
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."
MEMBERS=${MEMBERS:-40}
WORK=$(mktemp -d "${TMPDIR:-/tmp}/accelsim-shards.XXXXXX")
trap 'rm -rf "$WORK"' EXIT
cargo build --release --quiet -p accelsim-cli
A=$PWD/target/release/accelsim
cd "$WORK"
now() { date +%s.%N; }
elapsed() { python3 -c 'import json,sys; print(json.load(sys.stdin)["elapsed_s"])'; }

echo "--- 1. per-member cost, 1 h at 100 Hz, 1 thread, $MEMBERS members"
for part in ADXL335 LSM6DSO; do
    e=$("$A" montecarlo "$part" -n "$MEMBERS" --duration 1h --threads 1 --force --json 2>/dev/null | elapsed)
    echo "$part: $e s for $MEMBERS members = $(echo "$e / $MEMBERS" | bc -l | cut -c1-6) s per member = $(echo "$MEMBERS / $e" | bc -l | cut -c1-6) members/s per core"
done

echo "--- 2. shard overhead: 640 members × 60 s, whole vs 8 shards + merge (1 thread each)"
t0=$(now); "$A" montecarlo ADXL335 -n 640 --duration 60s --threads 1 -o whole.csv 2>/dev/null >/dev/null; t1=$(now)
whole=$(echo "$t1 - $t0" | bc -l)
t0=$(now)
for i in $(seq 8); do "$A" montecarlo ADXL335 -n 640 --duration 60s --threads 1 --shard "$i/8" -o "s-$i.csv" 2>/dev/null; done
t1=$(now)
"$A" merge s-*.csv -o merged.csv >/dev/null 2>&1; t2=$(now)
cmp whole.csv merged.csv
shards=$(echo "$t1 - $t0" | bc -l); merge=$(echo "$t2 - $t1" | bc -l)
printf 'whole %.3f s; 8 shards %.3f s + merge %.3f s; overhead %.3f s = %.1f ms per shard\n' \
    "$whole" "$shards" "$merge" "$(echo "$shards + $merge - $whole" | bc -l)" "$(echo "($shards + $merge - $whole) * 1000 / 8" | bc -l)"
t0=$(now)
for i in $(seq 20); do "$A" montecarlo ADXL335 -n 1 --duration 1s --threads 1 --shard 1/1 -o one.csv 2>/dev/null; done
t1=$(now)
printf 'one shard process (1 member of 1 s, spec parsed, file written): %.1f ms\n' "$(echo "($t1 - $t0) * 1000 / 20" | bc -l)"

echo "--- 3. merge: 100 shards × 100 members"
for i in $(seq 100); do "$A" montecarlo ADXL335 -n 10000 --duration 10s --threads 1 --shard "$i/100" -o "m-$i.csv" --force 2>/dev/null & 
    if (( i % 2 == 0 )); then wait; fi; done; wait
bytes=$(cat m-*.csv | wc -c)
t0=$(now); "$A" merge m-*.csv --json -o all.csv >/dev/null 2>&1; t1=$(now)
printf 'merge of 10000 members in 100 files (%d bytes, %.0f bytes per member): %.3f s = %.1f µs per member\n' \
    "$bytes" "$(echo "$bytes / 10000" | bc -l)" "$(echo "$t1 - $t0" | bc -l)" "$(echo "($t1 - $t0) * 1000000 / 10000" | bc -l)"
nproc; uptime
