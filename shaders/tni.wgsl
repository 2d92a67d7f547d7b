// The T&I unit (paper §3.4, Fig. 6; DESIGN §5-§7): RD, TRV and IST as persistent threads.
// Twin: src/golden/tni.rs (the FSM, step for step) and src/golden/unit.rs (the emulated unit:
// ray slots, lock-step rounds, its round log). Prepended on the host: common_ray.wgsl,
// common_records.wgsl, common_trail.wgsl, the control words (`gpu::tni::control`), cache.wgsl,
// tni_caches.wgsl, and the structs and constants generated from Rust (`gpu::shaders`).
//
// Two entry points from one source:
// - `trace_fast`: one ray slot per invocation, rays fetched dynamically from a global queue;
//   no caches, no counters (unless COUNT).
// - `trace_emulate`: a workgroup is one T&I unit of TRV_UNITS x SLOTS ray slots; every round
//   each busy slot makes one pipeline pass and writes the round's accesses to the unit's round
//   log; the ray dispatcher (`deal`, DISPATCH) refills the empty slots from the unit's own ray
//   sequence (chunks of `chunk` rays dealt round-robin to the units), or each TRV unit's.
//   `replay_caches` (tni_replay.wgsl) then feeds
//   the logged rounds to the unit's caches in the defined order. Counters are a function of the
//   input only.
//
// Why the caches are a kernel of their own: llvmpipe (Mesa 22.3) runs both sides of every `if`
// with the lanes masked off, so code that a few invocations of 512 run costs every SIMD batch
// of the workgroup every round. Inside this kernel the cache phases took half its time. With
// the ray accumulation buffers' waits (TIMED) the next round depends on this round's caches,
// and a dispatch per round cost more than that: the kernel then replays each round itself
// with the phases of tni_caches.wgsl, 24 of its invocations at work, and each invocation plays
// up to four slots, so that fewer SIMD batches pass through the caches' code.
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

// `Params` is declared from Rust (`gpu::tni::Params`, see gpu::layout).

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
// Nodes, primAABBs and triAccels (or triVerts) as read-only storage textures of 16-byte texels,
// in rows of 1 << ROW_SHIFT (src/gpu/record_texture.rs: llvmpipe loads a storage buffer word by
// word and lane by lane, a texel as one 16-byte load per lane), read as pairs of vec4 by
// common_records.wgsl.
@group(0) @binding(1) var nodes_tex: texture_storage_2d<rgba32uint, read>;
@group(0) @binding(2) var prims_tex: texture_storage_2d<rgba32uint, read>;
@group(0) @binding(3) var tris_tex: texture_storage_2d<rgba32uint, read>;
// The rays (`Ray`, 32 bytes) and the hit records (`HitRecord`, 48 bytes) as vec4 words:
// llvmpipe loads and stores a storage buffer in a loop over the SIMD batch's lanes per
// load or store, so a record moved as two or three vec4 takes that many loops, where the
// structs would take one per member (twelve for a hit record).
@group(0) @binding(4) var<storage, read> rays: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read_write> hits: array<vec4<u32>>;
@group(0) @binding(6) var<storage, read_write> slots: array<Slot>;
// The control words: `gpu::tni::control`.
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
    return bitcast<vec4<f32>>(textureLoad(nodes_tex, texel_at(e)));
}

fn prims_ld(e: u32) -> vec4<f32> {
    return bitcast<vec4<f32>>(textureLoad(prims_tex, texel_at(e)));
}

fn tris_ld(e: u32) -> vec4<f32> {
    return bitcast<vec4<f32>>(textureLoad(tris_tex, texel_at(e)));
}

// A slot's state in three variables, which the FSM's functions below take by pointer (`sp`,
// `kp`, `rp`), so that one invocation can play several slots (trace_emulate with the waits):
// the slot, its short stack (in `stacks` between dispatches; a variable of its own, as naga 30's
// SPIR-V writer fails on a pointer to a struct member as a call argument) and its ray.
var<private> s: Slot;
var<private> stk: ShortStack;
// A slot's ray, with its reciprocal direction and parallel axes.
struct RayState {
    ray: Ray,
    inv: vec3<f32>,
    par: vec3<bool>,
}
var<private> rs: RayState;
// The accesses of the current step: (byte address, bytes); bytes 0 for none.
var<private> trv_fetch: vec2<u32>;
var<private> ist_fetch0: vec2<u32>;
var<private> ist_fetch1: vec2<u32>;
var<private> iters: u32;
// Rays this invocation finished in this dispatch (added to control[CTL_FINISHED] once, at the end).
var<private> finished: u32;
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

fn enter(sp: ptr<private, Slot>, kp: ptr<private, ShortStack>, rp: ptr<private, RayState>, link: u32, info: u32, depth: u32) {
    (*sp).link = link;
    (*sp).info = info;
    (*sp).depth = depth;
    let count = info & ~SATO;
    if (count == 0u) {
        (*sp).state = ST_TRV;
    } else {
        (*sp).cursor = link;
        (*sp).end = link + count;
        (*sp).state = leaf_state();
    }
}

// The current node is finished: where the ray goes next, as (link, info, depth, 1) — the
// stacked far child or, with the stack empty, the root again (a restart) — or w = 0 at the end.
// The kernels go there through one `go`: llvmpipe runs the code of every branch, so one
// `enter` at the end of a step costs less than one on each path.
fn next_after_pop(sp: ptr<private, Slot>, kp: ptr<private, ShortStack>, rp: ptr<private, RayState>) -> vec4<u32> {
    if ((*sp).depth == 0u) {
        return vec4<u32>(0u);
    }
    let r = trail_pop((*sp).trail, (*sp).depth);
    (*sp).trail = r.x;
    if (r.y == 0u) {
        return vec4<u32>(0u);
    }
    var e = vec3<u32>(0u);
    if (stack_pop(kp, STACK_SIZE, &e)) {
        return vec4<u32>(e, 1u);
    }
    if (COUNT) {
        (*sp).restarts = (*sp).restarts + 1u;
    }
    return vec4<u32>(root_link, root_info, 0u, 1u);
}

fn go(sp: ptr<private, Slot>, kp: ptr<private, ShortStack>, rp: ptr<private, RayState>, e: vec4<u32>) {
    if (e.w == 0u) {
        (*sp).state = ST_SHD;
    } else {
        enter(sp, kp, rp, e.x, e.y, e.z);
    }
}

fn pop_node(sp: ptr<private, Slot>, kp: ptr<private, ShortStack>, rp: ptr<private, RayState>) {
    go(sp, kp, rp, next_after_pop(sp, kp, rp));
}

fn advance(sp: ptr<private, Slot>, kp: ptr<private, ShortStack>, rp: ptr<private, RayState>) {
    (*sp).cursor = (*sp).cursor + 1u;
    if ((*sp).cursor == (*sp).end) {
        if (DEFER_POP) {
            (*sp).state = ST_POP;
        } else {
            pop_node(sp, kp, rp);
        }
    } else {
        (*sp).state = leaf_state();
    }
}

// The RD unit: a new ray in this slot. Fields are reset one by one: zeroing the whole slot,
// stack included, costs more than tracing a ray that misses.
fn start_ray(sp: ptr<private, Slot>, kp: ptr<private, ShortStack>, rp: ptr<private, RayState>, index: u32) {
    (*rp).ray = load_ray(index);
    (*rp).inv = ray_inv((*rp).ray.dir);
    (*rp).par = ray_par((*rp).ray.dir);
    (*sp).ray = index + 1u;
    (*sp).trail = 0u;
    (*sp).tmax = (*rp).ray.tmax;
    (*sp).has_hit = 0u;
    (*sp).hit_beta = 0.0;
    (*sp).hit_gamma = 0.0;
    (*sp).trv = 0u;
    (*sp).ist = 0u;
    (*sp).restarts = 0u;
    (*sp).node_f = 0u;
    (*sp).prim_f = 0u;
    (*sp).tri_f = 0u;
    (*sp).discards = 0u;
    (*sp).ticket = 0u;
    (*sp).granted = 0u;
    (*kp).len = 0u;
    enter(sp, kp, rp, root_link, root_info, 0u);
}

// Ray `index` from its two vec4 words.
fn load_ray(index: u32) -> Ray {
    let a = rays[2u * index];
    let b = rays[2u * index + 1u];
    return Ray(a.xyz, a.w, b.xyz, b.w);
}

// Reloads a slot's ray after a dispatch boundary.
fn resume_ray(sp: ptr<private, Slot>, kp: ptr<private, ShortStack>, rp: ptr<private, RayState>) {
    (*rp).ray = load_ray((*sp).ray - 1u);
    (*rp).inv = ray_inv((*rp).ray.dir);
    (*rp).par = ray_par((*rp).ray.dir);
}

// LCHD with TWO_PASS (emulate): the left child's box in this pass, the rest in RCHD's. 1 TRV step.
fn step_lchd(sp: ptr<private, Slot>, kp: ptr<private, ShortStack>, rp: ptr<private, RayState>) {
    let first = (*sp).link;
    trv_fetch = vec2<u32>(first * 32u, 32u);
    (*sp).trv = (*sp).trv + 1u;
    let l = load_node(first);
    let hl = ray_box((*rp).ray.origin, (*rp).inv, (*rp).par, (*rp).ray.tmin, (*sp).tmax, node_lo(l), node_hi(l));
    (*sp).lchd_near = bitcast<u32>(hl.x);
    (*sp).lchd_far = bitcast<u32>(hl.y);
    (*sp).state = ST_RCHD;
}

// TRV (with LCHD, RCHD, TRV_POST): visit an inner node. 2 TRV steps; with TWO_PASS this is the
// RCHD pass, 1 step. In the fast kernel also the deferred pop of a finished leaf (ST_POP), which
// is no TRV step.
fn step_trv(sp: ptr<private, Slot>, kp: ptr<private, ShortStack>, rp: ptr<private, RayState>) {
    var e: vec4<u32>;
    var pop = false;
    if (DEFER_POP && (*sp).state == ST_POP) {
        pop = true;
    } else {
        let first = (*sp).link;
        let l = load_node(first);
        let r = load_node(first + 1u);
        let hr = ray_box((*rp).ray.origin, (*rp).inv, (*rp).par, (*rp).ray.tmin, (*sp).tmax, node_lo(r), node_hi(r));
        var hl: vec2<f32>;
        if (TWO_PASS) {
            trv_fetch = vec2<u32>(first * 32u + 32u, 32u);
            (*sp).trv = (*sp).trv + 1u;
            hl = vec2<f32>(bitcast<f32>((*sp).lchd_near), bitcast<f32>((*sp).lchd_far));
        } else {
            trv_fetch = vec2<u32>(first * 32u, 64u);
            if (COUNT) {
                (*sp).trv = (*sp).trv + 2u;
            }
            hl = ray_box((*rp).ray.origin, (*rp).inv, (*rp).par, (*rp).ray.tmin, (*sp).tmax, node_lo(l), node_hi(l));
        }
        if (COUNT) {
            (*sp).node_f = (*sp).node_f + 1u;
        }
        let d = (*sp).depth + 1u;
        let bl = hl.x <= hl.y;
        let br = hr.x <= hr.y;
        if (bl && br) {
            var right_first = hr.x < hl.x;
            if (SHADOW) {
                right_first = ((*sp).info & SATO) != 0u;
            }
            // First and second child in visiting order, as selects (no struct select in WGSL).
            let a = vec4<u32>(select(l.link, r.link, right_first), select(l.info, r.info, right_first), d, 1u);
            let b = vec4<u32>(select(r.link, l.link, right_first), select(r.info, l.info, right_first), d, 1u);
            // The trail bit: the first child was finished before a restart; go to the second.
            let done_first = ((*sp).trail & trail_bit(d)) != 0u;
            if (!done_first) {
                let discarded = stack_push(kp, STACK_SIZE, b.xyz);
                if (discarded && COUNT) {
                    (*sp).discards = (*sp).discards + 1u;
                }
            }
            e = select(a, b, done_first);
        } else if (bl || br) {
            (*sp).trail = (*sp).trail | trail_bit(d);
            e = select(vec4<u32>(r.link, r.info, d, 1u), vec4<u32>(l.link, l.info, d, 1u), bl);
        } else {
            pop = true;
        }
    }
    if (pop) {
        e = next_after_pop(sp, kp, rp);
    }
    go(sp, kp, rp, e);
}

// PRIM: one ray-primAABB test of `p`, the primAABB at the cursor. 1 TRV step.
fn step_prim(sp: ptr<private, Slot>, kp: ptr<private, ShortStack>, rp: ptr<private, RayState>, p: PrimAabb) {
        let i = (*sp).cursor;
        trv_fetch = vec2<u32>(params.prim_base + i * 32u, 32u);
        if (COUNT) {
            (*sp).trv = (*sp).trv + 1u;
            (*sp).prim_f = (*sp).prim_f + 1u;
        }
        let h = ray_box((*rp).ray.origin, (*rp).inv, (*rp).par, (*rp).ray.tmin, (*sp).tmax, prim_lo(p), prim_hi(p));
        if (h.x <= h.y) {
            (*sp).state = ST_IST;
        } else {
            advance(sp, kp, rp);
        }
}

// IST: one Wald test (or one watertight test) of the triangle at the cursor; `p` is its
// primAABB (Wald's test takes n_u and n_v from it). 1 IST step.
fn step_ist(sp: ptr<private, Slot>, kp: ptr<private, ShortStack>, rp: ptr<private, RayState>, p: PrimAabb) {
        let i = (*sp).cursor;
        if (COUNT) {
            (*sp).ist = (*sp).ist + 1u;
            (*sp).tri_f = (*sp).tri_f + 1u;
        }
        var w: vec4<f32>;
        var id_k: u32;
        if (WATERTIGHT) {
            ist_fetch0 = vec2<u32>(params.tri_base + i * 48u, 48u);
            let va = tris_ld(3u * i);
            let vb = tris_ld(3u * i + 1u);
            let vc = tris_ld(3u * i + 2u);
            id_k = bitcast<u32>(va.w);
            w = watertight((*rp).ray.origin, (*rp).ray.dir, (*rp).ray.tmin, (*sp).tmax, va.xyz, vb.xyz, vc.xyz, id_k, params.zero);
        } else {
            if (!PRIM_AABB) {
                ist_fetch1 = vec2<u32>(params.prim_base + i * 32u + 24u, 8u);
            }
            ist_fetch0 = vec2<u32>(params.tri_base + i * 32u, 32u);
            let a = load_tri(i);
            id_k = a.id_k;
            w = wald((*rp).ray.origin, (*rp).ray.dir, (*rp).ray.tmin, (*sp).tmax, p.n_u, p.n_v, a, params.zero);
        }
        if (w.w == 1.0) {
            (*sp).has_hit = 1u;
            (*sp).hit_t = w.x;
            (*sp).hit_prim = i;
            (*sp).hit_id = id_k & 0x3fffffffu;
            (*sp).hit_beta = w.y;
            (*sp).hit_gamma = w.z;
            (*sp).tmax = w.x;
            if (SHADOW) {
                (*sp).state = ST_SHD;
                return;
            }
        }
        advance(sp, kp, rp);
}

// The TRV half of a round of the emulated unit for a slot: one pass through the TRV pipeline
// (a TRV, RCHD or PRIM step). The IST half comes first in the round, when the IST queue
// granted it in the round before (`trace_emulate`): the two pipelines work concurrently.
// Each step function is called once: llvmpipe inlines every call.
fn step_trv_pipe(sp: ptr<private, Slot>, kp: ptr<private, ShortStack>, rp: ptr<private, RayState>) {
    if (TWO_PASS && (*sp).state == ST_TRV) {
        step_lchd(sp, kp, rp);
    } else if ((*sp).state == ST_TRV || (*sp).state == ST_RCHD) {
        step_trv(sp, kp, rp);
    } else if ((*sp).state == ST_PRIM) {
        step_prim(sp, kp, rp, load_prim((*sp).cursor));
    }
}

// The fast kernel's leaf work: a PRIM test, then the IST if the ray is, or has just become,
// in IST (one iteration of its leaf loop). A PRIM hit leaves the cursor where it is, so both
// tests take one load of the primAABB: llvmpipe runs each texel fetch for the whole batch.
fn step_leaf(sp: ptr<private, Slot>, kp: ptr<private, ShortStack>, rp: ptr<private, RayState>) {
    let p = load_prim((*sp).cursor);
    if ((*sp).state == ST_PRIM) {
        step_prim(sp, kp, rp, p);
    }
    if ((*sp).state == ST_IST) {
        step_ist(sp, kp, rp, p);
    }
}

// SHD: the ray goes to the shaders: its `HitRecord`, word for word.
fn finish_ray(sp: ptr<private, Slot>, kp: ptr<private, ShortStack>, rp: ptr<private, RayState>) {
    let hit = (*sp).has_hit == 1u;
    let at = 3u * ((*sp).ray - 1u);
    let t = bitcast<u32>(select(-1.0, (*sp).hit_t, hit));
    let prim = select(0xffffffffu, (*sp).hit_prim, hit);
    let id = select(0xffffffffu, (*sp).hit_id, hit);
    hits[at] = vec4<u32>(t, prim, id, bitcast<u32>((*sp).hit_beta));
    hits[at + 1u] = vec4<u32>(bitcast<u32>((*sp).hit_gamma), (*sp).trv, (*sp).ist, (*sp).restarts);
    hits[at + 2u] = vec4<u32>((*sp).node_f, (*sp).prim_f, (*sp).tri_f, (*sp).discards);
    finished = finished + 1u;
    (*sp).ray = 0u;
}

// The slot's short stack in and out of `stacks`, its `len` live entries only (moving all 16
// entries per slot at every dispatch through llvmpipe's lane-by-lane loads costs more), each
// at a constant index (see ShortStack).
fn load_stack(sp: ptr<private, Slot>, kp: ptr<private, ShortStack>, rp: ptr<private, RayState>, slot: u32) {
    (*kp).len = stacks[slot].len;
    if (STACK_SIZE > 0u && (*kp).len > 0u) {
        (*kp).e[0] = stacks[slot].e[0];
    }
    if (STACK_SIZE > 1u && (*kp).len > 1u) {
        (*kp).e[1] = stacks[slot].e[1];
    }
    if (STACK_SIZE > 2u && (*kp).len > 2u) {
        (*kp).e[2] = stacks[slot].e[2];
    }
    if (STACK_SIZE > 3u && (*kp).len > 3u) {
        (*kp).e[3] = stacks[slot].e[3];
    }
    if (STACK_SIZE > 4u && (*kp).len > 4u) {
        (*kp).e[4] = stacks[slot].e[4];
    }
    if (STACK_SIZE > 5u && (*kp).len > 5u) {
        (*kp).e[5] = stacks[slot].e[5];
    }
    if (STACK_SIZE > 6u && (*kp).len > 6u) {
        (*kp).e[6] = stacks[slot].e[6];
    }
    if (STACK_SIZE > 7u && (*kp).len > 7u) {
        (*kp).e[7] = stacks[slot].e[7];
    }
    if (STACK_SIZE > 8u && (*kp).len > 8u) {
        (*kp).e[8] = stacks[slot].e[8];
    }
    if (STACK_SIZE > 9u && (*kp).len > 9u) {
        (*kp).e[9] = stacks[slot].e[9];
    }
    if (STACK_SIZE > 10u && (*kp).len > 10u) {
        (*kp).e[10] = stacks[slot].e[10];
    }
    if (STACK_SIZE > 11u && (*kp).len > 11u) {
        (*kp).e[11] = stacks[slot].e[11];
    }
    if (STACK_SIZE > 12u && (*kp).len > 12u) {
        (*kp).e[12] = stacks[slot].e[12];
    }
    if (STACK_SIZE > 13u && (*kp).len > 13u) {
        (*kp).e[13] = stacks[slot].e[13];
    }
    if (STACK_SIZE > 14u && (*kp).len > 14u) {
        (*kp).e[14] = stacks[slot].e[14];
    }
    if (STACK_SIZE > 15u && (*kp).len > 15u) {
        (*kp).e[15] = stacks[slot].e[15];
    }
}

fn store_stack(sp: ptr<private, Slot>, kp: ptr<private, ShortStack>, rp: ptr<private, RayState>, slot: u32) {
    stacks[slot].len = (*kp).len;
    if (STACK_SIZE > 0u && (*kp).len > 0u) {
        stacks[slot].e[0] = (*kp).e[0];
    }
    if (STACK_SIZE > 1u && (*kp).len > 1u) {
        stacks[slot].e[1] = (*kp).e[1];
    }
    if (STACK_SIZE > 2u && (*kp).len > 2u) {
        stacks[slot].e[2] = (*kp).e[2];
    }
    if (STACK_SIZE > 3u && (*kp).len > 3u) {
        stacks[slot].e[3] = (*kp).e[3];
    }
    if (STACK_SIZE > 4u && (*kp).len > 4u) {
        stacks[slot].e[4] = (*kp).e[4];
    }
    if (STACK_SIZE > 5u && (*kp).len > 5u) {
        stacks[slot].e[5] = (*kp).e[5];
    }
    if (STACK_SIZE > 6u && (*kp).len > 6u) {
        stacks[slot].e[6] = (*kp).e[6];
    }
    if (STACK_SIZE > 7u && (*kp).len > 7u) {
        stacks[slot].e[7] = (*kp).e[7];
    }
    if (STACK_SIZE > 8u && (*kp).len > 8u) {
        stacks[slot].e[8] = (*kp).e[8];
    }
    if (STACK_SIZE > 9u && (*kp).len > 9u) {
        stacks[slot].e[9] = (*kp).e[9];
    }
    if (STACK_SIZE > 10u && (*kp).len > 10u) {
        stacks[slot].e[10] = (*kp).e[10];
    }
    if (STACK_SIZE > 11u && (*kp).len > 11u) {
        stacks[slot].e[11] = (*kp).e[11];
    }
    if (STACK_SIZE > 12u && (*kp).len > 12u) {
        stacks[slot].e[12] = (*kp).e[12];
    }
    if (STACK_SIZE > 13u && (*kp).len > 13u) {
        stacks[slot].e[13] = (*kp).e[13];
    }
    if (STACK_SIZE > 14u && (*kp).len > 14u) {
        stacks[slot].e[14] = (*kp).e[14];
    }
    if (STACK_SIZE > 15u && (*kp).len > 15u) {
        stacks[slot].e[15] = (*kp).e[15];
    }
}

// A slot (`slot` of all slots) in from `slots` and `stacks`, and out, in both kernels.
fn load_slot(sp: ptr<private, Slot>, kp: ptr<private, ShortStack>, rp: ptr<private, RayState>, slot: u32) {
    *sp = slots[slot];
    load_stack(sp, kp, rp, slot);
    if ((*sp).ray != 0u) {
        resume_ray(sp, kp, rp);
    }
}

fn store_slot(sp: ptr<private, Slot>, kp: ptr<private, ShortStack>, rp: ptr<private, RayState>, slot: u32) {
    store_stack(sp, kp, rp, slot);
    slots[slot] = *sp;
}

// Invocations that take consecutive runs of FAST_BATCH rays from the queue and then trace
// neighbouring rays side by side (`batch_ray` in common_ray.wgsl): a warp of 32 lanes, and
// llvmpipe's SIMD batch of 8 within it.
const FAST_LANES: u32 = 32u;

@compute @workgroup_size(FAST_WG)
fn trace_fast(@builtin(global_invocation_id) gid: vec3<u32>) {
    let slot = gid.x;
    let root = load_node(0u);
    root_link = root.link;
    root_info = root.info;
    load_slot(&s, &stk, &rs, slot);
    iters = 0u;
    finished = 0u;
    loop {
        if (iters >= BUDGET) {
            break;
        }
        iters = iters + 1u;
        if (s.ray == 0u) {
            // Dynamic ray fetching, a run of FAST_BATCH queue places per atomic: one contended
            // atomic per ray costs more than tracing a ray that misses everything. The place
            // maps to a ray so that neighbouring lanes trace neighbouring rays (`batch_ray`):
            // with a run of consecutive rays per lane a batch's lanes would be 16 pixels apart,
            // their paths through the tree would diverge, and a SIMD batch runs until its
            // longest ray is done.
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
            start_ray(&s, &stk, &rs, batch_ray(next, FAST_BATCH, FAST_LANES, params.ray_count));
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
                step_trv(&s, &stk, &rs);
            }
            loop {
                if (!(s.state == ST_PRIM || s.state == ST_IST) || iters >= BUDGET) {
                    break;
                }
                iters = iters + 1u;
                step_leaf(&s, &stk, &rs);
            }
        }
        if (s.state == ST_SHD) {
            finish_ray(&s, &stk, &rs);
        }
    }
    store_slot(&s, &stk, &rs, slot);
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

fn ist_queue_grant(sp: ptr<private, Slot>, kp: ptr<private, ShortStack>, rp: ptr<private, RayState>, k: u32, wants: bool) -> bool {
    let start = wg_queue;
    if (wants && (*sp).ticket == 0u) {
        let w = k >> 5u;
        (*sp).ticket = start.x + ist_rank[w] + countOneBits(ist_bits[w] & ((1u << (k & 31u)) - 1u)) + 1u;
    }
    return wants && (*sp).ticket - 1u - start.y < IST_CAP;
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

// The ray dispatcher's policy (twin: `Dispatch` in src/golden/dispatch.rs): 0 slot order,
// 1 a sequence of SLOTS-ray groups per TRV unit, 2 one ray at a time to the TRV units in turn.
override DISPATCH: u32 = 0u;
const MAX_TRV: u32 = 64u;
// DISPATCH 1: each TRV unit's next position in its own sequence.
var<workgroup> trv_cursor: array<u32, MAX_TRV>;
// DISPATCH 2: the round's free slots of each TRV unit (TRV t's from t * SLOTS), their counts,
// and the TRV unit the next deal starts at.
var<workgroup> free_list: array<u32, MAX_WG>;
var<workgroup> free_count: array<u32, MAX_TRV>;
var<workgroup> next_trv: u32;

// The dealer (invocation 0 of a T&I unit): the free slots — those whose bits are set in
// `empty_mask` — get their rays by the DISPATCH policy. Writes `assign`, `wg_cursor` and
// `wg_flag` (the slots busy afterwards). The slots set their bits with an order-free OR.
fn deal(unit: u32, n: u32, cursor: u32) {
    if (DISPATCH == 1u) {
        deal_trv_groups(unit, n, cursor);
    } else if (DISPATCH == 2u) {
        deal_first_free(unit, n, cursor);
    } else {
        deal_slot_order(unit, n, cursor);
    }
}

// The j-th ray of TRV unit t of unit u, DISPATCH 1: groups of SLOTS rays dealt round-robin over
// every TRV unit of every T&I unit.
fn trv_ray(u: u32, t: u32, j: u32) -> u32 {
    let c = u * TRV_UNITS + t + (j / SLOTS) * params.units * TRV_UNITS;
    return c * SLOTS + j % SLOTS;
}

// DISPATCH 1 and 2: the round's free slots of each TRV unit into `free_list`, in slot order,
// and their counts; returns the most any TRV unit has.
fn collect_free(n: u32) -> u32 {
    for (var t = 0u; t < TRV_UNITS; t = t + 1u) {
        iters = iters + 1u;
        free_count[t] = 0u;
    }
    var most = 0u;
    for (var w = 0u; w < (n + 31u) / 32u; w = w + 1u) {
        iters = iters + 1u;
        var m = atomicExchange(&empty_mask[w], 0u);
        while (m != 0u) {
            iters = iters + 1u;
            let k = w * 32u + countTrailingZeros(m);
            m = m & (m - 1u);
            let t = k / SLOTS;
            free_list[t * SLOTS + free_count[t]] = k;
            free_count[t] = free_count[t] + 1u;
            most = max(most, free_count[t]);
        }
    }
    return most;
}

// DISPATCH 1: each free slot takes its TRV unit's next ray.
fn deal_trv_groups(unit: u32, n: u32, cursor: u32) {
    collect_free(n);
    var busy = n;
    for (var t = 0u; t < TRV_UNITS; t = t + 1u) {
        iters = iters + 1u;
        for (var i = 0u; i < free_count[t]; i = i + 1u) {
            iters = iters + 1u;
            let r = trv_ray(unit, t, trv_cursor[t]);
            trv_cursor[t] = trv_cursor[t] + 1u;
            var a = 0u;
            if (r < params.ray_count) {
                a = r + 1u;
            } else {
                busy = busy - 1u;
            }
            assign[free_list[t * SLOTS + i]] = a;
        }
    }
    wg_cursor = cursor;
    wg_flag = busy;
}

// DISPATCH 2: the unit's next rays, from `cursor` on, one to each TRV unit with a free slot in
// turn from `next_trv` (each its lowest free slot first), pass after pass; the next deal starts
// after the TRV unit served last.
fn deal_first_free(unit: u32, n: u32, cursor: u32) {
    let most = collect_free(n);
    var busy = n;
    var rank = 0u;
    var last = MAX_TRV;
    let start = next_trv;
    for (var i = 0u; i < most; i = i + 1u) {
        iters = iters + 1u;
        for (var s = 0u; s < TRV_UNITS; s = s + 1u) {
            iters = iters + 1u;
            var t = start + s;
            if (t >= TRV_UNITS) {
                t = t - TRV_UNITS;
            }
            if (i < free_count[t]) {
                let k = free_list[t * SLOTS + i];
                let r = unit_ray(unit, cursor + rank);
                rank = rank + 1u;
                last = t;
                var a = 0u;
                if (r < params.ray_count) {
                    a = r + 1u;
                } else {
                    busy = busy - 1u;
                }
                assign[k] = a;
            }
        }
    }
    if (last != MAX_TRV) {
        next_trv = select(last + 1u, 0u, last + 1u == TRV_UNITS);
    }
    wg_cursor = cursor + rank;
    wg_flag = busy;
}

// DISPATCH 0: the unit's next rays go to the free slots in slot order, from `cursor` on. The
// walk over the set bits costs a step per empty slot, not per slot.
fn deal_slot_order(unit: u32, n: u32, cursor: u32) {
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

// Emulate with TIMED: an invocation plays SLOTS_PER_INVOCATION slots (1, 2 or 4), `lid` and
// then every `wg`-th (the workgroup's size) after it, so that the caches' phases, which 24
// invocations run each round, pass through as many times fewer idle SIMD batches (llvmpipe runs
// every batch through all of the code). Each slot has its own variables, which the FSM's
// functions take by pointer: copying a slot's state in and out costs more than the idle batches.
override SLOTS_PER_INVOCATION: u32 = 1u;
var<private> s_b: Slot;
var<private> stk_b: ShortStack;
var<private> rs_b: RayState;
var<private> s_c: Slot;
var<private> stk_c: ShortStack;
var<private> rs_c: RayState;
var<private> s_d: Slot;
var<private> stk_d: ShortStack;
var<private> rs_d: RayState;
// This invocation's slot-rounds in the IST queue and waiting for a block.
var<private> stalls: u32;
var<private> waits: u32;

// The first part of a round for slot `k` of the unit (`slot` of all): its pass (unless it
// waits for a block), its round-log record at `log_at`, its end, and its asks for a new ray (a
// bit in `empty_mask`) and for an IST ticket.
fn round_pass(sp: ptr<private, Slot>, kp: ptr<private, ShortStack>, rp: ptr<private, RayState>, k: u32, slot: u32, log_at: u32, round_now: u32) {
    trv_fetch = vec2<u32>(0u);
    ist_fetch0 = vec2<u32>(0u);
    ist_fetch1 = vec2<u32>(0u);
    // A ray's first round is the one before which it has made no step (emulate always
    // counts them).
    let fresh = (*sp).ray != 0u && (*sp).trv + (*sp).ist == 0u;
    // Waiting for a block in the TRV unit's ray accumulation buffer: no pass this round.
    let waiting = TIMED && slot_ready[slot] > round_now;
    if (waiting && (*sp).ray != 0u) {
        waits = waits + 1u;
    }
    if ((*sp).ray != 0u && !waiting) {
        // The IST pass the queue granted in the last round, then the TRV pipeline's pass.
        if ((*sp).granted != 0u) {
            (*sp).granted = 0u;
            (*sp).ticket = 0u;
            step_ist(sp, kp, rp, load_prim((*sp).cursor));
        }
        step_trv_pipe(sp, kp, rp);
    }
    round_log[log_at] = log_record(fresh);
    if ((*sp).ray != 0u && (*sp).state == ST_SHD) {
        finish_ray(sp, kp, rp);
    }
    // Free after this round: idle, or finished now.
    ask_if_empty(sp, k);
    // Waiting for the IST: asks for a ticket if it has none. A granted ray keeps its grant
    // while it waits for a block.
    if (IST_CAP != 0u && ist_wants(sp) && (*sp).ticket == 0u) {
        atomicOr(&ist_mask[k >> 5u], 1u << (k & 31u));
    }
}

// The slot's ray waits for an IST pass.
fn ist_wants(sp: ptr<private, Slot>) -> bool {
    return (*sp).ray != 0u && (*sp).state == ST_IST && (*sp).granted == 0u;
}

// After the dealer: whether the IST queue grants slot `k` its pass in the next round.
fn round_grant(sp: ptr<private, Slot>, kp: ptr<private, ShortStack>, rp: ptr<private, RayState>, k: u32) {
    let wants = ist_wants(sp);
    var granted = wants;
    if (IST_CAP != 0u) {
        granted = ist_queue_grant(sp, kp, rp, k, wants);
    }
    (*sp).granted = select((*sp).granted, 1u, granted);
    if (wants && !granted) {
        stalls = stalls + 1u;
    }
}

// The ray the dealer gave slot `k`, if it is free.
fn round_refill(sp: ptr<private, Slot>, kp: ptr<private, ShortStack>, rp: ptr<private, RayState>, k: u32) {
    if ((*sp).ray == 0u && assign[k] != 0u) {
        start_ray(sp, kp, rp, assign[k] - 1u);
    }
}

// Slot `k`'s ask for a ray, when it has none (at the start of a dispatch, or after its round).
fn ask_if_empty(sp: ptr<private, Slot>, k: u32) {
    if ((*sp).ray == 0u) {
        atomicOr(&empty_mask[k >> 5u], 1u << (k & 31u));
    }
}

// A slot's parts of a dispatch and of a round, for `each_slot`.
const PART_LOAD: u32 = 0u;
const PART_ASK: u32 = 1u;
const PART_PASS: u32 = 2u;
const PART_GRANT: u32 = 3u;
const PART_REFILL: u32 = 4u;
const PART_STORE: u32 = 5u;

// Part `part` of slot `k` of the unit (`slot` of all); a round's log at `log_round`, its clock
// `round_now`. Every call passes a constant `part`, so that one case is left once inlined.
fn slot_part(sp: ptr<private, Slot>, kp: ptr<private, ShortStack>, rp: ptr<private, RayState>, part: u32, k: u32, slot: u32, log_round: u32, round_now: u32) {
    switch part {
        case PART_LOAD: {
            load_slot(sp, kp, rp, slot);
        }
        case PART_ASK: {
            ask_if_empty(sp, k);
        }
        case PART_PASS: {
            round_pass(sp, kp, rp, k, slot, log_round + k, round_now);
        }
        case PART_GRANT: {
            round_grant(sp, kp, rp, k);
        }
        case PART_REFILL: {
            round_refill(sp, kp, rp, k);
        }
        case PART_STORE, default: {
            store_slot(sp, kp, rp, slot);
        }
    }
}

// Part `part` of every slot this invocation plays: `lid` of the unit, then every workgroup-size-th
// slot after it (`base`: the unit's first slot of all).
fn each_slot(part: u32, lid: u32, base: u32, log_round: u32, round_now: u32) {
    let wg = TRV_UNITS * SLOTS / SLOTS_PER_INVOCATION;
    slot_part(&s, &stk, &rs, part, lid, base + lid, log_round, round_now);
    if (SLOTS_PER_INVOCATION >= 2u) {
        slot_part(&s_b, &stk_b, &rs_b, part, lid + wg, base + lid + wg, log_round, round_now);
    }
    if (SLOTS_PER_INVOCATION >= 4u) {
        slot_part(&s_c, &stk_c, &rs_c, part, lid + 2u * wg, base + lid + 2u * wg, log_round, round_now);
        slot_part(&s_d, &stk_d, &rs_d, part, lid + 3u * wg, base + lid + 3u * wg, log_round, round_now);
    }
}

@compute @workgroup_size(TRV_UNITS * SLOTS / SLOTS_PER_INVOCATION)
fn trace_emulate(@builtin(local_invocation_index) lid: u32, @builtin(workgroup_id) wid: vec3<u32>) {
    let unit = wid.x;
    let n = TRV_UNITS * SLOTS;
    let wg = n / SLOTS_PER_INVOCATION;
    // The unit's first slot of all.
    let slot = unit * n;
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
    emulate_load(lid, slot, unit, units);
    workgroupBarrier();
    var cursor = atomicLoad(&control[ctl_cursor(units, unit)]);
    var rounds = 0u;
    // Prologue: the slots empty at the start of the dispatch get their rays.
    each_slot(PART_ASK, lid, slot, 0u, 0u);
    workgroupBarrier();
    if (lid == 0u) {
        deal(unit, n, cursor);
    }
    var flag = workgroupUniformLoad(&wg_flag);
    cursor = wg_cursor;
    each_slot(PART_REFILL, lid, slot, 0u, 0u);
    var round_start = iters;
    var round_max = 0u;
    let log_base = unit * params.round_cap * n;
    queue = vec2<u32>(0u);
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
        // The round's global index (the accumulation buffers' clock).
        let round_now = now + rounds;
        let log_round = log_base + select(rounds * n, 0u, TIMED);
        each_slot(PART_PASS, lid, slot, log_round, round_now);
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
        each_slot(PART_GRANT, lid, slot, 0u, 0u);
        if (flag == STOP) {
            break;
        }
        cursor = wg_cursor;
        each_slot(PART_REFILL, lid, slot, 0u, 0u);
    }
    each_slot(PART_STORE, lid, slot, 0u, 0u);
    if (TIMED) {
        replay_end(lid);
    }
    if (lid == 0u) {
        emulate_store(unit, units, cursor, rounds, now);
    }
    emulate_report(lid, unit, units, rounds, wg);
}

// The start of an emulate dispatch, before its first barrier: the root, this invocation's
// slots and counters, the dealer's state and (TIMED) the caches' replay.
fn emulate_load(lid: u32, slot: u32, unit: u32, units: u32) {
    let root = load_node(0u);
    root_link = root.link;
    root_info = root.info;
    iters = 0u;
    each_slot(PART_LOAD, lid, slot, 0u, 0u);
    finished = 0u;
    stalls = 0u;
    waits = 0u;
    if (lid < 16u) {
        atomicStore(&empty_mask[lid], 0u);
    }
    if (DISPATCH == 1u && lid < TRV_UNITS) {
        trv_cursor[lid] = atomicLoad(&control[ctl_trv_cursor(units, unit, lid)]);
    }
    if (DISPATCH == 2u && lid == 0u) {
        next_trv = atomicLoad(&control[ctl_next_trv(units, unit)]);
    }
    if (TIMED) {
        replay = Replay(unit, params.reuse != 0u, params.unit_words, params.ready_at);
        replay_begin(lid);
        // Its loops and replay_end's.
        iters = iters + 2u * SLOTS + C_COUNT + 2u;
    }
}

// Invocation 0 at the end of an emulate dispatch: the unit's state for the next one (the
// dealer's, the round log's, the caches' clock, the IST queue's).
fn emulate_store(unit: u32, units: u32, cursor: u32, rounds: u32, now: u32) {
    atomicStore(&control[ctl_cursor(units, unit)], cursor);
    if (DISPATCH == 1u) {
        for (var t = 0u; t < TRV_UNITS; t = t + 1u) {
            iters = iters + 1u;
            atomicStore(&control[ctl_trv_cursor(units, unit, t)], trv_cursor[t]);
        }
    }
    if (DISPATCH == 2u) {
        atomicStore(&control[ctl_next_trv(units, unit)], next_trv);
    }
    atomicStore(&control[ctl_log_done(units, unit)], 0u);
    // With TIMED the log is replayed already.
    atomicStore(&control[ctl_log_rounds(units, unit)], select(rounds, 0u, TIMED));
    if (TIMED) {
        atomicStore(&control[ctl_replayed(units, unit)], now + rounds);
    }
    atomicStore(&control[ctl_ist_next(units, unit)], queue.x);
    atomicStore(&control[ctl_ist_served(units, unit)], queue.y);
}

// Every invocation at the end of an emulate dispatch: its counts, and the guard words.
fn emulate_report(lid: u32, unit: u32, units: u32, rounds: u32, wg: u32) {
    let guard = ctl_trace_guard(units, unit);
    atomicAdd(&control[CTL_FINISHED], finished);
    if (stalls != 0u) {
        atomicAdd(&control[ctl_ist_stalls(units, unit)], stalls);
    }
    if (waits != 0u) {
        atomicAdd(&control[ctl_memory_waits(units, unit)], waits);
    }
    atomicAdd(&control[guard], rounds);
    if (lid == 0u) {
        atomicAdd(&control[guard + 1u], rounds * wg);
    }
    atomicAdd(&control[guard + 2u], 1u);
    atomicMax(&control[CTL_LOOPS], iters);
}
