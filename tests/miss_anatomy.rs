//! The anatomy of the emulated caches' misses (`golden::anatomy`): on real scenes the classes
//! add up to the misses the caches count, classifying changes no counter of the unit,
//! compulsory misses are the distinct blocks each cache touches, and a fully associative cache
//! has no conflict misses.

mod common;

use common::Frame;
use hart::golden::unit::{emulate, AddressLayout, UnitConfig, UnitReport};
use hart::golden::{tni, Fetch, FetchUnit, Ray, RayKind, TniConfig};
use std::collections::HashSet;

/// Each built-in scene's frame, camera rays and random rays (as incoherent as secondary rays).
fn workloads() -> Vec<(String, Frame, Vec<Ray>, Vec<Ray>)> {
    common::scene_workloads(64, 40, 1500)
}

fn check_sums(what: &str, r: &UnitReport) {
    let a = &r.anatomy;
    for (cache, c, m) in
        [("TRV L1", &r.trv_l1, &a.trv_l1), ("L2", &r.trv_l2, &a.trv_l2), ("IST L1", &r.ist_l1, &a.ist_l1)]
    {
        assert_eq!(m.misses(), c.misses, "{what}, {cache}: the classes {m:?} do not add up to {c:?}");
        assert!(m.in_flight <= c.hits, "{what}, {cache}: more hits in flight than hits: {m:?} {c:?}");
    }
    // Reuse hits never reach the L1 and are never in flight.
    assert!(a.trv_l1.in_flight + r.reuse_hits <= r.trv_l1.hits, "{what}");
}

/// On every built-in scene, with and without the accumulation buffers' latency, coherent and
/// incoherent rays: the classes add up, and classifying changes nothing else.
#[test]
fn the_classes_add_up_to_the_misses_on_every_scene() {
    let cfg = TniConfig::default();
    for (name, f, camera, random) in workloads() {
        for (rays, kind, which) in [(&camera, RayKind::Closest, "camera"), (&random, RayKind::Shadow, "random")] {
            for memory_rounds in [0, 1] {
                let what = format!("{name}, {which} rays, memory_rounds {memory_rounds}");
                let ucfg = UnitConfig { units: 3, memory_rounds, ..Default::default() };
                let (plain_rays, plain) = emulate(rays, kind, &f.tree(), &cfg, &ucfg);
                let (classified_rays, classified) =
                    emulate(rays, kind, &f.tree(), &cfg, &UnitConfig { classify_misses: true, ..ucfg });
                check_sums(&what, &classified);
                assert!(classified.anatomy.trv_l1.compulsory > 0, "{what}");
                assert_eq!(UnitReport { anatomy: Default::default(), ..classified }, plain, "{what}");
                assert!(classified_rays == plain_rays, "{what}: classifying changed a ray");
                if memory_rounds == 0 {
                    let a = classified.anatomy;
                    assert_eq!(a.trv_l1.in_flight + a.trv_l2.in_flight + a.ist_l1.in_flight, 0, "{what}");
                }
            }
        }
    }
}

/// The cache blocks of a fetch (64 B blocks).
fn blocks(layout: &AddressLayout, f: &Fetch) -> std::ops::RangeInclusive<u32> {
    let (addr, bytes) = layout.global(f);
    (addr >> 6)..=((addr + bytes - 1) >> 6)
}

/// With one TRV unit per T&I unit each cache sees the fetches of the T&I unit's rays, which the
/// dispatcher fixes (`UnitConfig::unit_ray`): its compulsory misses are the distinct blocks of
/// those fetches, counted here from each ray's own trace (`golden::tni::trace`). The L2 sees
/// every block's first L1 miss, so its compulsory misses are the same.
#[test]
fn compulsory_misses_are_the_distinct_blocks_each_cache_touches() {
    let cfg = TniConfig::default();
    for (name, f, camera, random) in workloads() {
        for (rays, kind) in [(&camera, RayKind::Closest), (&random, RayKind::Shadow)] {
            let ucfg = UnitConfig { units: 3, trv_units: 1, slots: 64, classify_misses: true, ..Default::default() };
            let tree = f.tree();
            let (_, r) = emulate(rays, kind, &tree, &cfg, &ucfg);
            let layout = AddressLayout::of(&tree);
            let (mut trv, mut ist) = (0u64, 0u64);
            for u in 0..ucfg.units {
                let (mut tb, mut ib) = (HashSet::new(), HashSet::new());
                // The unit's rays rise with j: the first past the end ends them.
                for j in 0.. {
                    let Some(i) = ucfg.unit_ray(u, j, rays.len() as u32) else { break };
                    let mut fetches: Vec<Fetch> = Vec::new();
                    tni::trace(rays[i as usize], kind, &tree, &cfg, &mut fetches);
                    for fe in &fetches {
                        let set = match fe.unit {
                            FetchUnit::TrvNode | FetchUnit::TrvPrimAabb => &mut tb,
                            _ => &mut ib,
                        };
                        set.extend(blocks(&layout, fe));
                    }
                }
                trv += tb.len() as u64;
                ist += ib.len() as u64;
            }
            let a = r.anatomy;
            assert_eq!(a.trv_l1.compulsory, trv, "{name}: TRV L1");
            assert_eq!(a.trv_l2.compulsory, trv, "{name}: L2");
            assert_eq!(a.ist_l1.compulsory, ist, "{name}: IST L1");
        }
    }
}

/// A TRV L1 of one set (1 KB, 16 ways of 64 B) is fully associative: it misses exactly when its
/// shadow does, so none of its misses is a conflict; a direct-mapped one of the same size
/// misses at least as often, by its conflicts.
#[test]
fn a_fully_associative_cache_has_no_conflict_misses() {
    let cfg = TniConfig::default();
    let small = hart::golden::cache::CacheConfig { size_bytes: 1024, ways: 16, block_bytes: 64 };
    for (name, f, camera, _) in workloads() {
        let full = UnitConfig { units: 2, trv_l1: small, classify_misses: true, ..Default::default() };
        let direct = UnitConfig { trv_l1: hart::golden::cache::CacheConfig { ways: 1, ..small }, ..full };
        let (_, a) = emulate(&camera, RayKind::Closest, &f.tree(), &cfg, &full);
        let (_, b) = emulate(&camera, RayKind::Closest, &f.tree(), &cfg, &direct);
        check_sums(&name, &a);
        check_sums(&name, &b);
        assert_eq!(a.anatomy.trv_l1.conflict, 0, "{name}: {:?}", a.anatomy.trv_l1);
        assert!(a.anatomy.trv_l1.capacity > 0, "{name}: 1 KB holds no scene's tree");
        assert!(b.anatomy.trv_l1.conflict > 0, "{name}: {:?}", b.anatomy.trv_l1);
    }
}
