//! `montecarlo` / `compare` `--shard I/N` and `accelsim merge` through the real binary:
//! n shards, run in any order, merge to the run made in one go, byte for byte.

use std::path::Path;
use std::process::{Command, Output};

fn run_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_accelsim"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("binary runs")
}

fn ok(dir: &Path, args: &[&str]) -> String {
    let o = run_in(dir, args);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).unwrap()
}

/// The JSON statistics without the one figure that is not reproducible (wall-clock time).
fn without_elapsed(json: &str) -> String {
    json.lines()
        .filter(|l| !l.trim_start().starts_with("\"elapsed_s\""))
        .collect::<Vec<_>>()
        .join("\n")
}

/// Shards in reverse order, so the merge's order is not the run order.
fn shard_files(dir: &Path, common: &[&str], n: usize) -> Vec<String> {
    (1..=n)
        .rev()
        .map(|i| {
            let file = format!("shard-{i}-of-{n}.csv");
            let shard = format!("{i}/{n}");
            ok(dir, &[common, &["--shard", &shard, "-o", &file]].concat());
            file
        })
        .collect()
}

#[test]
fn montecarlo_shards_merge_to_the_whole_run() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // 20 members over 7 shards: shards of 2 and 3 members.
    let common = [
        "montecarlo",
        "ADXL335",
        "-n",
        "20",
        "--duration",
        "2s",
        "--seed",
        "5",
    ];
    let whole = ok(d, &[&common[..], &["--json", "-o", "whole.csv"]].concat());
    for n in [1, 3, 7] {
        let files = shard_files(d, &common, n);
        let merged_csv = format!("merged-{n}.csv");
        let mut args = vec!["merge", "--json", "-o", &merged_csv];
        args.extend(files.iter().map(String::as_str));
        let merged = ok(d, &args);
        assert_eq!(
            std::fs::read(d.join("whole.csv")).unwrap(),
            std::fs::read(d.join(&merged_csv)).unwrap(),
            "members of {n} shards"
        );
        assert_eq!(
            without_elapsed(&whole),
            without_elapsed(&merged),
            "{n} shards"
        );
    }
}

#[test]
fn compare_shards_merge_to_the_whole_ranking() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let common = [
        "compare",
        "ADXL355",
        "ADXL345",
        "--tilt",
        "0.5deg",
        "--velocity-drift",
        "1m/s",
        "-n",
        "9",
        "--duration",
        "1s",
    ];
    let whole = ok(d, &[&common[..], &["--format", "json"]].concat());
    for n in [1, 3, 7] {
        let files = shard_files(d, &common, n);
        let mut args = vec!["merge", "--format", "json"];
        args.extend(files.iter().map(String::as_str));
        assert_eq!(whole, ok(d, &args), "{n} shards");
    }
}

#[test]
fn merge_refuses_shards_of_other_runs_and_bad_files() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let base = ["montecarlo", "ADXL335", "-n", "6", "--duration", "1s"];
    ok(d, &[&base[..], &["--shard", "1/2", "-o", "a.csv"]].concat());
    ok(
        d,
        &[&base[..], &["--seed", "2", "--shard", "2/2", "-o", "b.csv"]].concat(),
    );
    ok(
        d,
        &[
            &base[..],
            &["--orientation", "0,90,0", "--shard", "2/2", "-o", "c.csv"],
        ]
        .concat(),
    );
    let err = |args: &[&str]| {
        let o = run_in(d, args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    assert!(err(&["merge", "a.csv", "b.csv"])
        .contains("a.csv and b.csv are not shards of one run: the seed differs"));
    assert!(err(&["merge", "a.csv", "c.csv"]).contains("an option (orientation"));
    assert!(err(&["merge", "a.csv"]).contains("shards missing: 2/2"));
    assert!(err(&["merge", "a.csv", "a.csv"]).contains("shard 1/2 given twice"));
    let text = std::fs::read_to_string(d.join("a.csv")).unwrap();
    std::fs::write(
        d.join("bad.csv"),
        text.replace("# members: 6", "# members: six"),
    )
    .unwrap();
    let e = err(&["merge", "bad.csv"]);
    assert!(
        e.contains("bad.csv:4: members: `six` is not a whole number"),
        "{e}"
    );
    // A shard needs its file, and plots come from the merged run.
    assert!(err(&[&base[..], &["--shard", "1/2"]].concat()).contains("give -o FILE.csv"));
    assert!(err(&[&base[..], &["--shard", "3/2", "-o", "x.csv"]].concat()).contains("1 ≤ I ≤ N"));
    assert!(!d.join("x.csv").exists());
}
