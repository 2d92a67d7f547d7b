//! The frame loop of `hart render`, `hart demo` and `hart bench` (paper §3.2, Fig. 1). With the
//! pipeline on, each turn runs three frames' stages, each in its own device tree slot
//! (`gpu::slots`): the GTU of frame f + 1 is submitted first, without waiting; then the CPU
//! plans frame f + 2 (the scheduler, its geometry snapshot) and uploads its topology; then frame
//! f is traced and shaded, and its image returned. Images therefore come back one turn after
//! their GTU was submitted, and a frame's tree is two turns old when it is traced, as §5
//! counts it ("the tree data stored in the first and second buffers are two and one frame
//! old"). With the pipeline off, each frame's stages run one after the other in one slot.
//!
//! A failure in a stage run ahead (frame f + 1's GTU, frame f + 2's upload) is kept and
//! reported when that frame's turn comes, after frame f is finished, so the frames before a
//! fault are always written.

use super::{Backend, FrameImage, FrameInput, RenderSettings};
use crate::frame::{frame_time, FramePlan, Scheduler};
use crate::golden::raygen::Pinhole;
use crate::golden::shade::ShadeMaterial;
use crate::scene::Scene;
use glam::Vec3;
use std::collections::VecDeque;

/// A frame's stage in its tree slot (paper Fig. 1): the upload of a new topology, the GTU, the
/// T&I unit's tracing and the shading after it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Stage {
    Upload = 1,
    Gtu = 2,
    Tni = 3,
}

/// What the loop needs to make a frame's input.
pub struct FrameSource<'a> {
    pub scene: &'a Scene,
    pub tables: &'a (Vec<ShadeMaterial>, Vec<u32>),
    pub width: u32,
    pub height: u32,
    /// The animation loops with this period (the demo), or runs on (`None`).
    pub period_s: Option<f32>,
}

impl FrameSource<'_> {
    fn time(&self, frame: u32) -> f32 {
        let t = frame_time(frame);
        self.period_s.map_or(t, |p| t % p.max(1e-3))
    }
}

/// A frame the loop has planned: its geometry, its topology and how far its stages got.
pub struct Planned {
    pub frame: u32,
    pub time: f32,
    pub tris: Vec<[Vec3; 3]>,
    pub plan: FramePlan,
    /// The backend's sequence number once uploaded.
    seq: Option<u64>,
    gtu: bool,
    /// The turns (loop turns and their frames) in which its upload and GTU ran.
    upload_turn: (u64, u32),
    gtu_turn: (u64, u32),
}

impl Planned {
    /// The frame's input as the backend reads it, seen by `cam` or the scene's camera.
    pub fn input<'a>(&'a self, src: &FrameSource<'a>, cam: Option<Pinhole>) -> FrameInput<'a> {
        let mut i =
            FrameInput::new(src.scene, self.time, &self.tris, &self.plan.topology, src.tables, src.width, src.height);
        if let Some(c) = cam {
            i.cam = c;
        }
        i
    }
}

/// Where a frame's tree lived and when its stages ran (the `--stats` file's `tree_slot`).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SlotUse {
    /// The device tree slot (0..3 pipelined, 0 otherwise).
    pub slot: u32,
    /// The frame's sequence number, the stamp its stages wrote into the slot.
    pub generation: u64,
    /// The frame whose T&I stage ran in the turn of this frame's upload, and of its GTU.
    pub upload_in_turn_of: u32,
    pub gtu_in_turn_of: u32,
    /// Turns from the frame's upload to its tracing: 2 pipelined (§5), 0 sequential.
    pub tree_age_frames: u32,
}

/// A finished frame.
pub struct Rendered {
    pub planned: Planned,
    pub image: FrameImage,
    /// `None` on a backend without device slots.
    pub slot: Option<SlotUse>,
}

/// A stage that failed, and the frame it belonged to.
#[derive(Debug)]
pub struct LoopError {
    pub frame: u32,
    pub stage: Stage,
    pub error: anyhow::Error,
}

/// Called before a frame's stage (fault injection): `Stage::Tni` at the start of the frame's
/// turn, `Stage::Gtu` before its GTU.
pub type StageHook<'h> = dyn FnMut(Stage, u32, &mut dyn Backend) + 'h;

pub struct FrameLoop {
    pipeline: bool,
    ahead: VecDeque<Planned>,
    deferred: Option<LoopError>,
    turn: u64,
}

impl FrameLoop {
    pub fn new(pipeline: bool) -> FrameLoop {
        FrameLoop { pipeline, ahead: VecDeque::new(), deferred: None, turn: 0 }
    }

    pub fn pipelined(&self) -> bool {
        self.pipeline
    }

    /// Drops every frame planned ahead (a scene or setting changed), freeing their slots.
    pub fn reset(&mut self, backend: &mut dyn Backend) {
        self.drop_from(0, backend);
        self.deferred = None;
    }

    /// Drops the frames planned ahead from `ahead[k]` on, freeing the slots of those uploaded.
    fn drop_from(&mut self, k: usize, backend: &mut dyn Backend) {
        for p in self.ahead.drain(k.min(self.ahead.len())..) {
            if let Some(seq) = p.seq {
                backend.drop_frame(seq);
            }
        }
    }

    /// Renders `frames[0]`; `frames` are the frames to come, in order (pipelined, the next two
    /// are staged ahead). Frames planned ahead that `frames` no longer names are dropped.
    #[allow(clippy::too_many_arguments)]
    pub fn next(
        &mut self,
        backend: &mut dyn Backend,
        sched: &mut Scheduler,
        src: &FrameSource,
        s: &RenderSettings,
        frames: &[u32],
        cam: Option<Pinhole>,
        hook: &mut StageHook,
    ) -> Result<Rendered, LoopError> {
        let f = *frames.first().expect("a frame to render");
        let keep = self.ahead.iter().zip(frames).take_while(|(p, &g)| p.frame == g).count();
        self.drop_from(keep, backend);
        if let Some(e) = self.deferred.take() {
            if e.frame == f {
                return Err(e);
            }
        }
        backend.set_pipeline(self.pipeline);
        let turn = (self.turn, f);
        self.turn += 1;
        hook(Stage::Tni, f, backend);
        // The frame itself: planned, uploaded and through its GTU (on the first turn, after a
        // reset, or always without the pipeline).
        let fail = |stage, frame| move |error| LoopError { frame, stage, error };
        if self.ahead.is_empty() {
            self.ahead.push_back(self.plan(sched, src, f, turn));
        }
        if let Err((st, e)) = self.stage_to(0, Stage::Gtu, backend, src, s, cam, turn, hook) {
            // A retry plans the frame again.
            self.reset(backend);
            return Err(fail(st, f)(e));
        }
        if self.pipeline {
            // Ahead: frame f + 1's GTU, then frame f + 2's plan and upload; a failure waits for
            // its frame's turn.
            for (k, &frame) in frames.iter().enumerate().take(3).skip(1) {
                if self.ahead.len() == k {
                    let p = self.plan(sched, src, frame, turn);
                    self.ahead.push_back(p);
                }
                let upto = if k == 1 { Stage::Gtu } else { Stage::Upload };
                if let Err((st, e)) = self.stage_to(k, upto, backend, src, s, cam, turn, hook) {
                    self.drop_from(k, backend);
                    self.deferred = Some(LoopError { frame, stage: st, error: e });
                    break;
                }
            }
        }
        let p = self.ahead.pop_front().expect("staged above");
        let seq = p.seq.expect("uploaded");
        let image = match backend.tni(seq, &p.input(src, cam), s) {
            Ok(i) => i,
            Err(e) => {
                backend.drop_frame(seq);
                self.reset(backend);
                return Err(fail(Stage::Tni, f)(e));
            }
        };
        let slot = image.slot.map(|slot| SlotUse {
            slot,
            generation: seq,
            upload_in_turn_of: p.upload_turn.1,
            gtu_in_turn_of: p.gtu_turn.1,
            tree_age_frames: (turn.0 - p.upload_turn.0) as u32,
        });
        Ok(Rendered { planned: p, image, slot })
    }

    fn plan(&self, sched: &mut Scheduler, src: &FrameSource, frame: u32, turn: (u64, u32)) -> Planned {
        let time = src.time(frame);
        let tris = src.scene.triangles_at(time);
        let plan = sched.frame(frame, &tris, &src.scene.signature(time));
        Planned { frame, time, tris, plan, seq: None, gtu: false, upload_turn: turn, gtu_turn: turn }
    }

    /// Brings `ahead[k]` through its stages up to `upto` (upload, or upload and GTU).
    #[allow(clippy::too_many_arguments)]
    fn stage_to(
        &mut self,
        k: usize,
        upto: Stage,
        backend: &mut dyn Backend,
        src: &FrameSource,
        s: &RenderSettings,
        cam: Option<Pinhole>,
        turn: (u64, u32),
        hook: &mut StageHook,
    ) -> Result<(), (Stage, anyhow::Error)> {
        let p = &mut self.ahead[k];
        if p.seq.is_none() {
            p.seq = Some(backend.upload(&p.input(src, cam), s).map_err(|e| (Stage::Upload, e))?);
            p.upload_turn = turn;
        }
        if upto == Stage::Gtu && !p.gtu {
            hook(Stage::Gtu, p.frame, backend);
            let seq = p.seq.expect("uploaded above");
            backend.gtu(seq, &p.input(src, cam), s).map_err(|e| (Stage::Gtu, e))?;
            p.gtu = true;
            p.gtu_turn = turn;
        }
        Ok(())
    }
}
