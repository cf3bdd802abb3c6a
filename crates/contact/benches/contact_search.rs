//! Benchmarks of the CD-SQP contact search and its kernels.
//!
//! `cargo bench -p contact`: the paper's box with K = 2 to convergence (target ≤ 100 µs),
//! the 2,304-triangle torus with K = 2 (target ≤ 1 ms), a projection with smoothed normal,
//! and the single-contact QP with each backend. Meshes and selectors are built once. The
//! searches and the projection are also timed in this thread's CPU time (`…/cpu`), which
//! stays meaningful on a shared, loaded machine.

#[path = "../../impact/benches/cpu_clock.rs"]
mod cpu_clock;

use contact::prelude::*;
use contact::BoxQp;
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{Isometry3, Matrix2, Point3, Translation3, UnitQuaternion, Vector2, Vector3};
use std::hint::black_box;
use std::time::Duration;

fn selector(shape: Shape, backend: QpBackend) -> ContactSelector {
    let mesh = TriangleMesh::from_shape(shape, MeshResolution::default()).expect("mesh");
    let settings = SelectorSettings::default().with_qp_backend(backend);
    ContactSelector::new(mesh, settings).expect("selector")
}

fn box_query() -> ContactQuery {
    // The box at a predicted catch pose, flying towards the robots.
    let pose = Isometry3::from_parts(
        Translation3::new(0.7, 0.0, 1.0),
        UnitQuaternion::from_euler_angles(0.0, 0.1, 0.3),
    );
    let initial = vec![Point3::new(0.7, 0.45, 1.05), Point3::new(0.7, -0.45, 0.95)];
    ContactQuery::new(pose, Vector3::new(-1.5, 0.1, -0.3), initial)
}

fn torus_query() -> ContactQuery {
    ContactQuery::new(
        Isometry3::identity(),
        Vector3::new(1.0, 0.0, 0.0),
        vec![Point3::new(0.1, 0.4, 0.1), Point3::new(-0.1, -0.4, 0.1)],
    )
}

fn searches(c: &mut Criterion) {
    let mut group = c.benchmark_group("search");
    for (name, backend) in [
        ("closed_form", QpBackend::ClosedForm),
        ("clarabel", QpBackend::Clarabel),
    ] {
        let boxed = selector(Shape::paper_box(), backend);
        let query = box_query();
        let search = || boxed.select(black_box(&query));
        group.bench_function(format!("box_k2_{name}"), |b| b.iter(search));
        group.bench_function(format!("box_k2_{name}/cpu"), |b| {
            b.iter_custom(|iters| cpu_clock::thread_cpu_time(iters, search))
        });
        let torus = selector(Shape::torus(), backend);
        let query = torus_query();
        let search = || torus.select(black_box(&query));
        group.bench_function(format!("torus2304_k2_{name}"), |b| b.iter(search));
        group.bench_function(format!("torus2304_k2_{name}/cpu"), |b| {
            b.iter_custom(|iters| cpu_clock::thread_cpu_time(iters, search))
        });
    }
    group.finish();
}

fn kernels(c: &mut Criterion) {
    let mut group = c.benchmark_group("kernels");
    let torus = TriangleMesh::from_shape(Shape::torus(), MeshResolution::default()).expect("mesh");
    let point = Point3::new(0.2, 0.13, 0.06);
    let project = || torus.project_local(black_box(&point));
    group.bench_function("torus2304_project_with_smoothed_normal", |b| {
        b.iter(project)
    });
    group.bench_function("torus2304_project_with_smoothed_normal/cpu", |b| {
        b.iter_custom(|iters| cpu_clock::thread_cpu_time(iters, project))
    });
    let qp = BoxQp {
        hessian: Matrix2::new(4.5, 0.7, 0.7, 4.2),
        gradient: Vector2::new(-0.9, 0.4),
        lower: Vector2::repeat(-0.05),
        upper: Vector2::repeat(0.05),
    };
    for (name, backend) in [
        ("closed_form", QpBackend::ClosedForm),
        ("clarabel", QpBackend::Clarabel),
    ] {
        group.bench_function(format!("box_qp_{name}"), |b| {
            b.iter(|| black_box(&qp).solve(backend))
        });
    }
    group.finish();
}

fn config() -> Criterion {
    Criterion::default()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .sample_size(20)
}

criterion_group! {
    name = benches;
    config = config();
    targets = searches, kernels
}
criterion_main!(benches);
