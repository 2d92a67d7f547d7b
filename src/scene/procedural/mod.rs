//! Procedural stand-ins for the paper's four benchmark scenes (Cloth, Fairy, Dragon, Lion), with
//! its triangle counts and motion character. All are deterministic functions of their TOML.

pub mod cloth;
pub mod fairy;
pub mod fracture;
pub mod shapes;

use super::spec::SceneSpec;
use super::{Material, SceneError};
use serde::de::DeserializeOwned;

/// What a generator gets: the spec and the materials in scene order.
pub struct Ctx<'a> {
    pub spec: &'a SceneSpec,
    pub materials: &'a [(String, Material)],
    /// The most triangles the scene may have (`SceneSpec::generate_within`).
    pub max_triangles: u64,
}

/// The most triangles a scene TOML may ask for, and the most triangles × key frames: the
/// positions of a scene at these sizes take several GiB; above them a typo (`grid = 2000000`)
/// is an error rather than an allocation that ends the process.
pub const MAX_TRIANGLES: u64 = 1 << 26;
pub const MAX_TRIANGLE_KEY_FRAMES: u64 = 1 << 31;

impl Ctx<'_> {
    /// The index of the material with this role name.
    pub fn material(&self, role: &str) -> Result<usize, SceneError> {
        self.materials.iter().position(|(n, _)| n == role).ok_or_else(|| {
            self.err(format!(
                "the '{}' generator needs a material named '{role}' ([materials.{role}])",
                self.spec.generator
            ))
        })
    }

    /// The generator's parameters, with its defaults for what the TOML leaves out.
    pub fn params<P: DeserializeOwned>(&self) -> Result<P, SceneError> {
        P::deserialize(toml::Value::Table(self.spec.params.clone())).map_err(|e| self.err(format!("[params]: {e}")))
    }

    /// Key-frame times: `key_frames` keys evenly over `[0, duration_s]`.
    pub fn times(&self) -> Vec<f32> {
        let n = self.spec.key_frames;
        if n == 1 {
            return vec![0.0];
        }
        (0..n).map(|k| self.spec.duration_s * k as f32 / (n - 1) as f32).collect()
    }

    /// Refuses a scene whose parameters ask for more than `max_triangles` (counted from the
    /// parameters, before anything is allocated), naming the count and what it came from.
    pub fn check_size(&self, triangles: u64, from: &str) -> Result<(), SceneError> {
        let frames = self.spec.key_frames as u64;
        if triangles > self.max_triangles || triangles.saturating_mul(frames) > MAX_TRIANGLE_KEY_FRAMES {
            return Err(self.err(format!(
                "[params] ask for {triangles} triangles ({from}) in {frames} key frames: at most {} triangles \
                 and {MAX_TRIANGLE_KEY_FRAMES} triangles × key frames",
                self.max_triangles
            )));
        }
        Ok(())
    }

    pub fn err(&self, what: String) -> SceneError {
        SceneError::Invalid { scene: self.spec.name.clone(), what }
    }
}
