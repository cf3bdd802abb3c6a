//! Writing AMPL `.sol` files (text form), as Pyomo and AMPL read them.
//!
//! Layout: the solver message, a blank line, `Options` with the `.nl`
//! header's option words, the counts `m, m, n, n`, the `m` duals, the `n`
//! primal values, and `objno 0 <solve_result_num>`.

use crate::solution::SolveStatus;
use std::fmt::Write as _;

/// AMPL's solve-result code and message for a status.
///
/// Codes follow AMPL's ranges: 0-99 solved, 200-299 infeasible, 400-499
/// limit reached, 500-599 failure.
pub fn solve_result(status: SolveStatus) -> (u32, &'static str) {
    match status {
        SolveStatus::Solved => (0, "Optimal Solution Found"),
        SolveStatus::SolvedToAcceptableLevel => (1, "Solved To Acceptable Level"),
        SolveStatus::LocallyInfeasible => (200, "Converged to a locally infeasible point"),
        SolveStatus::MaxIterations => (400, "Maximum Number of Iterations Exceeded"),
        SolveStatus::TimeLimit => (401, "Maximum Wall Time Exceeded"),
        SolveStatus::NumericalFailure => (500, "Numerical Failure"),
        SolveStatus::InvalidProblem => (502, "Invalid Problem or Evaluation Error"),
        #[allow(unreachable_patterns)]
        _ => (599, "Unknown Status"),
    }
}

/// What goes into a `.sol` file.
#[derive(Debug, Clone, PartialEq)]
pub struct SolFile<'a> {
    /// The solver's message (one or more lines).
    pub message: &'a str,
    /// The option words of the `.nl` header (`g3 1 1 0` → `[1, 1, 0]`).
    pub options: &'a [i64],
    /// Constraint duals in AMPL's convention (`m`).
    pub duals: &'a [f64],
    /// Primal values (`n`).
    pub primal: &'a [f64],
    /// The solve-result code (see [`solve_result`]).
    pub solve_result_num: u32,
}

impl SolFile<'_> {
    /// The file's text.
    pub fn to_text(&self) -> String {
        let mut s = String::with_capacity(64 + 24 * (self.duals.len() + self.primal.len()));
        for line in self.message.lines() {
            // A line reading "Options" would end the message early.
            if line.trim() == "Options" {
                s.push_str(" Options");
            } else {
                s.push_str(line);
            }
            s.push('\n');
        }
        s.push('\n');
        s.push_str("Options\n");
        let options: &[i64] = if self.options.is_empty() {
            &[1, 1, 0]
        } else {
            self.options
        };
        let _ = writeln!(s, "{}", options.len());
        for o in options {
            let _ = writeln!(s, "{o}");
        }
        let (m, n) = (self.duals.len(), self.primal.len());
        let _ = writeln!(s, "{m}\n{m}\n{n}\n{n}");
        for v in self.duals.iter().chain(self.primal) {
            // Shortest round-trip representation; non-finite values as AMPL spells them.
            if v.is_finite() {
                let _ = writeln!(s, "{v:e}");
            } else if v.is_nan() {
                s.push_str("NaN\n");
            } else if *v > 0.0 {
                s.push_str("Infinity\n");
            } else {
                s.push_str("-Infinity\n");
            }
        }
        let _ = writeln!(s, "objno 0 {}", self.solve_result_num);
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_matches_the_ampl_convention() {
        let sol = SolFile {
            message: "hybrid-to-nl: Optimal Solution Found",
            options: &[1, 1, 0],
            duals: &[0.5],
            primal: &[1.0, -2.0],
            solve_result_num: 0,
        };
        let text = sol.to_text();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            lines,
            vec![
                "hybrid-to-nl: Optimal Solution Found",
                "",
                "Options",
                "3",
                "1",
                "1",
                "0",
                "1",
                "1",
                "2",
                "2",
                "5e-1",
                "1e0",
                "-2e0",
                "objno 0 0"
            ]
        );
        for l in &lines[11..14] {
            assert!(l.parse::<f64>().is_ok());
        }
    }
}
