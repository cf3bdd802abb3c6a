//! The interior-point solver on every visible Hock-Schittkowski problem:
//! the published f* to 1e-6 relative (1e-8 absolute when f* = 0), status
//! Solved; prints our iteration count beside Ipopt's.

use hybrid_to::problems::hock_schittkowski::{parse_document, HsProblem};
use hybrid_to::{IpmSettings, IpmSolver, SolveStatus};
use std::path::PathBuf;

fn problems() -> Option<Vec<HsProblem>> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/reference/hock-schittkowski.md");
    let Ok(text) = std::fs::read_to_string(&path) else {
        eprintln!("note: {} not found, skipping", path.display());
        return None;
    };
    Some(parse_document(&text).expect("the reference file parses"))
}

fn matches(f: f64, f_star: f64) -> bool {
    if f_star == 0.0 {
        f.abs() <= 1e-8
    } else {
        (f - f_star).abs() <= 1e-6 * f_star.abs()
    }
}

#[test]
fn every_visible_hs_problem_is_solved_to_the_published_optimum() {
    solve_set(IpmSettings::default());
}

#[test]
fn degenerate_hessian_start_solves_the_set_too() {
    let mut settings = IpmSettings::default();
    settings.degenerate_hessian_start = true;
    solve_set(settings);
}

fn solve_set(settings: IpmSettings) {
    let Some(problems) = problems() else { return };
    let mut solver = IpmSolver::new(settings).unwrap();
    let mut failures = Vec::new();
    let (mut ours, mut theirs) = (0usize, 0usize);
    println!(
        "{:8} {:>10} {:>22} {:>22} {:>5} {:>6}",
        "problem", "status", "f", "f*", "iters", "Ipopt"
    );
    for p in &problems {
        let mut nlp = p.nlp().unwrap_or_else(|e| panic!("{}: {e}", p.name));
        let sol = solver.solve(&mut nlp);
        let f = sol.objective * nlp.objective_sign();
        let ipopt = p.ipopt_iterations.unwrap_or(0);
        println!(
            "{:8} {:>10} {:>22.14e} {:>22.14e} {:>5} {:>6}",
            p.name,
            format!("{:?}", sol.status),
            f,
            p.f_star,
            sol.iterations,
            ipopt
        );
        if !sol.status.is_solved() {
            println!("  kkt {:?}", sol.kkt);
        }
        ours += sol.iterations;
        theirs += ipopt;
        if sol.status != SolveStatus::Solved || !matches(f, p.f_star) {
            failures.push(format!(
                "{}: {:?} f = {f} (f* = {})",
                p.name, sol.status, p.f_star
            ));
        }
    }
    println!("total iterations: ours {ours}, Ipopt {theirs}");
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
}
