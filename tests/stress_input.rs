//! Stress catalogue, limits and bad input:
//! - a mesh of more than 4M triangles, whose triAccels pass the 128 MiB storage binding limit:
//!   accepted, its arrays split across bindings;
//! - input files with NaN, infinities and out-of-range indices, in every format the loaders
//!   read: `hart render` exits with status 2 and a message naming the file and the element, and
//!   never panics.

mod common;

use glam::Vec3;
use hart::gpu::gtu::GpuGtu;
use hart::scene::{Camera, Material, Mesh, Scene};
use std::path::Path;
use std::process::Command;

/// A flat grid of `2 n m` triangles.
fn grid_scene(n: u32, m: u32) -> Scene {
    let mut v = Vec::with_capacity(((n + 1) * (m + 1)) as usize);
    for j in 0..=m {
        for i in 0..=n {
            v.push(Vec3::new(i as f32, j as f32, 0.0));
        }
    }
    let mut idx = Vec::with_capacity((2 * n * m) as usize);
    for j in 0..m {
        for i in 0..n {
            let a = j * (n + 1) + i;
            idx.push([a, a + 1, a + n + 2]);
            idx.push([a, a + n + 2, a + n + 1]);
        }
    }
    Scene {
        name: "grid".into(),
        meshes: vec![Mesh::new_static("grid", idx, v, 0)],
        materials: vec![("m".into(), Material { base_color: [0.5; 3], reflectivity: 0.0 })],
        camera: Camera { eye: [0.0, 0.0, 10.0], target: [0.0; 3], up: [0.0, 1.0, 0.0], fov_y_deg: 40.0, keys: vec![] },
        light: None,
        duration_s: 1.0,
    }
}

/// A mesh whose triAccels pass one storage binding (2,048 triangles over 2^22 at 128 MiB) is
/// accepted: its arrays are split across bindings (`gpu::pages`; such a scene is rendered and
/// compared with the CPU in tests/stress_scale.rs, and what no number of bindings holds is
/// refused by name in tests/gpu_pages.rs).
#[test]
fn more_than_4m_triangles_are_split_across_bindings() {
    let Some(ctx) = common::gpu() else { return };
    let limit = ctx.summary.max_storage_buffer_binding_size;
    let max = (limit / 32) as u32;
    eprintln!("binding limit {} MiB: {max} triangles' records per binding", limit >> 20);
    let over = grid_scene(max / 2 / 1024 + 1, 1024);
    assert!(over.triangle_count() as u64 * 32 > limit);
    GpuGtu::new(&ctx, &over).expect("a scene past one binding is split across several");
}

/// `hart render` on `file` (frames into `file`'s folder): the exit status and stderr.
fn render(file: &Path) -> (Option<i32>, String) {
    let out_dir = file.with_extension("out");
    let out = Command::new(env!("CARGO_BIN_EXE_hart"))
        .args(["render", "--scene", file.to_str().unwrap(), "--frames", "1", "--width", "8", "--height", "8"])
        .args(["--backend", "cpu", "--out", out_dir.to_str().unwrap()])
        .output()
        .unwrap();
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
}

fn base64(data: &[u8]) -> String {
    const A: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in data.chunks(3) {
        let b = [c[0], *c.get(1).unwrap_or(&0), *c.get(2).unwrap_or(&0)];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for k in 0..4 {
            s.push(if k <= c.len() { A[(n >> (18 - 6 * k) & 63) as usize] as char } else { '=' });
        }
    }
    s
}

/// A one-triangle glTF with these positions and indices, its buffer embedded.
fn gltf(p: [[f32; 3]; 3], idx: [u16; 3]) -> String {
    let mut buf: Vec<u8> = bytemuck::cast_slice(&p).to_vec();
    buf.extend_from_slice(bytemuck::cast_slice(&idx));
    buf.extend_from_slice(&[0, 0]);
    format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1}}]}}],
"buffers":[{{"byteLength":{},"uri":"data:application/octet-stream;base64,{}"}}],
"bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":36}},{{"buffer":0,"byteOffset":36,"byteLength":6}}],
"accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},
{{"bufferView":1,"componentType":5123,"count":3,"type":"SCALAR"}}]}}"#,
        buf.len(),
        base64(&buf)
    )
}

#[test]
fn non_finite_and_out_of_range_input_is_a_clear_error_in_every_format() {
    let d = common::scratch("stress_input");
    let ply = |verts: &str, faces: &str| {
        format!(
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
             element face 1\nproperty list uchar int vertex_indices\nend_header\n{verts}{faces}"
        )
    };
    let good_v = "0 0 0\n1 0 0\n0 1 0\n";
    let bin_ply = |x: f32| {
        let mut b = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
            .to_vec();
        for v in [[0.0, 0.0, 0.0], [x, 0.0, 0.0], [0.0, 1.0, 0.0f32]] {
            b.extend_from_slice(bytemuck::cast_slice(&v));
        }
        b.push(3);
        b.extend_from_slice(bytemuck::cast_slice(&[0i32, 1, 2]));
        b
    };
    let bad_v = |v: &str| format!("0 0 0\n{v} 0 0\n0 1 0\n");
    // (file name, contents, words the message must contain besides the file name)
    let cases: Vec<(&str, Vec<u8>, &[&str])> = vec![
        ("nan.ply", ply(&bad_v("nan"), "3 0 1 2\n").into_bytes(), &["vertex 1", "finite"]),
        ("inf.ply", ply(&bad_v("inf"), "3 0 1 2\n").into_bytes(), &["vertex 1", "finite"]),
        ("minus_inf.ply", ply(&bad_v("-inf"), "3 0 1 2\n").into_bytes(), &["vertex 1", "finite"]),
        ("huge.ply", ply(&bad_v("1e39"), "3 0 1 2\n").into_bytes(), &["vertex 1"]),
        ("index.ply", ply(good_v, "3 0 1 7\n").into_bytes(), &["7"]),
        ("negative.ply", ply(good_v, "3 0 -1 2\n").into_bytes(), &["face 0"]),
        ("nan_binary.ply", bin_ply(f32::NAN), &["vertex 1", "finite"]),
        ("inf_binary.ply", bin_ply(f32::INFINITY), &["vertex 1", "finite"]),
        ("nan.obj", b"v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n".to_vec(), &["finite"]),
        ("inf.obj", b"v 0 0 0\nv 0 inf 0\nv 0 1 0\nf 1 2 3\n".to_vec(), &["finite"]),
        ("index.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n".to_vec(), &[]),
        ("nan.gltf", gltf([[0.0; 3], [f32::NAN, 0.0, 0.0], [0.0, 1.0, 0.0]], [0, 1, 2]).into_bytes(), &["finite"]),
        ("inf.gltf", gltf([[0.0; 3], [1.0, f32::INFINITY, 0.0], [0.0, 1.0, 0.0]], [0, 1, 2]).into_bytes(), &["finite"]),
        ("index.gltf", gltf([[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], [0, 1, 5]).into_bytes(), &[]),
    ];
    // The same triangle, well formed, loads and renders (so the errors above are the defects').
    std::fs::write(d.join("good.ply"), ply(good_v, "3 0 1 2\n")).unwrap();
    std::fs::write(d.join("good.gltf"), gltf([[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], [0, 1, 2])).unwrap();
    for good in ["good.ply", "good.gltf"] {
        let (code, err) = render(&d.join(good));
        assert_eq!(code, Some(0), "{good}: {err}");
    }
    let mut report = Vec::new();
    for (name, body, words) in &cases {
        let p = d.join(name);
        std::fs::write(&p, body).unwrap();
        let (code, err) = render(&p);
        let first = err.lines().find(|l| !l.contains("XDG_RUNTIME_DIR")).unwrap_or("").to_string();
        report.push(format!("{name:>15}: {first}"));
        assert_eq!(code, Some(2), "{name}: exit status, stderr: {err}");
        assert!(!err.contains("panicked"), "{name}: {err}");
        assert!(err.contains(name), "{name}: the message names the file: {err}");
        for w in *words {
            assert!(err.contains(w), "{name}: the message names {w:?}: {err}");
        }
    }
    eprintln!("{}", report.join("\n"));
}
