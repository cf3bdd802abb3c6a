//! Solves the reference MMTO (aware / agnostic, scenarios A / B) cold and warm
//! with hybrid-to's IPM and writes `mmto_reference.json`.
//!
//! `cargo run --release --example mmto_reference -- [--out DIR] [--repeats N]`
//! (default `target/figures/mmto_reference`, 20 repeats). The warm starts use
//! the perturbed initial states of `reference-solution.json` (skipped when
//! the file is absent).

use anyhow::{bail, Context, Result};
use hybrid_to::{IpmSettings, IpmSolver, Solution};
use impact_catching::mmto_reference::{warm_start_settings, ReferenceMmto, Scenario, Variant};
use std::path::PathBuf;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn perturbed_states(name: &str) -> Result<Vec<[f64; 12]>> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../shared/reference/mmto-reference/reference-solution.json"
    );
    let Ok(text) = std::fs::read_to_string(path) else {
        eprintln!("note: {path} absent, no warm starts");
        return Ok(Vec::new());
    };
    let json: serde_json::Value = serde_json::from_str(&text)?;
    let states = json["cases"][name]["warm_perturbed_initial_states"]
        .as_array()
        .context("warm_perturbed_initial_states")?;
    states
        .iter()
        .map(|s| {
            let v: Vec<f64> = s
                .as_array()
                .context("state")?
                .iter()
                .filter_map(serde_json::Value::as_f64)
                .collect();
            v.try_into()
                .map_err(|_| anyhow::anyhow!("state of length != 12"))
        })
        .collect()
}

fn timed(f: impl FnOnce() -> Solution) -> (Solution, f64) {
    let t = Instant::now();
    let sol = f();
    (sol, t.elapsed().as_secs_f64() * 1e3)
}

fn run_case(variant: Variant, scenario: Scenario, repeats: usize) -> Result<serde_json::Value> {
    let name = format!("{}_{}", variant.name(), scenario.name());
    let mut mmto = ReferenceMmto::new(variant, scenario)?;
    let guess = mmto.cold_guess().to_vec();
    let at_guess = mmto.assess(&guess)?;
    let mut solver = IpmSolver::new(IpmSettings::default())?;
    let mut cold_ms = Vec::new();
    let mut nominal = None;
    for _ in 0..repeats {
        let (sol, ms) = timed(|| solver.solve(&mut mmto));
        cold_ms.push(ms);
        nominal = Some(sol);
    }
    let nominal = nominal.context("no repeats")?;
    if !nominal.status.is_solved() {
        for r in solver.iteration_log() {
            eprintln!("{r:?}");
        }
        bail!("{name}: cold solve ended with {:?}", nominal.status);
    }
    let at_opt = mmto.assess(&nominal.x)?;
    let mut warm_settings = warm_start_settings(1e-8);
    warm_settings.max_iter = 200;
    let mut warm = IpmSolver::new(warm_settings)?;
    let (mut warm_ms, mut warm_iters, mut warm_ok) = (Vec::new(), Vec::new(), 0);
    let states = perturbed_states(&name)?;
    for s0 in &states {
        mmto.set_initial_state(*s0)?;
        let start = mmto.warm_start(&nominal);
        let (sol, ms) = timed(|| warm.solve_from(&mut mmto, &start));
        warm_ms.push(ms);
        warm_iters.push(sol.iterations as f64);
        warm_ok += usize::from(sol.status.is_solved());
    }
    let (cold, warm_med) = (median(cold_ms), median(warm_ms));
    println!(
        "{name:<11} guess f {:.8} viol {:.6} | opt f {:.8} viol {:.1e} in {} it | cold {cold:.2} ms | warm {warm_med:.2} ms ({} it median, {warm_ok}/{} solved)",
        at_guess.objective,
        at_guess.violation,
        at_opt.objective,
        at_opt.violation,
        nominal.iterations,
        median(warm_iters.clone()),
        states.len()
    );
    Ok(serde_json::json!({
        "objective_at_guess": at_guess.objective,
        "violation_at_guess": at_guess.violation,
        "objective": at_opt.objective,
        "violation": at_opt.violation,
        "iterations": nominal.iterations,
        "solve_ms_cold": cold,
        "solve_ms_warm": warm_med,
        "warm_iterations_median": median(warm_iters),
        "warm_solved": warm_ok,
        "warm_solves": states.len(),
        "repeats": repeats,
    }))
}

fn main() -> Result<()> {
    let mut out = PathBuf::from("target/figures/mmto_reference");
    let mut repeats = 20;
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--out" => out = PathBuf::from(args.next().context("--out needs a directory")?),
            "--repeats" => repeats = args.next().context("--repeats needs N")?.parse()?,
            other => bail!("unknown argument `{other}` (use --out DIR, --repeats N)"),
        }
    }
    let mut cases = serde_json::Map::new();
    for variant in [Variant::Aware, Variant::Agnostic] {
        for scenario in [Scenario::A, Scenario::B] {
            let name = format!("{}_{}", variant.name(), scenario.name());
            cases.insert(name, run_case(variant, scenario, repeats)?);
        }
    }
    std::fs::create_dir_all(&out)?;
    let path = out.join("mmto_reference.json");
    let json = serde_json::json!({ "cases": cases });
    std::fs::write(&path, serde_json::to_string_pretty(&json)?)?;
    println!("wrote {}", path.display());
    Ok(())
}
