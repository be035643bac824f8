//! End-to-end tests of `accelsim calibrate`: the real executable on the real MPU-6050
//! tumble (outputs: TOML, corrected CSV, PNG) and on broken inputs (clear errors, no
//! output left behind).

use std::fs;
use std::path::{Path, PathBuf};

use accelsim::analysis::calibrate::ParamsFile;

mod common;
use common::number_after;

fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../accelsim/tests/fixtures/mpu6050-tumble-100hz.csv")
        .canonicalize()
        .expect("fixture present")
}

/// `accelsim calibrate ARGS`, which must succeed; its stdout.
fn ok_in(dir: &Path, args: &[&str]) -> String {
    common::ok_in(dir, &[&["calibrate"], args].concat())
}

/// `accelsim calibrate ARGS`, which must fail leaving only `keep` in `dir`; its stderr.
fn fails_in(dir: &Path, args: &[&str], keep: &[&str]) -> String {
    common::fails_in(dir, &[&["calibrate"], args].concat(), keep)
}

#[test]
fn real_mpu6050_tumble_report_and_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let f = fixture();
    let out = ok_in(
        dir.path(),
        &[
            f.to_str().unwrap(),
            "--counts-per-g",
            "16384",
            "-o",
            "params.toml",
            "--apply",
            "corrected.csv",
            "--plot",
            "before_after.png",
        ],
    );
    assert!(out.contains("10 found"), "{out}");
    assert!(out.contains("unobservable with these poses: none"), "{out}");
    // Spread over the still windows (mg): observed before 71.5, after (fitted) 0.011,
    // leave-one-out 0.21. Asserted: ≥ 1000× fitted, ≥ 50× leave-one-out.
    // (g of the default site, Kyiv 9.8106 m/s²: the mean was −22.448 mg with g₀.)
    let before = number_after(&out, "before: mean -22.853, std ");
    let after = number_after(&out, "after:  mean 0.000, std ");
    assert!(before > 50.0 && after < before / 1000.0, "{before} {after}");
    let loo_at = out.find("leave-one-out (").expect("leave-one-out line");
    let loo = number_after(&out[loo_at..], "std ");
    assert!(loo < before / 50.0, "{loo}");
    // TOML parses and holds the printed fit.
    let toml = fs::read_to_string(dir.path().join("params.toml")).unwrap();
    let p = ParamsFile::from_toml(&toml, "params.toml").unwrap();
    assert_eq!(p.method, "multi");
    assert_eq!(p.windows, 10);
    assert!(p.unobservable.is_empty());
    assert!(
        (p.bias_mps2.z * 1e3 / 9.80665 + 112.0).abs() < 5.0,
        "{:?}",
        p.bias_mps2
    );
    // Corrected CSV: header, every sample, and |a| ≈ 1 g in the first (still) second.
    let csv = fs::read_to_string(dir.path().join("corrected.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("t_s,ax_g,ay_g,az_g"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 10245);
    let n: f64 = rows[25..100]
        .iter()
        .map(|r| (r[1] * r[1] + r[2] * r[2] + r[3] * r[3]).sqrt())
        .sum::<f64>()
        / 75.0;
    // 75 samples of σ ≈ 5 mg per axis: the mean norm is within ±3 mg of 1 g (3·5/√75 = 1.7).
    assert!((n - 1.0).abs() < 3e-3, "{n}");
    let png = fs::read(dir.path().join("before_after.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    // Nothing but the three outputs.
    let mut names: Vec<String> = fs::read_dir(dir.path())
        .unwrap()
        .map(|d| d.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["before_after.png", "corrected.csv", "params.toml"]);
}

#[test]
fn six_position_method_on_the_real_file() {
    let dir = tempfile::tempdir().unwrap();
    let f = fixture();
    let out = ok_in(
        dir.path(),
        &[
            f.to_str().unwrap(),
            "--counts-per-g",
            "16384",
            "--method",
            "six",
            "-o",
            "p.toml",
        ],
    );
    assert!(out.contains("six-position closed form"), "{out}");
    assert!(out.contains("(not estimated)"), "{out}");
    let p = ParamsFile::from_toml(&fs::read_to_string(dir.path().join("p.toml")).unwrap(), "p")
        .unwrap();
    assert_eq!(p.method, "six");
    assert_eq!(p.misalignment_rad.yx, 0.0);
}

/// A synthetic record in g with a time column: `poses` held `hold` samples each at 100 Hz,
/// jumps between them, deterministic noise of σ ≈ 2 mg.
fn synthetic(poses: &[[f64; 3]], hold: usize) -> String {
    let mut s = String::from("t_s,ax_g,ay_g,az_g\n");
    let mut x = 0.271_828_3f64;
    let mut k = 0;
    for p in poses {
        for _ in 0..hold {
            let mut v = [0.0; 3];
            for (i, vi) in v.iter_mut().enumerate() {
                x = (x * 9301.0 + 0.4913).fract();
                *vi = p[i] + (x - 0.5) * 0.007;
            }
            s.push_str(&format!(
                "{},{},{},{}\n",
                k as f64 / 100.0,
                v[0],
                v[1],
                v[2]
            ));
            k += 1;
        }
    }
    s
}

#[test]
fn too_few_poses_name_the_unobservable_parameters() {
    let dir = tempfile::tempdir().unwrap();
    let poses = [
        [0.02, 0.01, 1.03],
        [0.0, 0.0, -0.97],
        [1.01, 0.0, 0.02],
        [-0.99, 0.01, 0.0],
    ];
    fs::write(dir.path().join("few.csv"), synthetic(&poses, 300)).unwrap();
    let e = fails_in(
        dir.path(),
        &[
            "few.csv",
            "-o",
            "params.toml",
            "--apply",
            "corrected.csv",
            "--plot",
            "before_after.png",
        ],
        &["few.csv"],
    );
    assert!(
        e.contains("4 still window(s)") && e.contains("cannot determine"),
        "{e}"
    );
    assert!(
        e.contains("T_") || e.contains("K_") || e.contains("b_"),
        "{e}"
    );
    // The six-position method: the missing ±y poses.
    let e = fails_in(dir.path(), &["few.csv", "--method", "six"], &["few.csv"]);
    assert!(
        e.contains("six-position") && e.contains("needs at least 6"),
        "{e}"
    );
}

#[test]
fn bad_inputs_give_clear_errors_and_leave_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let poses = [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]];
    let good = synthetic(&poses, 200);
    // NaN in a cell.
    let mut lines: Vec<String> = good.lines().map(String::from).collect();
    lines[50] = "0.49,nan,0,1".into();
    fs::write(d.join("nan.csv"), lines.join("\n") + "\n").unwrap();
    let e = fails_in(d, &["nan.csv", "-o", "p.toml"], &["nan.csv"]);
    assert!(
        e.contains("nan.csv: line 51") && e.contains("not finite"),
        "{e}"
    );
    fs::remove_file(d.join("nan.csv")).unwrap();
    // Non-monotonic time.
    let mut lines: Vec<String> = good.lines().map(String::from).collect();
    lines[20] = "0.05,0,0,1".into();
    fs::write(d.join("back.csv"), lines.join("\n") + "\n").unwrap();
    let e = fails_in(d, &["back.csv", "--apply", "c.csv"], &["back.csv"]);
    assert!(
        e.contains("line 21") && e.contains("time must increase"),
        "{e}"
    );
    fs::remove_file(d.join("back.csv")).unwrap();
    // Missing column.
    fs::write(d.join("good.csv"), &good).unwrap();
    let e = fails_in(
        d,
        &["good.csv", "--column", "ax_g,ay_g,bz_g"],
        &["good.csv"],
    );
    assert!(
        e.contains("no column `bz_g`") && e.contains("available: t_s, ax_g"),
        "{e}"
    );
    // Two columns only.
    let e = fails_in(d, &["good.csv", "--column", "ax_g,ay_g"], &["good.csv"]);
    assert!(e.contains("exactly 3 acceleration columns"), "{e}");
    // Bad options, refused before reading.
    let e = fails_in(d, &["good.csv", "--plot", "x.jpg"], &["good.csv"]);
    assert!(e.contains(".png or .svg"), "{e}");
    let e = fails_in(d, &["good.csv", "--apply", "x.npy"], &["good.csv"]);
    assert!(e.contains("CSV"), "{e}");
    let e = fails_in(d, &["good.csv", "--gravity", "98"], &["good.csv"]);
    assert!(e.contains("9.7 … 9.9"), "{e}");
    let e = fails_in(d, &["good.csv", "--window", "0.02s"], &["good.csv"]);
    assert!(e.contains("at least 5 samples"), "{e}");
    let e = fails_in(d, &["good.csv", "--threshold", "1"], &["good.csv"]);
    assert!(e.contains("--threshold 1"), "{e}");
    // The message names the default the option really has.
    assert!(
        e.contains(&format!(
            "the default is {}",
            accelsim::analysis::calibrate::DEFAULT_THRESHOLD_FACTOR
        )),
        "{e}"
    );
    // A missing file.
    let e = fails_in(d, &["absent.csv", "-o", "p.toml"], &["good.csv"]);
    assert!(e.contains("absent.csv: cannot read"), "{e}");
    // Raw counts without a scale.
    let f = fixture();
    let e = fails_in(d, &[f.to_str().unwrap(), "-o", "p.toml"], &["good.csv"]);
    assert!(e.contains("--counts-per-g"), "{e}");
}

#[test]
fn gravity_is_the_default_site_or_the_recordings_metadata() {
    let dir = tempfile::tempdir().unwrap();
    let out = ok_in(
        dir.path(),
        &[fixture().to_str().unwrap(), "--counts-per-g", "16384"],
    );
    assert!(
        out.contains("gravity g = 9.810617 m/s² (default site Kyiv"),
        "{out}"
    );
    // The same file with a `gravity_mps2` metadata line uses it.
    let with_meta = dir.path().join("meta.csv");
    let body = fs::read_to_string(fixture()).unwrap();
    fs::write(&with_meta, format!("gravity_mps2,9.80665\n{body}")).unwrap();
    let out = ok_in(
        dir.path(),
        &[with_meta.to_str().unwrap(), "--counts-per-g", "16384"],
    );
    assert!(
        out.contains("gravity g = 9.806650 m/s² (the recording's metadata gravity_mps2)"),
        "{out}"
    );
}

/// `calibrate ARGS --stream MODE` in a fresh folder `dir/MODE`: exit status, stdout,
/// stderr, and every file it wrote (name, bytes).
fn run_streamed(
    dir: &Path,
    args: &[&str],
    mode: &str,
) -> (bool, String, String, Vec<(String, Vec<u8>)>) {
    let d = dir.join(mode);
    let _ = fs::remove_dir_all(&d);
    fs::create_dir(&d).unwrap();
    let o = common::run_in(&d, &[&["calibrate"], args, &["--stream", mode]].concat());
    let mut files: Vec<(String, Vec<u8>)> = fs::read_dir(&d)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    files.sort();
    (
        o.status.success(),
        common::text(&o.stdout),
        common::text(&o.stderr),
        files,
    )
}

#[test]
fn npy_read_again_for_each_pass_gives_the_same_bytes() {
    // An NPY recording is read again for each pass instead of kept (`--stream auto`); it
    // must give every output the in-memory path (`--stream never`, as for CSV) gives, byte
    // for byte, and the same errors.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let tumble = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/scenarios/tumble.toml");
    let mut six = String::from("seed = 3\n");
    for o in [
        "0, 0, 0",
        "180, 0, 0",
        "90, 0, 0",
        "-90, 0, 0",
        "0, 90, 0",
        "0, -90, 0",
    ] {
        six +=
            &format!("\n[[segment]]\nkind = \"still\"\norientation = [{o}]\nduration = \"10 s\"\n");
    }
    fs::write(d.join("six.toml"), six).unwrap();
    for (scenario, out) in [(tumble.to_str().unwrap(), "t.npy"), ("six.toml", "s.npy")] {
        common::ok_in(
            d,
            &[
                "simulate",
                "ADXL335",
                "--scenario",
                scenario,
                "--rate",
                "200Hz",
                "-o",
                out,
            ],
        );
    }
    // A value out of range in the second column read, a NaN in the time column.
    let t = fs::read(d.join("t.npy")).unwrap();
    // Rows after the header (its length in bytes 8–9, format 1.0), four columns each.
    let header = 10 + u16::from_le_bytes([t[8], t[9]]) as usize;
    let mut bad = t.clone();
    let at = header + 8 * (4 * 5000 + 2);
    bad[at..at + 8].copy_from_slice(&2e9f64.to_le_bytes());
    fs::write(d.join("big.npy"), &bad).unwrap();
    let mut bad = t.clone();
    let at = header + 8 * (4 * 7000);
    bad[at..at + 8].copy_from_slice(&f64::NAN.to_le_bytes());
    fs::write(d.join("nan.npy"), &bad).unwrap();
    let outputs = ["-o", "p.toml", "--apply", "c.csv", "--plot", "p.png"];
    let cases: Vec<Vec<&str>> = vec![
        [
            &[
                "../t.npy", "--column", "1,2,3", "--units", "g", "--rate", "200Hz",
            ][..],
            &outputs,
        ]
        .concat(),
        vec![
            "../t.npy",
            "--column",
            "3,1,2",
            "--units",
            "g",
            "--time-column",
            "0",
            "--json",
        ],
        vec![
            "../t.npy",
            "--column",
            "1,2,3",
            "--counts-per-g",
            "1",
            "--time-column",
            "0",
            "--threshold",
            "2.5",
            "--min-still",
            "1s",
            "--gravity",
            "9.81",
        ],
        [
            &[
                "../s.npy", "--column", "1,2,3", "--units", "g", "--rate", "200Hz", "--method",
                "six",
            ][..],
            &outputs,
        ]
        .concat(),
        vec![
            "../s.npy",
            "--column",
            "1,2,3",
            "--units",
            "g",
            "--time-column",
            "0",
            "--method",
            "six",
            "--json",
        ],
        // Errors: the reader's (after the whole file), the detection's, the fit's.
        vec![
            "../big.npy",
            "--column",
            "1,2,3",
            "--units",
            "g",
            "--rate",
            "200Hz",
            "--apply",
            "c.csv",
        ],
        vec![
            "../nan.npy",
            "--column",
            "1,2,3",
            "--units",
            "g",
            "--time-column",
            "0",
        ],
        vec!["../t.npy", "--column", "1,2,3", "--rate", "200Hz"],
        // No unit (a four-column NPY is timed by its column 0, but carries no unit).
        vec!["../t.npy", "--column", "1,2,3"],
        vec![
            "../t.npy", "--column", "1,2,3", "--units", "g", "--rate", "200Hz", "--window", "1000s",
        ],
        vec![
            "../s.npy", "--column", "1,2,3", "--units", "g", "--rate", "200Hz", "-o", "p.toml",
        ],
    ];
    let mut failed = Vec::new();
    for (k, args) in cases.iter().enumerate() {
        let memory = run_streamed(d, args, "never");
        let reread = run_streamed(d, args, "always");
        assert!(
            !memory.2.contains("panicked") && !reread.2.contains("panicked"),
            "{args:?}"
        );
        assert_eq!(memory.0, reread.0, "{args:?}: {}", reread.2);
        assert_eq!(memory.1, reread.1, "{args:?}");
        assert_eq!(memory.2, reread.2, "{args:?}");
        assert!(memory.3 == reread.3, "{args:?}: files differ");
        if !memory.0 {
            failed.push(k);
            assert!(
                memory.3.is_empty(),
                "{args:?}: a failed run wrote {:?}",
                memory.3.len()
            );
        } else if args.contains(&"--apply") {
            assert_eq!(memory.3.len(), 3, "{args:?}");
        }
    }
    assert_eq!(failed, [5, 6, 7, 8, 9, 10]);
}

#[test]
fn a_given_rate_that_our_npy_times_contradict_is_noted_once_after_the_first_pass() {
    // A still record (one pose: the calibration itself then fails for too few windows)
    // read streamed and whole: the note of the overruled time column, once, either way.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    common::ok_in(
        d,
        &[
            "simulate",
            "ADXL335",
            "--duration",
            "20s",
            "--rate",
            "100Hz",
            "-o",
            "s.npy",
        ],
    );
    for stream in ["auto", "never"] {
        let e = common::fails_in(
            d,
            &[
                "calibrate",
                "s.npy",
                "--units",
                "g",
                "--rate",
                "50Hz",
                "--stream",
                stream,
            ],
            &["s.npy"],
        );
        let note =
            "note: s.npy: --rate 50 Hz (given, overruling the column t_s, whose times say 100 Hz)";
        assert_eq!(e.matches(note).count(), 1, "--stream {stream}: {e}");
    }
}
