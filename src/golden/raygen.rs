//! Ray generation, the golden twin of `shaders/raygen.wgsl` and of the secondary-ray part of
//! `shaders/shade.wgsl`: pinhole primary rays, shadow rays to the point light and forced
//! specular reflection rays, with a robust origin offset.

use super::ray::Ray;
use crate::records::{PrimAabb, TriAccel};
use glam::Vec3;

/// The order in which a frame's primary rays are issued (and so, through compaction, its
/// secondary rays): the `i`-th ray's pixel. A setting of the hardware file (`[tni] ray_order`,
/// `ray_tile`): the units' caches see rays in this order. `raygen.wgsl`'s `issue_pixel` is
/// the twin, with the same integer operations.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RayOrder {
    /// Row by row.
    #[default]
    Scanline,
    /// Square tiles of N × N pixels, row by row, each tile row by row (tiles at the right and
    /// bottom edges are cut to the image).
    Tiles(u32),
    /// The same tiles, each in Morton (Z) order where it is whole; N a power of two.
    Morton(u32),
}

impl RayOrder {
    /// The order a hardware file names: `scanline`, `tiles` or `morton`, with tiles of `tile`.
    pub fn named(name: &str, tile: u32) -> Result<RayOrder, String> {
        let o = match name {
            "scanline" => RayOrder::Scanline,
            "tiles" => RayOrder::Tiles(tile),
            "morton" => RayOrder::Morton(tile),
            other => return Err(format!("ray_order {other:?}: expected scanline, tiles or morton")),
        };
        o.validate()?;
        Ok(o)
    }

    pub fn validate(self) -> Result<(), String> {
        match self {
            RayOrder::Scanline => Ok(()),
            RayOrder::Tiles(n) if (1..=4096).contains(&n) => Ok(()),
            RayOrder::Morton(n) if (1..=4096).contains(&n) && n.is_power_of_two() => Ok(()),
            _ => Err(format!("{self:?}: tiles of 1..=4096 pixels a side, a power of two for morton")),
        }
    }

    /// The pixel (x, y) of the `i`-th ray of a `w` × `h` image.
    pub fn pixel(self, i: u32, w: u32, h: u32) -> (u32, u32) {
        let (n, morton) = match self {
            RayOrder::Scanline => return (i % w, i / w),
            RayOrder::Tiles(n) => (n, false),
            RayOrder::Morton(n) => (n, true),
        };
        // Whole rows of tiles come first; in the last row the tiles are shorter.
        let ty = i / (w * n);
        let rem = i - ty * w * n;
        let th = n.min(h - ty * n);
        let tx = rem / (n * th);
        let k = rem - tx * n * th;
        let tw = n.min(w - tx * n);
        let (x, y) = if morton && tw == n && th == n { (even_bits(k), even_bits(k >> 1)) } else { (k % tw, k / tw) };
        (tx * n + x, ty * n + y)
    }

    /// The word `raygen.wgsl` reads: 0 scanline, 1 tiles, 2 morton, the tile side above bit 8.
    pub fn word(self) -> u32 {
        match self {
            RayOrder::Scanline => 0,
            RayOrder::Tiles(n) => 1 | n << 8,
            RayOrder::Morton(n) => 2 | n << 8,
        }
    }
}

/// Bits 0, 2, 4, … of `k` packed together (the x of a Morton index; y is of `k >> 1`).
fn even_bits(k: u32) -> u32 {
    let mut v = k & 0x5555_5555;
    v = (v | (v >> 1)) & 0x3333_3333;
    v = (v | (v >> 2)) & 0x0f0f_0f0f;
    v = (v | (v >> 4)) & 0x00ff_00ff;
    (v | (v >> 8)) & 0x0000_ffff
}

/// The up vector a camera looking along unit `fwd` uses: `up` itself, unless the view is
/// parallel to it (within 1e-3 rad), where `fwd × up` has no direction. Then, as renderers do,
/// another up: the world axis least aligned with `up` (ties in the order Z, X, Y), signed by
/// `fwd · up`. For the default up (+Y) that is −Z looking down and +Z looking up: the limit of a
/// camera facing −Z that tilts until it looks straight down or up, so the top of a top-down
/// image points along −Z.
pub fn view_up(fwd: Vec3, up: Vec3) -> Vec3 {
    let u = up.normalize();
    if fwd.cross(u).length_squared() > 1e-6 {
        return up;
    }
    let a = u.abs();
    let axis = if a.z <= a.x && a.z <= a.y {
        Vec3::Z
    } else if a.x <= a.y {
        Vec3::X
    } else {
        Vec3::Y
    };
    axis * fwd.dot(u).signum()
}

/// A pinhole camera ready for ray generation.
#[derive(Clone, Copy, Debug)]
pub struct Pinhole {
    pub eye: Vec3,
    /// Unit forward, and right and up scaled by the half extents of the image plane at
    /// distance 1.
    pub fwd: Vec3,
    pub right: Vec3,
    pub up: Vec3,
    pub width: u32,
    pub height: u32,
}

impl Pinhole {
    /// A camera at `eye` looking at `target`, `up` towards the image's top. A view parallel to
    /// `up` takes [`view_up`]'s fallback instead. The scene's validation has already refused a
    /// zero-length view, a zero `up` and a field of view outside (0°, 180°).
    pub fn new(eye: Vec3, target: Vec3, up: Vec3, fov_y_deg: f32, width: u32, height: u32) -> Self {
        let fwd = (target - eye).normalize();
        let right = fwd.cross(view_up(fwd, up)).normalize();
        let up = right.cross(fwd);
        let tan = (fov_y_deg.to_radians() * 0.5).tan();
        let aspect = width as f32 / height as f32;
        Pinhole { eye, fwd, right: right * (tan * aspect), up: up * tan, width, height }
    }

    /// The primary ray through the centre of pixel (x, y); y = 0 is the top row.
    pub fn ray(&self, x: u32, y: u32) -> Ray {
        let px = (x as f32 + 0.5) / self.width as f32 * 2.0 - 1.0;
        let py = 1.0 - (y as f32 + 0.5) / self.height as f32 * 2.0;
        let d = (self.fwd + self.right * px + self.up * py).normalize();
        Ray::new(self.eye, d, 0.0, f32::INFINITY)
    }

    /// All primary rays, row by row.
    pub fn rays(&self) -> Vec<Ray> {
        (0..self.height).flat_map(|y| (0..self.width).map(move |x| self.ray(x, y))).collect()
    }

    /// All primary rays in `order`, and each one's pixel index (y · width + x).
    pub fn rays_in(&self, order: RayOrder) -> (Vec<Ray>, Vec<u32>) {
        self.rays_of(order, 0..self.width * self.height)
    }

    /// The primary rays `range` of `order` (a tile of the frame), and each one's pixel index.
    pub fn rays_of(&self, order: RayOrder, range: std::ops::Range<u32>) -> (Vec<Ray>, Vec<u32>) {
        use rayon::prelude::*;
        range
            .into_par_iter()
            .map(|i| {
                let (x, y) = order.pixel(i, self.width, self.height);
                (self.ray(x, y), y * self.width + x)
            })
            .unzip()
    }
}

/// The unit geometric normal of a triangle from its Wald data: the plane equation
/// `p[k] + n_u p[u] + n_v p[v] = n_d` has normal (1, n_u, n_v) in (k, u, v) order, so no vertex
/// is fetched for shading.
pub fn normal(p: &PrimAabb, a: &TriAccel) -> Vec3 {
    let k = a.k() as usize;
    let mut n = [0.0f32; 3];
    n[k] = 1.0;
    n[(k + 1) % 3] = p.n_u;
    n[(k + 2) % 3] = p.n_v;
    Vec3::from(n).normalize()
}

/// How a secondary ray's origin leaves the surface it starts on.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Offset {
    /// [`offset_origin`]: a few ulps of the point's own coordinates (Wächter and Binder).
    #[default]
    Robust,
    /// A fixed step of [`OFFSET_EPSILON`] along the normal: the common shortcut, which fails
    /// where an ulp of the coordinates exceeds it (large scenes, far from the origin) and
    /// steps through detail smaller than it (tiny scenes). Kept to measure that.
    Epsilon,
}

/// The fixed step of [`Offset::Epsilon`], in scene units.
pub const OFFSET_EPSILON: f32 = 1e-4;

crate::named_enum!(Offset { Robust => "robust", Epsilon => "epsilon" });

impl Offset {
    /// The origin of a ray leaving `p` to the side of the facing normal `n`.
    pub fn apply(self, p: Vec3, n: Vec3) -> Vec3 {
        match self {
            Offset::Robust => offset_origin(p, n),
            Offset::Epsilon => p + n * OFFSET_EPSILON,
        }
    }
}

/// Moves a point off a surface along its normal by a few ulps of its own coordinates
/// (Wächter and Binder, Ray Tracing Gems, ch. 6): robust at every scale, unlike a fixed
/// epsilon. `n` must face the side the new ray leaves to.
pub fn offset_origin(p: Vec3, n: Vec3) -> Vec3 {
    const ORIGIN: f32 = 1.0 / 32.0;
    const FLOAT_SCALE: f32 = 1.0 / 65536.0;
    const INT_SCALE: f32 = 256.0;
    let f = |p: f32, n: f32| {
        let of = (INT_SCALE * n) as i32;
        let pi = f32::from_bits((p.to_bits() as i32).wrapping_add(if p < 0.0 { -of } else { of }) as u32);
        if p.abs() < ORIGIN {
            p + FLOAT_SCALE * n
        } else {
            pi
        }
    };
    Vec3::new(f(p.x, n.x), f(p.y, n.y), f(p.z, n.z))
}

/// Where a ray hit: the point and the geometric normal turned towards the ray.
///
/// The point is `o + t d` moved onto the triangle's plane along its projection axis `k` (the
/// plane equation of the `TriAccel`: `p[k] = n_d - n_u p[u] - n_v p[v]`). An error in `t` then
/// moves the point within the plane, not off it, so the few-ulp origin offset of secondary
/// rays holds even where `t` is poor (Wald's test far from the origin). Degenerate triangles
/// are never hit, so their `TriAccel` is never read here.
pub fn surface(ray: &Ray, hit: &super::Hit, tree: &super::Tree) -> (Vec3, Vec3) {
    let i = hit.prim as usize;
    let (p, a) = (&tree.prims[i], &tree.tris[i]);
    let mut q = (ray.o() + ray.d() * hit.t).to_array();
    let k = a.k() as usize;
    if k < 3 {
        let (u, v) = ((k + 1) % 3, (k + 2) % 3);
        q[k] = a.n_d - p.n_u * q[u] - p.n_v * q[v];
    }
    (Vec3::from(q), facing(normal(p, a), ray.d()))
}

/// The geometric normal turned towards the side the ray came from.
pub fn facing(n: Vec3, dir: Vec3) -> Vec3 {
    if n.dot(dir) > 0.0 {
        -n
    } else {
        n
    }
}

/// A shadow ray from `p` (with facing normal `n`) to the light, or `None` when the surface faces
/// away from the light. The light is at `t = 1`.
pub fn shadow_ray(p: Vec3, n: Vec3, light: Vec3, offset: Offset) -> Option<Ray> {
    if n.dot(light - p) <= 0.0 {
        return None;
    }
    let o = offset.apply(p, n);
    Some(Ray::new(o, light - o, 0.0, 1.0))
}

/// The mirror reflection of `dir` at `p` (facing normal `n`).
pub fn reflection_ray(p: Vec3, n: Vec3, dir: Vec3, offset: Offset) -> Ray {
    reflection_ray_shaded(p, n, n, dir, offset)
}

/// The mirror ray about the shading normal `ns` (interpolated, facing the ray) from a surface
/// whose geometric normal is `ng`. Where the mirror direction about `ns` would go into the
/// surface (near silhouettes, where `ns` and `ng` part), it mirrors about `ng` instead; the
/// origin is offset along `ng` either way. With `ns == ng` this is [`reflection_ray`].
pub fn reflection_ray_shaded(p: Vec3, ng: Vec3, ns: Vec3, dir: Vec3, offset: Offset) -> Ray {
    let mut r = dir - ns * (2.0 * dir.dot(ns));
    if r.dot(ng) <= 0.0 {
        r = dir - ng * (2.0 * dir.dot(ng));
    }
    Ray::new(offset.apply(p, ng), r.normalize(), 0.0, f32::INFINITY)
}
