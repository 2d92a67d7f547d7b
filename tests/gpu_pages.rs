//! Arrays split across storage bindings (`gpu::pages`): the WGSL a `// paged` declaration
//! expands to, and — with pages forced down to 1 MiB so that the built-in scenes need three to
//! five of them — the GTU, T&I and shading kernels against their twins, bit for bit as with one
//! binding. The refusal of what no number of bindings holds names the array.

mod common;

use hart::bvh::{build, BuildParams};
use hart::frame::frame_time;
use hart::golden::{gtu, Ist, TniConfig};
use hart::gpu::gtu::GpuGtu;
use hart::gpu::pages::{expand, Paging, Role, PAGE_STRIDE};
use hart::gpu::tni::KernelKind;
use hart::gpu::wavefront::GpuBackend;
use hart::render::cpu::CpuBackend;
use hart::render::{pixel_differences, Normals, RenderSettings};
use std::sync::Arc;

/// Pages small enough that cloth's records (2.9 MiB), nodes and indices span several.
const PAGE_BYTES: u64 = 1 << 20;

fn small_pages() -> Option<hart::gpu::GpuContext> {
    let mut ctx = common::gpu()?;
    ctx.page_bytes = PAGE_BYTES;
    Some(ctx)
}

#[test]
fn a_paged_declaration_expands_to_its_pages_and_accessors() {
    let src = "@group(0) @binding(4) var<storage, read_write> prims: array<PrimAabb>; // paged: records\nfn f() {}\n";
    let (one, b) = expand(src, &Paging::ONE);
    assert_eq!(b.len(), 1);
    assert_eq!((b[0].binding, b[0].elem_bytes, b[0].role), (4, 32, Role::Records));
    assert!(one.contains("@binding(4) var<storage, read_write> prims_p0: array<PrimAabb>;"), "{one}");
    assert!(one.contains("return prims_p0[e];") && one.contains("prims_p0[e] = v;"), "{one}");
    assert!(!one.contains("prims_p1"), "{one}");
    // 1 MiB pages of 32-byte records: 2^15 records each.
    let three = Paging { binding_bytes: PAGE_BYTES, pages: [1, 1, 3, 1, 1, 1] };
    let (s, _) = expand(src, &three);
    for p in 0..3 {
        assert!(s.contains(&format!("@binding({}) var<storage, read_write> prims_p{p}", 4 + PAGE_STRIDE * p)), "{s}");
    }
    assert!(s.contains("let p = e >> 15u;") && s.contains("let j = e & 32767u;"), "{s}");
    hart::gpu::validate_wgsl(
        "expanded",
        &format!("struct PrimAabb {{ lo: vec4<f32>, hi: vec4<f32> }}\n{s}\n@compute @workgroup_size(1) fn main() {{ let x = prims_ld(70000u); prims_st(1u, x); }}"),
    )
    .unwrap();
    // Unmarked declarations stay as they are.
    let plain = "@group(0) @binding(1) var<storage, read> rays: array<Ray>;\n";
    assert_eq!(expand(plain, &three), (plain.to_string(), vec![]));
}

/// The GTU on pages: records (with the watertight IST's triVerts) and refitted nodes equal the
/// golden model's bit for bit, on cloth, on the skinned Fox and on the drape.
#[test]
fn gtu_on_pages_equals_its_twin() {
    let Some(ctx) = small_pages() else { return };
    for name in ["cloth", "tests/data/gltf/Fox.glb", "drape"] {
        let scene = hart::scene::spec::load(name).unwrap();
        let mut g = GpuGtu::new(&ctx, &scene).unwrap();
        g.set_watertight(true);
        let p = BuildParams { parallel: true, ..BuildParams::default() };
        let tris0 = scene.triangles_at(0.0);
        let bvh = Arc::new(build(&tris0, &p));
        for f in [0u32, 1, 5] {
            let t = frame_time(f);
            let tris = scene.triangles_at(t);
            g.update(&ctx, &scene, t, 0, &bvh).unwrap();
            let mut want = (*bvh).clone();
            let (prims, accs) = gtu::update(&mut want, &tris);
            let (nodes, gp, ga) = g.read_tree(&ctx).unwrap();
            let bits = |v: &[u8]| v.to_vec();
            assert!(
                bits(bytemuck::cast_slice(&gp)) == bits(bytemuck::cast_slice(&prims)),
                "{name} frame {f}: primAABBs"
            );
            assert!(
                bits(bytemuck::cast_slice(&ga)) == bits(bytemuck::cast_slice(&accs)),
                "{name} frame {f}: triAccels"
            );
            let verts = gtu::tri_verts(&tris, &want.perm, &accs);
            let gv = g.read_verts(&ctx).unwrap();
            assert!(
                bits(bytemuck::cast_slice(&gv)) == bits(bytemuck::cast_slice(&verts)),
                "{name} frame {f}: triVerts"
            );
            let mut nn = nodes.clone();
            nn[1] = want.nodes[1]; // the padding node is never written
            let first = nn.iter().zip(&want.nodes).position(|(a, b)| bytemuck::bytes_of(a) != bytemuck::bytes_of(b));
            if let Some(i) = first {
                panic!("{name} frame {f}: node {i} of {}: {:?} against {:?}", nn.len(), nn[i], want.nodes[i]);
            }
        }
        let pages = g.tree().unwrap().pages();
        eprintln!("{name}: {pages} pages of {PAGE_BYTES} bytes");
        if name != "tests/data/gltf/Fox.glb" {
            assert!(pages >= 3, "{name}: {pages} pages");
        }
    }
}

/// Whole frames on pages (GTU, `fast` and `emulate` T&I with both ISTs, flat and smooth
/// shading) equal the CPU backend's: the same pixels, rays, counters and cache statistics on
/// llvmpipe; elsewhere the same ray counts where the images agree.
#[test]
fn frames_on_pages_equal_the_cpu_backends() {
    let Some(ctx) = small_pages() else { return };
    let exact = common::exact(&ctx);
    let mut gpu = GpuBackend::new(ctx).unwrap();
    let base = common::render_settings(96, 60, 2);
    let watertight = TniConfig { ist: Ist::Watertight, ..TniConfig::default() };
    let cases = [
        ("cloth", base),
        ("cloth", RenderSettings { kernel: KernelKind::Emulate, ..base }),
        ("cloth", RenderSettings { tni: watertight, ..base }),
        ("drape", RenderSettings { normals: Normals::Smooth, ..base }),
    ];
    for (name, s) in cases {
        let scene = hart::scene::spec::load(name).unwrap();
        for f in [0, 9] {
            let a = common::render_frame(&mut CpuBackend, &scene, f, &s);
            let b = common::render_frame(&mut gpu, &scene, f, &s);
            let (n, max) = pixel_differences(&a, &b);
            let what = format!("{name} frame {f} ({:?}, {:?}, {:?})", s.kernel, s.tni.ist, s.normals);
            eprintln!("{what}: {n} pixels differ (max {max})");
            if exact || n == 0 {
                assert_eq!(n, 0, "{what}");
                assert_eq!(a.linear, b.linear, "{what}");
                for (wa, wb) in a.waves.iter().zip(&b.waves) {
                    assert_eq!((wa.rays, wa.stats), (wb.rays, wb.stats), "{what} {:?}", wa.kind);
                }
                assert_eq!(a.caches(), b.caches(), "{what}: caches");
            }
        }
    }
}

/// What no number of bindings holds is refused, naming the array and the limits.
#[test]
fn what_no_pages_hold_is_refused_by_name() {
    let Some(mut ctx) = common::gpu() else { return };
    ctx.page_bytes = 4096;
    let scene = hart::scene::spec::load("cloth").unwrap();
    let e = GpuGtu::new(&ctx, &scene).err().expect("cloth in 8 pages of 4 KiB").to_string();
    assert!(e.contains("do not fit this adapter") && e.contains("at most 8 bindings of 4.0 KiB"), "{e}");
    assert!(e.contains("vertex positions") || e.contains("indices") || e.contains("nodes"), "{e}");
}
