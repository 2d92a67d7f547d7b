//! `cloth`: a square sheet falls onto a sphere, drapes over it and keeps waving in a breeze —
//! the high frame-to-frame coherence of the paper's UNC cloth simulation (92K triangles).
//!
//! The drape is analytic, not simulated: a sheet point at arc length `s` from the centre wraps
//! the sphere up to a polar angle `theta_max` and then continues down the tangent, with folds
//! that grow with the distance from the contact edge. Key frames blend from the flat sheet to
//! the drape with an ease curve and add travelling waves.

use super::{shapes, Ctx};
use crate::scene::{Mesh, SceneError};
use glam::Vec3;
use std::f32::consts::PI;

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Params {
    /// Quads per side of the sheet: 2·grid² triangles.
    pub grid: u32,
    /// Side length of the sheet.
    pub size: f32,
    pub sphere_radius: f32,
    pub sphere_segments: u32,
    pub sphere_rings: u32,
    /// Height of the flat sheet at t = 0 above the sphere's centre.
    pub drop_height: f32,
    /// Fraction of the animation the fall takes.
    pub fall_fraction: f32,
    /// Number of folds around the sphere.
    pub folds: f32,
    pub fold_depth: f32,
    pub wave_amplitude: f32,
    /// Waves only where the sheet hangs free once it has landed: the part resting on the sphere
    /// lies still instead of passing into it (the waves are larger than the 1% gap it rests at).
    pub calm_contact: bool,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            grid: 204,
            size: 3.2,
            sphere_radius: 0.6,
            sphere_segments: 64,
            sphere_rings: 72,
            drop_height: 1.4,
            fall_fraction: 0.6,
            folds: 7.0,
            fold_depth: 0.12,
            wave_amplitude: 0.03,
            calm_contact: false,
        }
    }
}

pub fn generate(ctx: &Ctx) -> Result<Vec<Mesh>, SceneError> {
    let p: Params = ctx.params()?;
    if p.grid < 1 || p.sphere_segments < 3 || p.sphere_rings < 2 || !(p.sphere_radius > 0.0) {
        return Err(ctx.err("cloth: grid ≥ 1, sphere_segments ≥ 3, sphere_rings ≥ 2, sphere_radius > 0".into()));
    }
    let (g, s, r) = (p.grid as u64, p.sphere_segments as u64, p.sphere_rings as u64);
    ctx.check_size(2 * g * g + 2 * s * r, "2·grid² + 2·sphere_segments·sphere_rings")?;
    let times = ctx.times();
    let duration = ctx.spec.duration_s;
    let r = p.sphere_radius * 1.01; // the sheet rests just off the surface
    let theta_max = 0.42 * PI;
    let mut rng = crate::scene::rng::Rng::new(ctx.spec.seed);
    let phase: [f32; 3] = [rng.range(0.0, 6.3), rng.range(0.0, 6.3), rng.range(0.0, 6.3)];

    let half = 0.5 * p.size;
    let (idx, flat) = shapes::grid(p.grid, p.grid, |u, v| Vec3::new((u - 0.5) * p.size, 0.0, (v - 0.5) * p.size));
    let frames: Vec<Vec<Vec3>> = times
        .iter()
        .map(|&t| {
            let fall = (t / (p.fall_fraction * duration)).clamp(0.0, 1.0);
            let ease = fall * fall * (3.0 - 2.0 * fall);
            flat.iter()
                .map(|q| {
                    let (x, z) = (q.x, q.z);
                    let s = (x * x + z * z).sqrt();
                    let phi = z.atan2(x);
                    let dir = Vec3::new(phi.cos(), 0.0, phi.sin());
                    // How free the point hangs: 0 on the sphere, 1 a half sheet below its edge.
                    let mut free = 0.0;
                    let draped = if s / r <= theta_max {
                        let th = s / r;
                        dir * (r * th.sin()) + Vec3::Y * (r * th.cos())
                    } else {
                        let base = dir * (r * theta_max.sin()) + Vec3::Y * (r * theta_max.cos());
                        let tangent = dir * theta_max.cos() - Vec3::Y * theta_max.sin();
                        let hang = s - r * theta_max;
                        free = (hang / half).min(1.0);
                        let fold = p.fold_depth * free * (p.folds * phi + phase[0]).sin();
                        base + tangent * hang + dir * fold
                    };
                    let lifted = Vec3::new(x, p.drop_height, z);
                    let calm = if p.calm_contact { 1.0 - ease + ease * free } else { 1.0 };
                    let wave = calm
                        * p.wave_amplitude
                        * ((2.0 * x + 3.1 * t + phase[1]).sin() + (2.7 * z - 2.3 * t + phase[2]).sin());
                    lifted + (draped - lifted) * ease + Vec3::Y * wave
                })
                .collect()
        })
        .collect();

    let sphere = shapes::uv_sphere(p.sphere_segments, p.sphere_rings, |_, _| p.sphere_radius);
    Ok(vec![
        Mesh {
            name: "sheet".into(),
            indices: idx,
            key_frames: frames,
            times,
            material: ctx.material("sheet")?,
            is_static: false,
            skin: None,
            normals: Vec::new(),
        },
        Mesh::new_static("sphere", sphere.0, sphere.1, ctx.material("sphere")?),
    ])
}
