//! Scenes made from mesh files rather than a generator: a PLY or OBJ file, a key-frame sequence
//! of them given as a pattern (`dir/frame_*.ply`, sorted by name), or a sequence TOML that lists
//! the files and the frame rate:
//!
//! ```toml
//! [sequence]
//! files = ["frames/a_000.obj", "frames/a_001.obj"]   # relative to the TOML file
//! fps = 24.0
//! ```
//!
//! The scene gets a camera that frames the first key frame, a light above and behind the camera,
//! and a default material (a sequence TOML may give `camera`, `light` and `material`).

use super::{key_frames, Camera, Material, PointLight, Scene, SceneError};
use glam::Vec3;
use std::path::{Path, PathBuf};

/// Key frames per second of a sequence given as a file pattern.
pub const FRAME_RATE: f32 = 30.0;

/// Whether `arg` names mesh files (a `.ply` path or pattern) rather than a scene description.
pub fn is_mesh_arg(arg: &str) -> bool {
    let a = arg.to_ascii_lowercase();
    a.ends_with(".ply") || a.ends_with(".obj")
}

/// A sequence TOML.
#[derive(Clone, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SequenceSpec {
    pub sequence: SequenceFiles,
    pub camera: Option<Camera>,
    pub light: Option<PointLight>,
    pub material: Option<Material>,
}

#[derive(Clone, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SequenceFiles {
    pub files: Vec<String>,
    pub fps: f32,
}

/// Loads a sequence TOML (`origin` is its path, for errors and relative file names).
pub fn load_spec(text: &str, origin: &str) -> Result<Scene, SceneError> {
    let err = |what: String| SceneError::Invalid { scene: origin.to_string(), what };
    let spec: SequenceSpec = toml::from_str(text).map_err(|e| err(e.to_string()))?;
    if !(spec.sequence.fps > 0.0 && spec.sequence.fps.is_finite()) {
        return Err(err(format!("fps {} must be positive", spec.sequence.fps)));
    }
    if spec.sequence.files.is_empty() {
        return Err(err("the sequence lists no files".into()));
    }
    let dir = Path::new(origin).parent().unwrap_or(Path::new("."));
    let files: Vec<PathBuf> = spec.sequence.files.iter().map(|f| dir.join(f)).collect();
    let mut s = from_files(origin, &files, spec.sequence.fps)?;
    if let Some(c) = spec.camera {
        s.camera = c;
    }
    if spec.light.is_some() {
        s.light = spec.light;
    }
    if let Some(m) = spec.material {
        s.materials[0].1 = m;
    }
    s.validate()?;
    Ok(s)
}

/// Files matching `pattern`, sorted by name. Only the file name may hold `*` wildcards.
pub fn expand(pattern: &str) -> Result<Vec<PathBuf>, SceneError> {
    let err = |what: String| SceneError::Invalid { scene: pattern.to_string(), what };
    let path = Path::new(pattern);
    let name = path.file_name().and_then(|n| n.to_str()).ok_or_else(|| err("no file name".into()))?;
    if !name.contains('*') {
        return if path.is_file() { Ok(vec![path.to_path_buf()]) } else { Err(err("no such file".into())) };
    }
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let parts: Vec<&str> = name.split('*').collect();
    let matches = |f: &str| {
        let (first, last) = (parts[0], parts[parts.len() - 1]);
        if !f.starts_with(first) || !f.ends_with(last) || f.len() < first.len() + last.len() {
            return false;
        }
        let mut rest = &f[first.len()..f.len() - last.len()];
        for p in &parts[1..parts.len() - 1] {
            match rest.find(p) {
                Some(i) => rest = &rest[i + p.len()..],
                None => return false,
            }
        }
        true
    };
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| err(format!("cannot read {}: {e}", dir.display())))?
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_str().is_some_and(matches) && e.path().is_file())
        .map(|e| e.path())
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(err("no files match".into()));
    }
    Ok(files)
}

/// The scene of a PLY/OBJ file or sequence pattern.
pub fn load(arg: &str) -> Result<Scene, SceneError> {
    from_files(arg, &expand(arg)?, FRAME_RATE)
}

/// The scene of key-frame files at `fps`.
pub fn from_files(name: &str, files: &[PathBuf], fps: f32) -> Result<Scene, SceneError> {
    let refs: Vec<&Path> = files.iter().map(PathBuf::as_path).collect();
    from_mesh(name, key_frames::key_frames(&refs, 1.0 / fps, 0)?, fps)
}

/// The scene of key-frame files already read: each file's name and bytes, in order (the files
/// dropped onto the web page).
pub fn from_bytes(name: &str, files: &[(String, Vec<u8>)], fps: f32) -> Result<Scene, SceneError> {
    let meshes = files.iter().map(|(f, data)| Ok((f.clone(), key_frames::parse_frame(data, f)?)));
    from_mesh(name, key_frames::key_frames_of(meshes, 1.0 / fps, 0)?, fps)
}

/// A one-mesh scene with a camera that frames the mesh's first key frame, a light above and
/// behind the camera, and the default material.
fn from_mesh(name: &str, mesh: super::Mesh, fps: f32) -> Result<Scene, SceneError> {
    let arg = name;
    let (lo, hi) = mesh.key_frames[0].iter().fold((Vec3::MAX, Vec3::MIN), |(l, h), p| (l.min(*p), h.max(*p)));
    let (centre, size) = ((lo + hi) * 0.5, (hi - lo).length().max(1e-6));
    let fov = 45.0f32;
    // Far enough that the bounding sphere fits the vertical field of view, a little above.
    let dist = 0.5 * size / (0.5 * fov.to_radians()).tan() * 1.1;
    let eye = centre + Vec3::new(0.0, 0.35, 1.0).normalize() * dist;
    let duration_s = (mesh.key_frames.len().max(2) - 1) as f32 / fps;
    let scene = Scene {
        name: arg.to_string(),
        camera: Camera {
            eye: eye.to_array(),
            target: centre.to_array(),
            up: [0.0, 1.0, 0.0],
            fov_y_deg: fov,
            keys: vec![],
        },
        light: Some(PointLight { position: (eye + Vec3::new(0.3, 1.0, 0.2) * dist).to_array(), intensity: 1.0 }),
        materials: vec![("default".into(), Material { base_color: [0.7, 0.7, 0.72], reflectivity: 0.2 })],
        meshes: vec![mesh],
        duration_s,
    };
    scene.validate()?;
    Ok(scene)
}
