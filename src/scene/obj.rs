//! Wavefront OBJ frames (with tobj): all objects of a file merged into one triangle mesh,
//! polygons triangulated. A key-frame sequence of OBJ files is read like one of PLY files.

use super::ply::PlyMesh;
use super::SceneError;
use glam::Vec3;
use std::path::Path;

/// Reads one OBJ file.
pub fn read(path: &Path) -> Result<PlyMesh, SceneError> {
    let (data, file) = super::ply::read_bytes(path)?;
    parse(&data, &file)
}

/// Parses OBJ text; `file` names it in errors. Materials (`mtllib`) are ignored.
pub fn parse(data: &[u8], file: &str) -> Result<PlyMesh, SceneError> {
    let opts = tobj::LoadOptions { triangulate: true, single_index: true, ..Default::default() };
    let mut reader = std::io::BufReader::new(data);
    let (models, _) = tobj::load_obj_buf(&mut reader, &opts, |_| Ok(Default::default()))
        .map_err(|e| SceneError::Invalid { scene: file.to_string(), what: format!("not a readable OBJ file: {e}") })?;
    let (mut positions, mut indices) = (Vec::new(), Vec::new());
    for m in &models {
        let base = positions.len() as u32;
        let p = &m.mesh.positions;
        if p.len() % 3 != 0 || m.mesh.indices.len() % 3 != 0 {
            return Err(SceneError::Invalid {
                scene: file.to_string(),
                what: format!("object '{}': incomplete data", m.name),
            });
        }
        positions.extend(p.chunks(3).map(|c| Vec3::new(c[0], c[1], c[2])));
        for (t, c) in m.mesh.indices.chunks(3).enumerate() {
            let tri = [c[0] + base, c[1] + base, c[2] + base];
            if let Some(&bad) = tri.iter().find(|&&i| i as usize >= positions.len()) {
                return Err(SceneError::Invalid {
                    scene: file.to_string(),
                    what: format!(
                        "object '{}': triangle {t} refers to vertex {bad}, past the {} vertices",
                        m.name,
                        positions.len()
                    ),
                });
            }
            indices.push(tri);
        }
    }
    if let Some((i, p)) = positions.iter().enumerate().find(|(_, p)| !p.is_finite()) {
        return Err(SceneError::Invalid { scene: file.to_string(), what: format!("vertex {i} is not finite: {p:?}") });
    }
    if indices.is_empty() {
        return Err(SceneError::Invalid { scene: file.to_string(), what: "no faces".into() });
    }
    Ok(PlyMesh { positions, indices })
}
