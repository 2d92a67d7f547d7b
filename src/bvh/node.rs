//! The BVH node of DESIGN §3: 32 bytes, breadth-first, the two children of a node adjacent and
//! 64-byte aligned (node 1 is padding), so one cache block holds a sibling pair.

/// Bit of `meta` that holds the SATO order: set when the right child comes first for shadow rays.
pub const SATO_BIT: u32 = 1 << 31;

/// Where the kernels keep a short-stack entry's depth: in its meta word from this bit on (bits
/// 25..30), below the SATO bit (`shaders/common_trail.wgsl`: an entry in two words instead of
/// three). A leaf's count, the rest of meta, must stay below `1 << STACK_DEPTH_SHIFT`, which
/// the builder's `max_leaf` bounds.
pub const STACK_DEPTH_SHIFT: u32 = 25;

crate::wgsl_struct! {
    /// 32 bytes: AABB (24 B) + links (8 B). In WGSL each corner is three scalar members (a
    /// `vec3` would be 16-byte aligned) and `meta`, reserved there, is `info`.
    #[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
    pub struct Node {
        @wgsl [lo_x, lo_y, lo_z]
        pub min: [f32; 3], // 12 B
        @wgsl [hi_x, hi_y, hi_z]
        pub max: [f32; 3], // 12 B
        /// Inner node: index of the left child (the right is `link + 1`). Leaf: first primitive in
        /// leaf order.
        pub link: u32, // 4 B
        /// Bits 0..31: primitive count (0 for an inner node). Bit 31: SATO order (inner nodes).
        @wgsl [info]
        pub meta: u32, // 4 B
    }
}

const _: () = assert!(std::mem::size_of::<Node>() == 32);

impl Node {
    pub fn is_leaf(&self) -> bool {
        self.count() > 0
    }

    pub fn count(&self) -> u32 {
        self.meta & !SATO_BIT
    }

    /// Shadow rays visit the right child first when this is set.
    pub fn sato_right_first(&self) -> bool {
        self.meta & SATO_BIT != 0
    }

    pub fn surface_area(&self) -> f32 {
        half_area(self.min, self.max)
    }
}

/// Half the surface area of a box: SAH costs only need ratios.
pub fn half_area(lo: [f32; 3], hi: [f32; 3]) -> f32 {
    let d = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    d[0] * d[1] + d[1] * d[2] + d[2] * d[0]
}

/// The SATO order bit for children with these boxes (Nah & Manocha 2014): the child with the
/// larger surface area first, as it is the likelier to hold an occluder.
pub fn sato_bit(left: &Node, right: &Node) -> u32 {
    if right.surface_area() > left.surface_area() {
        SATO_BIT
    } else {
        0
    }
}
