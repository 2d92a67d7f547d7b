//! `fairy`: a mostly static game-like environment — terrain, trees, rocks, a mirror pond — with
//! a few small animated characters flying through it, like the paper's Fairy Forest (174K).
//! Static meshes have one key frame and are marked static; only the characters move.

use super::{shapes, Ctx};
use crate::scene::{rng::Rng, Mesh, SceneError};
use glam::{Mat3, Vec3};
use std::f32::consts::PI;

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Params {
    /// Quads per side of the terrain: 2·terrain_grid² triangles.
    pub terrain_grid: u32,
    pub terrain_size: f32,
    pub trees: u32,
    pub rocks: u32,
    pub characters: u32,
}

impl Default for Params {
    fn default() -> Self {
        Params { terrain_grid: 180, terrain_size: 20.0, trees: 42, rocks: 20, characters: 4 }
    }
}

fn height(x: f32, z: f32) -> f32 {
    0.6 * (0.3 * x).sin() * (0.25 * z).cos() + 0.25 * (0.7 * x + 1.0).sin() * (0.55 * z + 2.0).sin()
        - 0.02 * (x * x + z * z).sqrt()
}

fn moved(s: shapes::Shape, scale: Vec3, at: Vec3) -> shapes::Shape {
    (s.0, s.1.into_iter().map(|p| p * scale + at).collect())
}

pub fn generate(ctx: &Ctx) -> Result<Vec<Mesh>, SceneError> {
    let p: Params = ctx.params()?;
    if p.terrain_grid < 1 {
        return Err(ctx.err("fairy: terrain_grid must be at least 1".into()));
    }
    let g = p.terrain_grid as u64;
    let count = 2 * g * g + 2304 * p.trees as u64 + 352 * p.rocks as u64 + 1076 * p.characters as u64 + 2;
    ctx.check_size(count, "2·terrain_grid² + 2304·trees + 352·rocks + 1076·characters")?;
    let mut rng = Rng::new(ctx.spec.seed);
    let half = 0.5 * p.terrain_size;
    let terrain = shapes::grid(p.terrain_grid, p.terrain_grid, |u, v| {
        let (x, z) = ((u - 0.5) * p.terrain_size, (v - 0.5) * p.terrain_size);
        Vec3::new(x, height(x, z), z)
    });
    let pond_at = Vec3::new(2.5, height(2.5, 3.0) + 0.08, 3.0);
    let pond = (vec![[0, 2, 1], [1, 2, 3]], {
        let s = 1.6;
        vec![
            pond_at + Vec3::new(-s, 0.0, -s),
            pond_at + Vec3::new(s, 0.0, -s),
            pond_at + Vec3::new(-s, 0.0, s),
            pond_at + Vec3::new(s, 0.0, s),
        ]
    });

    let mut trunks: shapes::Shape = (vec![], vec![]);
    let mut foliage: shapes::Shape = (vec![], vec![]);
    for _ in 0..p.trees {
        let (x, z) = (rng.range(-0.9, 0.9) * half, rng.range(-0.9, 0.9) * half);
        let base = Vec3::new(x, height(x, z) - 0.05, z);
        let h = rng.range(1.6, 2.8);
        shapes::append(&mut trunks, moved(shapes::tube(12, 6, 0.12, 0.07, h), Vec3::ONE, base));
        for k in 0..3 {
            let r = (0.75 - 0.18 * k as f32) * rng.range(0.8, 1.1);
            let c = base + Vec3::new(rng.range(-0.1, 0.1), h * 0.75 + 0.45 * k as f32, rng.range(-0.1, 0.1));
            let bump = shapes::bumps(rng.next_u64(), 3);
            let blob = shapes::uv_sphere(24, 16, |t, f| 1.0 + 0.12 * bump(t, f));
            shapes::append(&mut foliage, moved(blob, Vec3::new(r, r * 0.8, r), c));
        }
    }
    let mut rocks: shapes::Shape = (vec![], vec![]);
    for _ in 0..p.rocks {
        let (x, z) = (rng.range(-0.95, 0.95) * half, rng.range(-0.95, 0.95) * half);
        let s = rng.range(0.2, 0.6);
        let bump = shapes::bumps(rng.next_u64(), 4);
        let rock = shapes::uv_sphere(16, 12, |t, f| 1.0 + 0.25 * bump(t, f));
        shapes::append(&mut rocks, moved(rock, Vec3::new(s * 1.3, s * 0.7, s), Vec3::new(x, height(x, z), z)));
    }

    let mut meshes = vec![
        Mesh::new_static("terrain", terrain.0, terrain.1, ctx.material("terrain")?),
        Mesh::new_static("trunks", trunks.0, trunks.1, ctx.material("bark")?),
        Mesh::new_static("foliage", foliage.0, foliage.1, ctx.material("leaves")?),
        Mesh::new_static("rocks", rocks.0, rocks.1, ctx.material("rock")?),
        Mesh::new_static("pond", pond.0, pond.1, ctx.material("water")?),
    ];
    meshes.retain(|m| !m.indices.is_empty());

    // Characters: body, head and two flapping wings, flying circles at their own heights.
    let times = ctx.times();
    let fairy_mat = ctx.material("fairy")?;
    for c in 0..p.characters {
        let mut body = moved(shapes::uv_sphere(24, 16, |_, _| 1.0), Vec3::new(0.08, 0.16, 0.08), Vec3::ZERO);
        let head = moved(shapes::uv_sphere(16, 12, |_, _| 1.0), Vec3::splat(0.07), Vec3::new(0.0, 0.22, 0.0));
        shapes::append(&mut body, head);
        let wing_base = body.1.len();
        let (idx, rest): (Vec<[u32; 3]>, Vec<Vec3>) = {
            let mut w: shapes::Shape = body;
            for side in [-1.0f32, 1.0] {
                let b = w.1.len() as u32;
                w.1.extend([
                    Vec3::new(0.0, 0.05, 0.0),
                    Vec3::new(side * 0.3, 0.2, -0.05),
                    Vec3::new(side * 0.25, -0.05, -0.02),
                    Vec3::new(0.0, -0.02, 0.0),
                ]);
                w.0.extend([[b, b + 1, b + 2], [b, b + 2, b + 3]]);
            }
            w
        };
        let radius = rng.range(2.0, 6.0);
        let altitude = rng.range(1.2, 2.6);
        let speed = rng.range(0.5, 1.0) * if c % 2 == 0 { 1.0 } else { -1.0 };
        let phase = rng.range(0.0, 2.0 * PI);
        let frames = times
            .iter()
            .map(|&t| {
                let a = phase + speed * t;
                let at = Vec3::new(radius * a.cos(), altitude + 0.15 * (3.0 * t + phase).sin(), radius * a.sin());
                let heading = Mat3::from_rotation_y(-a);
                let flap = 0.7 * (14.0 * t + phase).sin();
                rest.iter()
                    .enumerate()
                    .map(|(i, &v)| {
                        let v = if i >= wing_base {
                            // Wings rotate about the body's vertical axis line, by side.
                            let side = if v.x < 0.0 { -1.0 } else { 1.0 };
                            Mat3::from_rotation_z(side * flap) * v
                        } else {
                            v
                        };
                        heading * v + at
                    })
                    .collect()
            })
            .collect();
        meshes.push(Mesh {
            name: format!("fairy_{c}"),
            indices: idx,
            key_frames: frames,
            times: times.clone(),
            material: fairy_mat,
            is_static: false,
            skin: None,
            normals: Vec::new(),
        });
    }
    Ok(meshes)
}
