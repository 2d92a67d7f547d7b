//! A Whitted frame as a wavefront on the golden model (DESIGN §1): primary rays → T&I → for each
//! hit a shadow ray and a reflection ray → T&I → … up to depth D, each wave one ray type. This
//! gives the per-type ray counts and steps of Table 1; the renderer's shading builds on it.

use super::ray::{Hit, Ray, RayKind};
use super::raygen::{reflection_ray, shadow_ray, surface, Offset, Pinhole};
use super::tni::{trace, RayStats, TniConfig, Tree};
use glam::Vec3;
use rayon::prelude::*;

/// Which hits spawn reflection rays.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Reflect<'a> {
    /// Every hit, as in the paper's experiments ("forced specular reflection").
    Forced,
    /// Only hits on materials with reflectivity > 0 (per scene-order triangle).
    Reflective(&'a [bool]),
}

/// Totals for one ray type.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct WaveStats {
    pub rays: u64,
    pub hits: u64,
    pub trv_steps: u64,
    pub ist_steps: u64,
    pub restarts: u64,
    /// Inner-node visits and ray-primAABB tests, the two kinds of TRV step.
    pub node_visits: u64,
    pub prim_tests: u64,
}

impl WaveStats {
    pub fn add(&mut self, s: &RayStats, hit: bool) {
        self.rays += 1;
        self.hits += hit as u64;
        self.trv_steps += s.trv_steps as u64;
        self.ist_steps += s.ist_steps as u64;
        self.restarts += s.restarts as u64;
        self.node_visits += s.node_fetches as u64;
        self.prim_tests += s.prim_fetches as u64;
    }

    pub fn merge(&mut self, o: &WaveStats) {
        self.rays += o.rays;
        self.hits += o.hits;
        self.trv_steps += o.trv_steps;
        self.ist_steps += o.ist_steps;
        self.restarts += o.restarts;
        self.node_visits += o.node_visits;
        self.prim_tests += o.prim_tests;
    }

    pub fn trv_per_ray(&self) -> f64 {
        self.trv_steps as f64 / self.rays.max(1) as f64
    }

    pub fn ist_per_ray(&self) -> f64 {
        self.ist_steps as f64 / self.rays.max(1) as f64
    }
}

/// Per-type totals of one frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct FrameStats {
    pub primary: WaveStats,
    pub shadow: WaveStats,
    pub reflection: WaveStats,
}

impl FrameStats {
    pub fn total(&self) -> WaveStats {
        let mut t = self.primary;
        t.merge(&self.shadow);
        t.merge(&self.reflection);
        t
    }
}

/// Traces a wave of rays of one kind on all threads.
pub fn trace_wave(rays: &[Ray], kind: RayKind, tree: &Tree, cfg: &TniConfig) -> Vec<(Option<Hit>, RayStats)> {
    rays.par_iter().map(|r| trace(*r, kind, tree, cfg, &mut ())).collect()
}

/// One frame: primary rays, then `depth` bounces; shadow rays from every hit when there is a
/// light.
pub fn frame(
    tree: &Tree,
    cfg: &TniConfig,
    cam: &Pinhole,
    light: Option<Vec3>,
    depth: u32,
    reflect: Reflect,
) -> FrameStats {
    let mut stats = FrameStats::default();
    let mut rays = cam.rays();
    for bounce in 0..=depth {
        let res = trace_wave(&rays, RayKind::Closest, tree, cfg);
        let wave = if bounce == 0 { &mut stats.primary } else { &mut stats.reflection };
        for (h, s) in &res {
            wave.add(s, h.is_some());
        }
        let hits: Vec<(Vec3, Vec3, Vec3, u32)> = rays
            .iter()
            .zip(&res)
            .filter_map(|(r, (h, _))| {
                h.map(|h| {
                    let (p, n) = surface(r, &h, tree);
                    (p, n, r.d(), h.id)
                })
            })
            .collect();
        if let Some(l) = light {
            let shadow: Vec<Ray> =
                hits.iter().filter_map(|&(p, n, _, _)| shadow_ray(p, n, l, Offset::Robust)).collect();
            for (h, s) in &trace_wave(&shadow, RayKind::Shadow, tree, cfg) {
                stats.shadow.add(s, h.is_some());
            }
        }
        if bounce == depth {
            break;
        }
        rays = hits
            .iter()
            .filter(|&&(_, _, _, id)| match reflect {
                Reflect::Forced => true,
                Reflect::Reflective(m) => m[id as usize],
            })
            .map(|&(p, n, d, _)| reflection_ray(p, n, d, Offset::Robust))
            .collect();
        if rays.is_empty() {
            break;
        }
    }
    stats
}

/// The shadow rays (when there is a light) and forced reflection rays of the closest hits
/// `hits` of `rays`, in ray order.
pub fn secondary(
    rays: &[Ray],
    hits: &[(Option<Hit>, RayStats)],
    tree: &Tree,
    light: Option<Vec3>,
) -> (Vec<Ray>, Vec<Ray>) {
    let (mut shadow, mut refl) = (Vec::new(), Vec::new());
    for (r, (h, _)) in rays.iter().zip(hits) {
        let Some(h) = h else { continue };
        let (p, n) = surface(r, h, tree);
        if let Some(l) = light {
            shadow.extend(shadow_ray(p, n, l, Offset::Robust));
        }
        refl.push(reflection_ray(p, n, r.d(), Offset::Robust));
    }
    (shadow, refl)
}
