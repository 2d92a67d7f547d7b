//! The frame interface: for frame f, the tree and records the T&I unit reads. For now the CPU
//! does all of it (build on this thread, GTU twin); the GTU issue moves the update to the GPU
//! and the rebuild to a worker thread behind this same interface.

use crate::bvh::{build, BuildParams, Bvh};
use crate::golden::gtu;
use crate::golden::shade::ShadeMaterial;
use crate::records::{PrimAabb, TriAccel};
use crate::scene::Scene;
use std::time::Instant;

/// Frames per second of the animation (paper §4: 30).
pub const FPS: f32 = 30.0;

/// When the tree's topology is rebuilt.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Rebuild {
    /// Rebuild every frame, before rendering it.
    Sync,
    /// Build once, at the first frame, and only refit afterwards.
    Refit,
    /// Rebuild on a worker thread, render with the newest finished topology (GTU issue).
    Async,
    /// Rebuild when refitting has degraded the tree (GTU issue).
    Heuristic,
}

/// One frame, ready for a backend.
pub struct PreparedFrame {
    pub index: u32,
    pub time: f32,
    pub bvh: Bvh,
    pub prims: Vec<PrimAabb>,
    pub accs: Vec<TriAccel>,
    /// Frames since the topology was built (0: built from this frame).
    pub bvh_age_frames: u32,
    pub rebuild_ms: f64,
    pub gtu_ms: f64,
}

impl PreparedFrame {
    pub fn tree(&self) -> crate::golden::Tree<'_> {
        crate::golden::Tree { nodes: &self.bvh.nodes, prims: &self.prims, tris: &self.accs }
    }
}

/// Makes the frames of a scene one after the other.
pub struct FrameSource<'s> {
    scene: &'s Scene,
    params: BuildParams,
    rebuild: Rebuild,
    /// The topology in use and the frame it was built from.
    current: Option<(Bvh, u32)>,
}

impl<'s> FrameSource<'s> {
    /// Fails for the rebuild policies that are not there yet.
    pub fn new(scene: &'s Scene, params: BuildParams, rebuild: Rebuild) -> Result<Self, String> {
        if matches!(rebuild, Rebuild::Async | Rebuild::Heuristic) {
            return Err(format!(
                "--rebuild {} needs the asynchronous builder, which is not there yet; use sync or refit",
                if rebuild == Rebuild::Async { "async" } else { "heuristic" }
            ));
        }
        Ok(FrameSource { scene, params, rebuild, current: None })
    }

    /// The time of frame `f`.
    pub fn time(f: u32) -> f32 {
        f as f32 / FPS
    }

    pub fn frame(&mut self, f: u32) -> PreparedFrame {
        let time = Self::time(f);
        let tris = self.scene.triangles_at(time);
        let t0 = Instant::now();
        let stale = self.current.is_none() || self.rebuild == Rebuild::Sync;
        if stale {
            self.current = Some((build(&tris, &self.params), f));
        }
        let rebuild_ms = if stale { t0.elapsed().as_secs_f64() * 1e3 } else { 0.0 };
        let (mut bvh, built) = self.current.clone().expect("a topology was built above");
        let t1 = Instant::now();
        let (prims, accs) = gtu::update(&mut bvh, &tris);
        let gtu_ms = t1.elapsed().as_secs_f64() * 1e3;
        PreparedFrame { index: f, time, bvh, prims, accs, bvh_age_frames: f - built, rebuild_ms, gtu_ms }
    }
}

/// The scene's materials as the shader reads them, and each triangle's material.
pub fn shade_materials(scene: &Scene) -> (Vec<ShadeMaterial>, Vec<u32>) {
    let mats = scene
        .materials
        .iter()
        .map(|(_, m)| ShadeMaterial { base: m.base_color, reflectivity: m.reflectivity })
        .collect();
    (mats, scene.triangle_materials())
}
