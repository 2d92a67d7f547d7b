//! The animated-scene model: meshes with key frames of identical topology, materials, a camera
//! and one point light. Sampling the animation at a time gives, per mesh, the two key frames and
//! the interpolation weight — exactly what the GTU consumes (paper §3.3).

mod error;
pub mod gltf;
pub mod hash;
pub mod key_frames;
pub mod normals;
pub mod obj;
pub mod ply;
pub mod procedural;
pub mod rng;
mod sample;
pub mod sequence;
pub mod skin;
pub mod spec;

pub use error::SceneError;
pub use sample::KeySample;

use glam::Vec3;

/// Surface description used by the Whitted shader.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Material {
    /// Linear RGB base colour, each channel in [0, 1].
    pub base_color: [f32; 3],
    /// Specular reflectivity in [0, 1]: 0 is pure Lambert, 1 a perfect mirror.
    #[serde(default)]
    pub reflectivity: f32,
}

/// A triangle mesh with one or more key frames. All key frames share `indices`.
#[derive(Clone, Debug, PartialEq)]
pub struct Mesh {
    pub name: String,
    pub indices: Vec<[u32; 3]>,
    /// `key_frames[k][v]`: position of vertex `v` at key frame `k`.
    pub key_frames: Vec<Vec<Vec3>>,
    /// Time of each key frame in seconds, strictly increasing.
    pub times: Vec<f32>,
    /// Index into [`Scene::materials`].
    pub material: usize,
    /// A static mesh never moves; the GTU interpolates and refits it once.
    pub is_static: bool,
    /// A skinned mesh: `key_frames[0]` is the rest pose and the skin moves it (the skinning
    /// pass before the GTU); `times` is then `[0]`.
    pub skin: Option<Box<skin::Skin>>,
    /// Vertex normals from the file, laid out like `key_frames` (for a skinned mesh, the rest
    /// pose's); empty when the file has none, and shading computes them from the positions.
    pub normals: Vec<Vec<Vec3>>,
}

impl Mesh {
    /// A mesh with a single key frame at t = 0, marked static.
    pub fn new_static(name: &str, indices: Vec<[u32; 3]>, positions: Vec<Vec3>, material: usize) -> Self {
        Mesh {
            name: name.to_string(),
            indices,
            key_frames: vec![positions],
            times: vec![0.0],
            material,
            is_static: true,
            skin: None,
            normals: Vec::new(),
        }
    }

    pub fn vertex_count(&self) -> usize {
        self.key_frames.first().map_or(0, Vec::len)
    }

    pub fn triangle_count(&self) -> usize {
        self.indices.len()
    }
}

/// One key of an animated camera.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CameraKey {
    pub time: f32,
    pub eye: [f32; 3],
    pub target: [f32; 3],
}

/// A pinhole camera, optionally animated by linear interpolation of its keys.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Camera {
    pub eye: [f32; 3],
    pub target: [f32; 3],
    #[serde(default = "default_up")]
    pub up: [f32; 3],
    /// Vertical field of view in degrees.
    pub fov_y_deg: f32,
    /// Keys with increasing times; empty for a static camera.
    #[serde(default)]
    pub keys: Vec<CameraKey>,
}

fn default_up() -> [f32; 3] {
    [0.0, 1.0, 0.0]
}

/// The single point light of the paper's experiments.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PointLight {
    pub position: [f32; 3],
    #[serde(default = "one")]
    pub intensity: f32,
}

fn one() -> f32 {
    1.0
}

/// A complete animated scene.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// The scene's name, or the path it was read from: error messages start with it.
    pub name: String,
    pub meshes: Vec<Mesh>,
    pub materials: Vec<(String, Material)>,
    pub camera: Camera,
    pub light: Option<PointLight>,
    /// Length of the animation in seconds.
    pub duration_s: f32,
}

impl Scene {
    pub fn triangle_count(&self) -> usize {
        self.meshes.iter().map(Mesh::triangle_count).sum()
    }

    pub fn vertex_count(&self) -> usize {
        self.meshes.iter().map(Mesh::vertex_count).sum()
    }

    /// The largest number of key frames of any mesh (a skinned mesh's joint keys count).
    pub fn key_frame_count(&self) -> usize {
        self.meshes.iter().map(|m| m.skin.as_ref().map_or(m.key_frames.len(), |s| s.times.len())).max().unwrap_or(0)
    }

    /// Camera (eye, target, up, fov) at time `t`.
    pub fn camera_at(&self, t: f32) -> (Vec3, Vec3, Vec3, f32) {
        let c = &self.camera;
        let (eye, target) = sample::camera_keys(c, t);
        (eye, target, Vec3::from(c.up), c.fov_y_deg)
    }

    /// Checks every rule of DESIGN §8 and names the mesh and the element that breaks one.
    pub fn validate(&self) -> Result<(), SceneError> {
        error::validate(self)
    }

    /// All triangles of all meshes at time `t`, as world-space vertex triples, in scene order
    /// (mesh by mesh). This is the CPU snapshot the builder reads.
    pub fn triangles_at(&self, t: f32) -> Vec<[Vec3; 3]> {
        let mut out = Vec::with_capacity(self.triangle_count());
        for mesh in &self.meshes {
            let pos = mesh.positions_at(t);
            out.extend(mesh.indices.iter().map(|&[a, b, c]| [pos[a as usize], pos[b as usize], pos[c as usize]]));
        }
        out
    }

    /// The key samples of every mesh at `t`: the geometry's signature (equal signatures, equal
    /// geometry), which the scheduler compares.
    pub fn signature(&self, t: f32) -> Vec<KeySample> {
        self.meshes.iter().map(|m| m.sample(t)).collect()
    }

    /// The scene on a ground plane (`--ground`): a grey square just below the lowest point the
    /// scene reaches over its animation (sampled at 16 times), eight times its extent across,
    /// that catches the shadows. Two static triangles; the paper-stand-in scenes' workloads are
    /// measured without it.
    pub fn with_ground(&self) -> Scene {
        let mut s = self.clone();
        let (mut lo, mut hi) = (Vec3::MAX, Vec3::MIN);
        for i in 0..16 {
            let t = self.duration_s * i as f32 / 15.0;
            for p in self.triangles_at(t).iter().flatten() {
                (lo, hi) = (lo.min(*p), hi.max(*p));
            }
        }
        let size = (hi - lo).max(Vec3::splat(1e-3));
        let centre = 0.5 * (lo + hi);
        let half = 4.0 * size.x.max(size.z).max(size.y);
        // Just below the lowest point: an object resting on a floor of its own keeps it.
        let y = lo.y - 1e-3 * size.length();
        let corner = |dx: f32, dz: f32| Vec3::new(centre.x + dx * half, y, centre.z + dz * half);
        let positions = vec![corner(-1.0, -1.0), corner(1.0, -1.0), corner(-1.0, 1.0), corner(1.0, 1.0)];
        s.materials.push(("ground".into(), Material { base_color: [0.62, 0.62, 0.6], reflectivity: 0.0 }));
        let material = s.materials.len() - 1;
        s.meshes.push(Mesh::new_static("ground", vec![[0, 2, 1], [1, 2, 3]], positions, material));
        s.name = format!("{} on the ground", self.name);
        s
    }

    /// The scene moved by `by`: geometry, camera and light (for measuring what distance from the
    /// origin does to f32 arithmetic). A skinned mesh cannot be moved this way (its joints
    /// would need it too): the error names it.
    pub fn translated(&self, by: Vec3) -> Result<Scene, SceneError> {
        let mut s = self.clone();
        for m in &mut s.meshes {
            if m.skin.is_some() {
                return Err(SceneError::Invalid {
                    scene: self.name.clone(),
                    what: format!("mesh '{}' is skinned and cannot be translated", m.name),
                });
            }
            for k in &mut m.key_frames {
                k.iter_mut().for_each(|p| *p += by);
            }
        }
        let mv = |p: &mut [f32; 3]| *p = (Vec3::from(*p) + by).to_array();
        mv(&mut s.camera.eye);
        mv(&mut s.camera.target);
        for k in &mut s.camera.keys {
            mv(&mut k.eye);
            mv(&mut k.target);
        }
        if let Some(l) = &mut s.light {
            mv(&mut l.position);
        }
        s.name = format!("{} moved by {by}", self.name);
        s.validate()?;
        Ok(s)
    }

    /// The material of every triangle, in the order of [`Scene::triangles_at`].
    pub fn triangle_materials(&self) -> Vec<u32> {
        let mut out = Vec::with_capacity(self.triangle_count());
        for mesh in &self.meshes {
            out.extend(std::iter::repeat_n(mesh.material as u32, mesh.indices.len()));
        }
        out
    }
}
