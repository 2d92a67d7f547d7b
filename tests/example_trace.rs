//! `examples/trace.rs`, the library example, as a user runs it: on the golden model and, where
//! an adapter exists, on the GPU, with the same hits and steps (it prints the same lines but
//! the first).

use std::process::Command;

mod common;

/// The example's binary, which `cargo test` builds beside the test binaries.
fn example() -> std::path::PathBuf {
    let deps = std::env::current_exe().unwrap().parent().unwrap().to_path_buf();
    deps.parent().unwrap().join("examples").join(format!("trace{}", std::env::consts::EXE_SUFFIX))
}

fn run(backend: &str) -> Vec<String> {
    let fox = common::data("gltf/Fox.glb");
    let out = Command::new(example()).args([fox.to_str().unwrap(), backend]).output().expect("run examples/trace");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).lines().map(String::from).collect()
}

#[test]
fn the_trace_example_runs_on_both_backends() {
    let cpu = run("cpu");
    assert_eq!(cpu.len(), 3, "{cpu:?}");
    assert!(cpu[0].contains("576 triangles, 2560 rays on the golden model"), "{cpu:?}");
    assert!(cpu[1].contains(" hits; ") && cpu[2].starts_with("centre ray: "), "{cpu:?}");
    if let Some(ctx) = common::gpu() {
        let gpu = run("gpu");
        assert!(gpu[0].contains(&ctx.summary.name), "{gpu:?}");
        if common::exact(&ctx) {
            assert_eq!(gpu[1..], cpu[1..], "the GPU's hits and steps against the golden model's");
        }
    }
}
