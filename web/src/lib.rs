//! hart in a browser: the library compiled to wasm32 with wgpu's WebGPU backend. The page
//! (`web/www/`) holds one [`Hart`]: a device on the page's adapter, a scene (a built-in one, or
//! files dropped onto the page, through the same loaders as the command line), its rebuild
//! scheduler and the GPU backend of `hart render`, which runs the GTU, the `fast` or `emulate`
//! T&I kernels and the shading on that device. Each frame is awaited, never waited for: on the
//! web a blocking poll returns at once, so every readback awaits its `map_async` callback.
//!
//! The crate is empty on other targets.
#![cfg(target_arch = "wasm32")]

use hart::bvh::BuildParams;
use hart::frame::{frame_time, Rebuild, Scheduler, SchedulerConfig, FPS};
use hart::gpu::tni::KernelKind;
use hart::gpu::wavefront::GpuBackend;
use hart::gpu::GpuContext;
use hart::render::{FrameInput, GtuStats, RenderSettings, WaveReport, MAX_TILE_RAYS};
use hart::scene::{spec, Scene};
use std::cell::RefCell;
use std::rc::Rc;
use wasm_bindgen::prelude::*;
use web_time::Instant;

/// What the page asks of one frame (JSON; a missing field takes its default).
#[derive(Clone, Debug, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FrameRequest {
    /// The frame to render; `None`: the one after the last.
    pub frame: Option<u32>,
    /// `fast` or `emulate`.
    pub kernel: String,
    /// Reflection bounces after the primary hit.
    pub depth: u32,
    /// The tree's KT:KI (Table 1; 1 turns the primAABB tests off).
    pub kt_ki: f32,
    pub width: u32,
    pub height: u32,
    /// `sync` (a new tree for every frame whose geometry moved) or `refit` (one tree, refitted).
    /// The worker thread of `async` needs threads, which the page does not have.
    pub rebuild: String,
    /// Reflection rays from every hit (the paper's workload).
    pub forced: bool,
    /// `emulate`: the rays wait for their blocks in the accumulation buffers (the paper's unit;
    /// `memory_rounds` of `hw/hart.toml`). Off by default on the page: SwiftShader's GPU
    /// process exits on that kernel (docs/web.md).
    pub memory_waits: bool,
}

impl Default for FrameRequest {
    fn default() -> Self {
        FrameRequest {
            frame: None,
            kernel: "fast".into(),
            depth: 1,
            kt_ki: BuildParams::default().kt,
            width: 320,
            height: 200,
            rebuild: "sync".into(),
            forced: false,
            memory_waits: false,
        }
    }
}

/// What the page gets back for a frame (JSON): the frame's waves as `hart render --stats`
/// reports them, and the rates the panel shows.
#[derive(Clone, Debug, serde::Serialize)]
pub struct FrameResult {
    pub scene: String,
    pub frame: u32,
    pub time: f32,
    pub width: u32,
    pub height: u32,
    pub kernel: String,
    pub depth: u32,
    pub triangles: usize,
    pub rays: u64,
    pub waves: Vec<WaveReport>,
    pub skips: hart::golden::shade::Skips,
    pub gtu: GtuStats,
    pub rebuilt: bool,
    pub rebuild_ms: f64,
    /// The T&I waves (the host's clock around their dispatches and readbacks), the rest of the
    /// frame's device work, and the whole frame as the page waited for it.
    pub trace_ms: f64,
    pub shade_ms: f64,
    pub frame_ms: f64,
    /// The T&I waves' time on the device, from timestamp queries where the adapter has them.
    pub device_trace_ms: Option<f64>,
    pub trv_steps_per_ray: Option<f64>,
    pub ist_steps_per_ray: Option<f64>,
    pub trv_l1_hit_rate: Option<f64>,
    pub trv_l2_hit_rate: Option<f64>,
    pub ist_l1_hit_rate: Option<f64>,
}

/// The page's state: one frame in flight at a time.
struct State {
    backend: GpuBackend,
    scene: Scene,
    tables: (Vec<hart::golden::shade::ShadeMaterial>, Vec<u32>),
    sched: Scheduler,
    /// The scheduler's policy and KT:KI; a change starts a new one.
    sched_key: (Rebuild, u32),
    next_frame: u32,
    /// The last frame's image, 8-bit sRGB with alpha, row by row.
    rgba: Vec<u8>,
    /// Files dropped onto the page, waiting for [`Hart::load_dropped`].
    dropped: Vec<(String, Vec<u8>)>,
}

/// hart on the page's WebGPU device.
#[wasm_bindgen]
pub struct Hart {
    state: Rc<RefCell<State>>,
    adapter: String,
    limits: String,
}

fn js(e: impl std::fmt::Display) -> JsValue {
    JsValue::from_str(&e.to_string())
}

fn scheduler(policy: Rebuild, kt_ki: f32) -> Scheduler {
    // No threads on the page: the builder runs on it, one bin sweep at a time.
    let params = BuildParams { parallel: false, ..BuildParams::ratio(kt_ki) };
    Scheduler::new(SchedulerConfig { policy, params, heuristic_ratio: 1.2 })
}

/// Opens the page's adapter and a device with every limit it offers, and loads `scene`.
#[wasm_bindgen]
pub async fn start(scene: String) -> Result<Hart, JsValue> {
    console_error_panic_hook::set_once();
    let ctx = GpuContext::web().await.map_err(js)?;
    let adapter = ctx.summary.to_string();
    let limits = serde_json::to_string(&ctx.summary).map_err(js)?;
    let backend = GpuBackend::new(ctx).map_err(js)?;
    let scene = spec::load(&scene).map_err(js)?;
    let kt = FrameRequest::default().kt_ki;
    let state = State {
        backend,
        tables: hart::render::shade_materials(&scene),
        scene,
        sched: scheduler(Rebuild::Sync, kt),
        sched_key: (Rebuild::Sync, kt.to_bits()),
        next_frame: 0,
        rgba: Vec::new(),
        dropped: Vec::new(),
    };
    Ok(Hart { state: Rc::new(RefCell::new(state)), adapter, limits })
}

#[wasm_bindgen]
impl Hart {
    /// The adapter, as `hart info` names it.
    pub fn adapter(&self) -> String {
        self.adapter.clone()
    }

    /// The adapter's limits that hart depends on (JSON).
    pub fn limits(&self) -> String {
        self.limits.clone()
    }

    /// The built-in scenes.
    pub fn scenes() -> Vec<String> {
        spec::all_names().map(String::from).collect()
    }

    /// The scene's name and triangle count.
    pub fn scene(&self) -> Result<String, JsValue> {
        let st = self.state.try_borrow().map_err(|_| js("a frame is in flight"))?;
        Ok(format!("{} ({} triangles)", st.scene.name, st.scene.triangle_count()))
    }

    /// Frames in one pass of the scene's animation (the page loops over them).
    pub fn frames(&self) -> Result<u32, JsValue> {
        let st = self.state.try_borrow().map_err(|_| js("a frame is in flight"))?;
        Ok(((st.scene.duration_s * FPS).ceil() as u32).max(1) + 1)
    }

    /// Switches to a built-in scene.
    pub fn set_scene(&self, name: &str) -> Result<(), JsValue> {
        let scene = spec::load(name).map_err(js)?;
        self.replace_scene(scene)
    }

    /// Keeps one dropped file for [`Hart::load_dropped`].
    pub fn add_file(&self, name: String, bytes: Vec<u8>) -> Result<(), JsValue> {
        let mut st = self.state.try_borrow_mut().map_err(|_| js("a frame is in flight"))?;
        st.dropped.push((name, bytes));
        Ok(())
    }

    /// Loads the dropped files as a scene: one glTF binary (`.glb`, or a `.gltf` with its
    /// buffers embedded), or PLY/OBJ key frames of one mesh in the order of their names.
    pub fn load_dropped(&self) -> Result<String, JsValue> {
        let files = std::mem::take(&mut self.state.try_borrow_mut().map_err(|_| js("a frame is in flight"))?.dropped);
        let scene = hart::scene::spec::load_bytes(files).map_err(js)?;
        let name = scene.name.clone();
        self.replace_scene(scene)?;
        Ok(name)
    }

    /// Renders a frame (`request`: a [`FrameRequest`] as JSON); resolves to its
    /// [`FrameResult`] as JSON, and leaves its image for [`Hart::pixels`].
    pub fn frame(&self, request: String) -> js_sys::Promise {
        let state = self.state.clone();
        wasm_bindgen_futures::future_to_promise(async move {
            let req: FrameRequest = serde_json::from_str(&request).map_err(|e| js(format!("frame request: {e}")))?;
            let r = render(&state, &req).await.map_err(js)?;
            Ok(JsValue::from_str(&serde_json::to_string(&r).map_err(js)?))
        })
    }

    /// The last frame's image: RGBA, 8 bits a channel, row by row (for `putImageData`).
    pub fn pixels(&self) -> Result<Vec<u8>, JsValue> {
        Ok(self.state.try_borrow().map_err(|_| js("a frame is in flight"))?.rgba.clone())
    }
}

impl Hart {
    fn replace_scene(&self, scene: Scene) -> Result<(), JsValue> {
        let mut st = self.state.try_borrow_mut().map_err(|_| js("a frame is in flight"))?;
        st.tables = hart::render::shade_materials(&scene);
        st.scene = scene;
        let (policy, kt) = st.sched_key;
        // The old scene's trees are of no use to the new one.
        st.sched = scheduler(policy, f32::from_bits(kt));
        st.next_frame = 0;
        Ok(())
    }
}

/// The settings of a request, checked as `hart render` checks its flags.
pub fn settings(req: &FrameRequest, max_tile_rays: u64) -> Result<RenderSettings, String> {
    let kernel = match req.kernel.as_str() {
        "fast" => KernelKind::Fast,
        "emulate" => KernelKind::Emulate,
        k => return Err(format!("kernel '{k}': the page runs fast or emulate")),
    };
    let mut s = RenderSettings {
        kernel,
        // The panel shows steps per ray with either kernel.
        counters: true,
        forced: req.forced,
        // Frames larger than the device's bindings go in tiles.
        tile_rays: (MAX_TILE_RAYS as u64).min(max_tile_rays).max(1) as u32,
        ..RenderSettings::new(req.width, req.height, req.depth)
    };
    if !req.memory_waits {
        s.unit.memory_rounds = 0;
    }
    s.validate()?;
    if !(req.kt_ki >= 1.0 && req.kt_ki <= 100.0) {
        return Err(format!("KT:KI {} is out of range: 1 to 100", req.kt_ki));
    }
    Ok(s)
}

async fn render(state: &Rc<RefCell<State>>, req: &FrameRequest) -> Result<FrameResult, String> {
    let t0 = Instant::now();
    let mut guard = state.try_borrow_mut().map_err(|_| "a frame is already in flight".to_string())?;
    let st = &mut *guard;
    let s = settings(req, st.backend.max_tile_rays())?;
    let policy = match req.rebuild.as_str() {
        "sync" => Rebuild::Sync,
        "refit" => Rebuild::Refit,
        r => return Err(format!("rebuild '{r}': the page rebuilds with sync or refit (no threads for async)")),
    };
    if st.sched_key != (policy, req.kt_ki.to_bits()) {
        st.sched = scheduler(policy, req.kt_ki);
        st.sched_key = (policy, req.kt_ki.to_bits());
    }
    let f = req.frame.unwrap_or(st.next_frame);
    st.next_frame = f + 1;
    let time = frame_time(f);
    let State { backend, scene, tables, sched, rgba, .. } = st;
    let tris = scene.triangles_at(time);
    let plan = sched.frame(f, &tris, &scene.signature(time));
    let input = FrameInput::new(scene, time, &tris, &plan.topology, tables, s.width, s.height);
    let img = match backend.render_async(&input, &s).await {
        Ok(img) => img,
        // A failed readback is most often the device lost under it: say so.
        Err(e) => return Err(backend.ctx.check_lost().map_or_else(|lost| format!("{e}: {lost}"), |_| e.to_string())),
    };
    backend.ctx.uncaptured("the frame's kernels").map_err(|e| e.to_string())?;
    *rgba = img.srgb8().chunks_exact(3).flat_map(|c| [c[0], c[1], c[2], 255]).collect();
    let totals = img.totals();
    let caches = img.caches();
    let per_ray = |steps: fn(&hart::golden::wavefront::WaveStats) -> u64| {
        totals.as_ref().filter(|t| t.rays > 0).map(|t| steps(t) as f64 / t.rays as f64)
    };
    Ok(FrameResult {
        scene: scene.name.clone(),
        frame: f,
        time,
        width: s.width,
        height: s.height,
        kernel: req.kernel.clone(),
        depth: s.depth,
        triangles: tris.len(),
        rays: img.rays(),
        trv_steps_per_ray: per_ray(|t| t.trv_steps),
        ist_steps_per_ray: per_ray(|t| t.ist_steps),
        trv_l1_hit_rate: caches.map(|c| c.trv_l1.hit_rate()),
        trv_l2_hit_rate: caches.map(|c| c.trv_l2.hit_rate()),
        ist_l1_hit_rate: caches.map(|c| c.ist_l1.hit_rate()),
        waves: img.waves,
        skips: img.skips,
        gtu: img.gtu,
        rebuilt: plan.rebuilt,
        rebuild_ms: plan.rebuild_ms,
        trace_ms: img.trace_ms,
        shade_ms: img.shade_ms,
        frame_ms: t0.elapsed().as_secs_f64() * 1e3,
        device_trace_ms: backend.frame_device_trace_ms(),
    })
}
