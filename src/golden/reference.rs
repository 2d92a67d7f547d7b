//! A full-stack traversal, written independently of the FSM: the reference that the short-stack
//! restart-trail traversal must equal for every stack size (DESIGN §5). Same box and triangle
//! tests, same child order, an unbounded stack, no trail.

use super::ist::wald;
use super::ray::{inv_dir, ray_box, Hit, Ray, RayKind};
use super::tni::Tree;
use crate::bvh::Node;

pub fn trace(ray: &Ray, kind: RayKind, tree: &Tree, prim_aabb: bool) -> Option<Hit> {
    let inv = inv_dir(ray.dir);
    let mut tmax = ray.tmax;
    let mut best = None;
    let mut stack: Vec<Node> = vec![tree.nodes[0]];
    while let Some(n) = stack.pop() {
        if n.is_leaf() {
            for i in n.link..n.link + n.count() {
                let p = &tree.prims[i as usize];
                if prim_aabb && ray_box(ray.origin, inv, ray.tmin, tmax, p.min, p.max).is_none() {
                    continue;
                }
                let a = &tree.tris[i as usize];
                if let Some((t, beta, gamma)) = wald(ray, tmax, p, a) {
                    best = Some(Hit { t, prim: i, id: a.id(), beta, gamma });
                    tmax = t;
                    if kind == RayKind::Shadow {
                        return best;
                    }
                }
            }
            continue;
        }
        let (l, r) = (tree.nodes[n.link as usize], tree.nodes[n.link as usize + 1]);
        let hl = ray_box(ray.origin, inv, ray.tmin, tmax, l.min, l.max);
        let hr = ray_box(ray.origin, inv, ray.tmin, tmax, r.min, r.max);
        let right_first = match (kind, hl, hr) {
            (RayKind::Closest, Some(tl), Some(tr)) => tr < tl,
            (RayKind::Shadow, _, _) => n.sato_right_first(),
            _ => false,
        };
        // Push the second choice first so that the first choice is popped next.
        let order = if right_first { [(l, hl), (r, hr)] } else { [(r, hr), (l, hl)] };
        for (c, h) in order {
            if h.is_some() {
                stack.push(c);
            }
        }
    }
    best
}
