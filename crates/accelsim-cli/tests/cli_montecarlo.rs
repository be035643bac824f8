//! `accelsim montecarlo` and `accelsim compare` through the real binary.

use std::process::{Command, Output};

fn run_in(dir: &std::path::Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_accelsim"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("binary runs")
}

/// σ of N(0, 1) truncated at ±3: √(1 − 6φ(3)/(2Φ(3) − 1)) = 0.98658 (the draws are
/// truncated at the datasheet bound).
const TRUNCATED_SD: f64 = 0.986_58;

fn text(o: &[u8]) -> String {
    String::from_utf8_lossy(o).into_owned()
}

#[test]
fn montecarlo_is_identical_at_any_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let common = [
        "montecarlo",
        "ADXL335",
        "-n",
        "60",
        "--duration",
        "5s",
        "--rate",
        "50Hz",
    ];
    let a = run_in(
        dir.path(),
        &[&common[..], &["--threads", "1", "-o", "one.csv"]].concat(),
    );
    let b = run_in(
        dir.path(),
        &[&common[..], &["--threads", "2", "-o", "two.csv"]].concat(),
    );
    assert!(
        a.status.success() && b.status.success(),
        "{}{}",
        text(&a.stderr),
        text(&b.stderr)
    );
    let one = std::fs::read(dir.path().join("one.csv")).unwrap();
    let two = std::fs::read(dir.path().join("two.csv")).unwrap();
    assert_eq!(one, two);
    assert_eq!(text(&one).lines().count(), 61);
    // The statistics table names every quantity with its unit.
    let out = text(&a.stdout);
    for q in [
        "bias x (mg)",
        "scale error z (%)",
        "tilt error (deg)",
        "velocity drift",
        "output noise, noisiest axis (mg)",
    ] {
        assert!(out.contains(q), "missing `{q}` in {out}");
    }
}

#[test]
fn montecarlo_bias_spread_is_the_datasheet_bound_over_three() {
    // ADXL335 x bias bound 0.5 g read as 3σ of a law truncated there: σ = 0.98658 · 166.7 = 164.4 mg. With n = 2000 the sample σ has
    // relative s.e. 1/√(2(n−1)) = 1.6 %; 4 s.e. (≈ 6.3 %) bounds it at 99.99 %.
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(
        dir.path(),
        &[
            "montecarlo",
            "ADXL335",
            "-n",
            "2000",
            "--duration",
            "1s",
            "--rate",
            "20Hz",
            "--ideal",
        ],
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    let out = text(&o.stdout);
    let line = out
        .lines()
        .find(|l| l.starts_with("bias x (mg)"))
        .expect("bias row");
    let sigma: f64 = line.split_whitespace().nth(4).unwrap().parse().unwrap();
    assert!(
        (sigma / (TRUNCATED_SD * 500.0 / 3.0) - 1.0).abs() < 4.0 / (2.0f64 * 1999.0).sqrt(),
        "{line}"
    );
}

#[test]
fn compare_ranks_and_flags_unjudgeable_parts() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(
        dir.path(),
        &[
            "compare",
            "ADXL335",
            "LSM6DSO",
            "ADXL1002",
            "--tilt",
            "1deg",
            "--velocity-drift",
            "50m/s",
            "-n",
            "200",
            "--duration",
            "10s",
            "--format",
            "csv",
        ],
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    let out = text(&o.stdout);
    let rows: Vec<Vec<String>> = out
        .lines()
        .skip(2)
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    assert_eq!(rows.len(), 3, "{out}");
    // LSM6DSO levels far better than the ADXL335 (±0.5 g): ranked first. († : its spec
    // lacks figures taken as perfect here — its 0 g offset (the stored datasheet copy
    // lacked that page) and its sensitivity tolerance.)
    assert_eq!(rows[0][1], "LSM6DSO †");
    // A single-axis part cannot be judged on tilt.
    let adxl1002 = rows.iter().find(|r| r[1].starts_with("ADXL1002")).unwrap();
    assert_eq!(adxl1002[3], "n/a");
}

#[test]
fn compare_checks_units_and_names() {
    let dir = tempfile::tempdir().unwrap();
    for (args, needle) in [
        (vec!["compare", "ADXL335", "--tilt", "0.1g"], "angle"),
        (vec!["compare", "ADXL335", "--velocity-drift", "1m"], "m/s"),
        (vec!["compare", "ADXL336", "--tilt", "1deg"], "ADXL335"),
        (vec!["compare", "ADXL335"], "requirement"),
        (vec!["montecarlo", "ADXL335", "-n", "0"], "at least 1"),
    ] {
        let o = run_in(dir.path(), &args);
        let e = text(&o.stderr);
        assert!(!o.status.success(), "{args:?} should fail");
        assert!(
            e.contains(needle) && !e.contains("panicked"),
            "{args:?}: {e}"
        );
    }
}

#[test]
fn a_scenario_beyond_the_range_is_reported() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("shake.toml"),
        "[[segment]]\nkind = \"sine\"\naxis = [0, 0, 1]\namplitude = \"5 g\"\nfrequency = \"10 Hz\"\nduration = \"2 s\"\n",
    )
    .unwrap();
    let o = run_in(
        dir.path(),
        &[
            "montecarlo",
            "ADXL335",
            "-n",
            "10",
            "--scenario",
            "shake.toml",
        ],
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(
        text(&o.stdout).contains("exceeds ADXL335's measurement range"),
        "{}",
        text(&o.stdout)
    );
}

#[test]
fn montecarlo_runs_a_digital_part_at_an_odr() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(
        dir.path(),
        &[
            "montecarlo",
            "ADXL355",
            "-n",
            "4",
            "--duration",
            "1s",
            "--odr",
            "250Hz",
        ],
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(
        text(&o.stdout).contains("at 250 Hz (250 samples each)"),
        "{}",
        text(&o.stdout)
    );
    let o = run_in(
        dir.path(),
        &["montecarlo", "ADXL355", "-n", "4", "--rate", "100Hz"],
    );
    assert!(!o.status.success());
    assert!(
        text(&o.stderr).contains("100 Hz is not one"),
        "{}",
        text(&o.stderr)
    );
}

#[test]
fn missing_figures_are_said_marked_and_chosen() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(dir.path(), &["derive", "LSM6DSO"]);
    assert!(o.status.success());
    let t = text(&o.stdout);
    assert!(
        t.contains("LSM6DSO: not in the spec (or typical only): sensitivity tolerance ΔK/K → 0"),
        "{t}"
    );
    let o = run_in(
        dir.path(),
        &["derive", "LSM6DSO", "--missing", "conservative"],
    );
    let t = text(&o.stdout);
    assert!(t.contains("sensitivity tolerance ΔK/K → 0.101563"), "{t}");
    let o = run_in(dir.path(), &["derive", "LSM6DSO", "--missing", "perfect"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("valid are zero"));
    let o = run_in(
        dir.path(),
        &[
            "compare",
            "LSM6DSO",
            "ADXL335",
            "--tilt",
            "0.5deg",
            "-n",
            "20",
            "--duration",
            "2s",
        ],
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    let t = text(&o.stdout);
    assert!(
        t.contains("LSM6DSO †") && t.contains("† LSM6DSO: not in the spec"),
        "{t}"
    );
    assert!(!t.contains("ADXL335 †"), "{t}");
}

/// The members CSV is in the units of the statistics printed beside it (bias and noise in
/// mg, scale error in %): each column's mean is the mean of the same quantity's row. A
/// column in another unit (the scale error as a fraction, as it once was) would be off by
/// its factor.
#[test]
fn members_csv_columns_are_in_the_units_of_the_statistics() {
    let dir = tempfile::tempdir().unwrap();
    let out = run_in(
        dir.path(),
        &[
            "montecarlo",
            "ADXL335",
            "-n",
            "40",
            "--duration",
            "2s",
            "--json",
            "-o",
            "members.csv",
        ],
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    let stats: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let csv = std::fs::read_to_string(dir.path().join("members.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let cells: Vec<Vec<f64>> = lines
        .map(|l| {
            l.split(',')
                .map(|c| c.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    assert_eq!(cells.len(), 40);
    for (column, quantity) in [
        ("bias_x_mg", "bias x (mg)"),
        ("scale_error_x_pct", "scale error x (%)"),
        ("scale_error_z_pct", "scale error z (%)"),
        ("noise_mg", "output noise, noisiest axis (mg)"),
    ] {
        let k = header.iter().position(|h| *h == column).expect(column);
        let mean = cells.iter().map(|r| r[k]).sum::<f64>() / cells.len() as f64;
        let row = stats["rows"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["quantity"] == quantity)
            .unwrap_or_else(|| panic!("no row {quantity}"));
        let want = row["mean"].as_f64().unwrap();
        assert!(
            (mean - want).abs() <= 1e-9 * want.abs(),
            "{column}: mean {mean} against {quantity} {want}"
        );
    }
}
