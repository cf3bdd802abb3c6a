//! Where the two robots stand and where their pads start.
//!
//! Defaults are those of the reference NLP (`mmto-reference/README.md` §1, §3.2):
//! bases at `(±0.5, 0, 0)` facing `+y` (base x axis along world `+y`), workspace
//! spheres of radius 0.8 m around joint 2 (0.36 m above each base), pads starting at
//! `(±0.42, 0.60, 0.55)` at rest. Arm 0 is the one at `+x`.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use super::error::{PipelineError, Result};

/// Height of the iiwa 14 R820's joint 2 above its base (m).
pub const JOINT2_HEIGHT_M: f64 = 0.36;

/// The bimanual set-up; in JSON, missing fields keep their defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct RobotLayout {
    /// Base poses (world ← base), arm 0 then arm 1. Default: `(±0.5, 0, 0)`, yawed
    /// +90° so that both face `+y`.
    pub bases: [Isometry3<f64>; 2],
    /// Workspace sphere radius around joint 2 (m). Default 0.8.
    pub workspace_radius_m: f64,
    /// Pad-centre start positions, world (m). Default `(±0.42, 0.60, 0.55)`.
    pub pad_start: [Vector3<f64>; 2],
    /// Pad centre in the flange frame (m): force sensor plus pad along the flange z
    /// axis. Default `(0, 0, 0.1)`.
    pub tool_offset: Vector3<f64>,
    /// How far in front of the workspace midpoint the catch is aimed, along the
    /// bases' facing direction (m). Default 0.45. At the midpoint itself the pads sit
    /// 0.19 m beside joint 2, with the elbow folded and the joints far from the speeds a
    /// catch needs; 0.45 m ahead they are about 0.55 m from joint 2, mid-reach.
    pub catch_reach_m: f64,
    /// Height of the catch target above the workspace centres (m). Default 0.2 (the
    /// pads start at 0.55 m, 0.19 m above joint 2).
    pub catch_height_m: f64,
}

impl Default for RobotLayout {
    fn default() -> Self {
        let facing_y =
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2);
        Self {
            bases: [
                Isometry3::from_parts(Translation3::new(0.5, 0.0, 0.0), facing_y),
                Isometry3::from_parts(Translation3::new(-0.5, 0.0, 0.0), facing_y),
            ],
            workspace_radius_m: 0.8,
            pad_start: [
                Vector3::new(0.42, 0.60, 0.55),
                Vector3::new(-0.42, 0.60, 0.55),
            ],
            tool_offset: Vector3::new(0.0, 0.0, 0.1),
            catch_reach_m: 0.45,
            catch_height_m: 0.2,
        }
    }
}

impl RobotLayout {
    /// Checks finiteness, a positive radius and distinct workspace centres.
    ///
    /// # Errors
    /// [`PipelineError::InvalidSetting`] naming the bad field.
    pub fn validate(&self) -> Result<()> {
        let finite = |v: &Vector3<f64>| v.iter().all(|x| x.is_finite());
        for base in &self.bases {
            if !finite(&base.translation.vector)
                || !base.rotation.coords.iter().all(|x| x.is_finite())
            {
                return Err(PipelineError::setting("bases", "not finite"));
            }
        }
        if !(self.workspace_radius_m.is_finite() && self.workspace_radius_m > 0.0) {
            return Err(PipelineError::setting(
                "workspace_radius_m",
                "must be positive",
            ));
        }
        if !self.pad_start.iter().all(finite) {
            return Err(PipelineError::setting("pad_start", "not finite"));
        }
        if !finite(&self.tool_offset) {
            return Err(PipelineError::setting("tool_offset", "not finite"));
        }
        if !(self.catch_reach_m.is_finite() && self.catch_height_m.is_finite()) {
            return Err(PipelineError::setting(
                "catch_reach_m / catch_height_m",
                "not finite",
            ));
        }
        let [c0, c1] = self.workspace_centres();
        if (c0 - c1).norm() < 1e-6 {
            return Err(PipelineError::setting(
                "bases",
                "the two workspace centres coincide",
            ));
        }
        Ok(())
    }

    /// Centres of the workspace spheres: joint 2 of each arm, world (m).
    #[must_use]
    pub fn workspace_centres(&self) -> [Vector3<f64>; 2] {
        self.bases.map(|b| {
            b.transform_point(&nalgebra::Point3::new(0.0, 0.0, JOINT2_HEIGHT_M))
                .coords
        })
    }

    /// The midpoint between the two workspace centres (paper VII-A, "the centre of the
    /// workspace of the bimanual robot system"); see [`Self::catch_target`].
    #[must_use]
    pub fn workspace_centre(&self) -> Vector3<f64> {
        let [c0, c1] = self.workspace_centres();
        (c0 + c1) * 0.5
    }

    /// The catching target: the workspace midpoint moved [`Self::catch_reach_m`]
    /// forward (along base 0's x axis, the facing direction) and
    /// [`Self::catch_height_m`] up. The contact knot is the predicted knot nearest it.
    #[must_use]
    pub fn catch_target(&self) -> Vector3<f64> {
        let forward = self.bases[0].rotation * Vector3::x();
        self.workspace_centre() + forward * self.catch_reach_m + Vector3::z() * self.catch_height_m
    }

    /// Unit direction from arm 1's workspace centre to arm 0's: the axis along which
    /// the two pads squeeze the object.
    #[must_use]
    pub fn squeeze_axis(&self) -> Vector3<f64> {
        let [c0, c1] = self.workspace_centres();
        (c0 - c1).try_normalize(1e-12).unwrap_or_else(Vector3::x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_layout_centres() {
        let layout = RobotLayout::default();
        let [c0, c1] = layout.workspace_centres();
        assert!((c0 - Vector3::new(0.5, 0.0, 0.36)).norm() < 1e-12);
        assert!((c1 - Vector3::new(-0.5, 0.0, 0.36)).norm() < 1e-12);
        assert!((layout.workspace_centre() - Vector3::new(0.0, 0.0, 0.36)).norm() < 1e-12);
        assert!((layout.squeeze_axis() - Vector3::x()).norm() < 1e-12);
        assert!((layout.catch_target() - Vector3::new(0.0, 0.45, 0.56)).norm() < 1e-12);
        assert!(layout.validate().is_ok());
    }

    #[test]
    fn rejects_bad_layouts() {
        let layout = RobotLayout {
            workspace_radius_m: -1.0,
            ..RobotLayout::default()
        };
        assert!(layout.validate().is_err());
        let mut layout = RobotLayout::default();
        layout.bases[1] = layout.bases[0];
        assert!(layout.validate().is_err());
        let mut layout = RobotLayout::default();
        layout.pad_start[0].x = f64::NAN;
        assert!(layout.validate().is_err());
    }
}
