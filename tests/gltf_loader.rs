//! glTF and OBJ content: the sample assets load with their sizes, animations move what they
//! should (morph weights as an independent computation says, skinning as its twin computes, on
//! the GPU bit for bit), and broken files give errors that name them, never a panic.

mod common;

use glam::{Mat4, Vec3};
use hart::bvh::{build, BuildParams};
use hart::golden::gtu;
use hart::gpu::gtu::GpuGtu;
use hart::scene::{gltf, rng::Rng, spec};
use std::sync::Arc;

// Copies of the shared sample assets with their licences (tests/data/README.md); paths relative
// to the package root, where cargo runs the tests.
const FOX: &str = "tests/data/gltf/Fox.glb";
const MORPH: &str = "tests/data/gltf/MorphStressTest.gltf";
const SKIN: &str = "tests/data/gltf/SimpleSkin.gltf";

fn bounds(p: &[Vec3]) -> (Vec3, Vec3) {
    p.iter().fold((Vec3::MAX, Vec3::MIN), |(l, h), q| (l.min(*q), h.max(*q)))
}

#[test]
fn sample_assets_load_with_their_sizes_and_animations() {
    let fox = spec::load(FOX).unwrap();
    assert_eq!((fox.triangle_count(), fox.vertex_count()), (576, 1728));
    assert_eq!(gltf::animation_names(FOX).unwrap(), ["Survey", "Walk", "Run"]);
    assert!(fox.meshes[0].skin.is_some() && !fox.meshes[0].is_static);
    let skin = spec::load(SKIN).unwrap();
    assert_eq!((skin.triangle_count(), skin.vertex_count()), (8, 10));
    let morph = spec::load(MORPH).unwrap();
    assert!(morph.meshes.iter().all(|m| !m.is_static), "both primitives are morph-animated");
    for s in [&fox, &skin, &morph] {
        assert!(s.light.is_some());
        s.validate().unwrap();
    }
    // Choosing an animation changes the motion; a wrong name lists the right ones.
    let walk = spec::load_with(FOX, Some("Walk")).unwrap();
    let by_index = spec::load_with(FOX, Some("1")).unwrap();
    assert_eq!(hart::scene::hash::scene_hash(&walk), hart::scene::hash::scene_hash(&by_index));
    assert_ne!(hart::scene::hash::scene_hash(&walk), hart::scene::hash::scene_hash(&fox));
    let e = spec::load_with(FOX, Some("Dance")).unwrap_err().to_string();
    assert!(e.contains("Fox.glb") && e.contains("Walk"), "{e}");
}

#[test]
fn the_fox_walks() {
    let s = spec::load_with(FOX, Some("Walk")).unwrap();
    let m = &s.meshes[0];
    let (a, b) = (bounds(&m.positions_at(0.0)), bounds(&m.positions_at(0.4)));
    assert!((a.0 - b.0).abs().max_element() > 1.0 || (a.1 - b.1).abs().max_element() > 1.0, "{a:?} {b:?}");
    // Skinning with identity joint matrices gives the rest pose scaled by the weight sum.
    let sk = m.skin.as_ref().unwrap();
    let id = vec![Mat4::IDENTITY.to_cols_array(); sk.joint_count()];
    let rest = &m.key_frames[0];
    let back = sk.apply(rest, &id);
    for ((p, q), w) in rest.iter().zip(&back).zip(&sk.weights) {
        let wsum: f32 = w.iter().sum();
        assert!((*p * wsum - *q).abs().max_element() <= 1e-5 * p.abs().max_element().max(1.0), "{p} {q}");
    }
}

/// MorphStressTest: the morphed mesh at sample times equals base + Σ w(t) target, with w(t)
/// read from the file and interpolated here in f64, transformed by the node's matrix.
#[test]
fn morph_weights_move_vertices_as_the_file_says() {
    let (doc, buffers, _) = ::gltf::import(MORPH).unwrap();
    let get = |b: ::gltf::Buffer| Some(&buffers[b.index()].0[..]);
    let anim = doc.animations().next().unwrap();
    let ch =
        anim.channels().find(|c| c.target().property() == ::gltf::animation::Property::MorphTargetWeights).unwrap();
    let node = ch.target().node();
    let r = ch.reader(get);
    let times: Vec<f32> = r.read_inputs().unwrap().collect();
    let w: Vec<f32> = match r.read_outputs().unwrap() {
        ::gltf::animation::util::ReadOutputs::MorphTargetWeights(x) => x.into_f32().collect(),
        _ => unreachable!(),
    };
    let nt = w.len() / times.len();
    let mesh = node.mesh().unwrap();
    // The primitive whose targets move it (the bars; the other is the base plate).
    let (pi, prim) = mesh
        .primitives()
        .enumerate()
        .max_by_key(|(_, p)| {
            let r = p.reader(get);
            r.read_morph_targets()
                .map(|(t, _, _)| t.map_or(0, |it| it.filter(|v| *v != [0.0; 3]).count()))
                .sum::<usize>()
        })
        .unwrap();
    let pr = prim.reader(get);
    let base: Vec<Vec3> = pr.read_positions().unwrap().map(Vec3::from).collect();
    let targets: Vec<Vec<Vec3>> =
        pr.read_morph_targets().map(|(p, _, _)| p.unwrap().map(Vec3::from).collect()).collect();
    assert_eq!(targets.len(), nt);
    let scene = spec::load(MORPH).unwrap();
    let ours = &scene.meshes[pi];
    assert_eq!(ours.vertex_count(), base.len());
    let world = Mat4::from_cols_array_2d(&node.transform().matrix()); // a root node
    let mut moved = 0;
    for k in [0usize, 17, 45, 60, 90, 120, 200] {
        let t = k as f32 / 30.0;
        let i = times.partition_point(|&x| x <= t).clamp(1, times.len() - 1);
        let u = ((t - times[i - 1]) as f64 / (times[i] - times[i - 1]) as f64).clamp(0.0, 1.0);
        let wt: Vec<f64> = (0..nt).map(|j| w[(i - 1) * nt + j] as f64 * (1.0 - u) + w[i * nt + j] as f64 * u).collect();
        let got = ours.positions_at(t);
        for (v, g) in got.iter().enumerate() {
            let mut p = base[v].as_dvec3();
            for j in 0..nt {
                p += targets[j][v].as_dvec3() * wt[j];
            }
            let want = world.as_dmat4().transform_point3(p);
            assert!((g.as_dvec3() - want).abs().max_element() < 1e-4, "t {t} vertex {v}: {g} against {want}");
        }
        moved += (got != ours.positions_at(0.0)) as usize;
    }
    assert!(moved >= 4, "the weights animation moves the mesh");
}

/// The GPU's skinning and morph key frames against the twins: positions and the records made
/// from them bit for bit, over frames of each asset.
#[test]
fn gpu_skinning_equals_its_twin() {
    let Some(ctx) = common::gpu() else { return };
    for (file, anim) in [(FOX, Some("Run")), (SKIN, None), (MORPH, None)] {
        let s = spec::load_with(file, anim).unwrap();
        let mut g = GpuGtu::new(&ctx, &s).unwrap();
        let bvh = Arc::new(build(&s.triangles_at(0.0), &BuildParams::default()));
        for f in [0u32, 1, 7, 20, 41] {
            let t = f as f32 / 30.0;
            g.update(&ctx, &s, t, 1, &bvh).unwrap();
            let want: Vec<[f32; 3]> = s.meshes.iter().flat_map(|m| m.positions_at(t)).map(|p| p.to_array()).collect();
            let got = g.read_positions(&ctx).unwrap();
            let bits = |v: &[[f32; 3]]| v.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&got), bits(&want), "{file} frame {f}: positions");
            let mut b = (*bvh).clone();
            let (prims, _) = gtu::update(&mut b, &s.triangles_at(t));
            let (_, gp, _) = g.read_tree(&ctx).unwrap();
            assert_eq!(gp, prims, "{file} frame {f}: primAABBs");
        }
    }
}

/// The error of loading `p` (a load that succeeds fails the test without printing the scene).
fn load_err(p: &str) -> String {
    match spec::load(p) {
        Ok(_) => panic!("{p} loaded"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn broken_gltf_and_obj_files_are_clear_errors() {
    let d = common::scratch("gltf_errors");
    let text = std::fs::read_to_string(SKIN).unwrap();
    let cases = [
        ("missing_buffer.gltf", text.replacen("data:application/gltf-buffer;base64,", "missing.bin#", 1), "buffers"),
        ("lines.gltf", text.replacen("\"attributes\"", "\"mode\" : 1, \"attributes\"", 1), "mode"),
        ("not_json.gltf", "{ this is not json".to_string(), "glTF"),
    ];
    for (name, body, needle) in cases {
        let p = d.join(name);
        std::fs::write(&p, body).unwrap();
        let e = load_err(p.to_str().unwrap());
        assert!(e.contains(name) && e.contains(needle), "{name}: {e}");
    }
    let glb = std::fs::read(FOX).unwrap();
    let p = d.join("truncated.glb");
    std::fs::write(&p, &glb[..glb.len() / 2]).unwrap();
    assert!(load_err(p.to_str().unwrap()).contains("truncated.glb"));
    // OBJ: good, a bad index, a NaN, and a sequence whose topology changes.
    let good = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3 4\n";
    std::fs::write(d.join("a_0.obj"), good).unwrap();
    std::fs::write(d.join("a_1.obj"), good.replace("v 1 1 0", "v 1 1 0.5")).unwrap();
    let s = spec::load(d.join("a_*.obj").to_str().unwrap()).unwrap();
    assert_eq!((s.triangle_count(), s.key_frame_count()), (2, 2), "a quad is two triangles");
    std::fs::write(d.join("bad_index.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n").unwrap();
    let e = load_err(d.join("bad_index.obj").to_str().unwrap());
    assert!(e.contains("bad_index.obj"), "{e}");
    std::fs::write(d.join("nan.obj"), "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let e = load_err(d.join("nan.obj").to_str().unwrap());
    assert!(e.contains("nan.obj") && e.contains("finite"), "{e}");
    std::fs::write(d.join("b_0.obj"), good).unwrap();
    std::fs::write(d.join("b_1.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let e = load_err(d.join("b_*.obj").to_str().unwrap());
    assert!(e.contains("b_1.obj") && e.contains("topology"), "names the first file that differs: {e}");
    // A sequence TOML with its own frame rate.
    std::fs::write(d.join("seq.toml"), "[sequence]\nfiles = [\"a_0.obj\", \"a_1.obj\"]\nfps = 10.0\n").unwrap();
    let s = spec::load(d.join("seq.toml").to_str().unwrap()).unwrap();
    assert_eq!(s.meshes[0].times, [0.0, 0.1]);
}

/// Random byte mutations of real glTF, GLB and OBJ files: every one loads or is an error.
#[test]
fn mutated_files_never_panic() {
    let d = common::scratch("gltf_fuzz");
    let mut rng = Rng::new(77);
    let seeds: Vec<(&str, Vec<u8>)> = vec![
        ("gltf", std::fs::read(SKIN).unwrap()),
        ("glb", std::fs::read(FOX).unwrap()),
        ("obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 1\nf 1 2 3\nf 2 4 3\n".to_vec()),
    ];
    let (mut ok, mut errors) = (0, 0);
    for round in 0..150 {
        for (ext, seed) in &seeds {
            let mut b = seed.clone();
            for _ in 0..1 + (rng.next_u64() % 8) {
                let i = (rng.next_u64() % b.len() as u64) as usize;
                match rng.next_u64() % 4 {
                    0 => b[i] = rng.next_u64() as u8,
                    1 => b[i] ^= 1 << (rng.next_u64() % 8),
                    2 => b.truncate(i.max(1)),
                    _ => b.insert(i, b"0-9e[]{}\","[(rng.next_u64() % 10) as usize]),
                }
            }
            let p = d.join(format!("m{round}.{ext}"));
            std::fs::write(&p, &b).unwrap();
            match std::panic::catch_unwind(|| spec::load(p.to_str().unwrap())) {
                Ok(Ok(_)) => ok += 1,
                Ok(Err(e)) => {
                    assert!(e.to_string().contains(&format!("m{round}.{ext}")), "{e}");
                    errors += 1
                }
                Err(_) => panic!("loading {} panicked", p.display()),
            }
        }
    }
    eprintln!("{ok} mutated files loaded, {errors} were errors");
    assert!(errors > 100);
}

/// A file's own perspective camera and point light (KHR_lights_punctual) are used.
#[test]
fn the_files_camera_and_light_are_used() {
    let d = common::scratch("gltf_camera");
    let json = r#"{
      "asset": { "version": "2.0" },
      "extensionsUsed": ["KHR_lights_punctual"],
      "extensions": { "KHR_lights_punctual": { "lights": [ { "type": "point", "intensity": 0.75 } ] } },
      "scene": 0,
      "scenes": [ { "nodes": [0, 1, 2] } ],
      "nodes": [
        { "mesh": 0 },
        { "camera": 0, "translation": [0.25, 0.5, 4.0] },
        { "translation": [1.0, 6.0, 2.0], "extensions": { "KHR_lights_punctual": { "light": 0 } } }
      ],
      "cameras": [ { "type": "perspective", "perspective": { "yfov": 0.5, "znear": 0.1 } } ],
      "meshes": [ { "primitives": [ { "attributes": { "POSITION": 0 } } ] } ],
      "accessors": [ { "bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                       "min": [0, 0, 0], "max": [1, 1, 0] } ],
      "bufferViews": [ { "buffer": 0, "byteLength": 36 } ],
      "buffers": [ { "byteLength": 36,
                     "uri": "data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAA" } ]
    }"#;
    let p = d.join("cam.gltf");
    std::fs::write(&p, json).unwrap();
    let s = spec::load(p.to_str().unwrap()).unwrap();
    assert_eq!(s.triangle_count(), 1);
    assert!(s.meshes[0].is_static, "nothing animates it");
    assert_eq!(s.camera.eye, [0.25, 0.5, 4.0]);
    assert_eq!(s.camera.target, [0.25, 0.5, 3.0], "looks down its -z");
    assert!((s.camera.fov_y_deg - 0.5f32.to_degrees()).abs() < 1e-4);
    let l = s.light.unwrap();
    assert_eq!(l.position, [1.0, 6.0, 2.0]);
    assert_eq!(l.intensity, 0.75);
}
