//! Text helpers the tables' printers share.

/// An optional figure, or "-" where the paper has none.
pub fn opt(x: Option<f64>, decimals: usize) -> String {
    x.map_or("-".to_string(), |x| format!("{x:.decimals$}"))
}
