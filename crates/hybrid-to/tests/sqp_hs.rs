//! The visible Hock-Schittkowski set with the SQP solver: at least 90 % of
//! the problems must reach the published optimum (|f − f*| ≤ 1e-6 |f*|, or
//! |f| ≤ 1e-8 when f* = 0). Prints our iteration counts beside Ipopt's
//! (`--nocapture`; `SQP_ONLY=HS71` runs one problem).

use hybrid_to::problems::hock_schittkowski::{parse_document, HsProblem};
use hybrid_to::solvers::sqp::QpSolverKind;
use hybrid_to::{HessianMode, SqpSettings, SqpSolver};
use std::path::PathBuf;

fn problems() -> Option<Vec<HsProblem>> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/reference/hock-schittkowski.md");
    match std::fs::read_to_string(&path) {
        Ok(text) => Some(parse_document(&text).unwrap_or_else(|e| panic!("parse: {e}"))),
        Err(_) => {
            eprintln!("note: {} not found, skipping", path.display());
            None
        }
    }
}

fn matches_published(f: f64, f_star: f64) -> bool {
    if f_star == 0.0 {
        f.abs() <= 1e-8
    } else {
        (f - f_star).abs() <= 1e-6 * f_star.abs()
    }
}

/// Solves the set; returns (solved, total) and prints the table.
fn run(mode: HessianMode, qp: QpSolverKind) -> Option<(usize, usize)> {
    let problems = problems()?;
    let settings = SqpSettings::default().with_hessian(mode).with_qp_solver(qp);
    let solver = SqpSolver::new(settings).expect("settings");
    let mut solved = 0;
    let mut ours_total = 0;
    let mut ipopt_total = 0;
    println!("{mode:?} / {qp:?}: problem | status | f | f* | SQP iterations | Ipopt iterations");
    let only = std::env::var("SQP_ONLY").ok();
    for p in &problems {
        if only.as_ref().is_some_and(|o| o != &p.name) {
            continue;
        }
        let mut nlp = p.nlp().unwrap_or_else(|e| panic!("{}: {e}", p.name));
        let s = solver.solve(&mut nlp);
        let ok = s.status.is_success() && matches_published(s.objective, p.f_star);
        solved += usize::from(ok);
        ours_total += s.iterations;
        ipopt_total += p.ipopt_iterations.unwrap_or(0);
        println!(
            "{:6} | {:?} | {:.12e} | {:.12e} | {} | {}{}",
            p.name,
            s.status,
            s.objective,
            p.f_star,
            s.iterations,
            p.ipopt_iterations
                .map_or("-".to_string(), |i| i.to_string()),
            if ok { "" } else { "   <-- not matched" }
        );
    }
    println!(
        "{mode:?} / {qp:?}: matched {solved}/{} problems; iterations: SQP {ours_total}, Ipopt {ipopt_total}",
        problems.len()
    );
    Some((solved, problems.len()))
}

#[test]
fn sqp_exact_hessian_solves_at_least_90_percent_of_the_visible_set() {
    let Some((solved, total)) = run(HessianMode::Exact, QpSolverKind::ActiveSet) else {
        return;
    };
    assert!(10 * solved >= 9 * total, "only {solved}/{total} matched");
}

#[test]
fn sqp_with_clarabel_qps_solves_at_least_90_percent_of_the_visible_set() {
    let Some((solved, total)) = run(HessianMode::Exact, QpSolverKind::Clarabel) else {
        return;
    };
    assert!(10 * solved >= 9 * total, "only {solved}/{total} matched");
}

#[test]
fn sqp_damped_bfgs_solves_at_least_90_percent_of_the_visible_set() {
    let Some((solved, total)) = run(HessianMode::DampedBfgs, QpSolverKind::Clarabel) else {
        return;
    };
    assert!(10 * solved >= 9 * total, "only {solved}/{total} matched");
}
