//! The T&I unit's traversal FSM (paper §3.4, Fig. 6), one ray at a time: the Rust twin of
//! `shaders/tni.wgsl`. Each call of [`RayState::step`] is one pass through a pipeline:
//!
//! * `TRV` (0) with `LCHD` (1), `RCHD` (2) and `TRV_POST` (3): visit an inner node — fetch its
//!   two children (one 64 B block), test both boxes, then choose where to go: the nearer child
//!   for closest-hit rays, the SATO child for shadow rays; the other is pushed on the short
//!   stack and the restart trail updated. **Two TRV steps**: LCHD and RCHD are each one
//!   ray-box test, one pass of the TRV pipeline (which does one ray-AABB test per cycle).
//! * `PRIM` (4): one ray-primAABB test in a leaf. **One TRV step**.
//! * `IST` (5): one Wald ray-triangle test. **One IST step**.
//!
//! Counting a TRV step per ray-box test follows Fig. 6, where LCHD and RCHD are separate states
//! of the pipeline (DESIGN §5). (Were an inner-node visit one step, the paper's Table 1 trend —
//! TRV steps nearly flat from 1:1 to 5:1 — would not reproduce; under this reading it does.
//! `RayStats` keeps node visits and primAABB tests apart for either reading.)
//! * `SHD` (6): the ray is finished and goes to the shaders.
//!
//! Without primAABB tests (the 1:1 baseline) a leaf's triangles go straight to the IST.

use super::ist::{wald, watertight};
use super::ray::{inv_dir, ray_box, Hit, Ray, RayKind};
use super::trail::{RestartTrail, ShortStack, StackEntry};
use crate::bvh::Node;
use crate::records::{PrimAabb, TriAccel, TriVerts};

/// The buffers the T&I unit reads: what the GTU wrote for this frame.
#[derive(Clone, Copy)]
pub struct Tree<'a> {
    pub nodes: &'a [Node],
    pub prims: &'a [PrimAabb],
    pub tris: &'a [TriAccel],
    /// The vertices in leaf order, for the watertight IST; empty when it is not used.
    pub verts: &'a [TriVerts],
}

/// The IST unit's ray-triangle test.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Ist {
    /// Wald 2004 on the `TriAccel` (the paper's IST): one plane equation, two line equations.
    #[default]
    Wald,
    /// Woop, Benthin and Wald 2013 on the `TriVerts`: no ray leaks through shared edges.
    Watertight,
}

crate::named_enum!(Ist { Wald => "wald", Watertight => "watertight" });

/// Settings of the traversal.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct TniConfig {
    /// Short-stack entries, 0..=16 (paper: 8).
    pub stack_size: usize,
    /// Ray-primAABB tests in leaves (HART) or straight to the IST (baseline).
    pub prim_aabb: bool,
    /// The ray-triangle test; `Watertight` needs `Tree::verts`.
    pub ist: Ist,
}

impl Default for TniConfig {
    fn default() -> Self {
        TniConfig { stack_size: 8, prim_aabb: true, ist: Ist::Wald }
    }
}

/// Which unit fetched what: the caches of DESIGN §6 see these streams.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FetchUnit {
    /// A sibling pair of nodes (64 B) through the TRV L1, or one of them (32 B) in each of the
    /// two passes of Fig. 6.
    TrvNode,
    /// One primAABB record (32 B) through the TRV L1.
    TrvPrimAabb,
    /// One triAccel record (32 B) through the IST L1.
    IstTriAccel,
    /// The 8 B of Wald data in a primAABB record, read by the IST when there is no primAABB test
    /// to forward them (baseline only).
    IstPrimAabb,
    /// One `TriVerts` record (48 B) through the IST L1, in place of the triAccel (watertight).
    IstTriVerts,
}

/// One memory access: the unit, the byte offset in its buffer, and the size.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Fetch {
    pub unit: FetchUnit,
    pub addr: u32,
    pub bytes: u32,
}

/// Receives the address trace. `()` discards it.
pub trait FetchSink {
    fn fetch(&mut self, f: Fetch);
}

impl FetchSink for () {
    #[inline]
    fn fetch(&mut self, _: Fetch) {}
}

impl FetchSink for Vec<Fetch> {
    fn fetch(&mut self, f: Fetch) {
        self.push(f);
    }
}

/// Per-ray counters (DESIGN §5).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct RayStats {
    /// Ray-box tests in the TRV pipeline: 2 per inner-node visit, 1 per primAABB test.
    pub trv_steps: u32,
    pub ist_steps: u32,
    /// Inner-node visits (one 64 B sibling-pair fetch each).
    pub node_fetches: u32,
    /// Ray-primAABB tests (one 32 B record fetch each).
    pub prim_fetches: u32,
    pub tri_fetches: u32,
    /// Restarts from the root with the trail (the stack was empty).
    pub restarts: u32,
    /// Stack entries discarded because the stack was full.
    pub discards: u32,
}

impl std::ops::AddAssign for RayStats {
    fn add_assign(&mut self, o: RayStats) {
        self.trv_steps += o.trv_steps;
        self.ist_steps += o.ist_steps;
        self.node_fetches += o.node_fetches;
        self.prim_fetches += o.prim_fetches;
        self.tri_fetches += o.tri_fetches;
        self.restarts += o.restarts;
        self.discards += o.discards;
    }
}

/// The FSM state of Fig. 6. TRV is an inner node's LCHD pass, or both its children in one pass
/// (with TRV_POST folded in) where the unit makes one pass per inner node; RCHD its second pass.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum State {
    Trv = 0,
    Rchd = 2,
    Prim = 4,
    Ist = 5,
    Shd = 6,
}

/// Everything one ray slot of a TRV unit holds.
#[derive(Clone, Debug)]
pub struct RayState {
    pub ray: Ray,
    pub kind: RayKind,
    inv: [f32; 3],
    pub state: State,
    /// The node being visited: its links and depth.
    link: u32,
    meta: u32,
    depth: u32,
    trail: RestartTrail,
    stack: ShortStack,
    /// Leaf cursor: the current primitive and the end of the leaf.
    cursor: u32,
    end: u32,
    pub hit: Option<Hit>,
    /// The current far limit: `ray.tmax`, then the closest hit so far.
    tmax: f32,
    pub stats: RayStats,
    prim_aabb: bool,
    ist: Ist,
    root: Node,
    /// Fig. 6's two pipeline passes per inner node (the emulated unit's `node_passes = 2`):
    /// LCHD tests the left child in one pass, RCHD the right in the next.
    pub two_pass: bool,
    /// LCHD's result, for the RCHD pass.
    lchd: Option<f32>,
}

impl RayState {
    /// The RD unit: takes a ray, computes its reciprocal direction, starts at the root.
    pub fn new(ray: Ray, kind: RayKind, tree: &Tree, cfg: &TniConfig) -> Self {
        let root = tree.nodes[0];
        let mut s = RayState {
            ray,
            kind,
            inv: inv_dir(ray.dir),
            state: State::Trv,
            link: 0,
            meta: 0,
            depth: 0,
            trail: RestartTrail::default(),
            stack: ShortStack::new(cfg.stack_size),
            cursor: 0,
            end: 0,
            hit: None,
            tmax: ray.tmax,
            stats: RayStats::default(),
            prim_aabb: cfg.prim_aabb,
            ist: cfg.ist,
            root,
            two_pass: false,
            lchd: None,
        };
        s.enter(root.link, root.meta, 0);
        s
    }

    pub fn done(&self) -> bool {
        self.state == State::Shd
    }

    /// Goes to a node: an inner node is visited in TRV, a leaf's primitives in PRIM (or IST).
    #[inline]
    fn enter(&mut self, link: u32, meta: u32, depth: u32) {
        self.link = link;
        self.meta = meta;
        self.depth = depth;
        let count = meta & !crate::bvh::SATO_BIT;
        if count == 0 {
            self.state = State::Trv;
        } else {
            self.cursor = link;
            self.end = link + count;
            self.state = if self.prim_aabb { State::Prim } else { State::Ist };
        }
    }

    /// The current node is finished: next is the stacked far child, a restart from the root,
    /// or the end of the traversal.
    #[inline]
    fn pop(&mut self) {
        if self.depth == 0 {
            self.state = State::Shd;
            return;
        }
        match self.trail.pop(self.depth) {
            None => self.state = State::Shd,
            Some(d) => match self.stack.pop() {
                Some(e) => {
                    // An invariant of the trail: a bug if it ever fails, so it stays on in release.
                    assert_eq!(e.depth, d, "stack top is not the trail's next level");
                    self.enter(e.link, e.meta, e.depth);
                }
                None => {
                    self.stats.restarts += 1;
                    self.enter(self.root.link, self.root.meta, 0);
                }
            },
        }
    }

    /// Next primitive of the leaf, or the leaf is finished.
    #[inline]
    fn advance(&mut self) {
        self.cursor += 1;
        if self.cursor == self.end {
            self.pop();
        } else {
            self.state = if self.prim_aabb { State::Prim } else { State::Ist };
        }
    }

    /// One pipeline pass. Does nothing once the ray is in SHD.
    pub fn step(&mut self, tree: &Tree, sink: &mut impl FetchSink) {
        let (o, inv, tmin) = (self.ray.origin, self.inv, self.ray.tmin);
        match self.state {
            State::Trv if self.two_pass => {
                // LCHD: the left child's box; the decision waits for RCHD.
                let first = self.link;
                sink.fetch(Fetch { unit: FetchUnit::TrvNode, addr: first * 32, bytes: 32 });
                self.stats.trv_steps += 1;
                let l = &tree.nodes[first as usize];
                self.lchd = ray_box(o, inv, tmin, self.tmax, l.min, l.max);
                self.state = State::Rchd;
            }
            State::Trv | State::Rchd => {
                let first = self.link;
                let (l, r) = (&tree.nodes[first as usize], &tree.nodes[first as usize + 1]);
                let (hl, hr) = if self.state == State::Rchd {
                    sink.fetch(Fetch { unit: FetchUnit::TrvNode, addr: first * 32 + 32, bytes: 32 });
                    self.stats.trv_steps += 1;
                    (self.lchd.take(), ray_box(o, inv, tmin, self.tmax, r.min, r.max))
                } else {
                    sink.fetch(Fetch { unit: FetchUnit::TrvNode, addr: first * 32, bytes: 64 });
                    self.stats.trv_steps += 2; // LCHD + RCHD
                    (ray_box(o, inv, tmin, self.tmax, l.min, l.max), ray_box(o, inv, tmin, self.tmax, r.min, r.max))
                };
                self.stats.node_fetches += 1;
                let d = self.depth + 1;
                match (hl, hr) {
                    (Some(tl), Some(tr)) => {
                        let right_first = match self.kind {
                            RayKind::Closest => tr < tl,
                            RayKind::Shadow => self.meta & crate::bvh::SATO_BIT != 0,
                        };
                        let (a, b) = if right_first { (r, l) } else { (l, r) };
                        if self.trail.is_set(d) {
                            // The first choice at this level is finished: take the second.
                            self.enter(b.link, b.meta, d);
                        } else {
                            let entry = StackEntry { link: b.link, meta: b.meta, depth: d };
                            if self.stack.push(entry) {
                                self.stats.discards += 1;
                            }
                            self.enter(a.link, a.meta, d);
                        }
                    }
                    (Some(_), None) => {
                        self.trail.set(d);
                        self.enter(l.link, l.meta, d);
                    }
                    (None, Some(_)) => {
                        self.trail.set(d);
                        self.enter(r.link, r.meta, d);
                    }
                    (None, None) => self.pop(),
                }
            }
            State::Prim => {
                let i = self.cursor;
                sink.fetch(Fetch { unit: FetchUnit::TrvPrimAabb, addr: i * 32, bytes: 32 });
                self.stats.trv_steps += 1;
                self.stats.prim_fetches += 1;
                let p = &tree.prims[i as usize];
                if ray_box(o, inv, tmin, self.tmax, p.min, p.max).is_some() {
                    self.state = State::Ist;
                } else {
                    self.advance();
                }
            }
            State::Ist => {
                let i = self.cursor;
                self.stats.ist_steps += 1;
                self.stats.tri_fetches += 1;
                let (hit, id) = match self.ist {
                    Ist::Wald => {
                        if !self.prim_aabb {
                            sink.fetch(Fetch { unit: FetchUnit::IstPrimAabb, addr: i * 32 + 24, bytes: 8 });
                        }
                        sink.fetch(Fetch { unit: FetchUnit::IstTriAccel, addr: i * 32, bytes: 32 });
                        let (p, a) = (&tree.prims[i as usize], &tree.tris[i as usize]);
                        (wald(&self.ray, self.tmax, p, a), a.id())
                    }
                    Ist::Watertight => {
                        sink.fetch(Fetch { unit: FetchUnit::IstTriVerts, addr: i * 48, bytes: 48 });
                        let v = &tree.verts[i as usize];
                        (watertight(&self.ray, self.tmax, v), v.id())
                    }
                };
                if let Some((t, beta, gamma)) = hit {
                    self.hit = Some(Hit { t, prim: i, id, beta, gamma });
                    self.tmax = t;
                    if self.kind == RayKind::Shadow {
                        self.state = State::Shd;
                        return;
                    }
                }
                self.advance();
            }
            State::Shd => {}
        }
    }
}

impl RayState {
    /// The TRV half of a round of the emulated T&I unit (`step_trv_pipe` in tni.wgsl): one pass
    /// through the TRV pipeline (TRV, RCHD or PRIM); nothing while the ray is in IST or done.
    pub fn trv_pass(&mut self, tree: &Tree, sink: &mut impl FetchSink) {
        if matches!(self.state, State::Trv | State::Rchd | State::Prim) {
            self.step(tree, sink);
        }
    }

    /// Whether the ray waits for the IST: it is, or has just become, in IST.
    pub fn wants_ist(&self) -> bool {
        self.state == State::Ist
    }
}

/// Traces one ray to the end.
pub fn trace(
    ray: Ray,
    kind: RayKind,
    tree: &Tree,
    cfg: &TniConfig,
    sink: &mut impl FetchSink,
) -> (Option<Hit>, RayStats) {
    let mut s = RayState::new(ray, kind, tree, cfg);
    while !s.done() {
        s.step(tree, sink);
    }
    (s.hit, s.stats)
}
