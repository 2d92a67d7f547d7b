//! Smooth shading's inputs: which vertices a hit's barycentrics weigh (for both ISTs), the
//! vertex normals computed from a mesh (a sphere's are radial, a flat sheet's vertical), a glTF
//! file's own normals against the geometry they shade, and the blend at a hit. The GPU shader
//! against its twin with these normals is in `tests/render.rs`.

use glam::{DVec3, Vec3};
use hart::golden::ist::{wald, watertight};
use hart::golden::shade::{smooth_normal, SmoothNormals};
use hart::golden::{Hit, Ray};
use hart::records::{PrimAabb, TriAccel, TriVerts};
use hart::scene::normals::{global_indices, vertex_normals};
use hart::scene::rng::Rng;

fn angle_deg(a: Vec3, b: Vec3) -> f32 {
    a.normalize().dot(b.normalize()).clamp(-1.0, 1.0).acos().to_degrees()
}

/// `beta` weighs vertex B and `gamma` vertex C in both ray-triangle tests, as the shader's
/// blend of vertex normals assumes: `A (1 − β − γ) + B β + C γ` is the hit point, and (β, γ)
/// the aimed-at weights, within 1e-3: far above the f32 rounding of the tests' few dozen
/// operations, far below a swapped vertex's error.
#[test]
fn barycentrics_weigh_vertices_b_and_c() {
    let mut rng = Rng::new(7);
    let mut checked = 0;
    for i in 0..2000u32 {
        let v: [Vec3; 3] =
            std::array::from_fn(|_| Vec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)));
        let (a, b, c) = (v[0], v[1], v[2]);
        if (b - a).cross(c - a).length() < 1e-2 {
            continue;
        }
        // Aim at a point inside the triangle from a random origin.
        let (u, w) = (rng.range(0.05, 0.9), rng.range(0.05, 0.9));
        let (u, w) = if u + w < 0.95 { (u, w) } else { (1.0 - u, 1.0 - w) };
        let target = a * (1.0 - u - w) + b * u + c * w;
        let o = Vec3::new(rng.range(-3.0, 3.0), rng.range(-3.0, 3.0), rng.range(-3.0, 3.0));
        let ray = Ray::new(o, target - o, 0.0, f32::INFINITY);
        let (n_u, n_v, acc) = TriAccel::wald(v, i);
        let prim = PrimAabb::of(v, n_u, n_v);
        for (name, hit) in [
            ("wald", wald(&ray, f32::INFINITY, &prim, &acc)),
            ("watertight", watertight(&ray, f32::INFINITY, &TriVerts::of(v, &acc))),
        ] {
            let Some((t, beta, gamma)) = hit else { continue };
            let on_ray: DVec3 = o.as_dvec3() + (target - o).as_dvec3() * t as f64;
            let blend = a.as_dvec3() * (1.0 - beta as f64 - gamma as f64)
                + b.as_dvec3() * beta as f64
                + c.as_dvec3() * gamma as f64;
            let size = ((b - a).length() + (c - a).length()) as f64;
            assert!((on_ray - blend).length() < 1e-3 * size.max(1.0), "{name} triangle {i}: {on_ray} against {blend}");
            assert!(
                (beta as f64 - u as f64).abs() < 1e-3 && (gamma as f64 - w as f64).abs() < 1e-3,
                "{name} triangle {i}: ({beta}, {gamma}) against ({u}, {w})"
            );
            checked += 1;
        }
    }
    assert!(checked > 2000, "{checked} hits checked");
}

/// The computed normals of the drape scene's UV sphere (64 × 72) point away from its centre:
/// each is the area-weighted mean of the faces around the vertex, whose normals lean at most
/// half a segment (180°/64 ≈ 2.8°) off the radius, so the mean is within that.
#[test]
fn a_spheres_computed_normals_are_radial() {
    let s = hart::scene::spec::load("drape").unwrap();
    let t = 0.0;
    let tris = s.triangles_at(t);
    let normals = vertex_normals(&s, t, &tris);
    assert_eq!(normals.len(), s.vertex_count());
    let first: usize = s.meshes.iter().take_while(|m| m.name != "sphere").map(|m| m.vertex_count()).sum();
    let sphere = s.meshes.iter().find(|m| m.name == "sphere").unwrap();
    let mut worst = 0.0f32;
    for (v, p) in sphere.key_frames[0].iter().enumerate() {
        let n = Vec3::from(normals[first + v]);
        assert!((n.length() - 1.0).abs() < 1e-5, "vertex {v}: |n| = {}", n.length());
        worst = worst.max(angle_deg(n, *p));
    }
    assert!(worst < 2.9, "the worst sphere normal is {worst}° off the radius");
    eprintln!("worst sphere normal: {worst}° off the radius");
}

/// At t = 0 the drape's sheet, without its waves, is flat and level: every computed normal is
/// exactly vertical, all on one side (the faces' winding is consistent).
#[test]
fn a_flat_sheets_normals_are_vertical() {
    let text = hart::scene::spec::SHOWCASE[0].1.replace("wave_amplitude = 0.03", "wave_amplitude = 0.0");
    let s = hart::scene::spec::SceneSpec::parse(&text, "drape without waves").unwrap().generate().unwrap();
    let tris = s.triangles_at(0.0);
    let normals = vertex_normals(&s, 0.0, &tris);
    let sheet = &s.meshes[0];
    assert_eq!(sheet.name, "sheet");
    let up = normals[0][1].signum();
    for (v, n) in normals[..sheet.vertex_count()].iter().enumerate() {
        assert_eq!(*n, [0.0, up, 0.0], "vertex {v}");
    }
}

/// MorphStressTest has normals and morph-target normal offsets: the loader keeps them, and at
/// every sampled time they agree with the normals of the morphed geometry itself. Its boxes have
/// a vertex per face corner, so a computed normal is its face's; the file's offsets are a
/// linear stand-in for the faces' turn (they measure up to 12° off at full weight), so the bound
/// is 20°, where a normal from the wrong target or frame would be far off.
#[test]
fn gltf_normals_follow_their_morph_targets() {
    let s = hart::scene::gltf::load("tests/data/gltf/MorphStressTest.gltf", None).unwrap();
    assert!(s.meshes.iter().all(|m| !m.normals.is_empty()), "every mesh keeps the file's normals");
    let mut worst = 0.0f32;
    for i in 0..=8 {
        let t = s.duration_s * i as f32 / 8.0;
        let tris = s.triangles_at(t);
        let from_file = vertex_normals(&s, t, &tris);
        let mut computed = s.clone();
        computed.meshes.iter_mut().for_each(|m| m.normals.clear());
        let from_mesh = vertex_normals(&computed, t, &tris);
        for (v, (a, b)) in from_file.iter().zip(&from_mesh).enumerate() {
            if *b == [0.0; 3] {
                continue;
            }
            let d = angle_deg(Vec3::from(*a), Vec3::from(*b));
            assert!(d < 20.0, "t = {t}: vertex {v}'s file normal is {d}° off its faces'");
            worst = worst.max(d);
        }
    }
    eprintln!("worst angle between file and computed normals: {worst}°");
}

/// The blend at a hit: at a vertex (β = 1 or γ = 1, or both 0) it is that vertex's normal; it is
/// unit length, on the side of the facing geometric normal; it falls back to the geometric
/// normal where the vertex normals cancel or are missing.
#[test]
fn the_blend_at_a_hit() {
    let indices = [[0u32, 1, 2]];
    let na = Vec3::new(0.0, 0.0, 1.0);
    let nb = Vec3::new(0.6, 0.0, 0.8);
    let nc = Vec3::new(0.0, 0.6, 0.8);
    let normals = [na.to_array(), nb.to_array(), nc.to_array()];
    let sn = SmoothNormals { indices: &indices, normals: &normals };
    let hit = |beta: f32, gamma: f32| Hit { t: 1.0, prim: 0, id: 0, beta, gamma };
    let ng = Vec3::Z;
    assert_eq!(smooth_normal(&hit(0.0, 0.0), ng, &sn), na);
    assert!((smooth_normal(&hit(1.0, 0.0), ng, &sn) - nb).length() < 1e-6);
    assert!((smooth_normal(&hit(0.0, 1.0), ng, &sn) - nc).length() < 1e-6);
    let mid = smooth_normal(&hit(0.3, 0.3), ng, &sn);
    assert!((mid.length() - 1.0).abs() < 1e-6 && mid.x > 0.0 && mid.y > 0.0);
    // Seen from behind, the blend turns with the geometric normal.
    assert_eq!(smooth_normal(&hit(0.0, 0.0), -ng, &sn), -na);
    let cancel = [na.to_array(), (-na).to_array(), [0.0; 3]];
    let sn = SmoothNormals { indices: &indices, normals: &cancel };
    assert_eq!(smooth_normal(&hit(0.5, 0.0), ng, &sn), ng);
    assert_eq!(smooth_normal(&hit(0.0, 1.0), ng, &sn), ng);
}

/// Global indices number each mesh's vertices after the previous meshes'.
#[test]
fn global_indices_offset_each_mesh() {
    let s = hart::scene::spec::load("drape").unwrap();
    let g = global_indices(&s);
    assert_eq!(g.len(), s.triangle_count());
    let (sheet, sphere) = (&s.meshes[0], &s.meshes[1]);
    assert_eq!(g[0], sheet.indices[0]);
    let off = sheet.vertex_count() as u32;
    assert_eq!(g[sheet.triangle_count()], sphere.indices[0].map(|i| i + off));
    assert!(g.iter().flatten().all(|&i| (i as usize) < s.vertex_count()));
}
