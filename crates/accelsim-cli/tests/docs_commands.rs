//! The documentation's commands run as written.
//!
//! Every ```` ```sh ```` block of `README.md` and `docs/*.md`, and every inline
//! `` `accelsim …` `` span of `docs/VALIDATION.md` (its checks), is extracted and run from a temporary
//! copy of the repository's shipped inputs (`examples/`, `scripts/`, the catalog and the
//! test fixtures), with the built binary as `accelsim` on `PATH` and
//! `cargo run --release -p accelsim-cli --` read as `accelsim`. Each must exit 0.
//!
//! A block the doc marks as long — the line `<!-- docs-test: dry-run -->` right before its
//! ```` ```sh ```` fence — holds `accelsim montecarlo` / `accelsim compare` commands that
//! cost minutes of CPU; they run with `--dry-run` appended (every argument and output path
//! checked, nothing simulated), so the test stays short.
//!
//! Placeholders stand for shipped files: `recording.csv` is
//! `examples/recordings/mpu6050-still-100hz-60s.csv`.
//!
//! Toolchain commands (`cargo test`, `cargo bench`, `cargo install`, `bash bench/…`,
//! `scripts/fuzz.sh`; also after leading `NAME=value` settings) are not run here (they
//! would build, benchmark or fuzz the workspace from inside its own test run); what they
//! name is checked instead: every `--test NAME`
//! and `--bench NAME` is a file of the named package, every `--path DIR` and script path
//! exists, every fuzz target named is a file of `fuzz/fuzz_targets/`. Python commands
//! (`pip install ./python`, `python3 examples/python/….py`) are not run either: the folder
//! must hold a `pyproject.toml`, the script must exist.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The repository root (two levels above this crate).
fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

/// Placeholder → shipped file, applied word by word.
const PLACEHOLDERS: &[(&str, &str)] = &[(
    "recording.csv",
    "examples/recordings/mpu6050-still-100hz-60s.csv",
)];

/// One documented command: where it is, and its text (continuations joined, comment cut).
#[derive(Debug)]
struct DocCommand {
    file: String,
    line: usize,
    text: String,
    /// In a block marked `<!-- docs-test: dry-run -->`: run with `--dry-run`.
    dry_run: bool,
}

/// The marker, on the line right before a ```` ```sh ```` fence, of a long block.
const DRY_RUN_MARKER: &str = "<!-- docs-test: dry-run -->";

/// Removes a trailing `# comment` (a `#` at the start or after whitespace).
fn strip_comment(line: &str) -> &str {
    let bytes = line.as_bytes();
    for (i, &b) in bytes.iter().enumerate() {
        if b == b'#' && (i == 0 || bytes[i - 1].is_ascii_whitespace()) {
            return line[..i].trim_end();
        }
    }
    line.trim_end()
}

/// The commands of the ```` ```sh ```` blocks of one Markdown text.
fn sh_blocks(file: &str, text: &str) -> Vec<DocCommand> {
    let mut out = Vec::new();
    let mut in_sh = false;
    let mut dry_run = false;
    let mut previous = "";
    let mut pending: Option<(usize, String)> = None;
    for (i, raw) in text.lines().enumerate() {
        let trimmed = raw.trim_start();
        if trimmed.starts_with("```") {
            in_sh = !in_sh && trimmed.trim_end() == "```sh";
            dry_run = in_sh && previous.trim() == DRY_RUN_MARKER;
            previous = raw;
            continue;
        }
        previous = raw;
        if !in_sh {
            continue;
        }
        let line = strip_comment(raw);
        let (start, mut acc) = pending.take().unwrap_or((i + 1, String::new()));
        if let Some(head) = line.strip_suffix('\\') {
            acc.push_str(head.trim());
            acc.push(' ');
            pending = Some((start, acc));
            continue;
        }
        acc.push_str(line.trim());
        let acc = acc.trim().to_string();
        if !acc.is_empty() {
            out.push(DocCommand {
                file: file.to_string(),
                line: start,
                text: acc,
                dry_run,
            });
        }
    }
    assert!(
        pending.is_none(),
        "{file}: a ```sh block ends inside a continued line"
    );
    out
}

/// The inline `` `accelsim …` `` spans of a text (VALIDATION.md's checks).
fn inline_checks(file: &str, text: &str) -> Vec<DocCommand> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        for (k, span) in line.split('`').enumerate() {
            if k % 2 == 1 && span.starts_with("accelsim ") {
                out.push(DocCommand {
                    file: file.to_string(),
                    line: i + 1,
                    text: span.to_string(),
                    dry_run: false,
                });
            }
        }
    }
    out
}

fn all_commands(root: &Path) -> Vec<DocCommand> {
    let mut files = vec![root.join("README.md")];
    let mut docs: Vec<PathBuf> = std::fs::read_dir(root.join("docs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    docs.sort();
    files.extend(docs);
    let mut out = Vec::new();
    for path in files {
        let name = path.strip_prefix(root).unwrap().display().to_string();
        let text = std::fs::read_to_string(&path).unwrap();
        out.extend(sh_blocks(&name, &text));
        if name.ends_with("VALIDATION.md") {
            out.extend(inline_checks(&name, &text));
        }
    }
    out
}

/// The command with `cargo run … --` read as `accelsim` and placeholders replaced.
fn rewrite(text: &str) -> String {
    let text = text.replace("cargo run --release -p accelsim-cli --", "accelsim");
    text.split(' ')
        .map(|w| {
            PLACEHOLDERS
                .iter()
                .find(|(p, _)| *p == w)
                .map_or(w, |(_, f)| *f)
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// Checks what a toolchain command names; `None` if `text` is not a toolchain command.
fn check_toolchain(root: &Path, cmd: &DocCommand) -> Option<Result<(), String>> {
    // Leading environment settings (`ROUNDS=5 bash bench/…`) belong to the command after.
    let words: Vec<&str> = cmd
        .text
        .split_whitespace()
        .skip_while(|w| {
            w.split_once('=').is_some_and(|(k, _)| {
                k.starts_with(|c: char| c.is_ascii_uppercase() || c == '_')
                    && k.chars()
                        .all(|c| c.is_ascii_uppercase() || c.is_ascii_digit() || c == '_')
            })
        })
        .collect();
    let is_cargo = words.first() == Some(&"cargo") && words.get(1) != Some(&"run");
    let is_bench =
        words.first() == Some(&"bash") && words.get(1).is_some_and(|w| w.starts_with("bench/"));
    if words.first() == Some(&"scripts/fuzz.sh") {
        return Some(check_fuzz(root, &words));
    }
    if let Some(r) = check_python(root, &words) {
        return Some(r);
    }
    if !is_cargo && !is_bench {
        return None;
    }
    let mut package = "accelsim";
    let mut problems = Vec::new();
    for pair in words.windows(2) {
        if pair[0] == "-p" {
            package = pair[1];
        }
    }
    let crate_dir = root.join("crates").join(package);
    if !crate_dir.is_dir() {
        problems.push(format!("no package {package}"));
    }
    for pair in words.windows(2) {
        let must_exist = match pair[0] {
            "--test" => Some(crate_dir.join("tests").join(format!("{}.rs", pair[1]))),
            "--bench" => Some(crate_dir.join("benches").join(format!("{}.rs", pair[1]))),
            "--path" => Some(root.join(pair[1])),
            "bash" => Some(root.join(pair[1])),
            _ => None,
        };
        if let Some(p) = must_exist {
            if !p.exists() {
                problems.push(format!(
                    "{} {}: {} does not exist",
                    pair[0],
                    pair[1],
                    p.display()
                ));
            }
        }
    }
    Some(if problems.is_empty() {
        Ok(())
    } else {
        Err(problems.join("; "))
    })
}

/// Checks a Python command (not run: it would build the extension or need matplotlib):
/// `pip install ./DIR` names a folder with a `pyproject.toml`, `python3 SCRIPT …` (or
/// `python`) an existing script. `None` if `words` is neither.
fn check_python(root: &Path, words: &[&str]) -> Option<Result<(), String>> {
    let paths: Vec<&str> = match words {
        ["pip" | "pip3", "install", rest @ ..] => rest
            .iter()
            .copied()
            .filter(|w| w.starts_with("./"))
            .collect(),
        ["python" | "python3", script, ..] if script.ends_with(".py") => vec![*script],
        _ => return None,
    };
    let missing: Vec<String> = paths
        .iter()
        .filter(|p| {
            let path = root.join(p);
            !(path.is_file() || path.join("pyproject.toml").is_file())
        })
        .map(|p| format!("{p}: no such script or Python package"))
        .collect();
    Some(if missing.is_empty() {
        Ok(())
    } else {
        Err(missing.join("; "))
    })
}

/// Checks `scripts/fuzz.sh [SECONDS] [TARGET…]`: the script exists, SECONDS is a whole
/// number, each TARGET is a file of `fuzz/fuzz_targets/`.
fn check_fuzz(root: &Path, words: &[&str]) -> Result<(), String> {
    let mut problems = Vec::new();
    if !root.join(words[0]).is_file() {
        problems.push(format!("{} does not exist", words[0]));
    }
    if let Some(secs) = words.get(1) {
        if secs.parse::<u64>().is_err() {
            problems.push(format!("{secs}: not a whole number of seconds"));
        }
    }
    for target in words.iter().skip(2) {
        let p = root.join("fuzz/fuzz_targets").join(format!("{target}.rs"));
        if !p.is_file() {
            problems.push(format!(
                "fuzz target {target}: {} does not exist",
                p.display()
            ));
        }
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(problems.join("; "))
    }
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), target).unwrap();
        }
    }
}

#[test]
fn extraction_reads_blocks_continuations_and_comments() {
    let md = "text\n```sh\naccelsim a \\\n   --b 1   # note\n\n# only a comment\naccelsim c\n```\n```text\naccelsim no\n```\n";
    let cmds = sh_blocks("x.md", md);
    let texts: Vec<&str> = cmds.iter().map(|c| c.text.as_str()).collect();
    assert_eq!(texts, ["accelsim a --b 1", "accelsim c"]);
    assert_eq!(cmds[0].line, 3);
    assert!(cmds.iter().all(|c| !c.dry_run));
    let marked =
        format!("a\n{DRY_RUN_MARKER}\n```sh\naccelsim compare x\n```\n```sh\naccelsim c\n```\n");
    let cmds = sh_blocks("y.md", &marked);
    assert_eq!(
        cmds.iter().map(|c| c.dry_run).collect::<Vec<_>>(),
        [true, false]
    );
    assert_eq!(
        rewrite("cargo run --release -p accelsim-cli -- allan recording.csv"),
        "accelsim allan examples/recordings/mpu6050-still-100hz-60s.csv"
    );
}

#[test]
fn fuzz_script_commands_are_checked_not_run() {
    let root = repo_root();
    let cmd = |text: &str| DocCommand {
        file: "x.md".into(),
        line: 1,
        text: text.into(),
        dry_run: false,
    };
    assert_eq!(
        check_toolchain(&root, &cmd("scripts/fuzz.sh 60 spec npy")),
        Some(Ok(()))
    );
    assert!(matches!(
        check_toolchain(&root, &cmd("scripts/fuzz.sh 60 no_such_target")),
        Some(Err(_))
    ));
    assert!(matches!(
        check_toolchain(&root, &cmd("scripts/fuzz.sh 1m")),
        Some(Err(_))
    ));
}

#[test]
fn python_commands_are_checked_not_run() {
    let root = repo_root();
    let cmd = |text: &str| DocCommand {
        file: "x.md".into(),
        line: 1,
        text: text.into(),
        dry_run: false,
    };
    assert_eq!(
        check_toolchain(&root, &cmd("pip install ./python")),
        Some(Ok(()))
    );
    assert_eq!(
        check_toolchain(&root, &cmd("python3 examples/python/fig4_and_allan.py")),
        Some(Ok(()))
    );
    assert!(matches!(
        check_toolchain(&root, &cmd("pip install ./no-such-package")),
        Some(Err(_))
    ));
    assert!(matches!(
        check_toolchain(&root, &cmd("python3 examples/python/missing.py")),
        Some(Err(_))
    ));
}

#[test]
fn every_documented_command_runs_as_written() {
    let root = repo_root();
    let commands = all_commands(&root);
    assert!(
        commands.len() >= 20,
        "only {} commands found in the docs",
        commands.len()
    );

    // A temporary copy of the inputs the commands read; outputs land there too.
    let work = tempfile::tempdir().unwrap();
    for dir in [
        "examples",
        "scripts",
        "crates/accelsim/catalog",
        "crates/accelsim/tests/fixtures",
    ] {
        copy_dir(&root.join(dir), &work.path().join(dir));
    }
    let bin_dir = tempfile::tempdir().unwrap();
    let exe = bin_dir.path().join("accelsim");
    #[cfg(unix)]
    std::os::unix::fs::symlink(env!("CARGO_BIN_EXE_accelsim"), &exe).unwrap();
    #[cfg(not(unix))]
    std::fs::copy(env!("CARGO_BIN_EXE_accelsim"), &exe).unwrap();
    let path = std::env::join_paths(std::iter::once(bin_dir.path().to_path_buf()).chain(
        std::env::split_paths(&std::env::var_os("PATH").unwrap_or_default()),
    ))
    .unwrap();

    let mut failures = Vec::new();
    let mut ran = 0;
    let mut checked = 0;
    for cmd in &commands {
        if let Some(check) = check_toolchain(&root, cmd) {
            checked += 1;
            if let Err(e) = check {
                failures.push(format!("{}:{}: `{}`: {e}", cmd.file, cmd.line, cmd.text));
            }
            continue;
        }
        let mut text = rewrite(&cmd.text);
        if cmd.dry_run {
            let w: Vec<&str> = text.split_whitespace().collect();
            if w.first() != Some(&"accelsim")
                || !matches!(w.get(1), Some(&"montecarlo") | Some(&"compare"))
            {
                failures.push(format!(
                    "{}:{}: `{}`: a block marked {DRY_RUN_MARKER} may hold only accelsim montecarlo / compare commands",
                    cmd.file, cmd.line, cmd.text
                ));
                continue;
            }
            text.push_str(" --dry-run");
        }
        let start = std::time::Instant::now();
        let out = Command::new("sh")
            .arg("-c")
            .arg(&text)
            .current_dir(work.path())
            .env("PATH", &path)
            .output()
            .unwrap();
        ran += 1;
        println!(
            "{:6.2} s  {}:{}: {text}",
            start.elapsed().as_secs_f64(),
            cmd.file,
            cmd.line
        );
        if !out.status.success() {
            failures.push(format!(
                "{}:{}: `{}` exited {:?}\n{}",
                cmd.file,
                cmd.line,
                text,
                out.status.code(),
                String::from_utf8_lossy(&out.stderr)
            ));
        }
    }
    println!("{ran} commands run, {checked} toolchain commands checked");
    assert!(ran >= 15, "only {ran} documented commands were run");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
