//! Bounded work: a run's time and memory are estimated before it starts and refused past a
//! stated limit unless `--force`; worker threads are capped at a multiple of the cores.

use anyhow::{bail, Result};

/// Samples per second one worker thread simulates through the full chain, a deliberately
/// low round figure (docs/BENCHMARKS.md measures about 25 M/s per thread for the Monte Carlo
/// and 46 M/s for `simulate` to NPY), so estimates err long.
pub const SAMPLES_PER_SECOND_PER_THREAD: f64 = 10e6;
/// Samples per second one thread of the Allan fit's bootstrap simulates and analyses, a
/// low round figure: on a busy hour of the 2-core development machine, its replicates of
/// white noise ran at about 380 M/s per thread and those with a fitted floor at about
/// 135 M/s (10⁹ samples of a 10⁸-sample column: 1.3 s and 3.7 s on two threads;
/// docs/BENCHMARKS.md, 2026-12-24, fifth part).
pub const BOOTSTRAP_SAMPLES_PER_SECOND_PER_THREAD: f64 = 100e6;
/// Longest estimated run started without `--force`, seconds (one hour).
pub const MAX_SECONDS: f64 = 3600.0;
/// Most memory a run may hold without `--force`, bytes (4 GB).
pub const MAX_HELD_BYTES: f64 = 4e9;
/// Worker threads allowed per core; more only add overhead (results do not depend on it).
pub const THREADS_PER_CORE: usize = 4;

/// Cores of this machine.
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// `--threads` as used: all cores by default, at most [`THREADS_PER_CORE`] × cores.
pub fn effective_threads(requested: Option<usize>) -> usize {
    requested.map_or(cores(), |t| t.min(THREADS_PER_CORE * cores()))
}

/// The thread count to use for `--threads`: `None` for all cores; a request above
/// [`THREADS_PER_CORE`] × cores is lowered to that, with a note.
pub fn threads(requested: Option<usize>) -> Option<usize> {
    let cap = THREADS_PER_CORE * cores();
    match requested {
        Some(t) if t > cap => {
            eprintln!(
                "note: --threads {t} lowered to {cap} ({THREADS_PER_CORE} × {} cores); results are the same at any thread count",
                cores()
            );
            Some(cap)
        }
        t => t,
    }
}

/// Seconds `samples` simulated samples take on `threads` workers at
/// [`SAMPLES_PER_SECOND_PER_THREAD`]: the estimate every limit and `--dry-run` use.
pub fn estimate_seconds(samples: f64, threads: usize) -> f64 {
    samples / (SAMPLES_PER_SECOND_PER_THREAD * threads.max(1) as f64)
}

/// A duration for people: seconds, minutes, hours or days.
pub fn human_time(s: f64) -> String {
    if s < 120.0 {
        format!("{s:.0} s")
    } else if s < 7200.0 {
        format!("{:.0} min", s / 60.0)
    } else if s < 172_800.0 {
        format!("{:.1} h", s / 3600.0)
    } else {
        format!("{:.0} days", s / 86400.0)
    }
}

fn human_bytes(b: f64) -> String {
    if b < 1e9 {
        format!("{:.0} MB", b / 1e6)
    } else if b < 1e12 {
        format!("{:.1} GB", b / 1e9)
    } else {
        format!("{:.1} TB", b / 1e12)
    }
}

/// Refuses a run of `samples` simulated samples on `threads` workers holding `held_bytes`
/// of memory when the estimate passes [`MAX_SECONDS`] or [`MAX_HELD_BYTES`], unless `force`.
/// `what` names the run and `shrink` the options that make it smaller.
pub fn check_work(
    what: &str,
    samples: f64,
    threads: usize,
    held_bytes: f64,
    force: bool,
    shrink: &str,
) -> Result<()> {
    let seconds = estimate_seconds(samples, threads);
    if force {
        return Ok(());
    }
    let mut over = Vec::new();
    // NaN or infinite estimates are over the limit too.
    if !seconds.is_finite() || seconds > MAX_SECONDS {
        over.push(format!(
            "{samples:.3e} samples would take about {} on {threads} thread{} (limit {})",
            human_time(seconds),
            if threads == 1 { "" } else { "s" },
            human_time(MAX_SECONDS)
        ));
    }
    if !held_bytes.is_finite() || held_bytes > MAX_HELD_BYTES {
        over.push(format!(
            "the results would hold about {} of memory (limit {})",
            human_bytes(held_bytes),
            human_bytes(MAX_HELD_BYTES)
        ));
    }
    if !over.is_empty() {
        bail!(
            "{what}: {}; lower {shrink}, or add --force to run it anyway",
            over.join(", and ")
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_small_run_passes_and_a_huge_one_is_refused_unless_forced() {
        assert!(check_work("x", 6e6, 2, 1e5, false, "-n").is_ok());
        let e = check_work("x", 6e15, 2, 1e5, false, "-n").unwrap_err();
        assert!(e.to_string().contains("--force"), "{e}");
        assert!(check_work("x", 1e3, 2, 1e11, false, "-n").is_err());
        assert!(check_work("x", 6e15, 2, 1e11, true, "-n").is_ok());
        assert!(check_work("x", f64::INFINITY, 2, 0.0, false, "-n").is_err());
    }

    #[test]
    fn threads_are_capped_at_a_multiple_of_the_cores() {
        assert_eq!(threads(Some(100_000)), Some(THREADS_PER_CORE * cores()));
        assert_eq!(threads(Some(1)), Some(1));
        assert_eq!(threads(None), None);
    }
}
