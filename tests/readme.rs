//! The README's commands as a user runs them: every line of its `sh` blocks, in order, in one
//! scratch folder (beside links to the repository's `tests/`, `examples/`, `hw/` and `scenes/`,
//! so that relative paths resolve as in a clone and outputs land in the folder), at small sizes:
//! `--width 64 --height 40` where a command renders, at most 2 frames, one repeat. Each must
//! exit with 0 and leave what it says it writes. The few lines not run here name the test that
//! runs them instead; a new line of another kind fails the test until it is placed.

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;

/// Splits a shell line into words: single and double quotes group, an unquoted `#` starts a
/// comment. Enough for the README's lines, which use no other shell syntax.
fn words(line: &str) -> Vec<String> {
    let (mut out, mut cur, mut quote, mut any) = (Vec::new(), String::new(), None, false);
    for c in line.chars() {
        match (quote, c) {
            (Some(q), c) if c == q => quote = None,
            (Some(_), c) => cur.push(c),
            (None, '\'' | '"') => {
                quote = Some(c);
                any = true;
            }
            (None, '#') if cur.is_empty() => break,
            (None, c) if c.is_whitespace() => {
                if any || !cur.is_empty() {
                    out.push(std::mem::take(&mut cur));
                }
                any = false;
            }
            (None, c) => cur.push(c),
        }
    }
    if any || !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// The lines of the README's `sh` blocks, in order.
fn readme_lines() -> Vec<String> {
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    let mut lines = Vec::new();
    let mut in_sh = false;
    for l in text.lines() {
        if l.starts_with("```") {
            in_sh = !in_sh && l.trim() == "```sh";
            continue;
        }
        if in_sh && !l.trim().is_empty() {
            lines.push(l.trim().to_string());
        }
    }
    lines
}

/// A command's words with the sizes made small: resolution 64×40 where it has one (added to
/// `render`, `tables --table 4|6|7|9`, `bench` and `demo` when absent), at most 2 frames, one
/// repeat.
fn small(args: &[String]) -> Vec<String> {
    let mut out = Vec::new();
    let mut i = 0;
    let (mut width, mut frames) = (false, false);
    while i < args.len() {
        let a = &args[i];
        let value = args.get(i + 1);
        match (a.as_str(), value) {
            ("--width", Some(_)) => {
                out.extend(["--width".into(), "64".into()]);
                width = true;
                i += 2;
            }
            ("--height", Some(_)) => {
                out.extend(["--height".into(), "40".into()]);
                i += 2;
            }
            ("--frames", Some(v)) => {
                let n: u32 = v.parse().unwrap_or_else(|_| panic!("--frames {v}: the walk shrinks counts only"));
                out.extend(["--frames".into(), n.min(2).to_string()]);
                frames = true;
                i += 2;
            }
            ("--repeat", Some(_)) => {
                out.extend(["--repeat".into(), "1".into()]);
                i += 2;
            }
            _ => {
                out.push(a.clone());
                i += 1;
            }
        }
    }
    let sub = out.first().cloned();
    let sub = sub.as_deref();
    let table_with_size =
        sub == Some("tables") && out.windows(2).any(|w| w[0] == "--table" && w[1] != "1" && w[1] != "8");
    if !width && (matches!(sub, Some("render" | "bench" | "demo")) || table_with_size) {
        out.extend(["--width", "64", "--height", "40"].map(String::from));
    }
    if !frames && matches!(sub, Some("render" | "bench")) {
        out.extend(["--frames", "2"].map(String::from));
    }
    if sub == Some("bench") && out.iter().any(|a| a == "--trace") {
        // `--trace` takes no frame count.
        let at = out.iter().position(|a| a == "--frames").unwrap();
        out.drain(at..at + 2);
    }
    if sub == Some("bench") && out.iter().any(|a| a == "--fps") {
        // `--fps` times frames after its 3 untimed ones: its least count, and one repeat.
        let at = out.iter().position(|a| a == "--frames").unwrap();
        out[at + 1] = "5".into();
        if !out.iter().any(|a| a == "--repeat") {
            out.extend(["--repeat", "1"].map(String::from));
        }
    }
    out
}

/// Where a render command writes its frames, and how many it makes.
fn render_output(args: &[String], dir: &Path) -> Option<(PathBuf, usize)> {
    if args.first().map(String::as_str) != Some("render") {
        return None;
    }
    let get = |flag: &str| args.windows(2).find(|w| w[0] == flag).map(|w| w[1].clone());
    let frames = get("--frames").map_or(16, |f| f.parse().unwrap());
    Some((dir.join(get("--out").unwrap_or_else(|| "out".into())), frames))
}

fn example_binary(name: &str) -> PathBuf {
    let deps = std::env::current_exe().unwrap().parent().unwrap().to_path_buf();
    deps.parent().unwrap().join("examples").join(format!("{name}{}", std::env::consts::EXE_SUFFIX))
}

fn have_xvfb() -> bool {
    let ok = Command::new("xvfb-run").arg("--help").output().is_ok();
    assert!(ok || std::env::var("CI").as_deref() != Ok("true"), "CI=true and no xvfb-run (tools/test.sh installs it)");
    ok
}

#[test]
fn the_readmes_commands_work_as_written() {
    let dir = common::scratch("readme_walk");
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    for d in ["tests", "examples", "hw", "scenes"] {
        std::os::unix::fs::symlink(repo.join(d), dir.join(d)).unwrap();
    }
    let hart = PathBuf::from(env!("CARGO_BIN_EXE_hart"));
    let mut ran = 0;
    for line in readme_lines() {
        let w = words(&line);
        let (program, args, xvfb): (PathBuf, Vec<String>, bool) =
            match w.iter().map(String::as_str).collect::<Vec<_>>()[..] {
                // The test suite itself, and the Slurm lines, which tools/slurm_test.sh submits to a
                // one-node cluster.
                ["tools/test.sh", ..] | ["sbatch", ..] => {
                    eprintln!("not run here: {line}");
                    continue;
                }
                ["cargo", "run", "--release", "--", ..] => (hart.clone(), small(&w[4..]), false),
                ["xvfb-run", "-a", "cargo", "run", "--release", "--", ..] => (hart.clone(), small(&w[6..]), true),
                ["cargo", "run", "--release", "--example", name, "--", ..] => {
                    (example_binary(name), w[6..].to_vec(), false)
                }
                ["hart", ..] => (hart.clone(), small(&w[1..]), false),
                _ => panic!("README line of an unknown kind: {line}"),
            };
        if args.iter().any(|a| a == "gpu") && common::gpu().is_none() {
            eprintln!("skipping (no adapter): {line}");
            continue;
        }
        if xvfb && !have_xvfb() {
            eprintln!("skipping (no xvfb-run): {line}");
            continue;
        }
        let mut c = if xvfb {
            let mut c = Command::new("xvfb-run");
            c.arg("-a").arg(&program);
            c
        } else {
            Command::new(&program)
        };
        c.args(&args).current_dir(&dir).env("XDG_RUNTIME_DIR", std::env::temp_dir());
        eprintln!("$ {} {}", program.file_name().unwrap().to_string_lossy(), args.join(" "));
        let out = c.output().unwrap_or_else(|e| panic!("{line}: {e}"));
        assert!(
            out.status.success(),
            "{line}\n(run as {args:?}) exited with {:?}:\n{}",
            out.status.code(),
            String::from_utf8_lossy(&out.stderr)
        );
        if let Some((out_dir, frames)) = render_output(&args, &dir) {
            let pngs = std::fs::read_dir(&out_dir)
                .unwrap_or_else(|e| panic!("{line}: {}: {e}", out_dir.display()))
                .filter(|e| e.as_ref().unwrap().path().extension().is_some_and(|x| x == "png"))
                .count();
            assert_eq!(pngs, frames, "{line}: PNGs in {}", out_dir.display());
        }
        for w in args.windows(2) {
            if w[0] == "--screenshot" || w[0] == "--chart" {
                assert!(dir.join(&w[1]).is_file(), "{line}: no {}", w[1]);
            }
        }
        ran += 1;
    }
    // The README's first command, the sweep's three, the tables', the bench's, the demo's, the
    // example's: a README that lost its blocks would pass an empty walk.
    assert!(ran >= 13, "only {ran} README commands ran");
    assert!(dir.join("sweep/merged.csv").is_file() && dir.join("bench/bench.csv").is_file());
    assert!(dir.join("bench/fps.json").is_file() && dir.join("bench/fps.png").is_file());
}

#[test]
fn the_walk_reads_shell_words_and_shrinks_sizes() {
    assert_eq!(
        words("hart render --scene 'tests/data/ply/a_*.ply' --out r   # a comment"),
        ["hart", "render", "--scene", "tests/data/ply/a_*.ply", "--out", "r"]
    );
    let s = |l: &str| small(&words(l)).join(" ");
    assert_eq!(s("render"), "render --width 64 --height 40 --frames 2");
    assert_eq!(
        s("render --frames 30 --width 320 --height 200 --out f"),
        "render --frames 2 --width 64 --height 40 --out f"
    );
    assert_eq!(s("tables --table 1 --scene cloth"), "tables --table 1 --scene cloth");
    assert_eq!(s("tables --table 9 --chart f.png"), "tables --table 9 --chart f.png --width 64 --height 40");
    assert_eq!(s("bench --trace --scene cloth"), "bench --trace --scene cloth --width 64 --height 40");
    assert_eq!(
        s("bench --fps --scene cloth --frames 16"),
        "bench --fps --scene cloth --frames 5 --width 64 --height 40 --repeat 1"
    );
}
