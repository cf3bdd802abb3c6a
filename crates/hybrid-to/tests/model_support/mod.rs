//! Test support: Newton's method on the KKT conditions of an
//! equality-constrained NLP (all bounds inactive), with faer's sparse LU.
//! Not a solver of the crate: it only validates models against known optima.

use faer::linalg::solvers::Solve;
use faer::sparse::{SparseColMat, Triplet};
use faer::Mat;
use hybrid_to::derivative_check::lagrangian_gradient;
use hybrid_to::{EvalOutput, EvalRequest, HessianRequest, Iterate, Nlp, NlpBounds};

/// Result of [`kkt_newton`].
#[derive(Debug, Clone)]
pub struct NewtonResult {
    /// Final objective.
    pub objective: f64,
    /// Iterations taken.
    pub iterations: usize,
    /// Final max-norm of the KKT residual (∇L, g - g_l).
    pub residual: f64,
}

/// Newton steps on `∇f + Jᵀλ = 0`, `g = g_l` from the problem's start, with
/// a proximal term `δ I` (`δ = min(1, residual)`) added to the Hessian so
/// that the KKT matrix is regular far from the solution; `δ → 0` restores
/// Newton's fast local convergence.
pub fn kkt_newton<P: Nlp>(nlp: &mut P, max_iter: usize, tol: f64) -> Result<NewtonResult, String> {
    let dims = nlp.dims();
    let (n, m) = (dims.n, dims.m);
    let mut bounds = NlpBounds::default();
    nlp.bounds(&mut bounds);
    let mut start = Iterate::default();
    nlp.initial_point(&mut start);
    let mut x = start.x;
    let mut lambda = vec![0.0; m];
    let mut out = EvalOutput::new(&dims);
    for iteration in 0..=max_iter {
        let req = EvalRequest {
            hessian: Some(HessianRequest {
                objective_factor: 1.0,
                lambda: &lambda,
            }),
            ..EvalRequest::first_order()
        };
        nlp.eval(&x, &req, &mut out).map_err(|e| e.to_string())?;
        let mut rhs = Mat::<f64>::zeros(n + m, 1);
        let mut grad_l = vec![0.0; n];
        lagrangian_gradient(&dims, &out, 1.0, &lambda, &mut grad_l);
        let mut residual: f64 = 0.0;
        for j in 0..n {
            rhs[(j, 0)] = -out.gradient[j];
            residual = residual.max(grad_l[j].abs());
        }
        for i in 0..m {
            let defect = out.constraints[i] - bounds.g_lower[i];
            rhs[(n + i, 0)] = -defect;
            residual = residual.max(defect.abs());
        }
        if residual <= tol {
            return Ok(NewtonResult {
                objective: out.objective,
                iterations: iteration,
                residual,
            });
        }
        let delta = residual.min(1.0);
        let mut triplets: Vec<Triplet<usize, usize, f64>> =
            (0..n).map(|j| Triplet::new(j, j, delta)).collect();
        for ((&r, &c), &v) in dims
            .hessian
            .rows
            .iter()
            .zip(&dims.hessian.cols)
            .zip(&out.hessian)
        {
            triplets.push(Triplet::new(r, c, v));
            if r != c {
                triplets.push(Triplet::new(c, r, v));
            }
        }
        for ((&r, &c), &v) in dims
            .jacobian
            .rows
            .iter()
            .zip(&dims.jacobian.cols)
            .zip(&out.jacobian)
        {
            triplets.push(Triplet::new(n + r, c, v));
            triplets.push(Triplet::new(c, n + r, v));
        }
        let kkt = SparseColMat::<usize, f64>::try_new_from_triplets(n + m, n + m, &triplets)
            .map_err(|e| format!("{e:?}"))?;
        let lu = kkt.sp_lu().map_err(|e| format!("{e:?}"))?;
        lu.solve_in_place(rhs.as_mut());
        for j in 0..n {
            x[j] += rhs[(j, 0)];
        }
        for i in 0..m {
            lambda[i] = rhs[(n + i, 0)];
        }
    }
    Err(format!("no convergence in {max_iter} iterations"))
}
