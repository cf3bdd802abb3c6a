//! Solves the reference MMTO (aware / agnostic, scenarios A / B) cold and warm
//! with hybrid-to's IPM, runs SQP real-time iterations from the nominal
//! solution for each perturbed state, and writes `mmto_reference.json`.
//!
//! `cargo run --release --example mmto_reference -- [--out DIR] [--repeats N]`
//! (default `target/figures/mmto_reference`, 20 repeats). The warm starts use
//! the perturbed initial states of `reference-solution.json` (skipped when
//! the file is absent).

use anyhow::{bail, Context, Result};
use hybrid_to::{IpmSettings, IpmSolver, Solution, SolveStatus, SqpRti, SqpSettings};
use impact_catching::mmto_reference::{warm_start_settings, ReferenceMmto, Scenario, Variant};
use std::path::PathBuf;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

#[path = "common/reference_states.rs"]
mod reference_states;

fn perturbed_states(name: &str) -> Result<Vec<[f64; 12]>> {
    let states = reference_states::perturbed_states(name)?;
    if states.is_none() {
        eprintln!(
            "note: {} absent, no warm starts",
            reference_states::REFERENCE_SOLUTION
        );
    }
    Ok(states.unwrap_or_default())
}

fn timed(f: impl FnOnce() -> Solution) -> (Solution, f64) {
    let t = Instant::now();
    let sol = f();
    (sol, t.elapsed().as_secs_f64() * 1e3)
}

/// Calls of the SQP real-time iteration allowed per perturbed state.
const RTI_CALLS: usize = 30;

/// SQP real-time iterations: per perturbed state, from the nominal
/// primal-dual solution, the first call's time and whether (in how many
/// calls) the iteration reaches `tol`.
fn rti_case(
    variant: Variant,
    scenario: Scenario,
    nominal: &Solution,
    states: &[[f64; 12]],
) -> Result<serde_json::Value> {
    let mmto = ReferenceMmto::new(variant, scenario)?;
    let start = mmto.warm_start(nominal);
    let mut rti = SqpRti::with_start(mmto, &start, SqpSettings::default())?;
    let (mut first_ms, mut calls_to_solve, mut converged) = (Vec::new(), Vec::new(), 0);
    for s0 in states {
        rti.problem_mut().set_initial_state(*s0)?;
        let from = rti.problem().warm_start(nominal);
        rti.set_point(&from)?;
        let mut report = rti.step();
        first_ms.push(report.elapsed.as_secs_f64() * 1e3);
        let mut calls = 1;
        while report.status == SolveStatus::MaxIterations && calls < RTI_CALLS {
            report = rti.step();
            calls += 1;
        }
        if report.status == SolveStatus::Solved {
            converged += 1;
            calls_to_solve.push(calls as f64);
        }
    }
    Ok(serde_json::json!({
        "first_call_ms_median": median(first_ms),
        "converged": converged,
        "calls_to_converge_median": median(calls_to_solve),
        "max_calls": RTI_CALLS,
    }))
}

fn run_case(variant: Variant, scenario: Scenario, repeats: usize) -> Result<serde_json::Value> {
    let name = format!("{}_{}", variant.name(), scenario.name());
    let mut mmto = ReferenceMmto::new(variant, scenario)?;
    let guess = mmto.cold_guess().to_vec();
    let at_guess = mmto.assess(&guess)?;
    let mut solver = IpmSolver::new(IpmSettings::default())?;
    let mut cold_ms = Vec::new();
    let mut nominal = None;
    for _ in 0..repeats {
        let (sol, ms) = timed(|| solver.solve(&mut mmto));
        cold_ms.push(ms);
        nominal = Some(sol);
    }
    let nominal = nominal.context("no repeats")?;
    if !nominal.status.is_solved() {
        for r in solver.iteration_log() {
            eprintln!("{r:?}");
        }
        bail!("{name}: cold solve ended with {:?}", nominal.status);
    }
    let at_opt = mmto.assess(&nominal.x)?;
    let mut warm_settings = warm_start_settings(1e-8);
    warm_settings.max_iter = 200;
    let mut warm = IpmSolver::new(warm_settings)?;
    let (mut warm_ms, mut warm_iters, mut warm_ok) = (Vec::new(), Vec::new(), 0);
    let states = perturbed_states(&name)?;
    for s0 in &states {
        mmto.set_initial_state(*s0)?;
        let start = mmto.warm_start(&nominal);
        let (sol, ms) = timed(|| warm.solve_from(&mut mmto, &start));
        warm_ms.push(ms);
        warm_iters.push(sol.iterations as f64);
        warm_ok += usize::from(sol.status.is_solved());
    }
    let rti = rti_case(variant, scenario, &nominal, &states)?;
    println!(
        "{name:<11} SQP RTI from the nominal solution: first call {:.2} ms (median), reached tol in {}/{} cases within {RTI_CALLS} calls",
        rti["first_call_ms_median"].as_f64().unwrap_or(f64::NAN),
        rti["converged"],
        states.len()
    );
    let (cold, warm_med) = (median(cold_ms), median(warm_ms));
    println!(
        "{name:<11} guess f {:.8} viol {:.6} | opt f {:.8} viol {:.1e} in {} it | cold {cold:.2} ms | warm {warm_med:.2} ms ({} it median, {warm_ok}/{} solved)",
        at_guess.objective,
        at_guess.violation,
        at_opt.objective,
        at_opt.violation,
        nominal.iterations,
        median(warm_iters.clone()),
        states.len()
    );
    Ok(serde_json::json!({
        "objective_at_guess": at_guess.objective,
        "violation_at_guess": at_guess.violation,
        "objective": at_opt.objective,
        "violation": at_opt.violation,
        "iterations": nominal.iterations,
        "solve_ms_cold": cold,
        "solve_ms_warm": warm_med,
        "warm_iterations_median": median(warm_iters),
        "warm_solved": warm_ok,
        "warm_solves": states.len(),
        "repeats": repeats,
        "sqp_rti": rti,
    }))
}

/// What `--help` prints.
const USAGE: &str = "usage: cargo run --release --example mmto_reference -- [--out DIR] [--repeats N]\ndefaults: out target/figures/mmto_reference, 20 repeats per timing";

fn main() -> Result<()> {
    let mut out = PathBuf::from("target/figures/mmto_reference");
    let mut repeats = 20;
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--out" => out = PathBuf::from(args.next().context("--out needs a directory")?),
            "--repeats" => repeats = args.next().context("--repeats needs N")?.parse()?,
            "-h" | "--help" => {
                println!("{USAGE}");
                std::process::exit(0);
            }
            other => bail!("unknown argument `{other}` (see --help)"),
        }
    }
    let mut cases = serde_json::Map::new();
    for variant in [Variant::Aware, Variant::Agnostic] {
        for scenario in [Scenario::A, Scenario::B] {
            let name = format!("{}_{}", variant.name(), scenario.name());
            cases.insert(name, run_case(variant, scenario, repeats)?);
        }
    }
    std::fs::create_dir_all(&out)?;
    let path = out.join("mmto_reference.json");
    let json = serde_json::json!({ "cases": cases });
    std::fs::write(&path, serde_json::to_string_pretty(&json)?)?;
    println!("wrote {}", path.display());
    Ok(())
}
