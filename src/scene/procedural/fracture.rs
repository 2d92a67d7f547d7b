//! `fracture`: a bumpy creature on a mirror floor is struck by a ball and breaks into rigid
//! fragments that fly apart and tumble — the low frame-to-frame coherence of the paper's
//! Exploding Dragon (252K) and Lion (1.6M): triangles spread through an expanding volume.
//!
//! Fragments are the Voronoi cells of seeded sites on the surface; vertices on a cell border are
//! duplicated so that every fragment moves rigidly with its own velocity and spin.

use super::{shapes, Ctx};
use crate::scene::{rng::Rng, Mesh, SceneError};
use glam::{Quat, Vec3};
use rayon::prelude::*;

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Params {
    pub body_segments: u32,
    pub body_rings: u32,
    /// Half-extents of the creature.
    pub body_scale: [f32; 3],
    pub bumpiness: f32,
    pub bump_octaves: u32,
    pub fragments: u32,
    pub projectile_segments: u32,
    pub projectile_rings: u32,
    pub projectile_radius: f32,
    /// Fraction of the animation at which the ball strikes.
    pub impact_fraction: f32,
    /// Fragment speed (units per second) and spin (radians per second).
    pub speed: f32,
    pub spin: f32,
    pub floor_size: f32,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            body_segments: 400,
            body_rings: 301,
            body_scale: [1.6, 0.9, 0.7],
            bumpiness: 0.12,
            bump_octaves: 6,
            fragments: 96,
            projectile_segments: 96,
            projectile_rings: 64,
            projectile_radius: 0.3,
            impact_fraction: 0.25,
            speed: 1.6,
            spin: 4.0,
            floor_size: 24.0,
        }
    }
}

/// The parameters' bounds: a mesh to fracture and at most one fragment per triangle.
fn check(ctx: &Ctx, p: &Params) -> Result<(), SceneError> {
    if p.body_segments < 3
        || p.body_rings < 2
        || p.fragments == 0
        || p.projectile_segments < 3
        || p.projectile_rings < 2
    {
        return Err(ctx.err("fracture: segments ≥ 3, rings ≥ 2 and fragments ≥ 1".into()));
    }
    let body = 2 * p.body_segments as u64 * p.body_rings as u64;
    let ball = 2 * p.projectile_segments as u64 * p.projectile_rings as u64;
    ctx.check_size(body + ball + 2, "2·body_segments·body_rings + 2·projectile_segments·projectile_rings")?;
    // Each fragment is a cell of the body's triangles; each octave a pass over its vertices.
    if p.fragments as u64 > body || p.bump_octaves > 16 {
        return Err(ctx.err(format!(
            "fracture: fragments ({}) must not exceed the body's {body} triangles, bump_octaves ({}) 16",
            p.fragments, p.bump_octaves
        )));
    }
    Ok(())
}

/// Each fragment's centre: the mean of its vertices (`vert_cell[i]` is vertex i's fragment).
fn centres(verts: &[Vec3], vert_cell: &[u32], fragments: usize) -> Vec<Vec3> {
    let mut sums = vec![(Vec3::ZERO, 0u32); fragments];
    for (v, &f) in verts.iter().zip(vert_cell) {
        sums[f as usize].0 += *v;
        sums[f as usize].1 += 1;
    }
    sums.into_iter().map(|(sum, n)| sum / n.max(1) as f32).collect()
}

/// The index of the site nearest `c` (the first of equals): its Voronoi cell.
fn nearest(c: Vec3, sites: &[Vec3]) -> u32 {
    let mut best = (f32::INFINITY, 0u32);
    for (s, site) in sites.iter().enumerate() {
        let d = c.distance_squared(*site);
        if d < best.0 {
            best = (d, s as u32);
        }
    }
    best.1
}

pub fn generate(ctx: &Ctx) -> Result<Vec<Mesh>, SceneError> {
    let p: Params = ctx.params()?;
    check(ctx, &p)?;
    let mut rng = Rng::new(ctx.spec.seed);
    let scale = Vec3::from(p.body_scale);
    let centre = Vec3::new(0.0, scale.y * 1.05, 0.0);
    let bump = shapes::bumps(rng.next_u64(), p.bump_octaves);
    let (idx, rest) = shapes::uv_sphere(p.body_segments, p.body_rings, |t, f| 1.0 + p.bumpiness * bump(t, f));
    let rest: Vec<Vec3> = rest.into_iter().map(|v| v * scale + centre).collect();

    // Voronoi cells of sites on the surface (centroids of seeded random triangles).
    let centroid = |t: &[u32; 3]| (rest[t[0] as usize] + rest[t[1] as usize] + rest[t[2] as usize]) / 3.0;
    let sites: Vec<Vec3> =
        (0..p.fragments).map(|_| centroid(&idx[(rng.next_u64() % idx.len() as u64) as usize])).collect();
    let cell: Vec<u32> = idx.par_iter().map(|t| nearest(centroid(t), &sites)).collect();

    // Rebuild the mesh fragment by fragment, duplicating border vertices.
    let mut order: Vec<u32> = (0..idx.len() as u32).collect();
    order.sort_by_key(|&t| (cell[t as usize], t));
    let mut stamp = vec![u32::MAX; rest.len()];
    let mut remap = vec![0u32; rest.len()];
    let mut verts: Vec<Vec3> = Vec::with_capacity(rest.len() * 11 / 10);
    let mut vert_cell: Vec<u32> = Vec::with_capacity(rest.len() * 11 / 10);
    let mut tris: Vec<[u32; 3]> = Vec::with_capacity(idx.len());
    for &t in &order {
        let f = cell[t as usize];
        let tri = idx[t as usize].map(|v| {
            let v = v as usize;
            if stamp[v] != f {
                stamp[v] = f;
                remap[v] = verts.len() as u32;
                verts.push(rest[v]);
                vert_cell.push(f);
            }
            remap[v]
        });
        tris.push(tri);
    }

    // Per-fragment rigid motion after the impact.
    let impact = centre - Vec3::X * scale.x;
    let duration = ctx.spec.duration_s;
    let t_hit = p.impact_fraction * duration;
    let motion: Vec<(Vec3, Vec3, Vec3, f32)> = centres(&verts, &vert_cell, sites.len())
        .into_iter()
        .map(|c| {
            let away = (c - impact).normalize_or_zero();
            let v = (away * rng.range(0.6, 1.4) + rng.in_unit_ball() * 0.35 + Vec3::Y * 0.4) * p.speed;
            (c, v, rng.unit_vector(), p.spin * rng.range(0.3, 1.0))
        })
        .collect();
    let gravity = Vec3::new(0.0, -0.9, 0.0);
    let times = ctx.times();
    let frames: Vec<Vec<Vec3>> = times
        .iter()
        .map(|&t| {
            let tau = (t - t_hit).max(0.0);
            let rot: Vec<(Quat, Vec3)> = motion
                .iter()
                .map(|&(c, v, axis, w)| {
                    (Quat::from_axis_angle(axis, w * tau), c + v * tau + gravity * (0.5 * tau * tau))
                })
                .collect();
            verts
                .par_iter()
                .zip(vert_cell.par_iter())
                .map(|(&x, &f)| {
                    let (q, at) = rot[f as usize];
                    q * (x - motion[f as usize].0) + at
                })
                .collect()
        })
        .collect();

    // The ball comes in along +x, strikes at `t_hit`, then rolls on more slowly.
    let (bidx, bpos) = shapes::uv_sphere(p.projectile_segments, p.projectile_rings, |_, _| p.projectile_radius);
    let start = impact - Vec3::X * (4.0 + p.projectile_radius);
    let ball_frames = times
        .iter()
        .map(|&t| {
            let at = if t <= t_hit {
                start + (impact - Vec3::X * p.projectile_radius - start) * (t / t_hit.max(1e-6))
            } else {
                let tau = t - t_hit;
                impact - Vec3::X * p.projectile_radius + Vec3::new(0.8 * tau, -0.3 * tau * tau, 0.2 * tau)
            };
            bpos.iter().map(|&v| v + at).collect()
        })
        .collect();

    let s = 0.5 * p.floor_size;
    let floor = vec![Vec3::new(-s, 0.0, -s), Vec3::new(s, 0.0, -s), Vec3::new(-s, 0.0, s), Vec3::new(s, 0.0, s)];
    Ok(vec![
        Mesh {
            name: "body".into(),
            indices: tris,
            key_frames: frames,
            times: times.clone(),
            material: ctx.material("body")?,
            is_static: false,
            skin: None,
            normals: Vec::new(),
        },
        Mesh {
            name: "ball".into(),
            indices: bidx,
            key_frames: ball_frames,
            times,
            material: ctx.material("ball")?,
            is_static: false,
            skin: None,
            normals: Vec::new(),
        },
        Mesh::new_static("floor", vec![[0, 2, 1], [1, 2, 3]], floor, ctx.material("floor")?),
    ])
}
