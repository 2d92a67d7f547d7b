//! The frame scheduler of the hybrid system (paper §2.1, Fig. 1; DESIGN §4): which topology each
//! frame is traced with. A CPU worker thread builds new topologies from snapshots of a frame's
//! geometry while frames keep being rendered; finished ones pass to the render loop through a
//! [`triple::TripleBuffer`]; every frame, the GTU refits whatever topology it gets to that
//! frame's geometry, so images are always correct and only traversal costs depend on the age.

mod scheduler;
pub mod triple;

pub use scheduler::{Builder, FramePlan, Scheduler, SchedulerConfig, Topology};

/// Frames per second of the animation (paper §4: 30).
pub const FPS: f32 = 30.0;

/// The time of frame `f`.
pub fn frame_time(f: u32) -> f32 {
    f as f32 / FPS
}

/// When a frame's topology is rebuilt.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Rebuild {
    /// Rebuild before every frame whose geometry changed, on the render thread.
    Sync,
    /// Rebuild continuously on the worker thread; each frame takes the newest finished topology.
    Async,
    /// Build once, then only refit.
    Refit,
    /// Rebuild on the worker thread when the refitted tree's SAH cost exceeds its cost at build
    /// time by the configured ratio.
    Heuristic,
}

crate::named_enum!(Rebuild { Sync => "sync", Async => "async", Refit => "refit", Heuristic => "heuristic" });
