//! Properties of the contact-force transmission model (cd-DS).

use impact::transmission::{response, settling_time, settling_time_envelope, step, CddsState};
use proptest::prelude::*;

proptest! {
    #[test]
    fn response_from_rest_is_monotone_and_never_above_the_target(alpha in 0.5..200.0_f64, target in 0.1..500.0_f64) {
        let rest = CddsState::default();
        let mut last = 0.0;
        let t_end = 10.0 / alpha;
        for i in 1..=400 {
            let t = t_end * f64::from(i) / 400.0;
            let x = response(&rest, alpha, target, t);
            prop_assert!(x.force >= last, "not monotone at t = {t}");
            prop_assert!(x.force <= target, "above target at t = {t}");
            prop_assert!(x.force_rate >= 0.0);
            last = x.force;
        }
    }

    #[test]
    fn settling_at_three_over_alpha(alpha in 0.5..200.0_f64, target in 0.1..500.0_f64) {
        let rest = CddsState::default();
        // Remark 4: at t_s = 3/α the error envelope e^{−αt} is within 5 %.
        let ts = settling_time_envelope(alpha);
        prop_assert!((-alpha * ts).exp() <= 0.05);
        // The response itself is then at 1 − 4e^{−3} ≈ 80 % of the target,
        // and reaches 95 % (within 5 %) at the exact settling time 4.744/α.
        let at_ts = response(&rest, alpha, target, ts).force / target;
        prop_assert!((at_ts - (1.0 - 4.0 * (-3.0_f64).exp())).abs() < 1e-12);
        let exact = settling_time(alpha, 0.05).unwrap();
        let at_exact = response(&rest, alpha, target, exact).force / target;
        prop_assert!((at_exact - 0.95).abs() < 1e-9);
        prop_assert!((exact * alpha - 4.7439).abs() < 1e-3);
        // Discrete stepping reproduces the closed form.
        let n = 50;
        let mut x = rest;
        for _ in 0..n {
            x = step(&x, alpha, target, exact / f64::from(n));
        }
        prop_assert!((x.force / target - 0.95).abs() < 1e-9);
    }
}
