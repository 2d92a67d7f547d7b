// The T&I unit (paper §3.4, Fig. 6; DESIGN §5-§7): RD, TRV and IST as persistent threads.
// Twin: src/golden/tni.rs (the FSM, step for step) and src/golden/unit.rs (the emulated unit:
// ray slots, lock-step rounds, its round log). Prepended on the host: common_ray.wgsl,
// common_records.wgsl, common_trail.wgsl, tni_control.wgsl, cache.wgsl, tni_caches.wgsl.
//
// Two entry points from one source:
// - `trace_fast`: one ray slot per invocation, rays fetched dynamically from a global queue;
//   no caches, no counters (unless COUNT).
// - `trace_emulate`: a workgroup is one T&I unit of TRV_UNITS x SLOTS ray slots; every round
//   each busy slot makes one pipeline pass and writes the round's accesses to the unit's round
//   log; empty slots are refilled in slot order from the unit's own ray sequence (chunks of
//   `chunk` rays dealt round-robin to the units). `replay_caches` (tni_replay.wgsl) then feeds
//   the logged rounds to the unit's caches in the defined order. Counters are a function of the
//   input only.
//
// Why the caches are a kernel of their own: llvmpipe (Mesa 22.3) runs both sides of every `if`
// with the lanes masked off, so code that a few invocations of 512 run costs every SIMD batch
// of the workgroup every round. Inside this kernel the cache phases took half its time. With
// the ray accumulation buffers' waits (TIMED) the next round depends on this round's caches,
// and a dispatch per round cost more than that: the kernel then replays each round itself
// with the phases of tni_caches.wgsl, 24 of its invocations at work.
//
// Both keep every slot's state in `slots` between dispatches and stop within an iteration
// budget, so llvmpipe's cap of 65,535 loop iterations per invocation is never reached; the
// host re-dispatches until every ray is finished.
//
// The `override` settings below are specialised by the host, which rewrites each into a
// `const` with the pipeline's value before compiling (naga 30's SPIR-V writer fails on some
// uses of pipeline-overridable constants: "Expression is not cached").

override STACK_SIZE: u32 = 8u;
override PRIM_AABB: bool = true;
// The IST's test: Wald's on the TriAccel (false) or the watertight one on the TriVerts, which
// the host then binds in place of the triAccels.
override WATERTIGHT: bool = false;
// The ray type of this dispatch: shadow rays stop at the first hit and use SATO order.
override SHADOW: bool = false;
override COUNT: bool = false;
// Loop iterations one invocation may run per dispatch, all loops together: every loop body
// below adds to `iters`, and an iteration not counted is an iteration llvmpipe may cut.
override BUDGET: u32 = 32768u;
override TRV_UNITS: u32 = 16u;
override SLOTS: u32 = 32u;
override FAST_WG: u32 = 64u;
override FAST_BATCH: u32 = 16u;
// The fast kernel finishes a leaf by marking the ray ST_POP and pops in its TRV loop, so the pop
// code is in one loop body only; the emulate kernel pops in the pass that finishes the leaf, as
// the hardware's pipeline does.
override DEFER_POP: bool = false;
// Emulate: two TRV passes per inner node (Fig. 6's LCHD, then RCHD in the next round), as the
// hardware file's `node_passes = 2`; the fast kernel tests both children in one pass.
override TWO_PASS: bool = false;
// Emulate: IST passes per round of the unit's IST queue (the hardware file's `ist_per_unit x
// slots_per_trv` with `ist_queue = true`); 0 grants every slot in IST its pass.
override IST_CAP: u32 = 0u;
// log2 of the record textures' row width (`record_texture::row_shift`).
override ROW_SHIFT: u32 = 13u;
// Emulate: the ray accumulation buffers' waits are on (the hardware file's memory latency in
// rounds is above 0): a slot makes no pass before the round `slot_ready` names, which the
// caches decide from the round before, so the kernel replays each round's caches itself
// (tni_caches.wgsl) between the round's pass and the next, from a round log one round long.
override TIMED: bool = false;

const SATO: u32 = 0x80000000u;
const ST_TRV: u32 = 0u;
// The second of an inner node's two passes (Fig. 6's RCHD) when TWO_PASS.
const ST_RCHD: u32 = 2u;
const ST_PRIM: u32 = 4u;
const ST_IST: u32 = 5u;
const ST_SHD: u32 = 6u;
// Fast kernel only: the current leaf is finished, the next TRV iteration pops.
const ST_POP: u32 = 7u;

struct Params {
    ray_count: u32,
    units: u32,
    chunk: u32,
    reuse: u32,
    prim_base: u32,
    tri_base: u32,
    unit_words: u32,
    // A floor for the margin a round keeps below the budget.
    round_worst: u32,
    // The emulate kernel's iteration budget (the host lowers it when a dispatch was cut).
    budget: u32,
    // Always 0 (the watertight IST's `opaque_with`).
    zero: u32,
    // Rounds the round log holds per T&I unit: an emulate dispatch stops after as many.
    round_cap: u32,
    // With TIMED: where a tag's arrival round is, in words after the tag (`unit_words` is the
    // tag words per T&I unit, for the caches this kernel then replays).
    ready_at: u32,
}

// Everything a ray slot holds; kept in `slots` between dispatches. `ray` is the ray index + 1
// (0: the slot is empty).
struct Slot {
    ray: u32,
    state: u32,
    link: u32,
    info: u32,
    depth: u32,
    trail: u32,
    cursor: u32,
    end: u32,
    tmax: f32,
    has_hit: u32,
    hit_t: f32,
    hit_prim: u32,
    hit_id: u32,
    hit_beta: f32,
    hit_gamma: f32,
    trv: u32,
    ist: u32,
    restarts: u32,
    node_f: u32,
    prim_f: u32,
    tri_f: u32,
    discards: u32,
    // Fast kernel: the rest of this slot's batch of rays, [next, end).
    next: u32,
    end_batch: u32,
    // Emulate with TWO_PASS: LCHD's (near, far) for the RCHD pass, as bits.
    lchd_near: u32,
    lchd_far: u32,
    // Emulate: the slot's ticket in the unit's IST queue + 1 (0: none), and whether the queue
    // granted its ray an IST pass in the next round.
    ticket: u32,
    granted: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
// Nodes, primAABBs and triAccels (or triVerts) as textures of 16-byte texels, in rows of
// 1 << ROW_SHIFT (src/gpu/record_texture.rs: llvmpipe loads a texel as one gather, a storage
// buffer word by word and lane by lane), read as pairs of vec4 by common_records.wgsl.
@group(0) @binding(1) var nodes_tex: texture_2d<u32>;
@group(0) @binding(2) var prims_tex: texture_2d<u32>;
@group(0) @binding(3) var tris_tex: texture_2d<u32>;
@group(0) @binding(4) var<storage, read> rays: array<Ray>;
@group(0) @binding(5) var<storage, read_write> hits: array<HitRecord>;
@group(0) @binding(6) var<storage, read_write> slots: array<Slot>;
// See tni_control.wgsl.
@group(0) @binding(7) var<storage, read_write> control: array<atomic<u32>>;
// Per T&I unit, `round_cap` rounds of one record per slot: see `log_record`.
@group(0) @binding(8) var<storage, read_write> round_log: array<vec4<u32>>;
// Each slot's short stack, kept apart from `slots` so that the slot state is a small struct of
// scalars the compiler can keep in registers.
@group(0) @binding(9) var<storage, read_write> stacks: array<ShortStack>;
// Per slot, the first round in which it may make a pass (TIMED): written by the caches.
@group(0) @binding(10) var<storage, read_write> slot_ready: array<u32>;
// With TIMED, the unit's caches (tni_caches.wgsl): tags and arrival rounds, counters, and the
// slots' reuse blocks between dispatches.
@group(0) @binding(11) var<storage, read_write> cache_tags: array<u32>;
@group(0) @binding(12) var<storage, read_write> cache_counters: array<atomic<u32>>;
@group(0) @binding(13) var<storage, read_write> reuse_blocks: array<u32>;

fn texel_at(e: u32) -> vec2<u32> {
    return vec2<u32>(e & ((1u << ROW_SHIFT) - 1u), e >> ROW_SHIFT);
}

fn nodes_ld(e: u32) -> vec4<f32> {
    return bitcast<vec4<f32>>(textureLoad(nodes_tex, texel_at(e), 0));
}

fn prims_ld(e: u32) -> vec4<f32> {
    return bitcast<vec4<f32>>(textureLoad(prims_tex, texel_at(e), 0));
}

fn tris_ld(e: u32) -> vec4<f32> {
    return bitcast<vec4<f32>>(textureLoad(tris_tex, texel_at(e), 0));
}

var<private> s: Slot;
// The slot's short stack (in `stacks` between dispatches). A variable of its own: naga 30's
// SPIR-V writer fails on a pointer to a struct member as a call argument.
var<private> stk: ShortStack;
var<private> ray: Ray;
var<private> inv: vec3<f32>;
var<private> par: vec3<bool>;
// The accesses of the current step: (byte address, bytes); bytes 0 for none.
var<private> trv_fetch: vec2<u32>;
var<private> ist_fetch0: vec2<u32>;
var<private> ist_fetch1: vec2<u32>;
var<private> iters: u32;
// Rays this invocation finished in this dispatch (added to control[CTL_FINISHED] once, at the end).
var<private> finished: u32;
// The stack capacity as a run-time value (the stack functions take it as an argument).
var<private> stack_cap: u32;
// The root node's link and info, loaded once per dispatch: a restart and every new ray enter it.
var<private> root_link: u32;
var<private> root_info: u32;

// The state a leaf starts in: PRIM with primAABB tests, else straight to IST.
fn leaf_state() -> u32 {
    if (PRIM_AABB) {
        return ST_PRIM;
    }
    return ST_IST;
}

fn enter(link: u32, info: u32, depth: u32) {
    s.link = link;
    s.info = info;
    s.depth = depth;
    let count = info & ~SATO;
    if (count == 0u) {
        s.state = ST_TRV;
    } else {
        s.cursor = link;
        s.end = link + count;
        s.state = leaf_state();
    }
}

// The current node is finished: where the ray goes next, as (link, info, depth, 1) — the
// stacked far child or, with the stack empty, the root again (a restart) — or w = 0 at the end.
// The kernels go there through one `go`: llvmpipe runs the code of every branch, so one
// `enter` at the end of a step costs less than one on each path.
fn next_after_pop() -> vec4<u32> {
    if (s.depth == 0u) {
        return vec4<u32>(0u);
    }
    let r = trail_pop(s.trail, s.depth);
    s.trail = r.x;
    if (r.y == 0u) {
        return vec4<u32>(0u);
    }
    var e = vec3<u32>(0u);
    if (stack_pop(&stk, stack_cap, &e)) {
        return vec4<u32>(e, 1u);
    }
    if (COUNT) {
        s.restarts = s.restarts + 1u;
    }
    return vec4<u32>(root_link, root_info, 0u, 1u);
}

fn go(e: vec4<u32>) {
    if (e.w == 0u) {
        s.state = ST_SHD;
    } else {
        enter(e.x, e.y, e.z);
    }
}

fn pop_node() {
    go(next_after_pop());
}

fn advance() {
    s.cursor = s.cursor + 1u;
    if (s.cursor == s.end) {
        if (DEFER_POP) {
            s.state = ST_POP;
        } else {
            pop_node();
        }
    } else {
        s.state = leaf_state();
    }
}

// The RD unit: a new ray in this slot. Fields are reset one by one: zeroing the whole slot,
// stack included, costs more than tracing a ray that misses.
fn start_ray(index: u32) {
    ray = rays[index];
    inv = ray_inv(ray.dir);
    par = ray_par(ray.dir);
    s.ray = index + 1u;
    s.trail = 0u;
    s.tmax = ray.tmax;
    s.has_hit = 0u;
    s.hit_beta = 0.0;
    s.hit_gamma = 0.0;
    s.trv = 0u;
    s.ist = 0u;
    s.restarts = 0u;
    s.node_f = 0u;
    s.prim_f = 0u;
    s.tri_f = 0u;
    s.discards = 0u;
    s.ticket = 0u;
    s.granted = 0u;
    stk.top = 0u;
    stk.len = 0u;
    enter(root_link, root_info, 0u);
}

// Reloads a slot's ray after a dispatch boundary.
fn resume_ray() {
    ray = rays[s.ray - 1u];
    inv = ray_inv(ray.dir);
    par = ray_par(ray.dir);
}

// LCHD with TWO_PASS (emulate): the left child's box in this pass, the rest in RCHD's. 1 TRV step.
fn step_lchd() {
    let first = s.link;
    trv_fetch = vec2<u32>(first * 32u, 32u);
    s.trv = s.trv + 1u;
    let l = load_node(first);
    let hl = ray_box(ray.origin, inv, par, ray.tmin, s.tmax, node_lo(l), node_hi(l));
    s.lchd_near = bitcast<u32>(hl.x);
    s.lchd_far = bitcast<u32>(hl.y);
    s.state = ST_RCHD;
}

// TRV (with LCHD, RCHD, TRV_POST): visit an inner node. 2 TRV steps; with TWO_PASS this is the
// RCHD pass, 1 step. In the fast kernel also the deferred pop of a finished leaf (ST_POP), which
// is no TRV step.
fn step_trv() {
    var e: vec4<u32>;
    var pop = false;
    if (DEFER_POP && s.state == ST_POP) {
        pop = true;
    } else {
        let first = s.link;
        let l = load_node(first);
        let r = load_node(first + 1u);
        let hr = ray_box(ray.origin, inv, par, ray.tmin, s.tmax, node_lo(r), node_hi(r));
        var hl: vec2<f32>;
        if (TWO_PASS) {
            trv_fetch = vec2<u32>(first * 32u + 32u, 32u);
            s.trv = s.trv + 1u;
            hl = vec2<f32>(bitcast<f32>(s.lchd_near), bitcast<f32>(s.lchd_far));
        } else {
            trv_fetch = vec2<u32>(first * 32u, 64u);
            if (COUNT) {
                s.trv = s.trv + 2u;
            }
            hl = ray_box(ray.origin, inv, par, ray.tmin, s.tmax, node_lo(l), node_hi(l));
        }
        if (COUNT) {
            s.node_f = s.node_f + 1u;
        }
        let d = s.depth + 1u;
        let bl = hl.x <= hl.y;
        let br = hr.x <= hr.y;
        if (bl && br) {
            var right_first = hr.x < hl.x;
            if (SHADOW) {
                right_first = (s.info & SATO) != 0u;
            }
            // First and second child in visiting order, as selects (no struct select in WGSL).
            let a = vec4<u32>(select(l.link, r.link, right_first), select(l.info, r.info, right_first), d, 1u);
            let b = vec4<u32>(select(r.link, l.link, right_first), select(r.info, l.info, right_first), d, 1u);
            // The trail bit: the first child was finished before a restart; go to the second.
            let done_first = (s.trail & trail_bit(d)) != 0u;
            if (!done_first) {
                let discarded = stack_push(&stk, stack_cap, b.xyz);
                if (discarded && COUNT) {
                    s.discards = s.discards + 1u;
                }
            }
            e = select(a, b, done_first);
        } else if (bl || br) {
            s.trail = s.trail | trail_bit(d);
            e = select(vec4<u32>(r.link, r.info, d, 1u), vec4<u32>(l.link, l.info, d, 1u), bl);
        } else {
            pop = true;
        }
    }
    if (pop) {
        e = next_after_pop();
    }
    go(e);
}

// PRIM: one ray-primAABB test. 1 TRV step.
fn step_prim() {
        let i = s.cursor;
        trv_fetch = vec2<u32>(params.prim_base + i * 32u, 32u);
        if (COUNT) {
            s.trv = s.trv + 1u;
            s.prim_f = s.prim_f + 1u;
        }
        let p = load_prim(i);
        let h = ray_box(ray.origin, inv, par, ray.tmin, s.tmax, prim_lo(p), prim_hi(p));
        if (h.x <= h.y) {
            s.state = ST_IST;
        } else {
            advance();
        }
}

// IST: one Wald test (or one watertight test). 1 IST step.
fn step_ist() {
        let i = s.cursor;
        if (COUNT) {
            s.ist = s.ist + 1u;
            s.tri_f = s.tri_f + 1u;
        }
        var w: vec4<f32>;
        var id_k: u32;
        if (WATERTIGHT) {
            ist_fetch0 = vec2<u32>(params.tri_base + i * 48u, 48u);
            let va = tris_ld(3u * i);
            let vb = tris_ld(3u * i + 1u);
            let vc = tris_ld(3u * i + 2u);
            id_k = bitcast<u32>(va.w);
            w = watertight(ray.origin, ray.dir, ray.tmin, s.tmax, va.xyz, vb.xyz, vc.xyz, id_k, params.zero);
        } else {
            if (!PRIM_AABB) {
                ist_fetch1 = vec2<u32>(params.prim_base + i * 32u + 24u, 8u);
            }
            ist_fetch0 = vec2<u32>(params.tri_base + i * 32u, 32u);
            let p = load_prim(i);
            let a = load_tri(i);
            id_k = a.id_k;
            w = wald(ray.origin, ray.dir, ray.tmin, s.tmax, p.n_u, p.n_v, a, params.zero);
        }
        if (w.w == 1.0) {
            s.has_hit = 1u;
            s.hit_t = w.x;
            s.hit_prim = i;
            s.hit_id = id_k & 0x3fffffffu;
            s.hit_beta = w.y;
            s.hit_gamma = w.z;
            s.tmax = w.x;
            if (SHADOW) {
                s.state = ST_SHD;
                return;
            }
        }
        advance();
}

// The TRV half of a round of the emulated unit for a slot: one pass through the TRV pipeline
// (a TRV, RCHD or PRIM step). The IST half comes first in the round, when the IST queue
// granted it in the round before (`trace_emulate`): the two pipelines work concurrently.
// Each step function is called once: llvmpipe inlines every call.
fn step_trv_pipe() {
    if (TWO_PASS && s.state == ST_TRV) {
        step_lchd();
    } else if (s.state == ST_TRV || s.state == ST_RCHD) {
        step_trv();
    } else if (s.state == ST_PRIM) {
        step_prim();
    }
}

// The fast kernel's leaf work: a PRIM test, then the IST if the ray is, or has just become,
// in IST (one iteration of its leaf loop).
fn step_leaf() {
    if (s.state == ST_PRIM) {
        step_prim();
    }
    if (s.state == ST_IST) {
        step_ist();
    }
}

// SHD: the ray goes to the shaders.
fn finish_ray() {
    var h: HitRecord;
    h.t = select(-1.0, s.hit_t, s.has_hit == 1u);
    h.prim = select(0xffffffffu, s.hit_prim, s.has_hit == 1u);
    h.id = select(0xffffffffu, s.hit_id, s.has_hit == 1u);
    h.beta = s.hit_beta;
    h.gamma = s.hit_gamma;
    h.trv = s.trv;
    h.ist = s.ist;
    h.restarts = s.restarts;
    h.node_fetches = s.node_f;
    h.prim_fetches = s.prim_f;
    h.tri_fetches = s.tri_f;
    h.discards = s.discards;
    hits[s.ray - 1u] = h;
    finished = finished + 1u;
    s.ray = 0u;
}

// The slot's short stack in and out of `stacks`, its `len` live entries only: moving all 16
// entries per slot at every dispatch through llvmpipe's lane-by-lane loads costs more.
fn load_stack(slot: u32) {
    stk.top = stacks[slot].top;
    stk.len = stacks[slot].len;
    var j = stk.top;
    for (var i = 0u; i < stk.len; i = i + 1u) {
        iters = iters + 1u;
        j = select(j - 1u, stack_cap - 1u, j == 0u);
        stk.e[min(j, 15u)] = stacks[slot].e[min(j, 15u)];
    }
}

fn store_stack(slot: u32) {
    stacks[slot].top = stk.top;
    stacks[slot].len = stk.len;
    var j = stk.top;
    for (var i = 0u; i < stk.len; i = i + 1u) {
        iters = iters + 1u;
        j = select(j - 1u, stack_cap - 1u, j == 0u);
        stacks[slot].e[min(j, 15u)] = stk.e[min(j, 15u)];
    }
}

@compute @workgroup_size(FAST_WG)
fn trace_fast(@builtin(global_invocation_id) gid: vec3<u32>) {
    let slot = gid.x;
    stack_cap = STACK_SIZE;
    let root = load_node(0u);
    root_link = root.link;
    root_info = root.info;
    s = slots[slot];
    stk = stacks[slot];
    if (s.ray != 0u) {
        resume_ray();
    }
    iters = 0u;
    finished = 0u;
    loop {
        if (iters >= BUDGET) {
            break;
        }
        iters = iters + 1u;
        if (s.ray == 0u) {
            // Dynamic ray fetching, a batch of FAST_BATCH rays per atomic: one contended
            // atomic per ray costs more than tracing a ray that misses everything.
            var next = s.next;
            var end = s.end_batch;
            if (next >= end) {
                next = atomicAdd(&control[CTL_QUEUE], FAST_BATCH);
                end = min(next + FAST_BATCH, params.ray_count);
            }
            if (next >= params.ray_count) {
                s.next = next;
                s.end_batch = end;
                break;
            }
            start_ray(next);
            s.next = next + 1u;
            s.end_batch = end;
        }
        // The ray to its end (or the budget's), while-while (Aila and Laine 2009): inner nodes
        // until every lane of the SIMD batch has left them, then leaves until every lane has.
        // llvmpipe runs the code of every branch and every loop body at least once for the
        // whole batch, so each phase's code runs only while some lane needs it, and the ray
        // fetch and the hit write above and below run once per ray, not once per phase.
        // `iters` counts for the SIMD batch: llvmpipe's cap counts the batch's passes, which the
        // busiest lane's count bounds only with one pass more for each loop that no lane of the
        // batch takes (here the ray loop and the two phase loops: 3 per ray-loop pass); the host
        // then allows the budget once per lane of a batch.
        iters = iters + 1u;
        loop {
            if (s.state == ST_SHD || iters >= BUDGET) {
                break;
            }
            iters = iters + 3u;
            loop {
                if (!(s.state == ST_TRV || s.state == ST_POP) || iters >= BUDGET) {
                    break;
                }
                iters = iters + 1u;
                step_trv();
            }
            loop {
                if (!(s.state == ST_PRIM || s.state == ST_IST) || iters >= BUDGET) {
                    break;
                }
                iters = iters + 1u;
                step_leaf();
            }
        }
        if (s.state == ST_SHD) {
            finish_ray();
        }
    }
    stacks[slot] = stk;
    slots[slot] = s;
    atomicAdd(&control[CTL_FINISHED], finished);
    atomicMax(&control[CTL_LOOPS], iters);
}

// ---- The emulated T&I unit ----------------------------------------------------------------

// At most 512 ray slots per T&I unit (the paper's 16 x 32).
const MAX_WG: u32 = 512u;
// One bit per slot: empty at the start of this round (set by the slots, cleared by the refill).
var<workgroup> empty_mask: array<atomic<u32>, 16>;
var<workgroup> assign: array<u32, MAX_WG>;
var<workgroup> wg_cursor: u32;
var<workgroup> wg_flag: u32;
// `wg_flag` when the dispatch's budget or the round log is spent.
const STOP: u32 = 0xffffffffu;
// The IST queue (IST_CAP): one bit per slot that asks for a ticket this round, and after the
// count the bits and the tickets handed out before each word; the queue's (next, served)
// tickets at the start of the round.
var<workgroup> ist_mask: array<atomic<u32>, 16>;
var<workgroup> ist_bits: array<u32, 16>;
var<workgroup> ist_rank: array<u32, 16>;
var<workgroup> wg_queue: vec2<u32>;
// Invocation 0's copy of the queue's (next, served) tickets.
var<private> queue: vec2<u32>;

// The IST queue (twin: `IstQueue::grant` in src/golden/unit.rs), in two parts around the
// round's barrier, so that it adds none to the round. Invocation 0, after the barrier: the
// slots that asked (`ist_mask`) take tickets in slot order, and the IST_CAP oldest tickets are
// granted; `queue` moves on. Every slot, after the uniform load: its ticket, and whether it is
// granted its IST pass in the next round.
fn ist_queue_count(n: u32) {
    var acc = 0u;
    for (var w = 0u; w < (n + 31u) / 32u; w = w + 1u) {
        iters = iters + 1u;
        let m = atomicExchange(&ist_mask[w], 0u);
        ist_bits[w] = m;
        ist_rank[w] = acc;
        acc = acc + countOneBits(m);
    }
    wg_queue = queue;
    let next = queue.x + acc;
    queue = vec2<u32>(next, queue.y + min(IST_CAP, next - queue.y));
}

fn ist_queue_grant(lid: u32, wants: bool) -> bool {
    let start = wg_queue;
    if (wants && s.ticket == 0u) {
        let w = lid >> 5u;
        s.ticket = start.x + ist_rank[w] + countOneBits(ist_bits[w] & ((1u << (lid & 31u)) - 1u)) + 1u;
    }
    return wants && s.ticket - 1u - start.y < IST_CAP;
}

// A slot's round-log record: the byte addresses of its TRV fetch and its two IST fetches, and
// their sizes in bytes (0: none) packed with the `fresh` bit (the ray's first round, which
// ends the slot's cache-data reuse): x = TRV address, y = IST address, z = IST primAABB
// address, w = TRV bytes | IST bytes << 8 | primAABB bytes << 16 | fresh << 24.
fn log_record(fresh: bool) -> vec4<u32> {
    let w = trv_fetch.y | (ist_fetch0.y << 8u) | (ist_fetch1.y << 16u) | (select(0u, 1u, fresh) << 24u);
    return vec4<u32>(trv_fetch.x, ist_fetch0.x, ist_fetch1.x, w);
}

// The j-th ray of unit u: chunks of `chunk` rays, dealt round-robin.
fn unit_ray(u: u32, j: u32) -> u32 {
    let c = u + (j / params.chunk) * params.units;
    return c * params.chunk + j % params.chunk;
}

// The dealer (invocation 0 of a T&I unit): the unit's next rays go to the slots whose bits are
// set in `empty_mask`, in slot order, from `cursor` on. Writes `assign`, `wg_cursor` and
// `wg_flag` (the slots busy afterwards). The slots set their bits with an order-free OR; the
// walk over the set bits costs a step per empty slot, not per slot.
fn deal(unit: u32, n: u32, cursor: u32) {
    var rank = 0u;
    var busy = n;
    // unit_ray(unit, cursor + rank), stepped along without divisions.
    var r = unit_ray(unit, cursor);
    var in_chunk = cursor % params.chunk;
    let jump = (params.units - 1u) * params.chunk;
    for (var w = 0u; w < (n + 31u) / 32u; w = w + 1u) {
        iters = iters + 1u;
        var m = atomicExchange(&empty_mask[w], 0u);
        while (m != 0u) {
            iters = iters + 1u;
            let k = w * 32u + countTrailingZeros(m);
            m = m & (m - 1u);
            busy = busy - 1u;
            rank = rank + 1u;
            var a = 0u;
            if (r < params.ray_count) {
                a = r + 1u;
                busy = busy + 1u;
            }
            r = r + 1u;
            in_chunk = in_chunk + 1u;
            if (in_chunk == params.chunk) {
                in_chunk = 0u;
                r = r + jump;
            }
            assign[k] = a;
        }
    }
    wg_cursor = cursor + rank;
    wg_flag = busy;
}

@compute @workgroup_size(TRV_UNITS * SLOTS)
fn trace_emulate(@builtin(local_invocation_index) lid: u32, @builtin(workgroup_id) wid: vec3<u32>) {
    let unit = wid.x;
    let n = TRV_UNITS * SLOTS;
    let slot = unit * n + lid;
    let units = params.units;
    let guard = ctl_trace_guard(units, unit);
    // The round log still holds rounds the caches have not seen: wait for `replay_caches`
    // (the host dispatches it after every emulate dispatch).
    if (lid == 0u) {
        wg_flag = select(0u, 1u, atomicLoad(&control[ctl_log_done(units, unit)]) != atomicLoad(&control[ctl_log_rounds(units, unit)]));
    }
    if (workgroupUniformLoad(&wg_flag) != 0u) {
        atomicAdd(&control[guard + 2u], 1u);
        return;
    }
    stack_cap = STACK_SIZE;
    let root = load_node(0u);
    root_link = root.link;
    root_info = root.info;
    s = slots[slot];
    iters = 0u;
    load_stack(slot);
    if (s.ray != 0u) {
        resume_ray();
    }
    finished = 0u;
    if (lid < 16u) {
        atomicStore(&empty_mask[lid], 0u);
    }
    if (TIMED) {
        replay = Replay(unit, params.reuse != 0u, params.unit_words, params.ready_at);
        replay_begin(lid);
        // Its loops and replay_end's.
        iters = iters + 2u * SLOTS + C_COUNT + 2u;
    }
    workgroupBarrier();
    var cursor = atomicLoad(&control[ctl_cursor(units, unit)]);
    var rounds = 0u;
    // Prologue: the slots empty at the start of the dispatch get their rays.
    let first_empty = s.ray == 0u;
    if (first_empty) {
        atomicOr(&empty_mask[lid >> 5u], 1u << (lid & 31u));
    }
    workgroupBarrier();
    if (lid == 0u) {
        deal(unit, n, cursor);
    }
    var flag = workgroupUniformLoad(&wg_flag);
    cursor = wg_cursor;
    if (first_empty && assign[lid] != 0u) {
        start_ray(assign[lid] - 1u);
    }
    var round_start = iters;
    var round_max = 0u;
    let log_base = unit * params.round_cap * n + lid;
    queue = vec2<u32>(0u);
    var stalls = 0u;
    var waits = 0u;
    // The global index of this dispatch's first round: every logged round has been replayed.
    var now = 0u;
    if (TIMED) {
        now = atomicLoad(&control[ctl_replayed(units, unit)]);
    }
    if (IST_CAP != 0u && lid == 0u) {
        queue = vec2<u32>(atomicLoad(&control[ctl_ist_next(units, unit)]), atomicLoad(&control[ctl_ist_served(units, unit)]));
    }
    // A round: every busy slot makes one pipeline pass and logs its accesses, while the dealer
    // hands the slots that are free after this round their next rays.
    loop {
        if (flag == 0u) {
            break;
        }
        iters = iters + 1u;
        trv_fetch = vec2<u32>(0u);
        ist_fetch0 = vec2<u32>(0u);
        ist_fetch1 = vec2<u32>(0u);
        // A ray's first round is the one before which it has made no step (emulate always
        // counts them).
        let fresh = s.ray != 0u && s.trv + s.ist == 0u;
        // Waiting for a block in the TRV unit's ray accumulation buffer: no pass this round.
        let waiting = TIMED && slot_ready[slot] > now + rounds;
        if (waiting && s.ray != 0u) {
            waits = waits + 1u;
        }
        if (s.ray != 0u && !waiting) {
            // The IST pass the queue granted in the last round, then the TRV pipeline's pass.
            if (s.granted != 0u) {
                s.granted = 0u;
                s.ticket = 0u;
                step_ist();
            }
            step_trv_pipe();
        }
        round_log[log_base + select(rounds * n, 0u, TIMED)] = log_record(fresh);
        // Free after this round: idle, or finishing now.
        let leaving = s.ray == 0u || s.state == ST_SHD;
        if (leaving) {
            atomicOr(&empty_mask[lid >> 5u], 1u << (lid & 31u));
        }
        if (s.ray != 0u && s.state == ST_SHD) {
            finish_ray();
        }
        // Waiting for the IST: asks for a ticket if it has none. A granted ray keeps its grant
        // while it waits for a block.
        let wants = s.ray != 0u && s.state == ST_IST && s.granted == 0u;
        if (IST_CAP != 0u && wants && s.ticket == 0u) {
            atomicOr(&ist_mask[lid >> 5u], 1u << (lid & 31u));
        }
        // The round's global index (the accumulation buffers' clock).
        let round_now = now + rounds;
        rounds = rounds + 1u;
        if (TIMED) {
            storageBarrier();
        }
        workgroupBarrier();
        // With the waits the next round depends on this one's caches: the TRV L1s now, the
        // IST L1 and the L2 after the dealer's barrier.
        if (TIMED && lid < TRV_UNITS) {
            replay_trv_l1(lid, unit * n, round_now);
        }

        // Stop when the round log is full, or before a round is likely to run past the budget:
        // twice the longest round so far, or `round_worst`'s bound scaled down (the host
        // detects and retries a dispatch that was cut anyway). Else deal the next round's rays.
        // Invocation 0 counts the most loop iterations: every invocation's, and the dealer's.
        if (lid == 0u) {
            if (TIMED) {
                // The caches' sections as llvmpipe counts them (tni_caches.wgsl): the TRV L1s'
                // (their bound, which this invocation's own has set) and the IST L1's and the
                // L2's of the round before.
                iters = iters + replay_ticks();
            }
            round_max = max(round_max, iters - round_start);
            round_start = iters;
            let spent = iters + max(2u * round_max, params.round_worst) > params.budget;
            if (spent || (!TIMED && rounds == params.round_cap)) {
                wg_flag = STOP;
            } else {
                deal(unit, n, cursor);
            }
            if (IST_CAP != 0u) {
                ist_queue_count(n);
            }
        }
        if (TIMED) {
            storageBarrier();
        }
        flag = workgroupUniformLoad(&wg_flag);
        if (TIMED) {
            replay_ist_l2(lid, round_now);
        }
        var granted = wants;
        if (IST_CAP != 0u) {
            granted = ist_queue_grant(lid, wants);
        }
        s.granted = select(s.granted, 1u, granted);
        if (wants && !granted) {
            stalls = stalls + 1u;
        }
        if (flag == STOP) {
            break;
        }
        cursor = wg_cursor;
        if (leaving && assign[lid] != 0u) {
            start_ray(assign[lid] - 1u);
        }
    }
    store_stack(slot);
    slots[slot] = s;
    if (TIMED) {
        replay_end(lid);
    }
    if (lid == 0u) {
        atomicStore(&control[ctl_cursor(units, unit)], cursor);
        atomicStore(&control[ctl_log_done(units, unit)], 0u);
        // With TIMED the log is replayed already.
        atomicStore(&control[ctl_log_rounds(units, unit)], select(rounds, 0u, TIMED));
        if (TIMED) {
            atomicStore(&control[ctl_replayed(units, unit)], now + rounds);
        }
        atomicStore(&control[ctl_ist_next(units, unit)], queue.x);
        atomicStore(&control[ctl_ist_served(units, unit)], queue.y);
    }
    atomicAdd(&control[CTL_FINISHED], finished);
    if (stalls != 0u) {
        atomicAdd(&control[ctl_ist_stalls(units, unit)], stalls);
    }
    if (waits != 0u) {
        atomicAdd(&control[ctl_memory_waits(units, unit)], waits);
    }
    atomicAdd(&control[guard], rounds);
    if (lid == 0u) {
        atomicAdd(&control[guard + 1u], rounds * n);
    }
    atomicAdd(&control[guard + 2u], 1u);
    atomicMax(&control[CTL_LOOPS], iters);
}
