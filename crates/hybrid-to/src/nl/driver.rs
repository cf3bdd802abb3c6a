//! The AMPL solver protocol of `hybrid-to-nl`: `hybrid-to-nl STUB -AMPL
//! [key=value ...]` reads `STUB.nl`, solves, writes `STUB.sol`.

use super::compile::CompiledNlp;
use super::options::{Algorithm, NlOptions, OPTIONS_ENV};
use super::reader::read_nl;
use super::sol::{solve_result, SolFile};
use super::NlError;
use crate::nlp::Nlp;
use crate::solution::Solution;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The executable's name, as printed in messages.
pub const SOLVER_NAME: &str = "hybrid-to-nl";

/// A parsed command line.
#[derive(Debug, Clone, PartialEq)]
pub struct Invocation {
    /// The `.nl` file to read.
    pub nl_path: PathBuf,
    /// The `.sol` file to write.
    pub sol_path: PathBuf,
    /// Whether `-AMPL` was given (the caller is a modelling system).
    pub ampl: bool,
    /// The options (environment words, then command-line words).
    pub options: NlOptions,
}

impl Invocation {
    /// Parses `args` (without the program name) and the environment's words.
    ///
    /// `STUB` may be given with or without its `.nl` extension.
    ///
    /// # Errors
    /// [`NlError::Invalid`] for a missing stub or a bad option.
    pub fn parse(args: &[String], env_words: Option<&str>) -> Result<Self, NlError> {
        let mut stub = None;
        let mut ampl = false;
        let mut words = Vec::new();
        for a in args {
            if a == "-AMPL" {
                ampl = true;
            } else if a.contains('=') {
                words.push(a.as_str());
            } else if stub.is_none() {
                stub = Some(a.clone());
            } else {
                return Err(NlError::Invalid(format!("unexpected argument `{a}`")));
            }
        }
        let stub = stub.ok_or_else(|| {
            NlError::Invalid(format!(
                "usage: {SOLVER_NAME} STUB[.nl] [-AMPL] [key=value ...]"
            ))
        })?;
        let base = stub.strip_suffix(".nl").unwrap_or(&stub);
        Ok(Self {
            nl_path: PathBuf::from(format!("{base}.nl")),
            sol_path: PathBuf::from(format!("{base}.sol")),
            ampl,
            options: NlOptions::from_words(env_words, words)?,
        })
    }

    /// Parses the process's arguments and [`OPTIONS_ENV`].
    ///
    /// # Errors
    /// As [`Self::parse`].
    pub fn from_env() -> Result<Self, NlError> {
        let args: Vec<String> = std::env::args().skip(1).collect();
        let env = std::env::var(OPTIONS_ENV).ok();
        Self::parse(&args, env.as_deref())
    }
}

/// What a run did.
#[derive(Debug, Clone, PartialEq)]
pub struct RunReport {
    /// The one-line summary printed on stdout.
    pub summary: String,
    /// Statistics lines (printed when `print_level ≥ 1`).
    pub details: Vec<String>,
    /// The solver's result, objective in the problem's own sense.
    pub solution: Solution,
    /// The objective in the problem's own sense.
    pub objective: f64,
    /// Reading the file and compiling the derivatives.
    pub setup_time: Duration,
}

/// Reads, compiles, solves with `solve`, and writes the `.sol` file.
///
/// `solve` receives the compiled problem (minimising `σ f`) and the options.
///
/// # Errors
/// [`NlError::Io`] when a file cannot be read or written, reader errors, or
/// model errors. A solve that fails is not an error: its status goes into
/// the `.sol` file.
pub fn run(
    inv: &Invocation,
    solve: &mut dyn FnMut(&mut CompiledNlp, &NlOptions) -> Solution,
) -> Result<RunReport, NlError> {
    let start = Instant::now();
    let data = std::fs::read(&inv.nl_path).map_err(|e| io_error(&inv.nl_path, &e))?;
    let model = read_nl(&data)?;
    let mut nlp = CompiledNlp::new(&model.problem)?;
    let setup_time = start.elapsed();
    let solution = solve(&mut nlp, &inv.options);
    let sign = nlp.objective_sign();
    let objective = sign * solution.objective;
    let duals: Vec<f64> = solution.lambda.iter().map(|l| -sign * l).collect();
    let (code, text) = solve_result(solution.status);
    let algorithm = match inv.options.algorithm {
        Algorithm::Ipm => "interior point",
        Algorithm::Sqp => "SQP",
    };
    let summary = format!(
        "{SOLVER_NAME} {}: {text}; objective {objective:.10e}; {} iterations ({algorithm})",
        env!("CARGO_PKG_VERSION"),
        solution.iterations
    );
    let message = match &solution.error {
        Some(e) => format!("{summary}\n{e}"),
        None => summary.clone(),
    };
    let sol = SolFile {
        message: &message,
        options: &model.header.options,
        duals: &duals,
        primal: &solution.x,
        solve_result_num: code,
    };
    std::fs::write(&inv.sol_path, sol.to_text()).map_err(|e| io_error(&inv.sol_path, &e))?;
    let dims = nlp.dims();
    let details = vec![
        format!(
            "problem: n = {}, m = {}, Jacobian non-zeros = {}, Hessian non-zeros = {}",
            dims.n,
            dims.m,
            dims.jacobian.nnz(),
            dims.hessian.nnz()
        ),
        format!(
            "times: read + derivatives {:.3} s, solve {:.3} s (evaluations {:.3} s)",
            setup_time.as_secs_f64(),
            solution.timings.total.as_secs_f64(),
            solution.timings.evaluation.as_secs_f64()
        ),
        format!(
            "final errors: primal {:.2e}, dual {:.2e}, complementarity {:.2e}",
            solution.kkt.primal_infeasibility,
            solution.kkt.dual_infeasibility,
            solution.kkt.complementarity
        ),
    ];
    Ok(RunReport {
        summary,
        details,
        solution,
        objective,
        setup_time,
    })
}

fn io_error(path: &Path, e: &std::io::Error) -> NlError {
    NlError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(words: &[&str]) -> Vec<String> {
        words.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn stub_with_or_without_extension() {
        let a = Invocation::parse(&args(&["/tmp/m.nl", "-AMPL", "tol=1e-6"]), None).unwrap();
        assert_eq!(a.nl_path, PathBuf::from("/tmp/m.nl"));
        assert_eq!(a.sol_path, PathBuf::from("/tmp/m.sol"));
        assert!(a.ampl);
        assert_eq!(a.options.tol, 1e-6);
        let b = Invocation::parse(&args(&["m"]), Some("algorithm=ipm")).unwrap();
        assert_eq!(b.nl_path, PathBuf::from("m.nl"));
        assert!(!b.ampl);
        assert_eq!(b.options.algorithm, Algorithm::Ipm);
        assert!(Invocation::parse(&args(&["-AMPL"]), None).is_err());
        assert!(Invocation::parse(&args(&["a", "b"]), None).is_err());
    }
}
