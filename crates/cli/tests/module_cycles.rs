//! No two top-level modules of a crate use each other: each crate's modules form layers
//! (docs/architecture.md). A `crate::m` path outside comments and unit tests is a use of `m`.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// Pairs that still use each other, with the reason they are kept.
const KEPT: &[(&str, &str, &str)] = &[];

/// Each top-level module of the crate at `src` with the top-level modules it names.
fn uses(src: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let mut out: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let mut stack = vec![src.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
                continue;
            }
            if path.extension().is_none_or(|e| e != "rs") {
                continue;
            }
            let rel = path.strip_prefix(src).unwrap();
            let top = rel.components().next().unwrap().as_os_str().to_string_lossy();
            let top = top.trim_end_matches(".rs").to_string();
            if top == "lib" || top == "main" {
                continue;
            }
            let text = std::fs::read_to_string(&path).unwrap();
            let code = text.split("#[cfg(test)]").next().unwrap();
            let named = out.entry(top.clone()).or_default();
            for line in code.lines().filter(|l| !l.trim_start().starts_with("//")) {
                for (i, _) in line.match_indices("crate::") {
                    let rest = &line[i + "crate::".len()..];
                    let m: String =
                        rest.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
                    if !m.is_empty() && m != top && !line[..i].ends_with('$') {
                        named.insert(m);
                    }
                }
            }
        }
    }
    out
}

#[test]
fn no_two_modules_of_a_crate_use_each_other() {
    let crates = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut found = Vec::new();
    for entry in std::fs::read_dir(&crates).unwrap() {
        let dir = entry.unwrap().path();
        let name = dir.file_name().unwrap().to_string_lossy().to_string();
        if !dir.join("src").is_dir() {
            continue;
        }
        let uses = uses(&dir.join("src"));
        for (a, named) in &uses {
            for b in named.iter().filter(|b| a < *b) {
                if uses.get(b).is_some_and(|n| n.contains(a)) {
                    found.push((name.clone(), format!("{a} <-> {b}")));
                }
            }
        }
    }
    let kept: Vec<(String, String)> =
        KEPT.iter().map(|(c, p, _)| (c.to_string(), p.to_string())).collect();
    let new: Vec<_> = found.iter().filter(|f| !kept.contains(f)).collect();
    assert!(new.is_empty(), "modules that use each other: {new:?}");
    let gone: Vec<_> = kept.iter().filter(|k| !found.contains(k)).collect();
    assert!(gone.is_empty(), "no longer a cycle, drop it from KEPT: {gone:?}");
}
