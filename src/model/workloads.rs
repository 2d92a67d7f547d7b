//! The static-scene rays of the paper's Tables 6 and 7 (§4.4): primary rays, ambient-occlusion
//! rays (any hit, cut off at a distance) and diffuse inter-reflection rays (closest hit), `spp`
//! cosine-distributed directions around each primary hit's normal, pixel by pixel.

use crate::golden::ray::{Hit, Ray};
use crate::golden::raygen::{offset_origin, surface};
use crate::golden::tni::Tree;
use crate::scene::rng::Rng;
use glam::Vec3;

/// A cosine-distributed direction around unit normal `n`.
fn cosine_dir(n: Vec3, rng: &mut Rng) -> Vec3 {
    let (u1, u2) = (rng.f32(), rng.f32());
    let r = u1.sqrt();
    let phi = std::f32::consts::TAU * u2;
    let (t, b) = n.any_orthonormal_pair();
    (t * (r * phi.cos()) + b * (r * phi.sin()) + n * (1.0 - u1).max(0.0).sqrt()).normalize()
}

/// `spp` hemisphere rays from every primary hit, with `tmax` (AO cut-off, or infinity for
/// diffuse rays). Seeded per pixel, so the rays do not depend on thread count or order.
pub fn hemisphere_rays(primary: &[Ray], hits: &[Option<Hit>], tree: &Tree, spp: u32, tmax: f32, seed: u64) -> Vec<Ray> {
    let mut out = Vec::with_capacity(primary.len() * spp as usize / 2);
    for (i, (r, h)) in primary.iter().zip(hits).enumerate() {
        let Some(h) = h else { continue };
        let (p, n) = surface(r, h, tree);
        let o = offset_origin(p, n);
        let mut rng = Rng::new(seed ^ (i as u64).wrapping_mul(0x2545_F491_4F6C_DD1D));
        for _ in 0..spp {
            out.push(Ray::new(o, cosine_dir(n, &mut rng), 0.0, tmax));
        }
    }
    out
}
