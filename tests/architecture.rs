//! ARCHITECTURE.md stays true: every path it names exists, and every Rust
//! name it gives in backticks (a module, type, function or constant, alone
//! or as a path `a::b::C`) is defined in the workspace's code.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Every file and folder of the repository but the build's, the data's
/// and git's, as paths relative to the root with `/` separators.
fn tree(dir: &Path, rel: &str, out: &mut Vec<String>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let e = e.unwrap();
        let name = e.file_name().to_string_lossy().into_owned();
        if rel.is_empty() && matches!(name.as_str(), "target" | "data" | ".git") {
            continue;
        }
        let path = if rel.is_empty() {
            name.clone()
        } else {
            format!("{rel}/{name}")
        };
        if e.file_type().unwrap().is_dir() {
            out.push(format!("{path}/"));
            tree(&e.path(), &path, out);
        } else {
            out.push(path);
        }
    }
}

/// The spans in backticks of `text`, outside fenced code blocks.
fn spans(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut fenced = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if fenced {
            continue;
        }
        let parts: Vec<&str> = line.split('`').collect();
        out.extend(parts.iter().skip(1).step_by(2).map(|s| s.to_string()));
    }
    out
}

/// Every name the code defines (items, modules by file or `mod`), and the
/// packages' and binaries' names.
fn defined(files: &[String]) -> BTreeSet<String> {
    let item = |w: &str| {
        matches!(
            w,
            "fn" | "struct" | "enum" | "trait" | "const" | "static" | "type" | "mod"
        )
    };
    let mut names = BTreeSet::new();
    for f in files {
        let stem = f.trim_end_matches('/').rsplit('/').next().unwrap_or("");
        names.insert(stem.trim_end_matches(".rs").to_string());
        if f.ends_with(".rs") {
            let text = std::fs::read_to_string(root().join(f)).unwrap();
            let words: Vec<&str> = text
                .split(|c: char| !(c.is_alphanumeric() || c == '_'))
                .filter(|w| !w.is_empty())
                .collect();
            for w in words.windows(2) {
                if item(w[0]) {
                    names.insert(w[1].to_string());
                }
            }
        }
        if f.ends_with("Cargo.toml") {
            let text = std::fs::read_to_string(root().join(f)).unwrap();
            for l in text.lines() {
                if let Some(v) = l.trim().strip_prefix("name = ") {
                    names.insert(v.trim_matches('"').to_string());
                }
            }
        }
    }
    names
}

/// What ARCHITECTURE.md names that the repository does not have.
fn missing(text: &str) -> Vec<String> {
    let mut files = Vec::new();
    tree(&root(), "", &mut files);
    let names = defined(&files);
    let is_path = |s: &str| {
        s.contains('/')
            || [".rs", ".md", ".toml", ".sh", ".py", ".ipynb"]
                .iter()
                .any(|e| s.ends_with(e))
    };
    let is_name = |s: &str| {
        !s.is_empty()
            && s.split("::").all(|seg| {
                seg.chars()
                    .next()
                    .is_some_and(|c| c.is_alphabetic() || c == '_')
                    && seg.chars().all(|c| c.is_alphanumeric() || c == '_')
            })
    };
    let mut out = Vec::new();
    for s in spans(text) {
        if is_path(&s) {
            let want = s.trim_start_matches("./").trim_end_matches('/');
            let found = files
                .iter()
                .map(|f| f.trim_end_matches('/'))
                .any(|f| f == want || f.ends_with(&format!("/{want}")));
            if !found {
                out.push(format!("path `{s}`"));
            }
        } else if is_name(&s) {
            for seg in s
                .split("::")
                .filter(|seg| !matches!(*seg, "crate" | "super"))
            {
                if !names.contains(seg) {
                    out.push(format!("name `{seg}` (in `{s}`)"));
                }
            }
        }
    }
    out
}

#[test]
fn every_path_and_name_in_architecture_md_exists() {
    let text = std::fs::read_to_string(root().join("ARCHITECTURE.md")).unwrap();
    let gone = missing(&text);
    assert!(
        gone.is_empty(),
        "ARCHITECTURE.md names what is not there: {gone:?}"
    );
    // The check itself can fail.
    let made_up = missing("`crates/nowhere/lib.rs` and `store::NoSuchThing`");
    assert_eq!(made_up.len(), 2, "{made_up:?}");
}
