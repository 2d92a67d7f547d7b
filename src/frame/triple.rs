//! The triple buffer between the builder thread and the render loop (paper Fig. 1): three slots,
//! one the writer fills (back), one handed over (middle), one the reader uses (front). The writer
//! finishes a value in its back slot before it swaps it with the middle one, so the reader
//! never sees a value that is still being written, and neither side ever waits for the other
//! beyond the swap itself.

use std::sync::Mutex;

struct Slots<T> {
    slots: [Option<T>; 3],
    back: usize,
    middle: usize,
    front: usize,
    /// The middle slot holds a value the reader has not taken.
    fresh: bool,
}

pub struct TripleBuffer<T> {
    inner: Mutex<Slots<T>>,
}

impl<T> Default for TripleBuffer<T> {
    fn default() -> Self {
        TripleBuffer {
            inner: Mutex::new(Slots { slots: [None, None, None], back: 0, middle: 1, front: 2, fresh: false }),
        }
    }
}

impl<T> TripleBuffer<T> {
    /// Writer: stores a finished value and hands it over (replacing one the reader skipped).
    pub fn publish(&self, v: T) {
        let mut s = self.inner.lock().unwrap_or_else(|e| e.into_inner());
        let back = s.back;
        s.slots[back] = Some(v);
        let m = s.middle;
        s.middle = back;
        s.back = m;
        s.fresh = true;
    }

    /// Reader: the newest value handed over since the last call, if any.
    pub fn take(&self) -> Option<T> {
        let mut s = self.inner.lock().unwrap_or_else(|e| e.into_inner());
        if !s.fresh {
            return None;
        }
        let (m, f) = (s.middle, s.front);
        s.front = m;
        s.middle = f;
        s.fresh = false;
        s.slots[m].take()
    }
}
