//! The primal-dual KKT system: its sparse pattern (built once), assembly
//! per iterate, inertia correction and the solve with iterative refinement.
//!
//! Unknowns are ordered `[w; y]` with `w = (x, s)` (variables, then one
//! slack per inequality row) and `y` the constraint multipliers:
//!
//! ```text
//! [ W + Σ + δ_w I    Aᵀ    ] [Δw]     [ r_w ]
//! [      A         −δ_c I  ] [Δy] = − [ r_c ]      A = [ J  −E ]
//! ```

use super::layout::Layout;
use super::settings::KktFactorisation;
use crate::linalg::ordering::NodeClass;
use crate::linalg::{
    max_abs, Inertia, LinSolveError, SimplicialLdlt, SupernodalLdlt, SymmetricFactor,
    SymmetricPattern,
};
use crate::nlp::NlpDims;
use std::collections::HashMap;

const NONE: usize = usize::MAX;

/// Ipopt's inertia-correction constants (`IpPDPerturbationHandler`).
const DELTA_W_MIN: f64 = 1e-20;
const DELTA_W_INIT: f64 = 1e-4;
const KAPPA_W_MINUS: f64 = 1.0 / 3.0;
const KAPPA_W_PLUS: f64 = 8.0;
const KAPPA_W_PLUS_BAR: f64 = 100.0;
const DELTA_C_BASE: f64 = 1e-8;
const DELTA_C_EXPONENT: f64 = 0.25;
/// Static regularisation `+ε` on the primal and `−ε` on the dual diagonal.
/// It makes the matrix quasi-definite whenever `W + Σ` is positive
/// definite, so that every symmetric order has 1×1 pivots and plain AMD
/// (hence little fill) can be used with static pivoting; iterative
/// refinement against the unregularised matrix removes its effect on the
/// solution.
///
/// 1e-9: at 1e-8 the catching planner's swing problem stalls at a dual
/// error of 1e-3 (the refined solve is not accurate enough); at 1e-10 HS61
/// ends in another local optimum.
pub(crate) const STATIC_REGULARISATION: f64 = 1e-9;
/// Re-analyses allowed per factorisation to defer zero-diagonal nodes.
const MAX_DEFERRALS: usize = 8;

/// Iterations needing `δ_w > 0` after which the Hessian counts as
/// degenerate (Ipopt's `degen_iters_max`).
const DEGEN_ITERS_MAX: usize = 3;

/// With [`Kkt::warm_memory`], every this many warm re-solves the first
/// factorisation tries `δ_w = 0` again, so that a problem which stops
/// needing the perturbation is noticed.
const WARM_REPROBE_EVERY: usize = 8;

/// What the first unperturbed factorisation of a warm re-solve showed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum FirstTrial {
    /// Not tried yet, or it had the right inertia.
    Usable,
    /// Wrong inertia; `zero_pivot` if it stopped at a zero pivot (which
    /// brings in `δ_c`).
    Fails { zero_pivot: bool },
}

/// Ipopt's structural-degeneracy state of the Hessian block.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Degeneracy {
    /// Not decided yet (the first iterations of a solve).
    Unknown,
    /// An iteration succeeded without primal regularisation.
    Regular,
    /// The first iterations all needed `δ_w > 0`: start every iteration
    /// from the shrunk last value.
    Degenerate,
}

/// The outcome of a regularised factorisation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Regularisation {
    /// Primal regularisation used.
    pub delta_w: f64,
    /// Dual regularisation used.
    pub delta_c: f64,
    /// Factorisations tried.
    pub attempts: usize,
}

/// The state of the inertia correction's search for `δ_w`.
#[derive(Debug, Clone, Copy)]
struct Trial {
    /// Next primal regularisation to try.
    delta_w: f64,
    /// Dual regularisation in use.
    delta_c: f64,
    /// The dual regularisation a zero pivot brings in.
    delta_c_value: f64,
    /// Give up above this `δ_w`.
    max_delta_w: f64,
    /// Factorisations tried so far.
    attempts: usize,
}

/// KKT pattern, values, factor and buffers; allocated once per problem.
pub(crate) struct Kkt {
    nw: usize,
    m: usize,
    pattern: SymmetricPattern,
    values: Vec<f64>,
    hess_slot: Vec<usize>,
    jac_slot: Vec<usize>,
    slack_slot: Vec<(usize, usize)>,
    factor: SimplicialLdlt,
    /// The supernodal backend when selected ([`KktFactorisation::Supernodal`]).
    supernodal: Option<SupernodalLdlt>,
    delta_w_last: f64,
    /// Whether the Hessian block needs a primal regularisation throughout.
    hessian: Degeneracy,
    /// Iterations that needed `δ_w > 0` while `hessian` is undecided.
    degenerate_iterations: usize,
    /// A dual regularisation alone once failed to remove a zero pivot.
    delta_c_alone_fails: bool,
    /// Whether warm re-solves use what earlier ones learned
    /// ([`super::IpmSettings::warm_start_inertia_memory`]).
    pub warm_memory: bool,
    /// The current solve is a warm re-solve that may use the memory.
    warm_solve: bool,
    /// The next factorisation is the first of the current solve.
    first_of_solve: bool,
    /// The first unperturbed trial of the last warm re-solve that made one.
    first_trial: FirstTrial,
    /// Warm re-solves since the first factorisation last tried `δ_w = 0`.
    since_probe: usize,
    /// Whether a degenerate Hessian switches to always-perturbed starts
    /// ([`super::IpmSettings::degenerate_hessian_start`]).
    pub detect_degeneracy: bool,
    /// Static regularisation in use (0: none, block-respecting order).
    static_reg: f64,
    residual: Vec<f64>,
    /// `|K| |x|` of the refinement's last product (the size of the terms
    /// each residual entry is computed from).
    magnitude: Vec<f64>,
    /// Most entries in one row of `K` (the pattern's, diagonal included):
    /// the length of the longest sum a residual entry is.
    longest_row: usize,
    rhs_copy: Vec<f64>,
    /// The refinement works in the factor's pivot order (no permutation
    /// per triangular solve): `perm[k]` is the original index of pivot `k`
    /// (the identity for the supernodal backend, which permutes inside).
    perm: Vec<usize>,
    /// The off-diagonal entries of `pattern` in pivot numbering, in the
    /// pattern's entry order.
    pivot_rows: Vec<usize>,
    pivot_cols: Vec<usize>,
    /// The static regularisation of each pivot (`+ε` primal, `−ε` dual).
    pivot_static: Vec<f64>,
    /// The solution being refined, in pivot order.
    solution: Vec<f64>,
    /// The diagonal of the assembled matrix in pivot order.
    pivot_diagonal: Vec<f64>,
    /// Counters since the last [`Self::reset`].
    pub stats: KktStats,
}

/// Work counters of the KKT system over one solve.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct KktStats {
    /// Numeric factorisations.
    pub factorizations: usize,
    /// Triangular solves (refinement steps included).
    pub solves: usize,
    /// Symbolic analyses.
    pub analyses: usize,
}

impl Kkt {
    /// Builds the pattern of the KKT matrix for `dims` and `layout`.
    pub fn new(dims: &NlpDims, layout: &Layout) -> Result<Self, LinSolveError> {
        let nw = layout.nw;
        let m = dims.m;
        let dim = nw + m;
        let mut rows: Vec<usize> = (0..dim).collect();
        let mut cols: Vec<usize> = (0..dim).collect();
        let mut index: HashMap<(usize, usize), usize> = HashMap::new();
        let mut hess_slot = Vec::with_capacity(dims.hessian.nnz());
        for (&r, &c) in dims.hessian.rows.iter().zip(&dims.hessian.cols) {
            if layout.is_fixed(r) || layout.is_fixed(c) || r >= dims.n || c >= dims.n {
                hess_slot.push(NONE);
            } else if r == c {
                hess_slot.push(r);
            } else {
                let key = (r.max(c), r.min(c));
                let slot = *index.entry(key).or_insert_with(|| {
                    rows.push(key.0);
                    cols.push(key.1);
                    rows.len() - 1
                });
                hess_slot.push(slot);
            }
        }
        let mut jac_slot = Vec::with_capacity(dims.jacobian.nnz());
        for (&r, &c) in dims.jacobian.rows.iter().zip(&dims.jacobian.cols) {
            if layout.is_fixed(c) || r >= m || c >= dims.n {
                jac_slot.push(NONE);
            } else {
                let key = (nw + r, c);
                let slot = *index.entry(key).or_insert_with(|| {
                    rows.push(key.0);
                    cols.push(key.1);
                    rows.len() - 1
                });
                jac_slot.push(slot);
            }
        }
        let mut slack_slot = Vec::new();
        for (r, &k) in layout.row_slack.iter().enumerate() {
            if k != NONE {
                rows.push(nw + r);
                cols.push(k);
                slack_slot.push((r, rows.len() - 1));
            }
        }
        let pattern = SymmetricPattern { dim, rows, cols };
        let longest_row = longest_row(&pattern);
        let mut factor = SimplicialLdlt::new();
        // All nodes primal: plain AMD, which the static regularisation
        // makes safe (see `STATIC_REGULARISATION`).
        factor.set_node_classes(vec![NodeClass::Primal; dim]);
        factor.analyse(&pattern)?;
        let nnz = pattern.nnz();
        let mut kkt = Self {
            nw,
            m,
            pattern,
            values: vec![0.0; nnz],
            hess_slot,
            jac_slot,
            slack_slot,
            factor,
            supernodal: None,
            delta_w_last: 0.0,
            hessian: Degeneracy::Unknown,
            degenerate_iterations: 0,
            delta_c_alone_fails: false,
            warm_memory: true,
            warm_solve: false,
            first_of_solve: true,
            first_trial: FirstTrial::Usable,
            since_probe: 0,
            detect_degeneracy: false,
            static_reg: STATIC_REGULARISATION,
            residual: vec![0.0; dim],
            magnitude: vec![0.0; dim],
            longest_row,
            rhs_copy: vec![0.0; dim],
            perm: Vec::new(),
            pivot_rows: Vec::new(),
            pivot_cols: Vec::new(),
            pivot_static: Vec::new(),
            solution: vec![0.0; dim],
            pivot_diagonal: vec![0.0; dim],
            stats: KktStats {
                analyses: 1,
                ..KktStats::default()
            },
        };
        kkt.relabel();
        Ok(kkt)
    }

    /// Renumbers the pattern in the factor's pivot order and sets the
    /// pivots' static regularisation; after every analysis and change of
    /// backend or `static_reg`.
    fn relabel(&mut self) {
        let dim = self.nw + self.m;
        self.perm.clear();
        match &self.supernodal {
            Some(_) => self.perm.extend(0..dim),
            None => self.perm.extend_from_slice(self.factor.permutation()),
        }
        let mut pivot_of = vec![0; dim];
        for (k, &p) in self.perm.iter().enumerate() {
            pivot_of[p] = k;
        }
        let p = &self.pattern;
        self.pivot_rows.clear();
        self.pivot_rows
            .extend(p.rows[dim..].iter().map(|&r| pivot_of[r]));
        self.pivot_cols.clear();
        self.pivot_cols
            .extend(p.cols[dim..].iter().map(|&c| pivot_of[c]));
        let (nw, eps) = (self.nw, self.static_reg);
        self.pivot_static.clear();
        self.pivot_static
            .extend(self.perm.iter().map(|&p| if p < nw { eps } else { -eps }));
    }

    /// Stored entries of the factor `L` (below the diagonal).
    pub fn factor_nnz(&self) -> usize {
        if let Some(f) = &self.supernodal {
            return f.factor_nnz();
        }
        self.factor.factor_nnz()
    }

    /// Dimension `nw + m`.
    pub fn dim(&self) -> usize {
        self.nw + self.m
    }

    /// Forgets the regularisation history (new solve), so that repeated
    /// solves of one problem take the same path. A warm re-solve
    /// (`keep_structural`) keeps what is known about the structure: that a
    /// dual regularisation alone does not remove the zero pivot. That
    /// trial only ever fails again (on the catching planner's re-plans it
    /// was one of three factorisations per re-plan), and skipping it leaves
    /// the accepted `(δ_w, δ_c)`, hence the iterates, as they were.
    /// With [`Self::warm_memory`] it also keeps how the first unperturbed
    /// factorisation of the last warm re-solve went (see
    /// [`Self::factor_with_correction`]).
    pub fn reset(&mut self, keep_structural: bool) {
        self.delta_w_last = 0.0;
        self.hessian = Degeneracy::Unknown;
        self.degenerate_iterations = 0;
        if !keep_structural {
            self.delta_c_alone_fails = false;
            self.first_trial = FirstTrial::Usable;
            self.since_probe = 0;
        }
        self.warm_solve = keep_structural && self.warm_memory;
        self.first_of_solve = true;
        self.stats = KktStats::default();
    }

    /// Whether the first factorisation of this warm re-solve skips the
    /// unperturbed trial, and with which `δ_c` it then starts.
    fn skip_first_trial(&mut self, delta_c_value: f64) -> Option<f64> {
        if !(self.warm_solve && self.first_of_solve) {
            return None;
        }
        let FirstTrial::Fails { zero_pivot } = self.first_trial else {
            return None;
        };
        self.since_probe += 1;
        if self.since_probe >= WARM_REPROBE_EVERY {
            self.since_probe = 0;
            return None;
        }
        Some(if zero_pivot && self.m > 0 {
            delta_c_value
        } else {
            0.0
        })
    }

    /// Selects the static regularisation `static_reg` (≥ 0); a change
    /// re-analyses the matrix and forgets deferred pivots. With `static_reg > 0` the order is plain AMD; with
    /// 0 every constraint row is eliminated after its variables (the
    /// block-respecting order: safe without regularisation, but it fills
    /// far more).
    pub fn configure(
        &mut self,
        static_reg: f64,
        factorisation: KktFactorisation,
    ) -> Result<(), LinSolveError> {
        let backend_changed = match (factorisation, self.supernodal.is_some()) {
            (KktFactorisation::Supernodal, false) => {
                // Its own pairing of zero-diagonal nodes replaces the
                // simplicial backend's deferrals; kept across solves.
                let mut f = SupernodalLdlt::new();
                f.analyse(&self.pattern)?;
                self.stats.analyses += 1;
                self.supernodal = Some(f);
                true
            }
            (KktFactorisation::Simplicial, true) => {
                self.supernodal = None;
                true
            }
            _ => false,
        };
        // The pivot numbering depends on the backend's order and the signs of
        // the static part only: unchanged settings (every warm re-solve) keep it.
        let unchanged_reg = static_reg == self.static_reg;
        if self.supernodal.is_some() {
            self.static_reg = static_reg;
            if backend_changed || !unchanged_reg {
                self.relabel();
            }
            return Ok(());
        }
        // Deferred pivots are kept: they are a structural fix (a variable
        // with a zero diagonal), and forgetting them made every solve of the
        // exact mode redo the same re-analyses.
        if unchanged_reg {
            if backend_changed {
                self.relabel();
            }
            return Ok(());
        }
        let dim = self.nw + self.m;
        let mut classes = vec![NodeClass::Primal; dim];
        if static_reg == 0.0 {
            classes[self.nw..]
                .iter_mut()
                .for_each(|c| *c = NodeClass::Dual);
        }
        self.factor.set_node_classes(classes);
        self.factor.analyse(&self.pattern)?;
        self.stats.analyses += 1;
        self.static_reg = static_reg;
        self.relabel();
        Ok(())
    }

    /// Writes the matrix for Hessian values `hess` (scaled by
    /// `hess_factor`), Jacobian values `jac`, diagonal `sigma` (length
    /// `nw`; fixed variables get 1) and the regularisations.
    fn assemble(
        &mut self,
        hess: &[f64],
        hess_factor: f64,
        jac: &[f64],
        sigma: &[f64],
        delta_w: f64,
        delta_c: f64,
    ) {
        // The diagonal is assigned below; only the off-diagonal entries
        // accumulate from zero.
        let dim = self.nw + self.m;
        self.values[dim..].iter_mut().for_each(|v| *v = 0.0);
        self.values[sigma.len().min(self.nw)..self.nw]
            .iter_mut()
            .for_each(|v| *v = 0.0);
        for (i, s) in sigma.iter().enumerate().take(self.nw) {
            self.values[i] = s + delta_w + self.static_reg;
        }
        for r in 0..self.m {
            self.values[self.nw + r] = -delta_c - self.static_reg;
        }
        if hess_factor != 0.0 {
            for (&slot, &h) in self.hess_slot.iter().zip(hess) {
                if slot != NONE {
                    self.values[slot] += hess_factor * h;
                }
            }
        }
        for (&slot, &j) in self.jac_slot.iter().zip(jac) {
            if slot != NONE {
                self.values[slot] += j;
            }
        }
        for &(_, slot) in &self.slack_slot {
            self.values[slot] = -1.0;
        }
    }

    /// Factorises once; on a zero pivot at a primal node, defers that node
    /// and re-analyses (a structural fix, kept across solves until
    /// [`Self::configure`] changes the mode).
    fn factor_once(&mut self) -> Result<Inertia, LinSolveError> {
        self.stats.factorizations += 1;
        if let Some(f) = &mut self.supernodal {
            return f.factor(&self.values);
        }
        let mut inertia = self.factor.factor(&self.values)?;
        let mut deferrals = 0;
        // Under the plain AMD order of the statically regularised mode every
        // node is primal: deferring one leaves the order (and the zero
        // pivot) as it was, so the re-analysis would be wasted.
        while inertia.zero > 0 && self.static_reg == 0.0 && deferrals < MAX_DEFERRALS {
            let Some(node) = self.factor.zero_pivot_node() else {
                break;
            };
            if node >= self.nw || !self.factor.defer(node) {
                break;
            }
            self.factor.analyse(&self.pattern)?;
            self.relabel();
            self.stats.analyses += 1;
            self.stats.factorizations += 1;
            inertia = self.factor.factor(&self.values)?;
            deferrals += 1;
        }
        Ok(inertia)
    }

    /// Factorises without regularisation (least-squares multipliers).
    pub fn factor_plain(&mut self, input: &KktInput<'_>) -> Result<Inertia, LinSolveError> {
        self.assemble(
            input.hess,
            input.hess_factor,
            input.jac,
            input.sigma,
            0.0,
            0.0,
        );
        self.factor_once()
    }

    /// Factorises with Ipopt's inertia correction: the inertia must be
    /// `(nw, m, 0)`. Returns `None` when `δ_w` exceeds `max_delta_w`.
    ///
    /// The first trial is unperturbed unless degeneracy detection is on
    /// and the Hessian has been found degenerate (as Ipopt's perturbation
    /// handler: it needed `δ_w > 0` in each of the first [`DEGEN_ITERS_MAX`]
    /// iterations); then every iteration starts from
    /// `max(δ_min, κ_w⁻ δ_w^last)`. A dual regularisation alone is tried on a
    /// zero pivot only until it has once failed to remove one.
    ///
    /// Warm re-solves with [`Self::warm_memory`]: when the first
    /// unperturbed factorisation of the last warm re-solve had the wrong
    /// inertia, the first iteration starts at `δ_w` = [`DELTA_W_INIT`] (with
    /// `δ_c` if that trial met a zero pivot), where the unperturbed path
    /// would have gone next; every [`WARM_REPROBE_EVERY`]-th re-solve tries
    /// `δ_w = 0` again. Later iterations are unchanged.
    pub fn factor_with_correction(
        &mut self,
        input: &KktInput<'_>,
        mu: f64,
        max_delta_w: f64,
    ) -> Result<Option<Regularisation>, LinSolveError> {
        let m = self.m;
        let delta_c_value = DELTA_C_BASE * mu.powf(DELTA_C_EXPONENT);
        let degenerate = self.hessian == Degeneracy::Degenerate && self.delta_w_last > 0.0;
        let skipped = if degenerate {
            None
        } else {
            self.skip_first_trial(delta_c_value)
        };
        let first = std::mem::replace(&mut self.first_of_solve, false);
        if let Some(delta_c) = skipped {
            let trial = Trial {
                delta_w: DELTA_W_INIT,
                delta_c,
                delta_c_value,
                max_delta_w,
                attempts: 0,
            };
            return self.grow_until_correct(input, trial);
        }
        let mut delta_w = if degenerate {
            (KAPPA_W_MINUS * self.delta_w_last).max(DELTA_W_MIN)
        } else {
            0.0
        };
        let mut delta_c = 0.0;
        let mut attempts = 1;
        let mut inertia = self.factor_regularised(input, delta_w, delta_c)?;
        if first && self.warm_solve && !degenerate {
            self.first_trial = if self.inertia_ok(&inertia) {
                FirstTrial::Usable
            } else {
                FirstTrial::Fails {
                    zero_pivot: inertia.zero > 0,
                }
            };
        }
        if !degenerate {
            if self.inertia_ok(&inertia) {
                return Ok(Some(self.accept(delta_w, delta_c, attempts)));
            }
            if inertia.zero > 0 && m > 0 {
                delta_c = delta_c_value;
                if !self.delta_c_alone_fails {
                    attempts += 1;
                    inertia = self.factor_regularised(input, 0.0, delta_c)?;
                    if self.inertia_ok(&inertia) {
                        return Ok(Some(self.accept(0.0, delta_c, attempts)));
                    }
                    self.delta_c_alone_fails = inertia.zero > 0;
                }
            }
            delta_w = if self.delta_w_last == 0.0 {
                DELTA_W_INIT
            } else {
                (KAPPA_W_MINUS * self.delta_w_last).max(DELTA_W_MIN)
            };
        } else {
            // The degenerate start was the first attempt.
            if self.inertia_ok(&inertia) {
                return Ok(Some(self.accept(delta_w, delta_c, attempts)));
            }
            if inertia.zero > 0 && m > 0 && delta_c == 0.0 {
                delta_c = delta_c_value;
            }
            delta_w *= self.growth();
            if delta_w > max_delta_w {
                return Ok(None);
            }
            attempts = 2;
        }
        let trial = Trial {
            delta_w,
            delta_c,
            delta_c_value,
            max_delta_w,
            attempts,
        };
        self.grow_until_correct(input, trial)
    }

    /// Ipopt's growth factor of `δ_w` after a failed trial.
    fn growth(&self) -> f64 {
        if self.delta_w_last == 0.0 {
            KAPPA_W_PLUS_BAR
        } else {
            KAPPA_W_PLUS
        }
    }

    /// Factorises with `trial.delta_w`, growing it (and adding `δ_c` on a
    /// zero pivot) until the inertia is right or `δ_w` exceeds its limit.
    fn grow_until_correct(
        &mut self,
        input: &KktInput<'_>,
        trial: Trial,
    ) -> Result<Option<Regularisation>, LinSolveError> {
        let Trial {
            mut delta_w,
            mut delta_c,
            delta_c_value,
            max_delta_w,
            mut attempts,
        } = trial;
        let growth = self.growth();
        loop {
            attempts += 1;
            let inertia = self.factor_regularised(input, delta_w, delta_c)?;
            if self.inertia_ok(&inertia) {
                return Ok(Some(self.accept(delta_w, delta_c, attempts)));
            }
            if inertia.zero > 0 && self.m > 0 && delta_c == 0.0 {
                delta_c = delta_c_value;
            }
            delta_w *= growth;
            if delta_w > max_delta_w {
                return Ok(None);
            }
        }
    }

    /// Assembles with `δ_w`, `δ_c` and factorises once.
    fn factor_regularised(
        &mut self,
        input: &KktInput<'_>,
        delta_w: f64,
        delta_c: f64,
    ) -> Result<Inertia, LinSolveError> {
        self.assemble(
            input.hess,
            input.hess_factor,
            input.jac,
            input.sigma,
            delta_w,
            delta_c,
        );
        self.factor_once()
    }

    fn inertia_ok(&self, inertia: &Inertia) -> bool {
        inertia.is(self.nw, self.m)
    }

    /// Records an accepted regularisation: remembers `δ_w` and updates the
    /// Hessian's degeneracy (decided in the first iterations of a solve).
    fn accept(&mut self, delta_w: f64, delta_c: f64, attempts: usize) -> Regularisation {
        if delta_w > 0.0 {
            self.delta_w_last = delta_w;
        }
        if self.hessian == Degeneracy::Unknown {
            if delta_w == 0.0 {
                self.hessian = Degeneracy::Regular;
            } else {
                self.degenerate_iterations += 1;
                if self.degenerate_iterations >= DEGEN_ITERS_MAX && self.detect_degeneracy {
                    self.hessian = Degeneracy::Degenerate;
                }
            }
        }
        Regularisation {
            delta_w,
            delta_c,
            attempts,
        }
    }

    /// `residual = K x` for the assembled values, and `magnitude = |K| |x|`
    /// too if `with_magnitude`, all in pivot order (`x` is
    /// [`Self::solution`], the diagonal from [`Self::pivot_diagonal`]). The pattern stores the diagonal first (entry `i`
    /// is `(i, i)`), then the off-diagonal entries; the sums run in the
    /// pattern's order, as [`SymmetricPattern::symmetric_matvec`] does,
    /// without its per-entry branch and range checks (the renumbering
    /// changes where the terms go, not their order).
    fn matvec(&mut self, with_magnitude: bool) {
        let dim = self.nw + self.m;
        let (y, size, x) = (&mut self.residual, &mut self.magnitude, &self.solution);
        let off_diagonal = self
            .pivot_rows
            .iter()
            .zip(&self.pivot_cols)
            .zip(&self.values[dim..]);
        if with_magnitude {
            let diagonal = y.iter_mut().zip(size.iter_mut()).zip(&self.pivot_diagonal);
            for (((yi, si), &v), &xi) in diagonal.zip(x) {
                *yi = v * xi;
                *si = yi.abs();
            }
            for ((&r, &c), &v) in off_diagonal {
                let (to_r, to_c) = (v * x[c], v * x[r]);
                y[r] += to_r;
                y[c] += to_c;
                size[r] += to_r.abs();
                size[c] += to_c.abs();
            }
        } else {
            for ((yi, &v), &xi) in y.iter_mut().zip(&self.pivot_diagonal).zip(x) {
                *yi = v * xi;
            }
            for ((&r, &c), &v) in off_diagonal {
                y[r] += v * x[c];
                y[c] += v * x[r];
            }
        }
    }

    /// Solves with the factor for a right-hand side in pivot order.
    fn solve_pivot_order(&self, x: &mut [f64]) -> Result<(), LinSolveError> {
        match &self.supernodal {
            Some(f) => f.solve_in_place(x),
            None => self.factor.solve_permuted_in_place(x),
        }
    }

    /// Solves `K sol = rhs` in place with up to `max_refinement` steps of
    /// iterative refinement against the assembled matrix without the static
    /// regularisation (the inertia-correction terms `δ_w`, `δ_c` stay).
    /// The refinement runs in the factor's pivot order.
    pub fn solve(&mut self, rhs: &mut [f64], max_refinement: usize) -> Result<(), LinSolveError> {
        if rhs.len() != self.perm.len() {
            return Err(LinSolveError::WrongLength {
                expected: self.perm.len(),
                got: rhs.len(),
            });
        }
        let pivot_values = self.rhs_copy.iter_mut().zip(&mut self.solution);
        let diagonal = self.pivot_diagonal.iter_mut().zip(&self.perm);
        for ((b, x), (d, &p)) in pivot_values.zip(diagonal) {
            *b = rhs[p];
            *x = rhs[p];
            *d = self.values[p];
        }
        self.stats.solves += 1;
        let mut solution = std::mem::take(&mut self.solution);
        let solved = self.solve_pivot_order(&mut solution);
        self.solution = solution;
        solved?;
        let scale = 1.0 + self.rhs_copy.iter().fold(0.0f64, |a, &v| max_abs(a, v));
        // A residual entry summed from k terms of sizes t_j carries a rounding
        // error of up to about k ε Σ|t_j|: below that (for the largest row)
        // refinement only stirs rounding noise. The sizes are taken at the
        // first solution; the corrections hardly change them.
        let noise = self.longest_row as f64 * f64::EPSILON;
        let mut noise_floor = 0.0;
        let mut previous_worst = f64::INFINITY;
        for step in 0..max_refinement {
            self.matvec(step == 0);
            if step == 0 {
                let sizes = self.magnitude.iter().zip(&self.rhs_copy);
                let largest = sizes.fold(0.0f64, |a, (s, b)| a.max(s + b.abs()));
                noise_floor = noise * largest;
            }
            // r = b − (K x − S x) with the static part S = ±ε.
            let mut worst = 0.0f64;
            let terms = self
                .rhs_copy
                .iter()
                .zip(&self.solution)
                .zip(&self.pivot_static);
            for (r, ((b, x), static_part)) in self.residual.iter_mut().zip(terms) {
                *r = b - (*r - static_part * x);
                worst = max_abs(worst, *r);
            }
            // Converged, down to the rounding noise of the residual itself,
            // or stagnating (refinement cannot do better than the
            // conditioning allows).
            if worst <= 1e-14 * scale || worst <= noise_floor || worst > 0.5 * previous_worst {
                break;
            }
            previous_worst = worst;
            // The residual is not needed after this step: solve in place.
            self.stats.solves += 1;
            let mut residual = std::mem::take(&mut self.residual);
            let solved = self.solve_pivot_order(&mut residual);
            self.residual = residual;
            solved?;
            for (x, c) in self.solution.iter_mut().zip(&self.residual) {
                *x += c;
            }
        }
        for (&x, &p) in self.solution.iter().zip(&self.perm) {
            rhs[p] = x;
        }
        Ok(())
    }
}

/// Most entries in one row of the symmetric `pattern` (both triangles,
/// diagonal included).
fn longest_row(pattern: &SymmetricPattern) -> usize {
    let mut count = vec![0usize; pattern.dim];
    for (&r, &c) in pattern.rows.iter().zip(&pattern.cols) {
        if let Some(n) = count.get_mut(r) {
            *n += 1;
        }
        if r != c {
            if let Some(n) = count.get_mut(c) {
                *n += 1;
            }
        }
    }
    count.into_iter().max().unwrap_or(0)
}

/// The data a KKT matrix is assembled from.
pub(crate) struct KktInput<'a> {
    /// Hessian values in the problem's order.
    pub hess: &'a [f64],
    /// Factor on the Hessian (0 for the least-squares multiplier system).
    pub hess_factor: f64,
    /// Jacobian values in the problem's order.
    pub jac: &'a [f64],
    /// Diagonal `Σ` over `w`.
    pub sigma: &'a [f64],
}
