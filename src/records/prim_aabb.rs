//! `PrimAabb`: a triangle's bounding box, tested by the TRV unit before the triangle goes to the
//! IST unit (paper §3.2), plus the 8 bytes of Wald's data that do not fit the `TriAccel` record.

use glam::Vec3;

crate::wgsl_struct! {
    /// 32 bytes: AABB (24 B) + Wald's `n_u`, `n_v` (8 B). Two records per 64 B cache block.
    #[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
    pub struct PrimAabb {
        @wgsl [lo_x, lo_y, lo_z]
        pub min: [f32; 3], // 12 B
        @wgsl [hi_x, hi_y, hi_z]
        pub max: [f32; 3], // 12 B
        /// Wald: the plane normal's u and v components divided by its k component.
        pub n_u: f32, // 4 B
        pub n_v: f32,      // 4 B
    }
}

const _: () = assert!(std::mem::size_of::<PrimAabb>() == 32);

impl PrimAabb {
    pub fn of(v: [Vec3; 3], n_u: f32, n_v: f32) -> Self {
        let lo = v[0].min(v[1]).min(v[2]);
        let hi = v[0].max(v[1]).max(v[2]);
        PrimAabb { min: lo.to_array(), max: hi.to_array(), n_u, n_v }
    }
}
