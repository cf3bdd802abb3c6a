//! Indirect force control set points (paper Appendix B).
//!
//! The robots run Cartesian impedance control, where the contact force obeys
//! eq. (48): `F = K (x_v − x) − D ẋ`. With the penetration speed small in
//! contact, the set point that makes the impedance controller exert a planned
//! force `F` at a planned stiffness `K` is eq. (49), per axis:
//!
//! ```text
//! x_d = x + F / K
//! ```
//!
//! [`indirect_force_setpoint`] implements (49), [`force_from_setpoint`] its
//! inverse `F = K (x_d − x)`, and [`impedance_feedforward_offset`] the extra
//! set-point offset `(m ẍ + D ẋ) / K` that also cancels the inertial and
//! damping terms of the full model `m ẍ + D ẋ + K Δx = F` (eq. 6) when the
//! planned motion is not quasi-static.
//!
//! All functions work per axis on any fixed size `N` (3 for translation in m,
//! N and N/m; 6 for a full wrench with rotational axes in rad, N·m, N·m/rad).

use nalgebra::SVector;

use crate::error::{DriverError, Result};

fn check_finite<const N: usize>(v: &SVector<f64, N>, name: &'static str) -> Result<()> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(DriverError::argument(
            name,
            format!("entry {i} is not finite"),
        )),
        None => Ok(()),
    }
}

fn check_stiffness<const N: usize>(k: &SVector<f64, N>) -> Result<()> {
    check_finite(k, "stiffness")?;
    match k.iter().position(|&x| x <= 0.0) {
        Some(i) => Err(DriverError::argument(
            "stiffness",
            format!("entry {i} must be positive, got {}", k[i]),
        )),
        None => Ok(()),
    }
}

/// Eq. (49): the impedance set point `x_d = x + F / K`, per axis.
///
/// `position` is the nominal (planned) end-effector position, `force` the
/// planned contact force the robot should exert, `stiffness` the planned
/// diagonal stiffness (positive).
///
/// # Errors
/// `InvalidArgument` for non-finite input or a stiffness entry ≤ 0.
///
/// # Example
/// ```
/// use nalgebra::Vector3;
/// let xd = iiwa_driver::force::indirect_force_setpoint(
///     &Vector3::new(0.5, 0.0, 0.3),
///     &Vector3::new(20.0, 0.0, 0.0),
///     &Vector3::new(1000.0, 1000.0, 1000.0),
/// ).unwrap();
/// approx::assert_relative_eq!(xd.x, 0.52);
/// ```
pub fn indirect_force_setpoint<const N: usize>(
    position: &SVector<f64, N>,
    force: &SVector<f64, N>,
    stiffness: &SVector<f64, N>,
) -> Result<SVector<f64, N>> {
    check_finite(position, "position")?;
    check_finite(force, "force")?;
    check_stiffness(stiffness)?;
    Ok(position + force.component_div(stiffness))
}

/// Inverse of eq. (49): the force `F = K (x_d − x)` a set point produces in
/// static contact.
///
/// # Errors
/// `InvalidArgument` for non-finite input or a stiffness entry ≤ 0.
pub fn force_from_setpoint<const N: usize>(
    setpoint: &SVector<f64, N>,
    position: &SVector<f64, N>,
    stiffness: &SVector<f64, N>,
) -> Result<SVector<f64, N>> {
    check_finite(setpoint, "setpoint")?;
    check_finite(position, "position")?;
    check_stiffness(stiffness)?;
    Ok((setpoint - position).component_mul(stiffness))
}

/// The dynamic part of the set-point offset, `(m ẍ + D ẋ) / K` per axis,
/// for the full impedance model `m ẍ + D ẋ + K Δx = F` (eq. 6): add it to
/// the result of [`indirect_force_setpoint`] when the planned motion has
/// non-negligible velocity `ẋ` (m/s) and acceleration `ẍ` (m/s²).
/// `mass` is the desired apparent mass (kg, ≥ 0) and `damping` (N·s/m, ≥ 0).
///
/// # Errors
/// `InvalidArgument` for non-finite input, negative mass or damping, or a
/// stiffness entry ≤ 0.
pub fn impedance_feedforward_offset<const N: usize>(
    mass: &SVector<f64, N>,
    damping: &SVector<f64, N>,
    stiffness: &SVector<f64, N>,
    velocity: &SVector<f64, N>,
    acceleration: &SVector<f64, N>,
) -> Result<SVector<f64, N>> {
    check_finite(mass, "mass")?;
    check_finite(damping, "damping")?;
    check_finite(velocity, "velocity")?;
    check_finite(acceleration, "acceleration")?;
    check_stiffness(stiffness)?;
    if mass.iter().any(|&m| m < 0.0) {
        return Err(DriverError::argument("mass", "must be non-negative"));
    }
    if damping.iter().any(|&d| d < 0.0) {
        return Err(DriverError::argument("damping", "must be non-negative"));
    }
    Ok(
        (mass.component_mul(acceleration) + damping.component_mul(velocity))
            .component_div(stiffness),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Vector3, Vector6};
    use proptest::prelude::*;

    #[test]
    fn rejects_bad_stiffness_and_nan() {
        let x = Vector3::new(0.0, 0.0, 0.0);
        let f = Vector3::new(1.0, 2.0, 3.0);
        assert!(indirect_force_setpoint(&x, &f, &Vector3::new(1.0, 0.0, 1.0)).is_err());
        assert!(indirect_force_setpoint(&x, &f, &Vector3::new(1.0, -5.0, 1.0)).is_err());
        assert!(indirect_force_setpoint(&Vector3::new(f64::NAN, 0.0, 0.0), &f, &f).is_err());
        assert!(impedance_feedforward_offset(&-f, &f, &f, &f, &f).is_err());
    }

    #[test]
    fn feedforward_balances_the_full_model() {
        // m ẍ + D ẋ + K Δx = F with Δx = F/K − (mẍ + Dẋ)/K.
        let m = Vector6::repeat(2.0);
        let d = Vector6::repeat(80.0);
        let k = Vector6::repeat(800.0);
        let v = Vector6::new(0.1, -0.2, 0.3, 0.0, 0.1, 0.0);
        let a = Vector6::new(1.0, 0.0, -2.0, 0.5, 0.0, 0.0);
        let f = Vector6::new(10.0, 0.0, 5.0, 1.0, 0.0, 0.0);
        let x = Vector6::zeros();
        let dx = indirect_force_setpoint(&x, &f, &k).unwrap()
            - impedance_feedforward_offset(&m, &d, &k, &v, &a).unwrap();
        let residual = m.component_mul(&a) + d.component_mul(&v) + k.component_mul(&dx) - f;
        assert!(residual.norm() < 1e-12);
    }

    proptest! {
        #[test]
        fn setpoint_and_inverse_round_trip(
            x in proptest::array::uniform3(-2.0f64..2.0),
            f in proptest::array::uniform3(-300.0f64..300.0),
            k in proptest::array::uniform3(10.0f64..5000.0),
        ) {
            let (x, f, k) = (Vector3::from(x), Vector3::from(f), Vector3::from(k));
            let xd = indirect_force_setpoint(&x, &f, &k).unwrap();
            let back = force_from_setpoint(&xd, &x, &k).unwrap();
            prop_assert!((back - f).norm() <= 1e-9 * (1.0 + f.norm()));
        }
    }
}
