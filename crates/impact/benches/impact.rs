//! Benchmarks: one compliant impact at default accuracy, and the full Fig. 8
//! sweep (10 inclinations + 14 locations). Each is timed twice: wall time
//! (criterion's default) and, under `…/cpu`, this thread's CPU time.

mod cpu_clock;

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use impact::analysis::run_impulse_analysis;
use impact::prelude::*;
use impact::ImpulseAnalysisSetup;

fn compliant_impact(c: &mut Criterion) {
    let setup = ImpulseAnalysisSetup::default();
    let material = setup.material;
    // An oblique impact that sticks, then slips (140 degrees), and a spinning
    // off-centre one whose slip direction turns.
    let oblique = setup.inclination_case(140.0).expect("valid case");
    let spinning = setup.location_case(0.16, 0.2).expect("valid case");
    let mut group = c.benchmark_group("compliant_impact");
    group
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .sample_size(30);
    for (name, kin) in [
        ("oblique_140deg", oblique),
        ("spinning_offcentre", spinning),
    ] {
        for (label, model) in [
            ("trace", ImpactModel::default()),
            (
                "no_trace",
                ImpactModel::Compliant(CompliantSettings::default().with_trace(false)),
            ),
        ] {
            let solve = || {
                model
                    .solve(black_box(&kin), black_box(&material))
                    .expect("solve")
            };
            group.bench_function(format!("{name}/{label}"), |b| b.iter(solve));
            group.bench_function(format!("{name}/{label}/cpu"), |b| {
                b.iter_custom(|iters| cpu_clock::thread_cpu_time(iters, solve))
            });
        }
    }
    group.finish();
}

fn fig8_sweep(c: &mut Criterion) {
    let setup = ImpulseAnalysisSetup::default();
    let mut group = c.benchmark_group("fig8");
    group
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .sample_size(20);
    let sweep = || run_impulse_analysis(black_box(&setup)).expect("sweep");
    group.bench_function("full_sweep", |b| b.iter(sweep));
    group.bench_function("full_sweep/cpu", |b| {
        b.iter_custom(|iters| cpu_clock::thread_cpu_time(iters, sweep))
    });
    group.finish();
}

criterion_group!(benches, compliant_impact, fig8_sweep);
criterion_main!(benches);
