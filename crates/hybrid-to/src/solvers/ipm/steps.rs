//! The quantities of one iteration: residuals, barrier function, KKT
//! errors, step lengths, search directions.

use super::kkt::KktInput;
use super::layout::Layout;
use super::workspace::Workspace;
use crate::linalg::{max_abs, LinSolveError};
use crate::nlp::NlpDims;

/// Iterative-refinement steps allowed per KKT solve (it stops early when
/// converged or stagnating); enough to remove the static regularisation.
const MAX_REFINEMENT: usize = 10;

const NONE: usize = usize::MAX;

/// `c(w)`: `g − g_target` on equality rows, `g − s` on inequality rows.
pub(crate) fn residual(layout: &Layout, g: &[f64], w: &[f64], c: &mut [f64]) {
    for (r, ci) in c.iter_mut().enumerate() {
        let k = layout.row_slack[r];
        *ci = if k == NONE {
            g[r] - layout.row_target[r]
        } else {
            g[r] - w[k]
        };
    }
}

/// `θ = ‖c‖₁`.
pub(crate) fn theta(c: &[f64]) -> f64 {
    c.iter().map(|v| v.abs()).sum()
}

/// `‖v‖∞`.
pub(crate) fn norm_inf(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |a, &x| max_abs(a, x))
}

/// `out = Aᵀ y` with `A = [J −E]` (fixed columns skipped).
pub(crate) fn a_transpose_y(
    dims: &NlpDims,
    layout: &Layout,
    jac: &[f64],
    y: &[f64],
    out: &mut [f64],
) {
    out.iter_mut().for_each(|v| *v = 0.0);
    for ((&r, &c), &v) in dims.jacobian.rows.iter().zip(&dims.jacobian.cols).zip(jac) {
        if !layout.is_fixed(c) {
            out[c] += v * y[r];
        }
    }
    for (r, &k) in layout.row_slack.iter().enumerate() {
        if k != NONE {
            out[k] -= y[r];
        }
    }
}

/// Barrier objective `φ_μ(w) = f − μ Σ ln(slacks) + κ_d μ Σ one-sided slacks`.
pub(crate) fn barrier_objective(layout: &Layout, f: f64, w: &[f64], mu: f64, kappa_d: f64) -> f64 {
    let mut phi = f;
    for i in 0..layout.nw {
        let (hl, hu) = (layout.has_lower[i], layout.has_upper[i]);
        if hl {
            let d = w[i] - layout.lower[i];
            phi -= mu * d.ln();
            if !hu {
                phi += kappa_d * mu * d;
            }
        }
        if hu {
            let d = layout.upper[i] - w[i];
            phi -= mu * d.ln();
            if !hl {
                phi += kappa_d * mu * d;
            }
        }
    }
    phi
}

/// Gradient of `φ_μ` over `w` into `out`.
pub(crate) fn barrier_gradient(
    layout: &Layout,
    grad_f: &[f64],
    w: &[f64],
    mu: f64,
    kappa_d: f64,
    out: &mut [f64],
) {
    for i in 0..layout.nw {
        let mut g = if i < layout.n && !layout.is_fixed(i) {
            grad_f[i]
        } else {
            0.0
        };
        let (hl, hu) = (layout.has_lower[i], layout.has_upper[i]);
        if hl {
            g -= mu / (w[i] - layout.lower[i]);
            if !hu {
                g += kappa_d * mu;
            }
        }
        if hu {
            g += mu / (layout.upper[i] - w[i]);
            if !hl {
                g -= kappa_d * mu;
            }
        }
        out[i] = g;
    }
}

/// `Σ = Z_L/(w − w_l) + Z_U/(w_u − w)`, 1 on fixed variables.
pub(crate) fn sigma(layout: &Layout, w: &[f64], zl: &[f64], zu: &[f64], out: &mut [f64]) {
    for i in 0..layout.nw {
        let mut s = 0.0;
        if layout.has_lower[i] {
            s += zl[i] / (w[i] - layout.lower[i]);
        }
        if layout.has_upper[i] {
            s += zu[i] / (layout.upper[i] - w[i]);
        }
        if layout.is_fixed(i) {
            s = 1.0;
        }
        out[i] = s;
    }
}

/// Largest `α ∈ (0, 1]` with `w + α Δw` at least `(1 − τ)` of the way
/// inside the bounds.
pub(crate) fn max_step_primal(layout: &Layout, w: &[f64], dw: &[f64], tau: f64) -> f64 {
    let mut alpha = 1.0f64;
    for i in 0..layout.nw {
        let d = dw[i];
        if layout.has_lower[i] && d < 0.0 {
            alpha = alpha.min(-tau * (w[i] - layout.lower[i]) / d);
        }
        if layout.has_upper[i] && d > 0.0 {
            alpha = alpha.min(tau * (layout.upper[i] - w[i]) / d);
        }
    }
    alpha
}

/// Largest `α ∈ (0, 1]` keeping the bound multipliers positive.
pub(crate) fn max_step_dual(
    layout: &Layout,
    zl: &[f64],
    zu: &[f64],
    dzl: &[f64],
    dzu: &[f64],
    tau: f64,
) -> f64 {
    let mut alpha = 1.0f64;
    for i in 0..layout.nw {
        if layout.has_lower[i] && dzl[i] < 0.0 {
            alpha = alpha.min(-tau * zl[i] / dzl[i]);
        }
        if layout.has_upper[i] && dzu[i] < 0.0 {
            alpha = alpha.min(-tau * zu[i] / dzu[i]);
        }
    }
    alpha
}

/// Average complementarity and the number of bounded components.
pub(crate) fn average_complementarity(
    layout: &Layout,
    w: &[f64],
    zl: &[f64],
    zu: &[f64],
) -> (f64, usize) {
    let (mut sum, mut count) = (0.0, 0usize);
    for i in 0..layout.nw {
        if layout.has_lower[i] {
            sum += (w[i] - layout.lower[i]) * zl[i];
            count += 1;
        }
        if layout.has_upper[i] {
            sum += (layout.upper[i] - w[i]) * zu[i];
            count += 1;
        }
    }
    if count == 0 {
        (0.0, 0)
    } else {
        (sum / count as f64, count)
    }
}

/// Scaled optimality measures at the current point.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Errors {
    pub dual: f64,
    pub primal: f64,
    pub compl: f64,
    /// `max(dual/s_d, primal, compl/s_c)`.
    pub overall: f64,
    /// Ipopt's dual scale `s_d` of `overall`.
    pub dual_scale: f64,
    /// Ipopt's complementarity scale `s_c` of `overall`.
    pub compl_scale: f64,
}

/// Ipopt's scaled KKT error of the NLP (barrier parameter 0); needs
/// `ws.aty` current.
pub(crate) fn kkt_errors(ws: &Workspace) -> Errors {
    let layout = &ws.layout;
    let mut dual = 0.0f64;
    let mut compl = 0.0f64;
    let mut z_sum = 0.0;
    for i in 0..layout.nw {
        let gf = if i < layout.n {
            ws.cur.gradient[i]
        } else {
            0.0
        };
        let g = if layout.is_fixed(i) {
            0.0
        } else {
            gf + ws.aty[i] - ws.zl[i] + ws.zu[i]
        };
        dual = max_abs(dual, g);
        if layout.has_lower[i] {
            compl = max_abs(compl, (ws.w[i] - layout.lower[i]) * ws.zl[i]);
            z_sum += ws.zl[i].abs();
        }
        if layout.has_upper[i] {
            compl = max_abs(compl, (layout.upper[i] - ws.w[i]) * ws.zu[i]);
            z_sum += ws.zu[i].abs();
        }
    }
    let primal = norm_inf(&ws.c);
    let s_max = 100.0;
    let y_sum: f64 = ws.y.iter().map(|v| v.abs()).sum();
    let count = (ws.y.len() + 2 * layout.nw).max(1) as f64;
    let s_d = ((y_sum + z_sum) / count).max(s_max) / s_max;
    let s_c = (z_sum / (2 * layout.nw).max(1) as f64).max(s_max) / s_max;
    Errors {
        dual,
        primal,
        compl,
        overall: (dual / s_d).max(primal).max(compl / s_c),
        dual_scale: s_d,
        compl_scale: s_c,
    }
}

/// The scaled KKT error of the barrier problem for `mu` at the point
/// `errors` (from [`kkt_errors`]) describes: only the complementarity
/// depends on `mu`, so only it is recomputed.
pub(crate) fn barrier_error(ws: &Workspace, errors: &Errors, mu: f64) -> f64 {
    let layout = &ws.layout;
    let mut compl = 0.0f64;
    for i in 0..layout.nw {
        if layout.has_lower[i] {
            compl = max_abs(compl, (ws.w[i] - layout.lower[i]) * ws.zl[i] - mu);
        }
        if layout.has_upper[i] {
            compl = max_abs(compl, (layout.upper[i] - ws.w[i]) * ws.zu[i] - mu);
        }
    }
    (errors.dual / errors.dual_scale)
        .max(errors.primal)
        .max(compl / errors.compl_scale)
}

/// Solves for the search direction with barrier parameter `mu`; the
/// constraint part of the right-hand side is `c_rhs`. The result goes to
/// `dir` (`[Δw; Δy]`) and the bound-multiplier steps to `ws.dzl/dzu`.
pub(crate) fn direction(
    ws: &mut Workspace,
    mu: f64,
    kappa_d: f64,
    use_soc: bool,
) -> Result<(), LinSolveError> {
    let nw = ws.layout.nw;
    barrier_gradient(
        &ws.layout,
        &ws.cur.gradient,
        &ws.w,
        mu,
        kappa_d,
        &mut ws.grad_phi,
    );
    let dir = if use_soc {
        &mut ws.dir_soc
    } else {
        &mut ws.dir
    };
    for i in 0..nw {
        dir[i] = if ws.layout.is_fixed(i) {
            0.0
        } else {
            -(ws.grad_phi[i] + ws.aty[i])
        };
    }
    let c_rhs = if use_soc { &ws.c_soc } else { &ws.c };
    for (d, c) in dir[nw..].iter_mut().zip(c_rhs) {
        *d = -c;
    }
    ws.kkt.solve(dir, MAX_REFINEMENT)?;
    bound_multiplier_steps(ws, mu, use_soc);
    Ok(())
}

/// `Δz` from `Δw`: `Δz_L = μ/(w − w_l) − z_L − Σ_L Δw`, and alike for `z_U`.
pub(crate) fn bound_multiplier_steps(ws: &mut Workspace, mu: f64, use_soc: bool) {
    let dir = if use_soc { &ws.dir_soc } else { &ws.dir };
    let layout = &ws.layout;
    for i in 0..layout.nw {
        let dw = dir[i];
        ws.dzl[i] = if layout.has_lower[i] {
            let d = ws.w[i] - layout.lower[i];
            mu / d - ws.zl[i] - ws.zl[i] / d * dw
        } else {
            0.0
        };
        ws.dzu[i] = if layout.has_upper[i] {
            let d = layout.upper[i] - ws.w[i];
            mu / d - ws.zu[i] + ws.zu[i] / d * dw
        } else {
            0.0
        };
    }
}

/// Assembles and factorises the matrix of the current point with inertia
/// correction. `Ok(None)`: the regularisation exceeded its limit.
pub(crate) fn factorise(
    ws: &mut Workspace,
    mu: f64,
    max_delta_w: f64,
) -> Result<Option<super::kkt::Regularisation>, LinSolveError> {
    sigma(&ws.layout, &ws.w, &ws.zl, &ws.zu, &mut ws.sigma);
    let input = KktInput {
        hess: &ws.cur.hessian,
        hess_factor: 1.0,
        jac: &ws.cur.jacobian,
        sigma: &ws.sigma,
    };
    ws.kkt.factor_with_correction(&input, mu, max_delta_w)
}

/// Ipopt's least-squares estimate of `y` (bound multipliers fixed):
/// `min ‖∇f − z_L + z_U + Aᵀ y‖`. Leaves `y = 0` if the system is
/// singular or the estimate exceeds `max_abs`.
pub(crate) fn least_squares_multipliers(
    ws: &mut Workspace,
    max_abs: f64,
) -> Result<(), LinSolveError> {
    let (nw, m) = (ws.layout.nw, ws.dims.m);
    ws.y.iter_mut().for_each(|v| *v = 0.0);
    if m == 0 {
        return Ok(());
    }
    ws.sigma.iter_mut().for_each(|s| *s = 1.0);
    let input = KktInput {
        hess: &ws.cur.hessian,
        hess_factor: 0.0,
        jac: &ws.cur.jacobian,
        sigma: &ws.sigma,
    };
    let inertia = ws.kkt.factor_plain(&input)?;
    if !inertia.is(nw, m) {
        return Ok(());
    }
    for i in 0..nw {
        let gf = if i < ws.layout.n {
            ws.cur.gradient[i]
        } else {
            0.0
        };
        ws.dir[i] = if ws.layout.is_fixed(i) {
            0.0
        } else {
            -(gf - ws.zl[i] + ws.zu[i])
        };
    }
    ws.dir[nw..].iter_mut().for_each(|v| *v = 0.0);
    ws.kkt.solve(&mut ws.dir, MAX_REFINEMENT)?;
    if norm_inf(&ws.dir[nw..]) <= max_abs {
        ws.y.copy_from_slice(&ws.dir[nw..]);
    }
    Ok(())
}
