//! Scene validation (DESIGN §8): every error names the scene (or file), the mesh and the element.

use super::Scene;

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SceneError {
    #[error("{scene}: mesh '{mesh}' has no key frames")]
    NoKeyFrames { scene: String, mesh: String },
    #[error("{scene}: mesh '{mesh}' has no triangles")]
    NoTriangles { scene: String, mesh: String },
    #[error("{scene}: mesh '{mesh}': {times} key-frame times for {key_frames} key frames")]
    TimeCount { scene: String, mesh: String, times: usize, key_frames: usize },
    #[error("{scene}: mesh '{mesh}': key frame {key_frame} has {found} vertices, key frame 0 has {expected}")]
    KeyFrameVertexCount { scene: String, mesh: String, key_frame: usize, expected: usize, found: usize },
    #[error("{scene}: mesh '{mesh}': key frame {key_frame}, vertex {vertex} is not finite: {value:?}")]
    NonFinite { scene: String, mesh: String, key_frame: usize, vertex: usize, value: [f32; 3] },
    #[error(
        "{scene}: mesh '{mesh}': triangle {triangle} refers to vertex {index}, but the mesh has {vertices} vertices"
    )]
    IndexOutOfRange { scene: String, mesh: String, triangle: usize, index: u32, vertices: usize },
    #[error(
        "{scene}: mesh '{mesh}': key-frame time {key_frame} ({time}) does not increase on the previous ({previous})"
    )]
    TimesNotIncreasing { scene: String, mesh: String, key_frame: usize, previous: f32, time: f32 },
    #[error("{scene}: mesh '{mesh}' uses material {material}, but the scene has {materials}")]
    NoSuchMaterial { scene: String, mesh: String, material: usize, materials: usize },
    #[error("{scene}: {what}")]
    Invalid { scene: String, what: String },
}

pub(super) fn validate(s: &Scene) -> Result<(), SceneError> {
    let scene = || s.name.clone();
    if s.meshes.is_empty() {
        return Err(SceneError::Invalid { scene: scene(), what: "the scene has no meshes".into() });
    }
    for m in &s.meshes {
        let mesh = || m.name.clone();
        if m.key_frames.is_empty() {
            return Err(SceneError::NoKeyFrames { scene: scene(), mesh: mesh() });
        }
        if m.indices.is_empty() {
            return Err(SceneError::NoTriangles { scene: scene(), mesh: mesh() });
        }
        if m.times.len() != m.key_frames.len() {
            return Err(SceneError::TimeCount {
                scene: scene(),
                mesh: mesh(),
                times: m.times.len(),
                key_frames: m.key_frames.len(),
            });
        }
        for (k, w) in m.times.windows(2).enumerate() {
            // `!(a < b)` also rejects NaN times.
            if !(w[0] < w[1]) {
                return Err(SceneError::TimesNotIncreasing {
                    scene: scene(),
                    mesh: mesh(),
                    key_frame: k + 1,
                    previous: w[0],
                    time: w[1],
                });
            }
        }
        if let Some((k, t)) = m.times.iter().enumerate().find(|(_, t)| !t.is_finite()) {
            return Err(SceneError::Invalid {
                scene: scene(),
                what: format!("mesh '{}': key-frame time {k} is not finite ({t})", m.name),
            });
        }
        let expected = m.key_frames[0].len();
        for (k, frame) in m.key_frames.iter().enumerate() {
            if frame.len() != expected {
                return Err(SceneError::KeyFrameVertexCount {
                    scene: scene(),
                    mesh: mesh(),
                    key_frame: k,
                    expected,
                    found: frame.len(),
                });
            }
            if let Some((v, p)) = frame.iter().enumerate().find(|(_, p)| !p.is_finite()) {
                return Err(SceneError::NonFinite {
                    scene: scene(),
                    mesh: mesh(),
                    key_frame: k,
                    vertex: v,
                    value: p.to_array(),
                });
            }
        }
        for (i, tri) in m.indices.iter().enumerate() {
            if let Some(&bad) = tri.iter().find(|&&v| v as usize >= expected) {
                return Err(SceneError::IndexOutOfRange {
                    scene: scene(),
                    mesh: mesh(),
                    triangle: i,
                    index: bad,
                    vertices: expected,
                });
            }
        }
        if !m.normals.is_empty() {
            let keys = if m.skin.is_some() { 1 } else { m.key_frames.len() };
            let bad = m.normals.len() != keys || m.normals.iter().any(|n| n.len() != expected);
            if bad {
                return Err(SceneError::Invalid {
                    scene: scene(),
                    what: format!(
                        "mesh '{}': its normals do not match its key frames ({} sets for {keys}, each of {expected})",
                        m.name,
                        m.normals.len()
                    ),
                });
            }
        }
        if m.material >= s.materials.len() {
            return Err(SceneError::NoSuchMaterial {
                scene: scene(),
                mesh: mesh(),
                material: m.material,
                materials: s.materials.len(),
            });
        }
    }
    let finite = |v: &[f32; 3]| v.iter().all(|x| x.is_finite());
    check_camera(&s.camera).map_err(|what| SceneError::Invalid { scene: scene(), what })?;
    if let Some(l) = &s.light {
        if !finite(&l.position) || !l.intensity.is_finite() {
            return Err(SceneError::Invalid { scene: scene(), what: format!("bad light {l:?}") });
        }
    }
    Ok(())
}

/// The camera's fields, each named as the scene and sequence TOMLs spell it: finite, a view of
/// non-zero length (`eye` ≠ `target`, in every key), a non-zero `up`, a field of view in
/// (0°, 180°). A view parallel to `up` is fine: the camera then takes another up
/// (`golden::raygen::view_up`).
pub(super) fn check_camera(c: &super::Camera) -> Result<(), String> {
    let vector = |name: &str, v: &[f32; 3]| -> Result<(), String> {
        match v.iter().all(|x| x.is_finite()) {
            true => Ok(()),
            false => Err(format!("camera.{name} = {v:?} is not finite")),
        }
    };
    let view = |at: &str, eye: &[f32; 3], target: &[f32; 3]| -> Result<(), String> {
        let d = glam::Vec3::from(*target) - glam::Vec3::from(*eye);
        match d.length_squared() > 0.0 && d.length_squared().is_finite() {
            true => Ok(()),
            false => Err(format!("camera{at}: eye {eye:?} and target {target:?} give no view direction")),
        }
    };
    vector("eye", &c.eye)?;
    vector("target", &c.target)?;
    vector("up", &c.up)?;
    if glam::Vec3::from(c.up).length_squared() == 0.0 {
        return Err("camera.up is the zero vector".into());
    }
    if !(c.fov_y_deg > 0.0 && c.fov_y_deg < 180.0) {
        return Err(format!("camera.fov_y_deg = {} is outside (0, 180) degrees", c.fov_y_deg));
    }
    view("", &c.eye, &c.target)?;
    for (i, k) in c.keys.iter().enumerate() {
        vector(&format!("keys[{i}].eye"), &k.eye)?;
        vector(&format!("keys[{i}].target"), &k.target)?;
        if !k.time.is_finite() {
            return Err(format!("camera.keys[{i}].time = {} is not finite", k.time));
        }
        if i > 0 && !(c.keys[i - 1].time < k.time) {
            return Err(format!("camera.keys[{i}].time = {} does not increase on the previous key's", k.time));
        }
        view(&format!(".keys[{i}]"), &k.eye, &k.target)?;
    }
    Ok(())
}
