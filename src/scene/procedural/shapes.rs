//! Triangle-mesh primitives shared by the generators. Each returns (indices, positions).

use glam::Vec3;

pub type Shape = (Vec<[u32; 3]>, Vec<Vec3>);

/// A `nx` × `nz` quad grid over \[0, 1\]², two triangles per quad: 2·nx·nz triangles.
/// `f(u, v)` places vertex (u, v).
pub fn grid(nx: u32, nz: u32, f: impl Fn(f32, f32) -> Vec3) -> Shape {
    let mut pos = Vec::with_capacity(((nx + 1) * (nz + 1)) as usize);
    for j in 0..=nz {
        for i in 0..=nx {
            pos.push(f(i as f32 / nx as f32, j as f32 / nz as f32));
        }
    }
    let mut idx = Vec::with_capacity((2 * nx * nz) as usize);
    let row = nx + 1;
    for j in 0..nz {
        for i in 0..nx {
            let a = j * row + i;
            let (b, c, d) = (a + 1, a + row, a + row + 1);
            idx.push([a, c, b]);
            idx.push([b, c, d]);
        }
    }
    (idx, pos)
}

/// A latitude-longitude sphere with `seg` longitudes and `rings` latitude bands, triangle fans
/// at the poles: 2·seg·(rings−1) triangles. `r(theta, phi)` gives the radius in each direction
/// (theta from the +y pole, phi around y).
pub fn uv_sphere(seg: u32, rings: u32, r: impl Fn(f32, f32) -> f32) -> Shape {
    use std::f32::consts::PI;
    let mut pos = vec![Vec3::Y * r(0.0, 0.0)];
    for j in 1..rings {
        let theta = PI * j as f32 / rings as f32;
        for i in 0..seg {
            let phi = 2.0 * PI * i as f32 / seg as f32;
            let d = Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin());
            pos.push(d * r(theta, phi));
        }
    }
    pos.push(-Vec3::Y * r(PI, 0.0));
    let south = pos.len() as u32 - 1;
    let ring = |j: u32, i: u32| 1 + (j - 1) * seg + (i % seg);
    let mut idx = Vec::with_capacity((2 * seg * (rings - 1)) as usize);
    for i in 0..seg {
        idx.push([0, ring(1, i + 1), ring(1, i)]);
    }
    for j in 1..rings - 1 {
        for i in 0..seg {
            let (a, b, c, d) = (ring(j, i), ring(j, i + 1), ring(j + 1, i), ring(j + 1, i + 1));
            idx.push([a, b, c]);
            idx.push([b, d, c]);
        }
    }
    for i in 0..seg {
        idx.push([south, ring(rings - 1, i), ring(rings - 1, i + 1)]);
    }
    (idx, pos)
}

/// An open tube of radius `r0` at the bottom to `r1` at the top, height `h`: 2·seg·bands triangles.
pub fn tube(seg: u32, bands: u32, r0: f32, r1: f32, h: f32) -> Shape {
    use std::f32::consts::PI;
    grid(seg, bands, |u, v| {
        let phi = 2.0 * PI * u;
        let r = r0 + (r1 - r0) * v;
        Vec3::new(r * phi.cos(), h * v, r * phi.sin())
    })
}

/// Appends `b` to `a`, offsetting its indices.
pub fn append(a: &mut Shape, b: Shape) {
    let base = a.1.len() as u32;
    a.0.extend(b.0.into_iter().map(|t| t.map(|v| v + base)));
    a.1.extend(b.1);
}

/// A smooth pseudo-random field on the sphere of directions (a few seeded sinusoids): cheap,
/// deterministic bumps for rocks and creatures.
pub fn bumps(seed: u64, octaves: u32) -> impl Fn(f32, f32) -> f32 {
    let mut rng = super::super::rng::Rng::new(seed);
    let waves: Vec<(f32, f32, f32, f32)> = (0..octaves)
        .map(|o| {
            let f = (o + 2) as f32;
            (f * rng.range(0.8, 1.2), f * rng.range(0.8, 1.2), rng.range(0.0, 6.3), 1.0 / f)
        })
        .collect();
    move |theta, phi| waves.iter().map(|&(a, b, ph, amp)| amp * (a * theta + ph).sin() * (b * phi).cos()).sum()
}
