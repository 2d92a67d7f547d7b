//! Linear-blend skinning, the twin of `shaders/skin.wgsl`: the pass that writes a skinned
//! mesh's vertex positions before the GTU's record stage (the GTU reads positions, whatever made
//! them). Joint matrices come from the animation sampled at key times; at a time between two
//! keys each matrix element is interpolated like a key-frame position (`a + w (b - a)`), then
//! every vertex is the weighted sum of its (up to) four joints' transforms of its rest position.

use super::KeySample;
use glam::Vec3;

/// A skinned mesh's deformation: per vertex four joints and weights, and per key time the
/// joint matrices (column-major 4×4, joint world transform × inverse bind matrix).
#[derive(Clone, Debug, PartialEq)]
pub struct Skin {
    pub joints: Vec<[u32; 4]>,
    pub weights: Vec<[f32; 4]>,
    /// `matrices[k][j]`: joint j at key time k.
    pub matrices: Vec<Vec<[f32; 16]>>,
    /// Key times, strictly increasing.
    pub times: Vec<f32>,
}

impl Skin {
    pub fn joint_count(&self) -> usize {
        self.matrices.first().map_or(0, Vec::len)
    }

    /// The joint matrices at time `t`: the key sample's two keys, blended element by element.
    pub fn matrices_at(&self, t: f32) -> Vec<[f32; 16]> {
        let s = KeySample::at(&self.times, t);
        let (a, b) = (&self.matrices[s.k0], &self.matrices[s.k1]);
        if s.k0 == s.k1 {
            return a.clone();
        }
        a.iter().zip(b).map(|(ma, mb)| std::array::from_fn(|i| ma[i] + s.w * (mb[i] - ma[i]))).collect()
    }

    /// The skinned positions of `rest` under joint matrices `m`.
    pub fn apply(&self, rest: &[Vec3], m: &[[f32; 16]]) -> Vec<Vec3> {
        rest.iter().zip(&self.joints).zip(&self.weights).map(|((p, j), w)| skin_vertex(*p, j, w, m)).collect()
    }
}

/// One vertex: `Σ_k w_k (M_{j_k} p)`, each product rounded on its own (the kernel hides them
/// from FMA contraction), summed in joint order.
pub fn skin_vertex(p: Vec3, j: &[u32; 4], w: &[f32; 4], m: &[[f32; 16]]) -> Vec3 {
    let mut out = [0.0f32; 3];
    for k in 0..4 {
        let mj = &m[j[k] as usize];
        for (r, o) in out.iter_mut().enumerate() {
            let q = mj[r] * p.x + mj[4 + r] * p.y + mj[8 + r] * p.z + mj[12 + r];
            *o += w[k] * q;
        }
    }
    Vec3::from(out)
}
