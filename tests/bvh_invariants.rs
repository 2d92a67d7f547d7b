//! Tree invariants of the binned-SAH builder on every built-in scene and on adversarial input,
//! identical multi-threaded and single-threaded builds, and the CPU refit.

mod common;

use glam::Vec3;
use hart::bvh::{build, refit, sato_bit, BuildParams, Bvh, Preset, TreeReport, SATO_BIT, TRAIL_WIDTH};
use hart::golden::gtu;
use hart::scene::{self, rng::Rng};

fn contains(outer: ([f32; 3], [f32; 3]), inner: ([f32; 3], [f32; 3])) -> bool {
    (0..3).all(|i| outer.0[i] <= inner.0[i] && inner.1[i] <= outer.1[i])
}

/// Checks every structural invariant; returns the depth of every node.
fn check(bvh: &Bvh, tris: &[[Vec3; 3]], p: &BuildParams) {
    let n = tris.len();
    let nodes = &bvh.nodes;
    // The permutation: every triangle exactly once.
    let mut seen = vec![false; n];
    for &id in &bvh.perm {
        assert!(!seen[id as usize], "triangle {id} twice in the leaf order");
        seen[id as usize] = true;
    }
    assert!(seen.iter().all(|&s| s), "a triangle is missing from the leaf order");
    assert_eq!(bvh.perm.len(), n);

    // Walk from the root: depths, leaf ranges, containment, siblings adjacent and aligned.
    let mut depth = vec![u32::MAX; nodes.len()];
    depth[0] = 0;
    let mut covered = vec![0u8; n];
    let mut stack = vec![0usize];
    let mut reached = 0;
    while let Some(i) = stack.pop() {
        reached += 1;
        let node = nodes[i];
        let b = (node.min, node.max);
        if node.is_leaf() {
            assert!(node.count() <= p.max_leaf, "leaf {i} holds {} > {}", node.count(), p.max_leaf);
            assert!(depth[i] <= p.max_depth && depth[i] <= TRAIL_WIDTH, "leaf {i} at depth {}", depth[i]);
            assert_eq!(node.meta & SATO_BIT, 0, "leaf {i} with a SATO bit");
            for k in node.link..node.link + node.count() {
                covered[k as usize] += 1;
                let t = tris[bvh.perm[k as usize] as usize];
                let lo = t[0].min(t[1]).min(t[2]).to_array();
                let hi = t[0].max(t[1]).max(t[2]).to_array();
                assert!(contains(b, (lo, hi)), "leaf {i} does not contain its triangle {k}");
            }
        } else {
            let c = node.link as usize;
            assert!(
                c >= 2 && c.is_multiple_of(2) && c + 1 < nodes.len(),
                "node {i}: children at {c} not an aligned pair"
            );
            assert!(c > i, "node {i}: child {c} before its parent (not breadth-first)");
            for k in [c, c + 1] {
                assert_eq!(depth[k], u32::MAX, "node {k} has two parents");
                depth[k] = depth[i] + 1;
                assert!(contains(b, (nodes[k].min, nodes[k].max)), "node {i} does not contain child {k}");
                stack.push(k);
            }
            assert_eq!(node.meta & SATO_BIT, sato_bit(&nodes[c], &nodes[c + 1]), "node {i}: SATO bit");
        }
    }
    assert_eq!(reached, bvh.node_count(), "unreachable nodes");
    assert!(covered.iter().all(|&c| c == 1), "leaf ranges do not partition the primitives");
    // Breadth-first: depth never decreases with the index, and `levels` are exactly the depths.
    let real: Vec<(usize, u32)> =
        depth.iter().copied().enumerate().filter(|&(i, _)| i != 1 || nodes.len() == 1).collect();
    assert!(real.windows(2).all(|w| w[0].1 <= w[1].1), "not breadth-first");
    for (d, r) in bvh.levels.iter().enumerate() {
        assert!(r.clone().all(|i| depth[i as usize] == d as u32), "level {d} range {r:?}");
    }
    assert_eq!(bvh.levels.iter().map(|r| r.len()).sum::<usize>(), bvh.node_count());
}

fn params(kt: f32) -> BuildParams {
    BuildParams::ratio(kt)
}

#[test]
fn builtin_scenes_build_valid_trees() {
    for name in scene::spec::builtin_names() {
        let s = scene::spec::load(name).unwrap();
        let tris = s.triangles_at(0.5 * s.duration_s);
        for p in [BuildParams::preset(Preset::Baseline), BuildParams::preset(Preset::Hart)] {
            let p = BuildParams { parallel: true, ..p };
            let bvh = build(&tris, &p);
            check(&bvh, &tris, &p);
            let r = TreeReport::of(&bvh, &p);
            assert_eq!(r.nodes, 2 * r.leaves - 1);
            assert!(r.avg_tris_per_leaf >= 1.0);
        }
    }
}

fn tri(c: Vec3, s: f32) -> [Vec3; 3] {
    [c, c + Vec3::new(s, 0.0, 0.0), c + Vec3::new(0.0, s, 0.0)]
}

fn adversarial() -> Vec<(&'static str, Vec<[Vec3; 3]>)> {
    let mut rng = Rng::new(9);
    let mut v = vec![
        ("one triangle", vec![tri(Vec3::ZERO, 1.0)]),
        ("two triangles", vec![tri(Vec3::ZERO, 1.0), tri(Vec3::X * 3.0, 1.0)]),
        ("all identical", vec![tri(Vec3::ONE, 0.5); 5000]),
        ("100K in one point", vec![[Vec3::splat(2.0); 3]; 100_000]),
        ("collinear centroids", (0..20_000).map(|i| tri(Vec3::X * i as f32 * 0.01, 0.02)).collect()),
        ("exponential spacing (a SAH list)", (0..3000).map(|i| tri(Vec3::X * 1.01f32.powi(i), 1e-3)).collect()),
    ];
    let mut huge: Vec<[Vec3; 3]> = (0..20_000)
        .map(|_| tri(Vec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)), 1e-3))
        .collect();
    huge.push([Vec3::splat(-1e4), Vec3::new(1e4, -1e4, 0.0), Vec3::new(0.0, 1e4, 1e4)]);
    v.push(("one huge among many tiny", huge));
    v
}

#[test]
fn adversarial_inputs_build_valid_trees() {
    for (what, tris) in adversarial() {
        for kt in [1.0, 5.0] {
            for max_depth in [TRAIL_WIDTH, 12] {
                let p = BuildParams { max_depth, ..params(kt) };
                let bvh = build(&tris, &p);
                check(&bvh, &tris, &p);
                assert!(bvh.depth() <= max_depth, "{what}: depth {}", bvh.depth());
            }
        }
    }
}

#[test]
fn depth_is_capped_by_the_trail_width() {
    // Uncapped, SAH peels one triangle at a time off exponentially spaced input: a list far
    // deeper than 32 levels. The cap forces median splits when the depth budget runs out.
    let tris: Vec<[Vec3; 3]> = (0..3000).map(|i| tri(Vec3::X * 1.01f32.powi(i), 1e-3)).collect();
    let p = BuildParams { max_leaf: 4, ..params(1.0) };
    let free = build(&tris, &p);
    check(&free, &tris, &p);
    eprintln!("uncapped depth {}", free.depth());
    assert!(free.depth() > 16, "the SAH should want a deep tree here (depth {})", free.depth());
    // Doubling distances: every SAH split peels off the farthest triangle, a list of 126 levels;
    // the cap keeps it at the trail's width.
    let list: Vec<[Vec3; 3]> = (0..126).map(|i| tri(Vec3::X * 2f32.powi(i), 1e-3)).collect();
    let p1 = BuildParams { max_leaf: 1, ..p };
    let capped = build(&list, &p1);
    check(&capped, &list, &p1);
    eprintln!("list depth {}", capped.depth());
    assert_eq!(capped.depth(), TRAIL_WIDTH);
    for max_depth in [16, 12] {
        let p = BuildParams { max_depth, ..p };
        let capped = build(&tris, &p);
        check(&capped, &tris, &p);
        assert!(capped.depth() <= max_depth);
    }
}

#[test]
fn multi_threaded_builds_equal_single_threaded() {
    let mut inputs: Vec<(String, Vec<[Vec3; 3]>)> =
        adversarial().into_iter().map(|(w, t)| (w.to_string(), t)).collect();
    for name in ["dragon", "lion"] {
        let s = scene::spec::load(name).unwrap();
        inputs.push((name.into(), s.triangles_at(0.5 * s.duration_s)));
    }
    for (what, tris) in inputs {
        for kt in [1.0, 5.0] {
            let one = build(&tris, &BuildParams { parallel: false, ..params(kt) });
            let all = build(&tris, &BuildParams { parallel: true, ..params(kt) });
            assert!(one == all, "{what} at {kt}:1: threaded build differs");
        }
    }
}

#[test]
fn refit_reproduces_the_build_and_follows_motion() {
    for name in ["cloth", "dragon"] {
        let s = scene::spec::load(name).unwrap();
        let t0 = 0.25 * s.duration_s;
        let tris = s.triangles_at(t0);
        let p = params(5.0);
        let built = build(&tris, &p);
        // Refitting to the frame it was built from changes nothing, bit for bit.
        let mut same = built.clone();
        let (prims, _) = gtu::geometry(&tris, &same.perm);
        refit(&mut same, &prims);
        assert!(same == built, "{name}: refit of the build frame changed the tree");
        // Refitted to a later frame, every invariant holds against the moved triangles and every
        // box is exactly the union of what it holds.
        let later = s.triangles_at(s.duration_s);
        let mut moved = built.clone();
        let (prims, _) = gtu::geometry(&later, &moved.perm);
        refit(&mut moved, &prims);
        check(&moved, &later, &p);
        assert_ne!(moved.nodes[0], built.nodes[0], "{name}: the root did not move");
        let fresh = build(&later, &p);
        check(&fresh, &later, &p);
        assert_eq!(moved.nodes[0].min, fresh.nodes[0].min, "{name}: root box differs from a fresh build");
        assert_eq!(moved.nodes[0].max, fresh.nodes[0].max);
    }
}

#[test]
fn presets_and_report() {
    let b = BuildParams::preset(Preset::Baseline);
    assert_eq!((b.kt, b.ki, b.prim_aabb), (1.0, 1.0, false));
    let h = BuildParams::preset(Preset::Hart);
    assert_eq!((h.kt, h.ki, h.prim_aabb), (5.0, 1.0, true));
    assert_eq!(BuildParams::default(), h);
    // Fig. 8 byte counts for a two-leaf tree of 2 triangles.
    let tris = vec![tri(Vec3::ZERO, 1.0), tri(Vec3::X * 3.0, 1.0)];
    let bvh = build(&tris, &b);
    let r = TreeReport::of(&bvh, &b);
    assert_eq!((r.nodes, r.leaves), (3, 2));
    assert_eq!(r.node_bytes, 3 * 32 * 3);
    assert_eq!(r.index_bytes, 2 * 4 * 2);
    assert_eq!(r.prim_aabb_bytes, 2 * 24);
    assert_eq!(TreeReport::of(&bvh, &h).prim_aabb_bytes, 2 * 24 * 2);
    assert_eq!(r.tree_bytes, r.node_bytes + r.index_bytes + r.prim_aabb_bytes);
}
