//! Warm starts of one reference-MMTO case from the nominal primal-dual
//! solution, per perturbed state: status, iterations, objective and
//! violation, and with `--state K` the iteration table of that solve.
//!
//! `cargo run --release --example mmto_warm_diag -- aware|agnostic A|B
//! [--state K] [--mu X] [--push X] [--mult-push X] [--max-iter N]`
//!
//! `--mu`, `--push` (bound and slack push, relative and box fraction) and
//! `--mult-push` override [`warm_start_settings`]; `--mu 1e-3 --push 1e-6
//! --mult-push 1e-6` are the reference's Ipopt options. The perturbed
//! states come from `reference-solution.json`.

use anyhow::{bail, Context, Result};
use hybrid_to::{IpmSettings, IpmSolver};
use impact_catching::mmto_reference::{warm_start_settings, ReferenceMmto, Scenario, Variant};

/// What `--help` prints.
const USAGE: &str = "usage: mmto_warm_diag aware|agnostic A|B [--state K] [--mu X] [--push X] [--mult-push X] [--max-iter N]";

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

#[path = "common/reference_states.rs"]
mod reference_states;

fn states(name: &str) -> Result<Vec<[f64; 12]>> {
    reference_states::perturbed_states(name)?.with_context(|| {
        format!(
            "reading {}: the perturbed states are needed",
            reference_states::REFERENCE_SOLUTION
        )
    })
}

fn main() -> Result<()> {
    let mut args = std::env::args().skip(1);
    let variant = match args.next().as_deref() {
        Some("aware") => Variant::Aware,
        Some("agnostic") => Variant::Agnostic,
        _ => bail!("{USAGE}"),
    };
    let scenario = match args.next().as_deref() {
        Some("A") => Scenario::A,
        Some("B") => Scenario::B,
        _ => bail!("{USAGE}"),
    };
    let mut settings = warm_start_settings(1e-8);
    settings.max_iter = 200;
    let mut only = None;
    while let Some(flag) = args.next() {
        let mut value = || args.next().with_context(|| format!("{flag} needs a value"));
        match flag.as_str() {
            "--state" => only = Some(value()?.parse::<usize>()?),
            "--mu" => settings.warm_start_mu_init = value()?.parse()?,
            "--push" => {
                let v = value()?.parse()?;
                settings.warm_start_bound_push = v;
                settings.warm_start_bound_frac = v;
            }
            "--mult-push" => settings.warm_start_mult_bound_push = value()?.parse()?,
            "--max-iter" => settings.max_iter = value()?.parse()?,
            _ => bail!("unknown argument `{flag}`\n{USAGE}"),
        }
    }
    let name = format!("{}_{}", variant.name(), scenario.name());
    let perturbed = states(&name)?;
    let mut mmto = ReferenceMmto::new(variant, scenario)?;
    let nominal = IpmSolver::new(IpmSettings::default())?.solve(&mut mmto);
    if !nominal.status.is_solved() {
        bail!("{name}: cold solve ended with {:?}", nominal.status);
    }
    println!(
        "{name}: nominal solved in {} iterations",
        nominal.iterations
    );
    let mut warm = IpmSolver::new(settings)?;
    let (mut iterations, mut objectives, mut solved) = (Vec::new(), Vec::new(), 0);
    for (k, s0) in perturbed.iter().enumerate() {
        if only.is_some_and(|i| i != k) {
            continue;
        }
        mmto.set_initial_state(*s0)?;
        let start = mmto.warm_start(&nominal);
        let sol = warm.solve_from(&mut mmto, &start);
        let a = mmto.assess(&sol.x)?;
        println!(
            "state {k:2}: {:?} in {} iterations, f {:.8}, viol {:.1e}",
            sol.status, sol.iterations, a.objective, a.violation
        );
        iterations.push(sol.iterations as f64);
        objectives.push(a.objective);
        solved += usize::from(sol.status.is_solved());
        if only.is_some() {
            println!("iter      objective   inf_pr   inf_du       mu    ||d||   reg_w  alpha_du alpha_pr ls");
            for r in warm.iteration_log() {
                println!(
                    "{:4}{} {:+.7e} {:.2e} {:.2e} {:.2e} {:.2e} {:.1e} {:.2e} {:.2e} {:2}",
                    r.iter,
                    if r.restoration { "r" } else { " " },
                    r.objective,
                    r.inf_pr,
                    r.inf_du,
                    r.mu,
                    r.step_norm,
                    r.regularisation,
                    r.alpha_du,
                    r.alpha_pr,
                    r.ls
                );
            }
        }
    }
    println!(
        "{solved}/{} solved, {} iterations median, objective median {:.6}",
        iterations.len(),
        median(&mut iterations),
        median(&mut objectives)
    );
    Ok(())
}
