//! The fuzz targets' inputs replayed on stable Rust (`tools/fuzz.sh` fuzzes them): every seed
//! (the real files of `tests/data/`, `scenes/`, `hw/` and the small ones of `fuzz/seeds/`), the
//! minimized corpus the fuzzer grew (`fuzz/corpus/`), and every input that once crashed or hung
//! a reader (`tests/data/fuzz/<target>/`, with the fix it led to in its README). Each must end
//! with a scene or an error, and a scene must keep the reader's promises (`hart::fuzzing`).

use hart::fuzzing::Target;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn files_in(dir: &Path, ext: Option<&str>) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.is_file() && p.file_name().is_some_and(|n| n != "README.md"))
        .filter(|p| ext.is_none_or(|x| p.extension().is_some_and(|e| e == x)))
        .collect();
    v.sort();
    v
}

/// The real files a target is seeded from (which the readers must accept).
fn seeds(t: Target) -> Vec<PathBuf> {
    let r = root();
    match t {
        Target::Ply => files_in(&r.join("tests/data/ply"), Some("ply")),
        Target::Gltf => files_in(&r.join("tests/data/gltf"), None),
        Target::SceneToml => files_in(&r.join("scenes"), Some("toml")),
        Target::HardwareToml => files_in(&r.join("hw"), Some("toml")),
        Target::Obj | Target::SequenceToml => vec![],
    }
    .into_iter()
    .chain(files_in(&r.join("fuzz/seeds").join(t.name()), None))
    .collect()
}

/// Everything the fuzzer found worth keeping, and every input that once failed.
fn found(t: Target) -> Vec<PathBuf> {
    let r = root();
    let mut v = files_in(&r.join("fuzz/corpus").join(t.name()), None);
    v.extend(files_in(&r.join("tests/data/fuzz").join(t.name()), None));
    v
}

/// Panics anywhere in the process while the replay runs, as libFuzzer counts them: one that a
/// reader catches (the glTF loader guards the glTF crate) still printed its message on stderr.
static PANICS: AtomicUsize = AtomicUsize::new(0);

#[test]
fn every_seed_corpus_and_regression_input_ends_in_a_scene_or_an_error() {
    std::panic::set_hook(Box::new(|info| {
        PANICS.fetch_add(1, Ordering::SeqCst);
        eprintln!("{info}");
    }));
    let mut total = 0;
    for t in Target::ALL {
        let inputs: Vec<PathBuf> = seeds(t).into_iter().chain(found(t)).collect();
        assert!(!inputs.is_empty(), "{}: no inputs", t.name());
        for p in &inputs {
            let data = std::fs::read(p).unwrap();
            let before = PANICS.load(Ordering::SeqCst);
            let r = std::panic::catch_unwind(|| t.run(&data));
            assert!(r.is_ok() && PANICS.load(Ordering::SeqCst) == before, "{}: {} panicked", t.name(), p.display());
        }
        total += inputs.len();
    }
    let _ = std::panic::take_hook();
    assert!(total >= 15, "{total} inputs");
}

/// The glTF inputs the fuzzer found are errors that say what is wrong, not the loader's
/// guard against a panic inside the glTF crate ("failed on malformed data").
#[test]
fn the_gltf_findings_are_clear_errors() {
    let dir = root().join("tests/data/fuzz/gltf");
    for p in files_in(&dir, None) {
        let data = std::fs::read(&p).unwrap();
        match hart::scene::gltf::load_slice(&data, "found.gltf", None) {
            Ok(_) => {}
            Err(e) => {
                let m = e.to_string();
                assert!(m.contains("found.gltf") && !m.contains("failed on malformed data"), "{}: {m}", p.display());
            }
        }
    }
}

/// The seeds take the readers' success paths, so that fuzzing starts from accepted input.
#[test]
fn the_real_seed_files_are_accepted() {
    use hart::scene;
    for p in seeds(Target::Ply) {
        let data = std::fs::read(&p).unwrap();
        scene::ply::parse(&data, &p.display().to_string()).unwrap();
    }
    for p in files_in(&root().join("fuzz/seeds/obj"), None) {
        scene::obj::parse(&std::fs::read(&p).unwrap(), &p.display().to_string()).unwrap();
    }
    for p in seeds(Target::Gltf) {
        scene::gltf::load_slice(&std::fs::read(&p).unwrap(), &p.display().to_string(), None).unwrap();
    }
    for p in seeds(Target::SceneToml) {
        let text = std::fs::read_to_string(&p).unwrap();
        scene::spec::SceneSpec::parse(&text, &p.display().to_string()).unwrap();
    }
    for p in seeds(Target::HardwareToml) {
        hart::model::Hw::parse(&std::fs::read_to_string(&p).unwrap(), &p.display().to_string()).unwrap();
    }
}
