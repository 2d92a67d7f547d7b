// The caches' replay as a kernel of its own (DESIGN §6): a workgroup per T&I unit feeds the
// rounds that `trace_emulate` logged to the unit's caches, round by round, within an iteration
// budget; the host dispatches it again until the log is consumed. Used when the caches' answer
// does not decide the next round (no accumulation buffers' waits: with them `trace_emulate`
// replays each round itself), so that `trace_emulate` runs many rounds per dispatch without its
// 512 invocations passing through the cache code (llvmpipe runs every SIMD batch through all of
// the code). The phases are in tni_caches.wgsl. Twin: `UnitCaches` in src/golden/unit.rs.
// Prepended on the host: the control words (`gpu::tni::control`), cache.wgsl, tni_caches.wgsl,
// and the structs and constants generated from Rust (`gpu::shaders`).

override TRV_UNITS: u32 = 16u;
override SLOTS: u32 = 32u;
override CACHE_WG: u32 = 24u;
// No arrival rounds: the waits are trace_emulate's own replay.
const TIMED: bool = false;

// `CacheParams` is declared from Rust (`gpu::tni::CacheParams`, see gpu::layout).

@group(0) @binding(0) var<uniform> params: CacheParams;
// Written by trace_emulate: see `log_record` in tni.wgsl.
@group(0) @binding(1) var<storage, read> round_log: array<vec4<u32>>;
// The control words: `gpu::tni::control`.
@group(0) @binding(2) var<storage, read_write> control: array<atomic<u32>>;
@group(0) @binding(3) var<storage, read_write> cache_tags: array<u32>;
// Per T&I unit, C_STRIDE words: see `C_*`.
@group(0) @binding(4) var<storage, read_write> cache_counters: array<atomic<u32>>;
// Per slot, the block its last TRV fetch ended in (cache-data reuse), between dispatches.
@group(0) @binding(5) var<storage, read_write> reuse_blocks: array<u32>;
// Per slot, the first round in which it may make a pass: with TIMED only, so never written here.
@group(0) @binding(6) var<storage, read_write> slot_ready: array<u32>;

var<workgroup> wg_range: vec2<u32>;
var<workgroup> wg_flag: u32;

@compute @workgroup_size(CACHE_WG)
fn replay_caches(@builtin(local_invocation_index) lid: u32, @builtin(workgroup_id) wid: vec3<u32>) {
    let unit = wid.x;
    let n = TRV_UNITS * SLOTS;
    let units = params.units;
    replay = Replay(unit, params.reuse != 0u, params.unit_words, 0u);
    if (lid == 0u) {
        wg_range = vec2<u32>(atomicLoad(&control[ctl_log_done(units, unit)]), atomicLoad(&control[ctl_log_rounds(units, unit)]));
    }
    replay_begin(lid);
    let range = workgroupUniformLoad(&wg_range);
    // The loops before and after the rounds: the reuse blocks in and out, the counters out.
    var iters = 2u * SLOTS + 9u;
    var round_max = 0u;
    var round = range.x;
    var rounds = 0u;
    // The unit's rounds replayed before this dispatch: the global index of the log's round 0.
    let replayed = atomicLoad(&control[ctl_replayed(units, unit)]) - range.x;
    loop {
        if (round >= range.y) {
            break;
        }
        let log_base = (unit * params.round_cap + round) * n;
        let now = replayed + round;
        if (lid < TRV_UNITS) {
            replay_trv_l1(lid, log_base, now);
        }
        workgroupBarrier();
        replay_ist_l2(lid, now);
        round = round + 1u;
        rounds = rounds + 1u;
        // The next round's TRV L1 invocations peek at the tags the IST lanes and banks wrote.
        storageBarrier();
        workgroupBarrier();
        // Stop before a round is likely to run past the budget: twice the longest round so
        // far, or `round_worst`'s bound scaled down; the host dispatches the replay again
        // until the log is consumed.
        if (lid == 0u) {
            let ticks = 1u + replay_ticks();
            iters = iters + ticks;
            round_max = max(round_max, ticks);
            let spent = iters + max(2u * round_max, params.round_worst) > params.budget;
            wg_flag = select(0u, 1u, spent);
        }
        if (workgroupUniformLoad(&wg_flag) != 0u) {
            break;
        }
    }
    replay_end(lid);
    let guard = ctl_replay_guard(units, unit);
    if (lid == 0u) {
        atomicStore(&control[ctl_log_done(units, unit)], round);
        atomicStore(&control[ctl_replayed(units, unit)], replayed + round);
        atomicAdd(&control[guard + 1u], rounds * CACHE_WG);
        atomicMax(&control[CTL_LOOPS], iters);
    }
    atomicAdd(&control[guard], rounds);
    atomicAdd(&control[guard + 2u], 1u);
}
