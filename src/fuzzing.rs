//! The fuzz targets' bodies (`fuzz/fuzz_targets/*.rs` call them; `tests/fuzz_regressions.rs`
//! replays the corpora and the regression files through them on stable Rust). Each reads one
//! input format from bytes and checks what the reader promises of a success: an error is fine,
//! a panic, a hang or a success that breaks the promise is a bug.

use crate::scene::{self, Scene};

/// The formats hart reads, one fuzz target each.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    Ply,
    Obj,
    Gltf,
    SceneToml,
    SequenceToml,
    HardwareToml,
}

impl Target {
    pub const ALL: [Target; 6] =
        [Target::Ply, Target::Obj, Target::Gltf, Target::SceneToml, Target::SequenceToml, Target::HardwareToml];

    /// The target's name: its file in `fuzz/fuzz_targets/` and its folders under `fuzz/corpus/`
    /// and `tests/data/fuzz/`.
    pub fn name(self) -> &'static str {
        match self {
            Target::Ply => "ply",
            Target::Obj => "obj",
            Target::Gltf => "gltf",
            Target::SceneToml => "scene_toml",
            Target::SequenceToml => "sequence_toml",
            Target::HardwareToml => "hardware_toml",
        }
    }

    /// Runs one input; panics (the fuzzer's finding) when a success breaks its promise.
    pub fn run(self, data: &[u8]) {
        match self {
            Target::Ply => ply(data),
            Target::Obj => obj(data),
            Target::Gltf => gltf(data),
            Target::SceneToml => scene_toml(data),
            Target::SequenceToml => sequence_toml(data),
            Target::HardwareToml => hardware_toml(data),
        }
    }
}

/// A mesh the loaders accept: finite positions and every index inside the vertex list.
fn check_mesh(what: &str, positions: &[glam::Vec3], indices: &[[u32; 3]]) {
    assert!(positions.iter().all(|p| p.is_finite()), "{what}: accepted a non-finite position");
    let n = positions.len() as u32;
    assert!(indices.iter().flatten().all(|&i| i < n), "{what}: accepted an index past the vertices");
}

/// A scene a loader accepts is valid and its triangles can be read at any time.
fn check_scene(what: &str, s: &Scene) {
    if let Err(e) = s.validate() {
        panic!("{what}: accepted a scene that does not validate: {e}");
    }
    for t in [0.0, 0.5 * s.duration_s, s.duration_s] {
        let tris = s.triangles_at(t);
        assert_eq!(tris.len(), s.triangle_count(), "{what}: triangle count");
    }
}

pub fn ply(data: &[u8]) {
    if let Ok(m) = scene::ply::parse(data, "fuzz.ply") {
        check_mesh("ply", &m.positions, &m.indices);
    }
}

pub fn obj(data: &[u8]) {
    if let Ok(m) = scene::obj::parse(data, "fuzz.obj") {
        check_mesh("obj", &m.positions, &m.indices);
    }
}

pub fn gltf(data: &[u8]) {
    if let Ok(s) = scene::gltf::load_slice(data, "fuzz.glb", None) {
        check_scene("gltf", &s);
    }
}

/// The largest scene the scene-TOML target generates: larger ones are refused by the size check
/// (which is what is fuzzed there), not built at sanitizer speed.
const FUZZ_MAX_TRIANGLES: u64 = 200_000;

/// A scene TOML: parsed and, up to `FUZZ_MAX_TRIANGLES`, generated.
pub fn scene_toml(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(spec) = scene::spec::SceneSpec::parse(text, "fuzz.toml") {
        if let Ok(s) = spec.generate_within(FUZZ_MAX_TRIANGLES) {
            check_scene("scene toml", &s);
        }
    }
}

/// A sequence TOML whose files do not exist: its own fields are what is fuzzed.
pub fn sequence_toml(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(s) = scene::sequence::load_spec(text, "/nonexistent/fuzz.toml") {
        check_scene("sequence toml", &s);
    }
}

/// The hardware file: an accepted one gives a valid unit and a finite timing model.
pub fn hardware_toml(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(hw) = crate::model::Hw::parse(text, "fuzz.toml") {
        if let Err(e) = hw.unit_config().validate() {
            panic!("hardware toml: accepted a unit that does not validate: {e}");
        }
        let cycles = hw.memory_latency_cycles();
        assert!(cycles.is_finite() && cycles >= 0.0, "hardware toml: memory latency {cycles} cycles");
    }
}
