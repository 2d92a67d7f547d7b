// The emulated T&I unit's caches (paper §4.2; DESIGN §6): the TRV L1 of each TRV unit (with
// cache-data reuse), the IST L1 and the banked TRV L2, fed one round of the round log that
// `trace_emulate` (tni.wgsl) writes, in the defined order:
// - each TRV L1 sees its slots' TRV fetches in slot order;
// - the IST L1 sees every slot's IST fetches in slot order;
// - each L2 bank (sets modulo BANKS) sees the TRV L1 misses of its sets in slot order; a bank
//   that gets more than one request in a round has conflicts.
// With MEMORY_ROUNDS > 0 every way also holds the round its block arrives in, and the TRV L1's
// invocation writes each of its slots' `slot_ready`, the round from which trace_emulate lets the
// slot make passes again (the ray accumulation buffers; see `UnitCaches` in the twin for the
// rule).
// Twin: `UnitCaches` in src/golden/unit.rs. Prepended on the host: cache.wgsl.
//
// The phases of a round as functions, for the two kernels that replay: `replay_caches`
// (tni_replay.wgsl), a workgroup of CACHE_WG invocations per T&I unit that replays a logged
// batch of rounds, and `trace_emulate` with the waits on, which replays each round in the
// workgroup that traced it. Invocation t < TRV_UNITS plays TRV L1 t, invocations TRV_UNITS +
// IST_LANES share the IST L1 (each the sets of one class, set % IST_LANES: sets are
// independent, so the order within each set is the defined one), b < BANKS plays L2 bank b.
// They keep to as few invocations as that because llvmpipe runs every SIMD batch through all of
// the code.
//
// The including kernel declares TRV_UNITS, SLOTS and TIMED, and the storage arrays `round_log`
// (vec4<u32> records), `cache_tags` (read-write), `cache_counters` (atomic), `reuse_blocks` and
// `slot_ready` (read-write), and sets `replay` before the first phase.

override BANKS: u32 = 8u;
const IST_LANES: u32 = 8u;
// The cache geometry (sets, ways, block size as a shift), constants of the pipeline so that the
// tag loops unroll and the set index is a mask.
override L1_SETS: u32 = 128u;
override L1_WAYS: u32 = 2u;
override L2_SETS: u32 = 2048u;
override L2_WAYS: u32 = 4u;
override IST_SETS: u32 = 1024u;
override IST_WAYS: u32 = 2u;
override BLOCK_SHIFT: u32 = 6u;
// Rounds a block from memory arrives after the next round; 0: every access is served in its
// round, and the caches keep no arrival rounds.
override MEMORY_ROUNDS: u32 = 0u;
// The ray accumulation buffers: only the waiting slot waits. Without them every slot of the TRV
// unit waits for the slowest block its slots fetched in the round.
override ACCUMULATE: bool = true;

// The counters' indices, their count and the words per T&I unit: the constants `C_*`,
// generated from `gpu::tni::counter` (each cache's miss counter follows its hit counter).

// What the phases need of the kernel's parameters.
struct Replay {
    unit: u32,
    reuse: bool,
    // Tag words per T&I unit.
    unit_words: u32,
    // With TIMED: where a tag's arrival round is, in words after the tag; else 0.
    ready_at: u32,
}

var<private> replay: Replay;
// This invocation's counts (C_*), added to `cache_counters` once, by `replay_end`.
var<private> counts: array<u32, C_COUNT>;

const MAX_SLOTS: u32 = 512u;
// Per slot: its reuse block.
var<workgroup> last_block: array<u32, MAX_SLOTS>;
// Per TRV unit t, in slot order: its L2 requests (blocks; two per slot at most) from
// 2 SLOTS t, and its IST blocks (three per slot at most: a triangle record of at most 48 bytes
// on a 16-byte boundary and a primAABB's 8 bytes, in blocks of at least 32 B) from
// IST_LISTS + 3 SLOTS t. Each L2 bank and IST lane walks every list and takes its own blocks:
// a round's lists are short (a few blocks per TRV unit), and all lanes of a batch then loop
// alike.
const IST_LISTS: u32 = 1024u;
var<workgroup> round_blocks: array<u32, 2560>;
// Per TRV unit: its L2 requests and IST blocks.
var<workgroup> list_len: array<vec2<u32>, 64>;
// This round's loop iterations per section (TRV L1, IST L1, L2), as llvmpipe counts them: see
// "Counting loop iterations" below.
var<workgroup> wg_ticks: array<atomic<u32>, 3>;

// Counting loop iterations. llvmpipe caps the loop iterations of each SIMD batch (all loops
// together), and it runs every loop of the kernel in every batch: at least one pass when no
// lane of the batch takes it, else as many as its busiest lane. So a batch's count in a round
// is at most the sum over the sections of the largest count any invocation has in that
// section, where a count takes one pass for every loop it skips and a bound, the same for
// every lane, wherever lanes of one batch could loop differently. The invocations add their
// section counts with atomicMax and invocation 0 keeps the sum: the budget check's count, an
// upper bound for every batch, so that the replay's budget can come close to the cap.

// Blocks an access of `bytes` bytes spans at most.
fn max_blocks(bytes: u32) -> u32 {
    return ((bytes - 1u) >> BLOCK_SHIFT) + 2u;
}

// Passes one cache access can take: the tag search and the LRU shift, at most `ways` each,
// and the pass that leaves a loop.
fn access_ticks(ways: u32) -> u32 {
    return 2u * ways + 1u;
}

// The TRV L1 section's count at most: the slot loop with a bound per slot (lanes of a batch
// fetch different blocks) and its leaving pass; with TIMED, the peeks (three IST blocks and
// two L2 blocks a slot at most) and the stall loop.
fn trv_l1_ticks() -> u32 {
    var per_slot = 1u + max_blocks(64u) * (1u + access_ticks(L1_WAYS));
    var timed_ticks = 0u;
    if (TIMED) {
        per_slot = per_slot + 1u + 3u * (IST_WAYS + 1u) + max_blocks(64u) * (L2_WAYS + 1u);
        timed_ticks = SLOTS + 1u;
    }
    return SLOTS * per_slot + 1u + timed_ticks;
}

// Appends the blocks of an access of `bytes` bytes at `addr` (none when `bytes` is 0) to the
// list at `at` in `round_blocks`, which holds `len`. Returns the new length. At most two blocks:
// triAccels (32 B) on 32-byte boundaries, TriVerts (48 B) on 16-byte ones, the primAABB's 8
// bytes, and blocks of at least 32 B (the twin walks every block, so the GPU tests would show a
// third).
fn push_blocks(at: u32, len: u32, addr: u32, bytes: u32) -> u32 {
    if (bytes == 0u) {
        return len;
    }
    let b0 = addr >> BLOCK_SHIFT;
    let b1 = (addr + bytes - 1u) >> BLOCK_SHIFT;
    round_blocks[at + len] = b0;
    if (b1 == b0) {
        return len + 1u;
    }
    round_blocks[at + len + 1u] = b1;
    return len + 2u;
}

// Tag regions of the unit: TRV L1 per TRV unit, then the IST L1, then the L2.
fn ist_tags() -> u32 {
    return replay.unit * replay.unit_words + TRV_UNITS * L1_SETS * L1_WAYS;
}

fn l2_tags() -> u32 {
    return ist_tags() + IST_SETS * IST_WAYS;
}

// Before the first round: the unit's reuse blocks in, the section counts cleared.
fn replay_begin(lid: u32) {
    let n = TRV_UNITS * SLOTS;
    if (lid < TRV_UNITS) {
        for (var j = 0u; j < SLOTS; j = j + 1u) {
            last_block[lid * SLOTS + j] = reuse_blocks[replay.unit * n + lid * SLOTS + j];
        }
    }
    if (lid < 3u) {
        atomicStore(&wg_ticks[lid], 0u);
    }
}

// TRV L1 t: its slots' accesses of the round at `log_base` in slot order, with cache-data reuse;
// the round's global index is `now`. The same invocation lists its slots' L2 requests and IST
// accesses in slot order, so that the L2 banks and the IST L1 walk lists rather than every slot.
fn replay_trv_l1(t: u32, log_base: u32, now: u32) {
    let n = TRV_UNITS * SLOTS;
    let ra = replay.ready_at;
    let arrive = now + 1u + MEMORY_ROUNDS;
    let l1_base = replay.unit * replay.unit_words + t * L1_SETS * L1_WAYS;
    let ist_base = ist_tags();
    let l2_base = l2_tags();
    let base = 2u * t * SLOTS;
    let ist_at = IST_LISTS + 3u * t * SLOTS;
    var slowest = 0u;
    var nl2 = 0u;
    var nist = 0u;
    for (var j = 0u; j < SLOTS; j = j + 1u) {
        let k = t * SLOTS + j;
        let r = round_log[log_base + k];
        // The IST's blocks: the triangle record's, then the primAABB's (n_u, n_v).
        let ist0 = nist;
        nist = push_blocks(ist_at, nist, r.y, (r.w >> 8u) & 0xffu);
        nist = push_blocks(ist_at, nist, r.z, (r.w >> 16u) & 0xffu);
        var wait = 0u;
        if (TIMED) {
            // The IST L1 as it is at the start of the round (its lanes run after this).
            for (var i = ist0; i < nist; i = i + 1u) {
                let p = cache_peek(ist_base, IST_SETS, IST_WAYS, round_blocks[ist_at + i], ra);
                wait = max(wait, select(p, arrive, p == 0xffffffffu));
            }
        }
        if ((r.w >> 24u) != 0u) {
            last_block[k] = 0xffffffffu;
        }
        let trv_bytes = r.w & 0xffu;
        if (trv_bytes != 0u) {
            let b0 = r.x >> BLOCK_SHIFT;
            let b1 = (r.x + trv_bytes - 1u) >> BLOCK_SHIFT;
            for (var b = b0; b <= b1; b = b + 1u) {
                if (replay.reuse && b == last_block[k]) {
                    counts[C_REUSE] = counts[C_REUSE] + 1u;
                    counts[C_L1_HIT] = counts[C_L1_HIT] + 1u;
                } else if (cache_access(l1_base, L1_SETS, L1_WAYS, b, ra)) {
                    counts[C_L1_HIT] = counts[C_L1_HIT] + 1u;
                    if (TIMED) {
                        wait = max(wait, cache_tags[cache_front(l1_base, L1_SETS, L1_WAYS, b) + ra]);
                    }
                } else {
                    counts[C_L1_MISS] = counts[C_L1_MISS] + 1u;
                    round_blocks[base + nl2] = b;
                    nl2 = nl2 + 1u;
                    if (TIMED) {
                        // The L2's copy as the L2 holds it at the start of the round.
                        let p = cache_peek(l2_base, L2_SETS, L2_WAYS, b, ra);
                        let arrives = select(max(p, now + 1u), arrive, p == 0xffffffffu);
                        cache_tags[cache_front(l1_base, L1_SETS, L1_WAYS, b) + ra] = arrives;
                        wait = max(wait, arrives);
                    }
                }
            }
            last_block[k] = b1;
        }
        if (TIMED && (trv_bytes != 0u || ist0 != nist)) {
            slot_ready[replay.unit * n + k] = wait;
            slowest = max(slowest, wait);
        }
    }
    // Without accumulation buffers the TRV pipeline waits for its slowest block.
    if (TIMED && !ACCUMULATE) {
        for (var j = 0u; j < SLOTS; j = j + 1u) {
            let k = replay.unit * n + t * SLOTS + j;
            slot_ready[k] = max(slot_ready[k], slowest);
        }
    }
    list_len[t] = vec2<u32>(nl2, nist);
    atomicMax(&wg_ticks[0], trv_l1_ticks());
}

// One class of the round's blocks through one cache, TRV unit by TRV unit, i.e. in slot order:
// of each TRV unit t's list (from `at + stride t`, its length `list_len[t][which]`) the blocks
// whose set's class (set % classes) is `cls`, through the cache of `sets` x `ways` at `tags`. A
// hit counts in `counts[hit]`, a miss in the next counter, and a miss's way arrives after the
// next round and MEMORY_ROUNDS more. Every lane of the batch walks every list. Returns the
// blocks taken and the loop passes, bounded by the lists' lengths.
fn replay_class(tags: u32, sets: u32, ways: u32, at: u32, stride: u32, which: u32, classes: u32, cls: u32, hit: u32, now: u32) -> vec2<u32> {
    let ra = replay.ready_at;
    let arrive = now + 1u + MEMORY_ROUNDS;
    var seen = 0u;
    var ticks = 0u;
    for (var t = 0u; t < TRV_UNITS; t = t + 1u) {
        let len = list_len[t][which];
        ticks = ticks + 1u + max(len, 1u) * (1u + access_ticks(ways));
        for (var i = 0u; i < len; i = i + 1u) {
            let b = round_blocks[at + stride * t + i];
            if ((b % sets) % classes != cls) {
                continue;
            }
            seen = seen + 1u;
            if (cache_access(tags, sets, ways, b, ra)) {
                counts[hit] = counts[hit] + 1u;
            } else {
                counts[hit + 1u] = counts[hit + 1u] + 1u;
                if (TIMED) {
                    cache_tags[cache_front(tags, sets, ways, b) + ra] = arrive;
                }
            }
        }
    }
    return vec2<u32>(seen, ticks);
}

// The IST L1's class `cls`: its blocks of the round.
fn replay_ist_l1(cls: u32, now: u32) {
    let r = replay_class(ist_tags(), IST_SETS, IST_WAYS, IST_LISTS, 3u * SLOTS, 1u, IST_LANES, cls, C_IST_HIT, now);
    atomicMax(&wg_ticks[1], r.y);
}

// L2 bank `bank`: its requests of the round; a bank that gets more than one has conflicts.
fn replay_l2(bank: u32, now: u32) {
    let r = replay_class(l2_tags(), L2_SETS, L2_WAYS, 0u, 2u * SLOTS, 0u, BANKS, bank, C_L2_HIT, now);
    if (r.x > 1u) {
        counts[C_L2_CONFLICT] = counts[C_L2_CONFLICT] + r.x - 1u;
    }
    atomicMax(&wg_ticks[2], r.y);
}

// The second part of a round, after a barrier behind `replay_trv_l1`: the IST L1 and the L2.
// Invocation 0 counts the round.
fn replay_ist_l2(lid: u32, now: u32) {
    if (lid >= TRV_UNITS && lid < TRV_UNITS + IST_LANES) {
        replay_ist_l1(lid - TRV_UNITS, now);
    }
    if (lid < BANKS) {
        replay_l2(lid, now);
    }
    if (lid == 0u) {
        counts[C_ROUNDS] = counts[C_ROUNDS] + 1u;
    }
}

// Invocation 0: the loop iterations of the sections since the last call, which it clears.
fn replay_ticks() -> u32 {
    return atomicExchange(&wg_ticks[0], 0u) + atomicExchange(&wg_ticks[1], 0u) + atomicExchange(&wg_ticks[2], 0u);
}

// After the last round: the reuse blocks out, and each invocation's own counts added once
// (order-independent sums, so deterministic).
fn replay_end(lid: u32) {
    let n = TRV_UNITS * SLOTS;
    if (lid < TRV_UNITS) {
        for (var j = 0u; j < SLOTS; j = j + 1u) {
            reuse_blocks[replay.unit * n + lid * SLOTS + j] = last_block[lid * SLOTS + j];
        }
    }
    let cb = replay.unit * C_STRIDE;
    for (var i = 0u; i < C_COUNT; i = i + 1u) {
        if (counts[i] != 0u) {
            atomicAdd(&cache_counters[cb + i], counts[i]);
        }
    }
}
