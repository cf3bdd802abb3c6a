//! The Hock-Schittkowski reference file parses completely and its formulas
//! evaluate to the published optimum at Ipopt's published solution.

use hybrid_to::problems::hock_schittkowski::{parse_document, HsProblem};
use std::path::PathBuf;

fn reference_text() -> Option<String> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/reference/hock-schittkowski.md");
    match std::fs::read_to_string(&path) {
        Ok(t) => Some(t),
        Err(_) => {
            eprintln!("note: {} not found, skipping", path.display());
            None
        }
    }
}

/// Ipopt's objective (`- Ipopt: ..., f = v, ...`) and point (`- Ipopt x = (...)`)
/// for each problem, from the raw text.
fn ipopt_solutions(text: &str) -> Vec<(String, f64, Vec<f64>)> {
    let mut out = Vec::new();
    let mut name = String::new();
    let mut f = f64::NAN;
    for line in text.lines() {
        if let Some(n) = line.strip_prefix("### ") {
            name = n.trim().to_string();
        } else if let Some(rest) = line.strip_prefix("- Ipopt:") {
            let part = rest.split(", ").find(|p| p.starts_with("f = ")).unwrap();
            f = part[4..].parse().unwrap();
        } else if let Some(rest) = line.strip_prefix("- Ipopt x = (") {
            let values = rest
                .trim_end_matches(')')
                .split(',')
                .map(|v| v.trim().parse::<f64>().unwrap())
                .collect();
            out.push((name.clone(), f, values));
        }
    }
    out
}

fn problems() -> Option<(String, Vec<HsProblem>)> {
    let text = reference_text()?;
    let problems = parse_document(&text).unwrap_or_else(|e| panic!("{e}"));
    Some((text, problems))
}

#[test]
fn all_53_problems_parse_with_the_header_counts() {
    let Some((_, problems)) = problems() else {
        return;
    };
    assert_eq!(problems.len(), 53);
    for p in &problems {
        assert_eq!(p.expr.n, p.n, "{}", p.name);
        assert_eq!(p.expr.m(), p.n_equality + p.n_inequality, "{}", p.name);
        assert_eq!(p.x0.len(), p.n, "{}", p.name);
        assert!(p.ipopt_iterations.is_some(), "{}", p.name);
        assert!(p.expr.graph.variables_used() <= p.n, "{}", p.name);
        for (k, c) in p.expr.constraints.iter().enumerate() {
            let eq = k < p.n_equality;
            assert_eq!(c.lower, 0.0);
            assert_eq!(c.upper, if eq { 0.0 } else { f64::INFINITY });
        }
        let f0 = p.expr.objective_at(&p.x0);
        assert!(f0.is_finite(), "{}: f(x0) = {f0}", p.name);
    }
    let total: usize = problems.iter().filter_map(|p| p.ipopt_iterations).sum();
    assert_eq!(total, 594, "the summary's total of Ipopt iterations");
}

#[test]
fn formulas_reproduce_ipopts_objective_at_its_solution() {
    let Some((text, problems)) = problems() else {
        return;
    };
    let solutions = ipopt_solutions(&text);
    assert_eq!(solutions.len(), 53);
    for (name, f_ipopt, x) in solutions {
        let p = problems.iter().find(|p| p.name == name).unwrap();
        let f = p.expr.objective_at(&x);
        // x is printed to 10 significant digits: allow for that rounding.
        let tol = 1e-7 * f_ipopt.abs().max(1.0);
        assert!(
            (f - f_ipopt).abs() <= tol,
            "{name}: f(x_ipopt) = {f}, Ipopt's f = {f_ipopt}"
        );
        assert!((f_ipopt - p.f_star).abs() <= 2e-6 * p.f_star.abs().max(1e-2));
        let g = p.expr.constraints_at(&x);
        for (k, (c, v)) in p.expr.constraints.iter().zip(&g).enumerate() {
            let viol = (c.lower - v).max(v - c.upper).max(0.0);
            // Rounded x, and large terms cancelling (HS106): a loose scale.
            let scale = v.abs().max(f_ipopt.abs()).max(1.0);
            assert!(viol <= 1e-4 * scale, "{name}: constraint {k} = {v}");
        }
        for (j, &xj) in x.iter().enumerate() {
            // Ipopt's own bound violation is reported up to ~1e-7.
            let slack = 1e-6 * xj.abs().max(1.0);
            let (lo, hi) = (p.x_lower[j], p.x_upper[j]);
            assert!(
                xj >= lo - slack && xj <= hi + slack,
                "{name} x{}: {lo} <= {xj} <= {hi}",
                j + 1
            );
        }
    }
}
