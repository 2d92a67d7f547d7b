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
