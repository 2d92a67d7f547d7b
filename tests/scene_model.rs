//! The animated-scene model: the built-in scenes, animation sampling, validation.

use glam::Vec3;
use hart::scene::{self, hash::scene_hash, KeySample, Mesh, Scene, SceneError};

/// The paper's triangle counts (§4.1): Cloth 92K, Fairy 174K, Dragon 252K, Lion 1.6M.
const PAPER: [(&str, usize); 4] = [("cloth", 92_000), ("fairy", 174_000), ("dragon", 252_000), ("lion", 1_600_000)];

#[test]
fn builtin_scenes_match_the_paper_and_the_contract() {
    for (name, tris) in PAPER {
        let s = scene::spec::load(name).unwrap();
        let n = s.triangle_count() as f64;
        assert!((n / tris as f64 - 1.0).abs() <= 0.05, "{name}: {n} triangles, paper {tris}");
        assert!(s.key_frame_count() >= 16, "{name}: {} key frames", s.key_frame_count());
        assert!(s.duration_s >= 2.0, "{name}: {} s", s.duration_s);
        assert!(s.light.is_some(), "{name}: no light");
        assert!(s.materials.iter().any(|(_, m)| m.reflectivity > 0.0), "{name}: nothing reflective");
        assert!(s.meshes.iter().any(|m| !m.is_static), "{name}: nothing moves");
        // Every animated mesh really moves between its first and last key frame.
        for m in s.meshes.iter().filter(|m| !m.is_static) {
            assert!(m.key_frames.len() >= 2);
            assert_ne!(m.key_frames[0], *m.key_frames.last().unwrap(), "{name}/{}", m.name);
        }
        // Static meshes have one key frame.
        assert!(s.meshes.iter().filter(|m| m.is_static).all(|m| m.key_frames.len() == 1));
        s.validate().unwrap();
    }
}

#[test]
fn the_camera_sees_the_scene() {
    // The camera looks at the middle of the scene's bounds at t = 0.
    for (name, _) in PAPER.iter().take(3) {
        let s = scene::spec::load(name).unwrap();
        let (eye, target, _, _) = s.camera_at(0.0);
        let tris = s.triangles_at(0.0);
        let (lo, hi) = tris.iter().flatten().fold((Vec3::MAX, Vec3::MIN), |(a, b), &p| (a.min(p), b.max(p)));
        let centre = (lo + hi) * 0.5;
        let dir = (target - eye).normalize();
        let to_centre = (centre - eye).normalize();
        assert!(dir.dot(to_centre) > 0.9, "{name}: camera looks away from the scene ({dir} vs {to_centre})");
        assert!(!(eye.cmpge(lo).all() && eye.cmple(hi).all()) || *name == "fairy", "{name}: eye inside the bounds");
    }
}

#[test]
fn generation_is_deterministic() {
    for (name, _) in PAPER {
        let a = scene_hash(&scene::spec::load(name).unwrap());
        let b = scene_hash(&scene::spec::load(name).unwrap());
        assert_eq!(a, b, "{name}");
    }
    // A different seed gives different bytes.
    let mut spec = scene::spec::resolve("dragon").unwrap();
    let a = scene_hash(&spec.generate().unwrap());
    spec.seed += 1;
    assert_ne!(a, scene_hash(&spec.generate().unwrap()));
}

#[test]
fn name_and_path_resolve_to_the_same_scene() {
    let dir = env!("CARGO_MANIFEST_DIR");
    for name in ["cloth", "fairy"] {
        let by_name = scene::spec::load(name).unwrap();
        let by_path = scene::spec::load(&format!("{dir}/scenes/{name}.toml")).unwrap();
        assert_eq!(scene_hash(&by_name), scene_hash(&by_path));
        assert_eq!(by_name.camera, by_path.camera);
    }
    let e = scene::spec::load("no-such-scene").unwrap_err().to_string();
    assert!(e.contains("no-such-scene") && e.contains("cloth"), "{e}");
    let e = scene::spec::load("/nonexistent/x.toml").unwrap_err().to_string();
    assert!(e.contains("/nonexistent/x.toml"), "{e}");
}

#[test]
fn bad_scene_descriptions_are_errors() {
    let text = scene::spec::BUILTIN[0].1;
    let e = scene::spec::SceneSpec::parse(&text.replace("grid = 204", "grid = \"x\""), "t.toml")
        .unwrap()
        .generate()
        .unwrap_err()
        .to_string();
    assert!(e.contains("params") && e.contains("grid"), "{e}");
    let e = scene::spec::SceneSpec::parse(&text.replace("[materials.sheet]", "[materials.other]"), "t.toml")
        .unwrap()
        .generate()
        .unwrap_err()
        .to_string();
    assert!(e.contains("'sheet'"), "{e}");
    let e = scene::spec::SceneSpec::parse(&text.replace("generator = \"cloth\"", "generator = \"nope\""), "t.toml")
        .unwrap()
        .generate()
        .unwrap_err()
        .to_string();
    assert!(e.contains("nope"), "{e}");
    assert!(scene::spec::SceneSpec::parse("name = 1", "t.toml").unwrap_err().to_string().contains("t.toml"));
    // Sizes that would end the process in an allocation are refused before generating, for
    // every generator (the fuzzer's scene-TOML target keeps to what these checks allow).
    let huge = [
        (0, "grid = 204", "grid = 2000000", "2·grid²"),
        (0, "key_frames = 24", "key_frames = 4000000000", "key frames"),
        (1, "terrain_grid = 180", "terrain_grid = 1000000", "terrain_grid"),
        (1, "trees = 42", "trees = 4000000000", "trees"),
        (2, "fragments = 96", "fragments = 4000000000", "fragments"),
        (2, "bump_octaves = 6", "bump_octaves = 4000000000", "bump_octaves"),
        (3, "body_rings = 795", "body_rings = 100000", "body_segments"),
    ];
    for (i, from, to, what) in huge {
        let text = scene::spec::BUILTIN[i].1;
        assert!(text.contains(from), "{from} in {}", scene::spec::BUILTIN[i].0);
        let spec = scene::spec::SceneSpec::parse(&text.replace(from, to), "t.toml").unwrap();
        let e = spec.generate().unwrap_err().to_string();
        assert!(e.contains(what), "{to}: {e}");
    }
}

#[test]
fn sampling_at_and_between_key_frames() {
    let times = [0.0, 0.5, 1.0, 2.0];
    assert_eq!(KeySample::at(&times, -1.0), KeySample { k0: 0, k1: 0, w: 0.0 });
    assert_eq!(KeySample::at(&times, 0.0), KeySample { k0: 0, k1: 0, w: 0.0 });
    assert_eq!(KeySample::at(&times, 0.5), KeySample { k0: 1, k1: 1, w: 0.0 });
    assert_eq!(KeySample::at(&times, 0.75), KeySample { k0: 1, k1: 2, w: 0.5 });
    assert_eq!(KeySample::at(&times, 1.5), KeySample { k0: 2, k1: 3, w: 0.5 });
    assert_eq!(KeySample::at(&times, 2.0), KeySample { k0: 3, k1: 3, w: 0.0 });
    assert_eq!(KeySample::at(&times, 9.0), KeySample { k0: 3, k1: 3, w: 0.0 });
    assert_eq!(KeySample::at(&[0.3], 5.0), KeySample { k0: 0, k1: 0, w: 0.0 });

    // Positions at a key time are that key frame exactly; between keys, the lerp.
    let s = scene::spec::load("cloth").unwrap();
    let m = &s.meshes[0];
    for k in [0, 5, m.times.len() - 1] {
        assert_eq!(m.positions_at(m.times[k]), m.key_frames[k]);
    }
    let (t0, t1) = (m.times[3], m.times[4]);
    let mid = m.positions_at(0.5 * (t0 + t1));
    for (i, p) in mid.iter().enumerate().step_by(997) {
        let (a, b) = (m.key_frames[3][i], m.key_frames[4][i]);
        let want = a + 0.5 * (b - a);
        assert!((*p - want).abs().max_element() <= 1e-6 * (1.0 + a.abs().max_element()), "vertex {i}");
        assert!(p.cmpge(a.min(b) - 1e-6).all() && p.cmple(a.max(b) + 1e-6).all());
    }
}

fn tiny() -> Scene {
    let mesh = Mesh {
        name: "tri".into(),
        indices: vec![[0, 1, 2], [0, 0, 0]], // a degenerate triangle is legal
        key_frames: vec![vec![Vec3::ZERO, Vec3::X, Vec3::Y]; 2],
        times: vec![0.0, 1.0],
        material: 0,
        is_static: false,
        skin: None,
        normals: Vec::new(),
    };
    let mut s = Scene {
        name: "tiny.toml".into(),
        meshes: vec![mesh],
        materials: vec![("m".into(), scene::Material { base_color: [1.0; 3], reflectivity: 0.0 })],
        camera: scene::spec::resolve("cloth").unwrap().camera,
        light: None,
        duration_s: 1.0,
    };
    s.validate().unwrap();
    s.camera.keys.clear();
    s
}

#[test]
fn every_validation_error_names_the_mesh_and_element() {
    let check = |f: &dyn Fn(&mut Scene), want: &dyn Fn(&SceneError) -> bool, text: &str| {
        let mut s = tiny();
        f(&mut s);
        let e = s.validate().unwrap_err();
        assert!(want(&e), "{e:?}");
        let msg = e.to_string();
        assert!(msg.contains("tiny.toml") && msg.contains(text), "{msg}");
    };
    check(
        &|s| s.meshes[0].key_frames[1][2].y = f32::NAN,
        &|e| matches!(e, SceneError::NonFinite { key_frame: 1, vertex: 2, .. }),
        "vertex 2",
    );
    check(
        &|s| s.meshes[0].key_frames[0][1].x = f32::INFINITY,
        &|e| matches!(e, SceneError::NonFinite { key_frame: 0, vertex: 1, .. }),
        "'tri'",
    );
    check(
        &|s| s.meshes[0].indices[1] = [0, 1, 3],
        &|e| matches!(e, SceneError::IndexOutOfRange { triangle: 1, index: 3, .. }),
        "triangle 1",
    );
    check(
        &|s| s.meshes[0].key_frames[1].push(Vec3::ONE),
        &|e| matches!(e, SceneError::KeyFrameVertexCount { key_frame: 1, found: 4, .. }),
        "key frame 1",
    );
    check(&|s| s.meshes[0].indices.clear(), &|e| matches!(e, SceneError::NoTriangles { .. }), "'tri'");
    check(
        &|s| s.meshes[0].times[1] = 0.0,
        &|e| matches!(e, SceneError::TimesNotIncreasing { key_frame: 1, .. }),
        "key-frame time 1",
    );
    check(&|s| s.meshes[0].times[1] = f32::NAN, &|e| matches!(e, SceneError::TimesNotIncreasing { .. }), "'tri'");
    check(&|s| s.meshes[0].times.pop().map(|_| ()).unwrap(), &|e| matches!(e, SceneError::TimeCount { .. }), "'tri'");
    check(&|s| s.meshes[0].material = 4, &|e| matches!(e, SceneError::NoSuchMaterial { material: 4, .. }), "'tri'");
    check(&|s| s.meshes[0].key_frames.clear(), &|e| matches!(e, SceneError::NoKeyFrames { .. }), "'tri'");
}
