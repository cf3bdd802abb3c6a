//! Creating the variables, recording the dynamics and attaching terms.

use super::layout::{KnotId, KnotVars, Layout};
use super::mode::{check_bounds, check_len, Mode, Schedule, Transition};
use super::problem::{TrajectoryProblem, TranscribedParts, VarMap};
use super::scheme::{Collocation, IntervalArgs};
use super::TranscriptionError;
use crate::model::{Bounds, ExprGraph, ProblemBuilder, Sx, VarBlock, VarId};

/// The values a knot term sees: the knot's state and input, and its phase's
/// attributes and time step.
#[derive(Debug, Clone, Copy)]
pub struct KnotArgs<'a, S> {
    /// State (`nx`).
    pub x: &'a [S],
    /// Input (`nu`).
    pub u: &'a [S],
    /// Attributes of the phase (`na`).
    pub a: &'a [S],
    /// Time step of the phase.
    pub dt: S,
    /// The global knot.
    pub knot: KnotId,
    /// The phase whose attributes and time step these are.
    pub phase: usize,
}

/// The two sides of a transition.
#[derive(Debug, Clone, Copy)]
pub struct TransitionArgs<'a, S> {
    /// The last knot of the earlier phase (`x⁻`).
    pub before: KnotArgs<'a, S>,
    /// The first knot of the later phase (`x⁺`); the same knot as `before`
    /// for a continuous transition.
    pub after: KnotArgs<'a, S>,
}

/// Which knots of a phase a path term applies to.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum KnotSelector {
    /// Every knot of the phase, both ends included.
    All,
    /// Every knot but the phase's first.
    SkipFirst,
    /// Every knot but the phase's last.
    SkipLast,
    /// The knots strictly inside the phase.
    Interior,
    /// The listed local knots (`0 … K`).
    Local(Vec<usize>),
}

impl KnotSelector {
    fn select(&self, count: usize) -> Result<Vec<usize>, TranscriptionError> {
        let all = 0..count;
        Ok(match self {
            Self::All => all.collect(),
            Self::SkipFirst => all.skip(1).collect(),
            Self::SkipLast => all.take(count.saturating_sub(1)).collect(),
            Self::Interior => all.skip(1).take(count.saturating_sub(2)).collect(),
            Self::Local(list) => {
                if let Some(&j) = list.iter().find(|&&j| j >= count) {
                    return Err(TranscriptionError::OutOfRange {
                        what: "local knot".to_owned(),
                        index: j,
                        count,
                    });
                }
                list.clone()
            }
        })
    }
}

/// Builds a [`TrajectoryProblem`]: creates the knot, attribute and
/// time-step variables, records the dynamics defects of every interval and
/// the continuity of every transition, then takes user terms.
///
/// Knot terms are closures over [`Sx`] receiving [`KnotArgs`]; they are
/// recorded once per knot they apply to.
pub struct TranscriptionBuilder<'g, M: Mode> {
    model: ProblemBuilder<'g>,
    schedule: Schedule<M>,
    scheme: Collocation,
    layout: Layout,
    knots: Vec<KnotVars>,
    attributes: Vec<Vec<VarId>>,
    dts: Vec<VarId>,
    lower: Vec<f64>,
    upper: Vec<f64>,
}

impl<'g, M: Mode> TranscriptionBuilder<'g, M> {
    /// Creates the variables of `schedule` in `graph` and records its
    /// dynamics with `scheme`.
    ///
    /// # Errors
    /// [`TranscriptionError`] when the schedule is invalid
    /// ([`Schedule::validate`]) or the model rejects a term.
    pub fn new(
        graph: &'g ExprGraph,
        schedule: Schedule<M>,
        scheme: Collocation,
    ) -> Result<Self, TranscriptionError> {
        schedule.validate()?;
        let layout = Layout::new(&schedule);
        let d = schedule.dims;
        let n_phases = schedule.phases.len();
        let mut model = ProblemBuilder::new(graph);
        let xb = model.add_block(VarBlock::new("x", layout.n_knots * d.nx))?;
        let ub = if d.nu > 0 {
            Some(model.add_block(VarBlock::new("u", layout.n_knots * d.nu))?)
        } else {
            None
        };
        let ab = if d.na > 0 {
            Some(model.add_block(VarBlock::new("a", n_phases * d.na))?)
        } else {
            None
        };
        let db = model.add_block(VarBlock::new("dt", n_phases))?;
        let mut knots = Vec::with_capacity(layout.n_knots);
        for k in 0..layout.n_knots {
            let x = model.vars(xb, k * d.nx..(k + 1) * d.nx)?;
            let u = match ub {
                Some(b) => model.vars(b, k * d.nu..(k + 1) * d.nu)?,
                None => Vec::new(),
            };
            knots.push(KnotVars { x, u });
        }
        let mut attributes = Vec::with_capacity(n_phases);
        let mut dts = Vec::with_capacity(n_phases);
        for p in 0..n_phases {
            attributes.push(match ab {
                Some(b) => model.vars(b, p * d.na..(p + 1) * d.na)?,
                None => Vec::new(),
            });
            dts.push(model.var(db, p)?);
        }
        let n = model.n();
        let mut this = Self {
            model,
            schedule,
            scheme,
            layout,
            knots,
            attributes,
            dts,
            lower: vec![f64::NEG_INFINITY; n],
            upper: vec![f64::INFINITY; n],
        };
        this.apply_phase_bounds();
        this.record_dynamics()?;
        this.record_continuity()?;
        Ok(this)
    }

    fn apply_phase_bounds(&mut self) {
        for p in 0..self.schedule.phases.len() {
            let phase = &self.schedule.phases[p];
            let dt = self.dts[p].index();
            self.lower[dt] = phase.dt.lower;
            self.upper[dt] = phase.dt.upper;
            if let Some((l, u)) = &phase.attribute_bounds {
                for (i, v) in self.attributes[p].iter().enumerate() {
                    self.lower[v.index()] = l[i];
                    self.upper[v.index()] = u[i];
                }
            }
            for &k in &self.layout.phase_knots[p] {
                let kv = &self.knots[k];
                if let Some((l, u)) = &phase.state_bounds {
                    for (i, v) in kv.x.iter().enumerate() {
                        self.lower[v.index()] = self.lower[v.index()].max(l[i]);
                        self.upper[v.index()] = self.upper[v.index()].min(u[i]);
                    }
                }
                if let Some((l, u)) = &phase.input_bounds {
                    for (i, v) in kv.u.iter().enumerate() {
                        self.lower[v.index()] = self.lower[v.index()].max(l[i]);
                        self.upper[v.index()] = self.upper[v.index()].min(u[i]);
                    }
                }
            }
        }
    }

    fn record_dynamics(&mut self) -> Result<(), TranscriptionError> {
        let d = self.schedule.dims;
        let scheme = self.scheme;
        for p in 0..self.schedule.phases.len() {
            let mode = self.schedule.phases[p].mode.clone();
            let ks = self.layout.phase_knots[p].clone();
            for j in 0..ks.len() - 1 {
                let (k0, k1) = (&self.knots[ks[j]], &self.knots[ks[j + 1]]);
                let mut vars = Vec::with_capacity(2 * (d.nx + d.nu) + d.na + 1);
                vars.extend_from_slice(&k0.x);
                vars.extend_from_slice(&k0.u);
                vars.extend_from_slice(&k1.x);
                vars.extend_from_slice(&k1.u);
                vars.extend_from_slice(&self.attributes[p]);
                vars.push(self.dts[p]);
                let name = format!("dynamics[phase {p}, interval {j}]");
                self.model
                    .add_constraint_fn(&name, &vars, Bounds::zero(d.nx), |v, out| {
                        let (x0, rest) = v.split_at(d.nx);
                        let (u0, rest) = rest.split_at(d.nu);
                        let (x1, rest) = rest.split_at(d.nx);
                        let (u1, rest) = rest.split_at(d.nu);
                        let (a, rest) = rest.split_at(d.na);
                        let args = IntervalArgs {
                            x0,
                            u0,
                            x1,
                            u1,
                            a,
                            dt: rest[0],
                        };
                        scheme.defect(&mode, &args, out);
                    })?;
            }
        }
        Ok(())
    }

    fn record_continuity(&mut self) -> Result<(), TranscriptionError> {
        for t in 0..self.schedule.transitions.len() {
            let Transition::Jump { free } = &self.schedule.transitions[t] else {
                continue;
            };
            let tied: Vec<usize> = (0..self.schedule.dims.nx)
                .filter(|i| !free.contains(i))
                .collect();
            if tied.is_empty() {
                continue;
            }
            let before = &self.knots[*self.layout.phase_knots[t].last().unwrap_or(&0)];
            let after = &self.knots[self.layout.phase_knots[t + 1][0]];
            let mut vars: Vec<VarId> = tied.iter().map(|&i| before.x[i]).collect();
            vars.extend(tied.iter().map(|&i| after.x[i]));
            let n = tied.len();
            self.model.add_constraint_fn(
                &format!("continuity[transition {t}]"),
                &vars,
                Bounds::zero(n),
                |v, out| {
                    for i in 0..n {
                        out[i] = v[n + i] - v[i];
                    }
                },
            )?;
        }
        Ok(())
    }

    /// The knots of the trajectory.
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// The variables of a global knot.
    ///
    /// # Errors
    /// [`TranscriptionError::OutOfRange`] for an unknown knot.
    pub fn knot_vars(&self, knot: KnotId) -> Result<&KnotVars, TranscriptionError> {
        self.knots
            .get(knot.0)
            .ok_or(TranscriptionError::OutOfRange {
                what: "knot".to_owned(),
                index: knot.0,
                count: self.knots.len(),
            })
    }

    /// The attribute variables of phase `p`.
    ///
    /// # Errors
    /// [`TranscriptionError::OutOfRange`] for an unknown phase.
    pub fn attribute_vars(&self, p: usize) -> Result<&[VarId], TranscriptionError> {
        self.layout.knots_of(p)?;
        Ok(&self.attributes[p])
    }

    /// The time-step variable of phase `p`.
    ///
    /// # Errors
    /// [`TranscriptionError::OutOfRange`] for an unknown phase.
    pub fn dt_var(&self, p: usize) -> Result<VarId, TranscriptionError> {
        self.layout.knots_of(p)?;
        Ok(self.dts[p])
    }

    /// The underlying model, for terms over any variables of the trajectory
    /// (use [`Self::knot_vars`], [`Self::attribute_vars`], [`Self::dt_var`]).
    pub fn model(&mut self) -> &mut ProblemBuilder<'g> {
        &mut self.model
    }

    /// Variables read by a knot term at knot `k` of phase `p`, in the order
    /// of [`KnotArgs`]: `x, u, a, dt`.
    fn knot_term_vars(&self, k: usize, p: usize) -> Vec<VarId> {
        let kv = &self.knots[k];
        let mut vars = kv.x.clone();
        vars.extend_from_slice(&kv.u);
        vars.extend_from_slice(&self.attributes[p]);
        vars.push(self.dts[p]);
        vars
    }

    fn split<'a>(&self, v: &'a [Sx<'g>], knot: usize, phase: usize) -> KnotArgs<'a, Sx<'g>> {
        let d = self.schedule.dims;
        let (x, rest) = v.split_at(d.nx);
        let (u, rest) = rest.split_at(d.nu);
        let (a, rest) = rest.split_at(d.na);
        KnotArgs {
            x,
            u,
            a,
            dt: rest[0],
            knot: KnotId(knot),
            phase,
        }
    }

    fn owner(&self, knot: KnotId) -> Result<usize, TranscriptionError> {
        self.layout
            .phase_of(knot.0)
            .ok_or(TranscriptionError::OutOfRange {
                what: "knot".to_owned(),
                index: knot.0,
                count: self.layout.n_knots,
            })
    }

    /// Records `f` at knot `k` (attributes and time step of phase `p`).
    fn knot_exprs(
        &self,
        k: usize,
        p: usize,
        dim: usize,
        f: &mut impl FnMut(&KnotArgs<'_, Sx<'g>>, &mut [Sx<'g>]),
    ) -> Result<Vec<Sx<'g>>, TranscriptionError> {
        let vars = self.knot_term_vars(k, p);
        let v = self.model.sx_vars(&vars)?;
        let mut out = vec![Sx::constant(0.0); dim];
        f(&self.split(&v, k, p), &mut out);
        Ok(out)
    }

    /// Adds `bounds.lower ≤ f(knot) ≤ bounds.upper` at the selected knots of
    /// phase `p` (a path constraint).
    ///
    /// # Errors
    /// [`TranscriptionError`] for an unknown phase or knot, or when the
    /// model rejects the term.
    pub fn path_constraint(
        &mut self,
        p: usize,
        select: &KnotSelector,
        name: &str,
        bounds: &Bounds,
        mut f: impl FnMut(&KnotArgs<'_, Sx<'g>>, &mut [Sx<'g>]),
    ) -> Result<(), TranscriptionError> {
        let ks = self.layout.knots_of(p)?.to_vec();
        for j in select.select(ks.len())? {
            let exprs = self.knot_exprs(ks[j], p, bounds.dim(), &mut f)?;
            self.model.add_constraint_expr(
                &format!("{name}[phase {p}, knot {j}]"),
                &exprs,
                bounds.clone(),
            )?;
        }
        Ok(())
    }

    /// Adds `bounds.lower ≤ f(knot) ≤ bounds.upper` at one global knot (e.g.
    /// an initial or final condition). The knot sees the attributes and time
    /// step of the first phase that contains it.
    ///
    /// # Errors
    /// [`TranscriptionError`] for an unknown knot, or when the model rejects
    /// the term.
    pub fn knot_constraint(
        &mut self,
        knot: KnotId,
        name: &str,
        bounds: &Bounds,
        mut f: impl FnMut(&KnotArgs<'_, Sx<'g>>, &mut [Sx<'g>]),
    ) -> Result<(), TranscriptionError> {
        let p = self.owner(knot)?;
        let exprs = self.knot_exprs(knot.0, p, bounds.dim(), &mut f)?;
        self.model.add_constraint_expr(
            &format!("{name}[knot {}]", knot.0),
            &exprs,
            bounds.clone(),
        )?;
        Ok(())
    }

    /// Adds the integral over phase `p` of the sum of `f`'s `dim` outputs,
    /// by the rule matching the scheme: trapezoidal weights `ΔT/2, ΔT, …,
    /// ΔT, ΔT/2` (left rectangles `ΔT, …, ΔT, 0` for explicit Euler).
    ///
    /// # Errors
    /// [`TranscriptionError`] for an unknown phase, or when the model rejects
    /// the term.
    pub fn integral_cost(
        &mut self,
        p: usize,
        name: &str,
        dim: usize,
        mut f: impl FnMut(&KnotArgs<'_, Sx<'g>>, &mut [Sx<'g>]),
    ) -> Result<(), TranscriptionError> {
        let ks = self.layout.knots_of(p)?.to_vec();
        let last = ks.len() - 1;
        for (j, &k) in ks.iter().enumerate() {
            let weight = match (self.scheme, j) {
                (Collocation::ExplicitEuler, j) if j == last => continue,
                (Collocation::ExplicitEuler, _) => 1.0,
                (_, j) if j == 0 || j == last => 0.5,
                _ => 1.0,
            };
            let exprs = self.knot_exprs(k, p, dim, &mut f)?;
            let dt = self.model.sx(self.dts[p])?;
            let sum = exprs.into_iter().fold(Sx::constant(0.0), |acc, e| acc + e);
            self.model
                .add_cost_expr(&format!("{name}[phase {p}, knot {j}]"), dt * weight * sum)?;
        }
        Ok(())
    }

    /// Adds the sum of `f`'s `dim` outputs at one global knot to the cost
    /// (e.g. a terminal cost).
    ///
    /// # Errors
    /// [`TranscriptionError`] for an unknown knot, or when the model rejects
    /// the term.
    pub fn knot_cost(
        &mut self,
        knot: KnotId,
        name: &str,
        dim: usize,
        mut f: impl FnMut(&KnotArgs<'_, Sx<'g>>, &mut [Sx<'g>]),
    ) -> Result<(), TranscriptionError> {
        let p = self.owner(knot)?;
        let exprs = self.knot_exprs(knot.0, p, dim, &mut f)?;
        let sum = exprs.into_iter().fold(Sx::constant(0.0), |acc, e| acc + e);
        self.model
            .add_cost_expr(&format!("{name}[knot {}]", knot.0), sum)?;
        Ok(())
    }

    /// Records `f` on the two sides of transition `t`.
    fn transition_exprs(
        &self,
        t: usize,
        dim: usize,
        f: &mut impl FnMut(&TransitionArgs<'_, Sx<'g>>, &mut [Sx<'g>]),
    ) -> Result<Vec<Sx<'g>>, TranscriptionError> {
        if t >= self.schedule.transitions.len() {
            return Err(TranscriptionError::OutOfRange {
                what: "transition".to_owned(),
                index: t,
                count: self.schedule.transitions.len(),
            });
        }
        let kb = *self.layout.phase_knots[t].last().unwrap_or(&0);
        let ka = self.layout.phase_knots[t + 1][0];
        let vb = self.model.sx_vars(&self.knot_term_vars(kb, t))?;
        let va = self.model.sx_vars(&self.knot_term_vars(ka, t + 1))?;
        let args = TransitionArgs {
            before: self.split(&vb, kb, t),
            after: self.split(&va, ka, t + 1),
        };
        let mut out = vec![Sx::constant(0.0); dim];
        f(&args, &mut out);
        Ok(out)
    }

    /// Adds `bounds.lower ≤ f(x⁻, x⁺) ≤ bounds.upper` at transition `t`
    /// (between phase `t` and `t + 1`), e.g. an impact law as a jump map.
    ///
    /// # Errors
    /// [`TranscriptionError`] for an unknown transition, or when the model
    /// rejects the term.
    pub fn transition_constraint(
        &mut self,
        t: usize,
        name: &str,
        bounds: &Bounds,
        mut f: impl FnMut(&TransitionArgs<'_, Sx<'g>>, &mut [Sx<'g>]),
    ) -> Result<(), TranscriptionError> {
        let exprs = self.transition_exprs(t, bounds.dim(), &mut f)?;
        self.model.add_constraint_expr(
            &format!("{name}[transition {t}]"),
            &exprs,
            bounds.clone(),
        )?;
        Ok(())
    }

    /// Adds the sum of `f`'s `dim` outputs at transition `t` to the cost.
    ///
    /// # Errors
    /// [`TranscriptionError`] for an unknown transition, or when the model
    /// rejects the term.
    pub fn transition_cost(
        &mut self,
        t: usize,
        name: &str,
        dim: usize,
        mut f: impl FnMut(&TransitionArgs<'_, Sx<'g>>, &mut [Sx<'g>]),
    ) -> Result<(), TranscriptionError> {
        let exprs = self.transition_exprs(t, dim, &mut f)?;
        let sum = exprs.into_iter().fold(Sx::constant(0.0), |acc, e| acc + e);
        self.model
            .add_cost_expr(&format!("{name}[transition {t}]"), sum)?;
        Ok(())
    }

    /// Bounds the state at one knot (e.g. `lower = upper = x₀` fixes the
    /// initial state). Tightens what the phases set.
    ///
    /// # Errors
    /// [`TranscriptionError`] for an unknown knot or invalid bounds.
    pub fn bound_state(
        &mut self,
        knot: KnotId,
        lower: &[f64],
        upper: &[f64],
    ) -> Result<(), TranscriptionError> {
        let vars = self.knot_vars(knot)?.x.clone();
        self.bound_vars(
            &vars,
            lower,
            upper,
            &format!("state bounds at knot {}", knot.0),
        )
    }

    /// Bounds the input at one knot.
    ///
    /// # Errors
    /// [`TranscriptionError`] for an unknown knot or invalid bounds.
    pub fn bound_input(
        &mut self,
        knot: KnotId,
        lower: &[f64],
        upper: &[f64],
    ) -> Result<(), TranscriptionError> {
        let vars = self.knot_vars(knot)?.u.clone();
        self.bound_vars(
            &vars,
            lower,
            upper,
            &format!("input bounds at knot {}", knot.0),
        )
    }

    /// Sets the bounds of any variables (replacing what was set before).
    ///
    /// # Errors
    /// [`TranscriptionError`] for sizes that do not match or invalid bounds.
    pub fn bound_vars(
        &mut self,
        vars: &[VarId],
        lower: &[f64],
        upper: &[f64],
        what: &str,
    ) -> Result<(), TranscriptionError> {
        check_len(lower.len(), vars.len(), what)?;
        check_bounds(lower, upper, what)?;
        for (i, v) in vars.iter().enumerate() {
            let j = v.index();
            if j >= self.lower.len() {
                return Err(TranscriptionError::OutOfRange {
                    what: "variable".to_owned(),
                    index: j,
                    count: self.lower.len(),
                });
            }
            self.lower[j] = lower[i];
            self.upper[j] = upper[i];
        }
        Ok(())
    }

    /// Differentiates and compiles the problem.
    ///
    /// # Errors
    /// [`TranscriptionError::Model`] when the model cannot be compiled.
    pub fn build(self) -> Result<TrajectoryProblem<M>, TranscriptionError> {
        let problem = self.model.build()?;
        let index = |vars: &[VarId]| -> Vec<usize> { vars.iter().map(|v| v.index()).collect() };
        let map = VarMap {
            knots: self
                .knots
                .iter()
                .map(|k| (index(&k.x), index(&k.u)))
                .collect(),
            attributes: self.attributes.iter().map(|a| index(a)).collect(),
            dts: index(&self.dts),
        };
        Ok(TrajectoryProblem::new(TranscribedParts {
            problem,
            schedule: self.schedule,
            scheme: self.scheme,
            layout: self.layout,
            map,
            x_lower: self.lower,
            x_upper: self.upper,
        }))
    }
}
