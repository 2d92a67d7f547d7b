// A tags-only set-associative cache with LRU replacement (DESIGN §6): each set keeps its tags
// most recent first in `cache_tags` — a read-write storage array that the kernel including this
// file declares — `sets × ways` words from `base`. A tag is the block address plus one, so zero
// is an empty way. Twin: src/golden/cache.rs.

// Looks `block` up in set `block % sets`; moves it to the front. Returns true on a hit.
fn cache_access(base: u32, sets: u32, ways: u32, block: u32) -> bool {
    let s = base + (block % sets) * ways;
    let tag = block + 1u;
    var found = ways - 1u; // a miss replaces the least recent way
    var hit = false;
    for (var w = 0u; w < ways; w = w + 1u) {
        if (cache_tags[s + w] == tag) {
            found = w;
            hit = true;
            break;
        }
    }
    for (var w = found; w > 0u; w = w - 1u) {
        cache_tags[s + w] = cache_tags[s + w - 1u];
    }
    cache_tags[s] = tag;
    return hit;
}
