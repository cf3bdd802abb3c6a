//! # Catch
//!
//! The whole catching system of the paper's Fig. 3 on one scenario, judged by the
//! simulated world: estimation, prediction, contact selection, impact-aware (or
//! agnostic) MMTO with warm re-plans, indirect force control, dual-arm IK.
//!
//! ```text
//! cargo run --release --example catch -- [--scenario conveyor|swing|tumble|flying]
//!     [--planner aware|agnostic] [--seed N] [--randomise] [--log]
//!     [--settings FILE] [--planner-config FILE] [--out DIR]
//! ```
//! Defaults: `swing`, `aware`, seed 1, nominal initial conditions (issue #9 asks for
//! `flying` as the default; the flying box is not caught yet, see the README),
//! `target/figures/catch`. Prints the timeline and the outcome; writes `catch.json`,
//! `commands.json` (replayable by any simulator, format `impact-catching/commands/v1`)
//! and SVG plots like the paper's Figs. 10-12, 15 and 18: `paths.svg` (object and pad
//! paths, top and side views), `forces.svg` (normal contact forces per arm) and
//! `stiffness.svg` (commanded stiffness per arm); with `--log`, also `world_log.json`
//! (the judge's log: object state, pad states, contact forces, set points, stiffness).
//! `--settings FILE` reads the whole system's settings from JSON (a `SystemSettings`;
//! missing top-level fields keep their defaults), `--planner-config FILE` the planner's
//! (a `PlannerConfig`, replacing the settings' planner; missing fields keep their
//! defaults; bases, workspace and pad radius are still aligned with the world).

use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context, Result};
use impact_catching::pipeline::{CatchRun, CatchingSystem, SystemSettings};
use impact_catching::planner::PlannerVariant;
use impact_catching::scenario::Scenario;
use impact_catching::world::LogSample;
use plotters::prelude::*;

/// What `--help` prints.
const USAGE: &str = "usage: cargo run --release --example catch -- [--scenario conveyor|swing|tumble|flying]\n    [--planner aware|agnostic] [--seed N] [--randomise] [--log]\n    [--settings FILE] [--planner-config FILE] [--out DIR]\ndefaults: swing, aware, seed 1, nominal start, out target/figures/catch";

struct Args {
    scenario: Scenario,
    planner: PlannerVariant,
    seed: u64,
    randomise: bool,
    log: bool,
    planner_config: Option<PathBuf>,
    settings: Option<PathBuf>,
    out: PathBuf,
}

fn parse_args() -> Result<Args> {
    let mut a = Args {
        scenario: Scenario::Swing,
        planner: PlannerVariant::Aware,
        seed: 1,
        randomise: false,
        log: false,
        planner_config: None,
        settings: None,
        out: PathBuf::from("target/figures/catch"),
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or_else(|| anyhow!("{flag} needs a value"));
        match flag.as_str() {
            "--scenario" => {
                a.scenario = value()?.parse().map_err(|e| anyhow!("--scenario: {e:?}"))?
            }
            "--planner" => {
                a.planner = match value()?.as_str() {
                    "aware" => PlannerVariant::Aware,
                    "agnostic" => PlannerVariant::Agnostic,
                    other => bail!("--planner must be aware or agnostic, got {other}"),
                }
            }
            "--seed" => a.seed = value()?.parse()?,
            "--randomise" => a.randomise = true,
            "--log" => a.log = true,
            "--planner-config" => a.planner_config = Some(value()?.into()),
            "--settings" => a.settings = Some(value()?.into()),
            "--out" => a.out = value()?.into(),
            "-h" | "--help" => {
                println!("{USAGE}");
                std::process::exit(0);
            }
            other => bail!("unknown argument {other} (see --help)"),
        }
    }
    Ok(a)
}

fn main() -> Result<()> {
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::from_default_env())
        .with_writer(std::io::stderr)
        .init();
    let args = parse_args()?;
    let setup = if args.randomise {
        args.scenario.randomised(args.seed)
    } else {
        args.scenario.nominal()
    };
    let mut settings = SystemSettings::default();
    if let Some(path) = &args.settings {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        settings = serde_json::from_str(&text)
            .with_context(|| format!("parsing {} as SystemSettings", path.display()))?;
    }
    if let Some(path) = &args.planner_config {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        settings.planner = serde_json::from_str(&text)
            .with_context(|| format!("parsing {} as a PlannerConfig", path.display()))?;
    }
    let system = CatchingSystem::new(&setup, args.planner, args.seed, settings)?;
    let run = system.run()?;
    print_summary(&run);
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    std::fs::write(args.out.join("catch.json"), run.report.to_json()?)?;
    let commands = match run.commands() {
        Ok(commands) => {
            commands.write(args.out.join("commands.json"))?;
            "commands.json, "
        }
        Err(e) => {
            println!("  no commands.json: {e}");
            ""
        }
    };
    if args.log {
        let log = serde_json::to_string(&run.log)?;
        std::fs::write(args.out.join("world_log.json"), log)?;
        println!("  wrote world_log.json (the judge's 1 ms log)");
    }
    plot_paths(&args.out.join("paths.svg"), &run)?;
    plot_forces(&args.out.join("forces.svg"), &run)?;
    plot_stiffness(&args.out.join("stiffness.svg"), &run)?;
    println!(
        "  wrote catch.json, {commands}paths.svg, forces.svg, stiffness.svg to {}",
        args.out.display()
    );
    Ok(())
}

fn print_summary(run: &CatchRun) {
    let r = &run.report;
    let t = &r.timing_ms;
    println!("catch: scenario {}, planner {}", r.scenario, r.planner);
    println!("  timeline (wall clock, ms)");
    println!("    estimation (last EKF update)   {:8.3}", t.estimation);
    println!("    prediction + knot selection    {:8.3}", t.prediction);
    println!(
        "    contact selection (CD-SQP)     {:8.3}",
        t.contact_selection
    );
    let first = run.timeline.first_plan();
    let start = match first {
        Some(p) if p.warm => "warm from the stored guess",
        _ => "cold",
    };
    println!("    MMTO (first, {start}) {:8.3}", t.mmto);
    println!(
        "    first plan total               {:8.3}",
        t.first_plan_total
    );
    println!("    IK per 1 ms tick (median)      {:8.3}", t.ik);
    println!(
        "    re-plans {}  median {:.3} ms (MMTO alone {:.3} ms)",
        r.replans,
        r.replan_ms_median,
        run.timeline.replan_mmto_ms_median()
    );
    if let Some(ms) = run.timeline.stored_guess_ms {
        println!("    stored guess (nominal throw, before the run) {ms:.3}");
    }
    if let Some(p) = first {
        println!(
            "  first plan at t = {:.3} s, planned contact at {:.3} s",
            p.t,
            p.contact_time.unwrap_or(f64::NAN)
        );
    }
    match run.timeline.first_contact_t {
        Some(tc) => println!("  first contact at t = {tc:.3} s"),
        None => println!("  no contact"),
    }
    println!(
        "  outcome: {}  peak forces {:.1} / {:.1} N, contact speed {:.2} m/s, final speed {:.3} m/s (spin {:.2} rad/s)",
        if r.caught { "CAUGHT" } else { "missed" },
        r.peak_force_n[0],
        r.peak_force_n[1],
        r.contact_speed_m_s,
        r.final_speed_m_s,
        run.outcome.final_angular_speed_rad_s
    );
    if let Some(f) = &run.outcome.failure {
        println!("  failure: {f:?}");
    }
    println!(
        "  max joint-velocity ratio to the iiwa limits {:.3}",
        r.max_joint_velocity_ratio
    );
}

/// Reads one position out of a log sample.
type Getter = fn(&LogSample) -> nalgebra::Vector3<f64>;

fn bounds(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if lo.is_finite() && hi.is_finite() {
        let pad = 0.05 * (hi - lo).max(0.1);
        (lo - pad, hi + pad)
    } else {
        (0.0, 1.0)
    }
}

/// Object and pad paths in two projections (x-y top view, y-z side view).
fn plot_paths(path: &Path, run: &CatchRun) -> Result<()> {
    let root = SVGBackend::new(path, (1200, 520)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((1, 2));
    let samples = &run.log.samples;
    let views: [(&str, usize, usize); 2] = [("top view (x, y)", 0, 1), ("side view (y, z)", 1, 2)];
    let contact_t = run.timeline.first_contact_t;
    for (panel, (title, a, b)) in panels.iter().zip(views) {
        let all = samples
            .iter()
            .flat_map(|s| [s.object.position, s.pads[0].position, s.pads[1].position]);
        let (xa, xb) = bounds(all.clone().map(|p| p[a]));
        let (ya, yb) = bounds(all.map(|p| p[b]));
        let mut chart = ChartBuilder::on(panel)
            .caption(
                format!("{} / {}: {title}", run.report.scenario, run.report.planner),
                ("sans-serif", 18),
            )
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(50)
            .build_cartesian_2d(xa..xb, ya..yb)?;
        let axis = ["x [m]", "y [m]", "z [m]"];
        chart
            .configure_mesh()
            .x_desc(axis[a])
            .y_desc(axis[b])
            .draw()?;
        let series: [(&str, RGBColor, Getter); 3] = [
            ("object CoM", BLACK, |s| s.object.position),
            ("pad 0", RED, |s| s.pads[0].position),
            ("pad 1", BLUE, |s| s.pads[1].position),
        ];
        for (name, color, get) in series {
            chart
                .draw_series(LineSeries::new(
                    samples.iter().map(|s| {
                        let p = get(s);
                        (p[a], p[b])
                    }),
                    &color,
                ))?
                .label(name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
            if let Some(tc) = contact_t {
                if let Some(s) = samples.iter().find(|s| s.t >= tc) {
                    let p = get(s);
                    chart.draw_series(std::iter::once(Circle::new(
                        (p[a], p[b]),
                        5,
                        color.filled(),
                    )))?;
                }
            }
        }
        chart
            .configure_series_labels()
            .border_style(BLACK)
            .background_style(WHITE.mix(0.8))
            .draw()?;
    }
    root.present()?;
    Ok(())
}

/// One time series of a time plot: label, colour, points.
struct Series {
    label: String,
    color: RGBColor,
    points: Vec<(f64, f64)>,
}

/// A time plot of `series` with an optional vertical marker at `marker` (s).
fn time_plot(
    path: &Path,
    title: &str,
    y_desc: &str,
    series: &[Series],
    marker: Option<f64>,
) -> Result<()> {
    let root = SVGBackend::new(path, (900, 420)).into_drawing_area();
    root.fill(&WHITE)?;
    let points = || series.iter().flat_map(|s| s.points.iter());
    let t_max = points().map(|p| p.0).fold(1e-3, f64::max);
    let y_max = points().map(|p| p.1).fold(1.0, f64::max) * 1.1;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..t_max, 0.0..y_max)?;
    chart
        .configure_mesh()
        .x_desc("t [s]")
        .y_desc(y_desc)
        .draw()?;
    for s in series {
        let color = s.color;
        chart
            .draw_series(LineSeries::new(s.points.iter().copied(), &color))?
            .label(s.label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
    }
    if let Some(t) = marker {
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(t, 0.0), (t, y_max)],
            BLACK.mix(0.5),
        )))?;
    }
    chart
        .configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE.mix(0.8))
        .draw()?;
    root.present()?;
    Ok(())
}

/// Normal contact force per arm (the paper's Figs. 12 and 15), measured (solid) and
/// planned (|F| of the plan, light), first contact marked.
fn plot_forces(path: &Path, run: &CatchRun) -> Result<()> {
    let mut series = Vec::new();
    for (k, color) in [(0usize, RED), (1, BLUE)] {
        series.push(Series {
            label: format!("arm {k} (peak {:.0} N)", run.report.peak_force_n[k]),
            color,
            points: run
                .log
                .samples
                .iter()
                .map(|s| (s.t, s.normal_force_n[k]))
                .collect(),
        });
        series.push(Series {
            label: format!("arm {k} planned |F|"),
            color: RGBColor(color.0 / 2 + 127, color.1 / 2 + 127, color.2 / 2 + 127),
            points: run
                .ticks
                .iter()
                .map(|t| (t.t, t.arms[k].planned_force.norm()))
                .collect(),
        });
    }
    let title = format!(
        "normal contact forces ({} / {})",
        run.report.scenario, run.report.planner
    );
    time_plot(
        path,
        &title,
        "force [N]",
        &series,
        run.timeline.first_contact_t,
    )
}

/// Commanded stiffness per arm (the paper's Fig. 18), mean over the three axes.
fn plot_stiffness(path: &Path, run: &CatchRun) -> Result<()> {
    let series: Vec<Series> = [(0usize, RED), (1, BLUE)]
        .into_iter()
        .map(|(k, color)| Series {
            label: format!("arm {k}"),
            color,
            points: run
                .ticks
                .iter()
                .map(|t| (t.t, t.arms[k].stiffness.mean()))
                .collect(),
        })
        .collect();
    let title = format!(
        "commanded stiffness ({} / {})",
        run.report.scenario, run.report.planner
    );
    time_plot(
        path,
        &title,
        "stiffness [N/m]",
        &series,
        run.timeline.first_contact_t,
    )
}
