//! Statistics per ray type: the waves of one kind and bounce added up, over a frame or a run.
//! One hit rate per frame hides where the unit loses its hits (shadow and reflection rays make
//! several times the L1 accesses of primary rays, at lower hit rates), so every table that reports
//! a hit rate can break it down by ray type.

use super::{WaveKind, WaveReport};
use crate::golden::anatomy::MissAnatomy;
use crate::golden::unit::UnitReport;

/// A ray type's totals and rates; the counters' fields are `None` where the waves had none
/// (`fast` without counters, caches outside `emulate`).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct RayTypeStats {
    pub ray_type: WaveKind,
    /// 0 for primary rays and their shadow rays, b for the b-th reflection and its shadows.
    pub bounce: u32,
    pub rays: u64,
    pub trv_steps_per_ray: Option<f64>,
    pub ist_steps_per_ray: Option<f64>,
    /// TRV L1 accesses per ray (reuse hits included).
    pub l1_accesses_per_ray: Option<f64>,
    pub l1_hit_rate: Option<f64>,
    pub l2_hit_rate: Option<f64>,
    pub ist_hit_rate: Option<f64>,
    pub reuse_hits: Option<u64>,
    /// Slot-rounds a ray waited for a block from memory, and in its unit's IST queue, per ray.
    pub memory_waits_per_ray: Option<f64>,
    pub ist_stalls_per_ray: Option<f64>,
    /// The misses' classes (`golden::anatomy`), where the waves' caches classified them.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub misses: Option<MissAnatomy>,
}

impl RayTypeStats {
    /// "primary", "shadow (bounce 1)", "reflection (bounce 2)".
    pub fn label(&self) -> String {
        match (self.ray_type, self.bounce) {
            (WaveKind::Primary, _) => "primary".into(),
            (WaveKind::Shadow, b) => format!("shadow (bounce {b})"),
            (WaveKind::Reflection, b) => format!("reflection (bounce {b})"),
        }
    }
}

/// The waves grouped by kind and bounce, in the order a frame traces them: primary, shadow
/// (bounce 0), reflection (bounce 1), shadow (bounce 1), …
pub fn by_ray_type<'a>(waves: impl IntoIterator<Item = &'a WaveReport>) -> Vec<RayTypeStats> {
    let rank = |k: WaveKind| match k {
        WaveKind::Primary => 0,
        WaveKind::Reflection => 1,
        WaveKind::Shadow => 2,
    };
    type Sums = (u64, Option<(u64, u64)>, Option<UnitReport>);
    let mut groups: Vec<((u32, u32, WaveKind), Sums)> = Vec::new();
    for w in waves {
        let key = (w.bounce, rank(w.kind), w.kind);
        let i = match groups.iter().position(|g| g.0 == key) {
            Some(i) => i,
            None => {
                groups.push((key, (0, Some((0, 0)), Some(UnitReport::default()))));
                groups.len() - 1
            }
        };
        let s = &mut groups[i].1;
        s.0 += w.rays;
        // A wave without counters (or caches) leaves its type without them.
        s.1 = s.1.zip(w.stats).map(|((t, i), st)| (t + st.trv_steps, i + st.ist_steps));
        s.2 = match (s.2.take(), &w.caches) {
            (Some(mut u), Some(c)) => {
                u.add(c);
                Some(u)
            }
            _ => None,
        };
    }
    groups.sort_by_key(|g| (g.0 .0, g.0 .1));
    groups
        .into_iter()
        .map(|((bounce, _, ray_type), (rays, steps, caches))| {
            let per_ray = |x: u64| x as f64 / rays.max(1) as f64;
            RayTypeStats {
                ray_type,
                bounce,
                rays,
                trv_steps_per_ray: steps.map(|s| per_ray(s.0)),
                ist_steps_per_ray: steps.map(|s| per_ray(s.1)),
                l1_accesses_per_ray: caches.map(|c| per_ray(c.trv_l1.accesses())),
                l1_hit_rate: caches.map(|c| c.trv_l1.hit_rate()),
                l2_hit_rate: caches.map(|c| c.trv_l2.hit_rate()),
                ist_hit_rate: caches.map(|c| c.ist_l1.hit_rate()),
                reuse_hits: caches.map(|c| c.reuse_hits),
                memory_waits_per_ray: caches.map(|c| per_ray(c.memory_waits)),
                ist_stalls_per_ray: caches.map(|c| per_ray(c.ist_stalls)),
                misses: caches.map(|c| c.anatomy).filter(|a| !a.is_empty()),
            }
        })
        .collect()
}
