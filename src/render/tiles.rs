//! A frame's primary rays in tiles: consecutive ranges of the ray order, each traced and shaded
//! as a wavefront of its own, so that a wave's buffers hold one tile's rays however large the
//! frame. Both backends split a frame alike ([`RenderSettings::tile_rays`]), so their images and
//! counters still agree. A path's `pixel` is the slot of the tile's image it adds to: in a frame
//! of one tile its pixel, else its primary ray's place in the tile, and the tile's image then
//! goes to the frame's pixels ([`scatter`]).
//!
//! A pixel's light does not depend on the other pixels, so an image and the per-ray counters
//! are the same in tiles as in one wave; what tiles change are the emulated units' cache
//! counters, which see each tile as a sequence of rays of its own (one after the other).

use super::{RenderSettings, WaveKind, WaveReport};
use std::ops::Range;

/// The most primary rays a tile has by default: a wave of this many hit records (48 bytes each)
/// fills 128 MiB, the storage binding every WebGPU device offers (and all that lavapipe and
/// Direct3D 12 offer). 2,796,202 rays: frames up to 1920×1440 are one tile.
pub const MAX_TILE_RAYS: u32 = (128 << 20) / 48;

/// The tiles of a frame of `n` primary rays with at most `max` rays each: as few as can be, of
/// equal length but for one ray, in ray order.
pub fn tiles(n: u32, max: u32) -> Vec<Range<u32>> {
    let k = n.div_ceil(max.max(1)).max(1);
    let (base, rem) = (n / k, n % k);
    let mut start = 0;
    (0..k)
        .map(|i| {
            let len = base + (i < rem) as u32;
            let r = start..start + len;
            start += len;
            r
        })
        .collect()
}

impl RenderSettings {
    /// The frame's tiles ([`tiles`] of its pixels, at most `tile_rays` rays each).
    pub fn tiles(&self) -> Vec<Range<u32>> {
        tiles(self.pixels() as u32, self.tile_rays)
    }
}

/// The waves of all tiles of a frame as one frame's waves: those of the same ray type and
/// bounce added up (rays, counters, caches, time), in the order a frame of one tile has them
/// (primary, its shadow rays, the first reflection, its shadow rays, …).
pub fn merge_waves(waves: Vec<WaveReport>) -> Vec<WaveReport> {
    let key = |w: &WaveReport| (w.bounce, w.kind == WaveKind::Shadow);
    let mut out: Vec<WaveReport> = Vec::new();
    for w in waves {
        match out.iter_mut().find(|o| key(o) == key(&w)) {
            Some(o) => {
                o.rays += w.rays;
                o.trace_ms += w.trace_ms;
                if let (Some(a), Some(b)) = (&mut o.stats, &w.stats) {
                    a.merge(b);
                }
                if let (Some(a), Some(b)) = (&mut o.caches, &w.caches) {
                    a.add(b);
                }
            }
            None => out.push(w),
        }
    }
    out.sort_by_key(key);
    out
}

/// Puts a tile's image (slot `j` is the tile's `j`-th primary ray) at the frame's pixels
/// (`pixels[j]`, y · width + x).
pub fn scatter(image: &mut [[f32; 4]], tile: &[[f32; 4]], pixels: &[u32]) {
    for (c, &p) in tile.iter().zip(pixels) {
        image[p as usize] = *c;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiles_cover_the_frame_in_order() {
        for (n, max) in [(1, 1), (10, 3), (10, 10), (11, 10), (2_304_000, MAX_TILE_RAYS), (8_294_400, MAX_TILE_RAYS)] {
            let t = tiles(n, max);
            assert_eq!(t.len() as u32, n.div_ceil(max), "{n} rays, tiles of {max}");
            assert_eq!((t[0].start, t[t.len() - 1].end), (0, n));
            assert!(t.windows(2).all(|w| w[0].end == w[1].start && w[0].len() >= w[1].len()));
            assert!(t.iter().all(|r| r.len() as u32 <= max && t[0].len() - r.len() <= 1), "{t:?}");
        }
    }

    #[test]
    fn merged_waves_keep_a_frames_order() {
        let w = |kind, bounce, rays| WaveReport { kind, bounce, rays, stats: None, caches: None, trace_ms: 1.0 };
        use WaveKind::*;
        // The first tile has no second reflection; the second one has.
        let waves = vec![
            w(Primary, 0, 4),
            w(Shadow, 0, 2),
            w(Reflection, 1, 1),
            w(Primary, 0, 4),
            w(Reflection, 1, 3),
            w(Reflection, 2, 1),
            w(Shadow, 1, 2),
        ];
        let m: Vec<_> = merge_waves(waves).iter().map(|w| (w.kind, w.bounce, w.rays, w.trace_ms)).collect();
        assert_eq!(
            m,
            [
                (Primary, 0, 8, 2.0),
                (Shadow, 0, 2, 1.0),
                (Reflection, 1, 4, 2.0),
                (Shadow, 1, 2, 1.0),
                (Reflection, 2, 1, 1.0)
            ]
        );
    }
}
