//! `accelsim report`, through the binary: the files, the commands it prints reproducing its
//! numbers, refused inputs, and the HTML page rendered by a headless Chromium (skipped, with
//! the reason printed, when no Chromium is installed — unless `ACCELSIM_REQUIRE_CHROMIUM` is
//! set, as CI does, when it fails instead).

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::{run_in, text};

/// A small selection (seconds in a debug build): two parts that navigate and a
/// single-axis one that cannot.
const REQUEST: &str = r#"
title = "Small selection"
[requirements]
position_error = "50 m @ 2 min"
velocity_error = "1 m/s @ 2 min"
[mission]
rate = "20 Hz"
alignment = "10 s"
nav_rate = "5 Hz"
baro = true
operating_temperature = "-20 degC .. 60 degC"
[calibration]
method = "six"
[candidates]
parts = ["ADXL355", "BMI088", "ADXL1001"]
members = 6
seed = 3
finalists = 2
[allan]
duration = "2 min"
"#;

const CANDIDATES: usize = 3;
const FINALISTS: usize = 2;

/// Writes the request and makes the report in `dir/out`.
fn make_report(dir: &Path) -> PathBuf {
    std::fs::write(dir.join("req.toml"), REQUEST).unwrap();
    let o = run_in(dir, &["report", "req.toml", "-o", "out"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    dir.join("out")
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn report_writes_its_files_and_its_commands_reproduce_its_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let out = make_report(dir.path());
    let mut names = vec![
        "report.html",
        "report.md",
        "report.json",
        "ranking.png",
        "budget.png",
    ]
    .into_iter()
    .map(String::from)
    .collect::<Vec<_>>();
    for k in 1..=FINALISTS {
        names.push(format!("finalist-{k}-envelope.png"));
        names.push(format!("finalist-{k}-allan.png"));
    }
    for n in &names {
        let bytes = std::fs::read(out.join(n)).unwrap_or_else(|e| panic!("{n}: {e}"));
        if n.ends_with(".png") {
            assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{n}");
        }
    }
    let r = json(&out.join("report.json"));
    let rows = r["table"]["rows"].as_array().unwrap();
    assert_eq!(rows.len(), CANDIDATES);
    assert!(
        rows[CANDIDATES - 1]["p_all"].is_null(),
        "the single-axis part ranks last as n/a"
    );
    let finalists = r["finalists"].as_array().unwrap();
    assert_eq!(finalists.len(), FINALISTS);
    for f in finalists {
        let e = &f["envelope"];
        let col = |k: &str| -> Vec<f64> {
            e[k].as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        };
        let (t, lo, med, hi) = (col("t_s"), col("low"), col("median"), col("high"));
        assert!(t.len() >= 150, "{} trace points", t.len());
        assert!(t.windows(2).all(|w| w[1] > w[0]));
        for i in 0..t.len() {
            assert!(lo[i] <= med[i] && med[i] <= hi[i], "band at {}", t[i]);
        }
        assert!(hi.last().unwrap() > &0.0);
        assert!(f["budget"]["lines"].as_array().unwrap().len() == 6);
    }
    // The Markdown has the ranking table with one row per candidate.
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    let table_rows = md
        .lines()
        .filter(|l| l.starts_with("| ") && l[2..].starts_with(|c: char| c.is_ascii_digit()))
        .count();
    assert!(table_rows >= CANDIDATES, "{md}");
    for p in ["ADXL355", "BMI088", "ADXL1001"] {
        assert!(
            md.contains(&format!("accelsim parts show {p} --sources")),
            "{p}"
        );
        assert!(md.contains(&format!("### {p}")), "sources of {p}");
    }
    // The HTML needs no other file.
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert_eq!(html.matches("<img ").count(), 2 + 2 * FINALISTS);
    assert_eq!(
        html.matches("src=\"data:image/png;base64,").count(),
        2 + 2 * FINALISTS
    );
    assert!(!html.contains("href="));

    // The compare command it prints gives the same table, value for value.
    let cmds = r["commands"].as_array().unwrap();
    let compare = cmds[1]["command"].as_str().unwrap();
    let compare = compare.replace("--format markdown --plot ranking.png", "--format json");
    let words: Vec<&str> = compare.split_whitespace().skip(1).collect();
    let o = run_in(dir.path(), &words);
    assert!(o.status.success(), "{compare}: {}", text(&o.stderr));
    let table: serde_json::Value = serde_json::from_str(&text(&o.stdout)).unwrap();
    assert_eq!(table, r["table"], "{compare}");

    // Each finalist's simulate + allan commands give its Allan deviation.
    for (k, f) in finalists.iter().enumerate() {
        let c = cmds[2 + k]["command"].as_str().unwrap();
        let mut lines = c.lines();
        let sim: Vec<&str> = lines.next().unwrap().split_whitespace().skip(1).collect();
        let o = run_in(dir.path(), &sim);
        assert!(o.status.success(), "{c}: {}", text(&o.stderr));
        let mut allan: Vec<&str> = lines.next().unwrap().split_whitespace().skip(1).collect();
        allan.push("--json");
        let o = run_in(dir.path(), &allan);
        assert!(o.status.success(), "{c}: {}", text(&o.stderr));
        let a: serde_json::Value = serde_json::from_str(&text(&o.stdout)).unwrap();
        let (mine, theirs) = (&f["allan"]["columns"], &a["columns"]);
        assert_eq!(mine.as_array().unwrap().len(), 3);
        for (m, t) in mine
            .as_array()
            .unwrap()
            .iter()
            .zip(theirs.as_array().unwrap())
        {
            let pts = |v: &serde_json::Value| -> Vec<f64> {
                v["analysis"]["points"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|p| p["adev"].as_f64().unwrap())
                    .collect()
            };
            let (pm, pt) = (pts(m), pts(t));
            assert_eq!(pm.len(), pt.len());
            // The CSV holds the record in g with the shortest round-trip digits: the two
            // differ by the g ↔ m/s² conversions only (a few ulp).
            for (x, y) in pm.iter().zip(&pt) {
                assert!(((x - y) / y).abs() < 1e-9, "{c}: {x} vs {y}");
            }
        }
    }
}

#[test]
fn bad_requests_are_refused_naming_the_line_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let bad = REQUEST.replace("baro = true", "barometer = true");
    std::fs::write(dir.path().join("bad.toml"), bad).unwrap();
    let o = run_in(dir.path(), &["report", "bad.toml", "-o", "out"]);
    assert_eq!(o.status.code(), Some(2));
    let err = text(&o.stderr);
    assert!(
        err.contains("bad.toml:10:") && err.contains("unknown field `barometer`"),
        "{err}"
    );
    assert!(!dir.path().join("out").exists());
    let bad = REQUEST.replace("members = 6", "members = -1");
    std::fs::write(dir.path().join("bad.toml"), bad).unwrap();
    let o = run_in(dir.path(), &["report", "bad.toml", "-o", "out"]);
    let err = text(&o.stderr);
    assert!(
        err.contains("candidates.members") && err.contains("from 1 to 100000"),
        "{err}"
    );
    // An output that is a file, not a folder.
    std::fs::write(dir.path().join("req.toml"), REQUEST).unwrap();
    std::fs::write(dir.path().join("file"), "x").unwrap();
    let o = run_in(dir.path(), &["report", "req.toml", "-o", "file"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("not a folder"));
    // --dry-run: the plan and the commands, nothing simulated or written.
    let o = run_in(
        dir.path(),
        &["report", "req.toml", "-o", "out", "--dry-run"],
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    let s = text(&o.stdout);
    assert!(
        s.contains("dry run: nothing simulated")
            && s.contains("accelsim compare ADXL355 BMI088 ADXL1001"),
        "{s}"
    );
    assert!(!dir.path().join("out").exists());
}

/// The Chromium binary: $CHROMIUM, else `chromium` or `chromium-browser` on PATH.
fn chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .flat_map(|d| [d.join("chromium"), d.join("chromium-browser")])
        .find(|p| p.is_file())
}

/// Chromium headless on `page` with `extra` arguments (e.g. --dump-dom); its stdout.
fn headless(chrome: &Path, page: &Path, extra: &[&str]) -> String {
    let profile = tempfile::tempdir().unwrap();
    let url = format!("file://{}", page.canonicalize().unwrap().display());
    let o = Command::new(chrome)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--hide-scrollbars",
            "--virtual-time-budget=10000",
        ])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .args(extra)
        .arg(url)
        .output()
        .expect("chromium runs");
    assert!(o.status.success(), "chromium: {}", text(&o.stderr));
    text(&o.stdout)
}

/// The `k/n` the page's script wrote on <body> once loaded.
fn images_loaded(dom: &str) -> Option<(usize, usize)> {
    let at = dom.find("data-images-loaded=\"")? + "data-images-loaded=\"".len();
    let (k, rest) = dom[at..].split_once('/')?;
    let n = rest.split('"').next()?;
    Some((k.parse().ok()?, n.parse().ok()?))
}

#[test]
fn the_page_renders_in_a_headless_browser() {
    let Some(chrome) = chromium() else {
        // CI sets this so that a missing browser fails rather than skips.
        assert!(
            std::env::var_os("ACCELSIM_REQUIRE_CHROMIUM").is_none(),
            "ACCELSIM_REQUIRE_CHROMIUM is set but no chromium is on PATH (or in $CHROMIUM)"
        );
        eprintln!("skipped: no chromium on PATH (install it, e.g. `apt-get install -y chromium`, or set CHROMIUM)");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out = make_report(dir.path());
    let page = out.join("report.html");
    let dom = headless(&chrome, &page, &["--dump-dom"]);
    let images = 2 + 2 * FINALISTS;
    assert_eq!(
        images_loaded(&dom),
        Some((images, images)),
        "every image decoded"
    );
    assert!(dom.contains(&format!("[images {images}/{images}]</title>")));
    // The ranking table: one body row per candidate.
    let table = dom
        .split("<table id=\"table-ranking\">")
        .nth(1)
        .expect("ranking table");
    let body = table.split("<tbody>").nth(1).unwrap();
    let body = body.split("</tbody>").next().unwrap();
    assert_eq!(body.matches("<tr>").count(), CANDIDATES, "{body}");
    for p in ["ADXL355", "BMI088", "ADXL1001"] {
        assert!(body.contains(&format!("<td>{p}")), "{p}");
    }
    // The check can fail: a page with one image's data broken counts it as not loaded.
    let html = std::fs::read_to_string(&page).unwrap();
    let broken = html.replacen("base64,iVBOR", "base64,AAAAA", 1);
    let broken_page = out.join("broken.html");
    std::fs::write(&broken_page, broken).unwrap();
    let dom = headless(&chrome, &broken_page, &["--dump-dom"]);
    assert_eq!(images_loaded(&dom), Some((images - 1, images)));
    // A screenshot of the page (a PNG, for a reader to look at).
    let shot = out.join("page.png");
    headless(
        &chrome,
        &page,
        &[
            "--window-size=1200,3000",
            &format!("--screenshot={}", shot.display()),
        ],
    );
    let bytes = std::fs::read(&shot).expect("screenshot written");
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
}
