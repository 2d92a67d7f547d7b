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

// The header words, and where each per-unit section starts, in multiples of `units`. The host's
// copy of this layout is `gpu::tni::control` (tests/layout_contract.rs compares the two).
const CTL_QUEUE: u32 = 0u;
const CTL_FINISHED: u32 = 1u;
const CTL_LOOPS: u32 = 2u;
const CTL_HEADER: u32 = 4u;
const CTL_CURSOR: u32 = 0u;
const CTL_TRACE_GUARD: u32 = 1u;
const CTL_LOG_ROUNDS: u32 = 4u;
const CTL_LOG_DONE: u32 = 5u;
const CTL_REPLAY_GUARD: u32 = 6u;
const CTL_IST_NEXT: u32 = 9u;
const CTL_IST_SERVED: u32 = 10u;
const CTL_IST_STALLS: u32 = 11u;
const CTL_REPLAYED: u32 = 12u;
const CTL_MEMORY_WAITS: u32 = 13u;
const CTL_NEXT_TRV: u32 = 14u;
const CTL_TRV_CURSOR: u32 = 15u;
// Words per unit of the TRV cursors' section: one per TRV unit, at most 64.
const CTL_MAX_TRV: u32 = 64u;
const CTL_SECTIONS: u32 = 79u;
// Words per guard: rounds run, first invocation's rounds × invocations, invocations ended.
const CTL_GUARD_WORDS: u32 = 3u;

// The unit's next position in its ray sequence.
fn ctl_cursor(units: u32, u: u32) -> u32 {
    return CTL_HEADER + CTL_CURSOR * units + u;
}

// trace_emulate's guard words.
fn ctl_trace_guard(units: u32, u: u32) -> u32 {
    return CTL_HEADER + CTL_TRACE_GUARD * units + CTL_GUARD_WORDS * u;
}

// The rounds in the unit's round log, and how many of them replay_caches has fed to the caches
// (the two are equal when the log may be written again).
fn ctl_log_rounds(units: u32, u: u32) -> u32 {
    return CTL_HEADER + CTL_LOG_ROUNDS * units + u;
}

fn ctl_log_done(units: u32, u: u32) -> u32 {
    return CTL_HEADER + CTL_LOG_DONE * units + u;
}

// The unit's IST queue between dispatches: the tickets handed out, and served.
fn ctl_ist_next(units: u32, u: u32) -> u32 {
    return CTL_HEADER + CTL_IST_NEXT * units + u;
}

fn ctl_ist_served(units: u32, u: u32) -> u32 {
    return CTL_HEADER + CTL_IST_SERVED * units + u;
}

// Slot-rounds in which a ray of the unit waited in the IST queue, summed over dispatches.
fn ctl_ist_stalls(units: u32, u: u32) -> u32 {
    return CTL_HEADER + CTL_IST_STALLS * units + u;
}

// The rounds of the unit replay_caches has fed to the caches, summed over dispatches: the
// global index of the next round (the ray accumulation buffers' clock).
fn ctl_replayed(units: u32, u: u32) -> u32 {
    return CTL_HEADER + CTL_REPLAYED * units + u;
}

// Slot-rounds in which a ray of the unit waited for a block, summed over dispatches.
fn ctl_memory_waits(units: u32, u: u32) -> u32 {
    return CTL_HEADER + CTL_MEMORY_WAITS * units + u;
}

// The ray dispatcher's TRV unit to start its next deal at (`first_free`).
fn ctl_next_trv(units: u32, u: u32) -> u32 {
    return CTL_HEADER + CTL_NEXT_TRV * units + u;
}

// TRV unit t's next position in its own ray sequence (`trv_groups`).
fn ctl_trv_cursor(units: u32, u: u32, t: u32) -> u32 {
    return CTL_HEADER + CTL_TRV_CURSOR * units + CTL_MAX_TRV * u + t;
}

// replay_caches' guard words.
fn ctl_replay_guard(units: u32, u: u32) -> u32 {
    return CTL_HEADER + CTL_REPLAY_GUARD * units + CTL_GUARD_WORDS * u;
}
