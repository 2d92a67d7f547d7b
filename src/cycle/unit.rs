//! One T&I unit, cycle by cycle (paper §3.4, Fig. 5 and 6). The rays' paths through the tree
//! are the golden unit's (`golden::tni::RayState`: a path does not depend on time); what the
//! simulation decides is when each ray makes its next pass and which accesses hit, with every
//! cache updated in cycle order.
//!
//! A cycle, in this order:
//! 1. **Events** due in the cycle, oldest first: a pass leaves its pipeline (the ray goes to
//!    its TRV unit's ready queue, the IST queue, or back to the shaders), the L2 hands a block
//!    to a TRV L1 (the rays waiting for it in the ray accumulation buffer may replay), memory
//!    hands a block to the L2 or the IST L1.
//! 2. **L2 banks**: each bank serves the oldest request in its queue (one a cycle); a hit goes
//!    back to its L1 `l2_latency` cycles later, a miss goes to memory after the lookup.
//! 3. **IST pipelines**: each takes the oldest replay (a ray whose triangle has arrived), else
//!    the IST queue's oldest ray, and looks its triangle up in the IST L1 (`l1_latency`): a
//!    hit issues the test (the ray is back `l1_latency + ist_pipeline` cycles later); a miss
//!    parks the ray until the block comes and the pipeline issues nothing this cycle.
//! 4. **TRV pipelines**: each takes its oldest replay, else its oldest ready ray, and makes
//!    its pass (LCHD, RCHD or PRIM: one ray-box test): the cache-data reuse scheme (§3.5) or
//!    the L1; a hit issues the test; a miss (or a hit on a block on its way) parks the ray in
//!    the accumulation buffer, one entry a ray (32: every slot's ray finds a place; how the
//!    paper's 2 × 16 entries are organised is not given), sends an L1 miss to its L2 bank, and
//!    the pipeline issues nothing. Without accumulation buffers the pipeline then stalls until
//!    that ray's block is in.
//! 5. **Ray dispatcher**: hands out `rd_rays_per_cycle` rays to free slots (Table 2: the RD's
//!    three reciprocal units make one ray's inverse direction a cycle), the slot chosen by the
//!    dispatcher setting (`golden::dispatch`). In the mixed secondary order a ray whose parent
//!    has returned goes first.
//!
//! When no queue holds work the simulation jumps to the next event, charging the skipped cycles
//! to each pipeline's cause of idling (`super::report`).

use super::memory::Channels;
use super::report::{CycleCaches, CycleReport};
use super::{CycleConfig, Workload};
use crate::golden::cache::Cache;
use crate::golden::dispatch::{Dispatch, RayDispatcher};
use crate::golden::tni::{Fetch, FetchSink, RayState, RayStats, State, TniConfig, Tree};
use crate::golden::unit::AddressLayout;
use crate::golden::Hit;
use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap, VecDeque};
use std::hash::BuildHasherDefault;

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Event {
    /// A slot's pass leaves the TRV pipeline, or the IST pipeline.
    TrvDone(u16),
    IstDone(u16),
    /// The L2 hands a block to a TRV unit's L1.
    L1Fill(u16, u32),
    /// Memory hands a block to the L2, or to the IST L1.
    L2Fill(u32),
    IstFill(u32),
}

/// What the rays of an accumulation buffer's row wait for.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Wait {
    Bank = 0,
    L2 = 1,
    Memory = 2,
}

/// The rays of one TRV unit waiting for one block.
struct Row {
    block: u32,
    slots: Vec<u16>,
    wait: Wait,
}

/// One TRV unit: its queues, its accumulation buffer, and how many of its rays are where.
#[derive(Default)]
struct Trv {
    ready: VecDeque<u16>,
    replay: VecDeque<u16>,
    rows: Vec<Row>,
    /// Without accumulation buffers: the slot whose miss stalls the pipeline.
    blocked: Option<u16>,
    in_pipe: u32,
    in_ist: u32,
    /// Rays waiting, by [`Wait`].
    waiting: [u32; 3],
}

struct Slot {
    ray: u32,
    st: RayState,
    /// The block the slot's last TRV fetch ended in (cache-data reuse).
    last_block: u32,
    /// Blocks it still waits for.
    waits: u8,
    /// The pass's access is made and its test waits for the data (the next issue replays it).
    held: bool,
}

/// One pass's accesses, as (global address, bytes).
struct PassFetches {
    layout: AddressLayout,
    n: usize,
    f: [(u32, u32); 2],
}

impl FetchSink for PassFetches {
    fn fetch(&mut self, f: Fetch) {
        self.f[self.n] = self.layout.global(&f);
        self.n += 1;
    }
}

/// The simulation of one T&I unit on its share of a workload.
pub struct UnitSim<'a> {
    cfg: &'a CycleConfig,
    work: &'a Workload,
    tree: &'a Tree<'a>,
    tni: &'a TniConfig,
    layout: AddressLayout,
    shift: u32,
    per_trv: usize,
    slots: Vec<Option<Slot>>,
    free: Vec<bool>,
    n_free: usize,
    trv: Vec<Trv>,
    l1: Vec<Cache>,
    l2: Cache,
    ist: Cache,
    /// Per L2 bank, its queue of (block, TRV unit, cycle it may be served from, the ray that
    /// asked).
    banks: Vec<VecDeque<(u32, u16, u64, u32)>>,
    bank_queued: usize,
    /// Blocks on their way from memory: the TRV units waiting at the L2, the slots at the IST.
    l2_pending: HashMap<u32, Vec<u16>, BlockHash>,
    ist_pending: HashMap<u32, Vec<u16>, BlockHash>,
    ist_queue: VecDeque<u16>,
    ist_replay: VecDeque<u16>,
    ist_pipes: u32,
    events: Events,
    rd: RayDispatcher,
    /// Mixed order: rays whose parent has returned, waiting for a slot (one queue per TRV unit
    /// under `trv_groups`, where a ray follows its parent's TRV unit; else one).
    children: Vec<VecDeque<u32>>,
    now: u64,
    started: bool,
    /// Whether a queue holds work after the last cycle (the next cycle is then the one after).
    busy: bool,
    /// Per TRV unit (bit t), whether the dispatcher has no ray left for it; recomputed when a
    /// ray is dealt or a ray's children join the queue.
    drained: u64,
    drained_dirty: bool,
    pub report: CycleReport,
    /// Per wave of the workload: its rays' counters (cycles 0).
    pub by_wave: Vec<CycleReport>,
    pub results: Vec<(u32, Option<Hit>, RayStats)>,
}

const NONE: u32 = u32::MAX;

/// A unit's caches, kept from one wave to the next with warm caches.
pub type UnitCachesState = (Vec<Cache>, Cache, Cache);

impl<'a> UnitSim<'a> {
    pub fn new(
        u: u32,
        cfg: &'a CycleConfig,
        work: &'a Workload,
        tree: &'a Tree<'a>,
        tni: &'a TniConfig,
        prior: Option<UnitCachesState>,
    ) -> Self {
        let uc = &cfg.unit;
        let n = uc.slots_per_unit() as usize;
        let (l1, l2, ist) = prior.unwrap_or_else(|| {
            let l1 = (0..uc.trv_units).map(|_| Cache::new(&uc.trv_l1)).collect();
            (l1, Cache::new(&uc.trv_l2), Cache::new(&uc.ist_l1))
        });
        let ist_pipes = if cfg.ist_pipes == 0 { uc.trv_units } else { cfg.ist_pipes };
        let waves = work.waves();
        UnitSim {
            cfg,
            work,
            tree,
            tni,
            layout: AddressLayout::of(tree),
            shift: uc.trv_l1.block_bytes.trailing_zeros(),
            per_trv: uc.slots as usize,
            slots: (0..n).map(|_| None).collect(),
            free: vec![true; n],
            n_free: n,
            trv: (0..uc.trv_units).map(|_| Trv::default()).collect(),
            l1,
            l2,
            ist,
            banks: (0..uc.l2_banks).map(|_| VecDeque::new()).collect(),
            bank_queued: 0,
            l2_pending: HashMap::default(),
            ist_pending: HashMap::default(),
            ist_queue: VecDeque::new(),
            ist_replay: VecDeque::new(),
            ist_pipes,
            events: Events::new(),
            rd: RayDispatcher::new(uc.dispatch, u, uc.shape()),
            children: (0..if uc.dispatch == Dispatch::TrvGroups { uc.trv_units } else { 1 })
                .map(|_| VecDeque::new())
                .collect(),
            now: 0,
            started: false,
            busy: false,
            drained: 0,
            drained_dirty: true,
            report: CycleReport { trv_pipes: uc.trv_units as u64, ist_pipes: ist_pipes as u64, ..Default::default() },
            by_wave: vec![CycleReport::default(); waves],
            results: Vec::new(),
        }
    }

    /// The caches as the simulation left them.
    pub fn into_caches(self) -> UnitCachesState {
        (self.l1, self.l2, self.ist)
    }

    fn schedule(&mut self, t: u64, e: Event) {
        debug_assert!(t > self.now, "an event must be in the future");
        self.events.push(self.now, t, e);
    }

    fn slot(&mut self, k: u16) -> &mut Slot {
        self.slots[k as usize].as_mut().expect("an event for an empty slot")
    }

    fn trv_of(&self, k: u16) -> usize {
        k as usize / self.per_trv
    }

    /// The next cycle in which something happens: the next one while a queue holds work, else
    /// the next event's; `None` once every ray has returned.
    pub fn next_cycle(&self) -> Option<u64> {
        if !self.started {
            return Some(0);
        }
        if self.busy {
            return Some(self.now + 1);
        }
        self.events.next_after(self.now)
    }

    fn has_work(&self) -> bool {
        self.bank_queued > 0
            || !self.ist_queue.is_empty()
            || !self.ist_replay.is_empty()
            || self.trv.iter().any(|t| t.blocked.is_none() && !(t.ready.is_empty() && t.replay.is_empty()))
            || self.next_deal().is_some()
    }

    /// Simulates cycle `t` (at or after [`UnitSim::next_cycle`]); the cycles skipped since the
    /// last are charged to each pipeline's cause of idling.
    pub fn run_cycle(&mut self, t: u64, mem: &mut Channels) {
        if self.started {
            let skipped = t - self.now - 1;
            if skipped > 0 {
                self.charge_trv_idle(skipped, 0);
                self.charge_ist_idle(skipped * self.ist_pipes as u64);
            }
        }
        self.started = true;
        self.now = t;
        let mut due = self.events.take(t);
        for &e in &due {
            self.handle(e);
        }
        due.clear();
        self.events.give_back(t, due);
        self.serve_banks(mem);
        self.issue_ist(mem);
        let mut issued = 0u64;
        for i in 0..self.trv.len() {
            if self.issue_trv(i) {
                issued |= 1 << i;
            }
        }
        self.charge_trv_idle(1, issued);
        self.deal();
        self.busy = self.has_work();
        self.report.cycles = t + 1;
    }

    fn handle(&mut self, e: Event) {
        match e {
            Event::TrvDone(k) => {
                let t = self.trv_of(k);
                self.trv[t].in_pipe -= 1;
                self.route(k);
            }
            Event::IstDone(k) => {
                let t = self.trv_of(k);
                self.trv[t].in_ist -= 1;
                self.route(k);
            }
            Event::L1Fill(t, b) => self.l1_fill(t as usize, b),
            Event::L2Fill(b) => {
                for t in self.l2_pending.remove(&b).unwrap_or_default() {
                    self.l1_fill(t as usize, b);
                }
            }
            Event::IstFill(b) => {
                for k in self.ist_pending.remove(&b).unwrap_or_default() {
                    let s = self.slot(k);
                    s.waits -= 1;
                    if s.waits == 0 {
                        self.ist_replay.push_back(k);
                    }
                }
            }
        }
    }

    /// A ray between passes: to its TRV unit's ready queue, the IST queue, or back.
    fn route(&mut self, k: u16) {
        let t = self.trv_of(k);
        match self.slot(k).st.state {
            State::Shd => self.finish(k),
            State::Ist => {
                self.trv[t].in_ist += 1;
                self.ist_queue.push_back(k);
            }
            _ => self.trv[t].ready.push_back(k),
        }
    }

    fn finish(&mut self, k: u16) {
        let s = self.slots[k as usize].take().expect("a finished ray's slot");
        self.free[k as usize] = true;
        self.n_free += 1;
        let w = self.work.wave[s.ray as usize] as usize;
        for r in [&mut self.report, &mut self.by_wave[w]] {
            r.rays += 1;
            r.trv_steps += s.st.stats.trv_steps as u64;
            r.ist_steps += s.st.stats.ist_steps as u64;
        }
        let t = self.trv_of(k);
        let q = if self.children.len() > 1 { t } else { 0 };
        let before = self.children[q].len();
        self.children[q].extend(self.work.children(s.ray));
        self.drained_dirty |= self.children[q].len() != before;
        self.results.push((s.ray, s.st.hit, s.st.stats));
    }

    fn l1_fill(&mut self, t: usize, b: u32) {
        let Some(i) = self.trv[t].rows.iter().position(|r| r.block == b) else { return };
        let row = self.trv[t].rows.swap_remove(i);
        self.trv[t].waiting[row.wait as usize] -= row.slots.len() as u32;
        for k in row.slots {
            let s = self.slot(k);
            s.waits -= 1;
            if s.waits == 0 {
                let trv = &mut self.trv[t];
                if trv.blocked == Some(k) {
                    trv.blocked = None;
                    trv.replay.push_front(k);
                } else {
                    trv.replay.push_back(k);
                }
            }
        }
    }

    fn set_row_wait(&mut self, t: usize, b: u32, wait: Wait) {
        let trv = &mut self.trv[t];
        let row = trv.rows.iter_mut().find(|r| r.block == b).expect("an L2 request's row");
        let n = row.slots.len() as u32;
        trv.waiting[row.wait as usize] -= n;
        trv.waiting[wait as usize] += n;
        row.wait = wait;
    }

    fn serve_banks(&mut self, mem: &mut Channels) {
        if self.bank_queued == 0 {
            return;
        }
        let (now, l2_lat) = (self.now, self.cfg.l2_latency as u64);
        for bank in 0..self.banks.len() {
            let Some(&(b, t, since, ray)) = self.banks[bank].front() else { continue };
            if since > now {
                continue;
            }
            self.banks[bank].pop_front();
            self.bank_queued -= 1;
            self.report.bank_wait_cycles += now - since;
            let hit = self.l2.access(b);
            self.record(ray, |m| m.trv_l2.record(hit));
            if let Some(w) = self.l2_pending.get_mut(&b) {
                w.push(t);
                if hit {
                    self.record(ray, |m| m.l2_in_flight += 1);
                }
                self.set_row_wait(t as usize, b, Wait::Memory);
            } else if hit {
                self.schedule(now + l2_lat, Event::L1Fill(t, b));
                self.set_row_wait(t as usize, b, Wait::L2);
            } else {
                let arrival = mem.request(now + l2_lat, b);
                self.l2_pending.insert(b, vec![t]);
                self.schedule(arrival, Event::L2Fill(b));
                self.set_row_wait(t as usize, b, Wait::Memory);
            }
        }
    }

    /// Adds to the unit's cache counters and to those of the wave of the ray that made the
    /// access.
    fn record(&mut self, ray: u32, f: impl Fn(&mut CycleCaches)) {
        f(&mut self.report.caches);
        f(&mut self.by_wave[self.work.wave[ray as usize] as usize].caches);
    }

    /// One pass's accesses: its step through the FSM (the golden unit's) and the blocks it reads.
    fn step(&mut self, k: u16) -> (u32, [(u32, u32); 2], usize) {
        let mut f = PassFetches { layout: self.layout, n: 0, f: [(0, 0); 2] };
        let (tree, shift) = (self.tree, self.shift);
        let s = self.slot(k);
        s.st.step(tree, &mut f);
        let blocks = f.f.map(|(a, n)| (a >> shift, (a + n.max(1) - 1) >> shift));
        (s.ray, blocks, f.n)
    }

    fn issue_ist(&mut self, mem: &mut Channels) {
        let (now, l1_lat, depth) = (self.now, self.cfg.l1_latency as u64, self.cfg.ist_pipeline as u64);
        let mut idle = 0;
        for _ in 0..self.ist_pipes {
            let Some(k) = self.ist_replay.pop_front().or_else(|| self.ist_queue.pop_front()) else {
                idle += 1;
                continue;
            };
            let w = self.work.wave[self.slot(k).ray as usize] as usize;
            if std::mem::take(&mut self.slot(k).held) {
                self.ist_busy(w);
                self.schedule(now + depth, Event::IstDone(k));
                continue;
            }
            let (ray, blocks, n) = self.step(k);
            let mut waits = 0;
            for &(b0, b1) in &blocks[..n] {
                for b in b0..=b1 {
                    let hit = self.ist.access(b);
                    self.record(ray, |m| m.ist_l1.record(hit));
                    if let Some(w) = self.ist_pending.get_mut(&b) {
                        w.push(k);
                        waits += 1;
                        if hit {
                            self.record(ray, |m| m.ist_in_flight += 1);
                        }
                    } else if !hit {
                        let arrival = mem.request(now + l1_lat, b);
                        self.ist_pending.insert(b, vec![k]);
                        self.schedule(arrival, Event::IstFill(b));
                        waits += 1;
                    }
                }
            }
            if waits == 0 {
                self.ist_busy(w);
                self.schedule(now + l1_lat + depth, Event::IstDone(k));
            } else {
                let s = self.slot(k);
                s.waits = waits;
                s.held = true;
                self.report.ist_stalls.l1_miss += 1;
            }
        }
        self.charge_ist_idle(idle);
    }

    fn ist_busy(&mut self, w: usize) {
        self.report.ist_busy += 1;
        self.by_wave[w].ist_busy += 1;
    }

    fn charge_ist_idle(&mut self, n: u64) {
        if n == 0 {
            return;
        }
        let drained = self.drained_all();
        let s = &mut self.report.ist_stalls;
        if drained {
            s.drain += n;
        } else if !self.ist_pending.is_empty() {
            s.memory += n;
        } else {
            s.idle += n;
        }
    }

    /// TRV unit t's pass for this cycle: true when it issued a test.
    fn issue_trv(&mut self, t: usize) -> bool {
        if self.trv[t].blocked.is_some() {
            return false;
        }
        let Some(k) = self.trv[t].replay.pop_front().or_else(|| self.trv[t].ready.pop_front()) else {
            return false;
        };
        let c = self.cfg;
        let (now, l1_lat, depth) = (self.now, c.l1_latency as u64, c.trv_pipeline as u64);
        let w = self.work.wave[self.slot(k).ray as usize] as usize;
        if std::mem::take(&mut self.slot(k).held) {
            self.trv_busy(t, w);
            self.schedule(now + depth, Event::TrvDone(k));
            return true;
        }
        let (ray, blocks, _) = self.step(k);
        let (b0, b1) = blocks[0];
        let mut waits = 0;
        for b in b0..=b1 {
            if c.unit.reuse && b == self.slot(k).last_block {
                self.record(ray, |m| {
                    m.reuse_hits += 1;
                    m.trv_l1.record(true);
                });
                continue;
            }
            let hit = self.l1[t].access(b);
            self.record(ray, |m| m.trv_l1.record(hit));
            let trv = &mut self.trv[t];
            if let Some(row) = trv.rows.iter_mut().find(|r| r.block == b) {
                row.slots.push(k);
                trv.waiting[row.wait as usize] += 1;
                waits += 1;
                if hit {
                    self.record(ray, |m| m.l1_in_flight += 1);
                }
            } else if !hit {
                trv.rows.push(Row { block: b, slots: vec![k], wait: Wait::Bank });
                trv.waiting[Wait::Bank as usize] += 1;
                waits += 1;
                let bank = (self.l2.set_of(b) % self.banks.len() as u32) as usize;
                if !self.banks[bank].is_empty() {
                    self.report.bank_conflicts += 1;
                }
                self.banks[bank].push_back((b, t as u16, now + l1_lat, ray));
                self.bank_queued += 1;
            }
        }
        self.slot(k).last_block = b1;
        if waits == 0 {
            self.trv_busy(t, w);
            self.schedule(now + l1_lat + depth, Event::TrvDone(k));
            return true;
        }
        let s = self.slot(k);
        s.waits = waits;
        s.held = true;
        self.report.trv_stalls.l1_miss += 1;
        if !c.unit.accumulate {
            self.trv[t].blocked = Some(k);
        }
        // The bubble is charged here; the caller counts the cycle as handled.
        true
    }

    fn trv_busy(&mut self, t: usize, w: usize) {
        self.report.trv_busy += 1;
        self.by_wave[w].trv_busy += 1;
        self.trv[t].in_pipe += 1;
    }

    /// Charges `n` idle cycles to every TRV pipeline that did not issue (bit t of `issued`).
    fn charge_trv_idle(&mut self, n: u64, issued: u64) {
        self.update_drained();
        for t in 0..self.trv.len() {
            if issued & (1 << t) != 0 {
                continue;
            }
            let drained = self.drained & (1 << t) != 0;
            let trv = &self.trv[t];
            let s = &mut self.report.trv_stalls;
            let w = &trv.waiting;
            let cause = if drained {
                &mut s.drain
            } else if w[Wait::Memory as usize] > 0 {
                &mut s.memory
            } else if w[Wait::Bank as usize] > 0 {
                &mut s.bank
            } else if w[Wait::L2 as usize] > 0 {
                &mut s.l2
            } else if trv.in_ist > 0 {
                &mut s.ist
            } else if trv.in_pipe > 0 {
                &mut s.pipeline
            } else {
                &mut s.dispatch
            };
            *cause += n;
        }
    }

    /// Recomputes which TRV units the dispatcher has no ray left for.
    fn update_drained(&mut self) {
        if !std::mem::take(&mut self.drained_dirty) {
            return;
        }
        self.drained = 0;
        for t in 0..self.trv.len() {
            let q = if self.children.len() > 1 { t } else { 0 };
            if self.children[q].is_empty() && self.rd.exhausted(t as u32, self.work.roots) {
                self.drained |= 1 << t;
            }
        }
    }

    fn drained_all(&mut self) -> bool {
        self.update_drained();
        self.drained.count_ones() as usize == self.trv.len()
    }

    /// The slot the dispatcher fills next, and whether with a child ray (from which queue).
    fn next_deal(&self) -> Option<(usize, Option<usize>)> {
        if self.n_free == 0 {
            return None;
        }
        if self.children.len() > 1 {
            let per = self.per_trv;
            let child = (0..self.children.len())
                .filter(|&t| !self.children[t].is_empty())
                .find_map(|t| (t * per..(t + 1) * per).find(|&k| self.free[k]).map(|k| (k, Some(t))));
            if child.is_some() {
                return child;
            }
        } else if !self.children[0].is_empty() {
            return self.rd.pick(&self.free, self.work.roots).map(|k| (k, Some(0)));
        }
        let uc = &self.cfg.unit;
        if (0..uc.trv_units).all(|t| self.rd.exhausted(t, self.work.roots)) {
            return None;
        }
        self.rd.pick(&self.free, self.work.roots).map(|k| (k, None))
    }

    fn deal(&mut self) {
        for _ in 0..self.cfg.rd_rays_per_cycle {
            let Some((k, child)) = self.next_deal() else { return };
            let ray = match child {
                Some(q) => {
                    self.rd.served(k);
                    self.children[q].pop_front()
                }
                None => self.rd.take(k, self.work.roots),
            };
            self.drained_dirty = true;
            if let Some(r) = ray {
                self.place(k, r);
            }
        }
    }

    fn place(&mut self, k: usize, r: u32) {
        let mut st = RayState::new(self.work.rays[r as usize], self.work.kinds[r as usize], self.tree, self.tni);
        st.two_pass = self.cfg.unit.two_pass;
        self.slots[k] = Some(Slot { ray: r, st, last_block: NONE, waits: 0, held: false });
        self.free[k] = false;
        self.n_free -= 1;
        self.route(k as u16);
    }
}

/// Events by cycle: a wheel of the next [`Events::WHEEL`] cycles, each cycle's events in the
/// order they were scheduled, and a heap for those further ahead (scheduled earlier than any
/// in the wheel for the same cycle, so they go first).
struct Events {
    wheel: Vec<Vec<Event>>,
    in_wheel: usize,
    far: BinaryHeap<Reverse<(u64, u64, Event)>>,
    seq: u64,
}

impl Events {
    const WHEEL: u64 = 1024;

    fn new() -> Self {
        Events { wheel: (0..Self::WHEEL).map(|_| Vec::new()).collect(), in_wheel: 0, far: BinaryHeap::new(), seq: 0 }
    }

    fn push(&mut self, now: u64, t: u64, e: Event) {
        if t - now < Self::WHEEL {
            self.wheel[(t % Self::WHEEL) as usize].push(e);
            self.in_wheel += 1;
        } else {
            self.seq += 1;
            self.far.push(Reverse((t, self.seq, e)));
        }
    }

    /// Cycle t's events, oldest first; hand the vector back with [`Events::give_back`].
    fn take(&mut self, t: u64) -> Vec<Event> {
        let mut due = Vec::new();
        while let Some(&Reverse((when, _, e))) = self.far.peek() {
            if when > t {
                break;
            }
            self.far.pop();
            due.push(e);
        }
        let bucket = std::mem::take(&mut self.wheel[(t % Self::WHEEL) as usize]);
        self.in_wheel -= bucket.len();
        if due.is_empty() {
            return bucket;
        }
        due.extend_from_slice(&bucket);
        due
    }

    fn give_back(&mut self, t: u64, v: Vec<Event>) {
        let b = &mut self.wheel[(t % Self::WHEEL) as usize];
        if b.is_empty() && b.capacity() < v.capacity() {
            *b = v;
        }
    }

    /// The first cycle after `now` with an event.
    fn next_after(&self, now: u64) -> Option<u64> {
        let far = self.far.peek().map(|e| e.0 .0);
        if self.in_wheel > 0 {
            let limit = far.map_or(Self::WHEEL, |f| (f - now).min(Self::WHEEL));
            if let Some(d) = (1..limit).find(|d| !self.wheel[((now + d) % Self::WHEEL) as usize].is_empty()) {
                return Some(now + d);
            }
        }
        far
    }
}

/// Block numbers hash to themselves times an odd constant: they are already well spread.
#[derive(Default)]
struct BlockHasher(u64);

impl std::hash::Hasher for BlockHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 << 8 | b as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        }
    }

    fn write_u32(&mut self, x: u32) {
        self.0 = (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    }
}

type BlockHash = BuildHasherDefault<BlockHasher>;
