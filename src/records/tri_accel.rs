//! `TriAccel`: Wald's precomputed triangle (Wald 2004, §7.1) for the IST unit. The triangle is
//! projected onto the coordinate plane where its normal is largest (axis `k`); the hit distance
//! comes from the plane equation and the barycentrics from two 2D line equations.

use glam::Vec3;

/// `k` value marking a degenerate triangle (zero area or non-finite precomputation): the IST
/// never hits it and never computes with its fields.
pub const DEGENERATE_K: u32 = 3;

crate::wgsl_struct! {
    /// 32 bytes: plane distance (4 B), the two line equations (24 B) and the index word (4 B).
    #[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
    pub struct TriAccel {
        /// Plane: `p[k] + n_u p[u] + n_v p[v] = n_d` (n_u, n_v are in the `PrimAabb`).
        pub n_d: f32, // 4 B
        /// Barycentric of vertex B: `beta = b_nu h_u + b_nv h_v + b_d`.
        pub b_nu: f32, // 4 B
        pub b_nv: f32, // 4 B
        pub b_d: f32,  // 4 B
        /// Barycentric of vertex C: `gamma = c_nu h_u + c_nv h_v + c_d`.
        pub c_nu: f32, // 4 B
        pub c_nv: f32, // 4 B
        pub c_d: f32,  // 4 B
        /// Original triangle index (bits 0..30) and projection axis `k` (bits 30..32).
        pub id_k: u32, // 4 B
    }
}

const _: () = assert!(std::mem::size_of::<TriAccel>() == 32);

/// The largest index a triangle can have: 30 bits.
pub const MAX_TRIANGLES: u32 = 1 << 30;

impl TriAccel {
    pub fn k(&self) -> u32 {
        self.id_k >> 30
    }

    pub fn id(&self) -> u32 {
        self.id_k & (MAX_TRIANGLES - 1)
    }

    pub fn is_degenerate(&self) -> bool {
        self.k() == DEGENERATE_K
    }

    /// Wald's precomputation for triangle (A, B, C): returns (n_u, n_v, record). The f32
    /// operations and their order are those of the GTU kernel (`shaders/gtu_geometry.wgsl`).
    pub fn wald(v: [Vec3; 3], id: u32) -> (f32, f32, TriAccel) {
        let [a, b3, c3] = v;
        let b = (c3 - a).to_array(); // Wald's b = C − A
        let c = (b3 - a).to_array(); // Wald's c = B − A
        let a = a.to_array();
        // N = c × b
        let n = [c[1] * b[2] - c[2] * b[1], c[2] * b[0] - c[0] * b[2], c[0] * b[1] - c[1] * b[0]];
        let k = super::max_axis(n.map(f32::abs));
        let (u, w) = ((k + 1) % 3, (k + 2) % 3);
        let degenerate = (0.0, 0.0, TriAccel { id_k: id | (DEGENERATE_K << 30), ..Default::default() });
        let nk = n[k];
        if nk == 0.0 || !nk.is_finite() {
            return degenerate;
        }
        let inv_nk = 1.0 / nk;
        let n_u = n[u] * inv_nk;
        let n_v = n[w] * inv_nk;
        let n_d = a[k] + n_u * a[u] + n_v * a[w];
        // The 2D determinant in the (u, v) plane equals N[k]: one reciprocal serves both.
        let rec = TriAccel {
            n_d,
            b_nu: b[w] * inv_nk,
            b_nv: -b[u] * inv_nk,
            b_d: (b[u] * a[w] - b[w] * a[u]) * inv_nk,
            c_nu: -c[w] * inv_nk,
            c_nv: c[u] * inv_nk,
            c_d: (c[w] * a[u] - c[u] * a[w]) * inv_nk,
            id_k: id | ((k as u32) << 30),
        };
        let finite =
            [n_u, n_v, rec.n_d, rec.b_nu, rec.b_nv, rec.b_d, rec.c_nu, rec.c_nv, rec.c_d].iter().all(|x| x.is_finite());
        if !finite {
            return degenerate;
        }
        (n_u, n_v, rec)
    }
}
