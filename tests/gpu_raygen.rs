//! The ray-generation kernel against its Rust twin (`Pinhole::ray`, `RayOrder::pixel`) on every
//! built-in camera and in every ray order: bit for bit on llvmpipe (the kernel keeps its
//! products out of FMA contraction); elsewhere a GPU's square root and division may round
//! differently, within `DIR_ULPS`. The orders themselves: each a permutation of the pixels,
//! tiles and Morton tiles made of neighbours.

mod common;

use hart::golden::raygen::{Pinhole, RayOrder};
use hart::scene;

/// Off llvmpipe: WGSL's sqrt and division need not be correctly rounded, so a direction
/// component may be a few ulps off (or, around zero, a few 1e-7 absolute).
const DIR_ULPS: u32 = 4;

#[test]
fn raygen_matches_its_twin() {
    let Some(ctx) = common::gpu() else { return };
    let exact = common::exact(&ctx);
    let mut total = 0usize;
    for name in scene::spec::builtin_names() {
        let s = scene::spec::load(name).unwrap();
        let orders = [RayOrder::Scanline, RayOrder::Tiles(16), RayOrder::Morton(8)];
        for ((w, h), order) in [(257, 161), (64, 480)].into_iter().flat_map(|s| orders.map(|o| (s, o))) {
            let (eye, target, up, fov) = s.camera_at(0.5 * s.duration_s);
            let cam = Pinhole::new(eye, target, up, fov, w, h);
            // The whole frame as one tile, and a tile from its middle.
            let n = w * h;
            for tile in [0..n, n / 3..n / 3 + 1000] {
                let hart::gpu::raygen::PrimaryRays { rays: gpu, pixels: gpu_pixels, paths } =
                    hart::gpu::raygen::primary_rays(&ctx, &cam, order, tile.clone()).unwrap();
                let (cpu, cpu_pixels) = cam.rays_of(order, tile.clone());
                assert_eq!(gpu.len(), cpu.len());
                assert_eq!(gpu_pixels, cpu_pixels, "{name} {w}x{h} {order:?} {tile:?}: pixels");
                // A path's pixel is its slot in the tile's image: the pixel in a frame of one
                // tile, else its ray's place in the tile.
                for (j, p) in paths.iter().enumerate() {
                    let slot = if tile.len() as u32 == n { cpu_pixels[j] } else { j as u32 };
                    assert_eq!((p.weight, p.pixel), ([1.0; 3], slot), "{name} {w}x{h} {order:?} {tile:?}: path {j}");
                }
                for (i, (g, c)) in gpu.iter().zip(&cpu).enumerate() {
                    let bits = |r: &hart::golden::Ray| {
                        [r.origin, r.dir]
                            .map(|v| v.map(f32::to_bits))
                            .concat()
                            .into_iter()
                            .chain([r.tmin.to_bits(), r.tmax.to_bits()])
                            .collect::<Vec<u32>>()
                    };
                    if exact {
                        assert_eq!(bits(g), bits(c), "{name} {w}x{h} ray {i}: {g:?} vs {c:?}");
                        continue;
                    }
                    assert_eq!((g.origin, g.tmin, g.tmax), (c.origin, c.tmin, c.tmax), "{name} ray {i}");
                    for a in 0..3 {
                        let d = (g.dir[a].to_bits() as i64 - c.dir[a].to_bits() as i64).unsigned_abs() as u32;
                        let tiny = (g.dir[a] - c.dir[a]).abs() < 1e-6;
                        assert!(d <= DIR_ULPS || tiny, "{name} ray {i}: {:?} vs {:?}", g.dir, c.dir);
                    }
                }
                total += cpu.len();
            }
        }
    }
    eprintln!("raygen: {total} rays compared (exact: {exact})");
}

/// Every order visits every pixel once; a tile's rays are consecutive and within its square;
/// in a whole Morton tile of 4 the first four rays are a 2 × 2 square.
#[test]
fn ray_orders_are_permutations_of_neighbours() {
    for (w, h) in [(257, 161), (64, 480), (1, 1), (7, 3)] {
        for order in
            [RayOrder::Scanline, RayOrder::Tiles(1), RayOrder::Tiles(16), RayOrder::Tiles(5), RayOrder::Morton(8)]
        {
            let mut seen = vec![false; (w * h) as usize];
            for i in 0..w * h {
                let (x, y) = order.pixel(i, w, h);
                assert!(x < w && y < h, "{order:?} {w}x{h}: ray {i} at ({x}, {y})");
                let p = (y * w + x) as usize;
                assert!(!seen[p], "{order:?} {w}x{h}: pixel ({x}, {y}) twice");
                seen[p] = true;
            }
            if let RayOrder::Tiles(n) | RayOrder::Morton(n) = order {
                // The first tile's rays are its n × n pixels (where the image has them).
                let first = n.min(w) * n.min(h);
                for i in 0..first {
                    let (x, y) = order.pixel(i, w, h);
                    assert!(x < n && y < n, "{order:?} {w}x{h}: ray {i} at ({x}, {y}) outside the first tile");
                }
            }
        }
    }
    let m = RayOrder::Morton(4);
    let quad: Vec<(u32, u32)> = (0..4).map(|i| m.pixel(i, 64, 64)).collect();
    assert_eq!(quad, [(0, 0), (1, 0), (0, 1), (1, 1)]);
    assert!(RayOrder::named("morton", 6).is_err() && RayOrder::named("zigzag", 8).is_err());
}
