//! The frame scheduler: whatever topology a policy hands a frame, once the GTU has refitted it,
//! every ray hits exactly what it hits in a tree freshly built for that frame; topologies arrive
//! complete through the triple buffer however fast or slow the builder is; a failing builder is
//! reported and rendering goes on with refit; a new triangle count forces a synchronous rebuild.

mod common;

use glam::Vec3;
use hart::bvh::{build, BuildParams, Bvh};
use hart::frame::{frame_time, triple::TripleBuffer, Builder, Rebuild, Scheduler, SchedulerConfig};
use hart::golden::ist::wald;
use hart::golden::raygen::{shadow_ray, surface};
use hart::golden::tni::trace;
use hart::golden::{gtu, Hit, Ray, RayKind, TniConfig, Tree};
use hart::records::{PrimAabb, TriAccel};
use hart::scene::rng::Rng;
use hart::scene::Scene;
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::Arc;
use std::time::Duration;

fn config(policy: Rebuild) -> SchedulerConfig {
    SchedulerConfig { policy, params: BuildParams { parallel: true, ..BuildParams::default() }, heuristic_ratio: 1.1 }
}

/// A topology refitted to a frame: what the T&I unit reads.
struct Refitted {
    bvh: Bvh,
    prims: Vec<PrimAabb>,
    accs: Vec<TriAccel>,
    /// Leaf slot of each scene-order triangle.
    slot: Vec<u32>,
}

impl Refitted {
    fn new(topology: &Bvh, tris: &[[Vec3; 3]]) -> Refitted {
        let mut bvh = topology.clone();
        let (prims, accs) = gtu::update(&mut bvh, tris);
        let mut slot = vec![0; tris.len()];
        for (i, &id) in bvh.perm.iter().enumerate() {
            slot[id as usize] = i as u32;
        }
        Refitted { bvh, prims, accs, slot }
    }

    fn tree(&self) -> Tree<'_> {
        Tree { nodes: &self.bvh.nodes, prims: &self.prims, tris: &self.accs, verts: &[] }
    }

    /// Wald's t for triangle `id` (scene order), if the ray hits it.
    fn t_of(&self, r: &Ray, id: u32) -> Option<f32> {
        let s = self.slot[id as usize] as usize;
        wald(r, r.tmax, &self.prims[s], &self.accs[s]).map(|h| h.0)
    }
}

/// Checks a topology against its own leaf order: a permutation, leaves covering every slot
/// once, children inside the array, levels in breadth-first order.
fn check_complete(b: &Bvh, n: usize) {
    assert_eq!(b.perm.len(), n);
    let mut seen = vec![false; n];
    for &id in &b.perm {
        assert!(!std::mem::replace(&mut seen[id as usize], true), "triangle {id} twice in the leaf order");
    }
    let mut covered = vec![0u8; n];
    for range in &b.levels {
        for i in range.clone() {
            let node = b.nodes[i as usize];
            if node.is_leaf() {
                for s in node.link..node.link + node.count() {
                    covered[s as usize] += 1;
                }
            } else {
                assert!(node.link as usize + 1 < b.nodes.len() && node.link > i, "node {i}: child {}", node.link);
            }
        }
    }
    assert!(covered.iter().all(|&c| c == 1), "every leaf slot in exactly one leaf");
}

/// A frame's primary rays, the expected results (closest hits of the primary rays, then the
/// occlusion of each shadow ray), and the shadow rays.
type FrameRays = (Vec<Ray>, Vec<(Option<Hit>, bool)>, Vec<Ray>);

/// Primary rays and, from their hits, shadow rays of one frame.
fn frame_rays(scene: &Scene, time: f32, fresh: &Refitted) -> FrameRays {
    let (eye, target, up, fov) = scene.camera_at(time);
    let cam = hart::golden::raygen::Pinhole::new(eye, target, up, fov, 48, 30);
    let rays = cam.rays();
    let cfg = TniConfig::default();
    let hits: Vec<Option<Hit>> =
        rays.iter().map(|r| trace(*r, RayKind::Closest, &fresh.tree(), &cfg, &mut ()).0).collect();
    let light = Vec3::from(scene.light.unwrap().position);
    let shadows: Vec<Ray> = rays
        .iter()
        .zip(&hits)
        .filter_map(|(r, h)| {
            h.and_then(|h| {
                let (p, n) = surface(r, &h, &fresh.tree());
                shadow_ray(p, n, light, Default::default())
            })
        })
        .collect();
    let occluded = shadows.iter().map(|r| trace(*r, RayKind::Shadow, &fresh.tree(), &cfg, &mut ()).0.is_some());
    let primary = hits.into_iter().map(|h| (h, false)).chain(occluded.map(|o| (None, o))).collect();
    (rays, primary, shadows)
}

#[test]
fn every_policy_hits_what_a_fresh_tree_hits() {
    let policies = [Rebuild::Sync, Rebuild::Async, Rebuild::Refit, Rebuild::Heuristic];
    let cfg = TniConfig::default();
    for name in ["cloth", "dragon"] {
        let scene = hart::scene::spec::load(name).unwrap();
        let mut scheds: Vec<Scheduler> = policies.iter().map(|&p| Scheduler::new(config(p))).collect();
        let (mut ties, mut rays_checked) = (0, 0);
        let mut ages = vec![0u32; policies.len()];
        for f in 0..32 {
            let time = frame_time(f);
            let tris = scene.triangles_at(time);
            let sig = scene.signature(time);
            let fresh = Refitted::new(&build(&tris, &config(Rebuild::Sync).params), &tris);
            let (rays, want, shadows) = frame_rays(&scene, time, &fresh);
            for (pi, s) in scheds.iter_mut().enumerate() {
                let plan = s.frame(f, &tris, &sig);
                assert!(plan.messages.is_empty(), "{:?}", plan.messages);
                ages[pi] = ages[pi].max(plan.bvh_age_frames);
                let ours = Refitted::new(&plan.topology.bvh, &tris);
                for (i, r) in rays.iter().enumerate() {
                    let got = trace(*r, RayKind::Closest, &ours.tree(), &cfg, &mut ()).0;
                    let exp = want[i].0;
                    match (got, exp) {
                        (None, None) => {}
                        (Some(g), Some(e)) => {
                            assert_eq!(g.t.to_bits(), e.t.to_bits(), "{name} frame {f} {:?} ray {i}: t", policies[pi]);
                            if g.id != e.id {
                                // A tie: both triangles are hit at the same t.
                                assert_eq!(
                                    ours.t_of(r, e.id).map(f32::to_bits),
                                    Some(g.t.to_bits()),
                                    "{name} frame {f} ray {i}"
                                );
                                ties += 1;
                            }
                        }
                        _ => panic!("{name} frame {f} {:?} ray {i}: {got:?} against {exp:?}", policies[pi]),
                    }
                }
                for (j, r) in shadows.iter().enumerate() {
                    let occ = trace(*r, RayKind::Shadow, &ours.tree(), &cfg, &mut ()).0.is_some();
                    assert_eq!(occ, want[rays.len() + j].1, "{name} frame {f} {:?} shadow ray {j}", policies[pi]);
                }
                rays_checked += rays.len() + shadows.len();
            }
        }
        eprintln!(
            "{name}: {rays_checked} rays checked, {ties} ties; oldest topology per policy {policies:?}: {ages:?}"
        );
        assert_eq!(ages[0], 0, "sync is never stale");
        assert_eq!(ages[2], 31, "refit keeps frame 0's topology");
        assert!(ages[1] <= 3, "async topologies stay young when building is fast: {}", ages[1]);
    }
}

#[test]
fn topologies_arrive_complete_however_long_the_builder_takes() {
    let scene = hart::scene::spec::load("cloth").unwrap();
    let p = config(Rebuild::Async).params;
    let seed = AtomicU32::new(1);
    let builder: Builder = Arc::new(move |tris: &[[Vec3; 3]]| {
        let mut rng = Rng::new(seed.fetch_add(1, Ordering::Relaxed) as u64);
        std::thread::sleep(Duration::from_millis((rng.f32() * 60.0) as u64));
        Ok(build(tris, &p))
    });
    let mut s = Scheduler::with_builder(config(Rebuild::Async), builder);
    let mut rng = Rng::new(9);
    let mut arrivals = 0;
    for f in 0..40 {
        let time = frame_time(f);
        let tris = scene.triangles_at(time);
        let sig = scene.signature(time);
        let plan = s.frame(f, &tris, &sig);
        check_complete(&plan.topology.bvh, tris.len());
        arrivals += plan.rebuilt as u32;
        // Frames of varying length, so builds land at every point of a frame.
        std::thread::sleep(Duration::from_millis((rng.f32() * 40.0) as u64));
    }
    assert!(arrivals >= 5, "{arrivals} topologies arrived");
}

#[test]
fn a_failing_builder_is_reported_and_rendering_goes_on_with_refit() {
    let scene = hart::scene::spec::load("cloth").unwrap();
    let p = config(Rebuild::Async).params;
    let calls = Arc::new(AtomicU32::new(0));
    let c = calls.clone();
    let builder: Builder = Arc::new(move |tris: &[[Vec3; 3]]| {
        if c.fetch_add(1, Ordering::Relaxed) == 2 {
            panic!("injected builder failure");
        }
        Ok(build(tris, &p))
    });
    let mut s = Scheduler::with_builder(config(Rebuild::Async), builder);
    let mut messages = Vec::new();
    let mut last_age = 0;
    for f in 0..20 {
        let time = frame_time(f);
        let tris = scene.triangles_at(time);
        let sig = scene.signature(time);
        let plan = s.frame(f, &tris, &sig);
        messages.extend(plan.messages.clone());
        check_complete(&plan.topology.bvh, tris.len());
        last_age = plan.bvh_age_frames;
        std::thread::sleep(Duration::from_millis(30));
    }
    assert_eq!(messages.len(), 1, "{messages:?}");
    assert!(messages[0].contains("injected builder failure") && messages[0].contains("refit"), "{messages:?}");
    assert!(last_age > 10, "after the failure the last topology is refitted: age {last_age}");

    // An error (not a panic) on the render thread, with nothing to fall back on, still renders.
    let failing: Builder = Arc::new(|_: &[[Vec3; 3]]| Err("no memory for the tree".to_string()));
    let mut s = Scheduler::with_builder(config(Rebuild::Sync), failing);
    let tris = scene.triangles_at(0.0);
    let sig = scene.signature(0.0);
    let plan = s.frame(0, &tris, &sig);
    assert!(plan.messages[0].contains("no memory for the tree"), "{:?}", plan.messages);
    check_complete(&plan.topology.bvh, tris.len());
}

#[test]
fn a_new_triangle_count_forces_a_synchronous_rebuild() {
    let scene = hart::scene::spec::load("cloth").unwrap();
    let mut s = Scheduler::new(config(Rebuild::Async));
    let tris = scene.triangles_at(0.0);
    let sig = scene.signature(0.0);
    s.frame(0, &tris, &sig);
    let fewer = &tris[..tris.len() - 100];
    let plan = s.frame(1, fewer, &sig);
    assert!(plan.rebuilt && plan.bvh_age_frames == 0);
    assert!(plan.messages.iter().any(|m| m.contains("triangle count changed")), "{:?}", plan.messages);
    check_complete(&plan.topology.bvh, fewer.len());
    // Later frames never get a topology of the old count back from the worker.
    for f in 2..6 {
        std::thread::sleep(Duration::from_millis(40));
        check_complete(&s.frame(f, fewer, &sig).topology.bvh, fewer.len());
    }
}

#[test]
fn static_geometry_schedules_no_rebuild() {
    let scene = hart::scene::spec::load("cloth").unwrap();
    let mut s = Scheduler::new(config(Rebuild::Async));
    let tris = scene.triangles_at(0.0);
    let sig = scene.signature(0.0);
    for f in 0..5 {
        // The same geometry every frame (a paused animation).
        let plan = s.frame(f, &tris, &sig);
        assert!(!plan.scheduled, "frame {f}: nothing changed, nothing to build");
    }
}

#[test]
fn the_triple_buffer_hands_over_the_newest_value() {
    let tb = TripleBuffer::default();
    assert_eq!(tb.take(), None);
    tb.publish(1);
    tb.publish(2);
    assert_eq!(tb.take(), Some(2), "the reader skips what it missed");
    assert_eq!(tb.take(), None);
    tb.publish(3);
    assert_eq!(tb.take(), Some(3));
}
