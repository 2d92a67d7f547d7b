//! Sampling the animation at a time: which two key frames, with which weight.

use super::{Camera, Mesh};
use glam::Vec3;

/// The two key frames bracketing a time and the weight of the second: the GTU's input.
/// `k0 == k1` (and `w == 0`) when the time is at or outside the ends, or the mesh has one key.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KeySample {
    pub k0: usize,
    pub k1: usize,
    pub w: f32,
}

impl KeySample {
    /// Brackets `t` in `times` (strictly increasing, not empty). Times outside the range clamp
    /// to the first or last key; a time equal to a key time gives that key with weight 0.
    pub fn at(times: &[f32], t: f32) -> KeySample {
        let last = times.len() - 1;
        if last == 0 || t.is_nan() || t <= times[0] {
            return KeySample { k0: 0, k1: 0, w: 0.0 };
        }
        if t >= times[last] {
            return KeySample { k0: last, k1: last, w: 0.0 };
        }
        // First key strictly after t; t lies in [times[i-1], times[i]).
        let i = times.partition_point(|&k| k <= t);
        let (t0, t1) = (times[i - 1], times[i]);
        let w = (t - t0) / (t1 - t0);
        if w == 0.0 {
            KeySample { k0: i - 1, k1: i - 1, w: 0.0 }
        } else {
            KeySample { k0: i - 1, k1: i, w }
        }
    }

    /// Key-frame interpolation, `a + w (b - a)`: one multiply and two adds per component, and
    /// exactly `a` at `w = 0`. The GTU geometry kernel uses the same expression.
    #[inline]
    pub fn lerp(&self, a: Vec3, b: Vec3) -> Vec3 {
        if self.k0 == self.k1 {
            return a;
        }
        Vec3::new(a.x + self.w * (b.x - a.x), a.y + self.w * (b.y - a.y), a.z + self.w * (b.z - a.z))
    }
}

impl Mesh {
    /// The key sample at `t`: of the key frames, or of the skin's joint keys when skinned.
    /// Equal samples mean equal positions.
    pub fn sample(&self, t: f32) -> KeySample {
        match &self.skin {
            Some(s) => KeySample::at(&s.times, t),
            None => KeySample::at(&self.times, t),
        }
    }

    /// Vertex positions at time `t` (the CPU twin of the GTU's interpolation, or of the
    /// skinning pass for a skinned mesh).
    pub fn positions_at(&self, t: f32) -> Vec<Vec3> {
        if let Some(skin) = &self.skin {
            return skin.apply(&self.key_frames[0], &skin.matrices_at(t));
        }
        let s = self.sample(t);
        let (a, b) = (&self.key_frames[s.k0], &self.key_frames[s.k1]);
        if s.k0 == s.k1 {
            return a.clone();
        }
        a.iter().zip(b).map(|(&p, &q)| s.lerp(p, q)).collect()
    }
}

pub(super) fn camera_keys(c: &Camera, t: f32) -> (Vec3, Vec3) {
    if c.keys.is_empty() {
        return (Vec3::from(c.eye), Vec3::from(c.target));
    }
    let times: Vec<f32> = c.keys.iter().map(|k| k.time).collect();
    let s = KeySample::at(&times, t);
    let (a, b) = (&c.keys[s.k0], &c.keys[s.k1]);
    (s.lerp(Vec3::from(a.eye), Vec3::from(b.eye)), s.lerp(Vec3::from(a.target), Vec3::from(b.target)))
}
