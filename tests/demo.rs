//! The demo window under Xvfb: it renders through the same scheduler and backend as
//! `hart render`, so its screenshot (without the overlay) is the headless render of the same
//! frame. Allowed difference: pixels where a hit moved by an ulp (≤ 0.1%, as between the
//! backends); with lavapipe there are none. With the overlay, the picture has the panel.

mod common;

use std::process::Command;

fn xvfb() -> bool {
    let ok = Command::new("xvfb-run").arg("--help").output().is_ok();
    if !ok {
        assert!(
            std::env::var("CI").map_or(true, |v| v != "true"),
            "CI=true and no xvfb-run (tools/test.sh installs it)"
        );
        eprintln!("skipping the demo test: no xvfb-run");
    }
    ok
}

fn run(args: &[&str], xvfb: bool) -> (i32, String) {
    let mut c = if xvfb {
        let mut c = Command::new("xvfb-run");
        c.args(["-a", env!("CARGO_BIN_EXE_hart")]);
        c
    } else {
        Command::new(env!("CARGO_BIN_EXE_hart"))
    };
    let out = c.args(args).output().expect("run hart");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).into())
}

#[test]
fn the_demo_screenshot_is_the_headless_render() {
    if !xvfb() {
        return;
    }
    let d = common::scratch("demo");
    let shot = d.join("s.png");
    let size = ["--width", "320", "--height", "200"];
    let mut a =
        vec!["demo", "--scene", "cloth", "--frames", "5", "--screenshot", shot.to_str().unwrap(), "--no-overlay"];
    a.extend(size);
    let (code, err) = run(&a, true);
    assert_eq!(code, 0, "{err}");
    let out = d.join("r");
    let mut a = vec!["render", "--scene", "cloth", "--frames", "5", "--out", out.to_str().unwrap()];
    a.extend(size);
    let (code, err) = run(&a, false);
    assert_eq!(code, 0, "{err}");
    let s = image::open(&shot).unwrap().to_rgb8();
    let r = image::open(out.join("frame_0004.png")).unwrap().to_rgb8();
    assert_eq!(s.dimensions(), r.dimensions());
    let differ = s.pixels().zip(r.pixels()).filter(|(a, b)| a != b).count();
    assert!(differ * 1000 <= (320 * 200) as usize, "{differ} pixels differ");

    // With the overlay: the panel covers part of the picture.
    let shot2 = d.join("o.png");
    let mut a = vec!["demo", "--scene", "cloth", "--frames", "5", "--screenshot", shot2.to_str().unwrap()];
    a.extend(size);
    let (code, err) = run(&a, true);
    assert_eq!(code, 0, "{err}");
    let o = image::open(&shot2).unwrap().to_rgb8();
    let changed = o.pixels().zip(r.pixels()).filter(|(a, b)| a != b).count();
    assert!(changed > 320 * 200 / 20, "the overlay is drawn: {changed} pixels changed");
}

#[test]
fn demo_arguments_are_checked() {
    let (code, err) = run(&["demo", "--screenshot", "x.png"], false);
    assert_eq!(code, 2, "{err}");
    let (code, err) = run(&["demo", "--scene", "nowhere", "--frames", "1"], false);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("nowhere"), "{err}");
}

/// A frame that fails to render (`HART_FAIL_ALLOCATION_AT_FRAME`: its GTU stage asks for a
/// buffer larger than the adapter allows) is shown in the window, in red over the last good frame
/// (the panel appears even with `--no-overlay`), instead of the window vanishing; the demo then
/// exits non-zero with the message on stderr too.
#[test]
fn the_demo_shows_a_failed_frame_in_its_window() {
    if !xvfb() {
        return;
    }
    let d = common::scratch("demo_error");
    let shot = d.join("e.png");
    let out = Command::new("xvfb-run")
        .args(["-a", env!("CARGO_BIN_EXE_hart"), "demo", "--scene", "cloth", "--frames", "5", "--no-overlay"])
        .args(["--width", "320", "--height", "200", "--screenshot", shot.to_str().unwrap()])
        .env("HART_FAIL_ALLOCATION_AT_FRAME", "2")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("frame 2: ") && err.contains("the GTU stage"), "{err}");
    let r = d.join("r");
    let (code, e) = run(
        &[
            "render",
            "--scene",
            "cloth",
            "--frames",
            "2",
            "--width",
            "320",
            "--height",
            "200",
            "--out",
            r.to_str().unwrap(),
        ],
        false,
    );
    assert_eq!(code, 0, "{e}");
    // Red text: pixels the panel changed whose red stands well above green and blue (the
    // antialiased glyphs over the grey panel; the picture's own red cloth is left out by
    // counting only changed pixels, and the panel's grey is not red).
    let s = image::open(&shot).unwrap().to_rgb8();
    let last_good = image::open(r.join("frame_0001.png")).unwrap().to_rgb8();
    let red =
        s.pixels().zip(last_good.pixels()).filter(|(p, q)| p != q && p[0] as i32 > p[1].max(p[2]) as i32 + 60).count();
    assert!(red > 300, "the error is drawn in red: {red} red pixels in the panel");
}

/// SIGTERM and SIGINT close the demo window as its close button does: exit code 143 / 130, a
/// line saying at which frame. The signal goes to `hart` itself (xvfb-run's child), as a
/// desktop session or a terminal sends it.
#[test]
fn a_signal_closes_the_demo_with_its_exit_code() {
    if !xvfb() {
        return;
    }
    for (sig, code, name) in [("-TERM", 143, "SIGTERM"), ("-INT", 130, "SIGINT")] {
        let child = Command::new("xvfb-run")
            .args(["-a", env!("CARGO_BIN_EXE_hart"), "demo", "--scene", "cloth", "--width", "160", "--height", "100"])
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let t0 = std::time::Instant::now();
        let hart = loop {
            let kids = std::fs::read_to_string(format!("/proc/{0}/task/{0}/children", child.id())).unwrap_or_default();
            let hart = kids
                .split_whitespace()
                .find(|pid| std::fs::read_to_string(format!("/proc/{pid}/comm")).is_ok_and(|c| c.trim() == "hart"));
            if let Some(pid) = hart {
                break pid.to_string();
            }
            assert!(t0.elapsed().as_secs() < 60, "no hart process under xvfb-run");
            std::thread::sleep(std::time::Duration::from_millis(50));
        };
        // A few frames in (or still opening the window: either way the demo stops).
        std::thread::sleep(std::time::Duration::from_secs(3));
        common::kill(hart.parse().unwrap(), sig);
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(code), "{err}");
        assert!(err.contains(&format!("hart demo: stopped by {name} at frame ")), "{err}");
    }
}
