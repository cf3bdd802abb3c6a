//! The perturbed initial states of the reference MMTO's warm starts, read from
//! `../shared/reference/mmto-reference/reference-solution.json` (shared by the
//! `mmto_reference` and `mmto_warm_diag` examples).

use anyhow::{Context, Result};

/// Where the reference solution lives, relative to this package.
pub const REFERENCE_SOLUTION: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../shared/reference/mmto-reference/reference-solution.json"
);

/// The 12-entry initial states of case `name` (e.g. `aware_A`); `None` when the
/// reference file is absent (a user who installed only the crate).
///
/// # Errors
/// A file that is there but malformed, or a state that is not 12 numbers.
pub fn perturbed_states(name: &str) -> Result<Option<Vec<[f64; 12]>>> {
    let Ok(text) = std::fs::read_to_string(REFERENCE_SOLUTION) else {
        return Ok(None);
    };
    let json: serde_json::Value = serde_json::from_str(&text)?;
    json["cases"][name]["warm_perturbed_initial_states"]
        .as_array()
        .context("warm_perturbed_initial_states")?
        .iter()
        .map(|s| {
            let v: Vec<f64> = s
                .as_array()
                .context("state")?
                .iter()
                .filter_map(serde_json::Value::as_f64)
                .collect();
            v.try_into()
                .map_err(|_| anyhow::anyhow!("state of length != 12"))
        })
        .collect::<Result<Vec<_>>>()
        .map(Some)
}
