//! The ray dispatcher (RD, paper §3.4: "The RD gets rays from the programmable shaders and
//! dispatches the rays to the TRV units"), the twin of `deal` in `shaders/tni.wgsl`. Each T&I
//! unit takes chunks of `chunk` rays, dealt round-robin over the units; once a round, its RD
//! hands the slots that are free after the round their next rays. How it picks among the free
//! slots of its TRV units is the policy ([`Dispatch`]), and it decides which rays share a TRV
//! unit's L1 — the coherence its hit rate lives on.
//!
//! Every free slot takes a position in the sequence it draws from, also past the last ray, so a
//! slot's ray is a function of the free slots alone, equal on every adapter.

/// What the RD needs of its unit's configuration (`UnitConfig::shape`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct UnitShape {
    pub units: u32,
    pub trv_units: u32,
    /// Ray slots per TRV unit.
    pub slots: u32,
    /// Rays per chunk dealt round-robin to the units.
    pub chunk: u32,
}

impl UnitShape {
    /// The j-th ray of unit u, or `None` past the end.
    pub fn unit_ray(&self, u: u32, j: u32, count: u32) -> Option<u32> {
        let c = u + (j / self.chunk) * self.units;
        let r = c * self.chunk + j % self.chunk;
        (r < count).then_some(r)
    }
}

/// How the RD fills the free slots of a round.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Dispatch {
    /// The unit's first-in, first-out sequence into the free slots in slot order (TRV unit 0's
    /// first): a fixed-priority arbiter, the cheapest hardware. The first fill gives each TRV
    /// unit 32 neighbouring rays; refills go to whichever TRV units freed slots.
    #[default]
    SlotOrder,
    /// Each TRV unit draws from its own sequence of groups of `slots` neighbouring rays (the
    /// groups dealt round-robin over all TRV units of all T&I units): a TRV unit's slots always
    /// hold neighbouring rays, at the cost of an RD that partitions its rays by TRV unit.
    TrvGroups,
    /// The unit's first-in, first-out sequence, one ray at a time to the next TRV unit with a
    /// free slot, round-robin (an arbiter whose priority rotates past the TRV unit served
    /// last): consecutive rays go to different TRV units.
    FirstFree,
}

impl Dispatch {
    pub const ALL: [Dispatch; 3] = [Dispatch::SlotOrder, Dispatch::TrvGroups, Dispatch::FirstFree];

    pub fn name(self) -> &'static str {
        match self {
            Dispatch::SlotOrder => "slot_order",
            Dispatch::TrvGroups => "trv_groups",
            Dispatch::FirstFree => "first_free",
        }
    }

    /// `slot_order`, `trv_groups` or `first_free`.
    pub fn parse(s: &str) -> Result<Dispatch, String> {
        Dispatch::ALL
            .into_iter()
            .find(|d| d.name() == s)
            .ok_or_else(|| format!("dispatch {s:?}: one of {}", Dispatch::ALL.map(|d| d.name()).join(", ")))
    }

    /// The kernel's `DISPATCH` override.
    pub fn code(self) -> u32 {
        self as u32
    }
}

/// One T&I unit's RD: where it is in its sequences.
pub struct RayDispatcher {
    policy: Dispatch,
    unit: u32,
    shape: UnitShape,
    /// The next position in the unit's sequence (`SlotOrder`, `FirstFree`).
    cursor: u32,
    /// Per TRV unit, the next position in its own sequence (`TrvGroups`).
    trv_cursor: Vec<u32>,
    /// The TRV unit the next deal starts at (`FirstFree`).
    next_trv: u32,
}

impl RayDispatcher {
    pub fn new(policy: Dispatch, unit: u32, shape: UnitShape) -> Self {
        RayDispatcher { policy, unit, shape, cursor: 0, trv_cursor: vec![0; shape.trv_units as usize], next_trv: 0 }
    }

    /// The j-th ray of TRV unit t of this unit under `TrvGroups`, or `None` past the end.
    fn trv_ray(&self, t: u32, j: u32, count: u32) -> Option<u32> {
        let (per_unit, slots) = (self.shape.trv_units, self.shape.slots);
        let c = self.unit * per_unit + t + (j / slots) * self.shape.units * per_unit;
        let r = c * slots + j % slots;
        (r < count).then_some(r)
    }

    /// Whether the RD has no ray left for TRV unit `t` (for every TRV unit but under
    /// `TrvGroups`, whether the unit's sequence is used up).
    pub fn exhausted(&self, t: u32, count: u32) -> bool {
        match self.policy {
            Dispatch::TrvGroups => self.trv_ray(t, self.trv_cursor[t as usize], count).is_none(),
            _ => self.shape.unit_ray(self.unit, self.cursor, count).is_none(),
        }
    }

    /// The free slot the policy serves next (`None`: no free slot with a ray to come), without
    /// taking a ray: the lowest free slot (`SlotOrder`, and `TrvGroups` among the TRV units with
    /// rays left), or the first free slot of the next TRV unit in turn (`FirstFree`).
    pub fn pick(&self, free: &[bool], count: u32) -> Option<usize> {
        let slots = self.shape.slots as usize;
        match self.policy {
            Dispatch::SlotOrder => free.iter().position(|&f| f),
            Dispatch::TrvGroups => (0..free.len()).find(|&k| free[k] && !self.exhausted((k / slots) as u32, count)),
            Dispatch::FirstFree => {
                let trvs = self.shape.trv_units as usize;
                (0..trvs)
                    .map(|s| (self.next_trv as usize + s) % trvs)
                    .find_map(|t| (t * slots..(t + 1) * slots).find(|&k| free[k]))
            }
        }
    }

    /// Slot `k` was given a ray from elsewhere (the cycle-level simulation's rays whose parent
    /// has returned): under `FirstFree` the next turn goes to the TRV unit after its.
    pub fn served(&mut self, k: usize) {
        if self.policy == Dispatch::FirstFree {
            self.next_trv = (k as u32 / self.shape.slots + 1) % self.shape.trv_units;
        }
    }

    /// One ray for slot `k` (a slot [`RayDispatcher::pick`] chose): the next of its sequence,
    /// `None` past the end. The cycle-level simulation deals a ray a cycle this way; repeated
    /// over the free slots of a round it gives what one [`RayDispatcher::deal`] gives.
    pub fn take(&mut self, k: usize, count: u32) -> Option<u32> {
        let t = k as u32 / self.shape.slots;
        match self.policy {
            Dispatch::TrvGroups => {
                let j = &mut self.trv_cursor[t as usize];
                let at = *j;
                *j += 1;
                self.trv_ray(t, at, count)
            }
            _ => {
                self.served(k);
                self.cursor += 1;
                self.shape.unit_ray(self.unit, self.cursor - 1, count)
            }
        }
    }

    /// Rays for the free slots (`free[k]`: slot k has no ray), as (slot, ray) pairs.
    pub fn deal(&mut self, free: &[bool], count: u32) -> Vec<(usize, u32)> {
        let free_slots = free.iter().enumerate().filter(|(_, &f)| f).map(|(k, _)| k);
        let mut out = Vec::new();
        match self.policy {
            Dispatch::SlotOrder => {
                for (rank, k) in free_slots.enumerate() {
                    if let Some(r) = self.shape.unit_ray(self.unit, self.cursor + rank as u32, count) {
                        out.push((k, r));
                    }
                }
                self.cursor += free.iter().filter(|&&f| f).count() as u32;
            }
            Dispatch::TrvGroups => {
                for k in free_slots {
                    let t = k as u32 / self.shape.slots;
                    let j = &mut self.trv_cursor[t as usize];
                    let at = *j;
                    *j += 1;
                    if let Some(r) = self.trv_ray(t, at, count) {
                        out.push((k, r));
                    }
                }
            }
            Dispatch::FirstFree => {
                let (trvs, slots) = (self.shape.trv_units as usize, self.shape.slots as usize);
                let lists: Vec<Vec<usize>> =
                    (0..trvs).map(|t| (t * slots..(t + 1) * slots).filter(|&k| free[k]).collect()).collect();
                let most = lists.iter().map(Vec::len).max().unwrap_or(0);
                let (start, mut rank, mut last) = (self.next_trv as usize, 0u32, None);
                // Pass i gives the i-th free slot of each TRV unit that has one its ray, the TRV
                // units taken from `start` round.
                for i in 0..most {
                    for s in 0..trvs {
                        let t = (start + s) % trvs;
                        if let Some(&k) = lists[t].get(i) {
                            if let Some(r) = self.shape.unit_ray(self.unit, self.cursor + rank, count) {
                                out.push((k, r));
                            }
                            rank += 1;
                            last = Some(t);
                        }
                    }
                }
                self.cursor += rank;
                if let Some(t) = last {
                    self.next_trv = ((t + 1) % trvs) as u32;
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> UnitShape {
        UnitShape { units: 2, trv_units: 3, slots: 2, chunk: 4 }
    }

    /// Hand-worked deals of 2 units of 3 TRV units × 2 slots, chunks of 4 (unit 0's sequence:
    /// rays 0-3, 8-11, 16-19, …).
    #[test]
    fn each_policy_deals_as_worked_by_hand() {
        let all = [true; 6];
        let mut rd = RayDispatcher::new(Dispatch::SlotOrder, 0, cfg());
        assert_eq!(rd.deal(&all, 100), [(0, 0), (1, 1), (2, 2), (3, 3), (4, 8), (5, 9)]);
        assert_eq!(rd.deal(&[false, true, false, false, false, true], 100), [(1, 10), (5, 11)]);
        // TRV unit t of unit 0 is group 0·3 + t, then + 6 per group: TRV 0 rays 0, 1, 12, 13.
        let mut rd = RayDispatcher::new(Dispatch::TrvGroups, 0, cfg());
        assert_eq!(rd.deal(&all, 100), [(0, 0), (1, 1), (2, 2), (3, 3), (4, 4), (5, 5)]);
        assert_eq!(rd.deal(&[true, false, false, false, false, true], 100), [(0, 12), (5, 16)]);
        // One ray per TRV unit in turn, from TRV 0; the next deal starts after the last served.
        let mut rd = RayDispatcher::new(Dispatch::FirstFree, 0, cfg());
        assert_eq!(rd.deal(&all, 100), [(0, 0), (2, 1), (4, 2), (1, 3), (3, 8), (5, 9)]);
        assert_eq!(rd.next_trv, 0);
        assert_eq!(rd.deal(&[false, true, false, false, true, true], 100), [(1, 10), (4, 11), (5, 16)]);
        assert_eq!(rd.next_trv, 0);
        assert_eq!(rd.deal(&[false, false, true, false, false, false], 100), [(2, 17)]);
        assert_eq!(rd.next_trv, 2);
        // Past the last ray a slot stays empty.
        assert_eq!(rd.deal(&[true, false, false, false, false, false], 18), []);
    }

    /// A ray at a time (`pick`, then `take`) over the free slots of a round gives the slots and
    /// rays one `deal` gives, in its order, for every policy and a run of rounds.
    #[test]
    fn a_ray_at_a_time_deals_as_a_round_does() {
        let c = cfg();
        let mut rng = crate::scene::rng::Rng::new(7);
        for policy in Dispatch::ALL {
            let (mut a, mut b) = (RayDispatcher::new(policy, 1, c), RayDispatcher::new(policy, 1, c));
            for _ in 0..12 {
                let free: Vec<bool> = (0..6).map(|_| rng.f32() < 0.5).collect();
                let whole = a.deal(&free, 40);
                let mut f = free.clone();
                let mut one = Vec::new();
                while let Some(k) = b.pick(&f, 40) {
                    f[k] = false;
                    if let Some(r) = b.take(k, 40) {
                        one.push((k, r));
                    }
                }
                assert_eq!(one, whole, "{policy:?}, free {free:?}");
            }
        }
    }

    #[test]
    fn names_parse_back() {
        for d in Dispatch::ALL {
            assert_eq!(Dispatch::parse(d.name()), Ok(d));
        }
        assert!(Dispatch::parse("fifo").unwrap_err().contains("slot_order"));
    }
}
