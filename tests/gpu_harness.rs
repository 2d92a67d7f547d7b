//! The shader-test harness on the chosen adapter (lavapipe in CI): a smoke kernel against its
//! Rust twin, and the loop-cap canary of DESIGN §7.

mod common;

use hart::gpu::{canary, shaders, Binding, Kernel};

#[test]
fn smoke_kernel_matches_its_twin() {
    let Some(ctx) = common::gpu() else { return };
    let n = 10_000usize;
    let mut rng = hart::scene::rng::Rng::new(42);
    let x: Vec<f32> = (0..n).map(|_| rng.range(-1e3, 1e3)).collect();
    let k = Kernel::new(&ctx, "smoke", shaders::SMOKE, "main", &[]).unwrap();
    let out = k
        .run(
            &ctx,
            &[
                Binding::Read(bytemuck::cast_slice(&x)),
                Binding::ReadWrite(bytemuck::cast_slice(&vec![0f32; n])),
                Binding::ReadWrite(bytemuck::cast_slice(&vec![0u32; n])),
            ],
            [(n as u32).div_ceil(64), 1, 1],
        )
        .unwrap();
    let y: &[f32] = bytemuck::cast_slice(&out[0]);
    let kk: &[u32] = bytemuck::cast_slice(&out[1]);
    for i in 0..n {
        assert_eq!(y[i].to_bits(), (x[i] * x[i]).to_bits(), "y[{i}]");
        let i32_ = i as u32;
        assert_eq!(kk[i], i32_.wrapping_mul(2_654_435_761) ^ (i32_ >> 3), "k[{i}]");
    }
}

#[test]
fn invalid_wgsl_is_an_error_not_a_panic() {
    let Some(ctx) = common::gpu() else { return };
    let err = Kernel::new(&ctx, "broken", "@compute @workgroup_size(1) fn main() { let x: u32 = 1.5; }", "main", &[])
        .err()
        .expect("must not compile");
    assert!(err.to_string().contains("broken"), "{err}");
}

#[test]
fn canary_passes_a_loop_within_the_budget() {
    let Some(ctx) = common::gpu() else { return };
    let rep = canary::run(&ctx, canary::DEFAULT_BUDGET, 256).unwrap();
    assert!(!rep.truncated(), "{rep:?}");
    assert_eq!((rep.min_count, rep.max_count), (canary::DEFAULT_BUDGET, canary::DEFAULT_BUDGET));
}

/// On llvmpipe a 70,000-iteration loop is cut at 65,535 and the canary must say so; on an
/// adapter without the cap the same loop must run to the end and match the twin.
#[test]
fn canary_detects_the_llvmpipe_loop_cap() {
    let Some(ctx) = common::gpu() else { return };
    let rep = canary::run(&ctx, 70_000, 128).unwrap();
    if ctx.summary.is_llvmpipe() {
        assert!(rep.truncated(), "llvmpipe ran 70,000 iterations uncut? {rep:?}");
        assert_eq!(rep.wrong, rep.invocations);
        assert_eq!(rep.max_count, canary::LOOP_CAP, "{rep:?}");
        assert_eq!(canary::probe(&ctx).unwrap(), Some(canary::LOOP_CAP));
    } else {
        assert!(!rep.truncated(), "{rep:?}");
    }
}

#[test]
fn budget_check_rejects_counts_at_the_cap() {
    assert!(canary::check_budget("k", 1000, canary::DEFAULT_BUDGET).is_ok());
    assert!(canary::check_budget("k", canary::DEFAULT_BUDGET + 1, canary::DEFAULT_BUDGET).is_err());
    assert!(canary::check_budget("k", canary::LOOP_CAP, u32::MAX).is_err());
}
