//! The loop-cap canary (DESIGN §7). llvmpipe silently ends every loop after 65,535 iterations
//! per invocation; a kernel cut short computes a wrong answer without an error. The canary
//! kernel runs a loop of a known length whose every iteration changes a hash, and the host
//! compares both the iteration count and the hash with this twin: a capped loop shows up as a
//! short count and a wrong hash. Kernels with loops bound their work per dispatch by an
//! iteration budget below [`LOOP_CAP`] and report their largest iteration count, which
//! [`check_budget`] checks.

use super::GpuError;
#[cfg(not(target_arch = "wasm32"))]
use super::{shaders, Binding, GpuContext, Kernel};

/// The number of iterations after which llvmpipe ends a loop.
pub const LOOP_CAP: u32 = 65_535;

/// Invocations per SIMD batch on llvmpipe (its 256-bit vectors of 32-bit lanes): the cap counts
/// the passes of a batch, not of one invocation.
pub const BATCH_LANES: u32 = 8;

/// The per-invocation iteration budget kernels use by default: well below the cap.
pub const DEFAULT_BUDGET: u32 = 32_768;

/// The Rust twin of the canary's loop body: a linear congruential step per iteration.
pub fn twin_hash(seed: u32, iterations: u32) -> u32 {
    let mut h = seed;
    for _ in 0..iterations {
        h = h.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
    }
    h
}

/// The outcome of one canary dispatch.
#[derive(Clone, Debug, PartialEq)]
pub struct CanaryReport {
    pub expected: u32,
    /// Smallest and largest iteration count any invocation reported.
    pub min_count: u32,
    pub max_count: u32,
    /// Invocations whose count or hash differs from the twin.
    pub wrong: usize,
    pub invocations: usize,
}

impl CanaryReport {
    /// True when some invocation's loop was cut short (or otherwise went wrong).
    pub fn truncated(&self) -> bool {
        self.wrong > 0
    }
}

crate::wgsl_struct! {
    /// `CanaryParams` of canary.wgsl.
    #[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
    pub struct CanaryParams {
        pub iterations: u32,
        pub seed: u32,
    }
}

/// Runs `invocations` (a multiple of 64) copies of a loop of `iterations` steps.
#[cfg(not(target_arch = "wasm32"))]
pub fn run(ctx: &GpuContext, iterations: u32, invocations: u32) -> Result<CanaryReport, GpuError> {
    let kernel = Kernel::new(ctx, "canary", &shaders::canary(), "main", &[])?;
    let params = CanaryParams { iterations, seed: 0x1234_5678 };
    let out = vec![0u32; 2 * invocations as usize];
    let res = kernel.run(
        ctx,
        &[Binding::Uniform(bytemuck::bytes_of(&params)), Binding::ReadWrite(bytemuck::cast_slice(&out))],
        [invocations.div_ceil(64), 1, 1],
    )?;
    let got: &[u32] = bytemuck::cast_slice(&res[0]);
    let mut rep = CanaryReport {
        expected: iterations,
        min_count: u32::MAX,
        max_count: 0,
        wrong: 0,
        invocations: invocations as usize,
    };
    for (i, pair) in got.chunks_exact(2).enumerate() {
        let (count, hash) = (pair[0], pair[1]);
        rep.min_count = rep.min_count.min(count);
        rep.max_count = rep.max_count.max(count);
        if count != iterations || hash != twin_hash(params.seed ^ i as u32, iterations) {
            rep.wrong += 1;
        }
    }
    Ok(rep)
}

/// The loop cap of this adapter, if it has one: runs a 70,000-iteration canary.
#[cfg(not(target_arch = "wasm32"))]
pub fn probe(ctx: &GpuContext) -> Result<Option<u32>, GpuError> {
    let rep = run(ctx, 70_000, 64)?;
    Ok(rep.truncated().then_some(rep.min_count))
}

/// Checks what a kernel reported as the largest iteration count of any invocation against its
/// budget: a count at or above the cap means the kernel may have been cut short.
pub fn check_budget(kernel: &str, max_iterations: u32, budget: u32) -> Result<(), GpuError> {
    if max_iterations >= LOOP_CAP || max_iterations > budget {
        return Err(GpuError::Validation {
            what: kernel.into(),
            message: format!(
                "an invocation ran {max_iterations} loop iterations (budget {budget}, llvmpipe cap {LOOP_CAP}): results may be truncated"
            ),
        });
    }
    Ok(())
}
