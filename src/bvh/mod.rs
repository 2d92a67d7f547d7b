//! The CPU side of the hybrid system: a shallow binned-SAH BVH builder (paper §3.2, §4.1;
//! DESIGN §4), its breadth-first output layout, the CPU refit (twin of the GTU refit) and the
//! tree report of Table 1 and Fig. 8.

mod build;
mod node;
mod refit;
mod report;

pub use build::{build, BuildParams, Preset};
pub use node::{half_area, sato_bit, Node, SATO_BIT, STACK_DEPTH_SHIFT};
pub use refit::refit;
pub use report::TreeReport;

/// The restart trail keeps one bit per tree level below the root (paper §3.4, Laine 2010):
/// a 32-bit trail allows leaves at depth 32 at most.
pub const TRAIL_WIDTH: u32 = 32;

/// A built tree: topology and bounds. Bounds are those of the frame it was built from; the GTU
/// refit replaces them every frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Bvh {
    /// Breadth-first nodes; `nodes[0]` is the root, `nodes[1]` padding, then sibling pairs.
    pub nodes: Vec<Node>,
    /// Leaf order: `perm[i]` is the scene-order index of the i-th primitive in leaf order.
    pub perm: Vec<u32>,
    /// Node index range of each depth (root first): every level is contiguous breadth-first,
    /// so the refit runs level by level from the last range to the first.
    pub levels: Vec<std::ops::Range<u32>>,
}

impl Bvh {
    /// Depth of the deepest leaf (the root is at depth 0).
    pub fn depth(&self) -> u32 {
        self.levels.len() as u32 - 1
    }

    pub fn leaf_count(&self) -> usize {
        self.nodes.iter().enumerate().filter(|(i, n)| *i != 1 && n.is_leaf()).count()
    }

    /// Nodes in the tree (the padding node not counted).
    pub fn node_count(&self) -> usize {
        if self.nodes.len() == 1 {
            1
        } else {
            self.nodes.len() - 1
        }
    }
}
