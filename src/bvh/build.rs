//! Binned SAH (Wald 2007) with the traversal-to-intersection cost ratio KT:KI as a parameter.
//! A node becomes a leaf when no binned split beats the leaf cost `KI·N`; a larger KT makes
//! shallower trees with larger leaves (paper §4.1, Table 1). A hard maximum leaf size and a
//! maximum depth (the restart trail's width) are enforced: where the SAH would break either,
//! the builder falls back to splitting at the object median, which always fits.
//!
//! The multi-threaded mode builds the same tree as the single-threaded one: the same decisions
//! in the same order, with the two subtrees of large nodes built concurrently and bins reduced
//! from fixed chunks (min/max and integer counts do not depend on the order of reduction).

use super::node::{half_area, sato_bit, Node};
use super::{Bvh, TRAIL_WIDTH};
use glam::{UVec3, Vec3, Vec3A, Vec4};
use rayon::prelude::*;

/// The build settings of the paper's two configurations (and a base for the others).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub enum Preset {
    /// 1:1, no primAABB tests: the paper's "default" tree.
    Baseline,
    /// 5:1 with primAABB tests: HART's shallow tree.
    Hart,
}

#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct BuildParams {
    /// Expected cost of a traversal step, relative to `ki`.
    pub kt: f32,
    /// Expected cost of an intersection test.
    pub ki: f32,
    /// Whether the tree is traversed with ray-primAABB tests in its leaves (a traversal
    /// setting that goes with the tree; the builder itself does not use it).
    pub prim_aabb: bool,
    /// Bins per axis.
    pub bins: usize,
    /// Hard upper bound on the triangles of one leaf.
    pub max_leaf: u32,
    /// Hard upper bound on the depth of a leaf (root = 0); at most [`TRAIL_WIDTH`].
    pub max_depth: u32,
    /// Build subtrees and bin large nodes on rayon's threads.
    pub parallel: bool,
}

impl BuildParams {
    pub fn preset(p: Preset) -> Self {
        let base = BuildParams {
            kt: 1.0,
            ki: 1.0,
            prim_aabb: false,
            bins: 16,
            max_leaf: 64,
            max_depth: TRAIL_WIDTH,
            parallel: false,
        };
        match p {
            Preset::Baseline => base,
            Preset::Hart => BuildParams { kt: 5.0, prim_aabb: true, ..base },
        }
    }

    /// KT:KI as in Table 1, with primAABB tests for every ratio above 1:1.
    pub fn ratio(kt: f32) -> Self {
        BuildParams { kt, prim_aabb: kt != 1.0, ..Self::preset(Preset::Baseline) }
    }
}

impl Default for BuildParams {
    fn default() -> Self {
        Self::preset(Preset::Hart)
    }
}

/// A primitive during the build: its box, with its scene index in the spare lane of `min`,
/// 32 bytes, moved as one by partitioning.
#[derive(Clone, Copy)]
struct PrimRef {
    min_id: Vec4,
    max: Vec3A,
}

impl PrimRef {
    fn new(min: Vec3A, max: Vec3A, id: u32) -> Self {
        PrimRef { min_id: min.extend(f32::from_bits(id)), max }
    }

    #[inline]
    fn min(&self) -> Vec3A {
        Vec3A::from_vec4(self.min_id)
    }

    #[inline]
    fn id(&self) -> u32 {
        self.min_id.w.to_bits()
    }

    #[inline]
    fn centroid2(&self) -> Vec3A {
        self.min() + self.max // twice the centroid: only relative positions matter
    }
}

#[derive(Clone, Copy)]
struct Bin {
    min: Vec3A,
    max: Vec3A,
    count: u32,
}

const EMPTY: Bin = Bin { min: Vec3A::splat(f32::INFINITY), max: Vec3A::splat(f32::NEG_INFINITY), count: 0 };

fn area(lo: Vec3A, hi: Vec3A) -> f32 {
    let d = hi - lo;
    d.x * d.y + d.y * d.z + d.z * d.x
}

/// A node of the build tree, before the breadth-first layout: 32 bytes, so that the arena
/// (2n − 1 slots) stays small.
#[derive(Clone, Copy)]
struct TmpNode {
    min: [f32; 3],
    max: [f32; 3],
    /// Leaf: first primitive; inner: arena slot of the left child.
    a: u32,
    /// Leaf: count; inner: arena slot of the right child with `INNER` set.
    b: u32,
}

const INNER: u32 = 1 << 31;

impl TmpNode {
    const UNUSED: TmpNode = TmpNode { min: [0.0; 3], max: [0.0; 3], a: 0, b: 0 };

    fn leaf(lo: Vec3A, hi: Vec3A, first: u32, count: u32) -> Self {
        TmpNode { min: Vec3::from(lo).to_array(), max: Vec3::from(hi).to_array(), a: first, b: count }
    }

    fn inner(lo: Vec3A, hi: Vec3A, left: u32, right: u32) -> Self {
        TmpNode { min: Vec3::from(lo).to_array(), max: Vec3::from(hi).to_array(), a: left, b: right | INNER }
    }

    fn is_inner(&self) -> bool {
        self.b & INNER != 0
    }

    /// Count (leaf) or right child (inner).
    fn second(&self) -> u32 {
        self.b & !INNER
    }
}

struct Ctx<'a> {
    p: &'a BuildParams,
}

/// Per-thread working memory, reused from node to node: the bins of three axes and the
/// right-to-left sweep (allocating them per node costs more than the binning of small nodes).
struct Scratch {
    bins: Vec<Bin>,
    right: Vec<(f32, u32)>,
}

impl Scratch {
    fn new(k: usize) -> Self {
        Scratch { bins: vec![EMPTY; 3 * k], right: vec![(0.0, 0); k] }
    }
}

/// Builds a tree over triangles given as vertex triples (in scene order).
pub fn build(tris: &[[Vec3; 3]], p: &BuildParams) -> Bvh {
    assert!(!tris.is_empty(), "build: no triangles");
    assert!(p.max_depth <= TRAIL_WIDTH && p.max_leaf >= 1 && p.bins >= 2);
    // The kernels' short stack keeps a leaf's count and its depth in one word.
    assert!(p.max_leaf < 1 << super::node::STACK_DEPTH_SHIFT, "max_leaf {} too large", p.max_leaf);
    let make = |(i, t): (usize, &[Vec3; 3])| {
        let (a, b, c) = (Vec3A::from(t[0]), Vec3A::from(t[1]), Vec3A::from(t[2]));
        PrimRef::new(a.min(b).min(c), a.max(b).max(c), i as u32)
    };
    let mut refs: Vec<PrimRef> = if p.parallel {
        tris.par_iter().enumerate().map(make).collect()
    } else {
        tris.iter().enumerate().map(make).collect()
    };
    let ctx = Ctx { p };
    // A subtree over n primitives has at most 2n − 1 nodes: each subtree owns that many arena
    // slots, its root first, then its left subtree's slots, then its right's. Disjoint regions
    // let the two halves be built concurrently in place, and slot numbers do not depend on
    // which thread built what.
    let mut arena = vec![TmpNode::UNUSED; 2 * tris.len() - 1];
    let bounds = ctx.bounds(&refs);
    ctx.subtree(&mut refs, 0, 0, &mut arena, 0, bounds, &mut Scratch::new(p.bins));
    layout(&arena, refs.iter().map(PrimRef::id).collect())
}

impl Ctx<'_> {
    /// Builds the subtree over `refs` (which start at primitive `offset`) into `out`, its
    /// region of the arena (2n − 1 slots, the first of which is arena slot `base`).
    #[allow(clippy::too_many_arguments)]
    fn subtree(
        &self,
        refs: &mut [PrimRef],
        offset: u32,
        depth: u32,
        out: &mut [TmpNode],
        base: u32,
        bounds: Bounds,
        scratch: &mut Scratch,
    ) {
        let n = refs.len();
        let Bounds(bmin, bmax, cmin, cmax) = bounds;
        out[0] = TmpNode::leaf(bmin, bmax, offset, n as u32);
        let split = self.choose_split(refs, depth, &bounds, scratch);
        let Some(mid) = split else { return };
        let (mid, lb, rb) = match mid {
            Split::Bin { axis, pos } => {
                let k = self.bins_for(n);
                let scale = (Vec3A::splat(k as f32 * (1.0 - 1e-6)) / (cmax - cmin))[axis];
                let (m, lb, rb) = partition(refs, |c| bin_of(c[axis], cmin[axis], scale, k) < pos);
                debug_assert!(m > 0 && m < n);
                (m, lb, rb)
            }
            Split::Median => {
                // Object median along the largest centroid extent; ties broken by scene index so
                // the result does not depend on the sort algorithm.
                let ext = cmax - cmin;
                let axis = if ext.x >= ext.y && ext.x >= ext.z {
                    0
                } else if ext.y >= ext.z {
                    1
                } else {
                    2
                };
                refs.sort_unstable_by(|a, b| {
                    a.centroid2()[axis].total_cmp(&b.centroid2()[axis]).then(a.id().cmp(&b.id()))
                });
                (n / 2, self.bounds(&refs[..n / 2]), self.bounds(&refs[n / 2..]))
            }
        };
        let (lr, rr) = refs.split_at_mut(mid);
        let (lout, rout) = out[1..].split_at_mut(2 * mid - 1);
        let (l, r) = (base + 1, base + 2 * mid as u32);
        let roff = offset + mid as u32;
        if self.p.parallel && n > 16_384 {
            rayon::join(
                || self.subtree(lr, offset, depth + 1, lout, l, lb, &mut Scratch::new(self.p.bins)),
                || self.subtree(rr, roff, depth + 1, rout, r, rb, &mut Scratch::new(self.p.bins)),
            );
        } else {
            self.subtree(lr, offset, depth + 1, lout, l, lb, scratch);
            self.subtree(rr, roff, depth + 1, rout, r, rb, scratch);
        }
        out[0] = TmpNode::inner(bmin, bmax, l, r);
    }

    /// Bins for a node of `n` primitives: the configured count, but no more than `n` — more bins
    /// than primitives add sweep work and no candidate splits worth having.
    fn bins_for(&self, n: usize) -> usize {
        self.p.bins.min(n.max(2))
    }

    fn bounds(&self, refs: &[PrimRef]) -> Bounds {
        let fold = |refs: &[PrimRef]| refs.iter().fold(Bounds::EMPTY, |b, r| b.grow(r));
        if self.p.parallel && refs.len() > 65_536 {
            refs.par_chunks(16_384).map(fold).reduce(|| Bounds::EMPTY, |a, b| a.union(&b))
        } else {
            fold(refs)
        }
    }

    fn choose_split(&self, refs: &[PrimRef], depth: u32, b: &Bounds, scratch: &mut Scratch) -> Option<Split> {
        let &Bounds(bmin, bmax, cmin, cmax) = b;
        let n = refs.len() as u32;
        let p = self.p;
        if n <= 1 || depth >= p.max_depth {
            return None;
        }
        // Levels a balanced split needs to reach the maximum leaf size from here; when the depth
        // budget gets that tight, only median splits can keep both bounds.
        let need = n.div_ceil(p.max_leaf).next_power_of_two().trailing_zeros();
        let forced = n > p.max_leaf;
        if forced && depth + need >= p.max_depth {
            return Some(Split::Median);
        }
        let leaf_cost = p.ki * n as f32;
        let mut best: Option<(f32, usize, usize)> = None;
        let k = self.bins_for(refs.len());
        self.bin(refs, cmin, cmax, &mut scratch.bins[..3 * k]);
        let right = &mut scratch.right;
        // A flat node (zero area) makes every split cost KT: the first valid one is taken.
        let a = area(bmin, bmax);
        let inv_area = if a > 0.0 { 1.0 / a } else { 0.0 };
        for (axis, bins) in scratch.bins[..3 * k].chunks_exact(k).enumerate() {
            if cmax[axis] <= cmin[axis] {
                continue;
            }
            // Sweep from the right: area and count of bins i.. for each i.
            let (mut lo, mut hi, mut cnt) = (Vec3A::INFINITY, Vec3A::NEG_INFINITY, 0u32);
            for i in (1..k).rev() {
                lo = lo.min(bins[i].min);
                hi = hi.max(bins[i].max);
                cnt += bins[i].count;
                right[i] = (if cnt > 0 { area(lo, hi) } else { 0.0 }, cnt);
            }
            let (mut lo, mut hi, mut cnt) = (Vec3A::INFINITY, Vec3A::NEG_INFINITY, 0u32);
            for pos in 1..k {
                let b = &bins[pos - 1];
                lo = lo.min(b.min);
                hi = hi.max(b.max);
                cnt += b.count;
                let (ra, rc) = right[pos];
                if cnt == 0 || rc == 0 {
                    continue;
                }
                let cost = p.kt + p.ki * (area(lo, hi) * cnt as f32 + ra * rc as f32) * inv_area;
                if best.is_none_or(|(c, _, _)| cost < c) {
                    best = Some((cost, axis, pos));
                }
            }
        }
        match best {
            Some((cost, axis, pos)) if cost < leaf_cost || forced => Some(Split::Bin { axis, pos }),
            None if forced => Some(Split::Median), // all centroids in one point
            _ => None,
        }
    }

    /// Fills `out` (3 axes × k bins) with the bins of `refs`.
    fn bin(&self, refs: &[PrimRef], cmin: Vec3A, cmax: Vec3A, out: &mut [Bin]) {
        let k = out.len() / 3;
        let ext = cmax - cmin;
        let f = k as f32 * (1.0 - 1e-6);
        let scale = Vec3A::select(ext.cmpgt(Vec3A::ZERO), Vec3A::splat(f) / ext, Vec3A::ZERO);
        let last = UVec3::splat(k as u32 - 1);
        let fold = |refs: &[PrimRef], b: &mut [Bin]| {
            b.fill(EMPTY);
            for r in refs {
                let i = ((r.centroid2() - cmin) * scale).as_uvec3().min(last);
                for i in [i.x as usize, k + i.y as usize, 2 * k + i.z as usize] {
                    let bin = &mut b[i];
                    bin.min = bin.min.min(r.min());
                    bin.max = bin.max.max(r.max);
                    bin.count += 1;
                }
            }
        };
        if self.p.parallel && refs.len() > 65_536 {
            let parts: Vec<Vec<Bin>> = refs
                .par_chunks(16_384)
                .map(|c| {
                    let mut b = vec![EMPTY; 3 * k];
                    fold(c, &mut b);
                    b
                })
                .collect();
            out.fill(EMPTY);
            for part in parts {
                for (x, y) in out.iter_mut().zip(&part) {
                    x.min = x.min.min(y.min);
                    x.max = x.max.max(y.max);
                    x.count += y.count;
                }
            }
        } else {
            fold(refs, out);
        }
    }
}

enum Split {
    Bin { axis: usize, pos: usize },
    Median,
}

#[inline]
fn bin_of(c: f32, cmin: f32, scale: f32, k: usize) -> usize {
    (((c - cmin) * scale) as usize).min(k - 1)
}

/// Box and centroid bounds of a set of primitives (centroids doubled, as in `PrimRef`).
#[derive(Clone, Copy)]
struct Bounds(Vec3A, Vec3A, Vec3A, Vec3A);

impl Bounds {
    const EMPTY: Bounds = Bounds(Vec3A::INFINITY, Vec3A::NEG_INFINITY, Vec3A::INFINITY, Vec3A::NEG_INFINITY);

    #[inline]
    fn grow(self, r: &PrimRef) -> Bounds {
        let c = r.centroid2();
        Bounds(self.0.min(r.min()), self.1.max(r.max), self.2.min(c), self.3.max(c))
    }

    fn union(&self, o: &Bounds) -> Bounds {
        Bounds(self.0.min(o.0), self.1.max(o.1), self.2.min(o.2), self.3.max(o.3))
    }
}

/// In-place partition of `refs` by a predicate on the (doubled) centroid.
/// Returns the size of the left part and the bounds of both parts, gathered on the way so that
/// the children need no pass of their own.
fn partition(refs: &mut [PrimRef], left: impl Fn(Vec3A) -> bool) -> (usize, Bounds, Bounds) {
    // Hoare's scheme: scan inwards from both ends and swap only misplaced pairs.
    let (mut i, mut j) = (0, refs.len());
    let (mut lb, mut rb) = (Bounds::EMPTY, Bounds::EMPTY);
    loop {
        while i < j && left(refs[i].centroid2()) {
            lb = lb.grow(&refs[i]);
            i += 1;
        }
        while i < j && !left(refs[j - 1].centroid2()) {
            j -= 1;
            rb = rb.grow(&refs[j]);
        }
        if i >= j {
            return (i, lb, rb);
        }
        j -= 1;
        refs.swap(i, j);
        lb = lb.grow(&refs[i]);
        rb = rb.grow(&refs[j]);
        i += 1;
    }
}

fn to_node(t: &TmpNode) -> Node {
    Node { min: t.min, max: t.max, link: 0, meta: 0 }
}

/// The breadth-first layout: root at 0, padding at 1, sibling pairs from 2 on, 64 B aligned.
fn layout(arena: &[TmpNode], perm: Vec<u32>) -> Bvh {
    let root = &arena[0];
    if !root.is_inner() {
        let mut n = to_node(root);
        n.link = 0;
        n.meta = root.second();
        return Bvh { nodes: vec![n], perm, levels: std::iter::once(0..1).collect() };
    }
    let mut nodes = vec![to_node(root), Node::default()];
    let mut levels: Vec<std::ops::Range<u32>> = std::iter::once(0..1).collect();
    // Each queue entry: (arena index, output index).
    let mut level: Vec<(u32, u32)> = vec![(0, 0)];
    while !level.is_empty() {
        let mut next = Vec::with_capacity(level.len() * 2);
        let start = nodes.len() as u32;
        for &(a, o) in &level {
            let t = &arena[a as usize];
            if !t.is_inner() {
                nodes[o as usize].link = t.a;
                nodes[o as usize].meta = t.second();
                continue;
            }
            let first = nodes.len() as u32;
            let (l, r) = (to_node(&arena[t.a as usize]), to_node(&arena[t.second() as usize]));
            nodes[o as usize].link = first;
            nodes[o as usize].meta = sato_bit(&l, &r);
            nodes.push(l);
            nodes.push(r);
            next.push((t.a, first));
            next.push((t.second(), first + 1));
        }
        if !next.is_empty() {
            levels.push(start..nodes.len() as u32);
        }
        level = next;
    }
    debug_assert!(nodes.iter().skip(2).all(|n| half_area(n.min, n.max) >= 0.0));
    Bvh { nodes, perm, levels }
}
