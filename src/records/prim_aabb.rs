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
        let (a, b, c) = (v[0].to_array(), v[1].to_array(), v[2].to_array());
        let lo = std::array::from_fn(|i| super::min_first(super::min_first(a[i], b[i]), c[i]));
        let hi = std::array::from_fn(|i| super::max_first(super::max_first(a[i], b[i]), c[i]));
        PrimAabb { min: lo, max: hi, n_u, n_v }
    }
}
