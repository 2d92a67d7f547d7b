//! The emulated T&I unit, the twin of `trace_emulate` in `shaders/tni.wgsl` (the rounds) and
//! of the caches' round in `shaders/tni_caches.wgsl` ([`UnitCaches`]; `replay_caches` in
//! `tni_replay.wgsl` and, with the waits, `trace_emulate` run it): T&I units of
//! `trv_units × slots` ray slots, each ray a fixed function of its index away from its unit and
//! slot; lock-step rounds in which every busy slot makes the IST pass the unit's IST queue
//! granted it in the round before ([`IstQueue`]: first come, first served, `ist_per_round`
//! passes a round), then one pass through the TRV pipeline, and records its accesses
//! ([`RoundRecord`]); then the caches see the round's accesses in a defined order — each TRV
//! unit's L1 its slots in order (with cache-data reuse), the IST L1 all slots in order, each L2
//! bank its requests in slot order — and the unit's ray dispatcher refills the empty slots
//! ([`super::dispatch`]). Hit rates are therefore a function of the input alone, equal on every
//! adapter and every run.

use super::anatomy::{MissAnatomy, Shadow};
use super::cache::{Cache, CacheConfig, CacheStats};
pub use super::dispatch::Dispatch;
use super::dispatch::{RayDispatcher, UnitShape};
use super::ray::{Hit, Ray, RayKind};
use super::tni::{Fetch, FetchSink, FetchUnit, RayState, RayStats, TniConfig, Tree};
use rayon::prelude::*;

/// The hardware configuration of the emulated units (paper §4.2 by default).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct UnitConfig {
    /// T&I units (GPU workgroups).
    pub units: u32,
    pub trv_units: u32,
    /// Ray slots per TRV unit.
    pub slots: u32,
    /// Rays per chunk dealt round-robin to the units.
    pub chunk: u32,
    /// How each unit's ray dispatcher fills its free slots (the hardware file's `dispatch`).
    #[serde(default)]
    pub dispatch: Dispatch,
    pub trv_l1: CacheConfig,
    pub trv_l2: CacheConfig,
    pub ist_l1: CacheConfig,
    pub l2_banks: u32,
    /// The cache-data reuse scheme of §3.5.
    pub reuse: bool,
    /// The order primary rays are issued in (the hardware file's `ray_order`).
    pub order: super::raygen::RayOrder,
    /// Two TRV passes per inner node (Fig. 6's LCHD and RCHD, one ray-AABB test each), else one
    /// pass testing both children (the hardware file's `node_passes`).
    pub two_pass: bool,
    /// IST passes the unit's IST units make per round, served first come, first served to the
    /// slots that wait for them (the hardware file's `ist_per_unit × slots_per_trv` with
    /// `ist_queue = true`); 0 grants every request. A granted ray makes its IST pass at the start of
    /// the next round.
    pub ist_per_round: u32,
    /// Rounds a ray waits beyond its next for a block from memory (an L2 or IST L1 miss; the
    /// hardware file's memory latency in rounds of `slots` cycles); 0 serves every access within
    /// its round, as if the latency were hidden whatever it is.
    pub memory_rounds: u32,
    /// The ray accumulation buffers (§3.4, §4.2): a ray waiting for a block waits in its TRV
    /// unit's buffer while the other slots go on, and rays waiting for one block go on together
    /// when it arrives. Without them a TRV pipeline stalls on a miss: every slot of the TRV unit
    /// waits for the slowest block of its slots in that round.
    pub accumulate: bool,
    /// Classify every miss as compulsory, capacity or conflict, and count the hits on blocks in
    /// flight ([`super::anatomy`]): an analysis of the golden model, which the kernels leave
    /// out (their counters are the same either way). Off by default: it costs a fully
    /// associative shadow of every cache.
    #[serde(default)]
    pub classify_misses: bool,
    /// The caches keep their contents from one wave of a frame to the next (the hardware file's
    /// `[caches] warm`): the tags (and the misses' classes' history) carry over, every block
    /// counts as arrived, and each wave's counters start from zero. Off, every wave starts with
    /// empty caches. The frame's state is a [`FrameCaches`].
    #[serde(default)]
    pub warm_caches: bool,
}

impl Default for UnitConfig {
    fn default() -> Self {
        UnitConfig {
            units: 6,
            trv_units: 16,
            slots: 32,
            chunk: 64,
            dispatch: Dispatch::SlotOrder,
            trv_l1: CacheConfig::TRV_L1,
            trv_l2: CacheConfig::TRV_L2,
            ist_l1: CacheConfig::IST_L1,
            l2_banks: 8,
            reuse: true,
            order: super::raygen::RayOrder::Scanline,
            two_pass: true,
            ist_per_round: 32,
            memory_rounds: 1,
            accumulate: true,
            classify_misses: false,
            warm_caches: false,
        }
    }
}

impl UnitConfig {
    pub fn validate(&self) -> Result<(), String> {
        for (c, w) in [(&self.trv_l1, "TRV L1"), (&self.trv_l2, "TRV L2"), (&self.ist_l1, "IST L1")] {
            c.validate(w)?;
        }
        if self.trv_l1.block_bytes != self.trv_l2.block_bytes || self.trv_l1.block_bytes != self.ist_l1.block_bytes {
            return Err("all caches must share one block size".into());
        }
        let n = self.trv_units * self.slots;
        if self.units == 0 || n == 0 || n > 512 || self.chunk == 0 || self.l2_banks == 0 {
            return Err(format!("{} TRV units x {} slots: 1..=512 slots per T&I unit", self.trv_units, self.slots));
        }
        self.order.validate()?;
        // The cache replay's per-TRV-unit lists and per-bank segments are sized for these.
        if self.trv_units > 64 || self.l2_banks > 16 {
            return Err(format!(
                "{} TRV units and {} L2 banks: at most 64 TRV units and 16 banks per T&I unit",
                self.trv_units, self.l2_banks
            ));
        }
        Ok(())
    }

    pub fn slots_per_unit(&self) -> u32 {
        self.trv_units * self.slots
    }

    /// The j-th ray of unit u, or `None` past the end.
    pub fn unit_ray(&self, u: u32, j: u32, count: u32) -> Option<u32> {
        self.shape().unit_ray(u, j, count)
    }

    /// What the ray dispatcher needs of it.
    pub fn shape(&self) -> UnitShape {
        UnitShape { units: self.units, trv_units: self.trv_units, slots: self.slots, chunk: self.chunk }
    }
}

/// Where each buffer starts in the one address space the caches see.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AddressLayout {
    pub prim_base: u32,
    pub tri_base: u32,
}

impl AddressLayout {
    pub fn new(nodes: usize, prims: usize) -> Self {
        let up = |x: usize| x.div_ceil(4096) * 4096;
        let prim_base = up(nodes * 32);
        AddressLayout { prim_base: prim_base as u32, tri_base: (prim_base + up(prims * 32)) as u32 }
    }

    pub fn of(tree: &Tree) -> Self {
        Self::new(tree.nodes.len(), tree.prims.len())
    }

    pub fn global(&self, f: &Fetch) -> (u32, u32) {
        let base = match f.unit {
            FetchUnit::TrvNode => 0,
            FetchUnit::TrvPrimAabb | FetchUnit::IstPrimAabb => self.prim_base,
            FetchUnit::IstTriAccel | FetchUnit::IstTriVerts => self.tri_base,
        };
        (base + f.addr, f.bytes)
    }
}

/// Cache counters of the emulated units, summed over units.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct UnitReport {
    pub trv_l1: CacheStats,
    /// L1 hits that were cache-data reuse (included in `trv_l1.hits`).
    pub reuse_hits: u64,
    pub trv_l2: CacheStats,
    pub l2_conflicts: u64,
    pub ist_l1: CacheStats,
    pub rounds: u64,
    /// Slot-rounds in which a ray waited in the IST queue and made no pass.
    pub ist_stalls: u64,
    /// Slot-rounds in which a ray waited for a block and made no pass (in its TRV's ray
    /// accumulation buffer, or in a stalled TRV pipeline without one).
    pub memory_waits: u64,
    /// The misses' classes, with `UnitConfig::classify_misses` (else zero).
    #[serde(default, skip_serializing_if = "MissAnatomy::is_empty")]
    pub anatomy: MissAnatomy,
}

impl UnitReport {
    pub fn add(&mut self, o: &UnitReport) {
        self.trv_l1.add(&o.trv_l1);
        self.trv_l2.add(&o.trv_l2);
        self.ist_l1.add(&o.ist_l1);
        self.reuse_hits += o.reuse_hits;
        self.l2_conflicts += o.l2_conflicts;
        self.rounds += o.rounds;
        self.ist_stalls += o.ist_stalls;
        self.memory_waits += o.memory_waits;
        self.anatomy.add(&o.anatomy);
    }

    /// Bytes fetched from memory: L2 and IST L1 misses, one block each.
    pub fn memory_bytes(&self, block_bytes: u32) -> u64 {
        (self.trv_l2.misses + self.ist_l1.misses) * block_bytes as u64
    }
}

/// One slot's record in a round of the round log (`log_record` in tni.wgsl): its accesses in
/// the round, split by unit, as (global address, bytes), and whether this is its ray's first
/// round.
#[derive(Clone, Copy, Default)]
pub struct RoundRecord {
    pub trv: Option<(u32, u32)>,
    /// The triangle record's access, then the primAABB's (n_u, n_v) without PRIM.
    pub ist: [Option<(u32, u32)>; 2],
    pub fresh: bool,
}

/// Collects the accesses of one step into a record.
struct StepFetches {
    record: RoundRecord,
    layout: AddressLayout,
}

impl FetchSink for StepFetches {
    fn fetch(&mut self, f: Fetch) {
        let g = self.layout.global(&f);
        let r = &mut self.record;
        match f.unit {
            FetchUnit::TrvNode | FetchUnit::TrvPrimAabb => r.trv = Some(g),
            FetchUnit::IstTriAccel | FetchUnit::IstTriVerts => r.ist[0] = Some(g),
            FetchUnit::IstPrimAabb => r.ist[1] = Some(g),
        }
    }
}

fn blocks((addr, bytes): (u32, u32), shift: u32) -> std::ops::RangeInclusive<u32> {
    (addr >> shift)..=((addr + bytes - 1) >> shift)
}

/// The caches of one emulated T&I unit, fed a round of records at a time: the twin of the
/// phases of tni_caches.wgsl (`replay_trv_l1`, then `replay_ist_l2`). The order is the defined one: each TRV L1 its slots in
/// slot order (with cache-data reuse), the IST L1 every slot's blocks in slot order, each L2
/// bank the L1 misses of its sets in slot order. (The kernel splits the IST L1's walk by set
/// class over eight invocations; sets are independent, so the hits are the same.)
///
/// With `memory_rounds` > 0 every way holds the round its block arrives in, and each slot the
/// round from which its ray may make passes again ([`UnitCaches::ready`]): a block from memory
/// arrives `memory_rounds` rounds after the next. What a slot waits for is decided when its TRV
/// L1 sees its round: an L1 hit waits for the line; an L1 miss for the L2's copy as the L2 holds
/// it at the start of the round (its line's round, else memory); an IST block for the IST L1's
/// copy likewise. The L1 line filled by a miss arrives with the data, so rays that wait for one
/// block go on together.
pub struct UnitCaches {
    shift: u32,
    slots: usize,
    banks: u32,
    reuse: bool,
    memory_rounds: u32,
    accumulate: bool,
    l1: Vec<Cache>,
    ist: Cache,
    l2: Cache,
    /// Per slot, the block its last TRV fetch ended in.
    last_block: Vec<u32>,
    /// Per slot, the first round in which it may make a pass.
    pub ready: Vec<u32>,
    pub report: UnitReport,
    /// The round's L2 requests, kept to save an allocation a round.
    l2_req: Vec<u32>,
    /// With `classify_misses`: the shadows of the TRV L1s, the IST L1 and the L2.
    shadows: Option<Box<(Vec<Shadow>, Shadow, Shadow)>>,
}

impl UnitCaches {
    pub fn new(ucfg: &UnitConfig) -> Self {
        let n = ucfg.slots_per_unit() as usize;
        UnitCaches {
            shift: ucfg.trv_l1.block_bytes.trailing_zeros(),
            slots: ucfg.slots as usize,
            banks: ucfg.l2_banks,
            reuse: ucfg.reuse,
            memory_rounds: ucfg.memory_rounds,
            accumulate: ucfg.accumulate,
            l1: (0..ucfg.trv_units).map(|_| Cache::new(&ucfg.trv_l1)).collect(),
            ist: Cache::new(&ucfg.ist_l1),
            l2: Cache::new(&ucfg.trv_l2),
            last_block: vec![u32::MAX; n],
            ready: vec![0; n],
            report: UnitReport::default(),
            l2_req: Vec::with_capacity(2 * n),
            shadows: ucfg.classify_misses.then(|| {
                let l1 = (0..ucfg.trv_units).map(|_| Shadow::new(&ucfg.trv_l1)).collect();
                Box::new((l1, Shadow::new(&ucfg.ist_l1), Shadow::new(&ucfg.trv_l2)))
            }),
        }
    }

    /// The start of a frame's next wave on warm caches: the tags stay, every block has arrived
    /// (the clock starts again), the slots hold no block for reuse, the counters start at zero.
    fn next_wave(&mut self) {
        for c in self.l1.iter_mut().chain([&mut self.ist, &mut self.l2]) {
            c.ready.fill(0);
        }
        self.last_block.fill(u32::MAX);
        self.ready.fill(0);
        self.report = UnitReport::default();
    }

    /// One round: `records` has one record per slot of the unit, in slot order.
    pub fn round(&mut self, records: &[RoundRecord]) {
        let (shift, rep) = (self.shift, &mut self.report);
        let timed = self.memory_rounds > 0;
        let now = rep.rounds as u32;
        // Where a block from memory arrives: after the next round and `memory_rounds` more.
        let arrive = now + 1 + self.memory_rounds;
        // The TRV L1 misses in slot order (the walk below is in slot order), for the L2.
        let mut l2_req = std::mem::take(&mut self.l2_req);
        l2_req.clear();
        for (t, cache) in self.l1.iter_mut().enumerate() {
            let mut slowest = 0;
            for j in 0..self.slots {
                let k = t * self.slots + j;
                let r = &records[k];
                if r.fresh {
                    self.last_block[k] = u32::MAX;
                }
                let mut wait = 0;
                if timed {
                    for a in r.ist.iter().flatten() {
                        for b in blocks(*a, shift) {
                            wait = wait.max(self.ist.peek(b).unwrap_or(arrive));
                        }
                    }
                }
                if let Some(f) = r.trv {
                    let bs = blocks(f, shift);
                    let (b0, b1) = (*bs.start(), *bs.end());
                    // Two L2 requests a slot at most, as the kernel's log holds (`validate`).
                    debug_assert!(b1 <= b0 + 1, "a fetch spans at most two blocks");
                    for b in bs {
                        if self.reuse && b == self.last_block[k] {
                            rep.reuse_hits += 1;
                            rep.trv_l1.record(true);
                        } else if cache.access(b) {
                            rep.trv_l1.record(true);
                            let ready = *cache.ready_mut(b);
                            wait = wait.max(ready);
                            if let Some(sh) = &mut self.shadows {
                                sh.0[t].see(b, true, ready > now, &mut rep.anatomy.trv_l1);
                            }
                        } else {
                            rep.trv_l1.record(false);
                            if let Some(sh) = &mut self.shadows {
                                sh.0[t].see(b, false, false, &mut rep.anatomy.trv_l1);
                            }
                            l2_req.push(b);
                            if timed {
                                let r = self.l2.peek(b).map_or(arrive, |r| r.max(now + 1));
                                *cache.ready_mut(b) = r;
                                wait = wait.max(r);
                            }
                        }
                    }
                    self.last_block[k] = b1;
                }
                if timed && (r.trv.is_some() || r.ist[0].is_some()) {
                    self.ready[k] = wait;
                    slowest = slowest.max(wait);
                }
            }
            // Without accumulation buffers the TRV pipeline waits for its slowest block.
            if timed && !self.accumulate {
                for r in &mut self.ready[t * self.slots..(t + 1) * self.slots] {
                    *r = (*r).max(slowest);
                }
            }
        }
        for r in records {
            for a in r.ist.iter().flatten() {
                for b in blocks(*a, shift) {
                    let hit = self.ist.access(b);
                    rep.ist_l1.record(hit);
                    if let Some(sh) = &mut self.shadows {
                        sh.1.see(b, hit, hit && *self.ist.ready_mut(b) > now, &mut rep.anatomy.ist_l1);
                    }
                    if timed && !hit {
                        *self.ist.ready_mut(b) = arrive;
                    }
                }
            }
        }
        // Each bank sees its requests in slot order. The banks own disjoint sets, so one walk in
        // slot order gives every set the accesses it would get bank by bank.
        let mut seen = [0u64; 16];
        for &b in &l2_req {
            seen[(self.l2.set_of(b) % self.banks) as usize] += 1;
            let hit = self.l2.access(b);
            rep.trv_l2.record(hit);
            if let Some(sh) = &mut self.shadows {
                sh.2.see(b, hit, hit && *self.l2.ready_mut(b) > now, &mut rep.anatomy.trv_l2);
            }
            if timed && !hit {
                *self.l2.ready_mut(b) = arrive;
            }
        }
        rep.l2_conflicts += seen[..self.banks as usize].iter().map(|&n| n.max(1) - 1).sum::<u64>();
        self.l2_req = l2_req;
        rep.rounds += 1;
    }
}

/// A finished ray: its index, hit and counters.
type RayResult = (u32, Option<Hit>, RayStats);

/// Traces `rays` on the emulated units, their caches empty. Returns each ray's hit and counters
/// and the caches'.
pub fn emulate(
    rays: &[Ray],
    kind: RayKind,
    tree: &Tree,
    cfg: &TniConfig,
    ucfg: &UnitConfig,
) -> (Vec<(Option<Hit>, RayStats)>, UnitReport) {
    emulate_in(&mut FrameCaches::default(), rays, kind, tree, cfg, ucfg)
}

/// The emulated units' caches between the waves of a frame (`UnitConfig::warm_caches`); a new
/// one is a frame's start, with empty caches.
#[derive(Default)]
pub struct FrameCaches {
    /// The configuration the caches were made for, and each unit's.
    of: Option<UnitConfig>,
    units: Vec<UnitCaches>,
}

/// [`emulate`] as one wave of a frame: with `ucfg.warm_caches` its caches start as the frame's
/// last wave left them, and `frame` keeps them for the next.
pub fn emulate_in(
    frame: &mut FrameCaches,
    rays: &[Ray],
    kind: RayKind,
    tree: &Tree,
    cfg: &TniConfig,
    ucfg: &UnitConfig,
) -> (Vec<(Option<Hit>, RayStats)>, UnitReport) {
    let layout = AddressLayout::of(tree);
    let mut prior: Vec<Option<UnitCaches>> = (0..ucfg.units).map(|_| None).collect();
    if ucfg.warm_caches && frame.of == Some(*ucfg) {
        for (p, c) in prior.iter_mut().zip(std::mem::take(&mut frame.units)) {
            *p = Some(c);
        }
    }
    let per_unit: Vec<(Vec<RayResult>, UnitCaches)> = prior
        .into_par_iter()
        .enumerate()
        .map(|(u, c)| run_unit(u as u32, c, rays, kind, tree, cfg, ucfg, layout))
        .collect();
    let mut out = vec![(None, RayStats::default()); rays.len()];
    let mut rep = UnitReport::default();
    frame.units.clear();
    for (results, c) in per_unit {
        for (i, h, s) in results {
            out[i as usize] = (h, s);
        }
        rep.add(&c.report);
        if ucfg.warm_caches {
            frame.units.push(c);
        }
    }
    frame.of = ucfg.warm_caches.then_some(*ucfg);
    (out, rep)
}

/// The IST queue of a T&I unit (§3.4: its 16 TRV units share one IST): a slot whose ray waits
/// for the IST takes a ticket, in slot order among those that ask in the same round; every
/// round the IST units serve the `per_round` oldest tickets. Tickets are kept as number + 1,
/// 0 for none (the kernel's `Slot::ticket`).
pub(crate) struct IstQueue {
    per_round: u32,
    /// Tickets handed out, and served.
    next: u32,
    served: u32,
    tickets: Vec<u32>,
}

impl IstQueue {
    fn new(per_round: u32, slots: usize) -> Self {
        IstQueue { per_round, next: 0, served: 0, tickets: vec![0; slots] }
    }

    /// This round's grants: `waiting[k]` says slot k's ray is in IST. Slots that ask for the
    /// first time get their tickets in slot order; the oldest `per_round` are served.
    fn grant(&mut self, waiting: &[bool]) -> Vec<bool> {
        if self.per_round == 0 {
            return waiting.to_vec();
        }
        for (t, &w) in self.tickets.iter_mut().zip(waiting) {
            if w && *t == 0 {
                self.next = self.next.wrapping_add(1);
                *t = self.next;
            }
        }
        let (served, cap) = (self.served, self.per_round);
        let granted: Vec<bool> =
            self.tickets.iter().zip(waiting).map(|(&t, &w)| w && (t - 1).wrapping_sub(served) < cap).collect();
        for (t, &g) in self.tickets.iter_mut().zip(&granted) {
            if g {
                *t = 0;
            }
        }
        self.served = served.wrapping_add(self.next.wrapping_sub(served).min(cap));
        granted
    }
}

/// One T&I unit's rounds (the twin of `trace_emulate`). A round: each busy slot makes the IST
/// pass the queue granted it in the round before, then its TRV pipeline pass; finished rays
/// leave; the rays in IST ask the queue, which grants the next round's IST passes; the round's
/// records go to the caches; the empty slots are refilled in slot order.
#[allow(clippy::too_many_arguments)]
fn run_unit(
    u: u32,
    prior: Option<UnitCaches>,
    rays: &[Ray],
    kind: RayKind,
    tree: &Tree,
    cfg: &TniConfig,
    ucfg: &UnitConfig,
    layout: AddressLayout,
) -> (Vec<RayResult>, UnitCaches) {
    let n = ucfg.slots_per_unit() as usize;
    let mut slots: Vec<Option<(u32, RayState)>> = vec![None; n];
    let mut granted = vec![false; n];
    let mut caches = match prior {
        Some(mut c) => {
            c.next_wave();
            c
        }
        None => UnitCaches::new(ucfg),
    };
    let mut queue = IstQueue::new(ucfg.ist_per_round, n);
    let mut out = Vec::new();
    let mut rd = RayDispatcher::new(ucfg.dispatch, u, ucfg.shape());
    let count = rays.len() as u32;
    loop {
        let free: Vec<bool> = slots.iter().map(Option::is_none).collect();
        for (k, r) in rd.deal(&free, count) {
            let mut st = RayState::new(rays[r as usize], kind, tree, cfg);
            st.two_pass = ucfg.two_pass;
            slots[k] = Some((r, st));
        }
        if slots.iter().all(Option::is_none) {
            break;
        }
        let now = caches.report.rounds as u32;
        let mut waits = 0;
        let records: Vec<RoundRecord> = slots
            .iter_mut()
            .zip(&mut granted)
            .zip(&caches.ready)
            .map(|((s, g), &ready)| {
                let mut f = StepFetches { record: RoundRecord::default(), layout };
                if let Some((_, st)) = s {
                    // The ray's first round: it has made no step yet.
                    f.record.fresh = st.stats.trv_steps + st.stats.ist_steps == 0;
                    // Waiting for a block (ray accumulation buffers): no pass this round.
                    if ready > now {
                        waits += 1;
                        return f.record;
                    }
                    if std::mem::take(g) {
                        st.step(tree, &mut f);
                    }
                    st.trv_pass(tree, &mut f);
                }
                f.record
            })
            .collect();
        for s in slots.iter_mut() {
            if s.as_ref().is_some_and(|(_, st)| st.done()) {
                let (r, st) = s.take().unwrap();
                out.push((r, st.hit, st.stats));
            }
        }
        // A ray granted an IST pass keeps the grant while it waits for a block.
        let waiting: Vec<bool> =
            slots.iter().zip(&granted).map(|(s, &g)| !g && s.as_ref().is_some_and(|(_, st)| st.wants_ist())).collect();
        caches.report.memory_waits += waits;
        let new = queue.grant(&waiting);
        caches.report.ist_stalls += waiting.iter().zip(&new).filter(|(&w, &g)| w && !g).count() as u64;
        for (g, n) in granted.iter_mut().zip(new) {
            *g |= n;
        }
        caches.round(&records);
    }
    (out, caches)
}

#[cfg(test)]
mod tests {
    use super::IstQueue;

    /// First come, first served: tickets in slot order among those that ask in one round, the
    /// oldest `per_round` served each round, a waiting slot keeps its ticket.
    #[test]
    fn the_ist_queue_serves_the_oldest_requests_first() {
        let mut q = IstQueue::new(2, 4);
        // Slots 1, 2 and 3 ask: 1 and 2 are served, 3 waits.
        assert_eq!(q.grant(&[false, true, true, true]), [false, true, true, false]);
        // Slot 0 asks after 3: 3 first, then 0 (one place left); slot 1 asks again and waits.
        assert_eq!(q.grant(&[true, true, false, true]), [true, false, false, true]);
        assert_eq!(q.tickets, [0, 5, 0, 0]);
        assert_eq!(q.grant(&[false, true, false, false]), [false, true, false, false]);
        assert_eq!((q.next, q.served), (5, 5));
        // Without a limit every request is served in its round.
        let mut all = IstQueue::new(0, 3);
        assert_eq!(all.grant(&[true, false, true]), [true, false, true]);
    }
}
