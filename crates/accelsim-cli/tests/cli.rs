//! End-to-end tests of the `accelsim` binary: every test runs the real executable
//! (`CARGO_BIN_EXE_accelsim`) and checks what a user would see — numbers parsed out of
//! the printed text, files parsed byte by byte, exit codes and error messages.

use std::fs;
use std::path::Path;
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_accelsim");
const G0: f64 = 9.80665;

// ---------------------------------------------------------------------------------------
// helpers

/// Runs the binary with `args` in working directory `cwd` (a temp dir, so a stray
/// relative output can never land in the source tree).
fn run_in(cwd: &Path, args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .current_dir(cwd)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {BIN}: {e}"))
}

fn run(args: &[&str]) -> Output {
    let dir = tempfile::tempdir().unwrap();
    run_in(dir.path(), args)
}

fn stdout(o: &Output) -> String {
    String::from_utf8(o.stdout.clone()).expect("stdout is UTF-8")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Asserts success and returns stdout.
fn ok(args: &[&str]) -> String {
    let o = run(args);
    assert!(
        o.status.success(),
        "`accelsim {}` failed with {:?}\nstderr:\n{}",
        args.join(" "),
        o.status,
        stderr(&o)
    );
    assert_no_panic(&o);
    stdout(&o)
}

fn assert_no_panic(o: &Output) {
    let e = stderr(o);
    assert!(!e.contains("panicked"), "the binary panicked:\n{e}");
    assert!(
        !e.contains("RUST_BACKTRACE"),
        "the binary printed a panic backtrace hint:\n{e}"
    );
}

/// Asserts a clean failure: a non-zero exit code (not a signal), no panic, and a stderr
/// that contains every one of `needles`. Returns stderr.
fn assert_fails(o: &Output, what: &str, needles: &[&str]) -> String {
    let e = stderr(o);
    assert!(!o.status.success(), "{what}: expected failure, got success");
    let code = o.status.code();
    assert!(
        code.is_some_and(|c| c != 0),
        "{what}: expected a non-zero exit code, got {:?}",
        o.status
    );
    assert_no_panic(o);
    assert!(!e.trim().is_empty(), "{what}: stderr is empty");
    for n in needles {
        assert!(
            e.contains(n),
            "{what}: stderr should mention `{n}`, but was:\n{e}"
        );
    }
    e
}

fn assert_dir_empty(dir: &Path, what: &str) {
    let left: Vec<_> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert!(
        left.is_empty(),
        "{what}: files left behind in the output folder: {left:?}"
    );
}

/// Every number (optionally signed, decimal or exponent) in `s`, in order.
fn numbers(s: &str) -> Vec<f64> {
    s.split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-' || c == 'e' || c == '+'))
        .filter_map(|t| {
            let t = t.trim_matches(|c| c == '.' || c == 'e' || c == '+');
            if t.chars().any(|c| c.is_ascii_digit()) {
                t.parse::<f64>().ok()
            } else {
                None
            }
        })
        .collect()
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

struct Csv {
    header: Vec<String>,
    rows: Vec<Vec<f64>>,
}

fn parse_csv(text: &str) -> Csv {
    let mut lines = text.lines();
    let header = lines
        .next()
        .expect("CSV has a header line")
        .split(',')
        .map(str::to_owned)
        .collect::<Vec<_>>();
    let rows = lines
        .enumerate()
        .map(|(i, l)| {
            let r: Vec<f64> = l
                .split(',')
                .map(|f| {
                    f.parse::<f64>()
                        .unwrap_or_else(|_| panic!("CSV row {i}: `{f}` is not a number"))
                })
                .collect();
            assert_eq!(
                r.len(),
                header.len(),
                "CSV row {i} has the wrong width: {l}"
            );
            r
        })
        .collect();
    Csv { header, rows }
}

fn mean(xs: impl Iterator<Item = f64>) -> (f64, usize) {
    let (s, n) = xs.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    (s / n as f64, n)
}

/// Local gravity at Kyiv in g₀ by the paper's formula, the value a level, still sensor's
/// z axis must read: g = 9.78·(1 + 0.0053024·sin²φ − 5.8e-6·sin²2φ), φ = 50.27°, H = 0.
fn kyiv_g0() -> f64 {
    let phi = 50.27_f64.to_radians();
    9.78 * (1.0 + 0.0053024 * phi.sin().powi(2) - 5.8e-6 * (2.0 * phi).sin().powi(2)) / G0
}

// ---------------------------------------------------------------------------------------
// --help

#[test]
fn every_help_exits_zero_and_names_its_key_flags() {
    let cases: &[(&[&str], &[&str])] = &[
        (
            &["--help"],
            &[
                "parts",
                "derive",
                "gravity",
                "simulate",
                "decode",
                "reproduce",
            ],
        ),
        (&["parts", "--help"], &["show"]),
        (&["parts", "show", "--help"], &["<NAME>"]),
        (
            &["derive", "--help"],
            &[
                "<PART>",
                "--convention",
                "--instance",
                "--tolerance",
                "paper",
                "datasheet",
            ],
        ),
        (&["gravity", "--help"], &["--lat", "--height", "--model"]),
        (
            &["simulate", "--help"],
            &[
                "<PART>",
                "--duration",
                "--rate",
                "--orientation",
                "--site",
                "--instance",
                "--seed",
                "--no-noise",
                "--units",
                "--output",
                "-o",
                "--format",
                "--plot",
                "mps2",
                "npy",
            ],
        ),
        (
            &["decode", "--help"],
            &[
                "--counts",
                "--adc-bits",
                "--vref",
                "--supply",
                "--sensitivity",
                "--part",
            ],
        ),
        (
            &["reproduce", "--help"],
            &[
                "--out",
                "--part",
                "--rate",
                "--duration",
                "--seed",
                "--no-plots",
            ],
        ),
    ];
    for (args, flags) in cases {
        let out = ok(args);
        for f in *flags {
            assert!(
                out.contains(f),
                "`accelsim {}` should mention `{f}`:\n{out}",
                args.join(" ")
            );
        }
    }
}

#[test]
fn version_is_the_crate_version() {
    let out = ok(&["--version"]);
    assert!(
        out.contains(env!("CARGO_PKG_VERSION")),
        "--version printed `{out}`"
    );
}

#[test]
fn no_subcommand_is_a_usage_error_not_a_panic() {
    let o = run(&[]);
    assert_fails(&o, "accelsim without a subcommand", &["Usage"]);
}

// ---------------------------------------------------------------------------------------
// derive

/// `symbol → (value, unit)` from the derivation table of `accelsim derive`.
fn derive_table(out: &str) -> Vec<(String, f64, String)> {
    out.lines()
        .filter_map(|l| {
            let mut t = l.split_whitespace();
            let sym = t.next()?;
            let value = t.next()?.parse::<f64>().ok()?;
            let unit = t.next().unwrap_or("").to_owned();
            Some((sym.to_owned(), value, unit))
        })
        .collect()
}

fn lookup<'a>(table: &'a [(String, f64, String)], sym: &str) -> &'a (String, f64, String) {
    table
        .iter()
        .find(|(s, _, _)| s == sym)
        .unwrap_or_else(|| panic!("symbol `{sym}` not in the derivation table"))
}

#[test]
fn derive_paper_convention_reproduces_the_papers_coefficients() {
    let out = ok(&["derive", "ADXL335", "--convention", "paper"]);
    assert!(out.contains("paper convention"), "header:\n{out}");
    let t = derive_table(&out);
    let expect: &[(&str, f64, &str)] = &[
        ("span_x", 7.2, "g"),
        ("span_y", 7.2, "g"),
        ("span_z", 7.2, "g"),
        ("K_x", 300.0, "mV/g"),
        ("ΔK_x", 60.0, "mV/g"),
        ("ΔK_y", 60.0, "mV/g"),
        ("ΔK_z", 60.0, "mV/g"),
        ("B_x", 0.72, "g"),
        ("B_y", 0.72, "g"),
        ("B_z", 1.44, "g"),
        ("N", 0.00174533, "rad"),
        ("k", 0.072, "-"),
        ("ν_x", 150.0, "µg/√Hz"),
        ("ν_y", 150.0, "µg/√Hz"),
        ("ν_z", 300.0, "µg/√Hz"),
    ];
    for (sym, v, unit) in expect {
        let (_, got, got_unit) = lookup(&t, sym);
        assert!(
            close(*got, *v, 1e-9 * v.abs().max(1.0)),
            "{sym}: got {got}, the paper has {v}"
        );
        assert_eq!(got_unit, unit, "{sym}: unit");
    }
    // N really is 0.1° in radians, to the printed precision.
    let (_, n, _) = lookup(&t, "N");
    assert!(close(*n, 0.1_f64.to_radians(), 5e-9));
}

#[test]
fn derive_datasheet_convention_differs_from_the_paper() {
    // The default convention must not silently give the paper's values.
    let out = ok(&["derive", "ADXL335"]);
    assert!(out.contains("datasheet convention"), "header:\n{out}");
    let t = derive_table(&out);
    let (_, bx, _) = lookup(&t, "B_x");
    let (_, bz, _) = lookup(&t, "B_z");
    let (_, k, _) = lookup(&t, "k");
    // 0.15 V / 300 mV/g, 0.3 V / 300 mV/g, 1 %.
    assert!(close(*bx, 0.5, 1e-12), "datasheet B_x = {bx}");
    assert!(close(*bz, 1.0, 1e-12), "datasheet B_z = {bz}");
    assert!(close(*k, 0.01, 1e-12), "datasheet k = {k}");
}

#[test]
fn derive_rejects_an_unknown_convention() {
    let o = run(&["derive", "ADXL335", "--convention", "nonsense"]);
    assert_fails(&o, "--convention nonsense", &["paper", "datasheet"]);
}

// ---------------------------------------------------------------------------------------
// decode

/// The accelerations (g) printed by `accelsim decode`, one per axis line (`  X: … g`).
fn decoded_g(out: &str) -> Vec<f64> {
    out.lines()
        .filter(|l| {
            let l = l.trim_start();
            (l.starts_with("X:") || l.starts_with("Y:") || l.starts_with("Z:"))
                && l.trim_end().ends_with(" g")
        })
        .map(|l| {
            let tail = l.rsplit('→').next().unwrap();
            *numbers(tail).last().expect("a number before `g`")
        })
        .collect()
}

/// Equation (4) of the paper for a 10-bit ADC at V_ref = 5 V: A = (count·5/1023 − V_sup/2)/S.
fn eq4(count: f64, supply_v: f64, s_v_per_g: f64) -> f64 {
    (count * 5.0 / 1023.0 - supply_v / 2.0) / s_v_per_g
}

fn check_decode(sens: &str, s_v_per_g: f64, paper: [f64; 3]) {
    let out = ok(&[
        "decode",
        "--counts",
        "328,327,406",
        "--adc-bits",
        "10",
        "--vref",
        "5V",
        "--supply",
        "3V",
        "--sensitivity",
        sens,
    ]);
    let got = decoded_g(&out);
    assert_eq!(got.len(), 3, "three axis lines expected:\n{out}");
    for (i, (&c, &g)) in [328.0, 327.0, 406.0].iter().zip(&got).enumerate() {
        let want = eq4(c, 3.0, s_v_per_g);
        assert!(
            close(g, want, 0.0005 + 1e-12),
            "axis {i}: printed {g}, equation (4) gives {want}"
        );
        assert!(
            close(g, paper[i], 1e-9),
            "axis {i}: printed {g}, expected {}",
            paper[i]
        );
    }
}

#[test]
fn decode_equation_4_at_300_mv_per_g() {
    check_decode("300mV/g", 0.300, [0.344, 0.327, 1.615]);
}

#[test]
fn decode_equation_4_at_330_mv_per_g() {
    check_decode("330mV/g", 0.330, [0.313, 0.298, 1.468]);
}

#[test]
fn decode_sensitivity_accepts_other_spellings() {
    // 0.3 V/g and a bare number (V/g) must be the same as 300 mV/g.
    let a = decoded_g(&ok(&[
        "decode",
        "--counts",
        "328,327,406",
        "--sensitivity",
        "300mV/g",
    ]));
    let b = decoded_g(&ok(&[
        "decode",
        "--counts",
        "328,327,406",
        "--sensitivity",
        "0.3V/g",
    ]));
    let c = decoded_g(&ok(&[
        "decode",
        "--counts",
        "328,327,406",
        "--sensitivity",
        "0.3",
    ]));
    assert_eq!(a, b);
    assert_eq!(a, c);
}

#[test]
fn decode_with_part_uses_the_ratiometric_model() {
    // ADXL335 is ratiometric: V0 = Vs/2, S = 300 mV/g · Vs/3 V.
    for (supply, vs) in [("3.3V", 3.3), ("3V", 3.0)] {
        let out = ok(&[
            "decode",
            "--counts",
            "328,327,406",
            "--adc-bits",
            "10",
            "--vref",
            "5V",
            "--supply",
            supply,
            "--part",
            "adxl335",
        ]);
        let got = decoded_g(&out);
        assert_eq!(got.len(), 3, "three axis lines expected:\n{out}");
        let s = 0.300 * vs / 3.0;
        for (&c, &g) in [328.0, 327.0, 406.0].iter().zip(&got) {
            let want = (c * 5.0 / 1023.0 - vs / 2.0) / s;
            assert!(
                close(g, want, 0.0005 + 1e-12),
                "Vs = {vs}: count {c} printed {g}, model gives {want}"
            );
        }
    }
}

#[test]
fn decode_out_of_range_count_fails() {
    let o = run(&[
        "decode",
        "--counts",
        "2000",
        "--adc-bits",
        "10",
        "--sensitivity",
        "300mV/g",
    ]);
    assert_fails(&o, "decode --counts 2000 --adc-bits 10", &["2000", "1023"]);

    let o = run(&[
        "decode",
        "--counts",
        "2000,0,0",
        "--adc-bits",
        "10",
        "--part",
        "adxl335",
    ]);
    assert_fails(
        &o,
        "decode --counts 2000,0,0 --part adxl335",
        &["2000", "1023"],
    );

    // Without --sensitivity or --part, an impossible reading is still reported first…
    let o = run(&["decode", "--counts", "2000", "--adc-bits", "10"]);
    assert_fails(&o, "decode --counts 2000 --adc-bits 10", &["2000", "1023"]);
    // …and a valid one fails saying what is missing.
    let o = run(&["decode", "--counts", "300", "--adc-bits", "10"]);
    assert_fails(
        &o,
        "decode --counts 300 --adc-bits 10",
        &["--sensitivity", "--part"],
    );
}

#[test]
fn decode_bad_inputs_fail_cleanly() {
    let cases: &[(&[&str], &[&str])] = &[
        (
            &["decode", "--counts", "328,x", "--sensitivity", "300mV/g"],
            &["x"],
        ),
        (
            &["decode", "--counts", "100", "--sensitivity", "300mV"],
            &["--sensitivity"],
        ),
        (
            &["decode", "--counts", "100", "--sensitivity", "0mV/g"],
            &["sensitivity"],
        ),
        (
            &[
                "decode",
                "--counts",
                "100",
                "--adc-bits",
                "0",
                "--sensitivity",
                "0.3",
            ],
            &["0"],
        ),
        (
            &[
                "decode",
                "--counts",
                "100",
                "--adc-bits",
                "64",
                "--sensitivity",
                "0.3",
            ],
            &["64"],
        ),
        (
            &[
                "decode",
                "--counts",
                "100",
                "--vref",
                "5Hz",
                "--sensitivity",
                "0.3",
            ],
            &["--vref", "V"],
        ),
        (
            &["decode", "--counts", "328,327", "--part", "adxl335"],
            &["3"],
        ),
        (
            &["decode", "--counts", "1,2,3", "--part", "ADXL336"],
            &["ADXL335"],
        ),
        (
            &[
                "decode",
                "--counts",
                "1",
                "--part",
                "adxl335",
                "--sensitivity",
                "0.3",
            ],
            &["--part"],
        ),
        (&["decode"], &["--counts"]),
    ];
    for (args, needles) in cases {
        let o = run(args);
        assert_fails(&o, &args.join(" "), needles);
    }
}

/// A failing decode prints nothing to stdout (no partial result before the error).
#[test]
fn decode_failure_writes_nothing_to_stdout() {
    let o = run(&["decode", "--counts", "2000", "--sensitivity", "300mV/g"]);
    assert_fails(&o, "decode --counts 2000", &["1023"]);
    assert!(o.stdout.is_empty(), "stdout: {}", stdout(&o));
}

// ---------------------------------------------------------------------------------------
// gravity

#[test]
fn gravity_at_kyiv_matches_the_paper_formula() {
    let out = ok(&["gravity", "--lat", "50.27"]);
    let nums = numbers(out.split("m/s²").next().unwrap());
    let g = *nums.last().expect("g = … m/s²");
    let want = kyiv_g0() * G0;
    assert!(
        close(g, want, 5e-7 + 1e-12),
        "printed {g}, formula gives {want}"
    );
    assert!(close(g, 9.8106, 5e-5), "the paper's 9.8106 m/s²: got {g}");
}

#[test]
fn gravity_rejects_a_latitude_beyond_the_pole() {
    let o = run(&["gravity", "--lat", "95"]);
    assert_fails(&o, "gravity --lat 95", &["95"]);
}

// ---------------------------------------------------------------------------------------
// parts

#[test]
fn parts_lists_the_builtin_parts() {
    let out = ok(&["parts"]);
    for p in ["ADXL335", "ADXL1001", "ADXL1002"] {
        assert!(
            out.lines().any(|l| l.starts_with(p)),
            "`accelsim parts` should list {p}:\n{out}"
        );
    }
    let line = out.lines().find(|l| l.starts_with("ADXL335")).unwrap();
    assert!(line.contains("xyz") && line.contains("analog"), "{line}");
}

#[test]
fn parts_show_prints_a_spec_that_simulates_like_the_builtin() {
    let dir = tempfile::tempdir().unwrap();
    let text = ok(&["parts", "show", "adxl335"]);
    assert!(text.contains("name = \"ADXL335\""), "{text}");
    assert!(text.contains("300 mV/g"), "{text}");
    let spec = dir.path().join("adxl335.toml");
    fs::write(&spec, &text).unwrap();
    let args = ["--duration", "0.2s", "--rate", "100Hz", "--seed", "7"];
    let from_file = run_in(
        dir.path(),
        &[&["simulate", spec.to_str().unwrap()][..], &args[..]].concat(),
    );
    assert!(from_file.status.success(), "{}", stderr(&from_file));
    let builtin = run_in(
        dir.path(),
        &[&["simulate", "ADXL335"][..], &args[..]].concat(),
    );
    assert!(builtin.status.success(), "{}", stderr(&builtin));
    assert_eq!(
        from_file.stdout, builtin.stdout,
        "the printed spec file simulates differently from the built-in part"
    );
}

#[test]
fn parts_show_unknown_part_suggests_the_near_one() {
    let o = run(&["parts", "show", "ADXL336"]);
    assert_fails(&o, "parts show ADXL336", &["ADXL336", "ADXL335"]);
}

// ---------------------------------------------------------------------------------------
// simulate: CSV

#[test]
fn simulate_csv_header_rows_times_and_means() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("a.csv");
    let (rate, duration) = (100.0_f64, 2.0_f64);
    let o = run_in(
        dir.path(),
        &[
            "simulate",
            "ADXL335",
            "--duration",
            "2s",
            "--rate",
            "100Hz",
            "--ideal",
            "-o",
            path.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(o.stdout.is_empty(), "with -o FILE nothing goes to stdout");
    let csv = parse_csv(&fs::read_to_string(&path).unwrap());
    assert_eq!(csv.header, ["t_s", "ax_g", "ay_g", "az_g"]);
    let n = (rate * duration).round() as usize;
    assert_eq!(csv.rows.len(), n, "row count = rate × duration");
    for (i, r) in csv.rows.iter().enumerate() {
        let t = i as f64 / rate;
        assert!(close(r[0], t, 1e-9), "row {i}: t = {}, expected {t}", r[0]);
    }
    // White noise of density ν sampled at f_s has σ = ν·√(f_s/2); the mean of n samples
    // has σ/√n. A 4σ bound is exceeded with probability ~6e-5 per axis (and the run is
    // seeded, so the result is deterministic anyway).
    let nf = n as f64;
    let sigma = |nu_ug: f64| nu_ug * 1e-6 * (rate / 2.0).sqrt();
    let checks = [(1, 150.0, 0.0), (2, 150.0, 0.0), (3, 300.0, kyiv_g0())];
    for (col, nu, want) in checks {
        let (m, _) = mean(csv.rows.iter().map(|r| r[col]));
        let tol = 4.0 * sigma(nu) / nf.sqrt();
        assert!(
            close(m, want, tol),
            "{}: mean {m}, expected {want} ± {tol} (4σ of the mean)",
            csv.header[col]
        );
    }
    assert!(close(kyiv_g0(), 1.0004, 1e-4), "z reference {}", kyiv_g0());
    // And the noise is really there, with about the datasheet's σ (generous 30 %).
    for (col, nu) in [(1, 150.0), (3, 300.0)] {
        let (m, _) = mean(csv.rows.iter().map(|r| r[col]));
        let var = csv.rows.iter().map(|r| (r[col] - m).powi(2)).sum::<f64>() / (nf - 1.0);
        let s = var.sqrt();
        assert!(
            (s / sigma(nu) - 1.0).abs() < 0.3,
            "{}: std {s}, expected ≈ {}",
            csv.header[col],
            sigma(nu)
        );
    }
}

/// The default (full) chain puts the ADXL335's 32 kΩ · 0.1 µF filter on the white noise:
/// σ_z = ν/√(4RC) whatever the sample rate (sampling below the filter's bandwidth aliases
/// the full noise). 20 000 samples at 100 Hz (a = e^(−10 ms/3.2 ms) = 0.044, so nearly
/// independent): the sample variance's χ² band at 99.9 % two-sided with Bonferroni over 2
/// axes (z = 3.48) is s/σ within 1 ± z·√(1/(2(n−1))) (= ±1.74 %), widened by the
/// lag-1 correlation factor √((1 + a²)/(1 − a²)) ≈ 1.002.
#[test]
fn simulate_full_chain_filters_the_noise() {
    let o = run(&[
        "simulate",
        "ADXL335",
        "--duration",
        "200s",
        "--rate",
        "100Hz",
        "--seed",
        "3",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = parse_csv(&String::from_utf8(o.stdout).unwrap());
    let n = csv.rows.len() as f64;
    assert_eq!(csv.rows.len(), 20_000);
    let tau = 32e3 * 0.1e-6;
    let a = (-0.01_f64 / tau).exp();
    let band = 3.48 * (1.0 / (2.0 * (n - 1.0))).sqrt() * ((1.0 + a * a) / (1.0 - a * a)).sqrt();
    for (col, nu_ug) in [(1, 150.0), (3, 300.0)] {
        let (m, _) = mean(csv.rows.iter().map(|r| r[col]));
        let s = (csv.rows.iter().map(|r| (r[col] - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let sigma = nu_ug * 1e-6 / (4.0 * tau).sqrt();
        assert!(
            (s / sigma - 1.0).abs() < band,
            "{}: std {s} g, expected {sigma} g ± {:.2} %",
            csv.header[col],
            100.0 * band
        );
        // and it is not the unfiltered ν·√(f_s/2) (25 % lower)
        assert!((s / (nu_ug * 1e-6 * 50f64.sqrt()) - 1.0).abs() > 0.1);
    }
}

#[test]
fn simulate_units_mps2_renames_columns_and_scales_by_g0() {
    let base = [
        "simulate",
        "ADXL335",
        "--duration",
        "0.3s",
        "--rate",
        "100Hz",
        "--seed",
        "3",
    ];
    let g = parse_csv(&ok(&base));
    let m = parse_csv(&ok(&[&base[..], &["--units", "mps2"]].concat()));
    assert_eq!(m.header, ["t_s", "ax_mps2", "ay_mps2", "az_mps2"]);
    assert_eq!(g.rows.len(), m.rows.len());
    assert_eq!(g.rows.len(), 30);
    for (rg, rm) in g.rows.iter().zip(&m.rows) {
        assert_eq!(rg[0], rm[0], "time column must not be scaled");
        for k in 1..4 {
            let want = rg[k] * G0;
            assert!(
                close(rm[k], want, 1e-12 * want.abs().max(1e-3)),
                "{} = {}, but {} · 9.80665 = {want}",
                m.header[k],
                rm[k],
                rg[k]
            );
        }
    }
}

#[test]
fn simulate_no_noise_reads_exactly_local_gravity_and_follows_orientation() {
    let level = parse_csv(&ok(&[
        "simulate",
        "ADXL335",
        "--duration",
        "0.05s",
        "--no-noise",
    ]));
    assert_eq!(level.rows.len(), 5);
    for r in &level.rows {
        assert_eq!(r[1], 0.0);
        assert_eq!(r[2], 0.0);
        assert!(close(r[3], kyiv_g0(), 1e-9), "z = {}", r[3]);
    }
    // Rolled 90° the z axis is horizontal and gravity moves to y.
    let rolled = parse_csv(&ok(&[
        "simulate",
        "ADXL335",
        "--duration",
        "0.05s",
        "--no-noise",
        "--orientation",
        "90,0,0",
    ]));
    for r in &rolled.rows {
        assert!(r[1].abs() < 1e-9, "x = {}", r[1]);
        assert!(close(r[2].abs(), kyiv_g0(), 1e-9), "y = {}", r[2]);
        assert!(r[3].abs() < 1e-9, "z = {}", r[3]);
    }
}

#[test]
fn simulate_missing_conservative_gives_an_absent_bias_its_class_figure() {
    // The LSM6DSO's stored datasheet gives no zero-g bias bound: at the worst instance,
    // `--missing zero` leaves x at 0 g (level, noise off); `conservative` takes the digital
    // class figure, 150 mg (docs/MODEL.md), so x reads at least that (scaled by 1 + ΔK/K).
    let run = |missing: &str| {
        let o = run(&[
            "simulate",
            "LSM6DSO",
            "--duration",
            "0.1s",
            "--no-noise",
            "--instance",
            "worst",
            "--missing",
            missing,
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        (parse_csv(&stdout(&o)), stderr(&o))
    };
    let (zero, note_zero) = run("zero");
    let (cons, note_cons) = run("conservative");
    assert!(note_zero.contains("taken as perfect"), "{note_zero}");
    assert!(note_cons.contains("the class figure"), "{note_cons}");
    for (z, c) in zero.rows.iter().zip(&cons.rows) {
        assert!(z[1].abs() < 1e-3, "x with --missing zero: {} g", z[1]);
        assert!(c[1] > 0.15, "x with --missing conservative: {} g", c[1]);
    }
}

#[test]
fn simulate_single_axis_part_has_one_column() {
    let csv = parse_csv(&ok(&[
        "simulate",
        "ADXL1001",
        "--duration",
        "0.01s",
        "--rate",
        "1kHz",
    ]));
    assert_eq!(csv.header, ["t_s", "ax_g"]);
    assert_eq!(csv.rows.len(), 10);
    assert!(close(csv.rows[9][0], 0.009, 1e-12));
}

// ---------------------------------------------------------------------------------------
// simulate: NPY

struct Npy {
    descr: String,
    fortran: bool,
    shape: Vec<usize>,
    data: Vec<f64>,
}

/// A strict reader of NumPy's .npy format, version 1.0/2.0/3.0, float64 little endian.
fn parse_npy(bytes: &[u8]) -> Npy {
    assert!(bytes.len() >= 10, "file too short for an .npy header");
    assert_eq!(&bytes[..6], b"\x93NUMPY", "NPY magic");
    let (major, minor) = (bytes[6], bytes[7]);
    let (hlen, start) = match major {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 => (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        ),
        _ => panic!("unknown NPY version {major}.{minor}"),
    };
    assert_eq!(minor, 0, "NPY minor version");
    let data_start = start + hlen;
    assert_eq!(
        data_start % 16,
        0,
        "NPY data must start 16-byte aligned (is {data_start})"
    );
    let header = std::str::from_utf8(&bytes[start..data_start]).expect("ASCII header");
    assert!(
        header.ends_with('\n'),
        "NPY header must end in a newline: {header:?}"
    );
    let dict = header.trim_end();
    assert!(
        dict.starts_with('{') && dict.ends_with('}'),
        "header dict: {dict}"
    );
    let field = |key: &str| -> &str {
        let k = format!("'{key}':");
        let i = dict
            .find(&k)
            .unwrap_or_else(|| panic!("header lacks {key}: {dict}"));
        dict[i + k.len()..].trim_start()
    };
    let descr = field("descr")
        .trim_start_matches('\'')
        .split('\'')
        .next()
        .unwrap()
        .to_owned();
    let fortran = field("fortran_order").starts_with("True");
    let shape_text = field("shape");
    let shape_text = &shape_text[1..shape_text.find(')').expect("shape tuple")];
    let shape: Vec<usize> = shape_text
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse().expect("shape entry"))
        .collect();
    let payload = &bytes[data_start..];
    assert_eq!(payload.len() % 8, 0);
    let data = payload
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect();
    Npy {
        descr,
        fortran,
        shape,
        data,
    }
}

#[test]
fn simulate_npy_is_a_valid_float64_array_with_time_first() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("a.npy");
    let o = run_in(
        dir.path(),
        &[
            "simulate",
            "ADXL335",
            "--duration",
            "2s",
            "--rate",
            "100Hz",
            "-o",
            path.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let bytes = fs::read(&path).unwrap();
    let npy = parse_npy(&bytes);
    assert_eq!(npy.descr, "<f8");
    assert!(!npy.fortran, "C order expected");
    assert_eq!(npy.shape, [200, 4]);
    assert_eq!(npy.data.len(), 200 * 4, "data = N·4 float64 = N·4·8 bytes");
    for i in 0..200 {
        let row = &npy.data[i * 4..i * 4 + 4];
        assert!(
            close(row[0], i as f64 / 100.0, 1e-9),
            "row {i}: t = {}",
            row[0]
        );
        assert!(
            row[1].abs() < 0.02 && row[2].abs() < 0.02,
            "row {i}: {row:?}"
        );
        assert!(close(row[3], 1.0, 0.02), "row {i}: z = {}", row[3]);
    }

    // The same run as CSV carries the very same numbers.
    let csv = parse_csv(&ok(&[
        "simulate",
        "ADXL335",
        "--duration",
        "2s",
        "--rate",
        "100Hz",
    ]));
    for (i, r) in csv.rows.iter().enumerate() {
        assert_eq!(&npy.data[i * 4..i * 4 + 4], &r[..], "row {i}: NPY ≠ CSV");
    }
}

#[test]
fn simulate_npy_single_axis_shape() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("one.npy");
    let o = run_in(
        dir.path(),
        &[
            "simulate",
            "ADXL1001",
            "--duration",
            "0.05s",
            "-o",
            path.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let npy = parse_npy(&fs::read(&path).unwrap());
    assert_eq!(npy.shape, [5, 2]);
    assert_eq!(npy.data.len(), 10);
}

// ---------------------------------------------------------------------------------------
// simulate: determinism and stdout

#[test]
fn simulate_same_seed_same_bytes_other_seed_other_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sim = |seed: &str, name: &str| -> Vec<u8> {
        let p = d.join(name);
        let o = run_in(
            d,
            &[
                "simulate",
                "ADXL335",
                "--duration",
                "0.5s",
                "--seed",
                seed,
                "-o",
                p.to_str().unwrap(),
            ],
        );
        assert!(o.status.success(), "{}", stderr(&o));
        fs::read(p).unwrap()
    };
    for ext in ["csv", "npy"] {
        let a = sim("11", &format!("a.{ext}"));
        let b = sim("11", &format!("b.{ext}"));
        let c = sim("12", &format!("c.{ext}"));
        assert!(!a.is_empty());
        assert_eq!(a, b, "{ext}: same seed gave different bytes");
        assert_ne!(a, c, "{ext}: different seeds gave identical bytes");
        if ext == "npy" {
            // Fixed-width binary: a different seed changes values, never the size.
            assert_eq!(a.len(), c.len(), "npy: a different seed changed the size");
        }
    }
}

#[test]
fn simulate_stdout_equals_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for (ext, extra) in [("csv", &[][..]), ("npy", &["--format", "npy"][..])] {
        let p = d.join(format!("s.{ext}"));
        let base = ["simulate", "ADXL335", "--duration", "0.5s", "--seed", "5"];
        let to_file = run_in(d, &[&base[..], &["-o", p.to_str().unwrap()]].concat());
        assert!(to_file.status.success(), "{}", stderr(&to_file));
        let to_stdout = run_in(d, &[&base[..], &["-o", "-"], extra].concat());
        assert!(to_stdout.status.success(), "{}", stderr(&to_stdout));
        assert_eq!(
            to_stdout.stdout,
            fs::read(&p).unwrap(),
            "{ext}: `-o -` differs from the file"
        );
        // Default output is stdout too.
        if ext == "csv" {
            let default = run_in(d, &base);
            assert_eq!(default.stdout, to_stdout.stdout);
        }
    }
}

// ---------------------------------------------------------------------------------------
// simulate: bad input

/// Runs a failing `simulate` writing into an empty folder and checks the folder stays
/// empty (no output, no temp file left over).
fn simulate_fails_cleanly(extra: &[&str], needles: &[&str]) -> String {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.csv");
    let mut args = vec!["simulate"];
    // `extra` starts with the part, or with options (then the part is the ADXL335).
    if extra.first().is_none_or(|a| a.starts_with('-')) {
        args.push("ADXL335");
    }
    args.extend_from_slice(extra);
    args.extend_from_slice(&["-o", out.to_str().unwrap()]);
    let o = run_in(dir.path(), &args);
    let e = assert_fails(&o, &args.join(" "), needles);
    assert_dir_empty(dir.path(), &args.join(" "));
    e
}

#[test]
fn simulate_zero_rate_fails() {
    simulate_fails_cleanly(
        &["--duration", "0.1s", "--rate", "0Hz"],
        &["rate", "positive"],
    );
}

#[test]
fn simulate_negative_rate_fails() {
    // As a separate word clap may take `-5` for a flag; either way it must fail.
    simulate_fails_cleanly(&["--duration", "0.1s", "--rate", "-5"], &["-5"]);
    simulate_fails_cleanly(&["--duration", "0.1s", "--rate=-5"], &["rate", "positive"]);
    simulate_fails_cleanly(
        &["--duration", "0.1s", "--rate=-5Hz"],
        &["rate", "positive"],
    );
}

#[test]
fn simulate_bad_duration_fails() {
    simulate_fails_cleanly(&["--duration", "abc"], &["--duration", "abc"]);
    simulate_fails_cleanly(&["--duration=-1s"], &["duration"]);
    simulate_fails_cleanly(&["--duration", "2Hz"], &["--duration", "s"]);
}

#[test]
fn simulate_rate_with_wrong_dimension_names_the_valid_units() {
    let e = simulate_fails_cleanly(
        &["--duration", "0.1s", "--rate", "100mV"],
        &["--rate", "100mV"],
    );
    assert!(
        e.contains("Hz") && e.contains("kHz"),
        "should list Hz, kHz:\n{e}"
    );
    assert!(e.contains("voltage"), "should say what 100mV is:\n{e}");
}

#[test]
fn simulate_unknown_part_suggests_adxl335() {
    let e = simulate_fails_cleanly(&["ADXL336", "--duration", "0.1s"], &["ADXL336"]);
    assert!(e.contains("did you mean ADXL335"), "{e}");
}

#[test]
fn simulate_other_bad_options_fail() {
    simulate_fails_cleanly(&["--duration", "0.1s", "--site", "100,0"], &["100"]);
    simulate_fails_cleanly(
        &["--duration", "0.1s", "--orientation", "1,2"],
        &["ROLL,PITCH,YAW"],
    );
    simulate_fails_cleanly(&["--duration", "0.1s", "--instance", "seed:x"], &["seed:N"]);
    simulate_fails_cleanly(
        &["--duration", "0.1s", "--units", "furlongs"],
        &["g", "mps2"],
    );
    simulate_fails_cleanly(&["--duration", "0.1s", "--format", "xls"], &["csv", "npy"]);
    simulate_fails_cleanly(
        &["--duration", "0.1s", "--model", "eq9"],
        &["eq3", "general"],
    );
}

#[test]
fn simulate_malformed_spec_file_reports_file_line_col() {
    let specs = tempfile::tempdir().unwrap();
    let good = ok(&["parts", "show", "ADXL335"]);
    // A voltage where a sensitivity belongs, on a known line.
    let needle = "typ = \"300 mV/g\"";
    let (line_no, line) = good
        .lines()
        .enumerate()
        .find(|(_, l)| l.starts_with("sensitivity =") && l.contains(needle))
        .expect("the ADXL335 spec has a sensitivity line");
    let col = line.find(needle).unwrap() + "typ = ".len() + 1; // 1-based, at the string
    let bad = good.replace(needle, "typ = \"300 mV\"");
    let spec = specs.path().join("bad.toml");
    fs::write(&spec, bad).unwrap();
    let spec_s = spec.to_str().unwrap().to_owned();
    let e = simulate_fails_cleanly(&[&spec_s, "--duration", "0.1s"], &["300 mV"]);
    let loc = format!("{spec_s}:{}:", line_no + 1);
    let i = e
        .find(&loc)
        .unwrap_or_else(|| panic!("stderr should contain `{loc}COL`:\n{e}"));
    let col_text: String = e[i + loc.len()..]
        .chars()
        .take_while(char::is_ascii_digit)
        .collect();
    let got_col: usize = col_text
        .parse()
        .unwrap_or_else(|_| panic!("no column after {loc}:\n{e}"));
    assert!(
        got_col.abs_diff(col) <= 1,
        "column {got_col}, the bad value starts at column {col}:\n{e}"
    );
    assert!(e.contains("mV/g"), "should list the valid units:\n{e}");

    // The same error from `derive`.
    let o = run(&["derive", &spec_s]);
    assert_fails(&o, "derive bad.toml", &[&loc]);

    // A TOML syntax error too.
    let syn = specs.path().join("syntax.toml");
    fs::write(&syn, "[part\nname = 1\n").unwrap();
    let o = run(&["derive", syn.to_str().unwrap()]);
    assert_fails(
        &o,
        "derive syntax.toml",
        &[&format!("{}:1:", syn.display())],
    );

    // A missing spec file.
    let o = run(&[
        "derive",
        specs.path().join("missing.toml").to_str().unwrap(),
    ]);
    assert_fails(&o, "derive missing.toml", &["missing.toml"]);
}

#[test]
fn simulate_failure_keeps_an_existing_output_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("keep.csv");
    fs::write(&out, "precious\n").unwrap();
    let o = run_in(
        dir.path(),
        &[
            "simulate",
            "ADXL335",
            "--rate",
            "0Hz",
            "-o",
            out.to_str().unwrap(),
        ],
    );
    assert_fails(&o, "simulate --rate 0Hz over an existing file", &["rate"]);
    assert_eq!(fs::read_to_string(&out).unwrap(), "precious\n");
    assert_eq!(
        fs::read_dir(dir.path()).unwrap().count(),
        1,
        "a temp file was left"
    );
}

#[test]
fn simulate_into_a_missing_folder_fails() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("no/such/dir/a.csv");
    let o = run_in(
        dir.path(),
        &[
            "simulate",
            "ADXL335",
            "--duration",
            "0.1s",
            "-o",
            out.to_str().unwrap(),
        ],
    );
    assert_fails(&o, "simulate into a missing folder", &["a.csv"]);
    assert_dir_empty(dir.path(), "simulate into a missing folder");
}

/// An unsupported --plot extension is refused before anything is written.
#[test]
fn simulate_bad_plot_extension_leaves_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let plot = dir.path().join("p.jpg");
    simulate_fails_cleanly(
        &["--duration", "0.1s", "--plot", plot.to_str().unwrap()],
        &[".png"],
    );
}

#[test]
fn simulate_plot_writes_a_png() {
    let dir = tempfile::tempdir().unwrap();
    let plot = dir.path().join("p.png");
    let o = run_in(
        dir.path(),
        &[
            "simulate",
            "ADXL1001",
            "--duration",
            "0.2s",
            "--plot",
            plot.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let png = fs::read(&plot).unwrap();
    assert!(png.starts_with(b"\x89PNG\r\n\x1a\n"), "PNG magic");
}

// ---------------------------------------------------------------------------------------
// reproduce

/// The numbers of the rows (X, Y, Z) of table `n` in `reproduce`'s report, left of `|`.
fn table_rows(out: &str, n: usize) -> Vec<Vec<f64>> {
    let head = format!("Table {n} —");
    let start = out
        .lines()
        .position(|l| l.trim_start().starts_with(&head))
        .unwrap_or_else(|| panic!("no `Table {n}` in:\n{out}"));
    out.lines()
        .skip(start + 1)
        .filter(|l| !l.trim().is_empty())
        .skip(1) // column header
        .take(3)
        .enumerate()
        .map(|(i, l)| {
            let l = l.trim_start();
            let axis = ["X", "Y", "Z"][i];
            assert!(
                l.starts_with(axis),
                "Table {n} row {i} should be {axis}: {l}"
            );
            numbers(l[1..].split('|').next().unwrap())
        })
        .collect()
}

#[test]
fn reproduce_writes_plots_and_prints_the_tables() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("r");
    let o = run_in(
        dir.path(),
        &[
            "reproduce",
            "--out",
            out_dir.to_str().unwrap(),
            "--duration",
            "2s",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_no_panic(&o);
    let out = stdout(&o);

    for axis in ["x", "y", "z"] {
        let png = fs::read(out_dir.join(format!("fig4-{axis}.png")))
            .unwrap_or_else(|e| panic!("fig4-{axis}.png: {e}"));
        assert!(
            png.starts_with(b"\x89PNG\r\n\x1a\n"),
            "fig4-{axis}.png: PNG magic"
        );
        assert!(png.len() > 1000, "fig4-{axis}.png is suspiciously small");
        let svg = fs::read_to_string(out_dir.join(format!("fig4-{axis}.svg")))
            .unwrap_or_else(|e| panic!("fig4-{axis}.svg: {e}"));
        assert!(svg.contains("<svg"), "fig4-{axis}.svg has no <svg");
    }

    // columns left of `|`: paper model, our model, envelope lo, envelope hi, experiment,
    // the paper's printed experiment value.
    let paper_model = [0.22, 0.22, 1.415];
    for (n, exp) in [(1, [0.344, 0.327, 1.615]), (2, [0.313, 0.298, 1.468])] {
        let rows = table_rows(&out, n);
        assert_eq!(rows.len(), 3);
        for (i, r) in rows.iter().enumerate() {
            assert!(r.len() >= 5, "Table {n} row {i}: {r:?}");
            assert!(
                close(r[0], paper_model[i], 1e-9),
                "Table {n} row {i}: paper model {} ≠ {}",
                r[0],
                paper_model[i]
            );
            assert!(
                close(r[4], exp[i], 1e-9),
                "Table {n} row {i}: experiment {} ≠ {}",
                r[4],
                exp[i]
            );
            // The experiment lies inside the datasheet envelope.
            assert!(r[2] <= r[4] && r[4] <= r[3], "Table {n} row {i}: {r:?}");
        }
    }
    assert!(out.contains("9.8106"), "gravity at Kyiv missing");
}

#[test]
fn reproduce_no_plots_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(
        dir.path(),
        &[
            "reproduce",
            "--no-plots",
            "--duration",
            "1s",
            "--out",
            "plots",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("Table 2"));
    assert_dir_empty(dir.path(), "reproduce --no-plots");
}

#[test]
fn decoded_values_beyond_the_parts_range_are_flagged() {
    // A 32-bit ADC reads the Arduino's counts as ≈ 0 V: −5 g, past the ADXL335's ±3.6 g.
    let out = ok(&[
        "decode",
        "--counts",
        "328,327,406",
        "--part",
        "adxl335",
        "--adc-bits",
        "32",
    ]);
    assert_eq!(out.matches("beyond the part's ±3.6 g").count(), 3, "{out}");
    // The paper's 10-bit readings are within it.
    let out = ok(&["decode", "--counts", "328,327,406", "--part", "adxl335"]);
    assert!(!out.contains("beyond"), "{out}");
}

#[test]
fn a_temperature_outside_the_operating_range_gets_a_note() {
    let note = |t: &str| {
        let o = run(&["simulate", "ADXL335", "--temperature", t, "-o", "out.csv"]);
        assert!(o.status.success(), "{}", stderr(&o));
        stderr(&o)
    };
    let e = note("500degC");
    assert!(
        e.contains("the temperature is 500 °C, outside the ADXL335's operating range -40 … 85 °C"),
        "{e}"
    );
    assert!(note("ramp:25degC..100degC/10s").contains("spans 25 … 100 °C"));
    assert!(!note("85degC").contains("operating range"));
}

#[test]
fn motion_near_the_sample_rate_gets_a_note_on_the_filter() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("sine.toml"),
        "[[segment]]\nkind = \"sine\"\naxis = [0, 0, 1]\namplitude = \"0.5 g\"\nfrequency = \"40 Hz\"\nduration = \"1 s\"\n",
    )
    .unwrap();
    let at = |rate: &str| {
        let o = run_in(
            dir.path(),
            &[
                "simulate",
                "ADXL335",
                "--scenario",
                "sine.toml",
                "--rate",
                rate,
                "-o",
                "out.csv",
            ],
        );
        assert!(o.status.success(), "{}", stderr(&o));
        stderr(&o)
    };
    // 2.5 samples per period: the held response's +18.4 % (the engine's, checked in the
    // library's tests), and the rate that brings it within 1 %.
    let e = at("100Hz");
    assert!(
        e.contains("the motion reaches 40 Hz, 2.5 samples per period"),
        "{e}"
    );
    assert!(e.contains("+18.4 % in amplitude"), "{e}");
    assert!(
        e.contains("at --rate 800 Hz the amplitude is within 1 %"),
        "{e}"
    );
    // 25 samples per period: no note.
    assert!(!at("1kHz").contains("the motion reaches"));
    // A still sensor: none either.
    let o = run_in(dir.path(), &["simulate", "ADXL335", "-o", "still.csv"]);
    assert!(!stderr(&o).contains("the motion reaches"));
}

#[test]
fn reproduce_with_another_part_labels_it_and_claims_only_what_holds() {
    // The paper's part: its 300 mV/g, and the 1 g vector at 3.3 V.
    let out = ok(&["reproduce", "--no-plots", "--duration", "1s"]);
    assert!(out.contains("the ADXL335's ratiometric model (V0 = Vs/2, S = 300 mV/g · Vs/3 V)"));
    assert!(out.contains("at 3.3 V supply the readings are a ~1 g vector"));
    assert!(!out.contains("were read from an ADXL335"));
    // Another: its own name and sensitivity; the ADXL335's counts give it no 1 g vector.
    let out = ok(&[
        "reproduce",
        "--part",
        "LIS344ALH",
        "--no-plots",
        "--duration",
        "1s",
    ]);
    assert!(out.contains("the LIS344ALH's ratiometric model (V0 = Vs/2, S = 660 mV/g · Vs/3.3 V)"));
    assert!(out.contains("read from an ADXL335; \"our model\" is the LIS344ALH"));
    assert!(out.contains("the counts were not read from a LIS344ALH"));
    assert!(!out.contains("ADXL335's ratiometric"));
    assert!(!out.contains("~1 g vector"));
}

#[test]
fn reproduce_bad_rate_fails() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(
        dir.path(),
        &["reproduce", "--rate", "100mV", "--out", "plots"],
    );
    assert_fails(&o, "reproduce --rate 100mV", &["--rate", "Hz"]);
    assert_dir_empty(dir.path(), "reproduce --rate 100mV");
}

// ---------------------------------------------------------------------------------------
// output data rates and anti-alias filters

#[test]
fn digital_parts_run_at_their_odrs_only() {
    // An explicit rate that is no ODR is refused with the list.
    let o = run(&[
        "simulate",
        "ADXL355",
        "--rate",
        "100Hz",
        "--duration",
        "0.1s",
    ]);
    assert_fails(
        &o,
        "simulate ADXL355 --rate 100Hz",
        &["100 Hz is not one", "62.5, 125, 250"],
    );
    // The default takes the lowest ODR ≥ 100 Hz: samples every 8 ms, and says so.
    let o = run(&["simulate", "ADXL355", "--duration", "0.1s"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("ODR 125 Hz"), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout).to_string();
    assert_eq!(out.lines().count(), 1 + 13, "{out}"); // header + round(125 × 0.1)
    assert!(out.lines().nth(2).unwrap().starts_with("0.008,"), "{out}");
    // --odr picks one; a --rate that differs from it is refused.
    let o = run(&[
        "simulate",
        "ADXL355",
        "--odr",
        "250Hz",
        "--duration",
        "0.1s",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run(&["simulate", "ADXL355", "--odr", "250Hz", "--rate", "125Hz"]);
    assert_fails(&o, "--odr 250Hz --rate 125Hz", &["differs"]);
    // Analog parts have no ODR table.
    let o = run(&["simulate", "ADXL335", "--odr", "100Hz"]);
    assert_fails(&o, "simulate ADXL335 --odr", &["no output-data-rate table"]);
}

#[test]
fn anti_alias_is_for_analog_parts_and_checked() {
    let o = run(&[
        "simulate",
        "ADXL335",
        "--anti-alias",
        "4,40Hz",
        "--duration",
        "0.1s",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for (bad, words) in [
        ("9,40Hz", &["1 … 8"][..]),
        ("4", &["ORDER,CORNER"][..]),
        ("4,-3Hz", &["positive"][..]),
    ] {
        let o = run(&["simulate", "ADXL335", "--anti-alias", bad]);
        assert_fails(&o, bad, words);
    }
    let o = run(&["simulate", "ADXL355", "--anti-alias", "4,40Hz"]);
    assert_fails(
        &o,
        "anti-alias on a digital part",
        &["digital part", "--odr"],
    );
    let o = run(&["simulate", "ADXL335", "--anti-alias", "4,40Hz", "--ideal"]);
    assert_fails(&o, "anti-alias with --ideal", &["--anti-alias", "--ideal"]);
}

#[test]
fn parts_compare_puts_figures_side_by_side_with_sources() {
    let md = ok(&[
        "parts",
        "--compare",
        "ADXL355,LSM6DSO",
        "--format",
        "markdown",
    ]);
    let row = |name: &str| {
        md.lines()
            .find(|l| l.starts_with(&format!("| {name}")))
            .unwrap_or_else(|| panic!("no `{name}` row:\n{md}"))
            .to_string()
    };
    // ADXL355 Rev. D Table 2: 22.5 µg/√Hz, 0 g offset ±75 mg max, 0.15 mg/°C max.
    assert!(row("noise density").contains("22.5"), "{md}");
    assert!(row("offset tolerance").contains("75"), "{md}");
    assert!(row("offset tempco").contains("0.15"), "{md}");
    assert!(md.contains("Sources:") && md.contains("Table 2"), "{md}");
    let csv = ok(&["parts", "--compare", "ADXL355,LSM6DSO", "--format", "csv"]);
    let head = csv.lines().next().unwrap();
    assert!(
        head.starts_with("figure,unit,ADXL355,ADXL355 source,ADXL355 confirmed,LSM6DSO"),
        "{head}"
    );
    let o = run(&["parts", "--compare", "ADXL355,ADXL336"]);
    assert_fails(&o, "--compare ADXL336", &["ADXL336", "ADXL335"]);
    let list = ok(&["parts"]);
    let line = list.lines().find(|l| l.starts_with("ADXL355")).unwrap();
    assert!(line.contains("industrial") && line.contains("/"), "{line}");
}

#[test]
fn csv_digits_rounds_the_values_of_the_lossless_csv() {
    let args = [
        "simulate",
        "ADXL335",
        "--duration",
        "2s",
        "--rate",
        "200Hz",
        "--seed",
        "5",
        "-o",
        "-",
    ];
    let exact = ok(&args);
    let mut with = args.to_vec();
    with.extend(["--digits", "6"]);
    let fixed = ok(&with);
    let (e, f): (Vec<&str>, Vec<&str>) = (exact.lines().collect(), fixed.lines().collect());
    assert_eq!(e.len(), 401);
    assert_eq!(e.len(), f.len());
    assert_eq!(e[0], f[0], "same header");
    for (a, b) in e[1..].iter().zip(&f[1..]) {
        let (a, b): (Vec<&str>, Vec<&str>) = (a.split(',').collect(), b.split(',').collect());
        assert_eq!(a[0], b[0], "the time column stays exact");
        for (x, y) in a[1..].iter().zip(&b[1..]) {
            let dec = y.split('.').nth(1).expect("a decimal point");
            assert_eq!(dec.len(), 6, "{y}");
            let (x, y): (f64, f64) = (x.parse().unwrap(), y.parse().unwrap());
            assert!((x - y).abs() <= 0.5e-6 * (1.0 + 1e-9), "{x} vs {y}");
        }
    }
    let o = run(&[
        "simulate", "ADXL335", "--digits", "3", "--format", "npy", "-o", "-",
    ]);
    assert_fails(&o, "--digits with NPY", &["--digits", "NPY"]);
    let o = run(&["simulate", "ADXL335", "--digits", "16"]);
    assert_fails(&o, "--digits 16", &["--digits"]);
}
