//! The library's module graph is one-way: no module reaches, through its `crate::` and `super::`
//! paths, a module that reaches back to it. A module's own submodules and its ancestors do not
//! count (a `mod.rs` names its children, a child names its parent's items); every other pair
//! does, at every depth (`scene::ply` and `scene::obj` as well as `render` and `gpu`).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The module path of a source file under `src/`: `scene/ply.rs` is `scene::ply`, `gpu/mod.rs`
/// is `gpu`, `lib.rs` the crate root.
fn module_of(rel: &Path) -> Vec<String> {
    let mut parts: Vec<String> = rel.iter().map(|p| p.to_string_lossy().into_owned()).collect();
    let last = parts.pop().expect("a file");
    let stem = last.trim_end_matches(".rs");
    if stem != "mod" && stem != "lib" {
        parts.push(stem.to_string());
    }
    parts
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// Every `crate::…` and `super::…` path of a line, as segments.
fn paths(line: &str) -> Vec<(bool, Vec<String>)> {
    let mut out = Vec::new();
    for (kw, is_crate) in [("crate::", true), ("super::", false)] {
        let mut rest = line;
        while let Some(i) = rest.find(kw) {
            let before = rest[..i].chars().last();
            rest = &rest[i + kw.len()..];
            if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
                continue;
            }
            let segs: Vec<String> = rest
                .split("::")
                .map(|s| s.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect::<String>())
                .take_while(|s| !s.is_empty())
                .collect();
            out.push((is_crate, segs));
        }
    }
    out
}

#[test]
fn the_library_modules_import_one_way() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let modules: BTreeSet<Vec<String>> = files.iter().map(|f| module_of(f.strip_prefix(&src).unwrap())).collect();
    assert!(modules.len() > 40, "found only {} modules under src/", modules.len());
    // Edges, each with the first place that makes it.
    let mut edges: BTreeMap<Vec<String>, BTreeMap<Vec<String>, String>> = BTreeMap::new();
    for f in &files {
        let rel = f.strip_prefix(&src).unwrap();
        let me = module_of(rel);
        let is_mod_file = rel.file_name().is_some_and(|n| n == "mod.rs" || n == "lib.rs");
        for (n, line) in std::fs::read_to_string(f).unwrap().lines().enumerate() {
            let code = line.split("//").next().unwrap_or("");
            for (is_crate, segs) in paths(code) {
                let mut target = if is_crate {
                    Vec::new()
                } else if is_mod_file {
                    me[..me.len().saturating_sub(1)].to_vec()
                } else {
                    me[..me.len() - 1].to_vec()
                };
                target.extend(segs);
                // The longest prefix that is a module of the crate.
                let Some(to) = (1..=target.len()).rev().map(|k| target[..k].to_vec()).find(|m| modules.contains(m))
                else {
                    continue;
                };
                if to.starts_with(&me) || me.starts_with(&to) {
                    continue;
                }
                edges
                    .entry(me.clone())
                    .or_default()
                    .entry(to)
                    .or_insert_with(|| format!("{}:{}", rel.display(), n + 1));
            }
        }
    }
    let reaches = |from: &Vec<String>, to: &Vec<String>| -> bool {
        let mut seen = BTreeSet::new();
        let mut stack = vec![from.clone()];
        while let Some(m) = stack.pop() {
            if &m == to {
                return true;
            }
            if seen.insert(m.clone()) {
                stack.extend(edges.get(&m).into_iter().flat_map(|e| e.keys().cloned()));
            }
        }
        false
    };
    let mut cycles = Vec::new();
    for (a, tos) in &edges {
        for (b, at) in tos {
            if reaches(b, a) {
                cycles.push(format!("{} -> {} ({at}) and back", a.join("::"), b.join("::")));
            }
        }
    }
    assert!(cycles.is_empty(), "modules that import each other:\n{}", cycles.join("\n"));
    // The check sees the edges it must: render uses the golden model, gpu implements render's
    // backend.
    let has = |a: &[&str], b: &[&str]| {
        let key = |x: &[&str]| x.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        edges.get(&key(a)).is_some_and(|e| e.keys().any(|k| k.starts_with(&key(b))))
    };
    assert!(has(&["gpu", "wavefront"], &["render"]) && has(&["render", "cpu"], &["golden"]));
}
