//! Records the catching MMTO into a [`Problem`] with exact derivatives.
//!
//! Knots: approach `n = 0..=nf` (pads only: the object's motion before
//! contact is the predictor's and does not depend on the arms), contact
//! `j = 0..=nc` (object and pads; `j = 0` is first contact, at `t_c`).

use super::config::PlannerConfig;
use super::kinematics::{
    add, angular_acceleration, cross, dot, euler_rates, euler_rotation, mat_mul, mat_t_vec,
    mat_vec, scale, sub, CdDsStep, M3, V3,
};
use super::layout::{param, Layout};
use super::PlannerVariant;
use hybrid_to::model::{
    Bounds, ExprGraph, ModelError, Problem, ProblemBuilder, Scalar, Sx, TermId, VarBlock,
};

/// What acts on the object during contact besides gravity and the pads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum ContactEnvironment {
    /// Free flight with quadratic drag `−K |v| v` (kg/m).
    Free { drag: f64 },
    /// Inextensible tether from `anchor` (world) to `attachment` (body).
    Tether {
        anchor: [f64; 3],
        length: f64,
        attachment: [f64; 3],
    },
}

/// Everything that fixes the NLP's structure and constants (a change means
/// a rebuild; everything else is a parameter).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Structure {
    pub variant: PlannerVariant,
    pub environment: ContactEnvironment,
    pub mass: f64,
    pub gravity: [f64; 3],
    pub inertia: [[f64; 3]; 3],
    pub inverse_inertia: [[f64; 3]; 3],
}

type S<'g> = Sx<'g>;

/// `Ḟ_N` is stored divided by this (N/s), to keep the variables' magnitudes
/// comparable.
pub(crate) const RATE_SCALE: f64 = 100.0;

fn c(v: f64) -> Sx<'static> {
    Sx::constant(v)
}

/// Every knot quantity as a function of `x`, over any scalar: recorded
/// symbolically for the NLP and evaluated in `f64` for outputs.
pub(crate) struct Symbols<'l, T> {
    pub x: Vec<T>,
    pub layout: &'l Layout,
}

impl<T: Scalar> Symbols<'_, T> {
    fn k(v: f64) -> T {
        T::from_f64(v)
    }
    pub fn at(&self, i: usize) -> T {
        self.x.get(i).copied().unwrap_or(Self::k(0.0))
    }
    pub fn v3(&self, i: usize) -> V3<T> {
        [self.at(i), self.at(i + 1), self.at(i + 2)]
    }
    pub fn par(&self, i: usize) -> T {
        self.at(self.layout.params + i)
    }
    pub fn par3(&self, i: usize) -> V3<T> {
        self.v3(self.layout.params + i)
    }
    pub fn arm3(&self, k: usize, i: usize) -> V3<T> {
        self.v3(self.layout.arm(k) + i)
    }
    pub fn rot_c(&self) -> M3<T> {
        std::array::from_fn(|i| std::array::from_fn(|j| self.par(param::ROT + 3 * i + j)))
    }
    /// Object state `(p, Θ, v, ω)` at contact knot `j`.
    pub fn state(&self, j: usize) -> [T; 12] {
        let l = self.layout;
        let z = Self::k(0.0);
        if j == 0 {
            let p = self.par3(param::POS);
            let v = self.par3(param::VEL);
            let w = self.par3(param::OMEGA);
            [
                p[0], p[1], p[2], z, z, z, v[0], v[1], v[2], w[0], w[1], w[2],
            ]
        } else if j == l.nc {
            let v = self.par3(param::FINAL_VEL);
            std::array::from_fn(|i| match i {
                0..6 => self.at(l.final_pose + i),
                6..9 => v[i - 6],
                _ => self.at(l.final_pose + i - 3),
            })
        } else {
            let at = l.state.get(j - 1).copied().unwrap_or(usize::MAX);
            std::array::from_fn(|i| self.at(at.wrapping_add(i)))
        }
    }
    pub fn rotation(&self, s: &[T; 12]) -> M3<T> {
        mat_mul(&self.rot_c(), &euler_rotation([s[3], s[4], s[5]]))
    }
    /// Body-frame force of arm `k` at contact knot `j` and its normal part.
    pub fn body_force(&self, k: usize, j: usize) -> Option<(V3<T>, T)> {
        let at = self.layout.force[k].get(j).copied().flatten()?;
        let (fnorm, f1, f2) = (self.at(at), self.at(at + 1), self.at(at + 2));
        let nu = self.arm3(k, param::NU);
        let t1 = self.arm3(k, param::T1);
        let t2 = self.arm3(k, param::T2);
        let f = add(&add(&scale(&nu, fnorm), &scale(&t1, f1)), &scale(&t2, f2));
        Some((f, fnorm))
    }
    pub fn normal_force(&self, k: usize, j: usize) -> T {
        self.body_force(k, j).map_or(Self::k(0.0), |(_, f)| f)
    }
    pub fn rate(&self, k: usize, j: usize) -> T {
        self.layout.rate[k]
            .get(j)
            .copied()
            .flatten()
            .map_or(Self::k(0.0), |i| self.at(i) * RATE_SCALE)
    }
    pub fn tension(&self, j: usize) -> T {
        match self.layout.tension.get(j).copied().flatten() {
            Some(i) => self.at(i),
            None => self.par(param::TENSION),
        }
    }
    /// Time step of contact interval `j`.
    pub fn dt(&self, j: usize) -> T {
        let phase = self.layout.phase_of(j);
        self.layout
            .dt
            .get(phase)
            .map_or(Self::k(0.0), |&i| self.at(i))
    }
    /// Pad centre of arm `k` and its velocity at contact knot `j` (it moves
    /// with the object's material point `r − ρν`).
    pub fn pad(&self, k: usize, j: usize) -> (V3<T>, V3<T>) {
        let s = self.state(j);
        let r = self.rotation(&s);
        let rp = self.arm3(k, param::RPAD);
        let p = [s[0], s[1], s[2]];
        let v = [s[6], s[7], s[8]];
        let w = [s[9], s[10], s[11]];
        (
            add(&p, &mat_vec(&r, &rp)),
            add(&v, &mat_vec(&r, &cross(&w, &rp))),
        )
    }
    /// Pad position and velocity of arm `k` at approach knot `n` (`nf`:
    /// the contact point and the pre-impact velocity).
    pub fn pad_free(&self, k: usize, n: usize) -> (V3<T>, V3<T>) {
        let l = self.layout;
        let x = if n == 0 {
            self.arm3(k, param::XE0)
        } else if n == l.nf {
            self.pad(k, 0).0
        } else {
            self.v3(l.pad_x[k].get(n - 1).copied().unwrap_or(usize::MAX))
        };
        let v = if n == 0 {
            self.arm3(k, param::VE0)
        } else {
            self.v3(l.pad_v[k].get(n - 1).copied().unwrap_or(usize::MAX))
        };
        (x, v)
    }
    /// Pre-impact relative velocity of pad `k` and its contact point at
    /// first contact, split into normal speed (positive: approaching) and
    /// tangential part.
    pub fn impact_velocity(&self, k: usize) -> (T, V3<T>) {
        let (_, v_minus) = self.pad_free(k, self.layout.nf);
        let (_, v_point) = self.pad(k, 0);
        let rel = sub(&v_minus, &v_point);
        let normal = mat_vec(&self.rot_c(), &self.arm3(k, param::NU));
        let vn = dot(&normal, &rel);
        (vn, sub(&rel, &scale(&normal, vn)))
    }
}

/// Right-hand side `ṡ` at contact knot `j`.
pub(crate) fn rhs<T: Scalar>(
    sym: &Symbols<'_, T>,
    st: &Structure,
    config: &PlannerConfig,
    j: usize,
) -> [T; 12] {
    let k = |v: f64| T::from_f64(v);
    let s = sym.state(j);
    let r = sym.rotation(&s);
    let v: V3<T> = [s[6], s[7], s[8]];
    let w: V3<T> = [s[9], s[10], s[11]];
    let mut force_world = [k(0.0); 3];
    let mut torque_body = [k(0.0); 3];
    for arm in 0..2 {
        if let Some((fb, _)) = sym.body_force(arm, j) {
            force_world = add(&force_world, &mat_vec(&r, &fb));
            torque_body = add(&torque_body, &cross(&sym.arm3(arm, param::R), &fb));
        }
    }
    match st.environment {
        ContactEnvironment::Free { drag } => {
            if drag > 0.0 {
                let eps = config.speed_smoothing;
                let speed = (dot(&v, &v) + eps * eps).sqrt();
                force_world = sub(&force_world, &scale(&v, speed * drag));
            }
        }
        ContactEnvironment::Tether {
            anchor,
            length,
            attachment,
        } => {
            let att = attachment.map(k);
            let rho = mat_vec(&r, &att);
            let a = add(&[s[0], s[1], s[2]], &rho);
            let dir = scale(&sub(&a, &anchor.map(k)), k(1.0 / length));
            let ft = scale(&dir, -sym.tension(j));
            force_world = add(&force_world, &ft);
            let ft_body = mat_t_vec(&r, &ft);
            torque_body = add(&torque_body, &cross(&att, &ft_body));
        }
    }
    let rates = euler_rates(&[s[3], s[4], s[5]], &w);
    let acc: V3<T> = std::array::from_fn(|i| force_world[i] / st.mass + st.gravity[i]);
    let alpha = angular_acceleration(&st.inertia, &st.inverse_inertia, &w, &torque_body);
    [
        v[0], v[1], v[2], rates[0], rates[1], rates[2], acc[0], acc[1], acc[2], alpha[0], alpha[1],
        alpha[2],
    ]
}

struct Rows<'b, 'g> {
    b: &'b mut ProblemBuilder<'g>,
    terms: Vec<(String, TermId)>,
}

impl<'g> Rows<'_, 'g> {
    fn add(&mut self, name: &str, rows: &[S<'g>], bounds: Bounds) -> Result<(), ModelError> {
        let id = self.b.add_constraint_expr(name, rows, bounds)?;
        self.terms.push((name.to_owned(), id));
        Ok(())
    }
    fn eq(&mut self, name: &str, rows: &[S<'g>]) -> Result<(), ModelError> {
        self.add(name, rows, Bounds::zero(rows.len()))
    }
    fn geq0(&mut self, name: &str, rows: &[S<'g>]) -> Result<(), ModelError> {
        self.add(name, rows, Bounds::uniform(rows.len(), 0.0, f64::INFINITY))
    }
    fn leq0(&mut self, name: &str, rows: &[S<'g>]) -> Result<(), ModelError> {
        let b = Bounds::uniform(rows.len(), f64::NEG_INFINITY, 0.0);
        self.add(name, rows, b)
    }
}

/// The compiled NLP and, per constraint term, its name and rows (for
/// diagnosing which constraint a failed solve could not meet).
pub(crate) struct Built {
    pub problem: Problem,
    pub constraint_terms: Vec<(String, std::ops::Range<usize>)>,
}

pub(crate) fn norm2<T: Scalar>(v: &V3<T>) -> T {
    dot(v, v)
}

/// Builds the NLP; `init` is the start stored in the model.
pub(crate) fn build(
    config: &PlannerConfig,
    st: &Structure,
    layout: &Layout,
    init: &[f64],
) -> Result<Built, ModelError> {
    let graph = ExprGraph::new();
    let mut builder = ProblemBuilder::new(&graph);
    let mut vars = Vec::with_capacity(layout.n);
    for (name, at, len) in &layout.blocks {
        let range = *at..*at + *len;
        let lo = layout
            .lower
            .get(range.clone())
            .map_or_else(Vec::new, <[f64]>::to_vec);
        let hi = layout
            .upper
            .get(range.clone())
            .map_or_else(Vec::new, <[f64]>::to_vec);
        let x0 = init
            .get(range)
            .map_or_else(|| vec![0.0; *len], <[f64]>::to_vec);
        let id = builder.add_block(
            VarBlock::new(name.clone(), *len)
                .with_bounds(lo, hi)
                .with_initial(x0),
        )?;
        vars.extend(builder.block_vars(id)?);
    }
    let x = builder.sx_vars(&vars)?;
    let sym = Symbols { x, layout };
    let mut rows = Rows {
        b: &mut builder,
        terms: Vec::new(),
    };
    add_constraints(&mut rows, &sym, st, config)?;
    let terms = rows.terms;
    add_cost(&mut builder, &sym, st, config)?;
    let problem = builder.build()?;
    let constraint_terms = terms
        .into_iter()
        .filter_map(|(name, id)| problem.term_rows(id).map(|r| (name, r)))
        .collect();
    Ok(Built {
        problem,
        constraint_terms,
    })
}

/// Exponent `p` of the rounded box the pads keep out of, `‖b/h‖_p ≥ 1`: smooth, exact
/// at the face centres, and rounding the edges and corners of the box grown by the
/// pad radius `ρ` so that a pad may overlap an edge or a corner of the paper's box
/// (with ρ = 4 cm) by at most 0.47 ρ. The norm form (not `Σ (b/h)^p`) keeps
/// the row well scaled far from the object.
const CLEARANCE_EXPONENT: i32 = 10;

/// `‖b/h‖_p − 1 + offset` for pad centre `x` at approach knot `n`, with `b` the
/// centre in the object's predicted body frame and `h` the half-extents grown by
/// the pad radius: non-negative when the pad is clear of the object.
pub(crate) fn clearance<T: Scalar>(sym: &Symbols<'_, T>, x: &V3<T>, n: usize) -> T {
    let at = sym.layout.obstacle(n);
    let centre = sym.v3(at);
    let rot: M3<T> = std::array::from_fn(|i| std::array::from_fn(|j| sym.at(at + 3 + 3 * i + j)));
    let b = mat_t_vec(&rot, &sub(x, &centre));
    let h = sym.par3(param::HALF_EXTENTS);
    let p = CLEARANCE_EXPONENT;
    let sum = (b[0] / h[0]).powi(p) + (b[1] / h[1]).powi(p) + (b[2] / h[2]).powi(p);
    sum.powf(1.0 / f64::from(p)) - T::from_f64(1.0) + sym.at(at + 12)
}

fn add_constraints<'g>(
    rows: &mut Rows<'_, 'g>,
    sym: &Symbols<'_, S<'g>>,
    st: &Structure,
    config: &PlannerConfig,
) -> Result<(), ModelError> {
    let l = sym.layout;
    let aware = l.variant == PlannerVariant::Aware;
    let centres = config.workspace_centres();
    let rw2 = config.workspace_radius * config.workspace_radius;
    // Object dynamics (trapezoidal) over the contact intervals.
    for j in 0..l.nc {
        let (a, b) = (rhs(sym, st, config, j), rhs(sym, st, config, j + 1));
        let (s0, s1) = (sym.state(j), sym.state(j + 1));
        let h = sym.dt(j) * 0.5;
        let r: Vec<S<'g>> = (0..12).map(|i| s1[i] - s0[i] - h * (a[i] + b[i])).collect();
        rows.eq(&format!("dynamics j={j}"), &r)?;
    }
    // Tether length at the contact knots after the first.
    if let ContactEnvironment::Tether {
        anchor,
        length,
        attachment,
    } = st.environment
    {
        for j in 1..=l.nc {
            let s = sym.state(j);
            let r = sym.rotation(&s);
            let a = add(&[s[0], s[1], s[2]], &mat_vec(&r, &attachment.map(c)));
            let d = sub(&a, &anchor.map(c));
            rows.eq(&format!("tether j={j}"), &[norm2(&d) - length * length])?;
        }
    }
    let dtf = sym.par(param::DT_FREE);
    let scales = config.approach_step_scales();
    for (k, centre) in centres.iter().enumerate() {
        let centre = [centre.x, centre.y, centre.z].map(c);
        // Pad approach: trapezoidal positions; the last knot is the contact point.
        for n in 0..l.nf {
            let (x0, v0) = sym.pad_free(k, n);
            let (x1, v1) = sym.pad_free(k, n + 1);
            let h = dtf * scales.get(n).copied().unwrap_or(1.0);
            let r: Vec<S<'g>> = (0..3)
                .map(|i| x1[i] - x0[i] - h * 0.5 * (v0[i] + v1[i]))
                .collect();
            rows.eq(&format!("pad{k} approach n={n}"), &r)?;
        }
        for n in 1..l.nf {
            let x = sym.pad_free(k, n).0;
            // Outside the (predicted) contact face's plane before contact, closing
            // on it no faster than the landing allows (the cap is open far away):
            // a pad that meets the face early, at gap `e`, then touches at most at
            // `√(2 a e + m²)`.
            let plane = l.plane(k, n);
            let point = sym.v3(plane);
            let normal = sym.v3(plane + 3);
            let closing = dot(&normal, &sub(&sym.pad_free(k, n).1, &sym.v3(plane + 6)));
            let (cap_slope, cap_offset) = (sym.at(plane + 9), sym.at(plane + 10));
            let gap = -dot(&normal, &sub(&x, &point));
            rows.geq0(&format!("pad{k} outside n={n}"), &[gap])?;
            if let Some(&slack) = l.landing_slack[k].get(n - 1) {
                // Only closing is capped (`max(v, 0)²`, C¹): a face sweeping toward the
                // pad may be met by a pad moving back.
                let closing_sq = closing * (closing + closing.abs()) * 0.5;
                let room = cap_slope * gap + cap_offset + sym.at(slack) - closing_sq;
                rows.geq0(&format!("pad{k} landing n={n}"), &[room])?;
            }
            let d = sub(&x, &centre);
            rows.leq0(&format!("pad{k} workspace n={n}"), &[norm2(&d) - rw2])?;
            rows.geq0(&format!("pad{k} clear n={n}"), &[clearance(sym, &x, n)])?;
        }
        for j in 1..=l.nc {
            let d = sub(&sym.pad(k, j).0, &centre);
            rows.leq0(&format!("pad{k} workspace j={j}"), &[norm2(&d) - rw2])?;
        }
        // Friction: the pyramid |f₁|, |f₂| ≤ (μ/√2) F_N inscribed in the cone
        // (linear, so no degenerate apex at F = 0; F_N ≥ 0 is a bound).
        let mu = config.friction / std::f64::consts::SQRT_2;
        for j in 0..=l.nc {
            if let Some(at) = l.force[k].get(j).copied().flatten() {
                let (fnorm, f1, f2) = (sym.at(at), sym.at(at + 1), sym.at(at + 2));
                let cap = fnorm * mu;
                rows.geq0(
                    &format!("friction{k} j={j}"),
                    &[cap - f1, cap + f1, cap - f2, cap + f2],
                )?;
            }
        }
        if !aware {
            continue;
        }
        let alpha = |mode: usize| l.alpha[k][mode].map_or(c(0.0), |i| sym.at(i));
        let target = |mode: usize| l.target[k][mode].map_or(c(0.0), |i| sym.at(i));
        // Exact cd-DS steps of the normal force from (0, 0) at first contact.
        for j in 0..l.nc {
            let mode = l.phase_of(j);
            let step = CdDsStep {
                force: sym.normal_force(k, j),
                rate: sym.rate(k, j),
                alpha: alpha(mode),
                target: target(mode),
                dt: sym.dt(j),
            };
            let (f, fd) = step.advance();
            let r = [sym.normal_force(k, j + 1) - f, sym.rate(k, j + 1) - fd];
            rows.eq(&format!("cd-DS{k} j={j}"), &r)?;
        }
        // Each mode's force settles within ±tol of its target F̄.
        let tol = config.settle_tolerance;
        for (mode, knot) in [(0, l.ns), (1, l.nc)] {
            let f = sym.normal_force(k, knot);
            let t = target(mode);
            rows.geq0(
                &format!("settle{k} mode={mode}"),
                &[f - t * (1.0 - tol), t * (1.0 + tol) - f],
            )?;
        }
        // Soft before stiff: K_soft ≤ K_stiff.
        rows.geq0(&format!("soft<=stiff{k}"), &[alpha(1) - alpha(0)])?;
    }
    Ok(())
}

fn add_cost<'g>(
    builder: &mut ProblemBuilder<'g>,
    sym: &Symbols<'_, S<'g>>,
    st: &Structure,
    config: &PlannerConfig,
) -> Result<(), ModelError> {
    let _ = st;
    let l = sym.layout;
    let aware = l.variant == PlannerVariant::Aware;
    let (wv, wf, wa) = (config.w_velocity, config.w_force, config.w_acceleration);
    let dtf = sym.par(param::DT_FREE);
    let scales = config.approach_step_scales();
    // Approach: speed² integral and acceleration regulariser.
    for n in 0..l.nf {
        let mut j = c(0.0);
        let h = dtf * scales.get(n).copied().unwrap_or(1.0);
        for k in 0..2 {
            let (_, v0) = sym.pad_free(k, n);
            let (_, v1) = sym.pad_free(k, n + 1);
            j += h * 0.5 * wv * (norm2(&v0) + norm2(&v1));
            j += norm2(&sub(&v1, &v0)) * wa / h;
        }
        builder.add_cost_expr(&format!("approach n={n}"), j)?;
    }
    // Contact: pad speed² and force² integrals, acceleration regulariser.
    let running = |j: usize| {
        let mut e = c(0.0);
        for k in 0..2 {
            e += norm2(&sym.pad(k, j).1) * wv;
            if let Some((f, _)) = sym.body_force(k, j) {
                e += norm2(&f) * wf;
            }
        }
        e
    };
    for j in 0..l.nc {
        let dt = sym.dt(j);
        let mut e = dt * 0.5 * (running(j) + running(j + 1));
        for k in 0..2 {
            e += norm2(&sub(&sym.pad(k, j + 1).1, &sym.pad(k, j).1)) * wa / dt;
        }
        builder.add_cost_expr(&format!("contact j={j}"), e)?;
    }
    // Residual spin at the end (point contacts cannot stop every axis).
    let last = sym.state(l.nc);
    let spin = norm2(&[last[9], last[10], last[11]]) * config.w_final_spin;
    builder.add_cost_expr("final spin", spin)?;
    if !aware {
        return Ok(());
    }
    // The landing cap's slack (an exact penalty: zero wherever the cap can hold).
    for slacks in &l.landing_slack {
        for (n, &at) in slacks.iter().enumerate() {
            builder.add_cost_expr(
                &format!("landing n={}", n + 1),
                sym.at(at) * config.w_landing,
            )?;
        }
    }
    // Stiffness² integral per mode.
    let counts = [l.ns, l.nc - l.ns];
    let weights = [config.w_stiffness_soft, config.w_stiffness_stiff];
    for k in 0..2 {
        for mode in 0..2 {
            if let (Some(a), Some(&d)) = (l.alpha[k][mode], l.dt.get(mode)) {
                let stiffness = sym.at(a).square() * config.desired_mass;
                let e = sym.at(d) * counts[mode] as f64 * stiffness.square() * weights[mode];
                builder.add_cost_expr(&format!("stiffness{k} mode={mode}"), e)?;
            }
        }
    }
    // The impact: relative velocity of pad and contact point at first contact.
    let wn = config.impact_weight().unwrap_or(0.0);
    let wt = wn * config.tangential_impact_fraction;
    for k in 0..2 {
        let (vn, tangential) = sym.impact_velocity(k);
        let e = vn.square() * wn + norm2(&tangential) * wt;
        builder.add_cost_expr(&format!("impact{k}"), e)?;
    }
    Ok(())
}
