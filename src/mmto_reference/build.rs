//! Records the reference NLP (constraints C1–C10 and the cost of §3.4–§3.5)
//! into a [`Problem`] with exact derivatives.

use super::kinematics::{contact_normal, contact_point, contact_torque, dot, rotation, CdDsStep};
use super::layout::Layout;
use super::params::{
    body, dt_bounds, ALPHA_BOUNDS, EE_START, FIRST_CONTACT, MU, M_D, N_INTERVALS, R_W, SETTLE,
    SOFT_END, WORKSPACE_CENTRES, W_A, W_F, W_K, W_V,
};
use super::Variant;
use hybrid_to::model::Scalar;
use hybrid_to::model::{Bounds, ExprGraph, ModelError, Problem, ProblemBuilder, Sx, VarBlock};

type V3<'g> = [Sx<'g>; 3];

/// Symbols of every knot quantity, with the substituted constants
/// (`s_0`-independent parameters, `v_12 = ω_12 = 0`, zero forces) folded in.
struct Symbols<'g> {
    variant: Variant,
    dt: Vec<Sx<'g>>,
    s: Vec<[Sx<'g>; 12]>,
    xe: [Vec<V3<'g>>; 2],
    ve: [Vec<V3<'g>>; 2],
    force: [Vec<V3<'g>>; 2],
    rate: [Vec<Sx<'g>>; 2],
    alpha: [Vec<Sx<'g>>; 2],
    /// `[arm][0 = soft, 1 = stiff]`.
    target: [[Sx<'g>; 2]; 2],
}

fn c(v: f64) -> Sx<'static> {
    Sx::constant(v)
}

impl<'g> Symbols<'g> {
    fn new(variant: Variant, layout: &Layout, x: &[Sx<'g>]) -> Self {
        let at = |name: &str, i: usize| x[layout.offset(name) + i];
        let v3 = |name: &str| -> V3<'g> { std::array::from_fn(|i| at(name, i)) };
        let zero = c(0.0);
        let dt = (0..N_INTERVALS)
            .map(|n| at(&format!("dT_{n}"), 0))
            .collect();
        let s = (0..=N_INTERVALS)
            .map(|n| -> [Sx<'g>; 12] {
                if n == N_INTERVALS {
                    std::array::from_fn(|i| {
                        if i < 6 {
                            at(&format!("pose_{n}"), i)
                        } else {
                            zero
                        }
                    })
                } else {
                    std::array::from_fn(|i| at(&format!("s_{n}"), i))
                }
            })
            .collect();
        let per_arm = |f: &dyn Fn(usize) -> Vec<V3<'g>>| [f(0), f(1)];
        let xe = per_arm(&|k| {
            (0..=N_INTERVALS)
                .map(|n| {
                    if n == 0 {
                        EE_START[k].map(c)
                    } else {
                        v3(&format!("xe{k}_{n}"))
                    }
                })
                .collect()
        });
        let ve = per_arm(&|k| {
            (0..=N_INTERVALS)
                .map(|n| {
                    if n == 0 {
                        [zero; 3]
                    } else {
                        v3(&format!("ve{k}_{n}"))
                    }
                })
                .collect()
        });
        let first = variant.first_force_knot();
        let force = per_arm(&|k| {
            (0..=N_INTERVALS)
                .map(|n| {
                    if n >= first {
                        v3(&format!("F{k}_{n}"))
                    } else {
                        [zero; 3]
                    }
                })
                .collect()
        });
        let aware = variant == Variant::Aware;
        let scalar_arm = |f: &dyn Fn(usize, usize) -> Sx<'g>| -> [Vec<Sx<'g>>; 2] {
            [0, 1].map(|k| (0..=N_INTERVALS).map(|n| f(k, n)).collect())
        };
        let rate = scalar_arm(&|k, n| {
            if aware && n >= first {
                at(&format!("Fd{k}_{n}"), 0)
            } else {
                zero
            }
        });
        let alpha = scalar_arm(&|k, n| {
            if aware && (FIRST_CONTACT..N_INTERVALS).contains(&n) {
                at(&format!("alpha{k}_{n}"), 0)
            } else {
                zero
            }
        });
        let target = [0, 1].map(|k| {
            if aware {
                [
                    at(&format!("Fbar{k}_soft"), 0),
                    at(&format!("Fbar{k}_stiff"), 0),
                ]
            } else {
                [zero; 2]
            }
        });
        Self {
            variant,
            dt,
            s,
            xe,
            ve,
            force,
            rate,
            alpha,
            target,
        }
    }

    fn rot(&self, n: usize) -> [[Sx<'g>; 3]; 3] {
        let s = &self.s[n];
        rotation([s[3], s[4], s[5]])
    }

    fn position(&self, n: usize) -> V3<'g> {
        let s = &self.s[n];
        [s[0], s[1], s[2]]
    }

    fn normal_force(&self, k: usize, n: usize) -> Sx<'g> {
        dot(contact_normal(&self.rot(n), k), self.force[k][n])
    }

    /// `f_free(s_n)` or `f_con(s_n, F_0n, F_1n)`.
    fn rhs(&self, n: usize, with_contact: bool) -> [Sx<'g>; 12] {
        let zero = c(0.0);
        let mut out = [zero; 12];
        let (f, tau) = if with_contact {
            let forces = [self.force[0][n], self.force[1][n]];
            let total = std::array::from_fn(|i| forces[0][i] + forces[1][i]);
            (total, contact_torque(&self.rot(n), forces))
        } else {
            ([zero; 3], [zero; 3])
        };
        body().rhs(&self.s[n], f, tau, &mut out);
        out
    }

    /// `ℓ_n = Σ_k (w_v ‖ẋᵉ‖² + w_F ‖F‖²)`.
    fn running_cost(&self, n: usize) -> Sx<'g> {
        let mut l = c(0.0);
        for k in 0..2 {
            for i in 0..3 {
                l += self.ve[k][n][i].square() * W_V + self.force[k][n][i].square() * W_F;
            }
        }
        l
    }
}

/// Shorthands for adding rows with a name.
struct Rows<'b, 'g> {
    builder: &'b mut ProblemBuilder<'g>,
}

impl<'g> Rows<'_, 'g> {
    fn eq(&mut self, name: &str, rows: &[Sx<'g>]) -> Result<(), ModelError> {
        self.builder
            .add_constraint_expr(name, rows, Bounds::zero(rows.len()))
            .map(|_| ())
    }
    fn geq0(&mut self, name: &str, rows: &[Sx<'g>]) -> Result<(), ModelError> {
        let b = Bounds::uniform(rows.len(), 0.0, f64::INFINITY);
        self.builder.add_constraint_expr(name, rows, b).map(|_| ())
    }
    fn leq0(&mut self, name: &str, rows: &[Sx<'g>]) -> Result<(), ModelError> {
        let b = Bounds::uniform(rows.len(), f64::NEG_INFINITY, 0.0);
        self.builder.add_constraint_expr(name, rows, b).map(|_| ())
    }
}

fn group_bounds(name: &str, len: usize, s0: &[f64; 12]) -> (Vec<f64>, Vec<f64>) {
    let free = (vec![f64::NEG_INFINITY; len], vec![f64::INFINITY; len]);
    if name == "s_0" {
        return (s0.to_vec(), s0.to_vec());
    }
    if let Some(n) = name
        .strip_prefix("dT_")
        .and_then(|n| n.parse::<usize>().ok())
    {
        let (lo, hi) = dt_bounds(n);
        return (vec![lo], vec![hi]);
    }
    if name.starts_with("alpha") {
        return (vec![ALPHA_BOUNDS.0], vec![ALPHA_BOUNDS.1]);
    }
    if name.starts_with("Fbar") {
        return (vec![0.0], vec![f64::INFINITY]);
    }
    free
}

/// Builds the NLP of `variant` with `s_0` fixed (by bounds) at `s0` and the
/// start `x_init`.
pub(crate) fn build_problem(
    variant: Variant,
    layout: &Layout,
    s0: &[f64; 12],
    x_init: &[f64],
) -> Result<Problem, ModelError> {
    let graph = ExprGraph::new();
    let mut builder = ProblemBuilder::new(&graph);
    let mut vars = Vec::with_capacity(layout.n());
    for g in layout.groups() {
        let (lo, hi) = group_bounds(&g.name, g.len, s0);
        let init = x_init
            .get(g.offset..g.offset + g.len)
            .map_or_else(|| vec![0.0; g.len], <[f64]>::to_vec);
        let id = builder.add_block(
            VarBlock::new(g.name.clone(), g.len)
                .with_bounds(lo, hi)
                .with_initial(init),
        )?;
        vars.extend(builder.block_vars(id)?);
    }
    let x = builder.sx_vars(&vars)?;
    let sym = Symbols::new(variant, layout, &x);
    add_constraints(
        &mut Rows {
            builder: &mut builder,
        },
        &sym,
    )?;
    add_cost(&mut builder, &sym)?;
    builder.build()
}

fn add_constraints<'g>(rows: &mut Rows<'_, 'g>, sym: &Symbols<'g>) -> Result<(), ModelError> {
    let aware = sym.variant == Variant::Aware;
    // C1: constant durations inside a phase.
    for n in 0..N_INTERVALS - 1 {
        if sym.variant.same_phase(n) {
            rows.eq(&format!("C1 dT n={n}"), &[sym.dt[n + 1] - sym.dt[n]])?;
        }
    }
    // C2 / C2': trapezoidal rigid-body dynamics.
    for n in 0..N_INTERVALS {
        let contact = n >= FIRST_CONTACT;
        let (a, b) = (sym.rhs(n, contact), sym.rhs(n + 1, contact));
        let h = sym.dt[n] * 0.5;
        let r: Vec<Sx<'g>> = (0..12)
            .map(|i| sym.s[n + 1][i] - sym.s[n][i] - h * (a[i] + b[i]))
            .collect();
        rows.eq(&format!("C2 dynamics n={n}"), &r)?;
    }
    for (k, centre) in WORKSPACE_CENTRES.iter().enumerate() {
        // C3 / C3': end-effector kinematics with the velocity jump on interval 3.
        for n in 0..N_INTERVALS {
            let (x0, x1) = (sym.xe[k][n], sym.xe[k][n + 1]);
            let (v0, v1) = (sym.ve[k][n], sym.ve[k][n + 1]);
            let dt = sym.dt[n];
            let r: Vec<Sx<'g>> = (0..3)
                .map(|i| {
                    if n == FIRST_CONTACT - 1 {
                        x1[i] - x0[i] - dt * v0[i]
                    } else {
                        x1[i] - x0[i] - dt * 0.5 * (v0[i] + v1[i])
                    }
                })
                .collect();
            rows.eq(&format!("C3 ee{k} n={n}"), &r)?;
        }
        for n in 1..=N_INTERVALS {
            let r = sym.rot(n);
            let cp = contact_point(sym.position(n), &r, k);
            let d: V3<'g> = std::array::from_fn(|i| sym.xe[k][n][i] - cp[i]);
            if n >= FIRST_CONTACT {
                // C4: coupling in contact.
                rows.eq(&format!("C4 coupling{k} n={n}"), &d)?;
            } else {
                // C5: outside the contact face's plane before contact.
                let side = -dot(contact_normal(&r, k), d);
                rows.geq0(&format!("C5 side{k} n={n}"), &[side])?;
            }
            // C6: workspace sphere.
            let mut dist = c(-R_W * R_W);
            for (i, wi) in centre.iter().enumerate() {
                dist += (sym.xe[k][n][i] - *wi).square();
            }
            rows.leq0(&format!("C6 workspace{k} n={n}"), &[dist])?;
        }
        // C7: friction cone.
        for n in sym.variant.first_force_knot()..=N_INTERVALS {
            let fnorm = sym.normal_force(k, n);
            let f = sym.force[k][n];
            let cone = dot(f, f) - fnorm.square() * (1.0 + MU * MU);
            rows.geq0(&format!("C7 normal{k} n={n}"), &[fnorm])?;
            rows.leq0(&format!("C7 cone{k} n={n}"), &[cone])?;
        }
        if !aware {
            continue;
        }
        // C8: exact cd-DS step of the normal force.
        for n in FIRST_CONTACT..N_INTERVALS {
            let mode = usize::from(n >= SOFT_END);
            let step = CdDsStep {
                force: sym.normal_force(k, n),
                rate: sym.rate[k][n],
                alpha: sym.alpha[k][n],
                target: sym.target[k][mode],
                dt: sym.dt[n],
            };
            let (phi_f, phi_rate) = step.advance();
            let r = [
                sym.normal_force(k, n + 1) - phi_f,
                sym.rate[k][n + 1] - phi_rate,
            ];
            rows.eq(&format!("C8 cd-DS{k} n={n}"), &r)?;
        }
        // C9: constant α inside a control mode.
        for n in FIRST_CONTACT..N_INTERVALS - 1 {
            if n + 1 != SOFT_END {
                let r = [sym.alpha[k][n + 1] - sym.alpha[k][n]];
                rows.eq(&format!("C9 alpha{k} n={n}"), &r)?;
            }
        }
        // C10: the force at the end of each mode settles within ±5 % of F̄.
        for (mode, knot) in [(0, SOFT_END), (1, N_INTERVALS)] {
            let fnorm = sym.normal_force(k, knot);
            let target = sym.target[k][mode];
            let r = [
                fnorm - target * (1.0 - SETTLE),
                target * (1.0 + SETTLE) - fnorm,
            ];
            rows.geq0(&format!("C10 settle{k} mode={mode}"), &r)?;
        }
    }
    Ok(())
}

fn add_cost<'g>(builder: &mut ProblemBuilder<'g>, sym: &Symbols<'g>) -> Result<(), ModelError> {
    for n in 0..N_INTERVALS {
        let dt = sym.dt[n];
        let mut j = dt * 0.5 * (sym.running_cost(n) + sym.running_cost(n + 1));
        if n != FIRST_CONTACT - 1 {
            let mut acc = c(0.0);
            for k in 0..2 {
                for i in 0..3 {
                    acc += (sym.ve[k][n + 1][i] - sym.ve[k][n][i]).square();
                }
            }
            j += acc * W_A / dt;
        }
        if sym.variant == Variant::Aware && n >= FIRST_CONTACT {
            for k in 0..2 {
                let stiffness = sym.alpha[k][n].square() * M_D;
                j += dt * stiffness.square() * W_K;
            }
        }
        builder.add_cost_expr(&format!("cost n={n}"), j)?;
    }
    Ok(())
}
