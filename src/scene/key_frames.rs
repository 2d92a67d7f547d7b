//! Key-frame sequences of PLY or OBJ files with identical topology — the form of the paper's
//! benchmark scenes: each file one key frame, read by its extension.

use super::ply::{self, PlyMesh};
use super::{Mesh, SceneError};
use std::path::Path;

/// Reads one key-frame file: PLY, or OBJ by its extension.
pub fn read_frame(path: &Path) -> Result<PlyMesh, SceneError> {
    let (data, file) = ply::read_bytes(path)?;
    parse_frame(&data, &file)
}

/// Parses one key frame's bytes: OBJ when `file` ends in `.obj`, else PLY (a file dropped onto
/// the web page arrives as bytes and a name).
pub fn parse_frame(data: &[u8], file: &str) -> Result<PlyMesh, SceneError> {
    if Path::new(file).extension().is_some_and(|e| e.eq_ignore_ascii_case("obj")) {
        super::obj::parse(data, file)
    } else {
        ply::parse(data, file)
    }
}

/// A mesh whose key frames are the given PLY or OBJ files, one per `frame_time` seconds. Every file
/// must have the first file's topology; the error names the first that differs.
pub fn key_frames(paths: &[&Path], frame_time: f32, material: usize) -> Result<Mesh, SceneError> {
    let files = paths.iter().map(|p| p.display().to_string());
    key_frames_of(files.zip(paths).map(|(f, p)| Ok((f, read_frame(p)?))), frame_time, material)
}

/// [`key_frames`] of frames parsed elsewhere, each with its file's name, in order.
pub fn key_frames_of(
    mut meshes: impl Iterator<Item = Result<(String, PlyMesh), SceneError>>,
    frame_time: f32,
    material: usize,
) -> Result<Mesh, SceneError> {
    let no_files = || SceneError::Invalid { scene: "key frames".into(), what: "no files".into() };
    let (first, base) = meshes.next().ok_or_else(no_files)??;
    let mut frames = vec![base.positions];
    for m in meshes {
        let (file, m) = m?;
        if m.indices != base.indices || m.positions.len() != frames[0].len() {
            return Err(SceneError::Invalid {
                scene: file,
                what: format!(
                    "topology differs from {first} ({} vertices / {} triangles against {} / {})",
                    m.positions.len(),
                    m.indices.len(),
                    frames[0].len(),
                    base.indices.len()
                ),
            });
        }
        frames.push(m.positions);
    }
    let name = Path::new(&first).file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    Ok(Mesh {
        name,
        indices: base.indices,
        times: (0..frames.len()).map(|k| k as f32 * frame_time).collect(),
        is_static: frames.len() == 1,
        skin: None,
        normals: Vec::new(),
        key_frames: frames,
        material,
    })
}
