//! The layers ARCHITECTURE.md draws, checked in the sources: each module of `src/` imports
//! only from modules above it in the list, so nothing imports upwards and there are no
//! cycles between modules; within a module, no two files import each other.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The library's modules, top layer first; modules on one line are one layer.
const LAYERS: &[&[&str]] = &[
    &[
        "flight", "world", "files", "seed", "threads", "errors", "cpu", "memory",
    ],
    &["failure", "pilot"],
    &["observation"],
    &["camera", "features"],
    &["nets"],
    &["policy"],
    &["episode"],
    &["record"],
    &["runner"],
    &["eval"],
    &["dagger"],
    &["experiment", "bench"],
    &["inspect"],
    &["mcap", "refly"],
    &["app"],
];

fn layer_of(module: &str) -> Option<usize> {
    LAYERS.iter().position(|l| l.contains(&module))
}

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("src/ is readable") {
        let path = entry.expect("a directory entry").path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The crate modules a file names (`crate::x`, `rivernav::x`), outside comments.
fn imported(text: &str, root: &str) -> BTreeSet<String> {
    let mut found = BTreeSet::new();
    for line in text.lines() {
        let code = line.split("//").next().unwrap_or("");
        for (i, _) in code.match_indices(&format!("{root}::")) {
            let before = code[..i].chars().next_back();
            if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
                continue;
            }
            let rest = &code[i + root.len() + 2..];
            let name: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            if !name.is_empty() {
                found.insert(name);
            }
        }
    }
    found
}

#[test]
fn every_module_imports_only_from_the_layers_above_it() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    let mut wrong = Vec::new();
    for file in &files {
        let rel = file.strip_prefix(&src).expect("under src/");
        let top = rel
            .components()
            .next()
            .and_then(|c| c.as_os_str().to_str())
            .map(|s| s.trim_end_matches(".rs").to_string())
            .unwrap_or_default();
        if ["lib", "main", "cli"].contains(&top.as_str()) {
            continue;
        }
        let Some(own) = layer_of(&top) else {
            wrong.push(format!("{}: module '{top}' is in no layer", rel.display()));
            continue;
        };
        let text = std::fs::read_to_string(file).expect("a source file");
        for name in imported(&text, "crate") {
            if name == top || name == "VERSION" {
                continue;
            }
            match layer_of(&name) {
                Some(l) if l < own => {}
                _ => wrong.push(format!("{}: imports crate::{name}", rel.display())),
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "imports against the layers:\n{}",
        wrong.join("\n")
    );
}

#[test]
fn no_two_files_of_a_module_import_each_other() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    // For each folder, which sibling files each file names with `super::`.
    let mut uses: BTreeMap<PathBuf, BTreeSet<String>> = BTreeMap::new();
    for file in &files {
        let text = std::fs::read_to_string(file).expect("a source file");
        uses.insert(file.clone(), imported(&text, "super"));
    }
    let mut cycles = Vec::new();
    for (file, names) in &uses {
        let stem = file.file_stem().and_then(|s| s.to_str()).unwrap_or("");
        for name in names {
            let sibling = file.with_file_name(format!("{name}.rs"));
            if let Some(back) = uses.get(&sibling)
                && back.contains(stem)
                && stem != "mod"
            {
                cycles.push(format!("{} <-> {}", file.display(), sibling.display()));
            }
        }
    }
    assert!(
        cycles.is_empty(),
        "files importing each other:\n{}",
        cycles.join("\n")
    );
}

#[test]
fn no_source_file_reads_the_source_tree_at_run_time() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    let tied: Vec<String> = files
        .iter()
        .filter(|f| {
            std::fs::read_to_string(f)
                .expect("a source file")
                .contains(concat!("CARGO_", "MANIFEST_DIR"))
        })
        .map(|f| f.display().to_string())
        .collect();
    assert!(
        tied.is_empty(),
        "an installed binary must not need its source tree, but these name it: {tied:?}"
    );
}
