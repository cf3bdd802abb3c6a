//! The reference bimanual-catching MMTO (the "solver race" NLP of
//! `mmto-reference/README.md` §3), built with `hybrid-to`'s model.
//!
//! # The problem
//! N = 12 intervals (knots 0…12): free flight on intervals 0…3, contact on
//! 4…11 (aware: soft compression 4…7 and stiff restitution 8…11). With
//! `s = (p, Θ, v, ω)` the box state, `xᵉ_k, ẋᵉ_k` the end effectors and
//! `F_k` their world forces on the box:
//! ```text
//! min  Σ_n dT_n/2 (ℓ_n + ℓ_{n+1}) + w_a Σ_{n≠3,k} ‖ẋᵉ_{k,n+1} − ẋᵉ_{k,n}‖²/dT_n
//!      [+ Σ_{n≥4,k} dT_n w_K (M_d α_{k,n}²)²]      ℓ_n = Σ_k w_v‖ẋᵉ_{k,n}‖² + w_F‖F_{k,n}‖²
//! s.t. C1 dT constant per phase,  C2 trapezoidal rigid-body dynamics (free / contact),
//!      C3 trapezoidal EE kinematics (explicit Euler on the jump interval 3),
//!      C4 xᵉ = contact point in contact,  C5 EE outside its face before contact,
//!      C6 workspace spheres,  C7 friction cones,  [C8 exact cd-DS step of the normal
//!      force, C9 α constant per mode, C10 F^N within ±5 % of F̄ at each mode's end]
//! ```
//! (bracketed parts only in the impact-aware variant). `v_12 = ω_12 = 0` are
//! substituted; in the aware variant `F_{k,4} = Ḟ_{k,4} = 0`.
//!
//! # Features
//! - [`ReferenceMmto`] is a [`hybrid_to::Nlp`] with exact sparse derivatives
//!   (the aware variant has 378 free variables and 393 constraints, the
//!   agnostic one 348 and 346, as in the reference);
//! - variables are addressed by the reference's names (`s_3[7]`, `F0_9[2]`, …)
//!   through [`Layout`];
//! - the initial object state `s_0` is held by 12 variables fixed by their
//!   bounds (the IPM treats them as parameters), so
//!   [`ReferenceMmto::set_initial_state`] changes it without rebuilding.
//!
//! # Limitations
//! The data (box, weights, bounds, start poses) are those of the reference
//! and fixed; only `s_0` can be changed. Objective and violation at a point
//! are over the reference's variables (the fixed `s_0` never violates).

mod build;
mod guess;
mod kinematics;
mod layout;
mod params;

pub use layout::{Group, Layout};

use hybrid_to::model::{ModelError, Problem};
use hybrid_to::{
    EvalError, EvalOutput, EvalRequest, IpmSettings, Iterate, Nlp, NlpBounds, NlpDims, Solution,
};
use std::fmt;

/// Impact-aware (cd-DS force model, stiffness) or impact-agnostic MMTO.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Variant {
    /// Soft and stiff control modes with the cd-DS force model.
    Aware,
    /// One contact phase with free forces (the paper's ablation).
    Agnostic,
}

impl Variant {
    /// First knot that carries a force variable.
    pub fn first_force_knot(self) -> usize {
        match self {
            Self::Aware => params::FIRST_CONTACT + 1,
            Self::Agnostic => params::FIRST_CONTACT,
        }
    }

    /// Whether intervals `n` and `n + 1` lie in the same phase (C1).
    pub fn same_phase(self, n: usize) -> bool {
        let n1 = n + 1;
        let phase = |i: usize| match self {
            Self::Aware => i / 4,
            Self::Agnostic => usize::from(i >= params::FIRST_CONTACT),
        };
        n1 < params::N_INTERVALS && phase(n) == phase(n1)
    }

    /// Name used in result files (`aware`, `agnostic`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Aware => "aware",
            Self::Agnostic => "agnostic",
        }
    }
}

/// The reference's initial object states (swing predictions, §3.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Scenario {
    /// About 1.0 m/s at the bottom of the swing.
    A,
    /// About 1.8 m/s at the bottom of the swing.
    B,
}

impl Scenario {
    /// `s_0 = (p [m], Θ [rad], v [m/s], ω body [rad/s])`, exactly as printed.
    pub fn initial_state(self) -> [f64; 12] {
        match self {
            Self::A => [
                0.0, 0.709658, 0.611258, -0.1, 0.0, 0.0, 0.0, -0.879344, -0.076453, 0.0, 0.0, 0.5,
            ],
            Self::B => [
                0.0, 0.945556, 0.641212, -0.1, 0.0, 0.0, 0.0, -1.632767, -0.273670, 0.0, 0.0, 0.5,
            ],
        }
    }

    /// Name used in result files (`A`, `B`).
    pub fn name(self) -> &'static str {
        match self {
            Self::A => "A",
            Self::B => "B",
        }
    }
}

/// What can go wrong building or using the reference MMTO.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum MmtoReferenceError {
    /// An initial-state entry is not finite.
    InvalidState {
        /// Entry index in `s_0`.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// A point has the wrong length.
    WrongLength {
        /// Expected length.
        expected: usize,
        /// Given length.
        got: usize,
    },
    /// A named value refers to no variable.
    UnknownVariable(String),
    /// A variable was not given a value.
    MissingVariable(String),
    /// The model could not be built.
    Model(ModelError),
    /// An evaluation failed (non-finite value).
    Eval(EvalError),
}

impl fmt::Display for MmtoReferenceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidState { index, value } => {
                write!(f, "initial state entry {index} is not finite: {value}")
            }
            Self::WrongLength { expected, got } => {
                write!(f, "point has length {got}, expected {expected}")
            }
            Self::UnknownVariable(name) => write!(f, "unknown variable `{name}`"),
            Self::MissingVariable(name) => write!(f, "no value for variable `{name}`"),
            Self::Model(e) => write!(f, "model error: {e}"),
            Self::Eval(e) => write!(f, "evaluation error: {e}"),
        }
    }
}

impl std::error::Error for MmtoReferenceError {}

impl From<ModelError> for MmtoReferenceError {
    fn from(e: ModelError) -> Self {
        Self::Model(e)
    }
}

impl From<EvalError> for MmtoReferenceError {
    fn from(e: EvalError) -> Self {
        Self::Eval(e)
    }
}

/// IPM settings for a primal-dual warm start at tolerance `tol`: initial
/// barrier [`WARM_MU_INIT`], bound and slack push [`WARM_BOUND_PUSH`],
/// multiplier push [`WARM_MULT_BOUND_PUSH`], defaults otherwise.
///
/// The reference's Ipopt options (`mu_init = 1e-3`, all pushes `1e-6`) do
/// not carry over to `hybrid-to`: from the nominal solution they leave most
/// bound pairs 10⁴–10⁵ times below `μ = 10⁻³` in complementarity (active
/// slacks `10⁻⁶` from their bound, inactive multipliers `10⁻⁶`), the first
/// step re-centres them and raises the constraint violation from 0.02 to 7,
/// and the solve then creeps at `μ = 10⁻³` with short steps (reference-MMTO
/// warm starts: 68–95 iterations median, 14–17 of 20 solved). With these
/// values the first barrier problem is solved in a few iterations near the
/// start and `μ` then falls superlinearly: 19–27 iterations median and all
/// 80 perturbed problems solved. Every problem the reference's options solve
/// ends at the same local optimum but one (aware B, state 14, 188
/// iterations there). A multiplier push of `1e-2` instead of `2e-2` moved 5
/// of the aware-A warm solves to other local optima; `μ₀ = 3e-2` with a
/// push of `3e-2` shortens the slowest solves (at most 37 instead of 92
/// iterations) but lengthens the medians by 0–3.5 iterations.
pub fn warm_start_settings(tol: f64) -> IpmSettings {
    let mut s = IpmSettings::default();
    s.tol = tol;
    s.warm_start_mu_init = WARM_MU_INIT;
    s.warm_start_bound_push = WARM_BOUND_PUSH;
    s.warm_start_bound_frac = WARM_BOUND_PUSH;
    s.warm_start_mult_bound_push = WARM_MULT_BOUND_PUSH;
    s
}

/// Initial barrier parameter of [`warm_start_settings`].
pub const WARM_MU_INIT: f64 = 2e-2;
/// Relative and box-fraction push of the warm start's variables and slacks
/// into their bounds ([`warm_start_settings`]).
pub const WARM_BOUND_PUSH: f64 = 1e-3;
/// Smallest initial bound multiplier of a warm start ([`warm_start_settings`]).
pub const WARM_MULT_BOUND_PUSH: f64 = 2e-2;

/// Objective and largest violation of a point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointAssessment {
    /// Objective `J`.
    pub objective: f64,
    /// Largest violation of any constraint or variable bound (unscaled).
    pub violation: f64,
}

/// The reference MMTO of one variant with a settable initial state.
pub struct ReferenceMmto {
    variant: Variant,
    layout: Layout,
    problem: Problem,
    s0: [f64; 12],
    guess: Vec<f64>,
    s0_offset: usize,
    output: EvalOutput,
    bounds: NlpBounds,
}

impl fmt::Debug for ReferenceMmto {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ReferenceMmto")
            .field("variant", &self.variant)
            .field("s0", &self.s0)
            .field("n", &self.problem.n())
            .field("m", &self.problem.m())
            .finish()
    }
}

fn check_state(s0: &[f64; 12]) -> Result<(), MmtoReferenceError> {
    match s0.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(MmtoReferenceError::InvalidState {
            index,
            value: s0[index],
        }),
        None => Ok(()),
    }
}

impl ReferenceMmto {
    /// The NLP of `variant` for the nominal state of `scenario`.
    ///
    /// # Errors
    /// [`MmtoReferenceError::Model`] if recording fails (not expected).
    pub fn new(variant: Variant, scenario: Scenario) -> Result<Self, MmtoReferenceError> {
        Self::with_initial_state(variant, scenario.initial_state())
    }

    /// The NLP of `variant` for any initial object state `s0 = (p, Θ, v, ω)`.
    ///
    /// # Errors
    /// [`MmtoReferenceError::InvalidState`] for a non-finite entry.
    pub fn with_initial_state(variant: Variant, s0: [f64; 12]) -> Result<Self, MmtoReferenceError> {
        check_state(&s0)?;
        let layout = Layout::new(variant);
        let guess = guess::cold_guess(variant, &layout, &s0);
        let problem = build::build_problem(variant, &layout, &s0, &guess)?;
        let s0_offset = layout.offset("s_0");
        let output = EvalOutput::new(&problem.dims());
        let mut bounds = NlpBounds::default();
        problem.bounds(&mut bounds);
        Ok(Self {
            variant,
            layout,
            problem,
            s0,
            guess,
            s0_offset,
            output,
            bounds,
        })
    }

    /// The variant.
    pub fn variant(&self) -> Variant {
        self.variant
    }

    /// Names and positions of the variables.
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// The compiled model (with `s_0` fixed at the state it was built for;
    /// solve [`ReferenceMmto`] itself to use the current state).
    pub fn problem(&self) -> &Problem {
        &self.problem
    }

    /// The current initial object state.
    pub fn initial_state(&self) -> [f64; 12] {
        self.s0
    }

    /// The cold guess (§3.6) for the current initial state.
    pub fn cold_guess(&self) -> &[f64] {
        &self.guess
    }

    /// Changes `s_0` (bounds of the fixed variables and the cold guess) without
    /// rebuilding the model.
    ///
    /// # Errors
    /// [`MmtoReferenceError::InvalidState`] for a non-finite entry.
    pub fn set_initial_state(&mut self, s0: [f64; 12]) -> Result<(), MmtoReferenceError> {
        check_state(&s0)?;
        self.s0 = s0;
        self.guess = guess::cold_guess(self.variant, &self.layout, &s0);
        for (i, v) in s0.iter().enumerate() {
            let j = self.s0_offset + i;
            if let (Some(lo), Some(hi)) = (
                self.bounds.x_lower.get_mut(j),
                self.bounds.x_upper.get_mut(j),
            ) {
                *lo = *v;
                *hi = *v;
            }
        }
        Ok(())
    }

    /// A warm start from a previous solution of this NLP (primal and dual),
    /// with its `s_0` entries replaced by the current state.
    pub fn warm_start(&self, previous: &Solution) -> Iterate {
        let mut x = previous.x.clone();
        for (xi, v) in x.iter_mut().skip(self.s0_offset).zip(self.s0) {
            *xi = v;
        }
        Iterate {
            x,
            lambda: Some(previous.lambda.clone()),
            z_lower: Some(previous.z_lower.clone()),
            z_upper: Some(previous.z_upper.clone()),
        }
    }

    /// A full point from values by entry name (`"s_3[7]"`, …); `s_0` is the
    /// current state. Every other entry must be given.
    ///
    /// # Errors
    /// [`MmtoReferenceError::UnknownVariable`], [`MmtoReferenceError::MissingVariable`].
    pub fn point_from_named<'a>(
        &self,
        values: impl IntoIterator<Item = (&'a str, f64)>,
    ) -> Result<Vec<f64>, MmtoReferenceError> {
        let mut x = vec![f64::NAN; self.layout.n()];
        for (name, value) in values {
            let i = self
                .layout
                .index_of(name)
                .filter(|&i| !(self.s0_offset..self.s0_offset + 12).contains(&i))
                .ok_or_else(|| MmtoReferenceError::UnknownVariable(name.to_owned()))?;
            if let Some(xi) = x.get_mut(i) {
                *xi = value;
            }
        }
        for (xi, v) in x.iter_mut().skip(self.s0_offset).zip(self.s0) {
            *xi = v;
        }
        if let Some(i) = x.iter().position(|v| v.is_nan()) {
            let name = self.layout.name_of(i).unwrap_or_default();
            return Err(MmtoReferenceError::MissingVariable(name));
        }
        Ok(x)
    }

    /// Objective and largest constraint or bound violation at `x`.
    ///
    /// # Errors
    /// [`MmtoReferenceError::WrongLength`], [`MmtoReferenceError::Eval`].
    pub fn assess(&mut self, x: &[f64]) -> Result<PointAssessment, MmtoReferenceError> {
        if x.len() != self.layout.n() {
            return Err(MmtoReferenceError::WrongLength {
                expected: self.layout.n(),
                got: x.len(),
            });
        }
        self.problem
            .eval(x, &EvalRequest::values(), &mut self.output)?;
        let b = &self.bounds;
        let over = |v: f64, lo: f64, hi: f64| (lo - v).max(v - hi).max(0.0);
        let g = self
            .output
            .constraints
            .iter()
            .zip(b.g_lower.iter().zip(&b.g_upper))
            .map(|(&v, (&lo, &hi))| over(v, lo, hi));
        let xb = x
            .iter()
            .zip(b.x_lower.iter().zip(&b.x_upper))
            .map(|(&v, (&lo, &hi))| over(v, lo, hi));
        let violation = g.chain(xb).fold(0.0, f64::max);
        Ok(PointAssessment {
            objective: self.output.objective,
            violation,
        })
    }
}

impl Nlp for ReferenceMmto {
    fn dims(&self) -> NlpDims {
        self.problem.dims()
    }

    fn bounds(&self, out: &mut NlpBounds) {
        out.clone_from(&self.bounds);
    }

    fn initial_point(&self, out: &mut Iterate) {
        *out = Iterate::primal(self.guess.clone());
    }

    fn eval(
        &mut self,
        x: &[f64],
        request: &EvalRequest<'_>,
        out: &mut EvalOutput,
    ) -> Result<(), EvalError> {
        self.problem.eval(x, request, out)
    }
}
