//! Readers for the CSV trajectory format of the shared data set
//! (`t,px,py,pz,qw,qx,qy,qz` for measurements, plus `vx,vy,vz,wx,wy,wz` for the truth;
//! one header line, world-frame angular velocity, quaternion `w` first).

use std::path::Path;

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{EstimationError, Result};
use crate::measurement::PoseMeasurement;
use crate::state::RigidBodyState;

/// One ground-truth sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TruthSample {
    /// Time (s).
    pub t: f64,
    /// True state.
    pub state: RigidBodyState,
}

fn parse_rows(path: &Path, text: &str, columns: usize) -> Result<Vec<Vec<f64>>> {
    let name = path.display().to_string();
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        if line.trim().is_empty() {
            continue;
        }
        let values: std::result::Result<Vec<f64>, _> =
            line.split(',').map(|v| v.trim().parse::<f64>()).collect();
        let values = values.map_err(|e| EstimationError::Parse {
            path: name.clone(),
            line: i + 1,
            reason: e.to_string(),
        })?;
        if values.len() < columns {
            return Err(EstimationError::Parse {
                path: name,
                line: i + 1,
                reason: format!("expected {columns} columns, found {}", values.len()),
            });
        }
        rows.push(values);
    }
    Ok(rows)
}

fn read(path: &Path, columns: usize) -> Result<Vec<Vec<f64>>> {
    let text = std::fs::read_to_string(path).map_err(|e| EstimationError::Io {
        path: path.display().to_string(),
        reason: e.to_string(),
    })?;
    parse_rows(path, &text, columns)
}

fn v3(r: &[f64], at: usize) -> Vector3<f64> {
    Vector3::new(r[at], r[at + 1], r[at + 2])
}

/// Reads a measurement file (quaternions are kept raw; the filter validates them).
///
/// # Errors
/// [`EstimationError::Io`] or [`EstimationError::Parse`].
pub fn read_measurements(path: impl AsRef<Path>) -> Result<Vec<PoseMeasurement>> {
    let rows = read(path.as_ref(), 8)?;
    Ok(rows
        .iter()
        .map(|r| PoseMeasurement::new(r[0], v3(r, 1), Quaternion::new(r[4], r[5], r[6], r[7])))
        .collect())
}

/// Reads a ground-truth file.
///
/// # Errors
/// [`EstimationError::Io`] or [`EstimationError::Parse`].
pub fn read_truth(path: impl AsRef<Path>) -> Result<Vec<TruthSample>> {
    let rows = read(path.as_ref(), 14)?;
    Ok(rows
        .iter()
        .map(|r| TruthSample {
            t: r[0],
            state: RigidBodyState {
                position: v3(r, 1),
                orientation: UnitQuaternion::from_quaternion(Quaternion::new(
                    r[4], r[5], r[6], r[7],
                )),
                linear_velocity: v3(r, 8),
                angular_velocity: v3(r, 11),
            },
        })
        .collect())
}

/// The truth sample nearest to time `t` (s), if any.
#[must_use]
pub fn truth_at(truth: &[TruthSample], t: f64) -> Option<&TruthSample> {
    truth
        .iter()
        .min_by(|a, b| (a.t - t).abs().total_cmp(&(b.t - t).abs()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_reports_bad_lines() {
        let p = Path::new("x.csv");
        let ok = parse_rows(p, "t,a\n0.0,1,2,3,1,0,0,0\n", 8);
        assert_eq!(ok.map(|r| r.len()).unwrap_or(0), 1);
        let short = parse_rows(p, "t\n0.0,1\n", 8);
        assert!(matches!(short, Err(EstimationError::Parse { line: 2, .. })));
        let junk = parse_rows(p, "t\n0.0,x,2,3,1,0,0,0\n", 8);
        assert!(matches!(junk, Err(EstimationError::Parse { line: 2, .. })));
    }
}
