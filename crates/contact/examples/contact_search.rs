//! # Fig. 9: impact-aware contact search on discontinuous and non-convex shapes
//!
//! Runs the CD-SQP selector on the paper's cube, sphere, dodecahedron and torus (inner and
//! outer contacts), plus the catching box and a four-contact cube, from fixed initial
//! points. Writes one SVG per case (3-D view: mesh wireframe, velocity in black, initial
//! points and normals in green, iterates in purple, optimum and normals in red) and
//! `contact_search.json` into `--out DIR` (default `target/figures/contact_search`).
//!
//! ```text
//! cargo run -p contact --example contact_search [-- --out DIR]
//! ```

use anyhow::{bail, ensure, Context};
use contact::prelude::*;
use nalgebra::{Isometry3, Point3, Vector3};
use plotters::prelude::*;
use serde::Serialize;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One Fig. 9 scenario.
struct Case {
    name: &'static str,
    shape: Shape,
    velocity: Vector3<f64>,
    initial: Vec<Point3<f64>>,
}

/// One case's entry in `contact_search.json` (object at the origin).
#[derive(Serialize)]
struct CaseRecord {
    name: &'static str,
    shape: &'static str,
    velocity: [f64; 3],
    initial: Vec<[f64; 3]>,
    points: Vec<[f64; 3]>,
    normals: Vec<[f64; 3]>,
    face_normals: Vec<[f64; 3]>,
    iterations: usize,
    converged: bool,
    cost: f64,
    cost_history: Vec<f64>,
    iterates: Vec<Vec<[f64; 3]>>,
    max_abs_normal_dot_velocity: f64,
}

#[derive(Serialize)]
struct Report {
    cases: Vec<CaseRecord>,
}

fn p(x: f64, y: f64, z: f64) -> Point3<f64> {
    Point3::new(x, y, z)
}

fn cases() -> Vec<Case> {
    vec![
        Case {
            name: "cube",
            shape: Shape::cube(),
            velocity: Vector3::new(1.0, 0.0, 0.0),
            // One start on the face the velocity hits, near an edge: it crosses the edge.
            initial: vec![p(0.8, 0.44, 0.3), p(-0.3, -0.9, -0.2)],
        },
        Case {
            name: "cube_four_contacts",
            shape: Shape::cube(),
            velocity: Vector3::new(0.0, 0.0, -1.0),
            initial: vec![
                p(0.9, 0.2, 0.3),
                p(0.1, 0.9, 0.2),
                p(-0.9, -0.2, 0.1),
                p(-0.1, -0.9, 0.3),
            ],
        },
        Case {
            name: "sphere",
            shape: Shape::sphere(),
            velocity: Vector3::new(0.0, 0.0, -1.0),
            initial: vec![p(0.6, 0.2, 0.6), p(-0.5, -0.3, 0.5)],
        },
        Case {
            name: "dodecahedron",
            shape: Shape::dodecahedron(),
            velocity: Vector3::new(0.0, 0.0, -1.0),
            initial: vec![p(0.5, 0.2, 0.3), p(-0.4, -0.3, 0.2)],
        },
        Case {
            name: "torus_outer",
            shape: Shape::torus(),
            velocity: Vector3::new(0.0, 0.0, 1.0),
            initial: vec![p(0.45, 0.1, 0.08), p(-0.45, -0.05, -0.06)],
        },
        Case {
            name: "torus_inner",
            shape: Shape::torus(),
            velocity: Vector3::new(0.0, 0.0, 1.0),
            initial: vec![p(0.05, 0.02, 0.05), p(-0.04, -0.03, 0.04)],
        },
        Case {
            name: "torus_horizontal_velocity",
            shape: Shape::torus(),
            velocity: Vector3::new(1.0, 0.0, 0.0),
            initial: vec![p(0.1, 0.4, 0.1), p(-0.1, -0.4, 0.1)],
        },
        Case {
            name: "box",
            shape: Shape::paper_box(),
            velocity: Vector3::new(-1.5, 0.0, 0.0),
            initial: vec![p(0.1, 0.5, 0.1), p(-0.05, -0.5, -0.05)],
        },
    ]
}

fn arr(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

fn out_dir() -> anyhow::Result<PathBuf> {
    let mut args = std::env::args().skip(1);
    let mut out = PathBuf::from("target/figures/contact_search");
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--out" => out = PathBuf::from(args.next().context("--out needs a directory")?),
            "-h" | "--help" => {
                println!("usage: contact_search [--out DIR]");
                std::process::exit(0);
            }
            other => bail!("unknown argument {other:?} (usage: contact_search [--out DIR])"),
        }
    }
    Ok(out)
}

fn main() -> anyhow::Result<()> {
    let out = out_dir()?;
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let mut records = Vec::new();
    println!(
        "{:<26} {:>3} {:>6} {:>9} {:>10} {:>9}",
        "case", "K", "iters", "cost", "max|n.v|", "time(us)"
    );
    for case in cases() {
        let mesh = TriangleMesh::from_shape(case.shape, MeshResolution::default())?;
        let selector = ContactSelector::new(mesh, SelectorSettings::default())?;
        let query = ContactQuery::new(Isometry3::identity(), case.velocity, case.initial.clone());
        let started = Instant::now();
        let result = selector.select(&query)?;
        let micros = started.elapsed().as_secs_f64() * 1e6;
        let v = case.velocity.normalize();
        let worst = result
            .normals
            .iter()
            .map(|n| n.dot(&v).abs())
            .fold(0.0, f64::max);
        println!(
            "{:<26} {:>3} {:>6} {:>9.4} {:>10.4} {:>9.0}",
            case.name,
            case.initial.len(),
            result.iterations,
            result.cost,
            worst,
            micros
        );
        ensure!(
            result.status.is_converged(),
            "{} did not converge: {:?}",
            case.name,
            result.status
        );
        let svg = out.join(format!("{}.svg", case.name));
        plot_case(&svg, &case, selector.mesh(), &result)?;
        records.push(CaseRecord {
            name: case.name,
            shape: case.shape.name(),
            velocity: arr(&case.velocity),
            initial: case.initial.iter().map(|p| arr(&p.coords)).collect(),
            points: result.points.iter().map(|p| arr(&p.coords)).collect(),
            normals: result.normals.iter().map(arr).collect(),
            face_normals: result.face_normals.iter().map(arr).collect(),
            iterations: result.iterations,
            converged: result.status.is_converged(),
            cost: result.cost,
            cost_history: result.cost_history.clone(),
            iterates: result
                .iterates
                .iter()
                .map(|it| it.iter().map(|p| arr(&p.coords)).collect())
                .collect(),
            max_abs_normal_dot_velocity: worst,
        });
    }
    let json = out.join("contact_search.json");
    std::fs::write(
        &json,
        serde_json::to_string_pretty(&Report { cases: records })?,
    )?;
    println!(
        "wrote {} and one SVG per case into {}",
        json.display(),
        out.display()
    );
    Ok(())
}

/// World (x, y, z) with z up to plotters' 3-D axes, whose second axis is vertical.
fn to_plot(p: &Point3<f64>) -> (f64, f64, f64) {
    (p.x, p.z, p.y)
}

fn plot_case(
    path: &Path,
    case: &Case,
    mesh: &TriangleMesh,
    result: &ContactSelection,
) -> anyhow::Result<()> {
    let root = SVGBackend::new(path, (720, 720)).into_drawing_area();
    root.fill(&WHITE)?;
    let extent = mesh
        .vertices()
        .iter()
        .chain(&case.initial)
        .map(|p| p.coords.amax())
        .fold(0.0, f64::max)
        * 1.1;
    let range = -extent..extent;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "{}: K = {}, {} iterations (x right, z up)",
                case.name,
                case.initial.len(),
                result.iterations
            ),
            ("sans-serif", 20),
        )
        .margin(10)
        .build_cartesian_3d(range.clone(), range.clone(), range)?;
    chart.with_projection(|mut pb| {
        pb.pitch = 0.35;
        pb.yaw = 0.6;
        pb.scale = 0.9;
        pb.into_matrix()
    });
    chart.configure_axes().max_light_lines(3).draw()?;

    // Wireframe: each undirected edge once.
    let mut edges = BTreeSet::new();
    for t in mesh.triangles() {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            edges.insert((a.min(b), a.max(b)));
        }
    }
    let grey = RGBColor(190, 190, 190);
    let vertices = mesh.vertices();
    for (a, b) in edges {
        if let (Some(pa), Some(pb)) = (vertices.get(a), vertices.get(b)) {
            chart.draw_series(LineSeries::new(
                [to_plot(pa), to_plot(pb)],
                grey.stroke_width(1),
            ))?;
        }
    }

    let arrow = 0.2 * mesh.bounding_diagonal();
    let purple = RGBColor(140, 60, 200);
    // (foot, unit direction, relative length, style) of every arrow.
    let mut arrows = vec![(
        Point3::origin(),
        case.velocity.normalize(),
        1.0,
        BLACK.stroke_width(3),
    )];
    if let (Some(first), Some(normals)) = (result.iterates.first(), result.iterate_normals.first())
    {
        arrows.extend(
            first
                .iter()
                .zip(normals)
                .map(|(p, n)| (*p, *n, 1.0, GREEN.stroke_width(3))),
        );
    }
    for (it, normals) in result.iterates.iter().zip(&result.iterate_normals).skip(1) {
        arrows.extend(
            it.iter()
                .zip(normals)
                .map(|(p, n)| (*p, *n, 0.5, purple.stroke_width(1))),
        );
    }
    arrows.extend(
        result
            .points
            .iter()
            .zip(&result.normals)
            .map(|(p, n)| (*p, *n, 1.0, RED.stroke_width(3))),
    );
    for (from, dir, length, style) in arrows {
        let tip = from + dir * (arrow * length);
        chart.draw_series(LineSeries::new([to_plot(&from), to_plot(&tip)], style))?;
    }
    for k in 0..case.initial.len() {
        let path: Vec<_> = result
            .iterates
            .iter()
            .filter_map(|it| it.get(k))
            .map(to_plot)
            .collect();
        chart.draw_series(LineSeries::new(path, purple.stroke_width(2)))?;
    }
    chart.draw_series(
        case.initial
            .iter()
            .map(|p| Circle::new(to_plot(p), 4, GREEN.filled())),
    )?;
    chart.draw_series(
        result
            .points
            .iter()
            .map(|p| Circle::new(to_plot(p), 5, RED.filled())),
    )?;
    root.present()?;
    Ok(())
}
