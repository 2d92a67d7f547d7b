//! The GTU kernels against their twins: interpolated records and refitted nodes equal the CPU's
//! bit for bit, on every built-in scene over several frames, with a topology kept across frames
//! (partial updates: only moved meshes, only their subtrees) and with new topologies.

mod common;

use hart::bvh::{build, BuildParams, Bvh};
use hart::golden::gtu;
use hart::gpu::gtu::GpuGtu;
use std::sync::Arc;

/// Bit patterns, so that -0 and +0 or two NaNs are not confused.
fn bits<T: bytemuck::Pod>(v: &[T]) -> &[u32] {
    bytemuck::cast_slice(v)
}

#[test]
fn gtu_kernels_equal_their_twins_bit_for_bit() {
    let Some(ctx) = common::gpu() else { return };
    for (si, name) in hart::scene::spec::builtin_names().enumerate() {
        let scene = hart::scene::spec::load(name).unwrap();
        let mut g = GpuGtu::new(&ctx, &scene).unwrap();
        // Half the scenes also write the watertight IST's vertex records.
        let watertight = si % 2 == 1;
        g.set_watertight(watertight);
        let p = BuildParams { parallel: true, ..BuildParams::default() };
        let mut topo: Option<(u64, Arc<Bvh>)> = None;
        // Frames 0..3 and 8 keep the frame-0 topology (partial refits, key changes); frame 12
        // brings a new one built from its own geometry.
        for (f, rebuild) in [(0u32, true), (1, false), (2, false), (3, false), (8, false), (12, true), (13, false)] {
            let t = f as f32 / 30.0;
            let tris = scene.triangles_at(t);
            if rebuild {
                topo = Some((f as u64, Arc::new(build(&tris, &p))));
            }
            let (id, bvh) = topo.clone().unwrap();
            let rep = g.update(&ctx, &scene, t, id, &bvh).unwrap();
            let mut want = (*bvh).clone();
            let (prims, accs) = gtu::update(&mut want, &tris);
            let (nodes, gp, ga) = g.read_tree(&ctx).unwrap();
            assert_eq!(rep.new_topology, rebuild);
            let first = |a: &[u32], b: &[u32]| a.iter().zip(b).position(|(x, y)| x != y);
            assert_eq!(first(bits(&gp), bits(&prims)), None, "{name} frame {f}: primAABBs ({rep:?})");
            assert_eq!(first(bits(&ga), bits(&accs)), None, "{name} frame {f}: triAccels");
            let gv = g.read_verts(&ctx).unwrap();
            if watertight {
                let verts = gtu::tri_verts(&tris, &want.perm, &accs);
                assert_eq!(first(bits(&gv), bits(&verts)), None, "{name} frame {f}: triVerts");
            } else {
                assert!(gv.is_empty(), "{name}: triVerts written without the watertight IST");
            }
            let mut nn = nodes.clone();
            nn[1] = want.nodes[1]; // the padding node is never written
            assert_eq!(first(bits(&nn), bits(&want.nodes)), None, "{name} frame {f}: nodes");
            assert!(rep.levels as usize <= want.levels.len(), "{name}: {} levels", rep.levels);
            eprintln!("{name} frame {f}: {rep:?}");
        }
    }
}
