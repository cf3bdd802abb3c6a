//! Interior-point solver on the COPS hanging chain, N = 100 … 1600, tol 1e-8.
//!
//! Prints, per N and KKT factorisation (the default simplicial one with
//! static regularisation; the supernodal one with exact inertia and none),
//! the median wall time of a solve, the time per iteration, the iteration
//! count and the objective, and the fitted exponent of time vs N; then runs
//! the criterion measurements.
//! `cargo bench -p hybrid-to --bench ipm_chain`

use criterion::{criterion_group, criterion_main, Criterion};
use hybrid_to::problems::hanging_chain;
use hybrid_to::{IpmSettings, IpmSolver, KktFactorisation, SolveStatus};
use std::time::{Duration, Instant};

const SIZES: [usize; 5] = [100, 200, 400, 800, 1600];

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// Least-squares slope of log(t) against log(N).
fn exponent(points: &[(f64, f64)]) -> f64 {
    let k = points.len() as f64;
    let (sx, sy) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), (x, y)| (a + x.ln(), b + y.ln()));
    let (mx, my) = (sx / k, sy / k);
    let num: f64 = points
        .iter()
        .map(|(x, y)| (x.ln() - mx) * (y.ln() - my))
        .sum();
    let den: f64 = points.iter().map(|(x, _)| (x.ln() - mx).powi(2)).sum();
    num / den
}

/// The two KKT set-ups compared: name and settings.
fn setups() -> [(&'static str, IpmSettings); 2] {
    let simplicial = IpmSettings::default();
    let mut supernodal = IpmSettings::default();
    supernodal.kkt_factorisation = KktFactorisation::Supernodal;
    supernodal.kkt_static_regularisation = 0.0;
    [("simplicial", simplicial), ("supernodal", supernodal)]
}

fn table(name: &str, settings: &IpmSettings) {
    println!("hanging chain, IPM, tol 1e-8, {name} KKT factorisation (median of 11 solves)");
    println!(
        "{:>6} {:>10} {:>12} {:>6} {:>14} {:>8}",
        "N", "solve ms", "ms/iter", "iters", "objective", "status"
    );
    let mut per_solve = Vec::new();
    let mut per_iter = Vec::new();
    for &n in &SIZES {
        let mut chain = hanging_chain(n).expect("chain builds");
        let mut solver = IpmSolver::new(settings.clone()).expect("settings");
        let sol = solver.solve(&mut chain);
        let times: Vec<f64> = (0..11)
            .map(|_| {
                let t = Instant::now();
                let s = solver.solve(&mut chain);
                std::hint::black_box(&s);
                t.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        let t = median(times);
        let it = sol.iterations.max(1) as f64;
        println!(
            "{n:>6} {t:>10.3} {:>12.4} {:>6} {:>14.8} {:>8}",
            t / it,
            sol.iterations,
            sol.objective,
            if sol.status == SolveStatus::Solved {
                "Solved"
            } else {
                "FAILED"
            }
        );
        per_solve.push((n as f64, t));
        per_iter.push((n as f64, t / it));
    }
    println!(
        "fitted exponent: time per solve ~ N^{:.2}, time per iteration ~ N^{:.2}",
        exponent(&per_solve),
        exponent(&per_iter)
    );
}

fn bench(c: &mut Criterion) {
    for (name, settings) in setups() {
        table(name, &settings);
    }
    let mut group = c.benchmark_group("ipm_hanging_chain");
    group.warm_up_time(Duration::from_secs(1));
    group.measurement_time(Duration::from_secs(3));
    group.sample_size(10);
    for (name, settings) in setups() {
        for &n in &SIZES {
            let mut chain = hanging_chain(n).expect("chain builds");
            let mut solver = IpmSolver::new(settings.clone()).expect("settings");
            group.bench_function(format!("{name}/N={n}"), |b| {
                b.iter(|| solver.solve(&mut chain))
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
