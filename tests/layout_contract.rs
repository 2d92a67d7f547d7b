//! The contract between the WGSL kernels and the host, checked by reflecting the WGSL modules
//! with naga (no GPU needed):
//! - every Rust mirror of a WGSL struct (`hart::gpu::layout::mirrors`) has the struct's member
//!   names, offsets and sizes, and its size;
//! - the T&I control-word layout (`CTL_*` in tni_control.wgsl) equals `gpu::tni::control`;
//! - the cache counter indices (`C_*` in tni_caches.wgsl) equal `gpu::tni::counter`;
//! - the kernel-private slot records fit the bytes the host allocates for them.

use hart::gpu::layout::mirrors;
use hart::gpu::shaders;
use hart::gpu::tni::{control, counter};
use naga::{Module, TypeInner};

fn parse(what: &str, src: &str) -> Module {
    naga::front::wgsl::parse_str(src).unwrap_or_else(|e| panic!("{what}: {}", e.emit_to_string(src)))
}

/// The value of the module's `const NAME: u32`.
fn const_u32(m: &Module, name: &str) -> u32 {
    let (_, c) = m
        .constants
        .iter()
        .find(|(_, c)| c.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("no constant {name}"));
    match m.global_expressions[c.init] {
        naga::Expression::Literal(naga::Literal::U32(v)) => v,
        ref e => panic!("{name} is not a u32 literal: {e:?}"),
    }
}

#[test]
fn rust_mirrors_have_the_layout_of_their_wgsl_structs() {
    let list = mirrors();
    assert!(list.len() >= 13);
    for (module, src, rust) in list {
        let m = parse(module, &src);
        let (ty, _) =
            m.types.iter().find(|(_, t)| t.name.as_deref() == Some(rust.wgsl)).map(|(h, t)| (t, h)).unwrap_or_else(
                || panic!("{module}.wgsl declares no struct {} (mirrored by {})", rust.wgsl, rust.rust),
            );
        let TypeInner::Struct { members, span } = &ty.inner else {
            panic!("{} in {module} is not a struct", rust.wgsl)
        };
        let what = format!("{} (Rust {}) in {module}", rust.wgsl, rust.rust);
        let wgsl: Vec<(String, usize, usize)> = members
            .iter()
            .map(|mb| {
                let size = m.types[mb.ty].inner.size(m.to_ctx()) as usize;
                (mb.name.clone().unwrap_or_default(), mb.offset as usize, size)
            })
            .collect();
        let host: Vec<(String, usize, usize)> = rust.fields.iter().flat_map(|f| f.members()).collect();
        assert_eq!(host, wgsl, "{what}: members (name, offset, size)");
        assert_eq!(rust.size, *span as usize, "{what}: size");
    }
}

#[test]
fn the_control_words_are_laid_out_alike() {
    for (module, src) in [("tni", shaders::one_page(&shaders::tni())), ("tni_caches", shaders::tni_caches())] {
        let m = parse(module, &src);
        for (name, host) in [
            ("CTL_QUEUE", control::QUEUE),
            ("CTL_FINISHED", control::FINISHED),
            ("CTL_LOOPS", control::LOOPS),
            ("CTL_HEADER", control::HEADER),
            ("CTL_CURSOR", control::CURSOR),
            ("CTL_TRACE_GUARD", control::TRACE_GUARD),
            ("CTL_LOG_ROUNDS", control::LOG_ROUNDS),
            ("CTL_LOG_DONE", control::LOG_DONE),
            ("CTL_REPLAY_GUARD", control::REPLAY_GUARD),
            ("CTL_IST_NEXT", control::IST_NEXT),
            ("CTL_IST_SERVED", control::IST_SERVED),
            ("CTL_IST_STALLS", control::IST_STALLS),
            ("CTL_REPLAYED", control::REPLAYED),
            ("CTL_MEMORY_WAITS", control::MEMORY_WAITS),
            ("CTL_NEXT_TRV", control::NEXT_TRV),
            ("CTL_TRV_CURSOR", control::TRV_CURSOR),
            ("CTL_MAX_TRV", control::MAX_TRV),
            ("CTL_SECTIONS", control::SECTIONS),
            ("CTL_GUARD_WORDS", control::GUARD_WORDS),
        ] {
            assert_eq!(const_u32(&m, name), host, "{module}: {name}");
        }
    }
    // The sections tile the words without overlap: each guard section holds GUARD_WORDS per
    // unit, the others one, and the last ends at `words`.
    for units in [1u32, 3, 6, 64] {
        let mut owner = vec![None; control::words(units) as usize];
        let mut claim = |w: usize, what: &str| {
            assert!(owner[w].is_none(), "{units} units: word {w} is {:?} and {what}", owner[w]);
            owner[w] = Some(what.to_string());
        };
        for h in 0..control::HEADER as usize {
            claim(h, "header");
        }
        for u in 0..units {
            claim(control::word(control::CURSOR, units, u), "cursor");
            claim(control::word(control::LOG_ROUNDS, units, u), "log rounds");
            claim(control::word(control::LOG_DONE, units, u), "log done");
            claim(control::word(control::IST_NEXT, units, u), "IST next");
            claim(control::word(control::IST_SERVED, units, u), "IST served");
            claim(control::word(control::IST_STALLS, units, u), "IST stalls");
            claim(control::word(control::REPLAYED, units, u), "rounds replayed");
            claim(control::word(control::MEMORY_WAITS, units, u), "memory waits");
            claim(control::word(control::NEXT_TRV, units, u), "next TRV");
            for t in 0..control::MAX_TRV {
                claim(control::trv_cursor(units, u, t), "TRV cursor");
            }
            for g in 0..control::GUARD_WORDS as usize {
                claim(control::guard(control::TRACE_GUARD, units, u) + g, "trace guard");
                claim(control::guard(control::REPLAY_GUARD, units, u) + g, "replay guard");
            }
        }
        assert!(owner.iter().all(|o| o.is_some()), "{units} units: unused control words");
    }
}

#[test]
fn the_cache_counters_are_indexed_alike() {
    let m = parse("tni_caches", &shaders::tni_caches());
    let counters = [
        ("C_L1_HIT", counter::L1_HIT),
        ("C_L1_MISS", counter::L1_MISS),
        ("C_REUSE", counter::REUSE),
        ("C_L2_HIT", counter::L2_HIT),
        ("C_L2_MISS", counter::L2_MISS),
        ("C_L2_CONFLICT", counter::L2_CONFLICT),
        ("C_IST_HIT", counter::IST_HIT),
        ("C_IST_MISS", counter::IST_MISS),
        ("C_ROUNDS", counter::ROUNDS),
    ];
    for (name, host) in counters.iter().chain(&[("C_COUNT", counter::COUNT), ("C_STRIDE", counter::STRIDE)]) {
        assert_eq!(const_u32(&m, name) as usize, *host, "{name}");
    }
    // Every counter below the count, each index once, and the count within the stride.
    let mut idx: Vec<usize> = counters.iter().map(|c| c.1).collect();
    idx.sort();
    assert_eq!(idx, (0..counter::COUNT).collect::<Vec<_>>());
    const { assert!(counter::COUNT <= counter::STRIDE) };
}

/// The kernel-private per-slot state has no Rust mirror, but the host sizes its buffers: each
/// record must fit the bytes the host gives it (`gpu::tni::SLOT_BYTES`, `STACK_BYTES`).
#[test]
fn slot_buffers_hold_their_wgsl_records() {
    use hart::gpu::tni::{SLOT_BYTES, STACK_BYTES};
    let m = parse("tni", &shaders::one_page(&shaders::tni()));
    for (name, bytes) in [("Slot", SLOT_BYTES), ("ShortStack", STACK_BYTES)] {
        let span = m
            .types
            .iter()
            .find_map(|(_, t)| match (&t.name, &t.inner) {
                (Some(n), TypeInner::Struct { span, .. }) if n == name => Some(*span),
                _ => None,
            })
            .unwrap_or_else(|| panic!("tni.wgsl declares no struct {name}"));
        assert!(span as u64 <= bytes, "{name}: {span} bytes in WGSL, {bytes} in the host's buffers");
    }
}
