//! The PLY reader on real key-frame pairs (counts from the assets' README): cloth_funnel from
//! `tests/data/`, the larger pairs from `../shared/assets/` when present (required under
//! `CI=true`); and its error paths on generated files.

mod common;

use glam::Vec3;
use hart::scene::ply;
use std::path::PathBuf;

/// A PLY file of `tests/data/ply/`.
fn asset(name: &str) -> PathBuf {
    common::data("ply").join(name)
}

/// The key-frame pair `a`, `b` loads with `tris` triangles and `verts` vertices, two distinct
/// key frames, and interpolates between them.
fn check_pair(pa: PathBuf, pb: PathBuf, tris: usize, verts: usize) {
    let a = pa.display().to_string();
    let m = hart::scene::key_frames::key_frames(&[&pa, &pb], 1.0 / 30.0, 0).unwrap();
    assert_eq!((m.triangle_count(), m.vertex_count()), (tris, verts), "{a}");
    assert_eq!(m.key_frames.len(), 2);
    assert_ne!(m.key_frames[0], m.key_frames[1], "{a}: the two frames are identical");
    // Interpolated halfway: every vertex between its two key positions.
    let mid = m.positions_at(0.5 / 30.0);
    for ((p, a), b) in mid.iter().zip(&m.key_frames[0]).zip(&m.key_frames[1]) {
        assert!(p.cmpge(a.min(*b) - 1e-6).all() && p.cmple(a.max(*b) + 1e-6).all());
    }
    let lo = m.key_frames[0].iter().fold(Vec3::MAX, |l, p| l.min(*p));
    let hi = m.key_frames[0].iter().fold(Vec3::MIN, |h, p| h.max(*p));
    assert!((hi - lo).max_element() > 0.0);
}

#[test]
fn the_cloth_funnel_pair_loads_with_its_stated_counts() {
    // Binary little endian with double coordinates.
    check_pair(asset("cloth_funnel_227.ply"), asset("cloth_funnel_228.ply"), 18_484, 9_450);
}

#[test]
fn the_larger_shared_pairs_load_with_their_stated_counts() {
    // Binary LE with doubles, and big endian floats with colours.
    for (a, b, tris, verts) in [
        ("rod_twist_3036.ply", "rod_twist_3037.ply", 79_864, 39_940),
        ("nbody_balls_18.ply", "nbody_balls_19.ply", 146_480, 73_960),
    ] {
        let (Some(pa), Some(pb)) =
            (common::shared_asset(&format!("ply/{a}")), common::shared_asset(&format!("ply/{b}")))
        else {
            return;
        };
        check_pair(pa, pb, tris, verts);
    }
}

#[test]
fn topology_mismatch_names_the_file() {
    // The same file with its last face dropped: another topology.
    let d = common::scratch("ply_topology");
    let full = std::fs::read(asset("cloth_funnel_228.ply")).unwrap();
    let text = String::from_utf8_lossy(&full[..400]).into_owned();
    let header_end = text.find("end_header\n").unwrap() + "end_header\n".len();
    let header = text[..header_end].replace("element face 18484", "element face 18483");
    let mut other = header.into_bytes();
    other.extend(&full[header_end..full.len() - 13]); // one face: a count byte and three i32
    let b = d.join("cloth_funnel_short.ply");
    std::fs::write(&b, other).unwrap();
    let e = hart::scene::key_frames::key_frames(&[&asset("cloth_funnel_227.ply"), &b], 0.1, 0).unwrap_err().to_string();
    assert!(e.contains("cloth_funnel_short.ply") && e.contains("topology"), "{e}");
}

fn ascii(body: &str) -> Vec<u8> {
    format!(
        "ply\nformat ascii 1.0\ncomment test\nelement vertex 4\nproperty float x\nproperty float y\n\
         property float z\nproperty uchar red\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n{body}"
    )
    .into_bytes()
}

#[test]
fn ascii_polygons_are_triangulated_and_extra_properties_ignored() {
    let m = ply::parse(&ascii("0 0 0 9\n1 0 0 9\n1 1 0 9\n0 1 0 9\n4 0 1 2 3\n"), "quad.ply").unwrap();
    assert_eq!(m.indices, vec![[0, 1, 2], [0, 2, 3]]);
    assert_eq!(m.positions[2], Vec3::new(1.0, 1.0, 0.0));
}

#[test]
fn bad_files_are_clear_errors() {
    let check = |data: &[u8], want: &str| {
        let e = ply::parse(data, "bad.ply").unwrap_err().to_string();
        assert!(e.contains("bad.ply") && e.contains(want), "{e} (wanted '{want}')");
    };
    check(&ascii("0 0 0 9\n1 0 0 9\n1 1 0 9\n0 1 0 9\n3 0 1 7\n"), "vertex 7");
    check(&ascii("0 0 0 9\n1 nan 0 9\n1 1 0 9\n0 1 0 9\n3 0 1 2\n"), "vertex 1 is not finite");
    check(&ascii("0 0 0 9\n1 0 0 9\n"), "file ends inside element 'vertex' 2");
    check(b"hello", "no end_header");
    check(b"ply\nformat weird 1.0\nend_header\n", "unknown PLY format");
    check(b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n", "lacks an x, y or z");
    // A truncated binary file: the real asset cut in half.
    let full = std::fs::read(asset("cloth_funnel_227.ply")).unwrap();
    check(&full[..full.len() / 2], "file ends inside element");
    // Big-endian binary written here: two triangles of a quad, with a leading 0x0a data byte.
    let mut bin = b"ply\nformat binary_big_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\n\
property float z\nelement face 1\nproperty list uchar uint vertex_indices\nend_header\n"
        .to_vec();
    for p in [[f32::from_bits(0x0a00_0000), 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]] {
        for c in p {
            bin.extend(c.to_be_bytes());
        }
    }
    bin.push(4);
    for i in [0u32, 1, 2, 3] {
        bin.extend(i.to_be_bytes());
    }
    let m = ply::parse(&bin, "be.ply").unwrap();
    assert_eq!(m.indices.len(), 2);
    assert_eq!(m.positions[0].x.to_bits(), 0x0a00_0000);
}

/// Mutation fuzzing over a corpus of an ascii file and the head of a real binary one: flipped
/// bytes, truncations and splices must give a mesh or an error, never a panic or a hang.
#[test]
fn mutated_files_never_panic() {
    let mut rng = hart::scene::rng::Rng::new(77);
    let real = std::fs::read(asset("cloth_funnel_227.ply")).unwrap();
    let corpus = [ascii("0 0 0 9\n1 0 0 9\n1 1 0 9\n0 1 0 9\n4 0 1 2 3\n"), real[..4096.min(real.len())].to_vec()];
    let (mut ok, mut err) = (0, 0);
    for i in 0..3000 {
        let mut d = corpus[i % corpus.len()].clone();
        for _ in 0..1 + rng.next_u64() % 4 {
            let at = (rng.next_u64() % d.len() as u64) as usize;
            match rng.next_u64() % 4 {
                0 => d[at] = rng.next_u64() as u8,
                1 => d.truncate(at),
                2 => d.insert(at, b"0123456789 \n-e."[(rng.next_u64() % 15) as usize]),
                _ => d.splice(at..at, b"element face 99999999999\n".iter().copied()).for_each(drop),
            }
            if d.is_empty() {
                break;
            }
        }
        match ply::parse(&d, "fuzz.ply") {
            Ok(_) => ok += 1,
            Err(e) => {
                assert!(e.to_string().contains("fuzz.ply"));
                err += 1
            }
        }
    }
    assert!(err > 0 && ok + err == 3000);
}

#[test]
fn ply_patterns_load_as_framed_lit_scenes() {
    let dir = common::data("ply");
    let pattern = format!("{}/cloth_funnel_*.ply", dir.display());
    let files = hart::scene::sequence::expand(&pattern).unwrap();
    let names: Vec<String> = files.iter().map(|f| f.file_name().unwrap().to_string_lossy().into_owned()).collect();
    assert_eq!(names, ["cloth_funnel_227.ply", "cloth_funnel_228.ply"]);
    let s = hart::scene::spec::load(&pattern).unwrap();
    assert_eq!((s.triangle_count(), s.vertex_count(), s.key_frame_count()), (18_484, 9_450, 2));
    assert!(s.light.is_some());
    // The camera looks at the centre of the mesh's bounds from outside them.
    let (eye, target, _, _) = s.camera_at(0.0);
    let m = &s.meshes[0].key_frames[0];
    let (lo, hi) = m.iter().fold((Vec3::MAX, Vec3::MIN), |(l, h), p| (l.min(*p), h.max(*p)));
    assert!(((lo + hi) * 0.5 - target).length() < 1e-3 * (hi - lo).length());
    assert!(!(eye.cmpge(lo).all() && eye.cmple(hi).all()));
    let e = hart::scene::spec::load(&format!("{}/nothing_*.ply", dir.display())).unwrap_err().to_string();
    assert!(e.contains("nothing_*.ply") && e.contains("no files match"), "{e}");
}

/// Files already read (the web page's drop): the same scene as from the disk, in the order of
/// their names whatever the order given; a bad file or a mix refused with the file named.
#[test]
fn files_read_into_memory_load_as_from_the_disk() {
    use hart::scene::spec::load_bytes;
    let read = |n: &str| (n.to_string(), std::fs::read(asset(n)).unwrap());
    let s = load_bytes(vec![read("cloth_funnel_228.ply"), read("cloth_funnel_227.ply")]).unwrap();
    let disk = hart::scene::spec::load(&format!("{}/cloth_funnel_*.ply", common::data("ply").display())).unwrap();
    assert_eq!(s.meshes[0].key_frames, disk.meshes[0].key_frames);
    assert_eq!(s.meshes[0].indices, disk.meshes[0].indices);
    let fox = common::data("gltf").join("Fox.glb");
    let g = load_bytes(vec![("Fox.glb".into(), std::fs::read(&fox).unwrap())]).unwrap();
    assert_eq!(g.triangle_count(), hart::scene::gltf::load(fox.to_str().unwrap(), None).unwrap().triangle_count());
    // A face that names a vertex the file does not have.
    let broken = b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n"
        .to_vec();
    let e = load_bytes(vec![("broken.ply".into(), broken)]).unwrap_err().to_string();
    assert!(e.contains("broken.ply") && e.contains('7'), "{e}");
    let e =
        load_bytes(vec![read("cloth_funnel_227.ply"), ("notes.txt".into(), b"x".to_vec())]).unwrap_err().to_string();
    assert!(e.contains("notes.txt"), "{e}");
    assert!(load_bytes(vec![]).is_err());
}
