//! Analytic error-state Jacobians of the models, for the EKF's covariance propagation.
//!
//! The error state is `(dp, dtheta, dv, domega)` with `q = Exp(dtheta) q_hat` (world frame).
//! Along a trajectory it obeys `d(dx)/dt = A(x) dx` with
//!
//! ```text
//! d(dp)/dt     = dv
//! d(dtheta)/dt = [omega]x dtheta + domega
//! d(dv)/dt     = d acc / dx      (drag: -K/m (|v| I + v v^T / |v|); tether: tension term)
//! d(domega)/dt = d alpha / dx    (Euler's equations, plus the tether's constraint torque)
//! ```
//!
//! For the torque-free part `alpha = R f(R^T omega)`, `f(w) = I^-1 ((I w) x w)`, so with
//! `J_f = I^-1 ([I w]x - [w]x I)`: `d alpha / d omega = R J_f R^T` and
//! `d alpha / d theta = -[alpha]x + (d alpha / d omega) [omega]x`. The tether's
//! acceleration `(g - n lambda / m, alpha_0 - y lambda)` with `y = I_w^-1 (r x n)`,
//! `lambda = b / k` is differentiated term by term (chain rule below).
//!
//! One integration step of size `h <= 10 ms` (the EKF's measurement period) maps the error
//! by `exp(h A(x_mid))` (evaluated at the step's midpoint, truncated after the quadratic term,
//! `I + hA + (hA)^2 / 2`, and formed from the 3 x 3 blocks of `A`;
//! local error `O(h^3)`); longer steps integrate the variational equation with RK4 on the
//! stage states (`O(h^5)`). For the tether the Jacobian of the exact projection follows.
//! Measured against central differences of the flow (tests below): <= 1e-6 relative over
//! one 4 ms step (free flight, drag, tether: 2e-6) and over 0.3 s in 30 ms steps (free
//! flight), 1.5e-4 for the tether over 0.3 s in 30 ms steps (4th order in the step).
//! The conveyor's contact step has no smooth closed form; its Jacobian is taken by forward
//! differences of that step (12 extra contact steps, only while in contact).

use nalgebra::{Matrix3, SMatrix, UnitQuaternion, Vector3};

use super::{Dynamics, Raw};
use crate::body::Inertia;
use crate::environment::{Environment, FreeFlight, Tether};
use crate::state::{block, Covariance, ErrorVector, RigidBodyState};

/// Longest step (s) whose Jacobian is `exp(h A(x_mid))`; longer steps use RK4 on the
/// variational equation.
pub(crate) const SHORT_STEP: f64 = 0.01;

/// A 3 x 12 block of rows of an error-state Jacobian.
type Rows3 = SMatrix<f64, 3, 12>;
/// Four 3 x 3 blocks of rows of an error-state Jacobian over `(p, theta, v, omega)`.
pub(crate) type Blocks = [Matrix3<f64>; 4];

/// The tether's acceleration rows of `A` in factored form: every block is a geometric
/// part plus a rank-1 term through the gradient of the tension `lambda`,
/// `d acc = [G_p, G_theta, 0, 0] - (n / m) (d lambda)^T` and
/// `d alpha = [H_p, H_theta, 0, H_omega] - y (d lambda)^T` (`y` the world inverse inertia
/// times `r x n`). Kept apart so that a caller needing `A T` for a few rows contracts the
/// gradient with `T` once instead of forming the eight 3 x 3 blocks.
#[derive(Debug, Clone, Copy)]
pub(crate) struct TetherRates {
    /// `[G_p, G_theta] = -(lambda / m) [dn/dp, dn/dtheta]`.
    pub acc_geometry: [Matrix3<f64>; 2],
    /// `[H_p, H_theta, H_omega] = [-lambda dy/dp, d alpha_0/dtheta - lambda dy/dtheta,
    /// d alpha_0/domega]`.
    pub alpha_geometry: [Matrix3<f64>; 3],
    /// `d lambda` by blocks over `(p, theta, v, omega)`.
    pub tension_gradient: [Vector3<f64>; 4],
    /// `n / m` (1/kg).
    pub acc_direction: Vector3<f64>,
    /// `y`.
    pub alpha_direction: Vector3<f64>,
}

impl TetherRates {
    /// The eight 3 x 3 blocks `(d acc / dx, d alpha / dx)`.
    fn blocks(&self) -> (Blocks, Blocks) {
        let outer = |a: &Vector3<f64>, b: &Vector3<f64>| a * b.transpose();
        let (n, y, jl) = (
            &self.acc_direction,
            &self.alpha_direction,
            &self.tension_gradient,
        );
        let [g_p, g_t] = &self.acc_geometry;
        let [h_p, h_t, h_w] = &self.alpha_geometry;
        (
            [
                g_p - outer(n, &jl[0]),
                g_t - outer(n, &jl[1]),
                -outer(n, &jl[2]),
                -outer(n, &jl[3]),
            ],
            [
                h_p - outer(y, &jl[0]),
                h_t - outer(y, &jl[1]),
                -outer(y, &jl[2]),
                h_w - outer(y, &jl[3]),
            ],
        )
    }
}

/// `[0 .. M .. 0]`: `m` placed in the columns of the error block starting at `col`.
fn rows_at(col: usize, m: &Matrix3<f64>) -> Rows3 {
    let mut out = Rows3::zeros();
    out.fixed_view_mut::<3, 3>(0, col).copy_from(m);
    out
}

/// Torque-free world angular acceleration and its Jacobians `(alpha, d/dtheta, d/domega)`.
fn euler_terms(
    inertia: Option<&Inertia>,
    r: &Matrix3<f64>,
    w: &Vector3<f64>,
) -> (Vector3<f64>, Matrix3<f64>, Matrix3<f64>) {
    let Some(inertia) = inertia else {
        return (Vector3::zeros(), Matrix3::zeros(), Matrix3::zeros());
    };
    let wb = r.tr_mul(w);
    let iwb = inertia.mul(&wb);
    let alpha = r * inertia.inv_mul(&iwb.cross(&wb));
    let jf = inertia.inv_mul_matrix(&(iwb.cross_matrix() - inertia.matrix_mul(&wb.cross_matrix())));
    let d_omega = r * jf * r.transpose();
    let d_theta = -alpha.cross_matrix() + d_omega * w.cross_matrix();
    (alpha, d_theta, d_omega)
}

/// The state halfway between two nearby states (linear in `p, v, omega`, normalised
/// quaternion mean).
pub(crate) fn midpoint(a: &RigidBodyState, b: &RigidBodyState) -> RigidBodyState {
    let (qa, qb) = (a.orientation.coords, b.orientation.coords);
    let qb = if qa.dot(&qb) < 0.0 { -qb } else { qb };
    RigidBodyState {
        position: (a.position + b.position) * 0.5,
        orientation: UnitQuaternion::new_normalize(nalgebra::Quaternion::from(qa + qb)),
        linear_velocity: (a.linear_velocity + b.linear_velocity) * 0.5,
        angular_velocity: (a.angular_velocity + b.angular_velocity) * 0.5,
    }
}

/// A 6 x 6 block on one decoupled half of the error state.
pub(crate) type Matrix6 = SMatrix<f64, 6, 6>;

/// Error coordinates of the translational half `(dp, dv)`.
pub(crate) const TRANSLATIONAL: [usize; 6] = [0, 1, 2, 6, 7, 8];
/// Error coordinates of the rotational half `(dtheta, domega)`.
pub(crate) const ROTATIONAL: [usize; 6] = [3, 4, 5, 9, 10, 11];

/// The flow Jacobian of a model whose translation and rotation do not interact (free flight,
/// the conveyor above the belt): `F = diag(F_t, F_r)` on the halves
/// [`TRANSLATIONAL`] and [`ROTATIONAL`] (all other entries are zero).
#[derive(Debug, Clone, Copy)]
pub(crate) struct SplitJacobian {
    /// `F_t` on `(dp, dv)`.
    pub translational: Matrix6,
    /// `Some(tau)` when `F_t = [[I, tau I], [0, I]]` exactly (no drag): the propagation
    /// then has a closed form.
    pub ballistic: Option<f64>,
    /// `F_r` on `(dtheta, domega)`.
    pub rotational: Matrix6,
}

/// The position and velocity rows of the tether projection's Jacobian (3 x 12 each; the
/// other rows are the identity's).
#[derive(Debug, Clone, Copy)]
pub(crate) struct ProjectionRows {
    /// Rows of `dp'`.
    pub position: Rows3,
    /// Rows of `dv'`.
    pub velocity: Rows3,
}

/// The attachment point's geometry at a state.
struct TetherGeometry {
    /// World lever `r = R a_b` (m).
    rw: Vector3<f64>,
    /// `|d|` with `d = p + r - anchor` (m, at least 1e-12).
    len: f64,
    /// `n = d / |d|`.
    n: Vector3<f64>,
    /// Attachment-point velocity `da/dt = v + omega x r` (m/s).
    a_dot: Vector3<f64>,
    /// `n . da/dt` (m/s).
    rate: f64,
    omega: Vector3<f64>,
}

impl TetherGeometry {
    fn new(t: &Tether, s: &RigidBodyState) -> Self {
        let rw = s.orientation * t.attachment;
        let d = s.position + rw - t.anchor;
        let len = d.norm().max(1e-12);
        let n = d * (1.0 / len);
        let a_dot = s.linear_velocity + s.angular_velocity.cross(&rw);
        Self {
            rw,
            len,
            n,
            a_dot,
            rate: n.dot(&a_dot),
            omega: s.angular_velocity,
        }
    }

    /// `C = d(|d| - L, n . da/dt)/dx` in closed form: with `dd = dp + dtheta x r`,
    /// `dn = (I - n n^T) dd / |d|` and `d(da/dt) = dv + domega x r + omega x (dtheta x r)`,
    /// `C = [[n, r x n, 0, 0], [g, r x g + r x (n x omega), n, r x n]]` for
    /// `g = (I - n n^T) da/dt / |d|`.
    fn constraint_jacobian(&self) -> SMatrix<f64, 2, 12> {
        let len = self.len;
        let n = &self.n;
        let g = (self.a_dot - n * self.rate) * (1.0 / len);
        let rxn = self.rw.cross(n);
        let mut c = SMatrix::<f64, 2, 12>::zeros();
        let row_theta = self.rw.cross(&g) + self.rw.cross(&n.cross(&self.omega));
        for i in 0..3 {
            c[(0, block::POSITION + i)] = n[i];
            c[(0, block::ORIENTATION + i)] = rxn[i];
            c[(1, block::POSITION + i)] = g[i];
            c[(1, block::ORIENTATION + i)] = row_theta[i];
            c[(1, block::LINEAR_VELOCITY + i)] = n[i];
            c[(1, block::ANGULAR_VELOCITY + i)] = rxn[i];
        }
        c
    }
}

/// `[[a, b], [c, d]]` from 3 x 3 blocks.
fn blocks6(a: &Matrix3<f64>, b: &Matrix3<f64>, c: &Matrix3<f64>, d: &Matrix3<f64>) -> Matrix6 {
    let mut m = Matrix6::zeros();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(a);
    m.fixed_view_mut::<3, 3>(0, 3).copy_from(b);
    m.fixed_view_mut::<3, 3>(3, 0).copy_from(c);
    m.fixed_view_mut::<3, 3>(3, 3).copy_from(d);
    m
}

impl Dynamics {
    /// The continuous-time error-state Jacobian `A(x)` of the smooth models (free flight,
    /// the tether and the conveyor's flight phase).
    pub(crate) fn rate_jacobian(&self, s: &RigidBodyState) -> Covariance {
        let r = *s.orientation.to_rotation_matrix().matrix();
        let w = &s.angular_velocity;
        let mut a = Covariance::zeros();
        let id = Matrix3::identity();
        a.fixed_view_mut::<3, 3>(block::POSITION, block::LINEAR_VELOCITY)
            .copy_from(&id);
        a.fixed_view_mut::<3, 3>(block::ORIENTATION, block::ORIENTATION)
            .copy_from(&w.cross_matrix());
        a.fixed_view_mut::<3, 3>(block::ORIENTATION, block::ANGULAR_VELOCITY)
            .copy_from(&id);
        let (acc, alpha) = match &self.environment {
            Environment::FreeFlight(f) => self.free_flight_rows(f, &r, s),
            Environment::Conveyor(_) => self.free_flight_rows(&FreeFlight::default(), &r, s),
            Environment::Tether(t) => self.tether_rows(t, &r, s),
        };
        a.fixed_view_mut::<3, 12>(block::LINEAR_VELOCITY, 0)
            .copy_from(&acc);
        a.fixed_view_mut::<3, 12>(block::ANGULAR_VELOCITY, 0)
            .copy_from(&alpha);
        a
    }

    /// `I + h A + (h A)^2 / 2` for `A = rate_jacobian(mid)`, from the
    /// block structure every model shares: with block order `(p, theta, v, omega)`,
    /// `A = [[0, 0, I, 0], [0, W, 0, I], [a0, a1, a2, a3], [b0, b1, b2, b3]]`
    /// (`W = [omega]x`; `a`, `b` the acceleration rows), `A^2` has the rows
    /// `[a0, a1, a2, a3]`, `[b0, W^2 + b1, b2, W + b3]`,
    /// `[a2 a0 + a3 b0, a1 W + a2 a1 + a3 b1, a0 + a2 a2 + a3 b2, a1 + a2 a3 + a3 b3]` and
    /// the same with `b` for the last: 19 products of 3 x 3 blocks instead of a 12 x 12
    /// product.
    #[cfg(test)]
    fn short_step_jacobian(&self, mid: &RigidBodyState, h: f64) -> Covariance {
        let mut f = Covariance::zeros();
        self.short_step_jacobian_into(mid, h, &mut f);
        f
    }

    /// [`Dynamics::short_step_jacobian`] written into `f` (every entry), so that the
    /// 12 x 12 result is not moved on return.
    fn short_step_jacobian_into(&self, mid: &RigidBodyState, h: f64, f: &mut Covariance) {
        let r = *mid.orientation.to_rotation_matrix().matrix();
        let blocks = |m: &Rows3| [0, 1, 2, 3].map(|k| m.fixed_view::<3, 3>(0, 3 * k).into_owned());
        let ([a0, a1, a2, a3], [b0, b1, b2, b3]) = match &self.environment {
            Environment::Tether(t) => self.tether_blocks(t, &r, mid),
            Environment::FreeFlight(f) => {
                let (acc, alpha) = self.free_flight_rows(f, &r, mid);
                (blocks(&acc), blocks(&alpha))
            }
            Environment::Conveyor(_) => {
                let (acc, alpha) = self.free_flight_rows(&FreeFlight::default(), &r, mid);
                (blocks(&acc), blocks(&alpha))
            }
        };
        let w = mid.angular_velocity.cross_matrix();
        let id = Matrix3::identity();
        let h2 = 0.5 * h * h;
        let hi = id * h;
        // I + h A + h^2/2 A^2 block by block (A's zero and identity blocks written out).
        let phi = [
            [id + a0 * h2, a1 * h2, hi + a2 * h2, a3 * h2],
            [
                b0 * h2,
                id + w * h + (w * w + b1) * h2,
                b2 * h2,
                hi + (w + b3) * h2,
            ],
            [
                a0 * h + (a2 * a0 + a3 * b0) * h2,
                a1 * h + (a1 * w + a2 * a1 + a3 * b1) * h2,
                id + a2 * h + (a0 + a2 * a2 + a3 * b2) * h2,
                a3 * h + (a1 + a2 * a3 + a3 * b3) * h2,
            ],
            [
                b0 * h + (b2 * a0 + b3 * b0) * h2,
                b1 * h + (b1 * w + b2 * a1 + b3 * b1) * h2,
                b2 * h + (b0 + b2 * a2 + b3 * b2) * h2,
                id + b3 * h + (b1 + b2 * a3 + b3 * b3) * h2,
            ],
        ];
        for (i, row) in phi.iter().enumerate() {
            for (k, block) in row.iter().enumerate() {
                f.fixed_view_mut::<3, 3>(3 * i, 3 * k).copy_from(block);
            }
        }
    }

    fn free_flight_rows(
        &self,
        f: &FreeFlight,
        r: &Matrix3<f64>,
        s: &RigidBodyState,
    ) -> (Rows3, Rows3) {
        let v = &s.linear_velocity;
        let speed = v.norm();
        let c = f.drag_coefficient / self.body.mass;
        let d_acc = if speed > 0.0 && c > 0.0 {
            -(Matrix3::identity() * speed + v * v.transpose() / speed) * c
        } else {
            Matrix3::zeros()
        };
        let (_, d_theta, d_omega) = euler_terms(self.body.inertia.as_ref(), r, &s.angular_velocity);
        (
            rows_at(block::LINEAR_VELOCITY, &d_acc),
            rows_at(block::ORIENTATION, &d_theta) + rows_at(block::ANGULAR_VELOCITY, &d_omega),
        )
    }

    /// Chain rule through [`Dynamics::tether_accelerations`](super::Dynamics), as rows.
    fn tether_rows(&self, t: &Tether, r: &Matrix3<f64>, s: &RigidBodyState) -> (Rows3, Rows3) {
        let (acc, alpha) = self.tether_blocks(t, r, s);
        let mut rows = (Rows3::zeros(), Rows3::zeros());
        for k in 0..4 {
            rows.0.fixed_view_mut::<3, 3>(0, 3 * k).copy_from(&acc[k]);
            rows.1.fixed_view_mut::<3, 3>(0, 3 * k).copy_from(&alpha[k]);
        }
        rows
    }

    /// The tether's rows of `A` (`d acc / dx`, `d alpha / dx`) as 3 x 3 blocks over the
    /// columns `(p, theta, v, omega)`: the chain rule through the tension
    /// `lambda = b / k` term by term, on the blocks that are not zero (the direction `n`,
    /// length, lever and `k` depend on `(p, theta)` only).
    fn tether_blocks(&self, t: &Tether, r: &Matrix3<f64>, s: &RigidBodyState) -> (Blocks, Blocks) {
        self.tether_rates(t, r, s).blocks()
    }

    /// [`Dynamics::tether_blocks`] in the factored form of [`TetherRates`].
    fn tether_rates(&self, t: &Tether, r: &Matrix3<f64>, s: &RigidBodyState) -> TetherRates {
        let (p, v, w) = (&s.position, &s.linear_velocity, &s.angular_velocity);
        let inv_m = self.body.inv_mass;
        let g = &self.body.gravity;
        let id = Matrix3::identity();
        let rw = r * t.attachment;
        let d = p + rw - t.anchor;
        let len = d.norm().max(1e-12);
        let inv_len = 1.0 / len;
        let n = d * inv_len;
        let a_dot = v + w.cross(&rw);
        let (alpha0, a0_theta, a0_omega) = euler_terms(self.body.inertia.as_ref(), r, w);
        let rxn = rw.cross(&n);
        let rx = rw.cross_matrix();
        // d n = np dp + nt dtheta with `np = (I - n n^T) / |d|` and
        // `nt = -np [r]x = -([r]x + n (r x n)^T) / |d|` (as `n^T [r]x = -(r x n)^T`).
        let np = (id - n * n.transpose()) * inv_len;
        let nt = -(rx + n * rxn.transpose()) * inv_len;
        // d(r x n) = xp dp + xt dtheta: `xp = [r]x np = ([r]x - (r x n) n^T) / |d|` and
        // `xt = [r]x nt + [n]x [r]x
        //     = -(r r^T + (r x n)(r x n)^T) / |d| + r n^T + (|r|^2 / |d| - n . r) I`
        // (`[a]x [b]x = b a^T - (a . b) I`).
        let xp = (rx - rxn * n.transpose()) * inv_len;
        let xt = -(rw * rw.transpose() + rxn * rxn.transpose()) * inv_len
            + rw * n.transpose()
            + id * (rw.norm_squared() * inv_len - n.dot(&rw));
        let (k, y, yp, yt, kp, kt) = match &self.body.inertia {
            Some(inertia) => {
                let inv_w = inertia.world_inverse(r);
                let y = inv_w * rxn;
                let yp = inv_w * xp;
                let yt = inv_w * (xt + rxn.cross_matrix()) - y.cross_matrix();
                let kp = xp.tr_mul(&y) * 2.0;
                let kt = (xt.tr_mul(&y) + y.cross(&rxn)) * 2.0;
                (inv_m + rxn.dot(&y), y, yp, yt, kp, kt)
            }
            None => {
                let z = Matrix3::zeros();
                (
                    inv_m,
                    Vector3::zeros(),
                    z,
                    z,
                    Vector3::zeros(),
                    Vector3::zeros(),
                )
            }
        };
        let c = w.cross(&rw);
        let e = w.cross(&c);
        let nxw = n.cross(w);
        let a2 = a_dot.norm_squared();
        let b = n.dot(g) + n.dot(&alpha0.cross(&rw)) + n.dot(&e) + a2 * inv_len;
        let u = g + alpha0.cross(&rw) + e;
        let q2 = a2 * (inv_len * inv_len);
        let two = 2.0 * inv_len;
        // The gradient of b by blocks.
        let bp = np * u - n * q2;
        let bt = nt.tr_mul(&u)
            + a0_theta.tr_mul(&rxn)
            + rw.cross(&(n.cross(&alpha0) + nxw.cross(w)))
            // d(da/dt)/dtheta = -[omega]x [r]x, whose transpose times da/dt is
            // -r x (omega x da/dt).
            - rw.cross(&w.cross(&a_dot)) * two
            - rxn * q2;
        let bv = a_dot * two;
        let bw = a0_omega.tr_mul(&rxn) + c.cross(&n) + rw.cross(&nxw) + rw.cross(&a_dot) * two;
        let inv_k = 1.0 / k;
        let lambda = b * inv_k;
        let scale = -lambda * inv_m;
        TetherRates {
            acc_geometry: [np * scale, nt * scale],
            alpha_geometry: [yp * -lambda, a0_theta - yt * lambda, a0_omega],
            tension_gradient: [
                (bp - kp * lambda) * inv_k,
                (bt - kt * lambda) * inv_k,
                bv * inv_k,
                bw * inv_k,
            ],
            acc_direction: n * inv_m,
            alpha_direction: y,
        }
    }

    /// The tether's acceleration rows of `A(s)` (`d acc / dx`, `d alpha / dx`) in the
    /// factored form of [`TetherRates`]; `None` without a tether.
    #[cfg(test)]
    pub(crate) fn tether_rates_at(&self, s: &RigidBodyState) -> Option<TetherRates> {
        let Environment::Tether(t) = &self.environment else {
            return None;
        };
        Some(self.tether_rates_on(t, s))
    }

    /// The tether's acceleration rows of `A(s)` in the factored form of [`TetherRates`] for
    /// this model's tether `t` (not checked), returned straight into the caller's variable:
    /// wrapped in an `Option`, the 504-byte result would be copied.
    #[inline(always)]
    pub(crate) fn tether_rates_on(&self, t: &Tether, s: &RigidBodyState) -> TetherRates {
        let r = *s.orientation.to_rotation_matrix().matrix();
        self.tether_rates(t, &r, s)
    }

    /// Jacobian of [`Dynamics::project`] at `s` (identity without a tether).
    #[cfg(test)]
    pub(crate) fn projection_jacobian(&self, s: &RigidBodyState) -> Covariance {
        let mut out = Covariance::identity();
        if let Some(rows) = self.projection_rows(s) {
            out.fixed_view_mut::<3, 12>(block::POSITION, 0)
                .copy_from(&rows.position);
            out.fixed_view_mut::<3, 12>(block::LINEAR_VELOCITY, 0)
                .copy_from(&rows.velocity);
        }
        out
    }

    /// The rows of [`Dynamics::projection_jacobian`] that differ from the identity's
    /// (position and velocity); `None` without a tether or with the attachment point on the
    /// anchor. With `d = p + r - anchor`, `n = d / |d|`, `beta = (L - |d|) / |d|`,
    /// `Pi = beta I - (1 + beta) n n^T`, `dd = dp + dtheta x r`, `s = n . da/dt` and `C_1` the
    /// velocity row of [`Dynamics::constraint_jacobian`]:
    /// `dp' = dp + Pi dd`, `dv' = dv - s (I - n n^T) dd / |d| - n C_1 dx`.
    pub(crate) fn projection_rows(&self, s: &RigidBodyState) -> Option<ProjectionRows> {
        let Environment::Tether(t) = &self.environment else {
            return None;
        };
        let geometry = TetherGeometry::new(t, s);
        // `len` is `|d|` floored at 1e-12: the attachment point on the anchor.
        let len = geometry.len;
        if len <= 1e-12 {
            return None;
        }
        let c = geometry.constraint_jacobian();
        let n = geometry.n;
        let nn = n * n.transpose();
        let beta = (t.length - len) / len;
        let pi = Matrix3::identity() * beta - nn * (1.0 + beta);
        // dd/dtheta = -[r]x.
        let minus_rx = -geometry.rw.cross_matrix();
        let mut position = Rows3::zeros();
        position
            .fixed_view_mut::<3, 3>(0, block::POSITION)
            .copy_from(&(Matrix3::identity() + pi));
        position
            .fixed_view_mut::<3, 3>(0, block::ORIENTATION)
            .copy_from(&(pi * minus_rx));
        let tangential = (Matrix3::identity() - nn) * (-geometry.rate / len);
        let mut velocity = -(n * c.row(1));
        let mut vp = velocity.fixed_view_mut::<3, 3>(0, block::POSITION);
        vp += tangential;
        let mut vt = velocity.fixed_view_mut::<3, 3>(0, block::ORIENTATION);
        vt += tangential * minus_rx;
        let mut vv = velocity.fixed_view_mut::<3, 3>(0, block::LINEAR_VELOCITY);
        vv += Matrix3::identity();
        Some(ProjectionRows { position, velocity })
    }

    /// Jacobian of [`Dynamics::constraint_residual`] at `s` (`None` without a tether).
    pub(crate) fn constraint_jacobian(&self, s: &RigidBodyState) -> Option<SMatrix<f64, 2, 12>> {
        let Environment::Tether(t) = &self.environment else {
            return None;
        };
        Some(TetherGeometry::new(t, s).constraint_jacobian())
    }

    /// [`Dynamics::project`] of `s` and [`Dynamics::constraint_jacobian`] at the projected
    /// state, the latter from the projection's own geometry (`None` without a tether): the
    /// projection keeps the orientation, so the lever `r` and the direction `n` are those
    /// before it, `d = L n` and `da/dt` loses its component along `n`. Equal to the two
    /// calls up to rounding, without a second rotation of the lever and norm.
    pub(crate) fn project_with_constraint(
        &self,
        s: &RigidBodyState,
    ) -> Option<(RigidBodyState, SMatrix<f64, 2, 12>)> {
        let Environment::Tether(t) = &self.environment else {
            return None;
        };
        let rw = s.orientation * t.attachment;
        let d = s.position + rw - t.anchor;
        let len = d.norm();
        if len < 1e-12 {
            return Some((*s, TetherGeometry::new(t, s).constraint_jacobian()));
        }
        let n = d / len;
        let mut out = *s;
        out.position += n * (t.length - len);
        let a_dot = out.linear_velocity + out.angular_velocity.cross(&rw);
        let along = n.dot(&a_dot);
        out.linear_velocity -= n * along;
        let a_dot = a_dot - n * along;
        let geometry = TetherGeometry {
            rw,
            len: t.length.max(1e-12),
            n,
            a_dot,
            rate: n.dot(&a_dot),
            omega: out.angular_velocity,
        };
        Some((out, geometry.constraint_jacobian()))
    }

    /// The state after `dt` (as [`Dynamics::flow`]) and the error-state Jacobian of that
    /// flow, `dx(t + dt) = F dx(t)`.
    pub(crate) fn flow_with_jacobian(
        &self,
        s: &RigidBodyState,
        dt: f64,
    ) -> (RigidBodyState, Covariance) {
        if dt <= 0.0 {
            return (*s, Covariance::identity());
        }
        let (n, h) = self.steps(dt);
        if n == 1 {
            return self.step_with_jacobian(s, h);
        }
        let mut f = Covariance::identity();
        let mut x = *s;
        for k in 0..n {
            let (next, step_jacobian) = self.step_with_jacobian(&x, h);
            f = if k == 0 {
                step_jacobian
            } else {
                step_jacobian * f
            };
            x = next;
        }
        (x, f)
    }

    /// As [`Dynamics::flow_with_jacobian`] for the models whose translation and rotation do
    /// not interact, with the Jacobian in split form: the same steps, states and
    /// `exp(h A(x_mid))` per step, formed on the two 6 x 6 halves. `None` for the tether,
    /// for steps longer than the short-step limit and when a step of the conveyor starts in
    /// contact (those couple the halves); use the full form then. Inlined into its caller,
    /// so that the two 6 x 6 blocks are not moved through the return value.
    #[inline(always)]
    pub(crate) fn flow_with_split_jacobian(
        &self,
        s: &RigidBodyState,
        dt: f64,
    ) -> Option<(RigidBodyState, SplitJacobian)> {
        let drag = match &self.environment {
            Environment::FreeFlight(f) => f.drag_coefficient,
            Environment::Conveyor(_) => 0.0,
            Environment::Tether(_) => return None,
        };
        let mut x = *s;
        let mut jacobian = SplitJacobian {
            translational: Matrix6::identity(),
            ballistic: (drag == 0.0).then_some(0.0),
            rotational: Matrix6::identity(),
        };
        if dt <= 0.0 {
            return Some((x, jacobian));
        }
        let (n, h) = self.steps(dt);
        if h > SHORT_STEP {
            return None;
        }
        let (id, z) = (Matrix3::identity(), Matrix3::zeros());
        for k in 0..n {
            if let Environment::Conveyor(c) = &self.environment {
                if self.in_contact(c, &x) {
                    return None;
                }
            }
            let next = self.rk4(&x, h);
            let (ft, fr) = self.split_step_jacobian(&midpoint(&x, &next), drag, h);
            if k == 0 {
                jacobian.translational = ft;
                jacobian.rotational = fr;
            } else {
                jacobian.rotational = fr * jacobian.rotational;
                jacobian.translational = match jacobian.ballistic {
                    // [[I, h I], [0, I]] [[I, tau I], [0, I]] = [[I, (tau + h) I], [0, I]].
                    Some(tau) => blocks6(&id, &(id * (tau + h)), &z, &id),
                    None => ft * jacobian.translational,
                };
            }
            jacobian.ballistic = jacobian.ballistic.map(|tau| tau + h);
            x = next;
        }
        Some((x, jacobian))
    }

    /// `I + h A + (h A)^2 / 2` at `mid` on the halves, from the 3 x 3 blocks: `A_t = [[0, I], [0, D]]` with `D = dacc/dv` (drag)
    /// and `A_r = [[W, I], [T, O]]` with `W = [omega]x`, `T = dalpha/dtheta`,
    /// `O = dalpha/domega` (see [`Dynamics::rate_jacobian`]):
    /// `A_t^2 = [[0, D], [0, D^2]]`, `A_r^2 = [[W^2 + T, W + O], [T W + O T, T + O^2]]`.
    fn split_step_jacobian(&self, mid: &RigidBodyState, drag: f64, h: f64) -> (Matrix6, Matrix6) {
        let id = Matrix3::identity();
        let h2 = 0.5 * h * h;
        let v = &mid.linear_velocity;
        let speed = v.norm();
        let c = drag / self.body.mass;
        let z = Matrix3::zeros();
        let ft = if speed > 0.0 && c > 0.0 {
            let d = -(id * speed + v * v.transpose() / speed) * c;
            blocks6(&id, &(id * h + d * h2), &z, &(id + d * h + d * d * h2))
        } else {
            blocks6(&id, &(id * h), &z, &id)
        };
        let r = *mid.orientation.to_rotation_matrix().matrix();
        let w = mid.angular_velocity.cross_matrix();
        let (_, t, o) = euler_terms(self.body.inertia.as_ref(), &r, &mid.angular_velocity);
        let fr = blocks6(
            &(id + w * h + (w * w + t) * h2),
            &(id * h + (w + o) * h2),
            &(t * h + (t * w + o * t) * h2),
            &(id + o * h + (t + o * o) * h2),
        );
        (ft, fr)
    }

    fn step_with_jacobian(&self, s: &RigidBodyState, h: f64) -> (RigidBodyState, Covariance) {
        match &self.environment {
            Environment::Conveyor(c) if self.in_contact(c, s) => {
                let x = self.contact_step(c, s, h);
                (x, self.numerical_step_jacobian(s, &x, h))
            }
            Environment::Tether(_) => {
                let (raw, f) = self.smooth_step_with_jacobian(s, h);
                // The projection changes only the position and velocity rows (its attitude
                // rows are the identity's), so only those rows of J_p f differ from f.
                let mut jf = f;
                if let Some(rows) = self.projection_rows(&raw) {
                    jf.fixed_rows_mut::<3>(block::POSITION)
                        .copy_from(&(rows.position * f));
                    jf.fixed_rows_mut::<3>(block::LINEAR_VELOCITY)
                        .copy_from(&(rows.velocity * f));
                }
                (self.project(&raw), jf)
            }
            _ => self.smooth_step_with_jacobian(s, h),
        }
    }

    /// One RK4 step of `h <= SHORT_STEP` (no projection); its Jacobian `exp(h A)` at the
    /// midpoint written into `f` (as [`Dynamics::smooth_step_with_jacobian`]).
    pub(crate) fn short_step_with_jacobian_into(
        &self,
        s: &RigidBodyState,
        h: f64,
        f: &mut Covariance,
    ) -> RigidBodyState {
        let x = self.rk4(s, h);
        self.short_step_jacobian_into(&midpoint(s, &x), h, f);
        x
    }

    /// One RK4 step of the smooth model (no projection) and its Jacobian: `exp(h A)` at the
    /// midpoint for short steps (`h <= SHORT_STEP`, the EKF's measurement period), RK4 on the
    /// variational equation with the stage states for longer ones (local error `O(h^5)`).
    pub(crate) fn smooth_step_with_jacobian(
        &self,
        s: &RigidBodyState,
        h: f64,
    ) -> (RigidBodyState, Covariance) {
        if h <= SHORT_STEP {
            let mut f = Covariance::zeros();
            let x = self.short_step_with_jacobian_into(s, h, &mut f);
            return (x, f);
        }
        let x0 = Raw::from_state(s);
        let k1 = self.derivative(&x0);
        let x1 = x0.axpy(0.5 * h, &k1);
        let k2 = self.derivative(&x1);
        let x2 = x0.axpy(0.5 * h, &k2);
        let k3 = self.derivative(&x2);
        let x3 = x0.axpy(h, &k3);
        let k4 = self.derivative(&x3);
        let sum = Raw {
            p: k1.p + (k2.p + k3.p) * 2.0 + k4.p,
            q: k1.q + (k2.q + k3.q) * 2.0 + k4.q,
            v: k1.v + (k2.v + k3.v) * 2.0 + k4.v,
            w: k1.w + (k2.w + k3.w) * 2.0 + k4.w,
        };
        let id = Covariance::identity();
        let j1 = self.rate_jacobian(s);
        let j2 = self.rate_jacobian(&x1.to_state()) * (id + j1 * (0.5 * h));
        let j3 = self.rate_jacobian(&x2.to_state()) * (id + j2 * (0.5 * h));
        let j4 = self.rate_jacobian(&x3.to_state()) * (id + j3 * h);
        let f = id + (j1 + (j2 + j3) * 2.0 + j4) * (h / 6.0);
        (x0.axpy(h / 6.0, &sum).to_state(), f)
    }

    /// Forward differences (step 1e-6) of one integration step from `s` to `x`.
    fn numerical_step_jacobian(
        &self,
        s: &RigidBodyState,
        x: &RigidBodyState,
        h: f64,
    ) -> Covariance {
        let eps = 1e-6;
        let mut f = Covariance::zeros();
        for j in 0..RigidBodyState::NDX {
            let mut dx = ErrorVector::zeros();
            dx[j] = eps;
            let xj = self.step(&s.retract(&dx), h);
            f.set_column(j, &(xj.difference(x) / eps));
        }
        f
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::BodyModel;
    use crate::environment::Conveyor;

    /// Central differences (step 1e-6) of `map` at `s` in error coordinates.
    fn central_differences(
        s: &RigidBodyState,
        map: impl Fn(&RigidBodyState) -> RigidBodyState,
    ) -> Covariance {
        let eps = 1e-6;
        let x = map(s);
        let mut f = Covariance::zeros();
        for j in 0..RigidBodyState::NDX {
            let mut dx = ErrorVector::zeros();
            dx[j] = eps;
            let plus = map(&s.retract(&dx)).difference(&x);
            let minus = map(&s.retract(&-dx)).difference(&x);
            f.set_column(j, &((plus - minus) / (2.0 * eps)));
        }
        f
    }

    fn numerical_flow_jacobian(d: &Dynamics, s: &RigidBodyState, dt: f64) -> Covariance {
        central_differences(s, |x| d.flow(x, dt))
    }

    /// The flow's derivative at `dt -> 0` from a tiny forward step (no backward flow);
    /// `raw` skips the tether's projection.
    fn numerical_rate_jacobian(d: &Dynamics, s: &RigidBodyState, raw: bool) -> Covariance {
        let h = 1e-4;
        let f = if raw {
            central_differences(s, |x| d.rk4(x, h))
        } else {
            numerical_flow_jacobian(d, s, h)
        };
        (f - Covariance::identity()) / h
    }

    fn spinning() -> RigidBodyState {
        RigidBodyState {
            position: Vector3::new(0.1, -2.7, 1.1),
            orientation: UnitQuaternion::from_euler_angles(0.4, 0.2, -0.7),
            linear_velocity: Vector3::new(0.3, 4.0, 3.5),
            angular_velocity: Vector3::new(1.0, -2.0, 2.5),
        }
    }

    /// On the tether of `t`, the attachment point moving tangentially.
    fn swinging(t: &Tether) -> RigidBodyState {
        let orientation = UnitQuaternion::from_euler_angles(0.3, -0.25, 0.8);
        let n = Vector3::new(0.2, -0.5, -1.0).normalize();
        let rw = orientation * t.attachment;
        let w = Vector3::new(0.4, -0.3, 2.2);
        let mut v = Vector3::new(0.3, 1.5, -0.4);
        let a_dot = v + w.cross(&rw);
        v -= n * n.dot(&a_dot);
        RigidBodyState {
            position: t.anchor + n * t.length - rw,
            orientation,
            linear_velocity: v,
            angular_velocity: w,
        }
    }

    fn dynamics(env: Environment, max_step: f64) -> Dynamics {
        Dynamics::new(&BodyModel::default(), &env, max_step).unwrap_or_else(|e| panic!("{e}"))
    }

    fn tether() -> Tether {
        Tether::new(
            Vector3::new(0.0, 0.0, 4.2),
            3.0,
            Vector3::new(0.08, -0.05, 0.21),
        )
    }

    fn assert_close(a: &Covariance, b: &Covariance, tol: f64, what: &str) {
        let err = (a - b).abs().max();
        let scale = b.abs().max().max(1.0);
        assert!(
            err <= tol * scale,
            "{what}: max deviation {err:e} (scale {scale})\n{a}\n{b}"
        );
    }

    #[test]
    fn block_exponential_equals_the_dense_one() {
        let t = tether();
        for (env, s) in [
            (Environment::default(), spinning()),
            (
                Environment::FreeFlight(FreeFlight::with_drag(0.2)),
                spinning(),
            ),
            (Environment::Tether(t), swinging(&t)),
        ] {
            let d = dynamics(env, 0.004);
            let m = d.rate_jacobian(&s) * 0.004;
            let dense = Covariance::identity() + m + m * m * 0.5;
            assert_close(
                &d.short_step_jacobian(&s, 0.004),
                &dense,
                1e-14,
                "block exp",
            );
        }
    }

    #[test]
    fn split_flow_jacobian_equals_the_full_one() {
        for (env, ballistic) in [
            (Environment::default(), true),
            (Environment::FreeFlight(FreeFlight::with_drag(0.2)), false),
        ] {
            let d = dynamics(env, 0.004);
            // One step and, across a gap, three.
            for dt in [0.004, 0.012] {
                let (x, full) = d.flow_with_jacobian(&spinning(), dt);
                let Some((xs, split)) = d.flow_with_split_jacobian(&spinning(), dt) else {
                    panic!("free flight splits");
                };
                assert!(xs.difference(&x).norm() < 1e-15);
                assert_eq!(split.ballistic.is_some(), ballistic);
                let mut f = Covariance::zeros();
                for (half, m) in [
                    (&TRANSLATIONAL, &split.translational),
                    (&ROTATIONAL, &split.rotational),
                ] {
                    for (i, &a) in half.iter().enumerate() {
                        for (j, &b) in half.iter().enumerate() {
                            f[(a, b)] = m[(i, j)];
                        }
                    }
                }
                assert_close(&f, &full, 1e-13, &format!("split over {dt} s"));
                if let Some(tau) = split.ballistic {
                    assert!((tau - dt).abs() < 1e-15);
                }
            }
        }
        let tether = dynamics(Environment::Tether(tether()), 0.004);
        assert!(tether
            .flow_with_split_jacobian(&spinning(), 0.004)
            .is_none());
    }

    #[test]
    fn rate_jacobians_match_finite_differences() {
        let cases = [
            (Environment::default(), spinning()),
            (
                Environment::FreeFlight(FreeFlight::with_drag(0.2)),
                spinning(),
            ),
            (Environment::Tether(tether()), swinging(&tether())),
            (
                Environment::Tether(Tether::new(
                    Vector3::new(0.0, 0.0, 4.2),
                    3.0,
                    Vector3::zeros(),
                )),
                swinging(&Tether::new(
                    Vector3::new(0.0, 0.0, 4.2),
                    3.0,
                    Vector3::zeros(),
                )),
            ),
        ];
        for (env, s) in cases {
            let d = dynamics(env, 1e-4);
            // The tether's flow includes the projection; compare the rate of the
            // unconstrained model (the raw RK4 step).
            let analytic = d.rate_jacobian(&s);
            let numeric = numerical_rate_jacobian(&d, &s, matches!(env, Environment::Tether(_)));
            // Forward-step estimate: O(h |A|^2) bias plus rounding.
            assert_close(&analytic, &numeric, 2e-3, &format!("{env:?}"));
        }
    }

    #[test]
    fn flow_jacobians_match_finite_differences() {
        let ff = Environment::default();
        let drag = Environment::FreeFlight(FreeFlight::with_drag(0.2));
        let teth = Environment::Tether(tether());
        for (env, s, dt, max_step, tol) in [
            (ff, spinning(), 0.004, 0.03, 1e-6),
            (drag, spinning(), 0.004, 0.03, 1e-6),
            (teth, swinging(&tether()), 0.004, 0.03, 1e-5),
            (ff, spinning(), 0.3, 0.03, 1e-6),
            (teth, swinging(&tether()), 0.3, 0.03, 3e-4),
        ] {
            let d = dynamics(env, max_step);
            let (x, analytic) = d.flow_with_jacobian(&s, dt);
            assert!(x.difference(&d.flow(&s, dt)).norm() < 1e-15);
            let numeric = numerical_flow_jacobian(&d, &s, dt);
            assert_close(&analytic, &numeric, tol, &format!("{env:?} over {dt} s"));
        }
    }

    #[test]
    fn constraint_and_projection_jacobians_match_finite_differences() {
        let t = tether();
        let d = dynamics(Environment::Tether(t), 0.03);
        // Slightly off the constraint, as after an integration step.
        let mut s = swinging(&t);
        s.position += Vector3::new(1e-4, -2e-4, 3e-4);
        s.linear_velocity += Vector3::new(1e-3, 2e-3, -1e-3);
        let eps = 1e-6;
        let c = d.constraint_jacobian(&s).unwrap_or_else(SMatrix::zeros);
        let p = d.projection_jacobian(&s);
        let residual = |x: &RigidBodyState| d.constraint_residual(x).unwrap_or_default();
        let x0 = d.project(&s);
        for j in 0..RigidBodyState::NDX {
            let mut dx = ErrorVector::zeros();
            dx[j] = eps;
            let (plus, minus) = (s.retract(&dx), s.retract(&-dx));
            let dc = (residual(&plus) - residual(&minus)) / (2.0 * eps);
            assert!((dc - c.column(j)).norm() < 1e-7, "constraint column {j}");
            let dp = (d.project(&plus).difference(&x0) - d.project(&minus).difference(&x0))
                / (2.0 * eps);
            assert!((dp - p.column(j)).norm() < 1e-7, "projection column {j}");
        }
        assert!(dynamics(Environment::default(), 0.03)
            .constraint_jacobian(&s)
            .is_none());
    }

    #[test]
    fn conveyor_contact_step_uses_the_numerical_jacobian() {
        let env = Environment::Conveyor(Conveyor::new(0.8, Vector3::new(0.0, 0.8, 0.0)));
        let d = dynamics(env, 0.004);
        let s = RigidBodyState {
            position: Vector3::new(0.0, -1.5, 1.0105),
            orientation: UnitQuaternion::from_euler_angles(0.0, 0.0, 0.5),
            linear_velocity: Vector3::new(0.2, 0.3, 0.0),
            angular_velocity: Vector3::new(0.0, 0.0, 1.0),
        };
        let (x, f) = d.flow_with_jacobian(&s, 0.004);
        assert!(x.difference(&d.flow(&s, 0.004)).norm() < 1e-15);
        // Inside the contact the belt-relative speed decays: df(v)/dv < 1 along the slip.
        assert!(f[(block::LINEAR_VELOCITY + 1, block::LINEAR_VELOCITY + 1)] <= 1.0 + 1e-9);
        assert!(f.iter().all(|v| v.is_finite()));
    }
}
