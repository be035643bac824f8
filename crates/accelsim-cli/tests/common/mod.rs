//! Helpers shared by the CLI's end-to-end tests: run the real executable in a folder,
//! insist on success or on a clean failure, read numbers out of its report.

#![allow(dead_code)] // each test binary uses its own subset

use std::fs;
use std::path::Path;
use std::process::{Command, Output};

/// The `accelsim` executable under test.
pub const BIN: &str = env!("CARGO_BIN_EXE_accelsim");

/// Runs `accelsim ARGS` in `dir`.
pub fn run_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {BIN}: {e}"))
}

/// Bytes as text (lossy).
pub fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Runs a command that must succeed without a panic; returns its stdout.
pub fn ok_in(dir: &Path, args: &[&str]) -> String {
    let o = run_in(dir, args);
    assert!(
        o.status.success(),
        "`accelsim {}` failed: {}",
        args.join(" "),
        text(&o.stderr)
    );
    assert!(!text(&o.stderr).contains("panicked"));
    text(&o.stdout)
}

/// Runs a command that must fail; returns stderr, after checking it did not panic and
/// that the directory holds nothing but `keep`.
pub fn fails_in(dir: &Path, args: &[&str], keep: &[&str]) -> String {
    let o = run_in(dir, args);
    let e = text(&o.stderr);
    assert!(
        !o.status.success(),
        "`accelsim {}` succeeded",
        args.join(" ")
    );
    assert!(!e.contains("panicked"), "panic: {e}");
    let mut left: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|d| d.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| !keep.contains(&n.as_str()))
        .collect();
    left.sort();
    assert!(left.is_empty(), "left behind: {left:?} (stderr: {e})");
    e
}

/// The number after `label` up to the next space or comma, e.g. the density after
/// "convention): ".
pub fn number_after(s: &str, label: &str) -> f64 {
    let at = s
        .find(label)
        .unwrap_or_else(|| panic!("`{label}` not in:\n{s}"))
        + label.len();
    s[at..]
        .split(|c: char| c.is_whitespace() || c == ',')
        .next()
        .unwrap()
        .parse()
        .unwrap_or_else(|e| panic!("after `{label}`: {e}"))
}
