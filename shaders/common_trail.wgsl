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

// The short stack: a ring of `cap` (0..16) entries whose bottom entry is overwritten when it is
// full. An entry is (link, meta, depth) of a far child.
struct ShortStack {
    e: array<vec3<u32>, 16>,
    top: u32,
    len: u32,
}

// Pushes; returns true when an entry was discarded (or, with cap 0, the pushed one).
fn stack_push(s: ptr<private, ShortStack>, cap: u32, e: vec3<u32>) -> bool {
    if (cap == 0u) {
        return true;
    }
    (*s).e[min((*s).top, 15u)] = e;
    // A wrap by compare, not `% cap`: SIMD has no vector integer division (llvmpipe would
    // divide lane by lane).
    let next = (*s).top + 1u;
    (*s).top = select(next, 0u, next >= cap);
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
    (*s).top = select((*s).top - 1u, cap - 1u, (*s).top == 0u);
    (*s).len = (*s).len - 1u;
    *out = (*s).e[min((*s).top, 15u)];
    return true;
}
