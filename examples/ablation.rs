//! # Ablation: impact-aware vs impact-agnostic planning
//!
//! Randomised catches (initial conditions within the paper's ranges, noise seeds), each
//! run with both planners on the same initial conditions and noise, judged by the
//! simulated world (paper Sec. VII-B).
//!
//! ```text
//! cargo run --release --example ablation -- [--scenario conveyor|swing|tumble|flying]
//!     [--trials N] [--threads N] [--out DIR] [--settings FILE] [--planner-config FILE]
//!     [--only aware|agnostic]
//! ```
//! Defaults: `swing`, 10 trials, 2 threads (runs are independent and spread over the
//! threads; each run's timing figures are wall clock, so they grow with the threads
//! sharing the cores, but the simulated outcome does not), `target/figures/ablation`. Writes `ablation.json`
//! (`{"trials", "aware": {"success_rate", "median_peak_force_n"}, "agnostic": {...},
//! "runs": [{"trial", "seed", "planner", "caught", "outcome", "peak_force_n",
//! "contact_speed_m_s", "final_angular_speed_rad_s"}]}`, the peak force of a trial being the larger of the two arms'
//! peaks; a run repeats with `catch --scenario S --randomise --seed SEED`) and
//! `ablation.svg` (peak force per trial for both planners, caught filled, missed hollow).
//! `--settings` reads a JSON `SystemSettings` (missing top-level fields take their
//! defaults), `--planner-config` a JSON `PlannerConfig` (missing fields take their
//! defaults) that replaces the settings' planner; both apply to both planners; `--only` runs one planner (for tuning; the other's summary is
//! then empty).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use anyhow::{anyhow, bail, Context, Result};
use impact_catching::pipeline::{median, CatchingSystem, SystemSettings};
use impact_catching::planner::{PlannerConfig, PlannerVariant};
use impact_catching::scenario::Scenario;
use plotters::prelude::*;
use serde::Serialize;

#[derive(Serialize)]
struct VariantSummary {
    success_rate: f64,
    median_peak_force_n: f64,
}

#[derive(Serialize)]
struct Ablation {
    trials: usize,
    aware: VariantSummary,
    agnostic: VariantSummary,
    /// Every run, in trial order (aware before agnostic).
    runs: Vec<Trial>,
}

/// One trial of one planner.
#[derive(Debug, Clone, Serialize)]
struct Trial {
    trial: usize,
    /// `catch --scenario S --randomise --seed SEED` repeats it.
    seed: u64,
    planner: &'static str,
    caught: bool,
    /// `caught`, or the judge's failure (`BouncedOff`, `NotStopped`, `Dropped`, ...).
    outcome: String,
    /// The larger of the two arms' peaks (N).
    peak_force_n: f64,
    contact_speed_m_s: f64,
    /// The box's angular speed at the end of the run (rad/s): the judge tests the CoM
    /// only, so a caught box may still turn about the line through the two contacts.
    final_angular_speed_rad_s: f64,
}

fn summarise(trials: &[Trial]) -> VariantSummary {
    let caught = trials.iter().filter(|t| t.caught).count();
    let peaks: Vec<f64> = trials.iter().map(|t| t.peak_force_n).collect();
    VariantSummary {
        success_rate: if trials.is_empty() {
            0.0
        } else {
            caught as f64 / trials.len() as f64
        },
        median_peak_force_n: median(&peaks),
    }
}

/// What `--help` prints.
const USAGE: &str = "usage: cargo run --release --example ablation -- [--scenario conveyor|swing|tumble|flying]\n    [--trials N] [--threads N] [--out DIR] [--settings FILE] [--planner-config FILE]\n    [--only aware|agnostic]\ndefaults: swing, 10 trials, 2 threads, both planners, out target/figures/ablation";

fn main() -> Result<()> {
    let mut scenario = Scenario::Swing;
    let mut trials = 10usize;
    let mut threads = 2usize;
    let mut out = PathBuf::from("target/figures/ablation");
    let mut settings = SystemSettings::default();
    let mut planner: Option<PlannerConfig> = None;
    let mut only: Option<usize> = None;
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or_else(|| anyhow!("{flag} needs a value"));
        match flag.as_str() {
            "--scenario" => {
                scenario = value()?.parse().map_err(|e| anyhow!("--scenario: {e:?}"))?
            }
            "--trials" => trials = value()?.parse()?,
            "--threads" => threads = value()?.parse()?,
            "--out" => out = value()?.into(),
            "--planner-config" => {
                let path = PathBuf::from(value()?);
                let text = std::fs::read_to_string(&path)
                    .with_context(|| format!("reading {}", path.display()))?;
                planner = Some(
                    serde_json::from_str::<PlannerConfig>(&text)
                        .with_context(|| format!("parsing {}", path.display()))?,
                );
            }
            "--settings" => {
                let path = PathBuf::from(value()?);
                let text = std::fs::read_to_string(&path)
                    .with_context(|| format!("reading {}", path.display()))?;
                settings = serde_json::from_str::<SystemSettings>(&text)
                    .with_context(|| format!("parsing {} as SystemSettings", path.display()))?;
            }
            "--only" => {
                only = Some(match value()?.as_str() {
                    "aware" => 0,
                    "agnostic" => 1,
                    other => bail!("--only must be aware or agnostic, got {other}"),
                })
            }
            "-h" | "--help" => {
                println!("{USAGE}");
                std::process::exit(0);
            }
            other => bail!("unknown argument {other} (see --help)"),
        }
    }
    if let Some(planner) = planner {
        settings.planner = planner;
    }
    let variants = [PlannerVariant::Aware, PlannerVariant::Agnostic];
    // Every (trial, variant) run is independent: spread them over `threads`.
    let jobs: Vec<(usize, usize)> = (0..trials)
        .flat_map(|t| [(t, 0), (t, 1)])
        .filter(|&(_, v)| only.is_none_or(|o| o == v))
        .collect();
    let next = AtomicUsize::new(0);
    let done: Mutex<Vec<Option<Trial>>> = Mutex::new(vec![None; jobs.len()]);
    std::thread::scope(|scope| -> Result<()> {
        let workers: Vec<_> = (0..threads.max(1))
            .map(|_| {
                scope.spawn(|| -> Result<()> {
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        let Some(&(trial, v)) = jobs.get(i) else {
                            return Ok(());
                        };
                        let seed = 1000 + trial as u64;
                        let setup = scenario.randomised(seed);
                        let run = CatchingSystem::new(&setup, variants[v], seed, settings.clone())?
                            .run()?;
                        let peak = run.report.peak_force_n[0].max(run.report.peak_force_n[1]);
                        let outcome = run
                            .outcome
                            .failure
                            .map_or("caught".to_owned(), |f| format!("{f:?}"));
                        println!(
                            "  trial {trial:3} {:8}: {outcome:12} peak {peak:7.1} N, \
                             contact speed {:.2} m/s, final spin {:.2} rad/s",
                            variants[v].name(),
                            run.report.contact_speed_m_s,
                            run.outcome.final_angular_speed_rad_s
                        );
                        let record = Trial {
                            trial,
                            seed,
                            planner: variants[v].name(),
                            caught: run.report.caught,
                            outcome,
                            peak_force_n: peak,
                            contact_speed_m_s: run.report.contact_speed_m_s,
                            final_angular_speed_rad_s: run.outcome.final_angular_speed_rad_s,
                        };
                        if let Ok(mut d) = done.lock() {
                            if let Some(slot) = d.get_mut(i) {
                                *slot = Some(record);
                            }
                        }
                    }
                })
            })
            .collect();
        for w in workers {
            w.join().map_err(|_| anyhow!("a worker panicked"))??;
        }
        Ok(())
    })?;
    let done = done.into_inner().map_err(|_| anyhow!("poisoned results"))?;
    let mut results: [Vec<Trial>; 2] = [Vec::new(), Vec::new()];
    for (&(_, v), r) in jobs.iter().zip(done) {
        results[v].push(r.ok_or_else(|| anyhow!("a trial did not finish"))?);
    }
    let ablation = Ablation {
        trials,
        aware: summarise(&results[0]),
        agnostic: summarise(&results[1]),
        runs: results.iter().flatten().cloned().collect(),
    };
    println!(
        "ablation: scenario {}, {trials} randomised trials",
        scenario.name()
    );
    for (name, s) in [("aware", &ablation.aware), ("agnostic", &ablation.agnostic)] {
        println!(
            "  {name:9} success {:5.1} %, median peak force {:7.1} N",
            100.0 * s.success_rate,
            s.median_peak_force_n
        );
    }
    // The comparison needs both planners' trials (not with `--only`).
    let both_ran = results.iter().all(|r| !r.is_empty());
    if both_ran && ablation.agnostic.median_peak_force_n > 0.0 {
        println!(
            "  aware median peak is {:.0} % below agnostic",
            100.0
                * (1.0
                    - ablation.aware.median_peak_force_n / ablation.agnostic.median_peak_force_n)
        );
    }
    std::fs::create_dir_all(&out)?;
    std::fs::write(
        out.join("ablation.json"),
        serde_json::to_string_pretty(&ablation)?,
    )?;
    plot(&out.join("ablation.svg"), scenario.name(), &results)?;
    println!(
        "  wrote ablation.json and ablation.svg to {}",
        out.display()
    );
    Ok(())
}

fn plot(path: &Path, scenario: &str, results: &[Vec<Trial>; 2]) -> Result<()> {
    let root = SVGBackend::new(path, (900, 420)).into_drawing_area();
    root.fill(&WHITE)?;
    let n = results[0].len().max(1);
    let f_max = results
        .iter()
        .flatten()
        .map(|t| t.peak_force_n)
        .fold(1.0, f64::max)
        * 1.1;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("peak contact force per trial ({scenario})"),
            ("sans-serif", 18),
        )
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(50)
        .build_cartesian_2d(-0.5..(n as f64 - 0.5), 0.0..f_max)?;
    chart
        .configure_mesh()
        .x_desc("trial")
        .y_desc("peak normal force [N]")
        .draw()?;
    for (v, (name, color)) in [("aware", BLUE), ("agnostic", RED)].into_iter().enumerate() {
        let offset = if v == 0 { -0.15 } else { 0.15 };
        chart
            .draw_series(results[v].iter().enumerate().map(|(i, t)| {
                let style = if t.caught {
                    color.filled()
                } else {
                    color.stroke_width(2)
                };
                Circle::new((i as f64 + offset, t.peak_force_n), 5, style)
            }))?
            .label(name)
            .legend(move |(x, y)| Circle::new((x + 10, y), 5, color.filled()));
    }
    chart
        .configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE.mix(0.8))
        .draw()?;
    root.present()?;
    Ok(())
}
