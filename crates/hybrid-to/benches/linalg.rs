//! Sparse symmetric factorisations on KKT matrices recorded from real solves.
//!
//! `benches/data/*.kkt`: first line `dim nw nnz static_reg`, then one entry
//! `row col value` per line (one triangle, values as the IPM assembled
//! them, static regularisation `±static_reg` included on the diagonal).
//! For each matrix this prints nnz(L), the inertia and the solution
//! residual of every backend, then measures `factor` and `solve_in_place`.
//! `cargo bench -p hybrid-to --bench linalg`

use criterion::{criterion_group, criterion_main, Criterion};
use hybrid_to::linalg::{SimplicialLdlt, SupernodalLdlt, SymmetricFactor, SymmetricPattern};
use std::time::Duration;

struct Kkt {
    name: String,
    pattern: SymmetricPattern,
    /// As assembled (with the static regularisation).
    regularised: Vec<f64>,
    /// Without it (the exact matrix).
    exact: Vec<f64>,
}

fn load(path: &std::path::Path) -> Option<Kkt> {
    let text = std::fs::read_to_string(path).ok()?;
    let mut lines = text.lines();
    let head: Vec<f64> = lines
        .next()?
        .split_whitespace()
        .filter_map(|t| t.parse().ok())
        .collect();
    let (dim, nw, reg) = (head[0] as usize, head[1] as usize, head[3]);
    let mut pattern = SymmetricPattern {
        dim,
        ..SymmetricPattern::default()
    };
    let (mut regularised, mut exact) = (Vec::new(), Vec::new());
    for line in lines {
        let t: Vec<&str> = line.split_whitespace().collect();
        let (r, c, v): (usize, usize, f64) =
            (t[0].parse().ok()?, t[1].parse().ok()?, t[2].parse().ok()?);
        pattern.rows.push(r);
        pattern.cols.push(c);
        regularised.push(v);
        let static_part = match (r == c, r < nw) {
            (false, _) => 0.0,
            (true, true) => reg,
            (true, false) => -reg,
        };
        exact.push(v - static_part);
    }
    let name = path.file_stem()?.to_string_lossy().into_owned();
    Some(Kkt {
        name,
        pattern,
        regularised,
        exact,
    })
}

fn matrices() -> Vec<Kkt> {
    // `LINALG_KKT_DIR` points at another directory of recorded matrices.
    let dir = std::env::var_os("LINALG_KKT_DIR")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/data"));
    let mut paths: Vec<_> = std::fs::read_dir(&dir)
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    paths.retain(|p| p.extension().is_some_and(|e| e == "kkt"));
    paths.sort();
    paths.iter().filter_map(|p| load(p)).collect()
}

fn residual(k: &Kkt, values: &[f64], f: &dyn SymmetricFactor) -> f64 {
    let b: Vec<f64> = (0..k.pattern.dim)
        .map(|i| (0.37 * i as f64).sin())
        .collect();
    let mut x = b.clone();
    if f.solve_in_place(&mut x).is_err() {
        return f64::NAN;
    }
    let mut kx = vec![0.0; b.len()];
    k.pattern.symmetric_matvec(values, &x, &mut kx);
    kx.iter()
        .zip(&b)
        .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()))
}

/// Median microseconds of `run` over 31 calls.
fn time_us(mut run: impl FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..31)
        .map(|_| {
            let start = std::time::Instant::now();
            run();
            start.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    t.sort_by(|a, b| a.total_cmp(b));
    t[15]
}

fn report(k: &Kkt) {
    println!(
        "{} (dim {}, nnz {}):",
        k.name,
        k.pattern.dim,
        k.pattern.nnz()
    );
    let mut simplicial = SimplicialLdlt::new();
    if simplicial.analyse(&k.pattern).is_ok() {
        let inertia = simplicial.factor(&k.regularised);
        let t = time_us(|| {
            let _ = simplicial.factor(&k.regularised);
        });
        println!(
            "  simplicial, regularised: nnz(L) {:>7}  {:?}  residual {:.1e}  factor {t:.1} µs",
            simplicial.factor_nnz(),
            inertia,
            residual(k, &k.regularised, &simplicial)
        );
    }
    for (label, values) in [("regularised", &k.regularised), ("exact", &k.exact)] {
        let mut supernodal = SupernodalLdlt::new();
        if supernodal.analyse(&k.pattern).is_ok() {
            let inertia = supernodal.factor(values);
            let t = time_us(|| {
                let _ = supernodal.factor(values);
            });
            println!(
                "  supernodal, {label:<11}: nnz(L) {:>7}  {:?}  residual {:.1e}  factor {t:.1} µs  {} supernodes, {} 2x2 pivots",
                supernodal.factor_nnz(),
                inertia,
                residual(k, values, &supernodal),
                supernodal.supernode_count(),
                supernodal.two_by_two_pivots()
            );
        }
    }
}

fn bench(c: &mut Criterion) {
    let all = matrices();
    if all.is_empty() {
        println!("no benches/data/*.kkt matrices found");
        return;
    }
    for k in &all {
        report(k);
    }
    if std::env::var_os("LINALG_REPORT_ONLY").is_some() {
        return;
    }
    let mut group = c.benchmark_group("linalg");
    group.warm_up_time(Duration::from_secs(1));
    group.measurement_time(Duration::from_secs(2));
    group.sample_size(20);
    for k in &all {
        let mut simplicial = SimplicialLdlt::new();
        if simplicial.analyse(&k.pattern).is_ok() && simplicial.factor(&k.regularised).is_ok() {
            group.bench_function(format!("{}/simplicial/factor", k.name), |b| {
                b.iter(|| simplicial.factor(&k.regularised))
            });
            let mut rhs = vec![1.0; k.pattern.dim];
            group.bench_function(format!("{}/simplicial/solve", k.name), |b| {
                b.iter(|| simplicial.solve_in_place(&mut rhs))
            });
        }
        for (label, values) in [("regularised", &k.regularised), ("exact", &k.exact)] {
            let mut supernodal = SupernodalLdlt::new();
            if supernodal.analyse(&k.pattern).is_ok() && supernodal.factor(values).is_ok() {
                group.bench_function(format!("{}/supernodal_{label}/factor", k.name), |b| {
                    b.iter(|| supernodal.factor(values))
                });
                let mut rhs = vec![1.0; k.pattern.dim];
                group.bench_function(format!("{}/supernodal_{label}/solve", k.name), |b| {
                    b.iter(|| supernodal.solve_in_place(&mut rhs))
                });
            }
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
