//! Shader unit tests on the chosen adapter (lavapipe in CI): each WGSL function of the T&I
//! kernels run as a kernel over 10K seeded random inputs against its Rust twin, bit for bit.

mod common;

use glam::Vec3;
use hart::golden::cache::Cache;
use hart::golden::ray::{batch_ray, inv_dir, ray_box_interval, Ray};
use hart::golden::trail::{RestartTrail, ShortStack, StackEntry};
use hart::golden::{ist, raygen};
use hart::gpu::{shaders, Binding, GpuContext, Kernel};
use hart::records::{records, PrimAabb, TriAccel, TriVerts};
use hart::scene::rng::Rng;

const N: usize = 10_000;

fn read(d: &[u8]) -> Binding<'_> {
    if d.is_empty() {
        Binding::Unused
    } else {
        Binding::Read(d)
    }
}

fn run(
    ctx: &GpuContext,
    entry: &str,
    slab: &[u8],
    wald: &[u8],
    words: &[u8],
    out_words: usize,
    tags: usize,
) -> Vec<u32> {
    run6(ctx, entry, [slab, wald, words, &[]], out_words, tags)
}

/// `run` with the watertight cases (binding 5) as the fourth input.
fn run6(ctx: &GpuContext, entry: &str, inputs: [&[u8]; 4], out_words: usize, tags: usize) -> Vec<u32> {
    let [slab, wald, words, watertight] = inputs;
    use hart::gpu::layout::WgslStruct;
    let cases = [SlabCase::LAYOUT, WaldCase::LAYOUT, WatertightCase::LAYOUT];
    let k = Kernel::new(ctx, entry, &shaders::test_units(&cases), entry, &[]).unwrap();
    let out = vec![0u32; out_words];
    let tag = vec![0u32; tags.max(1)];
    let res = k
        .run(
            ctx,
            &[
                read(slab),
                read(wald),
                read(words),
                Binding::ReadWrite(bytemuck::cast_slice(&out)),
                if tags > 0 { Binding::ReadWrite(bytemuck::cast_slice(&tag)) } else { Binding::Unused },
                read(watertight),
            ],
            [(N as u32).div_ceil(64), 1, 1],
        )
        .unwrap();
    bytemuck::cast_slice(&res[0]).to_vec()
}

hart::wgsl_struct! {
    #[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
    struct SlabCase {
        ray: Ray,
        lo: [f32; 3],
        pad0: f32,
        hi: [f32; 3],
        pad1: f32,
    }
}

/// Components that are often exactly zero (either sign), tiny, or equal to a box face.
fn nasty(rng: &mut Rng, faces: [f32; 2]) -> f32 {
    match rng.next_u64() % 8 {
        0 => 0.0,
        1 => -0.0,
        2 => 1e-31 * rng.range(-1.0, 1.0),
        3 => faces[0],
        4 => faces[1],
        _ => rng.range(-4.0, 4.0),
    }
}

#[test]
fn slab_test_matches_its_twin_bit_for_bit() {
    let Some(ctx) = common::gpu() else { return };
    let mut rng = Rng::new(21);
    let cases: Vec<SlabCase> = (0..N)
        .map(|_| {
            let c = Vec3::new(rng.range(-2.0, 2.0), rng.range(-2.0, 2.0), rng.range(-2.0, 2.0));
            let e = Vec3::new(rng.range(0.0, 1.0), rng.range(0.0, 1.0), rng.range(0.0, 1.0));
            let (lo, hi) = (c - e, c + e);
            let o = [0, 1, 2].map(|a| nasty(&mut rng, [lo[a], hi[a]]));
            let d = [0, 1, 2].map(|_| nasty(&mut rng, [0.0, 1.0]));
            let tmax = if rng.f32() < 0.5 { f32::INFINITY } else { rng.range(0.0, 10.0) };
            SlabCase {
                ray: Ray { origin: o, tmin: 0.0, dir: d, tmax },
                lo: lo.to_array(),
                pad0: 0.0,
                hi: hi.to_array(),
                pad1: 0.0,
            }
        })
        .collect();
    let got = run(&ctx, "test_slab", bytemuck::cast_slice(&cases), &[], &[], 3 * N, 0);
    let mut hits = 0;
    for (i, c) in cases.iter().enumerate() {
        let (near, far) = ray_box_interval(c.ray.origin, inv_dir(c.ray.dir), c.ray.tmin, c.ray.tmax, c.lo, c.hi);
        let hit = near <= far;
        hits += hit as usize;
        assert_eq!(got[3 * i + 2] == 1, hit, "case {i}: hit differs ({near}, {far})");
        // Bit for bit except the sign of a zero: `max(-0, +0)` may give either, and the
        // distances are only ever compared, where ±0 are equal.
        let same = |g: u32, w: f32| g == w.to_bits() || (f32::from_bits(g) == 0.0 && w == 0.0);
        assert!(same(got[3 * i], near), "case {i}: near {} vs {near}", f32::from_bits(got[3 * i]));
        assert!(same(got[3 * i + 1], far), "case {i}: far {} vs {far}", f32::from_bits(got[3 * i + 1]));
    }
    assert!(hits > N / 20 && hits < N * 9 / 10, "{hits} hits: inputs too one-sided");
}

hart::wgsl_struct! {
    #[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
    struct WaldCase {
        ray: Ray,
        prim: PrimAabb,
        acc: TriAccel,
    }
}

hart::wgsl_struct! {
    #[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
    struct WatertightCase {
        ray: Ray,
        /// A `TriVerts` record: A and the index word, B, C.
        @wgsl [a, b, c]
        verts: [[f32; 4]; 3],
    }
}

/// The watertight test is bit-exact with its twin: its kernel keeps every product that feeds an
/// add from FMA contraction. Cases: random triangles (one in 50 degenerate, marked as the GTU
/// marks them), rays aimed inside and around them, a third of them at a vertex or along an edge.
#[test]
fn watertight_test_matches_its_twin_bit_for_bit() {
    let Some(ctx) = common::gpu() else { return };
    let mut rng = Rng::new(23);
    let cases: Vec<WatertightCase> = (0..N)
        .map(|i| {
            let c = Vec3::new(rng.range(-5.0, 5.0), rng.range(-5.0, 5.0), rng.range(-5.0, 5.0));
            let mut v =
                [0, 1, 2].map(|_| c + Vec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)));
            if i % 50 == 0 {
                v[2] = v[1];
            }
            let (_, acc) = records(v, i as u32);
            let q = match i % 3 {
                0 => v[i % 9 / 3],
                1 => v[0] + (v[1] - v[0]) * rng.range(0.0, 1.0),
                _ => v[0] + (v[1] - v[0]) * rng.range(-0.2, 1.0) + (v[2] - v[0]) * rng.range(-0.2, 1.0),
            };
            let o = Vec3::new(rng.range(-10.0, 10.0), rng.range(-10.0, 10.0), rng.range(-10.0, 10.0));
            let tmax = if rng.f32() < 0.7 { f32::INFINITY } else { rng.range(0.0, 30.0) };
            WatertightCase {
                ray: Ray::new(o, (q - o).normalize(), 0.0, tmax),
                verts: bytemuck::cast(TriVerts::of(v, &acc)),
            }
        })
        .collect();
    let got = run6(&ctx, "test_watertight", [&[], &[], &[0u8; 16], bytemuck::cast_slice(&cases)], 4 * N, 0);
    let mut hits = 0;
    for (i, c) in cases.iter().enumerate() {
        let want = ist::watertight(&c.ray, c.ray.tmax, &bytemuck::cast::<_, TriVerts>(c.verts));
        let g = &got[4 * i..4 * i + 4];
        let w = match want {
            Some((t, b, gm)) => [t.to_bits(), b.to_bits(), gm.to_bits(), 1f32.to_bits()],
            None => [0; 4],
        };
        assert_eq!(g, w, "case {i}: {:?}", c.ray);
        hits += want.is_some() as usize;
    }
    eprintln!("watertight: {hits} hits of {N}, all bit-exact");
    assert!(hits > N / 4);
}

/// Wald's test keeps every product that feeds an add from FMA contraction (`opaque_with`), so on
/// llvmpipe it is bit-exact with its twin: t, barycentrics and hit or miss. Another GPU may
/// divide within WGSL's 2.5 ulp: there t may be `common::OTHER_GPU_T_ULPS` off, the
/// barycentrics follow t, and a hit at an edge may flip.
#[test]
fn wald_test_matches_its_twin() {
    let Some(ctx) = common::gpu() else { return };
    let exact = common::exact(&ctx);
    let mut rng = Rng::new(22);
    let cases: Vec<WaldCase> = (0..N)
        .map(|i| {
            let c = Vec3::new(rng.range(-5.0, 5.0), rng.range(-5.0, 5.0), rng.range(-5.0, 5.0));
            let mut v =
                [0, 1, 2].map(|_| c + Vec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)));
            if i % 50 == 0 {
                v[2] = v[1]; // degenerate
            }
            let (prim, acc) = records(v, i as u32);
            let q = v[0] + (v[1] - v[0]) * rng.range(-0.2, 1.0) + (v[2] - v[0]) * rng.range(-0.2, 1.0);
            let o = Vec3::new(rng.range(-10.0, 10.0), rng.range(-10.0, 10.0), rng.range(-10.0, 10.0));
            let tmax = if rng.f32() < 0.7 { f32::INFINITY } else { rng.range(0.0, 30.0) };
            WaldCase { ray: Ray::new(o, (q - o).normalize(), 0.0, tmax), prim, acc }
        })
        .collect();
    let got = run(&ctx, "test_wald", &[], bytemuck::cast_slice(&cases), &[0u8; 16], 4 * N, 0);
    let (mut hits, mut inexact, mut flipped) = (0, 0, 0);
    for (i, c) in cases.iter().enumerate() {
        let want = ist::wald(&c.ray, c.ray.tmax, &c.prim, &c.acc);
        let g = &got[4 * i..4 * i + 4];
        let w = match want {
            Some((t, b, gm)) => [t.to_bits(), b.to_bits(), gm.to_bits(), 1f32.to_bits()],
            None => [0; 4],
        };
        hits += want.is_some() as usize;
        if exact {
            assert_eq!(g, w, "case {i}: {:?}", c.ray);
        } else if g != w {
            let ghit = f32::from_bits(g[3]) == 1.0;
            match want {
                Some((t, _, _)) if ghit => {
                    let d = (g[0] as i64 - t.to_bits() as i64).unsigned_abs();
                    assert!(d <= common::OTHER_GPU_T_ULPS as u64, "case {i}: t {} vs {t}", f32::from_bits(g[0]));
                    inexact += 1;
                }
                _ => flipped += 1,
            }
        }
    }
    eprintln!("wald: {hits} hits of {N}; {inexact} not bit-exact, {flipped} hit/miss flips (exact: {exact})");
    assert!(hits > N / 4);
    assert!(flipped <= N / 1000, "{flipped} hit/miss flips");
}

#[test]
fn ray_order_matches_its_twin_and_is_a_permutation() {
    let Some(ctx) = common::gpu() else { return };
    // Whole blocks only, a partial block after whole ones, fewer rays than one block; the
    // fast kernel's runs and lanes (16, 32) and others.
    for (count, batch, lanes) in [(N as u32, 16, 32), (3 * 512 + 300, 16, 32), (500, 16, 32), (N as u32, 3, 5)] {
        let words = [count, batch, lanes];
        let got = run(&ctx, "test_ray_order", &[], &[], bytemuck::cast_slice(&words), N, 0);
        let mut seen = vec![false; count as usize];
        for i in 0..count {
            let want = batch_ray(i, batch, lanes, count);
            assert_eq!(got[i as usize], want, "place {i} of {count} (runs of {batch}, {lanes} lanes)");
            assert!(!std::mem::replace(&mut seen[want as usize], true), "ray {want} twice");
        }
        // The k-th places of neighbouring runs of one whole block are neighbouring rays.
        let block = batch * lanes;
        for i in (0..count / block * block).filter(|i| (i / batch) % lanes != lanes - 1) {
            assert_eq!(batch_ray(i + batch, batch, lanes, count), batch_ray(i, batch, lanes, count) + 1, "place {i}");
        }
    }
}

#[test]
fn restart_trail_pop_matches_its_twin() {
    let Some(ctx) = common::gpu() else { return };
    let mut rng = Rng::new(23);
    let words: Vec<u32> = (0..N)
        .flat_map(|_| {
            let d = 1 + (rng.next_u64() % 32) as u32;
            [rng.next_u64() as u32, d]
        })
        .collect();
    let got = run(&ctx, "test_trail", &[], &[], bytemuck::cast_slice(&words), 2 * N, 0);
    for i in 0..N {
        let mut t = RestartTrail(words[2 * i]);
        let want = t.pop(words[2 * i + 1]);
        assert_eq!((got[2 * i], got[2 * i + 1]), (t.0, want.unwrap_or(0)), "case {i}");
    }
}

#[test]
fn short_stack_matches_its_twin() {
    let Some(ctx) = common::gpu() else { return };
    let mut rng = Rng::new(24);
    let words: Vec<u32> = (0..N)
        .flat_map(|_| {
            let cap = (rng.next_u64() % 17) as u32;
            let mut v = vec![cap];
            v.extend((0..63).map(|_| if rng.f32() < 0.45 { 0 } else { 1 + (rng.next_u64() % 1000) as u32 }));
            v
        })
        .collect();
    let got = run(&ctx, "test_stack", &[], &[], bytemuck::cast_slice(&words), 64 * N, 0);
    for i in 0..N {
        let w = &words[64 * i..64 * i + 64];
        let mut s = ShortStack::new(w[0] as usize);
        for (k, &op) in w[1..].iter().enumerate() {
            let want = if op == 0 {
                s.pop()
                    .map_or(u32::MAX, |e| e.link | ((e.meta & 0xfff) << 10) | (e.depth << 22) | ((e.meta >> 31) << 28))
            } else {
                s.push(StackEntry { link: op, meta: (op * 3) | ((op & 1) << 31), depth: op % 33 }) as u32
            };
            assert_eq!(got[64 * i + k], want, "case {i}, op {k}");
        }
        assert_eq!(got[64 * i + 63], s.len() as u32, "case {i}: length");
    }
}

#[test]
fn cache_tags_match_their_twin() {
    let Some(ctx) = common::gpu() else { return };
    let mut rng = Rng::new(25);
    let words: Vec<u32> = (0..N)
        .flat_map(|_| {
            let ways = 1 + (rng.next_u64() % 4) as u32;
            let sets = 1 + (rng.next_u64() % (64 / ways as u64)) as u32;
            let span = 1 + (rng.next_u64() % 200) as u32;
            let mut v = vec![sets, ways];
            v.extend((0..126).map(|_| (rng.next_u64() % span as u64) as u32));
            v
        })
        .collect();
    let got = run(&ctx, "test_cache", &[], &[], bytemuck::cast_slice(&words), 128 * N, 128 * N);
    let mut hits = 0;
    for i in 0..N {
        let w = &words[128 * i..128 * i + 128];
        let n = (w[0] * w[1]) as usize;
        let mut c = Cache { sets: w[0], ways: w[1], tags: vec![0; n], ready: vec![0; n] };
        for (k, &b) in w[2..].iter().enumerate() {
            let h = c.access(b);
            if !h {
                *c.ready_mut(b) = k as u32 + 2;
            }
            hits += h as usize;
            let next = w[(k + 3).min(127)];
            let want = h as u32 | (*c.ready_mut(b) << 1) | (c.peek(next).unwrap_or(0xff).min(0xff) << 8);
            assert_eq!(got[128 * i + k], want, "case {i}, access {k}: hit, ready and peek");
        }
    }
    assert!(hits > N * 126 / 10 && hits < N * 126 * 9 / 10, "{hits} hits: streams too one-sided");
}

#[test]
fn normals_used_for_shading_are_finite() {
    // (a host-side check that does not need the GPU: normals from Wald data of real triangles)
    let (p, a) = records([Vec3::ZERO, Vec3::X, Vec3::Z], 0);
    assert!((raygen::normal(&p, &a).abs() - Vec3::Y).length() < 1e-6);
}
