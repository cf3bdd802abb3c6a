//! `hybrid-to-nl`: the crate's solvers behind the AMPL solver interface.
//!
//! `hybrid-to-nl STUB[.nl] -AMPL [key=value ...]` reads `STUB.nl`, solves it
//! with the interior-point method (or SQP), writes `STUB.sol` (primal values,
//! duals in AMPL's sign convention, solve-result code) and prints a one-line
//! summary. Options come from `HYBRID_TO_NL_OPTIONS` and then the command
//! line: `algorithm=ipm|sqp`, `tol`, `max_iter`, `max_wall_time` (seconds),
//! `print_level`. Exit status 1 when the file cannot be read or an option is
//! invalid (no `.sol` is written then).

use hybrid_to::nl::driver::{run, Invocation, SOLVER_NAME};
use hybrid_to::nl::options::{Algorithm, NlOptions};
use hybrid_to::nl::CompiledNlp;
use hybrid_to::solvers::ipm::{IpmSettings, IpmSolver};
use hybrid_to::solvers::sqp::{SqpSettings, SqpSolver};
use hybrid_to::Solution;
use std::process::ExitCode;
use std::time::Duration;

/// The solver chosen by the options, configured.
enum Chosen {
    Ipm(Box<IpmSolver>),
    Sqp(SqpSolver),
}

fn configure(o: &NlOptions) -> Result<Chosen, String> {
    let wall = Duration::try_from_secs_f64(o.max_wall_time).ok();
    match o.algorithm {
        Algorithm::Ipm => {
            let mut s = IpmSettings::default();
            s.tol = o.tol;
            s.max_iter = o.max_iter;
            s.max_wall_time = wall;
            IpmSolver::new(s)
                .map(|s| Chosen::Ipm(Box::new(s)))
                .map_err(|e| e.to_string())
        }
        Algorithm::Sqp => {
            let mut s = SqpSettings::default();
            s.tol = o.tol;
            s.max_iter = o.max_iter;
            s.time_limit = wall;
            SqpSolver::new(s)
                .map(Chosen::Sqp)
                .map_err(|e| e.to_string())
        }
    }
}

fn main() -> ExitCode {
    let inv = match Invocation::from_env() {
        Ok(inv) => inv,
        Err(e) => {
            eprintln!("{SOLVER_NAME}: {e}");
            return ExitCode::FAILURE;
        }
    };
    let mut chosen = match configure(&inv.options) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("{SOLVER_NAME}: invalid settings: {e}");
            return ExitCode::FAILURE;
        }
    };
    let mut solve = |nlp: &mut CompiledNlp, _: &NlOptions| -> Solution {
        match &mut chosen {
            Chosen::Ipm(s) => s.solve(nlp),
            Chosen::Sqp(s) => s.solve(nlp),
        }
    };
    match run(&inv, &mut solve) {
        Ok(report) => {
            if inv.options.print_level >= 1 {
                for line in &report.details {
                    println!("{line}");
                }
            }
            println!("{}", report.summary);
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("{SOLVER_NAME}: {e}");
            ExitCode::FAILURE
        }
    }
}
