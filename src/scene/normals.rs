//! Shading normals: one per vertex of the scene at a time, which the shader interpolates with a
//! hit's barycentrics (`--normals smooth`). A mesh whose file has normals (glTF `NORMAL`) uses
//! them, interpolated between key frames or skinned like its positions; any other mesh gets the
//! area-weighted sum of its faces' normals at that time, so a cloth's normals follow its folds.
//! Computed on the CPU for every backend from the frame's triangle snapshot: the GPU backend
//! uploads them, so both shade with the same normals.

use super::{Mesh, Scene};
use glam::Vec3;

/// Every triangle's vertices in the scene's global vertex numbering (mesh by mesh), in the
/// order of [`Scene::triangles_at`].
pub fn global_indices(scene: &Scene) -> Vec<[u32; 3]> {
    let mut out = Vec::with_capacity(scene.triangle_count());
    let mut first = 0u32;
    for m in &scene.meshes {
        out.extend(m.indices.iter().map(|t| t.map(|i| i + first)));
        first += m.vertex_count() as u32;
    }
    out
}

/// The unit shading normal of every vertex of `scene` at time `t`, in global vertex order.
/// `tris` is the frame's snapshot (`Scene::triangles_at(t)`). A vertex that no triangle with
/// area touches, or whose file normal is zero, gets `[0, 0, 0]`: the shader then uses the
/// triangle's geometric normal.
pub fn vertex_normals(scene: &Scene, t: f32, tris: &[[Vec3; 3]]) -> Vec<[f32; 3]> {
    let mut out = Vec::with_capacity(scene.vertex_count());
    let mut first_tri = 0usize;
    for m in &scene.meshes {
        let n = m.indices.len();
        match m.file_normals_at(t) {
            Some(ns) => out.extend(ns.iter().map(|n| unit(*n))),
            None => out.extend(face_weighted(m, &tris[first_tri..first_tri + n])),
        }
        first_tri += n;
    }
    out
}

fn unit(n: Vec3) -> [f32; 3] {
    let l = n.length();
    if l > 0.0 && l.is_finite() {
        (n / l).to_array()
    } else {
        [0.0; 3]
    }
}

/// Each vertex's normal as the sum of its faces' unnormalised normals (so each face counts by
/// its area), normalised.
fn face_weighted(m: &Mesh, tris: &[[Vec3; 3]]) -> Vec<[f32; 3]> {
    let mut acc = vec![Vec3::ZERO; m.vertex_count()];
    for (ix, [a, b, c]) in m.indices.iter().zip(tris) {
        let f = (*b - *a).cross(*c - *a);
        if f.is_finite() {
            for &i in ix {
                acc[i as usize] += f;
            }
        }
    }
    acc.into_iter().map(unit).collect()
}

impl Mesh {
    /// The file's vertex normals at time `t` (not yet unit length), or `None` when the file has
    /// none: key frames' normals interpolated like their positions; a skinned mesh's rest normals
    /// turned by the blended joint matrices (their upper 3×3, which is exact for the rigid and
    /// uniformly scaled joints animation files use).
    pub fn file_normals_at(&self, t: f32) -> Option<Vec<Vec3>> {
        if self.normals.is_empty() {
            return None;
        }
        if let Some(skin) = &self.skin {
            let m = skin.matrices_at(t);
            return Some(
                self.normals[0]
                    .iter()
                    .zip(&skin.joints)
                    .zip(&skin.weights)
                    .map(|((n, j), w)| skin_normal(*n, j, w, &m))
                    .collect(),
            );
        }
        let s = self.sample(t);
        let (a, b) = (&self.normals[s.k0], &self.normals[s.k1]);
        if s.k0 == s.k1 {
            return Some(a.clone());
        }
        Some(a.iter().zip(b).map(|(&p, &q)| s.lerp(p, q)).collect())
    }
}

/// A normal under linear-blend skinning: `Σ_k w_k (M3_{j_k} n)`.
fn skin_normal(n: Vec3, j: &[u32; 4], w: &[f32; 4], m: &[[f32; 16]]) -> Vec3 {
    let mut out = Vec3::ZERO;
    for k in 0..4 {
        let mj = &m[j[k] as usize];
        let r = Vec3::new(
            mj[0] * n.x + mj[4] * n.y + mj[8] * n.z,
            mj[1] * n.x + mj[5] * n.y + mj[9] * n.z,
            mj[2] * n.x + mj[6] * n.y + mj[10] * n.z,
        );
        out += w[k] * r;
    }
    out
}
