//! Scene descriptions (`scenes/<name>.toml`): generator, parameters, seed, timing, camera, light
//! and materials. The built-in descriptions are compiled into the binary, so `--scene cloth`
//! works from any folder and resolves to the same bytes as `--scene scenes/cloth.toml`: the
//! four stand-ins for the paper's workloads, and `drape`, the default render's scene.

use super::{procedural, Camera, Material, PointLight, Scene, SceneError};
use std::collections::BTreeMap;
use std::path::Path;

/// The built-in scenes, in the paper's order: (name, TOML text).
pub const BUILTIN: [(&str, &str); 4] = [
    ("cloth", include_str!("../../scenes/cloth.toml")),
    ("fairy", include_str!("../../scenes/fairy.toml")),
    ("dragon", include_str!("../../scenes/dragon.toml")),
    ("lion", include_str!("../../scenes/lion.toml")),
];

/// Built-in scenes that are not the paper's workloads (so `hart tables`, `hart bench` and the
/// tests' scene loops leave them out): `drape`, the first picture of `hart render` and the demo.
pub const SHOWCASE: [(&str, &str); 1] = [("drape", include_str!("../../scenes/drape.toml"))];

/// The scene `hart render` and `hart demo` show when none is named.
pub const DEFAULT_SCENE: &str = "drape";

/// The parsed form of a scene TOML file.
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct SceneSpec {
    pub name: String,
    /// Which procedural generator builds the geometry: `cloth`, `fairy` or `fracture`.
    pub generator: String,
    pub seed: u64,
    /// Number of key frames (at least 2 for an animated scene).
    pub key_frames: usize,
    pub duration_s: f32,
    /// Generator-specific parameters; each generator documents and defaults its own.
    #[serde(default)]
    pub params: toml::Table,
    pub camera: Camera,
    pub light: Option<PointLight>,
    /// Materials by the role names the generator uses.
    pub materials: BTreeMap<String, Material>,
    /// Stand the scene on a ground plane ([`Scene::with_ground`]), as `--ground` does.
    #[serde(default)]
    pub ground: bool,
}

impl SceneSpec {
    pub fn parse(text: &str, origin: &str) -> Result<SceneSpec, SceneError> {
        toml::from_str(text).map_err(|e| SceneError::Invalid { scene: origin.to_string(), what: e.to_string() })
    }

    /// Runs the generator and validates the result.
    pub fn generate(&self) -> Result<Scene, SceneError> {
        self.generate_within(procedural::MAX_TRIANGLES)
    }

    /// As `generate`, refusing (before generating) a scene of more than `max_triangles`.
    pub fn generate_within(&self, max_triangles: u64) -> Result<Scene, SceneError> {
        let err = |what: String| SceneError::Invalid { scene: self.name.clone(), what };
        if self.key_frames == 0 || !(self.duration_s > 0.0) {
            return Err(err(format!(
                "key_frames ({}) must be at least 1 and duration_s ({}) positive",
                self.key_frames, self.duration_s
            )));
        }
        let materials: Vec<(String, Material)> = self.materials.iter().map(|(k, v)| (k.clone(), *v)).collect();
        for (name, m) in &materials {
            let ok = m.base_color.iter().all(|c| (0.0..=1.0).contains(c)) && (0.0..=1.0).contains(&m.reflectivity);
            if !ok {
                return Err(err(format!("material '{name}': colour and reflectivity must lie in [0, 1]")));
            }
        }
        let ctx = procedural::Ctx { spec: self, materials: &materials, max_triangles };
        let meshes = match self.generator.as_str() {
            "cloth" => procedural::cloth::generate(&ctx)?,
            "fairy" => procedural::fairy::generate(&ctx)?,
            "fracture" => procedural::fracture::generate(&ctx)?,
            other => return Err(err(format!("unknown generator '{other}' (cloth, fairy, fracture)"))),
        };
        let scene = Scene {
            name: self.name.clone(),
            meshes,
            materials,
            camera: self.camera.clone(),
            light: self.light,
            duration_s: self.duration_s,
        };
        scene.validate()?;
        if !self.ground {
            return Ok(scene);
        }
        // The floor is part of this scene's description: its name stays.
        Ok(Scene { name: scene.name.clone(), ..scene.with_ground() })
    }
}

/// The names of the built-in stand-ins for the paper's workloads.
pub fn builtin_names() -> impl Iterator<Item = &'static str> {
    BUILTIN.iter().map(|(n, _)| *n)
}

/// Every built-in scene's name: the paper's four, then the showcase.
pub fn all_names() -> impl Iterator<Item = &'static str> {
    BUILTIN.iter().chain(&SHOWCASE).map(|(n, _)| *n)
}

/// Resolves `--scene`: a built-in name, or a path to a scene TOML file.
pub fn resolve(arg: &str) -> Result<SceneSpec, SceneError> {
    if let Some((name, text)) = BUILTIN.iter().chain(&SHOWCASE).find(|(n, _)| *n == arg) {
        return SceneSpec::parse(text, name);
    }
    let path = Path::new(arg);
    if path.extension().is_some_and(|e| e == "toml") {
        let text = std::fs::read_to_string(path)
            .map_err(|e| SceneError::Invalid { scene: arg.to_string(), what: format!("cannot read: {e}") })?;
        return SceneSpec::parse(&text, arg);
    }
    Err(SceneError::Invalid {
        scene: arg.to_string(),
        what: format!(
            "unknown scene: give one of {}, a path to a scene .toml file, a .gltf/.glb file, or a .ply file or pattern",
            all_names().collect::<Vec<_>>().join(", ")
        ),
    })
}

/// Loads `--scene`: a built-in name, a scene .toml, a glTF file, or a PLY file or pattern of PLY
/// key frames.
pub fn load(arg: &str) -> Result<Scene, SceneError> {
    load_with(arg, None)
}

/// The scene of files already read, each a name and its bytes (files dropped onto the web
/// page): one glTF (`.glb`, or a `.gltf` with its buffers embedded), or PLY/OBJ key frames of
/// one mesh in the order of their names. Errors name the file, as [`load`]'s do.
pub fn load_bytes(mut files: Vec<(String, Vec<u8>)>) -> Result<Scene, SceneError> {
    files.sort_by(|a, b| a.0.cmp(&b.0));
    match files.as_slice() {
        [] => Err(SceneError::Invalid { scene: "the dropped files".into(), what: "there are none".into() }),
        [(name, bytes)] if super::gltf::is_gltf_arg(name) => super::gltf::load_slice(bytes, name, None),
        fs if fs.iter().all(|(n, _)| super::sequence::is_mesh_arg(n)) => {
            super::sequence::from_bytes(&fs[0].0, fs, super::sequence::FRAME_RATE)
        }
        fs => Err(SceneError::Invalid {
            scene: fs.iter().map(|(n, _)| n.as_str()).collect::<Vec<_>>().join(", "),
            what: "not one glTF (.glb, or .gltf with embedded buffers) nor .ply/.obj key frames".into(),
        }),
    }
}

/// [`load`], choosing a glTF file's animation by name or index (default: its first).
pub fn load_with(arg: &str, animation: Option<&str>) -> Result<Scene, SceneError> {
    if super::gltf::is_gltf_arg(arg) {
        return super::gltf::load(arg, animation);
    }
    if animation.is_some() {
        return Err(SceneError::Invalid {
            scene: arg.to_string(),
            what: "--animation applies to glTF files only".into(),
        });
    }
    if super::sequence::is_mesh_arg(arg) {
        return super::sequence::load(arg);
    }
    // A TOML with a [sequence] table lists key-frame files.
    if arg.ends_with(".toml") {
        if let Ok(text) = std::fs::read_to_string(arg) {
            if text.lines().any(|l| l.trim() == "[sequence]") {
                return super::sequence::load_spec(&text, arg);
            }
        }
    }
    let spec = resolve(arg)?;
    if all_names().any(|n| n == arg) {
        return spec.generate();
    }
    // A scene TOML's errors name its scene by the file's `name` field: name the file too.
    spec.generate().map_err(|e| match e.to_string().starts_with(arg) {
        true => e,
        false => SceneError::Invalid { scene: arg.to_string(), what: e.to_string() },
    })
}
