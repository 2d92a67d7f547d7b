// The control words the T&I kernels share with the host (src/gpu/tni.rs): [0] the fast
// kernel's queue head, [1] finished rays, [2] the largest loop count of an invocation,
// [3] unused, then per T&I unit u of `units` the words below. Prepended to tni.wgsl and
// tni_caches.wgsl.
//
// Guard words (three per unit and kernel, summed over dispatches): the rounds all its
// invocations ran, the rounds its first invocation ran times the invocations, and how many
// invocations reached the end. The round loops are uniform, so the first two differ, or the
// third falls short of the dispatches times the invocations, only for a driver that cut a loop
// short (llvmpipe's loop cap) or left a batch behind at a barrier; the host then retries with
// a smaller budget.

// The unit's next position in its ray sequence.
fn ctl_cursor(units: u32, u: u32) -> u32 {
    return 4u + u;
}

// trace_emulate's guard words.
fn ctl_trace_guard(units: u32, u: u32) -> u32 {
    return 4u + units + 3u * u;
}

// The rounds in the unit's round log, and how many of them replay_caches has fed to the caches
// (the two are equal when the log may be written again).
fn ctl_log_rounds(units: u32, u: u32) -> u32 {
    return 4u + 4u * units + u;
}

fn ctl_log_done(units: u32, u: u32) -> u32 {
    return 4u + 5u * units + u;
}

// replay_caches' guard words.
fn ctl_replay_guard(units: u32, u: u32) -> u32 {
    return 4u + 6u * units + 3u * u;
}
