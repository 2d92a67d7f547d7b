//! Cameras: a view parallel to `up` renders the scene (the camera takes another up), and every
//! broken camera — zero-length view, non-finite field, zero up, field of view outside (0°, 180°),
//! in a static camera or in an animated key, from a scene TOML, a sequence TOML or a glTF — is
//! an error that names the file and the field.

mod common;

use glam::Vec3;
use hart::golden::raygen::{view_up, Pinhole};
use hart::gpu::wavefront::GpuBackend;
use hart::render::cpu::CpuBackend;
use hart::render::{pixel_differences, Backend, FrameImage};
use hart::scene::{Camera, Scene};

/// A quarter turn about X, `(x, y, z) → (x, −z, y)`: exact in floating point (a permutation
/// with one sign), it takes the top-down view's fallback up (−Z) to +Y and its view (−Y) to −Z.
fn turn(v: Vec3) -> Vec3 {
    Vec3::new(v.x, -v.z, v.y)
}

/// The scene seen from straight above its middle (up stays the default +Y).
fn top_down(mut s: Scene) -> Scene {
    let tris = s.triangles_at(0.0);
    let (lo, hi) = tris.iter().flatten().fold((Vec3::MAX, Vec3::MIN), |(l, h), p| (l.min(*p), h.max(*p)));
    let c = (lo + hi) * 0.5;
    let eye = Vec3::new(c.x, hi.y + (hi - lo).max_element(), c.z);
    s.camera = Camera { eye: eye.into(), target: c.into(), up: [0.0, 1.0, 0.0], fov_y_deg: 50.0, keys: vec![] };
    s
}

/// The same scene turned by [`turn`], camera and light with it, so that its view is horizontal.
fn turned(s: &Scene) -> Scene {
    let mut t = s.clone();
    for m in &mut t.meshes {
        for p in m.key_frames.iter_mut().chain(m.normals.iter_mut()).flatten() {
            *p = turn(*p);
        }
    }
    let c = &mut t.camera;
    c.eye = turn(c.eye.into()).into();
    c.target = turn(c.target.into()).into();
    if let Some(l) = &mut t.light {
        l.position = turn(l.position.into()).into();
    }
    t
}

fn distinct_colours(img: &FrameImage) -> usize {
    let mut c: Vec<[u8; 3]> = img.srgb8().chunks(3).map(|p| [p[0], p[1], p[2]]).collect();
    c.sort_unstable();
    c.dedup();
    c.len()
}

#[test]
fn the_fallback_up_is_the_limit_of_a_camera_tilting_down() {
    assert_eq!(view_up(Vec3::NEG_Y, Vec3::Y), Vec3::NEG_Z);
    assert_eq!(view_up(Vec3::Y, Vec3::Y), Vec3::Z);
    // Off the parallel, `up` is kept.
    let f = Vec3::new(0.0, -1.0, -0.01).normalize();
    assert_eq!(view_up(f, Vec3::Y), Vec3::Y);
    // The image's top moves continuously into the fallback: a camera facing −Z tilted to 89.9°
    // has almost the basis of the straight-down one.
    let steep = Pinhole::new(Vec3::ZERO, Vec3::new(0.0, -1.0, -0.0017), Vec3::Y, 40.0, 8, 8);
    let down = Pinhole::new(Vec3::ZERO, Vec3::NEG_Y, Vec3::Y, 40.0, 8, 8);
    assert!((steep.up.normalize() - down.up.normalize()).length() < 1e-2, "{:?} {:?}", steep.up, down.up);
    assert!((steep.right.normalize() - down.right.normalize()).length() < 1e-2);
    assert!(down.up.is_finite() && down.right.is_finite() && down.up.length() > 0.0);
}

/// A top-down view of the cloth renders the scene, not one colour, on each backend, and equals
/// the scene turned a quarter so that the same view is horizontal. The scene stands on its
/// ground and is traced without reflections (depth 0), so that no ray reaches the sky, which
/// is not turned with the scene (its colour follows the world's Y). Allowed difference: the
/// GPU-against-twin rule (at most 1‰ of the pixels): the turn is exact, but the two views sum
/// the same products in another order (a ray direction's length, the intersection tests), so a
/// hit may move by an ulp, which can flip a shadow ray's outcome at an edge.
#[test]
fn a_top_down_view_renders_the_scene_it_sees_turned() {
    let scene = top_down(hart::scene::spec::load("cloth").unwrap()).with_ground();
    scene.validate().unwrap();
    let side = turned(&scene);
    side.validate().unwrap();
    let s = common::render_settings(160, 100, 0);
    let mut backends: Vec<Box<dyn Backend>> = vec![Box::new(CpuBackend)];
    let gpu = common::gpu();
    let exact = gpu.as_ref().map(common::exact);
    if let Some(ctx) = gpu {
        backends.push(Box::new(GpuBackend::new(ctx).unwrap()));
    }
    let mut images = Vec::new();
    for b in &mut backends {
        for f in [0, 9] {
            let down = common::render_frame(b.as_mut(), &scene, f, &s);
            let flat = common::render_frame(b.as_mut(), &side, f, &s);
            let colours = distinct_colours(&down);
            let (n, max) = pixel_differences(&down, &flat);
            eprintln!("{} frame {f}: {colours} colours; turned: {n} pixels differ (max {max})", b.label());
            assert!(colours > 50, "{} frame {f}: the top-down image has {colours} colours", b.label());
            assert!(n * 1000 <= s.pixels(), "{} frame {f}: {n} pixels differ from the turned scene", b.label());
            images.push(down);
        }
    }
    if exact == Some(true) {
        for (c, g) in images[..2].iter().zip(&images[2..]) {
            assert_eq!(pixel_differences(c, g).0, 0, "llvmpipe's top-down image differs from the CPU's");
        }
    }
}

fn load_err(path: &std::path::Path) -> String {
    hart::scene::spec::load(path.to_str().unwrap()).expect_err("a broken camera is an error").to_string()
}

/// Every broken camera of a scene TOML and of a sequence TOML is an error naming the file and
/// the field; a view parallel to `up` is not.
#[test]
fn broken_cameras_are_errors_that_name_the_file_and_field() {
    let d = common::scratch("cameras");
    let ply = common::data("ply/cloth_funnel_227.ply");
    let scene_toml = std::fs::read_to_string("scenes/cloth.toml").unwrap();
    let cases: &[(&str, &str)] = &[
        ("eye = [0.0, 1.0, 2.0]\ntarget = [0.0, 1.0, 2.0]", "camera: eye [0.0, 1.0, 2.0] and target [0.0, 1.0, 2.0] give no view direction"),
        ("eye = [0.0, nan, 2.0]\ntarget = [0.0, 0.0, 0.0]", "camera.eye = [0.0, NaN, 2.0] is not finite"),
        ("eye = [0.0, 1.0, 2.0]\ntarget = [0.0, inf, 0.0]", "camera.target = [0.0, inf, 0.0] is not finite"),
        ("eye = [0.0, 1.0, 2.0]\ntarget = [0.0, 0.0, 0.0]\nup = [0.0, 0.0, 0.0]", "camera.up is the zero vector"),
        ("eye = [0.0, 1.0, 2.0]\ntarget = [0.0, 0.0, 0.0]\nfov_y_deg = 180.0", "camera.fov_y_deg = 180 is outside (0, 180) degrees"),
        ("eye = [0.0, 1.0, 2.0]\ntarget = [0.0, 0.0, 0.0]\nfov_y_deg = 0.0", "camera.fov_y_deg = 0 is outside (0, 180) degrees"),
        ("eye = [0.0, 1.0, 2.0]\ntarget = [0.0, 0.0, 0.0]\nfov_y_deg = -30.0", "camera.fov_y_deg = -30 is outside (0, 180) degrees"),
        (
            "eye = [0.0, 1.0, 2.0]\ntarget = [0.0, 0.0, 0.0]\nkeys = [{ time = 0.0, eye = [0.0, 1.0, 2.0], target = [0.0, 0.0, 0.0] }, { time = 1.0, eye = [1.0, 1.0, 1.0], target = [1.0, 1.0, 1.0] }]",
            "camera.keys[1]: eye [1.0, 1.0, 1.0] and target [1.0, 1.0, 1.0] give no view direction",
        ),
        (
            "eye = [0.0, 1.0, 2.0]\ntarget = [0.0, 0.0, 0.0]\nkeys = [{ time = 0.0, eye = [0.0, 1.0, 2.0], target = [0.0, 0.0, 0.0] }, { time = 1.0, eye = [nan, 1.0, 1.0], target = [1.0, 1.0, 1.0] }]",
            "camera.keys[1].eye = [NaN, 1.0, 1.0] is not finite",
        ),
        (
            "eye = [0.0, 1.0, 2.0]\ntarget = [0.0, 0.0, 0.0]\nkeys = [{ time = 1.0, eye = [0.0, 1.0, 2.0], target = [0.0, 0.0, 0.0] }, { time = 1.0, eye = [1.0, 1.0, 1.0], target = [0.0, 0.0, 0.0] }]",
            "camera.keys[1].time = 1 does not increase on the previous key's",
        ),
    ];
    for (i, (camera, want)) in cases.iter().enumerate() {
        let camera =
            if camera.contains("fov_y_deg") { camera.to_string() } else { format!("{camera}\nfov_y_deg = 45.0") };
        // A sequence TOML.
        let seq = d.join(format!("seq{i}.toml"));
        let text = format!("[sequence]\nfiles = [{:?}]\nfps = 24.0\n\n[camera]\n{camera}\n", ply.to_str().unwrap());
        std::fs::write(&seq, text).unwrap();
        let e = load_err(&seq);
        assert!(e.starts_with(seq.to_str().unwrap()), "{e}");
        assert!(e.contains(want), "sequence case {i}: {e}\n  wanted: {want}");
        // A scene TOML: the built-in cloth with this camera.
        let scene = d.join(format!("scene{i}.toml"));
        let (head, _) = scene_toml.split_once("[camera]").expect("scenes/cloth.toml has a [camera] table");
        let rest = scene_toml.split_once("[camera]").unwrap().1;
        let tail = rest.find("\n[").map_or("", |k| &rest[k..]);
        std::fs::write(&scene, format!("{head}[camera]\n{camera}\n{tail}")).unwrap();
        let e = load_err(&scene);
        assert!(e.starts_with(scene.to_str().unwrap()), "{e}");
        assert!(e.contains(want), "scene case {i}: {e}\n  wanted: {want}");
    }
    // Straight down with the default up: a valid camera.
    let seq = d.join("down.toml");
    let text = format!(
        "[sequence]\nfiles = [{:?}]\nfps = 24.0\n\n[camera]\neye = [0.0, 3.0, 0.0]\ntarget = [0.0, 0.0, 0.0]\nfov_y_deg = 45.0\n",
        ply.to_str().unwrap()
    );
    std::fs::write(&seq, text).unwrap();
    hart::scene::spec::load(seq.to_str().unwrap()).expect("a top-down camera is valid");
}

/// A glTF's perspective camera with a field of view outside (0°, 180°), or on a node of zero
/// scale (no view direction), is an error naming the file and the node.
#[test]
fn broken_gltf_cameras_are_errors_that_name_the_node() {
    let d = common::scratch("gltf-cameras");
    let text = std::fs::read_to_string(common::data("gltf/SimpleSkin.gltf")).unwrap();
    let mut doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    let camera_node = doc["nodes"].as_array().unwrap().len();
    doc["nodes"].as_array_mut().unwrap().push(serde_json::json!({ "camera": 0, "translation": [0.0, 0.5, 3.0] }));
    doc["scenes"][0]["nodes"].as_array_mut().unwrap().push(camera_node.into());
    let with = |yfov: f64, scale: f64| {
        let mut d2 = doc.clone();
        d2["cameras"] = serde_json::json!([{ "type": "perspective", "perspective": { "yfov": yfov, "znear": 0.01 } }]);
        d2["nodes"][camera_node]["scale"] = serde_json::json!([scale, scale, scale]);
        d2
    };
    let good = d.join("good.gltf");
    std::fs::write(&good, serde_json::to_string(&with(0.8, 1.0)).unwrap()).unwrap();
    hart::scene::spec::load(good.to_str().unwrap()).expect("the camera node loads");
    for (name, yfov, scale, want) in
        [("wide.gltf", 3.3, 1.0, "camera.fov_y_deg = 189"), ("zero.gltf", 0.8, 0.0, "give no view direction")]
    {
        let p = d.join(name);
        std::fs::write(&p, serde_json::to_string(&with(yfov, scale)).unwrap()).unwrap();
        let e = load_err(&p);
        assert!(e.contains(p.to_str().unwrap()), "{e}");
        assert!(e.contains(&format!("node {camera_node}'s perspective camera")), "{e}");
        assert!(e.contains(want), "{e}\n  wanted: {want}");
    }
}
