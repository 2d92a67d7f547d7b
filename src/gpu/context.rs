//! Adapter discovery and choice (hardware first, then software; `WGPU_ADAPTER_NAME` honoured)
//! and a device created with the adapter's own limits, not wgpu's conservative defaults
//! (lavapipe offers 32 KiB of workgroup storage where the default is 16 KiB).

use std::fmt;

#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error(
        "no GPU adapter found{}. On Debian/Ubuntu install the software Vulkan driver: \
         `apt-get install -y mesa-vulkan-drivers libvulkan1`",
        match .name { Some(n) => format!(" matching WGPU_ADAPTER_NAME={n:?}"), None => String::new() }
    )]
    NoAdapter { name: Option<String> },
    #[error(
        "the chosen adapter, {name}, is a software rasteriser through OpenGL: hart's kernels need \
         its Vulkan driver (lavapipe), without which some exceed GL's limits and others take \
         minutes to compile. On Debian/Ubuntu: `apt-get install -y mesa-vulkan-drivers libvulkan1`; \
         WGPU_BACKEND=gl uses the GL adapter anyway"
    )]
    SoftwareGl { name: String },
    #[error("requesting a device from {adapter}: {source}")]
    RequestDevice { adapter: String, source: wgpu::RequestDeviceError },
    #[error("{what}: {message}")]
    Validation { what: String, message: String },
    #[error("{kernel}: a dispatch was cut short by the driver ({detail})")]
    LoopCut { kernel: String, detail: String },
    #[error("reading back {what}: {message}")]
    Readback { what: String, message: String },
    #[error("the GPU device was lost ({reason})")]
    DeviceLost { reason: String },
    #[error("{what}: out of GPU memory: {message}")]
    OutOfMemory { what: String, message: String },
}

/// The validation and out-of-memory errors of one stage of a frame, caught instead of reaching
/// wgpu's default handler (which panics) and reported as an error that names the stage.
pub struct StageScope {
    // Innermost first: fields drop in this order, and scopes close last-opened first.
    validation: wgpu::ErrorScopeGuard,
    oom: wgpu::ErrorScopeGuard,
}

impl StageScope {
    pub fn push(device: &wgpu::Device) -> StageScope {
        let oom = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let validation = device.push_error_scope(wgpu::ErrorFilter::Validation);
        StageScope { oom, validation }
    }

    /// Ends the scope (innermost first); the first error it caught, named after `what`.
    #[cfg(not(target_arch = "wasm32"))]
    pub fn pop(self, what: &str) -> Result<(), GpuError> {
        pollster::block_on(self.pop_async(what))
    }

    /// [`StageScope::pop`], awaited: on the web the scope's errors arrive through a promise.
    pub async fn pop_async(self, what: &str) -> Result<(), GpuError> {
        let validation = self.validation.pop().await;
        let oom = self.oom.pop().await;
        match (oom, validation) {
            (Some(e), _) => Err(GpuError::OutOfMemory { what: what.into(), message: e.to_string() }),
            (None, Some(e)) => Err(GpuError::Validation { what: what.into(), message: e.to_string() }),
            (None, None) => Ok(()),
        }
    }
}

/// What `hart info` prints about one adapter.
#[derive(Clone, Debug, serde::Serialize)]
pub struct AdapterSummary {
    pub name: String,
    pub backend: String,
    pub driver: String,
    pub driver_info: String,
    pub device_type: String,
    pub max_storage_buffer_binding_size: u64,
    pub max_compute_workgroup_storage_size: u32,
    pub max_compute_invocations_per_workgroup: u32,
    pub timestamps: bool,
}

impl AdapterSummary {
    pub fn of(adapter: &wgpu::Adapter) -> Self {
        let info = adapter.get_info();
        let l = adapter.limits();
        AdapterSummary {
            // A browser does not name its adapter to the page.
            name: if info.name.is_empty() { "WebGPU adapter".into() } else { info.name },
            backend: format!("{:?}", info.backend),
            driver: info.driver,
            driver_info: info.driver_info,
            device_type: format!("{:?}", info.device_type),
            max_storage_buffer_binding_size: l.max_storage_buffer_binding_size,
            max_compute_workgroup_storage_size: l.max_compute_workgroup_storage_size,
            max_compute_invocations_per_workgroup: l.max_compute_invocations_per_workgroup,
            timestamps: adapter.features().contains(wgpu::Features::TIMESTAMP_QUERY),
        }
    }

    /// llvmpipe (lavapipe on Vulkan, or Mesa's GL): the software rasteriser with the loop cap.
    pub fn is_llvmpipe(&self) -> bool {
        self.name.to_lowercase().contains("llvmpipe")
    }

    /// A rasterizer in software (lavapipe, SwiftShader, WARP): the driver says it is a CPU.
    pub fn is_software(&self) -> bool {
        self.device_type == "Cpu"
    }
}

impl fmt::Display for AdapterSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} ({}, {}, {} {})", self.name, self.backend, self.device_type, self.driver, self.driver_info)
    }
}

#[cfg(not(target_arch = "wasm32"))]
/// Hardware before software: the order in which hart prefers adapters.
fn rank(info: &wgpu::AdapterInfo) -> (u8, u8) {
    use wgpu::{Backend, DeviceType};
    let ty = match info.device_type {
        DeviceType::DiscreteGpu => 0,
        DeviceType::IntegratedGpu => 1,
        DeviceType::VirtualGpu => 2,
        DeviceType::Other => 3,
        DeviceType::Cpu => 4,
    };
    let backend = match info.backend {
        Backend::Vulkan => 0,
        Backend::Metal => 1,
        Backend::Dx12 => 2,
        Backend::Gl => 3,
        _ => 4,
    };
    (ty, backend)
}

#[cfg(not(target_arch = "wasm32"))]
fn instance() -> wgpu::Instance {
    // WGPU_BACKEND (e.g. `vulkan`) narrows the backends; the default is all of them.
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
    if std::env::var_os("WGPU_BACKEND").is_none() {
        desc.backends = wgpu::Backends::all();
    }
    wgpu::Instance::new(desc)
}

#[cfg(not(target_arch = "wasm32"))]
/// All adapters, in hart's order of preference.
pub fn enumerate() -> Vec<wgpu::Adapter> {
    let mut all = pollster::block_on(instance().enumerate_adapters(wgpu::Backends::all()));
    all.sort_by_key(|a| rank(&a.get_info()));
    all
}

#[cfg(not(target_arch = "wasm32"))]
/// The adapter hart uses: the one named by `WGPU_ADAPTER_NAME` (a case-insensitive substring),
/// else the best-ranked; never a software GL adapter (llvmpipe through OpenGL, which wgpu
/// offers when Mesa's Vulkan driver is missing) unless `WGPU_BACKEND` asks for GL.
pub fn choose(adapters: &[wgpu::Adapter]) -> Result<usize, GpuError> {
    let i = choose_any(adapters)?;
    let info = adapters[i].get_info();
    if refused(&info, std::env::var_os("WGPU_BACKEND").is_some()) {
        return Err(GpuError::SoftwareGl { name: info.name });
    }
    Ok(i)
}

#[cfg(not(target_arch = "wasm32"))]
/// A software GL adapter, unless the backends were chosen by hand (`WGPU_BACKEND`).
fn refused(info: &wgpu::AdapterInfo, backends_by_hand: bool) -> bool {
    info.backend == wgpu::Backend::Gl && info.device_type == wgpu::DeviceType::Cpu && !backends_by_hand
}

#[cfg(not(target_arch = "wasm32"))]
fn choose_any(adapters: &[wgpu::Adapter]) -> Result<usize, GpuError> {
    match std::env::var("WGPU_ADAPTER_NAME") {
        Ok(name) if !name.is_empty() => {
            let want = name.to_lowercase();
            adapters
                .iter()
                .position(|a| a.get_info().name.to_lowercase().contains(&want))
                .ok_or(GpuError::NoAdapter { name: Some(name) })
        }
        _ if adapters.is_empty() => Err(GpuError::NoAdapter { name: None }),
        _ => Ok(0),
    }
}

/// A device and queue on the chosen adapter.
pub struct GpuContext {
    pub adapter: wgpu::Adapter,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub summary: AdapterSummary,
    /// The bytes one page of a paged array may hold (`gpu::pages`): the adapter's storage
    /// binding limit, or less where `HART_MAX_BINDING_BYTES` says so; tests lower it to split
    /// small scenes across bindings.
    pub page_bytes: u64,
    /// Set by the device-lost callback: why the device was lost.
    lost: std::sync::Arc<std::sync::Mutex<Option<String>>>,
    /// The errors no scope caught (on the web, the pipelines' compilation errors).
    #[cfg(target_arch = "wasm32")]
    uncaptured: std::sync::Arc<std::sync::Mutex<Vec<String>>>,
    /// The browser's instance, held as long as the device: once it is dropped, the browser runs
    /// no more `map_async` callbacks.
    #[cfg(target_arch = "wasm32")]
    _instance: Option<wgpu::Instance>,
}

impl GpuContext {
    #[cfg(not(target_arch = "wasm32"))]
    /// Opens the adapter hart prefers (see [`choose`]).
    pub fn new() -> Result<GpuContext, GpuError> {
        let mut adapters = enumerate();
        let i = choose(&adapters)?;
        Self::open(adapters.swap_remove(i))
    }

    #[cfg(not(target_arch = "wasm32"))]
    /// A context whose adapter can present to `target` (a window), and the window's surface:
    /// the adapters that support the surface, in hart's order of preference.
    pub fn for_surface(
        target: impl Into<wgpu::SurfaceTarget<'static>>,
    ) -> Result<(GpuContext, wgpu::Surface<'static>), GpuError> {
        let inst = instance();
        let surface = inst
            .create_surface(target)
            .map_err(|e| GpuError::Validation { what: "window surface".into(), message: e.to_string() })?;
        let mut all: Vec<wgpu::Adapter> = pollster::block_on(inst.enumerate_adapters(wgpu::Backends::all()))
            .into_iter()
            .filter(|a| a.is_surface_supported(&surface))
            .collect();
        all.sort_by_key(|a| rank(&a.get_info()));
        let i = choose(&all)?;
        Ok((Self::open(all.swap_remove(i))?, surface))
    }

    #[cfg(not(target_arch = "wasm32"))]
    pub fn open(adapter: wgpu::Adapter) -> Result<GpuContext, GpuError> {
        pollster::block_on(Self::open_async(adapter))
    }

    /// The page's WebGPU adapter (the browser's `navigator.gpu`) and a device on it.
    #[cfg(target_arch = "wasm32")]
    pub async fn web() -> Result<GpuContext, GpuError> {
        let inst = wgpu::Instance::new(wgpu::InstanceDescriptor {
            backends: wgpu::Backends::BROWSER_WEBGPU,
            ..wgpu::InstanceDescriptor::new_without_display_handle()
        });
        let adapter = inst
            .request_adapter(&wgpu::RequestAdapterOptions::default())
            .await
            .map_err(|_| GpuError::NoAdapter { name: None })?;
        Ok(GpuContext { _instance: Some(inst), ..Self::open_async(adapter).await? })
    }

    /// A device on `adapter` with every limit the adapter offers (WebGPU's defaults are far
    /// below them: 128 MiB a storage binding, 16 KiB of workgroup storage).
    pub async fn open_async(adapter: wgpu::Adapter) -> Result<GpuContext, GpuError> {
        let summary = AdapterSummary::of(&adapter);
        let mut features = wgpu::Features::empty();
        if summary.timestamps {
            features |= wgpu::Features::TIMESTAMP_QUERY;
        }
        let desc = wgpu::DeviceDescriptor {
            label: Some("hart"),
            required_features: features,
            // Everything the adapter offers: workgroup storage and binding sizes matter here.
            required_limits: adapter.limits(),
            ..Default::default()
        };
        let (device, queue) = adapter
            .request_device(&desc)
            .await
            .map_err(|source| GpuError::RequestDevice { adapter: summary.to_string(), source })?;
        let lost = std::sync::Arc::new(std::sync::Mutex::new(None));
        let flag = lost.clone();
        device.set_device_lost_callback(move |reason, message| {
            if let Ok(mut l) = flag.lock() {
                *l = Some(format!("{reason:?}: {message}"));
            }
        });
        // No environment on the web: the variable reads as unset there.
        let page_bytes = super::pages::page_bytes_for(
            summary.max_storage_buffer_binding_size,
            std::env::var("HART_MAX_BINDING_BYTES").ok().and_then(|v| v.parse().ok()),
        );
        #[cfg(target_arch = "wasm32")]
        let uncaptured = {
            let errors = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
            let sink = errors.clone();
            device.on_uncaptured_error(std::sync::Arc::new(move |e: wgpu::Error| {
                if let Ok(mut v) = sink.lock() {
                    v.push(e.to_string());
                }
            }));
            errors
        };
        Ok(GpuContext {
            adapter,
            device,
            queue,
            summary,
            page_bytes,
            lost,
            #[cfg(target_arch = "wasm32")]
            uncaptured,
            #[cfg(target_arch = "wasm32")]
            _instance: None,
        })
    }

    /// An error if the device has been lost (the callback runs when the device is polled).
    pub fn check_lost(&self) -> Result<(), GpuError> {
        let _ = self.device.poll(wgpu::PollType::Poll);
        match self.lost.lock().ok().and_then(|l| l.clone()) {
            Some(reason) => Err(GpuError::DeviceLost { reason }),
            None => Ok(()),
        }
    }

    /// The errors that reached the device's uncaptured-error handler since the last call, as one
    /// error naming `what` (on the web, where pipeline creation cannot wait for its scope).
    #[cfg(target_arch = "wasm32")]
    pub fn uncaptured(&self, what: &str) -> Result<(), GpuError> {
        let errors: Vec<String> = self.uncaptured.lock().map(|mut v| std::mem::take(&mut *v)).unwrap_or_default();
        match errors.is_empty() {
            true => Ok(()),
            false => Err(GpuError::Validation { what: what.into(), message: errors.join("; ") }),
        }
    }

    /// Waits until the work submitted to the queue is done. Natively a blocking poll, which also
    /// runs the callbacks of `map_async`; on the web a blocking poll returns at once, so this
    /// awaits the queue's work-done callback instead.
    pub async fn idle(&self, what: &str) -> Result<(), GpuError> {
        let err = |m: String| GpuError::Readback { what: what.into(), message: m };
        #[cfg(not(target_arch = "wasm32"))]
        {
            self.device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| err(e.to_string()))?;
            Ok(())
        }
        #[cfg(target_arch = "wasm32")]
        {
            let (tx, rx) = futures_channel::oneshot::channel();
            self.queue.on_submitted_work_done(move || {
                let _ = tx.send(());
            });
            rx.await.map_err(|e| err(e.to_string()))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn info(backend: wgpu::Backend, device_type: wgpu::DeviceType) -> wgpu::AdapterInfo {
        wgpu::AdapterInfo {
            name: "llvmpipe (LLVM 15.0.6, 256 bits)".into(),
            ..wgpu::AdapterInfo::new(device_type, backend)
        }
    }

    #[test]
    fn a_software_gl_adapter_is_refused_unless_gl_is_asked_for() {
        use wgpu::{Backend, DeviceType};
        assert!(refused(&info(Backend::Gl, DeviceType::Cpu), false));
        assert!(!refused(&info(Backend::Gl, DeviceType::Cpu), true));
        // lavapipe, and a hardware GPU through GL, are taken.
        assert!(!refused(&info(Backend::Vulkan, DeviceType::Cpu), false));
        assert!(!refused(&info(Backend::Gl, DeviceType::IntegratedGpu), false));
        // And preferred: Vulkan lavapipe ranks before GL llvmpipe.
        assert!(rank(&info(Backend::Vulkan, DeviceType::Cpu)) < rank(&info(Backend::Gl, DeviceType::Cpu)));
    }
}
