//! Ownership of the device's tree slots (paper §3.2, Fig. 1: "asynchronous BVH construction on
//! CPUs and our ray-tracing hardware require triple buffering of tree data"). Each frame's tree
//! lives in one slot, `seq % slots`, and goes through three stages there: *upload* (a new
//! topology and its leaf order written from the CPU), *GTU* (records and refit for the frame's
//! geometry) and *T&I* (tracing and shading). With three slots the pipelined render loop runs
//! the upload of frame f + 2, the GTU of f + 1 and the T&I of f at once, each in its own slot.
//!
//! [`SlotRing`] is the host's state machine: a stage may write a slot only when the slot's
//! previous frame has left the T&I stage (its results were read back), and each stage must
//! follow the one before for the same frame. It answers a refused transition with an error,
//! never a panic. The device-side check ([`stamp`], `shaders/slot_check.wgsl`, twin [`check`])
//! is independent of it: every stage writes its (frame, stage) stamp into the slot's generation
//! word in queue order before its own writes, and a checked T&I stage reads the word at its
//! start and its end, so a write by any other frame in between shows as a mismatch.

/// A frame's stage in its tree slot (the render loop's, `render::pipeline`).
pub use crate::render::pipeline::Stage;

crate::wgsl_struct! {
    /// `CheckParams` of slot_check.wgsl: the [`stamp`] a slot's generation word must hold.
    #[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
    pub struct CheckParams {
        pub expected: [u32; 4],
    }
}

/// The generation word a stage of frame `seq` writes into its slot: (seq low, seq high,
/// stage, 0).
pub fn stamp(seq: u64, stage: Stage) -> [u32; 4] {
    [seq as u32, (seq >> 32) as u32, stage as u32, 0]
}

/// `check_slot` of slot_check.wgsl: `result` is (checks, mismatches, the last mismatching
/// word's seq low, seq high, stage).
pub fn check(expected: [u32; 4], found: [u32; 4], result: &mut [u32; 8]) {
    result[0] += 1;
    if found[..3] != expected[..3] {
        result[1] += 1;
        result[2] = found[0];
        result[3] = found[1];
        result[4] = found[2];
    }
}

/// What a slot holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Holds {
    /// Nothing a submitted pass still reads.
    Free,
    /// Frame `seq`, past the stage.
    Frame { seq: u64, stage: Stage },
}

/// A refused transition.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("tree slot {slot}: the {stage:?} stage of frame {seq} was refused: the slot {holds}")]
pub struct OwnershipError {
    pub slot: usize,
    pub seq: u64,
    pub stage: Stage,
    pub holds: String,
}

/// The host's state machine of the tree slots.
#[derive(Clone, Debug)]
pub struct SlotRing {
    slots: Vec<Holds>,
    /// The first frame of the ring: frame `base` goes to slot 0.
    base: u64,
    /// Transitions done (for the tests: a race that never ran proves nothing).
    pub transitions: u64,
}

impl SlotRing {
    /// `slots` free slots, frame `base` the first to come.
    pub fn new(slots: usize, base: u64) -> SlotRing {
        SlotRing { slots: vec![Holds::Free; slots.max(1)], base, transitions: 0 }
    }

    /// The slot of frame `seq`.
    pub fn slot_of(&self, seq: u64) -> usize {
        (seq.wrapping_sub(self.base) % self.slots.len() as u64) as usize
    }

    /// Frame `seq` enters `stage` in its slot; returns the slot. Upload needs a free slot, GTU
    /// the frame's upload, T&I the frame's GTU.
    pub fn enter(&mut self, seq: u64, stage: Stage) -> Result<usize, OwnershipError> {
        let slot = self.slot_of(seq);
        let now = self.slots[slot];
        let ok = match (stage, now) {
            (Stage::Upload, Holds::Free) => true,
            (Stage::Gtu, Holds::Frame { seq: s, stage: Stage::Upload }) => s == seq,
            (Stage::Tni, Holds::Frame { seq: s, stage: Stage::Gtu }) => s == seq,
            _ => false,
        };
        if !ok {
            let holds = match now {
                Holds::Free => "is free".to_string(),
                Holds::Frame { seq: s, stage: st } => format!("holds frame {s} in its {st:?} stage"),
            };
            return Err(OwnershipError { slot, seq, stage, holds });
        }
        self.slots[slot] = Holds::Frame { seq, stage };
        self.transitions += 1;
        Ok(slot)
    }

    /// Frame `seq` is done with its slot: its T&I results were read back, or it was dropped
    /// before its T&I (a submitted GTU pass then still runs before any later write to the slot,
    /// in queue order).
    pub fn release(&mut self, seq: u64) -> Result<(), OwnershipError> {
        let slot = self.slot_of(seq);
        match self.slots[slot] {
            Holds::Frame { seq: s, .. } if s == seq => {
                self.slots[slot] = Holds::Free;
                self.transitions += 1;
                Ok(())
            }
            h => Err(OwnershipError {
                slot,
                seq,
                stage: Stage::Tni,
                holds: format!("{h:?} (releasing a frame it does not hold)"),
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn three_slots_run_upload_gtu_and_tni_of_three_frames_at_once() {
        let mut r = SlotRing::new(3, 0);
        r.enter(0, Stage::Upload).unwrap();
        r.enter(1, Stage::Upload).unwrap();
        r.enter(0, Stage::Gtu).unwrap();
        for f in 0..20u64 {
            // Fig. 1's order within a frame's turn: upload f + 2, GTU f + 1, T&I f.
            assert_eq!(r.enter(f + 2, Stage::Upload).unwrap(), ((f + 2) % 3) as usize);
            r.enter(f + 1, Stage::Gtu).unwrap();
            r.enter(f, Stage::Tni).unwrap();
            // Frame f + 3 would write f's slot while its T&I reads it.
            let e = r.enter(f + 3, Stage::Upload).unwrap_err();
            assert_eq!((e.slot, e.seq), ((f % 3) as usize, f + 3));
            r.release(f).unwrap();
        }
    }

    #[test]
    fn a_stage_out_of_order_is_refused() {
        let mut r = SlotRing::new(3, 0);
        assert!(r.enter(0, Stage::Gtu).is_err(), "GTU before upload");
        r.enter(0, Stage::Upload).unwrap();
        assert!(r.enter(0, Stage::Tni).is_err(), "T&I before GTU");
        assert!(r.enter(3, Stage::Upload).is_err(), "another frame into a slot that is not free");
        assert!(r.release(3).is_err(), "a frame the slot does not hold");
        r.enter(0, Stage::Gtu).unwrap();
        r.release(0).unwrap();
        r.enter(3, Stage::Upload).unwrap();
    }

    #[test]
    fn the_check_counts_a_stamp_of_another_frame_or_stage() {
        let mut res = [0u32; 8];
        check(stamp(5, Stage::Gtu), stamp(5, Stage::Gtu), &mut res);
        assert_eq!(res[..2], [1, 0]);
        check(stamp(5, Stage::Gtu), stamp(8, Stage::Upload), &mut res);
        assert_eq!(res[..5], [2, 1, 8, 0, Stage::Upload as u32]);
        check(stamp(1 << 33, Stage::Gtu), stamp(1, Stage::Gtu), &mut res);
        assert_eq!(res[1], 2, "the high word counts");
    }
}
