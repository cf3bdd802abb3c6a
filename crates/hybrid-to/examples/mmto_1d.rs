//! # 1-D impact-aware catch
//!
//! A 4.2 kg box sliding at 2 m/s is caught by a compliant 1-D end-effector.
//! The impact-aware plan goes free → soft contact → stiff contact with the
//! contact force following the critically damped cd-DS model and the impact
//! at the switch modelled; the impact-agnostic plan has one contact phase
//! with a free force and ignores the impact. Both are judged by the same
//! physics (planned force, plus the impact peak of a stiff pad hit at the
//! planned relative velocity).
//!
//! ```text
//! cargo run --release -p hybrid-to --example mmto_1d [-- --out DIR]
//! ```
//! Writes `mmto_1d.json` and `force.svg`, `position.svg`, `stiffness.svg`
//! into `DIR` (default `target/figures/mmto_1d`).

use anyhow::{bail, Context, Result};
use hybrid_to::model::ExprGraph;
use hybrid_to::solvers::ipm::{IpmSettings, IpmSolver};
use hybrid_to::transcription::{Collocation, Trajectory};
use plotters::prelude::*;
use std::path::PathBuf;

#[path = "../tests/common/catch1d.rs"]
mod catch1d;
use catch1d::{build, summarise, Catch1dParams, PlanSummary, Planner};

#[derive(serde::Serialize)]
struct PlanReport {
    peak_force_n: f64,
    final_velocity_m_s: f64,
    status: String,
    iterations: usize,
    solve_ms: f64,
    objective: f64,
    summary: PlanSummary,
    trajectory: Trajectory,
}

fn solve(params: &Catch1dParams, planner: Planner) -> Result<PlanReport> {
    let graph = ExprGraph::new();
    let mut problem = build(&graph, params, planner, 4, Collocation::Trapezoidal)?;
    let mut settings = IpmSettings::default();
    settings.tol = 1e-8;
    let mut solver = IpmSolver::new(settings).map_err(|e| anyhow::anyhow!("{e:?}"))?;
    let solution = solver.solve(&mut problem);
    let trajectory = problem.trajectory_from(&solution)?;
    let summary = summarise(&trajectory, params, planner);
    Ok(PlanReport {
        peak_force_n: summary.peak_force_n,
        final_velocity_m_s: summary.final_velocity_m_s,
        status: format!("{:?}", solution.status),
        iterations: solution.iterations,
        solve_ms: solution.timings.total.as_secs_f64() * 1e3,
        objective: solution.objective,
        summary,
        trajectory,
    })
}

fn out_dir() -> Result<PathBuf> {
    let mut args = std::env::args().skip(1);
    let mut out = PathBuf::from("target/figures/mmto_1d");
    while let Some(a) = args.next() {
        match a.as_str() {
            "--out" => out = PathBuf::from(args.next().context("--out needs a directory")?),
            "-h" | "--help" => {
                println!("usage: mmto_1d [--out DIR]");
                std::process::exit(0);
            }
            other => bail!("unknown argument `{other}` (usage: mmto_1d [--out DIR])"),
        }
    }
    Ok(out)
}

/// One curve per plan: (label, points).
type Curves = Vec<(String, Vec<(f64, f64)>)>;

fn plot(path: &std::path::Path, title: &str, y_desc: &str, curves: &Curves) -> Result<()> {
    let root = SVGBackend::new(path, (720, 420)).into_drawing_area();
    root.fill(&WHITE)?;
    let xs = curves.iter().flat_map(|(_, p)| p.iter().map(|q| q.0));
    let ys = curves.iter().flat_map(|(_, p)| p.iter().map(|q| q.1));
    let (x1, y0, y1) = (
        xs.fold(0.0f64, f64::max),
        ys.clone().fold(0.0f64, f64::min),
        ys.fold(0.0f64, f64::max),
    );
    let pad = 0.05 * (y1 - y0).max(1e-9);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(56)
        .build_cartesian_2d(0.0..x1.max(1e-9), (y0 - pad)..(y1 + pad))?;
    chart
        .configure_mesh()
        .x_desc("t [s]")
        .y_desc(y_desc)
        .draw()?;
    for (i, (label, points)) in curves.iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        chart
            .draw_series(LineSeries::new(
                points.iter().copied(),
                color.stroke_width(2),
            ))?
            .label(label.as_str())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 16, y)], color.stroke_width(2))
            });
        chart.draw_series(points.iter().map(|&p| Circle::new(p, 3, color.filled())))?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}

fn series(t: &Trajectory, f: impl Fn(&[f64], &[f64], &[f64]) -> f64) -> Vec<(f64, f64)> {
    t.phases
        .iter()
        .flat_map(|p| {
            p.times
                .iter()
                .zip(p.states.iter().zip(&p.inputs))
                .map(|(&t, (x, u))| (t, f(x, u, &p.attributes)))
        })
        .collect()
}

fn main() -> Result<()> {
    let out = out_dir()?;
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let params = Catch1dParams::default();
    let aware = solve(&params, Planner::Aware)?;
    let agnostic = solve(&params, Planner::Agnostic)?;

    let md = params.effector_mass;
    let force = vec![
        (
            "aware (cd-DS force)".to_owned(),
            series(&aware.trajectory, |x, _, _| x[4]),
        ),
        (
            "agnostic (free force)".to_owned(),
            series(&agnostic.trajectory, |_, u, _| u[1]),
        ),
    ];
    plot(
        &out.join("force.svg"),
        "Planned contact force",
        "F [N]",
        &force,
    )?;
    let position = vec![
        (
            "aware: object".to_owned(),
            series(&aware.trajectory, |x, _, _| x[0]),
        ),
        (
            "aware: effector".to_owned(),
            series(&aware.trajectory, |x, _, _| x[2]),
        ),
        (
            "agnostic: object".to_owned(),
            series(&agnostic.trajectory, |x, _, _| x[0]),
        ),
        (
            "agnostic: effector".to_owned(),
            series(&agnostic.trajectory, |x, _, _| x[2]),
        ),
    ];
    plot(&out.join("position.svg"), "Positions", "x [m]", &position)?;
    let stiffness = vec![(
        "aware: K = M_d α²".to_owned(),
        series(&aware.trajectory, |_, _, a| md * a[0] * a[0]),
    )];
    plot(
        &out.join("stiffness.svg"),
        "Commanded stiffness (aware plan)",
        "K [N/m]",
        &stiffness,
    )?;

    let json = serde_json::json!({
        "parameters": params,
        "aware": aware,
        "agnostic": agnostic,
    });
    let path = out.join("mmto_1d.json");
    std::fs::write(&path, serde_json::to_string_pretty(&json)?)?;

    println!(
        "1-D impact-aware catch: {} kg at {} m/s",
        params.object_mass, params.v0
    );
    for (name, r) in [("aware", &aware), ("agnostic", &agnostic)] {
        println!(
            "  {name:<9} {:<24} {:>3} it {:>7.2} ms  peak {:>7.1} N (planned {:>6.1} N, impact at {:+.3} m/s)  final v {:+.1e} m/s",
            r.status,
            r.iterations,
            r.solve_ms,
            r.peak_force_n,
            r.summary.planned_peak_force_n,
            r.summary.contact_relative_velocity_m_s,
            r.final_velocity_m_s
        );
    }
    println!(
        "  aware peak is {:.0} % below agnostic; figures and mmto_1d.json in {}",
        100.0 * (1.0 - aware.peak_force_n / agnostic.peak_force_n),
        out.display()
    );
    if !(aware.status.contains("Solved") && agnostic.status.contains("Solved")) {
        bail!(
            "a plan did not solve: aware {}, agnostic {}",
            aware.status,
            agnostic.status
        );
    }
    Ok(())
}
