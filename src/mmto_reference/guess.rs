//! The cold guess of §3.6 (simple interpolation, independent of time).

use super::kinematics::{contact_point, rotate, rotation};
use super::layout::Layout;
use super::params::{CONTACT_NORMALS, EE_START, FIRST_CONTACT, G, MASS, MU, N_INTERVALS};
use super::Variant;

/// The cold guess of `variant` for the initial state `s0` (`s_0` included).
pub(crate) fn cold_guess(variant: Variant, layout: &Layout, s0: &[f64; 12]) -> Vec<f64> {
    let mut x = vec![0.0; layout.n()];
    let mut set = |name: &str, values: &[f64]| {
        if let Some(g) = layout.group(name) {
            for (xi, v) in x.iter_mut().skip(g.offset).take(g.len).zip(values) {
                *xi = *v;
            }
        }
    };
    set("s_0", s0);
    for n in 0..N_INTERVALS {
        let dt = if n < FIRST_CONTACT { 0.1 } else { 0.05 };
        set(&format!("dT_{n}"), &[dt]);
    }
    for n in 1..N_INTERVALS {
        let decay = 1.0 - n as f64 / N_INTERVALS as f64;
        let s: Vec<f64> = (0..12)
            .map(|i| if i < 6 { s0[i] } else { s0[i] * decay })
            .collect();
        set(&format!("s_{n}"), &s);
    }
    set(&format!("pose_{N_INTERVALS}"), &s0[..6]);
    let r = rotation([s0[3], s0[4], s0[5]]);
    let p0 = [s0[0], s0[1], s0[2]];
    for k in 0..2 {
        let target = contact_point(p0, &r, k);
        for n in 1..=N_INTERVALS {
            let w = (n as f64 / FIRST_CONTACT as f64).min(1.0);
            let xe: Vec<f64> = (0..3)
                .map(|i| EE_START[k][i] + w * (target[i] - EE_START[k][i]))
                .collect();
            set(&format!("xe{k}_{n}"), &xe);
        }
        let push = MASS * G / MU;
        let normal = rotate(&r, CONTACT_NORMALS[k]);
        let force = [
            push * normal[0],
            push * normal[1],
            push * normal[2] + MASS * G / 2.0,
        ];
        for n in variant.first_force_knot()..=N_INTERVALS {
            set(&format!("F{k}_{n}"), &force);
        }
        for n in FIRST_CONTACT..N_INTERVALS {
            set(&format!("alpha{k}_{n}"), &[10.0]);
        }
        set(&format!("Fbar{k}_soft"), &[push]);
        set(&format!("Fbar{k}_stiff"), &[push]);
    }
    x
}
