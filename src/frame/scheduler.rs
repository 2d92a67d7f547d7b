//! The rebuild policies and the builder thread.

use super::triple::TripleBuffer;
use super::Rebuild;
use crate::bvh::{build, refit, BuildParams, Bvh, TreeReport};
use crate::golden::gtu;
use crate::scene::KeySample;
use glam::Vec3;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{channel, Sender};
use std::sync::Arc;
use web_time::Instant;

/// Builds a topology from a frame's triangles (scene order). Tests swap in slow or failing ones.
pub type Builder = Arc<dyn Fn(&[[Vec3; 3]]) -> Result<Bvh, String> + Send + Sync>;

/// A built topology. The bounds in `bvh` are those of the frame it was built from.
#[derive(Clone, Debug)]
pub struct Topology {
    pub bvh: Arc<Bvh>,
    /// Unique per build in the process: the GTU uploads a topology whose id it has not seen.
    pub id: u64,
    /// The frame whose snapshot it was built from.
    pub built_from: u32,
    pub build_ms: f64,
    /// Its SAH cost on the geometry it was built from (the heuristic's reference).
    pub sah: f64,
    /// The key samples of that geometry: equal samples mean equal geometry.
    signature: Vec<KeySample>,
}

impl Topology {
    fn new(bvh: Bvh, id: u64, built_from: u32, build_ms: f64, signature: Vec<KeySample>, p: &BuildParams) -> Self {
        let sah = TreeReport::of(&bvh, p).sah_cost;
        Topology { bvh: Arc::new(bvh), id, built_from, build_ms, sah, signature }
    }
}

#[derive(Clone, Debug)]
pub struct SchedulerConfig {
    pub policy: Rebuild,
    pub params: BuildParams,
    /// `heuristic`: rebuild when the refitted SAH cost exceeds the build-time cost by this.
    pub heuristic_ratio: f64,
}

/// What the scheduler decided for one frame.
#[derive(Clone, Debug)]
pub struct FramePlan {
    pub topology: Topology,
    pub bvh_age_frames: u32,
    /// Build time of a topology that arrived this frame (on the worker, or here under `sync`).
    pub rebuild_ms: f64,
    /// A new topology arrived this frame.
    pub rebuilt: bool,
    /// A build was started on the worker this frame.
    pub scheduled: bool,
    /// `heuristic`: the refitted tree's SAH cost over its build-time cost.
    pub sah_ratio: Option<f64>,
    /// Things the user should know (a failed builder, a forced synchronous rebuild).
    pub messages: Vec<String>,
}

struct Job {
    frame: u32,
    id: u64,
    tris: Arc<Vec<[Vec3; 3]>>,
    signature: Vec<KeySample>,
}

struct Worker {
    jobs: Sender<Job>,
    done: Arc<TripleBuffer<Result<Topology, String>>>,
    _thread: std::thread::JoinHandle<()>,
}

pub struct Scheduler {
    cfg: SchedulerConfig,
    builder: Builder,
    current: Option<Topology>,
    worker: Option<Worker>,
    /// The frame and id of the build on the worker.
    in_flight: Option<(u32, u64)>,
    /// The builder failed: no more rebuilds, refit only.
    failed: bool,
}

/// Topology ids, unique across schedulers (a GPU backend outlives them).
static NEXT_ID: AtomicU64 = AtomicU64::new(1);

fn next_id() -> u64 {
    NEXT_ID.fetch_add(1, Ordering::Relaxed)
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

/// Runs the builder, turning a panic into an error.
fn run_builder(b: &Builder, tris: &[[Vec3; 3]]) -> Result<(Bvh, f64), String> {
    let t0 = Instant::now();
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| b(tris))) {
        Ok(Ok(bvh)) => Ok((bvh, t0.elapsed().as_secs_f64() * 1e3)),
        Ok(Err(e)) => Err(e),
        Err(p) => Err(format!("the builder panicked: {}", panic_message(p.as_ref()))),
    }
}

impl Scheduler {
    /// The binned-SAH builder of `bvh::build`.
    pub fn new(cfg: SchedulerConfig) -> Scheduler {
        let p = cfg.params;
        Self::with_builder(cfg, Arc::new(move |tris: &[[Vec3; 3]]| Ok(build(tris, &p))))
    }

    pub fn with_builder(cfg: SchedulerConfig, builder: Builder) -> Scheduler {
        Scheduler { cfg, builder, current: None, worker: None, in_flight: None, failed: false }
    }

    fn topology(&mut self, bvh: Bvh, frame: u32, build_ms: f64, signature: Vec<KeySample>) -> Topology {
        Topology::new(bvh, next_id(), frame, build_ms, signature, &self.cfg.params)
    }

    fn worker(&mut self) -> &Worker {
        if self.worker.is_none() {
            let (tx, rx) = channel::<Job>();
            let done: Arc<TripleBuffer<Result<Topology, String>>> = Arc::default();
            let (out, b, params) = (done.clone(), self.builder.clone(), self.cfg.params);
            let thread = std::thread::Builder::new()
                .name("hart-builder".into())
                .spawn(move || {
                    for job in rx {
                        let r = run_builder(&b, &job.tris)
                            .map(|(bvh, ms)| Topology::new(bvh, job.id, job.frame, ms, job.signature, &params));
                        out.publish(r);
                    }
                })
                .expect("spawn the builder thread");
            self.worker = Some(Worker { jobs: tx, done, _thread: thread });
        }
        self.worker.as_ref().expect("made above")
    }

    /// Decides frame `f`'s topology. `tris` is its geometry (scene order), `signature` the key
    /// samples of its meshes.
    pub fn frame(&mut self, f: u32, tris: &[[Vec3; 3]], signature: &[KeySample]) -> FramePlan {
        let mut plan_msgs = Vec::new();
        let (mut rebuilt, mut scheduled, mut rebuild_ms, mut sah_ratio) = (false, false, 0.0, None);
        let count_changed = self.current.as_ref().is_some_and(|c| c.bvh.perm.len() != tris.len());
        if count_changed {
            plan_msgs.push(format!(
                "frame {f}: the triangle count changed from {} to {}: synchronous rebuild",
                self.current.as_ref().map_or(0, |c| c.bvh.perm.len()),
                tris.len()
            ));
        }
        let geometry_changed = |c: &Topology| c.signature != signature;
        let sync_needed = self.current.is_none()
            || count_changed
            || (self.cfg.policy == Rebuild::Sync && self.current.as_ref().is_some_and(geometry_changed));
        if sync_needed {
            match run_builder(&self.builder, tris) {
                Ok((bvh, ms)) => {
                    let t = self.topology(bvh, f, ms, signature.to_vec());
                    self.current = Some(t);
                    rebuilt = true;
                    rebuild_ms = ms;
                }
                Err(e) if self.current.is_some() && !count_changed => {
                    plan_msgs.push(format!("frame {f}: {e}; going on with refit"));
                    self.failed = true;
                }
                Err(e) => {
                    // Nothing to refit: the only way on is the median split of the fallback builder.
                    plan_msgs.push(format!("frame {f}: {e}; building with the default builder"));
                    let p = BuildParams { parallel: true, ..self.cfg.params };
                    let t0 = Instant::now();
                    let bvh = build(tris, &p);
                    let ms = t0.elapsed().as_secs_f64() * 1e3;
                    let t = self.topology(bvh, f, ms, signature.to_vec());
                    self.current = Some(t);
                    rebuilt = true;
                    rebuild_ms = ms;
                }
            }
            // A build still running on the worker is for the old triangle count or superseded.
            if count_changed {
                self.in_flight = None;
                self.worker = None;
            }
        }
        if matches!(self.cfg.policy, Rebuild::Async | Rebuild::Heuristic) && !self.failed {
            if let Some(r) = self.worker.as_ref().and_then(|w| w.done.take()) {
                self.in_flight = None;
                match r {
                    Ok(t) if t.bvh.perm.len() == tris.len() => {
                        rebuild_ms = t.build_ms;
                        self.current = Some(t);
                        rebuilt = true;
                    }
                    Ok(_) => {}
                    Err(e) => {
                        plan_msgs.push(format!("frame {f}: the builder thread failed: {e}; going on with refit"));
                        self.failed = true;
                    }
                }
            }
            let cur = self.current.as_ref().expect("built above");
            let changed = geometry_changed(cur);
            let want = match self.cfg.policy {
                Rebuild::Heuristic if changed => {
                    let mut b = (*cur.bvh).clone();
                    let (prims, _) = gtu::geometry(tris, &b.perm);
                    refit(&mut b, &prims);
                    let ratio = TreeReport::of(&b, &self.cfg.params).sah_cost / cur.sah.max(f64::MIN_POSITIVE);
                    sah_ratio = Some(ratio);
                    ratio > self.cfg.heuristic_ratio
                }
                _ => changed,
            };
            if want && !self.failed && self.in_flight.is_none() {
                let id = next_id();
                let job = Job { frame: f, id, tris: Arc::new(tris.to_vec()), signature: signature.to_vec() };
                if self.worker().jobs.send(job).is_ok() {
                    self.in_flight = Some((f, id));
                    scheduled = true;
                } else {
                    plan_msgs.push(format!("frame {f}: the builder thread is gone; going on with refit"));
                    self.failed = true;
                }
            }
        }
        let topology = self.current.clone().expect("built above");
        FramePlan {
            bvh_age_frames: f.saturating_sub(topology.built_from),
            topology,
            rebuild_ms,
            rebuilt,
            scheduled,
            sah_ratio,
            messages: plan_msgs,
        }
    }
}
