//! The measurements behind `hart tables` and `hart bench`, as library functions with typed results: a caller
//! gets the rows the command prints (and serialises with `--json`), for its own scenes and
//! hardware files. The command line adds the arguments, the progress bar and the text.

pub mod bench;
pub mod tables;
// Traced on a device and timed on the host: native only, as the blocking readbacks are.
#[cfg(not(target_arch = "wasm32"))]
pub mod trace;
pub mod trees;

/// What a long measurement reports as it goes: how many steps it takes, then the name of each
/// step as it starts. `hart` shows a progress bar; `()` ignores both.
pub trait Progress {
    fn begin(&mut self, _steps: u64) {}
    fn step(&mut self, _what: &str) {}
}

impl Progress for () {}

/// Where the tables' (and a hardware sweep point's) frame rates come from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Timing {
    /// The analytical model's per-resource bounds (`crate::model::timing`).
    #[default]
    Bounds,
    /// The cycle-level simulation (`crate::cycle`).
    Cycle,
}

crate::named_enum!(Timing { Bounds => "bounds", Cycle => "cycle" });
