//! The library's and the command line's module graphs are one-way: no module reaches, through
//! its `crate::` and `super::` paths, a module that reaches back to it. A module's own submodules and its ancestors do not
//! count (a `mod.rs` names its children, a child names its parent's items); every other pair
//! does, at every depth (`scene::ply` and `scene::obj` as well as `render` and `gpu`).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The module path of a source file under a crate's folder: `scene/ply.rs` is `scene::ply`,
/// `gpu/mod.rs` is `gpu`, `lib.rs` (or `main.rs`) the crate root.
fn module_of(rel: &Path) -> Vec<String> {
    let mut parts: Vec<String> = rel.iter().map(|p| p.to_string_lossy().into_owned()).collect();
    let last = parts.pop().expect("a file");
    let stem = last.trim_end_matches(".rs");
    if stem != "mod" && stem != "lib" && stem != "main" {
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

type Edges = BTreeMap<Vec<String>, BTreeMap<Vec<String>, String>>;

/// The module graph of the crate in `dir` (each edge with the first place that makes it), and
/// every edge that is part of a cycle.
fn graph(dir: &str, at_least: usize) -> (Edges, Vec<String>) {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join(dir);
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let modules: BTreeSet<Vec<String>> = files.iter().map(|f| module_of(f.strip_prefix(&src).unwrap())).collect();
    assert!(modules.len() >= at_least, "found only {} modules under {dir}/", modules.len());
    // Edges, each with the first place that makes it.
    let mut edges = Edges::new();
    for f in &files {
        let rel = f.strip_prefix(&src).unwrap();
        let me = module_of(rel);
        let is_mod_file = rel.file_name().is_some_and(|n| n == "mod.rs" || n == "lib.rs" || n == "main.rs");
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
    (edges, cycles)
}

/// Whether module `a` (or one of its submodules) names module `b` (or one of its submodules).
fn has(edges: &Edges, a: &[&str], b: &[&str]) -> bool {
    let key = |x: &[&str]| x.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    edges.get(&key(a)).is_some_and(|e| e.keys().any(|k| k.starts_with(&key(b))))
}

#[test]
fn the_library_modules_import_one_way() {
    let (edges, cycles) = graph("src", 40);
    assert!(cycles.is_empty(), "modules that import each other:\n{}", cycles.join("\n"));
    // The check sees the edges it must: render uses the golden model, gpu implements render's
    // backend.
    assert!(has(&edges, &["gpu", "wavefront"], &["render"]) && has(&edges, &["render", "cpu"], &["golden"]));
}

#[test]
fn the_command_line_modules_import_one_way() {
    let (edges, cycles) = graph("host", 20);
    assert!(cycles.is_empty(), "modules that import each other:\n{}", cycles.join("\n"));
    assert!(has(&edges, &["sweep"], &["sweep_run"]) && has(&edges, &["sweep_run"], &["sweep_files"]));
}
