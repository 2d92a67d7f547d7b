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
}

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

    pub fn err(&self, what: String) -> SceneError {
        SceneError::Invalid { scene: self.spec.name.clone(), what }
    }
}
