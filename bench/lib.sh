# Shared set-up of the whole-process benchmark scripts (sourced, from the repository root).
#
#   bench_workdir NAME   a scratch folder under $TMPDIR (default /tmp) in $WORK, removed on exit
#   need_gnu_time        stops with a message when /usr/bin/time is not GNU time
#   build_release        builds the release CLI; sets BIN
#   print_machine        cores, CPU, the scratch folder's file system, date, load and memory

bench_workdir() {
    WORK=$(mktemp -d "${TMPDIR:-/tmp}/accelsim-$1.XXXXXX")
    trap 'rm -rf "$WORK"' EXIT
}

need_gnu_time() {
    if ! /usr/bin/time -f %e -o /dev/null true 2>/dev/null; then
        echo "needs GNU time (/usr/bin/time): apt-get install time" >&2
        exit 1
    fi
}

build_release() {
    cargo build --release -p accelsim-cli 2>&1 | tail -n 1
    BIN=target/release/accelsim
}

print_machine() {
    echo "machine: $(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p'); $(df -T "$WORK" | awk 'NR==2 {print $2}') at $WORK"
    echo "date:    $(date -u +%Y-%m-%dT%H:%M:%SZ); load: $(uptime | sed 's/.*load average: //')"
    # New files need free memory: with the page cache full, writing one waits on reclaim.
    echo "memory:  $(free -m | awk '/^Mem:/ {print $7 " MiB available, " $6 " MiB buffers and page cache"}')"
}

msps() { # N WALL: N samples in WALL seconds as M samples/s, or n/a for a wall time of 0
    # (GNU time's %e counts in hundredths: a run under 5 ms reads 0.00)
    awk -v n="$1" -v w="$2" 'BEGIN { if (w > 0) printf "%.1f", n / w / 1e6; else printf "n/a" }'
}
