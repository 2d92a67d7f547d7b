//! The twin of `shaders/plain.wgsl`: a textbook traversal that the benchmark measures HART's
//! kernels against (not a path for users). One ray per invocation, a full stack of node
//! indices, both children tested at each inner node, the nearer (closest-hit) or the SATO child
//! (shadow) taken and the other pushed; a leaf's triangles go straight to Wald's test. It reads
//! the same records as the T&I unit, on a tree built for it (1:1, no primAABB tests).
//!
//! Counters mean what they mean for the T&I unit: 2 TRV steps and one node fetch per inner-node
//! visit, one IST step and one triangle fetch per ray-triangle test.

use super::ist::wald;
use super::ray::{inv_dir, ray_box, Hit, Ray, RayKind};
use super::tni::{RayStats, Tree};
use crate::bvh::TRAIL_WIDTH;

/// Stack entries: a tree is at most `TRAIL_WIDTH` levels deep and a visit pushes at most one
/// node, so the stack never overflows.
pub const STACK: usize = TRAIL_WIDTH as usize;

/// Traces one ray to the end: its hit and counters.
pub fn trace(ray: &Ray, kind: RayKind, tree: &Tree) -> (Option<Hit>, RayStats) {
    let inv = inv_dir(ray.dir);
    let mut tmax = ray.tmax;
    let mut best = None;
    let mut st = RayStats::default();
    let mut stack = [0u32; STACK];
    let mut sp = 0usize;
    let mut node = 0u32;
    loop {
        let n = tree.nodes[node as usize];
        if n.is_leaf() {
            for i in n.link..n.link + n.count() {
                st.ist_steps += 1;
                st.tri_fetches += 1;
                let a = &tree.tris[i as usize];
                if let Some((t, beta, gamma)) = wald(ray, tmax, &tree.prims[i as usize], a) {
                    best = Some(Hit { t, prim: i, id: a.id(), beta, gamma });
                    tmax = t;
                    if kind == RayKind::Shadow {
                        return (best, st);
                    }
                }
            }
        } else {
            st.trv_steps += 2;
            st.node_fetches += 1;
            let (l, r) = (tree.nodes[n.link as usize], tree.nodes[n.link as usize + 1]);
            let hl = ray_box(ray.origin, inv, ray.tmin, tmax, l.min, l.max);
            let hr = ray_box(ray.origin, inv, ray.tmin, tmax, r.min, r.max);
            match (hl, hr) {
                (Some(tl), Some(tr)) => {
                    let right_first = match kind {
                        RayKind::Closest => tr < tl,
                        RayKind::Shadow => n.sato_right_first(),
                    };
                    let (near, far) = if right_first { (n.link + 1, n.link) } else { (n.link, n.link + 1) };
                    stack[sp] = far;
                    sp += 1;
                    node = near;
                    continue;
                }
                (Some(_), None) => {
                    node = n.link;
                    continue;
                }
                (None, Some(_)) => {
                    node = n.link + 1;
                    continue;
                }
                (None, None) => {}
            }
        }
        if sp == 0 {
            return (best, st);
        }
        sp -= 1;
        node = stack[sp];
    }
}
