//! The paper's Sec. VI-A / Fig. 8 findings, reproduced by the impulse analysis.

use impact::analysis::{inclination_sweep, location_sweep, run_impulse_analysis};
use impact::ImpulseAnalysisSetup;

#[test]
fn total_impulse_falls_monotonically_with_inclination() {
    let rows = inclination_sweep(&ImpulseAnalysisSetup::default()).unwrap();
    assert_eq!(rows.len(), 10);
    assert_eq!(rows[0].angle_deg, 180.0);
    assert_eq!(rows[9].angle_deg, 91.0);
    for pair in rows.windows(2) {
        assert!(
            pair[1].total_ns < pair[0].total_ns,
            "total impulse rises from {} deg ({}) to {} deg ({})",
            pair[0].angle_deg,
            pair[0].total_ns,
            pair[1].angle_deg,
            pair[1].total_ns
        );
    }
    let ratio = rows[9].total_ns / rows[0].total_ns;
    assert!(
        ratio < 0.02,
        "91-degree impulse is {:.2} % of the head-on one",
        100.0 * ratio
    );
}

#[test]
fn tangential_impulse_is_zero_head_on_then_rises_and_falls() {
    let rows = inclination_sweep(&ImpulseAnalysisSetup::default()).unwrap();
    let head_on = &rows[0];
    assert!(head_on.tangential_ns.abs() < 1e-12 * head_on.normal_ns);
    let (imax, max) = rows
        .iter()
        .enumerate()
        .map(|(i, r)| (i, r.tangential_ns))
        .fold((0, 0.0), |acc, x| if x.1 > acc.1 { x } else { acc });
    assert!(
        imax > 0 && imax < rows.len() - 1,
        "tangential peak must be interior, at index {imax}"
    );
    for i in 1..=imax {
        assert!(
            rows[i].tangential_ns > rows[i - 1].tangential_ns,
            "rises up to the peak"
        );
    }
    for i in imax + 1..rows.len() {
        assert!(
            rows[i].tangential_ns < rows[i - 1].tangential_ns,
            "falls after the peak"
        );
    }
    assert!(rows[rows.len() - 1].tangential_ns < 0.1 * max);
    // The normal impulse falls throughout.
    for pair in rows.windows(2) {
        assert!(pair[1].normal_ns < pair[0].normal_ns);
    }
}

#[test]
fn location_nearest_the_centre_of_mass_is_between_the_extremes_for_both_spins() {
    let setup = ImpulseAnalysisSetup::default();
    let rows = location_sweep(&setup).unwrap();
    assert_eq!(rows.len(), 14);
    for omega in [0.2, -0.2] {
        let spin: Vec<_> = rows.iter().filter(|r| r.omega_rad_s == omega).collect();
        assert_eq!(spin.len(), 7);
        let centre = spin
            .iter()
            .min_by(|a, b| a.offset_m.abs().total_cmp(&b.offset_m.abs()))
            .unwrap();
        let min = spin
            .iter()
            .map(|r| r.total_ns)
            .fold(f64::INFINITY, f64::min);
        let max = spin.iter().map(|r| r.total_ns).fold(0.0, f64::max);
        assert!(centre.impact);
        assert!(
            centre.total_ns > min && centre.total_ns < max,
            "omega {omega}: centre {} not strictly between {min} and {max}",
            centre.total_ns
        );
    }
    // Spin direction matters away from the centre, not at it (Hypothesis 2).
    let at = |offset: f64, omega: f64| {
        rows.iter()
            .find(|r| (r.offset_m - offset).abs() < 1e-12 && r.omega_rad_s == omega)
            .unwrap()
            .total_ns
    };
    assert!((at(0.0, 0.2) - at(0.0, -0.2)).abs() < 1e-9 * at(0.0, 0.2));
    assert!((at(0.24, 0.2) - at(0.24, -0.2)).abs() > 0.5 * at(0.0, 0.2));
}

#[test]
fn json_has_the_documented_shape() {
    let analysis = run_impulse_analysis(&ImpulseAnalysisSetup::default()).unwrap();
    let json = serde_json::to_value(&analysis).unwrap();
    let first = &json["inclination"][0];
    for key in ["angle_deg", "normal_ns", "tangential_ns", "total_ns"] {
        assert!(first[key].is_number(), "missing {key}");
    }
    let loc = &json["location"][0];
    for key in [
        "offset_m",
        "omega_rad_s",
        "normal_ns",
        "tangential_ns",
        "total_ns",
    ] {
        assert!(loc[key].is_number(), "missing {key}");
    }
    assert!(json["parameters"]["friction"].is_number());
}

#[test]
fn invalid_setups_are_rejected() {
    let mut setup = ImpulseAnalysisSetup::default();
    setup.inclinations_deg.push(90.0);
    assert!(inclination_sweep(&setup).is_err());
    let mut setup = ImpulseAnalysisSetup::default();
    setup.location_offsets_m.push(0.3);
    assert!(location_sweep(&setup).is_err());
    let mut setup = ImpulseAnalysisSetup::default();
    setup.mass = 0.0;
    assert!(run_impulse_analysis(&setup).is_err());
}
