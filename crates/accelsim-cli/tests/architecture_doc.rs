//! docs/ARCHITECTURE.md's tree is the source tree: every `.rs` file of both crates'
//! `src/` stands in it under its folder, and it names no file that does not exist.
//! (`cmd_*.rs` in the tree stands for every subcommand file.)

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

/// The paths (relative to the repository) the tree block names: a root line
/// `crates/…/src/`, then entries under `├── ` / `└── ` whose depth is their column / 4.
fn documented(doc: &str) -> BTreeSet<String> {
    let block = doc
        .split("```text")
        .nth(1)
        .and_then(|b| b.split("```").next())
        .expect("a ```text block holding the tree");
    let mut out = BTreeSet::new();
    let mut stack: Vec<String> = Vec::new();
    for line in block.lines() {
        if line.starts_with("crates/") {
            let root = line.split_whitespace().next().unwrap().to_string();
            stack = vec![root.trim_end_matches('/').to_string()];
            continue;
        }
        let chars: Vec<char> = line.chars().collect();
        let Some(at) = chars.windows(4).position(|w| {
            (w[0] == '├' || w[0] == '└') && w[1] == '─' && w[2] == '─' && w[3] == ' '
        }) else {
            continue;
        };
        let depth = at / 4 + 1;
        let name: String = chars[at + 4..]
            .iter()
            .take_while(|c| !c.is_whitespace())
            .collect();
        if !(name.ends_with(".rs") || name.ends_with('/')) || stack.is_empty() {
            continue;
        }
        stack.truncate(depth);
        let path = format!("{}/{}", stack.join("/"), name.trim_end_matches('/'));
        if name.ends_with('/') {
            stack.push(name.trim_end_matches('/').to_string());
        } else {
            out.insert(path);
        }
    }
    out
}

/// Every `.rs` file under `dir`, relative to the repository root.
fn sources(root: &Path, dir: &str, into: &mut BTreeSet<String>) {
    for e in std::fs::read_dir(root.join(dir)).unwrap() {
        let e = e.unwrap();
        let rel = format!("{dir}/{}", e.file_name().to_string_lossy());
        if e.file_type().unwrap().is_dir() {
            sources(root, &rel, into);
        } else if rel.ends_with(".rs") {
            into.insert(rel);
        }
    }
}

#[test]
fn the_architecture_tree_is_the_source_tree() {
    let root = repo_root();
    let doc = std::fs::read_to_string(root.join("docs/ARCHITECTURE.md")).unwrap();
    let doc_paths = documented(&doc);
    let mut real = BTreeSet::new();
    sources(&root, "crates/accelsim/src", &mut real);
    sources(&root, "crates/accelsim-cli/src", &mut real);
    let covered = |p: &String| {
        doc_paths.contains(p)
            || (p.starts_with("crates/accelsim-cli/src/cmd_")
                && doc_paths.contains("crates/accelsim-cli/src/cmd_*.rs"))
            // A folder's mod.rs may stand as the folder itself.
            || p.strip_suffix("/mod.rs").is_some()
    };
    let missing: Vec<&String> = real.iter().filter(|p| !covered(p)).collect();
    assert!(
        missing.is_empty(),
        "not in docs/ARCHITECTURE.md's tree: {missing:?}"
    );
    let stale: Vec<&String> = doc_paths
        .iter()
        .filter(|p| !p.contains('*') && !real.contains(*p))
        .collect();
    assert!(
        stale.is_empty(),
        "docs/ARCHITECTURE.md names files that do not exist: {stale:?}"
    );
    assert!(doc_paths.len() > 30, "tree parsed too small: {doc_paths:?}");
}
