//! Exact derivatives of parsed `.nl` expressions agree with the derivative
//! checker (central finite differences), for every supported operator.

use hybrid_to::derivative_check::{check_derivatives, DerivativeCheckSettings};
use hybrid_to::nl::{read_nl, CompiledNlp};
use hybrid_to::Nlp;

const PYOMO_HS71: &str = include_str!("peers/data/pyomo_hs71.nl");

/// One constraint per operator (text encoding), on 3 variables at x0.
/// Unary operators take x0 in (0, 1) (inside every domain), binary ones
/// (x0, x1), and the objective couples everything through a common expression.
fn all_operators_file() -> String {
    let unary = [
        15, 16, 37, 38, 39, 40, 41, 42, 43, 44, 45, 46, 47, 49, 50, 51, 53, 77,
    ];
    let binary = [0, 1, 2, 3, 5, 48];
    let mut body = String::new();
    let mut k = 0;
    for op in unary {
        body.push_str(&format!("C{k}\no{op}\nv0\n"));
        k += 1;
    }
    for op in binary {
        body.push_str(&format!("C{k}\no{op}\nv0\nv1\n"));
        k += 1;
    }
    // x^c, c^x, acosh(x2 + 1.2), and a sum of the common expression.
    body.push_str(&format!("C{k}\no76\nv1\nn2.5\n"));
    k += 1;
    body.push_str(&format!("C{k}\no78\nn1.7\nv2\n"));
    k += 1;
    body.push_str(&format!("C{k}\no52\no0\nv2\nn1.2\n"));
    k += 1;
    body.push_str(&format!("C{k}\no54\n3\nv3\nv1\no2\nv3\nv3\n"));
    k += 1;
    let m = k;
    let mut ranges = String::from("r\n");
    for _ in 0..m {
        ranges.push_str("3\n");
    }
    format!(
        "g3 1 1 0\n 3 {m} 1 0 0\n {m} 1\n 0 0\n 3 3 3\n 0 0 0 1\n 0 0 0 0 0\n 0 3\n 0 0\n 1 0 0 0 0\n\
         V3 1 0\n2 0.5\no2\nv0\no41\nv1\n{body}O0 0\no5\nv3\nn2\n{ranges}b\n3\n3\n3\nx3\n0 0.35\n1 0.6\n2 0.8\n"
    )
}

fn check(nlp: &mut CompiledNlp, x: &[f64], what: &str) {
    let report = check_derivatives(nlp, x, &DerivativeCheckSettings::default()).unwrap();
    assert!(report.passed, "{what}: {:?}", report.worst);
}

#[test]
fn every_operator_differentiates_exactly() {
    let model = read_nl(all_operators_file().as_bytes()).unwrap();
    let mut nlp = CompiledNlp::new(&model.problem).unwrap();
    let dims = nlp.dims();
    assert_eq!(dims.n, 3);
    check(&mut nlp, &model.problem.x0, "all operators at x0");
    check(&mut nlp, &[0.2, 0.45, 1.3], "all operators elsewhere");
}

#[test]
fn pyomo_file_differentiates_exactly() {
    let model = read_nl(PYOMO_HS71.as_bytes()).unwrap();
    let mut nlp = CompiledNlp::new(&model.problem).unwrap();
    check(&mut nlp, &model.problem.x0, "HS71 at x0");
    check(&mut nlp, &[1.5, 3.2, 2.7, 1.1], "HS71 elsewhere");
}

#[test]
fn compiled_values_equal_the_graph_evaluator() {
    let model = read_nl(all_operators_file().as_bytes()).unwrap();
    let mut nlp = CompiledNlp::new(&model.problem).unwrap();
    let dims = nlp.dims();
    let mut out = hybrid_to::EvalOutput::new(&dims);
    let x = [0.2, 0.45, 1.3];
    nlp.eval(&x, &hybrid_to::EvalRequest::values(), &mut out)
        .unwrap();
    let f = model.problem.objective_at(&x);
    assert!((out.objective - f).abs() <= 1e-13 * f.abs().max(1.0));
    for (a, b) in out.constraints.iter().zip(model.problem.constraints_at(&x)) {
        assert!((a - b).abs() <= 1e-13 * b.abs().max(1.0), "{a} vs {b}");
    }
}
