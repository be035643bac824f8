#!/usr/bin/env bash
# Fuzz every input reader with libFuzzer (cargo-fuzz) for a fixed time each.
#
#   scripts/fuzz.sh [SECONDS] [TARGET…]     (default: 60 s each, every target)
#
# Targets (fuzz/fuzz_targets/): spec, scenario, trajectory, temperature, recording_csv, npy,
# report_request.
# Each checks that its reader returns an error or a valid result (finite, bounded values),
# never panics, hangs or runs out of memory. Works on the stable toolchain: cargo-fuzz's
# nightly-only flags are let through with RUSTC_BOOTSTRAP=1, and no sanitizer is used
# (`-s none`: safe Rust; libFuzzer's coverage guidance still applies). Seeds come from the
# bad-input corpus (crates/accelsim-cli/tests/bad-inputs) and the examples; the working
# corpus is kept in fuzz/corpus/TARGET, crashes in fuzz/artifacts/TARGET (both untracked).
# A finding: the script exits 1 and names the crashing input; add it as a regression case
# to crates/accelsim-cli/tests/bad-inputs/cases.tsv, fix the reader, and run again.
set -euo pipefail
cd "$(dirname "$0")/.."
secs="${1:-60}"
shift || true
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=(spec scenario trajectory temperature recording_csv npy report_request)

if ! cargo fuzz --version >/dev/null 2>&1; then
  cargo install cargo-fuzz --locked
fi
export RUSTC_BOOTSTRAP=1

seed() { # seed TARGET: copy matching files into the target's corpus
  local t="$1" dir="fuzz/corpus/$1"
  mkdir -p "$dir"
  local bad=crates/accelsim-cli/tests/bad-inputs
  case "$t" in
    spec) cp -n crates/accelsim/catalog/*.toml "$dir" 2>/dev/null || true
          cp -n "$bad"/spec-*.toml "$dir" 2>/dev/null || true ;;
    scenario) cp -n examples/scenarios/*.toml "$dir" 2>/dev/null || true
              cp -n "$bad"/scen-*.toml "$dir" 2>/dev/null || true ;;
    trajectory) cp -n "$bad"/traj-*.csv "$dir" 2>/dev/null || true ;;
    temperature) cp -n "$bad"/temp-*.csv "$dir" 2>/dev/null || true ;;
    recording_csv) for f in "$bad"/rec-*.csv; do [ -e "$f" ] && { printf '\0' | cat - "$f" > "$dir/$(basename "$f")"; }; done ;;
    report_request) cp -n examples/report/*.toml "$dir" 2>/dev/null || true
                    cp -n "$bad"/req-*.toml "$dir" 2>/dev/null || true ;;
    npy) for f in "$bad"/*.npy; do [ -e "$f" ] && tail -c +7 "$f" > "$dir/$(basename "$f")"; done ;;
  esac
}

cd fuzz
cargo fuzz build -s none -O >/dev/null
cd ..
found=0
for t in "${targets[@]}"; do
  seed "$t"
  mkdir -p "fuzz/artifacts/$t"
  log="fuzz/artifacts/$t/last-run.log"
  echo "== $t: ${secs} s"
  if (cd fuzz && cargo fuzz run -s none -O "$t" "corpus/$t" -- \
        -max_total_time="$secs" -max_len=4096 -timeout=10 -rss_limit_mb=2048 \
        -print_final_stats=1 >"../$log" 2>&1); then
    grep -E "stat::number_of_executed_units|stat::new_units_added" "$log" | tr '\n' ' '
    echo "corpus: $(ls "fuzz/corpus/$t" | wc -l) inputs; no finding"
  else
    found=1
    echo "FINDING in $t:"
    grep -E "panicked|ERROR|SUMMARY|Test unit written" "$log" | head -5
  fi
done
exit "$found"
