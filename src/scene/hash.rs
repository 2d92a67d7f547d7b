//! A content hash of a scene (FNV-1a, 64 bit) over the exact bytes of its geometry, for the
//! determinism tests and for `hart scenes --json`.

use super::Scene;

pub fn fnv1a(mut h: u64, bytes: &[u8]) -> u64 {
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01B3);
    }
    h
}

pub const FNV_OFFSET: u64 = 0xCBF2_9CE4_8422_2325;

/// Hash of indices, key-frame positions (bit patterns), times, skins, materials and flags.
pub fn scene_hash(s: &Scene) -> u64 {
    let mut h = FNV_OFFSET;
    for m in &s.meshes {
        h = fnv1a(h, m.name.as_bytes());
        h = fnv1a(h, bytemuck::cast_slice(&m.indices));
        for k in &m.key_frames {
            h = fnv1a(h, bytemuck::cast_slice(k));
        }
        h = fnv1a(h, bytemuck::cast_slice(&m.times));
        h = fnv1a(h, &[(m.material as u8), m.is_static as u8]);
        if let Some(sk) = &m.skin {
            h = fnv1a(h, bytemuck::cast_slice(&sk.joints));
            h = fnv1a(h, bytemuck::cast_slice(&sk.weights));
            for k in &sk.matrices {
                h = fnv1a(h, bytemuck::cast_slice(k));
            }
            h = fnv1a(h, bytemuck::cast_slice(&sk.times));
        }
    }
    for (name, mat) in &s.materials {
        h = fnv1a(h, name.as_bytes());
        h = fnv1a(h, bytemuck::cast_slice(&mat.base_color));
        h = fnv1a(h, &mat.reflectivity.to_bits().to_le_bytes());
    }
    h
}

/// A cheap identity of a scene's geometry for caches that outlive a frame (the GPU backend's
/// key-frame buffers): names, counts, times and flags of every mesh, and up to 64 evenly spaced
/// vertices of each key frame and 64 triangles of each mesh. Two different scenes agree only if
/// they differ nowhere in that sample, a far smaller risk than a reused address alone.
pub fn fingerprint(s: &Scene) -> u64 {
    fn sampled<T: bytemuck::Pod>(h: u64, v: &[T]) -> u64 {
        let step = v.len().div_ceil(64).max(1);
        v.iter().step_by(step).fold(fnv1a(h, &(v.len() as u64).to_le_bytes()), |h, x| fnv1a(h, bytemuck::bytes_of(x)))
    }
    let mut h = FNV_OFFSET;
    for m in &s.meshes {
        h = fnv1a(h, m.name.as_bytes());
        h = sampled(h, &m.indices);
        for k in &m.key_frames {
            h = sampled(h, k);
        }
        h = fnv1a(h, bytemuck::cast_slice(&m.times));
        h = fnv1a(h, &[(m.material as u8), m.is_static as u8, m.skin.is_some() as u8]);
    }
    h
}
