//! End-to-end tests of `accelsim allan`: the real executable on the real MPU-6050 file,
//! on our own simulated CSV and NPY, and on broken inputs (clear errors, no output left).

use std::fs;
use std::path::{Path, PathBuf};

mod common;
use common::{fails_in, number_after, ok_in};

fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../accelsim/tests/fixtures/mpu6050-static-100hz.csv")
        .canonicalize()
        .expect("fixture present")
}

const NU_LABEL: &str = "white noise density ν (one-sided, datasheet convention): ";

#[test]
fn real_mpu6050_file_table_fit_plot_and_csv() {
    let dir = tempfile::tempdir().unwrap();
    let f = fixture();
    let args = [
        "allan",
        f.to_str().unwrap(),
        "--column",
        "az",
        "--counts-per-g",
        "16384",
        "--plot",
        "adev.png",
        "-o",
        "adev.csv",
    ];
    let out = ok_in(dir.path(), &args);
    assert!(
        out.contains("44930 samples at 100 Hz (metadata Fs (line 1))"),
        "{out}"
    );
    assert!(out.contains("tau_s") && out.contains("ci_low_ug") && out.contains("edf"));
    assert!(out.contains("N = ν/√2 (two-sided"), "{out}");
    let nu = number_after(&out, NU_LABEL);
    // Datasheet: 400 µg/√Hz typical (no bounds given); a broad sanity range.
    assert!((200.0..1500.0).contains(&nu), "ν = {nu} µg/√Hz");
    // Octaves up to T/2 = 224.65 s: m = 1 … 16384 (163.84 s), 15 rows.
    assert!(out.contains("163.840") && !out.contains("327.680"), "{out}");
    let png = fs::read(dir.path().join("adev.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let csv = fs::read_to_string(dir.path().join("adev.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "column,tau_s,m,adev_mps2,ci_low_mps2,ci_high_mps2,terms,edf,noise,confidence"
    );
    let first: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!((first[0], first[1], first[2]), ("az", "0.01", "1"));
    let adev: f64 = first[3].parse().unwrap();
    let (lo, hi): (f64, f64) = (first[4].parse().unwrap(), first[5].parse().unwrap());
    assert!(lo < adev && adev < hi);
    assert_eq!(csv.lines().count(), 1 + 15);
    // Reproducible: a second run prints the same bytes.
    assert_eq!(ok_in(dir.path(), &args), out);
}

#[test]
fn svg_plot_and_all_axes_by_default() {
    let dir = tempfile::tempdir().unwrap();
    let f = fixture();
    let out = ok_in(
        dir.path(),
        &[
            "allan",
            f.to_str().unwrap(),
            "--counts-per-g",
            "16384 LSB/g",
            "--taus",
            "0.01,0.1,1,10s",
            "--plot",
            "a.svg",
        ],
    );
    for c in ["column ax:", "column ay:", "column az:"] {
        assert!(out.contains(c), "{out}");
    }
    assert!(!out.contains("column gx"));
    let svg = fs::read_to_string(dir.path().join("a.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("averaging time τ (s)"));
}

/// White noise of one-sided density ν (µg/√Hz) at f_s: σ = ν·√(f_s/2) per sample, in g;
/// xorshift64* and Box–Muller, so the test depends on nothing but itself.
fn white_g(n: usize, nu_ug: f64, fs: f64, mut seed: u64) -> Vec<f64> {
    let mut uniform = move || {
        seed ^= seed >> 12;
        seed ^= seed << 25;
        seed ^= seed >> 27;
        ((seed.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    let sigma = nu_ug * 1e-6 * (fs / 2.0).sqrt();
    (0..n)
        .map(|_| {
            let (u, v) = (uniform(), uniform());
            1.0 + sigma * (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
        })
        .collect()
}

#[test]
fn csv_and_npy_of_known_white_noise_give_its_density() {
    // 150 µg/√Hz one-sided, 10⁴ samples at 100 Hz, written in our CSV and NPY layouts.
    // The m = 1 point alone has relative standard error 1/√(2·EDF), EDF = (3(N−1)/2 −
    // 2(N−2)/N)·4/9 ≈ 6667 (N = 10⁴ + 1 phase points), i.e. 0.87 %; the fit is not much
    // better than its best point: allow 4 of those.
    let dir = tempfile::tempdir().unwrap();
    let (fs, nu) = (100.0, 150.0);
    let y = white_g(10_000, nu, fs, 0x1234_5678);
    let mut csv = String::from("t_s,az_g\n");
    let mut npy_data = Vec::new();
    for (i, v) in y.iter().enumerate() {
        let t = i as f64 / fs;
        csv.push_str(&format!("{t},{v}\n"));
        npy_data.extend_from_slice(&t.to_le_bytes());
        npy_data.extend_from_slice(&v.to_le_bytes());
    }
    fs::write(dir.path().join("w.csv"), csv).unwrap();
    let dict = format!(
        "{{'descr': '<f8', 'fortran_order': False, 'shape': ({}, 2), }}",
        y.len()
    );
    let pad = (64 - (10 + dict.len() + 1) % 64) % 64;
    let mut npy = b"\x93NUMPY\x01\x00".to_vec();
    npy.extend_from_slice(&((dict.len() + pad + 1) as u16).to_le_bytes());
    npy.extend_from_slice(dict.as_bytes());
    npy.extend(std::iter::repeat_n(b' ', pad));
    npy.push(b'\n');
    npy.extend_from_slice(&npy_data);
    fs::write(dir.path().join("w.npy"), npy).unwrap();

    let n = 10_001.0f64;
    let edf = (1.5 * (n - 1.0) - 2.0 * (n - 2.0) / n) * 4.0 / 9.0;
    let tol = 4.0 / (2.0 * edf).sqrt();
    let out = ok_in(dir.path(), &["allan", "w.csv"]);
    assert!(
        out.contains("10000 samples at 100 Hz (column t_s)"),
        "{out}"
    );
    let got = number_after(&out, NU_LABEL);
    assert!(
        (got / nu - 1.0).abs() < tol,
        "ν = {got}, want {nu} ± {:.2} %",
        100.0 * tol
    );
    let out_npy = ok_in(
        dir.path(),
        &[
            "allan",
            "w.npy",
            "--column",
            "1",
            "--units",
            "g",
            "--time-column",
            "0",
        ],
    );
    assert_eq!(
        number_after(&out_npy, NU_LABEL),
        got,
        "NPY and CSV of one record agree"
    );
    let out_rate = ok_in(
        dir.path(),
        &[
            "allan", "w.npy", "--column", "1", "--units", "g", "--rate", "100",
        ],
    );
    assert_eq!(number_after(&out_rate, NU_LABEL), got);
}

/// `accelsim simulate ADXL335 --duration D --rate R -o OUT` in `dir`.
fn simulate_in(dir: &Path, duration: &str, rate: &str, out: &str) {
    ok_in(
        dir,
        &[
            "simulate",
            "ADXL335",
            "--duration",
            duration,
            "--rate",
            rate,
            "-o",
            out,
        ],
    );
}

#[test]
fn reads_what_simulate_writes() {
    // Only that the files are read and agree: the simulator's noise model is not under
    // test here.
    let dir = tempfile::tempdir().unwrap();
    for f in ["s.csv", "s.npy"] {
        simulate_in(dir.path(), "20s", "100Hz", f);
    }
    let a = ok_in(dir.path(), &["allan", "s.csv"]);
    assert!(
        a.contains("column ax_g:") && a.contains("column az_g:"),
        "{a}"
    );
    let b = ok_in(
        dir.path(),
        &[
            "allan",
            "s.npy",
            "--column",
            "1",
            "--units",
            "g",
            "--time-column",
            "0",
        ],
    );
    assert_eq!(number_after(&a, NU_LABEL), number_after(&b, NU_LABEL));
}

fn write(dir: &Path, name: &str, body: &str) {
    fs::write(dir.join(name), body).unwrap();
}

#[test]
fn bad_inputs_give_clear_errors_and_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let good = "t_s,ax_g,az_g\n0,0.01,1\n0.01,0.02,1.01\n0.02,0.0,0.99\n0.03,0.01,1\n";
    let cases: &[(&str, &str, &[&str], &[&str])] = &[
        (
            "ragged.csv",
            "t_s,ax_g\n0,1\n0.01\n",
            &[],
            &["line 3", "1 fields", "header has 2"],
        ),
        (
            "text.csv",
            "t_s,ax_g\n0,1\n0.01,abc\n",
            &[],
            &["line 3", "column ax_g (field 2)", "`abc` is not a number"],
        ),
        (
            "nan.csv",
            "t_s,ax_g\n0,1\n0.01,NaN\n",
            &[],
            &["line 3", "column ax_g", "not finite"],
        ),
        (
            "dup.csv",
            "t_s,ax_g\n0,1\n0.01,1\n0.01,1\n",
            &[],
            &["line 4", "duplicate time", "increase strictly"],
        ),
        (
            "back.csv",
            "t_s,ax_g\n0,1\n0.02,1\n0.01,1\n",
            &[],
            &["line 4", "backwards"],
        ),
        (
            "gap.csv",
            "t_s,ax_g\n0,1\n0.01,1\n0.02,1\n0.5,1\n0.51,1\n",
            &[],
            &["line 5", "uniform sampling"],
        ),
        (
            "one.csv",
            "t_s,ax_g\n0,1\n",
            &[],
            &["1 sample;", "at least 2"],
        ),
        (
            "good.csv",
            good,
            &["--column", "ay_g"],
            &["no column `ay_g`", "available: t_s, ax_g, az_g"],
        ),
        (
            "good3.csv",
            good,
            &["--taus", "0.03"],
            &["τ = 0.03 s", "T/2 = 0.02 s", "m ≤ N/2"],
        ),
        (
            "good4.csv",
            good,
            &["--taus", "0.015"],
            &["not a whole number", "0.01 s, 0.02 s"],
        ),
        (
            "counts.csv",
            "Fs,100\nax,ay\n1,2\n3,4\n5,6\n",
            &[],
            &["column ax", "carries no unit", "--counts-per-g"],
        ),
        (
            "norate.csv",
            "ax,ay\n1,2\n3,4\n",
            &["--units", "g"],
            &["no sample rate", "--rate"],
        ),
        (
            "badfs.csv",
            "Fs,-5\nax\n1\n2\n",
            &["--units", "g"],
            &["sample rate -5 Hz", "metadata Fs (line 1)"],
        ),
        (
            "pre.csv",
            "1,2,3\nax,ay\n",
            &[],
            &["line 1", "neither `key,value` metadata"],
        ),
        (
            "conflict.csv",
            good,
            &["--counts-per-g", "16384"],
            &["column ax_g", "contradicts"],
        ),
    ];
    for (name, body, extra, want) in cases {
        write(d, name, body);
        let mut args = vec!["allan", name, "--plot", "p.png", "-o", "t.csv"];
        args.extend_from_slice(extra);
        let e = fails_in(d, &args, &[name, "good.csv"]);
        for w in *want {
            assert!(e.contains(w), "{name}: `{w}` not in:\n{e}");
        }
        assert!(
            e.contains(name),
            "{name}: the error must name the file:\n{e}"
        );
        if *name != "good.csv" {
            fs::remove_file(d.join(name)).unwrap();
        }
    }
    fs::write(
        d.join("bad.npy"),
        b"\x93NUMPY\x01\x00\x10\x00{'descr': '<i4'}  \n",
    )
    .unwrap();
    let e = fails_in(
        d,
        &["allan", "bad.npy", "-o", "t.csv"],
        &["good.csv", "bad.npy"],
    );
    assert!(
        e.contains("bad.npy: not a readable NPY file") && e.contains("float64"),
        "{e}"
    );
    fs::remove_file(d.join("bad.npy")).unwrap();
    let e = fails_in(d, &["allan", "missing.csv"], &["good.csv"]);
    assert!(
        e.contains("missing.csv") && e.contains("cannot read"),
        "{e}"
    );
    let e = fails_in(d, &["allan", "good.csv", "--plot", "p.jpg"], &["good.csv"]);
    assert!(e.contains(".png or .svg"), "{e}");
}

#[test]
fn two_samples_say_what_cannot_be_estimated() {
    // One τ point: the floor and the random walk have no finite bound. The report must say
    // so in words, not print an infinite bound as if it were a result.
    let dir = tempfile::tempdir().unwrap();
    fs::write(dir.path().join("two.csv"), "t_s,az_g\n0,1\n0.01,1.001\n").unwrap();
    let out = ok_in(dir.path(), &["allan", "two.csv"]);
    assert!(
        !out.contains("inf"),
        "an infinite figure is printed:\n{out}"
    );
    assert!(
        out.contains("flicker coefficient B: cannot be estimated"),
        "{out}"
    );
    assert!(out.contains("K: cannot be estimated"), "{out}");
}

/// An NPY recording whose analysed columns pass the memory allowed at once is analysed one
/// column at a time, the file read again for each: the same report as with the columns held
/// together (here forced with the hidden `--hold-bytes`).
#[test]
fn columns_read_one_at_a_time_give_the_same_report() {
    let dir = tempfile::tempdir().unwrap();
    simulate_in(dir.path(), "30s", "200Hz", "s.npy");
    let args = [
        "allan",
        "s.npy",
        "--units",
        "g",
        "--json",
        "--replicates",
        "12",
    ];
    let together = ok_in(dir.path(), &args);
    let in_turn = ok_in(dir.path(), &[&args[..], &["--hold-bytes", "1"]].concat());
    assert_eq!(together, in_turn);
    let v: serde_json::Value = serde_json::from_str(&in_turn).unwrap();
    assert_eq!(v["columns"].as_array().unwrap().len(), 3, "{in_turn}");
}

/// A recording given through a FIFO (or `<(…)`) can be read only once: it is read whole,
/// then parsed as the file would be, CSV or NPY (it was misread as a file opened twice, its
/// first bytes gone to the format probe).
#[cfg(unix)]
#[test]
fn a_recording_through_a_fifo_reads_as_the_file() {
    let dir = tempfile::tempdir().unwrap();
    for f in ["s.csv", "s.npy"] {
        simulate_in(dir.path(), "20s", "100Hz", f);
        let fifo = dir.path().join(format!("fifo-{f}"));
        assert!(std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success());
        let bytes = fs::read(dir.path().join(f)).unwrap();
        let writer = {
            let fifo = fifo.clone();
            std::thread::spawn(move || fs::write(fifo, bytes))
        };
        let args = |name: &str| {
            let mut a = vec![
                "allan".to_string(),
                name.to_string(),
                "--replicates".into(),
                "0".into(),
            ];
            if name.ends_with("npy") {
                a.extend(["--units".into(), "g".into()]);
            }
            a
        };
        let via_fifo = args(&format!("fifo-{f}"));
        let piped = ok_in(
            dir.path(),
            &via_fifo.iter().map(String::as_str).collect::<Vec<_>>(),
        );
        writer.join().unwrap().unwrap();
        let direct = args(f);
        let file = ok_in(
            dir.path(),
            &direct.iter().map(String::as_str).collect::<Vec<_>>(),
        );
        assert_eq!(
            number_after(&piped, NU_LABEL),
            number_after(&file, NU_LABEL),
            "{f}"
        );
        assert_eq!(
            piped.replace(&format!("fifo-{f}"), f),
            file,
            "{f}: the same report"
        );
    }
}

/// Four τ, one of them inside the output filter's reach, cannot show the low-pass the fit
/// would leave out: the model misses them by far (χ² in the tens of thousands), and the
/// report says so; the octaves of the same record fit, with no such warning.
#[test]
fn a_fit_that_misses_its_points_is_flagged() {
    let dir = tempfile::tempdir().unwrap();
    simulate_in(dir.path(), "120s", "1kHz", "s.npy");
    let common = [
        "allan",
        "s.npy",
        "--units",
        "g",
        "--column",
        "1",
        "--replicates",
        "0",
    ];
    let few = ok_in(
        dir.path(),
        &[&common[..], &["--taus", "0.003,0.017,0.5,7s"]].concat(),
    );
    assert!(
        few.contains("warning: the model does not fit these τ"),
        "{few}"
    );
    let octaves = ok_in(dir.path(), &common);
    assert!(!octaves.contains("does not fit"), "{octaves}");
}
