//! The T&I unit on the GPU: the host side of `shaders/tni.wgsl` and `shaders/tni_caches.wgsl`.
//! Uploads a frame's tree and records as-is (DESIGN §3), traces waves of rays of one type with
//! the `fast` or `emulate` kernel, and re-dispatches within the iteration budget until every
//! ray is finished. `emulate` is two kernels in turn: `trace_emulate` runs the T&I units'
//! rounds into a round log, `replay_caches` feeds the logged rounds to the emulated caches.

use super::pages::{Paging, Role};
use super::record_texture::{RecordCache, RecordVersion};
use super::{canary, check_binding, compile, shaders, validate_wgsl, GpuContext, GpuError};
use crate::golden::ray::{Hit, Ray, RayKind};
use crate::golden::tni::{Ist, RayStats, TniConfig, Tree};
use crate::golden::unit::{AddressLayout, Dispatch, UnitConfig, UnitReport};
use std::collections::HashMap;
use wgpu::util::DeviceExt;

pub use crate::render::KernelKind;

crate::wgsl_struct! {
    /// Per-ray result as the kernels write it (`HitRecord` of common_ray.wgsl), 48 bytes: the
    /// hit and the counters of the design's §5.
    #[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
    pub struct HitRecord {
        pub t: f32,
        pub prim: u32,
        pub id: u32,
        pub beta: f32,
        pub gamma: f32,
        pub trv: u32,
        pub ist: u32,
        pub restarts: u32,
        pub node_fetches: u32,
        pub prim_fetches: u32,
        pub tri_fetches: u32,
        pub discards: u32,
    }
}

const _: () = assert!(std::mem::size_of::<HitRecord>() == 48);

impl HitRecord {
    pub fn hit(&self) -> Option<Hit> {
        (self.prim != u32::MAX).then_some(Hit {
            t: self.t,
            prim: self.prim,
            id: self.id,
            beta: self.beta,
            gamma: self.gamma,
        })
    }

    pub fn stats(&self) -> RayStats {
        RayStats {
            trv_steps: self.trv,
            ist_steps: self.ist,
            node_fetches: self.node_fetches,
            prim_fetches: self.prim_fetches,
            tri_fetches: self.tri_fetches,
            restarts: self.restarts,
            discards: self.discards,
        }
    }
}

crate::wgsl_struct! {
    /// `Params` of tni.wgsl.
    #[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
    pub(crate) struct Params {
        ray_count: u32,
        units: u32,
        chunk: u32,
        reuse: u32,
        prim_base: u32,
        tri_base: u32,
        /// Tag words per T&I unit (of the caches `trace_emulate` replays with the waits).
        unit_words: u32,
        /// A floor for the margin a round keeps below the budget.
        round_worst: u32,
        /// The emulate kernel's iteration budget (the host lowers it when a dispatch was cut).
        budget: u32,
        /// Always 0: the uniform zero that keeps the IST's products out of FMA contraction
        /// (the watertight IST's `opaque_with`).
        zero: u32,
        /// Rounds the round log holds per T&I unit: an emulate dispatch stops after as many.
        round_cap: u32,
        /// With the accumulation buffers' waits: words from a tag to its arrival round.
        ready_at: u32,
    }
}

impl Params {
    /// A wave's params: its words of cache state per unit, its round log's rounds, and where a
    /// tag's arrival round is (0 without the waits).
    fn of(w: &Wave, bounds: &RoundBounds, unit_words: u32, round_cap: u32, ready_at: u32) -> Params {
        Params {
            ray_count: w.count,
            units: w.unit.units,
            chunk: w.unit.chunk,
            reuse: w.unit.reuse as u32,
            prim_base: w.tree.layout.prim_base,
            tri_base: w.tree.layout.tri_base,
            unit_words,
            // Typical rounds take a small part of the worst case: a quarter as the floor.
            round_worst: bounds.trace_worst / 4,
            budget: bounds.budget,
            zero: 0,
            round_cap,
            ready_at,
        }
    }
}

crate::wgsl_struct! {
    /// `CacheParams` of tni_replay.wgsl.
    #[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
    pub(crate) struct CacheParams {
        units: u32,
        reuse: u32,
        /// Tag words per T&I unit.
        unit_words: u32,
        /// The iteration budget of one invocation in one dispatch, and a floor for the margin
        /// a round keeps below it.
        budget: u32,
        round_worst: u32,
        /// Rounds the round log holds per T&I unit.
        round_cap: u32,
        pad0: u32,
        pad1: u32,
    }
}

/// The control words the T&I kernels share with the host: [0] the fast kernel's queue head,
/// [1] finished rays, [2] the largest loop count of an invocation, [3] unused, then per T&I
/// unit `u` of `units` the sections below. The kernels' `CTL_*` constants and `ctl_*` helpers
/// are generated from these ([`control::wgsl`], [`control::wgsl_helpers`]).
///
/// Guard words (three per unit and kernel, summed over dispatches): the rounds all its
/// invocations ran, the rounds its first invocation ran times the invocations, and how many
/// invocations reached the end. The round loops are uniform, so the first two differ, or the
/// third falls short of the dispatches times the invocations, only for a driver that cut a loop
/// short (llvmpipe's loop cap) or left a batch behind at a barrier; the host then retries with
/// a smaller budget.
pub mod control {
    crate::wgsl_consts! { "CTL_";
        /// Header words: the fast kernel's queue head, finished rays, the largest loop count.
        pub const QUEUE: u32 = 0;
        pub const FINISHED: u32 = 1;
        pub const LOOPS: u32 = 2;
        /// Words before the per-unit sections.
        pub const HEADER: u32 = 4;
        /// Where each per-unit section starts, in multiples of the unit count.
        pub const CURSOR: u32 = 0;
        pub const TRACE_GUARD: u32 = 1;
        pub const LOG_ROUNDS: u32 = 4;
        pub const LOG_DONE: u32 = 5;
        pub const REPLAY_GUARD: u32 = 6;
        /// The IST queue's tickets handed out, and served.
        pub const IST_NEXT: u32 = 9;
        pub const IST_SERVED: u32 = 10;
        /// Slot-rounds in which a ray waited in the IST queue.
        pub const IST_STALLS: u32 = 11;
        /// Rounds the caches have seen (the accumulation buffers' clock).
        pub const REPLAYED: u32 = 12;
        /// Slot-rounds in which a ray waited for a block.
        pub const MEMORY_WAITS: u32 = 13;
        /// The ray dispatcher's TRV unit to start its next deal at (`first_free`).
        pub const NEXT_TRV: u32 = 14;
        /// Each TRV unit's next position in its own ray sequence (`trv_groups`), `MAX_TRV` words
        /// per unit.
        pub const TRV_CURSOR: u32 = 15;
        pub const MAX_TRV: u32 = 64;
        pub const SECTIONS: u32 = 79;
        /// Words per guard: rounds run, first invocation's rounds × invocations, invocations ended.
        pub const GUARD_WORDS: u32 = 3;
    }

    /// Control words for `units` T&I units.
    pub fn words(units: u32) -> u32 {
        HEADER + SECTIONS * units
    }

    /// Unit `u`'s first guard word of a guard section (`TRACE_GUARD` or `REPLAY_GUARD`).
    pub fn guard(section: u32, units: u32, u: u32) -> usize {
        (HEADER + section * units + GUARD_WORDS * u) as usize
    }

    /// Unit `u`'s TRV unit `t`'s cursor.
    pub fn trv_cursor(units: u32, u: u32, t: u32) -> usize {
        (HEADER + TRV_CURSOR * units + MAX_TRV * u + t) as usize
    }

    /// Unit `u`'s word of a one-word section (`CURSOR`, `LOG_ROUNDS`, `LOG_DONE`, `IST_NEXT`,
    /// `IST_SERVED`, `IST_STALLS`, `REPLAYED`, `MEMORY_WAITS`).
    pub fn word(section: u32, units: u32, u: u32) -> usize {
        (HEADER + section * units + u) as usize
    }

    /// The one-word sections, by the name of their kernel helper `ctl_NAME(units, u)`.
    pub const WORDS: [(&str, u32); 9] = [
        ("cursor", CURSOR),
        ("log_rounds", LOG_ROUNDS),
        ("log_done", LOG_DONE),
        ("ist_next", IST_NEXT),
        ("ist_served", IST_SERVED),
        ("ist_stalls", IST_STALLS),
        ("replayed", REPLAYED),
        ("memory_waits", MEMORY_WAITS),
        ("next_trv", NEXT_TRV),
    ];
    /// The guard sections: `trace_emulate`'s and `replay_caches`'.
    pub const GUARDS: [(&str, u32); 2] = [("trace_guard", TRACE_GUARD), ("replay_guard", REPLAY_GUARD)];

    /// The kernels' helpers: `ctl_NAME(units, u)` for each of [`WORDS`] (the word [`word`]
    /// gives) and [`GUARDS`] (the first word [`guard`] gives), and `ctl_trv_cursor(units, u, t)`
    /// ([`trv_cursor`]).
    pub fn wgsl_helpers() -> String {
        let mut s = String::new();
        for (name, section) in WORDS {
            s.push_str(&format!(
                "fn ctl_{name}(units: u32, u: u32) -> u32 {{\n    return CTL_HEADER + {section}u * units + u;\n}}\n"
            ));
        }
        for (name, section) in GUARDS {
            s.push_str(&format!(
                "fn ctl_{name}(units: u32, u: u32) -> u32 {{\n    return CTL_HEADER + {section}u * units + \
                 CTL_GUARD_WORDS * u;\n}}\n"
            ));
        }
        s.push_str(
            "fn ctl_trv_cursor(units: u32, u: u32, t: u32) -> u32 {\n    return CTL_HEADER + CTL_TRV_CURSOR * units + \
             CTL_MAX_TRV * u + t;\n}\n",
        );
        s
    }
}

/// The emulated caches' counters per T&I unit: the kernels' `C_*` constants are generated from
/// these (`wgsl()`). Each cache's miss counter follows its hit counter (`replay_class`).
pub mod counter {
    crate::wgsl_consts! { "C_";
        pub const L1_HIT: usize = 0;
        pub const L1_MISS: usize = 1;
        pub const REUSE: usize = 2;
        pub const L2_HIT: usize = 3;
        pub const L2_MISS: usize = 4;
        pub const L2_CONFLICT: usize = 5;
        pub const IST_HIT: usize = 6;
        pub const IST_MISS: usize = 7;
        pub const ROUNDS: usize = 8;
        /// Counters in use, and words per unit.
        pub const COUNT: usize = 9;
        pub const STRIDE: usize = 16;
    }
}

/// Bytes of one round-log record (a slot's accesses in one round, `log_record` in tni.wgsl).
const LOG_RECORD_BYTES: u64 = 16;
/// Rounds an emulate dispatch runs at most: the round log's length. At 48 KiB a round for the
/// paper's six units of 512 slots, 128 rounds take 6 MiB; longer logs gain nothing measurable.
const ROUND_CAP: u32 = 128;
/// `replay_caches` dispatches after each `trace_emulate` one: a replay stops within its budget
/// and the next one goes on, and `trace_emulate` waits (returns at once) while its log is not
/// consumed, so the count only trades idle dispatches against waiting ones (6 ran no faster
/// than 2). With the accumulation buffers' waits `trace_emulate` replays the caches itself.
const REPLAYS_PER_ROUND_LOG: u32 = 2;

/// Bytes per slot state (`Slot` in tni.wgsl, 112 bytes) and per short stack (`ShortStack`,
/// 136 bytes), with headroom.
pub const SLOT_BYTES: u64 = 128;
pub const STACK_BYTES: u64 = 144;
/// Invocations of the fast kernel (its ray slots).
const FAST_WG: u32 = 64;
/// Its workgroups at most: enough slots to keep every core of a large GPU busy.
const FAST_GROUPS: u32 = 256;
/// The fast kernel's iteration budget per invocation and dispatch, as it counts (a bound of
/// the passes its SIMD batch makes, see `trace_fast`): llvmpipe's cap counts a batch's passes,
/// which the sum of its lanes' counts bounds, so the budget is the cap shared by the lanes of
/// a batch, with a margin.
pub const FAST_BUDGET: u32 = 7_500;
/// `trace_emulate`'s budget as its own `iters` counts (`replay_caches` runs on twice this, as
/// it counts an upper bound of llvmpipe's count). On Mesa 22.3's llvmpipe a dispatch was cut (a
/// SIMD batch lost) at about 16,000 counted iterations with an early structure of the kernel and
/// at about 40,000 when it still held the cache phases, so llvmpipe counts more than the loops
/// an invocation runs itself; 24,000 keeps a margin. A cut dispatch is detected (the guard
/// words) and the wave traced again with half the budget, down to the minimum.
pub const EMULATE_BUDGET: u32 = 24_000;
const MIN_EMULATE_BUDGET: u32 = 1_000;

/// The iteration budgets the kernels run under, and whether a cut emulate dispatch is retried.
/// Only tests change them: to show that a budget over llvmpipe's cap is caught, not ignored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    pub fast_budget: u32,
    pub emulate_budget: u32,
    pub retry: bool,
    /// Workgroups of the fast kernel at most (its persistent ray slots are 64 times as many).
    pub fast_groups: u32,
    /// The invocations one emulate workgroup (one T&I unit) may have: the adapter's limit
    /// (WebGPU offers 256, lavapipe 1024); [`slots_per_invocation`] fits the unit's slots in it.
    pub max_invocations: u32,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            fast_budget: FAST_BUDGET,
            emulate_budget: EMULATE_BUDGET,
            retry: true,
            fast_groups: FAST_GROUPS,
            max_invocations: u32::MAX,
        }
    }
}

impl Limits {
    /// The defaults on `ctx`'s device.
    pub fn of(ctx: &GpuContext) -> Limits {
        let l = ctx.device.limits();
        Limits {
            max_invocations: l.max_compute_invocations_per_workgroup.min(l.max_compute_workgroup_size_x),
            ..Limits::default()
        }
    }
}

/// What one `trace` call traces, and how: `count` rays of `rays`, results into `hits`.
#[derive(Clone, Copy)]
struct Wave<'a> {
    tree: &'a GpuTree,
    rays: &'a wgpu::Buffer,
    hits: &'a wgpu::Buffer,
    count: u32,
    kind: RayKind,
    cfg: &'a TniConfig,
    kernel: KernelKind,
    unit: &'a UnitConfig,
    counters: bool,
}

/// A frame's tree on the GPU.
pub struct GpuTree {
    pub(crate) nodes: wgpu::Buffer,
    pub(crate) prims: wgpu::Buffer,
    pub(crate) tris: wgpu::Buffer,
    /// The watertight IST's `TriVerts`, when it was asked for.
    pub(crate) verts: Option<wgpu::Buffer>,
    pub(crate) layout: AddressLayout,
    pub bytes: u64,
    /// How the nodes and records are split across bindings (`gpu::pages`).
    pub(crate) paging: Paging,
    /// The tree slot's generation word (`gpu::slots`), for the GTU's trees.
    pub(crate) generation: Option<wgpu::Buffer>,
    /// What the record buffers hold, for the T&I kernels' copy of them as textures: whatever
    /// writes the buffers calls `touch`.
    pub(crate) records: RecordVersion,
}

impl GpuTree {
    /// The bindings each of its arrays is split across (1 where everything fits one).
    pub fn pages(&self) -> u32 {
        self.paging.most()
    }
}

/// The result of tracing one wave of host rays.
pub struct TraceOutput {
    pub records: Vec<HitRecord>,
    /// Summed cache counters (emulate only).
    pub caches: Option<UnitReport>,
    pub dispatches: u32,
    /// The largest loop count of any invocation in any dispatch (the canary's input).
    pub max_iterations: u32,
    /// Time of the dispatches alone, in ms (without upload and readback).
    pub gpu_ms: f64,
}

impl TraceOutput {
    /// Each ray's hit and counters, as the golden model returns them.
    pub fn results(&self) -> Vec<(Option<Hit>, RayStats)> {
        results(&self.records)
    }
}

/// Each record's hit and counters, as the golden model returns them.
pub fn results(records: &[HitRecord]) -> Vec<(Option<Hit>, RayStats)> {
    records.iter().map(|r| (r.hit(), r.stats())).collect()
}

/// The result of tracing one wave that stays on the GPU: the hits are in the caller's buffer.
pub struct WaveOutput {
    pub caches: Option<UnitReport>,
    pub dispatches: u32,
    pub max_iterations: u32,
    pub gpu_ms: f64,
}

#[derive(Clone, Copy, PartialEq, Eq, Hash)]
struct PipelineKey {
    kernel: KernelKind,
    shadow: bool,
    stack: u32,
    prim_aabb: bool,
    watertight: bool,
    count: bool,
    trv_units: u32,
    slots: u32,
    fast_budget: u32,
    two_pass: bool,
    ist_cap: u32,
    /// The accumulation buffers' waits (emulate with `memory_rounds` > 0): `trace_emulate`
    /// then replays the caches itself, with these settings.
    timed: Option<CacheKey>,
    /// Emulate: [`slots_per_invocation`].
    slots_per_invocation: u32,
    /// Emulate: the ray dispatcher's policy (`Dispatch::code`).
    dispatch: u32,
}

/// The settings a `replay_caches` pipeline is specialised for.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
struct CacheKey {
    trv_units: u32,
    slots: u32,
    banks: u32,
    /// (sets, ways) of the TRV L1, TRV L2 and IST L1, and the block shift.
    caches: [(u32, u32); 3],
    block_shift: u32,
    memory_rounds: u32,
    accumulate: bool,
}

impl CacheKey {
    /// The values of tni_caches.wgsl's overrides.
    fn values(&self) -> Vec<(&'static str, String)> {
        let u = |x: u32| format!("{x}u");
        vec![
            ("BANKS", u(self.banks)),
            ("L1_SETS", u(self.caches[0].0)),
            ("L1_WAYS", u(self.caches[0].1)),
            ("L2_SETS", u(self.caches[1].0)),
            ("L2_WAYS", u(self.caches[1].1)),
            ("IST_SETS", u(self.caches[2].0)),
            ("IST_WAYS", u(self.caches[2].1)),
            ("BLOCK_SHIFT", u(self.block_shift)),
            ("MEMORY_ROUNDS", u(self.memory_rounds)),
            ("ACCUMULATE", self.accumulate.to_string()),
        ]
    }

    fn of(unit: &UnitConfig) -> Self {
        CacheKey {
            trv_units: unit.trv_units,
            slots: unit.slots,
            banks: unit.l2_banks,
            caches: [unit.trv_l1, unit.trv_l2, unit.ist_l1].map(|c| (c.sets(), c.ways)),
            block_shift: unit.trv_l1.block_bytes.trailing_zeros(),
            memory_rounds: unit.memory_rounds,
            accumulate: unit.accumulate,
        }
    }

    /// The invocations the caches' phases use: one per TRV L1, the eight IST lanes
    /// (`IST_LANES`) after them, and the L2 banks among them.
    fn roles(&self) -> u32 {
        (self.trv_units + 8).max(self.banks)
    }

    /// `replay_caches`' invocations per workgroup: the roles in whole SIMD batches of 8: with 17
    /// invocations llvmpipe lost the seventeenth (its end was never counted).
    fn workgroup(&self) -> u32 {
        self.roles().next_multiple_of(8)
    }
}

/// Slots each `trace_emulate` invocation plays (its `SLOTS_PER_INVOCATION`: 1, 2 or 4), in a
/// workgroup of at most `max_invocations`. With the accumulation buffers' waits the kernel
/// replays the caches itself and every SIMD batch of its workgroup passes through their code,
/// so as many as leave the caches' invocations ([`CacheKey::roles`]) in the workgroup; without
/// them, one, or as few more as the adapter's workgroups need (WebGPU's 256 invocations hold
/// the paper's 16 × 32 slots at two an invocation).
pub fn slots_per_invocation(unit: &UnitConfig, max_invocations: u32) -> u32 {
    let n = unit.slots_per_unit();
    let fits = |k: u32| n.is_multiple_of(k) && n / k <= max_invocations;
    if unit.memory_rounds == 0 {
        return [1, 2, 4].into_iter().find(|&k| fits(k)).unwrap_or(1);
    }
    let roles = CacheKey::of(unit).roles();
    [4, 2].into_iter().find(|&k| fits(k) && n / k >= roles).unwrap_or(1)
}

/// The T&I unit: pipelines (one per setting, made on first use) and the bind group layouts.
pub struct Tni {
    pub limits: Limits,
    /// tni.wgsl's bind group layout and pipeline layout.
    layout: wgpu::BindGroupLayout,
    pipeline_layout: wgpu::PipelineLayout,
    /// The records of the tree traced last, as textures.
    textures: RecordCache,
    pipelines: HashMap<PipelineKey, wgpu::ComputePipeline>,
    cache_layout: wgpu::BindGroupLayout,
    cache_pipeline_layout: wgpu::PipelineLayout,
    cache_pipelines: HashMap<CacheKey, wgpu::ComputePipeline>,
    /// With `UnitConfig::warm_caches`: the cache tags the frame's last emulate wave left, and
    /// the configuration they belong to (`golden::unit::FrameCaches`' twin).
    frame_tags: Option<(UnitConfig, wgpu::Buffer)>,
    /// With the adapter's timestamp queries: the query pair every batch of a wave's dispatches
    /// writes, the resolved pairs, and the device time of the frame's waves so far.
    stamps: Option<Stamps>,
    /// `Some(None)` once a wave of the frame could not be timed: the frame then has no device time.
    frame_device_ms: Option<Option<f64>>,
}

/// Timestamps around each batch of a wave's dispatches (the first pass's start, the last's end):
/// queries 2b and 2b + 1 for batch b, resolved into `resolved` and read once the wave is done.
struct Stamps {
    queries: wgpu::QuerySet,
    resolved: wgpu::Buffer,
    /// In nanoseconds per tick.
    period: f64,
}

/// The batches whose timestamps one wave keeps (two queries each, WebGPU's most in one query
/// set); a wave of more (past 30,000 dispatches) has no device time, nor then its frame.
const STAMPED_BATCHES: u64 = 2048;

/// Rewrites every `override NAME: T = default;` of `src` into `const NAME: T = value;` with the
/// given values; the others keep their defaults. Fails on a name the source does not declare.
pub fn specialise(src: &str, values: &[(&str, String)]) -> Result<String, GpuError> {
    let mut out = String::with_capacity(src.len());
    let mut used = vec![false; values.len()];
    for line in src.lines() {
        if let Some(rest) = line.strip_prefix("override ") {
            let (name, decl) = rest.split_once(':').unwrap_or((rest, ""));
            let name = name.trim();
            let (ty, default) = decl.split_once('=').unwrap_or((decl, ""));
            let ty = ty.trim();
            let value = match values.iter().position(|(n, _)| *n == name) {
                Some(i) => {
                    used[i] = true;
                    values[i].1.clone()
                }
                None => default.trim().trim_end_matches(';').to_string(),
            };
            out.push_str(&format!("const {name}: {ty} = {value};\n"));
        } else {
            out.push_str(line);
            out.push('\n');
        }
    }
    if let Some(i) = used.iter().position(|u| !u) {
        return Err(GpuError::Validation {
            what: "tni.wgsl".into(),
            message: format!("no override named {}", values[i].0),
        });
    }
    Ok(out)
}

fn uniform(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

/// A tree record array as a read-only storage texture (`gpu::record_texture`).
fn record_texture(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::StorageTexture {
            access: wgpu::StorageTextureAccess::ReadOnly,
            format: wgpu::TextureFormat::Rgba32Uint,
            view_dimension: wgpu::TextureViewDimension::D2,
        },
        count: None,
    }
}

fn storage(binding: u32, read_only: bool) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

impl Tni {
    pub fn new(ctx: &GpuContext) -> Result<Tni, GpuError> {
        // naga first, for a message that names the line.
        validate_wgsl("tni.wgsl", &shaders::one_page(&shaders::tni()))?;
        validate_wgsl("tni_caches.wgsl", &shaders::tni_caches())?;
        let dev = &ctx.device;
        let layout_of = |label: &str, entries: &[wgpu::BindGroupLayoutEntry]| {
            let layout = dev.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor { label: Some(label), entries });
            let pipeline = dev.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some(label),
                bind_group_layouts: &[Some(&layout)],
                immediate_size: 0,
            });
            (layout, pipeline)
        };
        // tni.wgsl: params; nodes, primAABBs, triAccels (or triVerts) as textures; rays; hits,
        // slots, control, round log, stacks; the slots' ready rounds; the cache tags,
        // counters and reuse blocks.
        let mut entries = vec![uniform(0)];
        entries.extend((1..=3).map(record_texture));
        entries.push(storage(4, true));
        entries.extend((5..=13).map(|b| storage(b, false)));
        let (layout, pipeline_layout) = layout_of("tni", &entries);
        // tni_caches.wgsl: params; round log; control, tags, counters, reuse blocks, the slots'
        // ready rounds.
        let mut entries = vec![uniform(0), storage(1, true)];
        entries.extend((2..=6).map(|b| storage(b, false)));
        let (cache_layout, cache_pipeline_layout) = layout_of("tni caches", &entries);
        Ok(Tni {
            limits: Limits::of(ctx),
            layout,
            pipeline_layout,
            textures: RecordCache::default(),
            pipelines: HashMap::new(),
            cache_layout,
            cache_pipeline_layout,
            cache_pipelines: HashMap::new(),
            frame_tags: None,
            stamps: ctx.device.features().contains(wgpu::Features::TIMESTAMP_QUERY).then(|| Stamps {
                queries: ctx.device.create_query_set(&wgpu::QuerySetDescriptor {
                    label: Some("tni timestamps"),
                    ty: wgpu::QueryType::Timestamp,
                    count: 2 * STAMPED_BATCHES as u32,
                }),
                resolved: ctx.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("tni timestamps"),
                    size: STAMPED_BATCHES * 16,
                    usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                    mapped_at_creation: false,
                }),
                period: ctx.queue.get_timestamp_period() as f64,
            }),
            frame_device_ms: None,
        })
    }

    /// The bytes of the record textures it holds (one tree's).
    pub fn texture_bytes(&self) -> u64 {
        self.textures.bytes()
    }

    fn cache_pipeline(&mut self, ctx: &GpuContext, key: CacheKey) -> Result<&wgpu::ComputePipeline, GpuError> {
        if !self.cache_pipelines.contains_key(&key) {
            let u = |x: u32| format!("{x}u");
            let mut values =
                vec![("TRV_UNITS", u(key.trv_units)), ("SLOTS", u(key.slots)), ("CACHE_WG", u(key.workgroup()))];
            values.extend(key.values());
            let src = specialise(&shaders::tni_caches(), &values)?;
            let p = compile(
                ctx,
                "tni_caches.wgsl (specialised)",
                &src,
                "replay_caches",
                Some(&self.cache_pipeline_layout),
                &[],
            )?;
            self.cache_pipelines.insert(key, p);
        }
        Ok(&self.cache_pipelines[&key])
    }

    fn pipeline(&mut self, ctx: &GpuContext, key: PipelineKey) -> Result<&wgpu::ComputePipeline, GpuError> {
        if !self.pipelines.contains_key(&key) {
            let u = |x: u32| format!("{x}u");
            let mut values = vec![
                ("STACK_SIZE", u(key.stack)),
                ("PRIM_AABB", key.prim_aabb.to_string()),
                ("WATERTIGHT", key.watertight.to_string()),
                ("SHADOW", key.shadow.to_string()),
                ("COUNT", key.count.to_string()),
                ("BUDGET", u(key.fast_budget)),
                ("TRV_UNITS", u(key.trv_units)),
                ("SLOTS", u(key.slots)),
                ("FAST_WG", u(FAST_WG)),
                ("DEFER_POP", (key.kernel == KernelKind::Fast).to_string()),
                ("TWO_PASS", key.two_pass.to_string()),
                ("IST_CAP", u(key.ist_cap)),
                ("ROW_SHIFT", u(super::record_texture::row_shift(ctx))),
                ("TIMED", key.timed.is_some().to_string()),
                ("SLOTS_PER_INVOCATION", u(key.slots_per_invocation)),
                ("DISPATCH", u(key.dispatch)),
            ];
            if let Some(c) = key.timed {
                values.extend(c.values());
            }
            let src = specialise(&shaders::tni(), &values)?;
            let entry = match key.kernel {
                KernelKind::Fast => "trace_fast",
                KernelKind::Emulate => "trace_emulate",
            };
            let p = compile(ctx, "tni.wgsl (specialised)", &src, entry, Some(&self.pipeline_layout), &[])?;
            self.pipelines.insert(key, p);
        }
        Ok(&self.pipelines[&key])
    }

    /// Uploads a frame's tree and records, split across bindings where they need it; an error
    /// names what the adapter cannot hold at all.
    pub fn upload(&self, ctx: &GpuContext, tree: &Tree) -> Result<GpuTree, GpuError> {
        let mk = |what: &str, data: &[u8]| -> wgpu::Buffer {
            ctx.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(what),
                contents: data,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::COPY_SRC,
            })
        };
        let (n, p, t) =
            (bytemuck::cast_slice(tree.nodes), bytemuck::cast_slice(tree.prims), bytemuck::cast_slice(tree.tris));
        let v: &[u8] = bytemuck::cast_slice(tree.verts);
        let paging = Paging::for_arrays(ctx, &tree_arrays(tree.nodes.len(), tree.prims.len(), !v.is_empty()))?;
        Ok(GpuTree {
            nodes: mk("nodes", n),
            prims: mk("primAABBs", p),
            tris: mk("triAccels", t),
            verts: if v.is_empty() { None } else { Some(mk("triVerts", v)) },
            layout: AddressLayout::of(tree),
            bytes: (n.len() + p.len() + t.len() + v.len()) as u64,
            paging,
            generation: None,
            records: Default::default(),
        })
    }

    /// A new frame: its first emulate wave starts with empty caches, warm or not.
    pub fn new_frame(&mut self) {
        self.frame_tags = None;
        self.frame_device_ms = None;
    }

    /// The device time of the frame's T&I waves so far, from timestamp queries (`None` where
    /// the adapter has none): the time the device spent in them, without the host's waits.
    pub fn frame_device_ms(&self) -> Option<f64> {
        self.frame_device_ms.flatten()
    }

    /// Traces one wave of host rays of one kind to the end and reads the hits back.
    #[cfg(not(target_arch = "wasm32"))]
    #[allow(clippy::too_many_arguments)]
    pub fn trace(
        &mut self,
        ctx: &GpuContext,
        tree: &GpuTree,
        rays: &[Ray],
        kind: RayKind,
        cfg: &TniConfig,
        kernel: KernelKind,
        unit: &UnitConfig,
        count: bool,
    ) -> Result<TraceOutput, GpuError> {
        pollster::block_on(self.trace_async(ctx, tree, rays, kind, cfg, kernel, unit, count))
    }

    /// [`Tni::trace`], awaited (the web's readbacks are promises).
    #[allow(clippy::too_many_arguments)]
    pub async fn trace_async(
        &mut self,
        ctx: &GpuContext,
        tree: &GpuTree,
        rays: &[Ray],
        kind: RayKind,
        cfg: &TniConfig,
        kernel: KernelKind,
        unit: &UnitConfig,
        count: bool,
    ) -> Result<TraceOutput, GpuError> {
        check_wave(ctx, "trace", rays.len() as u64)?;
        let ray_buf = ctx.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("rays"),
            contents: if rays.is_empty() { &[0u8; 32] } else { bytemuck::cast_slice(rays) },
            usage: wgpu::BufferUsages::STORAGE,
        });
        let hits = hit_buffer(ctx, rays.len());
        let w = self.trace_wave(ctx, tree, &ray_buf, rays.len() as u32, &hits, kind, cfg, kernel, unit, count).await?;
        let records: Vec<HitRecord> = read_async(ctx, &hits, rays.len() as u64 * 48).await?;
        Ok(TraceOutput {
            records,
            caches: w.caches,
            dispatches: w.dispatches,
            max_iterations: w.max_iterations,
            gpu_ms: w.gpu_ms,
        })
    }

    /// Traces the first `count` rays of `rays` (a GPU ray queue) into `hits` (a buffer from
    /// [`hit_buffer`] of at least `count` records). If the driver cuts an emulate dispatch
    /// short, the wave is traced again from the start with half the iteration budget.
    #[allow(clippy::too_many_arguments)]
    pub async fn trace_wave(
        &mut self,
        ctx: &GpuContext,
        tree: &GpuTree,
        rays: &wgpu::Buffer,
        count: u32,
        hits: &wgpu::Buffer,
        kind: RayKind,
        cfg: &TniConfig,
        kernel: KernelKind,
        unit: &UnitConfig,
        counters: bool,
    ) -> Result<WaveOutput, GpuError> {
        let mut budget = self.limits.emulate_budget;
        loop {
            let wave = Wave { tree, rays, hits, count, kind, cfg, kernel, unit, counters };
            match self.trace_with_budget(ctx, &wave, budget).await {
                Err(GpuError::LoopCut { .. }) if self.limits.retry && budget > 2 * MIN_EMULATE_BUDGET => budget /= 2,
                r => return r,
            }
        }
    }

    /// One try at a wave: its buffers and bind groups, the dispatches until every ray is done,
    /// the loop-count check, and the caches' counters.
    async fn trace_with_budget(&mut self, ctx: &GpuContext, w: &Wave<'_>, budget: u32) -> Result<WaveOutput, GpuError> {
        w.unit.validate().map_err(|m| GpuError::Validation { what: "unit configuration".into(), message: m })?;
        if w.kernel == KernelKind::Emulate && w.unit.memory_rounds > 0 {
            // trace_emulate replays the caches with its own invocations.
            let needs = CacheKey::of(w.unit).roles();
            if w.unit.slots_per_unit() < needs {
                return Err(GpuError::Validation {
                    what: "unit configuration".into(),
                    message: format!(
                        "{} TRV units x {} slots: with the accumulation buffers' waits (memory_rounds = {}) the GPU's \
                         T&I unit replays its caches with {needs} of its slots' invocations; give it at least {needs} \
                         slots, or set memory_rounds = 0",
                        w.unit.trv_units, w.unit.slots, w.unit.memory_rounds
                    ),
                });
            }
        }
        if w.kernel == KernelKind::Emulate {
            let (n, max) = (w.unit.slots_per_unit(), self.limits.max_invocations);
            if n / slots_per_invocation(w.unit, max) > max {
                return Err(GpuError::Validation {
                    what: "unit configuration".into(),
                    message: format!(
                        "{} TRV units x {} slots: a T&I unit is one workgroup, and this adapter's workgroups hold at \
                         most {max} invocations of up to 4 slots (2 or 4 slots an invocation need a slot count they \
                         divide); give the unit fewer slots",
                        w.unit.trv_units, w.unit.slots
                    ),
                });
            }
        }
        let bounds = RoundBounds::of(w.unit, budget);
        let bound = self.bind_wave(ctx, w, &bounds)?;
        let t0 = web_time::Instant::now();
        let (control, dispatches, device_ms) =
            dispatch_until_done(ctx, w, &bound, budget, self.stamps.as_ref()).await?;
        if self.stamps.is_some() {
            let sum = self.frame_device_ms.get_or_insert(Some(0.0));
            *sum = sum.zip(device_ms).map(|(a, b)| a + b);
        }
        let gpu_ms = t0.elapsed().as_secs_f64() * 1e3;
        let loops = control[control::LOOPS as usize];
        check_loops(w, &bounds, self.limits.fast_budget, loops)?;
        let caches = match &bound.counters {
            Some(counters) => {
                let mut c = read_cache_counters(ctx, counters, w.unit.units).await?;
                let units = w.unit.units;
                let sum = |section| (0..units).map(|u| control[control::word(section, units, u)] as u64).sum();
                c.ist_stalls = sum(control::IST_STALLS);
                c.memory_waits = sum(control::MEMORY_WAITS);
                Some(c)
            }
            None => None,
        };
        if w.kernel == KernelKind::Emulate && w.unit.warm_caches {
            self.frame_tags = Some((*w.unit, bound.tags.clone()));
        }
        Ok(WaveOutput { caches, dispatches, max_iterations: loops, gpu_ms })
    }

    /// Makes a wave's buffers (params, slots, stacks, control words, round log, and for
    /// emulate the cache tags, counters and reuse blocks) and binds them to its pipelines.
    fn bind_wave(&mut self, ctx: &GpuContext, w: &Wave, bounds: &RoundBounds) -> Result<BoundWave, GpuError> {
        let Wave { tree, rays, hits, count: ray_count, cfg, kernel, unit, .. } = *w;
        let dev = &ctx.device;
        let emulate = kernel == KernelKind::Emulate;
        let timed = emulate && unit.memory_rounds > 0;
        let l1_words = unit.trv_l1.tag_words();
        let tag_words = unit.trv_units * l1_words + unit.ist_l1.tag_words() + unit.trv_l2.tag_words();
        // With the accumulation buffers' waits, the unit's tags are followed by their arrival rounds.
        let unit_words = if timed { 2 * tag_words } else { tag_words };
        let slots_per_unit = unit.slots_per_unit();
        // The round log: `round_cap` rounds of every slot of every unit, within the adapter's
        // binding limit; one round, replayed by trace_emulate itself, when the next round's
        // waits depend on this round's caches.
        let round_bytes = unit.units as u64 * slots_per_unit as u64 * LOG_RECORD_BYTES;
        let most = if timed { 1 } else { ROUND_CAP as u64 };
        let round_cap = (ctx.summary.max_storage_buffer_binding_size / round_bytes).min(most) as u32;
        if emulate {
            check_binding(ctx, "tni", "round log", round_cap.max(1) as u64, round_bytes, "rounds")?;
        }
        let cache_key = CacheKey::of(unit);
        let ready_at = if timed { tag_words } else { 0 };
        let params = Params::of(w, bounds, unit_words, round_cap, ready_at);
        let key = self.pipeline_key(w, timed.then_some(cache_key));
        // Fast: enough slots to keep every core busy, not more than the rays.
        let fast_groups = ray_count.max(1).div_ceil(FAST_WG).min(self.limits.fast_groups.max(1));
        let slot_count = if emulate { unit.units * slots_per_unit } else { fast_groups * FAST_WG };
        let zeroed = |what: &str, bytes: u64, extra: wgpu::BufferUsages| {
            dev.create_buffer(&wgpu::BufferDescriptor {
                label: Some(what),
                size: bytes.max(16),
                usage: wgpu::BufferUsages::STORAGE | extra,
                mapped_at_creation: false,
            })
        };
        let uniform_of = |what: &str, bytes: &[u8]| {
            dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(what),
                contents: bytes,
                usage: wgpu::BufferUsages::UNIFORM,
            })
        };
        let uniform = uniform_of("tni params", bytemuck::bytes_of(&params));
        let slots = zeroed("slots", slot_count as u64 * SLOT_BYTES, wgpu::BufferUsages::empty());
        let stacks = zeroed("stacks", slot_count as u64 * STACK_BYTES, wgpu::BufferUsages::empty());
        // The header, then per unit its sections (`control`).
        let control_words = control::words(unit.units) as u64;
        let control = zeroed("control", control_words * 4, wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST);
        let round_log =
            zeroed("round log", if emulate { round_cap as u64 * round_bytes } else { 16 }, wgpu::BufferUsages::empty());
        let ready =
            zeroed("slot ready rounds", if timed { slot_count as u64 * 4 } else { 16 }, wgpu::BufferUsages::empty());
        // The caches (emulate): with the waits `trace_emulate` replays them, else `replay_caches`.
        let warm = emulate && unit.warm_caches;
        let tags = zeroed(
            "cache tags",
            if emulate { unit.units as u64 * unit_words as u64 * 4 } else { 16 },
            if warm {
                wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST
            } else {
                wgpu::BufferUsages::empty()
            },
        );
        if warm {
            self.warm_start(ctx, unit, &tags, timed.then_some(tag_words));
        }
        let counters = zeroed(
            "cache counters",
            if emulate { (unit.units as usize * counter::STRIDE * 4) as u64 } else { 16 },
            wgpu::BufferUsages::COPY_SRC,
        );
        let reuse =
            zeroed("reuse blocks", if emulate { slot_count as u64 * 4 } else { 16 }, wgpu::BufferUsages::empty());

        // The watertight IST reads the vertex records where Wald's reads the triAccels.
        let tri_records = match cfg.ist {
            Ist::Wald => &tree.tris,
            Ist::Watertight => tree.verts.as_ref().ok_or_else(|| GpuError::Validation {
                what: "tni".into(),
                message: "the watertight IST needs the tree's vertex records (TriVerts), which were not made".into(),
            })?,
        };
        let pipeline = self.pipeline(ctx, key)?.clone();
        // The records as textures, copied (in queue order after the GTU pass that wrote the
        // buffers) once per write.
        let textures = self.textures.get(
            ctx,
            &tree.records,
            [("nodes", &tree.nodes), ("primAABBs", &tree.prims), ("triangle records", tri_records)],
            cfg.ist == Ist::Watertight,
        )?;
        let views: Vec<&wgpu::TextureView> = textures.iter().map(|t| &t.view).collect();
        // Bindings 4 to 13, in order.
        let bufs = [rays, hits, &slots, &control, &round_log, &stacks, &ready, &tags, &counters, &reuse];
        let group = self.bind_tni(ctx, &uniform, &views, &bufs);
        let replay = if emulate && !timed {
            let cache_params = CacheParams {
                units: unit.units,
                reuse: unit.reuse as u32,
                unit_words,
                budget: bounds.replay_budget,
                round_worst: bounds.replay_worst / 4,
                round_cap,
                pad0: 0,
                pad1: 0,
            };
            let bufs = [&round_log, &control, &tags, &counters, &reuse, &ready];
            Some(self.bind_replay(ctx, cache_key, &cache_params, bufs)?)
        } else {
            None
        };
        let groups = if emulate { unit.units } else { fast_groups };
        let counters = emulate.then_some(counters);
        let workgroup = slots_per_unit / key.slots_per_invocation;
        Ok(BoundWave { pipeline, group, groups, workgroup, control, control_words, replay, counters, tags })
    }
}

impl Tni {
    /// The `tni.wgsl` pipeline a wave runs on; `timed` the caches `trace_emulate` replays itself.
    fn pipeline_key(&self, w: &Wave, timed: Option<CacheKey>) -> PipelineKey {
        let (unit, cfg) = (w.unit, w.cfg);
        let emulate = w.kernel == KernelKind::Emulate;
        PipelineKey {
            kernel: w.kernel,
            shadow: w.kind == RayKind::Shadow,
            stack: cfg.stack_size as u32,
            prim_aabb: cfg.prim_aabb,
            watertight: cfg.ist == Ist::Watertight,
            count: w.counters || emulate,
            trv_units: unit.trv_units,
            slots: unit.slots,
            fast_budget: self.limits.fast_budget,
            two_pass: emulate && unit.two_pass,
            ist_cap: if emulate { unit.ist_per_round } else { 0 },
            timed,
            slots_per_invocation: if emulate { slots_per_invocation(unit, self.limits.max_invocations) } else { 1 },
            dispatch: if emulate { unit.dispatch.code() } else { 0 },
        }
    }

    /// Warm caches start as the frame's last wave left them (copied, so that a retried wave
    /// starts from them again), every block arrived: with the waits (`timed`: the tag words per
    /// unit) the arrival rounds after each unit's tags are cleared. A frame's first wave, or one
    /// of another configuration, starts empty.
    fn warm_start(&self, ctx: &GpuContext, unit: &UnitConfig, tags: &wgpu::Buffer, timed: Option<u32>) {
        let Some((_, prev)) = self.frame_tags.as_ref().filter(|(of, _)| of == unit) else { return };
        let mut enc = ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("warm caches") });
        enc.copy_buffer_to_buffer(prev, 0, tags, 0, tags.size());
        if let Some(tag_words) = timed {
            let tag_bytes = tag_words as u64 * 4;
            for u in 0..unit.units as u64 {
                enc.clear_buffer(tags, (2 * u + 1) * tag_bytes, Some(tag_bytes));
            }
        }
        ctx.queue.submit([enc.finish()]);
    }

    /// `tni.wgsl`'s bind group: the params at 0, the record textures from 1, the buffers from 4.
    fn bind_tni(
        &self,
        ctx: &GpuContext,
        params: &wgpu::Buffer,
        views: &[&wgpu::TextureView],
        bufs: &[&wgpu::Buffer],
    ) -> wgpu::BindGroup {
        let mut entries = vec![wgpu::BindGroupEntry { binding: 0, resource: params.as_entire_binding() }];
        for (binding, &v) in (1..).zip(views) {
            entries.push(wgpu::BindGroupEntry { binding, resource: wgpu::BindingResource::TextureView(v) });
        }
        for (binding, b) in (4..).zip(bufs) {
            entries.push(wgpu::BindGroupEntry { binding, resource: b.as_entire_binding() });
        }
        let layout = &self.layout;
        ctx.device.create_bind_group(&wgpu::BindGroupDescriptor { label: Some("tni"), layout, entries: &entries })
    }

    /// `replay_caches`' pipeline and bind group over a wave's buffers (round log, control, tags,
    /// counters, reuse blocks, slot ready rounds).
    fn bind_replay(
        &mut self,
        ctx: &GpuContext,
        key: CacheKey,
        params: &CacheParams,
        bufs: [&wgpu::Buffer; 6],
    ) -> Result<BoundReplay, GpuError> {
        let uniform = ctx.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("tni cache params"),
            contents: bytemuck::bytes_of(params),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let mut all = vec![&uniform];
        all.extend(bufs);
        let group = bind_in_order(ctx, "tni caches", &self.cache_layout, &all);
        let pipeline = self.cache_pipeline(ctx, key)?.clone();
        Ok(BoundReplay { pipeline, group, workgroup: key.workgroup() })
    }
}

/// The loop iterations one emulate round can take at worst, counted as the kernels count them,
/// and the budgets the two kernels run under.
struct RoundBounds {
    /// `trace_emulate`'s budget (with the waits, the replay's: it replays the caches itself).
    budget: u32,
    /// trace_emulate: the round itself and the dealer's walk over the empty slots.
    trace_worst: u32,
    /// replay_caches (its "Counting loop iterations"): the round and the sections' bounds, with
    /// two accesses per slot at most, `2 × ways` passes per cache access and `max_blocks` blocks
    /// per access.
    replay_worst: u32,
    /// The replay counts its loops as an upper bound of llvmpipe's count (trace_emulate's count
    /// is its own invocation's, lower than llvmpipe's), so it may run on twice the budget.
    replay_budget: u32,
}

impl RoundBounds {
    fn of(unit: &UnitConfig, budget: u32) -> Self {
        // The IST queue adds a pass per word of its slot mask.
        let mut trace_worst = 1 + unit.trv_units + 2 * unit.slots + unit.slots_per_unit().div_ceil(32);
        // The dispatcher's extra loops: both collect the free slots per TRV unit (the counts'
        // reset); `first_free` passes over the TRV units, `trv_groups` walks each TRV unit's
        // list and stores its cursors at the end.
        trace_worst += match unit.dispatch {
            Dispatch::SlotOrder => 0,
            Dispatch::TrvGroups => 3 * unit.trv_units + unit.slots_per_unit(),
            Dispatch::FirstFree => unit.trv_units + unit.slots * (1 + unit.trv_units),
        };
        let shift = unit.trv_l1.block_bytes.trailing_zeros();
        let max_blocks = |bytes: u32| ((bytes - 1) >> shift) + 2;
        let ticks = |ways: u32| 2 * ways + 1;
        // With the accumulation buffers' waits, a slot's peeks and the stall loop.
        let timed = if unit.memory_rounds > 0 {
            unit.slots * (1 + 3 * (unit.ist_l1.ways + 1) + max_blocks(64) * (unit.trv_l2.ways + 1)) + unit.slots + 1
        } else {
            0
        };
        let l1 = unit.slots * (1 + max_blocks(64) * (1 + ticks(unit.trv_l1.ways))) + timed + 1;
        let ist = unit.trv_units * (1 + 3 * unit.slots * (1 + ticks(unit.ist_l1.ways)));
        let l2 = unit.trv_units * (1 + 2 * unit.slots * (1 + ticks(unit.trv_l2.ways)));
        let replay_worst = 1 + l1 + ist + l2;
        if unit.memory_rounds > 0 {
            // trace_emulate replays each round itself, counting the caches' sections as the
            // replay does: its rounds take both, on the replay's budget.
            return RoundBounds {
                budget: 2 * budget,
                trace_worst: trace_worst + replay_worst,
                replay_worst,
                replay_budget: 2 * budget,
            };
        }
        RoundBounds { budget, trace_worst, replay_worst, replay_budget: 2 * budget }
    }
}

/// A wave's pipelines with their bind groups, ready to dispatch.
struct BoundWave {
    pipeline: wgpu::ComputePipeline,
    group: wgpu::BindGroup,
    /// Workgroups per dispatch: one per T&I unit (emulate) or enough to cover the rays (fast).
    groups: u32,
    /// Emulate: `trace_emulate`'s invocations per workgroup, each of which ends once per dispatch.
    workgroup: u32,
    control: wgpu::Buffer,
    control_words: u64,
    /// The caches' replay (emulate without the waits).
    replay: Option<BoundReplay>,
    /// The caches' counters (emulate).
    counters: Option<wgpu::Buffer>,
    /// The cache tags (emulate).
    tags: wgpu::Buffer,
}

struct BoundReplay {
    pipeline: wgpu::ComputePipeline,
    group: wgpu::BindGroup,
    /// Invocations per workgroup ([`CacheKey::workgroup`]), each of which ends once per dispatch.
    workgroup: u32,
}

/// Dispatches a bound wave in growing batches until every ray is finished and, for emulate,
/// every logged round replayed. Returns the final control words and the dispatches made. A
/// dispatch the driver cut short (its guard words disagree) is an error.
async fn dispatch_until_done(
    ctx: &GpuContext,
    w: &Wave<'_>,
    b: &BoundWave,
    budget: u32,
    stamps: Option<&Stamps>,
) -> Result<(Vec<u32>, u32, Option<f64>), GpuError> {
    let unit = w.unit;
    let mut dispatches = 0u32;
    let mut replays = 0u32;
    let mut batch = 1u32;
    let mut batches = 0u64;
    loop {
        let mut enc = ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("tni") });
        let stamped = stamps.filter(|_| batches < STAMPED_BATCHES);
        for k in 0..batch {
            // The batch's first pass stamps its start, its last its end; the passes between
            // carry none (a write with neither index is invalid).
            let timestamp_writes =
                stamped.filter(|_| k == 0 || k == batch - 1).map(|s| wgpu::ComputePassTimestampWrites {
                    query_set: &s.queries,
                    beginning_of_pass_write_index: (k == 0).then_some(2 * batches as u32),
                    end_of_pass_write_index: (k == batch - 1).then_some(2 * batches as u32 + 1),
                });
            let mut pass =
                enc.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("tni"), timestamp_writes });
            pass.set_pipeline(&b.pipeline);
            pass.set_bind_group(0, &b.group, &[]);
            pass.dispatch_workgroups(b.groups, 1, 1);
            if let Some(r) = &b.replay {
                pass.set_pipeline(&r.pipeline);
                pass.set_bind_group(0, &r.group, &[]);
                for _ in 0..REPLAYS_PER_ROUND_LOG {
                    pass.dispatch_workgroups(unit.units, 1, 1);
                }
            }
        }
        dispatches += batch;
        if b.replay.is_some() {
            replays += batch * REPLAYS_PER_ROUND_LOG;
        }
        batches += 1;
        ctx.queue.submit([enc.finish()]);
        let c: Vec<u32> = read_async(ctx, &b.control, b.control_words * 4).await?;
        let mut logs_consumed = true;
        if b.counters.is_some() {
            for u in 0..unit.units {
                let trace = control::guard(control::TRACE_GUARD, unit.units, u);
                check_guard(&c, u, "trace_emulate", trace, dispatches, b.workgroup, budget)?;
                if let Some(r) = &b.replay {
                    let replay = control::guard(control::REPLAY_GUARD, unit.units, u);
                    check_guard(&c, u, "replay_caches", replay, replays, r.workgroup, budget)?;
                }
                let logged = control::word(control::LOG_ROUNDS, unit.units, u);
                let consumed = control::word(control::LOG_DONE, unit.units, u);
                logs_consumed &= c[logged] == c[consumed];
            }
        }
        if c[control::FINISHED as usize] >= w.count && logs_consumed {
            let device_ms = match stamps.filter(|_| batches <= STAMPED_BATCHES) {
                Some(s) => {
                    let mut enc = ctx.device.create_command_encoder(&Default::default());
                    enc.resolve_query_set(&s.queries, 0..2 * batches as u32, &s.resolved, 0);
                    ctx.queue.submit([enc.finish()]);
                    let t: Vec<u64> = read_async(ctx, &s.resolved, batches * 16).await?;
                    let ticks: u64 = t.chunks_exact(2).map(|p| p[1].saturating_sub(p[0])).sum();
                    Some(ticks as f64 * s.period * 1e-6)
                }
                None => None,
            };
            return Ok((c, dispatches + replays, device_ms));
        }
        // A wave that makes no progress.
        if dispatches > 100_000 {
            return Err(GpuError::Validation {
                what: "tni".into(),
                message: format!(
                    "{} of {} rays finished after {dispatches} dispatches",
                    c[control::FINISHED as usize],
                    w.count
                ),
            });
        }
        batch = (batch * 2).min(16);
    }
}

/// A guard section's three words (rounds run, first invocation's rounds × invocations,
/// invocations ended) agree only if no invocation of the `runs` dispatches was cut short.
fn check_guard(c: &[u32], u: u32, what: &str, g: usize, runs: u32, per_run: u32, budget: u32) -> Result<(), GpuError> {
    let (all, first, ended) = (c[g], c[g + 1], c[g + 2]);
    if all == first && ended == runs * per_run {
        return Ok(());
    }
    Err(GpuError::LoopCut {
        kernel: format!("tni (emulate, {what})"),
        detail: format!(
            "T&I unit {u}: {ended} of {} invocation ends over {runs} dispatches, {all} rounds run \
             against {first} expected, with a budget of {budget} iterations",
            runs * per_run
        ),
    })
}

/// The largest loop count of the wave against its budget. Emulate stops before a round that is
/// likely to pass the budget, so one round can still overshoot it, by at most its worst case.
/// The replay's count is an upper bound of llvmpipe's: at the cap it may not have been cut, but
/// it is treated as cut (and retried), never trusted.
fn check_loops(w: &Wave, bounds: &RoundBounds, fast_budget: u32, loops: u32) -> Result<(), GpuError> {
    let emulate = w.kernel == KernelKind::Emulate;
    if emulate && loops >= canary::LOOP_CAP {
        return Err(GpuError::LoopCut {
            kernel: "tni (emulate)".into(),
            detail: format!(
                "a count of {loops} loop iterations reached llvmpipe's cap of {} with a budget of {}",
                canary::LOOP_CAP,
                bounds.budget
            ),
        });
    }
    if !emulate {
        // The lanes of a batch together bound its passes (see FAST_BUDGET): the loops the cap
        // may have cut are those of an invocation whose count times the lanes reaches it. The
        // budget check stops within 4 passes of the budget.
        let batch = loops as u64 * canary::BATCH_LANES as u64;
        if batch >= canary::LOOP_CAP as u64 {
            return Err(GpuError::Validation {
                what: "tni (fast)".into(),
                message: format!(
                    "an invocation counted {loops} loop passes, which with the {} lanes of its SIMD batch may reach \
                     llvmpipe's cap of {} (budget {fast_budget}): results may be truncated",
                    canary::BATCH_LANES,
                    canary::LOOP_CAP
                ),
            });
        }
        return canary::check_budget("tni (fast)", loops, fast_budget + 4);
    }
    let limit = (bounds.budget + bounds.trace_worst).max(bounds.replay_budget + bounds.replay_worst);
    canary::check_budget("tni", loops, limit)
}

/// The emulated caches' counters, summed over the T&I units.
async fn read_cache_counters(ctx: &GpuContext, counters: &wgpu::Buffer, units: u32) -> Result<UnitReport, GpuError> {
    let c: Vec<u32> = read_async(ctx, counters, (units as usize * counter::STRIDE * 4) as u64).await?;
    let mut r = UnitReport::default();
    for u in c.chunks_exact(counter::STRIDE) {
        let n = |i: usize| u[i] as u64;
        r.trv_l1.hits += n(counter::L1_HIT);
        r.trv_l1.misses += n(counter::L1_MISS);
        r.reuse_hits += n(counter::REUSE);
        r.trv_l2.hits += n(counter::L2_HIT);
        r.trv_l2.misses += n(counter::L2_MISS);
        r.l2_conflicts += n(counter::L2_CONFLICT);
        r.ist_l1.hits += n(counter::IST_HIT);
        r.ist_l1.misses += n(counter::IST_MISS);
        r.rounds += n(counter::ROUNDS);
    }
    Ok(r)
}

/// The arrays of a tree on the GPU, as [`Paging::for_arrays`] counts them.
pub(crate) fn tree_arrays(nodes: usize, records: usize, verts: bool) -> Vec<(Role, &'static str, u64)> {
    let mut v = vec![
        (Role::Nodes, "nodes", 32 * nodes as u64),
        (Role::Records, "primAABBs and triAccels", 32 * records as u64),
        // The triAccels sit in triVerts' binding when there are no triVerts.
        (Role::Verts, "triAccels", 32 * records as u64),
    ];
    if verts {
        v.push((Role::Verts, "triVerts", 48 * records as u64));
    }
    v
}

/// A bind group of whole buffers, the i-th at binding i.
pub(crate) fn bind_in_order(
    ctx: &GpuContext,
    label: &str,
    layout: &wgpu::BindGroupLayout,
    bufs: &[&wgpu::Buffer],
) -> wgpu::BindGroup {
    let entries: Vec<wgpu::BindGroupEntry> = bufs
        .iter()
        .enumerate()
        .map(|(i, b)| wgpu::BindGroupEntry { binding: i as u32, resource: b.as_entire_binding() })
        .collect();
    ctx.device.create_bind_group(&wgpu::BindGroupDescriptor { label: Some(label), layout, entries: &entries })
}

/// The most rays one wave may have on this adapter: its hit records (48 bytes a ray, the largest
/// per-ray record) must fit one storage binding.
pub fn max_wave_rays(ctx: &GpuContext) -> u64 {
    ctx.summary.max_storage_buffer_binding_size / std::mem::size_of::<HitRecord>() as u64
}

/// An error unless a wave of `rays` rays fits this adapter's bindings ([`max_wave_rays`]).
pub fn check_wave(ctx: &GpuContext, what: &str, rays: u64) -> Result<(), GpuError> {
    let max = max_wave_rays(ctx);
    if rays <= max {
        return Ok(());
    }
    Err(GpuError::Validation {
        what: what.into(),
        message: format!(
            "a wave of {rays} rays exceeds the {max} one wave may hold on this adapter (storage binding limit {} MiB)",
            ctx.summary.max_storage_buffer_binding_size >> 20
        ),
    })
}

/// A buffer for the hit records of `rays` rays (at least one), readable back.
pub fn hit_buffer(ctx: &GpuContext, rays: usize) -> wgpu::Buffer {
    ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("hits"),
        size: rays.max(1) as u64 * std::mem::size_of::<HitRecord>() as u64,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    })
}

/// Reads the first `bytes` of `buf` back (it needs `COPY_SRC`).
#[cfg(not(target_arch = "wasm32"))]
pub fn read<T: bytemuck::Pod>(ctx: &GpuContext, buf: &wgpu::Buffer, bytes: u64) -> Result<Vec<T>, GpuError> {
    pollster::block_on(read_async(ctx, buf, bytes))
}

/// [`read`], awaited: the copy's mapping is a callback that, on the web, the browser runs when
/// the copy is done (a blocking poll there returns at once).
pub async fn read_async<T: bytemuck::Pod>(
    ctx: &GpuContext,
    buf: &wgpu::Buffer,
    bytes: u64,
) -> Result<Vec<T>, GpuError> {
    read_at_async(ctx, buf, 0, bytes).await
}

/// [`read_async`] of the `bytes` from byte `offset` on (a multiple of 4).
pub async fn read_at_async<T: bytemuck::Pod>(
    ctx: &GpuContext,
    buf: &wgpu::Buffer,
    offset: u64,
    bytes: u64,
) -> Result<Vec<T>, GpuError> {
    if bytes == 0 {
        return Ok(Vec::new());
    }
    let dev = &ctx.device;
    let staging = dev.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: bytes,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut enc = dev.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("readback") });
    enc.copy_buffer_to_buffer(buf, offset, &staging, 0, bytes);
    ctx.queue.submit([enc.finish()]);
    let (tx, rx) = futures_channel::oneshot::channel();
    staging.slice(..).map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    let err = |m: String| GpuError::Readback { what: "tni".into(), message: m };
    ctx.idle("tni").await?;
    rx.await.map_err(|e| err(e.to_string()))?.map_err(|e| err(e.to_string()))?;
    let view = staging.slice(..).get_mapped_range().map_err(|e| err(e.to_string()))?;
    let v = bytemuck::cast_slice(&view).to_vec();
    drop(view);
    staging.unmap();
    Ok(v)
}
