//! A long render meets a signal or a full disk: it keeps every finished frame whole (its PNG and,
//! with `--stats`, its record), says what it kept, exits with 130 (SIGINT), 143 (SIGTERM) or 1
//! (a file it cannot write), and `--resume` continues to the same frames an uninterrupted render
//! makes. Deterministic renders (`--rebuild sync --backend cpu`) so that PNGs compare byte for
//! byte; `HART_STALL_AT_FRAME` holds a render at a frame until the signal comes, and
//! `HART_FAIL_WRITE_AT_FRAME` fails a frame's PNG as a full disk does.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

const FRAMES: u32 = 6;

/// `hart render` of the cloth into `out` with its statistics: `FRAMES` frames at 64×40 on the
/// CPU unless `extra` says otherwise.
fn render_cmd(out: &Path, extra: &[&str]) -> Command {
    let given = |flag: &str| extra.contains(&flag);
    let mut defaults: Vec<String> = Vec::new();
    for (flag, value) in [("--frames", FRAMES.to_string()), ("--width", "64".into()), ("--height", "40".into())] {
        if !given(flag) {
            defaults.extend([flag.to_string(), value]);
        }
    }
    if !given("--backend") {
        defaults.extend(["--backend".into(), "cpu".into()]);
    }
    let mut c = Command::new(env!("CARGO_BIN_EXE_hart"));
    c.args(["render", "--scene", "cloth", "--rebuild", "sync"])
        .args(defaults)
        .arg("--out")
        .arg(out)
        .arg("--stats")
        .arg(out.join("stats.json"))
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    c
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

/// The frame numbers of the PNGs in `dir`, each decoded whole.
fn whole_pngs(dir: &Path) -> Vec<u32> {
    let mut frames: Vec<u32> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| {
            let name = e.unwrap().file_name().into_string().unwrap();
            let n = name.strip_prefix("frame_")?.strip_suffix(".png")?.parse().ok()?;
            image::open(dir.join(&name)).unwrap_or_else(|e| panic!("{name} is torn: {e}"));
            Some(n)
        })
        .collect();
    frames.sort_unstable();
    frames
}

/// The frames the statistics file records, in order.
fn recorded(dir: &Path) -> Vec<u32> {
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("stats.json")).unwrap()).unwrap();
    v["frames"].as_array().unwrap().iter().map(|f| f["frame"].as_u64().unwrap() as u32).collect()
}

/// An uninterrupted render's PNGs, the reference every resumed render must equal.
fn reference() -> PathBuf {
    static ONCE: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    ONCE.get_or_init(|| {
        let d = common::scratch("interrupt_reference");
        let o = render_cmd(&d, &[]).output().unwrap();
        assert!(o.status.success(), "{}", text(&o));
        d
    })
    .clone()
}

/// `--resume` finishes the render, and every frame's PNG equals the uninterrupted render's.
fn resume_equals_reference(out: &Path) {
    let o = render_cmd(out, &["--resume"]).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(whole_pngs(out), (0..FRAMES).collect::<Vec<_>>());
    assert_eq!(recorded(out), (0..FRAMES).collect::<Vec<_>>());
    let r = reference();
    for f in 0..FRAMES {
        let name = format!("frame_{f:04}.png");
        assert!(std::fs::read(out.join(&name)).unwrap() == std::fs::read(r.join(&name)).unwrap(), "{name} differs");
    }
}

/// Waits until the render has recorded `n` frames (its PNGs and statistics written).
fn wait_for_frames(child: &mut Child, out: &Path, n: usize) {
    let t0 = Instant::now();
    while std::fs::read_to_string(out.join("stats.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| v["frames"].as_array().map(Vec::len))
        .is_none_or(|k| k < n)
    {
        assert!(child.try_wait().unwrap().is_none(), "the render ended before frame {n}");
        assert!(t0.elapsed() < Duration::from_secs(120), "no frame {n} after 120 s");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// SIGINT and SIGTERM while the render stands at frame 3: the frame in flight is dropped, frames
/// 0-2 are kept with their records, the message says so, the exit code is 128 + the signal.
#[test]
fn a_signal_keeps_the_finished_frames_and_resume_continues() {
    for (sig, code) in [("-INT", 130), ("-TERM", 143)] {
        let out = common::scratch(&format!("interrupt{sig}"));
        let mut child = render_cmd(&out, &[]).env("HART_STALL_AT_FRAME", "3").spawn().unwrap();
        wait_for_frames(&mut child, &out, 3);
        common::kill(child.id(), sig);
        let o = child.wait_with_output().unwrap();
        let t = text(&o);
        assert_eq!(o.status.code(), Some(code), "{t}");
        let name = if code == 130 { "SIGINT" } else { "SIGTERM" };
        let want = format!("stopped by {name}: frames 0 to 2 are whole in {}", out.display());
        assert!(t.contains(&want) && t.contains("--resume continues"), "{t}");
        assert_eq!(whole_pngs(&out), [0, 1, 2]);
        assert_eq!(recorded(&out), [0, 1, 2]);
        resume_equals_reference(&out);
    }
}

/// A signal at a moment the test does not choose (on the GPU where there is one: its frame loop
/// holds the next frames staged): the frames kept are whole and exactly the ones recorded.
#[test]
fn a_signal_mid_frame_leaves_whole_frames_and_their_records() {
    let backend = if common::gpu().is_some() { "gpu" } else { "cpu" };
    let out = common::scratch("interrupt_mid_frame");
    let mut c = render_cmd(&out, &["--backend", backend, "--width", "320", "--height", "200", "--frames", "40"]);
    let mut child = c.spawn().unwrap();
    wait_for_frames(&mut child, &out, 2);
    common::kill(child.id(), "-TERM");
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(143), "{}", text(&o));
    let (pngs, records) = (whole_pngs(&out), recorded(&out));
    assert!(pngs.len() >= 2 && pngs.len() < 40, "{pngs:?}");
    assert_eq!(pngs, records);
}

/// A second SIGINT while the first waits for the frame in flight ends the render at once,
/// still without a torn file: every PNG decodes, and the statistics (if the frame in flight
/// finished its PNG but not its record) describe a prefix of them.
#[test]
fn a_second_sigint_ends_at_once_without_a_torn_file() {
    let out = common::scratch("interrupt_twice");
    // Frames of a second or so on two cores, so that both signals land inside one.
    let mut c = render_cmd(&out, &["--width", "1280", "--height", "800", "--frames", "20"]);
    let mut child = c.spawn().unwrap();
    wait_for_frames(&mut child, &out, 1);
    common::kill(child.id(), "-INT");
    std::thread::sleep(Duration::from_millis(20));
    common::kill(child.id(), "-INT");
    let o = child.wait_with_output().unwrap();
    let t = text(&o);
    assert_eq!(o.status.code(), Some(130), "{t}");
    assert!(!t.contains("stopped by"), "the second SIGINT did not end the render at once: {t}");
    let (pngs, records) = (whole_pngs(&out), recorded(&out));
    assert!(records.len() <= pngs.len() && pngs[..records.len()] == records[..], "{pngs:?} {records:?}");
}

/// A PNG that cannot be written (`HART_FAIL_WRITE_AT_FRAME`, the error a full disk gives): exit
/// code 1, the message names the file, frames 0-2 are kept with their records, `--resume`
/// continues.
#[test]
fn a_failed_write_stops_with_code_1_and_resume_continues() {
    let out = common::scratch("interrupt_write");
    let o = render_cmd(&out, &[]).env("HART_FAIL_WRITE_AT_FRAME", "3").output().unwrap();
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    let file = out.join("frame_0003.png");
    assert!(t.contains(&format!("cannot write {}: No space left on device", file.display())), "{t}");
    assert!(t.contains("frames 0 to 2 are whole") && !t.contains("panicked"), "{t}");
    assert_eq!(whole_pngs(&out), [0, 1, 2]);
    assert_eq!(recorded(&out), [0, 1, 2]);
    resume_equals_reference(&out);
}

/// A size-limited tmpfs, unmounted when dropped.
struct SmallDisk(PathBuf);

impl SmallDisk {
    fn mount(dir: &Path, bytes: u64) -> Option<SmallDisk> {
        let ok = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={bytes}"), "tmpfs"])
            .arg(dir)
            .status()
            .is_ok_and(|s| s.success());
        ok.then(|| SmallDisk(dir.to_path_buf()))
    }

    fn grow(&self, bytes: u64) {
        let ok = Command::new("mount").args(["-o", &format!("remount,size={bytes}")]).arg(&self.0).status().unwrap();
        assert!(ok.success(), "remount");
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

/// A real full disk: a 48 KiB tmpfs holds a few frames and their statistics, then the render
/// stops with code 1 naming the file (a PNG, or the statistics, whose frame's PNG is then
/// removed so that the two still agree); grown, `--resume` finishes. Needs root (mount); as
/// root under CI=true it must run.
#[test]
fn a_full_disk_stops_with_code_1_and_resume_continues_once_there_is_space() {
    let root = is_root();
    let dir = common::scratch("interrupt_disk");
    let Some(disk) = root.then(|| SmallDisk::mount(&dir, 48 * 1024)).flatten() else {
        assert!(!(root && std::env::var("CI").is_ok_and(|v| v == "true")), "CI=true, root, and no tmpfs mount");
        eprintln!("skipping the real full disk: not root, or mount refused (the fault switch test covers the rest)");
        return;
    };
    let out = dir.join("out");
    let o = render_cmd(&out, &["--frames", "40"]).output().unwrap();
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(t.contains("No space left on device") && t.contains(&format!("cannot write {}", out.display())), "{t}");
    let (pngs, records) = (whole_pngs(&out), recorded(&out));
    eprintln!("full after {} frames: {t}", pngs.len());
    assert!(!pngs.is_empty() && pngs.len() < 40, "{pngs:?}");
    assert_eq!(pngs, records);
    disk.grow(4 << 20);
    let o = render_cmd(&out, &["--frames", "40", "--resume"]).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(whole_pngs(&out), (0..40).collect::<Vec<_>>());
    assert_eq!(recorded(&out), (0..40).collect::<Vec<_>>());
    drop(disk);
}

fn is_root() -> bool {
    Command::new("id").arg("-u").output().is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "0")
}
