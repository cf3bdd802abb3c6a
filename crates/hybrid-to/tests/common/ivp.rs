//! The reference prediction IVPs (mmto-reference README, section 2).

use super::reference_box;
use hybrid_to::model::{Bounds, ExprGraph};
use hybrid_to::transcription::rigid_body::{FreeFlight, Tether};
use hybrid_to::transcription::{
    Collocation, Dims, InitialGuess, KnotSelector, Phase, Schedule, TrajectoryProblem,
    TranscriptionBuilder,
};

/// Knots and step of the reference IVPs.
pub const N: usize = 60;
/// Time step, s.
pub const DT: f64 = 0.03;

/// The nominal thrown box.
pub fn free_flight_state() -> [f64; 12] {
    [0.0, 2.7, 1.0, 0.0, 0.0, 0.0, 0.0, -3.5, 2.5, 0.3, 0.2, 2.0]
}

/// The tether of the reference swing.
pub fn tether() -> Tether {
    Tether {
        body: reference_box(),
        anchor: [0.0, 0.45, 3.60],
        length: 3.0,
    }
}

/// Released from rest at `deg` from the vertical in the y–z plane.
pub fn swing_state(deg: f64) -> [f64; 12] {
    let a = deg.to_radians();
    let t = tether();
    let mut s = [0.0; 12];
    s[1] = t.anchor[1] + t.length * a.sin();
    s[2] = t.anchor[2] - t.length * a.cos();
    s
}

/// The free-flight IVP with the cold guess (every knot at `s0`).
pub fn free_flight_ivp(graph: &ExprGraph, s0: &[f64; 12]) -> TrajectoryProblem<FreeFlight> {
    let dims = Dims {
        nx: 12,
        nu: 0,
        na: 0,
    };
    let schedule = Schedule::continuous(
        dims,
        vec![Phase::fixed_dt(
            FreeFlight {
                body: reference_box(),
            },
            N,
            DT,
        )],
    );
    let tb = TranscriptionBuilder::new(graph, schedule, Collocation::Trapezoidal)
        .expect("valid schedule");
    let mut p = tb.build().expect("builds");
    p.set_initial_guess(&InitialGuess::Interpolate {
        start: s0.to_vec(),
        end: s0.to_vec(),
        input: vec![],
    })
    .expect("guess");
    p.fix_state(p.layout().first(), s0).expect("initial state");
    p
}

/// The swing IVP with the cold guess (every knot at `s0`, tension `T_0`).
pub fn swing_ivp(graph: &ExprGraph, s0: &[f64; 12]) -> TrajectoryProblem<Tether> {
    let t = tether();
    let t0 = t.consistent_tension(s0);
    let dims = Dims {
        nx: 12,
        nu: 1,
        na: 0,
    };
    let schedule = Schedule::continuous(dims, vec![Phase::fixed_dt(t, N, DT)]);
    let mut tb = TranscriptionBuilder::new(graph, schedule, Collocation::Trapezoidal)
        .expect("valid schedule");
    tb.path_constraint(
        0,
        &KnotSelector::SkipFirst,
        "tether",
        &Bounds::zero(1),
        |k, out| {
            out[0] = t.length_residual(k.x);
        },
    )
    .expect("tether constraint");
    let mut p = tb.build().expect("builds");
    p.set_initial_guess(&InitialGuess::Interpolate {
        start: s0.to_vec(),
        end: s0.to_vec(),
        input: vec![t0],
    })
    .expect("guess");
    let first = p.layout().first();
    p.fix_state(first, s0).expect("initial state");
    p.bound_input(first, &[t0], &[t0]).expect("initial tension");
    p
}

/// Classic RK4 of `ẏ = f(y)` from `y0` with `steps` steps of `h`, sampled
/// every `every` steps.
pub fn rk4<const D: usize>(
    y0: [f64; D],
    h: f64,
    steps: usize,
    every: usize,
    f: impl Fn(&[f64; D]) -> [f64; D],
) -> Vec<[f64; D]> {
    let mut y = y0;
    let mut out = vec![y];
    let add = |a: &[f64; D], b: &[f64; D], s: f64| -> [f64; D] {
        std::array::from_fn(|i| a[i] + s * b[i])
    };
    for k in 1..=steps {
        let k1 = f(&y);
        let k2 = f(&add(&y, &k1, h / 2.0));
        let k3 = f(&add(&y, &k2, h / 2.0));
        let k4 = f(&add(&y, &k3, h));
        y = std::array::from_fn(|i| y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
        if k % every == 0 {
            out.push(y);
        }
    }
    out
}
