//! The transcribed problem: an [`Nlp`] that knows its trajectory layout.

use super::guess::InitialGuess;
use super::layout::{KnotId, Layout};
use super::mode::{check_bounds, check_len, Mode, Schedule};
use super::scheme::{Collocation, IntervalArgs};
use super::trajectory::{PhaseTrajectory, Trajectory};
use super::TranscriptionError;
use crate::model::Problem;
use crate::nlp::{EvalError, EvalOutput, EvalRequest, Iterate, Nlp, NlpBounds, NlpDims};
use crate::solution::Solution;

/// Global variable indices of the trajectory's quantities.
#[derive(Debug, Clone)]
pub(crate) struct VarMap {
    /// `(x indices, u indices)` per global knot.
    pub knots: Vec<(Vec<usize>, Vec<usize>)>,
    /// Attribute indices per phase.
    pub attributes: Vec<Vec<usize>>,
    /// Time-step index per phase.
    pub dts: Vec<usize>,
}

/// A transcribed multi-mode trajectory optimisation problem.
///
/// It implements [`Nlp`] (solve it with any solver of the crate) and keeps
/// what is needed to read solutions back as [`Trajectory`]s. Bounds and the
/// initial guess can be changed between solves without re-transcribing,
/// which is how a re-planning loop updates the initial state.
pub struct TrajectoryProblem<M> {
    problem: Problem,
    schedule: Schedule<M>,
    scheme: Collocation,
    layout: Layout,
    map: VarMap,
    x_lower: Vec<f64>,
    x_upper: Vec<f64>,
    start: Iterate,
}

/// What the builder hands over to a [`TrajectoryProblem`].
pub(crate) struct TranscribedParts<M> {
    pub problem: Problem,
    pub schedule: Schedule<M>,
    pub scheme: Collocation,
    pub layout: Layout,
    pub map: VarMap,
    pub x_lower: Vec<f64>,
    pub x_upper: Vec<f64>,
}

impl<M: Mode> TrajectoryProblem<M> {
    pub(crate) fn new(parts: TranscribedParts<M>) -> Self {
        let n = parts.problem.n();
        let mut this = Self {
            problem: parts.problem,
            schedule: parts.schedule,
            scheme: parts.scheme,
            layout: parts.layout,
            map: parts.map,
            x_lower: parts.x_lower,
            x_upper: parts.x_upper,
            start: Iterate::primal(vec![0.0; n]),
        };
        this.reset_timing_guess();
        this.clamp_start();
        this
    }

    /// The knots of the trajectory.
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// The mode schedule.
    pub fn schedule(&self) -> &Schedule<M> {
        &self.schedule
    }

    /// The compiled model underneath.
    pub fn model(&self) -> &Problem {
        &self.problem
    }

    /// Number of NLP variables.
    pub fn n(&self) -> usize {
        self.problem.n()
    }

    /// Number of NLP constraints.
    pub fn m(&self) -> usize {
        self.problem.m()
    }

    fn knot(&self, knot: KnotId) -> Result<&(Vec<usize>, Vec<usize>), TranscriptionError> {
        self.map
            .knots
            .get(knot.0)
            .ok_or(TranscriptionError::OutOfRange {
                what: "knot".to_owned(),
                index: knot.0,
                count: self.map.knots.len(),
            })
    }

    fn set_bounds(
        &mut self,
        idx: &[usize],
        lower: &[f64],
        upper: &[f64],
        what: &str,
    ) -> Result<(), TranscriptionError> {
        check_len(lower.len(), idx.len(), what)?;
        check_bounds(lower, upper, what)?;
        for (i, &j) in idx.iter().enumerate() {
            self.x_lower[j] = lower[i];
            self.x_upper[j] = upper[i];
        }
        Ok(())
    }

    /// Replaces the state bounds at one knot (`lower = upper` fixes it; this
    /// is how a re-planning loop sets a new initial state).
    ///
    /// # Errors
    /// [`TranscriptionError`] for an unknown knot or invalid bounds.
    pub fn bound_state(
        &mut self,
        knot: KnotId,
        lower: &[f64],
        upper: &[f64],
    ) -> Result<(), TranscriptionError> {
        let idx = self.knot(knot)?.0.clone();
        self.set_bounds(
            &idx,
            lower,
            upper,
            &format!("state bounds at knot {}", knot.0),
        )
    }

    /// Fixes the state at one knot and moves the start point there.
    ///
    /// # Errors
    /// [`TranscriptionError`] for an unknown knot or non-finite values.
    pub fn fix_state(&mut self, knot: KnotId, state: &[f64]) -> Result<(), TranscriptionError> {
        if state.iter().any(|v| !v.is_finite()) {
            return Err(TranscriptionError::NonFinite {
                what: format!("state at knot {}", knot.0),
            });
        }
        self.bound_state(knot, state, state)?;
        let idx = self.knot(knot)?.0.clone();
        for (i, &j) in idx.iter().enumerate() {
            self.start.x[j] = state[i];
        }
        Ok(())
    }

    /// Replaces the input bounds at one knot.
    ///
    /// # Errors
    /// [`TranscriptionError`] for an unknown knot or invalid bounds.
    pub fn bound_input(
        &mut self,
        knot: KnotId,
        lower: &[f64],
        upper: &[f64],
    ) -> Result<(), TranscriptionError> {
        let idx = self.knot(knot)?.1.clone();
        self.set_bounds(
            &idx,
            lower,
            upper,
            &format!("input bounds at knot {}", knot.0),
        )
    }

    fn reset_timing_guess(&mut self) {
        for (p, phase) in self.schedule.phases.iter().enumerate() {
            self.start.x[self.map.dts[p]] = phase.dt.initial;
            let na = self.schedule.dims.na;
            for i in 0..na {
                let v = phase.attribute_initial.as_ref().map_or(0.0, |a| a[i]);
                self.start.x[self.map.attributes[p][i]] = v;
            }
        }
    }

    fn clamp_start(&mut self) {
        for ((x, &l), &u) in self
            .start
            .x
            .iter_mut()
            .zip(&self.x_lower)
            .zip(&self.x_upper)
        {
            *x = x.clamp(l, u);
        }
    }

    fn write_knot(&mut self, k: usize, x: &[f64], u: &[f64]) {
        let (xi, ui) = &self.map.knots[k];
        for (&j, &v) in xi.iter().zip(x) {
            self.start.x[j] = v;
        }
        for (&j, &v) in ui.iter().zip(u) {
            self.start.x[j] = v;
        }
    }

    /// Sets the primal start point (multipliers are cleared) and clamps it
    /// into the bounds.
    ///
    /// # Errors
    /// [`TranscriptionError`] for sizes that do not match the problem,
    /// non-finite values, or a shifted trajectory whose phases differ.
    pub fn set_initial_guess(
        &mut self,
        guess: &InitialGuess<'_>,
    ) -> Result<(), TranscriptionError> {
        let d = self.schedule.dims;
        let nk = self.layout.n_knots;
        let finite = |v: &[f64], what: &str| -> Result<(), TranscriptionError> {
            if v.iter().all(|x| x.is_finite()) {
                Ok(())
            } else {
                Err(TranscriptionError::NonFinite {
                    what: what.to_owned(),
                })
            }
        };
        match guess {
            InitialGuess::Interpolate { start, end, input } => {
                check_len(start.len(), d.nx, "guess start state")?;
                check_len(end.len(), d.nx, "guess end state")?;
                check_len(input.len(), d.nu, "guess input")?;
                finite(start, "guess start state")?;
                finite(end, "guess end state")?;
                finite(input, "guess input")?;
                self.reset_timing_guess();
                for k in 0..nk {
                    let s = if nk > 1 {
                        k as f64 / (nk - 1) as f64
                    } else {
                        0.0
                    };
                    let x: Vec<f64> = start
                        .iter()
                        .zip(end)
                        .map(|(a, b)| a + s * (b - a))
                        .collect();
                    self.write_knot(k, &x, input);
                }
            }
            InitialGuess::Knots { states, inputs } => {
                check_len(states.len(), nk, "guess states")?;
                check_len(inputs.len(), nk, "guess inputs")?;
                for k in 0..nk {
                    check_len(states[k].len(), d.nx, &format!("guess state at knot {k}"))?;
                    check_len(inputs[k].len(), d.nu, &format!("guess input at knot {k}"))?;
                    finite(&states[k], &format!("guess state at knot {k}"))?;
                    finite(&inputs[k], &format!("guess input at knot {k}"))?;
                }
                self.reset_timing_guess();
                for k in 0..nk {
                    self.write_knot(k, &states[k], &inputs[k]);
                }
            }
            InitialGuess::Shifted { previous, shift } => {
                if !shift.is_finite() {
                    return Err(TranscriptionError::NonFinite {
                        what: "guess shift".to_owned(),
                    });
                }
                check_len(
                    previous.phases.len(),
                    self.layout.n_phases(),
                    "phases of the shifted trajectory",
                )?;
                for (p, ph) in previous.phases.iter().enumerate() {
                    check_len(
                        ph.times.len(),
                        self.layout.phase_knots[p].len(),
                        &format!("knots of shifted phase {p}"),
                    )?;
                    check_len(
                        ph.attributes.len(),
                        d.na,
                        &format!("attributes of shifted phase {p}"),
                    )?;
                    self.start.x[self.map.dts[p]] = ph.dt;
                    for (i, &v) in ph.attributes.iter().enumerate() {
                        self.start.x[self.map.attributes[p][i]] = v;
                    }
                }
                for p in 0..self.layout.n_phases() {
                    let ph = &previous.phases[p];
                    for (j, &k) in self.layout.phase_knots[p].clone().iter().enumerate() {
                        let t = ph.times[j] + shift;
                        // Sample within the phase when `t` is still inside it, so that a
                        // jump is never smeared across the switch.
                        let (x, u) = if t <= ph.end() {
                            let (i, s) = ph.locate(t);
                            let i1 = (i + 1).min(ph.states.len() - 1);
                            let lerp = |a: &[f64], b: &[f64]| -> Vec<f64> {
                                a.iter().zip(b).map(|(x, y)| x + s * (y - x)).collect()
                            };
                            (
                                lerp(&ph.states[i], &ph.states[i1]),
                                lerp(&ph.inputs[i], &ph.inputs[i1]),
                            )
                        } else {
                            previous
                                .sample(t)
                                .unwrap_or_else(|| (ph.states[j].clone(), ph.inputs[j].clone()))
                        };
                        check_len(x.len(), d.nx, "shifted state")?;
                        check_len(u.len(), d.nu, "shifted input")?;
                        self.write_knot(k, &x, &u);
                    }
                }
            }
        }
        self.start.lambda = None;
        self.start.z_lower = None;
        self.start.z_upper = None;
        self.clamp_start();
        Ok(())
    }

    /// Starts the next solve from a previous solution, multipliers included
    /// (a primal-dual warm start).
    ///
    /// # Errors
    /// [`TranscriptionError::WrongLength`] when the solution does not belong
    /// to a problem of this size.
    pub fn warm_start(&mut self, solution: &Solution) -> Result<(), TranscriptionError> {
        check_len(solution.x.len(), self.n(), "warm-start x")?;
        check_len(solution.lambda.len(), self.m(), "warm-start multipliers")?;
        self.start.x.clone_from(&solution.x);
        self.clamp_start();
        self.start.lambda = Some(solution.lambda.clone());
        self.start.z_lower = (solution.z_lower.len() == self.n()).then(|| solution.z_lower.clone());
        self.start.z_upper = (solution.z_upper.len() == self.n()).then(|| solution.z_upper.clone());
        Ok(())
    }

    /// The current start point.
    pub fn start_point(&self) -> &Iterate {
        &self.start
    }

    /// Reads a point of the NLP as a trajectory (no solver statistics).
    ///
    /// # Errors
    /// [`TranscriptionError::WrongLength`] when `x` has the wrong size.
    pub fn trajectory(&self, x: &[f64]) -> Result<Trajectory, TranscriptionError> {
        check_len(x.len(), self.n(), "point")?;
        let mut phases = Vec::with_capacity(self.layout.n_phases());
        let mut t0 = 0.0;
        for (p, phase) in self.schedule.phases.iter().enumerate() {
            let dt = x[self.map.dts[p]];
            let ks = &self.layout.phase_knots[p];
            let times: Vec<f64> = (0..ks.len()).map(|j| t0 + j as f64 * dt).collect();
            t0 += phase.intervals as f64 * dt;
            let pick = |idx: &[usize]| -> Vec<f64> { idx.iter().map(|&j| x[j]).collect() };
            phases.push(PhaseTrajectory {
                mode: phase.mode.name(),
                dt,
                attributes: pick(&self.map.attributes[p]),
                times,
                states: ks.iter().map(|&k| pick(&self.map.knots[k].0)).collect(),
                inputs: ks.iter().map(|&k| pick(&self.map.knots[k].1)).collect(),
            });
        }
        Ok(Trajectory {
            scheme: self.scheme,
            phases,
            objective: None,
            status: None,
            iterations: 0,
            solve_time_s: 0.0,
            constraint_multipliers: Vec::new(),
        })
    }

    /// Reads a solver's result as a trajectory with its statistics.
    ///
    /// # Errors
    /// [`TranscriptionError::WrongLength`] when the solution does not belong
    /// to this problem.
    pub fn trajectory_from(&self, solution: &Solution) -> Result<Trajectory, TranscriptionError> {
        let mut traj = self.trajectory(&solution.x)?;
        traj.objective = Some(solution.objective);
        traj.status = Some(solution.status);
        traj.iterations = solution.iterations;
        traj.solve_time_s = solution.timings.total.as_secs_f64();
        traj.constraint_multipliers.clone_from(&solution.lambda);
        Ok(traj)
    }

    /// The state at `t` with the scheme's own interpolant (quadratic for
    /// trapezoidal, cubic Hermite for Hermite–Simpson, linear for Euler),
    /// evaluated with the phase's mode dynamics.
    pub fn state_at(&self, trajectory: &Trajectory, t: f64) -> Option<Vec<f64>> {
        let p = trajectory.phase_at(t)?;
        let ph = &trajectory.phases[p];
        let mode = &self.schedule.phases.get(p)?.mode;
        let (j, s) = ph.locate(t);
        let j1 = (j + 1).min(ph.states.len() - 1);
        let args = IntervalArgs {
            x0: &ph.states[j],
            u0: &ph.inputs[j],
            x1: &ph.states[j1],
            u1: &ph.inputs[j1],
            a: &ph.attributes,
            dt: ph.dt,
        };
        let mut out = vec![0.0; self.schedule.dims.nx];
        self.scheme.interpolate(mode, &args, s, &mut out);
        Some(out)
    }
}

impl<M: Mode> Nlp for TrajectoryProblem<M> {
    fn dims(&self) -> NlpDims {
        self.problem.dims()
    }

    fn structure_id(&self) -> Option<u64> {
        self.problem.structure_id()
    }

    fn objective_is_constant(&self) -> bool {
        self.problem.objective_is_constant()
    }

    fn outputs_checked_finite(&self) -> bool {
        self.problem.outputs_checked_finite()
    }

    fn bounds(&self, out: &mut NlpBounds) {
        self.problem.bounds(out);
        out.x_lower.clone_from(&self.x_lower);
        out.x_upper.clone_from(&self.x_upper);
    }

    fn initial_point(&self, out: &mut Iterate) {
        out.clone_from(&self.start);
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
