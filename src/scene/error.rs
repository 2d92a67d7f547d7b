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
    let c = &s.camera;
    let finite = |v: &[f32; 3]| v.iter().all(|x| x.is_finite());
    if !(finite(&c.eye) && finite(&c.target) && finite(&c.up) && c.fov_y_deg > 0.0 && c.fov_y_deg < 180.0) {
        return Err(SceneError::Invalid { scene: scene(), what: format!("bad camera {c:?}") });
    }
    if let Some(l) = &s.light {
        if !finite(&l.position) || !l.intensity.is_finite() {
            return Err(SceneError::Invalid { scene: scene(), what: format!("bad light {l:?}") });
        }
    }
    Ok(())
}
