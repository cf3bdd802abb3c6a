//! Every Hock-Schittkowski problem of the reference file compiled by the
//! model: the same values as the parser's own evaluator, and exact
//! derivatives by the derivative checker.

use hybrid_to::derivative_check::{check_derivatives, DerivativeCheckSettings};
use hybrid_to::problems::hock_schittkowski::{parse_document, HsProblem};
use hybrid_to::{EvalOutput, EvalRequest, Nlp, NlpBounds};
use std::path::PathBuf;

fn problems() -> Option<Vec<HsProblem>> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/reference/hock-schittkowski.md");
    let Ok(text) = std::fs::read_to_string(&path) else {
        eprintln!("note: {} not found, skipping", path.display());
        return None;
    };
    Some(parse_document(&text).unwrap())
}

#[test]
fn model_values_at_x0_equal_the_parsers_evaluator() {
    let Some(problems) = problems() else { return };
    for p in &problems {
        let mut nlp = p.nlp().unwrap_or_else(|e| panic!("{}: {e}", p.name));
        let dims = nlp.dims();
        assert_eq!(
            (dims.n, dims.m),
            (p.n, p.n_equality + p.n_inequality),
            "{}",
            p.name
        );
        let mut bounds = NlpBounds::default();
        nlp.bounds(&mut bounds);
        assert_eq!(bounds.x_lower, p.x_lower, "{}", p.name);
        assert_eq!(bounds.x_upper, p.x_upper, "{}", p.name);
        for k in 0..dims.m {
            let eq = k < p.n_equality;
            assert_eq!(bounds.g_lower[k], 0.0);
            assert_eq!(bounds.g_upper[k], if eq { 0.0 } else { f64::INFINITY });
        }
        let mut out = EvalOutput::new(&dims);
        nlp.eval(&p.x0, &EvalRequest::values(), &mut out)
            .unwrap_or_else(|e| panic!("{}: {e}", p.name));
        let f = p.expr.objective_at(&p.x0);
        assert!(
            (out.objective - f).abs() <= 1e-12 * f.abs().max(1.0),
            "{}: model {} vs parser {f}",
            p.name,
            out.objective
        );
        for (a, b) in out.constraints.iter().zip(p.expr.constraints_at(&p.x0)) {
            assert!(
                (a - b).abs() <= 1e-12 * b.abs().max(1.0),
                "{}: {a} vs {b}",
                p.name
            );
        }
    }
}

#[test]
fn derivatives_agree_with_the_checker_on_every_problem() {
    let Some(problems) = problems() else { return };
    for p in &problems {
        let mut nlp = p.nlp().unwrap();
        let report = check_derivatives(&mut nlp, &p.x0, &DerivativeCheckSettings::default())
            .unwrap_or_else(|e| panic!("{}: {e}", p.name));
        assert!(report.passed, "{}: {:?}", p.name, report.worst);
    }
}
