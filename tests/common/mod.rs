//! Helpers shared by the integration tests.
#![allow(dead_code)]

use hart::gpu::GpuContext;

/// The GPU context for a GPU test. Without an adapter the test is skipped with a message —
/// except under `CI=true`, where a missing adapter fails it (tools/test.sh installs lavapipe).
pub fn gpu() -> Option<GpuContext> {
    match GpuContext::new() {
        Ok(ctx) => Some(ctx),
        Err(e) => {
            if std::env::var("CI").is_ok_and(|v| v == "true") {
                panic!("CI=true and no GPU adapter: {e}");
            }
            eprintln!("skipping GPU test: {e}");
            None
        }
    }
}
