//! The contract between the WGSL kernels and the host, checked by reflecting WGSL with naga (no
//! GPU needed). The shared structs and constants are generated from Rust (`hart::gpu::layout`),
//! so these tests check the generator and what it feeds:
//! - naga lays out every generated struct as the Rust compiler laid out its type (member names,
//!   offsets, sizes, and the struct's size);
//! - no WGSL file declares a generated struct or constant again;
//! - the generated control-word constants and helpers are in the T&I kernels, and the sections
//!   tile the control words; the cache counter indices are distinct and within their stride;
//! - the kernel-private slot records fit the bytes the host allocates for them.

use hart::gpu::layout::declarations;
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
fn generated_structs_have_the_layout_of_their_rust_types() {
    let list = shaders::shared_structs();
    assert!(list.len() >= 20);
    let src = declarations(&list);
    let m = parse("the generated structs", &src);
    for rust in list {
        let ty = m
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some(rust.wgsl))
            .map(|(_, t)| t)
            .unwrap_or_else(|| panic!("no struct {} generated for {}", rust.wgsl, rust.rust));
        let TypeInner::Struct { members, span } = &ty.inner else { panic!("{} is not a struct", rust.wgsl) };
        let what = format!("{} (Rust {})", rust.wgsl, rust.rust);
        let wgsl: Vec<(String, usize, usize)> = members
            .iter()
            .map(|mb| {
                let size = m.types[mb.ty].inner.size(m.to_ctx()) as usize;
                (mb.name.clone().unwrap_or_default(), mb.offset as usize, size)
            })
            .collect();
        let host: Vec<(String, usize, usize)> = rust.fields.iter().flat_map(|f| f.members()).collect();
        assert_eq!(host, wgsl, "{what}: members (name, offset, size)\n{}", rust.declaration());
        assert_eq!(rust.size, *span as usize, "{what}: size");
    }
}

/// A Rust type that WGSL would lay out differently is caught: `[f32; 3]` followed by a scalar
/// packs in Rust but starts a 16-byte-aligned `vec3` in WGSL only when it follows a scalar.
#[test]
fn a_layout_that_wgsl_cannot_mirror_is_caught() {
    hart::wgsl_struct! {
        #[derive(Clone, Copy)]
        struct Misaligned {
            a: u32,
            b: [f32; 3],
        }
    }
    use hart::gpu::layout::WgslStruct;
    let l = Misaligned::LAYOUT;
    let m = parse("Misaligned", &l.declaration());
    let (_, ty) = m.types.iter().find(|(_, t)| t.name.as_deref() == Some("Misaligned")).unwrap();
    let TypeInner::Struct { members, .. } = &ty.inner else { unreachable!() };
    assert_eq!(l.fields[1].offset, 4);
    assert_eq!(members[1].offset, 16, "WGSL aligns the vec3, so the layout test would fail on it");
}

/// What Rust generates is declared nowhere else: no WGSL file declares a generated struct or a
/// generated constant block's name.
#[test]
fn no_wgsl_file_declares_what_rust_generates() {
    let structs: Vec<&str> = shaders::shared_structs().iter().map(|l| l.wgsl).collect();
    for (file, src) in shaders::FILES {
        for line in src.lines() {
            let t = line.trim_start();
            for name in &structs {
                assert!(!t.starts_with(&format!("struct {name} {{")), "{file}.wgsl declares {name} again: {line}");
            }
            for prefix in ["const CTL_", "const C_", "fn ctl_"] {
                assert!(!t.starts_with(prefix), "{file}.wgsl declares a generated name: {line}");
            }
        }
    }
}

#[test]
fn the_control_words_are_generated_into_the_kernels_and_tile_the_buffer() {
    let generated = format!("{}\n{}", control::wgsl(), control::wgsl_helpers());
    let g = parse("the control words", &generated);
    for (module, src) in [("tni", shaders::one_page(&shaders::tni())), ("tni_caches", shaders::tni_caches())] {
        let m = parse(module, &src);
        for (name, host) in [
            ("CTL_HEADER", control::HEADER),
            ("CTL_SECTIONS", control::SECTIONS),
            ("CTL_MAX_TRV", control::MAX_TRV),
            ("CTL_GUARD_WORDS", control::GUARD_WORDS),
        ] {
            assert_eq!(const_u32(&m, name), host, "{module}: {name}");
        }
        let helpers = control::WORDS.iter().chain(&control::GUARDS).map(|(n, _)| format!("ctl_{n}"));
        for f in helpers.chain(["ctl_trv_cursor".to_string()]) {
            assert!(m.functions.iter().any(|(_, x)| x.name.as_deref() == Some(&f)), "{module} lacks {f}");
            assert!(g.functions.iter().any(|(_, x)| x.name.as_deref() == Some(&f)), "{f} is not generated");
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
        counter::L1_HIT,
        counter::L1_MISS,
        counter::REUSE,
        counter::L2_HIT,
        counter::L2_MISS,
        counter::L2_CONFLICT,
        counter::IST_HIT,
        counter::IST_MISS,
        counter::ROUNDS,
    ];
    assert_eq!(const_u32(&m, "C_COUNT") as usize, counter::COUNT);
    assert_eq!(const_u32(&m, "C_STRIDE") as usize, counter::STRIDE);
    // Every counter below the count, each index once, and the count within the stride.
    let mut idx = counters.to_vec();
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
