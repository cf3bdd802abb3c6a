//! Reference MMTO, aware A: cold solve from the §3.6 guess and primal-dual
//! warm solve of the first perturbed state from the nominal solution.
//! Short runs: the machine is shared.

use criterion::{criterion_group, criterion_main, Criterion};
use hybrid_to::{IpmSettings, IpmSolver};
use impact_catching::mmto_reference::{warm_start_settings, ReferenceMmto, Scenario, Variant};
use std::hint::black_box;
use std::time::Duration;

/// The first perturbed state of aware A (reference-solution.json).
const PERTURBED: [f64; 12] = [
    0.001250954666,
    0.71363013801,
    0.614014856902,
    -0.1054958562,
    -0.003996674302,
    0.007471068908,
    -0.01746732634,
    -0.868002564549,
    -0.065964532735,
    -0.001282601886,
    -0.007878702927,
    0.491137024484,
];

fn bench(c: &mut Criterion) {
    let Ok(mut mmto) = ReferenceMmto::new(Variant::Aware, Scenario::A) else {
        return;
    };
    let (Ok(mut cold), Ok(mut warm)) = (
        IpmSolver::new(IpmSettings::default()),
        IpmSolver::new(warm_start_settings(1e-8)),
    ) else {
        return;
    };
    let mut group = c.benchmark_group("mmto_reference_aware_A");
    group
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .sample_size(20);
    group.bench_function("ipm_cold", |b| {
        b.iter(|| black_box(cold.solve(&mut mmto).objective))
    });
    let nominal = cold.solve(&mut mmto);
    if mmto.set_initial_state(PERTURBED).is_err() {
        return;
    }
    let start = mmto.warm_start(&nominal);
    group.bench_function("ipm_warm_primal_dual", |b| {
        b.iter(|| black_box(warm.solve_from(&mut mmto, &start).objective))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
