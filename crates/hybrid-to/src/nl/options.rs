//! Options of the `hybrid-to-nl` solver executable, as AMPL solvers take
//! them: `key=value` words from the environment variable
//! [`OPTIONS_ENV`] first, then from the command line (later words win).

use super::NlError;
use serde::{Deserialize, Serialize};

/// The environment variable holding default option words.
pub const OPTIONS_ENV: &str = "HYBRID_TO_NL_OPTIONS";

/// Which solver runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Algorithm {
    /// The interior-point method (default).
    #[default]
    Ipm,
    /// The sequential quadratic programming method.
    Sqp,
}

/// Settings of one `hybrid-to-nl` run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct NlOptions {
    /// `algorithm=ipm|sqp`: the solver. Default `ipm`.
    pub algorithm: Algorithm,
    /// `tol=`: convergence tolerance on the scaled KKT error (> 0). Default `1e-8`.
    pub tol: f64,
    /// `max_iter=`: iteration limit. Default `3000`.
    pub max_iter: usize,
    /// `max_wall_time=`: wall-time limit in seconds (> 0). Default `1e6`.
    pub max_wall_time: f64,
    /// `print_level=`: 0 prints only the one-line summary, 1 and above add
    /// problem and solve statistics. Default `0`.
    pub print_level: u32,
}

impl Default for NlOptions {
    fn default() -> Self {
        Self {
            algorithm: Algorithm::Ipm,
            tol: 1e-8,
            max_iter: 3000,
            max_wall_time: 1e6,
            print_level: 0,
        }
    }
}

fn bad(word: &str, why: &str) -> NlError {
    NlError::Invalid(format!("option `{word}`: {why}"))
}

impl NlOptions {
    /// Checks the ranges of all fields.
    ///
    /// # Errors
    /// [`NlError::Invalid`] naming the offending option.
    pub fn validate(&self) -> Result<(), NlError> {
        if !(self.tol.is_finite() && self.tol > 0.0) {
            return Err(bad("tol", "must be a positive number"));
        }
        if self.max_wall_time.is_nan() || self.max_wall_time <= 0.0 {
            return Err(bad("max_wall_time", "must be a positive number of seconds"));
        }
        Ok(())
    }

    /// Applies one `key=value` word.
    ///
    /// # Errors
    /// [`NlError::Invalid`] for an unknown key, a missing `=`, or a bad value.
    pub fn apply_word(&mut self, word: &str) -> Result<(), NlError> {
        let (key, value) = word
            .split_once('=')
            .map(|(k, v)| (k.trim(), v.trim()))
            .ok_or_else(|| bad(word, "expected key=value"))?;
        let number = |v: &str| v.parse::<f64>().map_err(|_| bad(word, "not a number"));
        match key {
            "algorithm" => {
                self.algorithm = match value {
                    "ipm" => Algorithm::Ipm,
                    "sqp" => Algorithm::Sqp,
                    _ => return Err(bad(word, "expected ipm or sqp")),
                }
            }
            "tol" => self.tol = number(value)?,
            "max_iter" => {
                self.max_iter = value
                    .parse()
                    .map_err(|_| bad(word, "expected a non-negative integer"))?
            }
            "max_wall_time" => self.max_wall_time = number(value)?,
            "print_level" => {
                self.print_level = value
                    .parse()
                    .map_err(|_| bad(word, "expected a non-negative integer"))?
            }
            _ => {
                return Err(bad(
                    word,
                    "unknown key (known: algorithm, tol, max_iter, max_wall_time, print_level)",
                ))
            }
        }
        self.validate()
    }

    /// Options from the environment's words and then the command line's.
    ///
    /// # Errors
    /// As [`Self::apply_word`].
    pub fn from_words<'a>(
        env: Option<&str>,
        args: impl IntoIterator<Item = &'a str>,
    ) -> Result<Self, NlError> {
        let mut o = Self::default();
        for w in env.unwrap_or("").split_whitespace() {
            o.apply_word(w)?;
        }
        for w in args {
            o.apply_word(w)?;
        }
        Ok(o)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn command_line_overrides_environment() {
        let o = NlOptions::from_words(
            Some("tol=1e-6 algorithm=ipm"),
            ["tol=1e-9", "algorithm=sqp", "max_iter=7"],
        )
        .unwrap();
        assert_eq!(o.algorithm, Algorithm::Sqp);
        assert_eq!(o.tol, 1e-9);
        assert_eq!(o.max_iter, 7);
    }

    #[test]
    fn bad_words_are_typed_errors() {
        for w in [
            "tol=-1",
            "tol=abc",
            "foo=1",
            "algorithm=newton",
            "max_iter=-3",
            "tol",
        ] {
            assert!(NlOptions::from_words(None, [w]).is_err(), "{w}");
        }
    }
}
