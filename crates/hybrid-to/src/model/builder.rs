//! Assembling a problem: variable blocks, cost and constraint terms.

use super::error::ModelError;
use super::expr::{ExprGraph, Sx};
use super::problem::Problem;
use super::scalar::Scalar;
use std::ops::Range;

/// Handle of a block of variables inside one [`ProblemBuilder`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct VarBlockId(pub(crate) usize);

/// Handle of one decision variable: its global index in `x`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct VarId(pub(crate) usize);

impl VarId {
    /// Position of the variable in the NLP's `x`.
    pub fn index(self) -> usize {
        self.0
    }
}

/// Handle of a cost or constraint term.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct TermId(pub(crate) usize);

/// Specification of a block of variables: name, bounds and initial values.
#[derive(Debug, Clone, PartialEq)]
pub struct VarBlock {
    /// Name, used in error messages.
    pub name: String,
    /// Lower bounds (`-∞` allowed).
    pub lower: Vec<f64>,
    /// Upper bounds (`+∞` allowed).
    pub upper: Vec<f64>,
    /// Initial values (finite).
    pub initial: Vec<f64>,
}

impl VarBlock {
    /// `len` free variables starting at 0.
    pub fn new(name: impl Into<String>, len: usize) -> Self {
        Self {
            name: name.into(),
            lower: vec![f64::NEG_INFINITY; len],
            upper: vec![f64::INFINITY; len],
            initial: vec![0.0; len],
        }
    }

    /// Per-entry bounds.
    #[must_use]
    pub fn with_bounds(mut self, lower: Vec<f64>, upper: Vec<f64>) -> Self {
        self.lower = lower;
        self.upper = upper;
        self
    }

    /// The same bounds for every entry.
    #[must_use]
    pub fn with_uniform_bounds(mut self, lower: f64, upper: f64) -> Self {
        let len = self.initial.len();
        self.lower = vec![lower; len];
        self.upper = vec![upper; len];
        self
    }

    /// Initial values.
    #[must_use]
    pub fn with_initial(mut self, initial: Vec<f64>) -> Self {
        self.initial = initial;
        self
    }
}

/// Bounds `lower ≤ g ≤ upper` of a constraint term's rows (`±∞` allowed;
/// equality where `lower = upper`).
#[derive(Debug, Clone, PartialEq)]
pub struct Bounds {
    /// Lower bounds, one per row.
    pub lower: Vec<f64>,
    /// Upper bounds, one per row.
    pub upper: Vec<f64>,
}

impl Bounds {
    /// Per-row bounds.
    pub fn new(lower: Vec<f64>, upper: Vec<f64>) -> Self {
        Self { lower, upper }
    }

    /// `g = values`.
    pub fn equal(values: Vec<f64>) -> Self {
        Self {
            lower: values.clone(),
            upper: values,
        }
    }

    /// `g = 0` for `dim` rows.
    pub fn zero(dim: usize) -> Self {
        Self::equal(vec![0.0; dim])
    }

    /// `lower ≤ g ≤ upper` on each of `dim` rows.
    pub fn uniform(dim: usize, lower: f64, upper: f64) -> Self {
        Self {
            lower: vec![lower; dim],
            upper: vec![upper; dim],
        }
    }

    /// Number of rows.
    pub fn dim(&self) -> usize {
        self.lower.len()
    }
}

/// A cost or constraint function written once over a generic scalar.
///
/// `eval` receives the values of the variables the term was added with
/// (`x.len() == n_inputs()`, in that order) and writes `out`
/// (`out.len() == dim()`, every entry starting at 0). It is called once, with
/// [`Sx`] inputs, when the term is added: it must not branch on values.
///
/// # Example
/// ```
/// use hybrid_to::model::{Scalar, Term};
/// /// The unit circle x² + y² - 1.
/// struct Circle;
/// impl Term for Circle {
///     fn n_inputs(&self) -> usize { 2 }
///     fn dim(&self) -> usize { 1 }
///     fn eval<S: Scalar>(&self, x: &[S], out: &mut [S]) {
///         out[0] = x[0].square() + x[1].square() - 1.0;
///     }
/// }
/// let mut out = [0.0];
/// Circle.eval(&[3.0, 4.0], &mut out);
/// approx::assert_relative_eq!(out[0], 24.0);
/// ```
pub trait Term {
    /// Number of variables read.
    fn n_inputs(&self) -> usize;
    /// Number of outputs (rows for a constraint; a cost sums its outputs).
    fn dim(&self) -> usize;
    /// The function.
    fn eval<S: Scalar>(&self, x: &[S], out: &mut [S]);
}

/// A term with hand-written derivatives, for functions that cannot be
/// recorded (external code, table look-ups, iterative solvers).
///
/// Local indices: outputs `0..dim`, inputs `0..vars.len()` (the variables
/// the term was added with). Each method returns `Err(message)` to report
/// its own failure; non-finite results are detected by the caller.
pub trait CustomTerm: Send {
    /// Number of outputs.
    fn dim(&self) -> usize;
    /// Structural non-zeros `(output, input)` of the Jacobian, unique.
    fn jacobian_structure(&self) -> Vec<(usize, usize)>;
    /// Structural non-zeros `(input_row, input_col)`, `row ≥ col`, unique, of
    /// the lower triangle of `Σ_i w_i ∇²out_i`.
    fn hessian_structure(&self) -> Vec<(usize, usize)>;
    /// Output values.
    ///
    /// # Errors
    /// A message when the function cannot be evaluated at `x`.
    fn value(&mut self, x: &[f64], out: &mut [f64]) -> Result<(), String>;
    /// Jacobian values in the order of [`CustomTerm::jacobian_structure`].
    ///
    /// # Errors
    /// A message when the function cannot be evaluated at `x`.
    fn jacobian(&mut self, x: &[f64], values: &mut [f64]) -> Result<(), String>;
    /// Values of the lower triangle of `Σ_i weights_i ∇²out_i`, in the order
    /// of [`CustomTerm::hessian_structure`].
    ///
    /// # Errors
    /// A message when the function cannot be evaluated at `x`.
    fn hessian(&mut self, x: &[f64], weights: &[f64], values: &mut [f64]) -> Result<(), String>;
}

#[derive(Debug, Clone)]
pub(crate) struct BlockInfo {
    pub(crate) name: String,
    pub(crate) offset: usize,
    pub(crate) len: usize,
}

/// Whether a term is a cost or which constraint rows it owns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum TermKind {
    Cost,
    Constraint { first_row: usize, dim: usize },
}

/// How a term is evaluated.
#[derive(Debug, Clone)]
pub(crate) enum TermSource {
    /// Output nodes in the graph.
    Symbolic(Vec<u32>),
    /// Index into the custom terms.
    Custom(usize),
}

#[derive(Debug, Clone)]
pub(crate) struct TermInfo {
    pub(crate) name: String,
    pub(crate) kind: TermKind,
    pub(crate) source: TermSource,
}

pub(crate) struct CustomRecord {
    pub(crate) term: usize,
    pub(crate) vars: Vec<usize>,
    pub(crate) function: Box<dyn CustomTerm>,
}

/// Builds a [`Problem`] from variable blocks and terms.
///
/// Terms are recorded into the [`ExprGraph`] when added; [`Self::build`]
/// differentiates and compiles everything. Errors are returned where the
/// mistake is made (wrong lengths, bad bounds, unknown ids).
///
/// # Example
/// ```
/// use hybrid_to::model::{Bounds, ExprGraph, ProblemBuilder, Scalar, VarBlock};
/// use hybrid_to::{EvalOutput, EvalRequest, Nlp};
/// let graph = ExprGraph::new();
/// let mut b = ProblemBuilder::new(&graph);
/// let xy = b.add_block(VarBlock::new("xy", 2).with_initial(vec![1.0, 2.0]))?;
/// let v = b.block_vars(xy)?;
/// b.add_cost_fn("distance", &v, 1, |x, out| out[0] = x[0].square() + x[1].square())?;
/// b.add_constraint_fn("line", &v, Bounds::zero(1), |x, out| out[0] = x[0] + x[1] - 1.0)?;
/// let mut problem = b.build()?;
/// let mut out = EvalOutput::new(&problem.dims());
/// problem.eval(&[1.0, 2.0], &EvalRequest::first_order(), &mut out)?;
/// approx::assert_relative_eq!(out.objective, 5.0);
/// approx::assert_relative_eq!(out.gradient[1], 4.0);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct ProblemBuilder<'g> {
    pub(crate) graph: &'g ExprGraph,
    pub(crate) blocks: Vec<BlockInfo>,
    pub(crate) x_lower: Vec<f64>,
    pub(crate) x_upper: Vec<f64>,
    pub(crate) x_init: Vec<f64>,
    pub(crate) terms: Vec<TermInfo>,
    pub(crate) g_lower: Vec<f64>,
    pub(crate) g_upper: Vec<f64>,
    pub(crate) customs: Vec<CustomRecord>,
}

fn check_bounds(name: &str, lower: &[f64], upper: &[f64]) -> Result<(), ModelError> {
    if lower.len() != upper.len() {
        return Err(ModelError::WrongLength {
            name: name.to_owned(),
            what: "upper bounds".to_owned(),
            expected: lower.len(),
            got: upper.len(),
        });
    }
    for (index, (&l, &u)) in lower.iter().zip(upper).enumerate() {
        if l.is_nan() || u.is_nan() || l > u || l == f64::INFINITY || u == f64::NEG_INFINITY {
            return Err(ModelError::InvalidBounds {
                name: name.to_owned(),
                index,
                lower: l,
                upper: u,
            });
        }
    }
    Ok(())
}

impl<'g> ProblemBuilder<'g> {
    /// An empty problem recording into `graph`.
    pub fn new(graph: &'g ExprGraph) -> Self {
        Self {
            graph,
            blocks: Vec::new(),
            x_lower: Vec::new(),
            x_upper: Vec::new(),
            x_init: Vec::new(),
            terms: Vec::new(),
            g_lower: Vec::new(),
            g_upper: Vec::new(),
            customs: Vec::new(),
        }
    }

    /// Number of variables so far.
    pub fn n(&self) -> usize {
        self.x_init.len()
    }

    /// Number of constraint rows so far.
    pub fn m(&self) -> usize {
        self.g_lower.len()
    }

    /// Adds a block of variables.
    ///
    /// # Errors
    /// [`ModelError::Empty`], [`ModelError::WrongLength`] (bounds or initial
    /// values not of one length), [`ModelError::InvalidBounds`],
    /// [`ModelError::NonFiniteInitial`].
    pub fn add_block(&mut self, block: VarBlock) -> Result<VarBlockId, ModelError> {
        let len = block.initial.len();
        if len == 0 {
            return Err(ModelError::Empty { name: block.name });
        }
        if block.lower.len() != len {
            return Err(ModelError::WrongLength {
                name: block.name,
                what: "lower bounds".to_owned(),
                expected: len,
                got: block.lower.len(),
            });
        }
        check_bounds(&block.name, &block.lower, &block.upper)?;
        if let Some((index, &value)) = block
            .initial
            .iter()
            .enumerate()
            .find(|(_, v)| !v.is_finite())
        {
            return Err(ModelError::NonFiniteInitial {
                name: block.name,
                index,
                value,
            });
        }
        if u32::try_from(self.n() + len).is_err() {
            return Err(ModelError::TooLarge {
                what: "more than 2^32 variables".to_owned(),
            });
        }
        let id = VarBlockId(self.blocks.len());
        self.blocks.push(BlockInfo {
            name: block.name,
            offset: self.n(),
            len,
        });
        self.x_lower.extend_from_slice(&block.lower);
        self.x_upper.extend_from_slice(&block.upper);
        self.x_init.extend_from_slice(&block.initial);
        Ok(id)
    }

    fn block(&self, block: VarBlockId) -> Result<&BlockInfo, ModelError> {
        self.blocks
            .get(block.0)
            .ok_or(ModelError::UnknownBlock { id: block.0 })
    }

    /// Variable `index` of `block`.
    ///
    /// # Errors
    /// [`ModelError::UnknownBlock`], [`ModelError::IndexOutOfRange`].
    pub fn var(&self, block: VarBlockId, index: usize) -> Result<VarId, ModelError> {
        let info = self.block(block)?;
        if index >= info.len {
            return Err(ModelError::IndexOutOfRange {
                name: info.name.clone(),
                index,
                len: info.len,
            });
        }
        Ok(VarId(info.offset + index))
    }

    /// Variables `range` of `block`.
    ///
    /// # Errors
    /// [`ModelError::UnknownBlock`], [`ModelError::IndexOutOfRange`].
    pub fn vars(&self, block: VarBlockId, range: Range<usize>) -> Result<Vec<VarId>, ModelError> {
        let info = self.block(block)?;
        if range.end > info.len || range.start > range.end {
            return Err(ModelError::IndexOutOfRange {
                name: info.name.clone(),
                index: range.end.max(range.start),
                len: info.len,
            });
        }
        Ok(range.map(|i| VarId(info.offset + i)).collect())
    }

    /// All variables of `block`, in order.
    ///
    /// # Errors
    /// [`ModelError::UnknownBlock`].
    pub fn block_vars(&self, block: VarBlockId) -> Result<Vec<VarId>, ModelError> {
        let len = self.block(block)?.len;
        self.vars(block, 0..len)
    }

    /// Global index range of `block` in `x`.
    ///
    /// # Errors
    /// [`ModelError::UnknownBlock`].
    pub fn block_range(&self, block: VarBlockId) -> Result<Range<usize>, ModelError> {
        let info = self.block(block)?;
        Ok(info.offset..info.offset + info.len)
    }

    /// The symbolic expression of variable `var` (expression-level API).
    ///
    /// # Errors
    /// [`ModelError::UnknownVariable`] for an id of another builder.
    pub fn sx(&self, var: VarId) -> Result<Sx<'g>, ModelError> {
        self.sx_vars(&[var]).map(|v| v[0])
    }

    /// The symbolic expressions of `vars`, in order.
    ///
    /// # Errors
    /// [`ModelError::UnknownVariable`] for an id of another builder.
    pub fn sx_vars(&self, vars: &[VarId]) -> Result<Vec<Sx<'g>>, ModelError> {
        self.check_vars("<expression>", vars)?;
        let mut data = self.graph.data.borrow_mut();
        Ok(vars
            .iter()
            .map(|v| {
                // Checked above: the index fits u32.
                let id = data.var(v.0 as u32);
                Sx::node(self.graph, id)
            })
            .collect())
    }

    fn check_vars(&self, term: &str, vars: &[VarId]) -> Result<(), ModelError> {
        let n = self.n();
        match vars.iter().find(|v| v.0 >= n) {
            Some(v) => Err(ModelError::UnknownVariable {
                term: term.to_owned(),
                index: v.0,
                n,
            }),
            None => Ok(()),
        }
    }

    fn record(
        &self,
        name: &str,
        vars: &[VarId],
        dim: usize,
        f: impl FnOnce(&[Sx<'g>], &mut [Sx<'g>]),
    ) -> Result<Vec<u32>, ModelError> {
        if dim == 0 {
            return Err(ModelError::Empty {
                name: name.to_owned(),
            });
        }
        self.check_vars(name, vars)?;
        let inputs = self.sx_vars(vars)?;
        let mut out = vec![Sx::constant(0.0); dim];
        f(&inputs, &mut out);
        self.output_ids(name, &out)
    }

    fn output_ids(&self, name: &str, out: &[Sx<'g>]) -> Result<Vec<u32>, ModelError> {
        let ids: Option<Vec<u32>> = out.iter().map(|s| s.id_in(self.graph)).collect();
        match ids {
            Some(ids) if !self.graph.is_poisoned() => Ok(ids),
            _ => Err(ModelError::ForeignExpression {
                term: name.to_owned(),
            }),
        }
    }

    fn push_cost(&mut self, name: &str, source: TermSource) -> TermId {
        let id = TermId(self.terms.len());
        self.terms.push(TermInfo {
            name: name.to_owned(),
            kind: TermKind::Cost,
            source,
        });
        id
    }

    fn push_constraint(
        &mut self,
        name: &str,
        source: TermSource,
        bounds: Bounds,
    ) -> Result<TermId, ModelError> {
        check_bounds(name, &bounds.lower, &bounds.upper)?;
        let id = TermId(self.terms.len());
        let dim = bounds.dim();
        self.terms.push(TermInfo {
            name: name.to_owned(),
            kind: TermKind::Constraint {
                first_row: self.m(),
                dim,
            },
            source,
        });
        self.g_lower.extend_from_slice(&bounds.lower);
        self.g_upper.extend_from_slice(&bounds.upper);
        Ok(id)
    }

    fn check_bounds_dim(name: &str, bounds: &Bounds, dim: usize) -> Result<(), ModelError> {
        if bounds.lower.len() != dim {
            return Err(ModelError::WrongLength {
                name: name.to_owned(),
                what: "constraint bounds".to_owned(),
                expected: dim,
                got: bounds.lower.len(),
            });
        }
        check_bounds(name, &bounds.lower, &bounds.upper)
    }

    fn check_inputs<T: Term>(name: &str, vars: &[VarId], term: &T) -> Result<(), ModelError> {
        if vars.len() != term.n_inputs() {
            return Err(ModelError::WrongLength {
                name: name.to_owned(),
                what: "variables".to_owned(),
                expected: term.n_inputs(),
                got: vars.len(),
            });
        }
        Ok(())
    }

    /// Adds a cost term: the objective gains the sum of its outputs.
    ///
    /// # Errors
    /// [`ModelError::WrongLength`] when `vars.len() != term.n_inputs()`,
    /// [`ModelError::Empty`], [`ModelError::UnknownVariable`],
    /// [`ModelError::ForeignExpression`].
    pub fn add_cost<T: Term>(
        &mut self,
        name: &str,
        vars: &[VarId],
        term: &T,
    ) -> Result<TermId, ModelError> {
        Self::check_inputs(name, vars, term)?;
        let ids = self.record(name, vars, term.dim(), |x, out| term.eval(x, out))?;
        Ok(self.push_cost(name, TermSource::Symbolic(ids)))
    }

    /// Adds a constraint term `bounds.lower ≤ term(x) ≤ bounds.upper`.
    ///
    /// # Errors
    /// As [`Self::add_cost`], plus [`ModelError::WrongLength`] when the
    /// bounds do not have `term.dim()` rows and [`ModelError::InvalidBounds`].
    pub fn add_constraint<T: Term>(
        &mut self,
        name: &str,
        vars: &[VarId],
        term: &T,
        bounds: Bounds,
    ) -> Result<TermId, ModelError> {
        Self::check_inputs(name, vars, term)?;
        Self::check_bounds_dim(name, &bounds, term.dim())?;
        let ids = self.record(name, vars, term.dim(), |x, out| term.eval(x, out))?;
        self.push_constraint(name, TermSource::Symbolic(ids), bounds)
    }

    /// Adds a cost written as a closure over [`Sx`] with `dim` outputs.
    ///
    /// # Errors
    /// [`ModelError::Empty`], [`ModelError::UnknownVariable`],
    /// [`ModelError::ForeignExpression`].
    pub fn add_cost_fn(
        &mut self,
        name: &str,
        vars: &[VarId],
        dim: usize,
        f: impl FnOnce(&[Sx<'g>], &mut [Sx<'g>]),
    ) -> Result<TermId, ModelError> {
        let ids = self.record(name, vars, dim, f)?;
        Ok(self.push_cost(name, TermSource::Symbolic(ids)))
    }

    /// Adds a constraint written as a closure over [`Sx`]; its dimension is
    /// the number of rows of `bounds`.
    ///
    /// # Errors
    /// As [`Self::add_cost_fn`], plus [`ModelError::InvalidBounds`].
    pub fn add_constraint_fn(
        &mut self,
        name: &str,
        vars: &[VarId],
        bounds: Bounds,
        f: impl FnOnce(&[Sx<'g>], &mut [Sx<'g>]),
    ) -> Result<TermId, ModelError> {
        let dim = bounds.dim();
        Self::check_bounds_dim(name, &bounds, dim)?;
        let ids = self.record(name, vars, dim, f)?;
        self.push_constraint(name, TermSource::Symbolic(ids), bounds)
    }

    /// Adds a ready-built expression to the objective (expression-level API).
    ///
    /// # Errors
    /// [`ModelError::ForeignExpression`].
    pub fn add_cost_expr(&mut self, name: &str, expr: Sx<'g>) -> Result<TermId, ModelError> {
        let ids = self.output_ids(name, &[expr])?;
        Ok(self.push_cost(name, TermSource::Symbolic(ids)))
    }

    /// Adds ready-built expressions as constraint rows (expression-level API).
    ///
    /// # Errors
    /// [`ModelError::Empty`], [`ModelError::WrongLength`] (bounds rows),
    /// [`ModelError::InvalidBounds`], [`ModelError::ForeignExpression`].
    pub fn add_constraint_expr(
        &mut self,
        name: &str,
        exprs: &[Sx<'g>],
        bounds: Bounds,
    ) -> Result<TermId, ModelError> {
        if exprs.is_empty() {
            return Err(ModelError::Empty {
                name: name.to_owned(),
            });
        }
        Self::check_bounds_dim(name, &bounds, exprs.len())?;
        let ids = self.output_ids(name, exprs)?;
        self.push_constraint(name, TermSource::Symbolic(ids), bounds)
    }

    fn check_custom(
        &self,
        name: &str,
        vars: &[VarId],
        f: &dyn CustomTerm,
    ) -> Result<(), ModelError> {
        self.check_vars(name, vars)?;
        let dim = f.dim();
        if dim == 0 {
            return Err(ModelError::Empty {
                name: name.to_owned(),
            });
        }
        let invalid = |message: String| ModelError::InvalidStructure {
            term: name.to_owned(),
            message,
        };
        let mut jac = f.jacobian_structure();
        if let Some(&(r, c)) = jac.iter().find(|&&(r, c)| r >= dim || c >= vars.len()) {
            return Err(invalid(format!(
                "Jacobian entry ({r}, {c}) outside {dim} x {}",
                vars.len()
            )));
        }
        jac.sort_unstable();
        if jac.windows(2).any(|w| w[0] == w[1]) {
            return Err(invalid("duplicate Jacobian entry".to_owned()));
        }
        let mut hess = f.hessian_structure();
        if let Some(&(r, c)) = hess.iter().find(|&&(r, c)| r >= vars.len() || c > r) {
            return Err(invalid(format!(
                "Hessian entry ({r}, {c}) not in the lower triangle of {0} x {0}",
                vars.len()
            )));
        }
        hess.sort_unstable();
        if hess.windows(2).any(|w| w[0] == w[1]) {
            return Err(invalid("duplicate Hessian entry".to_owned()));
        }
        Ok(())
    }

    fn push_custom(&mut self, vars: &[VarId], function: Box<dyn CustomTerm>) -> usize {
        let index = self.customs.len();
        self.customs.push(CustomRecord {
            term: self.terms.len(),
            vars: vars.iter().map(|v| v.0).collect(),
            function,
        });
        index
    }

    /// Adds a cost with hand-written derivatives (the objective gains the sum
    /// of its outputs).
    ///
    /// # Errors
    /// [`ModelError::Empty`], [`ModelError::UnknownVariable`],
    /// [`ModelError::InvalidStructure`].
    pub fn add_custom_cost(
        &mut self,
        name: &str,
        vars: &[VarId],
        function: Box<dyn CustomTerm>,
    ) -> Result<TermId, ModelError> {
        self.check_custom(name, vars, function.as_ref())?;
        let index = self.push_custom(vars, function);
        Ok(self.push_cost(name, TermSource::Custom(index)))
    }

    /// Adds a constraint with hand-written derivatives.
    ///
    /// # Errors
    /// As [`Self::add_custom_cost`], plus [`ModelError::WrongLength`] and
    /// [`ModelError::InvalidBounds`] for the bounds.
    pub fn add_custom_constraint(
        &mut self,
        name: &str,
        vars: &[VarId],
        function: Box<dyn CustomTerm>,
        bounds: Bounds,
    ) -> Result<TermId, ModelError> {
        self.check_custom(name, vars, function.as_ref())?;
        Self::check_bounds_dim(name, &bounds, function.dim())?;
        let index = self.push_custom(vars, function);
        self.push_constraint(name, TermSource::Custom(index), bounds)
    }

    /// Differentiates and compiles the model.
    ///
    /// # Errors
    /// [`ModelError::ForeignExpression`] when expressions of two graphs were
    /// mixed, [`ModelError::TooLarge`] when the graph overflowed.
    pub fn build(self) -> Result<Problem, ModelError> {
        Problem::from_builder(self)
    }
}
