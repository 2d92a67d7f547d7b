//! `TriVerts`: the triangle's three vertices for the watertight IST (Woop, Benthin and Wald
//! 2013), which transforms the vertices into a ray space and cannot use Wald's precomputation.
//! It replaces the `TriAccel` in the IST's stream when `--ist watertight` is chosen; the GTU only
//! writes it then.

use super::TriAccel;
use glam::Vec3;

/// 48 bytes: three vertices of 12 B, the `TriAccel` index word (id and projection axis, so that
/// degenerate triangles stay marked) and 8 B of padding that keep each vertex 16-byte aligned.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct TriVerts {
    pub a: [f32; 3], // 12 B
    pub id_k: u32,   // 4 B
    pub b: [f32; 3], // 12 B
    pub pad0: u32,   // 4 B
    pub c: [f32; 3], // 12 B
    pub pad1: u32,   // 4 B
}

const _: () = assert!(std::mem::size_of::<TriVerts>() == 48);

impl TriVerts {
    /// The record of triangle (A, B, C) whose `TriAccel` is `acc`.
    pub fn of(v: [Vec3; 3], acc: &TriAccel) -> TriVerts {
        TriVerts { a: v[0].to_array(), id_k: acc.id_k, b: v[1].to_array(), pad0: 0, c: v[2].to_array(), pad1: 0 }
    }

    pub fn id(&self) -> u32 {
        self.id_k & (super::tri_accel::MAX_TRIANGLES - 1)
    }

    pub fn is_degenerate(&self) -> bool {
        self.id_k >> 30 == super::DEGENERATE_K
    }
}
