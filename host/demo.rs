//! `hart demo`: the animated scene in a window as the emulator traces it, frame after frame,
//! through the same scheduler and GPU backend as `hart render`, with an egui overlay of live
//! statistics and controls. `--frames N --screenshot FILE.png` renders N frames, saves the
//! window's image and exits (the headless check).

use crate::interrupt::{Interrupt, Signal};
use crate::memory::MemoryLog;
use glam::Vec3;
use hart::bvh::BuildParams;
use hart::frame::{Rebuild, Scheduler, SchedulerConfig};
use hart::golden::raygen::Pinhole;
use hart::golden::shade::ShadeMaterial;
use hart::golden::unit::UnitConfig;
use hart::golden::TniConfig;
use hart::gpu::display::{Display, COMPOSITE_FORMAT};
use hart::gpu::slots::Stage;
use hart::gpu::tni::KernelKind;
use hart::gpu::wavefront::GpuBackend;
use hart::gpu::GpuContext;
use hart::render::pipeline::{FrameLoop, FrameSource};
use hart::render::{output, shade_materials, Backend, FrameImage, Normals, RenderSettings};
use hart::scene::{self, Scene};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::time::Instant;
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, EventLoop};
use winit::keyboard::{KeyCode, PhysicalKey};
use winit::window::{Window, WindowId};

#[derive(clap::Args, Clone)]
#[command(after_help = "Examples:
  hart demo                                              the window on drape
  hart demo --scene tests/data/gltf/Fox.glb              a glTF scene
  hart demo --frames 5 --screenshot shot.png             five frames, then save the window's image")]
pub struct Args {
    #[arg(long, default_value = hart::scene::spec::DEFAULT_SCENE)]
    scene: String,
    /// Render this many frames, then exit (with --screenshot: after saving it).
    #[arg(long)]
    frames: Option<u32>,
    /// Save the window's image after the last frame.
    #[arg(long)]
    screenshot: Option<PathBuf>,
    /// No overlay (for comparing the screenshot with `hart render`).
    #[arg(long)]
    no_overlay: bool,
    /// Size of the traced image (the window starts at this size).
    #[arg(long, default_value_t = 960)]
    width: u32,
    #[arg(long, default_value_t = 600)]
    height: u32,
    #[arg(long, default_value_t = 2)]
    depth: u32,
    #[arg(long, default_value_t = KernelKind::Fast, value_parser = crate::named::<KernelKind>())]
    kernel: KernelKind,
    #[arg(long, default_value_t = Rebuild::Async, value_parser = crate::named::<Rebuild>())]
    rebuild: Rebuild,
    /// Put the scene on a ground plane that catches its shadows (as `hart render --ground`).
    #[arg(long)]
    ground: bool,
    /// Shading normals (as `hart render --normals`).
    #[arg(long, default_value_t = Normals::Smooth, value_parser = crate::named::<Normals>())]
    normals: Normals,
    /// Triple-buffered tree slots, the next frame's GTU ahead of this frame's tracing (as
    /// `hart render --pipeline`).
    #[arg(long, default_value = "on", value_parser = crate::on_off(), action = clap::ArgAction::Set)]
    pipeline: bool,
    /// Append a CSV line per traced frame: the frame, the process's resident memory and the
    /// device buffers, in bytes (as `hart render --memory-log`).
    #[arg(long)]
    memory_log: Option<PathBuf>,
}

/// The scene as `args` asks for it: loaded, on the ground with `--ground`.
fn load_scene(name: &str, ground: bool) -> Result<Scene, hart::scene::SceneError> {
    let s = scene::spec::load(name)?;
    Ok(if ground { s.with_ground() } else { s })
}

const HELP: &str = "Mouse: left drag orbits, right drag pans, wheel zooms.  W A S D: fly, Q E: down/up.\n\
Space: play / pause.  N: one frame.  R: back to the scene's camera.  F1: this help.  Esc: quit.";

/// The settings the overlay changes.
#[derive(Clone, PartialEq)]
struct Controls {
    scene: String,
    kt_ki: f32,
    prim_aabb: bool,
    stack: usize,
    rebuild: Rebuild,
    kernel: KernelKind,
    depth: u32,
    scale: f32,
}

/// A camera the user moves, or the scene's own until they do.
struct FreeCamera {
    eye: Vec3,
    target: Vec3,
    up: Vec3,
    fov: f32,
    free: bool,
}

impl FreeCamera {
    fn orbit(&mut self, dx: f32, dy: f32) {
        let off = self.eye - self.target;
        let r = off.length();
        let (mut yaw, mut pitch) = (off.x.atan2(off.z), (off.y / r).clamp(-1.0, 1.0).asin());
        yaw -= dx * 0.01;
        pitch = (pitch + dy * 0.01).clamp(-1.5, 1.5);
        self.eye = self.target + r * Vec3::new(pitch.cos() * yaw.sin(), pitch.sin(), pitch.cos() * yaw.cos());
    }

    fn basis(&self) -> (Vec3, Vec3, Vec3) {
        let f = (self.target - self.eye).normalize_or(Vec3::NEG_Z);
        let r = f.cross(self.up).normalize_or(Vec3::X);
        (f, r, r.cross(f))
    }

    fn pan(&mut self, dx: f32, dy: f32) {
        let (_, r, u) = self.basis();
        let d = (self.eye - self.target).length() * 0.002;
        let m = -r * dx * d + u * dy * d;
        self.eye += m;
        self.target += m;
    }

    fn zoom(&mut self, steps: f32) {
        let off = self.eye - self.target;
        self.eye = self.target + off * 0.9f32.powf(steps);
    }

    fn fly(&mut self, forward: f32, right: f32, up: f32) {
        let (f, r, u) = self.basis();
        let d = (self.eye - self.target).length() * 0.02;
        let m = (f * forward + r * right + u * up) * d;
        self.eye += m;
        self.target += m;
    }
}

struct Running {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    backend: GpuBackend,
    display: Display,
    scene: Scene,
    tables: (Vec<ShadeMaterial>, Vec<u32>),
    sched: Scheduler,
    controls: Controls,
    applied: Controls,
    camera: FreeCamera,
    frame: u32,
    playing: bool,
    step: bool,
    help: bool,
    drag: Option<(MouseButton, (f64, f64))>,
    cursor: (f64, f64),
    egui: egui::Context,
    egui_state: egui_winit::State,
    egui_renderer: egui_wgpu::Renderer,
    history: Vec<(f64, f64)>,
    last: Option<(FrameImage, f64, u32, f64)>,
    error: Option<String>,
    /// A frame that failed to render: shown in the window, which stays open on the last frame.
    frame_error: Option<String>,
    /// Redraws since `frame_error` was set (egui lays a new panel out in its first pass and
    /// draws it in the next).
    error_draws: u32,
    /// Fault injection for the tests (`HART_FAIL_ALLOCATION_AT_FRAME`, as `hart render`).
    fail_allocation_at: Option<u32>,
    /// `--ground`, for the scenes chosen in the window too.
    ground: bool,
    normals: Normals,
    /// The frames staged ahead (`--pipeline`).
    frames: FrameLoop,
}

struct App {
    args: Args,
    run: Option<Running>,
    code: ExitCode,
    /// SIGINT or SIGTERM closes the window as its close button does.
    interrupt: Interrupt,
    stopped: Option<Signal>,
    memory_log: Option<MemoryLog>,
}

impl App {
    /// Whether a signal asked to stop; if so the event loop is told to exit.
    fn stop_if_asked(&mut self, event_loop: &ActiveEventLoop) -> bool {
        self.stopped = self.stopped.or(self.interrupt.stopped());
        if self.stopped.is_some() {
            event_loop.exit();
        }
        self.stopped.is_some()
    }
}

fn scheduler(c: &Controls) -> Scheduler {
    let p = BuildParams { parallel: true, prim_aabb: c.prim_aabb, ..BuildParams::ratio(c.kt_ki) };
    Scheduler::new(SchedulerConfig { policy: c.rebuild, params: p, heuristic_ratio: 1.2 })
}

impl Running {
    fn new(event_loop: &ActiveEventLoop, args: &Args) -> anyhow::Result<Running> {
        let attrs = Window::default_attributes()
            .with_title("hart demo")
            .with_inner_size(winit::dpi::PhysicalSize::new(args.width, args.height));
        let window = Arc::new(event_loop.create_window(attrs)?);
        let (ctx, surface) = GpuContext::for_surface(window.clone())?;
        let size = window.inner_size();
        let mut config = surface
            .get_default_config(&ctx.adapter, size.width.max(1), size.height.max(1))
            .ok_or_else(|| anyhow::anyhow!("the adapter cannot present to this window"))?;
        // A plain format if there is one: the image's bytes go to the screen unchanged.
        let caps = surface.get_capabilities(&ctx.adapter);
        if let Some(f) = caps.formats.iter().find(|f| !f.is_srgb()) {
            config.format = *f;
        }
        surface.configure(&ctx.device, &config);
        let display = Display::new(&ctx)?;
        let egui = egui::Context::default();
        let egui_state = egui_winit::State::new(egui.clone(), egui::ViewportId::ROOT, &window, None, None, None);
        let egui_renderer = egui_wgpu::Renderer::new(&ctx.device, COMPOSITE_FORMAT, Default::default());
        let scene = load_scene(&args.scene, args.ground)?;
        let controls = Controls {
            scene: args.scene.clone(),
            kt_ki: 5.0,
            prim_aabb: true,
            stack: 8,
            rebuild: args.rebuild,
            kernel: args.kernel,
            depth: args.depth,
            scale: 1.0,
        };
        let (eye, target, up, fov) = scene.camera_at(0.0);
        Ok(Running {
            tables: shade_materials(&scene),
            sched: scheduler(&controls),
            applied: controls.clone(),
            controls,
            camera: FreeCamera { eye, target, up, fov, free: false },
            scene,
            window,
            surface,
            config,
            backend: GpuBackend::new(ctx)?,
            display,
            frame: 0,
            playing: true,
            step: false,
            help: false,
            drag: None,
            cursor: (0.0, 0.0),
            egui,
            egui_state,
            egui_renderer,
            history: Vec::new(),
            last: None,
            error: None,
            frame_error: None,
            error_draws: 0,
            ground: args.ground,
            normals: args.normals,
            frames: FrameLoop::new(args.pipeline),
            fail_allocation_at: std::env::var("HART_FAIL_ALLOCATION_AT_FRAME").ok().and_then(|v| v.parse().ok()),
        })
    }

    /// Applies overlay changes: a new scene or builder setting restarts the scheduler.
    fn apply(&mut self) {
        let c = self.controls.clone();
        if c.scene != self.applied.scene {
            match load_scene(&c.scene, self.ground) {
                Ok(s) => {
                    self.tables = shade_materials(&s);
                    self.scene = s;
                    self.frame = 0;
                    self.camera.free = false;
                    self.error = None;
                }
                Err(e) => self.error = Some(e.to_string()),
            }
        }
        if c.scene != self.applied.scene
            || c.kt_ki != self.applied.kt_ki
            || c.prim_aabb != self.applied.prim_aabb
            || c.rebuild != self.applied.rebuild
        {
            self.sched = scheduler(&c);
            // Frames staged ahead belong to the old scene or topology.
            self.frames.reset(&mut self.backend);
        }
        self.applied = c;
    }

    /// Traces the current frame.
    fn render(&mut self) -> anyhow::Result<()> {
        self.apply();
        let c = &self.applied;
        let (w, h) = (
            ((self.config.width as f32 * c.scale) as u32).max(8),
            ((self.config.height as f32 * c.scale) as u32).max(8),
        );
        let settings = RenderSettings {
            width: w,
            height: h,
            depth: c.depth,
            tni: TniConfig { stack_size: c.stack, prim_aabb: c.prim_aabb, ..Default::default() },
            kernel: c.kernel,
            unit: UnitConfig::default(),
            forced: false,
            counters: true,
            offset: Default::default(),
            normals: self.normals,
            tile_rays: hart::render::MAX_TILE_RAYS,
        };
        let t0 = Instant::now();
        let cam = &self.camera;
        let free = cam.free.then(|| Pinhole::new(cam.eye, cam.target, cam.up, cam.fov, w, h));
        let src = FrameSource {
            scene: &self.scene,
            tables: &self.tables,
            width: w,
            height: h,
            period_s: Some(self.scene.duration_s),
        };
        // Playing, the next two frames are staged ahead; paused, only this one is traced.
        let f = self.frame;
        let upcoming = if self.playing { vec![f, f + 1, f + 2] } else { vec![f] };
        let fail_at = &mut self.fail_allocation_at;
        let mut hook = |stage: Stage, frame: u32, b: &mut dyn Backend| {
            if stage == Stage::Gtu && *fail_at == Some(frame) {
                *fail_at = None;
                b.fail_next_allocation();
            }
        };
        let r = self
            .frames
            .next(&mut self.backend, &mut self.sched, &src, &settings, &upcoming, free, &mut hook)
            .map_err(|e| e.error.context(format!("frame {}'s {:?} stage", e.frame, e.stage)))?;
        if !self.camera.free {
            let (eye, target, up, fov) = self.scene.camera_at(r.planned.time);
            self.camera = FreeCamera { eye, target, up, fov, free: false };
        }
        let (img, plan) = (r.image, r.planned.plan);
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        if let Some(t) = img.totals() {
            self.history.push((t.trv_per_ray(), t.ist_per_ray()));
            if self.history.len() > 120 {
                self.history.remove(0);
            }
        }
        self.last = Some((img, ms, plan.bvh_age_frames, plan.rebuild_ms));
        Ok(())
    }

    fn overlay(&mut self, ui_ctx: &egui::Context) {
        let c = &mut self.controls;
        egui::Window::new("hart").default_width(300.0).show(ui_ctx, |ui| {
            // First, where a small window still shows it.
            if let Some(e) = &self.frame_error {
                ui.colored_label(egui::Color32::RED, format!("{e}\n(paused on the last frame; Space tries again)"));
            }
            if let Some((img, ms, age, rebuild)) = &self.last {
                ui.label(format!(
                    "{:.1} FPS ({ms:.0} ms): GTU {:.1}, trace {:.1}, shade {:.1} ms",
                    1e3 / ms,
                    img.gtu.ms,
                    img.trace_ms,
                    img.shade_ms
                ));
                let t = img.totals().unwrap_or_default();
                ui.label(format!(
                    "{} rays; {:.1} TRV and {:.2} IST steps per ray",
                    img.rays(),
                    t.trv_per_ray(),
                    t.ist_per_ray()
                ));
                if let Some(k) = img.caches() {
                    ui.label(format!(
                        "hit rates: TRV L1 {:.1}%, L2 {:.1}%, IST {:.1}%",
                        100.0 * k.trv_l1.hit_rate(),
                        100.0 * k.trv_l2.hit_rate(),
                        100.0 * k.ist_l1.hit_rate()
                    ));
                }
                ui.label(format!("BVH {age} frames old; last rebuild {rebuild:.1} ms"));
            }
            // Steps per ray over the last frames.
            let (resp, painter) = ui.allocate_painter(egui::vec2(280.0, 60.0), egui::Sense::hover());
            let r = resp.rect;
            painter.rect_stroke(r, 2.0, egui::Stroke::new(1.0, egui::Color32::GRAY), egui::StrokeKind::Inside);
            let max = self.history.iter().map(|h| h.0).fold(1.0f64, f64::max);
            let pts: Vec<egui::Pos2> = self
                .history
                .iter()
                .enumerate()
                .map(|(i, h)| {
                    egui::pos2(r.left() + i as f32 / 120.0 * r.width(), r.bottom() - (h.0 / max) as f32 * r.height())
                })
                .collect();
            painter.add(egui::Shape::line(pts, egui::Stroke::new(1.5, egui::Color32::LIGHT_GREEN)));
            ui.small(format!("TRV steps per ray, last {} frames (max {max:.1})", self.history.len()));
            ui.separator();
            egui::ComboBox::from_label("scene").selected_text(c.scene.clone()).show_ui(ui, |ui| {
                for n in scene::spec::all_names() {
                    ui.selectable_value(&mut c.scene, n.to_string(), n);
                }
            });
            ui.add(egui::Slider::new(&mut c.kt_ki, 1.0..=10.0).text("KT:KI"));
            ui.checkbox(&mut c.prim_aabb, "ray-primAABB tests");
            ui.add(egui::Slider::new(&mut c.stack, 0..=16).text("short stack"));
            egui::ComboBox::from_label("rebuild").selected_text(format!("{:?}", c.rebuild)).show_ui(ui, |ui| {
                for r in [Rebuild::Async, Rebuild::Sync, Rebuild::Refit, Rebuild::Heuristic] {
                    ui.selectable_value(&mut c.rebuild, r, format!("{r:?}"));
                }
            });
            egui::ComboBox::from_label("kernel").selected_text(format!("{:?}", c.kernel)).show_ui(ui, |ui| {
                ui.selectable_value(&mut c.kernel, KernelKind::Fast, "Fast");
                ui.selectable_value(&mut c.kernel, KernelKind::Emulate, "Emulate");
            });
            ui.add(egui::Slider::new(&mut c.depth, 0..=4).text("reflection depth"));
            ui.add(egui::Slider::new(&mut c.scale, 0.25..=1.0).text("resolution scale"));
            if let Some(e) = &self.error {
                ui.colored_label(egui::Color32::RED, e);
            }
            if self.help {
                ui.separator();
                ui.label(HELP);
            } else {
                ui.small("F1: keys");
            }
        });
    }

    /// Shows the last frame (and the overlay) in the window.
    fn draw(&mut self, overlay: bool) -> anyhow::Result<()> {
        let Some((img, ..)) = &self.last else { return Ok(()) };
        let ctx = &self.backend.ctx;
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        let rgb = img.srgb8();
        let (w, h) = (img.width, img.height);
        self.display.set_frame(ctx, &mut enc, &rgb, w, h);
        if overlay {
            let raw = self.egui_state.take_egui_input(&self.window);
            let ui_ctx = self.egui.clone();
            let out = ui_ctx.run_pass(raw, |c| self.overlay(c));
            self.egui_state.handle_platform_output(&self.window, out.platform_output);
            let ppp = (w as f32 / self.config.width.max(1) as f32) * out.pixels_per_point;
            let jobs = self.egui.tessellate(out.shapes, ppp);
            let screen = egui_wgpu::ScreenDescriptor { size_in_pixels: [w, h], pixels_per_point: ppp };
            let ctx = &self.backend.ctx;
            for (id, deltas) in &out.textures_delta.set {
                for delta in deltas {
                    self.egui_renderer.update_texture(&ctx.device, &ctx.queue, *id, delta);
                }
            }
            let extra = self.egui_renderer.update_buffers(&ctx.device, &ctx.queue, &mut enc, &jobs, &screen);
            let view = self.display.composite().expect("set above").create_view(&Default::default());
            {
                let pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("egui"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations { load: wgpu::LoadOp::Load, store: wgpu::StoreOp::Store },
                    })],
                    depth_stencil_attachment: None,
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                });
                self.egui_renderer.render(&mut pass.forget_lifetime(), &jobs, &screen);
            }
            for id in &out.textures_delta.free {
                self.egui_renderer.free_texture(id);
            }
            ctx.queue.submit(extra);
        }
        let ctx = &self.backend.ctx;
        let frame = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(f) | wgpu::CurrentSurfaceTexture::Suboptimal(f) => Some(f),
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                self.surface.configure(&ctx.device, &self.config);
                None
            }
            _ => None,
        };
        if let Some(f) = &frame {
            let view = f.texture.create_view(&Default::default());
            self.display.present(ctx, &mut enc, &view, self.config.format, (self.config.width, self.config.height));
        }
        ctx.queue.submit([enc.finish()]);
        if let Some(f) = frame {
            self.window.pre_present_notify();
            ctx.queue.present(f);
        }
        Ok(())
    }

    fn key(&mut self, code: KeyCode, event_loop: &ActiveEventLoop) {
        let fly = |c: &mut FreeCamera, f, r, u| {
            c.free = true;
            c.fly(f, r, u)
        };
        match code {
            KeyCode::Escape => event_loop.exit(),
            KeyCode::Space => self.playing = !self.playing,
            KeyCode::KeyN | KeyCode::Period => self.step = true,
            KeyCode::F1 => self.help = !self.help,
            KeyCode::KeyR => self.camera.free = false,
            KeyCode::KeyW => fly(&mut self.camera, 1.0, 0.0, 0.0),
            KeyCode::KeyS => fly(&mut self.camera, -1.0, 0.0, 0.0),
            KeyCode::KeyA => fly(&mut self.camera, 0.0, -1.0, 0.0),
            KeyCode::KeyD => fly(&mut self.camera, 0.0, 1.0, 0.0),
            KeyCode::KeyQ => fly(&mut self.camera, 0.0, 0.0, -1.0),
            KeyCode::KeyE => fly(&mut self.camera, 0.0, 0.0, 1.0),
            _ => {}
        }
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.run.is_some() || self.stop_if_asked(event_loop) {
            return;
        }
        match Running::new(event_loop, &self.args) {
            Ok(r) => {
                r.window.request_redraw();
                self.run = Some(r);
            }
            Err(e) => {
                eprintln!("hart: demo: {e:#}");
                self.code = ExitCode::FAILURE;
                event_loop.exit();
            }
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        self.stop_if_asked(event_loop);
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _: WindowId, event: WindowEvent) {
        if self.stop_if_asked(event_loop) {
            return;
        }
        let Some(r) = self.run.as_mut() else { return };
        let consumed = !self.args.no_overlay && r.egui_state.on_window_event(&r.window, &event).consumed;
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(s) => {
                r.config.width = s.width.max(1);
                r.config.height = s.height.max(1);
                r.surface.configure(&r.backend.ctx.device, &r.config);
            }
            WindowEvent::KeyboardInput { event, .. } if !consumed && event.state == ElementState::Pressed => {
                if let PhysicalKey::Code(c) = event.physical_key {
                    r.key(c, event_loop);
                }
            }
            WindowEvent::MouseInput { state, button, .. } if !consumed => {
                r.drag = (state == ElementState::Pressed).then_some((button, r.cursor));
            }
            WindowEvent::CursorMoved { position, .. } => {
                let p = (position.x, position.y);
                if let Some((b, last)) = r.drag {
                    let (dx, dy) = ((p.0 - last.0) as f32, (p.1 - last.1) as f32);
                    r.camera.free = true;
                    match b {
                        MouseButton::Left => r.camera.orbit(dx, dy),
                        _ => r.camera.pan(dx, dy),
                    }
                    r.drag = Some((b, p));
                }
                r.cursor = p;
            }
            WindowEvent::MouseWheel { delta, .. } if !consumed => {
                let s = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
                };
                r.camera.free = true;
                r.camera.zoom(s);
            }
            WindowEvent::RedrawRequested => {
                // Paused on a failed frame, the window is redrawn without tracing again until the
                // user plays or steps.
                let retry = r.frame_error.is_none() || r.playing || r.step;
                match if retry { r.render() } else { Ok(()) } {
                    Ok(()) if retry => {
                        r.frame_error = None;
                        if let Some(Err(e)) = self.memory_log.as_mut().map(|l| l.frame(r.frame, &r.backend)) {
                            eprintln!("hart: demo: {e:#}");
                            self.code = ExitCode::FAILURE;
                            event_loop.exit();
                            return;
                        }
                    }
                    Ok(()) => r.error_draws += 1,
                    Err(e) => {
                        eprintln!("hart: demo: frame {}: {e:#}", r.frame);
                        self.code = ExitCode::FAILURE;
                        // Without its device, or without a frame to show, the window cannot
                        // show the error: the message above is all there is.
                        if r.backend.ctx.check_lost().is_err() || r.last.is_none() {
                            event_loop.exit();
                            return;
                        }
                        r.frame_error = Some(format!("frame {}: {e:#}", r.frame));
                        r.error_draws = 0;
                        r.playing = false;
                        r.step = false;
                    }
                }
                // An error is shown even without the overlay.
                let overlay = !self.args.no_overlay || r.frame_error.is_some();
                if let Err(e) = r.draw(overlay) {
                    eprintln!("hart: demo: {e:#}");
                    self.code = ExitCode::FAILURE;
                    event_loop.exit();
                    return;
                }
                // `--frames N` ends at the N-th frame, or at a failed one once its error is
                // drawn (the screenshot shows it; egui draws a new panel in its second pass).
                let done = self.args.frames.is_some_and(|n| match r.frame_error {
                    Some(_) => r.error_draws >= 2,
                    None => r.frame + 1 >= n,
                });
                if done {
                    if let Some(path) = &self.args.screenshot {
                        match r.display.read_composite(&r.backend.ctx) {
                            Ok((rgb, w, h)) => {
                                match output::png_rgb(&rgb, w, h).and_then(|png| output::write_atomic(path, &png)) {
                                    Ok(()) => println!("wrote {}", path.display()),
                                    Err(e) => {
                                        eprintln!("hart: {e}");
                                        self.code = ExitCode::from(2);
                                    }
                                }
                            }
                            Err(e) => {
                                eprintln!("hart: demo: {e}");
                                self.code = ExitCode::FAILURE;
                            }
                        }
                    }
                    event_loop.exit();
                    return;
                }
                if r.playing || r.step {
                    r.frame += 1;
                    r.step = false;
                }
                r.window.request_redraw();
            }
            _ => {}
        }
    }
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    if args.screenshot.is_some() && args.frames.is_none() {
        return Ok(crate::usage_error("--screenshot needs --frames N"));
    }
    if args.frames == Some(0) || args.width == 0 || args.height == 0 || args.width > 8192 || args.height > 8192 {
        return Ok(crate::usage_error("--frames must be at least 1 and the size 1..=8192"));
    }
    if let Err(e) = scene::spec::load(&args.scene) {
        return Ok(crate::usage_error(e));
    }
    let event_loop = match EventLoop::new() {
        Ok(l) => l,
        Err(e) => {
            return Ok(crate::usage_error(format!(
                "no window system ({e}); on a headless machine run under xvfb-run, or use `hart render`"
            )))
        }
    };
    let interrupt = Interrupt::install()?;
    let memory_log = match &args.memory_log {
        Some(p) => Some(MemoryLog::open(p, false)?),
        None => None,
    };
    let mut app = App { args, run: None, code: ExitCode::SUCCESS, interrupt, stopped: None, memory_log };
    event_loop.run_app(&mut app)?;
    if let Some(sig) = app.stopped {
        let frame = app.run.as_ref().map_or(0, |r| r.frame);
        let shot = if app.args.screenshot.is_some() { " before its screenshot" } else { "" };
        eprintln!("hart demo: stopped by {} at frame {frame}{shot}", sig.name());
        return Ok(sig.exit_code());
    }
    Ok(app.code)
}
