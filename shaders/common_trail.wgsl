// The restart trail and the short stack (Laine 2010). Twin: src/golden/trail.rs.

fn trail_bit(d: u32) -> u32 {
    return 1u << (32u - d);
}

// The node at depth d (>= 1) is finished. Returns the new trail and the depth of the level
// whose second child comes next, or depth 0 when the traversal is finished.
fn trail_pop(trail: u32, d: u32) -> vec2<u32> {
    let bit = trail_bit(d);
    let t = (trail & ~(bit - 1u)) + bit;
    if (t == 0u) {
        return vec2<u32>(0u, 0u);
    }
    return vec2<u32>(t, 32u - countTrailingZeros(t));
}

// The short stack: `cap` (0..16) entries, the newest in e[0], whose bottom entry is dropped
// when it is full. An entry is (link, meta, depth) of a far child, kept in two words:
// (link, meta | depth << STACK_DEPTH_SHIFT), as meta's count is below 1 << 25 (a leaf's
// triangles, at most `BuildParams::max_leaf`) and depth at most 32, and bit 31 is SATO's.
// Push and pop shift the entries by one with constant indices (the twin keeps a ring: the same
// entries come out): through a per-lane index llvmpipe reads and writes a private array lane by
// lane, a branch per lane, and that cost more than these whole-vector moves, which in two words
// an entry take a third fewer registers and blends than in three. `cap` is a constant in the
// kernels, so that the shifts past it fold away. The shifts are written out: as a loop over k,
// which llvmpipe does not unroll, the index is a variable again and `fast` ran 2.5-3.9x slower
// (cloth, 960x600, 2026-12-21).
struct ShortStack {
    e: array<vec2<u32>, 16>,
    len: u32,
}

// Twin: `golden::trail::STACK_DEPTH_SHIFT`.
const STACK_DEPTH_SHIFT: u32 = 25u;
// Bits 25..30 of an entry's second word.
const STACK_DEPTH_BITS: u32 = 0x7e000000u;

fn stack_pack(e: vec3<u32>) -> vec2<u32> {
    return vec2<u32>(e.x, e.y | (e.z << STACK_DEPTH_SHIFT));
}

fn stack_unpack(p: vec2<u32>) -> vec3<u32> {
    return vec3<u32>(p.x, p.y & ~STACK_DEPTH_BITS, (p.y & STACK_DEPTH_BITS) >> STACK_DEPTH_SHIFT);
}

// Pushes; returns true when an entry was discarded (or, with cap 0, the pushed one).
fn stack_push(s: ptr<private, ShortStack>, cap: u32, e: vec3<u32>) -> bool {
    if (cap == 0u) {
        return true;
    }
    if (cap > 15u) {
        (*s).e[15] = (*s).e[14];
    }
    if (cap > 14u) {
        (*s).e[14] = (*s).e[13];
    }
    if (cap > 13u) {
        (*s).e[13] = (*s).e[12];
    }
    if (cap > 12u) {
        (*s).e[12] = (*s).e[11];
    }
    if (cap > 11u) {
        (*s).e[11] = (*s).e[10];
    }
    if (cap > 10u) {
        (*s).e[10] = (*s).e[9];
    }
    if (cap > 9u) {
        (*s).e[9] = (*s).e[8];
    }
    if (cap > 8u) {
        (*s).e[8] = (*s).e[7];
    }
    if (cap > 7u) {
        (*s).e[7] = (*s).e[6];
    }
    if (cap > 6u) {
        (*s).e[6] = (*s).e[5];
    }
    if (cap > 5u) {
        (*s).e[5] = (*s).e[4];
    }
    if (cap > 4u) {
        (*s).e[4] = (*s).e[3];
    }
    if (cap > 3u) {
        (*s).e[3] = (*s).e[2];
    }
    if (cap > 2u) {
        (*s).e[2] = (*s).e[1];
    }
    if (cap > 1u) {
        (*s).e[1] = (*s).e[0];
    }
    (*s).e[0] = stack_pack(e);
    if ((*s).len == cap) {
        return true;
    }
    (*s).len = (*s).len + 1u;
    return false;
}

// Pops into `out`; false when empty.
fn stack_pop(s: ptr<private, ShortStack>, cap: u32, out: ptr<function, vec3<u32>>) -> bool {
    if ((*s).len == 0u) {
        return false;
    }
    (*s).len = (*s).len - 1u;
    *out = stack_unpack((*s).e[0]);
    if (cap > 1u) {
        (*s).e[0] = (*s).e[1];
    }
    if (cap > 2u) {
        (*s).e[1] = (*s).e[2];
    }
    if (cap > 3u) {
        (*s).e[2] = (*s).e[3];
    }
    if (cap > 4u) {
        (*s).e[3] = (*s).e[4];
    }
    if (cap > 5u) {
        (*s).e[4] = (*s).e[5];
    }
    if (cap > 6u) {
        (*s).e[5] = (*s).e[6];
    }
    if (cap > 7u) {
        (*s).e[6] = (*s).e[7];
    }
    if (cap > 8u) {
        (*s).e[7] = (*s).e[8];
    }
    if (cap > 9u) {
        (*s).e[8] = (*s).e[9];
    }
    if (cap > 10u) {
        (*s).e[9] = (*s).e[10];
    }
    if (cap > 11u) {
        (*s).e[10] = (*s).e[11];
    }
    if (cap > 12u) {
        (*s).e[11] = (*s).e[12];
    }
    if (cap > 13u) {
        (*s).e[12] = (*s).e[13];
    }
    if (cap > 14u) {
        (*s).e[13] = (*s).e[14];
    }
    if (cap > 15u) {
        (*s).e[14] = (*s).e[15];
    }
    return true;
}
