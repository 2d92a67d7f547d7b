//! Whitted shading, the Rust twin of `shaders/shade.wgsl` (paper §3.1, the programmable
//! shaders; §4.1, the experiments' workload): one point light with hard shadows, specular
//! reflection to a depth D, Lambert and reflection blended by the material's reflectivity, a
//! sky colour for misses. Works on one ray of a wave at a time, so a wave is shaded by mapping
//! this over its rays, on the CPU or on the GPU, with the same f32 operations in the same order.
//!
//! A ray carries a [`Path`]: the pixel it belongs to and the weight its colour is added with.
//! Shading a closest hit adds the ambient term to the pixel and may *emit* two new rays: a
//! shadow ray whose weight is the direct light it brings if the light is visible, and a
//! reflection ray carrying the reflected share of the weight. Emitted rays are compacted into
//! the next waves' queues in ray order (`shaders/compact.wgsl`, [`compact`]), so every backend
//! sees the same queues in the same order and the emulated counters stay deterministic.

use super::ray::{Hit, Ray};
use super::raygen::{reflection_ray_shaded, shadow_ray, surface};
use super::tni::Tree;
use glam::Vec3;

crate::wgsl_struct! {
    /// Which pixel a ray shades (its slot in the tile's image, `render::tiles`) and with what
    /// weight. 16 bytes (`Path` in common_path.wgsl).
    #[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
    pub struct Path {
        pub weight: [f32; 3],
        pub pixel: u32,
    }
}

const _: () = assert!(std::mem::size_of::<Path>() == 16);

/// The pixel of an empty [`Emit`] slot.
pub const NO_PIXEL: u32 = u32::MAX;

crate::wgsl_struct! {
    /// A ray a shader emits, with its path: 48 bytes (`Emit` in shade.wgsl). Shading writes one per
    /// input ray and kind, empty (`path.pixel == NO_PIXEL`) when there is none; compaction keeps the
    /// others in order.
    #[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
    pub struct Emit {
        pub ray: Ray,
        pub path: Path,
    }
}

const _: () = assert!(std::mem::size_of::<Emit>() == 48);

impl Emit {
    pub const NONE: Emit = Emit {
        ray: Ray { origin: [0.0; 3], tmin: 0.0, dir: [0.0; 3], tmax: 0.0 },
        path: Path { weight: [0.0; 3], pixel: NO_PIXEL },
    };

    pub fn is_some(&self) -> bool {
        self.path.pixel != NO_PIXEL
    }
}

crate::wgsl_struct! {
    /// One material, 16 bytes: what shading reads of it, packed into each [`TriShade`].
    #[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
    pub struct ShadeMaterial {
        pub base: [f32; 3],
        pub reflectivity: f32,
    }
}

/// The ambient share of the base colour, lit without a shadow ray (so shadows are not black).
pub const AMBIENT: f32 = 0.08;
/// The sky: a blend from the horizon colour (looking down) to the zenith colour (looking up).
pub const SKY_HORIZON: [f32; 3] = [0.80, 0.85, 0.90];
pub const SKY_ZENITH: [f32; 3] = [0.25, 0.45, 0.80];

/// What the shader of a wave needs besides the rays and their hits.
#[derive(Clone, Copy)]
pub struct ShadeScene<'a> {
    pub tree: Tree<'a>,
    /// Material index of each triangle, by original (scene-order) triangle id.
    pub tri_material: &'a [u32],
    pub materials: &'a [ShadeMaterial],
    /// Position and intensity of the point light.
    pub light: Option<(Vec3, f32)>,
    /// Interpolated vertex normals for shading (`--normals smooth`), or `None` for the
    /// triangles' geometric normals (`--normals flat`, the paper's workloads).
    pub normals: Option<SmoothNormals<'a>>,
}

/// What smooth shading reads: each triangle's vertices (scene order, global vertex numbers) and
/// each vertex's unit normal (`crate::scene::normals`).
#[derive(Clone, Copy)]
pub struct SmoothNormals<'a> {
    pub indices: &'a [[u32; 3]],
    pub normals: &'a [[f32; 3]],
}

crate::wgsl_struct! {
    /// What the shading kernel reads of a triangle, 64 bytes (`TriShade` in shade.wgsl): its
    /// material and, with smooth shading, the unit normals at its three corners, x y z each
    /// (zero when flat). The CPU twin reads the same values from the material table and the
    /// vertex normals ([`SmoothNormals`]); the kernel gets them in one record so that it binds
    /// no more storage buffers than a WebGPU adapter offers (10).
    #[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
    pub struct TriShade {
        pub base: [f32; 3],
        pub reflectivity: f32,
        pub normals: [f32; 9],
        @wgsl [pad0, pad1, pad2]
        pub pad: [f32; 3],
    }
}

/// The shading records of a frame's triangles, scene order: each one's material
/// (`materials[tri_material[i]]`) and, with `normals`, its corners' vertex normals.
pub fn tri_shade(materials: &[ShadeMaterial], tri_material: &[u32], normals: Option<&FrameNormals>) -> Vec<TriShade> {
    let mut out: Vec<TriShade> = tri_material
        .iter()
        .map(|&m| {
            let m = materials[m as usize];
            TriShade { base: m.base, reflectivity: m.reflectivity, ..Default::default() }
        })
        .collect();
    if let Some(n) = normals {
        for (r, ix) in out.iter_mut().zip(&n.indices) {
            for (c, &v) in ix.iter().enumerate() {
                r.normals[3 * c..3 * c + 3].copy_from_slice(&n.normals[v as usize]);
            }
        }
    }
    out
}

/// The owner of what [`SmoothNormals`] borrows, for one frame.
pub struct FrameNormals {
    pub indices: Vec<[u32; 3]>,
    pub normals: Vec<[f32; 3]>,
}

impl FrameNormals {
    pub fn view(&self) -> SmoothNormals<'_> {
        SmoothNormals { indices: &self.indices, normals: &self.normals }
    }
}

/// The shading normal at hit `h`: the vertex normals blended by its barycentrics, unit length,
/// turned to the side of `ng` (the geometric normal facing the ray). Falls back to `ng` where
/// the blend vanishes (opposed or missing vertex normals). `smooth_normal` in shade.wgsl.
pub fn smooth_normal(h: &Hit, ng: Vec3, sn: &SmoothNormals) -> Vec3 {
    let [a, b, c] = sn.indices[h.id as usize];
    let v = |i: u32| Vec3::from(sn.normals[i as usize]);
    let alpha = 1.0 - h.beta - h.gamma;
    let n = v(a) * alpha + v(b) * h.beta + v(c) * h.gamma;
    let l2 = n.dot(n);
    // `l2 > 0` is false for NaN; `l2 <= MAX` rejects inf (the kernel's test, word for word).
    if !(l2 > 0.0 && l2 <= f32::MAX) {
        return ng;
    }
    let n = n * (1.0 / l2.sqrt());
    if n.dot(ng) < 0.0 {
        -n
    } else {
        n
    }
}

/// How one wave is shaded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadeRules {
    /// The last bounce: no reflection rays; a reflective surface is shaded as if it were not.
    pub last: bool,
    /// The paper's workload: a reflection ray from every hit and a shadow ray wherever the
    /// light is in front, even when they cannot change the image. Off, rays that would carry
    /// zero weight are not emitted (DESIGN: skip what a scene does not need).
    pub forced: bool,
    /// How secondary rays leave the surface.
    pub offset: super::raygen::Offset,
}

/// Why rays were not emitted: the renderer's summary reports it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Skips {
    /// Shadow rays not cast: the surface faces away from the light.
    pub shadow_facing: u64,
    /// Shadow rays not cast: there is no light.
    pub shadow_no_light: u64,
    /// Shadow rays not cast: their weight is zero (black or perfectly mirroring surface).
    pub shadow_zero_weight: u64,
    /// Reflection rays not cast: the material does not reflect.
    pub reflection_not_reflective: u64,
    /// Reflection rays not cast: the recursion depth is reached.
    pub reflection_depth: u64,
}

impl Skips {
    pub fn merge(&mut self, o: &Skips) {
        self.shadow_facing += o.shadow_facing;
        self.shadow_no_light += o.shadow_no_light;
        self.shadow_zero_weight += o.shadow_zero_weight;
        self.reflection_not_reflective += o.reflection_not_reflective;
        self.reflection_depth += o.reflection_depth;
    }
}

/// The sky colour seen along direction `d`.
pub fn sky(d: Vec3) -> Vec3 {
    let s = d.y * 0.5 + 0.5;
    let h = Vec3::from(SKY_HORIZON);
    h + (Vec3::from(SKY_ZENITH) - h) * s
}

/// The result of shading one ray: the colour added to its pixel, the rays it emits, and the
/// skip codes of `Skips` it counts (bit 0..4 in field order).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shaded {
    pub add: Vec3,
    pub shadow: Emit,
    pub reflection: Emit,
    pub skips: u32,
}

/// Shades the closest hit `hit` (or miss) of `ray`, which carries `path`.
pub fn shade_hit(ray: &Ray, hit: Option<Hit>, path: Path, sc: &ShadeScene, rules: ShadeRules) -> Shaded {
    let w = Vec3::from(path.weight);
    let mut out = Shaded { add: Vec3::ZERO, shadow: Emit::NONE, reflection: Emit::NONE, skips: 0 };
    let Some(h) = hit else {
        out.add = w * sky(ray.d());
        return out;
    };
    let m = sc.materials[sc.tri_material[h.id as usize] as usize];
    let (p, ng) = surface(ray, &h, &sc.tree);
    let n = sc.normals.as_ref().map_or(ng, |sn| smooth_normal(&h, ng, sn));
    let r = if rules.last { 0.0 } else { m.reflectivity };
    // The diffuse share of the weight.
    let lw = w * (Vec3::from(m.base) * (1.0 - r));
    out.add = lw * AMBIENT;
    match sc.light {
        None => out.skips |= 1 << 1,
        // Whether the light is in front, and where the shadow ray starts, follow the surface
        // itself (`ng`); how much light it brings follows the shading normal.
        Some((l, intensity)) => match shadow_ray(p, ng, l, rules.offset) {
            None => out.skips |= 1,
            Some(s) => {
                let to_l = (l - p).normalize();
                let cos = n.dot(to_l).max(0.0);
                let sw = lw * (intensity * cos);
                if rules.forced || sw != Vec3::ZERO {
                    out.shadow = Emit { ray: s, path: Path { weight: sw.to_array(), pixel: path.pixel } };
                } else {
                    out.skips |= 1 << 2;
                }
            }
        },
    }
    if !(rules.forced || m.reflectivity > 0.0) {
        out.skips |= 1 << 3;
    } else if rules.last {
        out.skips |= 1 << 4;
    } else {
        let rw = w * r;
        out.reflection = Emit {
            ray: reflection_ray_shaded(p, ng, n, ray.d(), rules.offset),
            path: Path { weight: rw.to_array(), pixel: path.pixel },
        };
    }
    out
}

/// Adds a skip code of [`Shaded::skips`] to the totals.
pub fn count_skips(s: &mut Skips, code: u32) {
    s.shadow_facing += (code & 1) as u64;
    s.shadow_no_light += (code >> 1 & 1) as u64;
    s.shadow_zero_weight += (code >> 2 & 1) as u64;
    s.reflection_not_reflective += (code >> 3 & 1) as u64;
    s.reflection_depth += (code >> 4 & 1) as u64;
}

/// The light a shadow ray brings: its weight when nothing is in the way.
pub fn shade_shadow(occluded: bool, path: Path) -> Vec3 {
    if occluded {
        Vec3::ZERO
    } else {
        Vec3::from(path.weight)
    }
}

/// The twin of `shaders/compact.wgsl`: the emitted rays in order, empty slots left out.
pub fn compact(emits: &[Emit]) -> (Vec<Ray>, Vec<Path>) {
    emits.iter().filter(|e| e.is_some()).map(|e| (e.ray, e.path)).unzip()
}

/// Linear colour to an 8-bit sRGB channel (done on the CPU for every backend, so images differ
/// only where the linear colours do).
pub fn to_srgb8(c: f32) -> u8 {
    let c = if c.is_nan() { 0.0 } else { c.clamp(0.0, 1.0) };
    let s = if c <= 0.003_130_8 { 12.92 * c } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 };
    (s * 255.0 + 0.5) as u8
}
