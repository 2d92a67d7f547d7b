//! The short stack and the restart trail (Laine 2010), as the TRV_POST state uses them
//! (paper §3.4, Fig. 6). The trail has one bit per tree level: bit `32 − d` belongs to the
//! children at depth `d`. A set bit means "the first-choice child at this level is finished
//! (or was the only one hit)": restarting from the root, traversal then takes the other child.
//! The stack caches far children; when full its bottom entry is discarded, and when it is empty
//! the traversal restarts from the root and the trail steers it past finished subtrees.

/// The restart trail of one ray.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RestartTrail(pub u32);

impl RestartTrail {
    /// The trail bit of the children at depth `d` (1..=32).
    #[inline]
    pub fn bit(d: u32) -> u32 {
        debug_assert!((1..=32).contains(&d));
        1u32 << (32 - d)
    }

    #[inline]
    pub fn is_set(&self, d: u32) -> bool {
        self.0 & Self::bit(d) != 0
    }

    #[inline]
    pub fn set(&mut self, d: u32) {
        self.0 |= Self::bit(d);
    }

    /// The node at depth `d` (≥ 1) is finished: clear the bits below it and add its bit, which
    /// carries through every level whose second child is finished too. Returns the depth of
    /// the level whose second child comes next, or `None` when the whole tree is finished.
    #[inline]
    pub fn pop(&mut self, d: u32) -> Option<u32> {
        let bit = Self::bit(d);
        self.0 = (self.0 & !(bit - 1)).wrapping_add(bit);
        if self.0 == 0 {
            return None;
        }
        Some(32 - self.0.trailing_zeros())
    }
}

/// The maximum short-stack size (DESIGN: 0..=16 entries).
pub const MAX_STACK: usize = 16;

/// Where the kernels keep an entry's depth in a node's meta word (the tree's layout sets it).
pub use crate::bvh::STACK_DEPTH_SHIFT;

/// A stacked far child: its node record's links and its depth.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StackEntry {
    pub link: u32,
    pub meta: u32,
    pub depth: u32,
}

/// A short stack of `cap` entries (0..=16) whose bottom entry is discarded when it is full,
/// kept as a ring so that pushes and pops are O(1) as in the hardware.
#[derive(Clone, Copy, Debug)]
pub struct ShortStack {
    entries: [StackEntry; MAX_STACK],
    cap: u32,
    /// Index of the next free slot (mod cap) and the number of live entries.
    top: u32,
    len: u32,
}

impl ShortStack {
    pub fn new(cap: usize) -> Self {
        assert!(cap <= MAX_STACK, "stack size {cap} over {MAX_STACK}");
        ShortStack { entries: [StackEntry::default(); MAX_STACK], cap: cap as u32, top: 0, len: 0 }
    }

    pub fn len(&self) -> usize {
        self.len as usize
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    pub fn clear(&mut self) {
        self.len = 0;
        self.top = 0;
    }

    /// Pushes `e`; when full, the bottom-most entry is overwritten (discarded). Returns whether an
    /// entry was discarded.
    #[inline]
    pub fn push(&mut self, e: StackEntry) -> bool {
        if self.cap == 0 {
            return true;
        }
        self.entries[self.top as usize] = e;
        // A wrap by compare, as the kernel does it (no vector integer division there).
        self.top = if self.top + 1 >= self.cap { 0 } else { self.top + 1 };
        if self.len == self.cap {
            true
        } else {
            self.len += 1;
            false
        }
    }

    #[inline]
    pub fn pop(&mut self) -> Option<StackEntry> {
        if self.len == 0 {
            return None;
        }
        self.top = if self.top == 0 { self.cap - 1 } else { self.top - 1 };
        self.len -= 1;
        Some(self.entries[self.top as usize])
    }
}
