//! `simulate --threads`: the output is the same bytes at any thread count, for every kind of
//! run (white noise only, the full chain, a low-pass axis under a temperature ramp, a
//! scenario with truth columns, ADC counts, a digital part, CSV, NPY, standard output: the
//! files take the split with the sensor equation on the second thread, standard output and
//! devices the noise-only one), and a failed write ends a threaded run cleanly.

mod common;

use common::{fails_in, ok_in, run_in};
use std::fs;

/// Runs `simulate ARGS --threads T -o FILE` for each T and checks every output is the
/// single-thread one, byte for byte. 120 s at 1 kHz: several of the pipeline's chunks.
fn same_bytes_at_any_thread_count(args: &[&str], file: &str) {
    let dir = tempfile::tempdir().unwrap();
    let mut first: Option<Vec<u8>> = None;
    for t in ["1", "2", "3", "8"] {
        let name = format!("t{t}-{file}");
        let mut a = vec!["simulate"];
        a.extend_from_slice(args);
        a.extend_from_slice(&["--threads", t, "-o", &name]);
        ok_in(dir.path(), &a);
        let bytes = fs::read(dir.path().join(&name)).unwrap();
        assert!(bytes.len() > 100_000, "{name}: {} bytes", bytes.len());
        match &first {
            None => first = Some(bytes),
            Some(want) => assert!(
                &bytes == want,
                "`{}` with --threads {t} differs from --threads 1",
                a.join(" ")
            ),
        }
    }
}

#[test]
fn full_chain_npy_is_the_same_at_any_thread_count() {
    same_bytes_at_any_thread_count(
        &["ADXL335", "--duration", "120s", "--rate", "1kHz"],
        "a.npy",
    );
}

#[test]
fn ideal_sensor_csv_is_the_same_at_any_thread_count() {
    same_bytes_at_any_thread_count(
        &["ADXL335", "--ideal", "--duration", "120s", "--rate", "1kHz"],
        "a.csv",
    );
}

#[test]
fn low_pass_counts_are_the_same_at_any_thread_count() {
    same_bytes_at_any_thread_count(
        &[
            "ADXL335",
            "--duration",
            "120s",
            "--rate",
            "1kHz",
            "--anti-alias",
            "4,200Hz",
            "--stage",
            "counts",
            "--seed",
            "9",
            "--temperature",
            "ramp:25degC..85degC/60s",
        ],
        "a.npy",
    );
}

#[test]
fn scenario_with_truth_is_the_same_at_any_thread_count() {
    let tumble = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/scenarios/tumble.toml"
    );
    same_bytes_at_any_thread_count(
        &["ADXL335", "--scenario", tumble, "--truth", "--rate", "1kHz"],
        "a.csv",
    );
}

#[test]
fn digital_part_is_the_same_at_any_thread_count() {
    same_bytes_at_any_thread_count(
        &[
            "BMI088",
            "--duration",
            "60s",
            "--rate",
            "1600Hz",
            "--stage",
            "codes",
        ],
        "a.npy",
    );
}

#[test]
fn standard_output_is_the_same_at_any_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let args = |t: &'static str| {
        vec![
            "simulate",
            "ADXL335",
            "--duration",
            "60s",
            "--rate",
            "1kHz",
            "--threads",
            t,
        ]
    };
    let one = run_in(dir.path(), &args("1"));
    let three = run_in(dir.path(), &args("3"));
    assert!(one.status.success() && three.status.success());
    assert!(one.stdout.len() > 1_000_000);
    assert!(
        one.stdout == three.stdout,
        "stdout differs between 1 and 3 threads"
    );
}

#[test]
fn zero_threads_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let e = fails_in(
        dir.path(),
        &["simulate", "ADXL335", "--threads", "0", "-o", "x.npy"],
        &[],
    );
    assert!(e.contains("--threads 0"), "{e}");
}

#[cfg(target_os = "linux")]
#[test]
fn a_full_device_ends_a_threaded_run_with_an_error() {
    // /dev/full takes no byte: the writer fails at once, and the simulation and drawing
    // threads must stop, not hang, and the error must name the output.
    let dir = tempfile::tempdir().unwrap();
    for t in ["2", "3"] {
        let e = fails_in(
            dir.path(),
            &[
                "simulate",
                "ADXL335",
                "--duration",
                "1h",
                "--rate",
                "1kHz",
                "--format",
                "npy",
                "--threads",
                t,
                "-o",
                "/dev/full",
            ],
            &[],
        );
        assert!(e.contains("/dev/full"), "--threads {t}: {e}");
    }
}

#[test]
fn every_split_of_the_work_gives_the_same_bytes() {
    // The hidden --split of bench/threads.sh: each way of dividing the run between threads.
    let dir = tempfile::tempdir().unwrap();
    let base = [
        "simulate",
        "ADXL335",
        "--duration",
        "100s",
        "--rate",
        "1kHz",
        "--temperature",
        "ramp:25degC..85degC/60s",
    ];
    let run = |extra: &[&str], name: &str| {
        let mut a = base.to_vec();
        a.extend_from_slice(extra);
        a.extend_from_slice(&["-o", name]);
        ok_in(dir.path(), &a);
        fs::read(dir.path().join(name)).unwrap()
    };
    let want = run(&["--threads", "1"], "one.npy");
    for split in ["noise", "model", "writer", "noise+writer", "model+writer"] {
        let got = run(&["--threads", "2", "--split", split], "two.npy");
        assert!(got == want, "--split {split} differs from --threads 1");
    }
}
