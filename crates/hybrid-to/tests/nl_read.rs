//! The `.nl` reader on files written by Pyomo and by hand.

use hybrid_to::nl::{read_nl, Sense};

const PYOMO_HS71: &str = include_str!("peers/data/pyomo_hs71.nl");

#[test]
fn pyomo_file_with_common_expression_and_range() {
    let model = read_nl(PYOMO_HS71.as_bytes()).unwrap();
    let p = &model.problem;
    assert_eq!((p.n, p.m()), (4, 4));
    assert_eq!(p.sense, Sense::Minimize);
    assert_eq!(p.x0, vec![1.0, 5.0, 5.0, 1.0]);
    let f = p.objective_at(&p.x0);
    assert!((f - 16.0).abs() < 1e-12, "{f}");
    let g = p.constraints_at(&p.x0);
    let expected = [25.0, 52.0, 1f64.sin() + 0.5f64.exp() + 5.0, 16.0];
    for (a, b) in g.iter().zip(expected) {
        assert!((a - b).abs() < 1e-12, "{a} vs {b}");
    }
    let c = &p.constraints;
    assert_eq!((c[0].lower, c[0].upper), (25.0, f64::INFINITY));
    assert_eq!((c[1].lower, c[1].upper), (40.0, 40.0));
    assert_eq!((c[2].lower, c[2].upper), (-1.0, 10.0));
    assert_eq!((c[3].lower, c[3].upper), (f64::NEG_INFINITY, 30.0));
    assert_eq!(p.x_lower, vec![1.0; 4]);
    assert_eq!(p.x_upper, vec![5.0; 4]);
}

/// Pyomo's hanging chain with 10,000 variables (written by
/// `tests/peers/hanging_chain_nl.py 5000`): values at the file's x0 agree with
/// Pyomo's own evaluation (energy 4.742150499910439, length 2.8065079541935263).
#[test]
fn pyomo_hanging_chain_values_at_x0() {
    let data = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/peers/data/hanging_chain_5000.nl"
    ))
    .unwrap();
    let model = read_nl(&data).unwrap();
    let p = &model.problem;
    assert_eq!((p.n, p.m()), (10_000, 5001));
    assert_eq!(model.header.n_common, 5001);
    let f = p.objective_at(&p.x0);
    assert!((f - 4.742150499910439).abs() < 1e-12, "{f}");
    let g = p.constraints_at(&p.x0);
    let equalities = p.constraints.iter().filter(|c| c.lower == c.upper).count();
    assert_eq!(equalities, 5001);
    // The length constraint is the only one far from zero at x0.
    let length = g
        .iter()
        .zip(&p.constraints)
        .map(|(v, c)| v - c.lower)
        .fold(0.0f64, |a, v| if v.abs() > a.abs() { v } else { a });
    assert!(
        (length - (2.8065079541935263 - 4.0)).abs() < 1e-9,
        "{length}"
    );
}
