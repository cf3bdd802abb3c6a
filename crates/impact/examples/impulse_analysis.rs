//! Impulse analysis of the paper's Fig. 8 (Sec. VI-A).
//!
//! Runs the two sweeps of `impact::analysis` with the compliant impact model
//! (4.2 kg box, 2 m/s, static end-effector), prints both tables and writes
//! `impulse_analysis.json` plus three SVG plots into `--out DIR`
//! (default `target/figures/impulse_analysis`).
//!
//! ```text
//! cargo run --release -p impact --example impulse_analysis [-- --out DIR]
//! ```

use std::fs;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use impact::analysis::{run_impulse_analysis, InclinationRow, LocationRow};
use impact::ImpulseAnalysisSetup;
use plotters::prelude::*;

fn main() -> Result<()> {
    let out_dir = parse_out_dir()?;
    let setup = ImpulseAnalysisSetup::default();
    let analysis = run_impulse_analysis(&setup).context("impulse analysis")?;

    let p = &analysis.parameters;
    println!(
        "Impulse analysis (Fig. 8): box {} kg, {:?} m, {} m/s, mu = {}, e = {}, eta0 = {:.4}",
        p.mass_kg, p.size_m, p.speed_m_s, p.friction, p.restitution, p.stiffness_ratio
    );
    println!("\n(a) contact inclination (static end-effector, face-centre contact)");
    println!(
        "{:>9} {:>11} {:>14} {:>10}",
        "angle/deg", "normal/Ns", "tangential/Ns", "total/Ns"
    );
    for r in &analysis.inclination {
        println!(
            "{:>9.0} {:>11.4} {:>14.4} {:>10.4}",
            r.angle_deg, r.normal_ns, r.tangential_ns, r.total_ns
        );
    }
    println!(
        "\n(b) contact location (velocity at {} deg to the normal, spin about y)",
        p.location_inclination_deg
    );
    println!(
        "{:>9} {:>12} {:>10} {:>11} {:>14} {:>10}",
        "offset/m", "omega/rad/s", "v_in/m/s", "normal/Ns", "tangential/Ns", "total/Ns"
    );
    for r in &analysis.location {
        println!(
            "{:>9.2} {:>12.1} {:>10.4} {:>11.4} {:>14.4} {:>10.4}{}",
            r.offset_m,
            r.omega_rad_s,
            r.approach_speed_m_s,
            r.normal_ns,
            r.tangential_ns,
            r.total_ns,
            if r.impact { "" } else { "  (no impact)" }
        );
    }

    fs::create_dir_all(&out_dir).with_context(|| format!("creating {}", out_dir.display()))?;
    let json_path = out_dir.join("impulse_analysis.json");
    fs::write(&json_path, serde_json::to_string_pretty(&analysis)?)
        .with_context(|| format!("writing {}", json_path.display()))?;
    plot_inclination(&out_dir.join("fig8_inclination.svg"), &analysis.inclination)?;
    for (omega, name) in [
        (0.2, "fig8_location_positive_spin.svg"),
        (-0.2, "fig8_location_negative_spin.svg"),
    ] {
        let rows: Vec<LocationRow> = analysis
            .location
            .iter()
            .copied()
            .filter(|r| r.omega_rad_s == omega)
            .collect();
        plot_location(&out_dir.join(name), &rows, omega)?;
    }

    // The findings the analysis exists to show.
    let first = analysis.inclination.first().context("empty sweep")?;
    let last = analysis.inclination.last().context("empty sweep")?;
    let monotone = analysis
        .inclination
        .windows(2)
        .all(|w| w[1].total_ns < w[0].total_ns);
    println!(
        "\ntotal impulse falls monotonically: {monotone}; {} deg / {} deg = {:.2} %",
        last.angle_deg,
        first.angle_deg,
        100.0 * last.total_ns / first.total_ns
    );
    println!("wrote {} and 3 SVG plots", json_path.display());
    if !monotone {
        bail!("total impulse is not monotone in the inclination");
    }
    Ok(())
}

fn parse_out_dir() -> Result<PathBuf> {
    let mut out = PathBuf::from("target/figures/impulse_analysis");
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--out" => out = PathBuf::from(args.next().context("--out needs a directory")?),
            "-h" | "--help" => {
                println!("usage: impulse_analysis [--out DIR]");
                std::process::exit(0);
            }
            other => bail!("unknown argument {other:?} (usage: impulse_analysis [--out DIR])"),
        }
    }
    Ok(out)
}

/// One named polyline of a figure.
type Series = (&'static str, RGBColor, Vec<(f64, f64)>);

/// Normal, tangential and total impulse against `x` for each row.
fn impulse_series<T>(
    rows: &[T],
    x: impl Fn(&T) -> f64,
    n: impl Fn(&T) -> f64,
    t: impl Fn(&T) -> f64,
    tot: impl Fn(&T) -> f64,
) -> Vec<Series> {
    vec![
        ("normal", BLUE, rows.iter().map(|r| (x(r), n(r))).collect()),
        (
            "tangential",
            RED,
            rows.iter().map(|r| (x(r), t(r))).collect(),
        ),
        (
            "total",
            BLACK,
            rows.iter().map(|r| (x(r), tot(r))).collect(),
        ),
    ]
}

/// Draws `series` (lines with markers and a legend) into an SVG at `path`.
fn draw_chart(
    path: &Path,
    caption: &str,
    x_range: (f64, f64),
    x_desc: &str,
    series: Vec<Series>,
) -> Result<()> {
    let root = SVGBackend::new(path, (720, 440)).into_drawing_area();
    root.fill(&WHITE)?;
    let ymax = series
        .iter()
        .flat_map(|s| s.2.iter().map(|p| p.1))
        .fold(1e-6, f64::max)
        * 1.15;
    let mut chart = ChartBuilder::on(&root)
        .caption(caption, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d(x_range.0..x_range.1, 0.0..ymax)?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc("impulse [N s]")
        .draw()?;
    for (label, color, pts) in series {
        chart
            .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))?
            .label(label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
            });
        chart.draw_series(pts.into_iter().map(|p| Circle::new(p, 3, color.filled())))?;
    }
    chart
        .configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE)
        .draw()?;
    root.present()?;
    Ok(())
}

fn plot_inclination(path: &Path, rows: &[InclinationRow]) -> Result<()> {
    let series = impulse_series(
        rows,
        |r| r.angle_deg,
        |r| r.normal_ns,
        |r| r.tangential_ns,
        |r| r.total_ns,
    );
    draw_chart(
        path,
        "Fig. 8(1): impulse vs contact inclination (2 m/s)",
        (180.0, 90.0),
        "inclination [deg]",
        series,
    )
}

fn plot_location(path: &Path, rows: &[LocationRow], omega: f64) -> Result<()> {
    let xmax = rows
        .iter()
        .map(|r| r.offset_m.abs())
        .fold(0.0, f64::max)
        .max(0.01)
        * 1.15;
    let caption = format!(
        "Fig. 8({}): impulse vs contact location, omega = {omega:+.1} rad/s",
        if omega > 0.0 { 2 } else { 3 }
    );
    let series = impulse_series(
        rows,
        |r| r.offset_m,
        |r| r.normal_ns,
        |r| r.tangential_ns,
        |r| r.total_ns,
    );
    draw_chart(
        path,
        &caption,
        (-xmax, xmax),
        "contact offset from face centre [m]",
        series,
    )
}
