//! The `.nl` reader on files written by Pyomo and by hand.

use hybrid_to::nl::{read_nl, Sense};

const PYOMO_HS71: &str = include_str!("data/pyomo_hs71.nl");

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
